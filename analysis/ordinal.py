"""Models that respect the ratings' scale: a cumulative-link (ordinal) model of the item answers,
and the nonparametric route (Friedman, then Wilcoxon signed-rank tests with Holm's correction).

Liddell & Kruschke (2018) show that treating 1-5 answers as metric can mislead; a cumulative-link
model treats them as ordered categories. Its coefficients are log odds of a higher answer.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import stats

from analysis.data import AnalysisError, method_order, numeric_scores, require_columns

__all__ = ["friedman_test", "ordinal_model", "wilcoxon_holm"]  # what `analysis` offers of this module

GRADIENT_TOLERANCE = 1e-6  # of the mean log-likelihood, for the ordinal fit's convergence
TIE_DECIMALS = 9  # per-participant means are compared rounded to this many decimals (1.2999999999999998 is 1.3)


def ordinal_model(data: pd.DataFrame, dv: str = "score", between: str = "method", reference: str | None = None,
                  cluster: str | None = "participant", link: str = "logit", order=None) -> pd.DataFrame:
    """Cumulative-link model `dv ~ between` (statsmodels' OrderedModel) on the item answers.

    Treatment contrasts against `reference` (default: the first method of `order`, else the first to appear).
    Standard errors, from the analytic Hessian, are clustered by `cluster` (answers of one
    participant are not independent); `cluster=None` gives the model-based ones (what R's
    `ordinal::clm` reports). Returns the contrasts (estimate in log odds, se, the statistic and p:
    t on clusters - 1 df when clustered, z when model-based; ci, odds_ratio); in `.attrs["settings"]`
    the thresholds, the test of the method effect (`method_test`: a small-sample Wald F on the
    clustered covariance, which holds its level where the likelihood ratio does not: answers of one
    rating share its impression), any separated method (`separation`: no finite estimate) and the
    settings.
    """
    clean, reference, others, categories = answers_design(data, dv, between, [cluster] if cluster else [], reference,
                                                          order, "the ordinal model")
    if cluster and pd.factorize(clean[cluster])[0].max() < 1:
        raise AnalysisError(f"standard errors clustered by {cluster} need at least two of them; "
                            "cluster=None gives the model-based ones")
    # The likelihood depends on an answer only through its method and category, and the sandwich on
    # each cluster's sums: fitted on the distinct (cluster, method, category) cells with their counts,
    # so a million answers cost what a few thousand cells do
    methods = pd.Categorical(clean[between], categories=[reference, *others]).codes
    codes = pd.Categorical(clean[dv], categories=categories).codes
    groups = pd.factorize(clean[cluster])[0] if cluster else np.zeros(len(clean), int)
    cells, weights = np.unique(np.column_stack([groups, methods, codes]), axis=0, return_counts=True)
    k = len(others)
    X = np.eye(k + 1)[cells[:, 1]][:, 1:]  # treatment dummies of each cell's method
    codes_y, weights = cells[:, 2], weights.astype(float)
    beta, thresholds, result = _fit_cells(X, codes_y, weights, len(categories) - 1, link)
    groups = cells[:, 0] if cluster else None
    terms = [f"{between}[{m}]" for m in others]
    covariance = _covariance(X, codes_y, beta, thresholds, link, groups, weights)[:k, :k]
    separated = separation(clean, dv, between, reference, categories)
    counts = np.bincount(codes_y, weights, minlength=len(categories))
    null_llf = float(np.sum(counts[counts > 0] * np.log(counts[counts > 0] / counts.sum())))  # thresholds only
    lr = 2 * (result["llf"] - null_llf)
    clusters = None if cluster is None else int(groups.max()) + 1
    out = coefficient_table(terms, others, beta, covariance, clusters, separated)
    test = method_test(beta, covariance, clusters, separated)
    gradient, converged = result["gradient_max"], result["gradient_max"] < GRADIENT_TOLERANCE
    out.attrs["settings"] = {
        "procedure": "cumulative-link model (maximum likelihood on the answers' cells)", "link": link,
        "reference": reference,
        "categories": [float(c) for c in categories], "thresholds": [float(t) for t in thresholds],
        "se": (f"clustered by {cluster} (sandwich, small-sample corrected as statsmodels)" if cluster else
               "model-based") + ", from the analytic Hessian", "llf": result["llf"], **test,
        "lr_chi2": lr, "lr_df": k, "lr_p": float(stats.chi2.sf(lr, k)),
        "lr_note": "the likelihood ratio takes every answer as independent"
                   + ("; with answers clustered it is not a valid test (use the Wald test)" if cluster else ""),
        "separation": [f"{between} {m!r}: {why}" for m, why in separated.items()], "n_obs": len(clean),
        "n_clusters": clusters,
        "converged": converged, "gradient_max": gradient, "gradient_tolerance": GRADIENT_TOLERANCE}
    return out


def separation(clean: pd.DataFrame, dv: str, between: str, reference, categories) -> dict:
    """method -> why its contrast with the reference has no finite estimate: its answers and the
    reference's can be split by one threshold (every answer of one at or above every answer of the
    other, as when a method has only the top answer), so the likelihood keeps rising as the
    contrast grows (R's clm warns and gives NaN standard errors). The reference separated from
    every other method makes every contrast infinite."""
    answers = {m: g.to_numpy(float) for m, g in clean.groupby(between, sort=False)[dv]}
    ref = answers[reference]
    out = {}
    for method, values in answers.items():
        if method == reference:
            continue
        if values.min() >= ref.max():
            out[method] = (f"every answer ({_range(values)}) at or above every answer of {reference!r} "
                           f"({_range(ref)}): its log odds against it is infinite")
        elif values.max() <= ref.min():
            out[method] = (f"every answer ({_range(values)}) at or below every answer of {reference!r} "
                           f"({_range(ref)}): its log odds against it is minus infinite")
    return out


def _range(values) -> str:
    low, high = float(np.min(values)), float(np.max(values))
    return f"{low:g}" if low == high else f"{low:g}-{high:g}"


def coefficient_table(terms, others, beta, covariance, clusters, separated) -> pd.DataFrame:
    """The contrasts' table: estimate, se, the test statistic and p (model-based: z, normal;
    clustered by `clusters` groups: t on clusters - 1 df), the 95% interval, the odds ratio. A
    separated method's estimate is its sign times infinity, with no se, test or finite interval."""
    se = np.sqrt(np.diag(covariance))
    statistic = beta / se
    if clusters is None:
        name, p, crit = "z", 2 * stats.norm.sf(np.abs(statistic)), stats.norm.ppf(0.975)
    else:
        name, p, crit = "t", 2 * stats.t.sf(np.abs(statistic), clusters - 1), stats.t.ppf(0.975, clusters - 1)
    out = pd.DataFrame({"term": terms, "estimate": beta, "se": se, name: statistic,
                        **({"df": float(clusters - 1)} if clusters is not None else {}), "p": p,
                        "ci_low": beta - crit * se, "ci_high": beta + crit * se, "odds_ratio": np.exp(beta)})
    for i, method in enumerate(others):
        if method in separated:
            sign = 1.0 if "minus" not in separated[method] else -1.0
            out.loc[i, ["estimate", "ci_low", "ci_high"]] = [sign * np.inf, sign * np.inf if sign < 0 else np.nan,
                                                            sign * np.inf if sign > 0 else np.nan]
            out.loc[i, ["se", name, "p"]] = np.nan
            out.loc[i, "odds_ratio"] = np.inf if sign > 0 else 0.0
    return out


