"""What the field's side-by-side designs share (`parallel`, `appropriateness`, `pairwise`): pages
of two or more videos of one sentence shown together, one page template (`side_by_side_page.html`),
the timings every page records, the on-screen attention checks and the too-fast rule.

A page's fields, for page (trial) K and its video J (1-based, left to right): `pK_vJ_watched` (the
seconds it played at normal speed, `watch.js`), `pK_vJ_plays`, `pK_seconds` (time on the page),
and the design's answers (`pK_vJ_rating`, or `pK_answer`). A page's questions open only once each
of its videos has played to its end.

Attention checks, as GENEA's evaluations made them: `attention_checks` extra pages per participant,
each a copy of one of their pages in which one video, a quarter of the way in, shows a message
asking for a given answer (a slider value, or one of the options) and keeps showing it to its end.
They are prefixed `cN_` instead of `pK_`, never scored, and checked by `failed_checks`; the
page data says which video carries the message and what it asks, so the message can be drawn, but
the page cannot tell a check from a page until the message appears.
"""

from __future__ import annotations

import json
import re
from abc import abstractmethod

import numpy as np

from core.errors import UserError
from study.designs.base import Design
from study.submissions import Field, seconds_of, whole_number

WHOLE, SECONDS = Field("int"), Field("number")
OPTIONAL_SECONDS = Field("number", required=False)  # pages made before it was recorded do not send it
CHECK_FIELD = re.compile(r"c\d+_")  # an attention check page's fields
COMMON_RULES = {"failed_checks": (bool, True), "min_watch_share": (float, 0.9)}


