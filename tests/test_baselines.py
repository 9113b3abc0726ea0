"""Every method behind the registry: lengths, values, seeding, smoothness and errors."""

import numpy as np
import pytest

from baselines import METHODS, get_method, sentence_rng
from model.corpus.ted import sentence_ids
from core import Transcript, UserError
from model.corpus.ted import load_corpus

AVAILABLE = METHODS


@pytest.fixture(scope="module")
def corpus(small_corpus):
    return load_corpus(small_corpus)


@pytest.fixture(scope="module")
def methods(corpus):
    sentence = sentence_ids(corpus)[0]
    return {name: get_method(name, corpus=corpus, sentence=sentence) for name in AVAILABLE}


@pytest.mark.parametrize("name", AVAILABLE)
@pytest.mark.parametrize("size", [0, 1, 2])
def test_every_method_makes_plausible_motion_of_the_right_length(corpus, methods, name, size):
    text = Transcript.from_text("we can hold the whole world in our hands and never give up")
    # Ground truth is played faster or slower to fit the speech, which is about as long as the
    # clip: a 20 s clip squeezed into 1 s would jump, as it should.
    clip_duration = corpus.split("test")[0].motion.duration
    duration = (clip_duration * (0.8, 1.0, 1.25)[size]) if name == "ground_truth" else (0.7, 3.3, 11.0)[size]
    motion = methods[name].generate(text, duration, sentence_rng(0, text.text))
    assert methods[name].name == name
    assert motion.fps == 12 and motion.poses.shape == (round(duration * 12), 8, 2)
    assert np.isfinite(motion.poses).all() and np.abs(motion.poses).max() < 3.0
    assert np.abs(motion.poses[:, 1]).max() < 0.05  # the neck stays at the origin
    if len(motion) > 1:  # no jump between frames (joins included), in shoulder widths per 1/12 s
        assert np.linalg.norm(np.diff(motion.poses, axis=0), axis=-1).max() < 1.0


@pytest.mark.parametrize("name", AVAILABLE)
def test_same_seed_same_output(methods, name):
    text = Transcript.from_text("you will give me more big ideas")
    a = methods[name].generate(text, 4.0, sentence_rng(3, text.text)).poses
    b = methods[name].generate(text, 4.0, sentence_rng(3, text.text)).poses
    np.testing.assert_array_equal(a, b)


def test_random_differs_per_sentence_and_joins_clips_smoothly(methods):
    random = methods["random"]
    a = random.generate(Transcript.from_text("first sentence"), 3.0, sentence_rng(0, "first sentence")).poses
    b = random.generate(Transcript.from_text("second one"), 3.0, sentence_rng(0, "second one")).poses
    assert not np.array_equal(a, b)
    longest = max(len(m) for m in random.pool)
    long = random.generate(Transcript.from_text("long"), (longest + 50) / 12, sentence_rng(0, "long")).poses
    assert len(long) == longest + 50  # had to join clips
    assert np.linalg.norm(np.diff(long, axis=0), axis=-1).max() < 1.0


def test_ground_truth_is_the_clip_stretched_to_the_duration(corpus, methods):
    clip = corpus.split("test")[0]
    motion = methods["ground_truth"].generate(clip.transcript, clip.motion.duration * 1.5, None)
    assert len(motion) == round(clip.motion.duration * 1.5 * 12)
    np.testing.assert_allclose(motion.poses[0], clip.motion.poses[0], atol=1e-6)
    np.testing.assert_allclose(motion.poses[-1], clip.motion.poses[-1], atol=1e-6)
    by_words = get_method("ground_truth", corpus=corpus)  # found by the clip's own words
    np.testing.assert_allclose(by_words.generate(clip.transcript, clip.motion.duration, None).poses,
                               clip.motion.time_stretch(clip.motion.duration).poses)


def test_errors_name_the_valid_choices(corpus):
    with pytest.raises(UserError, match="no method 'telepathy'; the methods are ground_truth, proposed, "
                                        "nearest_neighbour, random, manual"):
        get_method("telepathy")
    with pytest.raises(UserError, match=r"no test sentence 'nope:0'; valid ids look like: "):
        get_method("ground_truth", corpus=corpus, sentence="nope:0")
    with pytest.raises(UserError, match="needs a corpus"):
        get_method("random")
    with pytest.raises(UserError, match="needs a test sentence"):
        get_method("ground_truth", corpus=corpus).generate(Transcript.from_text("not a test clip"), 2.0, None)


def test_manual_gestures_follow_their_trigger_words_and_vary_by_seed():
    manual = get_method("manual")
    text = Transcript.from_timed([("you", 0.5, 0.8), ("hold", 1.6, 1.9), ("the", 2.0, 2.1), ("whole", 2.2, 2.5),
                                  ("world", 3.4, 3.8), ("never", 4.6, 5.0)])
    motion = manual.generate(text, 6.0, sentence_rng(0, "x"))
    assert {"other", "cup", "open_arms", "negate"} <= set(motion.meta["gestures"])
    poses = motion.poses
    spread = np.abs(poses[:, 7, 0] - poses[:, 4, 0])
    # Arms open wide around "whole"/"world" (2.2 - 4.2 s), not at the start.
    assert spread[int(2.6 * 12) : int(4.2 * 12)].max() > spread[:4].mean() + 0.8
    other = manual.generate(text, 6.0, sentence_rng(1, "x")).poses
    assert not np.allclose(other, poses)


