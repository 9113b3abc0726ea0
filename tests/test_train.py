import numpy as np
import pytest
import torch

from core import Transcript, UserError
from model.seq2seq.checkpoint import FORMAT, atomic_save, load_file
from model.seq2seq.generate import GestureGenerator
from model.seq2seq.network import LossWeights
from model.seq2seq.train import TrainConfig, epoch_lr, train
from model.seq2seq.training_data import augment_batch
from model.corpus.windows import WindowConfig

TINY = dict(hidden=16, batch_size=16, lr=1e-3, loss=LossWeights(variance=1.0, variance_mode="match", velocity=1.0),
            window=WindowConfig(stride=20), select="val_loss")


@pytest.fixture(scope="module")
def tiny_checkpoint(small_corpus, tmp_path_factory):
    out = tmp_path_factory.mktemp("ckpt") / "tiny.pt"
    result = train(small_corpus, out, TrainConfig(epochs=2, seed=1, **TINY), progress=False, log=lambda *a: None)
    return out, result


def weights(path):
    return load_file(path)["state_dict"]


def test_training_writes_a_loadable_checkpoint_with_history(tiny_checkpoint):
    path, result = tiny_checkpoint
    data = load_file(path)
    assert data["format"] == FORMAT and data["network_config"]["hidden"] == 16
    assert data["vocabulary"][:4] == ["<pad>", "<sos>", "<eos>", "<unk>"]
    assert len(data["history"]) == 2 and all(np.isfinite(h["val_loss"]) for h in data["history"])
    weights = TINY["loss"]
    for record in data["history"]:
        # each epoch's loss is the mean of its steps' totals, so it is its terms' weighted sum
        for prefix in ("", "val_"):
            terms = {k: record[prefix + k] for k in ("loss", "mse", "continuity", "variance", "velocity")}
            assert terms["loss"] == pytest.approx(terms["mse"] + weights.continuity * terms["continuity"]
                                                  + weights.variance * terms["variance"]
                                                  + weights.velocity * terms["velocity"], rel=1e-5)
            assert min(terms.values()) > 0
        samples = record["samples_per_s"] * record["seconds"]  # whole batches of 16 went through
        assert samples >= 16 and samples == pytest.approx(16 * round(samples / 16))
    assert [r["epoch"] for r in data["history"]] == [1, 2]
    assert data["history"][1]["mse"] < data["history"][0]["mse"]  # it learns
    assert data["best_val"] == min(h["val_loss"] for h in data["history"])
    assert path.with_name(path.name + ".state").exists()


def test_training_is_deterministic_and_resumes_exactly(small_corpus, tiny_checkpoint, tmp_path):
    path, _ = tiny_checkpoint
    again = tmp_path / "again.pt"
    train(small_corpus, again, TrainConfig(epochs=2, seed=1, **TINY), progress=False, log=lambda *a: None)
    for key, value in weights(path).items():
        torch.testing.assert_close(weights(again)[key], value, rtol=0, atol=0)
    # One epoch, then resume for the second: the same weights as two epochs straight.
    split = tmp_path / "split.pt"
    train(small_corpus, split, TrainConfig(epochs=1, seed=1, **TINY), progress=False, log=lambda *a: None)
    train(small_corpus, split, TrainConfig(epochs=2, seed=1, **TINY), resume=True, progress=False, log=lambda *a: None)
    state = load_file(split.with_name("split.pt.state"), "gesture-study training state")
    straight = load_file(path.with_name("tiny.pt.state"), "gesture-study training state")
    for key, value in straight["model"].items():
        torch.testing.assert_close(state["model"][key], value, rtol=0, atol=0)
    assert state["epoch"] == 2
    # its best epoch so far was chosen by the validation loss: another measure would mix the two
    # (said before the corpus loads: a missing corpus is not what it reports)
    with pytest.raises(UserError, match=r"split.pt.state chose its best epoch by val_loss; "
                                        r"resume with the same select \(val_loss\)$"):
        train(tmp_path / "no corpus here", split, TrainConfig(epochs=3, seed=1, **{**TINY, "select": "val_fgd"}),
              resume=True, progress=False, log=lambda *a: None)
    other = tmp_path / "other.pt"
    train(small_corpus, other, TrainConfig(epochs=1, seed=2, **TINY), progress=False, log=lambda *a: None)
    assert not torch.equal(load_file(other.with_name("other.pt.state"), "gesture-study training state")["model"]["post.weight"],
                           load_file(split.with_name("split.pt.state"), "gesture-study training state")["model"]["post.weight"])


