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
