"""The analysis: edge cases, agreement with scipy/statsmodels/pingouin, the simulator, power, the
report and the command line. (R's answers are checked in test_analysis_reference.py.)"""

import sys

import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf
from scipy import stats

import analysis
from analysis import (AnalysisError, analyze, anova_oneway, cronbach_alpha, eta_squared_ci, fisher_lsd, friedman_test,
                      index_scores, mixed_model, pairwise_effect_sizes, power_analysis, simulate_ratings, wilcoxon_holm)
from analysis.figure import significance_marker
from analysis.reporting import apa_p
from cli.main import main


@pytest.fixture(scope="module")
def study():
    responses = simulate_ratings(participants=30, seed=5)
    return responses, index_scores(responses)


def one_index(scores, index="anthropomorphism"):
    return scores[scores["index"] == index]


def test_two_methods_lsd_is_the_pooled_t_test_and_f_is_t_squared():
    rng = np.random.default_rng(0)
    data = pd.DataFrame({"method": ["a"] * 12 + ["b"] * 17, "score": np.r_[rng.normal(3, 1, 12), rng.normal(3.6, 1, 17)]})
    t = stats.ttest_ind(data.score[data.method == "a"], data.score[data.method == "b"], equal_var=True)
    pair = fisher_lsd(data).iloc[0]
    assert pair["t"] == pytest.approx(t.statistic) and pair["p"] == pytest.approx(t.pvalue)
    assert anova_oneway(data)["F"].iloc[0] == pytest.approx(t.statistic**2)


def test_a_method_with_one_rating():
    data = pd.DataFrame({"method": ["a", "b", "b", "b", "c", "c", "c"], "score": [5.0, 1, 2, 3, 3, 4, 5]})
    result = anova_oneway(data).iloc[0]
    assert (result["df1"], result["df2"]) == (2, 4) and result["mse"] == pytest.approx(1.0)
    pair = fisher_lsd(data).set_index(["A", "B"]).loc[("a", "b")]
    assert pair["se"] == pytest.approx(np.sqrt(1 + 1 / 3)) and pair["diff"] == pytest.approx(3.0)
    g = pairwise_effect_sizes(data).set_index(["A", "B"])
    assert np.isnan(g.loc[("a", "b"), "hedges_g"]) and np.isfinite(g.loc[("b", "c"), "hedges_g"])


def test_a_constant_index_has_no_alpha_and_no_f():
    rows = [(p, "s1", m, "likeability", item, 3) for p in range(5) for m in ("a", "b") for item in ("x", "y")]
    responses = pd.DataFrame(rows, columns=["participant", "sentence_id", "method", "index", "item", "score"])
    alpha = cronbach_alpha(responses)
    assert np.isnan(alpha["alpha"].iloc[0]) and alpha["n_cases"].iloc[0] == 10
    result = anova_oneway(index_scores(responses)).iloc[0]
    assert np.isnan(result["F"]) and np.isnan(result["p"])


def test_missing_items_are_skipped(study):
    responses, _ = study
    some = responses[responses["index"] == "likeability"].copy()
    dropped = some.sample(frac=0.1, random_state=1).index
    gappy = some.drop(dropped)
    scores = index_scores(gappy)
    assert scores["n_items"].min() < 5 and scores["n_items"].max() == 5
    wide = gappy.pivot_table(index=["participant", "sentence_id", "method"], columns="item", values="score")
    assert np.allclose(scores.set_index(["participant", "sentence_id", "method"])["score"].sort_index(),
                       wide.mean(axis=1).sort_index())
    pairwise = cronbach_alpha(gappy)["alpha"].iloc[0]
    listwise = cronbach_alpha(gappy, nan_policy="listwise")
    complete = wide.dropna()
    k = complete.shape[1]
    by_hand = k / (k - 1) * (1 - complete.var(ddof=1).sum() / complete.sum(axis=1).var(ddof=1))
    assert listwise["alpha"].iloc[0] == pytest.approx(by_hand) and listwise["n_cases"].iloc[0] == len(complete)
    assert abs(pairwise - by_hand) < 0.05


