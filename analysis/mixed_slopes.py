"""The linear mixed model with random slopes for method by participant: besides each
participant's and each sentence's intercept, each participant's own deviation for each method,
with a variance per method,

    score ~ method + (1 | participant) + (0 + method_1 | participant) + ... + (1 | sentence)

(lme4's uncorrelated slopes, `||`, written with one indicator per method, as lme4 needs for a
factor). A method whose ratings spread more across participants than another's gets its own
variance, where the intercept-only model would pool them and test the method effect against too
small an error (17% false positives under no effect with one method eight times as variable,
docs/measured/validity.md). A variance the data do not support is estimated at zero (a singular
fit, said).

Fitted with the profiled REML criterion of lme4 (Bates et al. 2015), as `analysis.mixed` fits
the intercept-only model: every rating belongs to one participant, so each participant's block
of the random-effects system (their intercept and their methods' deviations) is eliminated on its
own, leaving a small dense system of the sentences and the fixed effects. Tests check it against
R's lme4 and lmerTest.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from analysis.reml import ProfiledREML

__all__: list[str] = []  # `analysis.mixed_model(slopes=True)` uses it

BOUNDARY = 1e-4  # a relative standard deviation below this is tried at zero (lme4's isSingular tolerance)


class SlopesProfile(ProfiledREML):
    """The REML criterion as a function of theta = (participant sd, each method's sd, sentence sd)
    / residual sd. Per participant i, with Z_i its rows' [1, method indicators] and Lambda =
    diag(theta_participant, theta_methods): A_i = Lambda Z_i'Z_i Lambda + I is eliminated from the
    system, leaving C = W'W + diag(1 for the sentences) - sum_i B_i' A_i^-1 B_i with W = [theta_s S, X]
    and B_i = Lambda Z_i'W_i; Z_i'Z_i and Z_i'W_i come from each participant's sums per method,
    computed once."""

    def __init__(self, y, X, p_codes, n_p, s_codes, n_s, m_codes, n_m):
        self.y, self.X, self.p, self.m, self.n_p, self.n_s, self.q = y, X, p_codes, m_codes, n_p, n_s, n_m
        self.n, self.k = X.shape
        S = np.zeros((len(y), n_s))
        S[np.arange(len(y)), s_codes] = 1.0
        V = np.column_stack([S, X, y])  # W with theta_s = 1, and y last
        cell = p_codes * n_m + m_codes
        self.counts = np.bincount(cell, minlength=n_p * n_m).reshape(n_p, n_m).astype(float)
        sums = np.column_stack([np.bincount(cell, col, n_p * n_m) for col in V.T])
        self.cells = sums.reshape(n_p, n_m, -1)  # each participant's sums of [V, y] per method
        self.totals = self.cells.sum(axis=1)  # and over their methods
        self.VV = V.T @ V  # [V, y]'[V, y]

    def solve(self, theta):
        """(the sentence effects and beta, the participants' effects, C, the penalised residual
        sum of squares, log det of the random effects' system) at theta."""
        theta = np.abs(np.asarray(theta, float))
        ts, q, c = theta[-1], self.n_s, self.n_s + self.k
        scale = np.r_[np.full(q, ts), np.ones(self.k)]  # W = V * scale
        lam_p, lam_m = theta[0], theta[1:1 + self.q]
        # each participant's A = Lambda Z'Z Lambda + I is an arrowhead (their intercept's row and
        # column, the methods' diagonal): solved by its Schur complement on the intercept
        n = self.counts
        d = 1 + lam_m ** 2 * n  # the methods' diagonal
        e = lam_p * lam_m * n  # the intercept's row
        schur = 1 + lam_p ** 2 * n.sum(axis=1) - (e ** 2 / d).sum(axis=1)
        if np.any(schur <= 0):
            raise np.linalg.LinAlgError("not positive definite")
        # With R_i = Lambda Z_i'[V, y] (the intercept's row lam_p T_i, the methods' lam_m S_im), each
        # participant's part of the system, R_i' A_i^-1 R_i, is written with one pass over the
        # participants' per-method sums: sum_m (lam_m^2 / d_m) S_im S_im' - g_i f_i', with
        # g_i = sum_m (lam_m e_m / d_m) S_im and f_i = (lam_p T_i - g_i) / schur_i, plus lam_p T_i f_i'
        flat = self.cells.reshape(-1, c + 1)
        weights = (lam_m ** 2 / d).reshape(-1)
        g = np.einsum("pm,pmc->pc", lam_m * e / d, self.cells)
        f = (lam_p * self.totals - g) / schur[:, None]
        reduced = self.VV - lam_p * self.totals.T @ f - (flat.T * weights) @ flat + g.T @ f
        C = np.outer(scale, scale) * reduced[:c, :c]
        C[np.arange(q), np.arange(q)] += 1.0
        rhs = scale * reduced[:c, c]
        chol = np.linalg.cholesky(C)
        b = np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))  # [sentence effects; beta]
        x = np.r_[-(scale * b), 1.0]  # each participant's effects: A_i^-1 R_i x
        f_x = f @ x
        u = np.column_stack([f_x, (lam_m * (self.cells @ x) - e * f_x[:, None]) / d])
        # the penalised least squares' minimum, y'y - x'M'y, from the sums: no pass over the ratings
        r2 = float(self.VV[c, c] - lam_p * u[:, 0] @ self.totals[:, c] - np.sum(u[:, 1:] * lam_m * self.cells[:, :, c])
                   - b @ (scale * self.VV[:c, c]))
        logdet = float(np.log(d).sum() + np.log(schur).sum() + 2 * np.log(np.diag(chol)).sum())
        return b, u, C, max(r2, 0.0), logdet

    def deviance_theta(self, varpar) -> float:
        """The REML deviance at lmerTest's variance parameters (theta, sigma): smooth and even in
        each theta, so a theta at zero is differentiated across it, as lmerTest does."""
        sigma = varpar[-1]
        if sigma <= 0:
            return math.inf
        _, _, _, r2, logdet = self.solve(varpar[:-1])
        return logdet + (self.n - self.k) * math.log(2 * math.pi * sigma ** 2) + r2 / sigma ** 2

    def covariance_theta(self, varpar) -> np.ndarray:
        """The fixed effects' covariance at (theta, sigma)."""
        _, _, C, _, _ = self.solve(varpar[:-1])
        return varpar[-1] ** 2 * np.linalg.inv(C)[self.n_s:, self.n_s:]

    def deviance(self, variances) -> float:
        """The REML deviance (-2 log likelihood, not profiled) at (residual, participant, each
        method's, sentence) variances."""
        residual, rest = variances[0], np.asarray(variances[1:])
        if residual <= 0 or np.any(rest < 0):
            return math.inf
        _, _, _, r2, logdet = self.solve(np.sqrt(rest / residual))
        return logdet + (self.n - self.k) * math.log(2 * math.pi * residual) + r2 / residual

    def coefficient_covariance(self, variances) -> np.ndarray:
        """The fixed effects' covariance at the given variances."""
        residual, rest = variances[0], np.asarray(variances[1:])
        _, _, C, _, _ = self.solve(np.sqrt(rest / residual))
        return residual * np.linalg.inv(C)[self.n_s:, self.n_s:]


