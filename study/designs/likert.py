"""The paper's design: one video per page, rated on Table II's 13 semantic differentials.

Each participant rates every method for `sentences_per_participant` sentences: a sentence's
transcript, then its videos one per page in the slot's Williams order. A video's questions open
only after it has played to its end; every question is answered before the next page; the time on
each video and its plays are recorded. The items come in the slot's shuffled order with each
item's direction flipped at random (`study.questionnaire`); answers are unflipped when scored.
Checks: an instructed-response item halfway (an attention check: an explicit instruction on the
page, which Prolific accepts for a rejection and `failed_checks` reports), and on each sentence's
page which of four words the sentence shown has (a comprehension check said as such: nothing to
remember, the answer on the page; it may exclude from the analysis, never reject;
`[questionnaire] attention_checks`); a free-text impression per video (`impressions`) of at least
the words the vague-impression rule asks, counted on the page as the rule counts them.

Exclusion rules (`[exclusions]`, per participant, all their assignments together):
- instructed response: the answer to "choose the second circle" was not 2;
- word question: a wrong answer to "which of these words is in the sentence above";
- inconsistent: a rating (one video) is inconsistent when two items of one index are
  `opposed_spread` or more apart after unflipping (1 and 5 by default: opposed answers to similar
  items, the paper's rule); a participant is excluded when more than `opposed_share` of their
  ratings are;
- vague: an impression of fewer than `min_impression_words` words, one that repeats an anchor of
  the questionnaire, or the same impression for more than `repeated_impressions` of the videos;
- straight-lining (long string, Johnson 2005; Curran 2016): a rating whose longest run of one
  answer, the items in the order the page showed them (answers as clicked, before unflipping), is
  `long_string` items or more; a participant is excluded when more than `long_string_share` of
  their ratings are;
- too little variability (intra-individual response variability, Dunn et al. 2018; Marjanovic et
  al. 2015): the standard deviation of all a participant's answers as clicked below `min_irv`
  points (the item flips make a careful participant's answers vary; one who clicks the same few
  points everywhere does not);
- too fast: the time some video was watched below `min_watch_share` of its length. The page holds
  the speed at 1x (a 16x speed-watcher's rate is undone at once), pulls a jump ahead back, and
  records per video the seconds it played at normal speed in view with its sound on
  (`vN_watched`), the seconds it played hidden (`vN_hidden`) or without sound (`vN_muted`), beside
  the time on the page (`vN_seconds`); the rule reads the first (the last for pages made before it
  existed).
"""

from __future__ import annotations

import json
import re
from collections import Counter

import numpy as np

from core.errors import UserError
from core.types import Transcript
from study.designs.base import Design
from study.plan import Trial
from study.questionnaire import (INDEX_NAMES, INSTRUCTED_RESPONSE, QUESTIONNAIRE, SCALE, presentation, table_ii,
                                 unflip, word_question)
from study.submissions import Field, seconds_of

ITEMS = {item.field: item for item in table_ii()}
ANSWERS = {str(a): a for a in range(SCALE[0], SCALE[1] + 1)}  # a form's answer on the scale, exactly
ON_SCALE = Field("choice", range(SCALE[0], SCALE[1] + 1))  # one of each, shared by every slot's fields
WHOLE, SECONDS, TEXT = Field("int"), Field("number"), Field("text")
WATCHED = Field("number", required=False)  # pages made before it was recorded do not send it
IMPRESSION_WORDS = ("natural and timed with the words", "a little stiff but matching the speech",
                    "lively, with the stress", "calm and human", "somewhat random against the words",
                    "smooth and fitting")  # what attentive simulated participants write


def words_of(text: str) -> list[str]:
    """The words of a sentence as the toolkit splits them (no punctuation attached)."""
    return [w.text for w in Transcript.from_text(text)]


