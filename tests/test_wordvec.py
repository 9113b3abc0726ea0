import numpy as np
import pytest

from core import UserError
from model.wordvec import load_glove_package, load_glove_text, load_word_vectors


def test_packaged_glove_has_the_published_values():
    vectors = load_glove_package(["the", "King", "queen", "banana", "notaword123"])
    assert vectors.dim == 50 and sorted(vectors.words) == ["banana", "king", "queen", "the"]
    # The first values of "the" in glove.6B.50d.txt.
    np.testing.assert_allclose(vectors.lookup(["the"])[0, :4], [0.418, 0.24968, -0.41242, 0.1217], atol=1e-6)
    king, queen, banana = vectors.lookup(["KING", "queen", "banana"])
    cos = lambda a, b: a @ b / np.linalg.norm(a) / np.linalg.norm(b)
    assert cos(king, queen) > 0.7 > cos(king, banana)


def test_unknown_words_are_zero_and_coverage_counts_tokens():
    vectors = load_glove_package(["big", "world"])
    out = vectors.lookup(["big", "qqqzzz", "World"])
    assert out.shape == (3, 50) and not out[1].any() and out[0].any() and out[2].any()
    coverage = vectors.coverage(["big", "big", "world", "qqqzzz"])
    assert (coverage.tokens, coverage.tokens_found, coverage.types, coverage.types_found) == (4, 3, 3, 2)
    assert coverage.share == 0.75 and coverage.top_unknown == [("qqqzzz", 1)]
    assert "75.00% of 4 tokens" in coverage.summary()


def test_text_file_keeps_only_the_vocabulary(tmp_path):
    path = tmp_path / "glove.txt"
    path.write_text("the 0.1 0.2 0.3\nbig 1.0 2.0 3.0\nworld -1 0 1\nbig 9 9 9\n")
    vectors = load_word_vectors(path, vocabulary=["BIG", "world", "absent"])
    assert vectors.words == ["big", "world"] and vectors.dim == 3
    np.testing.assert_array_equal(vectors.lookup(["big", "absent"]), [[1, 2, 3], [0, 0, 0]])  # first row wins
    assert "glove.txt (3d)" in vectors.source
    assert load_glove_text(path).words == ["the", "big", "world"]


def test_ragged_or_broken_text_files_are_user_errors(tmp_path):
    ragged = tmp_path / "ragged.txt"
    ragged.write_text("the 0.1 0.2 0.3\nbig 1.0 2.0\n")
    with pytest.raises(UserError, match=r"ragged.txt:2: row has 2 values, expected 3"):
        load_glove_text(ragged)
    nan = tmp_path / "words.txt"
    nan.write_text("the 0.1 0.2\nbig one two\n")
    with pytest.raises(UserError, match=r"words.txt:2: row has a value that is not a number"):
        load_glove_text(nan)
    with pytest.raises(UserError, match="cannot read"):
        load_glove_text(tmp_path / "missing.txt")
    (tmp_path / "empty.txt").write_text("")
    with pytest.raises(UserError, match="no word vectors"):
        load_glove_text(tmp_path / "empty.txt")
