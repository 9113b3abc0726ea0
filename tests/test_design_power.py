"""Simulated studies of the field's other designs and their power by simulation
(analysis.planning): each design's table is what its analysis reads, the true effects are
those of the model, no difference is found where there is none, and the search for a participant
count stops at the first that reaches the target."""

import pandas as pd
import pytest

from analysis import (AnalysisError, DesignSimulation, appropriateness_summary, design_power, participants_needed,
                      preference_tests, rating_summary, simulate_design, true_effects)


def test_each_designs_table_is_what_its_analysis_reads():
    parallel = simulate_design(DesignSimulation("parallel", participants=5, pages=3))
    assert len(parallel) == 5 * 3 * 4 and parallel["score"].between(0, 100).all()
    assert (parallel["score"] == parallel["score"].round()).all()  # whole slider points
    assert len(rating_summary(parallel, n_boot=50)) == 4
    matched = simulate_design(DesignSimulation("appropriateness", participants=5, pages=3))
    assert set(matched["response"]) <= {-2, -1, 0, 1, 2} and len(appropriateness_summary(matched, n_boot=50)) == 4
    pairwise = simulate_design(DesignSimulation("pairwise", participants=5, pages=2))
    assert len(pairwise) == 5 * 2 * 6 and len(preference_tests(pairwise)) == 6
    again = simulate_design(DesignSimulation("pairwise", participants=5, pages=2))
    assert again.equals(pairwise)  # seeded


def test_the_true_effects_are_the_models_means_after_rounding_and_clipping():
    config = DesignSimulation("appropriateness", effects={"a": 0.0, "b": 3.0}, participant_sd=0.0, noise_sd=0.0)
    assert true_effects(config) == {"a": 0.0, "b": 2.0}  # clipped to the top answer
    config = DesignSimulation("parallel", effects={"a": 50.0, "b": 60.0})
    effects = true_effects(config)
    assert effects["a"] == pytest.approx(50.0, abs=0.1) and effects["b"] - effects["a"] == pytest.approx(10.0, abs=0.1)


def test_no_difference_is_rarely_found_and_a_large_one_always():
    same = DesignSimulation("parallel", effects={"a": 50.0, "b": 50.0, "c": 50.0}, participants=6, pages=4)
    assert design_power(same, ("a", "b"), n_simulations=80, progress=False)["power"].iloc[0] <= 0.1
    far = DesignSimulation("appropriateness", effects={"a": 1.5, "b": -1.5}, participants=6, pages=4)
    row = design_power(far, ("a", "b"), n_simulations=20, progress=False).iloc[0]
    assert row["power"] == 1.0 and row["difference"] > 2


def test_the_search_stops_at_the_first_count_reaching_the_target():
    config = DesignSimulation("pairwise", effects={"a": 2.0, "b": 0.0}, pages=2)
    table = participants_needed(config, ("a", "b"), counts=(2, 4, 8, 16, 32), n_simulations=40, progress=False)
    assert table["reached"].iloc[-1] and not table["reached"].iloc[:-1].any()
    assert list(table["participants"]) == [2, 4, 8, 16, 32][:len(table)]


@pytest.mark.parametrize("make, says", [
    (lambda: DesignSimulation("sliders"), "unknown design 'sliders'; choose parallel, appropriateness, pairwise"),
    (lambda: DesignSimulation("parallel", effects={"a": 1.0}), "two methods"),
    (lambda: design_power(DesignSimulation("parallel"), ("proposed", "q"), progress=False), "pair ('proposed', 'q')"),
])
def test_mistakes_are_one_line(make, says):
    with pytest.raises(AnalysisError, match=says.replace("(", r"\(").replace(")", r"\)")):
        make()


def test_power_analysis_takes_a_design_and_gives_the_designs_own_power():
    from dataclasses import replace

    from analysis import power_analysis

    config = DesignSimulation("appropriateness", effects={"proposed": 0.9, "random": 0.0}, participants=10, pages=4)
    by_design = power_analysis(design="appropriateness", config=config, n_simulations=15, progress=False)
    direct = design_power(config, ("proposed", "random"), n_simulations=15, progress=False)
    pd.testing.assert_frame_equal(by_design, direct)
    more = power_analysis(design="appropriateness", config=config, n_simulations=15, progress=False, participants=20)
    assert more.equals(design_power(replace(config, participants=20), ("proposed", "random"), 15, progress=False))
    with pytest.raises(AnalysisError, match="give an analysis.DesignSimulation of the parallel design"):
        power_analysis(design="parallel", config=config)


def test_rankings_of_two_designs_agree_on_one_simulated_study():
    """A parallel study and a pairwise study of the same four methods, simulated with the same
    true order: their rankings (mean rating, Bradley-Terry strength) agree by Kendall's tau."""
    from analysis import bradley_terry, ranking_agreement, rating_summary

    ratings = rating_summary(simulate_design(DesignSimulation("parallel", participants=20, seed=3)), n_boot=200)
    strengths = bradley_terry(simulate_design(DesignSimulation("pairwise", participants=20, pages=2, seed=3)))
    row = ranking_agreement(ratings.set_index("method")["mean"], strengths.set_index("method")["log_strength"]).iloc[0]
    assert row["tau"] == 1.0 and row["n"] == 4 and row["p"] == pytest.approx(1 / 12)  # exact: 2 of 24 orders
    flipped = ranking_agreement({"a": 1, "b": 2, "c": 3}, {"a": 3, "b": 2, "c": 1}).iloc[0]
    assert flipped["tau"] == -1.0
    with pytest.raises(AnalysisError, match="two methods in both"):
        ranking_agreement({"a": 1}, {"b": 2})
