import numpy as np
import pytest
import torch

from model.seq2seq.network import LossWeights, NetworkConfig, Seq2SeqGesture, gesture_loss
from model.seq2seq.reference_network import ReferenceSeq2Seq


def small_batch(vocab=50, batch=6, length=7, steps=30, dim=10, seed=0):
    g = torch.Generator().manual_seed(seed)
    lengths = torch.randint(3, length + 1, (batch,), generator=g)
    words = torch.randint(4, vocab, (batch, length), generator=g)
    words[torch.arange(length)[None, :] >= lengths[:, None]] = 0
    return words, lengths, torch.randn(batch, steps, dim, generator=g)


def test_sizes_follow_the_paper():
    net = Seq2SeqGesture(NetworkConfig(vocab_size=100))
    assert net.encoder.hidden_size == 200 and net.encoder.num_layers == 2 and net.encoder.bidirectional
    assert net.decoder.hidden_size == 200 and net.decoder.num_layers == 2
    assert net.post.out_features == 10 and net.pre.in_features == 10 + 200
    assert net.encoder.dropout == pytest.approx(0.1) and net.decoder.dropout == pytest.approx(0.1)


def test_forward_shapes_and_seed_handling():
    torch.manual_seed(0)
    net = Seq2SeqGesture(NetworkConfig(vocab_size=50, hidden=32)).eval()
    words, lengths, poses = small_batch()
    out, attention = net(words, lengths, poses)
    assert out.shape == (6, 30, 10) and attention.shape == (6, 29, 7)
    torch.testing.assert_close(out[:, 0], poses[:, 0])
    torch.testing.assert_close(attention.sum(-1), torch.ones(6, 29))
    # No attention on padding.
    pad = torch.arange(7)[None, :] >= lengths[:, None]
    assert attention.masked_select(pad[:, None, :].expand_as(attention)).abs().max() == 0
    # The targets after the seed are never looked at: the network feeds on its own outputs.
    changed = poses.clone()
    changed[:, 10:] = 99.0
    torch.testing.assert_close(net(words, lengths, changed)[0], out)
    # But the seed is.
    changed[:, 5] += 1.0
    assert not torch.allclose(net(words, lengths, changed)[0][:, 10:], out[:, 10:])


def test_agrees_with_the_straightforward_reference():
    torch.manual_seed(1)
    net = Seq2SeqGesture(NetworkConfig(vocab_size=50, hidden=24)).eval()
    ref = ReferenceSeq2Seq(net).eval()
    words, lengths, poses = small_batch(seed=2)
    with torch.no_grad():
        a, wa = net(words, lengths, poses)
        b, wb = ref(words, lengths, poses)
    torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(wa, wb, atol=1e-6, rtol=1e-5)


def test_gradients_agree_with_the_reference():
    torch.manual_seed(3)
    net = Seq2SeqGesture(NetworkConfig(vocab_size=50, hidden=24, dropout=0.0))
    ref = ReferenceSeq2Seq(net)
    words, lengths, poses = small_batch(seed=4)
    for model in (net, ref):
        loss, _ = gesture_loss(model(words, lengths, poses)[0][:, 10:], poses[:, 10:])
        loss.backward()
    h = 24
    pairs = [(net.attn_query.weight.grad, ref.attn.weight.grad[:, :h]), (net.attn_key.weight.grad, ref.attn.weight.grad[:, h:]),
             (net.attn_key.bias.grad, ref.attn.bias.grad), (net.attn_v.weight.grad[0], ref.v.grad),
             (net.embedding.weight.grad, ref.embedding.weight.grad), (net.pre.weight.grad, ref.pre_linear.weight.grad),
             (net.pre.bias.grad, ref.pre_linear.bias.grad), (net.post.weight.grad, ref.out.weight.grad)]
    pairs += [(p.grad, getattr(ref.gru, n).grad) for n, p in net.decoder.named_parameters()]
    pairs += [(p.grad, getattr(ref.encoder, n).grad) for n, p in net.encoder.named_parameters()]
    for ours, theirs in pairs:
        torch.testing.assert_close(ours, theirs, atol=1e-5, rtol=1e-4)


