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

__all__: list[str] = []  # `analysis.mixed_model(slopes=True)` uses it

BOUNDARY = 1e-4  # a relative standard deviation below this is tried at zero (lme4's isSingular tolerance)


class SlopesProfile:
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
        self.V = np.column_stack([S, X])  # W with theta_s = 1
        cell = p_codes * n_m + m_codes
        self.counts = np.bincount(cell, minlength=n_p * n_m).reshape(n_p, n_m).astype(float)
        sums = np.column_stack([np.bincount(cell, col, n_p * n_m) for col in self.V.T])
        self.cell_V = sums.reshape(n_p, n_m, -1)  # each participant's sum of V's rows per method
        self.cell_y = np.bincount(cell, y, n_p * n_m).reshape(n_p, n_m)
        self.VV, self.Vy = self.V.T @ self.V, self.V.T @ y

    def _per_participant(self, theta):
        """Each participant's Lambda Z_i'Z_i Lambda + I, Lambda Z_i'V_i (V's columns unscaled), Lambda Z_i'y_i."""
        lam = np.r_[theta[0], theta[1:1 + self.q]]
        n = self.counts
        ZZ = np.zeros((self.n_p, self.q + 1, self.q + 1))
        ZZ[:, 0, 0] = n.sum(axis=1)
        ZZ[:, 0, 1:] = ZZ[:, 1:, 0] = n
        ZZ[:, np.arange(1, self.q + 1), np.arange(1, self.q + 1)] = n
        A = lam[:, None] * ZZ * lam[None, :] + np.eye(self.q + 1)
        ZV = np.concatenate([self.cell_V.sum(axis=1, keepdims=True), self.cell_V], axis=1) * lam[None, :, None]
        Zy = np.concatenate([self.cell_y.sum(axis=1, keepdims=True), self.cell_y], axis=1) * lam[None, :]
        return A, ZV, Zy

    def solve(self, theta):
        theta = np.abs(np.asarray(theta, float))
        ts, q = theta[-1], self.n_s
        scale = np.r_[np.full(q, ts), np.ones(self.k)]  # W = V * scale
        A, ZV, Zy = self._per_participant(theta)
        chol_A = np.linalg.cholesky(A)
        solved = np.linalg.solve(A, np.concatenate([ZV, Zy[:, :, None]], axis=2))  # A_i^-1 [Lambda Z_i'V_i, Lambda Z_i'y_i]
        C = np.einsum("pja,pjb->ab", ZV, solved[:, :, :-1])
        C = np.outer(scale, scale) * (self.VV - C)
        C[np.arange(q), np.arange(q)] += 1.0
        rhs = scale * (self.Vy - np.einsum("pja,pj->a", ZV, solved[:, :, -1]))
        chol = np.linalg.cholesky(C)
        b = np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))  # [sentence effects; beta]
        u = solved[:, :, -1] - np.einsum("pja,a->pj", solved[:, :, :-1], scale * b)  # each participant's effects
        lam = np.r_[theta[0], theta[1:1 + self.q]]
        random = lam[0] * u[self.p, 0] + lam[1:][self.m] * u[self.p, 1 + self.m]
        r2 = float(((self.y - random - self.V @ (scale * b)) ** 2).sum() + (u ** 2).sum() + (b[:q] ** 2).sum())
        logdet = float(2 * np.log(np.diagonal(chol_A, axis1=1, axis2=2)).sum() + 2 * np.log(np.diag(chol)).sum())
        return b, u, C, r2, logdet

    def reml(self, theta):
        try:
            _, _, _, r2, logdet = self.solve(theta)
        except np.linalg.LinAlgError:  # numerically singular far out: not the optimum
            return math.inf
        dof = self.n - self.k
        return logdet + dof * (1 + math.log(2 * math.pi * r2 / dof))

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
    """The REML optimum in theta (bounded at 0, L-BFGS-B on the profiled criterion), each relative
    sd below BOUNDARY tried at zero and kept there where that is as good (a singular fit, as lme4
    reports it); returns theta, the criterion, and whether the optimizer converged."""
    result = optimize.minimize(profile.reml, np.asarray(start, float), method="L-BFGS-B",
                               bounds=[(0.0, None)] * len(start), options={"ftol": 1e-13, "gtol": 1e-9, "maxiter": 2000})
    theta, criterion = np.abs(result.x), float(result.fun)
    for i in np.argsort(theta):
        if theta[i] < BOUNDARY:
            zeroed = theta.copy()
            zeroed[i] = 0.0
            value = profile.reml(zeroed)
            if value <= criterion + 1e-9:
                theta, criterion = zeroed, min(criterion, value)
    return theta, criterion, bool(result.success)
