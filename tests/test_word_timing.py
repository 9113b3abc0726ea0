"""Laying an engine's spoken words onto the text's words (render.word_timing), on hand-made events."""

import pytest

from core.types import Transcript, tokenize
from render.word_timing import align_words


def test_tokens_keep_letters_of_every_script_numbers_and_contractions():
    text = "Café naïve: don't we're 2019, 3.5% of 1,000,000 U.S.A. e.g. well-known Привет 日本語 😀 — ok!"
    assert [w for w, _, _ in tokenize(text)] == [
        "Café", "naïve", "don't", "we're", "2019", "3.5%", "of", "1,000,000", "U.S.A", "e.g", "well-known", "Привет",
        "日本語", "ok"]
    assert [w.text for w in Transcript.from_text(text)] == [w for w, _, _ in tokenize(text)]
    # offsets point into the text (NFC): a decomposed accent is one letter with its base
    assert tokenize("Cafe\u0301 ok") == [("Café", 0, 4), ("ok", 5, 7)]
    assert tokenize("😀 ... !!") == []


def test_a_word_spoken_as_several_keeps_one_span():
    text = "in 2019 we"
    # an engine says "two thousand nineteen": three spoken words starting inside "2019"
    spoken = [(0, 0.0, 0.2), (3, 0.2, 0.5), (4, 0.5, 0.8), (4, 0.8, 1.1), (8, 1.1, 1.4)]
    assert align_words(text, spoken, 1.5) == [("in", 0.0, 0.2), ("2019", 0.2, 1.1), ("we", 1.1, 1.4)]


def test_speech_outside_the_words_and_words_not_reported():
    text = "ok 😀 fine and well-known"
    spoken = [(0, 0.0, 0.3), (3, 0.3, 0.9), (5, 0.9, 1.2), (14, 1.2, 1.5)]  # the emoji read aloud, "and" not reported
    words = align_words(text, spoken, 2.0)
    assert [w for w, _, _ in words] == ["ok", "fine", "and", "well-known"]
    assert words[0] == ("ok", 0.0, 0.3)  # the emoji's speech belongs to no word
    assert words[1] == ("fine", 0.9, pytest.approx(1.05)) and words[2] == ("and", pytest.approx(1.05), 1.2)


def test_words_before_the_first_report_and_without_any():
    words = align_words("so we go", [(6, 0.5, 1.0)], 1.2)
    assert [w for w, _, _ in words] == ["so", "we", "go"]
    assert [round(s, 3) for _, s, _ in words] == [0.0, 0.333, 0.667]  # sharing the first span from 0
    assert align_words("a b", [], 1.0) == [("a", 0.0, 0.5), ("b", 0.5, 1.0)]
    assert align_words("...", [(0, 0.0, 1.0)], 1.0) == []


def test_times_stay_in_the_audio_and_increase():
    text = "one two three four"
    spoken = [(0, -0.5, 0.1), (4, 0.1, 0.1), (8, 0.1, 3.0), (2, 0.2, 0.3), (14, 2.0, 9.0)]  # odd engine output
    words = align_words(text, spoken, 2.5)
    starts = [s for _, s, _ in words]
    assert all(a < b for a, b in zip(starts, starts[1:]))
    assert all(0.0 <= s < e <= 2.5 for _, s, e in words)


def test_a_word_reported_at_the_space_or_dash_before_it():
    """eSpeak reports "two" in "one. two" at the space after the full stop, and "yes" in
    "said - yes" at the dash: such events are the next word's, while an emoji read aloud is no one's."""
    words = align_words("one. two", [(0, 0.0, 0.3), (4, 0.3, 0.6)], 0.7)
    assert words == [("one", 0.0, 0.3), ("two", 0.3, 0.6)]
    words = align_words("said - yes", [(0, 0.0, 0.4), (5, 0.4, 0.9)], 1.0)
    assert words[1] == ("yes", 0.4, 0.9)
    words = align_words("ok 😀 fine", [(0, 0.0, 0.3), (3, 0.3, 0.7), (5, 0.7, 1.0)], 1.0)
    assert words == [("ok", 0.0, 0.3), ("fine", 0.7, 1.0)]


def test_marks_and_addresses():
    assert [w for w, _, _ in tokenize("नमस्ते दुनिया x̃")] == ["नमस्ते", "दुनिया", "x̃"]
    assert [w for w, _, _ in tokenize("mail a@b.com")] == ["mail", "a", "b", "com"]
