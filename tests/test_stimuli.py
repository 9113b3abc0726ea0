"""The one stimulus path: methods built once, the corpus loaded only when a method needs it, the
speech's duration and timings shared by every method."""

import pytest

from baselines import GENERATIVE_METHODS, METHODS
from core import UserError
from model.corpus.source import CorpusSource
from study.stimuli import MethodCache, comparison_methods, make_stimulus


def test_methods_are_built_once_and_the_corpus_only_on_need(small_corpus):
    methods = MethodCache(source=CorpusSource(small_corpus))
    manual = methods["manual"]
    assert methods._corpus is None  # the manual method needs no corpus
    assert methods["manual"] is manual
    random = methods["random"]
    assert methods._corpus is not None and methods["random"] is random
    with pytest.raises(UserError, match="no method 'nope'; the methods are ground_truth, proposed"):
        methods["nope"]


def test_every_method_takes_the_speechs_length_and_timings(small_corpus, tmp_path, monkeypatch):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path))
    methods = MethodCache(source=CorpusSource(small_corpus))
    text = "we can hold the whole world in our hands"
    stimuli = [make_stimulus(text, name, methods, seed=3) for name in GENERATIVE_METHODS]
    speech = stimuli[0].speech
    assert speech.transcript.timed and [w.text for w in speech.transcript] == text.split()
    for stimulus in stimuli:
        assert stimulus.speech.wav_path == speech.wav_path  # one synthesis, from the cache after the first
        assert len(stimulus.motion) == round(speech.duration * 12)
    # the same seed draws the same random motion for the same sentence
    again = make_stimulus(text, "random", methods, seed=3)
    assert (again.motion.poses == stimuli[GENERATIVE_METHODS.index("random")].motion.poses).all()


def test_a_duration_by_hand_needs_no_speech(tmp_path, monkeypatch):
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path))
    stimulus = make_stimulus("never give up", "manual", duration=4.0, with_speech=False)
    assert stimulus.speech is None and len(stimulus.motion) == 48
    assert not (tmp_path / "speech").exists()
    with pytest.raises(UserError, match="the text has no words"):
        make_stimulus(" ... ", "manual", duration=4.0, with_speech=False)


def test_ground_truth_is_compared_only_with_a_sentence():
    assert comparison_methods(None) == GENERATIVE_METHODS and comparison_methods("talk:3") == METHODS


def test_gestures_land_on_their_words_in_accented_text(tmp_path, monkeypatch):
    """Word timings by character: "Café" once shifted every word after it by a byte, so "whole",
    "world" and "big" lost their open arms to beats."""
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path))
    plain = make_stimulus("the whole world is big", "manual", seed=1).motion.meta["gestures"]
    accented = make_stimulus("Café: the whole world is big", "manual", seed=1).motion.meta["gestures"]
    assert plain == ["open_arms", "open_arms"] and accented[-2:] == plain
