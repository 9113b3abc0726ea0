import numpy as np
import pytest
from sacrebleu import sentence_bleu

from baselines.bleu import BleuIndex
from baselines.nearest_neighbour import NearestNeighbour
from core import Transcript
from model.synthetic.text import Lexicon, SentenceMaker
from model.corpus.ted import load_corpus


def random_texts(n, seed=0):
    rng = np.random.default_rng(seed)
    maker = SentenceMaker(Lexicon.load())
    return [maker.sentence(rng)[: rng.integers(1, 12)] for _ in range(n)], rng, maker


def test_scores_equal_sacrebleu_sentence_bleu():
    texts, rng, maker = random_texts(600)
    texts += [[], ["the"], ["the", "the", "the"], ["big", "world", "big", "world"], ["The", "BIG", "World"]]
    index = BleuIndex(texts)
    queries = [maker.sentence(rng)[: rng.integers(1, 10)] for _ in range(25)]
    queries += [["the", "the"], ["big", "world", "big"], ["unknownword"], ["big", "WORLD"]]
    for query in queries:
        ours = index.scores(query)
        theirs = np.array([sentence_bleu(" ".join(query).lower(), [" ".join(t).lower()]).score for t in texts])
        np.testing.assert_allclose(ours, theirs, atol=1e-9, err_msg=" ".join(query))


def test_best_breaks_ties_by_the_first_index():
    index = BleuIndex([["a", "b"], ["hold", "the", "world"], ["hold", "the", "world"]])
    assert index.best(["hold", "the", "world"]) == (1, pytest.approx(100.0))
    assert index.best(["zzz"]) == (0, 0.0)  # nothing matches: every score 0, the first wins


def test_nearest_neighbour_finds_a_training_window_by_its_words(small_corpus):
    corpus = load_corpus(small_corpus)
    method = NearestNeighbour(corpus)
    k = len(method.texts) // 2
    words = method.texts[k]
    best, score = method.match(words)
    assert score == pytest.approx(100.0) and method.texts[best] == words
    # A text of exactly one window's length (30 frames = 2.5 s): that window's poses, unchanged.
    motion = method.generate(Transcript.from_text(" ".join(words)), 2.5)
    np.testing.assert_array_equal(motion.poses, method.poses[best])
    # Longer texts join windows with a crossfade: no jumps at the joins.
    long = method.generate(Transcript.from_text(" ".join(method.texts[1] + method.texts[200] + method.texts[400])), 7.5)
    assert len(long) == 90 and len(long.meta["matches"]) == 4
    assert np.linalg.norm(np.diff(long.poses, axis=0), axis=-1).max() < 1.0


def test_best_equals_the_argmax_of_all_scores():
    texts, rng, maker = random_texts(3000, seed=5)
    index = BleuIndex(texts)
    for _ in range(60):
        query = maker.sentence(rng)[: rng.integers(1, 11)]
        scores = index.scores(query)
        best, score = index.best(query)
        assert best == int(np.argmax(scores)) and score == pytest.approx(scores.max(), abs=1e-9)
