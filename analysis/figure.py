"""The paper's Figure 6: each index's mean per method, as a grouped bar chart ready for print.

What the figure shows, each choice the default and said in its caption:
- error bars: within-participant 95% intervals (Cousineau 2005 with Morey's 2008 correction: each
  participant's means centred on the grand mean, the spread scaled by sqrt(k / (k - 1))), which
  show what the within-participant tests compare; `intervals="se"` gives the paper's per-rating
  standard errors instead;
- marks: with the paired comparisons (`paired`, the primary test's table), letters over the bars:
  methods of an index that share no letter differ (Holm, p < .05; a compact letter display,
  Piepho 2004), so every pair the test finds is shown; without them, the paper's marks against
  the reference by Fisher's LSD (+ p < .1, * p < .05);
- colours: the Okabe-Ito palette (distinguishable with the common colour-vision deficiencies) and
  a hatching per method, so the figure also reads in grey;
- the axis from the scale's lowest answer to just above the highest bar; a figure of simulated
  ratings says so across its plot (`simulated`); `save_figure` writes a 300 dpi PNG and a PDF
  with TrueType (Type 42) fonts, which publishers' checkers accept (Type 3 they refuse).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.data import AnalysisError, method_order, study_options

__all__ = ["figure6", "save_figure", "summary_table"]  # what `analysis` offers of this module

# Okabe & Ito (2008): told apart with the common colour-vision deficiencies; a hatching each as well
PALETTE = ("#999999", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7", "#000000")
HATCHES = ("", "//", "..", "\\\\", "xx", "--", "oo", "++", "**")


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


def within_intervals(scores: pd.DataFrame, dv: str = "score", within: str = "method", subject: str = "participant",
                     index: str = "index", ci: float = 0.95) -> pd.DataFrame:
    """Per index and method: the mean of the participants' means and its within-participant `ci`
    interval's half width (Cousineau-Morey), from the participants who rated every method of the
    index. Columns: index, method, mean, half, n.

    >>> d = pd.DataFrame({"participant": ["p1", "p1", "p2", "p2", "p3", "p3"], "method": ["a", "b"] * 3,
    ...                   "index": "i", "score": [1.0, 2.0, 3.0, 4.5, 2.0, 3.5]})
    >>> row = within_intervals(d).iloc[1]
    >>> row["method"], round(float(row["mean"]), 3), round(float(row["half"]), 3)
    ('b', 3.333, 0.507)
    """
    from scipy import stats

    rows = []
    for name, part in scores.groupby(index, sort=False):
        wide = part.groupby([subject, within], sort=False)[dv].mean().unstack(within).dropna()
        n, k = wide.shape
        normalised = wide.sub(wide.mean(axis=1), axis=0) + wide.to_numpy().mean()  # Cousineau
        se = normalised.std(ddof=1) / np.sqrt(n) * np.sqrt(k / (k - 1)) if n > 1 and k > 1 else np.nan  # Morey
        half = se * float(stats.t.ppf(0.5 + ci / 2, n - 1)) if n > 1 else np.nan
        for method in wide.columns:
            rows.append({"index": name, "method": method, "mean": float(wide[method].mean()),
                         "half": float(half[method]) if isinstance(half, pd.Series) else np.nan, "n": n})
    return pd.DataFrame(rows, columns=["index", "method", "mean", "half", "n"])


def letters(methods: list, differs: set) -> dict:
    """A compact letter display (Piepho 2004, insert and absorb): method -> its letters, so that two
    methods share a letter unless the pair is in `differs` (frozensets of two methods).

    >>> letters(["a", "b", "c"], {frozenset(("a", "c"))})
    {'a': 'a', 'b': 'ab', 'c': 'b'}
    """
    columns = [set(methods)]
    for pair in differs:
        i, j = tuple(pair)
        out = []
        for column in columns:
            if i in column and j in column:
                out += [column - {i}, column - {j}]
            else:
                out.append(column)
        columns = [c for c in out if not any(c < other for other in out)]  # absorb: drop those inside another
        columns = [c for n, c in enumerate(columns) if c not in columns[:n]]
    rank = {m: n for n, m in enumerate(methods)}
    columns.sort(key=lambda c: min(rank[m] for m in c))
    return {m: "".join("abcdefghijklmnopqrstuvwxyz"[n] for n, c in enumerate(columns) if m in c) for m in methods}


def figure6(scores: pd.DataFrame, lsd: dict[str, pd.DataFrame], study=None, *, reference: str | None = None,
            title: str | None = None, ax=None, order=None, labels: dict | None = None, colours: dict | None = None,
            indexes=None, index_names: dict | None = None, scale: tuple[float, float] | None = None,
            design: str | None = None, intervals: str = "within", paired: pd.DataFrame | None = None,
            simulated: bool = False):
    """Figure 6 on `ax`, or on a new `matplotlib.figure.Figure` (pyplot's state untouched, so a
    notebook shows the returned figure inline); returns the figure. `save_figure(fig, out)`
    writes it as PNG and PDF. `design`: the study's (as `read_study` gives it); Figure 6 is the
    paper's Likert design's figure.

    scores: index scores (one row per rating and index); lsd: Fisher's LSD table per index (the
    paper's marks); `paired`: the paired comparisons with an `index` column (`analyze`'s
    "paired" table), whose Holm-significant pairs become letters over the bars (see the module);
    `intervals`: "within" (Cousineau-Morey 95%) or "se" (the paper's per-rating standard errors);
    `simulated`: say across the plot that the ratings are simulated. How the study names things:
    `study`, the record ingestion wrote (`analysis.read_study`), gives them all, and each given on
    its own wins: `order` of the methods, their `labels` and `colours`, the `indexes` in order and
    their `index_names`, the `scale` (lowest, highest answer; default: the scores' whole-number
    range), `reference` (default "proposed").

    >>> import analysis, tempfile
    >>> scores = analysis.index_scores(analysis.simulate_ratings(participants=20, seed=1))
    >>> lsd = {index: analysis.fisher_lsd(part) for index, part in scores.groupby("index")}
    >>> [path.suffix for path in save_figure(figure6(scores, lsd), tempfile.mkdtemp() + "/figure6")]
    ['.png', '.pdf']
    """
    chosen = study_options(study, reference=reference, order=order, labels=labels, colours=colours, indexes=indexes,
                           index_names=index_names, scale=scale, design=design)
    reference, order, labels, colours = chosen["reference"] or "proposed", chosen["order"], chosen["labels"], \
        chosen["colours"]
    indexes, index_names, scale, design = chosen["indexes"], chosen["index_names"], chosen["scale"], \
        chosen["design"] or "likert"
    if design != "likert":
        raise AnalysisError(f"Figure 6 is the paper's design's figure; a {design} study's figures come with its "
                            "analysis (analysis.analyze_design, or analyze with design=...)")
    if intervals not in ("within", "se"):
        raise AnalysisError(f"intervals={intervals!r}: choose \"within\" (Cousineau-Morey 95%) or \"se\"")
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=(7.0, 3.6), dpi=150).add_subplot()
    fig = ax.figure
    labels, colours, index_names = labels or {}, colours or {}, index_names or {}
    table = summary_table(scores, order=order)
    indexes = [i for i in (indexes or []) if i in set(table["index"])]
    indexes += sorted(set(table["index"]) - set(indexes))
    methods = method_order(table["method"], order)
    if intervals == "within":
        bars = within_intervals(scores).rename(columns={"half": "error"})
        what = "within-participant 95% CI"
    else:
        bars = table.rename(columns={"se": "error"})
        what = "standard error"
    low, high = scale or (float(np.floor(scores["score"].min())), float(np.ceil(scores["score"].max())))
    width = 0.8 / len(methods)
    marks = _marks(paired, lsd, methods, reference, indexes)
    tops = []
    for j, method in enumerate(methods):
        rows = bars[bars["method"] == method].set_index("index").reindex(indexes)
        x = np.arange(len(indexes)) + (j - (len(methods) - 1) / 2) * width
        ax.bar(x, rows["mean"] - low, width, bottom=low, yerr=rows["error"], capsize=2,
               color=colours.get(method, PALETTE[j % len(PALETTE)]), hatch=HATCHES[j % len(HATCHES)],
               label=labels.get(method, str(method)), edgecolor="black", linewidth=0.4)
        for k, name in enumerate(indexes):
            top = rows["mean"].iloc[k] + (0 if pd.isna(rows["error"].iloc[k]) else rows["error"].iloc[k])
            tops.append(top)
            mark = marks.get((name, method), "")
            if mark and not pd.isna(top):
                ax.text(x[k], top + 0.03 * (high - low), mark, ha="center", va="bottom", fontsize=8)
    ax.set_xticks(np.arange(len(indexes)), [index_names.get(i, i).capitalize() for i in indexes])
    ax.set_ylabel(f"mean rating ({low:g}-{high:g}), {what}", fontsize=8)
    finite = [t for t in tops if not pd.isna(t)]
    ax.set_ylim(low, min(high, max(finite, default=high) + 0.15 * (high - low)) + 0.02 * (high - low))
    ax.legend(ncol=len(methods), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
    if title is None:
        title = ("Methods sharing no letter differ (paired t tests, Holm, p < .05)"
                 if paired is not None else
                 f"Ratings per method; against {labels.get(reference, reference)}: + p < .1, * p < .05 (Fisher's LSD)")
    ax.set_title(("SIMULATED RATINGS. " if simulated else "") + title, fontsize=9)
    if simulated:  # across the bars too, so no crop of the figure loses it
        ax.text(0.5, 0.55, "SIMULATED RATINGS", transform=ax.transAxes, ha="center", va="center", fontsize=26,
                color="#606060", alpha=0.3, rotation=12, zorder=10)
    fig.tight_layout()
    return fig


def _marks(paired, lsd, methods, reference, indexes) -> dict:
    """(index, method) -> the text over its bar: letters from the paired comparisons, else the
    paper's + and * against the reference by Fisher's LSD."""
    marks = {}
    for name in indexes:
        if paired is not None:
            part = paired[paired["index"] == name]
            differs = {frozenset((a, b)) for a, b, p in zip(part["A"], part["B"], part["p_holm"]) if p < 0.05}
            present = [m for m in methods if m in set(part["A"]) | set(part["B"])]
            marks.update({(name, m): text for m, text in letters(present, differs).items()} if present else {})
            continue
        pairs = lsd.get(name)
        for method in methods:
            if method == reference or pairs is None:
                continue
            hit = pairs[((pairs["A"] == reference) & (pairs["B"] == method)) | ((pairs["A"] == method) & (pairs["B"] == reference))]
            if len(hit):
                marks[name, method] = significance_marker(float(hit["p"].iloc[0]))
    return marks


def save_figure(fig, out: str | Path) -> list[Path]:
    """Write a figure as a 300 dpi PNG and a PDF with TrueType fonts (`out` without suffix, or with
    either); returns the paths."""
    base = Path(out)
    base = base.with_suffix("") if base.suffix.lower() in (".png", ".pdf") else base
    paths = [base.with_suffix(".png"), base.with_suffix(".pdf")]
    import matplotlib

    with matplotlib.rc_context({"pdf.fonttype": 42, "ps.fonttype": 42}):  # TrueType in the PDF, not Type 3
        for path in paths:
            fig.savefig(path, dpi=300)
    return paths
