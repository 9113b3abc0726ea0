"""The whole analysis of a Likert study in one call (the paper's design; a side-by-side design's
study goes to `analysis.design_report`): tables (CSV), Figure 6, and a report in Markdown and
HTML with APA-style sentences, written by `analysis.reporting`. `gesture-study analyze` runs it."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from analysis.anova import anova_oneway, fisher_lsd, pairwise_effect_sizes
from analysis.data import AnalysisError, StudyRecord, check_responses, index_scores, method_order, study_options
from analysis.designs import AnswerModel, DesignAnalysis, get_analysis
from analysis.figure import figure6, summary_table
from analysis.mixed import mixed_model
from analysis.ordinal import friedman_test, ordinal_model, wilcoxon_holm
from analysis.ordinal_mixed import ordinal_mixed_model
from analysis.reliability import cronbach_alpha
from analysis.repeated import paired_comparisons, rm_anova
from analysis.reporting import Report, apa_number, apa_p, check_out, exclusion_table, kept_responses, write_report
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
    responses = check_responses(responses, scale=scale)
    names = {"order": order, "labels": labels or {}, "colours": colours or {}, "indexes": indexes,
             "index_names": index_names or {}, "scale": scale}
    if participants is not None:
        responses = kept_responses(responses, participants, keep_excluded)
        note = " ".join(filter(None, [note, "Excluded participants are analysed too (keep_excluded)."
                                      if keep_excluded else "Only the kept participants are analysed."]))
    scores = index_scores(responses)
    methods = method_order(scores["method"], order)
    if reference not in methods:
        raise AnalysisError(f"no method {reference!r} in the responses to compare with; choose one of "
                            f"{', '.join(map(str, methods))}")
    report = Report()
    r = report.tables
    r["descriptives"] = summary_table(scores, order=order)
    tables = {name: [] for name in ("alpha", "rm_anova", "paired", "anova", "lsd", "effect_sizes", "mixed", "ordinal",
                                    "ordinal_mixed", "friedman", "wilcoxon")}
    settings = {"mixed": {}, "ordinal": {}, "ordinal_mixed": {}}
    skipped = []
    present = set(scores["index"])  # the study's order of the indexes (the figure's), everywhere
    index_order = [i for i in (indexes or []) if i in present] + sorted(present - set(indexes or []))
    r["descriptives"] = r["descriptives"].sort_values(
        "index", key=lambda column: column.map(index_order.index), kind="stable").reset_index(drop=True)
    for index in index_order:
        part = scores[scores["index"] == index]
        items = responses[responses["index"] == index]
        runs = {
            "alpha": lambda: cronbach_alpha(items).drop(columns="index"),
            "rm_anova": lambda: rm_anova(part, order=order),
            "paired": lambda: paired_comparisons(part, order=order, bayes_factors=bayes_factors),
            "anova": lambda: anova_oneway(part, order=order),
            "lsd": lambda: fisher_lsd(part, order=order),
            "effect_sizes": lambda: pairwise_effect_sizes(part, reference=reference, order=order),
            "mixed": lambda: mixed_model(part, reference=reference, order=order),
            "ordinal": lambda: ordinal_model(items, reference=reference, order=order),
            "ordinal_mixed": lambda: ordinal_mixed_model(items, reference=reference, order=order),
            "friedman": lambda: friedman_test(part, order=order),
            "wilcoxon": lambda: wilcoxon_holm(part, reference=reference, order=order),
        }
        for name, run in runs.items():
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
    r["mixed_variance"] = pd.DataFrame([{"index": index, **{k: s[k] for k in (
        "var_participant", "var_item", "var_residual", "wald_chi2", "wald_df", "wald_p", "converged")}}
        for index, s in settings["mixed"].items()])
    r["skipped"] = pd.DataFrame(skipped, columns=["index", "analysis", "reason"])
    if participants is not None:
        r["exclusions"] = exclusion_table(participants)
    if "position" in responses.columns:
        r["balance"] = (responses.drop_duplicates(["participant", "sentence_id", "method"])
                        .pivot_table(index="method", columns="position", values="participant", aggfunc="count",
                                     fill_value=0).reindex(methods).reset_index())
        r["balance"].columns = [str(c) for c in r["balance"].columns]
    _write_blocks(report, responses, scores, lsd, reference, title, note, settings, names)
    if out is not None:
        _write(report, scores, lsd, reference, Path(out), {**names, "paired": r["paired"] if len(r["paired"]) else None,
                                                           "simulated": simulated_ratings(responses)})
    return report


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


def _write_blocks(report, responses, scores, lsd, reference, title, note, settings, names):
    r, b = report.tables, report.blocks
    labels, index_names = names["labels"], names["index_names"]
    n_participants = responses["participant"].nunique()
    methods = method_order(scores["method"], names["order"])
    b.append(("h1", title))
    if note:
        b.append(("p", note))
    b.append(("p", f"{n_participants} participants, {scores.drop_duplicates(['participant', 'sentence_id', 'method']).shape[0]} "
                   f"ratings of {responses['sentence_id'].nunique()} sentences by {len(methods)} methods "
                   f"({', '.join(str(labels.get(m, m)) for m in methods)}); {len(responses)} answered items."))
    if "exclusions" in r:
        counts = r["exclusions"].set_index("reason")["participants"]
        b.append(("h2", "Participants"))
        b.append(("p", f"{int(counts['kept'] + counts['excluded (by any rule)'])} took part, {int(counts['kept'])} were "
                       "kept; excluded participants per rule (one may be excluded by several):"))
        b.append(("table", r["exclusions"]))
    if "balance" in r:
        b.append(("h2", "Design balance"))
        b.append(("p", "Ratings per method at each position in a participant's session (a balanced design has equal counts)."))
        b.append(("table", r["balance"]))
    b.append(("h2", "Reliability"))
    sentences = [f"{index_names.get(row['index'], row['index'])} {apa_number(row['alpha'])} "
                 f"[{apa_number(row['ci_low'])}, {apa_number(row['ci_high'])}]" for _, row in r["alpha"].iterrows()]
    b.append(("p", "Cronbach's alpha (95% CI): " + "; ".join(sentences) + "."))
    b.append(("h2", "Ratings"))
    b.append(("img", ("figure6.png", "Figure 6: each index's mean per method with within-participant 95% intervals "
                                     "(Cousineau-Morey); methods sharing no letter differ (paired t tests, Holm)")))
    b.append(("table", r["descriptives"]))
    if len(r["rm_anova"]):
        _primary_blocks(report, reference, names)
    b.append(("h2", "One-way ANOVA and Fisher's LSD (the paper's tests)"))
    b.append(("p", "As the paper reported them, for comparison: these treat every rating as independent, though each "
                   "participant rated every method (the primary analysis above does not)."))
    for _, row in r["anova"].iterrows():
        name = index_names.get(row["index"], row["index"])
        effect = "a significant" if row["p"] < 0.05 else "no significant"
        text = (f"{name.capitalize()}: {effect} effect of method, F({int(row['df1'])}, {int(row['df2'])}) = "
                f"{apa_number(row['F'])}, {apa_p(row['p'])}, eta squared = {apa_number(row['eta2'])} "
                f"(90% CI [{apa_number(row['eta2_ci_low'])}, {apa_number(row['eta2_ci_high'])}]).")
        pairs = lsd[row["index"]]
        versus = pairs[(pairs["A"] == reference) | (pairs["B"] == reference)]
        parts = []
        for _, pair in versus.iterrows():
            other = pair["B"] if pair["A"] == reference else pair["A"]
            parts.append(f"{labels.get(other, other)} {apa_p(pair['p'])}")
        if parts:
            text += f" Fisher's LSD, {labels.get(reference, reference)} against " + ", ".join(parts) + "."
        b.append(("p", text))
    b.append(("table", r["anova"][["index", "F", "df1", "df2", "p", "eta2", "eta2_ci_low", "eta2_ci_high", "mse"]]))
    b.append(("table", r["lsd"][["index", "A", "B", "diff", "se", "t", "df", "p", "lsd", "significant"]]))
    b.append(("h2", "Beyond the paper"))
    b.append(("p", "Linear mixed model with random intercepts for participants and sentences (REML); contrasts against "
                   f"{labels.get(reference, reference)}; t tests with Satterthwaite's degrees of freedom (as lmerTest), "
                   "a Wald test of the method effect."))
    for _, row in r["mixed_variance"].iterrows():
        b.append(("p", f"{index_names.get(row['index'], row['index']).capitalize()}: method effect chi2({int(row['wald_df'])}) = "
                       f"{apa_number(row['wald_chi2'])}, {apa_p(row['wald_p'])}; variance participant "
                       f"{apa_number(row['var_participant'])}, sentence {apa_number(row['var_item'])}, residual "
                       f"{apa_number(row['var_residual'])}."))
    b.append(("table", r["mixed"]))
    b.append(("p", "Cumulative-link (ordinal, logit) model of the item answers, standard errors clustered by participant; "
                   "estimates are log odds of a higher answer than under the reference."))
    for index, fit in settings["ordinal"].items():
        b.append(("p", f"{index_names.get(index, index).capitalize()}: likelihood ratio chi2({fit['lr_df']}) = "
                       f"{apa_number(fit['lr_chi2'])}, {apa_p(fit['lr_p'])}."))
    columns = ["index", "term", "estimate", "se", "z", "p", "odds_ratio"]
    b.append(("table", r["ordinal"].reindex(columns=columns)))
    b.append(("p", "Cumulative-link mixed model of the item answers (as R's ordinal::clmm, the Laplace approximation): "
                   "random intercepts for participants and for sentences, so estimates are log odds of a higher answer "
                   "for one participant and sentence."))
    for index, fit in settings["ordinal_mixed"].items():
        b.append(("p", f"{index_names.get(index, index).capitalize()}: likelihood ratio chi2({fit['lr_df']}) = "
                       f"{apa_number(fit['lr_chi2'])}, {apa_p(fit['lr_p'])}; variance participant "
                       f"{apa_number(fit['var_participant'])}, sentence {apa_number(fit['var_item'])}"
                       + ("" if fit["converged"] else "; the optimizer did not converge") + "."))
    b.append(("table", r["ordinal_mixed"].reindex(columns=columns)))
    b.append(("p", "Nonparametric: Friedman's test on each participant's mean per method, then Wilcoxon signed-rank tests "
                   "against the reference with Holm's correction."))
    b.append(("table", r["friedman"]))
    b.append(("table", r["wilcoxon"]))
    b.append(("p", "Effect sizes: Hedges' g against the reference with 95% confidence intervals."))
    b.append(("table", r["effect_sizes"]))
    if len(r["skipped"]):
        b.append(("h2", "Not run"))
        b.append(("p", "These analyses could not run on these data; the reasons:"))
        b.append(("table", r["skipped"]))


def _primary_blocks(report, reference, names) -> None:
    """The primary analysis: within participants, as the design calls for."""
    r, b = report.tables, report.blocks
    index_names = names["index_names"]
    complete, missing = int(r["rm_anova"]["n"].min()), int(r["rm_anova"]["left_out"].max())
    b.append(("h2", "Primary analysis: within participants"))
    b.append(("p", "Every participant rated every method, so the ratings are within participants: each participant "
                   "counts once per method (the mean of their ratings of it), the method effect is tested against "
                   "the participant x method interaction (repeated-measures ANOVA; Mauchly's test of sphericity, "
                   "with the Greenhouse-Geisser and Huynh-Feldt corrections), and pairs of methods are compared on "
                   "each participant's difference (paired t tests, Holm; p_tukey: the Tukey-style alternative on "
                   "the ANOVA's error term), each with its 95% confidence interval and d_z. "
                   f"{complete} participants rated every method"
                   + (f"; {missing} who did not are left out." if missing else ".")))
    for _, row in r["rm_anova"].iterrows():
        name = index_names.get(row["index"], row["index"])
        effect = "a significant" if row["p_gg"] < 0.05 else "no significant"
        text = (f"{name.capitalize()}: {effect} effect of method, F({int(row['df1'])}, {int(row['df2'])}) = "
                f"{apa_number(row['F'])}, {apa_p(row['p'])}; Greenhouse-Geisser epsilon = {apa_number(row['eps_gg'])}, "
                f"{apa_p(row['p_gg'])}; partial eta squared = {apa_number(row['np2'])}, generalised "
                f"{apa_number(row['ng2'])}; Mauchly's W = {apa_number(row['mauchly_w'])}, {apa_p(row['mauchly_p'])}.")
        pairs = r["paired"][(r["paired"]["index"] == row["index"]) & r["paired"]["significant"]]
        if len(pairs):
            text += " Pairs differing (Holm): " + ", ".join(
                f"{names['labels'].get(p['A'], p['A'])} - {names['labels'].get(p['B'], p['B'])} "
                f"{apa_number(p['diff'])} [{apa_number(p['ci_low'])}, {apa_number(p['ci_high'])}]"
                for _, p in pairs.iterrows()) + "."
        b.append(("p", text))
    b.append(("table", r["rm_anova"][["index", "F", "df1", "df2", "p", "eps_gg", "p_gg", "eps_hf", "p_hf", "mauchly_w",
                                      "mauchly_p", "np2", "ng2", "n"]]))
    columns = ["index", "A", "B", "diff", "ci_low", "ci_high", "t", "df", "p_unc", "p_holm", "p_tukey", "d_z"]
    if "bf10" in r["paired"].columns:
        b.append(("p", "BF10: each pair's JZS Bayes factor for a difference against none (Cauchy prior, scale 0.707; "
                       "pingouin's bayesfactor_ttest, which agrees with JASP): above 3 moderate, above 10 strong "
                       "evidence of a difference; below 1/3 moderate evidence of none."))
        columns.append("bf10")
    b.append(("table", r["paired"][columns]))


def _write(report: Report, scores, lsd, reference, out: Path, names: dict):
    write_report(report, out, {"figure6": lambda: figure6(scores, lsd, reference=reference, **names)})


# the paper's: `analyze` itself; its simulated participants answer by `SimulationConfig.answer`
# (effects per index, in scale points added to the answers)
LIKERT = DesignAnalysis("likert", "score", "Gesture rating study",
                        answers=AnswerModel("scale points", (-4.0, 4.0), 0.0, SimulationConfig, per_index=True))
