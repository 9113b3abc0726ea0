"""The statistics against R: aov, pairwise.t.test(pool.sd = TRUE, p.adjust.method = "none"),
psych::alpha, lme4::lmer, ordinal::clm, ordinal::clmm, binom.test, wilcox.test (paired, one-sample and
Mann-Whitney), p.adjust and
BradleyTerry2::BTm on the data sets in tests/r_reference/, balanced and
unbalanced, plus the textbook PlantGrowth ANOVA. R's answers are stored in expected.csv (made by
make_reference.py); when R is installed the last test recomputes them."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pingouin
import pytest
from scipy import stats

from analysis import (anova_oneway, appropriateness_pairs, appropriateness_summary, bradley_terry, cronbach_alpha, fisher_lsd, mixed_model, ordinal_mixed_model, ordinal_model, page_wilcoxon,
                      preference_tests)

HERE = Path(__file__).parent / "r_reference"
EXPECTED = pd.read_csv(HERE / "expected.csv")


def r_value(dataset, quantity):
    hit = EXPECTED[(EXPECTED["dataset"] == dataset) & (EXPECTED["quantity"] == quantity)]
    assert len(hit) == 1, (dataset, quantity)
    return float(hit["value"].iloc[0])


def datasets(prefix):
    return sorted(p.stem for p in HERE.glob(f"{prefix}_*.csv"))


@pytest.mark.parametrize("name", datasets("anova"))
def test_anova_and_lsd_equal_r(name):
    data = pd.read_csv(HERE / f"{name}.csv")
    result = anova_oneway(data).iloc[0]
    for quantity in ("F", "df1", "df2", "p", "mse"):
        assert result[quantity] == pytest.approx(r_value(name, quantity), rel=1e-9, abs=1e-12), quantity
    pairs = fisher_lsd(data)
    r_pairs = EXPECTED[(EXPECTED["dataset"] == name) & EXPECTED["quantity"].str.startswith("lsd_p:")]
    if name == "anova_one_rating":
        # R's pairwise.t.test gives NA for every pair once a group has one value (its sd is NA and
        # poisons the pooled sd); the LSD is still defined: the group adds nothing to the error
        # sum of squares. Check against R's aov error term and the textbook formula instead.
        mse, df = r_value(name, "mse"), r_value(name, "df2")
        means, sizes = data.groupby("method")["score"].mean(), data.groupby("method").size()
        for _, row in pairs.iterrows():
            t = (means[row["A"]] - means[row["B"]]) / np.sqrt(mse * (1 / sizes[row["A"]] + 1 / sizes[row["B"]]))
            assert row["p"] == pytest.approx(2 * stats.t.sf(abs(t), df), rel=1e-9)
        return
    assert len(pairs) == len(r_pairs) > 0
    for _, row in pairs.iterrows():
        key = {f"lsd_p:{row['A']}|{row['B']}", f"lsd_p:{row['B']}|{row['A']}"}
        expected = r_pairs[r_pairs["quantity"].isin(key)]["value"]
        assert row["p"] == pytest.approx(float(expected.iloc[0]), rel=1e-9), (row["A"], row["B"])


def test_the_textbook_plant_growth_anova():
    # Dobson (1983) as published: F(2, 27) = 4.846, p = 0.0159.
    result = anova_oneway(pd.read_csv(HERE / "anova_plant_growth.csv")).iloc[0]
    assert (result["df1"], result["df2"]) == (2, 27)
    assert round(result["F"], 3) == 4.846 and round(result["p"], 4) == 0.0159


@pytest.mark.parametrize("name", datasets("alpha"))
def test_cronbach_alpha_equals_psych(name):
    wide = pd.read_csv(HERE / f"{name}.csv")
    long = wide.reset_index().melt(id_vars="index", var_name="item", value_name="score")
    result = cronbach_alpha(long, subject="index", index=None)
    assert result["alpha"].iloc[0] == pytest.approx(r_value(name, "raw_alpha"), rel=1e-9)
    assert result["ci_low"].iloc[0] < result["alpha"].iloc[0] < result["ci_high"].iloc[0]
    # Feldt's interval, unrounded, agrees with pingouin's (which rounds it to 3 decimals)
    _, (low, high) = pingouin.cronbach_alpha(data=wide)
    assert result["ci_low"].iloc[0] == pytest.approx(low, abs=5e-4) and result["ci_low"].iloc[0] != round(low, 3)
    assert result["ci_high"].iloc[0] == pytest.approx(high, abs=5e-4)
    assert long.drop(columns=[]).equals(long) and "index" in long.columns  # the one-scale case is below


def r_order(data):
    """R's order of the methods: the reference, then the others alphabetically (relevel of a
    factor). Satterthwaite's df of a multi-df F depends on it, in lmerTest as here."""
    return ["proposed"] + sorted(m for m in data["method"].unique() if m != "proposed")


