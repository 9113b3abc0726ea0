"""A lab's own study, through the command line: its recordings (one 16-bit mono WAV with GENEA-style
TSV timings, one 24-bit stereo 44.1 kHz WAV with a Praat TextGrid), its systems given as BVH files
of another skeleton and as a Python function beside the study file, and a method declared as an
entry point from the test folder alone, beside the toolkit's manual method: stimuli, batch,
simulated participants, ingestion and analysis; the systems appear by their labels in the report
and in Figure 6; every stimulus's audio is its recording, sample for sample; a changed recording
remakes its videos and no others."""

import json
import shutil
import subprocess

import numpy as np
import pytest

from baselines.registry import METHOD_REGISTRY
from cli.main import main
from render.recorded import read_audio
from render.speech import synthesize
from render.video import ffmpeg_binary
from study.example import textgrid
from tests_helpers import chromium_driver, chromium_missing
from test_bvh_import import trinity_like, write_file

TEXTS = {"greeting": "Hello everyone, and thank you for coming today.",
         "river": "We walked to the river and counted twenty-one boats."}

FUNCTION_SYSTEM = '''
import numpy as np
from core.types import Motion


def gestures(text, transcript, duration):
    """A system that runs in-process: the right hand rises on each word, at 24 fps."""
    frames = round(duration * 24) + 3
    t = np.arange(frames) / 24
    poses = np.tile(np.array([[0, .5, 0], [0, 0, 0], [-.5, 0, 0], [-.6, -.7, 0], [-.6, -1.3, 0], [.5, 0, 0],
                              [.6, -.7, 0], [.6, -1.3, 0]]), (frames, 1, 1))
    for word in transcript:
        poses[:, 4, 1] += 0.4 * np.exp(-((t - word.start) / 0.15) ** 2)
    return Motion(poses, 24)
'''


@pytest.fixture
def lab(tmp_path, monkeypatch):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    folder = tmp_path / "lab"
    (folder / "speech").mkdir(parents=True)
    (folder / "systems" / "mine").mkdir(parents=True)
    for k, (name, text) in enumerate(TEXTS.items()):
        spoken = synthesize(text, engine="espeak")
        wav = folder / "speech" / f"{name}.wav"
        if k == 0:  # 16-bit mono, as synthesised, with a GENEA-style TSV
            shutil.copy(spoken.wav_path, wav)
            (folder / "speech" / f"{name}.tsv").write_text(
                "".join(f"{w.start:.3f}\t{w.end:.3f}\t{w.text}\n" for w in spoken.transcript))
        else:  # 24-bit stereo at 44.1 kHz, with a TextGrid
            subprocess.run([ffmpeg_binary(), "-v", "error", "-i", str(spoken.wav_path), "-ar", "44100", "-ac", "2",
                            "-c:a", "pcm_s24le", str(wav)], check=True)
            (folder / "speech" / f"{name}.TextGrid").write_text(textgrid(spoken.transcript, spoken.duration))
        root, *_ = trinity_like()  # another skeleton than the toolkit's: Y-up, centimetres, ZXY, fingers
        write_file(folder / "systems" / "mine" / f"{name}.bvh", root, np.random.default_rng(k), amplitude=8.0,
                   frames=round((spoken.duration + 0.4) * 30))
    (folder / "fnsystem.py").write_text(FUNCTION_SYSTEM)
    (folder / "study.toml").write_text('''[study]
name = "our lab"
seed = 2
sentences_per_participant = 2
[sentences]
recordings = "speech/*.wav"
[methods]
names = ["manual", "waving"]
[[systems]]
name = "mine"
label = "Our system"
colour = "#CC79A7"
motion = "systems/mine/{sentence}.bvh"
[[systems]]
name = "fn"
label = "Their function"
function = "fnsystem:gestures"
[stimuli]
size = "320x240"
''')
    plugins = tmp_path / "plugins"  # an installed package declaring a method (as pip writes its dist-info)
    info = plugins / "toy_methods-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-methods\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[gesture_study.methods]\nwaving = toy_seams.seams:Waving\n")
    monkeypatch.syspath_prepend(str(plugins))
    yield folder
    METHOD_REGISTRY.unregister("waving")


