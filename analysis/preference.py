"""Pairwise preference (Wolfert et al., ICMI 2021, "To rate or not to rate"): which of two
methods' videos of the same speech a participant preferred.

The table has one row per judgement: `participant`, `method_a` and `method_b` (the two methods
shown) and `preferred` (one of them, or "none" for no preference). Two procedures:
`preference_tests` (per pair: the shares and an exact binomial test, Holm-corrected) and
`bradley_terry` (every method's strength from all the pairs at once, with intervals).

>>> import pandas as pd
>>> judgements = pd.DataFrame({"participant": ["p1", "p2", "p3", "p4", "p5", "p6"],
...                            "method_a": ["proposed"] * 6, "method_b": ["random"] * 6,
...                            "preferred": ["proposed"] * 5 + ["none"]})
>>> row = preference_tests(judgements).iloc[0]
>>> int(row["wins_a"]), int(row["ties"]), round(float(row["p_unc"]), 4)
(5, 1, 0.0625)
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from analysis.data import method_order, require_columns
from analysis.errors import AnalysisError

__all__ = ["bradley_terry", "preference_tests", "ranking_agreement"]  # what `analysis` offers of this module

NO_PREFERENCE = "none"
COLUMNS = ("participant", "method_a", "method_b", "preferred")


def _judgements(data: pd.DataFrame, order=None) -> tuple[pd.DataFrame, list]:
    """Each judgement with its pair in the methods' order (`A` before `B`) and who won; the methods."""
    require_columns(data, COLUMNS, "the preference analysis")
    same = data["method_a"] == data["method_b"]
    if same.any():
        raise AnalysisError(f"{int(same.sum())} judgement(s) compare a method with itself; each pair is two methods")
    other = ~data["preferred"].isin([NO_PREFERENCE]) & (data["preferred"] != data["method_a"]) & \
        (data["preferred"] != data["method_b"])
    if other.any():
        bad = data.loc[other, "preferred"].iloc[0]
        raise AnalysisError(f"preferred {bad!r} is neither method of its pair nor {NO_PREFERENCE!r}")
    levels = method_order(pd.concat([data["method_a"], data["method_b"]]), order)
    rank = {m: k for k, m in enumerate(levels)}
    first = data["method_a"].map(rank) <= data["method_b"].map(rank)
    out = pd.DataFrame({"participant": data["participant"].to_numpy(),
                        "A": np.where(first, data["method_a"], data["method_b"]),
                        "B": np.where(first, data["method_b"], data["method_a"]),
                        "preferred": data["preferred"].to_numpy()})
    return out, levels


def preference_tests(data: pd.DataFrame, order=None, alpha: float = 0.05) -> pd.DataFrame:
    """Per pair of methods: judgements, wins of each, no-preference answers, the share preferring
    A (no preference split half and half, as GENEA reports ties), and a two-sided exact binomial
    test of A's wins against B's (no preference left out: it says nothing about which is
    better), Holm-corrected over the pairs.

    Columns: A, B, n, wins_a, wins_b, ties, share_a, p_unc, p_holm, significant.
    """
    from analysis.correction import holm

    judged, levels = _judgements(data, order)
    rows = []
    for (a, b), group in judged.groupby(["A", "B"], sort=False):
        wins_a, wins_b = int((group["preferred"] == a).sum()), int((group["preferred"] == b).sum())
        ties = len(group) - wins_a - wins_b
        p = float(stats.binomtest(wins_a, wins_a + wins_b, 0.5).pvalue) if wins_a + wins_b else 1.0
        rows.append({"A": a, "B": b, "n": len(group), "wins_a": wins_a, "wins_b": wins_b, "ties": ties,
                     "share_a": (wins_a + ties / 2) / len(group), "p_unc": p})
    if not rows:
        raise AnalysisError("no judgements to test")
    rank = {m: k for k, m in enumerate(levels)}
    out = pd.DataFrame(rows).sort_values(["A", "B"], key=lambda s: s.map(rank)).reset_index(drop=True)
    out["p_holm"] = holm(out["p_unc"])
    out["significant"] = out["p_holm"] < alpha
    out.attrs["settings"] = {"procedure": "exact binomial test per pair (two-sided, p = 0.5), Holm", "alpha": alpha,
                             "ties": f"{NO_PREFERENCE!r} left out of the test, split half and half in share_a",
                             "pairs": len(out)}
    return out


