"""Appropriateness by matched and mismatched speech (GENEA 2022 and 2023): a page shows two
videos of one method with the same speech audio, one with the motion made for that speech, one
with motion made for another segment, and asks which fits the speech better, on five options.

The table has one row per page: `participant`, `sentence_id`, `method` and `response`, scored for
the matched video: +2 (the matched video clearly better), +1 (slightly), 0 (equal), -1, -2 (the
mismatched clearly better). Two procedures: `appropriateness_summary` (each method's mean
appropriateness score, MAS, with a bootstrap interval, the share preferring the matched video,
the five responses' counts for the stacked-bar figure, and a test of MAS against 0) and
`appropriateness_pairs` (methods compared on their responses, Holm-corrected).

>>> import pandas as pd
>>> pages = pd.DataFrame({"participant": ["p1", "p1", "p2", "p2"], "sentence_id": ["s1", "s2"] * 2,
...                       "method": ["proposed"] * 4, "response": [2, 1, 0, -1]})
>>> row = appropriateness_summary(pages, n_boot=200).iloc[0]
>>> float(row["mas"]), float(row["share_matched"])
(0.5, 0.625)
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from analysis.data import method_order, require_columns
from analysis.errors import AnalysisError

__all__ = ["appropriateness_pairs", "appropriateness_summary"]  # what `analysis` offers of this module

RESPONSES = (-2, -1, 0, 1, 2)
COLUMNS = ("participant", "method", "response")


def _pages(data: pd.DataFrame, order=None) -> tuple[pd.DataFrame, list]:
    require_columns(data, COLUMNS, "the appropriateness analysis")
    data = data.dropna(subset=["response"])
    off = ~data["response"].isin(RESPONSES)
    if off.any():
        raise AnalysisError(f"response {data.loc[off, 'response'].iloc[0]} is not one of -2, -1, 0, 1, 2 (scored "
                            "for the matched video)")
    if data.empty:
        raise AnalysisError("no pages to analyse")
    return data, method_order(data["method"], order)


def appropriateness_summary(data: pd.DataFrame, ci: float = 0.95, n_boot: int = 2000, seed: int = 0,
                            order=None) -> pd.DataFrame:
    """Per method: pages, MAS (the mean response) with a percentile bootstrap interval over
    participants (seeded), the share preferring the matched video (equal split half and half),
    the count of each response, and a two-sided Wilcoxon signed-rank test of MAS against 0 on
    each participant's mean response (one value per participant: their pages are not independent;
    on the pages themselves the test found an effect in 11% of studies with none; as R's
    wilcox.test(x, correct = FALSE)), Holm-corrected over the methods.

    Columns: method, n, mas, mas_ci_low, mas_ci_high, share_matched, n_-2 ... n_2, p_unc, p_holm.
    """
    from analysis.correction import holm

    from analysis.ordinal import TIE_DECIMALS, signed_rank

    data, levels = _pages(data, order)
    values = data["response"].to_numpy(dtype=float)
    codes = data["method"].map({m: k for k, m in enumerate(levels)}).to_numpy()
    rows_of = [np.flatnonzero(data["participant"].to_numpy() == p) for p in pd.unique(data["participant"])]
    rng = np.random.default_rng([seed, 0xA55])
    draws = np.full((n_boot, len(levels)), np.nan)
    for b in range(n_boot):
        picked = np.concatenate([rows_of[k] for k in rng.integers(0, len(rows_of), len(rows_of))])
        sums = np.bincount(codes[picked], weights=values[picked], minlength=len(levels))
        counts = np.bincount(codes[picked], minlength=len(levels))
        with np.errstate(invalid="ignore", divide="ignore"):
            draws[b] = sums / counts
    rows = []
    for k, method in enumerate(levels):
        mine = values[codes == k]
        drawn = draws[:, k][~np.isnan(draws[:, k])]
        low, high = np.percentile(drawn, [50 * (1 - ci), 50 * (1 + ci)])
        per_person = data.loc[codes == k].groupby("participant", sort=False)["response"].mean()
        _, p, _, how, _ = signed_rank(per_person.to_numpy(float).round(TIE_DECIMALS))
        rows.append({"method": method, "n": len(mine), "mas": float(mine.mean()), "mas_ci_low": float(low),
                     "mas_ci_high": float(high), "share_matched": float(((mine > 0).sum() + (mine == 0).sum() / 2)
                                                                      / len(mine)),
                     **{f"n_{r}": int((mine == r).sum()) for r in RESPONSES}, "p_unc": p, "p_method": how})
    out = pd.DataFrame(rows)
    out["p_holm"] = holm(out["p_unc"])
    out.attrs["settings"] = {"procedure": "mean appropriateness score (MAS); Wilcoxon signed-rank of the participants' "
                                          "mean responses against 0, Holm",
                             "interval": "percentile bootstrap over participants", "n_boot": n_boot, "seed": seed,
                             "ci": ci, "share_matched": "responses above 0, plus half of those at 0"}
    return out


def appropriateness_pairs(data: pd.DataFrame, order=None) -> pd.DataFrame:
    """Every pair of methods compared on their responses: two-sided Mann-Whitney U tests (as R's
    wilcox.test(x, y, correct = FALSE): exact below 50 responses each without ties, else the
    tie-corrected normal approximation), Holm-corrected; the difference in MAS beside each.

    Columns: A, B, mas_diff, U, p_unc, p_holm, p_method.
    """
    from analysis.correction import holm

    data, levels = _pages(data, order)
    responses = {m: data.loc[data["method"] == m, "response"].to_numpy(dtype=float) for m in levels}
    rows = []
    for i, a in enumerate(levels):
        for b in levels[i + 1:]:
            x, y = responses[a], responses[b]
            tied = len(np.unique(np.r_[x, y])) < len(x) + len(y)
            exact = len(x) < 50 and len(y) < 50 and not tied
            test = stats.mannwhitneyu(x, y, alternative="two-sided", use_continuity=False,
                                      method="exact" if exact else "asymptotic")
            rows.append({"A": a, "B": b, "mas_diff": float(x.mean() - y.mean()), "U": float(test.statistic),
                         "p_unc": float(test.pvalue),
                         "p_method": "exact" if exact else "normal approximation, tie-corrected, no continuity correction"})
    if not rows:
        raise AnalysisError("comparing methods needs at least two")
    out = pd.DataFrame(rows)
    out["p_holm"] = holm(out["p_unc"])
    out.attrs["settings"] = {"procedure": "Mann-Whitney U per pair of methods, Holm", "dv": "response"}
    return out
