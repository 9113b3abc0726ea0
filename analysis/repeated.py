"""The analysis the paper's design calls for: every participant rates every method, so the ratings
are within participants. The paper's one-way ANOVA and Fisher's LSD treat each rating as
independent; here each participant counts once per method (the mean of their ratings of it), the
method effect is tested against the participant x method interaction (a repeated-measures ANOVA),
and pairs of methods are compared on each participant's difference (paired t tests, Holm), each
difference with its 95% confidence interval and an effect size.

Two procedures, each on a table of index scores (one row per rating: `participant`,
`sentence_id`, `method`, `score`): `rm_anova` (F, df, p; Mauchly's test of sphericity; the
Greenhouse-Geisser and Huynh-Feldt corrections as R's `anova.mlm(test = "Spherical")` computes
them; partial and generalised eta squared) and `paired_comparisons`. Participants who did not rate
every method are left out of both (listwise, as R's `aov` with an `Error()` term needs), and the
settings say how many.

>>> import analysis
>>> scores = analysis.index_scores(analysis.simulate_ratings(participants=12, seed=3))
>>> row = rm_anova(scores[scores["index"] == "anthropomorphism"]).iloc[0]
>>> int(row["df1"]), int(row["df2"]), round(float(row["F"]), 3)
(4, 44, 3.427)
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import stats

from analysis.data import AnalysisError, method_order, numeric_scores, require_columns

__all__ = ["paired_comparisons", "participant_means", "rm_anova"]  # what `analysis` offers of this module


def participant_means(scores: pd.DataFrame, dv: str = "score", within: str = "method", subject: str = "participant",
                      order=None) -> tuple[pd.DataFrame, int]:
    """A participant x method table of each participant's mean `dv` per method (rows: the
    participants who rated every method; columns: the methods in order), and how many
    participants were left out for missing a method."""
    require_columns(scores, (dv, within, subject), "the within-participant analysis")
    scores = scores.assign(**{dv: numeric_scores(scores[dv], dv)})
    levels = method_order(scores[within], order)
    if len(levels) < 2:
        raise AnalysisError(f"{within!r} has {len(levels)} level(s); comparing needs at least 2")
    wide = scores.groupby([subject, within], sort=False)[dv].mean().unstack(within).reindex(columns=levels)
    complete = wide.dropna()
    if len(complete) < 2:
        raise AnalysisError(f"{len(complete)} participant(s) rated every method; the within-participant analysis "
                            "needs at least 2")
    return complete, len(wide) - len(complete)


def rm_anova(scores: pd.DataFrame, dv: str = "score", within: str = "method", subject: str = "participant",
             order=None) -> pd.DataFrame:
    """One-way repeated-measures ANOVA on the participants' means per method.

    Columns: F, df1, df2, p (uncorrected), eps_gg, eps_hf (Greenhouse-Geisser, Huynh-Feldt as R's
    `anova.mlm`, capped at 1), p_gg, p_hf, mauchly_w, mauchly_p (R's `mauchly.test`), np2 (partial
    eta squared), ng2 (generalised eta squared, Olejnik & Algina 2003), n (participants), k,
    left_out (participants who missed a method).
    """
    wide, left_out = participant_means(scores, dv, within, subject, order)
    y = wide.to_numpy(float)
    n, k = y.shape
    grand = y.mean()
    ss_method = n * float(((y.mean(axis=0) - grand) ** 2).sum())
    ss_subject = k * float(((y.mean(axis=1) - grand) ** 2).sum())
    ss_error = float(((y - grand) ** 2).sum()) - ss_method - ss_subject
    df1, df2 = k - 1, (k - 1) * (n - 1)
    if ss_error <= 1e-12 * max(ss_method + ss_error, 1e-300):
        F = math.inf if ss_method > 0 else math.nan
    else:
        F = (ss_method / df1) / (ss_error / df2)
    p = _f_sf(F, df1, df2)
    eps_gg, eps_hf, w, w_p = _sphericity(y)
    out = pd.DataFrame([{"F": F, "df1": df1, "df2": df2, "p": p, "eps_gg": eps_gg, "eps_hf": eps_hf,
                         "p_gg": _f_sf(F, df1 * eps_gg, df2 * eps_gg), "p_hf": _f_sf(F, df1 * eps_hf, df2 * eps_hf),
                         "mauchly_w": w, "mauchly_p": w_p,
                         "np2": ss_method / (ss_method + ss_error) if ss_method + ss_error > 0 else math.nan,
                         "ng2": ss_method / (ss_method + ss_subject + ss_error) if ss_method + ss_subject + ss_error > 0
                         else math.nan, "n": n, "k": k, "left_out": left_out}])
    out.attrs["settings"] = {"procedure": "one-way repeated-measures ANOVA on participant x method means", "dv": dv,
                             "within": within, "subject": subject, "participants_left_out": left_out,
                             "corrections": "Greenhouse-Geisser, Huynh-Feldt (R's anova.mlm), Mauchly (R's mauchly.test)"}
    return out


def paired_comparisons(scores: pd.DataFrame, dv: str = "score", within: str = "method", subject: str = "participant",
                       order=None, ci: float = 0.95, bayes_factors: bool = False) -> pd.DataFrame:
    """Every pair of methods compared on each participant's difference of means: a paired t test
    (as R's `t.test(paired = TRUE)`), Holm-corrected over the pairs (`pairwise.t.test(paired =
    TRUE, p.adjust.method = "holm")`), the mean difference A - B with its `ci` interval, and the
    effect size d_z (the mean difference over the differences' standard deviation).
    `bayes_factors`: also each pair's Bayes factor for a difference against none (`bf10`: the JZS
    Bayes factor of the paired t test, Rouder et al. 2009, Cauchy prior of scale 0.707 on the
    effect size: pingouin's `bayesfactor_ttest`, which agrees with JASP).

    `p_tukey`: the Tukey-style alternative, each pair's studentized range against the repeated-
    measures ANOVA's error term (the participant x method interaction; R's `TukeyHSD` of
    `aov(score ~ method + participant)` on the means), which assumes sphericity as the ANOVA does.

    Effect sizes within participants: d_z with its exact interval (`d_z_interval`), and g_av
    (the mean difference over the mean of the two methods' standard deviations, Hedges-corrected;
    Lakens 2013), which is comparable with a between-participants study's g.

    Columns: A, B, diff, se, ci_low, ci_high, t, df, p_unc, p_holm, p_tukey, d_z, d_z_ci_low,
    d_z_ci_high, g_av, significant (and bf10).
    """
    from analysis.correction import holm

    wide, left_out = participant_means(scores, dv, within, subject, order)
    n = len(wide)
    rows = []
    levels = list(wide.columns)
    for i, a in enumerate(levels):
        for b in levels[i + 1:]:
            d = (wide[a] - wide[b]).to_numpy(float)
            mean, sd = float(d.mean()), float(d.std(ddof=1))
            se = sd / math.sqrt(n)
            t = mean / se if se > 0 else (math.copysign(math.inf, mean) if mean else math.nan)
            p = float(2 * stats.t.sf(abs(t), n - 1)) if not math.isnan(t) else math.nan
            half = float(stats.t.ppf(0.5 + ci / 2, n - 1)) * se
            d_z = mean / sd if sd > 0 else math.nan
            low_z, high_z = d_z_interval(d_z, n, ci)
            spread = (float(wide[a].std(ddof=1)) + float(wide[b].std(ddof=1))) / 2
            correction = 1 - 3 / (4 * (n - 1) - 1) if n > 2 else math.nan  # Hedges' small-sample factor
            rows.append({"A": a, "B": b, "diff": mean, "se": se, "ci_low": mean - half, "ci_high": mean + half, "t": t,
                         "df": n - 1, "p_unc": p, "d_z": d_z, "d_z_ci_low": low_z, "d_z_ci_high": high_z,
                         "g_av": correction * mean / spread if spread > 0 else math.nan})
    out = pd.DataFrame(rows)
    valid = out["p_unc"].notna()
    out["p_holm"] = np.nan
    if valid.any():
        out.loc[valid, "p_holm"] = holm(out.loc[valid, "p_unc"])
    y = wide.to_numpy(float)
    k = y.shape[1]
    residual = y - y.mean(axis=1, keepdims=True) - y.mean(axis=0, keepdims=True) + y.mean()
    error = float((residual ** 2).sum()) / ((n - 1) * (k - 1))  # the interaction's mean square
    q = out["diff"].abs() / math.sqrt(error / n) if error > 0 else pd.Series(math.inf, index=out.index)
    out["p_tukey"] = [float(stats.studentized_range.sf(v, k, (n - 1) * (k - 1))) if np.isfinite(v) else 0.0 for v in q]
    out["significant"] = out["p_holm"] < 0.05
    if bayes_factors:
        import pingouin

        out["bf10"] = [float(pingouin.bayesfactor_ttest(t, n, paired=True, r=0.707)) if np.isfinite(t) else np.nan
                       for t in out["t"]]
    out.attrs["settings"] = {"procedure": "paired t tests on participant x method means, Holm", "dv": dv, "ci": ci,
                             "effect_size": "d_z (mean difference / SD of the participants' differences, its interval "
                                            "by the noncentral t); g_av (mean difference / the mean of the two "
                                            "methods' SDs of participant means, Hedges-corrected: Lakens 2013)",
                             "correction": "Holm over every pair of methods of this table (one index: one family)",
                             "participants_left_out": left_out,
                             **({"bayes_factor": "JZS, Cauchy prior r = 0.707 (pingouin.bayesfactor_ttest)"}
                                if bayes_factors else {})}
    return out


def d_z_interval(d_z: float, n: int, ci: float = 0.95) -> tuple[float, float]:
    """The exact interval of d_z from n paired differences: the noncentralities delta with
    P(T <= t | delta) = 1 - alpha/2 and alpha/2, t = d_z sqrt(n) on n - 1 df, over sqrt(n)
    (Cumming & Finch 2001; R: uniroot on pt(t, n - 1, ncp)).

    >>> [round(x, 4) for x in d_z_interval(0.5, 20)]
    [0.0284, 0.96]
    """
    from scipy import optimize

    if not math.isfinite(d_z) or n < 3:
        return math.nan, math.nan
    t, df, tail = d_z * math.sqrt(n), n - 1, (1 - ci) / 2
    step = 1 + math.sqrt(1 + t * t / (2 * df))  # about the noncentral t's spread: brackets stay where it is computable

    def bound(prob):
        def gap(ncp):
            return float(stats.nct.cdf(t, df, ncp)) - prob  # falls as ncp grows
        low, high = t - step, t + step
        while gap(low) < 0:
            low -= step
        while gap(high) > 0:
            high += step
        return optimize.brentq(gap, low, high, xtol=1e-12)
    return bound(1 - tail) / math.sqrt(n), bound(tail) / math.sqrt(n)


def _f_sf(F: float, df1: float, df2: float) -> float:
    if math.isnan(F):
        return math.nan
    return 0.0 if math.isinf(F) else float(stats.f.sf(F, df1, df2))


def _sphericity(y: np.ndarray) -> tuple[float, float, float, float]:
    """(Greenhouse-Geisser epsilon, Huynh-Feldt epsilon, Mauchly's W, its p) of an n x k table, as
    R computes them for an intercept-only multivariate linear model with X = ~1 (`anova.mlm`,
    `mauchly.test`): on the k - 1 orthonormal contrasts of the methods."""
    n, k = y.shape
    p = k - 1
    contrasts = np.linalg.qr(np.column_stack([np.ones(k), np.eye(k)[:, :p]]))[0][:, 1:]  # orthonormal, orthogonal to 1
    residual_df = n - 1
    sscp = np.cov(y @ contrasts, rowvar=False, ddof=1).reshape(p, p) * residual_df
    values = np.linalg.eigvalsh(sscp / residual_df)
    if p == 1:
        return 1.0, 1.0, 1.0, 1.0
    gg = float(values.sum() ** 2 / (p * (values ** 2).sum())) if (values ** 2).sum() > 0 else math.nan
    hf = ((residual_df + 1) * p * gg - 2) / (p * (residual_df - p * gg))
    hf = float(min(hf, 1.0))
    if values.min() <= 0 or residual_df < p:
        return gg, hf, math.nan, math.nan
    w = float(np.prod(values) / values.mean() ** p)
    rho = 1 - (2 * p ** 2 + p + 2) / (6 * p * residual_df)
    # R's mauchly.test has k (the methods), not k - 1, in one term of its second-order correction;
    # kept so the p agrees with R's (the term is tiny: 1e-4 of p here)
    w2 = (p + 2) * (p - 1) * (p - 2) * (2 * p ** 3 + 6 * p ** 2 + 3 * k + 2) / (288 * (residual_df * p * rho) ** 2)
    z = -residual_df * rho * math.log(w)
    f = p * (p + 1) / 2 - 1
    pr1, pr2 = stats.chi2.sf(z, f), stats.chi2.sf(z, f + 4)
    return gg, hf, w, float(pr1 + w2 * (pr2 - pr1))
