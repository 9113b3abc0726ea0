"""Each study design's analysis under the name the study records (`study.json`'s `design`): the
registry `analyze` finds a design's analysis in, as the study side finds the design itself
(`study.designs`). The paper's Likert design is `analysis.report`'s own; the side-by-side designs'
live in `analysis.design_report`; another package adds one under the entry-point group
`gesture_study.analyses` (its value "module:attribute", a `DesignAnalysis`), a notebook with
`register_analysis`.

>>> sorted(analysis_names())[:2]
['appropriateness', 'likert']
>>> get_analysis("pairwise").measure
'preferred'
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from importlib import metadata
from typing import Callable

from analysis.errors import AnalysisError

GROUP = "gesture_study.analyses"
BUILTIN = {"likert": "analysis.report:LIKERT", "parallel": "analysis.design_report:PARALLEL",
           "appropriateness": "analysis.design_report:APPROPRIATENESS", "pairwise": "analysis.design_report:PAIRWISE"}


@dataclass(frozen=True)
class DesignAnalysis:
    """A design's analysis: `measure`, the responses' column it analyses; `title`, its report's
    default title; `blocks(responses, report, order, labels, colours, reference, seed)`, which adds
    the design's tables and blocks to `report` (an `analysis.reporting.Report`) and returns its
    figures (file name -> a function making the figure). The Likert design's is `analyze` itself
    (`blocks` None)."""

    name: str
    measure: str
    title: str
    blocks: Callable | None = None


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
