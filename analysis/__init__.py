"""Statistics of a gesture rating study: reliability, ANOVA, post hoc tests, better models,
figures and the report; and of the field's other designs (parallel sliders, matched/mismatched
appropriateness, pairwise preference: `parallel`, `appropriateness`, `preference`, their figures
in `design_figures`, planning their size in `planning`). Imports no torch: plain pandas in,
pandas out; every result carries the settings that produced it in `.attrs["settings"]`.

>>> import analysis
>>> responses = analysis.simulate_ratings(participants=20, seed=3)
>>> scores = analysis.index_scores(responses)
>>> anthropomorphism = scores[scores["index"] == "anthropomorphism"]
>>> int(analysis.anova_oneway(anthropomorphism)["df2"].iloc[0])
195
"""

import importlib

# Names load their module on first use (PEP 562), so `import analysis` and its error type stay
# light for the command line; pingouin alone takes about 2 s to import.
_WHERE = {
    "anova_oneway": "anova", "eta_squared_ci": "anova", "fisher_lsd": "anova", "pairwise_effect_sizes": "anova",
    "AnalysisError": "errors", "check_responses": "data", "index_scores": "data", "method_order": "data",
    "read_responses": "data", "read_study": "data", "StudyRecord": "data",
    "figure6": "figure", "save_figure": "figure", "summary_table": "figure", "mixed_model": "mixed",
    "friedman_test": "ordinal", "ordinal_model": "ordinal", "wilcoxon_holm": "ordinal",
    "ordinal_mixed_model": "ordinal_mixed",
    "DesignSimulation": "planning", "design_power": "planning", "participants_needed": "planning",
    "simulate_design": "planning", "true_effects": "planning",
    "appropriateness_pairs": "appropriateness", "appropriateness_summary": "appropriateness",
    "bradley_terry": "preference", "preference_tests": "preference", "ranking_agreement": "preference",
    "analyze_design": "design_report", "judgements": "design_report",
    "DesignAnalysis": "designs", "analysis_names": "designs", "get_analysis": "designs", "register_analysis": "designs",
    "page_wilcoxon": "parallel", "rating_summary": "parallel", "significance_matrix": "parallel",
    "paired_comparisons": "repeated", "participant_means": "repeated", "rm_anova": "repeated",
    "cronbach_alpha": "reliability", "Report": "reporting", "analyze": "report", "apa_p": "reporting",
    "PAPER_LIKE_EFFECTS": "simulate", "PAPER_LIKE_ITEMS": "simulate", "PAPER_LIKE_METHODS": "simulate",
    "SimulationConfig": "simulate", "power_analysis": "simulate",
    "simulate_ratings": "simulate",
}
__all__ = sorted(_WHERE)


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module 'analysis' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"analysis.{_WHERE[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
