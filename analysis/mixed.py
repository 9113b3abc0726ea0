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
from analysis.reml import ProfiledREML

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


class _Profile(ProfiledREML):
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


def mixed_model(data: pd.DataFrame, dv: str = "score", between: str = "method", participant: str = "participant",
                item: str = "sentence_id", reference: str | None = None, order=None, slopes: bool = True) -> pd.DataFrame:
    """REML fit of `dv ~ between + (1 | participant) + (1 | item)`, with random slopes for
    `between` by participant where `slopes` (each method's own participant variance,
    `analysis.mixed_slopes`; left out, and said, where no participant rated a method twice, as a
    method's participant variance cannot then be told from the residual).

    Returns the fixed effects (treatment contrasts against `reference`, by default the first
    method of `order`, else the first to appear): estimate, se, t, df (Satterthwaite's), p,
    ci_low, ci_high. `.attrs["settings"]` holds the variance components (participant, item, each
    method's, residual; exactly 0 at the boundary, with `singular` True, as lme4's isSingular),
    the REML criterion, and the F test of the method effect with Satterthwaite's denominator df
    (lmerTest's `anova`); the Wald chi-square beside it is the large-sample test.
    """
    y, X, p_codes, n_p, s_codes, n_s, names, reference = _design(data, dv, between, participant, item, reference, order)
    levels = [reference] + [n[len(between) + 1:-1] for n in names[1:]]
    m_codes = np.zeros(len(y), int)
    for j in range(1, X.shape[1]):
        m_codes[X[:, j] == 1] = j
    repeated = np.bincount(p_codes * len(levels) + m_codes, minlength=n_p * len(levels)).max() > 1
    slopes_note = ""
    if slopes and not repeated:
        slopes, slopes_note = False, (f"no {participant} rated a {between} twice, so a {between}'s {participant} "
                                      "variance cannot be told from the residual: intercepts only")
    intercepts_theta, criterion, converged, profile = _fit_intercepts(y, X, p_codes, n_p, s_codes, n_s)
    if slopes:
        from analysis.mixed_slopes import SlopesProfile, fit_slopes

        model = SlopesProfile(y, X, p_codes, n_p, s_codes, n_s, m_codes, len(levels))
        start = np.r_[max(intercepts_theta[0], 0.1), np.full(len(levels), 0.3), max(intercepts_theta[1], 0.1)]
        theta, criterion, converged = fit_slopes(model, start)
        b, _, C, r2, _ = model.solve(theta)
        sigma2 = r2 / (model.n - model.k)
        point = sigma2 * np.r_[1.0, theta ** 2]
        inference = Satterthwaite(model.deviance_theta, model.covariance_theta, np.r_[theta, math.sqrt(sigma2)],
                                  across_zero=True)
        variances = {"var_participant": float(point[1]), "var_item": float(point[-1]),
                     "var_methods": {m: float(v) for m, v in zip(levels, point[2:-1])}}
        random = (f"(1 | {participant}) + (0 + {between} || {participant}) + (1 | {item})")
        return _result(data_info=(dv, between, participant, item, reference, names, n_p, n_s, X), b=b, C=C,
                       sigma2=sigma2, theta=theta, inference=inference, variances=variances, random=random,
                       criterion=criterion, converged=converged, slopes=True, slopes_note="")
    theta = intercepts_theta
    b, _, C, r2, _ = profile.solve(theta)
    sigma2 = r2 / (profile.n - profile.k)
    variances = {"var_participant": float(theta[0] ** 2 * sigma2), "var_item": float(theta[1] ** 2 * sigma2)}
    return _result(data_info=(dv, between, participant, item, reference, names, n_p, n_s, X), b=b, C=C,
                   sigma2=sigma2, theta=theta, inference=_satterthwaite(profile, theta, sigma2), variances=variances,
                   random=f"(1 | {participant}) + (1 | {item})", criterion=criterion, converged=converged,
                   slopes=False, slopes_note=slopes_note)


