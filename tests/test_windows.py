import numpy as np
import pytest

from core import Motion, Transcript
from model.corpus.ted import Clip
from model.corpus.windows import WindowConfig, make_samples


def clip_with(n_frames=70, words=()):
    poses = np.arange(n_frames, dtype=np.float32)[:, None, None] * np.ones((1, 8, 2), np.float32)
    return Clip("v", 0, "train", Transcript.from_timed(words), Motion(poses, 12.0), 0.0)


def test_windows_hand_checked():
    # 70 frames at 12 fps; windows of 30 frames (2.5 s) every 10 frames start at 0, 10, ..., 40.
    words = [("one", 0.1, 0.4), ("two", 0.5, 0.9), ("three", 1.0, 1.5), ("four", 2.6, 3.0), ("five", 3.4, 3.9), ("six", 5.0, 5.5)]
    samples = make_samples([clip_with(70, words)], WindowConfig(stride=10, min_words=2))
    # Window s covers [s/12, (s+30)/12) s: 0 -> [0, 2.5), 10 -> [0.83, 3.33), 20 -> [1.67, 4.17),
    # 30 -> [2.5, 5.0), 40 -> [3.33, 5.83).
    assert samples.words == [["one", "two", "three"], ["two", "three", "four"], ["four", "five"], ["four", "five"], ["five", "six"]]
    assert samples.start.tolist() == [0, 10, 20, 30, 40]
    assert samples.poses.shape == (5, 30, 8, 2)
    np.testing.assert_array_equal(samples.poses[2, :, 0, 0], np.arange(20, 50))  # frames 20..49
    assert samples.dropped_few_words == 0


def test_windows_with_too_few_words_are_dropped_and_counted():
    words = [("alone", 0.1, 0.4)]
    samples = make_samples([clip_with(70, words)], WindowConfig(stride=20, min_words=1))
    assert samples.words == [["alone"]] and samples.dropped_few_words == 2  # starts 0, 20, 40
    none = make_samples([clip_with(70, words)], WindowConfig(stride=20, min_words=2))
    assert len(none) == 0 and none.dropped_few_words == 3 and none.poses.shape == (0, 30, 8, 2)


def test_configurable_sizes_and_short_clips():
    cfg = WindowConfig(n_seed=4, n_target=6, stride=5, min_words=0)
    samples = make_samples([clip_with(9), clip_with(30)], cfg)
    # The 9-frame clip is shorter than one window; the 30-frame clip gives starts 0, 5, ..., 20.
    assert samples.clip.tolist() == [1] * 5 and samples.poses.shape == (5, 10, 8, 2)
    with pytest.raises(ValueError):
        make_samples([], WindowConfig(stride=0))
