import collections
import json

import numpy as np
import pytest

from core import UserError
from core.skeleton import L_WRIST, R_WRIST
from model.synthetic.corpus import SyntheticConfig, default_corpus, load_truth, make_corpus, split_of
from model.synthetic.gestures import GESTURE_KINDS, elbow_by_ik, minimum_jerk_path
from model.synthetic.text import Lexicon
from model.corpus.ted import SPLITS, load_corpus, read_pickle, reject_reason, skeleton_array, FilterConfig
from model.wordvec import load_glove_package

EXPECTED_FILTER = {"short": "too_short", "back": "back_facing", "sideways": "sideways", "still": "still_picture",
                   "missing": "missing_joints", "tiny": "shoulders_too_narrow", "static_arms": "static_arms",
                   "jumpy": "jumps", "empty": "empty_frames"}


def all_clips(corpus_dir):
    for split in SPLITS:
        truth = load_truth(corpus_dir, split)
        for video in read_pickle(corpus_dir / f"ted_gesture_dataset_{split}.pickle"):
            for i, clip in enumerate(video["clips"]):
                yield split, video, i, clip, truth[(video["vid"], i)]


def test_vocabulary_is_large_and_known_to_glove():
    vocab = Lexicon.load().vocabulary()
    assert len(vocab) >= 1000
    known = load_glove_package(vocab)
    assert len(known.words) / len(vocab) >= 0.98


def test_files_follow_the_ted_format(small_corpus):
    meta = json.loads((small_corpus / "synthetic.json").read_text())
    assert meta["gesture_kinds"] == list(GESTURE_KINDS) and meta["config"]["seed"] == 7
    n = 0
    for split, video, i, clip, truth in all_clips(small_corpus):
        n += 1
        assert set(clip) == {"vid", "start_frame_no", "end_frame_no", "words", "skeletons"}
        assert clip["vid"] == video["vid"]
        assert all(len(row) == 24 for row in clip["skeletons"])
        assert clip["end_frame_no"] - clip["start_frame_no"] == len(clip["skeletons"]) == len(truth.poses3d)
        for word, start, end in clip["words"]:
            assert isinstance(word, str) and clip["start_frame_no"] <= start <= end <= clip["end_frame_no"]
    assert n == meta["clips"]


def test_split_rule_on_each_videos_clip_counter(small_corpus):
    per_video = collections.defaultdict(collections.Counter)
    for split, video, *_ in all_clips(small_corpus):
        per_video[video["vid"]][split] += 1
    for vid, counts in per_video.items():
        total = sum(counts.values())
        expected = collections.Counter(split_of(k) for k in range(total))
        assert counts == expected, vid
    assert split_of(9) == "test" and split_of(18) == "val" and split_of(20) == "train"


def test_speaking_rate_is_realistic(small_corpus):
    words, seconds = 0, 0.0
    for *_, clip, truth in all_clips(small_corpus):
        if truth.bad == "" and clip["words"]:
            words += len(clip["words"])
            seconds += (clip["words"][-1][2] - clip["words"][0][1]) / 25
    assert 2.0 <= words / seconds <= 3.0


def test_the_filters_reject_every_bad_shot_and_keep_good_ones(small_corpus):
    reasons = collections.defaultdict(collections.Counter)
    for *_, clip, truth in all_clips(small_corpus):
        reason, _ = reject_reason(skeleton_array(clip, ""), FilterConfig())
        reasons[truth.bad][reason] += 1
    good = reasons.pop("")
    assert good[None] / sum(good.values()) >= 0.97
    assert reasons, "the small corpus should contain bad shots"
    for bad, counter in reasons.items():
        assert counter[None] == 0, bad
        assert counter.most_common(1)[0][0] == EXPECTED_FILTER[bad], (bad, counter)


def test_gestures_look_like_their_kind(small_corpus):
    """The 3D truth during each kind's hold phase against rest: the lexicon's meaning is visible."""
    by_kind = collections.defaultdict(list)
    for *_, clip, truth in all_clips(small_corpus):
        if truth.bad:
            continue
        for k, name in enumerate(GESTURE_KINDS):
            frames = (truth.kinds == k) & ((truth.phases == 3) | (k == 0))
            by_kind[name].append(truth.poses3d[frames])
    pose = {k: np.concatenate(v) for k, v in by_kind.items()}
    spread = {k: np.abs(p[:, L_WRIST, 0] - p[:, R_WRIST, 0]).mean() for k, p in pose.items()}
    height = {k: np.maximum(p[:, L_WRIST, 1], p[:, R_WRIST, 1]).mean() for k, p in pose.items()}
    forward = {k: np.maximum(p[:, L_WRIST, 2], p[:, R_WRIST, 2]).mean() for k, p in pose.items()}
    assert spread["wide"] > spread["rest"] + 0.8  # arms opening wide
    assert height["raise"] > height["rest"] + 1.0  # hands up
    assert forward["other"] > forward["rest"] + 0.6  # pointing toward the listener
    assert forward["hold"] > forward["rest"] + 0.2 and spread["hold"] < spread["wide"]


def test_strokes_fall_on_their_words(small_corpus):
    lexicon = Lexicon.load()
    hits = total = 0
    for *_, clip, truth in all_clips(small_corpus):
        if truth.bad:
            continue
        for word, start, _ in clip["words"]:
            kind = lexicon.gestures.get(word)
            if kind is None:
                continue
            frame = start - clip["start_frame_no"]
            window = slice(max(frame - 4, 0), frame + 3)  # from 0.16 s before to 0.08 s after its start
            total += 1
            hits += bool(np.any((truth.kinds[window] == GESTURE_KINDS.index(kind)) & (truth.phases[window] == 2)))
    assert total > 50 and hits / total > 0.6