def _fit_intercepts(y, X, p_codes, n_p, s_codes, n_s):
    """The intercept-only model's REML optimum: theta, the criterion, whether it converged, the profile."""
    profile = _Profile(y, X, p_codes, n_p, s_codes, n_s)
    # The criterion depends on theta only through theta^2, so its slope is zero at theta = 0 and a
    # bounded gradient method that reaches the boundary stays there; a derivative-free search over
    # |theta| (lme4 also optimises without derivatives) crosses it freely.
    starts = [(1.0, 0.5), (0.3, 0.1), (2.0, 1.0), (0.05, 0.05)]
    if n_p > 2000:  # at scale the criterion is sharp and a search costs more: one start (bench/bench_analysis.py)
        starts = starts[:1]
    options = {"xatol": 1e-9, "fatol": 1e-11, "maxiter": 4000}
    fits = [optimize.minimize(profile.reml, x0, method="Nelder-Mead", options=options) for x0 in starts]
    best = min(fits, key=lambda f: f.fun)
    theta, criterion = np.abs(best.x), float(best.fun)
    converged = bool(best.success)
    # At a boundary the search stops a hair above zero (the slope there is zero): a variance
    # whose zero is as good is zero, and the fit singular, as lme4 reports it (isSingular)
    for i in np.argsort(theta):
        if theta[i] < BOUNDARY:
            zeroed = theta.copy()
            zeroed[i] = 0.0
            if profile.reml(zeroed) <= criterion + 1e-9:
                theta, criterion = zeroed, min(criterion, profile.reml(zeroed))
    return theta, criterion, converged, profile


def _result(data_info, b, C, sigma2, theta, inference, variances, random, criterion, converged, slopes, slopes_note):
    """The fixed effects' table and the settings, from either model's optimum."""
    dv, between, participant, item, reference, names, n_p, n_s, X = data_info  # the model's terms and design
    beta = b[n_s:]
    cov = sigma2 * np.linalg.inv(C)[n_s:, n_s:]  # the fixed effects' block of the inverse
    se = np.sqrt(np.diag(cov))
    t = beta / se
    df = np.array([inference.df(row) for row in np.eye(len(beta))])
    crit = stats.t.ppf(0.975, df)
    out = pd.DataFrame({"term": names, "estimate": beta, "se": se, "t": t, "df": df, "p": 2 * stats.t.sf(np.abs(t), df),
                        "ci_low": beta - crit * se, "ci_high": beta + crit * se})
    contrasts = beta[1:]
    chi2 = float(contrasts @ np.linalg.solve(cov[1:, 1:], contrasts)) if len(contrasts) else math.nan
    test = inference.f_test(np.c_[np.zeros(len(contrasts)), type3_contrasts(X)], beta) if len(contrasts) else {}
    out.attrs["settings"] = {
        "procedure": "linear mixed model, REML", "formula": f"{dv} ~ {between} + {random}", "slopes": bool(slopes),
        "slopes_note": slopes_note, "reference": reference, **variances,
        "var_residual": float(sigma2), "reml_criterion": criterion, "converged": converged,
        "singular": bool((theta == 0).any()),
        "n_obs": len(X), "n_participants": n_p, "n_items": n_s,
        **{f"f_{key}": value for key, value in test.items()},
        "wald_chi2": chi2, "wald_df": len(contrasts), "wald_p": float(stats.chi2.sf(chi2, len(contrasts))),
        "inference": "t for each coefficient and F for the method effect with Satterthwaite's degrees of freedom "
                     "(as lmerTest's summary and anova); the Wald chi-square is the large-sample test"}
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


def _coefficient_covariance(profile: _Profile, variances) -> np.ndarray:
    """The fixed effects' covariance at the given variances."""
    residual, participant, sentence = variances
    _, _, C, _, _ = profile.solve((math.sqrt(participant / residual), math.sqrt(sentence / residual)))
    return residual * np.linalg.inv(C)[profile.n_s:, profile.n_s:]


def type3_contrasts(X: np.ndarray) -> np.ndarray:
    """The hypothesis matrix lmerTest's type III `anova` tests a factor's treatment contrasts by
    (`show_tests`): the unit upper-triangular (Doolittle) factor of X'X's block of the contrasts,
    the intercept eliminated, so its rows weigh the methods by their ratings (with equal counts, row
    j has 1 at j and -1 / (k - j) after it). Satterthwaite's multi-df denominator df depends on the
    basis of the hypothesis (its eigen-contrasts differ), and so on the methods' order, as in
    lmerTest; F itself is the same in any basis.

    >>> X = np.column_stack([np.ones(8), np.repeat(np.eye(4), 2, axis=0)[:, 1:]])
    >>> type3_contrasts(X).round(3).tolist()
    [[1.0, -0.333, -0.333], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]]
    """
    XtX = X.T @ X
    M = XtX[1:, 1:] - np.outer(XtX[1:, 0], XtX[0, 1:]) / XtX[0, 0]
    k = len(M)
    L = np.zeros((k, k))
    for j in range(k):
        L[j, j:] = M[j, j:] / M[j, j]
        M = M - np.outer(M[:, j], M[j, :]) / M[j, j]
    return L


