"""The mixed ordinal model's own checks (R's clmm is in test_analysis_reference.py): its Laplace
likelihood with no random effects is the plain cumulative-link likelihood, its analytic gradient
is the likelihood's slope, the report carries it, and bad input is refused in one line."""

import numpy as np
import pandas as pd
import pytest

import analysis
from analysis import AnalysisError, ordinal_mixed_model, ordinal_model
from analysis.ordinal_mixed import _Laplace

DATA = pd.read_csv(__import__("pathlib").Path(__file__).parent / "r_reference" / "clmm_1.csv")
OTHERS = ["ground_truth", "nearest_neighbour", "random", "manual"]


def laplace(data, link="logit"):
    y = pd.Categorical(data["score"], categories=np.sort(data["score"].unique())).codes.astype(int)
    X = np.column_stack([(data["method"] == m).to_numpy(float) for m in OTHERS])
    p, p_levels = pd.factorize(data["participant"], sort=True)
    s, s_levels = pd.factorize(data["sentence_id"], sort=True)
    return _Laplace(y, X, p, len(p_levels), s, len(s_levels), int(y.max()), link)


def test_without_random_effects_the_laplace_likelihood_is_the_cumulative_link_one():
    plain = ordinal_model(DATA, reference="proposed", cluster=None)
    thresholds = plain.attrs["settings"]["thresholds"]
    params = np.r_[thresholds, plain["estimate"].to_numpy(), 0.0, 0.0]
    value, gradient = laplace(DATA)(params)
    assert -value == pytest.approx(plain.attrs["settings"]["llf"], rel=1e-12)
    # at clm's optimum its thresholds' and coefficients' slopes vanish too (clm's own tolerance)
    assert np.max(np.abs(gradient[:-2])) < 1e-3


@pytest.mark.parametrize("link", ["logit", "probit"])
def test_the_analytic_gradient_is_the_slope_of_the_laplace_likelihood(link):
    model = laplace(DATA, link)
    x = np.r_[-2.0, -1.0, 0.3, 1.5, 0.2, -0.1, -0.4, 0.1, 1.1, 0.4]
    _, gradient = model(x)
    step = 1e-5
    numeric = [(model(x + e)[0] - model(x - e)[0]) / (2 * step) for e in np.eye(len(x)) * step]
    np.testing.assert_allclose(gradient, numeric, rtol=1e-6, atol=1e-6)


def test_leniency_moves_into_the_variance_and_the_coefficients_grow():
    """A participant's leniency is a random intercept, not noise: with it, the method contrasts
    (log odds for one participant) are larger than the population-averaged ones."""
    mixed = ordinal_mixed_model(DATA, reference="proposed").set_index("term")
    plain = ordinal_model(DATA, reference="proposed").set_index("term")
    assert mixed.attrs["settings"]["var_participant"] > 1
    assert (mixed["estimate"].abs() > plain["estimate"].abs()).all()
    assert list(mixed.index) == [f"method[{m}]" for m in OTHERS]
    assert (mixed["ci_low"] < mixed["estimate"]).all() and (mixed["estimate"] < mixed["ci_high"]).all()
    np.testing.assert_allclose(mixed["odds_ratio"], np.exp(mixed["estimate"]))


def test_the_report_carries_the_mixed_ordinal_model(tmp_path):
    responses = analysis.simulate_ratings(participants=12, seed=5)
    report = analysis.analyze(responses, tmp_path / "out")
    table = report.tables["ordinal_mixed"]
    assert set(table["index"]) == set(responses["index"]) and len(table) == 4 * responses["index"].nunique()
    assert len(pd.read_csv(tmp_path / "out" / "ordinal_mixed.csv")) == len(table)
    assert (tmp_path / "out" / "ordinal_mixed.tex").exists()
    text = (tmp_path / "out" / "report.md").read_text()
    assert "Cumulative-link mixed model of the item answers (as R's ordinal::clmm" in text
    assert "variance participant" in text


@pytest.mark.parametrize("change, message", [
    (lambda d: d.drop(columns="sentence_id"), "missing column(s) sentence_id for the mixed ordinal model; the data has"),
    (lambda d: d.assign(sentence_id="s1"), "needs at least two participants and two sentence_ids (there are 40 and 1)"),
    (lambda d: d.assign(score=3), "needs at least two answer categories and two methods"),
    (lambda d: d.assign(method="proposed"), "needs at least two answer categories and two methods"),
])
def test_bad_input_is_refused_in_one_line(change, message):
    with pytest.raises(AnalysisError, match=message.replace("(", r"\(").replace(")", r"\)")):
        ordinal_mixed_model(change(DATA), reference="proposed")
    with pytest.raises(AnalysisError, match="no method 'robot' to compare against; there are"):
        ordinal_mixed_model(DATA, reference="robot")