def fit_slopes(profile: SlopesProfile, start: np.ndarray):
    """The REML optimum from `start` (the intercept-only model's theta, the methods' at 0.3): L-BFGS-B
    bounded at 0, then a derivative-free polish over |theta| (the criterion is even in each theta,
    so it crosses zero freely where the bounded search stalls near a boundary; its budget generous
    at a study's size, bounded at scale, where a criterion costs more); each relative sd below
    BOUNDARY tried at zero and kept there where that is as good (a singular fit, as lme4 reports
    it). Returns theta, the criterion, and whether the optimizer converged."""
    result = optimize.minimize(profile.reml, np.asarray(start, float), method="L-BFGS-B",
                               bounds=[(0.0, None)] * len(start), options={"ftol": 1e-13, "gtol": 1e-9, "maxiter": 2000})
    budget = 600 if profile.n_p <= 2000 else 15
    polished = optimize.minimize(profile.reml, result.x, method="Nelder-Mead",
                                 options={"xatol": 1e-8, "fatol": 1e-10, "maxiter": budget * len(start)})
    if polished.fun < result.fun:
        result = polished
    theta, criterion = np.abs(result.x), float(result.fun)
    for i in np.argsort(theta):
        if theta[i] < BOUNDARY:
            zeroed = theta.copy()
            zeroed[i] = 0.0
            value = profile.reml(zeroed)
            if value <= criterion + 1e-9:
                theta, criterion = zeroed, min(criterion, value)
    return theta, criterion, bool(result.success)