def method_test(beta, covariance, clusters, separated) -> dict:
    """The test that every contrast is zero: with clustered standard errors, the Wald statistic W on
    the clustered covariance as F = W (G - k) / (k (G - 1)) on k and G - k df (G clusters; the
    small-sample form that holds its level with 8-20 participants, where W's chi-square exceeds
    it: see docs/measured/validity.md); model-based, W as chi-square on k df. None where a method
    is separated (the effect is plain but has no finite test) or there are no more clusters than
    contrasts."""
    k = len(beta)
    if separated:
        return {"wald_test": None, "wald_note": "no finite test: " + ", ".join(map(repr, separated)) + " separated from "
                                                "the reference (see separation)"}
    W = float(beta @ np.linalg.solve(covariance, beta))
    if clusters is None:
        return {"wald_test": "chi2", "wald_chi2": W, "wald_df": k, "wald_p": float(stats.chi2.sf(W, k))}
    if clusters <= k:
        return {"wald_test": None, "wald_note": f"{clusters} clusters for {k} contrasts: the clustered covariance "
                                                "cannot test them all"}
    F = W * (clusters - k) / (k * (clusters - 1))
    return {"wald_test": "F", "wald_F": F, "wald_df1": k, "wald_df2": clusters - k,
            "wald_p": float(stats.f.sf(F, k, clusters - k))}


