"""One checkpoint file: weights, network config, PCA, vocabulary and a format version.

Files hold only tensors, numbers, strings, lists and dicts, so they load with
`torch.load(weights_only=True)`, which runs no code from the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import UserError
from core.paths import atomic_output

FORMAT = "gesture-study seq2seq checkpoint"
STATE_FORMAT = "gesture-study training state"
VERSION = 1


def atomic_save(obj: dict, path: str | Path) -> None:
    """torch.save to a temporary name, renamed when complete: never a half-written file."""
    import torch

    with atomic_output(path) as tmp:
        torch.save(obj, tmp)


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
    """Load and check a checkpoint (or training state); a damaged or foreign file is a UserError
    that says what the file is and what was expected."""
    import zipfile

    import torch

    path = Path(path)
    expected = f"a {expected_format} file, as `gesture-study train` writes"
    if path.is_dir():
        raise UserError(f"{path} is a folder; expected {expected}")
    if not path.is_file():
        raise UserError(f"{path}: no such checkpoint; train one with `gesture-study train --out {path}`")
    if path.stat().st_size == 0:
        raise UserError(f"{path} is an empty file; expected {expected}")
    if not zipfile.is_zipfile(path):
        raise UserError(f"{path} is not a PyTorch archive (it is no zip file: damaged, cut short or of another "
                        f"kind); expected {expected}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # zip, pickle and unpickler-policy errors come in many types
        kind = "holds objects a checkpoint never has" if "weights_only" in str(err) or "Unpickl" in type(err).__name__ \
            else "is a zip archive but not a readable PyTorch one (damaged, or of another kind)"
        raise UserError(f"{path} {kind}; expected {expected}") from err
    if not isinstance(data, dict):
        raise UserError(f"{path} is a PyTorch file holding a {type(data).__name__}, not a checkpoint; expected {expected}")
    if data.get("format") != expected_format:
        found = f"a {data['format']!r} file" if isinstance(data.get("format"), str) else "a PyTorch file of another program"
        raise UserError(f"{path} is {found}; expected {expected}")
    if data.get("version") != VERSION:
        raise UserError(f"{path}: checkpoint format version {data.get('version')} is not supported "
                        f"(this toolkit reads version {VERSION}); retrain with `gesture-study train`")
    return data
