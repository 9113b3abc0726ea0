"""Word <-> id table of the network, with the special tokens PAD 0, SOS 1, EOS 2, UNK 3 (plain
Python and numpy: no torch)."""

from __future__ import annotations

from collections import Counter
from typing import Iterable

import numpy as np

PAD, SOS, EOS, UNK = 0, 1, 2, 3
SPECIALS = ("<pad>", "<sos>", "<eos>", "<unk>")


class Vocabulary:
    def __init__(self, words: Iterable[str]):
        self.words = list(words)
        if tuple(self.words[: len(SPECIALS)]) != SPECIALS:
            raise ValueError("a vocabulary starts with the special tokens")
        self.index = {w: i for i, w in enumerate(self.words)}

    @classmethod
    def build(cls, token_lists: Iterable[list[str]], min_count: int = 1) -> "Vocabulary":
        """From training texts: words seen at least `min_count` times, most frequent first."""
        counts = Counter(t for tokens in token_lists for t in tokens)
        ranked = sorted((w for w, n in counts.items() if n >= min_count), key=lambda w: (-counts[w], w))
        return cls(list(SPECIALS) + ranked)

    def __len__(self) -> int:
        return len(self.words)

    def encode(self, tokens: list[str]) -> list[int]:
        """[SOS] words [EOS]; unknown words become UNK."""
        return [SOS] + [self.index.get(t.lower(), UNK) for t in tokens] + [EOS]

    def batch(self, token_lists: list[list[str]]) -> tuple[np.ndarray, np.ndarray]:
        """Padded ids (B, L) and lengths (B,)."""
        encoded = [self.encode(t) for t in token_lists]
        lengths = np.array([len(e) for e in encoded], dtype=np.int64)
        ids = np.full((len(encoded), lengths.max(initial=2)), PAD, dtype=np.int64)
        for row, e in enumerate(encoded):
            ids[row, : len(e)] = e
        return ids, lengths