def answers_design(data: pd.DataFrame, dv: str, between: str, grouping: list[str], reference, order, purpose: str):
    """The rows an ordinal model fits (`dv`, `between` and the `grouping` columns, none missing),
    its reference method (default the first of `order`, else the first to appear), the other
    methods and the answer categories; a one-line AnalysisError where there is nothing to fit."""
    columns = [dv, between, *grouping]
    require_columns(data, columns, purpose)
    clean = data[columns].assign(**{dv: numeric_scores(data[dv], dv)}).dropna()
    levels = method_order(clean[between], order)
    reference = levels[0] if reference is None else reference
    if reference not in levels:
        raise AnalysisError(f"no {between} {reference!r} to compare against; there are {', '.join(map(str, levels))}")
    others = [m for m in levels if m != reference]
    categories = np.sort(clean[dv].unique())
    if len(categories) < 2 or not others:
        raise AnalysisError(f"{purpose} needs at least two answer categories and two methods")
    return clean, reference, others, categories


def link_functions(link: str):
    """The link's distribution function F, its density f, and f' and f''."""
    if link == "logit":
        def cdf(v):
            with np.errstate(over="ignore"):  # exp(inf): the limit, 0
                return 1 / (1 + np.exp(-v))

        def pdf(v):
            return cdf(v) * cdf(-v)
        return (cdf, pdf, lambda v: pdf(v) * (cdf(-v) - cdf(v)),
                lambda v: pdf(v) * ((cdf(-v) - cdf(v)) ** 2 - 2 * pdf(v)))
    if link == "probit":
        return stats.norm.cdf, stats.norm.pdf, (lambda v: -v * stats.norm.pdf(v)), (lambda v: (v * v - 1) * stats.norm.pdf(v))
    raise AnalysisError(f"link {link!r}: the analytic standard errors know logit and probit")


def _fit_cells(X, y, weights, J, link):
    """The cumulative-link model's maximum likelihood on distinct cells (rows of X with answer
    category y, each `weights` times): BFGS on (beta, the first threshold, the log increments:
    always ordered) from no effects and the answers' cumulative shares, with the analytic gradient,
    until the mean log likelihood's gradient is below 1e-10 or no longer improves in floating
    point (where R's clm stops too)."""
    from scipy import optimize

    n, k = weights.sum(), X.shape[1]
    share = np.clip(np.cumsum(np.bincount(y, weights, J + 1))[:-1] / n, 1e-6, 1 - 1e-6)
    start_t = stats.logistic.ppf(share) if link == "logit" else stats.norm.ppf(share)
    start_t = np.maximum.accumulate(start_t + np.arange(J) * 1e-6)
    z0 = np.r_[np.zeros(k), start_t[0], np.log(np.maximum(np.diff(start_t), 1e-6))]

    def objective(z):
        beta, increments = z[:k], np.exp(z[k + 1:])
        thresholds = np.cumsum(np.r_[z[k], increments])
        llf, gradient = _loglik(X, y, beta, thresholds, link, weights)
        g_t = gradient[k:]
        tail = np.cumsum(g_t[::-1])[::-1]  # d/dz_m of the thresholds j >= m
        return -llf / n, -np.r_[gradient[:k], tail[0], tail[1:] * increments] / n

    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        found = optimize.minimize(objective, z0, jac=True, method="BFGS", options={"gtol": 1e-10, "maxiter": 5000})
    z = found.x
    thresholds = np.cumsum(np.r_[z[k], np.exp(z[k + 1:])])
    llf, _ = _loglik(X, y, z[:k], thresholds, link, weights)
    return z[:k], thresholds, {"llf": float(llf), "gradient_max": float(np.max(np.abs(objective(z)[1])))}