class Likert(Design):
    name = "likert"
    template = ("study.designs", "likert_page.html")
    study_file = ("study", "paper.toml")
    description = "one video per page, rated on Table II's 13 semantic differentials (the paper's design)"
    tables = {
        "questionnaire": {"attention_checks": (bool, True), "impressions": (bool, True)},
        "exclusions": {"instructed_response": (bool, True), "word_questions": (bool, True),
                       "opposed_spread": (int, 4), "opposed_share": (float, 0.2), "min_impression_words": (int, 3),
                       "repeated_impressions": (float, 0.5), "min_watch_share": (float, 0.9),
                       "long_string": (int, 8), "long_string_share": (float, 0.5), "min_irv": (float, 0.6)},
    }
    columns = {"index": "string", "item": "string", "score": "int64", "flipped": "bool"}
    scale = SCALE
    careless_kinds = ("caricature", "straight", "random", "pattern", "fast", "partial")

    def analysis(self):
        return {"indexes": list(QUESTIONNAIRE), "index_names": dict(INDEX_NAMES)}

    # the plan -------------------------------------------------------------------------------------
    def trials(self, slot, videos, settings):
        return [Trial(position, sentence, (videos[sentence, method],)) for position, sentence, method in slot.trials()]

    def slot_data(self, study, slot, trials, texts):
        rng = np.random.default_rng([study.seed, slot.index, 0xB47C])
        order = presentation(study.seed, slot.index)
        checks = {"instructed": {**INSTRUCTED_RESPONSE, "after_trial": len(trials) // 2 or 1}}
        if study.tables["questionnaire"]["attention_checks"]:
            words = []
            for sentence, _ in slot.blocks:
                others = [w for s in texts if s != sentence for w in words_of(texts[s])]
                try:
                    options, right = word_question(words_of(texts[sentence]), others, rng)
                except ValueError as err:
                    raise UserError(f"{study.path}: {err} (or set [questionnaire] attention_checks = false)") from err
                words.append({"sentence_id": sentence, "options": options, "answer": right})
            checks["words"] = words
        return {"items": [i.field for i in order.items], "flipped": list(order.flipped), "checks": checks}

    # the page -------------------------------------------------------------------------------------
    def page_data(self, plan, slot):
        design = slot.design
        return {"slot": slot.number, "sentences": [{"id": s.id, "text": s.text} for s in slot.sentences],
                "impressions": plan.settings["impressions"], "sound": self.needs_sound(plan),
                # the page asks for as many words as the vague-impression rule needs
                "impression_words": plan.exclusions.get("min_impression_words",
                                                        self.tables["exclusions"]["min_impression_words"][1]),
                "trials": [{"position": t.position, "sentence_id": t.sentence_id, "url": t.shown[0].url}
                           for t in slot.trials],
                "items": design["items"], "flipped": design["flipped"],
                "instructed": {k: v for k, v in design["checks"]["instructed"].items() if k != "answer"},
                "words": [{"sentence_id": w["sentence_id"], "options": w["options"]}
                          for w in design["checks"].get("words", [])]}

    def page_values(self):
        anchors = {item.field: [item.low, item.high] for item in table_ii()}
        return {"ANCHORS": json.dumps(anchors).replace("</", "<\\/"), "SCALE_POINTS": str(SCALE[1] - SCALE[0] + 1)}

    def fields(self, plan, slot):
        fields = {"slot": WHOLE}
        for trial in slot.trials:
            prefix = f"v{trial.position}_"
            fields.update({prefix + item: ON_SCALE for item in slot.design["items"]})
            fields[prefix + "seconds"] = SECONDS
            fields[prefix + "watched"] = WATCHED
            fields[prefix + "hidden"] = WATCHED  # played with the page hidden, and without sound: not watched
            fields[prefix + "muted"] = WATCHED
            fields[prefix + "plays"] = WHOLE
            if plan.settings["impressions"]:
                fields[prefix + "impression"] = TEXT
        fields["check_instructed"] = ON_SCALE
        for k, question in enumerate(slot.design["checks"].get("words", [])):
            fields[f"check_word_{k}"] = Field("choice", range(len(question["options"])))
        return fields

    # results --------------------------------------------------------------------------------------
    def score(self, plan, slot, answers):
        items = [ITEMS[f] for f in slot.design["items"]]
        flips = [bool(f) for f in slot.design["flipped"]]
        scores = []
        for trial in slot.trials:
            for item, flipped in zip(items, flips):
                name = f"v{trial.position}_{item.field}"
                value = answers.get(name, "")
                if value not in ANSWERS:
                    raise ValueError(f"{name}: no answer" if value == "" else
                                     f"{name}: {value!r} is not an answer on the {SCALE[0]}-{SCALE[1]} scale")
                scores.append(unflip(ANSWERS[value], flipped))
            for kind in ("seconds", "watched"):  # the too-fast rule reads them: a number or nothing
                try:
                    seconds_of(answers.get(f"v{trial.position}_{kind}", ""))
                except ValueError as err:
                    raise ValueError(f"v{trial.position}_{kind}: {err}") from err
        k = len(items)
        return {"sentence_id": [t.sentence_id for t in slot.trials for _ in range(k)],
                "method": [t.method for t in slot.trials for _ in range(k)],
                "position": [t.position for t in slot.trials for _ in range(k)],
                "index": [item.index for item in items] * len(slot.trials),
                "item": [item.name for item in items] * len(slot.trials), "score": scores,
                "flipped": flips * len(slot.trials)}

    def kept_answers(self, answers):
        return {k: v for k, v in answers.items()
                if k.startswith("check_") or k.endswith(("_impression", "_seconds", "_watched", "_plays", "_hidden", "_muted"))}

    # simulated participants -----------------------------------------------------------------------
    def simulation(self, plan, model, rng):
        return {"item": {f: rng.normal(0, model.item_sd) for f in ITEMS},
                "sentence": {s.id: rng.normal(0, model.sentence_sd) for s in plan.sentences}}

    def simulate(self, plan, slot, model, rng, careless, shared):
        """`careless`: False (attentive), True or "caricature" (random answers, one-word impressions,
        videos rushed, checks mostly missed), or a careless participant who passes the checks and
        writes plausible impressions: "straight" (one answer, 3 or 4, for every item), "random"
        (every answer at random), "pattern" (1, 2, 3, 4, 5, 1, ... down the items), "fast" (attentive
        answers, each video played for 40-80% of its length), "partial" (attentive for the first
        half of the videos, at random after)."""
        kind = "caricature" if careless is True else careless or None
        person = rng.normal(0, model.participant_sd)
        answers = {"slot": str(slot.number)}
        low, high = SCALE
        straight = int(rng.integers(3, 5)) if kind == "straight" else None
        for n, trial in enumerate(slot.trials):
            impressions = {index: rng.normal(0, model.rating_sd)  # sorted: a set's order changes between runs
                           for index in sorted({ITEMS[f].index for f in slot.design["items"]})}
            here = "random" if kind == "partial" and n >= len(slot.trials) / 2 else kind
            for k, (field_name, flipped) in enumerate(zip(slot.design["items"], slot.design["flipped"])):
                index = ITEMS[field_name].index
                if here in ("caricature", "random"):
                    clicked = unflip(int(rng.integers(low, high + 1)), flipped)  # at random either way
                elif here == "straight":
                    clicked = straight
                elif here == "pattern":
                    clicked = low + (n * len(slot.design["items"]) + k) % (high - low + 1)
                else:  # attentive (also "fast" and the first half of "partial")
                    offsets = (person + shared["sentence"][trial.sentence_id] + impressions[index]
                               + shared["item"][field_name])
                    latent = model.answer(model.effects.get(index, {}).get(trial.method, 0.0), offsets, rng,
                                          scale=(low, high))
                    clicked = unflip(int(latent), flipped)  # as the page shows it
                answers[f"v{trial.position}_{field_name}"] = str(clicked)
            rushed = {"caricature": (0.2, 0.6), "fast": (0.4, 0.8)}.get(kind)  # the share of each video played
            on_page = trial.duration * rng.uniform(*(rushed or (1.05, 1.6)))
            answers[f"v{trial.position}_seconds"] = f"{on_page:.1f}"
            answers[f"v{trial.position}_watched"] = f"{min(on_page, trial.duration):.1f}"
            answers[f"v{trial.position}_plays"] = "1"
            answers[f"v{trial.position}_hidden"] = answers[f"v{trial.position}_muted"] = "0.0"
            if plan.settings["impressions"]:
                answers[f"v{trial.position}_impression"] = (
                    "ok" if kind == "caricature" else
                    f"the gestures of video {trial.position} looked {rng.choice(IMPRESSION_WORDS)}")
        right = slot.design["checks"]["instructed"]["answer"]
        misses = kind == "caricature"
        answers["check_instructed"] = str(int(rng.integers(low, high + 1)) if misses and rng.random() < 0.8 else right)
        for j, question in enumerate(slot.design["checks"].get("words", [])):
            answers[f"check_word_{j}"] = str(int(rng.integers(len(question["options"]))) if misses
                                             else question["answer"])
        seconds = sum(float(answers[f"v{t.position}_seconds"]) for t in slot.trials) + 120
        return answers, seconds

    # exclusions -----------------------------------------------------------------------------------
    def failed_checks(self, plan, slot, answers, rules):
        """The instructed-response item only: an attention check Prolific accepts for a rejection
        (an explicit instruction on the page); the word question is a comprehension check, which
        may exclude from the analysis but never sends a participant to the failed-check end."""
        if rules["instructed_response"] and answers.get("check_instructed") != str(slot.design["checks"]["instructed"]["answer"]):
            return ["failed the instructed-response item"]
        return []

    def missed_comprehension(self, slot, answers, rules) -> list[str]:
        """The word questions (comprehension checks: which word the sentence shown has) answered wrong."""
        questions = slot.design["checks"].get("words", [])
        wrong = [k for k, q in enumerate(questions) if answers.get(f"check_word_{k}") != str(q["answer"])]
        return [f"wrong answer to {len(wrong)} of {len(questions)} comprehension question(s)"] \
            if rules["word_questions"] and wrong else []

    def exclusion_reasons(self, plan, records, responses, rules):
        anchors = {phrase.lower() for item in table_ii() for phrase in (item.low, item.high)}
        by_participant: dict[str, list[dict]] = {}
        for record in records:
            by_participant.setdefault(record["participant"], []).append(record)
        reasons: dict[str, list[str]] = {}
        for participant, mine in by_participant.items():
            found, impressions, fast = [], [], []
            for record in mine:
                slot = plan.slots[int(record["slot"])]
                answers = json.loads(record["answers"])
                found += self.failed_checks(plan, slot, answers, rules)
                found += self.missed_comprehension(slot, answers, rules)
                for trial in slot.trials:
                    text = answers.get(f"v{trial.position}_impression")
                    if text is not None:
                        impressions.append(" ".join(text.lower().split()))
                    # the time the video played at normal speed; pages before it was recorded: time on the page
                    seconds = answers.get(f"v{trial.position}_watched") or answers.get(f"v{trial.position}_seconds")
                    if rules["min_watch_share"] and seconds not in (None, "") and \
                            float(seconds) < rules["min_watch_share"] * trial.duration:
                        fast.append(trial.position)
            if fast:
                found.append(f"too fast on {len(fast)} video(s)")
            vague = [t for t in impressions if len(re.findall(r"\w+", t)) < rules["min_impression_words"] or t in anchors]
            repeated = max(Counter(impressions).values(), default=0)
            if vague:
                found.append(f"vague impressions ({len(vague)} of {len(impressions)})")
            elif impressions and len(impressions) > 1 and repeated / len(impressions) > rules["repeated_impressions"]:
                found.append(f"the same impression for {repeated} of {len(impressions)} videos")
            reasons[participant] = found
        for participant, share in _inconsistent_shares(responses, rules["opposed_spread"]).items():
            if share > rules["opposed_share"]:
                reasons.setdefault(participant, []).append(f"inconsistent answers in {share:.0%} of ratings")
        clicked = _as_clicked(responses)
        if rules["long_string"]:
            for participant, share in _long_string_shares(clicked, rules["long_string"]).items():
                if share > rules["long_string_share"]:
                    reasons.setdefault(participant, []).append(
                        f"the same answer {rules['long_string']} or more times in a row in {share:.0%} of ratings")
        if rules["min_irv"]:
            for participant, spread in clicked.groupby("participant", sort=False)["clicked"].std(ddof=0).items():
                if spread < rules["min_irv"]:
                    reasons.setdefault(participant, []).append(f"too little variability (SD {spread:.2f} points)")
        return reasons


def _as_clicked(responses):
    """The tidy rows with each answer as the participant clicked it (`clicked`: before unflipping),
    in the order the page showed the items (the rows' order within a rating)."""
    low, high = SCALE
    return responses.assign(clicked=responses["score"].where(~responses["flipped"].astype(bool),
                                                             low + high - responses["score"]))


def _long_string_shares(clicked, length: int) -> dict[str, float]:
    """participant -> the share of their ratings (one video each) whose longest run of one answer
    is `length` or more."""
    keys = ["participant", "assignment", "position"]
    values = clicked["clicked"].to_numpy()
    new_run = (clicked[keys].ne(clicked[keys].shift()).any(axis=1)).to_numpy() | (values != np.roll(values, 1))
    run = clicked.assign(run_id=np.cumsum(new_run)).groupby("run_id", sort=False).agg(
        participant=("participant", "first"), assignment=("assignment", "first"), position=("position", "first"),
        length=("clicked", "size"))
    longest = run.groupby(keys, sort=False)["length"].max()
    return (longest >= length).groupby(level=0, sort=False).mean().to_dict()


def _inconsistent_shares(responses, spread: int) -> dict[str, float]:
    """participant -> the share of their ratings (one video each) with two items of one index
    `spread` or more apart. `responses`: the tidy table (a DataFrame)."""
    scores = responses.groupby(["participant", "assignment", "position", "index"], sort=False)["score"]
    opposed = (scores.max() - scores.min()) >= spread
    per_rating = opposed.groupby(level=[0, 1, 2], sort=False).any()
    return per_rating.groupby(level=0, sort=False).mean().to_dict()


LIKERT = Likert()
