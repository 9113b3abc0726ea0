"""A straightforward implementation of the same network, the reference of the tests and benchmarks.

Written the way the authors' public code runs its decoder: one step at a time, the attention
energy recomputed from the concatenation of the query with every encoder output at every step,
one `nn.GRU` call per step. It holds its own copy of the weights of a `Seq2SeqGesture`, arranged
as that code arranges them, so both compute the same function.
"""

import torch
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence


class ReferenceSeq2Seq(nn.Module):
    def __init__(self, ours):
        super().__init__()
        c = ours.config
        self.config = c
        self.embedding = nn.Embedding(c.vocab_size, c.embed_dim, padding_idx=0)
        self.encoder = nn.GRU(c.embed_dim, c.hidden, c.encoder_layers, batch_first=True, bidirectional=True, dropout=c.dropout)
        self.attn = nn.Linear(2 * c.hidden, c.hidden)  # on cat(query, encoder output)
        self.v = nn.Parameter(torch.zeros(c.hidden))
        self.pre_linear = nn.Linear(c.pose_dim + c.hidden, c.hidden)
        self.pre_bn = nn.BatchNorm1d(c.hidden)
        self.gru = nn.GRU(c.hidden, c.hidden, c.decoder_layers, batch_first=True, dropout=c.dropout)
        self.out = nn.Linear(c.hidden, c.pose_dim)
        with torch.no_grad():
            self.embedding.weight.copy_(ours.embedding.weight)
            self.encoder.load_state_dict(ours.encoder.state_dict())
            self.attn.weight.copy_(torch.cat([ours.attn_query.weight, ours.attn_key.weight], dim=1))
            self.attn.bias.copy_(ours.attn_key.bias)
            self.v.copy_(ours.attn_v.weight[0])
            self.pre_linear.load_state_dict(ours.pre.state_dict())
            self.pre_bn.load_state_dict(ours.pre_norm.state_dict())
            self.gru.load_state_dict(ours.decoder.state_dict())
            self.out.load_state_dict(ours.post.state_dict())

    def forward(self, words, lengths, poses):
        c = self.config
        packed = pack_padded_sequence(self.embedding(words), lengths.cpu(), batch_first=True, enforce_sorted=False)
        enc, hidden = self.encoder(packed)
        enc, _ = pad_packed_sequence(enc, batch_first=True, total_length=words.shape[1])
        enc = enc[..., : c.hidden] + enc[..., c.hidden :]
        hidden = hidden.view(c.encoder_layers, 2, -1, c.hidden).sum(dim=1)[-c.decoder_layers :].contiguous()
        mask = torch.arange(words.shape[1])[None, :] >= lengths[:, None]
        decoder_input = poses[:, 0]
        outputs, weights = [decoder_input], []
        for t in range(1, poses.shape[1]):
            query = hidden[-1].unsqueeze(1).repeat(1, enc.shape[1], 1)
            energy = torch.tanh(self.attn(torch.cat([query, enc], dim=2)))
            scores = torch.matmul(energy, self.v).masked_fill(mask, float("-inf"))
            attention = torch.softmax(scores, dim=1)
            context = torch.bmm(attention.unsqueeze(1), enc).squeeze(1)
            x = torch.relu(self.pre_bn(self.pre_linear(torch.cat([decoder_input, context], dim=1))))
            output, hidden = self.gru(x.unsqueeze(1), hidden)
            pose = self.out(output.squeeze(1))
            outputs.append(pose)
            weights.append(attention)
            decoder_input = poses[:, t] if t < c.n_seed else pose
        return torch.stack(outputs, dim=1), torch.stack(weights, dim=1)