def r_term(term):
    return "(Intercept)" if term == "(Intercept)" else term.replace("method[", "method").rstrip("]")


@pytest.mark.parametrize("name", datasets("mixed"))
def test_mixed_model_equals_lme4(name):
    """lmer(score ~ method + (1 | participant) + (1 | sentence_id)): the intercept-only model."""
    data = pd.read_csv(HERE / f"{name}.csv")
    result = mixed_model(data, reference="proposed", slopes=False, order=r_order(data))
    settings = result.attrs["settings"]
    # the method effect's F with Satterthwaite's denominator df, as lmerTest's (type III) anova
    assert settings["f_F"] == pytest.approx(r_value(name, "anova_F"), rel=1e-6)
    assert settings["f_df2"] == pytest.approx(r_value(name, "anova_ddf"), rel=1e-3)
    assert settings["reml_criterion"] == pytest.approx(r_value(name, "reml_criterion"), rel=1e-7)
    for _, row in result.iterrows():
        assert row["estimate"] == pytest.approx(r_value(name, f"estimate:{r_term(row['term'])}"), abs=1e-6)
        assert row["se"] == pytest.approx(r_value(name, f"se:{r_term(row['term'])}"), rel=1e-3)
        # Satterthwaite's df and the t test's p, as lmerTest gives them
        assert row["df"] == pytest.approx(r_value(name, f"df:{r_term(row['term'])}"), rel=1e-3)
        assert row["p"] == pytest.approx(r_value(name, f"p:{r_term(row['term'])}"), rel=1e-3, abs=1e-12)
    assert settings["var_participant"] == pytest.approx(r_value(name, "var:participant"), rel=1e-3, abs=1e-5)
    assert settings["var_item"] == pytest.approx(r_value(name, "var:sentence_id"), rel=1e-2, abs=1e-4)
    assert settings["var_residual"] == pytest.approx(r_value(name, "var:Residual"), rel=1e-4)
    assert settings["singular"] == bool(r_value(name, "singular"))
    if settings["singular"]:  # at the boundary the variance is zero, as lme4 reports it, not 1e-9
        assert 0.0 in (settings["var_participant"], settings["var_item"])


def test_ordinal_model_equals_clm():
    data = pd.read_csv(HERE / "ordinal_1.csv")
    result = ordinal_model(data, reference="proposed", cluster=None)
    settings = result.attrs["settings"]
    assert settings["llf"] == pytest.approx(r_value("ordinal_1", "logLik"), rel=1e-6)
    for _, row in result.iterrows():
        assert row["estimate"] == pytest.approx(r_value("ordinal_1", f"estimate:{r_term(row['term'])}"), abs=1e-4)
        # from the analytic Hessian: equal to clm's to 1e-8 (a numerical one was 2e-5 off)
        assert row["se"] == pytest.approx(r_value("ordinal_1", f"se:{r_term(row['term'])}"), rel=1e-8)
    for j, threshold in enumerate(settings["thresholds"], 1):
        assert threshold == pytest.approx(r_value("ordinal_1", f"estimate:{j}|{j + 1}"), abs=1e-4)
    # equal to clm's optimum, so converged (BFGS's "precision loss" stop is judged by the gradient)
    assert settings["converged"] and settings["gradient_max"] < settings["gradient_tolerance"]


