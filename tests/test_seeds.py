"""One recipe on several seeds (`train --seeds`): each seed's kept checkpoint judged on the
validation clips as `evaluate --split val` judges it, their mean and spread, and the goals."""

import json

import numpy as np
import pytest

from baselines.evaluation import evaluate_methods
from cli.main import main
from model.seq2seq.seeds import GOALS, seed_path, summary_path, train_seeds
from model.seq2seq.train import TrainConfig
from test_train import TINY


@pytest.fixture(scope="module")
def first_stage(small_corpus, tmp_path_factory):
    """Seeds 5 and 6 of a one-epoch recipe: (OUT, what train_seeds made)."""
    out = tmp_path_factory.mktemp("seeds") / "r.pt"
    return out, train_seeds(small_corpus, out, TrainConfig(epochs=1, **TINY), [5, 6], progress=False, log=lambda *a: None)


def test_each_seed_is_trained_and_judged_on_the_validation_clips(small_corpus, first_stage):
    out, made = first_stage
    assert [r["seed"] for r in made["runs"]] == [5, 6] and made["split"] == "val"
    assert json.loads(summary_path(out).read_text()) == made
    for run in made["runs"]:
        again = evaluate_methods(small_corpus, seed_path(out, run["seed"]), methods=("proposed",), split="val",
                                 bootstrap=0, progress=False).rows["proposed"]
        assert run["fgd"] == again["fgd"] and run["semantic"] == again["semantic"]
    fgd = [r["fgd"] for r in made["runs"]]
    assert made["summary"]["fgd"] == {"mean": pytest.approx(np.mean(fgd)), "sd": pytest.approx(np.std(fgd, ddof=1)),
                                      "min": min(fgd), "max": max(fgd)}
    assert fgd[0] != fgd[1]  # the seeds make different networks
    assert made["goals"] == {goal: test(made["runs"]) for goal, test in GOALS.items()}
    assert made["goals"]["mean FGD at most 1.0"] == (np.mean(fgd) <= 1.0)
    assert "seed" not in made["config"] and made["config"]["epochs"] == 1


def test_the_arms_are_also_judged_against_what_the_pose_space_keeps(small_corpus, first_stage):
    from core.skeleton import JOINTS
    from model.corpus.ted import load_corpus
    from model.seq2seq.generate import GestureGenerator

    def acceleration(poses):  # each joint's mean |second difference| (the frame rate cancels in a ratio)
        return np.linalg.norm(np.diff(poses, 2, axis=0), axis=-1).mean(axis=0)

    clips = load_corpus(small_corpus, progress=False).split("val")
    out, made = first_stage
    for run in made["runs"]:
        pca = GestureGenerator(seed_path(out, run["seed"])).pca
        own = np.mean([acceleration(c.motion.poses) for c in clips], axis=0)
        kept = np.mean([acceleration(pca.inverse_transform(pca.transform(c.motion.poses))) for c in clips], axis=0)
        assert set(run["pose_space_arm_acceleration_ratio"]) == set(run["arm_acceleration_ratio"]) == {
            j for j in JOINTS if j.split("_")[-1] in ("shoulder", "elbow", "wrist")}
        for joint, ratio in run["pose_space_arm_acceleration_ratio"].items():
            i = JOINTS.index(joint)
            assert ratio == pytest.approx(kept[i] / own[i], rel=1e-5)
            assert run["arm_acceleration_of_pose_space"][joint] == pytest.approx(run["arm_acceleration_ratio"][joint] / ratio)
        assert 0 < min(run["pose_space_arm_acceleration_ratio"].values()) < 1.0  # the PCA drops some of the motion
    goal = "every arm joint's accel within 0.7-1.3 of the pose space's own on every seed"
    assert made["goals"][goal] == all(0.7 <= x <= 1.3 for r in made["runs"] for x in r["arm_acceleration_of_pose_space"].values())


def test_a_second_stage_starts_each_seed_from_its_own_first_stage(small_corpus, first_stage, tmp_path):
    import shutil

    from core.errors import UserError
    from model.seq2seq.checkpoint import load_file

    first, second = first_stage[0], tmp_path / "second.pt"
    made = train_seeds(small_corpus, second, TrainConfig(epochs=1, **{**TINY, "lr": 2e-4}), [5, 6], progress=False,
                       log=lambda *a: None, init=first)
    for run in made["runs"]:
        own = seed_path(first, run["seed"])
        assert run["init"] == str(own)
        assert load_file(seed_path(second, run["seed"]))["started_from"]["checkpoint"] == str(own)
    partial = tmp_path / "partial" / first.name
    partial.parent.mkdir()
    shutil.copy(seed_path(first, 5), seed_path(partial, 5))
    with pytest.raises(UserError, match=f"the first stage has some seeds' checkpoints but not {seed_path(partial, 6)}"):
        train_seeds(small_corpus, tmp_path / "third.pt", TrainConfig(epochs=1, **TINY), [5, 6], init=partial)


def test_the_seeds_option_refuses_bad_lists_in_one_line(tmp_path, capsys):
    for text, message in (("1,1", "'1,1': each seed once"), ("0,a", "'0,a': write seeds as whole numbers with commas")):
        with pytest.raises(SystemExit) as stop:
            main(["train", "--out", str(tmp_path / "r.pt"), "--seeds", text])
        assert stop.value.code == 2 and message in capsys.readouterr().err
