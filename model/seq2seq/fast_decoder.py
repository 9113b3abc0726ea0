"""The trained network's decoder for fast single-sentence inference on a CPU.

A decoder step at batch 1 is three matrix-vector products and some arithmetic on 200 numbers; in
eager PyTorch each small op costs more in dispatch than in arithmetic. This path does the same
arithmetic with fewer, larger products, folded once from the weights of a `Seq2SeqGesture` in
eval mode. With h the hidden size, a pose p, the top and lower GRU states s1 and s0:

    network (one step t)                          folded here
    q = W_q s1                                    the attention query      } one product of
    a = softmax_i(v . tanh(K_i + q))              K = W_key enc + b_key    } [s1, 1] with
    x = relu(BN(W_pre [p_{t-1}; sum_i a_i enc_i]  BN folded into W_pre:    } TOP_MATRIX
                + b_pre))                         W' = diag(g) W_pre,      }
                                                  b' = g (b_pre - mean) + beta, g = gamma / sqrt(var + eps)
                                                  context share: V = enc W'_ctx^T once per chunk, so
                                                  W'_ctx sum_i a_i enc_i = sum_i a_i V_i
                                                  pose share: W'_pose p_{t-1} + b' with
                                                  p_{t-1} = W_post s1 + b_post, from TOP_MATRIX
    s0 = GRU0(x, s0)                              gi0 from [x, 1] INPUT_MATRIX; gh0 from the last
                                                  step's LOW_MATRIX product
    s1 = GRU1(s0, s1)                             gi1 from [s0, 1] LOW_MATRIX; gh1 from TOP_MATRIX
    p_t = W_post s1 + b_post                      for every step at once, after the loop

The stacked matrices, as column blocks of their product with a state that ends in a 1 (the 1
multiplies the bias column):

    TOP_MATRIX   [s1, 1] -> query (h) | gh1 (3h) | next pose share W'_pose p_t + b' (h)
    INPUT_MATRIX [x, 1]  -> gi0 (3h)
    LOW_MATRIX   [s0, 1] -> gi1 (3h) | the next step's gh0 (3h)

The attention's softmax is taken as unnormalised energies e_i = exp(score_i): the values carry a
trailing column that is 1 on valid words, so one product gives both sum_i e_i V_i and sum_i e_i.
The reset and update gates' rows are halved, so a sigmoid is one tanh (`gru.halve_gates`).

Chunks are decoded in lock step. Chunk k + 1 is seeded with chunk k's poses m .. m + n - 1, so
its step t only needs chunk k's step m + t - 1: chunk k + 1 runs m slots behind chunk k, the two
share every weight pass (a product with two rows costs what one costs), and a sentence of K chunks
takes m (K - 1) + n + m - 1 passes instead of K (n + m - 1). The products run in PyTorch, whose
BLAS splits them over both cores (twice as fast as one core here); the rest is numpy, which costs
less per small op. Tests check the folding against a plain numpy decoder of one chunk, the
schedule against the same decoder run chunk by chunk, and both against the torch model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from model.seq2seq.gru import gru_step, gru_views, halve_gates, with_bias


@dataclass(frozen=True)
class Blocks:
    """The column blocks of the stacked matrices' products, for hidden size h."""

    h: int

    @property
    def query(self):  # TOP_MATRIX
        return slice(0, self.h)

    @property
    def top_hidden(self):  # TOP_MATRIX: gh1
        return slice(self.h, 4 * self.h)

    @property
    def next_pose(self):  # TOP_MATRIX: W'_pose p_t + b'
        return slice(4 * self.h, 5 * self.h)

    @property
    def top_input(self):  # LOW_MATRIX: gi1
        return slice(0, 3 * self.h)

    @property
    def next_low_hidden(self):  # LOW_MATRIX: the next step's gh0
        return slice(3 * self.h, 6 * self.h)


