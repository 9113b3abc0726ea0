"""Training samples: windows of n seed poses + m target poses with the words spoken in them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.corpus.ted import Clip


@dataclass(frozen=True)
class WindowConfig:
    n_seed: int = 10  # poses the decoder is given (the paper's n)
    n_target: int = 20  # poses it makes (the paper's m)
    stride: int = 10  # frames between window starts
    min_words: int = 2  # windows with fewer words are dropped

    @property
    def length(self) -> int:
        return self.n_seed + self.n_target


@dataclass
class Samples:
    """Aligned training pairs: `poses[i]` (n + m, 8, 2) and the tokens `words[i]` spoken then."""

    poses: np.ndarray
    words: list[list[str]]
    clip: np.ndarray  # index into the clip list the samples came from
    start: np.ndarray  # first frame of the window in its clip
    config: WindowConfig
    dropped_few_words: int = 0

    def __len__(self) -> int:
        return len(self.words)


def make_samples(clips: list[Clip], config: WindowConfig = WindowConfig()) -> Samples:
    """Slide a window of n + m frames over each clip; keep windows with at least `min_words` words.

    A window covers frames [s, s + n + m) at the clip's fps, i.e. seconds [s / fps, (s + n + m) / fps),
    and takes every word spoken at least partly inside that time.
    """
    if config.n_seed < 1 or config.n_target < 1 or config.stride < 1:
        raise ValueError("n_seed, n_target and stride must be at least 1")
    poses, words, clip_ids, starts = [], [], [], []
    dropped = 0
    for i, clip in enumerate(clips):
        fps = clip.motion.fps
        for s in range(0, len(clip.motion) - config.length + 1, config.stride):
            tokens = clip.transcript.between(s / fps, (s + config.length) / fps).tokens() if len(clip.transcript) else []
            if len(tokens) < config.min_words:
                dropped += 1
                continue
            poses.append(clip.motion.poses[s : s + config.length])
            words.append(tokens)
            clip_ids.append(i)
            starts.append(s)
    shape = (len(poses), config.length) + (clips[0].motion.poses.shape[1:] if clips else (8, 2))
    stacked = np.stack(poses) if poses else np.zeros(shape, np.float32)
    return Samples(stacked, words, np.array(clip_ids, int), np.array(starts, int), config, dropped)
