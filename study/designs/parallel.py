"""GENEA's human-likeness design (HEMVIP, MUSHRA-like): one page per sentence shows every method's
video of it side by side, each with a 0-100 slider labelled in five bands (Bad, Poor, Fair, Good,
Excellent).

The methods' places on a page follow the slot's Williams order for that sentence (recorded as the
rows' `screen`): over a cycle every method is at every place equally often, and next to every other
equally often (GENEA shuffled them at random; the balanced order is a shuffle with equal counts).
A slider opens once its video has played to its end, and every slider must be moved before the
next page. The speech is muted when `[parallel] muted` (GENEA rated human-likeness without audio:
how human-like the motion looks, not whether it fits the words).

Tidy rows: one per video rated, with `screen` (its place, 1 = leftmost) and `score` (0-100).

Exclusion rules (`[exclusions]`): a failed attention check (the slider of the video that asks
for a value set more than `check_tolerance` points away from it); flat pages (all the page's
sliders within `flat_spread` points) on more than `flat_share` of a participant's pages; the
hidden reference (`hidden_reference`, ground truth by default, when the study has it) rated in
the page's lower half (below the median of the other videos) on more than `reference_low_share`
of the pages; too fast (a video played for less than `min_watch_share` of its length).
"""

from __future__ import annotations

import numpy as np

from study.designs.side_by_side import COMMON_RULES, SideBySide
from study.plan import Trial
from study.submissions import Field

SLIDER = Field("choice", range(0, 101))
BANDS = ("Bad", "Poor", "Fair", "Good", "Excellent")  # 0-20, 20-40, 40-60, 60-80, 80-100
CHECK_VALUES = tuple(range(10, 95, 5))  # what a check asks for: away from the ends and the start (50)


class Parallel(SideBySide):
    name = "parallel"
    description = "every method's video of a sentence side by side, each rated on a 0-100 slider (GENEA's human-likeness)"
    study_file = ("study.designs", "parallel.toml")
    answer_control = "sliders"
    tables = {
        "parallel": {"muted": (bool, True), "attention_checks": (int, 1),
                     "question": (str, "How human-like does the motion of each character look?")},
        "exclusions": {**COMMON_RULES, "check_tolerance": (int, 5), "flat_spread": (int, 5), "flat_share": (float, 0.5),
                       "hidden_reference": (str, "ground_truth"), "reference_low_share": (float, 0.5)},
    }
    columns = {"screen": "int64", "score": "int64"}
    scale = (0, 100)

    def analysis(self):
        return {"indexes": ["human_likeness"], "index_names": {"human_likeness": "human-likeness"}, "bands": list(BANDS)}

    def trials(self, slot, videos, settings):
        return [Trial(b + 1, sentence, tuple(videos[sentence, m] for m in methods))
                for b, (sentence, methods) in enumerate(slot.blocks)]

    def check_answer(self, study, rng):
        return int(rng.choice(CHECK_VALUES))

    def answer_fields(self, plan, prefix, videos):
        return {f"{prefix}v{j}_rating": SLIDER for j in range(1, videos + 1)}

    def score(self, plan, slot, answers):
        rows = {"sentence_id": [], "method": [], "position": [], "screen": [], "score": []}
        for trial in slot.trials:
            for j, shown in enumerate(trial.shown, 1):
                rows["score"].append(self.answer(answers, f"p{trial.position}_v{j}_rating", SLIDER.allowed))
                rows["sentence_id"].append(trial.sentence_id)
                rows["method"].append(shown.method)
                rows["position"].append(trial.position)
                rows["screen"].append(j)
        self.check_timings(slot, answers)
        return rows

    # simulated participants: `model.answers` (`analysis.DesignSimulation`'s, the one answer model
    # of the design) rates a page's videos; the sentences' offsets are drawn once per batch
    def simulation(self, plan, model, rng):
        return {"sentence": {s.id: rng.standard_normal() for s in plan.sentences}}

    def simulate_page(self, plan, prefix, trial, model, rng, careless, shared, person):
        if careless:  # at random, or all alike (a slider dragged once and left)
            flat = rng.random() < 0.5
            base = rng.integers(0, 101)
            values = [int(np.clip(base + rng.integers(-2, 3), 0, 100)) if flat else int(rng.integers(0, 101))
                      for _ in trial.shown]
        else:
            values = model.answers([s.method for s in trial.shown], person, shared["sentence"][trial.sentence_id], rng)
        return {f"{prefix}v{j}_rating": str(int(v)) for j, v in enumerate(values, 1)}

    def simulate_check(self, plan, prefix, trial, check, rng, miss):
        values = {f"{prefix}v{j}_rating": str(int(rng.integers(0, 101))) for j in range(1, len(trial.shown) + 1)}
        if not miss:
            values[f"{prefix}v{check['video']}_rating"] = str(check["answer"])
        return values

    def passed(self, answers, prefix, check, rules):
        value = answers.get(f"{prefix}v{check['video']}_rating", "")
        return value.isdigit() and abs(int(value) - check["answer"]) <= rules["check_tolerance"]

    def own_reasons(self, plan, responses, rules):
        reasons: dict[str, list[str]] = {}
        pages = responses.groupby(["participant", "assignment", "position"], sort=False)["score"]
        flat = ((pages.max() - pages.min()) <= rules["flat_spread"]).groupby(level=0, sort=False).mean()
        for participant, share in flat.items():
            if share > rules["flat_share"]:
                reasons.setdefault(participant, []).append(
                    f"all sliders within {rules['flat_spread']} points on {share:.0%} of pages")
        reference = rules["hidden_reference"]
        if reference and reference in plan.methods:  # per page: the reference's rating against the others' median
            mine = responses["method"] == reference
            keys = ["participant", "assignment", "position"]
            theirs = responses[~mine].groupby(keys, sort=False)["score"].median()
            rated = responses[mine].set_index(keys)["score"]
            low = (rated < theirs.reindex(rated.index)).groupby(level=0, sort=False).mean()
            for participant, share in low.items():
                if share > rules["reference_low_share"]:
                    reasons.setdefault(participant, []).append(
                        f"the hidden reference rated below the others' median on {share:.0%} of pages")
        return reasons


PARALLEL = Parallel()
