"""Objective evaluation on the test split: every method against ground truth.

A method here is any callable `(clip, rng) -> poses (T, 8, 2) at 12 fps` for the clip's transcript
and duration. Metrics: MAE to ground truth, mean acceleration and jerk (and their ratio to ground
truth's), diversity and FGD on autoencoder features, and - on the synthetic corpus, whose truth
labels say which gesture each lexicon word was given - a semantic check: how often the lexicon's
gesture appears around held-out words that call for it (arms wide on "big"), as judged by a
gesture classifier trained on the training split's labelled 2D poses.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from model.metrics import MotionAutoencoder, diversity, frechet_distance, mae, mean_acceleration, mean_jerk, motion_windows
from model.synthetic_motion import GESTURE_KINDS

LEXICAL_KINDS = ("self", "other", "wide", "raise", "negate", "hold")


@dataclass
class GestureClassifier:
    """Linear discriminant analysis on 2D poses: which lexical gesture (or none) a frame shows."""

    classes: tuple[str, ...] = ("none",) + LEXICAL_KINDS
    means: np.ndarray | None = None
    precision: np.ndarray | None = None
    log_prior: np.ndarray | None = None

    def fit(self, poses: np.ndarray, labels: np.ndarray) -> "GestureClassifier":
        x = poses.reshape(len(poses), -1).astype(np.float64)
        counts = np.bincount(labels, minlength=len(self.classes))
        # A class without training frames keeps a zero mean and prior 0 (log -inf): never predicted.
        self.means = np.stack([x[labels == k].mean(axis=0) if counts[k] else np.zeros(x.shape[1])
                               for k in range(len(self.classes))])
        centred = x - self.means[labels]
        cov = centred.T @ centred / len(x) + 1e-4 * np.eye(x.shape[1])
        self.precision = np.linalg.inv(cov)
        with np.errstate(divide="ignore"):
            self.log_prior = np.log(counts / len(labels))
        return self

    def predict(self, poses: np.ndarray) -> np.ndarray:
        x = poses.reshape(len(poses), -1).astype(np.float64)
        w = self.means @ self.precision
        scores = x @ w.T - 0.5 * np.sum(w * self.means, axis=1) + self.log_prior
        return scores.argmax(axis=1)


def standardise(poses: np.ndarray, floor: float = 0.02) -> np.ndarray:
    """Each coordinate of a sequence to zero mean and unit spread over time (spread floored, in
    shoulder widths, so a still sequence stays still). The semantic check judges what a method's
    gestures do, not their size: size is what acceleration, jerk and FGD report."""
    return (poses - poses.mean(axis=0)) / np.maximum(poses.std(axis=0), floor)


def frame_labels(clip, truth) -> np.ndarray:
    """The truth's gesture labels at the clip's frame rate, as classifier classes: 0 none, else
    1 + index in LEXICAL_KINDS for frames in the stroke or hold of a lexical gesture."""
    source = np.round(np.arange(len(clip.motion)) * len(truth.kinds) / len(clip.motion)).astype(int)
    source = np.clip(source, 0, len(truth.kinds) - 1)
    kinds, phases = truth.kinds[source], truth.phases[source]
    out = np.zeros(len(source), dtype=np.int64)
    for i, kind in enumerate(LEXICAL_KINDS, start=1):
        out[(kinds == GESTURE_KINDS.index(kind)) & np.isin(phases, (2, 3))] = i
    return out


def train_classifier(clips, truths) -> GestureClassifier:
    poses = np.concatenate([standardise(c.motion.poses) for c in clips])
    labels = np.concatenate([frame_labels(c, truths[c.key]) for c in clips])
    return GestureClassifier().fit(poses, labels)


def semantic_hits(poses: np.ndarray, clip, lexicon: dict[str, str], classifier: GestureClassifier,
                  before: float = 0.2, after: float = 1.0) -> tuple[int, int]:
    """(hits, occurrences): lexicon words whose gesture is detected within [start - before,
    start + after] seconds of the word in `poses`."""
    fps = clip.motion.fps
    predicted = classifier.predict(standardise(poses))
    hits = total = 0
    for word in clip.transcript:
        kind = lexicon.get(word.text.lower())
        if kind not in LEXICAL_KINDS:
            continue
        a, b = max(0, int((word.start - before) * fps)), int((word.start + after) * fps) + 1
        total += 1
        hits += bool(np.any(predicted[a:b] == 1 + LEXICAL_KINDS.index(kind)))
    return hits, total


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
        lines = ["method".ljust(width) + "".join(f"{h:>11}" for _, h, _ in columns)]
        for name, row in self.rows.items():
            cells = [(fmt.format(row[k]) if row.get(k) is not None else "-") for k, _, fmt in columns]
            lines.append(name.ljust(width) + "".join(f"{c:>11}" for c in cells))
        signature = "|".join(f"{k}:{v}" for k, v in self.settings.items())
        return "\n".join(lines + [f"settings: {signature}"])

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_methods(
    corpus_dir: str | Path,
    methods: dict[str, Callable],
    seed: int = 0,
    max_clips: int | None = None,
    progress: bool = True,
    corpus=None,
) -> EvaluationResult:
    """Run each method on every test clip and compare with ground truth (`corpus`: the corpus at
    `corpus_dir`, when it is already loaded)."""
    from tqdm import tqdm

    from model.errors import UserError
    from model.synthetic_corpus import load_truth
    from model.ted import load_corpus

    corpus = corpus if corpus is not None else load_corpus(corpus_dir)
    train, test = corpus.split("train"), corpus.split("test")[:max_clips]
    if not train or not test:
        raise UserError(f"{corpus_dir}: evaluation needs a train split (for the feature model) and a test split")
    fps = corpus.fps
    autoencoder = MotionAutoencoder(seed=seed).fit(motion_windows([c.motion.poses for c in train]))
    truth_dir = Path(corpus_dir)
    synthetic = (truth_dir / "synthetic.json").exists()
    if synthetic:
        import json

        lexicon = json.loads((truth_dir / "synthetic.json").read_text())["gesture_lexicon"]
        classifier = train_classifier(train, load_truth(truth_dir, "train"))

    generated = {"ground_truth": [c.motion.poses for c in test]}
    for name, method in methods.items():
        rng = np.random.default_rng(seed)
        generated[name] = [np.asarray(method(c, rng)) for c in tqdm(test, desc=name, disable=not progress, leave=False)]

    gt_features = autoencoder.features(motion_windows(generated["ground_truth"]))
    gt_acc = np.mean([mean_acceleration(p, fps) for p in generated["ground_truth"]])
    gt_jerk = np.mean([mean_jerk(p, fps) for p in generated["ground_truth"]])
    rows = {}
    for name, poses in generated.items():
        features = gt_features if name == "ground_truth" else autoencoder.features(motion_windows(poses))
        acc = float(np.mean([mean_acceleration(p, fps) for p in poses]))
        jerk = float(np.mean([mean_jerk(p, fps) for p in poses]))
        row = {
            "mae": float(np.mean([mae(p, c.motion.poses) for p, c in zip(poses, test)])),
            "acceleration": acc, "acceleration_ratio": acc / gt_acc,
            "jerk": jerk, "jerk_ratio": jerk / gt_jerk,
            "diversity": diversity(features, seed),
            "fgd": frechet_distance(gt_features, features),
            "semantic": None,
        }
        if synthetic:
            counts = np.array([semantic_hits(p, c, lexicon, classifier) for p, c in zip(poses, test)])
            row["semantic"] = float(counts[:, 0].sum() / max(counts[:, 1].sum(), 1))
            row["semantic_occurrences"] = int(counts[:, 1].sum())
        rows[name] = row
    settings = {"corpus": Path(corpus_dir).name, "split": "test", "clips": len(test), "fps": fps, "seed": seed,
                "fgd_autoencoder": f"mlp{autoencoder.latent}-e{autoencoder.epochs}", "semantic_window": "-0.2s..+1.0s"}
    return EvaluationResult(rows, settings)
