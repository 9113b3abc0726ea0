import math
import os
import subprocess
import wave

import imageio_ffmpeg
import numpy as np
import pytest

from core import Motion, UserError
from render.speech import synthesize
from render.stick import BACKGROUND, StickPainter, StickStyle, draw_frame, rgb_to_ycbcr, to_pixels
from render.video import write_video
from cli.main import main
from tests_helpers import colour_share, wait_for

RED = (214, 39, 40)


def decode(path):
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in reader]
    info = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(path), "-map", "0:a", "-f", "null", "-"],
                          capture_output=True, text=True).stderr
    return meta, frames, info


def still_with_right_wrist_at(x, y, n=24):
    poses = np.zeros((n, 8, 2), np.float32)
    poses[:, 0], poses[:, 2], poses[:, 5] = [0, 0.5], [-0.5, 0], [0.5, 0]
    poses[:, 3], poses[:, 6], poses[:, 7] = [-0.7, -0.6], [0.7, -0.6], [0.6, -1.2]
    poses[:, 4] = [x, y]
    return Motion(poses, 12.0)


def test_video_has_the_speech_length_fps_and_audio(tmp_path):
    speech = synthesize("we can hold the whole world", cache=tmp_path / "tts")
    motion = still_with_right_wrist_at(-0.6, -1.2, n=10)
    path = write_video(motion, speech, tmp_path / "v.mp4", fps=30)
    meta, frames, info = decode(path)
    assert meta["fps"] == 30 and meta["size"] == (640, 480) and meta["codec"] == "h264"
    assert len(frames) == math.ceil(speech.duration * 30)  # the last frame stays until the speech ends
    assert "Audio: aac" in info and meta["audio_codec"] == "aac"
    assert abs(meta["duration"] - speech.duration) < 0.1
    assert not list(tmp_path.glob("*.part*"))


@pytest.mark.parametrize("text", ["peace", "we can hold the whole world"])
def test_the_whole_speech_is_in_the_video(text, tmp_path):
    """The last sound of the speech (the end of "peace") is in the file, sample for sample."""
    speech = synthesize(text, cache=tmp_path / "tts")
    with wave.open(str(speech.wav_path)) as w:
        spoken = np.frombuffer(w.readframes(w.getnframes()), np.int16).astype(float)
    path = write_video(still_with_right_wrist_at(-0.6, -1.2, n=10), speech, tmp_path / "v.mp4", fps=30)
    heard = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), "-map", "0:a", "-f",
                            "s16le", "-ac", "1", "-ar", str(speech.sample_rate), "-"], capture_output=True, check=True)
    heard = np.frombuffer(heard.stdout, np.int16).astype(float)
    assert len(heard) >= len(spoken)
    last_sound = np.nonzero(np.abs(spoken) > 300)[0][-1]
    assert np.nonzero(np.abs(heard) > 300)[0][-1] >= last_sound - speech.sample_rate // 500  # within 2 ms
    tail = slice(last_sound - speech.sample_rate // 20, last_sound)  # its last 50 ms, as spoken
    assert np.corrcoef(spoken[tail], heard[tail])[0, 1] > 0.9
    meta, frames, _ = decode(path)
    assert len(frames) / 30 >= speech.duration  # and the picture lasts as long


def test_the_figure_is_where_the_motion_says(tmp_path):
    style = StickStyle()
    for x, y in ((-1.2, 0.4), (-0.3, -1.0)):  # wrist raised out to the side, then low in front
        frame = draw_frame(to_pixels(still_with_right_wrist_at(x, y).poses, style)[0], style)
        px, py = to_pixels(np.array([[x, y]]), style)[0].round().astype(int)
        patch = frame[py - 3 : py + 4, px - 3 : px + 4]
        assert colour_share(patch, RED) > 0.3, (x, y)
    # In a video, the raised wrist's region turns red only while the wrist is there.
    poses = still_with_right_wrist_at(-0.3, -1.0, n=24).poses
    poses[12:, 4] = [-1.2, 0.4]
    _, frames, _ = decode(write_video(Motion(poses, 12.0), None, tmp_path / "m.mp4", fps=12))
    px, py = to_pixels(np.array([[-1.2, 0.4]]), style)[0].round().astype(int)
    red = [colour_share(f[py - 3 : py + 4, px - 3 : px + 4], RED, tolerance=60) for f in frames]
    assert max(red[:10]) < 0.05 and min(red[14:]) > 0.3


def ffmpeg_yuv420p(rgb_frame: np.ndarray) -> np.ndarray:
    """ffmpeg's own rgb24 -> yuv420p conversion of one frame, as its planes' bytes."""
    height, width = rgb_frame.shape[:2]
    return np.frombuffer(subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
         "-i", "pipe:", "-f", "rawvideo", "-pix_fmt", "yuv420p", "pipe:"],
        input=rgb_frame.tobytes(), capture_output=True, check=True).stdout, np.uint8)


