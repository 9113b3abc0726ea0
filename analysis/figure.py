"""The paper's Figure 6: mean and standard error of each index per method, marked where a method
differs from the proposed one by Fisher's LSD (+ p < .1, * p < .05)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.data import AnalysisError, method_order

PALETTE = ("#7f7f7f", "#d62728", "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf")


def summary_table(scores: pd.DataFrame, dv: str = "score", between: str = "method", index: str = "index",
                  order=None) -> pd.DataFrame:
    """Mean, standard deviation, standard error and count per index and method (methods in
    `method_order(..., order)`)."""
    grouped = scores.groupby([index, between], observed=True)[dv]
    out = grouped.agg(mean="mean", sd="std", n="count").reset_index()
    out["se"] = out["sd"] / np.sqrt(out["n"])
    rank = {m: i for i, m in enumerate(method_order(scores[between], order))}
    return out.sort_values([index, between], key=lambda c: c.map(rank) if c.name == between else c).reset_index(drop=True)


def significance_marker(p: float) -> str:
    return "*" if p < 0.05 else "+" if p < 0.1 else ""


def figure6(scores: pd.DataFrame, lsd: dict[str, pd.DataFrame], reference: str = "proposed", title: str | None = None,
            ax=None, order=None, labels: dict | None = None, colours: dict | None = None, indexes=None,
            index_names: dict | None = None, scale: tuple[float, float] | None = None, design: str = "likert"):
    """Figure 6 on `ax`, or on a new `matplotlib.figure.Figure` (pyplot's state untouched, so a
    notebook shows the returned figure inline); returns the figure. `save_figure(fig, out)`
    writes it as PNG and PDF. `design`: the study's (as `read_study` gives it); Figure 6 is the
    paper's Likert design's figure.

    scores: index scores (one row per rating and index); lsd: Fisher's LSD table per index. How
    the study names things (`analysis.read_study` gives them for an ingested study): `order` of
    the methods, their `labels` and `colours`, the `indexes` in order and their `index_names`,
    the `scale` (lowest, highest answer; default: the scores' whole-number range).

    >>> import analysis, tempfile
    >>> scores = analysis.index_scores(analysis.simulate_ratings(participants=20, seed=1))
    >>> lsd = {index: analysis.fisher_lsd(part) for index, part in scores.groupby("index")}
    >>> [path.suffix for path in save_figure(figure6(scores, lsd), tempfile.mkdtemp() + "/figure6")]
    ['.png', '.pdf']
    """
    if design != "likert":
        raise AnalysisError(f"Figure 6 is the paper's design's figure; a {design} study's figures come with its "
                            "analysis (analysis.analyze_design, or analyze with design=...)")
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=(7.0, 3.6), dpi=150).add_subplot()
    fig = ax.figure
    labels, colours, index_names = labels or {}, colours or {}, index_names or {}
    table = summary_table(scores, order=order)
    indexes = [i for i in (indexes or []) if i in set(table["index"])]
    indexes += sorted(set(table["index"]) - set(indexes))
    methods = method_order(table["method"], order)
    low, high = scale or (float(np.floor(scores["score"].min())), float(np.ceil(scores["score"].max())))
    width = 0.8 / len(methods)
    for j, method in enumerate(methods):
        rows = table[table["method"] == method].set_index("index").reindex(indexes)
        x = np.arange(len(indexes)) + (j - (len(methods) - 1) / 2) * width
        ax.bar(x, rows["mean"], width, yerr=rows["se"], capsize=2, color=colours.get(method, PALETTE[j % len(PALETTE)]),
               label=labels.get(method, str(method)), edgecolor="black", linewidth=0.4)
        for k, name in enumerate(indexes):
            pairs = lsd.get(name)
            if method == reference or pairs is None or pd.isna(rows["mean"].iloc[k]):
                continue
            hit = pairs[((pairs["A"] == reference) & (pairs["B"] == method)) | ((pairs["A"] == method) & (pairs["B"] == reference))]
            if len(hit):
                mark = significance_marker(float(hit["p"].iloc[0]))
                ax.text(x[k], rows["mean"].iloc[k] + rows["se"].fillna(0).iloc[k] + 0.05, mark, ha="center", va="bottom",
                        fontsize=11)
    ax.set_xticks(np.arange(len(indexes)), [index_names.get(i, i).capitalize() for i in indexes])
    ax.set_ylabel(f"mean rating ({low:g}-{high:g}) and standard error")
    ax.set_ylim(low, high + 0.1 * (high - low))
    ax.legend(ncol=len(methods), fontsize=8, loc="upper center", frameon=False)
    ax.set_title(title or f"Ratings per method; against {labels.get(reference, reference)}: + p < .1, * p < .05 "
                 "(Fisher's LSD)", fontsize=9)
    fig.tight_layout()
    return fig


def save_figure(fig, out: str | Path) -> list[Path]:
    """Write a figure as PNG and PDF (`out` without suffix, or with either); returns the paths."""
    base = Path(out)
    base = base.with_suffix("") if base.suffix.lower() in (".png", ".pdf") else base
    paths = [base.with_suffix(".png"), base.with_suffix(".pdf")]
    for path in paths:
        fig.savefig(path)
    return paths
