"""GENEA's appropriateness design (2022, 2023): matched against mismatched speech. Each page shows
two videos of one method with the same speech audio: one with the motion the method made for
that speech, one with the motion it made for another sentence (mismatched), and asks which fits
the speech better, on five options (video A, the left, clearly better, slightly better, both
equal, video B slightly, clearly better; on a phone A stands above B).

The mismatched motion (`mismatches`, rendered by the stimulus set): for each sentence, the other
sentence whose speech is the nearest in length among those at least as long (its motion cut to
this speech's length); when none is as long, the longest, its last pose held to the end (the
manifest records the seconds held). Each participant sees `sentences_per_participant` sentences,
every method once for each, in the slot's Williams order; the matched video is on the left when
the page's position plus the participant's cycle number is even, so within a participant the
sides alternate and over two cycles every method's matched video is on each side equally often.

Tidy rows: one per page, `response` scored for the matched video (+2 clearly better ... -2 the
mismatched clearly better), `matched_side` and `mismatched_with` (the sentence whose motion the
other video played).

Exclusion rules: a failed attention check (the option the message asked for not chosen); too fast.
"""

from __future__ import annotations

import numpy as np

from core.errors import UserError
from study.designs.side_by_side import COMMON_RULES, SideBySide
from study.plan import Trial
from study.submissions import Field

# named by the videos' letters, not left and right: on a phone the videos stand one above the other
OPTIONS = ("Video A is clearly better", "Video A is slightly better", "Both are equally good",
           "Video B is slightly better", "Video B is clearly better")
ANSWER = Field("choice", range(5))


class _TwoCycles:
    """The Williams design, its cycle doubled: the sides of the matched video balance over two."""

    def __init__(self, balanced):
        self.balanced, self.cycle = balanced, 2 * balanced.cycle
        self.full_cycle = int(np.lcm(self.cycle, balanced.full_cycle))

    def slots(self, n):
        return self.balanced.slots(n)


class Appropriateness(SideBySide):
    name = "appropriateness"
    description = "one method's matched and mismatched motion for the same speech side by side, five options"
    study_file = ("study.designs", "appropriateness.toml")
    answer_control = "five_options"
    tables = {
        "appropriateness": {"attention_checks": (int, 1),
                            "question": (str, "Which character's gestures fit the speech better?")},
        "exclusions": dict(COMMON_RULES),
    }
    columns = {"response": "int64", "matched_side": "string", "mismatched_with": "string"}
    scale = (-2, 2)

    def analysis(self):
        return {"indexes": ["appropriateness"], "index_names": {"appropriateness": "appropriateness"},
                "options": list(OPTIONS)}

    minimum_methods = 1  # a method's matched and mismatched motion: one method is a study

    def check_study(self, study, where):
        super().check_study(study, where)
        if study.n_sentences < 2:
            raise UserError(f"{where('sentences')}: the appropriateness design needs two sentences or more (a "
                            "mismatched video plays another sentence's motion)")

    def schedule(self, study, sentence_ids):
        return _TwoCycles(super().schedule(study, sentence_ids))

    def mismatches(self, study, durations):
        return mismatch_partners(durations)

    def trials(self, slot, videos, settings):
        out = []
        for position, sentence, method in slot.trials():
            matched, mismatched = videos[sentence, method], videos[sentence, method, "mismatched"]
            left = (position + slot.index // slot.cycle) % 2 == 0
            out.append(Trial(position, sentence, (matched, mismatched) if left else (mismatched, matched)))
        return out

    def check_answer(self, study, rng):
        return int(rng.integers(len(OPTIONS)))

    def options(self, plan):
        return [[k, label] for k, label in enumerate(OPTIONS)]

    def answer_fields(self, plan, prefix, videos):
        return {prefix + "answer": ANSWER}

    def score(self, plan, slot, answers):
        rows = {"sentence_id": [], "method": [], "position": [], "response": [], "matched_side": [],
                "mismatched_with": []}
        for trial in slot.trials:
            answer = self.answer(answers, f"p{trial.position}_answer", ANSWER.allowed)
            left = matched_left(trial)
            rows["response"].append(2 - answer if left else answer - 2)
            rows["matched_side"].append("left" if left else "right")
            rows["mismatched_with"].append(trial.shown[1 if left else 0].motion_of)
            rows["sentence_id"].append(trial.sentence_id)
            rows["method"].append(trial.shown[0].method)
            rows["position"].append(trial.position)
        self.check_timings(slot, answers)
        return rows

    # simulated participants (`model`: `analysis.DesignSimulation` or anything with its fields): the
    # answer for the matched video = the method's latent mean (its effect; 0 when unnamed) + the
    # participant's offset + noise, rounded and clipped to -2..2
    def simulate_page(self, plan, prefix, trial, model, rng, careless, shared, person):
        if careless:
            return {prefix + "answer": str(int(rng.integers(len(OPTIONS))))}
        response = int(model.answers([trial.shown[0].method], person, 0.0, rng)[0])  # -2..2, the matched video's
        return {prefix + "answer": str(2 - response if matched_left(trial) else response + 2)}

    def simulate_check(self, plan, prefix, trial, check, rng, miss):
        return {prefix + "answer": str(int(rng.integers(len(OPTIONS))) if miss else check["answer"])}

    def passed(self, answers, prefix, check, rules):
        return answers.get(prefix + "answer") == str(check["answer"])


def matched_left(trial: Trial) -> bool:
    """Whether the page's left video plays its own sentence's motion."""
    return not trial.shown[0].motion_of


def mismatch_partners(durations: dict[str, float]) -> dict[str, str]:
    """sentence -> the sentence whose motion its mismatched videos play: the nearest in length
    among those at least as long, else the longest (ties: the first in the study's order).

    >>> mismatch_partners({"a": 2.0, "b": 3.0, "c": 2.5})
    {'a': 'c', 'b': 'c', 'c': 'b'}
    """
    out = {}
    for sentence, length in durations.items():
        others = [(s, d) for s, d in durations.items() if s != sentence]
        if not others:
            continue
        longer = [(d - length, k, s) for k, (s, d) in enumerate(others) if d >= length]
        out[sentence] = min(longer)[2] if longer else max(others, key=lambda o: o[1])[0]
    return out


APPROPRIATENESS = Appropriateness()
