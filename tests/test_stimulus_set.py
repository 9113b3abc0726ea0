"""The stimulus set: every video of a study, its manifest, resuming after Ctrl-C or kill -9."""

import os
import signal
import subprocess
import sys

import pytest

from core import UserError
from cli.main import main
from study.stimulus_set import build_stimuli, read_manifest, sha256
from study.study_file import load_study
from model.corpus.source import CorpusSource
from study.stimulus_set import _encode_one as encode_one
from tests_helpers import alive, living_descendants, wait_for


def make_study(small_corpus, name, methods=("ground_truth", "proposed", "manual"), sentences="draw = 2", extra="",
               per=2, speech='tts = "espeak"\npace = "engine"'):
    """A study file beside the small corpus; eSpeak at its own pace unless `speech` says otherwise
    (quick: the study default, piper at the corpus's pace, has its own test)."""
    path = small_corpus.parent / f"{name}.toml"
    names = ", ".join(f'"{m}"' for m in methods)
    extra = extra.replace("[stimuli]\n", f"[stimuli]\n{speech}\n") if "[stimuli]" in extra else \
        f"{extra}\n[stimuli]\n{speech}\n"
    path.write_text(f'[study]\nseed = 3\nsentences_per_participant = {per}\n[sentences]\n{sentences}\n'
                    f'corpus = "{small_corpus.name}"\n[methods]\nnames = [{names}]\n{extra}')
    return load_study(path)


def test_a_set_names_only_complete_files_and_each_is_what_generate_makes(small_corpus, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    study = make_study(small_corpus, "set_a")
    manifest = build_stimuli(study, tmp_path / "set", progress=False, log=lambda *a: None)
    assert manifest["complete"] and len(manifest["stimuli"]) == 2 * 3
    assert manifest["study_sha256"] and manifest["tool_version"] and len(manifest["sentences"]) == 2
    for entry in manifest["stimuli"]:
        video = tmp_path / "set" / entry["video"]
        assert sha256(video) == entry["sha256"] and entry["duration"] > 1 and entry["seed"] == 3
    assert sorted(p.name for p in (tmp_path / "set").iterdir()) == sorted(
        [e["video"] for e in manifest["stimuli"]] + ["manifest.json"])
    # the same file `generate --video` makes for that sentence, method and seed
    entry = next(e for e in manifest["stimuli"] if e["method"] == "ground_truth")
    single = tmp_path / "single.mp4"
    assert main(["generate", entry["text"], "--method", "ground_truth", "--sentence", entry["sentence_id"],
                 "--corpus", str(small_corpus), "--seed", "3", "--video", str(single)]) == 0
    assert sha256(single) == entry["sha256"]
    # a rerun redoes nothing
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "set").glob("*.mp4")}
    lines = []
    build_stimuli(study, tmp_path / "set", progress=False, log=lines.append)
    assert "6 already complete, 0 to make" in lines[0]
    assert stamps == {p.name: p.stat().st_mtime_ns for p in (tmp_path / "set").glob("*.mp4")}


def test_killed_mid_build_a_rerun_finishes_the_rest(small_corpus, tmp_path):
    study = make_study(small_corpus, "set_kill", methods=("proposed", "nearest_neighbour", "random", "manual"),
                       sentences="draw = 2")
    out = tmp_path / "set"
    env = {**os.environ, "GESTURE_STUDY_CACHE": str(tmp_path / "cache")}
    command = [sys.executable, "-m", "cli.main", "stimuli", "build", str(study.path), "--out", str(out)]
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def writing_the_fourth_or_later() -> bool:  # killed while a video is being written
        entries = read_manifest(out)["stimuli"] if (out / "manifest.json").exists() else []
        return process.poll() is not None or (len(entries) >= 3 and bool(list(out.glob("*.part"))))

    wait_for(writing_the_fourth_or_later, "three videos made and a fourth begun")  # an event, not a time
    assert process.poll() is None, "the build ended before it could be killed"
    process.send_signal(signal.SIGKILL)
    process.wait()
    before = read_manifest(out)
    assert 3 <= len(before["stimuli"]) < 8 and not before["complete"]
    for entry in before["stimuli"]:  # what the manifest names is complete
        assert sha256(out / entry["video"]) == entry["sha256"]
    stamps = {e["video"]: (out / e["video"]).stat().st_mtime_ns for e in before["stimuli"]}
    assert subprocess.run(command, env=env, capture_output=True).returncode == 0
    after = read_manifest(out)
    assert after["complete"] and len(after["stimuli"]) == 8 and not list(out.glob("*.part"))
    for entry in after["stimuli"]:
        assert sha256(out / entry["video"]) == entry["sha256"]
    assert all((out / name).stat().st_mtime_ns == stamp for name, stamp in stamps.items())  # not redone


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the process tree from Linux's /proc")
def test_killed_with_workers_no_orphan_goes_on_and_one_build_at_a_time(small_corpus, tmp_path, capsys):
    """kill -9 of a build with two workers: the workers and their encoders die with it (they went
    on writing into the set before), and a second build of a folder in use is refused."""
    study = make_study(small_corpus, "set_orphans", methods=("proposed", "nearest_neighbour", "random", "manual"))
    out = tmp_path / "set"
    env = {**os.environ, "GESTURE_STUDY_CACHE": str(tmp_path / "cache")}
    command = [sys.executable, "-m", "cli.main", "stimuli", "build", str(study.path), "--out", str(out),
               "--workers", "2"]
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: list(out.glob("*.mp4.*.part")) or process.poll() is not None, "a video being encoded")
        assert process.poll() is None, "the build ended before it could be killed"
        family = living_descendants(process.pid)
        assert len(family) >= 2  # the workers (and an encoder)
        # meanwhile, another build of the same folder is one line, before any work
        assert main(["stimuli", "build", str(study.path), "--out", str(out)]) == 2
        assert f"--out {out}: another stimulus build is writing into this folder" in capsys.readouterr().err
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    wait_for(lambda: not any(alive(pid) for pid in family), "the workers' end", limit=60)
    # the lock went with them: a rerun builds the rest
    assert subprocess.run(command, env=env, capture_output=True).returncode == 0
    after = read_manifest(out)
    assert after["complete"] and len(after["stimuli"]) == 8 and not list(out.glob("*.part"))


