"""The report's primary, within-participant analysis and what a paper needs of it: the test holds
its level where the paper's is conservative, the report says which is primary, Figure 6 for print,
exclusions per rule, LaTeX tables, the study's order of indexes, Bayes factors. (The procedures
against R: test_analysis_reference.py.)"""

import numpy as np
import pandas as pd
import pytest

from analysis import analyze, index_scores, simulate_ratings
from cli.main import main


@pytest.fixture(scope="module")
def study():
    responses = simulate_ratings(participants=30, seed=5)
    return responses, index_scores(responses)


def test_the_primary_test_holds_its_level_where_the_papers_is_conservative_and_has_more_power():
    """Under no effect (300 simulated studies of 30 participants, seeded): the within-participant
    test rejects near its nominal 5% (its binomial 95% range), the paper's one-way ANOVA, which
    counts each rating as independent, far less; with the paper-like effects it finds likeability's
    difference more often."""
    from analysis import power_analysis

    null = {test: float(power_analysis(test=test, n_simulations=300, progress=False, effects={},
                                       participants=30)["power"].iloc[0]) for test in ("rm_anova", "anova")}
    assert 0.02 <= null["rm_anova"] <= 0.08 and null["anova"] < 0.02, null
    power = {test: float(power_analysis(test=test, index="likeability", n_simulations=100, progress=False,
                                        participants=46)["power"].iloc[0]) for test in ("rm_anova", "anova")}
    assert power["rm_anova"] > power["anova"] + 0.1, power


def test_the_report_says_the_primary_analysis_first_and_why(tmp_path, study):
    responses, _ = study
    report = analyze(responses, tmp_path / "r")
    text = (tmp_path / "r" / "report.md").read_text()
    assert text.index("## Primary analysis: within participants") < text.index("## One-way ANOVA and Fisher's LSD")
    assert "each participant rated every method (the primary analysis above does not)" in text
    assert set(report.tables["rm_anova"]["index"]) == set(report.tables["anova"]["index"])
    assert (tmp_path / "r" / "rm_anova.csv").exists() and (tmp_path / "r" / "paired.csv").exists()
    assert all("(within participants): F(" in line for line in report.primary_lines())


def test_figure6_is_ready_for_print(tmp_path, study):
    """Within-participant intervals (Cousineau-Morey, computed here by hand), letters for every pair
    the paired comparisons find, the Okabe-Ito colours with hatching, a 300 dpi PNG and a PDF with
    TrueType fonts only (no Type 3), and simulated ratings said in the figure."""
    from PIL import Image
    from scipy import stats as scipy_stats

    from analysis.figure import PALETTE, figure6, letters, save_figure, within_intervals

    responses, scores = study
    part = scores[scores["index"] == "likeability"]
    wide = part.groupby(["participant", "method"])["score"].mean().unstack()
    n, k = wide.shape
    for method in wide.columns:  # each participant's mean moved to the grand mean, then Morey's factor
        centred = [wide.loc[p, method] - wide.loc[p].mean() + wide.to_numpy().mean() for p in wide.index]
        half = np.std(centred, ddof=1) / np.sqrt(n) * np.sqrt(k / (k - 1)) * scipy_stats.t.ppf(0.975, n - 1)
        row = within_intervals(part).set_index("method").loc[method]
        assert row["half"] == pytest.approx(half, rel=1e-12) and row["mean"] == pytest.approx(wide[method].mean())
    assert letters(["a", "b", "c", "d"], {frozenset("ab"), frozenset("ac"), frozenset("ad")}) == {
        "a": "a", "b": "b", "c": "b", "d": "b"}
    assert letters(["a", "b", "c"], set()) == {"a": "a", "b": "a", "c": "a"}
    report = analyze(responses, tmp_path / "r")
    figure = figure6(scores, {}, paired=report.tables["paired"], simulated=True)
    texts = [t.get_text() for t in figure.axes[0].texts]
    assert "SIMULATED RATINGS" in texts and figure.axes[0].get_title().startswith("SIMULATED RATINGS.")
    significant = report.tables["paired"][report.tables["paired"]["significant"]]
    assert len(significant) and {t for t in texts if t.isalpha() and t.islower()} >= {"a", "b"}
    colours = {bar.get_facecolor()[:3] for bar in figure.axes[0].patches}
    assert colours <= {tuple(int(c[i:i + 2], 16) / 255 for i in (1, 3, 5)) for c in PALETTE}
    assert len({bar.get_hatch() for bar in figure.axes[0].patches}) == 5
    png, pdf = save_figure(figure, tmp_path / "fig")
    assert Image.open(png).info["dpi"][0] == pytest.approx(300, abs=1)
    text = pdf.read_bytes()
    assert b"/FontFile2" in text and b"/Type3" not in text
    from analysis.report import simulated_ratings

    assert simulated_ratings(responses) and not simulated_ratings(responses.assign(batch="b1", assignment="A1"))
    assert simulated_ratings(responses.assign(batch="b1", assignment="SIMB1A00001"))  # `gesture-study simulate`'s ids


