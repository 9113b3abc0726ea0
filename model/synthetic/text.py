"""The synthetic corpus's speech: sentences from a small grammar, spoken at a realistic rate.

The grammar, its vocabulary (over 1,000 words, nearly all in GloVe) and the gesture lexicon live
in `model/synthetic/lexicon.toml`, so an experimenter can change the language without code.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from core.types import Word

CONTENT_POS = ("noun", "verb", "adjective", "adverb")
_SLOT = re.compile(r"\{(\w+)\}")


@dataclass(frozen=True)
class Lexicon:
    """Parts of speech, sentence patterns and the word -> gesture-kind table."""

    words: dict[str, tuple[str, ...]]
    patterns: tuple[str, ...]
    gestures: dict[str, str]

    @classmethod
    def load(cls, path: str | Path | None = None) -> "Lexicon":
        data = tomllib.loads(lexicon_text(path))
        words = {pos: tuple(dict.fromkeys(v.split())) for pos, v in data["words"].items()}
        gestures = {w: kind for kind, v in data["gestures"].items() for w in v.split()}
        patterns = tuple(data["templates"]["patterns"])
        for pattern in patterns:
            for slot in _SLOT.findall(pattern):
                if slot not in words:
                    raise ValueError(f"pattern {pattern!r} names unknown part of speech {slot!r}")
        return cls(words, patterns, gestures)

    def vocabulary(self) -> set[str]:
        """Every word the grammar can produce."""
        vocab = {w for ws in self.words.values() for w in ws} | set(self.gestures)
        for pattern in self.patterns:
            vocab |= {w for w in _SLOT.sub(" ", pattern).split()}
        return vocab

    def content_words(self) -> frozenset[str]:
        """Words that may carry a beat gesture when they have no lexical gesture."""
        return frozenset(w for pos in CONTENT_POS for w in self.words.get(pos, ()))


def lexicon_text(path: str | Path | None = None) -> str:
    """The lexicon file's text: the package's `lexicon.toml` unless `path` names another."""
    if path is None:
        return resources.files("model").joinpath("synthetic/lexicon.toml").read_text()
    return Path(path).read_text()


class SentenceMaker:
    """Draws sentences from the lexicon's patterns; gesture words are drawn more often than
    their share of a word list, so the lexicon's gestures are common enough to learn."""

    def __init__(self, lexicon: Lexicon, gesture_word_share: float = 0.1):
        self.lexicon = lexicon
        self.share = gesture_word_share
        self._gesture_subset = {
            pos: tuple(w for w in ws if w in lexicon.gestures) for pos, ws in lexicon.words.items()
        }

    def sentence(self, rng: np.random.Generator) -> list[str]:
        pattern = self.lexicon.patterns[rng.integers(len(self.lexicon.patterns))]

        def fill(match: re.Match) -> str:
            pos = match.group(1)
            subset = self._gesture_subset[pos]
            pool = subset if subset and rng.random() < self.share else self.lexicon.words[pos]
            return pool[rng.integers(len(pool))]

        return _SLOT.sub(fill, pattern).split()


def speak(
    sentences: list[list[str]],
    rng: np.random.Generator,
    tempo: float = 1.0,
    start: float = 0.0,
) -> list[Word]:
    """Word timings for sentences spoken one after another, about 2.5 words/s at tempo 1.

    A word lasts in proportion to its length, with variation; short gaps separate words, longer
    pauses separate sentences, and an occasional pause falls inside a sentence.
    """
    words: list[Word] = []
    t = start
    for sentence in sentences:
        lengths = np.array([len(w) for w in sentence], dtype=float)
        durations = (0.08 + 0.045 * lengths) * tempo * rng.uniform(0.8, 1.2, len(sentence))
        gaps = rng.uniform(0.02, 0.07, len(sentence)) * tempo
        inner_pause = rng.random(len(sentence)) < 0.04
        gaps[inner_pause] += rng.uniform(0.15, 0.4, inner_pause.sum())
        for text, duration, gap in zip(sentence, durations, gaps):
            words.append(Word(text, t, t + duration))
            t += duration + gap
        t += rng.uniform(0.2, 0.6) * tempo
    return words