def test_eta_squared_interval_inverts_the_noncentral_f():
    F, df1, df2 = 3.2, 4, 120
    low, high = eta_squared_ci(F, df1, df2, 0.90)
    n = df1 + df2 + 1
    lam_low, lam_high = low * n / (1 - low), high * n / (1 - high)
    assert stats.ncf.cdf(F, df1, df2, lam_low) == pytest.approx(0.95, abs=1e-6)
    assert stats.ncf.cdf(F, df1, df2, lam_high) == pytest.approx(0.05, abs=1e-6)
    assert eta_squared_ci(0.2, 4, 120)[0] == 0.0  # F below its null median: the interval starts at 0


def test_mixed_model_equals_statsmodels_crossed_fit():
    # sentences that differ clearly, so that statsmodels' optimiser is not at the boundary
    scores = index_scores(simulate_ratings(participants=30, seed=8, sentence_sd=0.5))
    data = one_index(scores).reset_index(drop=True)
    ours = mixed_model(data, reference="random")
    data = data.assign(one=1)
    theirs = smf.mixedlm("score ~ C(method, Treatment('random'))", data, groups="one",
                         vc_formula={"participant": "0 + C(participant)", "sentence": "0 + C(sentence_id)"}).fit(reml=True)
    by_name = dict(zip(theirs.params.index, theirs.params))
    for _, row in ours.iterrows():
        name = "Intercept" if row["term"] == "(Intercept)" else f"C(method, Treatment('random'))[T.{row['term'][7:-1]}]"
        assert row["estimate"] == pytest.approx(by_name[name], abs=1e-5)
    settings = ours.attrs["settings"]
    assert settings["var_residual"] == pytest.approx(theirs.scale, rel=1e-4)
    assert [settings["var_participant"], settings["var_item"]] == pytest.approx(list(theirs.vcomp), rel=1e-2, abs=1e-4)
    assert settings["reml_criterion"] == pytest.approx(-2 * theirs.llf, rel=1e-6)


def test_friedman_and_wilcoxon_equal_scipy(study):
    _, scores = study
    data = one_index(scores, "correlation")
    means = data.groupby(["participant", "method"])["score"].mean().unstack().round(9)  # the stated tie tolerance
    result = friedman_test(data).iloc[0]
    expected = stats.friedmanchisquare(*[means[m] for m in means.columns])
    assert result["Q"] == pytest.approx(expected.statistic) and result["p"] == pytest.approx(expected.pvalue)
    pairs = wilcoxon_holm(data, reference="proposed")
    # scipy's "auto" runs a random permutation test when magnitudes tie (not reproducible): the
    # toolkit takes the normal approximation then, as its p_method says
    methods = {"exact": "exact", "normal approximation, no continuity correction": "approx"}
    raw = [stats.wilcoxon((means["proposed"] - means[m]).round(9), method=methods[how]).pvalue
           for m, how in zip(pairs["B"], pairs["p_method"])]
    assert np.allclose(pairs["p_unc"], raw, rtol=1e-12)
    order = np.argsort(raw)  # Holm by hand: step down, multiply by the remaining count, keep monotone
    holm, running = np.empty(len(raw)), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(raw) - rank) * raw[i]))
        holm[i] = running
    assert np.allclose(pairs["p_holm"], holm)


def test_simulated_study_design(study):
    responses, scores = study
    assert set(responses.columns) == {"participant", "sentence_id", "method", "position", "index", "item", "score",
                                      "flipped", "batch"}
    assert responses["score"].between(1, 5).all() and responses["score"].dtype.kind == "i"
    per_participant = scores.groupby("participant").apply(lambda d: d.groupby("method")["sentence_id"].nunique())
    assert (per_participant == 2).all().all()  # every participant: 2 sentences under every method
    balance = responses.drop_duplicates(["participant", "sentence_id", "method"]).pivot_table(
        index="method", columns="position", values="participant", aggfunc="count")
    assert balance.to_numpy().max() - balance.to_numpy().min() <= 1
    assert 0.4 < responses["flipped"].mean() < 0.6
    again = simulate_ratings(participants=30, seed=5)
    pd.testing.assert_frame_equal(responses, again)
    assert not simulate_ratings(participants=30, seed=6).equals(responses)


def test_simulated_effects_come_through():
    big = index_scores(simulate_ratings(participants=400, seed=1, effects={"correlation": {"proposed": 0.6, "random": -0.6}}))
    means = big[big["index"] == "correlation"].groupby("method")["score"].mean()
    assert means["proposed"] - means["random"] == pytest.approx(1.2, abs=0.2)
    assert abs(means["manual"] - means["ground_truth"]) < 0.15
    with pytest.raises(AnalysisError, match="unknown index"):
        simulate_ratings(effects={"warmth": {}})


