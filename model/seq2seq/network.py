"""The proposed network: speech words -> upper-body poses (Yoon et al., ICRA 2019, Fig. 4).

Encoder: word embedding (initialised from word vectors, fine-tuned) -> bidirectional 2-layer GRU;
the two directions' outputs are summed. Decoder, one pose per step: attention over the encoder
outputs with the top decoder layer as the query (additive, Bahdanau); cat(previous pose, context)
-> linear -> batch norm -> ReLU -> 2-layer GRU -> linear to the pose (PCA) dimension. The first n
poses fed to the decoder are given (seed); after that it feeds on its own outputs.

The keys of the attention (`attn_key(encoder outputs)`) are computed once per sequence, not at
every decoder step; that is the same function as concatenating the query with every encoder output
and applying one linear layer, split in two.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

from model.seq2seq.vocabulary import PAD



@dataclass
class NetworkConfig:
    vocab_size: int
    embed_dim: int = 50  # GloVe 6B 50d by default (the paper: 300d Common Crawl)
    hidden: int = 200
    encoder_layers: int = 2
    decoder_layers: int = 2
    pose_dim: int = 10  # PCA components
    n_seed: int = 10  # the paper's n
    n_target: int = 20  # the paper's m
    dropout: float = 0.1  # between the GRU layers, i.e. on the first layers' outputs

    def to_dict(self) -> dict:
        return asdict(self)


class Seq2SeqGesture(nn.Module):
    def __init__(self, config: NetworkConfig, embeddings: torch.Tensor | None = None):
        super().__init__()
        self.config = c = config
        self.embedding = nn.Embedding(c.vocab_size, c.embed_dim, padding_idx=PAD)
        if embeddings is not None:
            with torch.no_grad():
                self.embedding.weight.copy_(embeddings)
        self.encoder = nn.GRU(c.embed_dim, c.hidden, c.encoder_layers, batch_first=True,
                              bidirectional=True, dropout=c.dropout if c.encoder_layers > 1 else 0.0)
        self.attn_query = nn.Linear(c.hidden, c.hidden, bias=False)
        self.attn_key = nn.Linear(c.hidden, c.hidden)
        self.attn_v = nn.Linear(c.hidden, 1, bias=False)
        self.pre = nn.Linear(c.pose_dim + c.hidden, c.hidden)
        self.pre_norm = nn.BatchNorm1d(c.hidden)
        self.decoder = nn.GRU(c.hidden, c.hidden, c.decoder_layers, batch_first=True,
                              dropout=c.dropout if c.decoder_layers > 1 else 0.0)
        self.post = nn.Linear(c.hidden, c.pose_dim)

    def encode(self, words: torch.Tensor, lengths: torch.Tensor):
        """words (B, L) token ids, lengths (B,) -> outputs (B, L, H), decoder start state (layers, B, H)."""
        embedded = self.embedding(words)
        packed = pack_padded_sequence(embedded, lengths.cpu(), batch_first=True, enforce_sorted=False)
        outputs, hidden = self.encoder(packed)
        outputs, _ = pad_packed_sequence(outputs, batch_first=True, total_length=words.shape[1])
        h = self.config.hidden
        outputs = outputs[..., :h] + outputs[..., h:]  # sum the two directions
        layers = self.config.encoder_layers
        hidden = hidden.view(layers, 2, -1, h).sum(dim=1)[-self.config.decoder_layers :]
        return outputs, hidden.contiguous()

    def forward(self, words: torch.Tensor, lengths: torch.Tensor, poses: torch.Tensor):
        """Decode a whole window.

        poses (B, n + m, D): the first n are the seed (the rest only set the length). Returns
        outputs (B, n + m, D), where outputs[:, 0] is the given first pose and outputs[:, t] the
        prediction made at step t, and attention weights (B, n + m - 1, L).
        """
        outputs, hidden = self.encode(words, lengths)
        return self.decode(outputs, hidden, lengths, poses)

    def decode(self, outputs: torch.Tensor, hidden: torch.Tensor, lengths: torch.Tensor, poses: torch.Tensor):
        """The decoder on a given encoding (`encode`'s outputs and state); see `forward`."""
        c = self.config
        keys = self.attn_key(outputs)
        # The context enters the decoder only through the pre-linear layer, so the encoder outputs
        # are multiplied by that layer's context weights once, not the context at every step.
        values = outputs @ self.pre.weight[:, c.pose_dim :].T
        mask = torch.arange(outputs.shape[1], device=outputs.device)[None, :] >= lengths[:, None].to(outputs.device)
        # The seed poses are known: their share of the pre-linear layer in one multiplication.
        w_pose = self.pre.weight[:, : c.pose_dim]
        seed_part = torch.addmm(self.pre.bias, poses[:, : c.n_seed].reshape(-1, c.pose_dim), w_pose.T)
        seed_part = seed_part.view(poses.shape[0], c.n_seed, -1).unbind(1)  # one backward op, not one per step
        # The top layer's state is both the attention query and its own GRU input: one product.
        top = c.decoder_layers - 1
        w_top = torch.cat([self.attn_query.weight, getattr(self.decoder, f"weight_hh_l{top}")])
        b_top = torch.cat([torch.zeros_like(self.attn_query.weight[:, 0]), getattr(self.decoder, f"bias_hh_l{top}")])

        hidden = list(hidden.unbind(0))
        tops, weights = [], []
        previous_pose = None
        for t in range(1, poses.shape[1]):
            pose_part = seed_part[t - 1] if t - 1 < c.n_seed else torch.addmm(self.pre.bias, previous_pose, w_pose.T)
            query, top_hh = torch.addmm(b_top, hidden[-1], w_top.T).split([c.hidden, 3 * c.hidden], dim=1)
            scores = self.attn_v(torch.tanh(keys + query[:, None, :])).squeeze(-1)
            attention = torch.softmax(scores.masked_fill(mask, float("-inf")), dim=-1)
            x = torch.relu(self.pre_norm(pose_part + torch.bmm(attention[:, None, :], values).squeeze(1)))
            hidden = self._decoder_layers(x, hidden, top_hh)
            weights.append(attention)
            tops.append(hidden[-1])
            if t >= c.n_seed:  # from now on the decoder feeds on its own output
                previous_pose = self.post(hidden[-1])
        # Every step's pose in one product (the fed-back ones are the same values).
        predicted = self.post(torch.stack(tops, dim=1))
        return torch.cat([poses[:, :1], predicted], dim=1), torch.stack(weights, dim=1)

    def _decoder_layers(self, x, hidden: list, top_hh):
        """The stacked GRU for one step; the top layer's hidden product is given (`top_hh`)."""
        gru, new_hidden = self.decoder, []
        for layer, h in enumerate(hidden):
            w_ih, b_ih = getattr(gru, f"weight_ih_l{layer}"), getattr(gru, f"bias_ih_l{layer}")
            gi = torch.addmm(b_ih, x, w_ih.T)
            if layer == len(hidden) - 1:
                gh = top_hh
            else:
                gh = torch.addmm(getattr(gru, f"bias_hh_l{layer}"), h, getattr(gru, f"weight_hh_l{layer}").T)
            x = gru_update(gi, gh, h)
            new_hidden.append(x)
            if layer < len(hidden) - 1 and self.training and gru.dropout > 0:
                x = nn.functional.dropout(x, gru.dropout, training=True)
        return new_hidden


def gru_update(gi: torch.Tensor, gh: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
    """PyTorch's GRU cell from the input and hidden products (gates in the order r, z, n).

    `split` and `chunk` rather than slicing: their backward is one concatenation, where every
    slice's backward fills a zero tensor and copies into it."""
    hidden = h.shape[1]
    gi_rz, gi_n = gi.split([2 * hidden, hidden], dim=1)
    gh_rz, gh_n = gh.split([2 * hidden, hidden], dim=1)
    r, z = torch.sigmoid(gi_rz + gh_rz).chunk(2, dim=1)
    n = torch.tanh(gi_n + r * gh_n)
    return n + z * (h - n)


@dataclass
class LossWeights:
    """Weights of the loss terms. The paper used alpha = 0.01, beta = 1 (`PAPER_LOSS`). With MSE and
    beta = 1, zero-mean noise added over a window of T poses raises the MSE by the noise's mean
    square and lowers the variance term by T / (T - 1) times that (the variance has ddof = 1; for
    m = 20, 1.05 times: measured +0.956 against -1.004), so noise lowers the paper's loss a little:
    it rewards jitter rather than punishing it, and training drifts into ever larger motion.

    The toolkit's default, `variance_mode="match"`, replaces the reward with a target: the squared
    difference between each component's spread over the window and the ground truth's (relative to
    the truth's, `spread_mismatch`), so the network is pushed toward as much motion as people make,
    and no further; noise beyond that raises the loss. `velocity` (gamma) does the same for the
    frame-to-frame differences and their changes: how quickly things move and turn, which MSE,
    averaging over what it cannot predict, damps most. Spreads are compared per joint coordinate
    (`spread_space="joints"`: the PCA's components map the poses there), so motion goes where
    people's goes; compared per PCA component, it went where people's does not (the README's
    table: FGD 5.6-7.1 against 5.7, semantic check 0.38-0.40 against 0.52)."""

    continuity: float = 0.01  # alpha, the paper's
    variance: float = 1.0  # beta
    variance_mode: str = "match"  # the spread against the truth's; "reward": the paper's -variance
    velocity: float = 1.0  # gamma: the steps' (and their changes') spread against the truth's; the paper has none
    spread_space: str = "joints"  # spreads matched per joint coordinate (the PCA's poses), or per component ("pca")


PAPER_LOSS = LossWeights(continuity=0.01, variance=1.0, variance_mode="reward", velocity=0.0)
LOSS_TERMS = ("loss", "mse", "continuity", "variance", "velocity")  # logged per epoch and per validation pass


def spread_mismatch(predicted: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """How far each window's spread over time (standard deviation, per component) is from the
    target's, relative to the target's mean spread over the batch: scale-free, 0 when they match.
    It judges how much things move, not when, so it does not regress to the mean as MSE does
    (0 for windows of fewer than two frames, which have no spread)."""
    if predicted.shape[1] < 2:
        return predicted.new_zeros(())
    spread = (predicted.var(dim=1) + 1e-8).sqrt()
    target_spread = (target.var(dim=1) + 1e-8).sqrt()
    return torch.mean(((spread - target_spread) / (target_spread.mean(dim=0) + 1e-6)) ** 2)


def gesture_loss(predicted: torch.Tensor, target: torch.Tensor, weights: LossWeights = LossWeights(),
                 basis: torch.Tensor | None = None):
    """The loss on the m generated poses (B, m, D): MSE + alpha continuity + beta variance + gamma
    velocity.

    continuity = mean over t of ||p_t - p_{t-1}||; variance = minus the variance of p_t over time
    ("reward", the paper's) or the mean squared difference of its standard deviation from the
    target's ("match", `spread_mismatch`); velocity = `spread_mismatch` of the steps p_t - p_{t-1}
    plus that of the steps' changes (acceleration).
    Returns (total, {"mse", "continuity", "variance", "velocity"}) with detached parts for logging.
    """
    mse = torch.mean((predicted - target) ** 2)
    if weights.spread_space == "joints" and basis is not None:  # `basis`: the PCA's components (k, 16)
        predicted_s, target_s = predicted @ basis, target @ basis
    else:
        predicted_s, target_s = predicted, target
    moves, target_moves = predicted_s[:, 1:] - predicted_s[:, :-1], target_s[:, 1:] - target_s[:, :-1]
    continuity = torch.linalg.vector_norm(predicted[:, 1:] - predicted[:, :-1], dim=-1).mean()
    if weights.variance_mode == "reward":
        variance = -predicted.var(dim=1).mean()
    elif weights.variance_mode == "match":
        variance = spread_mismatch(predicted_s, target_s)
    else:
        raise ValueError(f"variance_mode must be 'match' or 'reward', not {weights.variance_mode!r}")
    # how quickly things move and change direction: the steps' spread and the steps' changes' spread
    velocity = spread_mismatch(moves, target_moves) + spread_mismatch(moves[:, 1:] - moves[:, :-1],
                                                                      target_moves[:, 1:] - target_moves[:, :-1])
    total = mse + weights.continuity * continuity + weights.variance * variance + weights.velocity * velocity
    return total, {"mse": mse.detach(), "continuity": continuity.detach(), "variance": variance.detach(),
                   "velocity": velocity.detach()}
