"""The dry-run loop: batch -> simulated workers -> ingest -> analyze recovers what was simulated."""


import numpy as np
import pandas as pd

import analysis
from analysis.simulate import PAPER_LIKE_EFFECTS
from cli.main import main
from study.batch import plan_batch
from test_batch_plan import study_and_manifest


def batch_of(tmp_path, participants: int):
    """A batch folder of the test study's plan for `participants` slots (its plan alone: simulate
    and ingest need no videos)."""
    study, manifest = study_and_manifest(tmp_path)
    batch = tmp_path / "batch"
    batch.mkdir()
    (batch / "batch.json").write_text(plan_batch(study, manifest, participants, "https://x").to_json())
    return batch


def test_the_loop_recovers_the_effects_and_catches_the_careless(tmp_path, capsys):
    batch = batch_of(tmp_path, 200)
    results = tmp_path / "results.csv"
    assert main(["simulate", str(batch), "--participants", "200", "--inattentive", "0.2", "--out", str(results),
                 "--seed", "3"]) == 0
    assert "SIMULATED" in capsys.readouterr().out
    assert main(["responses", "ingest", str(results), "--batch", str(batch), "--out", str(tmp_path / "r")]) == 0
    people = pd.read_csv(tmp_path / "r" / "participants.csv")
    rows = pd.read_csv(results)
    careless = set(rows.loc[rows["Answer.v1_impression"] == "ok", "AssignmentId"])
    assert 25 <= len(careless) <= 55
    excluded = set(people.loc[people["excluded"], "assignments"])
    caught = len(careless & excluded) / len(careless)
    wrongly = len(excluded - careless) / (len(people) - len(careless))
    assert caught == 1.0 and wrongly < 0.05  # every careless worker, few attentive ones
    responses = analysis.read_responses(tmp_path / "r" / "responses.parquet")
    kept = responses[responses["participant"].isin(people.loc[~people["excluded"], "participant"])]
    scores = analysis.index_scores(kept)
    for index, effects in PAPER_LIKE_EFFECTS.items():
        part = scores[scores["index"] == index]
        means = part.groupby("method")["score"].mean()
        se = part.groupby("method")["score"].sem()
        for a, b in (("ground_truth", "random"), ("proposed", "random"), ("proposed", "manual")):
            simulated = effects[a] - effects[b]
            measured = means[a] - means[b]
            # rounding to 1-5 shrinks differences a little; within 3 standard errors of the simulated one
            assert abs(measured - simulated) < 3 * np.hypot(se[a], se[b]) + 0.1, (index, a, b, measured, simulated)


def test_effects_given_on_the_command_line_are_the_ones_recovered(tmp_path, capsys):
    batch = batch_of(tmp_path, 100)
    results = tmp_path / "results.csv"
    assert main(["simulate", str(batch), "--participants", "100", "--out", str(results), "--noise", "0.3",
                 "--effects", "proposed=1.0", "likeability:random=-0.8", "correlation:manual=0.6"]) == 0
    assert main(["responses", "ingest", str(results), "--batch", str(batch), "--out", str(tmp_path / "r")]) == 0
    scores = analysis.index_scores(analysis.read_responses(tmp_path / "r" / "responses.parquet"))
    expected = {"anthropomorphism": {"proposed": 1.0}, "likeability": {"proposed": 1.0, "random": -0.8},
                "correlation": {"proposed": 1.0, "manual": 0.6}}
    for index, effects in expected.items():
        part = scores[scores["index"] == index]
        means, se = part.groupby("method")["score"].mean(), part.groupby("method")["score"].sem()
        for method in ("proposed", "random", "manual", "nearest_neighbour"):
            simulated = effects.get(method, 0.0) - 0.0  # ground truth has no effect: the baseline
            measured = means[method] - means["ground_truth"]
            assert abs(measured - simulated) < 3 * np.hypot(se[method], se["ground_truth"]) + 0.1, (index, method)
    capsys.readouterr()
    assert main(["simulate", str(batch), "--participants", "3", "--out", str(results), "--noise", "-1"]) == 2
    assert "--noise is a standard deviation in scale points, 0 to 10, not -1.0" in capsys.readouterr().err


