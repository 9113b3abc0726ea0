"""Internal consistency of each questionnaire index: Cronbach's alpha with a confidence interval."""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.data import RATING, AnalysisError, check_responses, require_columns

__all__ = ["cronbach_alpha"]  # what `analysis` offers of this module


def cronbach_alpha(data: pd.DataFrame, items: str = "item", scores: str = "score", subject=RATING,
                   index: str | None = "index", ci: float = 0.95, nan_policy: str = "pairwise",
                   cluster: str | None = None, n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """Cronbach's alpha per index (pingouin), with Feldt's confidence interval.

    Each rating (by default one participant's answers about one sentence x method) is a case and
    each item a column. Missing items are left out pairwise (`nan_policy="listwise"` drops the
    case instead). A table without the `index` column (or `index=None`) is one scale: one alpha.
    Returns one row per index: alpha, ci_low, ci_high, n_items, n_cases; the settings are in
    `.attrs["settings"]`. The interval is Feldt's, 1 - (1 - alpha) F(df1, df2) quantiles with
    df1 = n_cases - 1, df2 = df1 (n_items - 1), computed here unrounded (pingouin rounds its own
    to three decimals). Feldt's interval takes the cases as independent; where they are not (a
    participant's ratings share the participant), `cluster` (e.g. "participant", one of the
    `subject` columns) gives the percentile interval of a bootstrap over the clusters instead
    (`n_boot` resamples of whole clusters, seeded; each resample's alpha from the complete cases).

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
            if cluster is None:
                df1 = len(wide) - 1
                df2 = df1 * (wide.shape[1] - 1)
                interval = (1 - (1 - alpha) * stats.f.isf((1 - ci) / 2, df1, df2),
                            1 - (1 - alpha) * stats.f.isf((1 + ci) / 2, df1, df2))
            else:
                interval = cluster_bootstrap_alpha(wide, cluster, ci, n_boot, seed)
        rows.append({"index": name, "alpha": float(alpha), "ci_low": float(interval[0]), "ci_high": float(interval[1]),
                     "n_items": wide.shape[1], "n_cases": len(wide)})
    out = pd.DataFrame(rows)
    out.attrs["settings"] = {"procedure": "Cronbach's alpha", "ci": ci,
                             "ci_method": "Feldt" if cluster is None else
                             f"percentile bootstrap over {cluster}s ({n_boot} resamples, seed {seed})",
                             "case": subject, "items": items, "scores": scores, "nan_policy": nan_policy}
    return out


def cluster_bootstrap_alpha(wide: pd.DataFrame, cluster: str, ci: float, n_boot: int, seed: int) -> tuple[float, float]:
    """The percentile interval of alpha over `n_boot` resamples of whole clusters (`cluster`: a
    level of `wide`'s index), from each cluster's sums of its complete cases' answers and their
    products, so a resample costs a matrix product, not a copy of the table."""
    if cluster not in wide.index.names:
        raise AnalysisError(f"cluster {cluster!r} is not one of the case columns {', '.join(map(str, wide.index.names))}")
    complete = wide.dropna()
    codes, levels = pd.factorize(complete.index.get_level_values(cluster))
    x = complete.to_numpy(float)
    k, G = x.shape[1], len(levels)
    if G < 2:
        raise AnalysisError(f"a bootstrap over {cluster}s needs at least two of them")
    count = np.bincount(codes, minlength=G).astype(float)
    products = (x[:, :, None] * x[:, None, :]).reshape(len(x), k * k)
    first = np.column_stack([np.bincount(codes, column, G) for column in x.T])  # per cluster: sums of answers
    second = np.column_stack([np.bincount(codes, column, G) for column in products.T])  # and of their products
    drawn = np.random.default_rng(seed).integers(0, G, (n_boot, G))  # each resample: G clusters with replacement
    weights = np.bincount((drawn + G * np.arange(n_boot)[:, None]).ravel(), minlength=n_boot * G)
    weights = weights.reshape(n_boot, G).astype(float)  # how often each cluster was drawn
    n, s1, s2 = weights @ count, weights @ first, (weights @ second).reshape(n_boot, k, k)
    covariance = (s2 - s1[:, :, None] * s1[:, None, :] / n[:, None, None]) / (n - 1)[:, None, None]
    total = covariance.sum(axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        alphas = k / (k - 1) * (1 - np.trace(covariance, axis1=1, axis2=2) / total)
    alphas = alphas[np.isfinite(alphas)]
    tail = (1 - ci) / 2
    return float(np.quantile(alphas, tail)), float(np.quantile(alphas, 1 - tail))
