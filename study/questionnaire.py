"""The questionnaire of the paper's Table II, as each participant sees it.

Thirteen 5-point semantic differentials in three indexes (anthropomorphism and likeability from
the Godspeed questionnaires, speech-gesture correlation the authors' own), worded as in Table II;
this module is the one copy of the questionnaire (`QUESTIONNAIRE`), its scale (`SCALE`) and the
unflip (`unflip`). As in the paper, every participant gets the items in a shuffled order with each
item's direction flipped at random (Fake = 1 ... Natural = 5, or Natural = 1 ... Fake = 5); both
are drawn from the study's seed and the participant's place in the design, and recorded, so
answers can be unflipped: an answer a on a flipped item scores low + high - a. Attention checks:
an instructed-response item, and a question on which word the video said.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The paper's Table II: three indexes, semantic differentials (low anchor, high anchor).
QUESTIONNAIRE = {
    "anthropomorphism": [("Fake", "Natural"), ("Machinelike", "Humanlike"), ("Unconscious", "Conscious"),
                         ("Artificial", "Lifelike"), ("Moving rigidly", "Moving elegantly")],
    "likeability": [("Dislike", "Like"), ("Unfriendly", "Friendly"), ("Unkind", "Kind"),
                    ("Unpleasant", "Pleasant"), ("Awful", "Nice")],
    "correlation": [("Motions and speech are independent", "Motions and speech are correlated"),
                    ("Gestures ignore content", "Gestures reflect content"),
                    ("Gestures are not necessary", "Gestures help to understand content")],
}
SCALE = (1, 5)  # the lowest and highest answer: 5-point semantic differentials, 1 = leftmost circle
INDEX_NAMES = {"anthropomorphism": "anthropomorphism", "likeability": "likeability",
               "correlation": "speech-gesture correlation"}  # as the paper's text names them

INSTRUCTED_RESPONSE = {"prompt": "To show that you read the questions, choose the second circle from the left.",
                       "answer": 2}


@dataclass(frozen=True)
class Item:
    """One semantic differential: its index, its place in the index (Table II's order) and anchors."""

    index: str
    number: int  # 0-based, in Table II's order within the index
    low: str
    high: str

    @property
    def name(self) -> str:
        """The item as the responses table names it: its anchors."""
        return f"{self.low} - {self.high}"

    @property
    def field(self) -> str:
        """An HTML form field name for it: letters, digits and underscores only."""
        return f"{self.index}_{self.number}"


def table_ii() -> list[Item]:
    """The 13 items in Table II's order."""
    return [Item(index, number, low, high) for index, pairs in QUESTIONNAIRE.items()
            for number, (low, high) in enumerate(pairs)]


@dataclass(frozen=True)
class Presentation:
    """One participant's questionnaire: the items in their order, whether each is flipped (the
    high anchor on the left, scored by `unflip`)."""

    items: tuple[Item, ...]
    flipped: tuple[bool, ...]


def unflip(answer: int, flipped: bool) -> int:
    """An answer as given on the page (1 = the leftmost circle) -> its score, the low anchor 1.

    >>> unflip(1, flipped=True), unflip(1, flipped=False), unflip(3, flipped=True)
    (5, 1, 3)
    """
    low, high = SCALE
    if not low <= answer <= high:
        raise ValueError(f"an answer is {low} to {high}, not {answer}")
    return low + high - answer if flipped else answer


def presentation(seed: int, slot: int) -> Presentation:
    """The order and flips of participant `slot`, the same on every build of one study."""
    rng = np.random.default_rng([seed, slot, 0x5147])  # its own stream: the design draws none
    items = table_ii()
    order = rng.permutation(len(items))
    return Presentation(tuple(items[i] for i in order), tuple(bool(f) for f in rng.random(len(items)) < 0.5))


def word_question(sentence_words: list[str], other_words: list[str], rng: np.random.Generator, n_options: int = 4):
    """A comprehension check on the sentence shown: `n_options` words, one in the sentence
    (a word of four or more letters when there is one) and the others from words it does not
    contain. Returns (options, the index of the right one)."""
    spoken = {w.lower() for w in sentence_words}
    candidates = [w for w in dict.fromkeys(sentence_words) if len(w) >= 4] or list(dict.fromkeys(sentence_words))
    foils = [w for w in dict.fromkeys(other_words) if w.lower() not in spoken and len(w) >= 3]
    if not candidates or len(foils) < n_options - 1:
        raise ValueError("too few words for a comprehension question: the study needs more distinct sentences")
    right = candidates[rng.integers(len(candidates))]
    options = [right] + [foils[i] for i in rng.choice(len(foils), n_options - 1, replace=False)]
    order = rng.permutation(n_options)
    options = [options[i] for i in order]
    return options, options.index(right)