class SideBySide(Design):
    """A design whose pages show several videos at once (a subclass sets `kind` and gives the
    abstract methods: `trials`, `score`, `check_answer`, `answer_fields`, `simulate_page`,
    `simulate_check`, `passed`)."""

    template = ("study.designs", "side_by_side_page.html")
    answer_control = ""  # what the page asks with: "sliders" (one per video), "five_options", "pair" (which video)

    minimum_methods = 2  # a page compares at least this many methods

    # the plan ----------------------------------------------------------------------------------
    def check_study(self, study, where):
        if study.tables[self.name]["attention_checks"] < 0:
            raise UserError(f"{where(self.name, 'attention_checks')}: must be 0 (none) or more")
        if len(study.methods) < self.minimum_methods:
            raise UserError(f"{where('methods', 'names')}: the {self.name} design compares "
                            f"{self.minimum_methods} methods or more")

    def slot_data(self, study, slot, trials, texts):
        """The attention checks: after which page each comes, which page it copies, which of its
        videos carries the message, and the answer it asks for."""
        rng = np.random.default_rng([study.seed, slot.index, 0xC4EC])
        count = min(study.tables[self.name]["attention_checks"], len(trials))
        checks = []
        for n, k in enumerate(sorted(rng.choice(len(trials), count, replace=False)), 1):
            copy = trials[int(k)]
            checks.append({"check": n, "after": copy.position, "copy_of": copy.position,
                           "video": int(rng.integers(len(copy.shown))) + 1, "answer": self.check_answer(study, rng)})
        return {"checks": checks}

    @abstractmethod
    def check_answer(self, study, rng) -> int:
        """The answer a check asks for, drawn."""

    # the page ----------------------------------------------------------------------------------
    def page_data(self, plan, slot):
        trials = {t.position: t for t in slot.trials}
        return {"slot": slot.number, "answer_control": self.answer_control, "sound": self.needs_sound(plan),
                "question": plan.settings.get("question", ""), "options": self.options(plan),
                "trials": [{"position": t.position, "urls": [s.url for s in t.shown]} for t in slot.trials],
                "checks": [{"check": c["check"], "after": c["after"], "video": c["video"], "asks": c["answer"],
                            "urls": [s.url for s in trials[c["copy_of"]].shown]} for c in slot.design["checks"]]}

    def needs_sound(self, plan):
        return not plan.settings.get("muted", False)

    def options(self, plan) -> list[list]:
        """The answer options the page offers: [value, label] (none for sliders)."""
        return []

    def fields(self, plan, slot):
        fields = {"slot": WHOLE}
        pages = [(f"p{t.position}_", len(t.shown)) for t in slot.trials]
        trials = {t.position: t for t in slot.trials}
        pages += [(f"c{c['check']}_", len(trials[c["copy_of"]].shown)) for c in slot.design["checks"]]
        for prefix, videos in pages:
            for j in range(1, videos + 1):
                fields[f"{prefix}v{j}_watched"] = SECONDS
                fields[f"{prefix}v{j}_plays"] = WHOLE
                fields[f"{prefix}v{j}_hidden"] = OPTIONAL_SECONDS  # played hidden or without sound: not watched
                if self.needs_sound(plan):
                    fields[f"{prefix}v{j}_muted"] = OPTIONAL_SECONDS
            fields[prefix + "seconds"] = SECONDS
            fields.update(self.answer_fields(plan, prefix, videos))
        return fields

    @abstractmethod
    def answer_fields(self, plan, prefix: str, videos: int) -> dict[str, Field]:
        """The answer fields of one page (`prefix`: "pK_" or a check's "cN_") with `videos` videos."""

    # results -----------------------------------------------------------------------------------
    def kept_answers(self, answers):
        return {k: v for k, v in answers.items() if CHECK_FIELD.match(k) or k.endswith(("_seconds", "_watched", "_plays", "_hidden", "_muted"))}

    @staticmethod
    def answer(answers: dict, name: str, allowed) -> int:
        """A whole-number answer in `allowed`, or a ValueError "NAME: reason"."""
        value = answers.get(name, "")
        if value == "":
            raise ValueError(f"{name}: no answer")
        if not whole_number(value) or int(value) not in allowed:
            raise ValueError(f"{name}: {value!r} is not one of the page's answers")
        return int(value)

    def check_timings(self, slot, answers) -> None:
        for trial in slot.trials:
            for name in [f"p{trial.position}_seconds"] + [f"p{trial.position}_v{j}_watched"
                                                          for j in range(1, len(trial.shown) + 1)]:
                try:
                    seconds_of(answers.get(name, ""))
                except ValueError as err:
                    raise ValueError(f"{name}: {err}") from err

    # simulated participants ----------------------------------------------------------------------
    def simulate(self, plan, slot, model, rng, careless, shared):
        answers = {"slot": str(slot.number)}
        trials = {t.position: t for t in slot.trials}
        pages = [(f"p{t.position}_", t, None) for t in slot.trials]
        pages += [(f"c{c['check']}_", trials[c["copy_of"]], c) for c in slot.design["checks"]]
        total, person = 0.0, rng.normal()  # the participant's own offset (a standard normal, scaled by the design)
        for prefix, trial, check in pages:
            watched = [s.duration * (rng.uniform(0.2, 0.6) if careless else 1.0) for s in trial.shown]
            for j, seconds in enumerate(watched, 1):
                answers[f"{prefix}v{j}_watched"] = f"{seconds:.1f}"
                answers[f"{prefix}v{j}_plays"] = "1"
                answers[f"{prefix}v{j}_hidden"] = "0.0"
                if self.needs_sound(plan):
                    answers[f"{prefix}v{j}_muted"] = "0.0"
            on_page = sum(watched) + (rng.uniform(1, 4) if careless else rng.uniform(8, 25))
            answers[prefix + "seconds"] = f"{on_page:.1f}"
            total += on_page
            if check is None:
                answers.update(self.simulate_page(plan, prefix, trial, model, rng, careless, shared, person))
            else:
                answers.update(self.simulate_check(plan, prefix, trial, check, rng, careless and rng.random() < 0.8))
        return answers, total + 60

    @abstractmethod
    def simulate_page(self, plan, prefix, trial, model, rng, careless, shared, person: float) -> dict[str, str]:
        """A simulated participant's answers to one page; `person`: their offset, a standard normal."""

    @abstractmethod
    def simulate_check(self, plan, prefix, trial, check, rng, miss: bool) -> dict[str, str]:
        """The answers to a check page: as asked, or (`miss`) as if the message went unseen."""

    # exclusions ----------------------------------------------------------------------------------
    def failed_checks(self, plan, slot, answers, rules):
        if not rules["failed_checks"]:
            return []
        failed = [c for c in slot.design["checks"] if not self.passed(answers, f"c{c['check']}_", c, rules)]
        return [f"failed {len(failed)} of {len(slot.design['checks'])} attention check(s)"] if failed else []

    @abstractmethod
    def passed(self, answers, prefix: str, check: dict, rules: dict) -> bool:
        """Whether a check page's answers (`prefix`: its "cN_") give what the check asked."""

    def exclusion_reasons(self, plan, records, responses, rules):
        reasons: dict[str, list[str]] = {}
        for record in records:
            slot = plan.slots[int(record["slot"])]
            answers = json.loads(record["answers"])
            found = reasons.setdefault(record["participant"], [])
            found += self.failed_checks(plan, slot, answers, rules)
            watched = [(answers.get(f"p{t.position}_v{j}_watched", ""), shown.duration)
                       for t in slot.trials for j, shown in enumerate(t.shown, 1)]
            fast = [1 for seconds, length in watched if seconds and float(seconds) < rules["min_watch_share"] * length]
            if fast:
                found.append(f"too fast on {len(fast)} video(s)")
        for participant, found in self.own_reasons(plan, responses, rules).items():
            reasons.setdefault(participant, []).extend(found)
        return reasons

    def own_reasons(self, plan, responses, rules) -> dict[str, list[str]]:
        """The design's own rules on the tidy responses (a DataFrame): participant -> reasons."""
        return {}
