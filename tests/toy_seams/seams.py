"""A toy study design, a toy crowd platform and a toy gesture method, made here in the test folder
alone: each is one class (and the design its page), registered at run time or declared as an
entry point, with no file of the toolkit edited."""

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.designs import AnswerModel, DesignAnalysis

from baselines import Method
from core.errors import UserError
from core.paths import atomic_output
from core.types import Motion
from study.designs import Design
from study.plan import Trial
from study.platforms import Platform
from study.submissions import Field, Submission

QUESTION = "Did the gestures fit the words?"


class YesNo(Design):
    """One video per page and one yes/no question about it."""

    name = "yes_no"
    template = Path(__file__).with_name("yes_no_page.html")
    description = "one video per page, one yes/no question"
    tables = {"exclusions": {"min_yes": (int, 0)}}  # its own rule: fewer yes answers than this excludes
    columns = {"answer": "int64"}
    scale = (0, 1)

    def trials(self, slot, videos, settings):
        return [Trial(position, sentence, (videos[sentence, method],)) for position, sentence, method in slot.trials()]

    def page_data(self, plan, slot):
        return {"slot": slot.number, "trials": [{"position": t.position, "url": t.shown[0].url} for t in slot.trials]}

    def page_values(self):
        return {"QUESTION": QUESTION}

    def fields(self, plan, slot):
        return {"slot": Field("int"), **{f"v{t.position}_fit": Field("choice", range(2)) for t in slot.trials}}

    def score(self, plan, slot, answers):
        values = []
        for trial in slot.trials:
            value = answers.get(f"v{trial.position}_fit", "")
            if value not in ("0", "1"):
                raise ValueError(f"v{trial.position}_fit: {value!r} is neither yes (1) nor no (0)")
            values.append(int(value))
        return {"sentence_id": [t.sentence_id for t in slot.trials], "method": [t.method for t in slot.trials],
                "position": [t.position for t in slot.trials], "answer": values}

    def kept_answers(self, answers):
        return {k: v for k, v in answers.items() if k.endswith("_fit")}

    def simulate(self, plan, slot, model, rng, careless, shared):
        answers = {"slot": str(slot.number)}
        for trial in slot.trials:
            yes = rng.random() < 0.5 if careless else model.answer(trial.method, rng)
            answers[f"v{trial.position}_fit"] = str(int(yes))
        return answers, 60.0

    def exclusion_reasons(self, plan, records, responses, rules):
        reasons = {}
        for record in records:
            yes = sum(v == "1" for v in json.loads(record["answers"]).values())
            if yes < rules["min_yes"]:
                reasons.setdefault(record["participant"], []).append(f"only {yes} yes")
        return reasons


class JsonLines(Platform):
    """A platform whose participants arrive with ?PID=... and whose results are JSON lines."""

    name = "jsonl"
    description = "a toy platform: JSON-lines results"
    settings = {"reward_cents": (int, 100)}
    submit = {"action": "{returnTo}/finish", "defaults": {"returnTo": "https://toy.example"},
              "fields": {"pid": "PID"}, "preview": {"PID": [""]}}
    form_fields = ("pid",)

    def check_settings(self, settings, where):
        if settings["reward_cents"] < 1:
            raise UserError(f"{where('platform', 'reward_cents')}: pay at least a cent")

    def batch_files(self, plan, pages):
        files = {f"pages/slot{s.number}.html": pages.html(s) for s in plan.published_slots()}
        files["links.txt"] = "".join(f"{s.number} pages/slot{s.number}.html\n" for s in plan.published_slots())
        return files

    def read_results(self, paths):
        out = []
        for path in paths:
            for number, line in enumerate(Path(path).read_text().splitlines(), start=1):
                try:
                    record = json.loads(line)
                    out.append(Submission(record["pid"], record["submission"], record["answers"],
                                          record.get("seconds"), source=(Path(path).name, number)))
                except (ValueError, KeyError) as err:
                    out.append(Submission("", "", source=(Path(path).name, number), problem=("line", repr(err))))
        return out

    def write_results(self, plan, submissions, path, fields, append=False):
        lines = "".join(json.dumps({"pid": s.participant, "submission": s.assignment, "answers": s.answers,
                                    "seconds": s.seconds}) + "\n" for s in submissions)
        if append:
            with open(path, "a") as f:
                f.write(lines)
            return path
        with atomic_output(path) as tmp:
            tmp.write_text(lines)
        return path

    def publish(self, batch, plan, live, client, log, keep_out):
        client.append({"slots": [s.number for s in plan.published_slots()], "keep_out": list(keep_out), "live": live})
        return {"published": len(plan.published_slots())}


class Waving(Method):
    """Both hands waving at the speech's pace: a method that needs nothing but the words' times."""

    name = "waving"
    label, colour = "Waving", "#56B4E9"
    needs = ()

    def generate(self, transcript, duration, rng):
        frames = max(1, round(duration * 12))
        t = np.arange(frames) / 12.0
        rest = np.array([[0, 0.5], [0, 0], [-0.5, 0], [-0.6, -0.7], [-0.6, -1.3], [0.5, 0], [0.6, -0.7], [0.6, -1.3]])
        poses = np.repeat(rest[None], frames, axis=0)
        lift = 0.6 * (0.5 - 0.5 * np.cos(2 * np.pi * t / 1.5))  # a wave each 1.5 s
        poses[:, [4, 7], 1] += lift[:, None]
        return Motion(poses, 12.0, {"method": self.name})


def yes_no_blocks(responses, report, order, labels, colours, reference, seed):
    """The toy design's analysis: each method's share of yes answers, most first, and a sentence."""

    shares = responses.groupby("method")["answer"].agg(["mean", "count"]).reset_index()
    shares = shares.rename(columns={"mean": "yes_share", "count": "answers"}).sort_values("yes_share", ascending=False)
    report.tables["yes"] = shares.reset_index(drop=True)
    best = report.tables["yes"].iloc[0]
    report.headlines.append(f"{labels.get(best['method'], best['method'])}: yes on {best['yes_share']:.0%} of "
                            f"{int(best['answers'])} answers")
    report.blocks += [("h2", "Yes answers per method"), ("table", report.tables["yes"])]
    return {}  # no figures


@dataclass
class YesNoAnswers:
    """The toy design's answer model: a yes with the logistic of the method's effect."""

    effects: dict = field(default_factory=dict)  # method -> log-odds of a yes
    noise_sd: float = 0.0  # a spread of each answer's log-odds

    def answer(self, method, rng):
        log_odds = self.effects.get(method, 0.0) + rng.normal(0, self.noise_sd)
        return rng.random() < 1 / (1 + np.exp(-log_odds))


YES_NO_ANALYSIS = DesignAnalysis("yes_no", "answer", "Yes/no study", yes_no_blocks,
                                 AnswerModel("log-odds of a yes", (-6.0, 6.0), 0.0, YesNoAnswers))
