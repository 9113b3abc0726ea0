"""The moving average of the weights over the training steps (`train --weight-average`)."""

import pytest
import torch

from core import UserError
from model.seq2seq.checkpoint import STATE_FORMAT, load_file
from model.seq2seq.network import NetworkConfig, Seq2SeqGesture
from model.seq2seq.train import TrainConfig, train
from test_train import TINY

QUIET = dict(progress=False, log=lambda *a: None)


def test_the_checkpoint_holds_the_average_of_every_steps_weights(small_corpus, tmp_path, monkeypatch):
    """The saved weights equal a moving average computed by hand from the weights after each
    optimizer step; the optimizer itself goes on with the network's own weights (the state's)."""
    steps = []
    adam_step = torch.optim.Adam.step

    def recording_step(self, *args, **kwargs):
        result = adam_step(self, *args, **kwargs)
        steps.append([p.detach().clone() for group in self.param_groups for p in group["params"]])
        return result

    monkeypatch.setattr(torch.optim.Adam, "step", recording_step)
    decay = 0.9
    out = tmp_path / "avg.pt"
    result = train(small_corpus, out, TrainConfig(epochs=2, seed=4, weight_average=decay, **TINY), **QUIET)
    assert len(steps) > 20
    average = steps[0]  # the first step's weights, then the moving average
    for weights in steps[1:]:
        average = [decay * a + (1 - decay) * w for a, w in zip(average, weights)]
    state = load_file(out.with_name("avg.pt.state"), STATE_FORMAT)
    saved = load_file(out)
    assert saved["epoch"] == 2 == len(result["history"])  # (the validation loss falls: the last epoch is kept)
    network = Seq2SeqGesture(NetworkConfig(**saved["network_config"]))
    names = [name for name, _ in network.named_parameters()]
    assert len(names) == len(average) and set(names) < set(saved["state_dict"])
    for name, by_hand, own in zip(names, average, steps[-1]):
        torch.testing.assert_close(saved["state_dict"][name], by_hand, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(state["model"][name], own, rtol=0, atol=0)
    assert (saved["state_dict"]["post.weight"] - state["model"]["post.weight"]).abs().max() > 1e-4
    assert saved["train_config"]["weight_average"] == decay
    # the batch norm's running statistics are averaged alike (they belong to the averaged weights)
    running = saved["state_dict"]["pre_norm.running_mean"]
    assert torch.isfinite(running).all() and not torch.equal(running, state["model"]["pre_norm.running_mean"])


def test_the_average_resumes_exactly_and_another_decay_is_refused(small_corpus, tmp_path):
    config = dict(seed=5, weight_average=0.95, adversarial_weight=0.5, **TINY)
    straight, split = tmp_path / "straight.pt", tmp_path / "split.pt"
    train(small_corpus, straight, TrainConfig(epochs=2, **config), **QUIET)
    train(small_corpus, split, TrainConfig(epochs=1, **config), **QUIET)
    with pytest.raises(UserError, match=r"split.pt.state averaged its weights with decay 0.95; "
                                        r"resume with the same weight_average \(0.95\)$"):
        train(tmp_path / "no corpus here", split, TrainConfig(epochs=2, **{**config, "weight_average": 0.0}),
              resume=True, **QUIET)
    lines = []
    train(small_corpus, split, TrainConfig(epochs=2, **config), resume=True, progress=False, log=lines.append)
    best = load_file(tmp_path / "split.pt.state", STATE_FORMAT)["history"][0]["val_loss"]
    assert f"resuming after epoch 1 (best validation loss so far {best:.5f})" in lines
    for name in ("straight", "split"):
        assert load_file(tmp_path / f"{name}.pt")["epoch"] == 2
    straight_state = load_file(tmp_path / "straight.pt.state", STATE_FORMAT)
    split_state = load_file(tmp_path / "split.pt.state", STATE_FORMAT)
    for part in ("model", "average", "critic"):
        for key, value in straight_state[part].items():
            torch.testing.assert_close(split_state[part][key], value, rtol=0, atol=0)
    for key, value in load_file(straight)["state_dict"].items():
        torch.testing.assert_close(load_file(split)["state_dict"][key], value, rtol=0, atol=0)
    # a run without an average resumed with one is refused too (its checkpoints so far are its own weights)
    plain = tmp_path / "plain.pt"
    train(small_corpus, plain, TrainConfig(epochs=1, **{**config, "weight_average": 0.0}), **QUIET)
    with pytest.raises(UserError, match="plain.pt.state averaged its weights with decay 0.0; resume with "
                                        "the same weight_average \\(0.0\\)"):
        train(small_corpus, plain, TrainConfig(epochs=2, **config), resume=True, **QUIET)


def test_the_command_line_option_and_its_errors(small_corpus, tmp_path, capsys):
    from cli.main import main

    out = tmp_path / "avg.pt"
    assert main(["train", "--corpus", str(small_corpus), "--out", str(out), "--epochs", "1", "--batch-size", "16",
                 "--stride", "20", "--select", "val_loss", "--weight-average", "0.99"]) == 0
    assert load_file(out)["train_config"]["weight_average"] == 0.99
    for bad in ("1", "-0.1", "nan", "1.5"):
        assert main(["train", "--corpus", str(small_corpus), "--out", str(tmp_path / "x.pt"),
                     "--weight-average", bad]) == 2
        assert "--weight-average is a decay per step from 0 (none) to below 1, such as 0.998" in capsys.readouterr().err
    assert not (tmp_path / "x.pt").exists()