def decoded(video, channels: int, width: int) -> np.ndarray:
    """A video's audio samples as integers of the recording's width."""
    raw = subprocess.run([ffmpeg_binary(), "-v", "error", "-i", str(video), "-vn", "-f",
                          "s16le" if width == 2 else "s32le", "-"], capture_output=True, check=True).stdout
    samples = np.frombuffer(raw, "<i2" if width == 2 else "<i4").astype(np.int64).reshape(-1, channels)
    return samples >> 8 if width == 3 else samples


def test_a_labs_own_systems_recordings_and_an_installed_method_run_end_to_end(lab, monkeypatch, capsys):
    import analysis.report

    study = lab / "study.toml"
    assert main(["study", "check", str(study)]) == 0
    said = capsys.readouterr().out
    assert "2 recordings" in said and "mine (Our system), fn (Their function)" in said and "waving (Waving)" in said
    stimuli = lab / "stimuli"
    assert main(["stimuli", "build", str(study), "--out", str(stimuli)]) == 0
    manifest = json.loads((stimuli / "manifest.json").read_text())
    assert manifest["complete"] and len(manifest["stimuli"]) == 2 * 4
    for entry in manifest["stimuli"]:
        samples, _, width = read_audio(lab / "speech" / entry["audio"])
        assert np.array_equal(decoded(stimuli / entry["video"], samples.shape[1], width), samples), entry["video"]
        assert entry["inputs"]["audio"] and entry["inputs"]["words"]
    mine = [e for e in manifest["stimuli"] if e["method"] == "mine"]
    assert all(0.35 < e["trimmed_s"] < 0.45 and e["inputs"]["motion"] for e in mine)  # 0.4 s more than the speech
    assert all(e["inputs"]["function"] for e in manifest["stimuli"] if e["method"] == "fn")

    batch = lab / "batch"
    assert main(["batch", "build", str(study), "--stimuli", str(stimuli), "--participants", "16", "--base-url",
                 "https://example.org/s", "--out", str(batch)]) == 0
    assert main(["simulate", str(batch), "--out", str(lab / "results.csv"), "--effects", "mine=1.0"]) == 0
    assert main(["responses", "ingest", str(lab / "results.csv"), "--batch", str(batch), "--out",
                 str(lab / "responses")]) == 0
    names = json.loads((lab / "responses" / "study.json").read_text())
    assert names["methods"] == ["manual", "waving", "mine", "fn"]
    assert names["method_labels"] == {"manual": "Manual", "waving": "Waving", "mine": "Our system",
                                      "fn": "Their function"}
    assert names["method_colours"]["mine"] == "#CC79A7" and names["method_colours"]["waving"] == "#56B4E9"

    figures = []
    original = analysis.report.figure6
    monkeypatch.setattr(analysis.report, "figure6", lambda *a, **k: figures.append(original(*a, **k)) or figures[-1])
    assert main(["analyze", str(lab / "responses" / "responses.csv"), "--out", str(lab / "analysis")]) == 0
    report = (lab / "analysis" / "report.md").read_text()
    assert all(label in report for label in ("Manual", "Waving", "Our system", "Their function"))
    legend = [t.get_text() for t in figures[0].legends[0].get_texts()] if figures[0].legends else \
        [t.get_text() for ax in figures[0].axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert legend == ["Manual", "Waving", "Our system", "Their function"]


def test_a_changed_recording_remakes_its_videos_and_no_others(lab, capsys):
    study = lab / "study.toml"
    stimuli = lab / "stimuli"
    assert main(["stimuli", "build", str(study), "--out", str(stimuli)]) == 0
    before = {e["video"]: e["sha256"] for e in json.loads((stimuli / "manifest.json").read_text())["stimuli"]}
    wav = lab / "speech" / "greeting.wav"
    samples, rate, width = read_audio(wav)
    from render.recorded import _write_wav

    _write_wav(wav, (samples * 0.5).astype(np.int32), rate, width)  # the same words, quieter
    capsys.readouterr()
    assert main(["stimuli", "build", str(study), "--out", str(stimuli)]) == 0
    assert "4 already complete, 4 to make" in capsys.readouterr().out
    after = {e["video"]: e["sha256"] for e in json.loads((stimuli / "manifest.json").read_text())["stimuli"]}
    changed = {video for video in before if before[video] != after[video]}
    assert changed == {v for v in before if v.startswith("greeting__")}


def test_a_missing_or_short_motion_file_stops_the_build_before_any_video(lab, capsys):
    study, stimuli = lab / "study.toml", lab / "stimuli"
    motion = lab / "systems" / "mine" / "river.bvh"
    text = motion.read_text()
    motion.unlink()
    for command in (["study", "check", str(study)], ["stimuli", "build", str(study), "--out", str(stimuli)]):
        capsys.readouterr()
        assert main(command) == 2
        error = "\n".join(line for line in capsys.readouterr().err.splitlines() if "gesture-study:" in line)
        assert error.count("\n") == 0 and "system 'mine': no motion file for sentence 'river'" in error
        assert str(motion) in error
    assert not list(stimuli.glob("*.mp4*"))  # nothing made, nothing half-written
    head, frames = text.split("MOTION\n")
    lines = frames.splitlines()
    motion.write_text(f"{head}MOTION\nFrames: 12\n{lines[1]}\n" + "\n".join(lines[2:14]) + "\n")  # 0.4 s
    assert main(["stimuli", "build", str(study), "--out", str(stimuli)]) == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"{motion}: the motion lasts 0.40 s, the speech" in error and "must cover its speech" in error
    assert not list(stimuli.glob("*.mp4*"))


def genea_take(data, take: str, words, seed: int = 9):
    """A GENEA folder's take: 12 s of sound (returned), its words (TSV), its people's motion (BVH of
    GENEA 2022-2023's skeleton at 30 fps)."""
    from test_recorded_speech import tone, write

    for kind in ("wav", "tsv", "bvh"):
        (data / kind).mkdir(parents=True, exist_ok=True)
    samples = tone(12.0, channels=1, rate=44100, seed=seed)
    write(data / "wav" / f"{take}.wav", samples, 44100)
    (data / "tsv" / f"{take}.tsv").write_text("".join(f"{a:.2f}\t{b:.2f}\t{w}\n" for w, a, b in words))
    genea_bvh(data / "bvh" / f"{take}.bvh", 1)
    return samples


def genea_bvh(path, seed: int) -> None:
    from test_bvh_import import genea_like

    path.parent.mkdir(parents=True, exist_ok=True)
    root, *_ = genea_like()
    write_file(path, root, np.random.default_rng(seed), amplitude=6.0, frames=12 * 30)


def test_genea_takes_as_segments_with_ground_truth_and_a_submission_cut_to_the_same_span(tmp_path, monkeypatch):
    """GENEA's layout (wav/, tsv/, bvh/ of long takes): each segment's speech is the take's span of
    samples, its words those inside it, its ground truth the take's own BVH over the span, and a
    submitted system's full-take BVH is cut to the same span."""
    from core.bvh import read_bvh
    from core.types import Transcript
    from study.sentences import study_sentences
    from study.stimuli import MethodCache, make_stimulus
    from study.study_file import load_study

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    data = tmp_path / "genea" / "tst"
    take = "tst_2023_v0_002_main-agent"
    samples = genea_take(data, take, [(f"word{k}", 0.3 + 0.8 * k, 0.9 + 0.8 * k) for k in range(14)])
    genea_bvh(tmp_path / "submissions" / "SA" / f"{take}.bvh", 2)
    study_file = tmp_path / "study.toml"
    study_file.write_text(f'''[study]
sentences_per_participant = 2
[sentences]
genea = "genea/tst"
segments = ["{take}@2.5-8.5", "{take}@4-11"]
[methods]
names = ["ground_truth"]
[[systems]]
name = "SA"
motion = "submissions/SA/{{take}}.bvh"
''')
    study = load_study(study_file)
    assert study.methods == ("ground_truth", "SA") and study.reference == "SA"
    sentences = study_sentences(study)
    assert [s.id for s in sentences] == [f"{take}@2.5-8.5", f"{take}@4-11"]
    assert sentences[0].text == "word3 word4 word5 word6 word7 word8 word9 word10"  # spoken (at least partly) in 2.5-8.5 s
    methods = MethodCache(systems=study.systems, sentences=sentences)
    for sentence, folder in ((sentences[0], data / "bvh"), (sentences[1], tmp_path / "submissions" / "SA")):
        for method in ("ground_truth", "SA"):
            stimulus = make_stimulus(sentence.text, method, methods, sentence=sentence.id)
            back, rate, _ = read_audio(stimulus.speech.wav_path)
            np.testing.assert_array_equal(back, samples[round(sentence.start * rate):round(sentence.end * rate)])
            assert isinstance(stimulus.speech.transcript, Transcript) and stimulus.speech.transcript.words[0].start >= 0
        whole = read_bvh(folder / f"{take}.bvh")  # at 30 fps: the span's frames, then at 12 fps
        own = make_stimulus(sentence.text, "ground_truth" if folder.name == "bvh" else "SA", methods,
                            sentence=sentence.id).motion
        expected = whole.poses[round(sentence.start * 30):round(sentence.end * 30)]
        from core.types import Motion

        np.testing.assert_allclose(own.poses, Motion(expected, 30).resample(12).poses[:len(own)], atol=1e-5)
        assert len(own) == round((sentence.end - sentence.start) * 12)


def test_evaluate_a_genea_study_judges_its_systems_against_the_takes_ground_truth(tmp_path, monkeypatch, capsys):
    """`evaluate --study`: on the study's segments, a submission that is the take's own BVH scores as
    ground truth does, another submission does not."""
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    take = "tst_2023_v0_001_main-agent"
    data = tmp_path / "genea"
    genea_take(data, take, [(f"w{k}", 0.4 + k, 0.9 + k) for k in range(11)], seed=4)
    (tmp_path / "copy").mkdir()
    shutil.copy(data / "bvh" / f"{take}.bvh", tmp_path / "copy" / f"{take}.bvh")
    genea_bvh(tmp_path / "other" / f"{take}.bvh", 2)
    (tmp_path / "study.toml").write_text(f'''[sentences]
genea = "genea"
segments = ["{take}@0.2-5.8", "{take}@5.5-11.5"]
[methods]
names = ["ground_truth"]
[[systems]]
name = "copy"
motion = "copy/{{take}}.bvh"
[[systems]]
name = "other"
motion = "other/{{take}}.bvh"
''')
    assert main(["evaluate", "--study", str(tmp_path / "study.toml"), "--bootstrap", "50", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    rows = result["rows"]
    assert set(rows) >= {"ground_truth", "copy", "other"} and result["settings"]["clips"] == 2
    assert rows["copy"]["mae"] < 1e-5 and abs(rows["copy"]["fgd"]) < 1e-4
    assert rows["other"]["mae"] > 0.05 and rows["other"]["fgd"] > 10 * max(abs(rows["copy"]["fgd"]), 1e-6)
    assert result["settings"]["reference"] == "copy" and result["settings"]["labels"]["other"] == "other"
    assert main(["evaluate", "--study", str(tmp_path / "study.toml"), "--also", "x=y"]) == 2
    assert "leave out --also" in capsys.readouterr().err
    study = tmp_path / "study.toml"
    study.write_text(study.read_text().replace(f'"{take}@5.5-11.5"', f'"{take}@0.2-5.8"'))
    assert main(["study", "check", str(study)]) == 2
    assert f"'{take}@0.2-5.8' is listed twice; list each once" in capsys.readouterr().err


def _drop_a_value(path):
    lines = path.read_text().splitlines()
    at = lines.index("MOTION") + 5  # the third frame
    lines[at] = " ".join(lines[at].split()[:-1])
    path.write_text("\n".join(lines) + "\n")
    return f"{path}:{at + 1}: frame 3 has"


def _a_nan(path):
    lines = path.read_text().splitlines()
    at = lines.index("MOTION") + 4
    values = lines[at].split()
    lines[at] = " ".join([*values[:7], "nan", *values[8:]])
    path.write_text("\n".join(lines) + "\n")
    return f"{path}:{at + 1}: frame 2 has a value that is not a finite number (nan)"


def _renamed_joint(path):
    path.write_text(path.read_text().replace("RightForeArm", "RightLowerArm"))
    return f"{path}: no built-in map fits all its joint names; the nearest (biped) lacks: right_elbow (RightForeArm); " \
        "the file's joints are Hips, "


def _no_word_tier(path):
    path.write_text(path.read_text().replace('name = "words"', 'name = "syllables"'))
    return f"{path}: no word tier (a tier named \"words\"); its tiers are syllables"


def _late_timing(path):
    path.write_text(path.read_text() + "2.5\t99.0\tlater\n")
    return f"{path}:"


def _not_audio(path):
    path.write_text("RIFF? no: the notes of a session, saved under the wrong name")
    return f"{path}: not an audio file"


@pytest.mark.parametrize("where,spoil", [("systems/mine/river.bvh", _drop_a_value), ("systems/mine/river.bvh", _a_nan),
                                         ("systems/mine/river.bvh", _renamed_joint),
                                         ("speech/river.TextGrid", _no_word_tier),
                                         ("speech/greeting.tsv", _late_timing), ("speech/greeting.wav", _not_audio)],
                         ids=["bvh channel count", "bvh nan", "map lacks a joint", "textgrid without words",
                              "timing past the end", "not audio"])
def test_each_bad_file_is_one_line_naming_it_before_any_video(lab, capsys, where, spoil):
    said = spoil(lab / where)
    capsys.readouterr()
    assert main(["stimuli", "build", str(lab / "study.toml"), "--out", str(lab / "stimuli")]) == 2
    error = [line for line in capsys.readouterr().err.splitlines() if line.startswith("gesture-study:")]
    assert len(error) == 1 and error[0].startswith("gesture-study: error: ") and said in error[0], error
    assert not list((lab / "stimuli").glob("*.mp4*"))


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_chromium_plays_a_recordings_flac_track_to_its_end(lab):
    """A stimulus carrying a 24-bit stereo recording as FLAC plays in a real browser, its sound
    decoded, to its `ended` event: participants hear it."""
    assert main(["stimuli", "build", str(lab / "study.toml"), "--out", str(lab / "stimuli")]) == 0
    video = next((lab / "stimuli").glob("river__manual__*.mp4"))
    page = lab / "stimuli" / "play.html"
    page.write_text(f'<video id="v" src="{video.name}" autoplay playsinline></video>')
    driver = chromium_driver()
    try:
        driver.get(page.as_uri())
        state = driver.execute_async_script("""
            const done = arguments[0], v = document.getElementById('v');
            const report = () => done({ended: v.ended, error: v.error && v.error.code, audio: v.webkitAudioDecodedByteCount,
                                       duration: v.duration});
            v.addEventListener('ended', report);
            v.addEventListener('error', report);
            v.play().catch(report);""")
    finally:
        driver.quit()
    assert state["error"] is None and state["ended"], state
    assert state["audio"] > 0 and state["duration"] > 2


def _edit(lab, old, new):
    study = lab / "study.toml"
    assert old in study.read_text()
    study.write_text(study.read_text().replace(old, new))


@pytest.mark.parametrize("change,said", [
    (("motion = \"systems/mine/{sentence}.bvh\"", "motion = \"systems/mine/{sentence}_{speaker}.bvh\""),
     "[[systems]] number 1 (mine): motion: {speaker} in"),
    (("motion = \"systems/mine/{sentence}.bvh\"", "motion = \"systems/mine/{sentence}{}.bvh\""),
     "[[systems]] number 1 (mine): motion: {} in"),
    (("colour = \"#CC79A7\"", "colour = \"#CC79A7\"\nnose_tip = 1e9"), "nose_tip = 1000000000.0; the nose's share"),
    (("colour = \"#CC79A7\"", "colour = \"#CC79A7\"\nnose_tip = -3.0"), "nose_tip = -3.0; the nose's share"),
    (("colour = \"#CC79A7\"", "colour = \"#CC79A7\"\nup = \"w\""), "(mine): up = 'w'; name the files' up axis"),
    (("sentences_per_participant = 2", "sentences_per_participant = 3"), "sentences_per_participant: must be 1 to 2"),
    (("motion = \"systems/mine/{sentence}.bvh\"", "motion = \"{sentence}/../../elsewhere/{sentence}.bvh\""),
     "leaves the study's folder"),
    (("function = \"fnsystem:gestures\"", "function = \"fnsystem:nothing\""), "fnsystem has no function 'nothing'"),
], ids=["unknown placeholder", "empty placeholder", "nose_tip too far", "nose_tip negative", "up axis",
        "more sentences per person than recordings", "a pattern leaving the folder", "no such function"])
def test_study_check_says_each_mistake_in_one_line(lab, capsys, change, said):
    for name in TEXTS:  # folders the escaping pattern climbs out of
        (lab / name).mkdir()
    _edit(lab, *change)
    assert main(["study", "check", str(lab / "study.toml")]) == 2
    error = [line for line in capsys.readouterr().err.splitlines() if line.startswith("gesture-study:")]
    assert len(error) == 1 and said in error[0], error


def test_study_check_reads_the_files_themselves_and_a_byte_order_mark_is_no_fault(lab, capsys):
    study = lab / "study.toml"
    study.write_bytes(b"\xef\xbb\xbf" + study.read_bytes())  # as some editors save it
    bvh = lab / "systems" / "mine" / "river.bvh"
    bvh.write_bytes(b"\xef\xbb\xbf" + bvh.read_bytes())
    assert main(["study", "check", str(study)]) == 0
    assert "every system's motion, read and fitted to its speech (2 sentences)" in capsys.readouterr().out
    tsv = lab / "speech" / "greeting.tsv"
    tsv.write_text(tsv.read_text() + "2.5\t99.0\tlater\n")  # found by reading the words against the audio
    assert main(["study", "check", str(study)]) == 2
    error = capsys.readouterr().err
    assert f"{tsv}:" in error and "after the audio's end" in error


def test_more_bad_files_each_one_line(lab, capsys):
    def error_of(command):
        capsys.readouterr()
        assert main(command) == 2
        lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("gesture-study:")]
        assert len(lines) == 1, lines
        return lines[0]

    check = ["study", "check", str(lab / "study.toml")]
    bvh = lab / "systems" / "mine" / "river.bvh"
    text = bvh.read_text()
    lines = text.splitlines()
    at = lines.index("MOTION") + 4
    lines[at] = " ".join(["1e300", *lines[at].split()[1:]])
    bvh.write_text("\n".join(lines) + "\n")
    assert f"{bvh}:{at + 1}: frame 2 has 1e300, beyond any angle or position" in error_of(check)
    bvh.write_text(text)
    (lab / "speech" / "greeting.json").write_text("[]")
    assert "two word-timing files beside it (greeting.tsv, greeting.json); keep one" in error_of(check)
    (lab / "speech" / "greeting.json").unlink()
    (lab / "speech" / "river.TextGrid").unlink()
    (lab / "speech" / "river.txt").write_bytes("Wir zählten Boote".encode("latin-1"))
    assert "river.txt: not UTF-8 text; save it as UTF-8" in error_of(check)
    (lab / "speech" / "river.txt").unlink()
    (lab / "speech" / "river.tsv").mkdir()
    assert "river.tsv is a folder; the words of river.wav go in a file" in error_of(check)
    (lab / "speech" / "river.tsv").rmdir()
    (lab / "speech" / "river.tsv").write_text("0.1\t0.5\twe\n")
    (lab / "fnsystem.py").write_text(FUNCTION_SYSTEM.replace("return Motion(poses, 24)", "return Motion(poses * 1e30, 24)"))
    assert "far outside body coordinates (neck at the origin, shoulder width 1" in error_of(check)
    (lab / "fnsystem.py").write_text(FUNCTION_SYSTEM.replace("frames = round", "raise SystemExit(3)\n    frames = round"))
    assert "failed for" in error_of(check) and "SystemExit: 3" in error_of(check)