def test_the_same_seed_writes_the_same_results_in_any_process(tmp_path):
    """Python's string hashing differs between processes; nothing simulated may depend on it (a
    demo rerun re-simulates and ingests the same file: other answers would be a conflict)."""
    import os
    import subprocess
    import sys

    study, manifest = study_and_manifest(tmp_path)
    batch = tmp_path / "batch"
    batch.mkdir()
    (batch / "batch.json").write_text(plan_batch(study, manifest, 10, "https://x").to_json())
    texts = []
    for hash_seed in ("1", "2", "3"):
        out = tmp_path / f"results{hash_seed}.csv"
        subprocess.run([sys.executable, "-m", "cli.main", "simulate", str(batch), "--out", str(out),
                        "--inattentive", "0.3"], check=True, capture_output=True,
                       env={**os.environ, "PYTHONHASHSEED": hash_seed})
        texts.append(out.read_text())
    assert texts[0] == texts[1] == texts[2] and texts[0].count("\n") == 11  # a header and one row per slot


def test_careless_participants_who_pass_the_checks_are_caught_and_careful_ones_kept():
    """The paper's design's rules against each kind of simulated careless participant
    (bench/bench_careless.py, which docs/study.md shows): straight-liners by the long-string and
    variability rules, random and pattern clickers by the opposed answers, the fast by their
    watching, the caricature by nearly everything; careful participants by none."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("bench_careless", Path(__file__).parents[1] / "bench" / "bench_careless.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    table = bench.careless_table(per_kind=30, seed=1).set_index("participants")
    assert table.loc["careful", "excluded (any rule)"] == 0
    assert table.loc["straight", "straight-lining"] == 1 and table.loc["straight", "low variability"] == 1
    assert table.loc["straight", "instructed response"] == 0 and table.loc["straight", "word question"] == 0
    assert table.loc["random", "inconsistent"] > 0.9 and table.loc["pattern", "inconsistent"] > 0.9
    assert table.loc["fast", "too fast"] == 1 and table.loc["fast", "inconsistent"] < 0.1
    assert table.loc["partial", "excluded (any rule)"] > 0.7
    assert (table.drop(index="careful")["excluded (any rule)"] > 0.7).all()


def test_careless_kinds_on_the_command_line_and_an_unknown_one(tmp_path, capsys):
    batch = batch_of(tmp_path, 40)
    results = tmp_path / "results.csv"
    assert main(["simulate", str(batch), "--participants", "40", "--out", str(results), "--inattentive", "1",
                 "--careless-kinds", "straight", "fast"]) == 0
    rows = pd.read_csv(results)
    items = [c for c in rows.columns if c.startswith("Answer.v1_") and c.split("_", 1)[1] not in
             ("seconds", "watched", "plays", "impression", "hidden", "muted")]
    straight = rows[items].nunique(axis=1) == 1
    assert straight.sum() == 20  # the kinds in turn: every other one straight-lines
    assert (rows.loc[~straight, "Answer.v1_watched"] < rows.loc[~straight, "Answer.v1_seconds"] * 1.01).all()
    assert main(["responses", "ingest", str(results), "--batch", str(batch), "--out", str(tmp_path / "r")]) == 0
    people = pd.read_csv(tmp_path / "r" / "participants.csv")
    assert people["excluded"].all() and people["reason"].str.contains("too little variability|too fast").all()
    capsys.readouterr()
    assert main(["simulate", str(batch), "--out", str(results), "--inattentive", "0.5", "--careless-kinds", "lazy"]) == 2
    assert ("--careless-kinds lazy: the likert design's careless participants are caricature, straight, random, "
            "pattern, fast, partial") in capsys.readouterr().err
