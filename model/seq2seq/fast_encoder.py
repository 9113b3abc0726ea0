"""The trained network's encoder for fast single-sentence inference on a CPU.

PyTorch's packed bidirectional GRU takes about 2 ms for the 7 short chunks of a 25-word sentence,
mostly in per-call overhead. Here both directions of a layer advance together: one product gives
every position's input share for both directions; per time step, one product per direction gives
the hidden share and one set of numpy operations updates both states. The backward direction reads
each chunk from its own last word: its input shares are reversed within each length, and its
outputs put back in place. Sequences that have ended keep their state, as packing does. Tests
check it against `Seq2SeqGesture.encode`.
"""

from __future__ import annotations

import numpy as np
import torch

from model.seq2seq.gru import gru_in_place, halve_gates, with_bias


class FastEncoder:
    def __init__(self, model):
        c = model.config
        g = {k: v.detach().double().numpy() for k, v in model.state_dict().items()}
        self.embedding = np.ascontiguousarray(g["embedding.weight"], dtype=np.float32)
        self.layers = []  # per layer: input matrix of both directions, hidden matrix per direction
        for layer in range(c.encoder_layers):
            w_ih, w_hh, b_ih, b_hh = [], [], [], []
            for suffix in ("", "_reverse"):
                names = [f"encoder.{n}_l{layer}{suffix}" for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh")]
                for target, value in zip((w_ih, w_hh, b_ih, b_hh), halve_gates(*(g[n] for n in names))):
                    target.append(value)
            # as contiguous (in + 1, out) matrices: at seven rows `state @ M` is twice as fast so
            self.layers.append((with_bias(np.concatenate(w_ih), np.concatenate(b_ih)).T.contiguous(),
                                [with_bias(w, b).T.contiguous() for w, b in zip(w_hh, b_hh)]))
        self.hidden, self.decoder_layers = c.hidden, c.decoder_layers

    def encode(self, ids: np.ndarray, lengths: np.ndarray):
        """ids (B, L), lengths (B,) -> outputs (B, L, H) (zero past each length) and the decoder's
        start state (decoder layers, B, H): the two directions summed, as `Seq2SeqGesture.encode`."""
        h = self.hidden
        batch, width = ids.shape
        valid = np.arange(width)[None, :] < lengths[:, None]
        steps = np.arange(width)[None, :]
        reverse = np.where(valid, lengths[:, None] - 1 - steps, steps)  # an involution within each length
        rows = np.arange(batch)[:, None]
        x = self.embedding[ids]
        finals = []
        state = np.ones((2, batch, h + 1), np.float32)  # (direction, chunk, state + the bias's 1)
        gh = np.empty((2, batch, 3 * h), np.float32)
        gates, candidate = np.empty((2, batch, 2 * h), np.float32), np.empty((2, batch, h), np.float32)
        state_t, gh_t = torch.from_numpy(state), torch.from_numpy(gh)
        for input_matrix, hidden_matrices in self.layers:
            inputs = np.ones((batch * width, x.shape[-1] + 1), np.float32)
            inputs[:, :-1] = x.reshape(batch * width, -1)
            gi = torch.mm(torch.from_numpy(inputs), input_matrix).numpy().reshape(batch, width, 6 * h)
            gi = np.stack([gi[..., : 3 * h], gi[rows, reverse, 3 * h :]], axis=0)  # (2, B, L, 3H)
            state[..., :h] = 0.0
            out = np.zeros((2, batch, width, h), np.float32)
            for step in range(width):
                for direction in (0, 1):
                    torch.mm(state_t[direction], hidden_matrices[direction], out=gh_t[direction])
                live = valid[:, step]
                if live.all():
                    gru_in_place(gi[:, :, step], gh, state[..., :h], gates, candidate)
                else:  # finished chunks keep their state
                    new = state[..., :h].copy()
                    gru_in_place(gi[:, :, step], gh, new, gates, candidate)
                    state[:, live, :h] = new[:, live]
                out[:, live, step] = state[:, live, :h]
            finals.append(state[..., :h].sum(axis=0))
            x = np.concatenate([out[0], out[1][rows, reverse]], axis=-1)
        return x[..., :h] + x[..., h:], np.stack(finals[-self.decoder_layers :])
