"""The plan of a crowd batch, `batch.json`: one type and one reader.

A plan says, for every participant slot of the counterbalanced design, what that participant sees
in which order (`Slot.trials`, each a page with one or more videos, `Trial.shown`) and whatever its
study design keeps per slot (`Slot.design`: for the paper's Likert design the item order, the
flips and the attention checks' right answers). Everything a results file needs to be matched
back is here, keyed by slot. `load_plan` is the one place `batch.json` is read: it checks the
plan's version (a plan of version 1, from before designs and platforms were seams, is read and
converted), and a missing or damaged file is one error naming the fix.

A top-up batch (`study.topup`) keeps its parent's every slot (slot N is always `plan.slots[N]`)
and publishes only `open_slots`.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

from core.errors import UserError
from study.batch_folder import PLAN_FILE
from study.submissions import whole_number

PLAN_VERSION = 2


@dataclass(frozen=True)
class Shown:
    """One video of a trial: its method, its published (opaque) name, its address and length (s);
    `motion_of`: a mismatched stimulus's other sentence, whose motion it plays with this speech."""

    method: str
    video: str
    url: str
    duration: float
    motion_of: str = ""


@dataclass(frozen=True)
class Trial:
    """One page of the session: a sentence's videos, at `position` (1-based over the session)."""

    position: int
    sentence_id: str
    shown: tuple[Shown, ...]

    @property
    def method(self) -> str:
        """The method of a one-video trial (the Likert design's)."""
        if len(self.shown) != 1:
            raise ValueError(f"trial {self.position} shows {len(self.shown)} videos, not one")
        return self.shown[0].method

    @property
    def duration(self) -> float:
        """The seconds of video on the page."""
        return sum(s.duration for s in self.shown)


@dataclass(frozen=True)
class Sentence:
    id: str
    text: str


@dataclass(frozen=True)
class Slot:
    """What one participant sees: their sentences, the trials in order, and the design's own data."""

    number: int
    sentences: tuple[Sentence, ...]
    trials: tuple[Trial, ...]
    design: dict = field(default_factory=dict)
    practice: tuple[Trial, ...] = ()  # the briefing's practice pages (not scored), `study.briefing`


@dataclass(frozen=True)
class Plan:
    """A batch's plan (see the module's docstring); `folder` is where it was read from."""

    study: str
    study_sha256: str
    batch_id: str
    design: str
    platform: str
    methods: tuple[str, ...]
    renderer: str
    sentences: tuple[Sentence, ...]
    participants: int
    cycle: int
    full_cycle: int
    base_url: str
    seed: int
    settings: dict  # the design's settings from the study file
    platform_settings: dict  # the platform's ([platform] of the study file)
    exclusions: dict  # the exclusion rules' settings ([exclusions])
    slots: tuple[Slot, ...]
    videos: dict  # published name -> the stimulus file it is a copy of
    open_slots: tuple[int, ...] | None = None  # a top-up's: the slots it publishes
    parents: tuple[str, ...] = ()  # a top-up's: the batch ids before it
    labels: dict = field(default_factory=dict)  # method -> how figures and reports name it
    colours: dict = field(default_factory=dict)  # method -> its colour in figures, where it has one
    reference: str = "proposed"  # the method the analysis compares the others with
    # the briefing ([briefing] of the study file, `study.briefing`) and its audio check's clips
    # ("clips": name, address, salt, salted hash); a plan made before it has none
    briefing: dict = field(default_factory=dict)
    folder: Path | None = field(default=None, compare=False)

    def published_slots(self) -> list[Slot]:
        """The slots this batch publishes: all of them, or a top-up's `open_slots`."""
        if self.open_slots is None:
            return list(self.slots)
        return [self.slots[n] for n in self.open_slots]

    def slot_of(self, text: str) -> Slot:
        """The slot a submission's `slot` answer names; a ValueError when this batch did not publish it."""
        if not whole_number(text) or int(text) >= len(self.slots):
            raise ValueError(f"slot: {text!r} is no slot of this batch")
        if self.open_slots is not None and int(text) not in self.open_slots:
            raise ValueError(f"slot: {text} is not one this top-up batch published")
        return self.slots[int(text)]

    def served(self, slots: list[Slot] | None = None) -> set[str]:
        """The published names of the files the batch's pages play (`slots`: default, the published
        ones): their videos, practice videos and the audio check's clips."""
        slots = self.published_slots() if slots is None else slots
        names = {v.video for s in slots for t in (*s.trials, *s.practice) for v in t.shown}
        return names | {clip["name"] for clip in self.briefing.get("clips", [])}

    def replace(self, **changes) -> "Plan":
        return dataclasses.replace(self, **changes)

    def to_json(self) -> str:
        data = dataclasses.asdict(self)
        del data["folder"]
        return json.dumps({"plan_version": PLAN_VERSION, **data}, indent=1, ensure_ascii=False)


