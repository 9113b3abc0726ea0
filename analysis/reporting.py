"""The report as a document, and who it counts: `Report` (headlines, blocks and tables, written as
Markdown and HTML with APA-style numbers), its tables as CSV any spreadsheet opens safely and as
LaTeX, everything written atomically into a folder (`write_report`); and the participant filter
the ingest's exclusions drive (`kept_responses`, `exclusion_counts`, `exclusion_table`). Every
design's analysis (`analysis.report`'s Likert one, `analysis.design_report`'s) writes through it."""

from __future__ import annotations

import html
import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from analysis.data import AnalysisError, spreadsheet_csv
from analysis.figure import save_figure

__all__ = ["Report", "apa_p"]  # what `analysis` offers of this module


def apa_p(p: float) -> str:
    """'p = .030', 'p < .001': three decimals without the leading zero.

    >>> apa_p(0.0301), apa_p(0.00004), apa_p(0.5)
    ('p = .030', 'p < .001', 'p = .500')
    """
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return "p = n/a"
    return "p < .001" if p < 0.001 else f"p = {p:.3f}".replace("0.", ".", 1)


def apa_number(x: float, digits: int = 2) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


@dataclass
class Report:
    """Every table of the analysis, the files written, and the report's blocks."""

    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    blocks: list[tuple[str, object]] = field(default_factory=list)
    headlines: list[str] = field(default_factory=list)  # a side-by-side design's findings, a line each
    settings: dict = field(default_factory=dict)  # what shaped it: the scale and where it came from, what was left out

    def anova_lines(self) -> list[str]:
        """One line per index: `anthropomorphism: F(4, 455) = 2.74, p = .03` (APA style); a
        side-by-side design's study: its headlines."""
        if "anova" not in self.tables:
            return list(self.headlines)
        return [f"{row['index']}: F({int(row['df1'])}, {int(row['df2'])}) = {row['F']:.2f}, {apa_p(row['p'])}"
                for _, row in self.tables["anova"].iterrows()]

    def primary_lines(self) -> list[str]:
        """One line per index of the primary, within-participant test: `anthropomorphism (within
        participants): F(4, 236) = 3.10, p = .016, Greenhouse-Geisser p = .031`."""
        return [f"{row['index']} (within participants): F({int(row['df1'])}, {int(row['df2'])}) = {row['F']:.2f}, "
                f"{apa_p(row['p'])}, Greenhouse-Geisser {apa_p(row['p_gg'])}"
                for _, row in self.tables.get("rm_anova", pd.DataFrame()).iterrows()]

    def markdown(self) -> str:
        out = []
        for kind, content in self.blocks:
            if kind == "h1":
                out.append(f"# {content}\n")
            elif kind == "h2":
                out.append(f"## {content}\n")
            elif kind == "p":
                out.append(f"{content}\n")
            elif kind == "table":
                out.append(_markdown_table(content) + "\n")
            elif kind == "img":
                out.append(f"![{content[1]}]({content[0]})\n")
        return "\n".join(out)

    def html(self) -> str:
        body = []
        for kind, content in self.blocks:
            if kind in ("h1", "h2"):
                body.append(f"<{kind}>{html.escape(content)}</{kind}>")
            elif kind == "p":
                body.append(f"<p>{html.escape(content)}</p>")
            elif kind == "table":
                # a wide table scrolls inside its own box rather than widening the page
                body.append("<div class='wide' tabindex='0' role='region' aria-label='a table'>"
                            + _formatted(content).to_html(index=False, border=0, classes="table")
                            + "</div>")
            elif kind == "img":
                body.append(f'<p><img src="{html.escape(content[0])}" alt="{html.escape(content[1])}" width="700"></p>')
        style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
                 "table{border-collapse:collapse;margin:0.5em 0}td,th{padding:2px 8px;border-bottom:1px solid #ccc;"
                 "text-align:right;white-space:nowrap}th{background:#f3f3f3}div.wide{overflow-x:auto;max-width:100%}"
                 "body{padding:0 1em}img{max-width:100%;height:auto}td:first-child,th:first-child{text-align:left;"
                 "white-space:normal;min-width:8em}@media (max-width:600px){h1{font-size:1.5em}}")  # numbers never break; a table scrolls in its box
        return (f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
                "<meta name='viewport' content='width=device-width, initial-scale=1'>"
                f"<title>{html.escape(str(self.blocks[0][1]))}</title>"
                f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def _formatted(table: pd.DataFrame) -> pd.DataFrame:
    def cell(value):
        if isinstance(value, float):
            return "" if math.isnan(value) else f"{value:.3g}" if abs(value) < 1e-3 and value != 0 else f"{value:.3f}"
        return str(value)

    return table.map(cell)


def _markdown_table(table: pd.DataFrame) -> str:
    text = _formatted(table)
    lines = ["| " + " | ".join(map(str, text.columns)) + " |", "|" + "---|" * len(text.columns)]
    lines += ["| " + " | ".join(row) + " |" for row in text.itertuples(index=False)]
    return "\n".join(lines)


def latex_table(table: pd.DataFrame) -> str:
    """A table as LaTeX for a paper: booktabs rules (\\usepackage{booktabs}), numbers as the report
    shows them (three decimals, small ones in three significant digits), text escaped.

    >>> print(latex_table(pd.DataFrame({"method": ["a_b"], "p": [0.00012]})))
    \\begin{tabular}{ll}
    \\toprule
    method & p \\\\
    \\midrule
    a\\_b & 0.00012 \\\\
    \\bottomrule
    \\end{tabular}
    <BLANKLINE>
    """
    return _formatted(table).to_latex(index=False, escape=True)


def write_report(report: Report, out: Path, figures: dict) -> None:
    """The report's tables (CSV and LaTeX), `figures` (name -> a function making the figure; PNG and PDF) and
    report.md / report.html into `out`, all written to a temporary folder beside it first and
    moved in at the end, so an error leaves nothing half-written."""
    check_out(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".analysis-", dir=out.parent))
    try:
        for name, table in report.tables.items():
            (staging / f"{name}.csv").write_text(spreadsheet_csv(table), encoding="utf-8", newline="")
            (staging / f"{name}.tex").write_text(latex_table(table))
        for name, make in figures.items():
            save_figure(make(), staging / name)
        (staging / "report.md").write_text(report.markdown())
        (staging / "report.html").write_text(report.html())
        out.mkdir(exist_ok=True)
        for path in sorted(staging.iterdir()):
            os.replace(path, out / path.name)
            report.files.append(out / path.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def check_out(out: Path) -> None:
    """The output folder can be written: not a file, and its nearest existing folder takes a file
    (a probe, since `os.access` says yes to root on read-only and pseudo file systems)."""
    if out.exists() and not out.is_dir():
        raise AnalysisError(f"{out} is a file; give a folder for the analysis")
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise AnalysisError(f"{out}: {parent} is a file, not a folder; choose another folder for the analysis")
    try:
        tempfile.TemporaryFile(dir=parent).close()
    except OSError as err:
        raise AnalysisError(f"{out}: cannot write into {parent} ({err.strerror}); choose another folder for the analysis") from err


def kept_responses(responses: pd.DataFrame, participants: pd.DataFrame, keep_excluded: bool) -> pd.DataFrame:
    """The responses of the kept participants (all of them with `keep_excluded`); every participant
    in the responses must be in the table, or the two files do not belong together."""
    _check_participants(participants)
    unknown = sorted(set(responses["participant"].astype(str)) - set(participants["participant"].astype(str)))
    if unknown:
        raise AnalysisError(f"{len(unknown)} participant(s) of the responses are not in the participants table "
                            f"(first: {unknown[0]}); give the table written with these responses")
    excluded = set(participants.loc[participants["excluded"].astype(bool), "participant"].astype(str))
    kept = responses if keep_excluded else responses[~responses["participant"].astype(str).isin(excluded)]
    if kept.empty:
        raise AnalysisError("every participant is excluded: nothing is left to analyse (see the reasons in the "
                            "participants table)")
    return kept.reset_index(drop=True)


def _check_participants(participants: pd.DataFrame) -> None:
    if "participant" not in participants.columns or "excluded" not in participants.columns:
        raise AnalysisError("the participants table needs the columns participant and excluded (and reason)")
    if participants["excluded"].dtype != bool:
        raise AnalysisError("the participants table's excluded column must be True or False in every row")


FIGURE = re.compile(r"\d+(?:\.\d+)?%?")  # a figure in an exclusion's reason: 3, 0.42, 25%


def exclusion_counts(reasons) -> dict[str, int]:
    """Participants per exclusion rule, most first, from their reasons (each "rule; rule; ..."):
    a participant counts once under each rule; a rule is said with the range of its figures
    ("too fast on 1-3 video(s)", "inconsistent answers in 25%-60% of ratings").

    >>> exclusion_counts(["too fast on 3 video(s)", "too fast on 1 video(s); vague impressions (1 of 4)"])
    {'too fast on 1-3 video(s)': 2, 'vague impressions (1 of 4)': 1}
    """
    rules: dict[str, list] = {}  # the reason with its figures taken out -> each participant's figures
    for text in reasons:
        for part in dict.fromkeys(str(text).split("; ")):
            rules.setdefault(FIGURE.sub("\0", part), []).append(FIGURE.findall(part))
    counts = {}
    for template, figures in sorted(rules.items(), key=lambda kv: -len(kv[1])):
        text = template
        for column in zip(*figures):  # the k-th figure of every participant's reason
            values = sorted(set(column), key=lambda v: float(v.rstrip("%")))
            text = text.replace("\0", values[0] if len(values) == 1 else f"{values[0]}-{values[-1]}", 1)
        counts[text] = len(figures)
    return counts


def exclusion_table(participants: pd.DataFrame) -> pd.DataFrame:
    """Participants per exclusion rule (`exclusion_counts`), then those excluded by any rule and
    those kept: columns reason, participants."""
    _check_participants(participants)
    excluded = participants[participants["excluded"].astype(bool)]
    reasons = excluded["reason"].fillna("unspecified") if "reason" in excluded.columns else pd.Series("unspecified",
                                                                                                    index=excluded.index)
    counts = pd.DataFrame(list(exclusion_counts(reasons.astype(str)).items()), columns=["reason", "participants"])
    totals = pd.DataFrame([{"reason": "excluded (by any rule)", "participants": len(excluded)},
                           {"reason": "kept", "participants": int((~participants["excluded"].astype(bool)).sum())}])
    return pd.concat([counts, totals], ignore_index=True)
