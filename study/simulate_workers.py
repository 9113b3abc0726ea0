"""Simulated crowd workers for a batch, written as MTurk batch results, so a dry run goes
batch -> simulate -> ingest -> analyze with no crowd.

Attentive workers answer by the model of `analysis.simulate_ratings` (its `SimulationConfig`:
base, method effects per index, participant, sentence, rating and item offsets, noise), on the
batch's own design: each slot's sentences, method orders, item order and flips, so the answers
arrive flipped as the page shows them. Inattentive workers (`inattentive`, a share) answer at
random, mostly miss the checks, write one-word impressions and rush through the videos.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from analysis.simulate import SimulationConfig
from core.errors import UserError
from core.paths import atomic_output
from study.batch_plan import published_slots
from study.pilot import RESULT_COLUMNS, answer_fields
from study.questionnaire import table_ii


def simulate_results(plan: dict, participants: int, out: str | Path, config: SimulationConfig | None = None,
                     inattentive: float = 0.0, seed: int = 0) -> Path:
    """Write `participants` simulated assignments (slots 0, 1, ...) to `out` (CSV)."""
    config = config or SimulationConfig()
    slots = published_slots(plan)
    if not 1 <= participants <= len(slots):
        raise UserError(f"--participants must be 1 to {len(slots)} (the batch's slots)")
    if not 0 <= inattentive <= 1:
        raise UserError(f"--inattentive is a share, 0 to 1, not {inattentive}")
    rng = np.random.default_rng([seed, 0x51A])
    items = {item.field: item for item in table_ii()}
    item_offset = {f: rng.normal(0, config.item_sd) for f in items}
    sentence_offset = {s["id"]: rng.normal(0, config.sentence_sd) for s in plan["sentences"]}
    fields = list(answer_fields(plan, slots[0]))
    tag = "".join(c for c in (plan.get("batch_id") or "")[:6].upper() if c.isalnum())  # ids unique to this batch
    columns = RESULT_COLUMNS + ["Input.slot"] + [f"Answer.{f}" for f in fields] + ["Approve", "Reject"]
    rows = []
    for k in range(participants):
        slot = slots[k]
        careless = rng.random() < inattentive
        person = rng.normal(0, config.participant_sd)
        answers = {"slot": str(slot["slot"])}
        for trial in slot["trials"]:
            impressions = {index: rng.normal(0, config.rating_sd)  # sorted: a set's order changes between runs
                           for index in sorted({items[f].index for f in slot["items"]})}
            for field_name, flipped in zip(slot["items"], slot["flipped"]):
                index = items[field_name].index
                if careless:
                    score = int(rng.integers(1, 6))
                else:
                    latent = (config.base + config.effects.get(index, {}).get(trial["method"], 0.0) + person
                              + sentence_offset[trial["sentence_id"]] + impressions[index] + item_offset[field_name]
                              + rng.normal(0, config.noise_sd))
                    score = int(np.clip(np.rint(latent), 1, 5))
                answers[f"v{trial['position']}_{field_name}"] = str(6 - score if flipped else score)
            watched = trial["duration"] * (rng.uniform(0.2, 0.6) if careless else rng.uniform(1.05, 1.6))
            answers[f"v{trial['position']}_seconds"] = f"{watched:.1f}"
            answers[f"v{trial['position']}_plays"] = "1"
            if plan["impressions"]:
                answers[f"v{trial['position']}_impression"] = (
                    "ok" if careless else f"the gestures of video {trial['position']} looked {rng.choice(WORDS)}")
        right = slot["checks"]["instructed"]["answer"]
        answers["check_instructed"] = str(int(rng.integers(1, 6)) if careless and rng.random() < 0.8 else right)
        for j, question in enumerate(slot["checks"].get("words", [])):
            answers[f"check_word_{j}"] = str(int(rng.integers(len(question["options"]))) if careless
                                             else question["answer"])
        seconds = sum(float(answers[f"v{t['position']}_seconds"]) for t in slot["trials"]) + 120
        row = dict.fromkeys(columns, "")
        row.update({"HITId": f"SIM{tag}H{slot['slot']:05d}", "AssignmentId": f"SIM{tag}A{k:05d}",
                    "WorkerId": f"SIM{tag}W{k:05d}",
                    "AssignmentStatus": "Submitted", "WorkTimeInSeconds": str(round(seconds)),
                    "Input.slot": str(slot["slot"]), **{f"Answer.{f}": answers.get(f, "") for f in fields}})
        rows.append(row)
    out = Path(out)
    with atomic_output(out) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    return out


def parse_effects(texts: list[str], methods: list[str]) -> dict[str, dict[str, float]]:
    """`[INDEX:]METHOD=POINTS` texts -> SimulationConfig.effects (index -> method -> points);
    without an index the effect applies to every index, and a method not named has 0.

    >>> parse_effects(["proposed=0.5", "likeability:random=-0.25"], ["proposed", "random"])["likeability"]
    {'proposed': 0.5, 'random': -0.25}
    """
    from analysis.data import QUESTIONNAIRE

    effects: dict[str, dict[str, float]] = {index: {} for index in QUESTIONNAIRE}
    for text in texts:
        target, equals, value = text.partition("=")
        index, _, method = target.rpartition(":")
        try:
            points = float(value)
        except ValueError:
            points = float("nan")
        if not equals or points != points or abs(points) > 4:
            raise UserError(f"--effects {text!r}: write [INDEX:]METHOD=POINTS with points between -4 and 4, "
                            "e.g. proposed=0.4 or likeability:random=-0.3")
        if method not in methods:
            raise UserError(f"--effects {text!r}: no method {method!r} in this batch; its methods are "
                            f"{', '.join(methods)}")
        if index and index not in QUESTIONNAIRE:
            raise UserError(f"--effects {text!r}: no index {index!r}; the indexes are {', '.join(QUESTIONNAIRE)}")
        for name in [index] if index else list(QUESTIONNAIRE):
            effects[name][method] = points
    return effects


WORDS = ("natural and timed with the words", "a little stiff but matching the speech", "lively, with the stress",
         "calm and human", "somewhat random against the words", "smooth and fitting")

