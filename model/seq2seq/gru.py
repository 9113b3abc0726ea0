"""The GRU arithmetic both fast paths share (`fast_encoder`, `fast_decoder`): weights folded
with their biases, gate rows halved so a sigmoid is one tanh, and PyTorch's GRU update done in
place on numpy buffers."""

from __future__ import annotations

import numpy as np
import torch


def with_bias(weight: np.ndarray, bias: np.ndarray) -> torch.Tensor:
    """[weight | bias] as one float32 (out, in + 1) matrix, for a state that ends in a 1."""
    return torch.from_numpy(np.ascontiguousarray(np.concatenate([weight, bias[:, None]], 1), dtype=np.float32))


def halve_gates(*arrays: np.ndarray) -> list[np.ndarray]:
    """The reset and update gates' rows (the first two thirds) halved: sigmoid(a) = (1 + tanh(a/2))
    / 2, and numpy's tanh is several times faster than scipy's expit."""
    return [np.concatenate([a[: 2 * (len(a) // 3)] / 2, a[2 * (len(a) // 3) :]]) for a in arrays]


def gru_views(gi: np.ndarray, gh: np.ndarray, state: np.ndarray, gates: np.ndarray, candidate: np.ndarray):
    """The slices `gru_step` reads and writes, made once for buffers that are used again and again."""
    h = state.shape[-1]
    return (gi[..., : 2 * h], gi[..., 2 * h :], gh[..., : 2 * h], gh[..., 2 * h :], state, gates, gates[..., :h],
            gates[..., h:], candidate)


def gru_step(views) -> None:
    """PyTorch's GRU update, in place, from the input and hidden products whose gate rows were
    halved (`halve_gates`); `views` from `gru_views`."""
    gi_rz, gi_n, gh_rz, gh_n, state, gates, reset, update, candidate = views
    np.add(gi_rz, gh_rz, out=gates)
    np.tanh(gates, out=gates)
    np.multiply(gates, 0.5, out=gates)
    np.add(gates, 0.5, out=gates)  # sigmoid of the (unhalved) sums
    np.multiply(reset, gh_n, out=candidate)
    np.add(candidate, gi_n, out=candidate)
    np.tanh(candidate, out=candidate)
    np.subtract(state, candidate, out=state)  # h' = n + z (h - n)
    np.multiply(state, update, out=state)
    np.add(state, candidate, out=state)


def gru_in_place(gi: np.ndarray, gh: np.ndarray, state: np.ndarray, gates: np.ndarray, candidate: np.ndarray) -> None:
    """`gru_step` on `state` (..., H) from products (..., 3H); `gates` (..., 2H), `candidate` (..., H) are scratch."""
    gru_step(gru_views(gi, gh, state, gates, candidate))