def bradley_terry(data: pd.DataFrame, reference: str | None = None, order=None, ci: float = 0.95) -> pd.DataFrame:
    """Every method's Bradley-Terry strength from all its comparisons at once: the log-strength
    (log-odds of beating the reference, 0 for the reference) by maximum likelihood, its standard
    error from the Fisher information with the reference fixed (as R's BradleyTerry2::BTm with
    `refcat`), a Wald interval, the strength exp(log-strength), and the ranking (1: strongest).
    No-preference answers are left out. The reference defaults to the first method.

    Columns: method, log_strength, se, ci_low, ci_high, strength, rank.
    """
    import choix

    judged, levels = _judgements(data, order)
    decided = judged[judged["preferred"] != NO_PREFERENCE]
    reference = levels[0] if reference is None else reference
    if reference not in levels:
        raise AnalysisError(f"no method {reference!r} to measure the others against")
    index = {m: k for k, m in enumerate(levels)}
    loser = np.where(decided["preferred"] == decided["A"], decided["B"], decided["A"])
    pairs = [(index[w], index[lose]) for w, lose in zip(decided["preferred"], loser)]
    won = np.bincount([w for w, _ in pairs], minlength=len(levels))
    lost = np.bincount([lose for _, lose in pairs], minlength=len(levels))
    for method, wins, losses in zip(levels, won, lost):
        if not wins or not losses:
            raise AnalysisError(f"{method!r} {'never won' if not wins else 'never lost'} a comparison, so its strength "
                                "has no finite estimate; collect more judgements")
    if not _connected(len(levels), pairs):
        raise AnalysisError("the methods fall into groups never compared with each other; their strengths cannot be "
                            "put on one scale")
    theta = choix.ilsr_pairwise(len(levels), pairs, alpha=0.0, tol=1e-12, max_iter=10_000)
    theta = theta - theta[index[reference]]
    information = np.zeros((len(levels), len(levels)))
    for w, lose in pairs:
        p = 1.0 / (1.0 + np.exp(theta[lose] - theta[w]))
        v = p * (1 - p)
        information[w, w] += v
        information[lose, lose] += v
        information[w, lose] -= v
        information[lose, w] -= v
    free = [k for k in range(len(levels)) if k != index[reference]]
    se = np.zeros(len(levels))
    se[free] = np.sqrt(np.diag(np.linalg.inv(information[np.ix_(free, free)])))
    z = stats.norm.ppf(0.5 + ci / 2)
    out = pd.DataFrame({"method": levels, "log_strength": theta, "se": se, "ci_low": theta - z * se,
                        "ci_high": theta + z * se, "strength": np.exp(theta)})
    out["rank"] = out["log_strength"].rank(ascending=False, method="min").astype(int)
    out.attrs["settings"] = {"procedure": "Bradley-Terry model, maximum likelihood (choix.ilsr_pairwise, no prior)",
                             "reference": reference, "ci": ci, "interval": "Wald, inverse Fisher information",
                             "ties": f"{NO_PREFERENCE!r} left out", "comparisons": len(pairs)}
    return out


def _connected(n: int, pairs: list[tuple[int, int]]) -> bool:
    """Whether the comparisons join every method to every other (one connected graph)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rows, cols = zip(*pairs) if pairs else ((), ())
    graph = coo_matrix((np.ones(len(pairs)), (rows, cols)), shape=(n, n))
    return connected_components(graph, directed=False)[0] == 1


def ranking_agreement(first, second) -> pd.DataFrame:
    """How two designs' rankings of the same methods agree: Kendall's tau-b between two scores
    per method (a Series or dict each: the parallel design's mean ratings, the Bradley-Terry
    strengths, the MAS), with its two-sided p (exact without ties, as scipy's kendalltau), over
    the methods both have.

    >>> row = ranking_agreement({"a": 70, "b": 55, "c": 30}, {"a": 1.2, "b": 0.1, "c": 0.4}).iloc[0]
    >>> round(float(row["tau"]), 3), int(row["n"])
    (0.333, 3)
    """
    from scipy import stats

    first, second = pd.Series(first, dtype=float), pd.Series(second, dtype=float)
    shared = [m for m in first.index if m in second.index]
    if len(shared) < 2:
        raise AnalysisError("comparing rankings needs two methods in both")
    test = stats.kendalltau(first[shared], second[shared])
    out = pd.DataFrame([{"tau": float(test.statistic), "p": float(test.pvalue), "n": len(shared),
                         "methods": " ".join(map(str, shared))}])
    out.attrs["settings"] = {"procedure": "Kendall's tau-b (scipy.stats.kendalltau)", "alternative": "two-sided"}
    return out
