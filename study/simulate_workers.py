"""Simulated participants for a batch, written as the batch's platform writes its results, so a dry
run goes batch -> simulate -> ingest -> analyze with no crowd.

Attentive participants answer by an answer model (`model`: `analysis.SimulationConfig`, or anything
with its fields: base, method effects per index, participant, sentence, rating and item offsets,
noise), on the batch's own design: the design's `simulate` answers each slot's page as it is shown
(for the Likert design: its item order and flips, so the answers arrive flipped). Careless ones
(`inattentive`, a share) answer at random, mostly miss the checks, write one-word impressions and
rush through the videos.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import UserError
from study.designs import get_design
from study.platforms import get_platform
from study.submissions import BATCH_FIELD, Submission, page_fields


def simulate_results(plan, participants: int, out: str | Path, model, inattentive: float = 0.0,
                     seed: int = 0, kinds: tuple[str, ...] | None = None) -> Path:
    """Write `participants` simulated assignments (the published slots in order) to `out`, in the
    platform's results format; the careless among them (`inattentive`, a share) are of `kinds` in
    turn (the design's `careless_kinds`; default: its first, the caricature)."""
    slots = plan.published_slots()
    if not 1 <= participants <= len(slots):
        raise UserError(f"{{param}} must be 1 to {len(slots)} (the batch's slots)", param="participants")
    if not 0 <= inattentive <= 1:
        raise UserError(f"{{param}} is a share, 0 to 1, not {inattentive}", param="inattentive")
    design, platform = get_design(plan.design), get_platform(plan.platform)
    kinds = tuple(kinds or design.careless_kinds[:1])
    unknown = [k for k in kinds if k not in design.careless_kinds]
    if unknown:
        raise UserError(f"{{param}} {', '.join(unknown)}: the {plan.design} design's careless participants are "
                        f"{', '.join(design.careless_kinds)}", param="careless_kinds")
    rng = np.random.default_rng([seed, 0x51A])
    shared = design.simulation(plan, model, rng)
    tag = "".join(c for c in plan.batch_id[:6].upper() if c.isalnum())  # ids unique to this batch
    submissions, n_careless = [], 0
    for k in range(participants):
        slot = slots[k]
        kind = False
        if rng.random() < inattentive:  # careless, of the kinds in turn
            kind, n_careless = kinds[n_careless % len(kinds)], n_careless + 1
        answers, seconds = design.simulate(plan, slot, model, rng, True if kind == design.careless_kinds[0] else kind,
                                           shared)
        answers[BATCH_FIELD] = plan.batch_id  # as the page sends it
        submissions.append(Submission(participant=f"SIM{tag}W{k:05d}", assignment=f"SIM{tag}A{k:05d}", answers=answers,
                                      seconds=float(round(seconds)), task=f"SIM{tag}H{slot.number:05d}"))
    return platform.write_results(plan, submissions, Path(out), page_fields(plan, design, slots[0]))


def parse_effects(texts: list[str], methods: list[str], indexes: list[str],
                  limits: tuple[float, float] = (-4.0, 4.0)) -> dict[str, dict[str, float]]:
    """`[INDEX:]METHOD=POINTS` texts -> the answer model's effects (index -> method -> points,
    each within `limits`); without an index the effect applies to every index, and a method not
    named is left out (the model's default for it applies).

    >>> parse_effects(["proposed=0.5", "likeability:random=-0.25"], ["proposed", "random"],
    ...               ["anthropomorphism", "likeability"])["likeability"]
    {'proposed': 0.5, 'random': -0.25}
    """
    effects: dict[str, dict[str, float]] = {index: {} for index in indexes}
    for text in texts:
        target, equals, value = text.partition("=")
        index, _, method = target.rpartition(":")
        try:
            points = float(value)
        except ValueError:
            points = float("nan")
        if not equals or points != points or not limits[0] <= points <= limits[1]:
            raise UserError(f"{{param}} {text!r}: write [INDEX:]METHOD=POINTS with points between {limits[0]:g} and "
                            f"{limits[1]:g}, e.g. {methods[0]}={(limits[0] + limits[1]) / 2 + 0.4:g}", param="effects")
        if method not in methods:
            raise UserError(f"{{param}} {text!r}: no method {method!r} in this batch; its methods are "
                            f"{', '.join(methods)}", param="effects")
        if index and index not in indexes:
            raise UserError(f"{{param}} {text!r}: no index {index!r}; the indexes are {', '.join(indexes)}",
                            param="effects")
        for name in [index] if index else list(indexes):
            effects[name][method] = points
    return effects