def _loglik(X, y, beta, thresholds, link, weights):
    """The weighted log likelihood and its gradient in (beta, thresholds)."""
    cdf, pdf, _, _ = link_functions(link)
    J = len(thresholds)
    eta = X @ beta
    upper, lower = y < J, y > 0
    a = np.where(upper, thresholds[np.minimum(y, J - 1)] - eta, 0.0)
    b = np.where(lower, thresholds[np.maximum(y - 1, 0)] - eta, 0.0)
    prob = np.where(upper, cdf(a), 1.0) - np.where(lower, cdf(b), 0.0)
    prob = np.maximum(prob, 1e-300)
    fa, fb = np.where(upper, pdf(a), 0.0) / prob, np.where(lower, pdf(b), 0.0) / prob
    g_beta = -(weights * (fa - fb)) @ X
    g_t = np.bincount(y[upper], (weights * fa)[upper], J) - np.bincount(y[lower] - 1, (weights * fb)[lower], J)
    return float(weights @ np.log(prob)), np.r_[g_beta, g_t]


def _covariance(X: np.ndarray, y: np.ndarray, beta: np.ndarray, thresholds: np.ndarray, link: str,
                groups: np.ndarray | None, weights: np.ndarray | None = None) -> np.ndarray:
    """The covariance of (beta, thresholds) of the cumulative-link model P(y <= j) = F(t_j - x'b)
    at its optimum, from the analytic Hessian of the log likelihood: model-based (its negative
    inverse), or clustered by `groups` (the sandwich H^-1 (sum over groups of s s') H^-1 with the
    small-sample factor G / (G - 1) (N - 1) / (N - P) that statsmodels applies)."""
    cdf, pdf, slope, _ = link_functions(link)
    n, k = X.shape
    J = len(thresholds)
    eta = X @ beta
    upper, lower = y < J, y > 0  # a finite threshold above, below the answer
    a = np.where(upper, thresholds[np.minimum(y, J - 1)] - eta, np.inf)
    b = np.where(lower, thresholds[np.maximum(y - 1, 0)] - eta, -np.inf)
    fa, fb = np.where(upper, pdf(np.where(upper, a, 0)), 0), np.where(lower, pdf(np.where(lower, b, 0)), 0)
    sa, sb = np.where(upper, slope(np.where(upper, a, 0)), 0), np.where(lower, slope(np.where(lower, b, 0)), 0)
    prob = np.where(upper, cdf(np.where(upper, a, 0)), 1) - np.where(lower, cdf(np.where(lower, b, 0)), 0)
    DA, DB = np.zeros((n, k + J)), np.zeros((n, k + J))  # d a / d params, d b / d params
    DA[:, :k], DB[:, :k] = -X, -X
    DA[np.flatnonzero(upper), k + y[upper]] = 1.0
    DB[np.flatnonzero(lower), k + y[lower] - 1] = 1.0
    DA[~upper], DB[~lower] = 0.0, 0.0
    w = np.ones(n) if weights is None else weights  # each row's count of answers
    scores = (fa / prob)[:, None] * DA - (fb / prob)[:, None] * DB  # each answer's gradient
    hessian = (DA.T * (w * sa / prob)) @ DA - (DB.T * (w * sb / prob)) @ DB - (scores.T * w) @ scores
    inverse = np.linalg.inv(-hessian)
    if groups is None:
        return inverse
    G = int(groups.max()) + 1
    per_group = np.column_stack([np.bincount(groups, w * column, G) for column in scores.T])
    total = w.sum()  # the answers, however many rows carry them
    factor = G / (G - 1) * (total - 1) / (total - (k + J))
    return factor * inverse @ (per_group.T @ per_group) @ inverse


def _per_subject(data, dv, within, subject, order=None):
    require_columns(data, (dv, within, subject), "the nonparametric tests")
    means = data.dropna(subset=[dv]).groupby([subject, within], observed=True)[dv].mean().reset_index()
    # A mean of a few answers is a ratio of small integers; floating point leaves noise (3.4 vs
    # 3.4000000000000004) that would break exact ties and zero differences: compared on a grid.
    means[dv] = means[dv].round(TIE_DECIMALS)
    present = set(means[within])
    levels = [m for m in method_order(data[within], order) if m in present]  # the data's order, not the groupby's
    complete = means.groupby(subject)[within].transform("nunique") == len(levels)
    return means[complete], levels, int(means.loc[~complete, subject].nunique())