def test_damaged_and_foreign_files_are_one_line_errors(tmp_path, tiny_checkpoint):
    """Each says what the file is and what was expected, in whole words."""
    path, _ = tiny_checkpoint
    expected = "expected a gesture-study seq2seq checkpoint file, as `gesture-study train` writes"
    damaged = tmp_path / "damaged.pt"
    damaged.write_bytes(path.read_bytes()[:5000])
    cases = {
        "damaged.pt": "is not a PyTorch archive (it is no zip file: damaged, cut short or of another kind)",
        "empty.pt": "is an empty file", "text.pt": "is not a PyTorch archive", "folder.pt": "is a folder",
        "foreign.pt": "is a PyTorch file of another program", "list.pt": "is a PyTorch file holding a list",
        "state.pt": "is a 'gesture-study training state' file", "zip.pt": "is a zip archive but not a readable PyTorch one",
    }
    (tmp_path / "empty.pt").write_bytes(b"")
    (tmp_path / "text.pt").write_text("not a checkpoint")
    (tmp_path / "folder.pt").mkdir()
    torch.save({"weights": torch.zeros(3)}, tmp_path / "foreign.pt")
    torch.save([1, 2], tmp_path / "list.pt")
    torch.save({"format": "gesture-study training state", "version": 1}, tmp_path / "state.pt")
    import zipfile

    with zipfile.ZipFile(tmp_path / "zip.pt", "w") as archive:
        archive.writestr("notes.txt", "hello")
    for name, what in cases.items():
        with pytest.raises(UserError) as caught:
            GestureGenerator(tmp_path / name)
        assert str(caught.value).startswith(f"{tmp_path / name}") and what in str(caught.value)
        assert str(caught.value).endswith(expected) and "\n" not in str(caught.value)
    data = load_file(path)
    torch.save({k: v for k, v in data.items() if k != "pca"}, tmp_path / "no_pca.pt")
    with pytest.raises(UserError, match="a checkpoint without its pca"):
        GestureGenerator(tmp_path / "no_pca.pt")
    torch.save({**data, "network_config": {**data["network_config"], "hidden": 8}}, tmp_path / "resized.pt")
    with pytest.raises(UserError, match=r"its parts do not fit together \(.*size mismatch for .*\); retrain it"):
        GestureGenerator(tmp_path / "resized.pt")
    torch.save({**data, "fps": 25.0}, tmp_path / "rate.pt")
    with pytest.raises(UserError, match="trained on poses at 25 fps; this toolkit generates at 12 fps"):
        GestureGenerator(tmp_path / "rate.pt")
    old = tmp_path / "old.pt"
    atomic_save({"format": FORMAT, "version": 0}, old)
    with pytest.raises(UserError, match="version 0 is not supported"):
        load_file(old)
    with pytest.raises(UserError, match="no such checkpoint"):
        load_file(tmp_path / "missing.pt")
    with pytest.raises(UserError, match="nothing to resume"):
        train(None, tmp_path / "fresh.pt", TrainConfig(epochs=1, **TINY), resume=True, progress=False)


def test_generation_fast_path_equals_torch(tiny_checkpoint):
    path, _ = tiny_checkpoint
    fast, slow = GestureGenerator(path, engine="fast"), GestureGenerator(path, engine="torch")
    text = Transcript.from_text("you can hold the whole world in your hands but never give up on more big ideas")
    a, b = fast.generate_detailed(text, 7.0), slow.generate_detailed(text, 7.0)
    np.testing.assert_allclose(a.motion.poses, b.motion.poses, atol=1e-4)
    for x, y in zip(a.chunks, b.chunks):
        np.testing.assert_allclose(x.attention, y.attention, atol=1e-5)


def test_generation_lengths_chunks_and_timing(tiny_checkpoint):
    generator = GestureGenerator(tiny_checkpoint[0])
    text = Transcript.from_text("we will give you the world and all the big ideas in it today")
    result = generator.generate_detailed(text, 5.0)
    assert result.motion.fps == 12 and result.motion.poses.shape == (60, 8, 2)
    # 60 frames: chunks start every m = 20 frames and cover n + m = 30: ceil((60 - 10) / 20) = 3.
    assert [c.start_frame for c in result.chunks] == [0, 20, 40]
    # Untimed: words spread evenly, 13 words over 5 s; chunk 0 covers [0, 2.5) s -> words 0..6.
    assert result.chunks[0].words == text.tokens()[:7]
    assert all(c.attention.shape == (29, len(c.words) + 2) for c in result.chunks)
    # Timed: a chunk gets the words spoken in its time, wherever they fall.
    timed = Transcript.from_timed([("big", 0.2, 0.5), ("world", 3.9, 4.4)])
    chunks = generator.generate_detailed(timed, 5.0).chunks
    assert [c.words for c in chunks] == [["big"], ["world"], ["world"]]
    assert np.isfinite(result.motion.poses).all()


