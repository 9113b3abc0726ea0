"""The fast encoder against the torch encoder, and the lock-step fast decoder against the torch
network decoding chunk after chunk."""

import numpy as np
import pytest
import torch

from model.seq2seq.fast_decoder import FastDecoder
from model.seq2seq.fast_encoder import FastEncoder
from model.seq2seq.network import NetworkConfig, Seq2SeqGesture


def random_model(n_seed=10, n_target=20, attention_scale=1.0, seed=0, encoder_layers=2):
    torch.manual_seed(seed)
    model = Seq2SeqGesture(NetworkConfig(vocab_size=40, hidden=32, n_seed=n_seed, n_target=n_target,
                                         encoder_layers=encoder_layers))
    with torch.no_grad():  # batch norm statistics away from the identity, so folding them matters
        model.pre_norm.running_mean.uniform_(-0.5, 0.5)
        model.pre_norm.running_var.uniform_(0.5, 2.0)
        model.pre_norm.weight.uniform_(0.5, 1.5)
        model.pre_norm.bias.uniform_(-0.2, 0.2)
        model.attn_v.weight.mul_(attention_scale)
    return model.eval()


def chunk_by_chunk(model, ids, lengths, seed):
    """Each chunk decoded alone by the torch network, seeded with the previous one's last n poses."""
    c = model.config
    results = []
    with torch.inference_mode():
        outputs, hidden = model.encode(ids, lengths)
        for k in range(len(ids)):
            poses = torch.zeros(1, c.n_seed + c.n_target, c.pose_dim)
            poses[0, : c.n_seed] = torch.from_numpy(seed)
            out, attention = model.decode(outputs[k : k + 1, : lengths[k]], hidden[:, k : k + 1], lengths[k : k + 1], poses)
            results.append((out[0].numpy(), attention[0].numpy()))
            seed = results[-1][0][-c.n_seed :]
    return outputs.numpy(), hidden.numpy(), results


def unfused_chunk(model, outputs, hidden, length, seed):
    """One chunk decoded by the network's equations as written, in float64 numpy: no folded batch
    norm, no stacked matrices, no halved gates, softmax normalised at every step. Returns poses
    (n + m, D) and attention (n + m - 1, length)."""
    c = model.config
    g = {k: v.detach().double().numpy() for k, v in model.state_dict().items()}
    sigmoid = lambda a: 1 / (1 + np.exp(-a))  # noqa: E731

    def gru(layer, x, state):
        gi = g[f"decoder.weight_ih_l{layer}"] @ x + g[f"decoder.bias_ih_l{layer}"]
        gh = g[f"decoder.weight_hh_l{layer}"] @ state + g[f"decoder.bias_hh_l{layer}"]
        (ri, zi, ni), (rh, zh, nh) = np.split(gi, 3), np.split(gh, 3)
        r, z = sigmoid(ri + rh), sigmoid(zi + zh)
        candidate = np.tanh(ni + r * nh)
        return (1 - z) * candidate + z * state

    enc = outputs[:length].astype(np.float64)
    states = [hidden[0].astype(np.float64), hidden[1].astype(np.float64)]
    poses, weights = [seed[0].astype(np.float64)], []
    for t in range(1, c.n_seed + c.n_target):
        previous = seed[t - 1] if t - 1 < c.n_seed else poses[-1]
        query = g["attn_query.weight"] @ states[1]
        scores = np.tanh(enc @ g["attn_key.weight"].T + g["attn_key.bias"] + query) @ g["attn_v.weight"][0]
        attention = np.exp(scores - scores.max())
        attention /= attention.sum()
        context = attention @ enc
        pre = g["pre.weight"] @ np.concatenate([previous, context]) + g["pre.bias"]
        normed = (pre - g["pre_norm.running_mean"]) / np.sqrt(g["pre_norm.running_var"] + model.pre_norm.eps)
        x = np.maximum(normed * g["pre_norm.weight"] + g["pre_norm.bias"], 0.0)
        states[0] = gru(0, x, states[0])
        states[1] = gru(1, states[0], states[1])
        poses.append(g["post.weight"] @ states[1] + g["post.bias"])
        weights.append(attention)
    return np.stack(poses), np.stack(weights)


