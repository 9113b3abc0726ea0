"""One checkpoint file: weights, network config, PCA, vocabulary and a format version.

Files hold only tensors, numbers, strings, lists and dicts, so they load with
`torch.load(weights_only=True)`, which runs no code from the file.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from model.errors import UserError

FORMAT = "gesture-study seq2seq checkpoint"
STATE_FORMAT = "gesture-study training state"
VERSION = 1


def atomic_save(obj: dict, path: str | Path) -> None:
    """torch.save to a temporary name, renamed when complete: never a half-written file."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    try:
        torch.save(obj, tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def pca_to_tensors(pca) -> dict:
    import torch

    state = pca.state_dict()
    for key in ("mean", "components", "explained_variance", "explained_variance_ratio"):
        state[key] = torch.from_numpy(np.asarray(state[key], np.float64))
    return state


def pca_from_tensors(state: dict):
    from model.pca import PosePCA

    state = dict(state)
    for key in ("mean", "components", "explained_variance", "explained_variance_ratio"):
        state[key] = state[key].numpy()
    return PosePCA.from_state_dict(state)


def load_file(path: str | Path, expected_format: str = FORMAT) -> dict:
    """Load and check a checkpoint (or training state); a damaged or foreign file is a UserError."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such checkpoint; train one with `gesture-study train --out {path}`")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # zip, pickle and unpickler-policy errors come in many types
        reason = str(err).strip().splitlines()[0][:120] if str(err).strip() else type(err).__name__
        raise UserError(f"{path}: not a readable checkpoint ({reason}); the file may be damaged") from None
    if not isinstance(data, dict) or data.get("format") != expected_format:
        raise UserError(f"{path}: not a {expected_format} file")
    if data.get("version") != VERSION:
        raise UserError(f"{path}: checkpoint format version {data.get('version')} is not supported "
                        f"(this toolkit reads version {VERSION}); retrain with `gesture-study train`")
    return data
