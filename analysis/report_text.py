"""The Likert report's text: what `analyze` found, as the blocks of `analysis.reporting.Report`
(headings, APA-style sentences, tables, the figure). Each section is written only where its
analysis ran (a table the data did not allow is listed under "Not run" with its reason), and each
says what a reviewer asks of it: the unit of each procedure, the df a corrected p belongs to, the
family a correction runs over, and which tests treat ratings as independent."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

from analysis.data import method_order
from analysis.reporting import apa_number, apa_p

VALIDITY = Path(__file__).with_name("validity.json")  # written by `docs/measure.py validity`

__all__: list[str] = []  # the report's own: `analyze` writes it


PAPER_TESTS = ["one-way ANOVA (the paper's)", "Fisher's LSD (the paper's; any pair)"]


def write_blocks(report, responses, scores, lsd, reference, title, note, settings, names) -> None:
    """Fill `report.blocks` from its tables (`settings`: each model's settings per index)."""
    b = report.blocks
    b.append(("h1", title))
    if note:
        b.append(("p", note))
    _head(report, responses, scores, names)
    _participants(report)
    _reliability(report, names)
    _ratings(report)
    if len(report.tables["rm_anova"]):
        _primary(report, names)
    if len(report.tables["anova"]):
        _paper(report, lsd, reference, names)
    b.append(("h2", "Beyond the paper"))
    _mixed(report, reference, names)
    _ordinal(report, settings, names)
    _nonparametric(report)
    if len(report.tables["skipped"]):
        b.append(("h2", "Not run"))
        b.append(("p", "These analyses could not run on these data; the reasons:"))
        b.append(("table", report.tables["skipped"]))


@cache
def _validity() -> dict:
    return json.loads(VALIDITY.read_text(encoding="utf-8")) if VALIDITY.is_file() else {"rates": {}}


def measured_rates(design: str, tests: list[str]) -> str:
    """The measured false-positive rates of `tests` where they exceed 5% beyond Monte Carlo error
    (bench/bench_validity.py, docs/measured/validity.md), as a clause; "" where none does."""
    found = _validity()
    parts = [f"{test} in {entry['rate']:.0%} ({_case(case)})" for key, entry in sorted(found["rates"].items())
             for d, case, test in [key.split("|")] if d == design and test in tests and "power" not in case]
    if not parts:
        return ""
    return (f"in simulated studies of {found.get('participants', 20)} participants with no effect, these tests "
            "found one more often than their 5%: " + "; ".join(parts) + " (docs/measured/validity.md)")


def _case(case: str) -> str:
    return "the toolkit's answer model" if case == "no effect" else case.removeprefix("no effect, ")


def caveat(design: str, tests: list[str]) -> list[tuple[str, str]]:
    """A paragraph saying which of `tests` exceeded their level in the validity table, if any."""
    measured = measured_rates(design, tests)
    return [("p", "Read with care: " + measured + ".")] if measured else []


def _name(names, index) -> str:
    return str(names["index_names"].get(index, index))


def _label(names, method) -> str:
    return str(names["labels"].get(method, method))


def _head(report, responses, scores, names) -> None:
    b = report.blocks
    methods = method_order(scores["method"], names["order"])
    ratings = scores.drop_duplicates(["participant", "sentence_id", "method"]).shape[0]
    b.append(("p", f"{responses['participant'].nunique()} participants, {ratings} ratings of "
                   f"{responses['sentence_id'].nunique()} sentences by {len(methods)} methods "
                   f"({', '.join(_label(names, m) for m in methods)}); {len(responses)} answered items."))
    low, high = report.settings["scale"]
    source = report.settings["scale_source"]
    b.append(("p", f"Answers on a {low:g}-{high:g} scale ({source}"
                   + ("; give the study's with scale= or --scale LOW HIGH" if "inferred" in source else "") + ")."))
    unusable = report.settings["unusable"]
    left = [f"{len(unusable[k])} {k[:-1] if len(unusable[k]) == 1 else k} with no usable answers "
            f"({', '.join(map(str, unusable[k][:5]))}{' ...' if len(unusable[k]) > 5 else ''})"
            for k in ("participants", "methods") if unusable[k]]
    if unusable["items"]:
        left.append(f"{unusable['items']} unanswered item(s)")
    if left:
        b.append(("p", "Left out: " + "; ".join(left) + "."))


def _participants(report) -> None:
    r, b = report.tables, report.blocks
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


def _reliability(report, names) -> None:
    r, b = report.tables, report.blocks
    if not len(r["alpha"]):
        return
    b.append(("h2", "Reliability"))
    sentences = [f"{_name(names, row['index'])} {apa_number(row['alpha'])} "
                 f"[{apa_number(row['ci_low'])}, {apa_number(row['ci_high'])}]" for _, row in r["alpha"].iterrows()]
    b.append(("p", "Cronbach's alpha of each index's items, each rating (one participant's answers about one video) "
                   "a case; its 95% interval by a bootstrap over participants, as a participant's ratings are not "
                   "independent: " + "; ".join(sentences) + "."))


def _ratings(report) -> None:
    b = report.blocks
    b.append(("h2", "Ratings"))
    b.append(("img", ("figure6.png", "Figure 6: each index's mean per method with within-participant 95% intervals "
                                     "(Cousineau-Morey); methods sharing no letter differ (paired t tests, Holm)")))
    b.append(("table", report.tables["descriptives"]))


def _primary(report, names) -> None:
    """The primary analysis: within participants, as the design calls for."""
    r, b = report.tables, report.blocks
    complete, missing = int(r["rm_anova"]["n"].min()), int(r["rm_anova"]["left_out"].max())
    b.append(("h2", "Primary analysis: within participants"))
    b.append(("p", "Every participant rated every method, so the ratings are within participants: each participant "
                   "counts once per method (the mean of their ratings of it), the method effect is tested against "
                   "the participant x method interaction (repeated-measures ANOVA; Mauchly's test of sphericity; "
                   "the p reported is Greenhouse-Geisser corrected, with its corrected df), and pairs of methods "
                   "are compared on each participant's difference (paired t tests; Holm's correction over the "
                   "pairs of one index, each index its own family; p_tukey: the Tukey-style alternative on the "
                   "ANOVA's error term), each with its 95% confidence interval and the within-participant effect "
                   "sizes d_z (with its exact interval) and g_av (Lakens 2013). "
                   f"{complete} participants rated every method"
                   + (f"; {missing} who did not are left out." if missing else ".")))
    for _, row in r["rm_anova"].iterrows():
        effect = "a significant" if row["p_gg"] < 0.05 else "no significant"
        eps = row["eps_gg"]
        text = (f"{_name(names, row['index']).capitalize()}: {effect} effect of method, F({row['df1'] * eps:.2f}, "
                f"{row['df2'] * eps:.2f}) = {apa_number(row['F'])}, {apa_p(row['p_gg'])} (Greenhouse-Geisser, "
                f"epsilon = {apa_number(eps)}; uncorrected F({int(row['df1'])}, {int(row['df2'])}), {apa_p(row['p'])}); "
                f"partial eta squared = {apa_number(row['np2'])}, generalised {apa_number(row['ng2'])}; Mauchly's "
                f"W = {apa_number(row['mauchly_w'])}, {apa_p(row['mauchly_p'])}.")
        pairs = r["paired"][(r["paired"]["index"] == row["index"]) & r["paired"]["significant"]]
        if len(pairs):
            text += " Pairs differing (Holm): " + ", ".join(
                f"{_label(names, p['A'])} - {_label(names, p['B'])} {apa_number(p['diff'])} "
                f"[{apa_number(p['ci_low'])}, {apa_number(p['ci_high'])}], d_z = {apa_number(p['d_z'])}"
                for _, p in pairs.iterrows()) + "."
        b.append(("p", text))
    b.append(("table", r["rm_anova"][["index", "F", "df1", "df2", "p", "eps_gg", "p_gg", "eps_hf", "p_hf", "mauchly_w",
                                      "mauchly_p", "np2", "ng2", "n"]]))
    b.extend(caveat("likert", ["rm-ANOVA, Greenhouse-Geisser (the primary test)", "paired t tests, Holm (any pair)",
                               "paired, Tukey-style (any pair)"]))
    columns = ["index", "A", "B", "diff", "ci_low", "ci_high", "t", "df", "p_unc", "p_holm", "p_tukey", "d_z",
               "d_z_ci_low", "d_z_ci_high", "g_av"]
    if "bf10" in r["paired"].columns:
        b.append(("p", "BF10: each pair's JZS Bayes factor for a difference against none (Cauchy prior, scale 0.707; "
                       "pingouin's bayesfactor_ttest, which agrees with JASP): above 3 moderate, above 10 strong "
                       "evidence of a difference; below 1/3 moderate evidence of none."))
        columns.append("bf10")
    b.append(("table", r["paired"][columns]))


def _paper(report, lsd, reference, names) -> None:
    r, b = report.tables, report.blocks
    b.append(("h2", "One-way ANOVA and Fisher's LSD (the paper's tests)"))
    b.append(("p", "As the paper reported them, for comparison only: these treat every rating as independent, though "
                   "each participant rated every method (the primary analysis above does not), so they are not "
                   "valid tests of this design"
                   + (": " + measured if (measured := measured_rates("likert", PAPER_TESTS)) else "") + "."))
    for _, row in r["anova"].iterrows():
        effect = "a significant" if row["p"] < 0.05 else "no significant"
        text = (f"{_name(names, row['index']).capitalize()}: {effect} effect of method, F({int(row['df1'])}, "
                f"{int(row['df2'])}) = {apa_number(row['F'])}, {apa_p(row['p'])}, eta squared = "
                f"{apa_number(row['eta2'])} (90% CI [{apa_number(row['eta2_ci_low'])}, "
                f"{apa_number(row['eta2_ci_high'])}]).")
        pairs = lsd.get(row["index"])
        if pairs is not None:
            versus = pairs[(pairs["A"] == reference) | (pairs["B"] == reference)]
            parts = [f"{_label(names, p['B'] if p['A'] == reference else p['A'])} {apa_p(p['p'])}"
                     for _, p in versus.iterrows()]
            if parts:
                text += f" Fisher's LSD, {_label(names, reference)} against " + ", ".join(parts) + "."
        b.append(("p", text))
    b.append(("table", r["anova"][["index", "F", "df1", "df2", "p", "eta2", "eta2_ci_low", "eta2_ci_high", "mse"]]))
    if len(r["lsd"]):
        b.append(("table", r["lsd"][["index", "A", "B", "diff", "se", "t", "df", "p", "lsd", "significant"]]))


def _mixed(report, reference, names) -> None:
    r, b = report.tables, report.blocks
    if not len(r["mixed"]):
        return
    b.append(("p", "Linear mixed model of the ratings (REML) with random intercepts for participants and sentences "
                   "and random slopes for method by participant (each method its own participant variance, so a "
                   "method whose ratings spread more is not tested against the others' error); contrasts against "
                   f"{_label(names, reference)} by t, the method effect by F, both with Satterthwaite's degrees of "
                   "freedom (as lmerTest's summary and type III anova)."))
    for _, row in r["mixed_variance"].iterrows():
        methods = [c for c in r["mixed_variance"].columns if c.startswith("var_") and c not in (
            "var_participant", "var_item", "var_residual")]
        slopes = ("; per method " + ", ".join(f"{_label(names, c[4:])} {apa_number(row[c])}" for c in methods
                                              if row[c] == row[c]) if row["slopes"] else "; intercepts only")
        b.append(("p", f"{_name(names, row['index']).capitalize()}: method effect F({int(row['f_df1'])}, "
                       f"{row['f_df2']:.1f}) = {apa_number(row['f_F'])}, {apa_p(row['f_p'])}; variance participant "
                       f"{apa_number(row['var_participant'])}, sentence {apa_number(row['var_item'])}, residual "
                       f"{apa_number(row['var_residual'])}{slopes}"
                       + ("; a variance at zero (singular fit: the data do not support it)" if row["singular"] else "")
                       + ("" if row["converged"] else "; the optimizer did not converge") + "."))
    b.append(("table", r["mixed"]))
    b.extend(caveat("likert", ["mixed model: F, Satterthwaite", "mixed model: each contrast, t"]))


def _ordinal(report, settings, names) -> None:
    r, b = report.tables, report.blocks
    if len(r["ordinal"]):
        b.append(("p", "Cumulative-link (ordinal, logit) model of the item answers, standard errors clustered by "
                       "participant (the sandwich); estimates are log odds of a higher answer than under the "
                       "reference, each tested by t on the participants less one; the method effect by the "
                       "small-sample Wald F on the clustered covariance (a likelihood ratio test would take every "
                       "answer as independent, which they are not)."))
        for index, fit in settings["ordinal"].items():
            b.append(("p", f"{_name(names, index).capitalize()}: " + _wald(fit) + _separation(fit)))
        b.append(("table", r["ordinal"].reindex(columns=["index", "term", "estimate", "se", "t", "df", "p",
                                                         "odds_ratio"])))
        b.extend(caveat("likert", ["ordinal model: Wald F on the clustered covariance",
                                   "ordinal model: each contrast, clustered t"]))
    if len(r["ordinal_mixed"]):
        b.append(("p", "Cumulative-link mixed model of the item answers (as R's ordinal::clmm, the Laplace "
                       "approximation): random intercepts for participants, for sentences and for each rating (the "
                       "items of one rating share its impression), so estimates are log odds of a higher answer "
                       "for one participant, sentence and rating; the method effect by the likelihood ratio."))
        for index, fit in settings["ordinal_mixed"].items():
            test = ("no test: " + fit["lr_note"] if fit.get("lr_p") is None else
                    f"likelihood ratio chi2({fit['lr_df']}) = {apa_number(fit['lr_chi2'])}, {apa_p(fit['lr_p'])}")
            variances = ", ".join(f"{what} {apa_number(fit[key])}" for what, key in (
                ("participant", "var_participant"), ("sentence", "var_item"), ("rating", "var_rating")) if key in fit)
            b.append(("p", f"{_name(names, index).capitalize()}: {test}; variance {variances}"
                           + ("" if fit["converged"] else "; the optimizer did not converge") + "." + _separation(fit)))
        b.append(("table", r["ordinal_mixed"].reindex(columns=["index", "term", "estimate", "se", "z", "p",
                                                               "odds_ratio"])))
        b.extend(caveat("likert", ["mixed ordinal model: likelihood ratio", "mixed ordinal model: each contrast, z"]))


def _wald(fit) -> str:
    if fit.get("wald_test") == "F":
        return (f"method effect F({fit['wald_df1']}, {fit['wald_df2']}) = {apa_number(fit['wald_F'])}, "
                f"{apa_p(fit['wald_p'])}.")
    if fit.get("wald_test") == "chi2":
        return f"method effect chi2({fit['wald_df']}) = {apa_number(fit['wald_chi2'])}, {apa_p(fit['wald_p'])}."
    return f"no test of the method effect: {fit.get('wald_note', 'not computed')}."


def _separation(fit) -> str:
    if not fit.get("separation"):
        return ""
    return (" Separation: " + "; ".join(fit["separation"]) + "; such a method's estimate is infinite and has no "
            "standard error (the nonparametric tests below still compare it).")


def _nonparametric(report) -> None:
    r, b = report.tables, report.blocks
    if not len(r["friedman"]) and not len(r["wilcoxon"]):
        return
    b.append(("p", "Nonparametric: Friedman's test on each participant's mean per method, then Wilcoxon signed-rank "
                   "tests of each method against the reference (exact below 50 pairs without zeros or ties, else "
                   "the normal approximation without continuity correction, as R's wilcox.test(correct = FALSE)), "
                   "with Holm's correction over the comparisons of one index."))
    for name in ("friedman", "wilcoxon"):
        if len(r[name]):
            b.append(("table", r[name]))
    b.extend(caveat("likert", ["Friedman", "Wilcoxon against the reference, Holm (any)"]))