def test_power_by_simulation():
    strong = power_analysis("lsd", "correlation", n_simulations=20, progress=False, participants=20,
                            effects={"correlation": {"proposed": 1.0, "random": -1.0}})
    assert strong["power"].iloc[0] == 1.0
    # Independent ratings and no effect: the test rejects at its nominal 5%.
    null = power_analysis("anova", "likeability", n_simulations=200, progress=False, participants=10, effects={},
                          participant_sd=0.0, sentence_sd=0.0)
    assert null["ci_low"].iloc[0] <= 0.05 <= null["ci_high"].iloc[0]
    # Every participant rates every method: the between-groups ANOVA counts the participants'
    # differences as error and is conservative, which the mixed model is not.
    anova, mixed = (power_analysis(test, "likeability", n_simulations=40, progress=False, participants=20,
                                   effects={"likeability": {"proposed": 0.25}}, participant_sd=1.0) for test in ("lsd", "mixed"))
    assert mixed["power"].iloc[0] > anova["power"].iloc[0]
    assert mixed.attrs["settings"]["participants"] == 20 and mixed["n_simulations"].iloc[0] == 40


def test_apa_formatting():
    assert apa_p(0.0301) == "p = .030" and apa_p(0.0004) == "p < .001" and apa_p(0.11) == "p = .110"
    assert [significance_marker(p) for p in (0.01, 0.07, 0.2)] == ["*", "+", ""]