@pytest.mark.parametrize("name", datasets("mixed") + datasets("slopes"))
def test_the_mixed_model_with_random_slopes_equals_lmer_and_lmertest(name):
    """lmer(score ~ method + (1 | participant) + (1 | sentence_id) + (0 + d_m | participant) for each
    method m): REML criterion, estimates, standard errors, each coefficient's Satterthwaite df and
    the type III F with its denominator df, and the variances. The mixed_ data sets have no slopes
    to find (lme4: singular, a variance of 1e-7 where ours is 0); the slopes_ ones do."""
    data = pd.read_csv(HERE / f"{name}.csv")
    result = mixed_model(data, reference="proposed", order=r_order(data))
    settings = result.attrs["settings"]
    singular = bool(r_value(name, "slopes_singular"))
    assert settings["slopes"] and settings["singular"] == singular
    assert settings["reml_criterion"] == pytest.approx(r_value(name, "slopes_reml_criterion"), abs=1e-3)
    assert settings["reml_criterion"] <= r_value(name, "slopes_reml_criterion") + 1e-5  # as low as lme4's, to 1e-5
    # at a singular fit lme4 stops a hair above the boundary (a variance of 1e-7 where ours is 0), and
    # the df, which lean on the variances' curvature there, differ by up to 2%
    loose = 2e-2 if singular else 1e-3
    for _, row in result.iterrows():
        term = r_term(row["term"])
        assert row["estimate"] == pytest.approx(r_value(name, f"slopes_estimate:{term}"), abs=1e-4)
        assert row["se"] == pytest.approx(r_value(name, f"slopes_se:{term}"), rel=loose)
        assert row["df"] == pytest.approx(r_value(name, f"slopes_df:{term}"), rel=loose)
    assert settings["f_F"] == pytest.approx(r_value(name, "slopes_anova_F"), rel=loose)
    assert settings["f_df2"] == pytest.approx(r_value(name, "slopes_anova_ddf"), rel=loose)
    for method, variance in settings["var_methods"].items():
        assert variance == pytest.approx(r_value(name, f"slopes_var:d_{method}"), abs=2e-3, rel=1e-2)
    assert settings["var_residual"] == pytest.approx(r_value(name, "slopes_var:Residual"), rel=1e-3)


@pytest.mark.parametrize("name", datasets("clmm"))
def test_ordinal_mixed_model_equals_clmm(name):
    """clmm(score ~ method + (1 | participant) + (1 | sentence_id)) by the Laplace approximation
    (the model without each rating's intercept, `rating=False`; with it: test_ordinal_tests.py);
    clmm_2's sentence variance is at the boundary (clmm: 1e-10)."""
    data = pd.read_csv(HERE / f"{name}.csv")
    result = ordinal_mixed_model(data, reference="proposed", rating=False)
    settings = result.attrs["settings"]
    # clmm's nlminb stops up to 1e-6 short of the optimum (max gradient 2e-3); ours is as high or higher
    assert settings["llf"] == pytest.approx(r_value(name, "logLik"), abs=1e-6)
    assert settings["llf"] >= r_value(name, "logLik") - 1e-9
    assert settings["lr_chi2"] == pytest.approx(r_value(name, "lr_chi2"), abs=1e-5)
    assert len(result) == 4
    for _, row in result.iterrows():
        assert row["estimate"] == pytest.approx(r_value(name, f"estimate:{r_term(row['term'])}"), abs=1e-4)
        assert row["se"] == pytest.approx(r_value(name, f"se:{r_term(row['term'])}"), rel=1e-5)
    for j, threshold in enumerate(settings["thresholds"], 1):
        assert threshold == pytest.approx(r_value(name, f"estimate:{j}|{j + 1}"), abs=2e-4)
    assert settings["var_participant"] == pytest.approx(r_value(name, "var:participant"), rel=1e-3)
    assert settings["var_item"] == pytest.approx(r_value(name, "var:sentence_id"), rel=1e-3, abs=1e-8)
    assert settings["singular"] == (name == "clmm_2")
    assert settings["converged"] and settings["gradient_max"] < settings["gradient_tolerance"]


def test_lsd_is_not_pingouins_separate_t_tests():
    # The reason fisher_lsd exists: pingouin's pairwise tests pool nothing.
    data = pd.read_csv(HERE / "anova_unbalanced_1.csv")
    ours = fisher_lsd(data).set_index(["A", "B"])["p"]
    theirs = pingouin.pairwise_tests(data=data, dv="score", between="method", padjust="none")
    theirs = theirs.set_index(["A", "B"])["p_unc"]
    common = ours.index.intersection(theirs.index)
    assert len(common) > 0 and not np.allclose(ours[common], theirs[common], rtol=1e-3)