class FastDecoder:
    """The decoder of a `Seq2SeqGesture` in eval mode, checked against it by the tests."""

    def __init__(self, model):
        c = model.config
        if c.decoder_layers != 2:
            raise ValueError("the fast decoder is written for the paper's 2 decoder layers")
        g = {k: v.detach().double().numpy() for k, v in model.state_dict().items()}
        h = c.hidden
        bn_scale = g["pre_norm.weight"] / np.sqrt(g["pre_norm.running_var"] + model.pre_norm.eps)
        w_pre = g["pre.weight"] * bn_scale[:, None]
        b_pre = (g["pre.bias"] - g["pre_norm.running_mean"]) * bn_scale + g["pre_norm.bias"]
        self.w_pose, self.w_context, self.b_pre = w_pre[:, : c.pose_dim], w_pre[:, c.pose_dim :], b_pre
        self.w_key, self.b_key = g["attn_key.weight"], g["attn_key.bias"]
        self.v_attention = g["attn_v.weight"][0]
        self.w_post, self.b_post = g["post.weight"], g["post.bias"]
        w_ih0, w_hh0, b_ih0, b_hh0 = (g[f"decoder.{n}_l0"] for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"))
        w_ih1, w_hh1, b_ih1, b_hh1 = (g[f"decoder.{n}_l1"] for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"))
        w_ih0, w_hh0, w_ih1, w_hh1, b_ih0, b_hh0, b_ih1, b_hh1 = halve_gates(
            w_ih0, w_hh0, w_ih1, w_hh1, b_ih0, b_hh0, b_ih1, b_hh1)
        self.w_hh0, self.b_hh0 = w_hh0, b_hh0  # each chunk's first gh0, from the encoder's state
        self.blocks = Blocks(h)
        self.top_matrix = with_bias(np.concatenate([g["attn_query.weight"], w_hh1, self.w_pose @ self.w_post]),
                                    np.concatenate([np.zeros(h), b_hh1, self.w_pose @ self.b_post + b_pre]))
        self.input_matrix = with_bias(w_ih0, b_ih0)
        self.low_matrix = with_bias(np.concatenate([w_ih1, w_hh0]), np.concatenate([b_ih1, b_hh0]))
        self.hidden, self.n_seed, self.n_target = h, c.n_seed, c.n_target
        self._layouts = {}
        # |score| <= sum |v| (tanh is bounded): below 60, exp cannot overflow and needs no shift
        self.shift_scores = float(np.abs(self.v_attention).sum()) > 60.0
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
        layout = self._layout(n_chunks, width)
        buffers, n_rows = layout.buffers, layout.n_rows
        shift_scores = self.shift_scores

        keys = _matmul(outputs, self.w_key.T) + self.b_key
        values = np.zeros((n_chunks, width, h + 1), np.float32)  # padding rows stay zero
        values[..., :h] = _matmul(outputs, self.w_context.T)
        values[..., h] = np.arange(width) < lengths[:, None]  # the context's last entry: the weights' sum
        mask = np.where(values[..., h] > 0, 0.0, -np.inf).astype(np.float32)
        pose_bank = buffers["pose_bank"]
        pose_bank[n_rows:] = _matmul(seed, self.w_pose.T) + self.b_pre  # the first chunk's seed poses
        start_low_hh = _matmul(hidden[0], self.w_hh0.T) + self.b_hh0  # each chunk's first gh0
        tops, energies = buffers["tops"], buffers["energies"]
        next_pose_of_row = buffers["top_out"][:, self.blocks.next_pose]
        add, tanh, mm = np.add, np.tanh, torch.mm
        # `state @ M.T` with the transposed view: at one or two rows this measured no slower in the
        # loop than a contiguous (in, out) copy (at seven rows, in the encoder, the copy is faster)
        top_matrix, input_matrix, low_matrix = self.top_matrix.T, self.input_matrix.T, self.low_matrix.T
        v_attention = self.v_attention

        for slot, plan in enumerate(layout.plan, 1):
            rows = plan.rows
            if plan.starting_chunk is not None:  # load its encoder state into its row
                k = plan.starting_chunk
                r = k % n_rows
                buffers["low"][r, :h], buffers["top"][r, :h] = hidden[0, k], hidden[1, k]
                buffers["low_hh"][r] = start_low_hh[k]
                buffers["keys"][r], buffers["values"][r], buffers["mask"][r] = keys[k], values[k], mask[k]
            mm(rows.top_t, top_matrix, out=rows.top_out_t)
            projected, scores = rows.projected, rows.scores
            add(rows.keys, rows.query, out=projected)
            tanh(projected, out=projected)
            np.matmul(projected, v_attention, out=scores)
            if shift_scores:
                add(scores, rows.mask, out=scores)
                scores -= scores.max(axis=1, keepdims=True)
            e = np.exp(scores, out=energies[slot, rows.span])
            np.matmul(e[:, None, :], rows.values, out=rows.context)
            x_h = rows.x_h
            np.divide(rows.context_h, rows.weights_sum, out=x_h)
            pose = plan.pose_share
            if pose is None:  # gathered row by row from the bank
                pose_bank[:n_rows] = next_pose_of_row
                pose = pose_bank[plan.pose_bank_rows]
            add(x_h, pose, out=x_h)
            np.maximum(x_h, 0.0, out=x_h)
            mm(rows.x_t, input_matrix, out=rows.input_out_t)
            gru_step(rows.low_gru)
            mm(rows.low_t, low_matrix, out=rows.low_out_t)
            rows.low_hh[:] = rows.next_low_hh
            gru_step(rows.top_gru)
            tops[slot, rows.span] = rows.top_h
        results = []
        first = seed[0]
        slot_poses = _matmul(tops, self.w_post.T) + self.b_post
        for k in range(n_chunks):
            slots, r = m * k + np.arange(1, steps), k % n_rows
            poses = np.empty((steps, seed.shape[1]), np.float32)
            poses[0] = first
            poses[1:] = slot_poses[slots, r]
            weights = energies[slots, r, : lengths[k]]
            results.append((poses, weights / weights.sum(1, keepdims=True)))
            first = poses[m]
        return results

    def _layout(self, n_chunks: int, width: int) -> "Layout":
        """Buffers and the slot-by-slot plan for K chunks of `width` encoder positions, made once
        per (K, width) and reused (so a generator is not for several threads at once).

        Chunk k runs its step t in slot m k + t, in buffer row k % n_rows. It stays one slot past
        its last step (n + m - 1): in slot m k + n + m its state's product gives the pose share of
        its last pose, m + n - 1, which is the next chunk's last seed pose, needed by that chunk's
        step n in the same slot. The last chunk has no successor and no extra slot.
        """
        key = (n_chunks, width)
        if key in self._layouts:
            return self._layouts[key]
        h, n, m = self.hidden, self.n_seed, self.n_target
        steps = n + m
        n_rows = math.ceil(steps / m)  # chunks in flight at once
        n_slots = m * (n_chunks - 1) + steps - 1
        sizes = dict(top=h + 1, x=h + 1, low=h + 1, top_out=5 * h, input_out=3 * h, low_out=6 * h, low_hh=3 * h,
                     keys=(width, h), values=(width, h + 1), projected=(width, h), scores=width, mask=width,
                     context=(1, h + 1), gates=2 * h, candidate=h)
        # Every buffer has one row per chunk in flight; a row not in use holds finite numbers. The
        # states end in a 1 that multiplies the bias column of each matrix.
        buffers = {name: np.zeros((n_rows, *np.atleast_1d(size)), np.float32) for name, size in sizes.items()}
        buffers["top"][:, h] = buffers["x"][:, h] = buffers["low"][:, h] = 1.0
        buffers["values"][:] = 1.0
        buffers["pose_bank"] = np.zeros((n_rows + n, h), np.float32)  # every row's next pose share, then the seed's
        buffers["tops"] = np.zeros((n_slots + 1, n_rows, h), np.float32)
        buffers["energies"] = np.zeros((n_slots + 1, n_rows, width), np.float32)
        made = {}

        def rows_view(lo: int, hi: int) -> RowViews:
            if (lo, hi) not in made:
                made[lo, hi] = RowViews(buffers, lo, hi, self.blocks)
            return made[lo, hi]

        every_row = rows_view(0, n_rows)
        next_pose = self.blocks.next_pose
        plan = []
        for slot in range(1, n_slots + 1):
            # chunk k is in flight in slots m k + 1 .. m k + steps (its steps, and the extra slot)
            in_flight = range(max(0, -((steps - slot) // m)), min(n_chunks, (slot - 1) // m + 1))
            step_of_row = {k % n_rows: slot - m * k for k in in_flight}
            lo, hi = min(step_of_row), max(step_of_row) + 1
            newest = in_flight[-1]
            starting = newest if step_of_row[newest % n_rows] == 1 else None
            if len(in_flight) == 1:  # a lone chunk feeds on its own poses, or the first chunk on the seed
                t = step_of_row[lo]
                rows = rows_view(lo, hi)
                pose = buffers["pose_bank"][n_rows + t - 1] if in_flight[0] == 0 and t <= n else rows.next_pose
                plan.append(SlotPlan(starting, rows, pose_share=pose))
            elif len(in_flight) == 2 and hi - lo == 2 and m >= n:  # both feed on the older chunk's poses
                older = in_flight[0] % n_rows
                plan.append(SlotPlan(starting, rows_view(lo, hi), pose_share=buffers["top_out"][older, next_pose]))
            else:  # more chunks in flight (n > m), or rows out of order: each row's source from the bank
                bank_rows = np.arange(n_rows)  # by default a row feeds on its own last pose
                for k in in_flight:
                    if slot - m * k <= n:  # still on its seed: the first chunk's given poses, or its predecessor's
                        bank_rows[k % n_rows] = n_rows + slot - m * k - 1 if k == 0 else (k - 1) % n_rows
                plan.append(SlotPlan(starting, every_row, pose_bank_rows=bank_rows))
        if len(self._layouts) > 32:
            self._layouts.clear()
        self._layouts[key] = Layout(buffers, plan, n_rows)
        return self._layouts[key]


class RowViews:
    """The rows lo:hi of every buffer (the chunks in flight in a slot) and the slices a step reads
    and writes, made once per layout: views, so writing through them writes the buffers."""

    def __init__(self, buffers: dict, lo: int, hi: int, blocks: Blocks):
        h = blocks.h
        self.span = slice(lo, hi)
        for name in ("top", "x", "low", "top_out", "input_out", "low_out", "low_hh", "keys", "values", "projected",
                     "scores", "mask", "context", "gates", "candidate"):
            setattr(self, name, buffers[name][lo:hi])
        for name in ("top", "x", "low", "top_out", "input_out", "low_out"):  # the products' operands
            setattr(self, f"{name}_t", torch.from_numpy(getattr(self, name)))
        self.query = self.top_out[:, None, blocks.query]
        self.next_pose = self.top_out[:, blocks.next_pose]
        self.next_low_hh = self.low_out[:, blocks.next_low_hidden]
        self.top_h, self.x_h, self.low_h = self.top[:, :h], self.x[:, :h], self.low[:, :h]
        self.context_h, self.weights_sum = self.context[:, 0, :h], self.context[:, 0, h:]
        self.low_gru = gru_views(self.input_out, self.low_hh, self.low_h, self.gates, self.candidate)
        self.top_gru = gru_views(self.low_out[:, blocks.top_input], self.top_out[:, blocks.top_hidden], self.top_h,
                                 self.gates, self.candidate)


@dataclass
class SlotPlan:
    """One slot of the lock-step schedule: the chunk whose first step it is (None if none), the
    rows in flight, and where their pose share comes from: `pose_share`, a view added as it is,
    or, when the rows feed on different sources, `pose_bank_rows`, one row of the pose bank each."""

    starting_chunk: int | None
    rows: RowViews
    pose_share: np.ndarray | None = None
    pose_bank_rows: np.ndarray | None = None


@dataclass
class Layout:
    buffers: dict
    plan: list[SlotPlan]
    n_rows: int  # chunks in flight at once; chunk k uses row k % n_rows


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Products go through PyTorch's BLAS only: a second BLAS's worker threads spinning beside
    PyTorch's would fight them for the two cores."""
    return torch.matmul(torch.from_numpy(a), torch.from_numpy(b)).numpy()
