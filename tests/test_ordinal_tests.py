"""The ordinal models' tests of the method effect are the ones that hold their level (the
clustered model's small-sample Wald F, the mixed model with each rating's intercept), and a method
at a boundary category is said to be separated, with no finite estimate, rather than given an
odds ratio of 1e14; the within-participant effect sizes and alpha's cluster bootstrap are checked
against R and a brute-force loop."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import analysis
from analysis import cronbach_alpha, ordinal_mixed_model, ordinal_model, paired_comparisons
from analysis.reliability import cluster_bootstrap_alpha
from analysis.repeated import d_z_interval
from test_analysis_reference import r_value

ANSWERS = analysis.simulate_ratings(participants=20, seed=3)
LIKEABILITY = ANSWERS[ANSWERS["index"] == "likeability"].reset_index(drop=True)


def test_the_clustered_models_method_test_is_the_small_sample_wald_f_on_its_covariance():
    fit = ordinal_model(LIKEABILITY, reference="proposed")
    settings = fit.attrs["settings"]
    k, G = len(fit), 20
    assert settings["wald_test"] == "F" and (settings["wald_df1"], settings["wald_df2"]) == (k, G - k)
    # W from the contrasts and their clustered covariance, rebuilt from the standard errors' own sandwich
    from analysis.ordinal import _covariance

    others = [t[len("method["):-1] for t in fit["term"]]
    X = np.column_stack([(LIKEABILITY["method"] == m).to_numpy(float) for m in others])
    y = pd.Categorical(LIKEABILITY["score"], categories=np.sort(LIKEABILITY["score"].unique())).codes
    groups = pd.factorize(LIKEABILITY["participant"])[0]
    V = _covariance(X, y, fit["estimate"].to_numpy(), np.array(settings["thresholds"]), "logit", groups)[:k, :k]
    np.testing.assert_allclose(np.sqrt(np.diag(V)), fit["se"], rtol=1e-12)
    W = float(fit["estimate"] @ np.linalg.solve(V, fit["estimate"]))
    assert settings["wald_F"] == pytest.approx(W * (G - k) / (k * (G - 1)), rel=1e-12)
    assert settings["wald_p"] == pytest.approx(stats.f.sf(settings["wald_F"], k, G - k), rel=1e-12)
    # each contrast by t on the participants less one
    assert (fit["df"] == G - 1).all()
    np.testing.assert_allclose(fit["p"], 2 * stats.t.sf(np.abs(fit["estimate"] / fit["se"]), G - 1), rtol=1e-12)
    assert "not a valid test" in settings["lr_note"]
    plain = ordinal_model(LIKEABILITY, reference="proposed", cluster=None)
    assert plain.attrs["settings"]["wald_test"] == "chi2" and "z" in plain.columns and "df" not in plain.columns


@pytest.mark.parametrize("model", [ordinal_model, ordinal_mixed_model])
def test_a_method_at_the_top_category_is_separated_with_no_finite_estimate(model):
    data = LIKEABILITY.copy()
    data.loc[data["method"] == "ground_truth", "score"] = 5  # every answer at the top
    fit = model(data, reference="proposed").set_index("term")
    settings = fit.attrs["settings"]
    row = fit.loc["method[ground_truth]"]
    assert row["estimate"] == np.inf and np.isnan(row["se"]) and np.isnan(row["p"]) and row["odds_ratio"] == np.inf
    assert settings["separation"] == ["method 'ground_truth': every answer (5) at or above every answer of 'proposed' "
                                      "(1-5): its log odds against it is infinite"]
    assert np.isfinite(fit.drop("method[ground_truth]")["estimate"]).all()  # the others keep theirs
    test = settings.get("wald_note") or settings.get("lr_note")
    assert test == "no finite test: 'ground_truth' separated from the reference (see separation)"
    low = LIKEABILITY.copy()
    low.loc[low["method"] == "random", "score"] = 1
    assert "minus infinite" in ordinal_model(low, reference="proposed").attrs["settings"]["separation"][0]


@pytest.mark.parametrize("name", ["clmm_1", "clmm_2"])
def test_the_mixed_ordinal_model_with_each_ratings_intercept_equals_clmm(name):
    """clmm(score ~ method + (1 | participant) + (1 | sentence_id) + (1 | rating)): the same optimum."""
    from test_analysis_reference import HERE

    data = pd.read_csv(HERE / f"{name}.csv")
    fit = ordinal_mixed_model(data, reference="proposed")
    settings = fit.attrs["settings"]
    assert settings["llf"] == pytest.approx(r_value(name, "rating_logLik"), abs=1e-5)
    assert settings["lr_chi2"] == pytest.approx(r_value(name, "rating_lr_chi2"), abs=1e-4)
    for _, row in fit.iterrows():
        term = "method" + row["term"][len("method["):-1]
        assert row["estimate"] == pytest.approx(r_value(name, f"rating_estimate:{term}"), abs=2e-4)
        assert row["se"] == pytest.approx(r_value(name, f"rating_se:{term}"), rel=1e-3)
    assert settings["var_rating"] == pytest.approx(r_value(name, "rating_var:rating"), rel=1e-3)
    assert settings["var_participant"] == pytest.approx(r_value(name, "rating_var:participant"), rel=1e-3)
    assert settings["var_item"] == pytest.approx(r_value(name, "rating_var:sentence_id"), abs=1e-4)
    assert settings["n_ratings"] == data.groupby(["participant", "sentence_id", "method"]).ngroups


@pytest.mark.parametrize("d, n", [(0.5, 20), (-1.2, 8), (0.05, 200), (2.5, 5)])
def test_the_d_z_interval_is_rs_noncentral_t_inverted(d, n):
    low, high = d_z_interval(d, n)
    assert low == pytest.approx(r_value("d_z_interval", f"low:{d:g},{n}"), abs=1e-8)
    assert high == pytest.approx(r_value("d_z_interval", f"high:{d:g},{n}"), abs=1e-8)


def test_paired_comparisons_carry_d_z_with_its_interval_and_g_av():
    scores = analysis.index_scores(LIKEABILITY)
    table = paired_comparisons(scores).iloc[0]
    wide = scores.groupby(["participant", "method"])["score"].mean().unstack()
    diff = wide[table["A"]] - wide[table["B"]]
    n = len(diff)
    assert table["d_z"] == pytest.approx(diff.mean() / diff.std(ddof=1), rel=1e-12)
    assert (table["d_z_ci_low"], table["d_z_ci_high"]) == pytest.approx(d_z_interval(table["d_z"], n), rel=1e-12)
    spread = (wide[table["A"]].std(ddof=1) + wide[table["B"]].std(ddof=1)) / 2
    assert table["g_av"] == pytest.approx((1 - 3 / (4 * (n - 1) - 1)) * diff.mean() / spread, rel=1e-12)


def test_alphas_cluster_bootstrap_is_a_resampling_of_whole_participants():
    wide = LIKEABILITY.pivot_table(index=["participant", "sentence_id", "method"], columns="item", values="score")
    low, high = cluster_bootstrap_alpha(wide, "participant", 0.95, 300, seed=7)
    # the same draws, resampled by hand: each participant's ratings copied as often as drawn
    people = list(pd.factorize(wide.index.get_level_values("participant"))[1])
    drawn = np.random.default_rng(7).integers(0, len(people), (300, len(people)))
    alphas = []
    for row in drawn:
        sample = np.concatenate([wide.xs(people[g], level="participant").to_numpy() for g in row])
        c = np.cov(sample, rowvar=False)
        alphas.append(c.shape[0] / (c.shape[0] - 1) * (1 - np.trace(c) / c.sum()))
    assert (low, high) == pytest.approx((np.quantile(alphas, 0.025), np.quantile(alphas, 0.975)), rel=1e-10)
    table = cronbach_alpha(LIKEABILITY, cluster="participant", n_boot=300, seed=7)
    assert (table["ci_low"].iloc[0], table["ci_high"].iloc[0]) == pytest.approx((low, high), rel=1e-12)
    assert "bootstrap over participants" in table.attrs["settings"]["ci_method"]
    feldt = cronbach_alpha(LIKEABILITY)
    assert feldt["alpha"].iloc[0] == table["alpha"].iloc[0]  # the same alpha; only its interval differs


@pytest.mark.parametrize("link", ["logit", "probit"])
def test_with_the_rating_level_the_analytic_gradient_is_the_slope_of_the_laplace_likelihood(link):
    from analysis.ordinal_mixed import _Laplace
    from test_analysis_reference import HERE

    data = pd.read_csv(HERE / "clmm_2.csv")
    others = ["ground_truth", "nearest_neighbour", "random", "manual"]
    y = pd.Categorical(data["score"], categories=np.sort(data["score"].unique())).codes.astype(int)
    X = np.column_stack([(data["method"] == m).to_numpy(float) for m in others])
    p, p_levels = pd.factorize(data["participant"], sort=True)
    s, s_levels = pd.factorize(data["sentence_id"], sort=True)
    r = pd.factorize(pd.MultiIndex.from_arrays([p, s, data["method"].to_numpy()]))[0]
    first = np.unique(r, return_index=True)[1]
    model = _Laplace(y, X, p, len(p_levels), s, len(s_levels), int(y.max()), link, (r, p[first], s[first]))
    x = np.r_[np.linspace(-2, 1.5, int(y.max())), 0.2, -0.1, -0.4, 0.1, 1.1, 0.4, 0.7]
    _, gradient = model(x)
    step = 1e-5
    numeric = [(model(x + e)[0] - model(x - e)[0]) / (2 * step) for e in np.eye(len(x)) * step]
    np.testing.assert_allclose(gradient, numeric, rtol=1e-6, atol=1e-6)
