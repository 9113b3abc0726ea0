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

from analysis.data import AnalysisError, method_order, numeric_scores, require_columns

__all__ = ["mixed_model"]  # what `analysis` offers of this module

BOUNDARY = 1e-3  # relative standard deviations below this are tried at zero (lme4's singular fits)


def _design(data, dv, between, participant, item, reference, order=None):
    require_columns(data, (dv, between, participant, item), "the mixed model")
    clean = data[[dv, between, participant, item]].assign(**{dv: numeric_scores(data[dv], dv)}).dropna()
    levels = method_order(clean[between], order)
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
    # as lme4 refuses them: a random intercept needs several levels, and a participant variance
    # cannot be told from the residual one when every participant gave a single rating
    if len(s_levels) < 2 or len(p_levels) < 2:
        raise AnalysisError(f"the mixed model needs at least two {participant}s and two {item}s "
                            f"(there are {len(p_levels)} and {len(s_levels)})")
    if np.ptp(y) == 0:
        raise AnalysisError(f"every {dv} is {y[0]:g}: there is no variance for the mixed model to divide")
    if len(p_levels) == len(clean):
        raise AnalysisError(f"every {participant} gave one rating: their variance cannot be told from the residual")
    return y, X, p_codes, len(p_levels), s_codes, len(s_levels), ["(Intercept)"] + [f"{between}[{m}]" for m in others], reference


class _Profile:
    """The REML criterion as a function of theta = (participant sd, sentence sd) / residual sd.

    With W = [theta_s S, X] (sentence indicators, fixed effects), eliminating the participants'
    diagonal block leaves C = W'W - theta_p^2 ZW' D^-1 ZW + diag(1 for sentences), where ZW sums W's
    rows per participant and D = theta_p^2 n_i + 1. Written as within-participant cross-products
    plus ZW' diag(1 / (n_i D_i)) ZW, it has no cancellation however large theta_p grows; and
    since W scales with theta_s column by column, those cross-products are computed once.
    """

    def __init__(self, y, X, p_codes, n_p, s_codes, n_s):
        self.y, self.X, self.p, self.n_p, self.n_s = y, X, p_codes, n_p, n_s
        self.n, self.k = X.shape
        self.counts = np.bincount(p_codes, minlength=n_p).astype(float)
        S = np.zeros((len(y), n_s))
        S[np.arange(len(y)), s_codes] = 1.0
        self.V = np.column_stack([S, X])  # W with theta_s = 1
        self.ZV, self.Zy = self._per_participant(self.V), self._per_participant(y)
        mean_V, mean_y = self.ZV / self.counts[:, None], self.Zy / self.counts
        Vc, yc = self.V - mean_V[p_codes], y - mean_y[p_codes]  # centred within each participant
        self.G, self.Gy = Vc.T @ Vc, Vc.T @ yc

    def _per_participant(self, M):
        """Z_p' M: sums of M's rows within each participant."""
        if M.ndim == 1:
            return np.bincount(self.p, weights=M, minlength=self.n_p)
        return np.column_stack([np.bincount(self.p, weights=col, minlength=self.n_p) for col in M.T])

    def solve(self, theta):
        tp, ts = np.abs(theta)
        q = self.n_s
        scale = np.r_[np.full(q, ts), np.ones(self.k)]  # W = V * scale
        D = tp**2 * self.counts + 1.0  # the participants' diagonal block of Lambda' Z' Z Lambda + I
        weight = 1.0 / (self.counts * D)
        C = np.outer(scale, scale) * (self.G + (self.ZV.T * weight) @ self.ZV)
        C[np.arange(q), np.arange(q)] += 1.0
        rhs = scale * (self.Gy + self.ZV.T @ (weight * self.Zy))
        chol = np.linalg.cholesky(C)
        b = np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))  # [sentence effects; beta]
        Wb = self.V @ (scale * b)
        u_p = tp * (self.Zy - self._per_participant(Wb)) / D
        r2 = float(((self.y - tp * u_p[self.p] - Wb) ** 2).sum() + (u_p**2).sum() + (b[:q] ** 2).sum())
        logdet = float(np.log(D).sum() + 2 * np.log(np.diag(chol)).sum())
        return b, u_p, C, r2, logdet

    def reml(self, theta):
        try:
            _, _, _, r2, logdet = self.solve(theta)
        except np.linalg.LinAlgError:  # numerically singular far out: not the optimum
            return math.inf
        dof = self.n - self.k
        return logdet + dof * (1 + math.log(2 * math.pi * r2 / dof))


