"""Word timings from a speech engine, laid onto the words of the text.

An engine reports the words it speaks, which are not the text's words: eSpeak NG says "2019" as
three words and "3.5%" as four, reads "😀" aloud, and reports character positions into the text
with lengths that cut contractions short ("don" for "don't"). The transcript a stimulus needs
has exactly the text's words (`core.types.tokenize`), in order, each with a start and an end
inside the audio. So each spoken word is assigned to the text's word at whose characters it
starts; a text word spoken as several keeps one span covering them; a spoken word outside every
text word (an emoji read aloud) only ends the word before it; and a text word the engine did
not report (rare: "known" in "well-known" is one word to eSpeak, not to some texts) shares the
span of the word before it evenly.
"""

from __future__ import annotations

import bisect
import unicodedata

from core.types import tokenize


def align_words(text: str, spoken: list[tuple[int, float, float]], duration: float) -> list[tuple[str, float, float]]:
    """[(word, start, end)] for every word of `text`, from the engine's spoken words.

    spoken: (character offset into the NFC text where the spoken word starts, start s, end s),
    in the order spoken; times are clipped to [0, duration]. Starts strictly increase while the
    audio leaves room (each word gets at least a millisecond).
    """
    text = unicodedata.normalize("NFC", text)  # the offsets count the NFC text's characters
    tokens = tokenize(text)
    if not tokens:
        return []
    starts = [t[1] for t in tokens]
    spans: list[list[float] | None] = [None] * len(tokens)
    last = -1  # the latest word that has a span
    for offset, start, end in spoken:
        start = min(max(start, 0.0), duration)
        end = min(max(end, start), duration)
        i = bisect.bisect_right(starts, offset) - 1
        if i < 0 or offset >= tokens[i][2]:
            # eSpeak reports some words at the space or dash before them ("one. two", "said - yes"):
            # an event in a gap of only spaces and punctuation is the next word's; one on a symbol
            # (an emoji read aloud) belongs to no word
            following = i + 1
            gap = text[offset : tokens[following][1]] if following < len(tokens) else "x"
            if not all(c.isspace() or unicodedata.category(c).startswith("P") for c in gap):
                continue
            i = following
        i = max(i, last)  # a position that goes back belongs to the word being spoken
        if spans[i] is None:
            spans[i] = [start, end]
        else:
            spans[i][1] = max(spans[i][1], end)
        last = i
    return [(tokens[i][0], a, b) for i, (a, b) in enumerate(_fill_gaps(spans, duration))]


def _fill_gaps(spans: list, duration: float) -> list[tuple[float, float]]:
    """Spans for the words without one: a run of them shares the span of the word before it (at
    the start, of the first word with a span) evenly; with no span at all, the whole audio."""
    if all(s is None for s in spans):
        spans[0] = [0.0, duration]
    first = next(i for i, s in enumerate(spans) if s is not None)
    out, i = [], 0
    while i < len(spans):
        anchor = max(i, first)
        j = anchor + 1
        while j < len(spans) and spans[j] is None:
            j += 1
        start, end = spans[anchor]
        if i < first:  # words before the first one reported: from the audio's start
            start = 0.0
        step = (end - start) / (j - i)
        out += [(start + k * step, start + (k + 1) * step) for k in range(j - i)]
        i = j
    return _strictly_increasing(out, duration)


def _strictly_increasing(spans: list[tuple[float, float]], duration: float, gap: float = 1e-3) -> list:
    """Starts nudged apart where words share one, each word at least `gap` long, while the audio
    leaves room."""
    out, previous = [], -gap
    for start, end in spans:
        if previous + gap < duration:
            start = max(start, previous + gap)
        end = min(max(end, start + gap), duration)
        out.append((start, end))
        previous = start
    return out
