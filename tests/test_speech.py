import wave

import numpy as np
import pytest

from core import Transcript, UserError
from render.speech import synthesize

TEXT = "So today I want to show you how we can hold the whole world in our hands."


def test_espeak_duration_timings_and_cache(tmp_path):
    speech = synthesize(TEXT, cache=tmp_path)
    with wave.open(str(speech.wav_path)) as w:
        frames, rate = w.getnframes(), w.getframerate()
        audio = np.frombuffer(w.readframes(frames), dtype="<i2")
    assert rate == speech.sample_rate and speech.duration == pytest.approx(frames / rate)
    assert 2.0 < speech.duration < 10.0 and np.abs(audio).max() > 1000  # real sound
    words = speech.transcript.words
    assert [w.text.lower() for w in words] == [w.lower() for w in TEXT.rstrip(".").split()]
    starts = np.array([w.start for w in words])
    assert np.all(np.diff(starts) > 0) and starts[0] >= 0
    assert all(w.start <= w.end <= speech.duration for w in words)
    again = synthesize(TEXT, cache=tmp_path)
    assert again.cached and again.wav_path == speech.wav_path and again.transcript.words == words
    slower = synthesize(TEXT, rate=110, cache=tmp_path)
    assert not slower.cached and slower.duration > speech.duration * 1.2


def test_speech_errors_are_one_line(tmp_path, monkeypatch):
    with pytest.raises(UserError, match="no words"):
        synthesize("  ...  ", cache=tmp_path)
    with pytest.raises(UserError, match="unknown TTS engine"):
        synthesize("hello", engine="nope", cache=tmp_path)
    with pytest.raises(UserError, match="no voice"):
        synthesize("hello", voice="xx-nonexistent", cache=tmp_path)
    import gtts.tts

    def offline(self, path):
        raise gtts.tts.gTTSError("Failed to connect. Probable cause: Unknown")

    monkeypatch.setattr(gtts.tts.gTTS, "save", offline)
    with pytest.raises(UserError, match=r"offline, use eSpeak NG \(engine espeak\)$") as raised:
        synthesize("hello", engine="gtts", cache=tmp_path)
    assert raised.value.render("--tts").endswith("offline, use eSpeak NG (--tts espeak)")  # as the command line says it

    def offline_after_opening(self, path):
        open(path, "wb").close()  # what gTTS does: the file first, then the request
        raise gtts.tts.gTTSError("Failed to connect. Probable cause: Unknown")

    monkeypatch.setattr(gtts.tts.gTTS, "save", offline_after_opening)
    with pytest.raises(UserError, match=r"offline, use eSpeak NG \(engine espeak\)$"):
        synthesize("hello", engine="gtts", cache=tmp_path)
    assert [p.name for p in tmp_path.iterdir() if p.stat().st_size == 0] == []


def test_piper_neural_voice_with_word_timings(tmp_path):
    text = "So today, I want to show you the whole world. And you will never give up!"
    speech = synthesize(text, engine="piper", cache=tmp_path)
    with wave.open(str(speech.wav_path)) as w:
        assert speech.duration == pytest.approx(w.getnframes() / w.getframerate())
    words = speech.transcript.words
    assert [w.text for w in words] == ["So", "today", "I", "want", "to", "show", "you", "the", "whole", "world",
                                       "And", "you", "will", "never", "give", "up"]
    assert all(a.end <= b.start + 1e-9 for a, b in zip(words, words[1:]))
    assert all(0 <= w.start < w.end <= speech.duration for w in words)
    assert synthesize(text, engine="piper", rate=110, cache=tmp_path).duration > speech.duration * 1.2


def test_espeak_from_several_threads_at_once(tmp_path):
    """eSpeak NG's callback, voice and rate are process-wide: without taking turns, one thread's
    audio and word events land in another's synthesis."""
    from concurrent.futures import ThreadPoolExecutor

    texts = [f"sentence number {n} says {' '.join(['hello'] * n)} and stops" for n in range(1, 9)]
    alone = {t: synthesize(t, cache=tmp_path / "alone") for t in texts}
    with ThreadPoolExecutor(4) as pool:
        together = dict(zip(texts, pool.map(lambda t: synthesize(t, cache=tmp_path / "together"), texts)))
    for text in texts:
        a, b = alone[text], together[text]
        # eSpeak NG's waveform carries a little state from one synthesis to the next (the same
        # text twice in a row differs by a few ms), so the check is the words and the length
        assert [w.text for w in b.transcript] == [w.text for w in a.transcript] == text.split()
        assert abs(b.duration - a.duration) < 0.03
        assert all(0 <= w.start < w.end <= b.duration for w in b.transcript)


