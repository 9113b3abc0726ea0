"""A linear mixed model for ratings: fixed method effects, random intercepts for participants and
for sentences (crossed: every participant rates several sentences, every sentence is rated by many
participants), fitted by REML.

Ratings from one participant are not independent, and some sentences are easier to gesture to
than others; the ANOVA of the paper ignores both. statsmodels' `MixedLM` fits crossed random
intercepts only as variance components of one all-embracing group, whose cost grows with the cube
of the participant count (25 s for 500 participants here). This module fits the same model with
the profiled REML criterion of lme4 (Bates et al. 2015) written for this design: every rating
belongs to one participant, so the participants' block of the random-effects system is diagonal
and can be eliminated exactly, leaving a small dense system of sentences and fixed effects.
Tests check it against statsmodels and against R's lme4.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import optimize, stats

from analysis.data import AnalysisError, method_order


def _design(data, dv, between, participant, item, reference):
    for column in (dv, between, participant, item):
        if column not in data.columns:
            raise AnalysisError(f"no column {column!r} for the mixed model")
    clean = data[[dv, between, participant, item]].dropna()
    levels = method_order(clean[between])
    if reference is None:
        reference = levels[0]
    if reference not in levels:
        raise AnalysisError(f"no {between} {reference!r} to compare against; there are {', '.join(map(str, levels))}")
    others = [m for m in levels if m != reference]
    y = clean[dv].to_numpy(float)
    X = np.column_stack([np.ones(len(clean))] + [(clean[between] == m).to_numpy(float) for m in others])
    p_codes, p_levels = pd.factorize(clean[participant], sort=True)
    s_codes, s_levels = pd.factorize(clean[item], sort=True)
    if len(clean) <= X.shape[1]:
        raise AnalysisError(f"{len(clean)} ratings are too few for {X.shape[1]} fixed effects")
    return y, X, p_codes, len(p_levels), s_codes, len(s_levels), ["(Intercept)"] + [f"{between}[{m}]" for m in others], reference


class _Profile:
    """The REML criterion as a function of theta = (participant sd, sentence sd) / residual sd."""

    def __init__(self, y, X, p_codes, n_p, s_codes, n_s):
        self.y, self.X, self.p, self.n_p, self.s, self.n_s = y, X, p_codes, n_p, s_codes, n_s
        self.n, self.k = X.shape
        self.counts = np.bincount(p_codes, minlength=n_p).astype(float)
        self.S = np.zeros((len(y), n_s))
        self.S[np.arange(len(y)), s_codes] = 1.0

    def _per_participant(self, M):
        """Z_p' M: sums of M's rows within each participant."""
        if M.ndim == 1:
            return np.bincount(self.p, weights=M, minlength=self.n_p)
        return np.column_stack([np.bincount(self.p, weights=col, minlength=self.n_p) for col in M.T])

    def solve(self, theta):
        tp, ts = theta
        W = np.column_stack([ts * self.S, self.X])  # sentence effects (scaled) and fixed effects
        q = self.n_s
        D = tp**2 * self.counts + 1.0  # the participants' diagonal block of Lambda' Z' Z Lambda + I
        ZW, Zy = self._per_participant(W), self._per_participant(self.y)
        C = W.T @ W - tp**2 * (ZW.T / D) @ ZW
        C[np.arange(q), np.arange(q)] += 1.0
        rhs = W.T @ self.y - tp**2 * ZW.T @ (Zy / D)
        chol = np.linalg.cholesky(C)
        b = np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))  # [sentence effects; beta]
        u_p = tp * (Zy - ZW @ b) / D
        fitted = tp * u_p[self.p] + W @ b
        r2 = float(((self.y - fitted) ** 2).sum() + (u_p**2).sum() + (b[:q] ** 2).sum())
        logdet = float(np.log(D).sum() + 2 * np.log(np.diag(chol)).sum())
        return b, u_p, C, r2, logdet

    def reml(self, theta):
        _, _, _, r2, logdet = self.solve(theta)
        dof = self.n - self.k
        return logdet + dof * (1 + math.log(2 * math.pi * r2 / dof))


def mixed_model(data: pd.DataFrame, dv: str = "score", between: str = "method", participant: str = "participant",
                item: str = "sentence_id", reference: str | None = None) -> pd.DataFrame:
    """REML fit of `dv ~ between + (1 | participant) + (1 | item)`.

    Returns the fixed effects (treatment contrasts against `reference`, by default the first
    method in the paper's order): estimate, se, z, p, ci_low, ci_high. `.attrs["settings"]` holds
    the variance components (participant, item, residual), the REML criterion, and the Wald
    chi-square test that every method contrast is zero (chi2, df, p).
    """
    y, X, p_codes, n_p, s_codes, n_s, names, reference = _design(data, dv, between, participant, item, reference)
    profile = _Profile(y, X, p_codes, n_p, s_codes, n_s)
    starts = [(1.0, 0.5), (0.3, 0.1), (2.0, 1.0)]
    fits = [optimize.minimize(profile.reml, x0, method="L-BFGS-B", bounds=[(0, None), (0, None)]) for x0 in starts]
    best = min(fits, key=lambda f: f.fun)
    theta = best.x
    b, _, C, r2, _ = profile.solve(theta)
    sigma2 = r2 / (profile.n - profile.k)
    beta = b[n_s:]
    cov = sigma2 * np.linalg.inv(C)[n_s:, n_s:]  # the fixed effects' block of the inverse
    se = np.sqrt(np.diag(cov))
    z = beta / se
    crit = stats.norm.ppf(0.975)
    out = pd.DataFrame({"term": names, "estimate": beta, "se": se, "z": z, "p": 2 * stats.norm.sf(np.abs(z)),
                        "ci_low": beta - crit * se, "ci_high": beta + crit * se})
    contrasts = beta[1:]
    chi2 = float(contrasts @ np.linalg.solve(cov[1:, 1:], contrasts)) if len(contrasts) else math.nan
    out.attrs["settings"] = {
        "procedure": "linear mixed model, REML", "formula": f"{dv} ~ {between} + (1 | {participant}) + (1 | {item})",
        "reference": reference, "var_participant": float(theta[0] ** 2 * sigma2), "var_item": float(theta[1] ** 2 * sigma2),
        "var_residual": float(sigma2), "reml_criterion": float(best.fun), "converged": bool(best.success),
        "n_obs": profile.n, "n_participants": n_p, "n_items": n_s,
        "wald_chi2": chi2, "wald_df": len(contrasts), "wald_p": float(stats.chi2.sf(chi2, len(contrasts))),
        "inference": "Wald z for each contrast, Wald chi-square for the method effect"}
    return out