def test_exclusions_are_counted_per_rule_and_every_table_also_comes_as_latex(tmp_path, study):
    responses, _ = study
    people = list(responses["participant"].unique())
    reasons = ["too fast on 3 video(s); vague impressions (2 of 4)", "too fast on 1 video(s)",
               "inconsistent answers in 25% of ratings; too fast on 2 video(s)"]
    participants = pd.DataFrame({"participant": people + ["X1", "X2", "X3"], "excluded": [False] * len(people) + [True] * 3,
                                 "reason": [None] * len(people) + reasons})
    report = analyze(responses, tmp_path / "out", participants=participants)
    counts = report.tables["exclusions"].set_index("reason")["participants"].to_dict()
    assert counts == {"too fast on 1-3 video(s)": 3, "vague impressions (2 of 4)": 1,  # each rule with its figures
                      "inconsistent answers in 25% of ratings": 1, "excluded (by any rule)": 3, "kept": len(people)}
    for name in report.tables:
        tex = (tmp_path / "out" / f"{name}.tex").read_text()
        assert tex.startswith("\\begin{tabular}") and "\\toprule" in tex and "\\bottomrule" in tex
    assert "ground\\_truth" in (tmp_path / "out" / "lsd.tex").read_text()  # text escaped for LaTeX
    assert "<div class='wide' tabindex='0' role='region' aria-label='a table'><table" in (tmp_path / "out" / "report.html").read_text()


def test_every_table_lists_the_indexes_in_the_studys_order(tmp_path, study):
    responses, _ = study
    order = ["likeability", "anthropomorphism", "correlation"]  # not alphabetical
    report = analyze(responses, indexes=order)
    for name in ("descriptives", "alpha", "rm_anova", "anova", "mixed_variance"):
        assert list(dict.fromkeys(report.tables[name]["index"])) == order, name
    text = report.markdown()
    assert text.index("Likeability: ") < text.index("Anthropomorphism: ") < text.index("Correlation: ")


def test_bayes_factors_of_the_paired_comparisons_are_the_jzs_integral(tmp_path, study, capsys):
    """BF10 of each paired t test against Rouder et al.'s (2009) JZS integral computed here by
    quadrature (Cauchy prior, scale 0.707, as JASP's default), and through the command line."""
    from scipy import integrate

    from analysis import paired_comparisons

    responses, scores = study
    table = paired_comparisons(scores[scores["index"] == "correlation"], bayes_factors=True)
    r = 0.707
    for _, row in table.iterrows():
        n, t = row["df"] + 1, row["t"]
        nu = n - 1

        def integrand(g):
            return ((1 + n * g * r ** 2) ** -0.5 * (1 + t ** 2 / ((1 + n * g * r ** 2) * nu)) ** (-(nu + 1) / 2)
                    * (2 * np.pi) ** -0.5 * g ** -1.5 * np.exp(-1 / (2 * g)))

        alternative = integrate.quad(integrand, 0, np.inf, limit=200)[0]
        assert row["bf10"] == pytest.approx(alternative / (1 + t ** 2 / nu) ** (-(nu + 1) / 2), rel=1e-4)
    assert table["bf10"].max() > 10 and "JZS" in table.attrs["settings"]["bayes_factor"]
    path = tmp_path / "responses.csv"
    responses.to_csv(path, index=False)
    assert main(["analyze", str(path), "--out", str(tmp_path / "out"), "--bayes-factors", "--scale", "1", "5"]) == 0
    assert "bf10" in pd.read_csv(tmp_path / "out" / "paired.csv").columns
    assert "BF10: each pair's JZS Bayes factor" in (tmp_path / "out" / "report.md").read_text()
