"""Objective motion metrics of one clip or one feature set: MAE and diversity. FGD's feature model is `feature_model`'s, the Fréchet distance and GENEA's numerical
measures `numerical`'s.
"""

from __future__ import annotations

import numpy as np


def mae(predicted: np.ndarray, target: np.ndarray) -> float:
    """Mean absolute error over frames, joints and coordinates (shoulder widths)."""
    n = min(len(predicted), len(target))
    return float(np.mean(np.abs(predicted[:n] - target[:n])))


def diversity(features: np.ndarray, seed: int = 0) -> float:
    """Mean distance between each sample's features and those of a shuffled copy."""
    if len(features) < 2:
        return 0.0
    order = np.random.default_rng(seed).permutation(len(features))
    return float(np.linalg.norm(features - features[order], axis=1).mean())
