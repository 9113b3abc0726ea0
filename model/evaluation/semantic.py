"""The semantic check of the synthetic corpus: does a method's motion show the lexicon's gesture
around the words that call for it (arms wide on "big")?

The synthetic corpus's truth labels say which gesture each lexicon word was given; a gesture
classifier (linear discriminant analysis on standardised 2D poses) is trained on the training
split's labelled frames and then judges each method's motion around held-out lexicon words.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.synthetic.gestures import GESTURE_KINDS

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
