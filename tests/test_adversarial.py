"""The motion critic (`train --adversarial-weight`) and fine-tuning from a checkpoint (`--init`)."""

import shutil

import numpy as np
import pytest
import torch

from core import UserError
from core.cache import sha256
from model.seq2seq.adversarial import MotionCritic, critic_loss, generator_term
from model.seq2seq.checkpoint import STATE_FORMAT, load_file
from model.seq2seq.train import TrainConfig, train
from test_train import TINY

QUIET = dict(progress=False, log=lambda *a: None)


def _windows(corpus_path, length=30):
    """Joint-coordinate windows (N, length, 16) of a corpus's training clips, centred."""
    from model.corpus.ted import load_corpus
    from model.evaluation.feature_model import motion_windows

    corpus = load_corpus(corpus_path, progress=False)
    poses = [clip.motion.poses.reshape(len(clip.motion.poses), -1) for clip in corpus.split("train")]
    windows = motion_windows(poses, length, stride=5).astype(np.float32)
    return torch.from_numpy(windows - windows.mean(axis=(0, 1)))


def test_the_critic_learns_to_tell_people_from_averaged_motion(small_corpus):
    """Averaged motion (what MSE training drifts to: each window blended with its neighbours',
    steps shrunk) is scored low and people's high on windows the critic never saw."""
    real = _windows(small_corpus)
    smooth = torch.nn.functional.avg_pool1d(real.transpose(1, 2), 7, stride=1, padding=3,
                                            count_include_pad=False).transpose(1, 2)
    averaged = 0.6 * smooth + 0.4 * real.roll(1, dims=0) * 0.5
    order = torch.randperm(len(real), generator=torch.Generator().manual_seed(0))
    train_idx, held = order[: len(order) * 3 // 4], order[len(order) * 3 // 4 :]
    torch.manual_seed(0)
    critic = MotionCritic(real.shape[-1])
    optimizer = torch.optim.Adam(critic.parameters(), lr=1e-3, betas=(0.5, 0.999))
    first = critic_loss(critic, real[train_idx], averaged[train_idx]).item()
    for step in range(150):
        batch = train_idx[torch.randint(len(train_idx), (64,), generator=torch.Generator().manual_seed(step))]
        optimizer.zero_grad()
        critic_loss(critic, real[batch], averaged[batch]).backward()
        optimizer.step()
    with torch.no_grad():
        real_scores, fake_scores = critic(real[held]), critic(averaged[held])
        assert real_scores.shape == (len(held),)
        assert real_scores.mean() > 0.8 and fake_scores.mean() < 0.2
        assert critic_loss(critic, real[held], averaged[held]).item() < first / 5
        # the network's term: small for people's motion, near 1 for the averaged
        assert generator_term(critic, real[held]) < 0.1 < 0.6 < generator_term(critic, averaged[held])


def test_adversarial_training_logs_its_terms_keeps_the_critic_and_resumes_exactly(small_corpus, tmp_path):
    config = dict(seed=3, adversarial_weight=0.5, **TINY)
    straight = tmp_path / "straight.pt"
    result = train(small_corpus, straight, TrainConfig(epochs=2, **config), **QUIET)
    weights = TINY["loss"]
    for record in result["history"]:
        assert record["adversarial"] > 0 and record["critic"] > 0
        assert record["loss"] == pytest.approx(record["mse"] + weights.continuity * record["continuity"]
                                               + weights.variance * record["variance"]
                                               + weights.velocity * record["velocity"]
                                               + 0.5 * record["adversarial"], rel=1e-5)
    state = load_file(straight.with_name("straight.pt.state"), STATE_FORMAT)
    assert set(state["critic"]) == set(MotionCritic(16).state_dict()) and "state" in state["critic_optimizer"]
    assert "critic" not in load_file(straight)  # a training aid: the checkpoint has the network alone
    # one epoch, then resumed: network and critic bit for bit as two epochs straight
    split = tmp_path / "split.pt"
    train(small_corpus, split, TrainConfig(epochs=1, **config), **QUIET)
    train(small_corpus, split, TrainConfig(epochs=2, **config), resume=True, **QUIET)
    resumed = load_file(split.with_name("split.pt.state"), STATE_FORMAT)
    for part in ("model", "critic"):
        for key, value in state[part].items():
            torch.testing.assert_close(resumed[part][key], value, rtol=0, atol=0)
    # the critic's term changes what the network learns
    plain = tmp_path / "plain.pt"
    train(small_corpus, plain, TrainConfig(epochs=2, **{**config, "adversarial_weight": 0.0}), **QUIET)
    plain_state = load_file(plain.with_name("plain.pt.state"), STATE_FORMAT)
    assert "critic" not in plain_state
    assert not torch.equal(plain_state["model"]["post.weight"], state["model"]["post.weight"])


def test_init_starts_from_a_checkpoints_weights(small_corpus, tmp_path):
    from model.synthetic.corpus import SyntheticConfig, make_corpus

    first = tmp_path / "first.pt"
    train(small_corpus, first, TrainConfig(epochs=1, seed=4, **TINY), **QUIET)
    start = load_file(first)["state_dict"]
    logged = []
    # a learning rate too small to move the weights: what comes out is what went in
    tuned = tmp_path / "tuned.pt"
    result = train(small_corpus, tuned, TrainConfig(epochs=1, seed=5, **{**TINY, "lr": 1e-12}),
                   init=first, progress=False, log=logged.append)
    assert any("starting from the weights of" in line and "(its epoch 1)" in line for line in logged)
    assert [r["epoch"] for r in result["history"]] == [1]  # a new run: its own epochs
    from core.cache import sha256

    started_from = {"checkpoint": str(first), "sha256": sha256(first), "epoch": 1}
    assert load_file(tuned)["started_from"] == started_from  # where its weights came from, recorded
    assert load_file(tuned.with_name("tuned.pt.state"), STATE_FORMAT)["started_from"] == started_from
    assert load_file(first)["started_from"] is None
    train(small_corpus, tuned, TrainConfig(epochs=2, seed=5, **{**TINY, "lr": 1e-12}), resume=True, **QUIET)
    assert load_file(tuned.with_name("tuned.pt.state"), STATE_FORMAT)["started_from"] == started_from  # kept on
    after = load_file(tuned)["state_dict"]
    for key, value in start.items():
        if value.is_floating_point() and "running" not in key:  # batch-norm statistics do move
            torch.testing.assert_close(after[key], value, rtol=0, atol=1e-8)
    fresh = tmp_path / "fresh.pt"
    train(small_corpus, fresh, TrainConfig(epochs=1, seed=5, **{**TINY, "lr": 1e-12}), **QUIET)
    assert (load_file(fresh)["state_dict"]["post.weight"] - start["post.weight"]).abs().max() > 1e-3
    other = make_corpus(tmp_path / "other", SyntheticConfig(hours=0.1, seed=99), progress=False)
    with pytest.raises(UserError, match="first.pt was trained on another corpus.*init needs a checkpoint of the same corpus"):
        train(other, tmp_path / "x.pt", TrainConfig(epochs=1, **TINY), init=first, **QUIET)


def test_the_command_line_options_and_their_errors(small_corpus, tmp_path, capsys):
    from cli.main import main

    out = tmp_path / "adv.pt"
    assert main(["train", "--corpus", str(small_corpus), "--out", str(out), "--epochs", "1", "--batch-size", "16",
                 "--stride", "20", "--adversarial-weight", "0.2"]) == 0
    printed = capsys.readouterr().out
    assert " adv " in printed and " critic " in printed
    assert load_file(out)["train_config"]["adversarial_weight"] == 0.2
    for bad in ("-1", "nan", "inf"):
        assert main(["train", "--corpus", str(small_corpus), "--out", str(out), "--adversarial-weight", bad]) == 2
        assert "--adversarial-weight must be 0 (no critic) or a finite positive number" in capsys.readouterr().err
    assert main(["train", "--corpus", str(small_corpus), "--out", str(out), "--init", str(out), "--resume"]) == 2
    assert f"{out}.state did not start from a checkpoint; resume it without --init" in capsys.readouterr().err
    # a second stage resumed with its own command (--init and --resume): the same first stage only
    second, other = tmp_path / "second.pt", tmp_path / "other.pt"
    shutil.copy(out, other)
    torch.save({**torch.load(other, weights_only=False), "epoch": 99}, other)  # other bytes
    stage = ["train", "--corpus", str(small_corpus), "--out", str(second), "--epochs", "1", "--batch-size", "16",
             "--stride", "20", "--adversarial-weight", "0.2", "--lr", "2e-4"]
    assert main(stage + ["--init", str(out)]) == 0
    capsys.readouterr()
    assert main(stage + ["--init", str(out), "--resume"]) == 0
    assert "already trained for 1 epochs; nothing to do" in capsys.readouterr().out
    assert main(stage + ["--init", str(other), "--resume"]) == 2
    assert f"{second}.state started from {out} (SHA-256 {sha256(out)[:12]}), not {other}; resume with that --init, " \
        "or without one" in capsys.readouterr().err
    assert main(["train", "--corpus", str(small_corpus), "--out", str(tmp_path / "y.pt"),
                 "--init", str(tmp_path / "missing.pt")]) == 2
    assert "missing.pt: no such checkpoint" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "y.pt"), "--init", str(tmp_path)]) == 2
    assert f"{tmp_path} is a folder; expected a gesture-study seq2seq checkpoint file" in capsys.readouterr().err
    assert not (tmp_path / "y.pt").exists()