def test_report_and_figure_files(tmp_path, study):
    responses, _ = study
    participants = pd.DataFrame({"participant": list(responses["participant"].unique()) + ["X1", "X2"],
                                 "excluded": [False] * responses["participant"].nunique() + [True, True],
                                 "reason": [None] * responses["participant"].nunique() + ["attention check", "vague answers"]})
    report = analyze(responses, tmp_path / "out", participants=participants, title="T")
    names = {p.name for p in report.files}
    assert {"report.md", "report.html", "figure6.png", "figure6.pdf", "alpha.csv", "anova.csv", "lsd.csv", "mixed.csv",
            "ordinal.csv", "friedman.csv", "wilcoxon.csv", "effect_sizes.csv", "exclusions.csv", "balance.csv"} <= names
    text = (tmp_path / "out" / "report.md").read_text()
    row = report.tables["anova"].iloc[0]
    assert f"F({int(row['df1'])}, {int(row['df2'])}) = {row['F']:.2f}, {apa_p(row['p'])}" in text
    assert "32 took part, 30 were kept; excluded participants per rule" in text
    exclusions = pd.read_csv(tmp_path / "out" / "exclusions.csv").set_index("reason")["participants"].to_dict()
    assert exclusions == {"attention check": 1, "vague answers": 1, "excluded (by any rule)": 2, "kept": 30}
    assert "| attention check | 1 |" in text and "| vague answers | 1 |" in text
    html = (tmp_path / "out" / "report.html").read_text()
    assert html.count("<table") >= 8 and 'src="figure6.png"' in html
    assert (tmp_path / "out" / "figure6.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert pd.read_csv(tmp_path / "out" / "lsd.csv").shape[0] == 3 * 10
    assert not list(tmp_path.glob(".analysis-*"))  # the staging folder is gone


def test_excluded_participants_are_left_out_unless_asked(tmp_path, study):
    responses, _ = study
    people = sorted(responses["participant"].unique())
    participants = pd.DataFrame({"participant": people, "excluded": [p in people[:4] for p in people],
                                 "reason": ["failed the instructed-response item" if p in people[:4] else "" for p in people]})
    kept = responses[~responses["participant"].isin(people[:4])]
    report = analyze(responses, participants=participants)
    alone = analyze(kept)
    pd.testing.assert_frame_equal(report.tables["anova"], alone.tables["anova"])
    assert report.tables["descriptives"].equals(alone.tables["descriptives"])
    everyone = analyze(responses, participants=participants, keep_excluded=True)
    pd.testing.assert_frame_equal(everyone.tables["anova"], analyze(responses).tables["anova"])
    assert not everyone.tables["anova"].equals(report.tables["anova"])
    with pytest.raises(AnalysisError, match=r"1 participant\(s\) of the responses are not in the participants table "
                                            rf"\(first: {people[-1]}\); give the table written with these responses"):
        analyze(responses, participants=participants.iloc[:-1])
    with pytest.raises(AnalysisError, match="every participant is excluded: nothing is left to analyse"):
        analyze(responses, participants=participants.assign(excluded=True))


def test_report_runs_on_awkward_designs(tmp_path, study):
    responses, _ = study
    # a method rated once: the paper's tests run, the within-participant tests cannot and say why
    keep = responses[(responses["method"] != "manual")
                     | ((responses["participant"] == "P00001") & (responses["sentence_id"] == "s1"))]
    report = analyze(keep, tmp_path / "one")
    assert report.tables["anova"]["df2"].iloc[0] == 30 * 2 * 4 + 1 - 5
    skipped = report.tables["skipped"]
    assert set(skipped["analysis"]) == {"rm_anova", "paired", "friedman", "wilcoxon"} and len(skipped) == 12
    assert "1 participant(s) rated every method" in skipped.loc[skipped["analysis"] == "rm_anova", "reason"].iloc[0]
    assert "Not run" in (tmp_path / "one" / "report.md").read_text()
    # two methods only
    two = simulate_ratings(participants=8, methods=("proposed", "random"), seed=2)
    report = analyze(two, tmp_path / "two")
    assert len(report.tables["lsd"]) == 3 and report.tables["skipped"].empty
    assert set(report.tables["mixed"]["term"]) == {"(Intercept)", "method[random]"}


def test_nothing_half_written_on_error(tmp_path, study):
    responses, _ = study
    target = tmp_path / "taken"
    target.write_text("a file")
    with pytest.raises(AnalysisError, match="is a file"):
        analyze(responses, target)
    assert target.read_text() == "a file" and not list(tmp_path.glob(".analysis-*"))


def test_cli_analyze(tmp_path, study, capsys):
    responses, _ = study
    responses.to_csv(tmp_path / "r.csv", index=False)
    responses.to_parquet(tmp_path / "r.parquet")
    assert main(["analyze", str(tmp_path / "r.csv"), "--out", str(tmp_path / "a")]) == 0
    assert main(["analyze", str(tmp_path / "r.parquet"), "--out", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "anthropomorphism: F(4, 295)" in out and (tmp_path / "b" / "report.html").exists()
    assert pd.read_csv(tmp_path / "a" / "anova.csv").equals(pd.read_csv(tmp_path / "b" / "anova.csv"))
    responses.drop(columns="item").to_csv(tmp_path / "bad.csv", index=False)
    assert main(["analyze", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "missing column(s) item" in err and len(err.strip().splitlines()) == 1
    broken = responses.astype({"score": object})
    broken.loc[3, "score"] = "five"
    broken.to_csv(tmp_path / "bad2.csv", index=False)
    assert main(["analyze", str(tmp_path / "bad2.csv"), "--out", str(tmp_path / "d")]) == 2
    assert "'five'" in capsys.readouterr().err and not (tmp_path / "c").exists() and not (tmp_path / "d").exists()


def test_analysis_needs_no_torch():
    import subprocess
    import sys

    # every public name resolves to the object of the module whose __all__ lists it, and every
    # module's __all__ names what it has (the lazy lookup reads the lists without importing)
    code = ("import sys, importlib, analysis\n"
            "for name in analysis.__all__:\n"
            "    value = getattr(analysis, name)\n"
            "    assert getattr(importlib.import_module(f'analysis.{analysis._where()[name]}'), name) is value, name\n"
            "assert 'torch' not in sys.modules, 'torch imported'\n"
            "print(len(analysis.__all__))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert int(out) == len(analysis.__all__) >= 50
    assert {"AnswerModel", "DesignAnalysis", "simulate_ratings", "analyze"} <= set(dir(analysis))
    with pytest.raises(AttributeError, match="module 'analysis' has no attribute 'anova_twoway'"):
        analysis.anova_twoway


def test_awkward_inputs_a_review_found():
    # all groups constant at values that do not add up exactly: F is infinite, not 1e32 and a crash
    flat = pd.DataFrame({"method": list("aaabbb"), "score": [0.1] * 3 + [0.7] * 3})
    result = anova_oneway(flat).iloc[0]
    assert result["F"] == np.inf and result["p"] == 0.0 and (result["eta2_ci_low"], result["eta2_ci_high"]) == (1.0, 1.0)
    assert np.isnan(pairwise_effect_sizes(flat)["hedges_g"].iloc[0])  # no spread within groups: g undefined
    # a NaN score neither counts a participant as complete nor poisons Holm's correction
    responses = simulate_ratings(participants=12, seed=3)
    scores = index_scores(responses)
    part = scores[scores["index"] == "likeability"].copy()
    gap = part.index[(part["participant"] == "P00001") & (part["method"] == "random")][:1]
    part.loc[gap, "score"] = np.nan
    friedman = friedman_test(part)
    assert friedman["n_participants"].iloc[0] == 12  # P00001's other sentence still rates random
    part.loc[part["participant"] == "P00002", "score"] = np.nan
    assert friedman_test(part)["n_participants"].iloc[0] == 11
    pairs = wilcoxon_holm(part, reference="proposed")
    assert pairs["p_unc"].notna().all() and pairs["p_holm"].notna().all()
    # integer method codes, and an index with a single item, do not stop the report
    coded = responses.assign(method=responses["method"].map({m: i for i, m in enumerate(analysis.PAPER_LIKE_METHODS, 1)}))
    single = pd.concat([coded[coded["index"] != "correlation"],
                        coded[(coded["index"] == "correlation")].groupby(["participant", "sentence_id", "method"]).head(1)])
    report = analyze(single, reference=2)
    assert "alpha" in set(report.tables["skipped"]["analysis"]) and len(report.tables["anova"]) == 3
    assert "by 5 methods (1, 2, 3, 4, 5)" in report.markdown()
    with pytest.raises(AnalysisError, match="at least two"):
        mixed_model(scores[scores["sentence_id"] == "s1"])


def test_figure6_returns_a_figure_and_leaves_pyplot_alone(study):
    """A figure built with matplotlib.figure.Figure: no backend switch, nothing registered with
    pyplot (so a notebook shows the returned figure inline), and it draws on a given axis."""
    import matplotlib
    from matplotlib.figure import Figure

    from analysis.figure import figure6

    _, scores = study
    backend = matplotlib.get_backend()
    lsd = {index: fisher_lsd(part) for index, part in scores.groupby("index")}
    alone = figure6(scores, lsd)
    assert isinstance(alone, Figure) and len(alone.axes) == 1
    assert len(alone.axes[0].patches) == 15  # 5 methods x 3 indexes
    host = Figure()
    left, right = host.subplots(1, 2)
    assert figure6(scores, lsd, ax=right) is host
    assert len(right.patches) == 15 and not left.patches
    assert matplotlib.get_backend() == backend
    assert "matplotlib.pyplot" not in sys.modules or not sys.modules["matplotlib.pyplot"].get_fignums()


@pytest.mark.parametrize("bad", [0, 7, -3.5, 12.7])
def test_scores_outside_the_scale_are_refused(bad, tmp_path, capsys):
    responses = simulate_ratings(participants=10, seed=2)
    responses["score"] = responses["score"].astype(float)
    responses.loc[[3, 40], "score"] = bad
    path = tmp_path / "responses.csv"
    responses.to_csv(path, index=False)
    for flags in (["--scale", "1", "5"], []):  # given, or the study's as ingest records it beside the responses
        assert main(["analyze", str(path), "--out", str(tmp_path / "out"), *flags]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"2 score(s) outside the scale 1-5: row 3 ({bad!r}), row 40 ({bad!r})" in err
        assert not (tmp_path / "out").exists()
        (tmp_path / "study.json").write_text('{"design": "likert", "scale": [1, 5], "methods": ["proposed"]}')
    # the flag wins over the study's record
    if bad in (0, 7):
        assert main(["analyze", str(path), "--out", str(tmp_path / "out"), "--scale", "0", "7"]) == 0
    # neither: analysed unchecked, and said so
    (tmp_path / "study.json").unlink()
    capsys.readouterr()
    assert main(["analyze", str(path), "--out", str(tmp_path / "unchecked")]) == 0
    warned = capsys.readouterr().err
    assert "warning: no study.json beside" in warned and "are not checked against a scale" in warned


@pytest.mark.parametrize("record, reason", [("[]", "not a readable study record"),
                                            ('{"scale": 5}', "not a readable study record"),
                                            ('{"scale": [1, "high"]}', "is not \\[lowest, highest\\]"),
                                            ('{"methods": "proposed"}', "methods is not a list"),
                                            ('{"design": 3}', "design is not a name"),
                                            ('{"version": 3}', "version 3, newer than this toolkit's 2: update it"),
                                            ("{broken", "not a readable study record")])
def test_a_damaged_study_record_is_one_line(record, reason, tmp_path):
    (tmp_path / "study.json").write_text(record)
    with pytest.raises(AnalysisError, match=reason):
        analysis.read_study(tmp_path)


def test_an_unknown_reference_method_is_refused(tmp_path, capsys):
    responses = simulate_ratings(participants=10, seed=2)
    path = tmp_path / "responses.csv"
    responses.to_csv(path, index=False)
    assert main(["analyze", str(path), "--out", str(tmp_path / "out"), "--reference", "nosuch"]) == 2
    err = capsys.readouterr().err
    assert "no method 'nosuch' in the responses to compare with; choose one of ground_truth, manual, " \
           "nearest_neighbour, proposed, random" in err  # without the study's order (study.json): sorted
    assert not (tmp_path / "out").exists()
    with pytest.raises(AnalysisError, match="no method 'nosuch'"):
        analyze(responses, reference="nosuch")


def test_cronbach_alpha_on_a_long_table_without_an_index_column():
    import pingouin

    data = pingouin.read_dataset("cronbach_alpha")
    result = cronbach_alpha(data, items="Items", scores="Scores", subject="Subj")
    alpha, (low, high) = pingouin.cronbach_alpha(data=data, items="Items", scores="Scores", subject="Subj")
    assert len(result) == 1 and result["alpha"].iloc[0] == pytest.approx(alpha, rel=1e-12)
    assert result["ci_low"].iloc[0] == pytest.approx(low, abs=5e-4) and result["ci_high"].iloc[0] == pytest.approx(high, abs=5e-4)
    assert (result["n_items"].iloc[0], result["n_cases"].iloc[0]) == (10, 15)


def test_nonparametric_tests_see_exact_ties_through_floating_point_noise():
    """Each participant's mean over two sentences: (1.0 + 1.6) / 2 is 1.3 but (1.2 + 1.4) / 2 is
    1.2999999999999998, so equal means differed by noise and zero differences were ranked."""
    rows = []
    for p in range(8):
        for method, pair in (("proposed", (1.0, 1.6)), ("random", (1.2, 1.4)), ("manual", (1.2, 1.4))):
            rows += [{"participant": f"p{p}", "method": method, "sentence_id": f"s{k}", "score": x}
                     for k, x in enumerate(pair)]
    scores = pd.DataFrame(rows)
    raw = scores.groupby(["participant", "method"])["score"].mean().unstack()
    assert (raw["proposed"] != raw["random"]).all()  # the noise is there...
    wilcoxon = wilcoxon_holm(scores, reference="proposed")
    assert (wilcoxon["p_unc"] == 1.0).all() and (wilcoxon["n_nonzero"] == 0).all()  # ...and is no difference
    assert wilcoxon["p_method"].str.startswith("none").all()
    friedman = friedman_test(scores)
    assert friedman.attrs["settings"]["tie_decimals"] == 9
    assert not friedman["p"].iloc[0] < 1.0  # all tied: no evidence at all (NaN or 1)


def test_wilcoxon_says_how_its_p_was_computed():
    rng = np.random.default_rng(4)
    exact = pd.DataFrame({"participant": np.repeat(np.arange(12), 2), "method": ["proposed", "random"] * 12,
                          "score": np.r_[[(3 + x, 3) for x in rng.normal(0, 1, 12)]].ravel()})
    table = wilcoxon_holm(exact, reference="proposed")
    assert table["p_method"].iloc[0] == "exact"
    diffs = exact.pivot(index="participant", columns="method", values="score")
    assert table["p_unc"].iloc[0] == pytest.approx(
        stats.wilcoxon(diffs["proposed"] - diffs["random"], method="exact").pvalue)
    tied = exact.assign(score=lambda d: np.where(d["method"] == "proposed", 3 + np.sign(d["score"] - 3), 3))
    table = wilcoxon_holm(tied, reference="proposed")
    assert table["p_method"].iloc[0] == "normal approximation, no continuity correction"
    assert "exact for under 50" in table.attrs["settings"]["p_method"]


def test_the_mixed_model_refuses_constant_scores():
    scores = index_scores(simulate_ratings(participants=10, seed=3))
    part = one_index(scores).assign(score=3.0)
    with pytest.raises(AnalysisError, match="every score is 3: there is no variance"):
        mixed_model(part)
