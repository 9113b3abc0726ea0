import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core import Motion, Transcript, UserError, Word


def smooth_motion(n_frames: int, fps: float, dims: int = 2, freq: float = 0.8) -> Motion:
    t = np.arange(n_frames) / fps
    poses = np.zeros((n_frames, 8, dims))
    for j in range(8):
        for d in range(dims):
            poses[:, j, d] = 0.3 * np.sin(2 * np.pi * freq * t + j + 0.5 * d) + 0.1 * j
    return Motion(poses, fps)


def test_transcript_from_text_drops_punctuation_and_keeps_case():
    tr = Transcript.from_text("Hello, world! It's BIG.")
    assert [w.text for w in tr] == ["Hello", "world", "It's", "BIG"]
    assert tr.tokens() == ["hello", "world", "it's", "big"]
    assert not tr.timed and math.isnan(tr.duration)


def test_transcript_between_and_chunks():
    tr = Transcript.from_timed([("a", 0.0, 0.4), ("b", 0.5, 0.9), ("c", 1.0, 1.6), ("d", 2.0, 2.2)])
    assert tr.timed and tr.duration == 2.2
    assert [w.text for w in tr.between(0.45, 1.05)] == ["b", "c"]
    assert [w.text for w in tr.between(1.6, 2.0)] == []  # touching ends do not overlap
    assert [len(c) for c in tr.chunks(3)] == [3, 1]
    assert tr.shifted(1.0).words[0] == Word("a", 1.0, 1.4)
    with pytest.raises(ValueError):
        Transcript.from_text("no times").between(0, 1)


def test_motion_rejects_bad_shapes():
    with pytest.raises(ValueError):
        Motion(np.zeros((5, 7, 2)), 12)
    with pytest.raises(ValueError):
        Motion(np.zeros((5, 8, 4)), 12)
    with pytest.raises(ValueError):
        Motion(np.zeros((5, 8, 2)), 0)
    m = Motion(np.zeros((24, 8, 3)), 12)
    assert m.poses.dtype == np.float32 and m.duration == 2.0


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 80), duration=st.floats(0.05, 20.0), fps=st.sampled_from([12.0, 24.0, 25.0, 30.0]))
def test_time_stretch_length_and_ends(n, duration, fps):
    m = smooth_motion(n, fps)
    out = m.time_stretch(duration)
    assert len(out) == max(1, round(duration * fps))
    assert out.fps == fps
    np.testing.assert_allclose(out.poses[0], m.poses[0], atol=1e-5)
    if len(out) > 1:
        np.testing.assert_allclose(out.poses[-1], m.poses[-1], atol=1e-5)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(24, 120), up=st.sampled_from([24.0, 25.0, 30.0, 60.0]), freq=st.floats(0.1, 1.0))
def test_resample_up_and_down_recovers_a_smooth_motion(n, up, freq):
    m = smooth_motion(n, 12.0, freq=freq)
    back = m.resample(up).resample(12.0)
    assert len(back) == len(m)
    # Ends may differ slightly where the spline has no data beyond the last frame.
    np.testing.assert_allclose(back.poses[2:-2], m.poses[2:-2], atol=0.02)


def test_resample_length_and_linear_motion_is_exact():
    ramp = np.linspace(0, 1, 25)[:, None, None] * np.ones((1, 8, 2))
    m = Motion(ramp, 25.0)
    up = m.resample(50.0)
    assert len(up) == 50
    # Frame i of the result shows time i / 50 s, i.e. source frame i / 2 (clamped at the end).
    expected = np.minimum(np.arange(50) / 2, 24) / 24
    np.testing.assert_allclose(up.poses[:, 0, 0], expected, atol=1e-5)
    assert len(m.resample(12.0)) == 12


@settings(max_examples=30, deadline=None)
@given(n_a=st.integers(2, 40), n_b=st.integers(2, 40), overlap=st.integers(0, 30))
def test_crossfade_is_continuous(n_a, n_b, overlap):
    a = Motion(np.zeros((n_a, 8, 2)), 12)
    b = Motion(np.ones((n_b, 8, 2)), 12)
    out = a.crossfade(b, overlap)
    k = min(overlap, n_a, n_b)
    assert len(out) == n_a + n_b - k
    steps = np.diff(out.poses[:, 0, 0])
    assert np.all(steps >= -1e-7)  # from 0 up to 1 without going back
    # The jump between 0 and 1 is spread over k + 1 steps.
    assert steps.max() <= 1.0 / (k + 1) + 1e-6


def test_concatenate_and_save_load_round_trip(tmp_path):
    a, b = smooth_motion(10, 12), smooth_motion(5, 12)
    joined = Motion.concatenate([a, b])
    assert len(joined) == 15
    np.testing.assert_array_equal(joined.poses[10:], b.poses)
    with pytest.raises(ValueError):
        Motion.concatenate([a, smooth_motion(5, 25)])
    path = tmp_path / "m.npz"
    joined.save(path)
    loaded = Motion.load(path)
    np.testing.assert_array_equal(loaded.poses, joined.poses)
    assert loaded.fps == 12
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(UserError, match="not a motion file"):
        Motion.load(tmp_path / "bad.npz")
