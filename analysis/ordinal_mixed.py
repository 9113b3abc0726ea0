"""A cumulative-link mixed model of the item answers: ordered categories as the ordinal model, with
random intercepts for participants and for sentences (crossed), fitted as R's `ordinal::clmm`
fits it, by the Laplace approximation of the marginal likelihood.

    logit P(answer <= j) = t_j - x'b - s_p u_participant - s_s u_sentence,   u ~ N(0, 1)

The clustered-SE ordinal model corrects the standard errors for participants but keeps
population-averaged coefficients; this one models the participants' and sentences' leniency, so
its coefficients are log odds for one participant and sentence (larger in magnitude than the
averaged ones when the variances are large).

For given parameters the random effects' mode solves a Newton iteration on
f(u) = -sum log P(answer | u) + |u|^2 / 2, and the Laplace negative log likelihood is
f(u*) + log det(D) / 2 with D = I + L Z'WZ L the Hessian of f (as clmm: `getNLA`). Every rating
belongs to one participant, so D's participants' block is diagonal and is eliminated exactly
(a Schur complement onto the sentences), which keeps each step linear in the participants.
The outer optimum is found by L-BFGS-B (standard deviations bounded at 0, as clmm's nlminb) on
the Laplace likelihood's analytic gradient, which follows the mode as it moves with the
parameters (d u*/d params = -D^-1 d grad f/d params) and the third derivatives of the answers'
log likelihood in log det D. The standard errors come from the Hessian in (thresholds,
coefficients, standard deviations), the parameters clmm differentiates, by central differences of
that gradient (clmm's `deriv12` differences the likelihood itself). Tests check it against clmm
and the gradient against finite differences.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import optimize, stats

from analysis.data import AnalysisError
from analysis.ordinal import answers_design, coefficient_table, link_functions, separation

__all__ = ["ordinal_mixed_model"]  # what `analysis` offers of this module

BOUNDARY = 1e-3  # a standard deviation below this is at the boundary: left out of the Hessian, as clmm
# The random effects' mode: Newton until max |gradient| < INNER_TOLERANCE (clmm stops at 1e-4; the
# envelope argument of the analytic gradient and the Hessian's differences need far less), taking full steps
# once it is below QUADRATIC, where each step squares the error and its gain is below rounding.
INNER_TOLERANCE = 1e-11
QUADRATIC = 1e-5
CONVERGED = 1e-3  # max |gradient| of the Laplace negative log likelihood at the optimum (clmm warns above 1e-3)
HESSIAN_STEP = 1e-5  # of the analytic gradient's central differences


class _Laplace:
    """The Laplace negative log likelihood of one data set and its gradient, as functions of
    params = (thresholds, coefficients, sd participant, sd sentence[, sd rating]). The random
    effects are u = (participants, sentences, ratings); a rating (one participant's answers about
    one video) belongs to one participant and one sentence, so D's ratings' block is diagonal and is
    eliminated first, then the participants' (diagonal once the ratings are gone), leaving a dense
    system of the sentences. `ratings`: each answer's rating and, per rating, its participant and
    sentence (None: no rating level). The last mode is the next start (the mode is unique: the
    cumulative-link likelihood is log-concave in u)."""

    def __init__(self, y, X, participants, n_participants, sentences, n_sentences, J, link, ratings=None):
        self.y, self.X, self.p, self.s = y, X, participants, sentences
        self.P, self.S, self.J = n_participants, n_sentences, J
        if ratings is None:
            ratings = (np.zeros(0, int), np.zeros(0, int), np.zeros(0, int))
        self.r, self.rating_p, self.rating_s = ratings
        self.R = len(self.rating_p)
        self.levels = 3 if self.R else 2  # standard deviations among the parameters
        self.F, self.f, self.f1, self.f2 = link_functions(link)
        self.upper, self.lower = y < J, y > 0  # a finite threshold above, below the answer
        self.u = np.zeros(n_participants + n_sentences + self.R)

    def _answers(self, thresholds, eta):
        """Per answer, with a, b its interval's ends in t - eta and P = F(a) - F(b): log P, and
        the derivatives of -log P (first, W = second in eta; a-/b-partials for the gradient)."""
        y, up, lo = self.y, self.upper, self.lower
        a = np.where(up, thresholds[np.minimum(y, self.J - 1)] - eta, np.inf)
        b = np.where(lo, thresholds[np.maximum(y - 1, 0)] - eta, -np.inf)
        flip = a + b > 0  # F(a) - F(b) = F(-b) - F(-a): the form of the smaller numbers keeps the digits
        prob = np.where(flip, self.F(-b) - self.F(-a), self.F(a) - self.F(b))

        def at(g, v, mask):  # g(v) where the end is finite, else 0 (the density's limits)
            return np.where(mask, g(np.where(mask, v, 0)), 0.0)
        A, B = at(self.f, a, up) / prob, at(self.f, b, lo) / prob
        Pa, Pb = at(self.f1, a, up) / prob, at(self.f1, b, lo) / prob
        first = A - B
        W = first ** 2 - (Pa - Pb)
        with np.errstate(divide="ignore"):  # a probability of 0 far from the optimum: log -inf, the step refused
            log = np.log(prob)
        return dict(log=log, first=first, W=W, A=A, B=B, Pa=Pa, Pb=Pb, prob=prob, a=a, b=b)

    def _split(self, u):
        P, S = self.P, self.S
        return u[:P], u[P:P + S], u[P + S:]

    def _eta(self, fixed, sds, u):
        u_p, u_s, u_r = self._split(u)
        eta = fixed + sds[0] * u_p[self.p] + sds[1] * u_s[self.s]
        return eta + sds[2] * u_r[self.r] if self.R else eta

    def _sums(self, sds, values):
        """Lambda Z' values: each random effect's sum of `values` over its answers, times its sd."""
        parts = [sds[0] * np.bincount(self.p, values, self.P), sds[1] * np.bincount(self.s, values, self.S)]
        if self.R:
            parts.append(sds[2] * np.bincount(self.r, values, self.R))
        return np.concatenate(parts)

    def _blocks(self, sds, W):
        """D's blocks once the ratings are eliminated: the participants' diagonal, the participant x
        sentence block, the Schur complement on the sentences; and the ratings' own (their diagonal
        and their entries with their participant and sentence)."""
        P, S = self.P, self.S
        sd_p, sd_s = sds[0], sds[1]
        d_p = 1 + sd_p ** 2 * np.bincount(self.p, W, P)
        d_s = 1 + sd_s ** 2 * np.bincount(self.s, W, S)
        cross = sd_p * sd_s * np.bincount(self.p * S + self.s, W, P * S)
        rating = None
        if self.R:
            w_r = np.bincount(self.r, W, self.R)
            d_r = 1 + sds[2] ** 2 * w_r
            c_rp, c_rs = sds[2] * sd_p * w_r, sds[2] * sd_s * w_r
            d_p = d_p - np.bincount(self.rating_p, c_rp ** 2 / d_r, P)
            d_s = d_s - np.bincount(self.rating_s, c_rs ** 2 / d_r, S)
            cross = cross - np.bincount(self.rating_p * S + self.rating_s, c_rp * c_rs / d_r, P * S)
            rating = (d_r, c_rp, c_rs)
        cross = cross.reshape(P, S)
        return d_p, cross, np.diag(d_s) - cross.T @ (cross / d_p[:, None]), rating

    def _solve(self, blocks, rhs):
        """D^-1 rhs, the ratings' and then the participants' diagonal blocks eliminated."""
        d_p, cross, schur, rating = blocks
        r_p, r_s, r_r = self._split(rhs)
        if rating is not None:
            d_r, c_rp, c_rs = rating
            r_p = r_p - np.bincount(self.rating_p, c_rp * r_r / d_r, self.P)
            r_s = r_s - np.bincount(self.rating_s, c_rs * r_r / d_r, self.S)
        x_s = np.linalg.solve(schur, r_s - cross.T @ (r_p / d_p))
        x_p = (r_p - cross @ x_s) / d_p
        if rating is None:
            return np.r_[x_p, x_s]
        return np.r_[x_p, x_s, (r_r - c_rp * x_p[self.rating_p] - c_rs * x_s[self.rating_s]) / d_r]

    def _mode(self, thresholds, fixed, sds):
        """Newton with step halving (as clmm's update.u) from the last mode; None if it fails."""
        u = self.u.copy()

        def objective(u):
            terms = self._answers(thresholds, self._eta(fixed, sds, u))
            return -terms["log"].sum() + 0.5 * u @ u, terms

        value, terms = objective(u)
        for _ in range(100):
            gradient = self._sums(sds, terms["first"]) + u
            blocks = self._blocks(sds, terms["W"])
            largest = np.max(np.abs(gradient))
            if largest < INNER_TOLERANCE:
                break
            step = self._solve(blocks, gradient)
            factor = 1.0
            while True:  # near the mode (quadratic convergence) the full step, whose gain is below rounding
                trial = u - factor * step
                trial_value, trial_terms = objective(trial)
                if trial_value <= value or largest < QUADRATIC or factor < 1e-10:
                    break
                factor /= 2
            u, value, terms = trial, trial_value, trial_terms
        else:
            if largest > QUADRATIC:
                return None
        if not np.isfinite(value):
            return None
        self.u = u
        return u, value, terms, blocks

    def __call__(self, params):
        """(the Laplace negative log likelihood, its gradient in params); (inf, 0) where undefined."""
        J, k = self.J, self.X.shape[1]
        thresholds, beta, sds = params[:J], params[J:J + k], params[J + k:]
        if np.any(np.diff(thresholds) <= 0):
            return np.inf, np.zeros_like(params)
        found = self._mode(thresholds, self.X @ beta, sds)
        if found is None:
            return np.inf, np.zeros_like(params)
        u, value, t, blocks = found
        d_p, cross, schur, rating = blocks
        value += 0.5 * (np.log(d_p).sum() + np.linalg.slogdet(schur)[1])
        # D^-1's entries each answer needs: G[k, j] between its effects of factors k and j
        G_ss = np.linalg.inv(schur)
        M = cross / d_p[:, None]
        G_ps = -M @ G_ss
        G_pp = 1 / d_p - np.sum(G_ps * M, axis=1)
        p, s, r = self.p, self.s, self.r
        G = {("p", "p"): G_pp[p], ("s", "s"): np.diag(G_ss)[s], ("p", "s"): G_ps[p, s]}
        effects = [("p", p, sds[0]), ("s", s, sds[1])]
        if rating is not None:
            d_r, c_rp, c_rs = rating
            value += 0.5 * np.log(d_r).sum()
            inv, a_p, a_s = 1 / d_r[r], c_rp[r], c_rs[r]
            G[("r", "r")] = inv + inv ** 2 * (a_p ** 2 * G[("p", "p")] + a_s ** 2 * G[("s", "s")]
                                               + 2 * a_p * a_s * G[("p", "s")])
            G[("p", "r")] = -inv * (a_p * G[("p", "p")] + a_s * G[("p", "s")])
            G[("s", "r")] = -inv * (a_p * G[("p", "s")] + a_s * G[("s", "s")])
            effects.append(("r", r, sds[2]))

        def entry(k, j):
            return G[(k, j)] if (k, j) in G else G[(j, k)]
        # h = z' L D^-1 L z, the answer's share of log det D; and each factor's sum_j sd_j G[k, j]
        along = {k: sum(sd_j * entry(k, j) for j, _, sd_j in effects) for k, _, _ in effects}
        h = sum(sd_k * along[k] for k, _, sd_k in effects)
        # the partials of W in a and b (third derivatives of -log P)
        f2a = np.where(self.upper, self.f2(np.where(self.upper, t["a"], 0)), 0.0) / t["prob"]
        f2b = np.where(self.lower, self.f2(np.where(self.lower, t["b"], 0)), 0.0) / t["prob"]
        A, B, Pa, Pb, first, W = t["A"], t["B"], t["Pa"], t["Pb"], t["first"], t["W"]
        first_a, first_b = Pa - A * A + A * B, A * B - Pb - B * B
        W_a = -f2a + A * (Pa - Pb) + 2 * first * first_a
        W_b = f2b - B * (Pa - Pb) + 2 * first * first_b
        W_eta = -(W_a + W_b)
        # the mode moves with the parameters: d u/d params = -D^-1 d g/d params; v = D^-1 (d log det D / d u)
        v = self._solve(blocks, self._sums(sds, W_eta * h))
        v_parts = dict(zip("psr", self._split(v)))
        u_parts = dict(zip("psr", self._split(u)))
        v_answer = sum(sd_k * v_parts[k][index] for k, index, sd_k in effects)
        c_a = -A + 0.5 * (h * W_a - v_answer * first_a)
        c_b = B + 0.5 * (h * W_b - v_answer * first_b)
        c_eta = first + 0.5 * (h * W_eta - W * v_answer)
        g_thresholds = (np.bincount(self.y[self.upper], c_a[self.upper], J)
                        + np.bincount(self.y[self.lower] - 1, c_b[self.lower], J))
        g_sds = [u_parts[k][index] @ c_eta + W @ along[k] - 0.5 * v_parts[k][index] @ first for k, index, _ in effects]
        return float(value), np.r_[g_thresholds, self.X.T @ c_eta, g_sds]


def _hessian(laplace, x, step, free):
    """The Hessian in the `free` coordinates by central differences of the analytic gradient."""
    index = np.flatnonzero(free)
    columns = []
    for i in index:
        e = np.zeros_like(x)
        e[i] = step
        columns.append((laplace(x + e)[1] - laplace(x - e)[1])[index] / (2 * step))
    H = np.array(columns)
    return (H + H.T) / 2


def _fit(laplace: _Laplace, start):
    """The Laplace optimum from `start`: thresholds as the first and log increments (always
    ordered), the standard deviations bounded at 0 (as clmm's nlminb)."""
    J = laplace.J

    def objective(z):
        increments = np.exp(z[1:J])
        value, gradient = laplace(np.r_[np.cumsum(np.r_[z[0], increments]), z[J:]])
        tail = np.cumsum(gradient[:J][::-1])[::-1]  # d/dz_m of thresholds j >= m
        return value, np.r_[tail[0], tail[1:] * increments, gradient[J:]]

    t = start[:J]
    bounds = [(None, None)] * (len(start) - laplace.levels) + [(0, None)] * laplace.levels
    result = optimize.minimize(objective, np.r_[t[0], np.log(np.diff(t)), start[J:]], jac=True, method="L-BFGS-B",
                               bounds=bounds, options={"maxiter": 2000, "ftol": 1e-15, "gtol": 1e-8})
    z = result.x
    return np.r_[np.cumsum(np.r_[z[0], np.exp(z[1:J])]), z[J:]], float(result.fun), result


def ordinal_mixed_model(data: pd.DataFrame, dv: str = "score", between: str = "method", participant: str = "participant",
                        item: str = "sentence_id", reference: str | None = None, link: str = "logit",
                        order=None, rating: bool = True) -> pd.DataFrame:
    """Cumulative-link mixed model `dv ~ between + (1 | participant) + (1 | item) + (1 | rating)` by
    the Laplace approximation, as R's `ordinal::clmm`. A rating is one participant's answers about
    one video (participant x item x method); its intercept carries the impression the items of one
    rating share, without which the model counts every item as an independent answer and its
    likelihood ratio test finds effects that are not there (docs/measured/validity.md).
    `rating=False` leaves it out (the model clmm fits with the first two terms only).

    Treatment contrasts against `reference` (default: the first method of `order`, else the first to
    appear). Returns the contrasts: estimate (log odds of a higher answer), se, z, p, ci_low, ci_high,
    odds_ratio; `.attrs["settings"]` holds the thresholds, the random effects' variances, the
    log likelihood, the likelihood ratio test of the method effect (against the same model without
    it) and whether the optimizer converged.

    >>> import analysis
    >>> answers = analysis.simulate_ratings(participants=12, seed=1)
    >>> likeability = answers[answers["index"] == "likeability"]
    >>> fit = ordinal_mixed_model(likeability, reference="proposed")
    >>> list(fit["term"])[:2]
    ['method[ground_truth]', 'method[nearest_neighbour]']
    >>> fit.attrs["settings"]["var_participant"] > 0
    True
    """
    clean, reference, others, categories = answers_design(data, dv, between, [participant, item], reference, order,
                                                          "the mixed ordinal model")
    p_codes, p_levels = pd.factorize(clean[participant], sort=True)
    s_codes, s_levels = pd.factorize(clean[item], sort=True)
    if len(p_levels) < 2 or len(s_levels) < 2:
        raise AnalysisError(f"the mixed ordinal model needs at least two {participant}s and two {item}s "
                            f"(there are {len(p_levels)} and {len(s_levels)})")
    y = pd.Categorical(clean[dv], categories=categories).codes.astype(int)
    X = np.column_stack([(clean[between] == m).to_numpy(float) for m in others])
    J, k = len(categories) - 1, len(others)
    # start: the thresholds of the answers' cumulative shares (logit or probit), no effects, sd 1 (clmm's start)
    counts = np.bincount(y, minlength=J + 1)
    share = np.clip(np.cumsum(counts)[:-1] / counts.sum(), 1e-3, 1 - 1e-3)
    start = np.r_[stats.logistic.ppf(share) if link == "logit" else stats.norm.ppf(share), np.zeros(k), 1.0, 1.0]
    start[:J] = np.maximum.accumulate(start[:J] + np.arange(J) * 1e-3)

    ratings = None
    if rating:  # each answer's rating, and each rating's participant and sentence
        r_codes = pd.factorize(pd.MultiIndex.from_arrays([p_codes, s_codes, clean[between].to_numpy()]))[0]
        first = np.unique(r_codes, return_index=True)[1]
        ratings = (r_codes, p_codes[first], s_codes[first])
        start = np.r_[start, 1.0]
    full = _Laplace(y, X, p_codes, len(p_levels), s_codes, len(s_levels), J, link, ratings)
    params, nll, result = _fit(full, start)
    null = _Laplace(y, X[:, :0], p_codes, len(p_levels), s_codes, len(s_levels), J, link, ratings)
    _, null_nll, null_result = _fit(null, np.r_[params[:J], params[J + k:]])

    sds = params[J + k:]
    free = np.r_[np.ones(J + k, bool), sds >= BOUNDARY]
    hessian = _hessian(full, params, HESSIAN_STEP, free)
    covariance = np.linalg.inv(hessian)
    beta = params[J:J + k]
    separated = separation(clean, dv, between, reference, categories)
    out = coefficient_table([f"{between}[{m}]" for m in others], others, beta, covariance[J:J + k, J:J + k], None,
                            separated)
    lr = max(2 * (null_nll - nll), 0.0)
    gradient_max = float(np.max(np.abs(full(params)[1][free])))
    out.attrs["settings"] = {
        "procedure": "cumulative-link mixed model (Laplace approximation, as ordinal::clmm)", "link": link,
        "reference": reference,
        "random": f"(1 | {participant}) + (1 | {item})" + (f" + (1 | rating: {participant} x {item} x {between})"
                                                            if rating else ""),
        "categories": [float(c) for c in categories], "thresholds": [float(t) for t in params[:J]],
        "var_participant": float(sds[0] ** 2), "var_item": float(sds[1] ** 2),
        **({"var_rating": float(sds[2] ** 2), "n_ratings": int(full.R)} if rating else {}),
        "singular": bool(np.any(sds < BOUNDARY)), "llf": -nll,
        "lr_chi2": None if separated else lr, "lr_df": k, "lr_p": None if separated else float(stats.chi2.sf(lr, k)),
        "lr_note": "no finite test: " + ", ".join(map(repr, separated)) + " separated from the reference (see "
                   "separation)" if separated else "",
        "separation": [f"{between} {m!r}: {why}" for m, why in separated.items()], "n_obs": len(clean),
        "n_participants": len(p_levels), "n_items": len(s_levels),
        "se": "from the Hessian of the Laplace likelihood (central differences of its analytic gradient)",
        "converged": bool(np.isfinite(nll) and gradient_max < CONVERGED), "gradient_max": gradient_max, "gradient_tolerance": CONVERGED}
    return out
