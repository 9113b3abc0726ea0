"""`PosePCA`: poses (…, 8, 2) <-> low-dimensional vectors, as in the paper (10 components)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# The paper clips its first and fourth components (in-plane rotations) to (-1, 1).
PAPER_CLIP = {0: (-1.0, 1.0), 3: (-1.0, 1.0)}


@dataclass
class PosePCA:
    """Principal components of flattened poses, fitted with numpy's SVD.

    `clip` maps a component index (0-based) to the (low, high) range its values are clipped to
    on `transform`; by default the paper's components 1 and 4.

    >>> rng = np.random.default_rng(0)
    >>> poses = rng.normal(size=(500, 8, 2)).astype(np.float32)
    >>> pca = PosePCA(n_components=10).fit(poses)
    >>> pca.transform(poses).shape, pca.inverse_transform(pca.transform(poses)).shape
    ((500, 10), (500, 8, 2))
    """

    n_components: int = 10
    clip: dict[int, tuple[float, float]] = field(default_factory=lambda: dict(PAPER_CLIP))
    mean: np.ndarray | None = None  # (D,)
    components: np.ndarray | None = None  # (k, D), rows orthonormal
    explained_variance: np.ndarray | None = None  # (k,)
    explained_variance_ratio: np.ndarray | None = None  # (k,)
    pose_shape: tuple[int, int] = (8, 2)

    def fit(self, poses: np.ndarray) -> "PosePCA":
        x = np.asarray(poses, dtype=np.float64)
        self.pose_shape = tuple(x.shape[-2:])
        x = x.reshape(-1, int(np.prod(self.pose_shape)))
        if len(x) < 2:
            raise ValueError("PCA needs at least two poses")
        if not 1 <= self.n_components <= x.shape[1]:
            raise ValueError(f"n_components must be between 1 and {x.shape[1]}")
        self.mean = x.mean(axis=0)
        _, s, vt = np.linalg.svd(x - self.mean, full_matrices=False)
        # A deterministic sign: the largest loading of each component is positive.
        signs = np.sign(vt[np.arange(len(vt)), np.abs(vt).argmax(axis=1)])
        vt *= signs[:, None]
        variance = s**2 / (len(x) - 1)
        k = self.n_components
        self.components = vt[:k]
        self.explained_variance = variance[:k]
        self.explained_variance_ratio = variance[:k] / variance.sum()
        return self

    def _check(self):
        if self.components is None:
            raise ValueError("PosePCA is not fitted: call fit(poses) first")

    def transform(self, poses: np.ndarray, clip: bool = True) -> np.ndarray:
        """Poses (..., 8, 2) -> (..., k), with the configured components clipped."""
        self._check()
        poses = np.asarray(poses, dtype=np.float64)
        lead = poses.shape[: -len(self.pose_shape)]
        z = (poses.reshape(-1, self.components.shape[1]) - self.mean) @ self.components.T
        if clip:
            for i, (lo, hi) in self.clip.items():
                if i < z.shape[1]:
                    z[:, i] = np.clip(z[:, i], lo, hi)
        return z.reshape(*lead, -1).astype(np.float32)

    def inverse_transform(self, z: np.ndarray) -> np.ndarray:
        """(..., k) -> poses (..., 8, 2)."""
        self._check()
        z = np.asarray(z, dtype=np.float64)
        x = z.reshape(-1, z.shape[-1]) @ self.components + self.mean
        return x.reshape(*z.shape[:-1], *self.pose_shape).astype(np.float32)

    def state_dict(self) -> dict:
        """Plain arrays and numbers, for a checkpoint."""
        self._check()
        return {
            "n_components": self.n_components,
            "clip": {int(k): list(v) for k, v in self.clip.items()},
            "mean": self.mean,
            "components": self.components,
            "explained_variance": self.explained_variance,
            "explained_variance_ratio": self.explained_variance_ratio,
            "pose_shape": list(self.pose_shape),
        }

    @classmethod
    def from_state_dict(cls, state: dict) -> "PosePCA":
        return cls(
            n_components=int(state["n_components"]),
            clip={int(k): (float(v[0]), float(v[1])) for k, v in state["clip"].items()},
            mean=np.asarray(state["mean"], np.float64),
            components=np.asarray(state["components"], np.float64),
            explained_variance=np.asarray(state["explained_variance"], np.float64),
            explained_variance_ratio=np.asarray(state["explained_variance_ratio"], np.float64),
            pose_shape=tuple(int(v) for v in state["pose_shape"]),
        )


def fit_training_poses(corpus, n_components: int = 10, clip: dict | None = None) -> PosePCA:
    """A `PosePCA` fitted on every pose of a corpus's training split (as training and Fig. 3 do);
    `clip` defaults to the paper's."""
    from core.errors import UserError

    train = corpus.split("train")
    if not train:
        raise UserError("the corpus has no training clips; the PCA is fitted on the train split")
    n_dims = int(np.prod(train[0].motion.poses.shape[1:]))
    if not 1 <= n_components <= n_dims:
        raise UserError(f"{{param}} must be between 1 and {n_dims} (the coordinates of a pose), "
                        f"got {n_components}", param="n_components")
    return PosePCA(n_components, clip=dict(PAPER_CLIP if clip is None else clip)).fit(
        np.concatenate([c.motion.poses for c in train]))