def friedman_test(data: pd.DataFrame, dv: str = "score", within: str = "method", subject: str = "participant",
                  order=None) -> pd.DataFrame:
    """Friedman's test of the methods on each participant's mean score per method.

    Participants who did not rate every method are left out (counted in the settings). Kendall's
    W is the effect size.
    """
    import pingouin

    means, levels, left_out = _per_subject(data, dv, within, subject, order)
    if len(levels) < 2 or means[subject].nunique() < 2:
        raise AnalysisError("Friedman's test needs at least two methods rated by at least two participants")
    table = pingouin.friedman(data=means, dv=dv, within=within, subject=subject)
    row = table.iloc[0]
    out = pd.DataFrame([{"Q": float(row["Q"]), "df": int(row["ddof1"]), "p": float(row["p_unc"]), "kendall_w": float(row["W"]),
                         "n_participants": int(means[subject].nunique())}])
    out.attrs["settings"] = {"procedure": "Friedman test (chi-square)", "dv": f"mean {dv} per {subject} and {within}",
                             "participants_left_out": left_out, "p_method": "chi-square approximation, tie-corrected",
                             "tie_decimals": TIE_DECIMALS}
    return out


def signed_rank(diff: np.ndarray) -> tuple[float, float, float, str, int]:
    """Wilcoxon's signed-rank test of differences against 0, two-sided, as R's wilcox.test with
    `correct = FALSE`: zeros dropped; exact under 50 differences when none is zero and no
    magnitudes tie, else the tie-corrected normal approximation. Returns (W, p, the matched-pairs
    rank-biserial correlation, how p was computed, the nonzero differences)."""
    nonzero = diff[diff != 0]
    if len(nonzero) == 0:
        return math.nan, 1.0, 0.0, "none: every difference is zero", 0
    exact = len(nonzero) < 50 and len(nonzero) == len(diff) and len(np.unique(np.abs(nonzero))) == len(nonzero)
    test = stats.wilcoxon(nonzero, method="exact" if exact else "approx", correction=False)
    ranks = stats.rankdata(np.abs(nonzero))
    rbc = float((ranks[nonzero > 0].sum() - ranks[nonzero < 0].sum()) / ranks.sum())
    how = "exact" if exact else "normal approximation, no continuity correction"
    return float(test.statistic), float(test.pvalue), rbc, how, len(nonzero)


def wilcoxon_holm(data: pd.DataFrame, dv: str = "score", within: str = "method", subject: str = "participant",
                  reference: str | None = None, order=None) -> pd.DataFrame:
    """Wilcoxon signed-rank tests between methods on each participant's mean score per method,
    Holm-corrected; every pair, or every method against `reference`. Effect size: the matched-pairs
    rank-biserial correlation."""
    from analysis.correction import holm

    means, levels, left_out = _per_subject(data, dv, within, subject, order)
    if len(levels) < 2 or means[subject].nunique() < 2:
        raise AnalysisError("Wilcoxon's tests need at least two methods rated by at least two participants")
    wide = means.pivot(index=subject, columns=within, values=dv)
    if reference is not None and reference not in levels:
        raise AnalysisError(f"no {within} {reference!r} to compare against")
    pairs = ([(reference, m) for m in levels if m != reference] if reference is not None
             else [(a, b) for i, a in enumerate(levels) for b in levels[i + 1 :]])
    rows = []
    for a, b in pairs:
        diff = (wide[a] - wide[b]).to_numpy().round(TIE_DECIMALS)
        stat, p, rbc, how, nonzero = signed_rank(diff)
        rows.append({"A": a, "B": b, "median_diff": float(np.median(diff)), "W": stat, "p_unc": p, "rank_biserial": rbc,
                     "n": len(diff), "n_nonzero": nonzero, "p_method": how})
    out = pd.DataFrame(rows)
    out["p_holm"] = holm(out["p_unc"]) if len(out) else []
    out.attrs["settings"] = {"procedure": "Wilcoxon signed-rank, Holm", "zero_method": "wilcox (zeros dropped)",
                             "p_method": "exact for under 50 differences, none zero and no tied magnitudes (as R), else the "
                                         "tie-corrected normal approximation without continuity correction (per row: "
                                         "p_method)", "tie_decimals": TIE_DECIMALS,
                             "dv": f"mean {dv} per {subject} and {within}", "participants_left_out": left_out}
    return out