def test_an_experimenter_adds_a_gesture_by_editing_the_library(tmp_path):
    from importlib import resources

    text = resources.files("baselines").joinpath("manual_gestures.toml").read_text()
    text += '\n[gestures.count]\nhands = "dominant"\nstart = [0.4, -0.6, 0.5]\nend = [0.45, 0.3, 0.6]\ntriggers = ["three"]\n'
    library = tmp_path / "gestures.toml"
    library.write_text(text)
    manual = get_method("manual", library=library)
    motion = manual.generate(Transcript.from_timed([("three", 1.0, 1.4)]), 3.0, sentence_rng(0, "three"))
    assert motion.meta["gestures"] == ["count"]
    assert motion.poses[:, 4, 1].max() > 0.1  # the right wrist goes up above the neck
    broken = tmp_path / "broken.toml"
    broken.write_text('[gestures.x]\nhands = "three"\nstart = [0, 0, 0]\nend = [0, 0, 0]\n[beats]\n')
    with pytest.raises(UserError, match="broken.toml: not a usable gesture library"):
        get_method("manual", library=broken)


def test_one_method_list_across_packages():
    """The method registry holds the one list, each class with its label, colour and the resources
    it needs; analysis (which imports nothing of the toolkit) simulates the paper's by default."""
    import analysis
    from baselines import GENERATIVE_METHODS
    from baselines.registry import colour_of, label_of, method_class, method_names, needs

    assert tuple(analysis.PAPER_LIKE_METHODS) == METHODS  # the analysis's example study has the paper's methods
    assert method_names()[:5] == METHODS
    assert [label_of(m) for m in METHODS] == ["GT", "Proposed", "NN", "Random", "Manual"]  # the paper's
    assert all(colour_of(m).startswith("#") for m in METHODS)
    assert GENERATIVE_METHODS == tuple(m for m in METHODS if m != "ground_truth")
    assert needs("ground_truth") == ("corpus", "sentence") and needs("proposed") == ("checkpoint",)
    assert {m for m in METHODS if "corpus" in needs(m)} == {"ground_truth", "nearest_neighbour", "random"}
    assert method_class("random").name == "random"
    with pytest.raises(UserError, match="no method 'mine'; the methods are ground_truth, proposed"):
        method_class("mine")
    with pytest.raises(UserError, match="method 'random' needs a corpus"):
        get_method("random")


def test_no_method_moves_faster_than_the_corpus_people(small_corpus):
    """Frame-to-frame joint steps of every method, over many sentences and seeds, stay within the
    largest step of the people in the corpus (a manual gesture on the first word once snapped
    from rest in one frame)."""
    from model.synthetic.text import Lexicon, SentenceMaker

    corpus = load_corpus(small_corpus)
    people = max(float(np.linalg.norm(np.diff(c.motion.poses, axis=0), axis=-1).max()) for c in corpus.clips)
    maker = SentenceMaker(Lexicon.load())
    rng = np.random.default_rng(11)
    texts = [" ".join(maker.sentence(rng)) for _ in range(60)]
    texts.append("You can hold the whole world in your hand if you never give up on the big idea.")
    for name in ("proposed", "nearest_neighbour", "random", "manual"):
        method = get_method(name, corpus=corpus)
        for seed in (0, 7):
            for text in texts:
                words = Transcript.from_text(text)
                motion = method.generate(words, len(words) / 2.5, sentence_rng(seed, text))
                step = float(np.linalg.norm(np.diff(motion.poses, axis=0), axis=-1).max())
                assert step <= people, (name, seed, text, step, people)
    truth = get_method("ground_truth", corpus=corpus)
    for clip in corpus.split("test"):
        motion = truth.generate(clip.transcript, clip.motion.duration)
        assert float(np.linalg.norm(np.diff(motion.poses, axis=0), axis=-1).max()) <= people * 1.01


def test_the_manual_first_gesture_has_its_preparation():
    text = "You can hold the whole world in your hand if you never give up on the big idea."
    words = Transcript.from_text(text)
    motion = get_method("manual").generate(words, len(words) / 2.5, sentence_rng(7, text))
    steps = np.linalg.norm(np.diff(motion.poses, axis=0), axis=-1)
    assert steps[0].max() < 0.2 and steps.max() < 0.6  # was 1.03 between frames 0 and 1
    assert motion.meta["gestures"][0] == "other"  # the pointing on "You" is kept, not dropped


def test_ground_truth_warns_when_stretched_far(small_corpus):
    from core.errors import UserNotice

    corpus = load_corpus(small_corpus)
    clip = corpus.split("test")[0]
    truth = get_method("ground_truth", corpus=corpus, sentence=sentence_ids(corpus)[0])
    with pytest.warns(UserNotice, match=r"played 4.0x faster"):
        truth.generate(Transcript.from_text("hello there"), clip.motion.duration / 4)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        truth.generate(clip.transcript, clip.motion.duration * 1.2)  # within the stated range: no warning