def mixed_model(data: pd.DataFrame, dv: str = "score", between: str = "method", participant: str = "participant",
                item: str = "sentence_id", reference: str | None = None, order=None) -> pd.DataFrame:
    """REML fit of `dv ~ between + (1 | participant) + (1 | item)`.

    Returns the fixed effects (treatment contrasts against `reference`, by default the first
    method of `order`, else the first to appear): estimate, se, z, p, ci_low, ci_high. `.attrs["settings"]` holds
    the variance components (participant, item, residual; exactly 0 at the boundary, with
    `singular` True, as lme4's isSingular), the REML criterion, and the Wald chi-square test that
    every method contrast is zero (chi2, df, p).
    """
    y, X, p_codes, n_p, s_codes, n_s, names, reference = _design(data, dv, between, participant, item, reference, order)
    profile = _Profile(y, X, p_codes, n_p, s_codes, n_s)
    # The criterion depends on theta only through theta^2, so its slope is zero at theta = 0 and a
    # bounded gradient method that reaches the boundary stays there; a derivative-free search over
    # |theta| (lme4 also optimises without derivatives) crosses it freely.
    starts = [(1.0, 0.5), (0.3, 0.1), (2.0, 1.0), (0.05, 0.05)]
    options = {"xatol": 1e-9, "fatol": 1e-11, "maxiter": 4000}
    fits = [optimize.minimize(profile.reml, x0, method="Nelder-Mead", options=options) for x0 in starts]
    best = min(fits, key=lambda f: f.fun)
    theta, criterion = np.abs(best.x), float(best.fun)
    # At a boundary the search stops a hair above zero (the slope there is zero): a variance
    # whose zero is as good is zero, and the fit singular, as lme4 reports it (isSingular)
    for i in np.argsort(theta):
        if theta[i] < BOUNDARY:
            zeroed = theta.copy()
            zeroed[i] = 0.0
            if profile.reml(zeroed) <= criterion + 1e-9:
                theta, criterion = zeroed, min(criterion, profile.reml(zeroed))
    b, _, C, r2, _ = profile.solve(theta)
    sigma2 = r2 / (profile.n - profile.k)
    beta = b[n_s:]
    cov = sigma2 * np.linalg.inv(C)[n_s:, n_s:]  # the fixed effects' block of the inverse
    se = np.sqrt(np.diag(cov))
    t = beta / se
    df = satterthwaite_df(profile, theta, sigma2)
    crit = stats.t.ppf(0.975, df)
    out = pd.DataFrame({"term": names, "estimate": beta, "se": se, "t": t, "df": df, "p": 2 * stats.t.sf(np.abs(t), df),
                        "ci_low": beta - crit * se, "ci_high": beta + crit * se})
    contrasts = beta[1:]
    chi2 = float(contrasts @ np.linalg.solve(cov[1:, 1:], contrasts)) if len(contrasts) else math.nan
    out.attrs["settings"] = {
        "procedure": "linear mixed model, REML", "formula": f"{dv} ~ {between} + (1 | {participant}) + (1 | {item})",
        "reference": reference, "var_participant": float(theta[0] ** 2 * sigma2), "var_item": float(theta[1] ** 2 * sigma2),
        "var_residual": float(sigma2), "reml_criterion": criterion, "converged": bool(best.success),
        "singular": bool((theta == 0).any()),
        "n_obs": profile.n, "n_participants": n_p, "n_items": n_s,
        "wald_chi2": chi2, "wald_df": len(contrasts), "wald_p": float(stats.chi2.sf(chi2, len(contrasts))),
        "inference": "t for each coefficient with Satterthwaite's degrees of freedom (as lmerTest), Wald "
                     "chi-square for the method effect"}
    return out


def _variances_deviance(profile: _Profile, variances) -> float:
    """The REML deviance (-2 log likelihood, not profiled) at (residual, participant, sentence)
    variances."""
    residual, participant, sentence = variances
    if residual <= 0 or participant < 0 or sentence < 0:
        return math.inf
    theta = (math.sqrt(participant / residual), math.sqrt(sentence / residual))
    _, _, _, r2, logdet = profile.solve(theta)
    return logdet + (profile.n - profile.k) * math.log(2 * math.pi * residual) + r2 / residual


def _coefficient_variances(profile: _Profile, variances) -> np.ndarray:
    """The fixed effects' variances (the diagonal of their covariance) at the given variances."""
    residual, participant, sentence = variances
    _, _, C, _, _ = profile.solve((math.sqrt(participant / residual), math.sqrt(sentence / residual)))
    return residual * np.diag(np.linalg.inv(C))[profile.n_s:]


def satterthwaite_df(profile: _Profile, theta, sigma2: float) -> np.ndarray:
    """Each fixed effect's Satterthwaite degrees of freedom, as lmerTest computes them (Kuznetsova
    et al. 2017): 2 Var(b)^2 / (g' A g), g the gradient of Var(b) in the variance parameters and A
    their asymptotic covariance, twice the inverse Hessian of the REML deviance; both by central
    differences. A variance at zero (a singular fit) is held there, as lmerTest does."""
    point = np.array([sigma2, theta[0] ** 2 * sigma2, theta[1] ** 2 * sigma2])
    free = [i for i in range(3) if point[i] > 0]
    steps = {i: 1e-4 * point[i] for i in free}

    def at(shift: dict) -> np.ndarray:
        moved = point.copy()
        for i, h in shift.items():
            moved[i] += h
        return moved

    hessian = np.empty((len(free), len(free)))
    for a, i in enumerate(free):
        for b, j in enumerate(free):
            if b < a:
                hessian[a, b] = hessian[b, a]
                continue
            hi, hj = steps[i], steps[j]
            if i == j:
                f0 = _variances_deviance(profile, point)
                hessian[a, a] = (_variances_deviance(profile, at({i: hi})) - 2 * f0
                                 + _variances_deviance(profile, at({i: -hi}))) / hi ** 2
            else:
                hessian[a, b] = (_variances_deviance(profile, at({i: hi, j: hj}))
                                 - _variances_deviance(profile, at({i: hi, j: -hj}))
                                 - _variances_deviance(profile, at({i: -hi, j: hj}))
                                 + _variances_deviance(profile, at({i: -hi, j: -hj}))) / (4 * hi * hj)
    covariance = 2 * np.linalg.inv(hessian)
    gradient = np.column_stack([(_coefficient_variances(profile, at({i: steps[i]}))
                                 - _coefficient_variances(profile, at({i: -steps[i]}))) / (2 * steps[i]) for i in free])
    variance = _coefficient_variances(profile, point)
    return 2 * variance ** 2 / np.einsum("ki,ij,kj->k", gradient, covariance, gradient)
