"""Each study design's analysis under the name the study records (`study.json`'s `design`): the
registry `analyze` finds a design's analysis in, as the study side finds the design itself
(`study.designs`). The paper's Likert design is `analysis.report`'s own; the side-by-side designs'
live in `analysis.design_report`; another package adds one under the entry-point group
`gesture_study.analyses` (its value "module:attribute", a `DesignAnalysis`), a notebook with
`register_analysis`. A design's analysis carries its answer model too (`AnswerModel`): how its
simulated participants answer, one model for `gesture-study simulate` and for power by simulation.

>>> sorted(analysis_names())[:2]
['appropriateness', 'likert']
>>> get_analysis("pairwise").measure
'preferred'
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from importlib import metadata
from typing import Any, Callable

from analysis.errors import AnalysisError

__all__ = [  # what `analysis` offers of this module
    "AnswerModel", "DesignAnalysis", "analysis_names", "get_analysis", "register_analysis",
    "unregister_analysis"]

GROUP = "gesture_study.analyses"
BUILTIN = {"likert": "analysis.report:LIKERT", "parallel": "analysis.design_report:PARALLEL",
           "appropriateness": "analysis.design_report:APPROPRIATENESS", "pairwise": "analysis.design_report:PAIRWISE"}


@dataclass(frozen=True)
class AnswerModel:
    """How a design's simulated participants answer: the one model both `gesture-study simulate`
    (page by page, through the study design's `simulate`) and power by simulation (a whole study's
    tidy table at once) draw from.

    `unit`, `limits`, `unnamed`: what an effect given as `--effects METHOD=X` is for this design
    (in words), the lowest and highest X, and the effect of a method given none. `settings()`: the
    model's settings with their defaults, an object with `effects` (index -> method -> X where
    `per_index`, else method -> X) and `noise_sd`. A design whose pages `analysis.DesignSimulation`
    simulates also gives `answer(settings, means, person, page, rng)`, the answers to pages showing
    methods of effects `means` (the last axis: a page's videos) to a participant and on a page with
    standard-normal offsets `person` and `page` (arrays, broadcast); `table(settings)`, a whole
    simulated study's tidy table as its analysis reads it; `test(table)`, its pairwise test
    (columns A, B, p_holm), which power by simulation counts."""

    unit: str
    limits: tuple[float, float]
    unnamed: float
    settings: Callable[[], Any]
    per_index: bool = False
    defaults: dict | None = None  # DesignSimulation's: effects, participant_sd, noise_sd
    answer: Callable | None = None
    table: Callable | None = None
    test: Callable | None = None


@dataclass(frozen=True)
class DesignAnalysis:
    """A design's analysis: `measure`, the responses' column it analyses; `title`, its report's
    default title; `blocks(responses, report, order, labels, colours, reference, seed)`, which adds
    the design's tables and blocks to `report` (an `analysis.reporting.Report`) and returns its
    figures (file name -> a function making the figure); `answers`, its simulated participants'
    `AnswerModel` (None: the design cannot be simulated). The Likert design's is `analyze` itself
    (`blocks` None)."""

    name: str
    measure: str
    title: str
    blocks: Callable | None = None
    answers: AnswerModel | None = None


_REGISTERED: dict[str, DesignAnalysis] = {}


def register_analysis(analysis: DesignAnalysis) -> DesignAnalysis:
    """Make `analysis` known by its name, for this process (a name taken is replaced)."""
    if not isinstance(analysis, DesignAnalysis):
        raise AnalysisError(f"register_analysis takes a DesignAnalysis, not {type(analysis).__name__}")
    _REGISTERED[analysis.name] = analysis
    return analysis


def unregister_analysis(name: str) -> None:
    """Forget a design's analysis registered in this process (the built-in and installed stay)."""
    _REGISTERED.pop(name, None)


def analysis_names() -> tuple[str, ...]:
    """Every design with an analysis: the built-in, the registered and the installed ones."""
    installed = [e.name for e in metadata.entry_points(group=GROUP)]
    return tuple(dict.fromkeys([*BUILTIN, *_REGISTERED, *installed]))


def get_analysis(name: str) -> DesignAnalysis:
    """The analysis of the design called `name`; an AnalysisError naming those there are."""
    if name in _REGISTERED:
        return _REGISTERED[name]
    target = BUILTIN.get(name) or next((e.value for e in metadata.entry_points(group=GROUP) if e.name == name), None)
    if target is None:
        raise AnalysisError(f"no analysis of a {name!r} design; designs with one: {', '.join(analysis_names())} "
                            "(a package adds one under the entry points gesture_study.analyses)")
    module, _, attribute = target.partition(":")
    found = getattr(importlib.import_module(module), attribute)
    if not isinstance(found, DesignAnalysis) or found.name != name:
        raise AnalysisError(f"{target} is not the DesignAnalysis of {name!r}")
    return found
