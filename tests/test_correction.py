"""Holm's correction (analysis.correction) against statsmodels' and a step-down by hand; R's
p.adjust is checked through the pairwise tables in test_analysis_reference."""

import numpy as np
import pytest
from statsmodels.stats.multitest import multipletests

from analysis.correction import holm


@pytest.mark.parametrize("family", [
    [0.01, 0.04, 0.03],
    [0.2, 0.2, 0.2, 0.01],          # ties
    [0.5, 0.9, 0.6, 0.45],          # capped at 1
    [0.003],                        # a family of one
    list(np.random.default_rng(0).uniform(0, 0.2, 40)),
    list(np.random.default_rng(1).choice([0.001, 0.01, 0.05, 0.3, 1.0], 25)),
])
def test_holm_equals_statsmodels_and_a_step_down_by_hand(family):
    expected = multipletests(family, method="holm")[1]
    assert np.allclose(holm(family), expected, rtol=0, atol=1e-15)
    by_hand, running = np.empty(len(family)), 0.0
    for rank, i in enumerate(np.argsort(family, kind="stable")):
        running = max(running, min(1.0, (len(family) - rank) * family[i]))
        by_hand[i] = running
    assert np.array_equal(holm(family), by_hand)


def test_holm_of_nothing_is_nothing_and_a_table_is_refused():
    assert holm([]).shape == (0,)
    with pytest.raises(ValueError, match="one family of p-values"):
        holm([[0.1, 0.2]])
