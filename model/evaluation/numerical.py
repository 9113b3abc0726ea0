"""GENEA's numerical measures of motion, kept per clip so that a bootstrap over clips is a sum.

GENEA's numerical evaluations (Kucherenko et al. 2021; `genea_numerical_evaluations`) report,
beside FGD, each joint's mean acceleration and jerk, histograms of the joints' speeds and
accelerations compared with ground truth's by the Hellinger distance, and the first canonical
correlation between the generated and the true poses. This module computes each from one
method's clips (`clip_statistics`) into per-clip sums, and each measure from a weighting of the
clips (`measures`): the weights all 1 give the measure, a bootstrap resample's counts give it on
that resample. Units are this toolkit's: shoulder widths, seconds, 12 fps.

Where it departs from GENEA's code: speeds above the last bin are counted in an overflow bin
(GENEA drops them, so a method moving too fast would look closer to people); the Fréchet
distances are computed from the symmetric square root (below), so there is no imaginary part to
drop; the canonical correlation is computed in closed form from the pooled covariance (the
first singular value of the whitened cross-covariance: what sklearn's CCA with one component
converges to, tested), which lets a resample reuse the per-clip sums.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.skeleton import JOINTS

SPEED_BIN, SPEED_TOP = 0.1, 6.0  # shoulder widths / s: bins of the speed histogram, its top (then overflow)
ACCELERATION_BIN, ACCELERATION_TOP = 2.0, 120.0  # shoulder widths / s^2
STEP_WINDOW = 5  # frame-to-frame steps per window of the step FD (0.42 s at 12 fps: 80 numbers, few enough for ~1,000 windows)
ROUNDING = 1e-6  # a Fréchet distance or eigenvalue below -ROUNDING x the covariances' scale is an error, not rounding


class FrechetError(ValueError):
    """The covariances are not positive semi-definite beyond rounding."""


def frechet_from_moments(mu_a, cov_a, mu_b, cov_b) -> float:
    """The Fréchet distance of two Gaussians, |mu_a - mu_b|^2 + tr(A + B - 2 (A B)^1/2).

    tr (A B)^1/2 is the sum of the square roots of the eigenvalues of A^1/2 B A^1/2, a symmetric
    positive semi-definite matrix: real and non-negative up to rounding, so nothing imaginary is
    dropped (scipy's sqrtm of the non-symmetric A B leaves imaginary parts that FID code
    discards). An eigenvalue or a distance below -1e-6 of the covariances' trace raises."""
    if np.array_equal(mu_a, mu_b) and np.array_equal(cov_a, cov_b):
        return 0.0  # one distribution (the route below leaves about 1e-13 of rounding)
    return _frechet(mu_a, cov_a, square_root(cov_a, float(np.trace(cov_b))), mu_b, cov_b)


def square_root(cov: np.ndarray, other_trace: float = 0.0) -> np.ndarray:
    """A^1/2 of a covariance (FrechetError when an eigenvalue is below -1e-6 of the trace of A plus
    `other_trace`, the scale the Fréchet distance is judged at)."""
    scale = max(float(np.trace(cov)) + other_trace, np.finfo(float).tiny)
    w, V = np.linalg.eigh(cov)
    if w.min() < -ROUNDING * scale:
        raise FrechetError(f"a covariance has eigenvalue {w.min():.3g}: not a covariance")
    return (V * np.sqrt(np.clip(w, 0, None))) @ V.T


def _frechet(mu_a, cov_a, root_a, mu_b, cov_b) -> float:
    scale = max(float(np.trace(cov_a) + np.trace(cov_b)), np.finfo(float).tiny)
    lam = np.linalg.eigvalsh(root_a @ cov_b @ root_a)
    if lam.min() < -ROUNDING * scale ** 2:
        raise FrechetError(f"A^1/2 B A^1/2 has eigenvalue {lam.min():.3g}: a covariance is not one")
    distance = float(np.sum((mu_a - mu_b) ** 2) + np.trace(cov_a) + np.trace(cov_b) - 2 * np.sqrt(np.clip(lam, 0, None)).sum())
    if distance < -ROUNDING * scale:
        raise FrechetError(f"Fréchet distance {distance:.3g} < 0 beyond rounding")
    return max(distance, 0.0)  # equal sets leave about -1e-15 x the scale


