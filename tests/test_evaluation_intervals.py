"""The evaluation's intervals, paired differences, real-vs-real row and fixed feature model, on a
small corpus: a copy of ground truth differs from it by exactly nothing, a still pose is told
from people on every measure, a rerun gives the same numbers, and the feature model a result
names is the one it used."""

import json

import numpy as np
import pytest

from cli.main import main
from core.errors import UserError
from model.evaluation.feature_model import DEFAULT_PATH, MotionAutoencoder, feature_model, motion_windows
from model.evaluation.harness import FLOOR, evaluate_generators


def copy(clip, rng):
    return clip.motion.poses


def still(clip, rng):
    return np.repeat(clip.motion.poses.mean(axis=0, keepdims=True), len(clip.motion.poses), axis=0)


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """An hour of synthetic corpus: enough test clips (10) to halve for the real-vs-real row."""
    from model.synthetic.corpus import SyntheticConfig, make_corpus

    out = tmp_path_factory.mktemp("corpus") / "hour"
    make_corpus(out, SyntheticConfig(hours=1.0, seed=11), progress=False)
    return out


@pytest.fixture(scope="module")
def result(corpus):
    return evaluate_generators(corpus, {"copy": copy, "still": still}, progress=False, bootstrap=300, reference="copy")


def test_a_copy_of_ground_truth_differs_from_it_by_nothing(result):
    assert result.rows["copy"]["fgd"] == 0 and result.rows["copy"]["mae"] == 0
    for key, (difference, low, high) in result.differences["ground_truth"].items():
        assert difference == low == high == 0, key  # paired: every resample judges both on the same clips
    assert result.settings["reference"] == "copy" and result.settings["bootstrap"] == 300


def test_a_still_pose_is_told_from_people_and_its_intervals_hold_its_figures(result):
    still_row, intervals = result.rows["still"], result.intervals["still"]
    assert still_row["acceleration_ratio"] == 0 and still_row["speed_hellinger"] > 0.5
    for key in ("fgd", "mae", "pose_fd", "step_fd", "semantic"):
        low, high = intervals[key]
        assert low <= still_row[key] <= high, key
    difference, low, high = result.differences["still"]["fgd"]
    assert difference > 0 and low > 0  # further from people than the copy, beyond the resampling noise
    floor = result.rows[FLOOR]
    assert 0 < floor["fgd"] < still_row["fgd"] and floor["acceleration_ratio"] == pytest.approx(1, abs=0.2)
    assert "mae" not in floor and FLOOR not in result.differences
    assert len(still_row["joint_acceleration_ratio"]) == 8


def test_the_result_names_its_feature_model_and_reproduces(result, corpus):
    from core.cache import sha256

    assert result.settings["feature_model"] == f"default:{sha256(DEFAULT_PATH)[:12]}"
    again = evaluate_generators(corpus, {"copy": copy, "still": still}, progress=False, bootstrap=300, reference="copy")
    assert json.dumps(again.to_dict(), allow_nan=False) == json.dumps(result.to_dict(), allow_nan=False)
    assert result.to_dict()["rows"]["still"]["joint_acceleration_ratio"][1] is None  # the neck never moves
    refit = evaluate_generators(corpus, {"still": still}, progress=False, bootstrap=0, features="refit")
    assert refit.settings["feature_model"] == "refit:mlp32-e30-seed0" and not refit.intervals
    assert refit.rows["still"]["fgd"] != result.rows["still"]["fgd"]  # another feature model, another FGD
    assert refit.rows["still"]["step_fd"] == pytest.approx(result.rows["still"]["step_fd"], rel=1e-12)


def test_a_saved_feature_model_loads_as_it_was(tmp_path, small_corpus):
    from model.corpus.ted import load_corpus

    train = load_corpus(small_corpus, progress=False, splits=("train",)).split("train")
    windows = motion_windows([c.motion.poses for c in train])
    model = MotionAutoencoder(epochs=2).fit(windows)
    digest = model.save(tmp_path / "f.pt", {"corpus": "small", "clips": len(train), "windows": len(windows)})
    loaded, signature = feature_model(tmp_path / "f.pt", None)
    np.testing.assert_array_equal(loaded.features(windows[:50]), model.features(windows[:50]))
    assert signature == f"f.pt:{digest[:12]}"
    (tmp_path / "junk.pt").write_text("not a model")
    with pytest.raises(UserError, match=r"--feature-model .*junk.pt: not a feature model file \(UnpicklingError\); "
                                        r"make one with `gesture-study feature-model --out PATH`"):
        feature_model(tmp_path / "junk.pt", None)


def test_the_commands_refuse_bad_feature_models_and_outputs_in_one_line(tmp_path, capsys):
    assert main(["evaluate", "--feature-model", str(tmp_path / "missing.pt")]) == 2
    assert "missing.pt: no such file; give default, refit or a file made by `gesture-study feature-model" in \
        capsys.readouterr().err
    assert main(["evaluate", "--bootstrap", "-1"]) == 2
    assert "--bootstrap must be 0 (no intervals) or more resamples" in capsys.readouterr().err
    assert main(["feature-model", "--out", str(tmp_path)]) == 2
    assert f"--out {tmp_path} is a folder; give a file name" in capsys.readouterr().err
    assert main(["feature-model", "--out", str(tmp_path / "f.pt"), "--epochs", "0"]) == 2
    assert "--epochs must be at least 1" in capsys.readouterr().err and not (tmp_path / "f.pt").exists()
