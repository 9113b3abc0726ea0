"""The checkpoint shipped inside the package: loads with the current code and does its job."""

import numpy as np
import pytest

from model.seq2seq.generate import DEFAULT_CHECKPOINT, GestureGenerator


@pytest.fixture(scope="module")
def generator():
    return GestureGenerator()


def test_shipped_checkpoint_loads_and_has_the_papers_sizes(generator):
    assert DEFAULT_CHECKPOINT.stat().st_size < 10 * 2**20
    c = generator.config
    assert (c.hidden, c.encoder_layers, c.decoder_layers, c.pose_dim, c.n_seed, c.n_target) == (200, 2, 2, 10, 20 - 10, 20)
    assert len(generator.vocabulary) > 1000 and generator.info["word_vectors"].startswith("glove-6B-50d")


def test_shipped_checkpoint_generates_the_same_with_both_engines(generator):
    text = "so today i want to show you how we can hold the whole world in our hands"
    fast = generator.generate(text, 6.0)
    slow = GestureGenerator(engine="torch").generate(text, 6.0)
    assert fast.poses.shape == (72, 8, 2)
    np.testing.assert_allclose(fast.poses, slow.poses, atol=1e-4)
    # Plausible bodies: neck at the origin, shoulders about one shoulder width apart.
    width = np.linalg.norm(fast.poses[:, 2] - fast.poses[:, 5], axis=1)
    assert np.all(np.abs(fast.poses[:, 1]) < 0.05) and np.all((width > 0.7) & (width < 1.3))


def test_shipped_model_beats_random_on_the_semantic_check(tmp_path):
    """On a corpus it never saw (another seed: new sentences and shots), the lexicon's gestures
    appear around their words far more often than in random training motion."""
    from model.synthetic.corpus import SyntheticConfig, make_corpus
    from baselines.evaluation import evaluate_methods

    corpus = make_corpus(tmp_path / "unseen", SyntheticConfig(hours=0.6, seed=12345), progress=False)
    result = evaluate_methods(corpus, progress=False)
    rows = result.rows
    assert rows["proposed"]["semantic_occurrences"] > 40
    assert rows["proposed"]["semantic"] > rows["random"]["semantic"] + 0.15
    assert rows["proposed"]["mae"] < rows["random"]["mae"]


def test_arms_open_wider_on_the_lexicons_big_words(generator):
    """The lexicon's "wide" gesture (arms opening) belongs to words like big, whole, all, every and
    world: the shipped model's wrists are further apart on such sentences than on plain ones."""
    big = ["we can hold the whole world in our hands", "every big idea can change all of the world",
           "it is a big big world for all of us", "all of you and every one of them"]
    plain = ["so today i want to talk to you about something", "then i went home and made some tea",
             "this is the part where i tell you a story", "he said that the time was right"]

    def span(text):
        poses = generator.generate(text, 4.0).poses
        return float(np.mean(np.abs(poses[:, 7, 0] - poses[:, 4, 0])))  # wrist to wrist, across

    assert np.mean([span(t) for t in big]) > np.mean([span(t) for t in plain]) + 0.2
