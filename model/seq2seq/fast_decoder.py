"""The trained network's decoder for fast single-sentence inference on a CPU.

A decoder step at batch 1 is three matrix-vector products and some arithmetic on 200 numbers; in
eager PyTorch each small op costs more in dispatch than in arithmetic. This path does the same
arithmetic with fewer, larger products, folded once from the weights of a `Seq2SeqGesture` in
eval mode:
- batch norm (eval) folded into the pre-linear layer, every bias folded into its matrix (the
  state vectors carry a trailing 1);
- the context enters only through the pre-linear layer, so the encoder outputs are projected once
  per chunk and a step mixes their rows with the attention weights;
- products that share an input are stacked: the top layer's state feeds the attention query, its
  own GRU update and (through the output layer) the next step's pose input; the lower layer's
  state feeds its own GRU update and the top layer's input.

Chunks are decoded in lock step. Chunk k + 1 is seeded with chunk k's poses m .. m + n - 1, so
its step t only needs chunk k's step m + t - 1: chunk k + 1 runs m steps behind chunk k, the two
share every weight pass (a product with two rows costs what one costs), and a sentence of K chunks
takes m (K - 1) + n + m - 1 passes instead of K (n + m - 1). The products run in PyTorch, whose
BLAS splits them over both cores (twice as fast as one core here); the rest is numpy, which costs
less per small op. Tests check the result against the torch model.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from model.seq2seq.gru import gru_step, gru_views, halve_gates, with_bias


class FastDecoder:
    """The decoder of a `Seq2SeqGesture` in eval mode, checked against it by the tests."""

    def __init__(self, model):
        c = model.config
        if c.decoder_layers != 2:
            raise ValueError("the fast decoder is written for the paper's 2 decoder layers")
        g = {k: v.detach().double().numpy() for k, v in model.state_dict().items()}
        h = c.hidden
        scale = g["pre_norm.weight"] / np.sqrt(g["pre_norm.running_var"] + model.pre_norm.eps)
        w_pre = g["pre.weight"] * scale[:, None]
        b_pre = (g["pre.bias"] - g["pre_norm.running_mean"]) * scale + g["pre_norm.bias"]
        w_pose, self.w_context = w_pre[:, : c.pose_dim], w_pre[:, c.pose_dim :]
        self.w_pose, self.b_pre = w_pose, b_pre  # pose part of the pre-linear (+ BN)
        self.w_key, self.b_key = g["attn_key.weight"], g["attn_key.bias"]
        self.v = g["attn_v.weight"][0]
        self.w_post, self.b_post = g["post.weight"], g["post.bias"]
        w_ih0, w_hh0, b_ih0, b_hh0 = (g[f"decoder.{n}_l0"] for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"))
        w_ih1, w_hh1, b_ih1, b_hh1 = (g[f"decoder.{n}_l1"] for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"))
        w_ih0, w_hh0, w_ih1, w_hh1, b_ih0, b_hh0, b_ih1, b_hh1 = halve_gates(
            w_ih0, w_hh0, w_ih1, w_hh1, b_ih0, b_hh0, b_ih1, b_hh1)
        self.w_hh0, self.b_hh0 = w_hh0, b_hh0
        # top state -> [query, top GRU hidden product, next pose's pre-linear share]
        self.top_matrix = with_bias(np.concatenate([g["attn_query.weight"], w_hh1, w_pose @ self.w_post]),
                                     np.concatenate([np.zeros(h), b_hh1, w_pose @ self.b_post + b_pre]))
        # pre-linear output -> lower GRU input product
        self.input_matrix = with_bias(w_ih0, b_ih0)
        # lower state -> [top layer's input product, its own next hidden product]
        self.low_matrix = with_bias(np.concatenate([w_ih1, w_hh0]), np.concatenate([b_ih1, b_hh0]))
        self.hidden, self.n_seed, self.n_target = h, c.n_seed, c.n_target
        self._layouts = {}
        # |score| <= sum |v| (tanh is bounded): below 60, exp cannot overflow and needs no shift
        self.shift_scores = float(np.abs(self.v).sum()) > 60.0
        for name in [k for k, v in vars(self).items() if isinstance(v, np.ndarray)]:
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float32))

    def decode_chunks(self, outputs: np.ndarray, hidden: np.ndarray, lengths: np.ndarray, seed: np.ndarray):
        """Every chunk of a sentence, each seeded with its predecessor's poses m .. m + n - 1.

        outputs (K, L, H) and hidden (2, K, H) from the encoder, lengths (K,), seed (n, D) for the
        first chunk. Returns, per chunk, poses (n + m, D) with poses[0] = its seed[0] and attention
        (n + m - 1, length).
        """
        h, n, m = self.hidden, self.n_seed, self.n_target
        n_chunks, width = outputs.shape[:2]
        steps = n + m
        b, plan, rows = self._layout(n_chunks, width)
        shift_scores = self.shift_scores

        keys = _matmul(outputs, self.w_key.T) + self.b_key
        values = np.zeros((n_chunks, width, h + 1), np.float32)  # padding rows stay zero
        values[..., :h] = _matmul(outputs, self.w_context.T)
        values[..., h] = np.arange(width) < lengths[:, None]  # the context's last entry: the weights' sum
        mask = np.where(values[..., h] > 0, 0.0, -np.inf).astype(np.float32)
        b["bank"][rows:] = _matmul(seed, self.w_pose.T) + self.b_pre  # the first chunk's seed poses
        start_low_hh = _matmul(hidden[0], self.w_hh0.T) + self.b_hh0  # each chunk's first lower hidden product
        tops, energies, bank = b["tops"], b["energies"], b["bank"]
        add, tanh, mm = np.add, np.tanh, torch.mm
        # `state @ M.T` with the transposed view: at one or two rows this measured no slower in the
        # loop than a contiguous (in, out) copy (at seven rows, in the encoder, the copy is faster)
        top_matrix, input_matrix, low_matrix = self.top_matrix.T, self.input_matrix.T, self.low_matrix.T
        v_attn = self.v

        for slot, (start, v, pose) in enumerate(plan, 1):
            if start is not None:
                r = start % rows
                b["low"][r, :h], b["top"][r, :h] = hidden[0, start], hidden[1, start]
                b["low_hh"][r] = start_low_hh[start]
                b["keys"][r], b["values"][r], b["mask"][r] = keys[start], values[start], mask[start]
            mm(v["top_t"], top_matrix, out=v["top_out_t"])
            projected, scores = v["projected"], v["scores"]
            add(v["keys"], v["query"], out=projected)
            tanh(projected, out=projected)
            np.matmul(projected, v_attn, out=scores)
            if shift_scores:
                add(scores, v["mask"], out=scores)
                scores -= scores.max(axis=1, keepdims=True)
            e = np.exp(scores, out=energies[slot, v["rows"]])
            np.matmul(e[:, None, :], v["values"], out=v["context"])
            x_h = v["x_h"]
            np.divide(v["context_h"], v["weights_sum"], out=x_h)
            if pose.dtype != np.float32:  # bank indices
                bank[:rows] = b["top_out"][:, 4 * h :]
                pose = bank[pose]
            add(x_h, pose, out=x_h)
            np.maximum(x_h, 0.0, out=x_h)
            mm(v["x_t"], input_matrix, out=v["input_out_t"])
            gru_step(v["low_gru"])
            mm(v["low_t"], low_matrix, out=v["low_out_t"])
            v["low_hh"][:] = v["low_next_hh"]
            gru_step(v["top_gru"])
            tops[slot, v["rows"]] = v["top_h"]
        results = []
        first = seed[0]
        slot_poses = _matmul(tops, self.w_post.T) + self.b_post
        for k in range(n_chunks):
            slots, r = m * k + np.arange(1, steps), k % rows
            poses = np.empty((steps, seed.shape[1]), np.float32)
            poses[0] = first
            poses[1:] = slot_poses[slots, r]
            weights = energies[slots, r, : lengths[k]]
            results.append((poses, weights / weights.sum(1, keepdims=True)))
            first = poses[m]
        return results

    def _layout(self, n_chunks: int, width: int):
        """Buffers and the slot-by-slot plan for K chunks of `width` encoder positions, made once
        per (K, width) and reused (so a generator is not for several threads at once).

        Plan: per slot, (the chunk that starts in it or None, views of the rows in flight, their
        pose input: a view, or row indices into `bank` when more than two chunks are in flight)."""
        key = (n_chunks, width)
        if key in self._layouts:
            return self._layouts[key]
        h, n, m = self.hidden, self.n_seed, self.n_target
        steps = n + m
        rows = math.ceil(steps / m)  # chunks in flight at once; chunk k uses row k % rows
        n_slots = m * (n_chunks - 1) + steps - 1
        sizes = dict(top=h + 1, x=h + 1, low=h + 1, top_out=5 * h, input_out=3 * h, low_out=6 * h, low_hh=3 * h,
                     keys=(width, h), values=(width, h + 1), projected=(width, h), scores=width, mask=width,
                     context=(1, h + 1), gates=2 * h, candidate=h)
        # Every buffer has one row per chunk in flight; a row not in use holds finite numbers. The
        # states end in a 1 that multiplies the bias column of each matrix.
        b = {name: np.zeros((rows, *np.atleast_1d(size)), np.float32) for name, size in sizes.items()}
        b["top"][:, h] = b["x"][:, h] = b["low"][:, h] = 1.0
        b["values"][:] = 1.0
        made = {}

        def views(lo, hi):
            """The rows lo:hi of every buffer, and the slices a step reads, made once."""
            if (lo, hi) in made:
                return made[lo, hi]
            v = made[lo, hi] = {k: a[lo:hi] for k, a in b.items() if k in sizes}
            v["rows"] = slice(lo, hi)
            v.update({f"{k}_t": torch.from_numpy(v[k]) for k in ("top", "x", "low", "top_out", "input_out", "low_out")})
            to, lo_, ih = v["top_out"], v["low_out"], v["input_out"]
            v.update(query=to[:, None, :h], top_hh=to[:, h : 4 * h], fed=to[:, 4 * h :],
                     top_in=lo_[:, : 3 * h], low_next_hh=lo_[:, 3 * h :], input_out=ih,
                     top_h=v["top"][:, :h], x_h=v["x"][:, :h], low_h=v["low"][:, :h],
                     weights_sum=v["context"][:, 0, h:], context_h=v["context"][:, 0, :h])
            v["low_gru"] = gru_views(ih, v["low_hh"], v["low_h"], v["gates"], v["candidate"])
            v["top_gru"] = gru_views(v["top_in"], v["top_hh"], v["top_h"], v["gates"], v["candidate"])
            return v

        all_rows = views(0, rows)
        b["bank"] = np.zeros((rows + n, h), np.float32)  # every row's fed-back pose, then the seed's
        b["tops"] = np.zeros((n_slots + 1, rows, h), np.float32)
        b["energies"] = np.zeros((n_slots + 1, rows, width), np.float32)
        plan = []
        for slot in range(1, n_slots + 1):
            active = range(max(0, -((steps - slot) // m)), min(n_chunks, (slot - 1) // m + 1))
            step_of = {k % rows: slot - m * k for k in active}
            lo, hi = min(step_of), max(step_of) + 1
            start = active[-1] if step_of[active[-1] % rows] == 1 else None
            if len(active) == 1:  # a lone chunk feeds on its own poses, or the first chunk on the seed
                t = step_of[lo]
                v = views(lo, hi)
                pose = b["bank"][rows + t - 1] if active[0] == 0 and t <= n else v["fed"]
            elif len(active) == 2 and hi - lo == 2 and m >= n:  # both feed on the older chunk's poses
                v = views(lo, hi)
                pose = b["top_out"][active[0] % rows, 4 * h :]
            else:  # more chunks in flight (n > m): each row's source from the bank
                v = all_rows
                pose = np.arange(rows)
                for k in active:
                    if slot - m * k <= n:
                        pose[k % rows] = rows + slot - m * k - 1 if k == 0 else (k - 1) % rows
            plan.append((start, v, pose))
        if len(self._layouts) > 32:
            self._layouts.clear()
        self._layouts[key] = b, plan, rows
        return self._layouts[key]


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Products go through PyTorch's BLAS only: a second BLAS's worker threads spinning beside
    PyTorch's would fight them for the two cores."""
    return torch.matmul(torch.from_numpy(a), torch.from_numpy(b)).numpy()