HARD_TEXTS = [
    "Café: the whole world is big",  # accents (bytes and characters differ)
    "Café naïve résumé",
    "Don't worry, we're sure you'll see it's fine.",  # contractions
    "In 2019, 3.5% of 1,000,000 people said 42.",  # numbers spoken as several words
    "Dr. Smith and the U.S.A. e.g. agreed.",  # abbreviations
    "Привет мир and Ελληνικά too",  # other scripts
    "😀 we can 🎉 hold the world 👍",  # emoji, read aloud between the words
    "the the the big big world world",  # repeated words
    "one. two. three. four.",  # words eSpeak reports at the space before them
    "we said - yes, I - we - they go",
    "नमस्ते दुनिया and Mr. Café",  # combining marks
]


def check_words(speech, text):
    words = speech.transcript.words
    assert [w.text for w in words] == [w.text for w in Transcript.from_text(text)], text
    assert all(0 <= w.start < w.end <= speech.duration for w in words), text
    assert all(a.start < b.start and a.end <= b.end for a, b in zip(words, words[1:])), text


@pytest.mark.parametrize("engine", ["espeak", "piper"])
def test_the_texts_own_words_come_back_timed(engine, tmp_path):
    for text in HARD_TEXTS:
        check_words(synthesize(text, engine=engine, cache=tmp_path), text)


def test_words_after_full_stops_keep_their_own_time(tmp_path):
    speech = synthesize("one. two. three. four.", cache=tmp_path)
    starts = [w.start for w in speech.transcript]
    assert starts[-1] > 0.5 * speech.duration  # "four" is spoken in the second half, not squeezed into "one"
    assert min(b - a for a, b in zip(starts, starts[1:])) > 0.1


def test_number_and_word_spans_follow_the_speech(tmp_path):
    speech = synthesize("In 2019, we grew.", cache=tmp_path)
    words = {w.text: w for w in speech.transcript}
    # "twenty nineteen" / "two thousand nineteen" takes far longer than "we"
    assert words["2019"].end - words["2019"].start > 2 * (words["we"].end - words["we"].start)
    plain = synthesize("the whole world is big", cache=tmp_path).transcript.words
    accented = synthesize("Café: the whole world is big", cache=tmp_path).transcript.words
    assert [w.text for w in accented[1:]] == [w.text for w in plain]
    # the same words after "Café" last as long as without it (nothing shifted onto other words)
    for a, b in zip(accented[1:-1], plain[:-1]):
        assert a.end - a.start == pytest.approx(b.end - b.start, abs=0.05)


def test_a_long_text_keeps_every_word(tmp_path):
    from model.synthetic.text import Lexicon, SentenceMaker

    rng = np.random.default_rng(0)
    maker, words = SentenceMaker(Lexicon.load()), []
    while len(words) < 2000:
        words += list(maker.sentence(rng))
    text = " ".join(words[:2000]) + "."
    speech = synthesize(text, cache=tmp_path)
    assert len(speech.transcript) == 2000
    check_words(speech, text)


def test_an_unreadable_cache_entry_is_made_again(tmp_path):
    first = synthesize("hello there world", cache=tmp_path)
    meta = next(tmp_path.glob("*.json"))
    meta.write_text("{not json")
    again = synthesize("hello there world", cache=tmp_path)
    assert not again.cached and [w.text for w in again.transcript] == ["hello", "there", "world"]
    assert synthesize("hello there world", cache=tmp_path).cached
    first.wav_path.write_bytes(b"RIFF")  # a truncated audio file
    assert not synthesize("hello there world", cache=tmp_path).cached
    assert not list(tmp_path.glob("*.part"))


def test_piper_speaks_a_text_the_same_every_time(tmp_path):
    """A stimulus is the same file on every machine: two fresh syntheses, byte for byte (piper's
    sampling noise, drawn unseeded in its ONNX graph, is off)."""
    text = "we can hold the whole world in our hands"
    first = synthesize(text, engine="piper", cache=tmp_path / "a")
    second = synthesize(text, engine="piper", cache=tmp_path / "b")
    assert first.wav_path.read_bytes() == second.wav_path.read_bytes()