class Satterthwaite:
    """Satterthwaite's degrees of freedom as lmerTest computes them (Kuznetsova et al. 2017), for
    a model given by its REML deviance and its fixed effects' covariance as functions of the
    variance parameters (`point`: their estimates): A, the parameters' asymptotic covariance, is
    twice the inverse Hessian of the deviance; the covariance's Jacobian in them; both by central
    differences. In variances, one at zero (a singular fit) is held there; `across_zero`: the
    parameters are lmerTest's (theta, sigma), and a theta at zero is differentiated across it."""

    def __init__(self, deviance, covariance, point, across_zero: bool = False):
        self.point = np.asarray(point, float)
        if across_zero:  # parameters a zero is no boundary of (lmerTest's theta): all of them, numDeriv's steps
            free = list(range(len(self.point)))
            steps = {i: 1e-4 * abs(x) if abs(x) > 1e-5 else 1e-4 for i, x in enumerate(self.point)}
        else:  # variances: one at zero is held there
            free = [i for i in range(len(self.point)) if self.point[i] > 0]
            steps = {i: 1e-4 * self.point[i] for i in free}

        def at(shift: dict) -> np.ndarray:
            moved = self.point.copy()
            for i, h in shift.items():
                moved[i] += h
            return moved

        hessian = np.empty((len(free), len(free)))
        f0 = deviance(self.point)
        for a, i in enumerate(free):
            for b, j in enumerate(free):
                if b < a:
                    hessian[a, b] = hessian[b, a]
                    continue
                hi, hj = steps[i], steps[j]
                if i == j:
                    hessian[a, a] = (deviance(at({i: hi})) - 2 * f0 + deviance(at({i: -hi}))) / hi ** 2
                else:
                    hessian[a, b] = (deviance(at({i: hi, j: hj})) - deviance(at({i: hi, j: -hj}))
                                     - deviance(at({i: -hi, j: hj})) + deviance(at({i: -hi, j: -hj}))) / (4 * hi * hj)
        self.A = 2 * np.linalg.inv(hessian)
        self.V = covariance(self.point)
        self.jacobian = np.array([(covariance(at({i: steps[i]})) - covariance(at({i: -steps[i]}))) / (2 * steps[i])
                                  for i in free])

    def df(self, contrast) -> float:
        """The df of the 1-df contrast l' beta: 2 (l'Vl)^2 / (g'Ag), g_j = l' dV/d(par_j) l."""
        l = np.asarray(contrast, float)
        g = np.einsum("a,jab,b->j", l, self.jacobian, l)
        return float(2 * (l @ self.V @ l) ** 2 / (g @ self.A @ g))

    def f_test(self, L, beta) -> dict:
        """The F test that L beta = 0 (lmerTest's `contestMD`): F = (L b)'(L V L')^-1 (L b) / q, its
        denominator df from the q df of the eigen-contrasts of L V L' (`get_Fstat_ddf`: 2E / (E - q)
        with E = sum nu / (nu - 2), or 2 where any nu is 2 or below)."""
        from scipy import stats

        L = np.atleast_2d(np.asarray(L, float))
        values, vectors = np.linalg.eigh(L @ self.V @ L.T)
        keep = values > 1e-8 * max(values.max(), 1e-300)
        contrasts = (vectors[:, keep].T @ L)
        q = int(keep.sum())
        estimate = contrasts @ beta
        F = float(np.sum(estimate ** 2 / values[keep]) / q)
        nu = np.array([self.df(c) for c in contrasts])
        if q == 1:
            ddf = float(nu[0])
        elif np.all(np.abs(np.diff(nu)) < 1e-8):
            ddf = float(nu.mean())
        elif np.any(nu <= 2):
            ddf = 2.0
        else:
            E = float(np.sum(nu / (nu - 2)))
            ddf = 2 * E / (E - q)
        return {"F": F, "df1": q, "df2": ddf, "p": float(stats.f.sf(F, q, ddf))}


def satterthwaite_df(profile: _Profile, theta, sigma2: float) -> np.ndarray:
    """Each fixed effect's Satterthwaite degrees of freedom in the intercept-only model."""
    method = _satterthwaite(profile, theta, sigma2)
    return np.array([method.df(row) for row in np.eye(profile.k)])


def _satterthwaite(profile: _Profile, theta, sigma2: float) -> Satterthwaite:
    point = np.array([sigma2, theta[0] ** 2 * sigma2, theta[1] ** 2 * sigma2])
    return Satterthwaite(lambda v: _variances_deviance(profile, v), lambda v: _coefficient_covariance(profile, v), point)