def one_chunk_inputs(model, length=6, seed=0):
    rng = np.random.default_rng(seed)
    ids = rng.integers(4, 40, (1, length))
    with torch.inference_mode():
        outputs, hidden = model.encode(torch.from_numpy(ids), torch.tensor([length]))
    return outputs[0].numpy(), hidden[:, 0].numpy(), rng.normal(size=(model.config.n_seed, 10)).astype(np.float32)


def test_the_plain_numpy_decoder_is_the_network():
    """The reference below is right: one chunk by the equations equals the torch network."""
    model = random_model()
    outputs, hidden, seed = one_chunk_inputs(model)
    poses, attention = unfused_chunk(model, outputs, hidden, 6, seed)
    c = model.config
    padded = torch.zeros(1, c.n_seed + c.n_target, c.pose_dim)
    padded[0, : c.n_seed] = torch.from_numpy(seed)
    with torch.inference_mode():
        want_poses, want_attention = model.decode(torch.from_numpy(outputs)[None], torch.from_numpy(hidden)[:, None],
                                                  torch.tensor([6]), padded)
    np.testing.assert_allclose(poses, want_poses[0].numpy(), atol=1e-5)
    np.testing.assert_allclose(attention, want_attention[0].numpy(), atol=1e-6)


@pytest.mark.parametrize("n_seed, n_target", [(10, 20), (10, 5), (3, 20)])
def test_folding_one_chunk_equals_the_plain_equations(n_seed, n_target):
    """Folding: a single chunk (no lock step) against the equations. A failure here is in the
    folded matrices, not in the schedule."""
    model = random_model(n_seed, n_target)
    outputs, hidden, seed = one_chunk_inputs(model, seed=n_target)
    want_poses, want_attention = unfused_chunk(model, outputs, hidden, 6, seed)
    [(poses, attention)] = FastDecoder(model).decode_chunks(outputs[None], hidden[:, None], np.array([6]), seed)
    np.testing.assert_allclose(poses, want_poses, atol=2e-5)
    np.testing.assert_allclose(attention, want_attention, atol=2e-6)


@pytest.mark.parametrize("n_seed, n_target, n_chunks", [(10, 20, 7), (10, 10, 4), (10, 5, 6), (3, 20, 3)])
def test_schedule_lock_step_equals_the_same_decoder_chunk_by_chunk(n_seed, n_target, n_chunks):
    """Scheduling: the fast decoder on all chunks at once against itself one chunk per call, each
    seeded with the previous chunk's poses m .. m + n - 1. Both use the same folded matrices, so a
    failure here is in the lock-step plan."""
    model = random_model(n_seed, n_target, seed=n_chunks)
    rng = np.random.default_rng(n_chunks)
    lengths = rng.integers(3, 9, n_chunks)
    ids = rng.integers(4, 40, (n_chunks, lengths.max()))
    ids[np.arange(lengths.max()) >= lengths[:, None]] = 0
    with torch.inference_mode():
        outputs, hidden = (a.numpy() for a in model.encode(torch.from_numpy(ids), torch.from_numpy(lengths)))
    seed = rng.normal(size=(n_seed, 10)).astype(np.float32)
    decoder = FastDecoder(model)
    together = decoder.decode_chunks(outputs, hidden, lengths, seed)
    for k in range(n_chunks):
        [(poses, attention)] = decoder.decode_chunks(np.ascontiguousarray(outputs[k : k + 1]),
                                                     np.ascontiguousarray(hidden[:, k : k + 1]), lengths[k : k + 1], seed)
        np.testing.assert_allclose(together[k][0], poses, atol=1e-6)
        np.testing.assert_allclose(together[k][1], attention[:, : lengths[k]], atol=1e-7)
        seed = poses[n_target : n_target + n_seed]