def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Fréchet distance between Gaussians fitted to two feature sets (N, d)."""
    cov_a, cov_b = np.atleast_2d(np.cov(a, rowvar=False)), np.atleast_2d(np.cov(b, rowvar=False))
    return frechet_from_moments(a.mean(axis=0), cov_a, b.mean(axis=0), cov_b)


@dataclass
class Moments:
    """Per clip: the count, sum and sum of outer products of its rows, (C,), (C, d), (C, d, d)."""

    n: np.ndarray
    total: np.ndarray
    outer: np.ndarray
    # ground truth's side of a Fréchet distance is the same for every method judged on one weighting
    # of the clips: its mean, covariance and square root for the last weights asked (their bytes)
    _rooted: tuple = field(default=(None, None), init=False, repr=False, compare=False)

    @classmethod
    def of(cls, rows_per_clip: list[np.ndarray], d: int) -> "Moments":
        rows = [np.asarray(r, np.float64).reshape(-1, d) for r in rows_per_clip]
        return cls(np.array([len(r) for r in rows], float), np.stack([r.sum(axis=0) for r in rows]),
                   np.stack([r.T @ r for r in rows]))

    def gaussian(self, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean and covariance (ddof 1) of the rows of the clips, each clip counted `weights` times."""
        n = weights @ self.n
        mean = weights @ self.total / n
        cov = (np.tensordot(weights, self.outer, axes=1) - n * np.outer(mean, mean)) / (n - 1)
        return mean, cov

    def rooted(self, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`gaussian(weights)` and the covariance's square root, kept for the last weights asked."""
        key = weights.tobytes()
        if self._rooted[0] != key:
            mean, cov = self.gaussian(weights)
            self._rooted = (key, (mean, cov, square_root(cov)))
        return self._rooted[1]


def weighted_frechet(truth: Moments, truth_weights: np.ndarray, b: Moments, b_weights: np.ndarray) -> float:
    """The Fréchet distance of two clip sets' rows, the clips counted by their weights; NaN when
    either has fewer than two rows (clips shorter than a window have none). Ground truth comes
    first: its square root is computed once per weighting, however many methods are judged on it
    (in a bootstrap, a sixth of the eigen-decompositions)."""
    if truth_weights @ truth.n < 2 or b_weights @ b.n < 2:
        return float("nan")
    mu_a, cov_a, root_a = truth.rooted(truth_weights)
    mu_b, cov_b = b.gaussian(b_weights)
    if np.array_equal(mu_a, mu_b) and np.array_equal(cov_a, cov_b):
        return 0.0
    return _frechet(mu_a, cov_a, root_a, mu_b, cov_b)


def _norms(poses: np.ndarray, order: int, fps: float) -> np.ndarray:
    """(frames - order, joints): each joint's speed (order 1), acceleration (2) or jerk (3)."""
    if len(poses) <= order:
        return np.zeros((0, poses.shape[1]))
    return np.linalg.norm(np.diff(poses, n=order, axis=0), axis=-1) * fps ** order


def histogram(values: np.ndarray, width: float, top: float) -> np.ndarray:
    """Counts in bins of `width` from 0 to `top`, then one bin for everything above."""
    edges = np.r_[np.arange(0, top + width / 2, width), np.inf]
    return np.histogram(values, bins=edges)[0].astype(float)


def hellinger(p_counts: np.ndarray, q_counts: np.ndarray) -> float:
    """Hellinger distance sqrt(1 - sum sqrt(p q)) of two histograms' shares (GENEA's formula)."""
    p, q = p_counts / p_counts.sum(), q_counts / q_counts.sum()
    return float(np.sqrt(max(1.0 - np.sum(np.sqrt(p * q)), 0.0)))


def step_windows(poses: np.ndarray, fps: float, length: int = STEP_WINDOW) -> np.ndarray:
    """Windows of `length` frame-to-frame steps (N, length * 16), in shoulder widths / s, every `length` frames."""
    steps = np.diff(poses, axis=0).reshape(len(poses) - 1, -1) * fps if len(poses) > 1 else np.zeros((0, poses[0].size))
    starts = range(0, len(steps) - length + 1, length)
    return np.stack([steps[s:s + length].ravel() for s in starts]) if len(starts) else np.zeros((0, length * steps.shape[1]))


@dataclass
class ClipStatistics:
    """One method's clips, reduced to what every measure needs, per clip."""

    acceleration: np.ndarray  # (C, J) each joint's mean acceleration in the clip
    jerk: np.ndarray  # (C, J)
    speed_counts: np.ndarray  # (C, bins) the clip's joints' speeds, pooled over joints
    acceleration_counts: np.ndarray  # (C, bins)
    poses: Moments  # frames' 16 coordinates
    steps: Moments  # step windows
    paired: Moments | None  # [generated, true] coordinates of the same frame, for the canonical correlation


def clip_statistics(poses: list[np.ndarray], fps: float, truth: list[np.ndarray] | None = None) -> ClipStatistics:
    """The per-clip sums of `poses` (a method's clips, (T, J, 2) each); `truth`: the same clips'
    ground truth, paired frame by frame (each cut to the shorter) for the canonical correlation."""
    d = poses[0][0].size

    def per_joint_mean(order):
        return np.stack([m.mean(axis=0) if len(m) else np.zeros(len(JOINTS)) for m in (_norms(p, order, fps) for p in poses)])

    paired = None
    if truth is not None:
        paired = Moments.of([np.c_[p[:min(len(p), len(t))].reshape(-1, d), t[:min(len(p), len(t))].reshape(-1, d)]
                             for p, t in zip(poses, truth)], 2 * d)
    return ClipStatistics(
        acceleration=per_joint_mean(2), jerk=per_joint_mean(3),
        speed_counts=np.stack([histogram(_norms(p, 1, fps), SPEED_BIN, SPEED_TOP) for p in poses]),
        acceleration_counts=np.stack([histogram(_norms(p, 2, fps), ACCELERATION_BIN, ACCELERATION_TOP) for p in poses]),
        poses=Moments.of([p.reshape(len(p), -1) for p in poses], d),
        steps=Moments.of([step_windows(p, fps) for p in poses], STEP_WINDOW * d),
        paired=paired)


def canonical_correlation(moments: Moments, weights: np.ndarray, d: int) -> float:
    """The first canonical correlation between the first d and the last d columns: the largest
    singular value of Sxx^-1/2 Sxy Syy^-1/2 (constant columns left out, as GENEA's code does)."""
    _, cov = moments.gaussian(weights)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    keep = sd > 1e-8 * max(sd.max(), np.finfo(float).tiny)
    x, y = np.flatnonzero(keep[:d]), d + np.flatnonzero(keep[d:])
    if not len(x) or not len(y):
        return float("nan")

    def inverse_root(S):
        w, V = np.linalg.eigh(S)
        w = np.clip(w, w.max() * 1e-12, None)
        return (V / np.sqrt(w)) @ V.T

    whitened = inverse_root(cov[np.ix_(x, x)]) @ cov[np.ix_(x, y)] @ inverse_root(cov[np.ix_(y, y)])
    return float(min(np.linalg.svd(whitened, compute_uv=False)[0], 1.0))


def _weighted_sd(values: np.ndarray, weights: np.ndarray) -> float:
    mean = weights @ values / weights.sum()
    return float(np.sqrt(weights @ (values - mean) ** 2 / weights.sum()))


def measures(s: ClipStatistics, truth: ClipStatistics, weights: np.ndarray, truth_weights: np.ndarray | None = None) -> dict:
    """Every numerical measure of a method's clips against ground truth's, the clips counted
    `weights` times (ground truth's `truth_weights`, default the same: a paired resample).
    Per-joint figures are lists in `core.skeleton.JOINTS` order."""
    tw = weights if truth_weights is None else truth_weights
    acceleration, jerk = weights @ s.acceleration / weights.sum(), weights @ s.jerk / weights.sum()
    true_acceleration, true_jerk = tw @ truth.acceleration / tw.sum(), tw @ truth.jerk / tw.sum()
    moving = true_acceleration > 0  # joints the truth moves (a fixed joint has no ratio)
    clip_acceleration, clip_jerk = s.acceleration.mean(axis=1), s.jerk.mean(axis=1)  # each clip's, over joints
    out = {
        "acceleration": float(acceleration.mean()), "jerk": float(jerk.mean()),
        # the spread over clips of each clip's mean (GENEA's +-: np.std over sequences)
        "acceleration_sd": _weighted_sd(clip_acceleration, weights), "jerk_sd": _weighted_sd(clip_jerk, weights),
        "acceleration_ratio": float(acceleration.mean() / true_acceleration.mean()),
        "jerk_ratio": float(jerk.mean() / true_jerk.mean()),
        "joint_acceleration_ratio": np.where(moving, acceleration / np.where(moving, true_acceleration, 1), np.nan).tolist(),
        "joint_jerk_ratio": np.where(true_jerk > 0, jerk / np.where(true_jerk > 0, true_jerk, 1), np.nan).tolist(),
        "speed_hellinger": hellinger(weights @ s.speed_counts, tw @ truth.speed_counts),
        "acceleration_hellinger": hellinger(weights @ s.acceleration_counts, tw @ truth.acceleration_counts),
        "pose_fd": weighted_frechet(truth.poses, tw, s.poses, weights),
        "step_fd": weighted_frechet(truth.steps, tw, s.steps, weights),
    }
    if s.paired is not None:
        out["cca"] = canonical_correlation(s.paired, weights, s.poses.total.shape[1])
    return out
