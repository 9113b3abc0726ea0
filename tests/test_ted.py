import pickle

import numpy as np
import pytest

from conftest import gesturing_poses, make_clip, pixels_from_body, write_pickle
from core import UserError
from model.corpus.ted import FILTERS, FilterConfig, load_corpus, normalise, reject_reason, skeleton_array


def load_one(tmp_path, clips, **options):
    path = write_pickle(tmp_path / "ted_gesture_dataset_train.pickle", [{"vid": "talk", "clips": clips}])
    return load_corpus(path, **options)


def test_normalisation_recovers_body_coordinates(tmp_path):
    poses = gesturing_poses(150)
    corpus = load_one(tmp_path, [make_clip(poses=poses)], fps=25.0)
    (clip,) = corpus.clips
    # Neck at the origin, shoulder width 1, y up: exactly the poses the pixels were made from.
    np.testing.assert_allclose(clip.motion.poses, poses, atol=1e-5)
    assert clip.motion.fps == 25.0 and clip.split == "train" and clip.start_time == 100 / 25


def test_hand_checked_normalisation_of_one_frame():
    # Neck at (100, 200) px; shoulders 40 px either side, so scale = 40 + 40 = 80 px.
    xy = np.zeros((1, 8, 2))
    xy[0] = [[100, 160], [100, 200], [60, 200], [50, 240], [60, 280], [140, 200], [150, 240], [140, 120]]
    out = normalise(xy)
    np.testing.assert_allclose(out[0, 0], [0.0, 0.5])  # nose 40 px above the neck
    np.testing.assert_allclose(out[0, 4], [-0.5, -1.0])  # right wrist 80 px below, 40 px left
    np.testing.assert_allclose(out[0, 7], [0.5, 1.0])  # left wrist raised above the head


def test_resampling_to_12_fps(tmp_path):
    corpus = load_one(tmp_path, [make_clip(n_frames=250)])
    (clip,) = corpus.clips
    assert clip.motion.fps == 12.0 and len(clip.motion) == round(250 * 12 / 25)
    # Frame j shows time j / 12 s of the same smooth movement.
    expected = gesturing_poses(0, times=np.arange(len(clip.motion)) / 12)
    np.testing.assert_allclose(clip.motion.poses[2:-2], expected[2:-2], atol=0.01)


def test_missing_joints_and_empty_frames_are_interpolated(tmp_path):
    poses = gesturing_poses(150)
    rows = pixels_from_body(poses)
    rows[40, 4 * 3 + 2] = 0.0  # right wrist confidence 0 at frame 40
    rows[41, 4 * 3 : 4 * 3 + 3] = 0.0  # and not detected at frame 41
    rows[90, :] = 0.0  # no person at frame 90
    (clip,) = load_one(tmp_path, [make_clip(rows=rows)], fps=25.0).clips
    # Linear in time between the neighbouring frames that were seen.
    expected_40 = poses[39, 4] + (poses[42, 4] - poses[39, 4]) * (1 / 3)
    np.testing.assert_allclose(clip.motion.poses[40, 4], expected_40, atol=1e-5)
    np.testing.assert_allclose(clip.motion.poses[90], (poses[89] + poses[91]) / 2, atol=1e-5)


def test_word_times_frames_and_seconds(tmp_path):
    words = [["Hello", 110, 120], ["world", 125, 150], ["late", 900, 910]]
    (clip,) = load_one(tmp_path, [make_clip(start_frame=100, words=words)]).clips
    # Frames at 25 fps, from the clip's start; words after the clip are dropped.
    assert [(w.text, round(w.start, 6), round(w.end, 6)) for w in clip.transcript] == [("Hello", 0.4, 0.8), ("world", 1.0, 2.0)]
    seconds = [["Hello", 4.4, 4.8]]  # the clip starts at 100 / 25 = 4 s
    path = tmp_path / "s"
    path.mkdir()
    (clip,) = load_one(path, [make_clip(start_frame=100, words=seconds)], word_times="seconds").clips
    assert (round(clip.transcript.words[0].start, 6), round(clip.transcript.words[0].end, 6)) == (0.4, 0.8)


