"""Counterbalanced presentation orders: Williams designs and the assignment of sentences.

The paper counterbalanced the order of its five methods with Latin squares. A Williams design
(Williams 1949) is a Latin square that also balances first-order carryover: every method follows
every other equally often. For an even number of methods one square does it; for an odd number
two (the square and its mirror), so five methods have 10 orders. Each participant rates k of the
study's sentences, every method once for each; participant i rates sentences s, s + 1, ...,
s + k - 1 (modulo their number), and their sentence blocks take the Williams orders i, i + 1, ...
Over a cycle of participants (`Counterbalance.cycle`, the least common multiple of the two counts) every
(sentence, method) and every (method, position) is shown equally often. So that no sentence keeps
a few of the orders (with 5 sentences and 10 orders, s = i would give each sentence only 2), the
sentences shift by one after each cycle, s = i + i // cycle; over `Counterbalance.full_cycle`
participants every sentence has met every order equally often too. The tests check these properties on the orders
this module makes, for 2 to 8 methods, rather than trusting a printed table.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass


def williams_orders(n: int) -> list[tuple[int, ...]]:
    """Orders of conditions 0..n-1: n for even n, 2n for odd n (the square and its mirror).

    >>> williams_orders(4)
    [(0, 1, 3, 2), (1, 2, 0, 3), (2, 3, 1, 0), (3, 0, 2, 1)]
    """
    if n < 1:
        raise ValueError("a design needs at least one condition")
    # the first row: 0, 1, n-1, 2, n-2, ...; the others add 1, 2, ... modulo n
    first, low, high = [0], 1, n - 1
    while len(first) < n:
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    square = [tuple((x + shift) % n for x in first) for shift in range(n)]
    return square if n % 2 == 0 or n == 1 else square + [tuple(reversed(row)) for row in square]


@dataclass(frozen=True)
class Slot:
    """What one participant sees: for each of their sentences in turn, the methods in order."""

    index: int  # the participant's place in the design (0-based)
    blocks: tuple[tuple[str, tuple[str, ...]], ...]  # (sentence id, methods in the order shown)
    cycle: int = 1  # participants in the design's cycle (what a design balances over more cycles needs)

    def trials(self) -> list[tuple[int, str, str]]:
        """(position 1-based over the session, sentence id, method) for every video."""
        out = []
        for sentence, methods in self.blocks:
            out += [(len(out) + j + 1, sentence, method) for j, method in enumerate(methods)]
        return out


@dataclass(frozen=True)
class Counterbalance:
    methods: tuple[str, ...]
    sentences: tuple[str, ...]
    per_participant: int
    orders: tuple[tuple[int, ...], ...]  # the Williams orders, as indexes into `methods`
    assignments: tuple[tuple[int, ...], ...]  # each participant's sentences in turn, as indexes

    @property
    def cycle(self) -> int:
        """Participants in one cycle: a multiple of it balances (sentence, method), (method,
        position) and carryover."""
        return math.lcm(len(self.orders), len(self.assignments))

    @property
    def full_cycle(self) -> int:
        """Participants after which every sentence has also had every order equally often."""
        return self.cycle * math.gcd(len(self.orders), len(self.assignments))

    def slot(self, index: int) -> Slot:
        sentences = self.assignments[(index + index // self.cycle) % len(self.assignments)]
        blocks = tuple((self.sentences[s], tuple(self.methods[m] for m in self.orders[(index + b) % len(self.orders)]))
                       for b, s in enumerate(sentences))
        return Slot(index, blocks, self.cycle)

    def slots(self, n: int) -> list[Slot]:
        return [self.slot(i) for i in range(n)]

    def balance(self, n: int) -> dict[str, Counter]:
        """Counts over the first n participants: (method, position), (sentence, method) and
        (method, the method shown just before it in the same sentence block)."""
        position, shown, carryover = Counter(), Counter(), Counter()
        for slot in self.slots(n):
            for p, sentence, method in slot.trials():
                position[method, p] += 1
                shown[sentence, method] += 1
            for _, methods in slot.blocks:
                carryover.update(zip(methods[1:], methods[:-1]))
        return {"position": position, "sentence": shown, "carryover": carryover}


def counterbalance(methods, sentences, per_participant: int) -> Counterbalance:
    """The Williams orders of the methods and the rotating assignment of `per_participant` of the
    sentences (the paper: 5 methods, 2 of 5 sentences: a cycle of 10 participants)."""
    methods, sentences = tuple(methods), tuple(sentences)
    if len(set(methods)) != len(methods) or len(set(sentences)) != len(sentences):
        raise ValueError("methods and sentences must each be distinct")
    if not 1 <= per_participant <= len(sentences):
        raise ValueError(f"each participant rates 1 to {len(sentences)} sentences, not {per_participant}")
    n = len(sentences)
    assignments = tuple(tuple((start + j) % n for j in range(per_participant)) for start in range(n))
    return Counterbalance(methods, sentences, per_participant, tuple(williams_orders(len(methods))), assignments)


@dataclass(frozen=True)
class PairSchedule:
    """Pairwise comparisons for a pool of participants (the pairwise design): every unordered
    pair of methods one way round, then every pair the other (`ordered`); participant i's page j
    shows ordered pair (i + j) mod len(ordered) on sentence (i + j) mod len(sentences). Over a cycle of participants
    (the least common multiple of the two counts) every ordered pair, so every pair on each side
    equally often, and every sentence is shown equally often at every page position; a
    participant sees distinct pairs while the pages are at most `len(ordered)`, so with many
    methods each sees a balanced part of the pairs (an incomplete design)."""

    methods: tuple[str, ...]
    sentences: tuple[str, ...]
    pages: int
    ordered: tuple[tuple[str, str], ...]

    @property
    def cycle(self) -> int:
        return math.lcm(len(self.ordered), len(self.sentences))

    @property
    def full_cycle(self) -> int:
        return self.cycle

    def slots(self, n: int) -> list[Slot]:
        """The first n participants' pages as a design's slots: one block (sentence, (left, right)) per page."""
        return [Slot(i, tuple((s, (left, right)) for s, left, right in self.slot(i)), self.cycle) for i in range(n)]

    def slot(self, index: int) -> tuple[tuple[str, str, str], ...]:
        """Participant `index`'s pages: (sentence, left method, right method)."""
        return tuple((self.sentences[(index + j) % len(self.sentences)], *self.ordered[(index + j) % len(self.ordered)])
                     for j in range(self.pages))

    def balance(self, n: int) -> dict[str, Counter]:
        """Counts over the first n participants: unordered pairs, (pair, side order), (ordered pair,
        page), (sentence, page)."""
        pairs, sides, position, sentence = Counter(), Counter(), Counter(), Counter()
        for i in range(n):
            for j, (s, left, right) in enumerate(self.slot(i)):
                pairs[frozenset((left, right))] += 1
                sides[left, right] += 1
                position[(left, right), j] += 1
                sentence[s, j] += 1
        return {"pairs": pairs, "sides": sides, "position": position, "sentence": sentence}


def pair_schedule(methods, sentences, pages: int) -> PairSchedule:
    """The pairwise design's schedule of `pages` comparisons per participant (see `PairSchedule`).

    >>> schedule = pair_schedule(["a", "b", "c"], ["s1", "s2"], 3)
    >>> schedule.slot(0), schedule.cycle
    ((('s1', 'a', 'b'), ('s2', 'a', 'c'), ('s1', 'b', 'c')), 6)
    """
    methods, sentences = tuple(methods), tuple(sentences)
    if len(methods) < 2 or len(set(methods)) != len(methods) or len(set(sentences)) != len(sentences) or not sentences:
        raise ValueError("a pairwise design needs at least two distinct methods and distinct sentences")
    if pages < 1:
        raise ValueError(f"each participant compares at least one pair, not {pages}")
    pairs = [(a, b) for i, a in enumerate(methods) for b in methods[i + 1:]]
    # every pair one way round, then every pair the other: any `pages` consecutive entries (up to the
    # number of pairs) are distinct pairs
    ordered = tuple(pairs) + tuple((b, a) for a, b in pairs)
    return PairSchedule(methods, sentences, pages, ordered)
