"""Internal consistency of each questionnaire index: Cronbach's alpha with a confidence interval."""

from __future__ import annotations

import pandas as pd

from analysis.data import RATING, AnalysisError, check_responses, require_columns

__all__ = ["cronbach_alpha"]  # what `analysis` offers of this module


def cronbach_alpha(data: pd.DataFrame, items: str = "item", scores: str = "score", subject=RATING,
                   index: str | None = "index", ci: float = 0.95, nan_policy: str = "pairwise") -> pd.DataFrame:
    """Cronbach's alpha per index (pingouin), with Feldt's confidence interval.

    Each rating (by default one participant's answers about one sentence x method) is a case and
    each item a column. Missing items are left out pairwise (`nan_policy="listwise"` drops the
    case instead). A table without the `index` column (or `index=None`) is one scale: one alpha.
    Returns one row per index: alpha, ci_low, ci_high, n_items, n_cases; the settings are in
    `.attrs["settings"]`. The interval is Feldt's, 1 - (1 - alpha) F(df1, df2) quantiles with
    df1 = n_cases - 1, df2 = df1 (n_items - 1), computed here unrounded (pingouin rounds its own
    to three decimals).

    >>> import pandas as pd
    >>> d = pd.DataFrame({"participant": [1, 1, 2, 2, 3, 3], "sentence_id": "s", "method": "m",
    ...                   "index": "likeability", "item": ["a", "b"] * 3, "score": [1, 2, 3, 3, 5, 4]})
    >>> round(float(cronbach_alpha(d)["alpha"].iloc[0]), 3)
    0.889

    pingouin's own example, a long table of one scale:

    >>> import pingouin
    >>> data = pingouin.read_dataset("cronbach_alpha")
    >>> round(float(cronbach_alpha(data, items="Items", scores="Scores", subject="Subj")["alpha"].iloc[0]), 4)
    0.5917
    """
    import pingouin
    from scipy import stats

    subject = [subject] if isinstance(subject, str) else list(subject)
    if index is not None and index not in data.columns:
        index = None  # one scale
    data = check_responses(data) if {"participant", "sentence_id", "method", "index"} <= set(data.columns) else data
    require_columns(data, [items, scores, *subject] + ([index] if index else []), "Cronbach's alpha")
    groups = data.groupby(index, sort=True) if index else [("all", data)]
    rows = []
    for name, part in groups:
        wide = part.pivot_table(index=subject, columns=items, values=scores, aggfunc="mean")
        if wide.shape[1] < 2:
            raise AnalysisError(f"index {name!r} has {wide.shape[1]} item(s); Cronbach's alpha needs at least 2")
        if nan_policy == "listwise":
            wide = wide.dropna()
        if len(wide) < 2:
            raise AnalysisError(f"index {name!r} has {len(wide)} complete case(s); Cronbach's alpha needs at least 2")
        constant = wide.var(ddof=1).fillna(0).sum() == 0 and wide.sum(axis=1).var(ddof=1) == 0
        if constant:  # no variance at all: alpha is undefined, not 1 or 0
            alpha, interval = float("nan"), (float("nan"), float("nan"))
        else:
            alpha, _ = pingouin.cronbach_alpha(data=wide.reset_index(drop=True), nan_policy="pairwise", ci=ci)
            df1 = len(wide) - 1
            df2 = df1 * (wide.shape[1] - 1)
            interval = (1 - (1 - alpha) * stats.f.isf((1 - ci) / 2, df1, df2),
                        1 - (1 - alpha) * stats.f.isf((1 + ci) / 2, df1, df2))
        rows.append({"index": name, "alpha": float(alpha), "ci_low": float(interval[0]), "ci_high": float(interval[1]),
                     "n_items": wide.shape[1], "n_cases": len(wide)})
    out = pd.DataFrame(rows)
    out.attrs["settings"] = {"procedure": "Cronbach's alpha", "ci": ci, "ci_method": "Feldt",
                             "case": subject, "items": items, "scores": scores, "nan_policy": nan_policy}
    return out
