"""The trained network's decoder in numpy, for fast single-sentence inference on a CPU.

A decoder step at batch 1 is a few small matrix-vector products; in eager PyTorch each op costs
more in dispatch than in arithmetic. This path does the same arithmetic with fewer, larger
products, folded once from the weights of a `Seq2SeqGesture` in eval mode:
- batch norm (eval) folded into the pre-linear layer;
- the context enters only through the pre-linear layer, so the encoder outputs are projected once
  per chunk and a step mixes their rows with the attention weights;
- products that share an input are stacked: the top layer's state feeds the attention query, its
  own GRU update and (through the output layer) the next step's pose input; the lower layer's
  state feeds its own GRU update and the top layer's input.
Tests check it against the torch model to float tolerance.
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit


class NumpyDecoder:
    def __init__(self, model):
        c = model.config
        if c.decoder_layers != 2:
            raise ValueError("the fast decoder is written for the paper's 2 decoder layers")
        g = {k: v.detach().double().numpy() for k, v in model.state_dict().items()}
        d, h = c.pose_dim, c.hidden
        scale = g["pre_norm.weight"] / np.sqrt(g["pre_norm.running_var"] + model.pre_norm.eps)
        w_pre = g["pre.weight"] * scale[:, None]
        b_pre = (g["pre.bias"] - g["pre_norm.running_mean"]) * scale + g["pre_norm.bias"]
        self.w_pose, self.b_pre = w_pre[:, :d], b_pre  # pose part of the pre-linear (+ BN)
        self.w_context = w_pre[:, d:]
        self.w_key, self.b_key = g["attn_key.weight"], g["attn_key.bias"]
        self.v = g["attn_v.weight"][0]
        self.w_post, self.b_post = g["post.weight"], g["post.bias"]
        w_ih0, w_hh0, b_ih0, b_hh0 = (g[f"decoder.{n}_l0"] for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"))
        w_ih1, w_hh1, b_ih1, b_hh1 = (g[f"decoder.{n}_l1"] for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"))
        self.w_ih0, self.b_ih0 = w_ih0, b_ih0
        # top state -> [query, top GRU hidden product, next pose's pre-linear share]
        self.w_top = np.concatenate([g["attn_query.weight"], w_hh1, self.w_pose @ self.w_post])
        self.b_top = np.concatenate([np.zeros(h), b_hh1, self.w_pose @ self.b_post + b_pre])
        # lower state -> [top layer's input product, its own next hidden product]
        self.w_low = np.concatenate([w_ih1, w_hh0])
        self.b_low = np.concatenate([b_ih1, b_hh0])
        self.w_hh0, self.b_hh0 = w_hh0, b_hh0
        self.hidden, self.n_seed = h, c.n_seed
        for name in [k for k, v in vars(self).items() if isinstance(v, np.ndarray)]:
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float32))

    def decode(self, outputs: np.ndarray, hidden: np.ndarray, seed: np.ndarray, steps: int):
        """One chunk. outputs (L, H) and hidden (2, H) from the encoder, seed (n, D) poses.

        Returns poses (steps, D) with poses[0] = seed[0], and attention (steps - 1, L).
        """
        h = self.hidden
        keys = outputs @ self.w_key.T + self.b_key
        values = outputs @ self.w_context.T
        seed_part = seed @ self.w_pose.T + self.b_pre
        low, top = hidden[0].astype(np.float32), hidden[1].astype(np.float32)
        low_hh = self.w_hh0 @ low + self.b_hh0
        tops = np.empty((steps - 1, h), np.float32)
        attention = np.empty((steps - 1, len(outputs)), np.float32)
        for t in range(1, steps):
            top_out = self.w_top @ top + self.b_top
            query, top_hh, fed_back = top_out[:h], top_out[h : 4 * h], top_out[4 * h :]
            scores = np.tanh(keys + query) @ self.v
            weights = np.exp(scores - scores.max())
            weights /= weights.sum()
            pose_part = seed_part[t - 1] if t - 1 < self.n_seed else fed_back
            x = np.maximum(pose_part + weights @ values, 0.0)
            low = _gru(self.w_ih0 @ x + self.b_ih0, low_hh, low, h)
            low_out = self.w_low @ low + self.b_low
            top = _gru(low_out[: 3 * h], top_hh, top, h)
            low_hh = low_out[3 * h :]
            tops[t - 1] = top
            attention[t - 1] = weights
        poses = np.empty((steps, seed.shape[1]), np.float32)
        poses[0] = seed[0]
        poses[1:] = tops @ self.w_post.T + self.b_post
        return poses, attention


def _gru(gi: np.ndarray, gh: np.ndarray, h_prev: np.ndarray, h: int) -> np.ndarray:
    rz = expit(gi[: 2 * h] + gh[: 2 * h])
    n = np.tanh(gi[2 * h :] + rz[:h] * gh[2 * h :])
    return n + rz[h:] * (h_prev - n)