def test_keep_epochs_writes_every_epochs_checkpoint(small_corpus, tmp_path):
    """`--keep-epochs`: each epoch's own checkpoint beside the best one, to choose among them later
    (`evaluate --split val`); the last is the state's weights."""
    from model.seq2seq.generate import GestureGenerator

    out = tmp_path / "m.pt"
    train(small_corpus, out, TrainConfig(epochs=2, seed=1, **TINY), keep_epochs=True, **QUIET)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.epoch01.pt", "m.epoch02.pt", "m.pt", "m.pt.state"]
    first, second = load_file(tmp_path / "m.epoch01.pt"), load_file(tmp_path / "m.epoch02.pt")
    assert (first["epoch"], second["epoch"]) == (1, 2) and len(second["history"]) == 2
    state = load_file(tmp_path / "m.pt.state", STATE_FORMAT)
    for key, value in state["model"].items():
        torch.testing.assert_close(second["state_dict"][key], value, rtol=0, atol=0)
    assert not torch.equal(first["state_dict"]["post.weight"], second["state_dict"]["post.weight"])
    assert GestureGenerator(tmp_path / "m.epoch01.pt").generate("we hold the whole world", 2.0).poses.shape == (24, 8, 2)


def test_a_spectral_critic_holds_each_layers_spectral_norm_at_one_and_resumes_only_as_one(small_corpus, tmp_path):
    torch.manual_seed(0)
    critic, plain = MotionCritic(16, spectral=True), MotionCritic(16)
    with torch.no_grad():  # weights grown tenfold, as a critic's can over a long game
        for layer in critic.net:
            if isinstance(layer, torch.nn.Conv1d):
                layer.parametrizations.weight.original.mul_(10)
        for layer in plain.net:
            if isinstance(layer, torch.nn.Conv1d):
                layer.weight.mul_(10)
    windows = _windows(small_corpus)[:16]
    for _ in range(100):  # one power iteration per forward pass in training mode: an estimate that converges
        critic(windows)

    def norms(net):
        return [torch.linalg.matrix_norm(m.weight.detach().reshape(m.weight.shape[0], -1), ord=2).item()
                for m in net.net if isinstance(m, torch.nn.Conv1d)]
    assert norms(critic) == pytest.approx([1.0] * 4, abs=0.02)
    assert min(norms(plain)) > 5
    out = tmp_path / "s.pt"
    config = dict(seed=3, adversarial_weight=0.5, critic_norm="spectral", **TINY)
    train(small_corpus, out, TrainConfig(epochs=1, **config), **QUIET)
    with pytest.raises(UserError, match="s.pt.state's critic was trained with critic norm spectral; resume with the "
                                        "same critic_norm"):
        train(small_corpus, out, TrainConfig(epochs=2, **{**config, "critic_norm": "none"}), resume=True, **QUIET)
