"""The paper's tests: one-way between-groups ANOVA and Fisher's least significant difference,
plus effect sizes with confidence intervals."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
from scipy import optimize, stats

from analysis.data import AnalysisError, method_order, numeric_scores, require_columns

__all__ = [  # what `analysis` offers of this module
    "anova_oneway", "eta_squared_ci", "fisher_lsd", "pairwise_effect_sizes"]


def _groups(data: pd.DataFrame, dv: str, between: str, order=None):
    require_columns(data, (dv, between), "the comparison of groups")
    clean = data[[dv, between]].assign(**{dv: numeric_scores(data[dv], dv)}).dropna()
    order = method_order(clean[between], order)
    if len(order) < 2:
        raise AnalysisError(f"{between!r} has {len(order)} level(s); comparing needs at least 2")
    groups = {level: clean.loc[clean[between] == level, dv].to_numpy(float) for level in order}
    df_error = len(clean) - len(order)
    if df_error < 1:
        raise AnalysisError(f"{len(clean)} values in {len(order)} groups leave no error degrees of freedom")
    return clean, groups, df_error


def anova_oneway(data: pd.DataFrame, dv: str = "score", between: str = "method", ci: float = 0.90,
                 order=None) -> pd.DataFrame:
    """One-way between-groups ANOVA: F, df1, df2, p, eta squared (with a confidence interval),
    and the pooled error mean square that Fisher's LSD uses.

    The eta-squared interval inverts the noncentral F distribution (Steiger 2004); 90% is the
    customary level, matching a 5% F test.

    >>> import pandas as pd
    >>> d = pd.DataFrame({"method": list("aaabbbccc"), "score": [1, 2, 3, 2, 3, 4, 5, 6, 7]})
    >>> r = anova_oneway(d).iloc[0]
    >>> float(r["F"]), int(r["df1"]), int(r["df2"]), round(float(r["eta2"]), 3)
    (13.0, 2, 6, 0.812)
    """
    clean, groups, df_error = _groups(data, dv, between, order)
    grand = clean[dv].mean()
    ss_between = sum(len(g) * (g.mean() - grand) ** 2 for g in groups.values())
    ss_within = sum(float(((g - g.mean()) ** 2).sum()) for g in groups.values())
    df1 = len(groups) - 1
    mse = ss_within / df_error
    total = ss_between + ss_within
    if ss_within <= 1e-12 * total or total == 0:  # every group constant (up to rounding): F is
        # infinite when the means differ, undefined when they do not
        F = math.inf if ss_between > 0 else math.nan
        p = 0.0 if ss_between > 0 else math.nan
    else:
        F = (ss_between / df1) / mse
        p = float(stats.f.sf(F, df1, df_error))
    eta2 = ss_between / total if total > 0 else math.nan
    low, high = eta_squared_ci(F, df1, df_error, ci)
    out = pd.DataFrame([{"dv": dv, "F": F, "df1": df1, "df2": df_error, "p": p, "eta2": eta2, "eta2_ci_low": low,
                         "eta2_ci_high": high, "mse": mse, "n": len(clean), "k": len(groups)}])
    out.attrs["settings"] = {"procedure": "one-way between-groups ANOVA", "dv": dv, "between": between,
                             "eta2_ci": ci, "eta2_ci_method": "noncentral F inversion"}
    return out


def eta_squared_ci(F: float, df1: int, df2: int, ci: float = 0.90) -> tuple[float, float]:
    """Confidence interval for eta squared from F by inverting the noncentral F's noncentrality."""
    if not math.isfinite(F):
        return (math.nan, math.nan) if math.isnan(F) else (1.0, 1.0)
    if not math.isfinite(_ncf_cdf(F, df1, df2, 2 * F * df1)):  # beyond the distribution's numerics
        return (1.0, 1.0)
    tail = (1 - ci) / 2

    def noncentrality(prob):  # lambda with P(F' <= F | lambda) = prob; 0 if even lambda = 0 is below
        if stats.f.cdf(F, df1, df2) < prob:
            return 0.0
        upper = max(10.0, 2 * F * df1)
        while _ncf_cdf(F, df1, df2, upper) > prob:
            upper *= 2
        return optimize.brentq(lambda lam: _ncf_cdf(F, df1, df2, lam) - prob, 0.0, upper)

    n = df1 + df2 + 1
    return tuple(lam / (lam + n) for lam in (noncentrality(1 - tail), noncentrality(tail)))


_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(96)


def _ncf_cdf(F: float, df1: float, df2: float, lam: float) -> float:
    """P(F' <= F) for the noncentral F. scipy's series returns NaN at a few points of large F and
    df (F = 1170 on 4 and 99,995 df, a study of 10,000 participants): there, the same probability
    as the noncentral chi-square's averaged over the denominator's chi-square (Gauss-Legendre over
    its quantiles, which agrees with the series to 1e-6 where both are defined)."""
    value = float(stats.ncf.cdf(F, df1, df2, lam))
    if math.isfinite(value):
        return value
    quantiles = stats.chi2.ppf((_NODES + 1) / 2, df2)
    return float(np.sum(_WEIGHTS * stats.ncx2.cdf(F * df1 * quantiles / df2, df1, lam)) / 2)


