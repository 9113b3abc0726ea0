"""Objective evaluation on the test split: every method against ground truth.

A method here is any callable `(clip, rng) -> poses (T, 8, 2) at 12 fps` for the clip's transcript
and duration (`baselines.evaluation` wires the five methods in). Metrics: MAE to ground truth,
mean acceleration and jerk (and their ratio to ground truth's), diversity and FGD on autoencoder
features (`metrics`), and on the synthetic corpus the semantic check (`semantic`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from model.evaluation.metrics import MotionAutoencoder, diversity, frechet_distance, mae, mean_acceleration, mean_jerk, motion_windows
from model.evaluation.semantic import semantic_hits, train_classifier


@dataclass
class EvaluationResult:
    """Per-method figures and the settings that produced them."""

    rows: dict[str, dict]
    settings: dict = field(default_factory=dict)

    def table(self) -> str:
        columns = [("mae", "MAE", "{:.3f}"), ("acceleration", "accel", "{:.2f}"), ("acceleration_ratio", "accel/GT", "{:.2f}"),
                   ("jerk", "jerk", "{:.1f}"), ("jerk_ratio", "jerk/GT", "{:.2f}"), ("diversity", "diversity", "{:.2f}"),
                   ("fgd", "FGD", "{:.3f}"), ("semantic", "semantic", "{:.3f}")]
        width = max(len(n) for n in self.rows) + 2
        cells = {name: [(fmt.format(row[k]) if row.get(k) is not None else "-") for k, _, fmt in columns]
                 for name, row in self.rows.items()}
        # each column as wide as its widest cell (a diverging model's figures run to many digits)
        widths = [max([11] + [len(c[i]) + 2 for c in cells.values()]) for i in range(len(columns))]
        lines = ["method".ljust(width) + "".join(f"{h:>{w}}" for (_, h, _), w in zip(columns, widths))]
        for name, row_cells in cells.items():
            lines.append(name.ljust(width) + "".join(f"{c:>{w}}" for c, w in zip(row_cells, widths)))
        signature = "|".join(f"{k}:{v}" for k, v in self.settings.items())
        return "\n".join(lines + [f"settings: {signature}"])

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_generators(
    corpus_dir: str | Path,
    methods: dict[str, Callable],
    seed: int = 0,
    max_clips: int | None = None,
    progress: bool = True,
    corpus=None,
    split: str = "test",
) -> EvaluationResult:
    """Run each method on every clip of a split (the test split; "val" to choose among checkpoints
    without looking at the test) and compare with ground truth (`corpus`: the corpus at
    `corpus_dir`, when it is already loaded)."""
    return SplitJudge(corpus_dir, corpus, split, seed, max_clips).evaluate(methods, progress)


class SplitJudge:
    """The judges of one split, fitted once on the training split: the FGD feature model and, on
    the synthetic corpus, the gesture classifier; `evaluate(methods)` then runs each method on every
    clip of the split. Training uses one to judge each epoch's whole validation clips
    (`--select val_clip_fgd`) exactly as `gesture-study evaluate --split val` would."""

    def __init__(self, corpus_dir: str | Path, corpus=None, split: str = "test", seed: int = 0,
                 max_clips: int | None = None):
        from core.errors import UserError
        from model.synthetic.corpus import load_truth
        from model.corpus.ted import load_corpus

        corpus = corpus if corpus is not None else load_corpus(corpus_dir)
        if split not in ("test", "val"):
            raise UserError(f"the evaluation's split must be test or val, not {split!r}")
        train, self.clips = corpus.split("train"), corpus.split(split)[:max_clips]
        if not train or not self.clips:
            raise UserError(f"{corpus_dir}: evaluation needs a train split (for the feature model) and a {split} split")
        self.fps, self.seed = corpus.fps, seed
        self.autoencoder = MotionAutoencoder(seed=seed).fit(motion_windows([c.motion.poses for c in train]))
        truth_dir = Path(corpus_dir)
        self.lexicon = self.classifier = None
        if (truth_dir / "synthetic.json").exists():
            import json

            self.lexicon = json.loads((truth_dir / "synthetic.json").read_text())["gesture_lexicon"]
            self.classifier = train_classifier(train, load_truth(truth_dir, "train"))
        self.truth = [c.motion.poses for c in self.clips]
        self.truth_features = self.autoencoder.features(motion_windows(self.truth))
        self.truth_acceleration = float(np.mean([mean_acceleration(p, self.fps) for p in self.truth]))
        self.truth_jerk = float(np.mean([mean_jerk(p, self.fps) for p in self.truth]))
        self.settings = {"corpus": truth_dir.name, "split": split, "clips": len(self.clips), "fps": self.fps,
                         "seed": seed, "fgd_autoencoder": f"mlp{self.autoencoder.latent}-e{self.autoencoder.epochs}",
                         "semantic_window": "-0.2s..+1.0s"}

    def evaluate(self, methods: dict[str, Callable], progress: bool = True) -> EvaluationResult:
        """Ground truth's row and each method's, every method drawing from its own `default_rng(seed)`."""
        from tqdm import tqdm

        rows = {"ground_truth": self.row(self.truth, self.truth_features)}
        for name, method in methods.items():
            rng = np.random.default_rng(self.seed)
            poses = [np.asarray(method(c, rng)) for c in tqdm(self.clips, desc=name, disable=not progress, leave=False)]
            rows[name] = self.row(poses)
        return EvaluationResult(rows, dict(self.settings))

    def row(self, poses: list[np.ndarray], features: np.ndarray | None = None) -> dict:
        """One method's figures from its poses for every clip."""
        features = self.autoencoder.features(motion_windows(poses)) if features is None else features
        acc = float(np.mean([mean_acceleration(p, self.fps) for p in poses]))
        jerk = float(np.mean([mean_jerk(p, self.fps) for p in poses]))
        row = {
            "mae": float(np.mean([mae(p, c.motion.poses) for p, c in zip(poses, self.clips)])),
            "acceleration": acc, "acceleration_ratio": acc / self.truth_acceleration,
            "jerk": jerk, "jerk_ratio": jerk / self.truth_jerk,
            "diversity": diversity(features, self.seed),
            "fgd": frechet_distance(self.truth_features, features),
            "semantic": None,
        }
        if self.classifier is not None:
            counts = np.array([semantic_hits(p, c, self.lexicon, self.classifier) for p, c in zip(poses, self.clips)])
            row["semantic"] = float(counts[:, 0].sum() / max(counts[:, 1].sum(), 1))
            row["semantic_occurrences"] = int(counts[:, 1].sum())
        return row