def test_texts_without_ground_truth_and_study_mistakes(small_corpus, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    study = make_study(small_corpus, "set_texts", methods=("proposed", "manual"),
                       sentences='texts = ["Café: we can hold the whole world", "never give up on big ideas"]')
    manifest = build_stimuli(study, tmp_path / "texts", progress=False, log=lambda *a: None)
    assert [e["sentence_id"] for e in manifest["stimuli"]] == ["text1", "text1", "text2", "text2"]
    assert manifest["stimuli"][0]["text"].startswith("Café")
    missing = make_study(small_corpus, "set_ids", sentences='ids = ["nosuch:1"]', per=1)
    assert main(["stimuli", "build", str(missing.path), "--out", str(tmp_path / "ids")]) == 2
    err = capsys.readouterr().err
    assert "set_ids.toml:5: [sentences] ids: 'nosuch:1' not in the corpus's test split" in err
    assert main(["stimuli", "build", str(missing.path), "--out", str(tmp_path / "x"), "--workers", "0"]) == 2


def test_a_robot_set_is_filmed_on_the_simulated_nao(small_corpus, tmp_path, monkeypatch):
    from robot_sim.video import write_robot_video
    from study.stimuli import make_stimulus

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    study = make_study(small_corpus, "set_nao", methods=("manual",), sentences='texts = ["we can hold the whole world"]',
                       extra='[stimuli]\nrenderer = "nao"\n', per=1)
    manifest = build_stimuli(study, tmp_path / "nao", progress=False, log=lambda *a: None)
    [entry] = manifest["stimuli"]
    assert entry["renderer"] == "nao" and entry["video"].endswith("__manual__nao.mp4")
    # the file is the robot video of that stimulus, byte for byte
    stimulus = make_stimulus(entry["text"], "manual", seed=3)
    single = write_robot_video(stimulus.motion, stimulus.speech, tmp_path / "single.mp4")
    assert sha256(single.path) == entry["sha256"]
    # the robot rendered in this process, a build's workers render it too (a fork of this process
    # waited forever on a lock of its OpenGL threads: the workers are started fresh)
    again = build_stimuli(study, tmp_path / "nao_workers", workers=2, progress=False, log=lambda *a: None)
    assert [e["sha256"] for e in again["stimuli"]] == [entry["sha256"]]
    stick = make_study(small_corpus, "set_stick", methods=("manual",), sentences='texts = ["we can hold the whole world"]',
                       per=1)
    other = build_stimuli(stick, tmp_path / "stick", progress=False, log=lambda *a: None)
    assert other["inputs_sha256"] != manifest["inputs_sha256"]  # the robot's model and weights shape a nao set


def test_interrupted_with_workers_what_finished_is_recorded(small_corpus, tmp_path, monkeypatch):
    """Ctrl-C while two workers encode: every video that was finished is in the manifest."""
    import study.stimulus_set as stimulus_set
    import study.stimuli as stimuli

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    study = make_study(small_corpus, "set_workers", methods=("proposed", "manual", "random", "nearest_neighbour"))
    out = tmp_path / "set"
    made = []
    original = stimuli.make_stimulus

    def stop_when_five_are_written(*args, **kwargs):
        if len(made) == 5:
            wait_for(lambda: len(list(out.glob("*.mp4"))) == 5)  # the workers finish what they have
            raise KeyboardInterrupt
        made.append(args[1])
        return original(*args, **kwargs)

    monkeypatch.setattr(stimulus_set, "make_stimulus", stop_when_five_are_written, raising=False)
    monkeypatch.setattr(stimuli, "make_stimulus", stop_when_five_are_written)
    with pytest.raises(KeyboardInterrupt):
        build_stimuli(study, out, workers=2, progress=False, log=lambda *a: None)
    manifest = read_manifest(out)
    assert len(manifest["stimuli"]) == 5 and not manifest["complete"]
    for entry in manifest["stimuli"]:
        assert sha256(out / entry["video"]) == entry["sha256"]


def test_a_failed_video_stops_the_build_and_the_finished_ones_are_kept(small_corpus, tmp_path, monkeypatch):
    """One video fails in a worker: the build says so, keeps what the other workers finished and
    drops what had not begun; a rerun makes the rest."""
    import study.stimulus_set as stimulus_set

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    study = make_study(small_corpus, "set_fail", methods=("proposed", "manual", "random", "nearest_neighbour"))
    out = tmp_path / "set"
    monkeypatch.setattr(stimulus_set, "_encode_one", _encode_or_fail_on_random)
    with pytest.raises(UserError, match="no video for random"):
        build_stimuli(study, out, workers=2, progress=False, log=lambda *a: None)
    manifest = read_manifest(out)
    assert sorted(p.name for p in out.glob("*.mp4")) == sorted(e["video"] for e in manifest["stimuli"])
    assert "random" not in {e["method"] for e in manifest["stimuli"]} and not list(out.glob("*.part"))
    monkeypatch.undo()
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    assert build_stimuli(study, out, workers=2, progress=False, log=lambda *a: None)["complete"]


def _encode_or_fail_on_random(job):  # at module level: a worker process runs it
    if "__random__" in job.path:
        raise UserError("no video for random")
    return encode_one(job)


def test_another_checkpoint_remakes_the_set(small_corpus, tmp_path, monkeypatch):
    import shutil

    from model.seq2seq.generate import DEFAULT_CHECKPOINT

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    shutil.copyfile(DEFAULT_CHECKPOINT, small_corpus.parent / "model.pt")
    study = make_study(small_corpus, "set_model", methods=("proposed",), extra='checkpoint = "model.pt"\n')
    build_stimuli(study, tmp_path / "set", progress=False, log=lambda *a: None)
    lines = []
    build_stimuli(study, tmp_path / "set", progress=False, log=lines.append)
    assert "2 already complete" in lines[0]
    with open(small_corpus.parent / "model.pt", "ab") as f:
        f.write(b"\0")  # another file (still a loadable zip: appended bytes are ignored)
    lines = []
    build_stimuli(study, tmp_path / "set", progress=False, log=lines.append)
    assert "0 already complete, 2 to make" in lines[0]


def test_the_study_default_speaks_with_piper_at_the_corpus_speakers_pace(small_corpus, tmp_path, monkeypatch):
    """A test sentence lasts as long as its speaker took (its ground truth is not sped up, no
    notice), every method of it shares that speech, and text is spoken at the corpus's pace."""
    import warnings

    from render.speech import PACE_TOLERANCE
    from study.stimuli import MethodCache, corpus_pace, make_stimulus

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    study = make_study(small_corpus, "set_voice", methods=("ground_truth", "manual"), sentences="draw = 1", per=1,
                       speech="")
    assert (study.tts, study.pace) == ("piper", "corpus")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "ground truth ... is played 1.5x faster" would fail here
        manifest = build_stimuli(study, tmp_path / "set", progress=False, log=lambda *a: None)
    truth, manual = manifest["stimuli"]
    methods = MethodCache(source=CorpusSource(small_corpus))
    clip = methods.clip(truth["sentence_id"])
    assert abs(truth["duration"] - clip.motion.duration) <= PACE_TOLERANCE * clip.motion.duration
    assert manual["duration"] == truth["duration"] and truth["tts"] == "piper"
    text = "we can hold the whole world in our hands"
    spoken = make_stimulus(text, "manual", methods, tts="piper", pace="corpus").speech
    words_per_second = corpus_pace(methods.corpus)
    assert abs(spoken.duration - 9 / words_per_second) <= PACE_TOLERANCE * 9 / words_per_second
    own = make_stimulus(text, "manual", methods, tts="piper").speech  # the engine's pace: faster than the speakers'
    assert own.duration < 0.8 * spoken.duration
