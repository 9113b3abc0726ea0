"""Every output path mistake is one line with exit 2, found before the work, with nothing written."""

import os
import time

import pytest

from cli.main import main


@pytest.fixture
def places(tmp_path):
    a_file = tmp_path / "a_file.txt"
    a_file.write_text("x")
    folder = tmp_path / "folder"
    folder.mkdir()
    return {"file": a_file, "folder": folder, "root": tmp_path}


def bad_outputs(places):
    """(argv, what the message must say) for each kind of mistake and each command that writes."""
    f, d = places["file"], places["folder"]
    text = ["generate", "we can hold the whole world", "--method", "manual"]
    return [
        (text + ["--video", str(d)], "is a folder; give a file name"),
        (text + ["--video", "/proc/v.mp4"], "cannot write into /proc"),
        (text + ["--video", "/sys/v.mp4"], "cannot write into /sys"),
        (text + ["--video", str(f / "v.mp4")], "a_file.txt is a file, not a folder"),
        (text + ["--video", str(d / "v.avi")], "must be a .mp4 file (e.g. v.mp4)"),
        (text + ["--out", str(d / "m.txt")], "must be a .npz, .json or .bvh file"),
        (text + ["--out", str(d)], "is a folder; give a file name"),
        (text + ["--out", "/proc/m.npz"], "cannot write into /proc"),
        (["compare", "hello world", "--video", str(d)], "is a folder; give a file name"),
        (["compare", "hello world", "--video", str(d / "grid.mov")], "must be a .mp4 file"),
        (["train", "--out", "/proc/x.pt"], "cannot write into /proc"),
        (["train", "--out", str(d)], "is a folder; give a file name"),
        (["train", "--out", str(f / "x.pt")], "is a file, not a folder"),
        (["figure", "pca", "--out", str(d)], "is a folder; give a prefix"),
        (["figure", "pca", "--out", "/sys/fig3"], "cannot write into /sys"),
        (["figure", "attention", "hello world", "--out", str(f / "fig5")], "is a file, not a folder"),
        (["corpus", "make", "--out", str(f)], "is a file; give a folder"),
        (["corpus", "make", "--out", "/proc/corpus"], "cannot write into /proc"),
        (["demo", "--out", str(f)], "is a file; give a folder"),
        (["demo", "--out", "/sys/demo"], "cannot write into /sys"),
        (["analyze", "responses.csv", "--out", str(f)], "is a file; give a folder"),
        (["analyze", "responses.csv", "--out", "/proc/missing/analysis"], "cannot write into /proc"),
    ]


def test_output_mistakes_are_one_line_before_the_work(places, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(places["folder"])
    before = sorted(os.listdir(places["root"]))
    for argv, message in bad_outputs(places):
        started = time.perf_counter()
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 2, argv
        assert err.count("\n") == 1 and err.startswith("gesture-study: error: ") and message in err, (argv, err)
        # before the work: no speech synthesised, no corpus made, no model loaded
        assert not (tmp_path / "cache").exists(), argv
        assert time.perf_counter() - started < 5, argv
    assert sorted(os.listdir(places["root"])) == before and list(places["folder"].iterdir()) == []


def test_missing_parent_folders_are_made_by_every_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    motion = tmp_path / "new" / "deeper" / "m.npz"
    assert main(["generate", "never give up", "--method", "manual", "--duration", "2", "--out", str(motion)]) == 0
    assert motion.exists()
    import analysis

    responses = tmp_path / "responses.csv"
    analysis.simulate_ratings(participants=10, seed=1).to_csv(responses, index=False)
    report = tmp_path / "new" / "other" / "analysis"
    assert main(["analyze", str(responses), "--out", str(report)]) == 0
    assert (report / "report.html").exists()


def test_odd_but_valid_names(tmp_path, monkeypatch, capsys):
    """A colon in a relative video name (ffmpeg once read "take:1.mp4" as a protocol), a dot in a
    figure prefix, an empty working folder as a corpus folder."""
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    assert main(["generate", "hello world", "--method", "manual", "--video", "take:1.mp4"]) == 0
    assert (tmp_path / "take:1.mp4").stat().st_size > 1000
    here = tmp_path / "corpus_here"
    here.mkdir()
    monkeypatch.chdir(here)
    assert main(["corpus", "make", "--out", ".", "--hours", "0.05"]) == 0
    assert (here / "synthetic.json").exists() and not [p for p in here.iterdir() if p.name.startswith(".")]
    from model.figures.stick import new_figure, save_figure

    assert [p.name for p in save_figure(new_figure(), tmp_path / "pca_0.5")] == ["pca_0.5.png", "pca_0.5.pdf"]


def test_an_unwritable_cache_is_one_line_before_the_work(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", "/proc/no-cache")
    assert main(["generate", "hello world", "--method", "manual", "--out", str(tmp_path / "m.npz")]) == 2
    assert "the speech cache /proc/no-cache/speech cannot be written" in capsys.readouterr().err
    assert main(["corpus", "sentences"]) == 2
    assert "the cache ($GESTURE_STUDY_CACHE) /proc/no-cache: cannot write into /proc" in capsys.readouterr().err


def test_a_folder_is_written_whole_and_what_killed_builds_left_is_cleared(tmp_path):
    """atomic_folder: a failure leaves nothing under the final name; a hidden partial folder older
    than an hour (a build killed with kill -9) goes at the next build; a younger one (another build,
    running) is left alone."""
    from core.paths import STALE_SECONDS, atomic_folder

    out = tmp_path / "batch"
    with pytest.raises(RuntimeError):
        with atomic_folder(out) as tmp:
            (tmp / "half.txt").write_text("half")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    old, young = tmp_path / ".batch.partial-killed", tmp_path / ".batch.partial-running"
    old.mkdir(), young.mkdir()
    os.utime(old, (time.time() - STALE_SECONDS - 60,) * 2)
    with atomic_folder(out, record="done") as tmp:
        (tmp / "a").write_text("a")
        (tmp / "done").write_text("")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".batch.partial-running", "batch"]
    assert sorted(p.name for p in out.iterdir()) == ["a", "done"]
