"""What a study design is: the one class every design subclasses (`Design`), and the page
assembly they share (`page_html`).

A design owns everything that depends on how a participant is asked: which videos make one trial
(a page), what else each slot carries (item orders, flips, attention checks with their right
answers), the page and what it submits, how submitted answers become rows of the tidy responses
table (scoring, unflipping), how a simulated participant answers, and its own exclusion rules. The
rest of the study code (plan, batch, pilot, ingest, exclusions, simulated workers) asks the design.
The counterbalancing (`study.counterbalance`) is shared: each slot's sentences with the methods in
a Williams order.

Pages are self-contained HTML (styles and script inline, nothing fetched but the videos). A
design's template holds `{{PAGE_DATA}}` (the slot's page data, base64 JSON: texts never reach the
page as HTML) and `{{SUBMIT_SCRIPT}}` (`submit.js`: where the form goes, from the platform's submit
target in the data, and whether the page is a preview) and `{{WATCH_SCRIPT}}` (`watch.js`: the video player, the
time it played at normal speed in view and with sound, its plays, the lock until it ended, the
order the videos download in) with `{{PLAYER_STYLE}}` (`player.css`, the player's looks);
`{{STEPS_SCRIPT}}` (`steps.js` and `briefing.js`: the session's pages one at a time, the
briefing's among them, saved as they are finished); `page_values` fills any others.
"""

from __future__ import annotations

import base64
import html
import json
from abc import ABC, abstractmethod
from importlib import resources
from pathlib import Path

from study.submissions import Field


