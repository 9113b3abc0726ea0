"""Pairwise preference (Wolfert et al. 2021, "To rate or not to rate"; GENEA 2023): each page shows
two methods' videos of one sentence side by side and asks which is better, with "no preference"
as a third answer when `[pairwise] no_preference`.

The pages follow `study.counterbalance.pair_schedule`: every pair of methods on each side, and
every sentence, equally often at every page over a cycle, distinct pairs within a participant (a
balanced incomplete design when the methods are many). `[pairwise] comparisons` pages each
(0: every pair once). The speech plays unless `muted`.

Tidy rows: two per page, one per video: its `method`, `side`, the `opponent`, the `preferred`
method (or "none") and the `outcome` for this method (1 preferred, 0.5 no preference, 0 not).
`analysis.preference` reads one judgement per page (`analysis.design_report.judgements` turns the rows into them).

Exclusion rules: a failed attention check (the answer the message asked for not given); too fast.
"""

from __future__ import annotations

from dataclasses import replace

from core.errors import UserError
from study.counterbalance import pair_schedule
from study.designs.side_by_side import COMMON_RULES, SideBySide
from study.plan import Trial
from study.submissions import Field

LEFT, NONE, RIGHT = 0, 1, 2
LABELS = {LEFT: "Video A", NONE: "No preference", RIGHT: "Video B"}  # A: the left (above on a phone)


class Pairwise(SideBySide):
    name = "pairwise"
    description = "two methods' videos of a sentence side by side: which is better (or no preference)"
    study_file = ("study.designs", "pairwise.toml")
    answer_control = "pair"
    tables = {
        "pairwise": {"comparisons": (int, 0), "no_preference": (bool, True), "muted": (bool, False),
                     "attention_checks": (int, 1),
                     "question": (str, "In which video do the gestures look more natural and fit the speech better?")},
        "exclusions": dict(COMMON_RULES),
    }
    columns = {"side": "string", "opponent": "string", "preferred": "string", "outcome": "float64"}
    scale = (0, 1)

    def analysis(self):
        return {"indexes": ["preference"], "index_names": {"preference": "preference"}}

    def check_study(self, study, where):
        super().check_study(study, where)
        if study.tables["pairwise"]["comparisons"] < 0:
            raise UserError(f"{where('pairwise', 'comparisons')}: must be 0 (every pair once) or more")

    def schedule(self, study, sentence_ids):
        pages = study.tables["pairwise"]["comparisons"] or len(study.methods) * (len(study.methods) - 1) // 2
        return pair_schedule(study.methods, sentence_ids, pages)

    def trials(self, slot, videos, settings):
        return [Trial(k + 1, sentence, (videos[sentence, left], videos[sentence, right]))
                for k, (sentence, (left, right)) in enumerate(slot.blocks)]

    def _allowed(self, plan) -> range:
        return range(3) if plan.settings["no_preference"] else range(0, 3, 2)

    def check_answer(self, study, rng):
        allowed = [LEFT, NONE, RIGHT] if study.tables["pairwise"]["no_preference"] else [LEFT, RIGHT]
        return int(rng.choice(allowed))

    def options(self, plan):
        return [[k, LABELS[k]] for k in self._allowed(plan)]

    def answer_fields(self, plan, prefix, videos):
        return {prefix + "answer": Field("choice", self._allowed(plan))}

    def score(self, plan, slot, answers):
        rows = {c: [] for c in ("sentence_id", "method", "position", "side", "opponent", "preferred", "outcome")}
        for trial in slot.trials:
            answer = self.answer(answers, f"p{trial.position}_answer", self._allowed(plan))
            left, right = (s.method for s in trial.shown)
            preferred = {LEFT: left, NONE: "none", RIGHT: right}[answer]
            for method, side, opponent in ((left, "left", right), (right, "right", left)):
                rows["sentence_id"].append(trial.sentence_id)
                rows["method"].append(method)
                rows["position"].append(trial.position)
                rows["side"].append(side)
                rows["opponent"].append(opponent)
                rows["preferred"].append(preferred)
                rows["outcome"].append(0.5 if answer == NONE else float(preferred == method))
        self.check_timings(slot, answers)
        return rows

    # simulated participants: `model.answers` (`analysis.DesignSimulation`'s, the one answer model
    # of the design: Bradley-Terry on the methods' log-strengths, "no preference" on
    # `model.no_preference` of the pages) picks a side; never "none" where the page offers none
    def simulation(self, plan, model, rng):
        return {"model": model if plan.settings["no_preference"] else replace(model, no_preference=0.0)}

    def simulate_page(self, plan, prefix, trial, model, rng, careless, shared, person):
        if careless:
            return {prefix + "answer": str(int(rng.choice(list(self._allowed(plan)))))}
        chosen = int(shared["model"].answers([s.method for s in trial.shown], person, 0.0, rng))
        return {prefix + "answer": str({0: LEFT, 1: RIGHT, -1: NONE}[chosen])}

    def simulate_check(self, plan, prefix, trial, check, rng, miss):
        return {prefix + "answer": str(int(rng.choice(list(self._allowed(plan)))) if miss else check["answer"])}

    def passed(self, answers, prefix, check, rules):
        return answers.get(prefix + "answer") == str(check["answer"])


PAIRWISE = Pairwise()
