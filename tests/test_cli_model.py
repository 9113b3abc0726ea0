"""The model's commands: train, evaluate, figure attention."""

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from core import Motion, UserError
from cli.main import main
from tests_helpers import colour_share


def test_train_evaluate_and_attention_figure(small_corpus, tmp_path, capsys):
    ckpt = tmp_path / "m.pt"
    code = main(["train", "--corpus", str(small_corpus), "--out", str(ckpt), "--epochs", "1", "--batch-size", "16",
                 "--stride", "20", "--lr", "1e-3"])
    out = capsys.readouterr().out
    assert code == 0 and "epoch   1" in out and "best epoch by validation FGD" in out and ckpt.exists()

    code = main(["evaluate", str(ckpt), "--corpus", str(small_corpus), "--max-clips", "1", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and set(result["rows"]) == {"ground_truth", "proposed", "nearest_neighbour", "random", "manual"}
    gt = result["rows"]["ground_truth"]
    assert gt["mae"] == 0 and abs(gt["fgd"]) < 1e-6 and gt["acceleration_ratio"] == 1.0
    assert result["rows"]["proposed"]["mae"] > 0 and result["settings"]["clips"] == 1
    assert result["settings"]["checkpoint"] == "m.pt"
    # another checkpoint as a row of the same table: the same model twice gives the same figures
    code = main(["evaluate", str(ckpt), "--corpus", str(small_corpus), "--max-clips", "1", "--json",
                 "--also", f"again={ckpt}", "--also", f"twice={ckpt}", f"thrice={ckpt}"])
    result = json.loads(capsys.readouterr().out)
    rows = result["rows"]
    assert result["settings"]["split"] == "test"
    assert code == 0 and rows["again"] == rows["twice"] == rows["thrice"] == rows["proposed"]  # --also repeated, or several
    # the validation split's clips, to choose among checkpoints without looking at the test
    code = main(["evaluate", str(ckpt), "--corpus", str(small_corpus), "--max-clips", "2", "--json", "--split", "val"])
    val = json.loads(capsys.readouterr().out)
    assert code == 0 and val["settings"]["split"] == "val" and val["settings"]["clips"] == 2
    assert val["rows"]["proposed"]["mae"] != rows["proposed"]["mae"]
    assert main(["evaluate", str(ckpt), "--corpus", str(small_corpus), "--also", f"manual={ckpt}"]) == 2
    assert "--also manual=...: that row name is taken" in capsys.readouterr().err
    assert main(["evaluate", "--also", "x.pt"]) == 2
    assert "--also 'x.pt': write NAME=CHECKPOINT" in capsys.readouterr().err

    prefix = tmp_path / "fig5"
    code = main(["figure", "attention", "we hold the whole world", "--checkpoint", str(ckpt), "--out", str(prefix)])
    assert code == 0
    image = np.asarray(Image.open(prefix.with_suffix(".png")).convert("RGB"))
    assert colour_share(image, (214, 39, 40)) > 0.0005  # marked words and right-side limbs
    assert prefix.with_suffix(".pdf").read_bytes().startswith(b"%PDF")


def test_model_command_errors(tmp_path, capsys, small_corpus):
    assert main(["evaluate", str(tmp_path / "missing.pt"), "--corpus", str(small_corpus)]) == 2
    assert "no such checkpoint" in capsys.readouterr().err
    assert main(["evaluate", "--corpus", str(tmp_path)]) == 2
    assert "no ted_gesture_dataset" in capsys.readouterr().err
    bad = tmp_path / "bad.pt"
    bad.write_text("not a checkpoint")
    assert main(["figure", "attention", "hello", "--checkpoint", str(bad)]) == 2
    assert "bad.pt is not a PyTorch archive" in capsys.readouterr().err
    for flag, message in (("--epochs", "--epochs must be at least 1, not 0"),
                          ("--batch-size", "--batch-size must be at least 1, not 0"),
                          ("--stride", "--stride must be at least 1, not 0")):
        assert main(["train", "--out", str(tmp_path / "x.pt"), flag, "0"]) == 2
        assert capsys.readouterr().err == f"gesture-study: error: {message}\n"
    assert not (tmp_path / "x.pt").exists()
    from model.seq2seq.train import TrainConfig

    with pytest.raises(UserError, match="^batch_size must be at least 1, not 0$"):  # a Python caller reads the field
        TrainConfig(batch_size=0).check()


def test_infinite_or_zero_numbers_are_refused(capsys):
    for argv in (["figure", "attention", "hello world", "--duration", "inf"], ["evaluate", "--max-clips", "0"],
                 ["demo", "--hours", "nan"]):
        try:
            code = main(argv)
        except SystemExit as stop:  # argparse's own errors
            code = stop.code
        assert code == 2, argv
    assert "must be" in capsys.readouterr().err


def test_generate_writes_each_format_for_each_method(small_corpus, tmp_path, capsys):
    from model.corpus.ted import sentence_ids
    from core import Motion
    from model.corpus.ted import load_corpus

    sentence = sentence_ids(load_corpus(small_corpus))[0]
    lengths = set()
    for method in ("proposed", "random", "ground_truth"):
        for suffix in (".npz", ".json", ".bvh"):
            out = tmp_path / f"{method}{suffix}"
            code = main(["generate", "you can hold the whole world", "--method", method, "--out", str(out),
                         "--corpus", str(small_corpus), "--sentence", sentence, "--duration", "3"])
            assert code == 0 and out.exists(), (method, suffix)
        lengths.add(len(Motion.load(tmp_path / f"{method}.npz")))
    assert lengths == {36}  # the same length for every method: 3 s at 12 fps
    assert (tmp_path / "proposed.bvh").read_text().startswith("HIERARCHY")
    capsys.readouterr()
    assert main(["generate", "hello", "--method", "ground_truth", "--sentence", "x:1", "--corpus", str(small_corpus),
                 "--out", str(tmp_path / "x.npz")]) == 2
    assert "no test sentence 'x:1'" in capsys.readouterr().err
    assert main(["generate", "hello big world", "--method", "manual", "--out", str(tmp_path / "m.npz")]) == 0


def test_generate_takes_the_duration_from_the_speech(tmp_path, monkeypatch, small_corpus):
    from core import Motion
    from render.speech import synthesize

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    text = "we can hold the whole world in our hands"
    expected = round(synthesize(text).duration * 12)
    for method in ("proposed", "manual", "random"):
        assert main(["generate", text, "--method", method, "--corpus", str(small_corpus),
                     "--out", str(tmp_path / f"{method}.npz")]) == 0
        assert len(Motion.load(tmp_path / f"{method}.npz")) == expected


@pytest.mark.parametrize("argv", [["train", "--out", "x.pt"], ["evaluate"], ["generate", "hi", "--out", "m.npz"],
                                  ["compare", "hi", "--video", "v.mp4"], ["figure", "pca"]], ids=lambda a: a[0])
def test_every_corpus_command_takes_the_corpus_specification(argv):
    from model.corpus.source import CorpusSource
    from cli.main import build_parser
    from cli.options import corpus_source

    args = build_parser().parse_args(argv + ["--corpus", "talks", "--source-fps", "30", "--word-times", "seconds"])
    assert corpus_source(args) == CorpusSource(Path("talks"), 30.0, "seconds")


def test_a_corpus_with_word_times_in_seconds(small_corpus, tmp_path, capsys):
    import pickle

    seconds = tmp_path / "seconds"
    seconds.mkdir()
    for split in ("train", "val", "test"):
        videos = pickle.loads((small_corpus / f"ted_gesture_dataset_{split}.pickle").read_bytes())
        for video in videos:
            for clip in video["clips"]:
                clip["words"] = [[w, a / 25.0, b / 25.0] for w, a, b in clip["words"]]
        (seconds / f"ted_gesture_dataset_{split}.pickle").write_bytes(pickle.dumps(videos))
    assert main(["corpus", "stats", str(small_corpus), "--json"]) == 0
    frames = json.loads(capsys.readouterr().out)
    assert main(["corpus", "stats", str(seconds), "--json", "--word-times", "seconds"]) == 0
    assert json.loads(capsys.readouterr().out)["samples"] == frames["samples"] > 0
    out = tmp_path / "m.npz"
    assert main(["generate", "hello world", "--method", "random", "--corpus", str(seconds), "--word-times", "seconds",
                 "--duration", "2", "--out", str(out)]) == 0
    assert len(Motion.load(out)) == 24


def test_training_without_a_validation_split_says_so(tmp_path, capsys):
    from model.synthetic.corpus import SyntheticConfig, make_corpus

    corpus = make_corpus(tmp_path / "c", SyntheticConfig(hours=0.15, clips_per_video=(6, 8), seed=3), progress=False)
    assert main(["train", "--corpus", str(corpus), "--out", str(tmp_path / "t.pt"), "--epochs", "1",
                 "--batch-size", "16", "--stride", "20"]) == 0
    out, err = capsys.readouterr()
    assert "no validation windows" in out and "val nan" not in out
    assert "best epoch by training loss" in out and "validation loss" not in out.split("no validation windows")[1]


def test_corpus_sentences_lists_the_ids_ground_truth_takes(small_corpus, tmp_path, capsys):
    from model.corpus.ted import sentence_ids
    from model.corpus.ted import load_corpus

    assert main(["corpus", "sentences", "--corpus", str(small_corpus), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    corpus = load_corpus(small_corpus)
    assert [r["id"] for r in rows] == sentence_ids(corpus)
    assert rows[0]["words"] == corpus.split("test")[0].transcript.text and rows[0]["seconds"] > 1
    assert main(["corpus", "sentences", "--corpus", str(small_corpus)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert len(table) == len(rows) and table[0].startswith(rows[0]["id"])
    out = tmp_path / "gt.npz"
    assert main(["generate", "x", "--method", "ground_truth", "--corpus", str(small_corpus), "--sentence", "nope",
                 "--duration", "3", "--out", str(out)]) == 2
    assert "list them with `gesture-study corpus sentences`" in capsys.readouterr().err


def test_a_duration_by_hand_and_a_video_are_refused_together(tmp_path, capsys):
    assert main(["generate", "hello world", "--method", "manual", "--duration", "10", "--video",
                 str(tmp_path / "v.mp4")]) == 2
    assert "a video lasts as long as its speech" in capsys.readouterr().err and not list(tmp_path.iterdir())


def test_the_evaluation_table_keeps_huge_figures_apart():
    """A diverging model's figures (the paper's recipe: FGD in the millions) stay separate columns
    that read back as the numbers they are."""
    from model.evaluation.harness import EvaluationResult

    rows = {"ground_truth": {"mae": 0.0, "acceleration": 4.31, "acceleration_ratio": 1.0, "jerk": 67.7, "jerk_ratio": 1.0,
                             "diversity": 5.17, "fgd": 0.0, "semantic": None},
            "paper_recipe": {"mae": 127.127, "acceleration": 11201.26, "acceleration_ratio": 2601.43, "jerk": 266515.3,
                             "jerk_ratio": 3938.23, "diversity": 2137.616, "fgd": 6487256.256, "semantic": 0.326}}
    lines = EvaluationResult(rows, {"split": "test"}).table().splitlines()
    assert lines[0].split() == ["method", "MAE", "accel/GT", "jerk/GT", "diversity", "FGD", "semantic"]
    assert lines[2].split() == ["paper_recipe", "127.127", "2601.43", "3938.23", "2137.62", "6487256.256", "0.326"]
    assert lines[1].split()[-1] == "-" and lines[-1] == "settings: split:test"
    assert len({len(line) for line in lines[:3]}) == 1  # the columns line up
    # with intervals and a difference from a reference: each figure with its interval, still aligned
    intervals = {"paper_recipe": {"fgd": [6000000.0, 7000000.0], "mae": [120.0, 130.0]}}
    differences = {"ground_truth": {"fgd": [-6487256.256, -7000000.0, -6000000.0]}}
    lines = EvaluationResult(rows, {"split": "test", "reference": "paper_recipe"}, intervals, differences).table().splitlines()
    assert "127.127 [120.000, 130.000]" in lines[2] and "6487256.256 [6000000.000, 7000000.000]" in lines[2]
    assert lines[4] == "difference from paper_recipe (paired: the same clip resamples; 95% interval)"
    assert "-6487256.256 [-7000000.000, -6000000.000]" in lines[6] and len({len(line) for line in lines[:3]}) == 1
