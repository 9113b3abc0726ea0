"""Who is excluded from the analysis, and why: the rules with their thresholds in the study file's
[exclusions] table (copied into the plan).

Per participant (all their assignments together), each rule that applies adds its reason. The rule
every design shares: more than one assignment (`one_hit_per_worker`, a person seen in several is
excluded, all of them). The rest are the design's (`Design.exclusion_reasons`; the paper's Likert
design: attention checks, inconsistent and vague answers, watching too fast, `study.designs.likert`).
"""

from __future__ import annotations

from study.definitions import EXCLUSION_DEFAULTS
from study.designs import get_design


def exclusion_rules(plan) -> dict:
    """The plan's [exclusions] settings, the defaults of the shared rules and the design's filled in."""
    design = get_design(plan.design)
    defaults = {key: default for key, (_, default) in design.tables.get("exclusions", {}).items()}
    return {**EXCLUSION_DEFAULTS, **defaults, **plan.exclusions}


def exclusion_reasons(plan, assignments: list[dict], responses) -> dict[str, list[str]]:
    """participant -> the reasons they are excluded (empty: kept). `assignments`: rows of
    assignments.csv; `responses`: the tidy responses table (a DataFrame)."""
    rules = exclusion_rules(plan)
    count: dict[str, int] = {}
    for record in assignments:
        count[record["participant"]] = count.get(record["participant"], 0) + 1
    reasons = {p: [f"took part {n} times"] if rules["one_hit_per_worker"] and n > 1 else [] for p, n in count.items()}
    for participant, found in get_design(plan.design).exclusion_reasons(plan, assignments, responses, rules).items():
        reasons.setdefault(participant, []).extend(found)
    return {p: list(dict.fromkeys(found)) for p, found in reasons.items()}  # each reason once, in order
