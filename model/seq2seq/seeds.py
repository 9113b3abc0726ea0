"""One recipe on several seeds (`gesture-study train --seeds 0,1,2`): a recipe is judged by what it
gives on any seed, not by its luckiest one.

Each seed trains as `train` does (OUT with `.seedN` before its suffix) and its kept checkpoint is
then judged on the validation clips, as `gesture-study evaluate --split val` judges them (the
shipped feature model, no intervals); the test split is not looked at. The summary (mean, SD,
range over the seeds) and each seed's figures go to OUT with `.seeds.json` for its suffix, and
`goals` says which of the recipe goals hold on every seed. Beside each arm joint's accel/GT stands
the same ratio for people's own validation clips sent through the checkpoint's pose space (its
PCA and back): a network generating in that space cannot move a joint faster, so the shoulders'
goal is also judged against that ceiling (the paper's 10 components keep about a third of the
shoulders' acceleration). A second stage (`--init FIRST`) starts
each seed from its own first stage, FIRST with `.seedN`, when the first stage was a `--seeds` run.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from core.skeleton import JOINTS

FIGURES = ("fgd", "semantic", "acceleration_ratio", "jerk_ratio", "step_fd", "speed_hellinger", "cca")
ARMS = [i for i, joint in enumerate(JOINTS) if joint.split("_")[-1] in ("shoulder", "elbow", "wrist")]
# the recipe goals, on the validation clips: (what, test of the seeds' figures)
GOALS = {
    "mean FGD at most 1.0": lambda runs: np.mean([r["fgd"] for r in runs]) <= 1.0,
    "no seed's FGD above 1.3": lambda runs: max(r["fgd"] for r in runs) <= 1.3,
    "semantic check at least 0.55 on every seed": lambda runs: min(r["semantic"] for r in runs) >= 0.55,
    "every arm joint's accel/GT within 0.7-1.3 on every seed":
        lambda runs: all(0.7 <= x <= 1.3 for r in runs for x in r["arm_acceleration_ratio"].values()),
    "every arm joint's accel within 0.7-1.3 of the pose space's own on every seed":
        lambda runs: all(0.7 <= x <= 1.3 for r in runs for x in r["arm_acceleration_of_pose_space"].values()),
}


def through_pose_space(pca):
    """A method for `SplitJudge.evaluate`: each clip's own motion through `pca` and back (its
    components clipped as in training), what a network generating in that space could at best
    reproduce of it."""
    return lambda clip, rng: pca.inverse_transform(pca.transform(clip.motion.poses))


def seed_path(out: str | Path, seed: int) -> Path:
    out = Path(out)
    return out.with_name(f"{out.stem}.seed{seed}{out.suffix}")


def summary_path(out: str | Path) -> Path:
    return Path(out).with_suffix(".seeds.json")


def seed_inits(init: str | Path | None, seeds: list[int]) -> dict[int, Path | None]:
    """The checkpoint each seed starts from: `init`'s own seed (`seed_path(init, seed)`) where a
    `--seeds` run made one for every seed, else `init` itself for all of them."""
    from core.errors import UserError

    if init is None:
        return {seed: None for seed in seeds}
    own = {seed: seed_path(init, seed) for seed in seeds}
    if all(path.exists() for path in own.values()):
        return own
    if any(path.exists() for path in own.values()):
        missing = ", ".join(str(path) for path in own.values() if not path.exists())
        raise UserError(f"{{param}} {init}: the first stage has some seeds' checkpoints but not {missing}; "
                        "train those seeds first, or name one checkpoint for all", param="init")
    return {seed: Path(init) for seed in seeds}


def train_seeds(corpus, out: str | Path, config, seeds: list[int], progress: bool = True, log=print,
                init: str | Path | None = None, **train_options) -> dict:
    """Train `config` once per seed and judge each kept checkpoint on the validation clips; returns
    (and writes to `summary_path(out)`) each seed's figures, their mean, SD and range, and the goals.
    `init`: the checkpoint to start from (each seed its own, see `seed_inits`)."""
    from core.paths import write_text_atomically
    from model.corpus.source import CorpusSource
    from model.evaluation.harness import SplitJudge
    from model.seq2seq.generate import GestureGenerator
    from model.seq2seq.train import train

    inits = seed_inits(init, seeds)
    source = CorpusSource.of(corpus)
    judge = SplitJudge(source.location(progress), source.load(progress), "val")  # what `evaluate --split val` uses
    runs, ceilings = [], {}
    for seed in seeds:
        path = seed_path(out, seed)
        log(f"seed {seed}: training {path}" + (f" from {inits[seed]}" if inits[seed] else ""))
        trained = train(source, path, replace(config, seed=seed), progress=progress, log=log, init=inits[seed],
                        **train_options)
        generator = GestureGenerator(path)
        row = judge.evaluate({"proposed": lambda clip, rng: generator.generate(clip.transcript, clip.motion.duration).poses},
                             progress=progress).rows["proposed"]
        pca = generator.pca  # the corpus's (the seeds share it): its ceiling judged once
        key = pca.mean.tobytes() + pca.components.tobytes()
        if key not in ceilings:
            ceilings[key] = judge.evaluate({"pose_space": through_pose_space(pca)},
                                           progress=False).rows["pose_space"]["joint_acceleration_ratio"]
        ceiling = ceilings[key]
        runs.append({"seed": seed, "checkpoint": str(path), "epoch": generator.info["epoch"], "best_by": trained["best_by"],
                     "init": str(inits[seed]) if inits[seed] else None,
                     **{k: row[k] for k in FIGURES if row.get(k) is not None},
                     "arm_acceleration_ratio": {JOINTS[i]: row["joint_acceleration_ratio"][i] for i in ARMS},
                     "pose_space_arm_acceleration_ratio": {JOINTS[i]: ceiling[i] for i in ARMS},
                     "arm_acceleration_of_pose_space": {JOINTS[i]: row["joint_acceleration_ratio"][i] / ceiling[i]
                                                        for i in ARMS}})
    summary = {k: {"mean": float(np.mean([r[k] for r in runs])), "sd": float(np.std([r[k] for r in runs], ddof=1))
                   if len(runs) > 1 else 0.0, "min": float(min(r[k] for r in runs)), "max": float(max(r[k] for r in runs))}
               for k in FIGURES if all(k in r for r in runs)}
    made = {"split": "val", "seeds": list(seeds), "config": {k: v for k, v in config.to_dict().items() if k != "seed"},
            "runs": runs, "summary": summary, "goals": {goal: bool(test(runs)) for goal, test in GOALS.items()}}
    write_text_atomically(summary_path(out), json.dumps(made, indent=1))
    return made


def seeds_table(made: dict) -> str:
    """Each seed's validation figures, their mean (SD) and range, and the goals."""
    header = ["seed", "epoch", "FGD", "semantic", "accel/GT", "step FD", "arms' accel/GT", "of pose space"]
    lines = ["  ".join(f"{h:>14}" for h in header)]
    for r in made["runs"]:
        arms, ceiling = r["arm_acceleration_ratio"].values(), r["arm_acceleration_of_pose_space"].values()
        lines.append("  ".join(f"{c:>14}" for c in (r["seed"], r["epoch"], f"{r['fgd']:.3f}", f"{r['semantic']:.3f}",
                                                   f"{r['acceleration_ratio']:.2f}", f"{r['step_fd']:.2f}",
                                                   f"{min(arms):.2f}-{max(arms):.2f}",
                                                   f"{min(ceiling):.2f}-{max(ceiling):.2f}")))
    s = made["summary"]
    lines.append("  ".join(f"{c:>14}" for c in ("mean (SD)", "", *(f"{s[k]['mean']:.3f} ({s[k]['sd']:.3f})" for k in
                                                                  ("fgd", "semantic", "acceleration_ratio", "step_fd")), "", "")))
    lines.append(f"on the validation clips, seeds {', '.join(map(str, made['seeds']))}; goals: " +
                 "; ".join(f"{goal}: {'met' if ok else 'NOT met'}" for goal, ok in made["goals"].items()))
    return "\n".join(lines)
