"""The analysis and report of a study of the field's side-by-side designs, in one call, as `analyze`
is for the paper's: `analyze_design(responses, design, out)` writes the tables (CSV), the design's
figures and report.md / report.html. The responses are the tidy table ingestion writes for the
design (`study.designs`: parallel, appropriateness, pairwise); `analyze(..., design=NAME)` comes here.

- parallel: per-method median and mean with bootstrap intervals over participants, Wilcoxon
  signed-rank tests of every pair on the ratings of the same page (Holm), the significance matrix;
  figures: box plots per method, the matrix.
- appropriateness: MAS per method with its interval, the share preferring the matched video, a
  test of MAS against 0, every pair of methods compared (Holm); the figure: the five answers'
  stacked bars per method.
- pairwise: preference shares per pair with binomial tests (Holm), Bradley-Terry strengths with
  intervals and the ranking; the figure: the strengths.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import pandas as pd

from analysis.appropriateness import appropriateness_pairs, appropriateness_summary
from analysis.data import method_order, require_columns
from analysis.designs import AnswerModel, DesignAnalysis, get_analysis
from analysis.errors import AnalysisError
from analysis.parallel import page_wilcoxon, rating_summary, significance_matrix
from analysis.planning import (DesignSimulation, appropriateness_answers, pairwise_answers, pairwise_table,
                               parallel_answers, rating_table)
from analysis.preference import bradley_terry, preference_tests
from analysis.report_text import caveat, measured_rates
from analysis.reporting import Report, apa_number, apa_p, check_out, exclusion_table, kept_responses, write_report

__all__ = ["analyze_design", "judgements"]  # what `analysis` offers of this module


def judgements(responses: pd.DataFrame) -> pd.DataFrame:
    """A pairwise study's tidy rows (two per page, `side` left and right) as one judgement per
    page, as `analysis.preference` reads them: participant, sentence_id, method_a (the left),
    method_b (the right), preferred.

    >>> rows = pd.DataFrame({"participant": ["p1", "p1"], "sentence_id": ["s1", "s1"], "method": ["a", "b"],
    ...                      "side": ["left", "right"], "opponent": ["b", "a"], "preferred": ["b", "b"]})
    >>> judgements(rows).iloc[0].tolist()
    ['p1', 's1', 'a', 'b', 'b']
    """
    require_columns(responses, ("participant", "sentence_id", "method", "side", "opponent", "preferred"),
                    "the pairwise analysis")
    left = responses[responses["side"] == "left"]
    return left.rename(columns={"method": "method_a", "opponent": "method_b"})[
        ["participant", "sentence_id", "method_a", "method_b", "preferred"]].reset_index(drop=True)


def analyze_design(responses: pd.DataFrame, design: str, out: str | Path | None = None,
                   participants: pd.DataFrame | None = None, title: str | None = None, note: str | None = None,
                   keep_excluded: bool = False, order=None, labels: dict | None = None, colours: dict | None = None,
                   reference: str | None = None, seed: int = 0, **_study) -> Report:
    """Every analysis of a `design` study's tidy responses; with `out`, the tables, figures and
    report written there (to a temporary folder first, moved in at the end). `participants`: the
    ingestion's table, to analyse the kept only (everyone with `keep_excluded`); `order`: the
    methods' order; `labels`: their names in the report; `reference`: the Bradley-Terry strengths'
    zero (default: the first method); `seed`: the bootstrap's. Other keys `read_study` gives are
    accepted and unused. The design's analysis comes from the registry (`analysis.designs`), so a
    design another package registers is analysed here too."""
    analysis = get_analysis(design)
    if analysis.blocks is None:
        raise AnalysisError(f"the {design} design is analysed by analyze(..., design={design!r}), not analyze_design")
    if out is not None:
        check_out(Path(out))
    require_columns(responses, ("participant", "sentence_id", "method", analysis.measure), f"the {design} analysis")
    if responses.empty:
        raise AnalysisError("no responses to analyse")
    if participants is not None:
        responses = kept_responses(responses, participants, keep_excluded)
    labels = labels or {}
    report = Report()
    b = report.blocks
    b.append(("h1", title or analysis.title))
    if note:
        b.append(("p", note))
    if participants is not None:
        report.tables["exclusions"] = exclusion_table(participants)
        kept = int(report.tables["exclusions"].set_index("reason").loc["kept", "participants"])
        b.append(("h2", "Participants"))
        b.append(("p", f"{len(participants)} took part, {kept} were kept"
                       + (" (the excluded are analysed too)." if keep_excluded else ".")))
        b.append(("table", report.tables["exclusions"]))
    figures = analysis.blocks(responses, report, order, labels, colours or {}, reference, seed)
    if out is not None:
        write_report(report, Path(out), figures)
    return report


def _name(labels, method):
    return str(labels.get(method, method))


def _parallel(responses, report, order, labels, colours, reference, seed):
    from analysis.design_figures import rating_boxplot, significance_figure

    r, b = report.tables, report.blocks
    r["summary"] = rating_summary(responses, order=order, seed=seed)
    r["wilcoxon"] = page_wilcoxon(responses, order=order)
    r["significance"] = significance_matrix(r["wilcoxon"], responses, order=order)
    pages = responses.drop_duplicates(["participant", "sentence_id"]).shape[0]
    b.append(("p", f"{responses['participant'].nunique()} participants rated {pages} pages "
                   f"({len(responses)} sliders, 0-100) of {responses['sentence_id'].nunique()} sentences."))
    b.append(("h2", "Ratings"))
    b.append(("p", "Median and mean per method with 95% percentile bootstrap intervals over participants "
                   f"({r['summary'].attrs['settings'].get('n_boot', 2000)} resamples, seed {seed}): "
                   + "; ".join(f"{_name(labels, row['method'])} median {apa_number(row['median'], 0)} "
                               f"[{apa_number(row['median_ci_low'], 0)}, {apa_number(row['median_ci_high'], 0)}], "
                               f"mean {apa_number(row['mean'], 1)}" for _, row in r["summary"].iterrows()) + "."))
    report.headlines += [f"{_name(labels, row['method'])}: median {apa_number(row['median'], 0)}, mean "
                         f"{apa_number(row['mean'], 1)}" for _, row in r["summary"].iterrows()]
    b.append(("img", ("ratings.png", "Ratings per method (box plots)")))
    b.append(("table", r["summary"]))
    b.append(("h2", "Which method is rated above which"))
    significant = r["wilcoxon"][r["wilcoxon"]["p_holm"] < 0.05]
    b.append(("p", "Two-sided Wilcoxon signed-rank tests of every pair of methods on the ratings of the same page, "
                   f"Holm-corrected: {len(significant)} of {len(r['wilcoxon'])} pairs differ at .05."))
    b.append(("img", ("significance.png", "Significance matrix: the row method rated above (+1) or below (-1) "
                                          "the column method")))
    b.append(("table", r["wilcoxon"]))
    b.extend(caveat("parallel", ["per-page Wilcoxon tests, Holm (any pair)"]))
    matrix = r["significance"].reset_index().rename(columns={"index": "method"})
    r["significance"] = matrix
    return {"ratings": lambda: rating_boxplot(responses, order=order, labels=labels, colours=colours),
            "significance": lambda: significance_figure(matrix.set_index("method"), labels=labels)}


def _appropriateness(responses, report, order, labels, colours, reference, seed):
    from analysis.design_figures import response_bars

    r, b = report.tables, report.blocks
    r["summary"] = appropriateness_summary(responses, order=order, seed=seed)
    several = responses["method"].nunique() > 1  # one method's study has no pairs to compare
    r["pairs"] = appropriateness_pairs(responses, order=order) if several else pd.DataFrame(columns=["A", "B"])
    b.append(("p", f"{responses['participant'].nunique()} participants answered {len(responses)} pages of "
                   f"{responses['sentence_id'].nunique()} sentences (+2: the matched video clearly better, -2: the "
                   "mismatched clearly better)."))
    b.append(("h2", "Mean appropriateness score (MAS)"))
    b.append(("p", "MAS per method with a 95% bootstrap interval over participants, the share preferring the "
                   "matched video (equal answers split half and half), and a Wilcoxon signed-rank test of MAS "
                   "against 0 on each participant's mean answer (Holm over the methods): "
                   + "; ".join(f"{_name(labels, row['method'])} {apa_number(row['mas'])} "
                               f"[{apa_number(row['mas_ci_low'])}, {apa_number(row['mas_ci_high'])}], "
                               f"{row['share_matched']:.0%} matched, {apa_p(row['p_holm'])}"
                               for _, row in r["summary"].iterrows()) + "."))
    report.headlines += [f"{_name(labels, row['method'])}: MAS {apa_number(row['mas'])} "
                         f"[{apa_number(row['mas_ci_low'])}, {apa_number(row['mas_ci_high'])}], {apa_p(row['p_holm'])}"
                         for _, row in r["summary"].iterrows()]
    b.append(("img", ("responses.png", "The five answers per method (stacked bars)")))
    b.append(("table", r["summary"]))
    b.extend(caveat("appropriateness", ["MAS against 0, Holm (any method)"]))
    if several:
        b.append(("h2", "Methods compared"))
        b.append(("p", "Two-sided Mann-Whitney U tests of every pair of methods' answers, Holm-corrected."))
        b.append(("table", r["pairs"]))
        b.extend(caveat("appropriateness", ["Mann-Whitney between methods, Holm (any pair)"]))
    return {"responses": lambda: response_bars(r["summary"], labels=labels)}


def _pairwise(responses, report, order, labels, colours, reference, seed):
    from analysis.design_figures import strength_figure

    r, b = report.tables, report.blocks
    pages = judgements(responses)
    levels = method_order(pd.concat([pages["method_a"], pages["method_b"]]), order)
    r["preferences"] = preference_tests(pages, order=order)
    r["strengths"] = bradley_terry(pages, reference=reference if reference in levels else levels[0], order=order)
    ties = int((pages["preferred"] == "none").sum())
    b.append(("p", f"{pages['participant'].nunique()} participants made {len(pages)} comparisons "
                   f"({ties} without preference) of {len(levels)} methods on {pages['sentence_id'].nunique()} sentences."))
    b.append(("h2", "Preferences per pair"))
    significant = r["preferences"][r["preferences"]["p_holm"] < 0.05]
    caveat = measured_rates("pairwise", ["binomial tests of each pair, Holm (any pair)"])
    b.append(("p", "The share preferring A (no preference split half and half) and a two-sided exact binomial test "
                   f"of A's wins against B's, Holm-corrected: {len(significant)} of {len(r['preferences'])} pairs "
                   "differ at .05. The binomial test counts every judgement as independent, which holds when "
                   "participants share their preferences" + ("; where they disagree it does not: " + caveat
                                                             if caveat else "") + "."))
    b.append(("table", r["preferences"]))
    b.append(("h2", "Bradley-Terry strengths"))
    ranking = r["strengths"].sort_values("rank")
    b.append(("p", f"Log-strengths against {_name(labels, r['strengths'].attrs['settings']['reference'])} with 95% "
                   "Wald intervals; the ranking: " + " > ".join(_name(labels, m) for m in ranking["method"]) + "."))
    report.headlines += [f"{int(row['rank'])}. {_name(labels, row['method'])}: log-strength "
                         f"{apa_number(row['log_strength'])} [{apa_number(row['ci_low'])}, {apa_number(row['ci_high'])}]"
                         for _, row in ranking.iterrows()]
    b.append(("img", ("strengths.png", "Bradley-Terry log-strengths with 95% intervals")))
    b.append(("table", r["strengths"]))
    return {"strengths": lambda: strength_figure(r["strengths"], labels=labels)}


def _answers(name: str, unit: str, limits, unnamed: float, defaults: dict, answer, table, test) -> AnswerModel:
    return AnswerModel(unit, limits, unnamed, partial(DesignSimulation, name), defaults=defaults, answer=answer,
                       table=table, test=test)


# the models' defaults: effects in each design's unit (slider points, latent answer points,
# log-strengths), the participants' and the answers' spreads
PARALLEL = DesignAnalysis("parallel", "score", "Human-likeness study (parallel sliders)", _parallel, _answers(
    "parallel", "the method's mean rating", (0.0, 100.0), 50.0,
    {"effects": {"ground_truth": 70.0, "proposed": 55.0, "nearest_neighbour": 50.0, "random": 35.0},
     "participant_sd": 8.0, "noise_sd": 15.0}, parallel_answers, rating_table, page_wilcoxon))
APPROPRIATENESS = DesignAnalysis("appropriateness", "response",
                                 "Appropriateness study (matched against mismatched speech)", _appropriateness, _answers(
    "appropriateness", "the method's latent answer for its matched video", (-2.0, 2.0), 0.0,
    {"effects": {"ground_truth": 0.8, "proposed": 0.4, "nearest_neighbour": 0.1, "random": 0.0},
     "participant_sd": 0.3, "noise_sd": 1.1}, appropriateness_answers, rating_table, appropriateness_pairs))
PAIRWISE = DesignAnalysis("pairwise", "preferred", "Pairwise preference study", _pairwise, _answers(
    "pairwise", "the method's log-strength (Bradley-Terry)", (-4.0, 4.0), 0.0,
    {"effects": {"ground_truth": 1.2, "proposed": 0.8, "nearest_neighbour": 0.3, "random": 0.0},
     "participant_sd": 0.0, "noise_sd": 0.0}, pairwise_answers, pairwise_table, preference_tests))