def bad_rows(kind: str) -> np.ndarray:
    poses = gesturing_poses(150)
    if kind == "back_facing":
        poses[..., 0] *= -1  # the right shoulder now right of the left: seen from behind
    if kind == "still_picture":
        poses[:] = poses[0]
    if kind == "static_arms":
        poses[:, [4, 7]] = poses[0, [4, 7]] + 0.01 * np.sin(np.arange(150) / 7)[:, None, None]
    if kind == "sideways":
        poses[..., 0] *= 0.3
    rows = pixels_from_body(poses, shoulder_px=20.0 if kind == "shoulders_too_narrow" else 200.0)
    if kind == "missing_joints":
        rows[:100, 4 * 3 + 2] = 0.0
    if kind == "empty_frames":
        rows[::5] = 0.0
    if kind == "jumps":
        rows[70:73, 0::3] += 400.0
    if kind == "too_short":
        rows = rows[:60]
    return rows


@pytest.mark.parametrize("kind", FILTERS)
def test_each_filter_rejects_its_kind_of_bad_shot(kind):
    reason, poses = reject_reason(skeleton_array(make_clip(rows=bad_rows(kind)), "x"), FilterConfig())
    assert reason == kind and poses is None


def test_filter_counts_in_the_corpus(tmp_path):
    clips = [make_clip(rows=bad_rows(k)) for k in FILTERS] + [make_clip(), make_clip(poses=gesturing_poses(200, phase=1))]
    corpus = load_one(tmp_path, clips)
    assert corpus.total_clips == len(FILTERS) + 2
    assert len(corpus.clips) == 2
    assert corpus.rejected == dict.fromkeys(FILTERS, 1)
    assert [c.clip_index for c in corpus.clips] == [len(FILTERS), len(FILTERS) + 1]


def test_folder_of_split_pickles(tmp_path):
    for split, vid in [("train", "a"), ("val", "b"), ("test", "c")]:
        write_pickle(tmp_path / f"ted_gesture_dataset_{split}.pickle", [{"vid": vid, "clips": [make_clip(vid=vid)]}])
    corpus = load_corpus(tmp_path)
    assert [(c.split, c.vid) for c in corpus.clips] == [("train", "a"), ("val", "b"), ("test", "c")]
    assert corpus.video_seconds == {v: 250 / 25 for v in "abc"}  # the last shot ends at frame 250
    assert len(load_corpus(tmp_path, splits=("test",)).clips) == 1


def test_user_errors_name_the_file_and_the_problem(tmp_path):
    with pytest.raises(UserError, match="no such file"):
        load_corpus(tmp_path / "missing.pickle")
    with pytest.raises(UserError, match="no ted_gesture_dataset"):
        load_corpus(tmp_path)
    broken = tmp_path / "broken.pickle"
    broken.write_bytes(pickle.dumps([{"vid": "x", "clips": []}])[:-5])
    with pytest.raises(UserError, match=r"broken.pickle: not a readable pickle"):
        load_corpus(broken)
    wrong = write_pickle(tmp_path / "wrong.pickle", {"not": "a list"})
    with pytest.raises(UserError, match="not a TED Gesture Dataset pickle"):
        load_corpus(wrong)
    empty = write_pickle(tmp_path / "empty.pickle", [])
    with pytest.raises(UserError, match="holds no clips"):
        load_corpus(empty)
    clip = make_clip()
    clip["skeletons"][7] = clip["skeletons"][7][:21]
    ragged = write_pickle(tmp_path / "ragged.pickle", [{"vid": "v", "clips": [clip]}])
    with pytest.raises(UserError, match=r"ragged.pickle: video v clip 0 frame 7: skeleton row has 21 values, expected 24"):
        load_corpus(ragged)