def r_missing() -> str | None:
    """Why R cannot recompute the answers here, or None when it can."""
    if shutil.which("Rscript") is None:
        return "R is not installed"
    check = subprocess.run(["Rscript", "-e", "suppressMessages({library(psych); library(lme4); library(lmerTest); "
                            "library(ordinal); library(BradleyTerry2)})"], capture_output=True, text=True)
    return None if check.returncode == 0 else "R lacks psych, lme4, lmerTest, ordinal or BradleyTerry2"


R_MISSING = r_missing()


def assert_pairs_equal_r(name: str, table: pd.DataFrame, p: str, holm: str) -> None:
    """Each pair's p (quantity `p:A|B`) and Holm-corrected p (`holm:A|B`) as R gave them, and as
    many pairs as R tested."""
    assert len(table) == len(EXPECTED[(EXPECTED["dataset"] == name) & EXPECTED["quantity"].str.startswith(f"{p}:")])
    for _, row in table.iterrows():
        pair = f"{row['A']}|{row['B']}"
        assert row["p_unc"] == pytest.approx(r_value(name, f"{p}:{pair}"), rel=1e-9), pair
        assert row["p_holm"] == pytest.approx(r_value(name, f"{holm}:{pair}"), rel=1e-9), pair


@pytest.mark.parametrize("name", datasets("preference"))
def test_preference_tests_and_bradley_terry_equal_r(name):
    """binom.test and p.adjust(method = "holm") per pair; BradleyTerry2::BTm's abilities and
    standard errors against the first method (refcat)."""
    data = pd.read_csv(HERE / f"{name}.csv")
    assert_pairs_equal_r(name, preference_tests(data), "binom_p", "holm_p")
    strengths = bradley_terry(data)
    reference = strengths.attrs["settings"]["reference"]
    for _, row in strengths.iterrows():
        if row["method"] == reference:
            assert row["log_strength"] == 0 and row["se"] == 0
            continue
        assert row["log_strength"] == pytest.approx(r_value(name, f"bt_est:{row['method']}"), rel=1e-6, abs=1e-9)
        assert row["se"] == pytest.approx(r_value(name, f"bt_se:{row['method']}"), rel=1e-6)


@pytest.mark.parametrize("name", datasets("parallel"))
def test_per_page_wilcoxon_tests_equal_r(name):
    """wilcox.test(paired = TRUE, correct = FALSE) and p.adjust(method = "holm") on each pair of
    methods' ratings of the same pages: R's exact test where it uses one (parallel_2), its normal
    approximation with ties and zeros (parallel_1, whole slider points)."""
    tests = page_wilcoxon(pd.read_csv(HERE / f"{name}.csv"))
    assert set(tests["p_method"]) == ({"exact"} if name == "parallel_2" else
                                      {"normal approximation, no continuity correction"})
    assert_pairs_equal_r(name, tests, "wilcox_p", "holm_p")


@pytest.mark.parametrize("name", datasets("appropriateness"))
def test_appropriateness_tests_equal_r(name):
    """wilcox.test(x, mu = 0, correct = FALSE) per method on the participants' mean responses, and
    wilcox.test(x, y, correct = FALSE) per pair (R's Mann-Whitney), each with p.adjust(method = "holm")."""
    data = pd.read_csv(HERE / f"{name}.csv")
    for _, row in appropriateness_summary(data, n_boot=100).iterrows():
        assert row["p_unc"] == pytest.approx(r_value(name, f"mas_p:{row['method']}"), rel=1e-9), row["method"]
        assert row["p_holm"] == pytest.approx(r_value(name, f"mas_holm:{row['method']}"), rel=1e-9), row["method"]
    assert_pairs_equal_r(name, appropriateness_pairs(data), "mw_p", "mw_holm")


@pytest.mark.skipif(R_MISSING is not None,
                    reason=f"{R_MISSING}, so R's stored answers (expected.csv) were checked but not recomputed; "
                           "./dev test installs R where apt-get can")
