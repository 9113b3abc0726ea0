"""The examples in the docstrings run and show what they say (pingouin's rule: every procedure
with a runnable example)."""

import doctest
import importlib

import pytest

MODULES = ["analysis.ordinal_mixed", "core.types", "core.paths", "study.counterbalance", "core.chunking", "model.pca", "model.seq2seq.generate", "analysis", "analysis.anova", "analysis.data",
           "analysis.figure", "analysis.reliability", "analysis.report", "analysis.reporting", "analysis.simulate", "robot_sim.nao", "robot_sim.lifting",
           "study.simulate_workers", "study.submissions", "study.questionnaire", "core.errors", "analysis.preference",
           "analysis.parallel", "analysis.appropriateness", "analysis.design_figures", "analysis.planning",
           "analysis.design_report", "analysis.designs", "study.designs.appropriateness", "analysis.repeated", "analysis.correction"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0
