"""Objective motion metrics: MAE, acceleration, jerk, diversity and FGD (Fréchet gesture distance).

FGD follows Yoon et al. 2020: the Fréchet distance between feature distributions of real and
generated motion windows, the features from an autoencoder trained on real motion. Here the
autoencoder is small (an MLP on 30-frame windows of the 16 pose coordinates) and is trained on
the training split each time with a fixed seed, so numbers are reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg


def mae(predicted: np.ndarray, target: np.ndarray) -> float:
    """Mean absolute error over frames, joints and coordinates (shoulder widths)."""
    n = min(len(predicted), len(target))
    return float(np.mean(np.abs(predicted[:n] - target[:n])))


def mean_acceleration(poses: np.ndarray, fps: float) -> float:
    """Mean norm of the joints' second differences, in shoulder widths / s^2."""
    if len(poses) < 3:
        return 0.0
    return float(np.linalg.norm(np.diff(poses, n=2, axis=0), axis=-1).mean() * fps**2)


def mean_jerk(poses: np.ndarray, fps: float) -> float:
    """Mean norm of the joints' third differences, in shoulder widths / s^3."""
    if len(poses) < 4:
        return 0.0
    return float(np.linalg.norm(np.diff(poses, n=3, axis=0), axis=-1).mean() * fps**3)


def diversity(features: np.ndarray, seed: int = 0) -> float:
    """Mean distance between each sample's features and those of a shuffled copy."""
    if len(features) < 2:
        return 0.0
    order = np.random.default_rng(seed).permutation(len(features))
    return float(np.linalg.norm(features - features[order], axis=1).mean())


def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Fréchet distance between Gaussians fitted to two feature sets (N, d)."""
    mu_a, mu_b = a.mean(axis=0), b.mean(axis=0)
    cov_a, cov_b = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    root = linalg.sqrtm(cov_a @ cov_b)
    if not np.isfinite(root).all():  # nearly singular: regularise, as the FID code does
        eye = np.eye(len(cov_a)) * 1e-6
        root = linalg.sqrtm((cov_a + eye) @ (cov_b + eye))
    root = root.real
    distance = float(np.sum((mu_a - mu_b) ** 2) + np.trace(cov_a + cov_b - 2 * root))
    return max(distance, 0.0)  # a distance; rounding leaves about -1e-12 for equal sets


def motion_windows(poses_list: list[np.ndarray], length: int = 30, stride: int = 10) -> np.ndarray:
    """All windows (N, length, 8, 2) of a list of pose sequences."""
    windows = [p[s : s + length] for p in poses_list for s in range(0, len(p) - length + 1, stride)]
    return np.stack(windows) if windows else np.zeros((0, length) + poses_list[0].shape[1:], np.float32)


@dataclass
class MotionAutoencoder:
    """Features for FGD and diversity: an MLP autoencoder on flattened pose windows."""

    latent: int = 32
    epochs: int = 30
    seed: int = 0
    net: object = None
    mean: np.ndarray | None = None
    scale: float = 1.0

    def fit(self, windows: np.ndarray) -> "MotionAutoencoder":
        import torch
        from torch import nn

        x = windows.reshape(len(windows), -1).astype(np.float32)
        self.mean = x.mean(axis=0)
        self.scale = float(x.std()) or 1.0
        data = torch.from_numpy((x - self.mean) / self.scale)
        generator = torch.Generator().manual_seed(self.seed)
        torch.manual_seed(self.seed)
        d = data.shape[1]
        encoder = nn.Sequential(nn.Linear(d, 256), nn.ReLU(), nn.Linear(256, self.latent))
        decoder = nn.Sequential(nn.Linear(self.latent, 256), nn.ReLU(), nn.Linear(256, d))
        self.net = nn.ModuleDict({"encoder": encoder, "decoder": decoder})
        optimizer = torch.optim.Adam(self.net.parameters(), lr=1e-3)
        for _ in range(self.epochs):
            for index in torch.randperm(len(data), generator=generator).split(128):
                batch = data[index]
                loss = torch.mean((decoder(encoder(batch)) - batch) ** 2)
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
        self.net.eval()
        return self

    def features(self, windows: np.ndarray) -> np.ndarray:
        import torch

        x = (windows.reshape(len(windows), -1).astype(np.float32) - self.mean) / self.scale
        with torch.no_grad():
            return self.net["encoder"](torch.from_numpy(x)).numpy()