def test_stored_answers_are_rs_answers(tmp_path):
    out = tmp_path / "expected.csv"
    subprocess.run(["Rscript", str(HERE / "reference.R"), str(HERE), str(out)], check=True, capture_output=True)
    fresh = pd.read_csv(out).set_index(["dataset", "quantity"])["value"]
    stored = EXPECTED.set_index(["dataset", "quantity"])["value"]
    assert set(fresh.index) == set(stored.index)
    # at a singular fit of the slopes model lme4 stops a hair above the boundary at a point that moves
    # between runs (1e-4 on the df, 1e-5 on the SEs), so those are compared as loosely as the tests compare them
    singular = {d for (d, q), v in stored.items() if q == "slopes_singular" and v == 1}
    loose = np.array([d in singular and q.startswith("slopes_") for d, q in stored.index])
    np.testing.assert_allclose(fresh[stored.index].to_numpy()[~loose], stored.to_numpy()[~loose], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(fresh[stored.index].to_numpy()[loose], stored.to_numpy()[loose], rtol=2e-2, atol=1e-6)


@pytest.mark.parametrize("name", datasets("repeated"))
def test_repeated_measures_anova_and_paired_comparisons_equal_r(name):
    """anova.mlm(test = "Spherical") with its Greenhouse-Geisser and Huynh-Feldt epsilons,
    mauchly.test, aov with an Error(participant/method) term, t.test(paired = TRUE) with
    p.adjust(method = "holm") per pair and TukeyHSD of the additive aov (the Tukey-style p), on participant x method means (repeated_2 has a participant
    who missed a method: left out by both); pingouin's rm_anova agrees on F and the GG correction."""
    from analysis import paired_comparisons, rm_anova
    from analysis.repeated import participant_means

    data = pd.read_csv(HERE / f"{name}.csv")
    result = rm_anova(data).iloc[0]
    for quantity in ("F", "df1", "df2", "p", "p_gg", "p_hf", "eps_gg", "eps_hf", "mauchly_w", "mauchly_p"):
        assert result[quantity] == pytest.approx(r_value(name, quantity), rel=1e-9, abs=1e-12), quantity
    assert result["F"] == pytest.approx(r_value(name, "aov_F"), rel=1e-9)
    assert rm_anova(data).attrs["settings"]["participants_left_out"] == (1 if name == "repeated_2" else 0)
    pairs = paired_comparisons(data)
    assert_pairs_equal_r(name, pairs, "paired_p", "paired_holm")
    for _, row in pairs.iterrows():
        pair = f"{row['A']}|{row['B']}"
        assert row["ci_low"] == pytest.approx(r_value(name, f"ci_low:{pair}"), rel=1e-9)
        assert row["ci_high"] == pytest.approx(r_value(name, f"ci_high:{pair}"), rel=1e-9)
        assert row["p_tukey"] == pytest.approx(r_value(name, f"tukey_p:{pair}"), rel=1e-6, abs=1e-9)
    means = participant_means(data)[0].stack().rename("score").reset_index()
    theirs = pingouin.rm_anova(data=means, dv="score", within="method", subject="participant", correction=True)
    assert result["F"] == pytest.approx(float(theirs["F"].iloc[0]), rel=1e-5)
    assert result["p_gg"] == pytest.approx(float(theirs["p_GG_corr"].iloc[0]), rel=1e-4)


def test_the_clustered_ordinal_standard_errors_are_statsmodels_sandwich():
    """Clustered by participant: the sandwich with statsmodels' small-sample factor, to the
    precision of statsmodels' own numerical Hessian."""
    import warnings

    from statsmodels.miscmodels.ordinal_model import OrderedModel

    data = pd.read_csv(HERE / "ordinal_1.csv")
    ours = ordinal_model(data, reference="proposed")
    others = [m for m in pd.unique(data["method"]) if m != "proposed"]
    X = pd.DataFrame({m: (data["method"] == m).astype(float) for m in others})
    y = pd.Categorical(data["score"], categories=np.sort(data["score"].unique()), ordered=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = OrderedModel(y, X, distr="logit").fit(method="bfgs", disp=False, maxiter=5000, gtol=1e-10,
                                                       cov_type="cluster",
                                                       cov_kwds={"groups": pd.factorize(data["participant"])[0]})
    np.testing.assert_allclose(ours["se"].to_numpy(), np.asarray(theirs.bse)[:len(others)], rtol=1e-4)
    assert "clustered by participant" in ours.attrs["settings"]["se"] and "analytic" in ours.attrs["settings"]["se"]
