"""Statistics of a gesture rating study: reliability, ANOVA, post hoc tests, better models,
figures and the report. Imports no torch: plain pandas in, pandas out; every result carries the
settings that produced it in `.attrs["settings"]`.

>>> import analysis
>>> responses = analysis.simulate_ratings(participants=20, seed=3)
>>> scores = analysis.index_scores(responses)
>>> anthropomorphism = scores[scores["index"] == "anthropomorphism"]
>>> int(analysis.anova_oneway(anthropomorphism)["df2"].iloc[0])
195
"""

from analysis.anova import anova_oneway, eta_squared_ci, fisher_lsd, pairwise_effect_sizes
from analysis.data import (INDEXES, METHOD_COLOURS, METHODS, QUESTIONNAIRE, AnalysisError, check_responses,
                           index_scores, read_responses)
from analysis.figure import figure6, summary_table
from analysis.mixed import mixed_model
from analysis.ordinal import friedman_test, ordinal_model, wilcoxon_holm
from analysis.reliability import cronbach_alpha
from analysis.report import Report, analyze, apa_p
from analysis.simulate import PAPER_LIKE_EFFECTS, SimulationConfig, power_analysis, simulate_ratings

__all__ = ["INDEXES", "METHODS", "METHOD_COLOURS", "PAPER_LIKE_EFFECTS", "QUESTIONNAIRE", "AnalysisError", "Report",
           "SimulationConfig", "analyze", "anova_oneway", "apa_p", "check_responses", "cronbach_alpha", "eta_squared_ci",
           "figure6", "fisher_lsd", "friedman_test", "index_scores", "mixed_model", "ordinal_model",
           "pairwise_effect_sizes", "power_analysis", "read_responses", "simulate_ratings", "summary_table",
           "wilcoxon_holm"]