def test_colour_conversion_agrees_with_ffmpeg():
    for rgb in [(255, 255, 255), (0, 0, 0), BACKGROUND, RED, (31, 119, 180), (90, 90, 90)]:
        flat = np.empty((16, 16, 3), np.uint8)
        flat[:] = rgb
        planes = ffmpeg_yuv420p(flat)
        y, cb, cr = planes[0], planes[256], planes[256 + 64]
        assert np.abs(np.array(rgb_to_ycbcr(rgb)) - [y, cb, cr]).max() <= 1, rgb
    assert rgb_to_ycbcr((255, 255, 255)) == (235, 128, 128) and rgb_to_ycbcr((0, 0, 0)) == (16, 128, 128)


def test_yuv420p_frames_are_the_rgb_frames_in_the_encoders_format():
    style = StickStyle()
    pixels = to_pixels(still_with_right_wrist_at(-1.1, 0.3).poses, style)[0]
    rgb = np.frombuffer(StickPainter(style).paint(pixels), np.uint8).reshape(480, 640, 3)
    ours = np.frombuffer(StickPainter(style, "yuv420p").paint(pixels), np.uint8)
    reference = ffmpeg_yuv420p(rgb)
    assert ours.shape == reference.shape == (640 * 480 * 3 // 2,)
    # Luma is drawn at full size: the same as ffmpeg's, figure included.
    luma = ours[: 640 * 480].astype(int)
    assert np.mean(np.abs(luma - reference[: 640 * 480]) <= 1) > 0.999
    assert np.sum(luma != rgb_to_ycbcr(BACKGROUND)[0]) > 5000  # the figure is drawn
    # Chroma at half size: ffmpeg averages 2x2 blocks, the painter draws each plane at its scale.
    chroma = np.abs(ours[640 * 480 :].astype(int) - reference[640 * 480 :])
    assert np.mean(chroma <= 4) > 0.98
    with pytest.raises(ValueError, match="even frame size"):
        StickPainter(StickStyle(size=(641, 480)), "yuv420p")


def test_stick_figures_are_antialiased_like_a_supersampled_reference():
    """The painted frame is close to the same figure painted 4x larger and averaged down (what an
    ideal anti-aliased edge looks like), and its edges take intermediate colours."""
    from PIL import Image

    pose = still_with_right_wrist_at(-1.1, 0.3).poses[0]
    small, big = StickStyle(), StickStyle(size=(2560, 1920))
    frame = draw_frame(to_pixels(pose[None], small)[0], small).astype(float)
    reference = np.asarray(Image.fromarray(draw_frame(to_pixels(pose[None], big)[0], big)).reduce(4), dtype=float)
    edge = np.abs(reference - np.array(BACKGROUND)).max(-1)
    edge = (edge > 20) & (np.abs(reference - RED).max(-1) > 20) & (np.abs(reference - (31, 119, 180)).max(-1) > 20)
    assert edge.sum() > 300  # the outline's pixels, partly covered in the reference
    assert np.abs(frame - reference).max(-1)[edge].mean() < 8  # 1.3 here; Pillow's jagged lines: 28
    hard = draw_frame(to_pixels(pose[None], small)[0], small)
    shades = {tuple(c) for c in hard.reshape(-1, 3)}
    assert len(shades) > 50  # not four flat colours


def test_the_background_keeps_no_trace_of_where_the_limbs_were(tmp_path):
    """Ghosting, measured against the painted frames: a moving figure's old strokes fade from the
    background to within 3/255 (x264's default CRF 23 left 6-14, bench/bench_video.py)."""
    from render.stick import render_frames
    from render.video import fit_to_speech, ghosting

    t = np.arange(72) / 12
    poses = still_with_right_wrist_at(-0.6, -1.2, n=72).poses.copy()
    poses[:, 4] += 0.8 * np.stack([np.sin(2.3 * t), np.cos(1.7 * t)], 1)
    poses[:, 7] += 0.7 * np.stack([np.cos(1.9 * t), np.sin(2.1 * t)], 1)
    motion = Motion(poses, 12.0)
    path = write_video(motion, None, tmp_path / "moving.mp4")
    painted = list(render_frames(fit_to_speech(motion, None, 30)[0], StickStyle(), "", "yuv420p"))
    assert ghosting(path, painted, (640, 480)) <= 3
    from render.video import encode_frames

    worse = encode_frames(iter(painted), (640, 480), 30, None, tmp_path / "crf23.mp4", "yuv420p", "ultrafast", 23)
    assert ghosting(worse, painted, (640, 480)) > 3  # the measure sees the ghosting it exists to find


def test_video_errors(tmp_path, monkeypatch):
    motion = still_with_right_wrist_at(0, -1)
    with pytest.raises(UserError, match="cannot write into /proc"):
        write_video(motion, None, "/proc/v.mp4")
    made = write_video(motion, None, tmp_path / "missing" / "v.mp4")  # missing folders are made
    assert made.stat().st_size > 0 and [p.name for p in made.parent.iterdir()] == ["v.mp4"]
    import imageio_ffmpeg as module

    monkeypatch.setattr(module, "get_ffmpeg_exe", lambda: str(tmp_path / "no-ffmpeg"))
    with pytest.raises(UserError, match="ffmpeg binary .* is missing"):
        write_video(motion, None, tmp_path / "v.mp4")


def test_generate_video_end_to_end(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    video = tmp_path / "out.mp4"
    assert main(["generate", "you can hold the whole world", "--method", "manual", "--video", str(video)]) == 0
    meta, frames, info = decode(video)
    assert len(frames) > 30 and "Audio: aac" in info
    assert main(["generate", "   ", "--video", str(video)]) == 2
    assert "the text has no words" in capsys.readouterr().err
    assert main(["generate", "hello"]) == 2
    assert "say where to write" in capsys.readouterr().err


@pytest.mark.parametrize("robot", [False, True])
def test_a_high_definition_video_is_drawn_at_its_size(robot, tmp_path, monkeypatch, capsys):
    """--size 1280x720: the figure at that size, as large against the height as at 640x480 (the
    NAO's whole body in frame, the stick figure's shoulders a third of the height)."""
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    video = tmp_path / "hd.mp4"
    args = ["generate", "hold the world", "--method", "manual", "--video", str(video), "--size", "1280x720"]
    assert main(args + (["--robot"] if robot else [])) == 0
    meta, frames, _ = decode(video)
    assert meta["size"] == (1280, 720)
    first = frames[0].astype(int)
    drawn = np.abs(first - first[3, 3]).max(-1) > 30  # not the background
    rows = np.nonzero(drawn.any(axis=1))[0]
    assert 0.3 * 720 < rows.max() - rows.min() < 0.98 * 720
    with pytest.raises(SystemExit) as stop:  # argparse's own error: exit 2, the fix on its last line
        main(["generate", "hold", "--video", str(video), "--size", "1281x720"])
    assert stop.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].endswith(
        "argument --size: '1281x720': width and height must be even, 160 to 3840 pixels (such as 1280x720)")


def test_compare_shows_every_method_with_one_audio_track(tmp_path, monkeypatch, small_corpus, capsys):
    from model.corpus.ted import sentence_ids
    from model.corpus.ted import load_corpus

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    sentence = sentence_ids(load_corpus(small_corpus))[0]
    video = tmp_path / "grid.mp4"
    assert main(["compare", "we can hold the whole world", "--video", str(video), "--corpus", str(small_corpus),
                 "--sentence", sentence]) == 0
    assert "ground_truth, proposed, nearest_neighbour, random, manual" in capsys.readouterr().out
    meta, frames, info = decode(video)
    assert meta["size"] == (960, 480) and "Audio: aac" in info
    # Five panels drawn: red (right arm) appears in each of the five filled cells, the sixth is empty.
    frame = frames[len(frames) // 2]
    cells = [frame[r * 240 : (r + 1) * 240, c * 320 : (c + 1) * 320] for r in range(2) for c in range(3)]
    assert all(colour_share(cell, RED, tolerance=60) > 0.002 for cell in cells[:5])
    assert colour_share(cells[5], RED, tolerance=60) == 0


@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_an_interrupted_video_never_looks_finished(how, tmp_path):
    """Stopped while encoding: SIGTERM unwinds and removes the temporary file; kill -9 leaves
    only NAME.mp4.XXXXXXXX.part, which no glob for *.mp4 takes for a stimulus."""
    import signal
    import subprocess
    import sys

    env = {**os.environ, "GESTURE_STUDY_CACHE": str(tmp_path / "cache")}
    text = " ".join(["we can hold the whole world in our hands and never give up on big ideas"] * 12)
    video = tmp_path / "long.mp4"
    process = subprocess.Popen([sys.executable, "-m", "cli.main", "generate", text, "--method", "manual", "--video",
                                str(video)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for(lambda: list(tmp_path.glob("long.mp4.*.part")) or process.poll() is not None, "the video begun")
    [part] = tmp_path.glob("long.mp4.*.part")
    assert process.poll() is None, "finished before it could be stopped"
    process.send_signal(getattr(signal, how))
    _, err = process.communicate(timeout=30)
    assert not video.exists() and not list(tmp_path.glob("*.mp4"))
    if how == "SIGTERM":
        assert process.returncode == 130 and b"interrupted" in err and not part.exists()