def test_loss_terms_by_hand():
    p = torch.tensor([[[0.0, 0.0], [3.0, 4.0], [3.0, 4.0]]])  # (B=1, m=3, D=2)
    y = torch.zeros_like(p)
    total, parts = gesture_loss(p, y, LossWeights(continuity=0.5, variance=2.0, variance_mode="reward", velocity=0.0))
    assert parts["mse"].item() == pytest.approx((9 + 16) * 2 / 6)
    assert parts["continuity"].item() == pytest.approx((5 + 0) / 2)  # mean step length
    var = np.var([0, 3, 3], ddof=1), np.var([0, 4, 4], ddof=1)
    assert parts["variance"].item() == pytest.approx(-np.mean(var))
    assert total.item() == pytest.approx(parts["mse"].item() + 0.5 * 2.5 - 2.0 * np.mean(var))
    # the toolkit's terms: each window's spread over time (and its steps' spread) against the truth's,
    # relative to the truth's mean spread over the batch
    rng = np.random.default_rng(0)
    p2, y2 = rng.normal(size=(4, 5, 3)), rng.normal(size=(4, 5, 3)) * 2

    def mismatch(a, b):
        sa, sb = a.std(axis=1, ddof=1), b.std(axis=1, ddof=1)
        return np.mean(((sa - sb) / sb.mean(axis=0)) ** 2)

    total, parts = gesture_loss(torch.tensor(p2), torch.tensor(y2),
                                LossWeights(continuity=0.5, variance=2.0, variance_mode="match", velocity=3.0))
    assert parts["variance"].item() == pytest.approx(mismatch(p2, y2), rel=1e-4)
    assert parts["velocity"].item() == pytest.approx(mismatch(np.diff(p2, axis=1), np.diff(y2, axis=1))
                                                     + mismatch(np.diff(p2, 2, axis=1), np.diff(y2, 2, axis=1)), rel=1e-4)
    assert total.item() == pytest.approx(parts["mse"].item() + 0.5 * parts["continuity"].item()
                                         + 2.0 * parts["variance"].item() + 3.0 * parts["velocity"].item(), rel=1e-6)
    assert gesture_loss(torch.tensor(y2), torch.tensor(y2))[1]["variance"].item() < 1e-6  # 0 when they match
    # in joint coordinates: the spreads of the poses the components make (here a basis of 3 -> 4 coordinates)
    basis = rng.normal(size=(3, 4))
    joints = LossWeights(variance=1.0, variance_mode="match", velocity=1.0, spread_space="joints")
    _, parts = gesture_loss(torch.tensor(p2), torch.tensor(y2), joints, torch.tensor(basis))
    assert parts["variance"].item() == pytest.approx(mismatch(p2 @ basis, y2 @ basis), rel=1e-4)
    assert parts["mse"].item() == pytest.approx(np.mean((p2 - y2) ** 2))  # the MSE stays in PCA space
    with pytest.raises(ValueError, match="variance_mode must be 'match' or 'reward'"):
        gesture_loss(p, y, LossWeights(variance_mode="more"))


def test_the_papers_variance_weight_rewards_temporal_noise():
    """With beta = 1, zero-mean noise over time raises the MSE by its mean square and lowers the
    variance term by T / (T - 1) times that (ddof = 1), so the paper's loss goes down: why
    training uses a smaller beta."""
    g = torch.Generator().manual_seed(0)
    steps = 20
    target = torch.randn(256, steps, 10, generator=g)
    noise = torch.randn(256, steps, 10, generator=g)
    noise -= noise.mean(dim=1, keepdim=True)
    power = noise.pow(2).mean().item()
    paper = LossWeights(continuity=0.0, variance=1.0, variance_mode="reward", velocity=0.0)
    clean, clean_parts = gesture_loss(target, target, paper)
    noisy, noisy_parts = gesture_loss(target + noise, target, paper)
    assert (noisy_parts["mse"] - clean_parts["mse"]).item() == pytest.approx(power, rel=1e-5)
    variance_fall = (noisy_parts["variance"] - clean_parts["variance"]).item()
    assert -variance_fall == pytest.approx(steps / (steps - 1) * power, rel=0.03)
    assert noisy.item() < clean.item()  # the noise lowers the paper's loss
    smaller = LossWeights(continuity=0.0, variance=0.1, variance_mode="reward", velocity=0.0)
    assert gesture_loss(target + noise, target, smaller)[0] > gesture_loss(target, target, smaller)[0] + 0.5
    # matching the truth's spread: the noise is punished (MSE, a wider spread, jerky steps), however large beta
    matched = LossWeights(continuity=0.0, variance=5.0, variance_mode="match", velocity=1.0)
    assert gesture_loss(target + noise, target, matched)[0] > gesture_loss(target, target, matched)[0] + power