class Design(ABC):
    """A study design; subclass it, set the class attributes, implement the abstract methods (a
    design lacking one cannot be made: Python names the methods it lacks)."""

    name: str = ""
    template: tuple[str, str] | Path = ("", "")  # the page template: (package, file), or a file's path
    description: str = ""  # one line, for `study check` and the docs
    study_file: tuple[str, str] | None = None  # the commented study file `study init --design NAME` writes: (package, file)
    # the study file's tables this design reads: table -> key -> (type, default); "exclusions" adds
    # keys to the shared [exclusions] table
    tables: dict[str, dict[str, tuple]] = {}
    # the tidy responses' columns the design fills besides the shared ones: name -> arrow type name
    columns: dict[str, str] = {}
    scale: tuple[float, float] | None = None  # the lowest and highest score, for the analysis
    careless_kinds: tuple[str, ...] = ("caricature",)  # the careless participants `simulate` can be (see it)

    def needs_sound(self, plan) -> bool:
        """Whether the participant must hear the videos (default: yes): then the page counts no time
        played without sound as watched, and the briefing checks that they can hear."""
        return True

    def analysis(self) -> dict:
        """What the analysis needs to know of this design besides its scale, as data: the
        `indexes` in order and their `index_names` (written to `responses/study.json`)."""
        return {}

    def settings(self, study) -> dict:
        """What the plan keeps of the study file's design tables (default: its own tables' values
        but [exclusions], flattened)."""
        return {k: v for table, keys in self.tables.items() if table != "exclusions"
                for k, v in study.tables[table].items()}

    def check_study(self, study, where) -> None:
        """Refuse a study file this design cannot run (a UserError naming the key, `where(table, key)`)."""

    def schedule(self, study, sentence_ids: list[str]):
        """Who sees what: an object with `slots(n)` (each a `study.counterbalance.Slot`: its index and
        blocks of (sentence, methods in order)), `cycle` and `full_cycle`. Default: the Williams
        design over the study's methods, `sentences_per_participant` sentences each."""
        from study.counterbalance import counterbalance

        return counterbalance(study.methods, sentence_ids, study.sentences_per_participant)

    def mismatches(self, study, durations: dict[str, float]) -> dict[str, str]:
        """sentence id -> the sentence whose motion (every method's) is also rendered with this
        sentence's speech, as a mismatched stimulus; `durations`: each sentence's speech in seconds.
        Default: none."""
        return {}

    @abstractmethod
    def trials(self, slot, videos: dict, settings: dict) -> list:
        """The trials (`study.plan.Trial`) of schedule slot `slot` (`study.counterbalance.Slot`);
        `videos`: (sentence id, method) -> `study.plan.Shown`, and (sentence id, method,
        "mismatched") for the mismatched stimuli `mismatches` asked for."""

    def slot_data(self, study, slot, trials: list, texts: dict[str, str]) -> dict:
        """The design's own data of a slot (kept in the plan, JSON-able): orders, flips, checks
        with their right answers. `texts`: sentence id -> text, for every sentence of the study."""
        return {}

    @abstractmethod
    def page_data(self, plan, slot) -> dict:
        """What the slot's page needs, and no more: no method names, no right answers."""

    def page_values(self) -> dict[str, str]:
        """The template's own placeholders (`{{NAME}}` -> text) besides PAGE_DATA and SUBMIT_SCRIPT."""
        return {}

    @abstractmethod
    def fields(self, plan, slot) -> dict[str, Field]:
        """The form fields the slot's page submits, in order (`slot` among them)."""

    @abstractmethod
    def score(self, plan, slot, answers: dict[str, str]) -> dict[str, list]:
        """One submission's rows of the tidy responses table, column by column (`sentence_id`,
        `method`, `position` and the design's `columns`); a ValueError "FIELD: reason" for an
        answer that cannot be scored."""

    def kept_answers(self, answers: dict[str, str]) -> dict[str, str]:
        """The answers the exclusion rules need besides the scores (kept in assignments.csv)."""
        return {}

    def simulation(self, plan, model, rng) -> object:
        """What simulated participants share (offsets drawn once per batch), before any answers."""
        return None

    @abstractmethod
    def simulate(self, plan, slot, model, rng, careless: bool, shared) -> tuple[dict[str, str], float]:
        """A simulated participant's answers to `slot` (the page's fields, `slot` among them) and
        their seconds on the task; `model`: the answer model (`analysis.SimulationConfig` or
        anything with its fields), `careless`: False, or one of `careless_kinds` ("caricature",
        the first, is also True: answering at random, rushing)."""

    def failed_checks(self, plan, slot, answers: dict[str, str], rules: dict) -> list[str]:
        """The attention checks one submission failed, in words (the study server sends such a
        participant to the platform's failed-check end, where the study file asks for one)."""
        return []

    def exclusion_reasons(self, plan, records: list[dict], responses, rules: dict) -> dict[str, list[str]]:
        """participant -> the reasons this design's rules exclude them. `records`: assignments.csv's
        rows (participant, slot, answers as JSON, ...); `responses`: the tidy table (a DataFrame);
        `rules`: the [exclusions] settings."""
        return {}


def encode_page_data(data: dict) -> str:
    """Base64 (URL-safe) of the JSON: safe through any CSV and `${...}` substitution."""
    return base64.urlsafe_b64encode(json.dumps(data, ensure_ascii=False).encode()).decode()


def page_html(design: Design, encoded: str) -> str:
    """The design's page with its data (a slot's base64 JSON, or a platform's placeholder)."""
    if isinstance(design.template, Path):
        page = design.template.read_text(encoding="utf-8")
    else:
        package, name = design.template
        page = resources.files(package).joinpath(name).read_text(encoding="utf-8")
    def script(name):
        return resources.files("study.designs").joinpath(f"{name}.js").read_text(encoding="utf-8")

    scripts = {f"{name.upper()}_SCRIPT": script(name) for name in ("submit", "watch")}
    scripts["STEPS_SCRIPT"] = script("steps") + script("briefing")  # the pages in order, the briefing's among them
    scripts["PLAYER_STYLE"] = resources.files("study.designs").joinpath("player.css").read_text(encoding="utf-8")
    for key, value in {**design.page_values(), **scripts}.items():
        page = page.replace("{{" + key + "}}", value)
    return page.replace("{{PAGE_DATA}}", html.escape(encoded))