def test_chunks_are_concatenated_as_algorithm_1_does(tiny_checkpoint):
    """Each chunk's m new poses follow the previous chunk's last n, which seeded it: the motion is
    the first chunk's n + m frames, then every later chunk's m new ones, unblended; and each frame
    has the attention of the chunk that made it."""
    generator = GestureGenerator(tiny_checkpoint[0], engine="torch")
    text = Transcript.from_text("we will give you the world and all the big ideas in it today")
    result = generator.generate_detailed(text, 5.0)
    ids = [[text.tokens()[i] for i in c.word_index] for c in result.chunks]
    outputs, hidden, lengths = generator._encode(ids)
    raw = generator._decode(outputs, hidden, lengths, np.zeros((10, generator.config.pose_dim), np.float32))
    expected = np.concatenate([raw[0][0]] + [poses[10:] for poses, _ in raw[1:]])[:60]
    expected[0] = expected[1]  # frame 0: the network's first pose, not the made-up seed
    poses = generator.pca.inverse_transform(expected)
    np.testing.assert_allclose(result.motion.poses, poses, atol=1e-5)
    # chunk 1 was seeded with chunk 0's last 10 poses (its output 0 is the given first seed pose;
    # its outputs 1-9, made while it was fed the seed, are not used)
    np.testing.assert_allclose(raw[1][0][0], raw[0][0][-10], atol=0)
    assert np.abs(raw[1][0][1:10] - raw[0][0][-9:]).max() > 1e-4
    matrix = result.attention_matrix()
    # frame 25 lies in chunk 1's seed, made by chunk 0 (its step 24); frame 35 by chunk 1 (its step 14)
    np.testing.assert_allclose(matrix[:, 25][result.chunks[0].word_index], raw[0][1][24, 1:-1], atol=1e-6)
    np.testing.assert_allclose(matrix[:, 35][result.chunks[1].word_index], raw[1][1][14, 1:-1], atol=1e-6)
    assert matrix[:, 25].sum() == pytest.approx(raw[0][1][24, 1:-1].sum(), abs=1e-6)  # no weights of chunk 1


def test_generation_for_long_empty_and_unknown_text(tiny_checkpoint):
    generator = GestureGenerator(tiny_checkpoint[0])
    long = Transcript.from_text(" ".join(["hold the big world"] * 250))  # 1,000 words
    motion = generator.generate(long, 400.0)
    assert motion.poses.shape == (4800, 8, 2) and np.isfinite(motion.poses).all()
    unknown = generator.generate("zorblax quuxify flimflam", 2.0)
    assert unknown.poses.shape == (24, 8, 2)
    with pytest.raises(UserError, match="no words"):
        generator.generate("  ...  ", 2.0)
    with pytest.raises(UserError, match="duration must be positive"):
        generator.generate("hello", 0.0)


@pytest.mark.parametrize("critic", [[], ["--adversarial-weight", "0.5", "--weight-average", "0.9"]],
                         ids=["network", "with-critic-and-average"])
