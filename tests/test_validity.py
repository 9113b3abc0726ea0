"""Every test the report prints holds its level under no effect, within Monte Carlo error, on the
toolkit's answer model and its departures, or the report labels it with its measured rate: a
seeded, moderate version of bench/bench_validity.py (its full run is docs/measured/validity.md)."""

import importlib.util
import json
from pathlib import Path

import pytest
from statsmodels.stats.proportion import proportion_confint

ROOT = Path(__file__).parents[1]
spec = importlib.util.spec_from_file_location("bench_validity", ROOT / "bench" / "bench_validity.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)
CITED = json.loads((ROOT / "analysis" / "validity.json").read_text())["rates"]


def exceeds(hits: int, n: int) -> bool:
    """Whether a rate is above 5% beyond Monte Carlo error: its one-sided 99% lower bound is."""
    return proportion_confint(hits, n, alpha=0.02, method="beta")[0] > 0.05


def check(design: str, case: str, results: list[dict]) -> dict:
    rates = bench.rates(results)
    for test, (share, n) in rates.items():
        if test in bench.NOT_PRINTED:
            continue
        if exceeds(round(share * n), n):
            assert f"{design}|{case}|{test}" in CITED, f"{test} ({case}): {share:.0%} of {n} under no effect"
    return rates


@pytest.mark.parametrize("case", ["no effect", "no effect, one method 8x as variable"])
def test_the_paper_designs_printed_tests_hold_their_level(case, monkeypatch):
    """40 studies of 12 participants per case, the first 15 of no effect with the mixed ordinal model
    (a second a fit; under unequal spreads the report labels it: bench/bench_validity.py)."""
    monkeypatch.setattr(bench, "PARTICIPANTS", 12)
    with_ordinal_mixed = 15 if case == "no effect" else 0
    results = [bench.likert_pvalues(case, seed, seed < with_ordinal_mixed) for seed in range(40)]
    rates = check("likert", case, results)
    if case == "no effect":  # the harness finds what does not hold: the naive tests the report no longer prints
        for test in bench.NOT_PRINTED:
            share, n = rates[test]
            assert exceeds(round(share * n), n), (test, share)


@pytest.mark.parametrize("design", ["parallel", "appropriateness", "pairwise"])
def test_the_side_by_side_designs_tests_hold_their_level_or_are_labelled(design):
    for departure in (False, True):
        case = "no effect" if not departure else {"pairwise": "no effect, participants who disagree"}.get(
            design, "no effect, one method 8x as variable")
        check(design, case, [bench.side_pvalues(design, departure, seed) for seed in range(200)])


def test_the_report_labels_what_does_not_hold_with_its_measured_rate():
    from analysis.report_text import PAPER_TESTS, measured_rates

    said = measured_rates("likert", PAPER_TESTS)
    cited = {key: entry for key, entry in CITED.items() if key.startswith("likert|") and key.split("|")[2] in PAPER_TESTS}
    assert cited, "the paper's LSD exceeds its level in the validity table: its rate is cited"
    for key, entry in cited.items():
        assert f"{key.split('|')[2]} in {entry['rate']:.0%}" in said
    assert said.endswith("(docs/measured/validity.md)") and measured_rates("likert", []) == ""
