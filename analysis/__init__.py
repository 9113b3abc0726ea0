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

import ast
import importlib
from functools import cache
from pathlib import Path

# Names load their module on first use (PEP 562), so `import analysis` and its error type stay
# light for the command line (pingouin alone takes about 2 s to import). Which module offers a
# name is each module's own `__all__`, read from its source, so a new procedure joins by being
# listed there.


@cache
def _where() -> dict[str, str]:
    """name -> the module of this package whose `__all__` lists it (read without importing it)."""
    where: dict[str, str] = {}
    for path in sorted(Path(__file__).parent.glob("[!_]*.py")):
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets):
                for name in ast.literal_eval(node.value):
                    if name in where:
                        raise ImportError(f"analysis.{path.stem} and analysis.{where[name]} both offer {name!r}")
                    where[name] = path.stem
    return where


def __getattr__(name):
    if name == "__all__":
        return sorted(_where())
    if name not in _where():
        raise AttributeError(f"module 'analysis' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"analysis.{_where()[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(_where())