def test_the_same_command_runs_under_torchrun(small_corpus, tmp_path, critic):
    """Two processes with DistributedDataParallel (gloo on the CPU): each trains on its half of
    every epoch's batches, rank 0 writes the checkpoint (and the critic, when there is one, is
    wrapped the same way; the weights' average is of the network inside the wrapper)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    script = Path(sys.executable).parent / "gesture-study"
    out = tmp_path / "ddp.pt"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", str(script), "train",
         "--corpus", str(small_corpus), "--out", str(out), "--epochs", "1", "--batch-size", "16", "--stride", "20",
         *critic], capture_output=True, text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.count("epoch   1") == 1  # only rank 0 reports
    assert (" critic " in result.stdout) == bool(critic)
    data = load_file(out)
    assert len(data["history"]) == 1 and np.isfinite(data["history"][0]["val_loss"])
    assert np.isfinite(data["history"][0]["val_clip_fgd"])  # rank 0 judged the whole clips (the default)
    if critic:
        state = load_file(out.with_name("ddp.pt.state"), "gesture-study training state")
        assert all(torch.isfinite(v).all() for v in state["critic"].values())
        saved = data["state_dict"]  # the average, which differs from the weights the optimizer left
        assert set(saved) == set(state["model"]) and not torch.equal(saved["post.weight"], state["model"]["post.weight"])


def test_resuming_on_another_corpus_is_refused(small_corpus, tiny_checkpoint, tmp_path):
    from model.synthetic.corpus import SyntheticConfig, make_corpus

    path, _ = tiny_checkpoint
    other = make_corpus(tmp_path / "other", SyntheticConfig(hours=0.1, seed=99), progress=False)
    copy = tmp_path / "copy.pt"
    copy.with_name("copy.pt.state").write_bytes(path.with_name(path.name + ".state").read_bytes())
    with pytest.raises(UserError, match="trained on another corpus"):
        train(other, copy, TrainConfig(epochs=3, seed=1, **TINY), resume=True, progress=False, log=lambda *a: None)


def test_word_dropout_and_seed_noise_touch_only_the_inputs():
    from model.seq2seq.vocabulary import EOS, PAD, SOS, UNK

    torch.manual_seed(0)
    words = torch.randint(4, 500, (400, 12))
    words[:, 0], words[:, -2], words[:, -1] = SOS, EOS, PAD
    poses = torch.randn(400, 30, 10)
    spread = torch.linspace(0.1, 1.0, 10)
    config = TrainConfig(word_dropout=0.25, seed_noise=0.5)
    dropped, noisy = augment_batch(words, poses, config, spread)
    assert (dropped[:, [0, -2, -1]] == words[:, [0, -2, -1]]).all()  # the special tokens stay
    changed = dropped[:, 1:-2] != words[:, 1:-2]
    assert (dropped[:, 1:-2][changed] == UNK).all() and changed.float().mean().item() == pytest.approx(0.25, abs=0.02)
    assert torch.equal(noisy[:, 10:], poses[:, 10:])  # the targets are the truth
    ratio = (noisy[:, :10] - poses[:, :10]).std(dim=(0, 1)) / spread
    assert ratio.numpy() == pytest.approx(np.full(10, 0.5), abs=0.03)  # noise in each component's own scale
    same_words, same_poses = augment_batch(words, poses, TrainConfig(word_dropout=0, seed_noise=0), spread)
    assert same_words is words and same_poses is poses


def test_cosine_schedule_and_selection_by_validation_motion(small_corpus, tmp_path):
    config = TrainConfig(epochs=4, lr=1e-3, lr_schedule="cosine")
    assert [epoch_lr(config, e) for e in range(4)] == pytest.approx([1e-3, 8.536e-4, 5e-4, 1.464e-4], rel=1e-3)
    result = train(small_corpus, tmp_path / "m.pt", TrainConfig(epochs=2, seed=2, word_dropout=0.2, seed_noise=0.5,
                                                               **{**TINY, "select": "val_fgd"}),
                   progress=False, log=lambda *a: None)
    history = result["history"]
    assert all(h["val_fgd"] > 0 and h["val_acceleration_ratio"] > 0 for h in history)
    assert result["best_val"] == min(h["val_fgd"] for h in history)
    assert load_file(tmp_path / "m.pt")["train_config"]["select"] == "val_fgd"
    with pytest.raises(UserError, match="^select must be one of val_clip_fgd, val_fgd, val_loss, not 'val_mse'$"):
        train(small_corpus, tmp_path / "x.pt", TrainConfig(epochs=1, **{**TINY, "select": "val_mse"}), progress=False,
              log=lambda *a: None)


@pytest.mark.parametrize("weight_average", [0.0, 0.95], ids=["weights", "averaged-weights"])
def test_selection_by_whole_validation_clips_agrees_with_evaluate(small_corpus, tmp_path, weight_average):
    """Each epoch's clip figures are what `gesture-study evaluate --split val` reports for that
    epoch's checkpoint, and the epoch kept is the one with the lowest clip FGD (with
    `weight_average`, the averaged weights are the ones judged and saved)."""
    from baselines.evaluation import evaluate_methods
    from model.seq2seq.train import epoch_path

    out, lines = tmp_path / "c.pt", []
    result = train(small_corpus, out, TrainConfig(epochs=2, seed=3, weight_average=weight_average,
                                                  **{**TINY, "select": "val_clip_fgd"}),
                   progress=False, keep_epochs=True, log=lines.append)
    history = result["history"]
    epoch_lines = [line for line in lines if line.startswith("epoch")]
    assert [f"clips: fgd {h['val_clip_fgd']:.3f} accel/GT {h['val_clip_acceleration_ratio']:.2f} "
            f"semantic {h['val_clip_semantic']:.3f}" in line for h, line in zip(history, epoch_lines)] == [True, True]
    assert result["best_by"] == "validation FGD (whole clips)"
    for record in history:
        row = evaluate_methods(small_corpus, epoch_path(out, record["epoch"]), methods=("proposed",), split="val",
                               progress=False, bootstrap=0).rows["proposed"]
        assert record["val_clip_fgd"] == pytest.approx(row["fgd"], rel=1e-9)
        assert record["val_clip_acceleration_ratio"] == pytest.approx(row["acceleration_ratio"], rel=1e-9)
        assert record["val_clip_semantic"] == pytest.approx(row["semantic"], rel=1e-9)
    best = min(history, key=lambda h: h["val_clip_fgd"])
    assert result["best_val"] == best["val_clip_fgd"] and load_file(out)["epoch"] == best["epoch"]
    assert len({h["val_clip_fgd"] for h in history}) == 2  # the epochs differ: the judge sees each one