def test_deterministic_for_a_seed(tmp_path):
    cfg = SyntheticConfig(hours=0.03, seed=3)
    a, b = make_corpus(tmp_path / "a", cfg, progress=False), make_corpus(tmp_path / "b", cfg, progress=False)
    c = make_corpus(tmp_path / "c", SyntheticConfig(hours=0.03, seed=4), progress=False)
    name = "ted_gesture_dataset_train.pickle"
    assert (a / name).read_bytes() == (b / name).read_bytes()
    assert (a / name).read_bytes() != (c / name).read_bytes()


def test_speakers_differ_in_body_and_style(small_corpus):
    speakers = json.loads((small_corpus / "synthetic.json").read_text())["speakers"]
    for key in ("shoulder_width_m", "upper_arm", "amplitude", "tempo", "beat_rate"):
        assert np.std([s[key] for s in speakers]) > 0.01, key
    assert {s["handedness"] for s in speakers} == {"left", "right"}


def test_default_corpus_is_cached_and_leaves_no_temporary_folders(tmp_path, monkeypatch):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path))
    cfg = SyntheticConfig(hours=0.02)
    first = default_corpus(cfg, progress=False)
    stamp = (first / "synthetic.json").stat().st_mtime_ns
    assert default_corpus(cfg, progress=False) == first
    assert (first / "synthetic.json").stat().st_mtime_ns == stamp  # not regenerated
    assert [p.name for p in tmp_path.iterdir()] == [first.name]
    assert len(load_corpus(first).clips) > 0
    # any other setting is another corpus, not the cached one (the key once held seed and hours only)
    other = default_corpus(SyntheticConfig(hours=0.02, bad_shot_share=0.5), progress=False)
    assert other != first and json.loads((other / "synthetic.json").read_text())["config"]["bad_shot_share"] == 0.5
    assert (first / "synthetic.json").stat().st_mtime_ns == stamp


def test_an_edited_lexicon_is_another_default_corpus(tmp_path, monkeypatch):
    import model.synthetic.corpus as corpus_module

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path))
    cfg = SyntheticConfig(hours=0.02)
    first = default_corpus(cfg, progress=False)
    edited = corpus_module.lexicon_text() + "\n# an experimenter's edit\n"
    monkeypatch.setattr(corpus_module, "lexicon_text", lambda path=None: edited)
    assert default_corpus(cfg, progress=False) != first


def test_minimum_jerk_path_and_inverse_kinematics():
    times = np.array([0.0, 1.0])
    positions = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    path = minimum_jerk_path(times, positions, np.array([-1.0, 0.0, 0.5, 1.0, 2.0]))
    np.testing.assert_allclose(path[:, 0], [0.0, 0.0, 0.5, 1.0, 1.0])  # symmetric profile, held at the ends
    shoulder = np.zeros((3, 3))
    wrist = np.array([[0.0, -1.2, 0.3], [0.9, 0.0, 0.4], [0.0, 3.0, 0.0]])
    elbow, reached = elbow_by_ik(shoulder, wrist, 0.8, 0.7, np.array([1.0, -0.4, -0.3]))
    np.testing.assert_allclose(np.linalg.norm(elbow - shoulder, axis=1), 0.8, atol=1e-9)  # bone lengths hold
    np.testing.assert_allclose(np.linalg.norm(reached - elbow, axis=1), 0.7, atol=1e-9)
    np.testing.assert_allclose(reached[:2], wrist[:2])  # reachable targets are met
    assert np.linalg.norm(reached[2]) == pytest.approx(1.5 - 1e-3)  # out of reach: arm stretched toward it


def test_gesture_classifier_ignores_classes_without_frames():
    from model.evaluation.semantic import GestureClassifier

    rng = np.random.default_rng(0)
    poses = np.concatenate([rng.normal(0, 0.1, (50, 8, 2)), rng.normal(1, 0.1, (50, 8, 2))])
    labels = np.array([0] * 50 + [3] * 50)  # classes 1, 2, 4, 5, 6 have no frames
    predicted = GestureClassifier().fit(poses, labels).predict(poses)
    assert (predicted == labels).mean() == 1.0


def test_an_interrupted_corpus_make_leaves_nothing_under_its_name(tmp_path):
    """kill -9 halfway through `corpus make`: the corpus is built in a hidden folder beside the
    final one, so the final name never holds a partial corpus."""
    import signal
    import subprocess
    import sys

    from tests_helpers import wait_for

    out = tmp_path / "corpus"
    process = subprocess.Popen([sys.executable, "-m", "cli.main", "corpus", "make", "--out", str(out), "--hours", "3"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # killed once the hidden folder holds a split's file: a corpus half written
    wait_for(lambda: list(tmp_path.glob(".corpus.partial-*/*.pickle")) or process.poll() is not None,
             "a split of the corpus written")
    assert process.poll() is None, "the corpus was made before it could be killed"
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert not out.exists()
    with pytest.raises(UserError, match="no such file or folder"):
        load_corpus(out)


def test_a_corpus_folder_without_its_completion_record_is_refused(small_corpus, tmp_path):
    import shutil

    partial = tmp_path / "partial"
    shutil.copytree(small_corpus, partial)
    (partial / "synthetic.json").unlink()
    with pytest.raises(UserError, match="an incomplete synthetic corpus .* make it again"):
        load_corpus(partial)


def test_a_corpus_too_small_for_every_split_is_written_with_a_warning(tmp_path):
    from core.errors import UserNotice

    with pytest.warns(UserNotice, match="has no val and no test split"):
        make_corpus(tmp_path / "tiny", SyntheticConfig(hours=0.01), progress=False)
    assert (tmp_path / "tiny" / "synthetic.json").exists()
    assert oct((tmp_path / "tiny").stat().st_mode & 0o777) != oct(0o700)
