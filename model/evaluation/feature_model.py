"""The feature model of FGD: an autoencoder of 30-frame pose windows whose codes FGD compares.

FGD's value depends on the feature model: retrained with another seed it moves the proposed
method's FGD by 0.1 on the default corpus (Yoon et al. 2020 warn of the same and ship theirs). So
one model, trained once on the default corpus's training split, ships beside this module
(`feature_model.pt`, its encoder only), and every evaluation says which model it used by the
file's SHA-256 (`EvaluationResult.settings["feature_model"]`). It was made by

    OMP_NUM_THREADS=1 gesture-study feature-model --out model/evaluation/feature_model.pt

(the default corpus, seed 0, 30 epochs). For another corpus, train one the same way with
`--corpus` and pass it to `evaluate --feature-model PATH`; `--feature-model refit` fits one on the
evaluated corpus's training split at every call, as the toolkit did before it shipped one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import UserError

DEFAULT_PATH = Path(__file__).with_name("feature_model.pt")
FORMAT, VERSION = "gesture-study FGD feature model", 1
WINDOW, STRIDE = 30, 10  # frames per window, frames between windows (12 fps: 2.5 s windows)


def motion_windows(poses_list: list[np.ndarray], length: int = WINDOW, stride: int = STRIDE) -> np.ndarray:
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

    def save(self, path: str | Path, trained_on: dict) -> str:
        """The encoder, the windows' normalisation and where it was trained, written atomically;
        returns the file's SHA-256."""
        import torch

        from core.cache import sha256
        from model.seq2seq.checkpoint import atomic_save

        atomic_save({"format": FORMAT, "version": VERSION, "latent": self.latent, "epochs": self.epochs,
                     "seed": self.seed, "window": WINDOW, "stride": STRIDE, "trained_on": trained_on,
                     "mean": torch.from_numpy(self.mean), "scale": self.scale,
                     "encoder": self.net["encoder"].state_dict()}, path)
        return sha256(path)

    @classmethod
    def load(cls, path: str | Path) -> "MotionAutoencoder":
        import torch
        from torch import nn

        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as err:  # a folder, a checkpoint of another kind, a truncated file
            raise UserError(f"--feature-model {path}: not a feature model file ({type(err).__name__}); "
                            "make one with `gesture-study feature-model --out PATH`") from err
        if not isinstance(state, dict) or state.get("format") != FORMAT:
            raise UserError(f"--feature-model {path}: not a feature model file; make one with "
                            "`gesture-study feature-model --out PATH`")
        model = cls(latent=state["latent"], epochs=state["epochs"], seed=state["seed"])
        model.mean, model.scale = state["mean"].numpy(), float(state["scale"])
        encoder = nn.Sequential(nn.Linear(len(model.mean), 256), nn.ReLU(), nn.Linear(256, model.latent))
        encoder.load_state_dict(state["encoder"])
        model.net = nn.ModuleDict({"encoder": encoder.eval()})
        return model


def feature_model(spec: str | Path | None, train_poses, seed: int = 0) -> tuple[MotionAutoencoder, str]:
    """The feature model `spec` names and its signature: None or "default", the shipped one;
    "refit", one fitted now on `train_poses` (a callable giving the training split's pose
    sequences) with `seed`; else a file made by `gesture-study feature-model`."""
    from core.cache import sha256

    if spec is None or str(spec) == "default":
        return MotionAutoencoder.load(DEFAULT_PATH), f"default:{sha256(DEFAULT_PATH)[:12]}"
    if str(spec) == "refit":
        model = MotionAutoencoder(seed=seed).fit(motion_windows(train_poses()))
        return model, f"refit:mlp{model.latent}-e{model.epochs}-seed{seed}"
    path = Path(spec)
    if not path.is_file():
        raise UserError(f"--feature-model {spec}: no such file; give default, refit or a file made by "
                        "`gesture-study feature-model --out PATH`")
    return MotionAutoencoder.load(path), f"{path.name}:{sha256(path)[:12]}"
