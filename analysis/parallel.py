"""Human-likeness rated on parallel sliders (GENEA's design, after HEMVIP): each page shows every
method's video of one speech segment side by side, each rated 0-100.

The table has one row per slider: `participant`, `sentence_id` (the page's segment), `method` and
`score` (0-100). Three procedures, as GENEA's evaluations report them: `rating_summary` (each
method's median and mean with bootstrap intervals over participants), `page_wilcoxon` (every pair
of methods compared on the ratings of the same page: Wilcoxon signed-rank, Holm) and
`significance_matrix` (which method is rated significantly above which).

>>> import pandas as pd
>>> ratings = pd.DataFrame({"participant": ["p1"] * 4 + ["p2"] * 4, "sentence_id": ["s1", "s1", "s2", "s2"] * 2,
...                         "method": ["a", "b"] * 4, "score": [80, 40, 70, 45, 90, 20, 60, 50]})
>>> summary = rating_summary(ratings, n_boot=200).set_index("method")
>>> float(summary.loc["a", "median"]), float(summary.loc["b", "mean"])
(75.0, 38.75)
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.data import method_order, require_columns
from analysis.errors import AnalysisError

__all__ = ["page_wilcoxon", "rating_summary", "significance_matrix"]  # what `analysis` offers of this module

PAGE = ("participant", "sentence_id")  # what one page is: a participant's ratings of one segment


def rating_summary(data: pd.DataFrame, dv: str = "score", within: str = "method", subject: str = "participant",
                   ci: float = 0.95, n_boot: int = 2000, seed: int = 0, order=None) -> pd.DataFrame:
    """Each method's number of ratings, median and mean, each with a percentile bootstrap
    interval that resamples participants (their ratings travel together, as they are not
    independent), seeded.

    Columns: method, n, n_participants, median, median_ci_low, median_ci_high, mean, mean_ci_low,
    mean_ci_high.
    """
    require_columns(data, (dv, within, subject), "the rating summary")
    data = data.dropna(subset=[dv])
    if data.empty:
        raise AnalysisError("no ratings to summarise")
    levels = method_order(data[within], order)
    values = data[dv].to_numpy(dtype=float)
    codes = data[within].map({m: k for k, m in enumerate(levels)}).to_numpy()
    rows_of = [np.flatnonzero(mask) for mask in (data[subject] == p for p in pd.unique(data[subject]))]
    rng = np.random.default_rng([seed, 0xB007])
    draws = np.full((n_boot, len(levels), 2), np.nan)  # per draw and method: median, mean
    for b in range(n_boot):
        picked = np.concatenate([rows_of[k] for k in rng.integers(0, len(rows_of), len(rows_of))])
        for k in range(len(levels)):
            mine = values[picked[codes[picked] == k]]
            if len(mine):
                draws[b, k] = np.median(mine), mine.mean()
    low, high = 50 * (1 - ci), 50 * (1 + ci)
    rows = []
    for k, m in enumerate(levels):
        mine = values[codes == k]
        row = {"method": m, "n": len(mine), "n_participants": int(data.loc[codes == k, subject].nunique())}
        for j, stat in enumerate(("median", "mean")):
            drawn = draws[:, k, j][~np.isnan(draws[:, k, j])]
            row[stat] = float(np.median(mine) if stat == "median" else mine.mean())
            row[f"{stat}_ci_low"], row[f"{stat}_ci_high"] = (float(v) for v in np.percentile(drawn, [low, high]))
        rows.append(row)
    out = pd.DataFrame(rows)
    out.attrs["settings"] = {"procedure": "median and mean with percentile bootstrap intervals",
                             "resampled": f"{subject}s, with all their ratings", "n_boot": n_boot, "seed": seed,
                             "ci": ci}
    return out


def page_wilcoxon(data: pd.DataFrame, dv: str = "score", within: str = "method", order=None) -> pd.DataFrame:
    """Every pair of methods compared on the pages that rated both (each page's two ratings are a
    pair): two-sided Wilcoxon signed-rank tests, Holm-corrected (`wilcoxon_holm` with a page as
    the unit). Columns as `wilcoxon_holm`'s, `n` counting pages."""
    from analysis.ordinal import wilcoxon_holm

    require_columns(data, (*PAGE, dv, within), "the per-page Wilcoxon tests")
    pages = data.assign(page=data["participant"].astype(str) + "\x1f" + data["sentence_id"].astype(str))
    out = wilcoxon_holm(pages, dv=dv, within=within, subject="page", order=order)
    out.attrs["settings"] = {**out.attrs["settings"], "procedure": "Wilcoxon signed-rank per page pair, Holm",
                             "dv": f"{dv} of each method on each page (participant, sentence_id)"}
    return out


def significance_matrix(tests: pd.DataFrame, ratings: pd.DataFrame | None = None, dv: str = "score",
                        within: str = "method", alpha: float = 0.05, order=None) -> pd.DataFrame:
    """GENEA's significance matrix from `page_wilcoxon`'s table: +1 where the row's method is
    rated significantly above the column's (Holm-corrected p below `alpha`, the row's ratings
    higher on the pages: the median page difference, else, when it is 0, the mean), -1 where
    below, 0 where no difference is shown. `ratings` (the table tested) orders a 0 median."""
    levels = method_order(pd.concat([tests["A"], tests["B"]]), order)
    matrix = pd.DataFrame(0, index=levels, columns=levels, dtype=int)
    means = ratings.groupby(within)[dv].mean() if ratings is not None else None
    for _, row in tests.iterrows():
        if not row["p_holm"] < alpha:
            continue
        direction = np.sign(row["median_diff"])
        if direction == 0 and means is not None:
            direction = np.sign(means[row["A"]] - means[row["B"]])
        matrix.loc[row["A"], row["B"]], matrix.loc[row["B"], row["A"]] = int(direction), -int(direction)
    matrix.attrs["settings"] = {"procedure": "significance matrix (+1: row above column)", "alpha": alpha,
                                "correction": "Holm (p_holm)"}
    return matrix