def fisher_lsd(data: pd.DataFrame, dv: str = "score", between: str = "method", alpha: float = 0.05,
               order=None) -> pd.DataFrame:
    """Fisher's least significant difference: every pair of groups compared with the ANOVA's
    pooled mean square error and error degrees of freedom (R's `pairwise.t.test(pool.sd = TRUE,
    p.adjust.method = "none")`), not with a separate t-test per pair.

    Columns: A, B, mean_A, mean_B, diff (A - B), se = sqrt(MSE (1/n_A + 1/n_B)), t, df, p,
    lsd (the smallest significant difference for that pair), significant. The settings, the MSE,
    the critical t and (for equal group sizes) the single LSD value are in `.attrs["settings"]`.

    >>> import pandas as pd
    >>> d = pd.DataFrame({"method": list("aaabbbccc"), "score": [1, 2, 3, 2, 3, 4, 5, 6, 7]})
    >>> r = fisher_lsd(d)
    >>> r[["A", "B", "diff"]].values.tolist()
    [['a', 'b', -1.0], ['a', 'c', -4.0], ['b', 'c', -3.0]]
    >>> round(float(r.attrs["settings"]["lsd"]), 3)
    1.998
    """
    if not 0 < alpha < 1:
        raise AnalysisError(f"alpha must lie between 0 and 1, not {alpha}")
    clean, groups, df_error = _groups(data, dv, between, order)
    ss_within = sum(float(((g - g.mean()) ** 2).sum()) for g in groups.values())
    mse = ss_within / df_error
    t_crit = float(stats.t.ppf(1 - alpha / 2, df_error))
    rows = []
    for a, b in itertools.combinations(groups, 2):
        ga, gb = groups[a], groups[b]
        diff = ga.mean() - gb.mean()
        se = math.sqrt(mse * (1 / len(ga) + 1 / len(gb)))
        t = diff / se if se > 0 else (math.copysign(math.inf, diff) if diff else math.nan)
        p = float(2 * stats.t.sf(abs(t), df_error)) if not math.isnan(t) else math.nan
        rows.append({"A": a, "B": b, "mean_A": ga.mean(), "mean_B": gb.mean(), "n_A": len(ga), "n_B": len(gb),
                     "diff": diff, "se": se, "t": t, "df": df_error, "p": p, "lsd": t_crit * se,
                     "significant": bool(p < alpha) if not math.isnan(p) else False})
    out = pd.DataFrame(rows)
    sizes = {len(g) for g in groups.values()}
    out.attrs["settings"] = {"procedure": "Fisher's LSD", "dv": dv, "between": between, "alpha": alpha,
                             "mse": mse, "df_error": df_error, "t_crit": t_crit,
                             "lsd": t_crit * math.sqrt(2 * mse / sizes.pop()) if len(sizes) == 1 else None}
    return out


def pairwise_effect_sizes(data: pd.DataFrame, dv: str = "score", between: str = "method", reference: str | None = None,
                          ci: float = 0.95, order=None) -> pd.DataFrame:
    """Hedges' g for every pair (or every group against `reference`), with a confidence interval
    from g's standard error (pingouin's `compute_esci`)."""
    import pingouin

    _, groups, _ = _groups(data, dv, between, order)
    if reference is not None and reference not in groups:
        raise AnalysisError(f"no group {reference!r} in {between!r}; it has {', '.join(map(str, groups))}")
    pairs = ([(reference, other) for other in groups if other != reference] if reference is not None
             else list(itertools.combinations(groups, 2)))
    rows = []
    for a, b in pairs:
        ga, gb = groups[a], groups[b]
        both = np.r_[ga, gb]
        spread = ((ga - ga.mean()) ** 2).sum() + ((gb - gb.mean()) ** 2).sum()
        if len(ga) < 2 or len(gb) < 2 or spread <= 1e-20 * len(both) * np.mean(both**2):  # no spread within
            # the groups (up to rounding): g is undefined
            g, low, high = math.nan, math.nan, math.nan
        else:
            g = float(pingouin.compute_effsize(ga, gb, eftype="hedges"))
            low, high = pingouin.compute_esci(stat=g, nx=len(ga), ny=len(gb), eftype="hedges", confidence=ci, decimals=6)
        rows.append({"A": a, "B": b, "hedges_g": g, "ci_low": float(low), "ci_high": float(high)})
    out = pd.DataFrame(rows)
    out.attrs["settings"] = {"procedure": "Hedges' g", "dv": dv, "between": between, "ci": ci,
                             "ci_method": "normal approximation of g's standard error (pingouin)"}
    return out