@pytest.mark.parametrize("n_seed, n_target, n_chunks", [
    (10, 20, 7),  # the paper's sizes: two chunks in flight
    (10, 20, 1),
    (10, 10, 4),  # n = m: a new chunk starts as the last one's seed poses end
    (10, 5, 6),  # n > m: three chunks in flight, inputs gathered row by row
    (3, 20, 3),
])
def test_lock_step_equals_chunk_by_chunk(n_seed, n_target, n_chunks):
    model = random_model(n_seed, n_target)
    rng = np.random.default_rng(n_chunks)
    lengths = rng.integers(3, 9, n_chunks)
    ids = rng.integers(4, 40, (n_chunks, lengths.max()))
    ids[np.arange(lengths.max()) >= lengths[:, None]] = 0
    seed = rng.normal(size=(n_seed, 10)).astype(np.float32)
    outputs, hidden, expected = chunk_by_chunk(model, torch.from_numpy(ids), torch.from_numpy(lengths), seed)

    got = FastDecoder(model).decode_chunks(outputs, hidden, lengths, seed)

    assert len(got) == n_chunks
    for k, ((poses, attention), (want_poses, want_attention)) in enumerate(zip(got, expected)):
        assert poses.shape == (n_seed + n_target, 10) and attention.shape == (n_seed + n_target - 1, lengths[k])
        np.testing.assert_allclose(poses, want_poses, atol=2e-5)
        np.testing.assert_allclose(attention, want_attention[:, : lengths[k]], atol=2e-6)
        np.testing.assert_allclose(attention.sum(1), 1.0, atol=1e-5)


def test_large_attention_scores_are_shifted_before_exp():
    # sum |v| far above 60: exp of the raw scores could overflow, so the decoder takes the max out.
    model = random_model(10, 20, attention_scale=400.0)
    assert model.attn_v.weight.abs().sum() > 60
    lengths = np.array([5, 3, 7])
    ids = np.full((3, 7), 5)
    ids[np.arange(7) >= lengths[:, None]] = 0
    seed = np.zeros((10, 10), np.float32)
    outputs, hidden, expected = chunk_by_chunk(model, torch.from_numpy(ids), torch.from_numpy(lengths), seed)
    with np.errstate(all="raise"):
        got = FastDecoder(model).decode_chunks(outputs, hidden, lengths, seed)
    for (poses, attention), (want_poses, want_attention) in zip(got, expected):
        assert np.isfinite(attention).all()
        np.testing.assert_allclose(attention, want_attention[:, : attention.shape[1]], atol=1e-4)
        np.testing.assert_allclose(poses, want_poses, atol=1e-4)


@pytest.mark.parametrize("lengths, encoder_layers", [
    ([6, 6, 6, 5, 6, 6, 4], 2),  # a 25-word sentence's chunks (with <sos> and <eos>)
    ([1, 9, 3], 2),  # a chunk of one token beside a long one
    ([5, 5], 2),  # all the same length: no masking
    ([4, 7, 2, 7], 3),  # three layers: the decoder starts from the last two
])
def test_fast_encoder_equals_the_torch_encoder(lengths, encoder_layers):
    model = random_model(encoder_layers=encoder_layers, seed=len(lengths))
    rng = np.random.default_rng(encoder_layers)
    lengths = np.array(lengths)
    ids = rng.integers(4, 40, (len(lengths), lengths.max()))
    ids[np.arange(lengths.max()) >= lengths[:, None]] = 0
    with torch.inference_mode():
        want_outputs, want_hidden = model.encode(torch.from_numpy(ids), torch.from_numpy(lengths))
    outputs, hidden = FastEncoder(model).encode(ids, lengths)
    assert outputs.shape == tuple(want_outputs.shape) and hidden.shape == tuple(want_hidden.shape)
    np.testing.assert_allclose(outputs, want_outputs.numpy(), atol=1e-5)
    np.testing.assert_allclose(hidden, want_hidden.numpy(), atol=1e-5)
    assert not outputs[np.arange(lengths.max())[None, :] >= lengths[:, None]].any()  # zero past each length


def test_reused_buffers_keep_calls_apart():
    # The decoder keeps its buffers per (chunks, width) between calls; each call must still stand alone.
    model = random_model()
    decoder = FastDecoder(model)
    rng = np.random.default_rng(4)
    for lengths in ([5, 7, 3], [2, 7, 7], [4, 4]):  # same shape twice, then another
        lengths = np.array(lengths)
        ids = rng.integers(4, 40, (len(lengths), 7))
        ids[np.arange(7) >= lengths[:, None]] = 0
        seed = rng.normal(size=(10, 10)).astype(np.float32)
        outputs, hidden, expected = chunk_by_chunk(model, torch.from_numpy(ids), torch.from_numpy(lengths), seed)
        got = decoder.decode_chunks(outputs, hidden, lengths, seed)
        for (poses, attention), (want_poses, want_attention) in zip(got, expected):
            np.testing.assert_allclose(poses, want_poses, atol=2e-5)
            np.testing.assert_allclose(attention, want_attention[:, : attention.shape[1]], atol=2e-6)
    assert len(decoder._layouts) == 2
