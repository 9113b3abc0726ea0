"""The whole analysis of a Likert study in one call (the paper's design; a side-by-side design's
study goes to `analysis.design_report`): tables (CSV), Figure 6, and a report in Markdown and
HTML with APA-style sentences, written by `analysis.reporting`. `gesture-study analyze` runs it."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from analysis.anova import anova_oneway, fisher_lsd
from analysis.data import AnalysisError, StudyRecord, check_responses, index_scores, method_order, study_options
from analysis.designs import AnswerModel, DesignAnalysis, get_analysis
from analysis.figure import figure6, summary_table
from analysis.mixed import mixed_model
from analysis.ordinal import friedman_test, ordinal_model, wilcoxon_holm
from analysis.ordinal_mixed import ordinal_mixed_model
from analysis.reliability import cronbach_alpha
from analysis.repeated import paired_comparisons, rm_anova
from analysis.report_text import write_blocks
from analysis.reporting import Report, check_out, exclusion_table, kept_responses, write_report
from analysis.simulate import SimulationConfig

__all__ = ["analyze"]  # what `analysis` offers of this module


def analyze(responses: pd.DataFrame, out: str | Path | None = None, participants: pd.DataFrame | None = None,
            study: StudyRecord | None = None, *, title: str | None = None, note: str | None = None,
            keep_excluded: bool = False, bayes_factors: bool = False, reference: str | None = None,
            scale: tuple[float, float] | None = None, order=None, labels: dict | None = None,
            colours: dict | None = None, indexes=None, index_names: dict | None = None,
            design: str | None = None) -> Report:
    """Run every analysis on a tidy responses table; with `out`, write the tables, Figure 6 and
    report.md / report.html there (all written to a temporary folder first and moved in at the
    end, so an error leaves nothing half-written).

    participants: optional table with `participant`, `excluded` (bool) and `reason`, from the
    study's ingestion: the analysis then uses the kept participants only (as the paper did; with
    `keep_excluded` everyone, for a sensitivity check) and the report summarises the exclusions.
    `scale`: the lowest and highest answer (the paper's 1-5); a score outside it stops the
    analysis, naming its rows (None: not checked). How the study names things, as data: `study`,
    the record ingestion wrote (`read_study(folder)`), gives them all; each may also be given on
    its own, and then wins: `order`, the methods' order (every table lists them so); their
    `labels` and `colours`; the `indexes` in order and their `index_names`; `reference`, the
    method the others are compared with (default "proposed"); the study's `design` (the paper's
    "likert", the default; a side-by-side design's study goes to
    `analysis.design_report.analyze_design`); `bayes_factors`: each paired comparison also with
    its JZS Bayes factor (`paired_comparisons`).
    """
    chosen = study_options(study, scale=scale, order=order, labels=labels, colours=colours, indexes=indexes,
                           index_names=index_names, reference=reference, design=design)
    scale, order, labels, colours = chosen["scale"], chosen["order"], chosen["labels"], chosen["colours"]
    indexes, index_names = chosen["indexes"], chosen["index_names"]
    reference, design = chosen["reference"] or "proposed", chosen["design"] or "likert"
    if get_analysis(design).blocks is not None:  # a side-by-side design's, or one another package registered
        from analysis.design_report import analyze_design

        return analyze_design(responses, design, out, participants=participants, title=title, note=note,
                              keep_excluded=keep_excluded, order=order, labels=labels, colours=colours,
                              reference=reference)
    title = title or "Gesture rating study"
    if out is not None:
        check_out(Path(out))  # before the work
    scale_source = "given" if scale is not None and (study is None or study.scale is None or tuple(scale) != tuple(
        study.scale)) else "the study's record (study.json)"
    responses = check_responses(responses, scale=scale)
    if scale is None:  # said in the report's first lines, so a 0-4 coding or a stray 7 is seen
        answered = responses["score"].dropna()
        if answered.empty:
            raise AnalysisError("no usable answers: every score is empty")
        scale, scale_source = (float(answered.min()), float(answered.max())), "inferred from the answers"
    names = {"order": order, "labels": labels or {}, "colours": colours or {}, "indexes": indexes,
             "index_names": index_names or {}, "scale": scale}
    if participants is not None:
        responses = kept_responses(responses, participants, keep_excluded)
        note = " ".join(filter(None, [note, "Excluded participants are analysed too (keep_excluded)."
                                      if keep_excluded else "Only the kept participants are analysed."]))
    responses, unusable = usable_answers(responses)
    scores = index_scores(responses)
    methods = method_order(scores["method"], order)
    if reference not in methods:
        raise AnalysisError(f"no method {reference!r} in the responses to compare with; choose one of "
                            f"{', '.join(map(str, methods))}")
    report = Report()
    r = report.tables
    r["descriptives"] = summary_table(scores, order=order)
    tables = {name: [] for name in ("alpha", "rm_anova", "paired", "anova", "lsd", "mixed", "ordinal",
                                    "ordinal_mixed", "friedman", "wilcoxon")}
    settings = {"mixed": {}, "ordinal": {}, "ordinal_mixed": {}}
    skipped = []
    present = set(scores["index"])  # the study's order of the indexes (the figure's), everywhere
    index_order = [i for i in (indexes or []) if i in present] + sorted(present - set(indexes or []))
    r["descriptives"] = r["descriptives"].sort_values(
        "index", key=lambda column: column.map(index_order.index), kind="stable").reset_index(drop=True)
    too_few = scores["participant"].nunique() < MIN_PARTICIPANTS
    for index in index_order:
        part = scores[scores["index"] == index]
        items = responses[responses["index"] == index]
        runs = {
            "alpha": lambda: cronbach_alpha(items, cluster="participant").drop(columns="index"),
            "rm_anova": lambda: rm_anova(part, order=order),
            "paired": lambda: paired_comparisons(part, order=order, bayes_factors=bayes_factors),
            "anova": lambda: anova_oneway(part, order=order),
            "lsd": lambda: fisher_lsd(part, order=order),
            "mixed": lambda: mixed_model(part, reference=reference, order=order),
            "ordinal": lambda: ordinal_model(items, reference=reference, order=order),
            "ordinal_mixed": lambda: ordinal_mixed_model(items, reference=reference, order=order)
            if items["score"].notna().sum() <= ORDINAL_MIXED_LIMIT else too_large(items),
            "friedman": lambda: friedman_test(part, order=order),
            "wilcoxon": lambda: wilcoxon_holm(part, reference=reference, order=order),
        }
        for name, run in runs.items():
            if too_few and name != "alpha":
                skipped.append({"index": index, "analysis": name, "reason": f"needs at least {MIN_PARTICIPANTS} "
                                f"participants; the data have {scores['participant'].nunique()}"})
                continue
            try:
                table = run()
            except AnalysisError as err:
                if name in ("anova", "lsd"):  # the paper's own tests must run
                    raise AnalysisError(f"index {index!r}: {err}") from err
                skipped.append({"index": index, "analysis": name, "reason": str(err)})
                continue
            if name in settings:
                settings[name][index] = table.attrs["settings"]
            tables[name].append(table.assign(index=index)[["index"] + [c for c in table.columns if c != "index"]])
    for name, parts in tables.items():
        r[name] = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=["index"])
    lsd = {t["index"].iloc[0]: t for t in tables["lsd"]}
    paired = r["paired"]  # the within-participant effect sizes of each method against the reference
    r["effect_sizes"] = (paired[(paired["A"] == reference) | (paired["B"] == reference)].reindex(
        columns=["index", "A", "B", "d_z", "d_z_ci_low", "d_z_ci_high", "g_av"]).reset_index(drop=True)
        if len(paired) else pd.DataFrame(columns=["index", "A", "B", "d_z", "d_z_ci_low", "d_z_ci_high", "g_av"]))
    r["mixed_variance"] = pd.DataFrame([{"index": index, **{k: s.get(k) for k in (
        "f_F", "f_df1", "f_df2", "f_p", "var_participant", "var_item", "var_residual", "slopes", "singular",
        "converged")}, **{f"var_{m}": v for m, v in (s.get("var_methods") or {}).items()}}
        for index, s in settings["mixed"].items()])
    r["skipped"] = pd.DataFrame(skipped, columns=["index", "analysis", "reason"])
    if participants is not None:
        r["exclusions"] = exclusion_table(participants)
    if "position" in responses.columns:
        r["balance"] = (responses.drop_duplicates(["participant", "sentence_id", "method"])
                        .pivot_table(index="method", columns="position", values="participant", aggfunc="count",
                                     fill_value=0).reindex(methods).reset_index())
        r["balance"].columns = [str(c) for c in r["balance"].columns]
    report.settings = {"scale": list(scale), "scale_source": scale_source, "unusable": unusable}
    write_blocks(report, responses, scores, lsd, reference, title, note, settings, names)
    if out is not None:
        _write(report, scores, lsd, reference, Path(out), {**names, "paired": r["paired"] if len(r["paired"]) else None,
                                                           "simulated": simulated_ratings(responses)})
    return report


MIN_PARTICIPANTS = 2  # below it no test is run: with one participant ratings are one person's, not a sample
# The mixed ordinal model's Laplace fit grows with the answers (a second for 2,000 of one index, about
# 40 s for 100,000 here: bench/bench_analysis.py); above this the report leaves it out and says
# so, the clustered ordinal model and the linear mixed model standing for it
ORDINAL_MIXED_LIMIT = 100_000


def too_large(items: pd.DataFrame):
    raise AnalysisError(f"{items['score'].notna().sum():,} answers are more than the report fits the mixed ordinal "
                        f"model to ({ORDINAL_MIXED_LIMIT:,}: about 40 s on a 2-core machine); call "
                        "analysis.ordinal_mixed_model(...) on them directly")


def usable_answers(responses: pd.DataFrame) -> tuple[pd.DataFrame, dict]:
    """The answered items (a score), and who and what was left out for having none: participants
    and methods whose every score is empty (counted in the report, never in its totals).

    >>> r = pd.DataFrame({"participant": ["a", "a", "b"], "method": ["m", "n", "m"], "score": [3, None, None]})
    >>> usable_answers(r)[1]
    {'participants': ['b'], 'methods': ['n'], 'items': 2}
    """
    answered = responses["score"].notna()
    left = {"participants": sorted(set(responses["participant"]) - set(responses.loc[answered, "participant"]), key=str),
            "methods": [m for m in pd.unique(responses["method"]) if m not in set(responses.loc[answered, "method"])],
            "items": int((~answered).sum())}
    if not answered.any():
        raise AnalysisError("no usable answers: every score is empty")
    return (responses if answered.all() else responses[answered].reset_index(drop=True)), left


def simulated_ratings(responses: pd.DataFrame) -> bool:
    """Whether every row comes from simulated participants (`simulate_ratings`' batch, or the ids
    `gesture-study simulate` gives its assignments): the figure then says so.

    >>> simulated_ratings(pd.DataFrame({"assignment": ["SIM-1", "SIM-2"]}))
    True
    >>> simulated_ratings(pd.DataFrame({"batch": ["b1", "simulated"]}))
    False
    """
    batch = responses["batch"].astype(str) if "batch" in responses.columns else None
    assignment = responses["assignment"].astype(str) if "assignment" in responses.columns else None
    return bool((batch is not None and (batch == "simulated").all())
                or (assignment is not None and assignment.str.startswith("SIM").all()))


def _write(report: Report, scores, lsd, reference, out: Path, names: dict):
    write_report(report, out, {"figure6": lambda: figure6(scores, lsd, reference=reference, **names)})


# the paper's: `analyze` itself; its simulated participants answer by `SimulationConfig.answer`
# (effects per index, in scale points added to the answers)
LIKERT = DesignAnalysis("likert", "score", "Gesture rating study",
                        answers=AnswerModel("scale points", (-4.0, 4.0), 0.0, SimulationConfig, per_index=True))