def load_plan(folder: str | Path) -> Plan:
    """The plan of a batch folder (`batch build` wrote it); a UserError names the fix."""
    folder = Path(folder)
    path = folder / PLAN_FILE
    if folder.is_file():
        raise UserError(f"{folder} is a file; give the batch's folder (the one holding {PLAN_FILE})")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise UserError(f"{folder}: no {PLAN_FILE} here; give the folder `gesture-study batch build` wrote") from err
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise UserError(f"{path}: not a readable batch plan ({err}); build the batch again") from err
    version = data.get("plan_version") if isinstance(data, dict) else None
    if version not in (1, PLAN_VERSION):
        raise UserError(f"{path}: plan version {version!r}, which this gesture-study (plan version {PLAN_VERSION}) "
                        "does not know; read it with the version that built it, or build the batch again")
    try:
        return _plan(_from_version_1(data) if version == 1 else data, folder)
    except (KeyError, TypeError, ValueError) as err:
        raise UserError(f"{path}: not a complete batch plan ({type(err).__name__}: {err}); build the batch again") from err


def _plan(data: dict, folder: Path | None) -> Plan:
    # Slots repeat the same few videos, sentences and trials in other orders: each is made once and
    # shared (frozen, so safely), which makes reading a plan of 10,000 slots about as quick as its JSON.
    made: dict[tuple, object] = {}

    def once(kind, *fields):
        return made.get((kind, *fields)) or made.setdefault((kind, *fields), kind(*fields))

    def sentences(items):
        return tuple(once(Sentence, s["id"], s["text"]) for s in items)

    def trial(t):
        shown = tuple(once(Shown, v["method"], v["video"], v["url"], v["duration"], v.get("motion_of", ""))
                      for v in t["shown"])
        return once(Trial, t["position"], t["sentence_id"], shown)

    slots = tuple(Slot(s["number"], sentences(s["sentences"]), tuple(trial(t) for t in s["trials"]), dict(s["design"]),
                       tuple(trial(t) for t in s.get("practice", ())))
                  for s in data["slots"])
    open_slots = data.get("open_slots")
    return Plan(study=data["study"], study_sha256=data["study_sha256"], batch_id=data["batch_id"],
                design=data["design"], platform=data["platform"], methods=tuple(data["methods"]),
                renderer=data["renderer"], sentences=sentences(data["sentences"]), participants=data["participants"],
                cycle=data["cycle"], full_cycle=data["full_cycle"], base_url=data["base_url"], seed=data["seed"],
                settings=dict(data["settings"]), platform_settings=_platform_settings(data),
                exclusions=dict(data["exclusions"]), slots=slots, videos=dict(data["videos"]),
                open_slots=None if open_slots is None else tuple(open_slots), parents=tuple(data.get("parents", ())),
                briefing=dict(data.get("briefing", {})), folder=folder, **_names(data))


def _names(data: dict) -> dict:
    """The methods' labels, colours and the reference; a plan made before they were in it has its
    methods' own labels and the proposed model as the reference."""
    reference = data.get("reference", "proposed")
    if "labels" in data:
        return {"labels": dict(data["labels"]), "colours": dict(data.get("colours", {})), "reference": reference}
    from baselines.registry import colour_of, label_of

    return {"labels": {m: label_of(m) for m in data["methods"]},
            "colours": {m: c for m in data["methods"] if (c := colour_of(m))}, "reference": reference}


def _platform_settings(data: dict) -> dict:
    """The plan's platform settings, with the defaults of keys the platform gained since the plan
    was made (an older batch keeps working: MTurk's `question` is "html", as it was then)."""
    from study.platforms import get_platform

    defaults = {key: default for key, (_, default) in get_platform(data["platform"]).settings.items()}
    return {**defaults, **data["platform_settings"]}


def _from_version_1(old: dict) -> dict:
    """A plan of version 1 (the Likert design on MTurk, before both were seams) in version 2's terms."""
    slots = [{"number": s["slot"], "sentences": s["sentences"],
              "trials": [{"position": t["position"], "sentence_id": t["sentence_id"],
                          "shown": [{"method": t["method"], "video": t["video"], "url": t["url"],
                                     "duration": t["duration"]}]} for t in s["trials"]],
              "design": {"items": s["items"], "flipped": s["flipped"], "checks": s["checks"]}} for s in old["slots"]]
    return {**{k: v for k, v in old.items() if k not in ("slots", "hit", "impressions")},
            # the id its responses carry: ingestion named a batch without one by its study
            "batch_id": old.get("batch_id") or old["study"], "platform": "mturk",
            "settings": {"impressions": old.get("impressions", True),
                         "attention_checks": any("words" in s["checks"] for s in old["slots"])},
            "platform_settings": dict(old.get("hit", {})), "slots": slots}
