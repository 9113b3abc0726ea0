"""Table II as each participant sees it: every item once, shuffled and flipped reproducibly."""

import numpy as np
import pytest

from study.questionnaire import INSTRUCTED_RESPONSE, QUESTIONNAIRE, SCALE, presentation, table_ii, unflip, word_question


def test_the_13_items_of_table_ii_in_the_papers_words():
    items = table_ii()
    assert len(items) == 13 and [i.index for i in items].count("correlation") == 3
    assert items[0].name == "Fake - Natural" and items[-1].name == "Gestures are not necessary - Gestures help to understand content"
    assert all(item.name == " - ".join(QUESTIONNAIRE[item.index][item.number]) for item in items)  # the responses'
    assert SCALE == (1, 5)
    assert len({i.field for i in items}) == 13 and all(i.field.replace("_", "").isalnum() for i in items)


def test_orders_and_flips_are_random_per_participant_and_reproducible():
    first, again, other = presentation(7, 0), presentation(7, 0), presentation(7, 1)
    assert first == again and first != other
    assert sorted(first.items, key=lambda i: (i.index, i.number)) == sorted(table_ii(), key=lambda i: (i.index, i.number))
    many = [presentation(7, k) for k in range(400)]
    flips = np.mean([f for p in many for f in p.flipped])
    assert 0.45 < flips < 0.55
    firsts = {p.items[0].name for p in many}
    assert len(firsts) == 13  # every item comes first for someone


def test_unflipping_restores_the_low_anchor_as_1():
    p = presentation(3, 5)
    for flipped in p.flipped:
        assert unflip(1, flipped) == (5 if flipped else 1) and unflip(3, flipped) == 3
        assert [unflip(a, flipped) for a in range(1, 6)] == (list(range(5, 0, -1)) if flipped else list(range(1, 6)))
    with pytest.raises(ValueError, match="1 to 5, not 6"):
        unflip(6, True)


def test_attention_questions():
    assert INSTRUCTED_RESPONSE["answer"] == 2 and "second" in INSTRUCTED_RESPONSE["prompt"]
    rng = np.random.default_rng(0)
    words = "we can hold the whole world in our hands".split()
    others = "never give up on big ideas tomorrow morning".split()
    for _ in range(20):
        options, right = word_question(words, others, rng)
        assert len(set(options)) == 4 and options[right] in words and len(options[right]) >= 4
        assert all(o not in words for k, o in enumerate(options) if k != right)
    with pytest.raises(ValueError, match="too few words"):
        word_question(["hi"], ["hi", "yo"], rng)
    assert set(QUESTIONNAIRE) == {"anthropomorphism", "likeability", "correlation"}
