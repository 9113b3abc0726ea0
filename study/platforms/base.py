"""What a crowd platform is: the one class every platform subclasses (`Platform`).

A platform owns what depends on where participants come from: its settings in the study file
(`[platform]`), where a page's form goes and what the page reads from its address (`submit`, data
for `study/designs/submit.js`), the files a batch needs there (`batch_files`), its results format
read into the toolkit's neutral `study.submissions.Submission` and written from it (simulated
participants and the lab pilot write what the platform would give), publishing, and keeping past
participants out of a top-up batch. The rest of the study code never names a platform's terms.
"""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Arrival:
    """A participant arriving at the study server, as their platform's link names them."""

    participant: str  # the platform's id of the person
    assignment: str  # the platform's id of this attempt (a Prolific session, an MTurk assignment)
    details: dict = field(default_factory=dict)  # kept with the lease: "task" (the platform's task id), where to end
    preview: bool = False  # the platform shows the task before anyone takes it (MTurk's preview): no slot is taken


MAX_CELL = 131072  # characters of a results cell: more than any field of a page (its text areas hold 2,000)


def read_results_csv(paths: list[Path], required: tuple[str, ...], not_it: str, record) -> list:
    """Every row of the CSV results files as Submissions, `record(row, (file name, row number))`
    making each; a file without the `required` columns is a UserError ("{path}: not {not_it} (no
    ...)"), as is one that cannot be read."""
    import csv

    from core.errors import UserError

    out = []
    csv.field_size_limit(1 << 30)  # a huge cell is one row's problem (`row_problem`), not the whole file's
    for path in paths:
        try:
            with open(path, newline="", encoding="utf-8-sig") as f:
                reader = csv.DictReader(f)
                missing = [c for c in required if c not in (reader.fieldnames or [])]
                if missing:
                    raise UserError(f"{path}: not {not_it} (no {', '.join(missing)} column)")
                out += [record(row, (Path(path).name, number)) for number, row in enumerate(reader, start=2)]
        except FileNotFoundError as err:
            raise UserError(f"{path}: no such results file") from err
        except (OSError, UnicodeDecodeError, csv.Error) as err:
            raise UserError(f"{path}: cannot read it as CSV ({err})") from err
    return out


def row_submission(row: dict, source: tuple[str, int], columns: dict[str, str]):
    """(the Submission of a results row without its answers yet, the row's values as written):
    `columns` names the file's column of each of participant, assignment, task, started and
    submitted; the Submission carries the row's problem when it has one (`row_problem`)."""
    from core.spreadsheet import spreadsheet_unsafe_row
    from study.submissions import Submission

    extra = row.pop(None, None)  # cells past the header's columns
    row = spreadsheet_unsafe_row(row)  # as the toolkit's writers wrote them
    sub = Submission(**{name: row.get(column) or "" for name, column in columns.items()}, source=source)
    sub.problem = row_problem(row, extra, sub, (columns["assignment"], columns["participant"]))
    return sub, row


def row_problem(row: dict, extra, sub, ids: tuple[str, str]) -> tuple[str, str] | None:
    """What makes a results row unusable before its answers are read (None: nothing): cells past
    the header's, a cell over `MAX_CELL`, an empty assignment or participant (`ids`: their columns)."""
    if extra:
        return "row", f"{len(extra)} more cell(s) than the header has columns"
    huge = next((k for k, v in row.items() if v is not None and len(v) > MAX_CELL), None)
    if huge is not None:
        return huge, f"{huge}: a cell of {len(row[huge]):,} characters, over the {MAX_CELL:,} a page sends"
    if not sub.assignment or not sub.participant:
        return (ids[0] if not sub.assignment else ids[1]), "empty"
    return None


DEVICES = ("desktop", "tablet", "mobile")  # what a study may run on ([platform] devices), as Prolific names them


def check_devices(settings: dict, where, allow_any: bool = False) -> None:
    """Refuse a [platform] `devices` that is not some of `DEVICES` separated by commas (`allow_any`:
    empty means any)."""
    from core.errors import UserError

    text = settings["devices"]
    devices = [d.strip() for d in text.split(",")]
    if (text.strip() or not allow_any) and (not devices or any(d not in DEVICES for d in devices)):
        raise UserError(f"{where('platform', 'devices')}: devices = {text!r}; some of {', '.join(DEVICES)}, separated "
                        f"by commas{' (empty: any)' if allow_any else ''}")


def plain_id(text) -> bool:
    """An id as platforms make them: 1 to 64 ASCII letters, digits, '-' and '_' (nothing else is
    kept, echoed or looked up)."""
    return isinstance(text, str) and re.fullmatch(r"[A-Za-z0-9_-]{1,64}", text) is not None


class Platform(ABC):
    """A crowd platform; subclass it, set the class attributes, implement the abstract methods (a
    platform lacking one cannot be made: Python names the methods it lacks)."""

    name: str = ""
    description: str = ""
    settings: dict[str, tuple] = {}  # [platform] keys besides `name`: key -> (type, default)
    submit: dict = {}  # the page's submit target: {"action", "defaults", "fields", "preview"} (submit.js)
    form_fields: tuple[str, ...] = ()  # fields `submit` adds to every form (an assignment id)
    frame_ancestors: tuple[str, ...] = ()  # origins that may show the served page in a frame (none: no framing)
    end_origins: tuple[str, ...] = ()  # origins the served end page sends participants on to

    # the study server (`study.server`) ----------------------------------------------------------
    def arrival(self, plan, query) -> Arrival:
        """Who arrives at the study server with this query string (`query`: a mapping); a
        ValueError, in words for the participant, when the link lacks what the platform adds."""
        raise ValueError(f"this study's pages are not served here ({self.name} shows them itself)")

    def serving_notes(self, plan) -> list[str]:
        """Lines the study server prints as it starts: what the operator should know of this
        platform's arrivals now (nothing by default)."""
        return []

    def lease_seconds(self, plan) -> float | None:
        """How long a participant of this platform holds a slot: the platform's own time limit for
        the task when it has one (a slot is not offered again while the platform still lets the
        participant finish), else None (the server's default, an hour)."""
        return None

    def finish(self, plan, lease, failed_check: bool) -> dict | None:
        """Where a participant goes once their answers are recorded: None (the server's thank-you
        page), {"redirect": URL} or {"post": URL, "fields": {...}} (a form sent on to the
        platform). `failed_check`: they failed an attention check (`Design.failed_checks`)."""
        return None

    def leave(self, plan, lease, reason: str) -> dict | None:
        """Where a participant goes who leaves without answers (`reason`: "no_consent", they
        declined; "screened_out", the sound check failed): None (the server's page asking them to
        return the task) or {"redirect": URL}."""
        return None

    def check_settings(self, settings: dict, where) -> None:
        """Refuse settings the platform would refuse (a UserError naming the key, `where("platform", key)`)."""

    def batch_files(self, plan, pages) -> dict[str, str]:
        """The files the batch needs on the platform (`pages`: the batch's `study.pages.Pages`):
        relative path -> text."""
        return {}

    @abstractmethod
    def read_results(self, paths: list[Path]) -> list:
        """Every record of the platform's results files as Submissions (in file and row order; a
        record it cannot use carries its `problem`); a file that is not its results file is a UserError."""

    @abstractmethod
    def write_results(self, plan, submissions: list, path: Path, fields: list[str], append: bool = False) -> Path:
        """Submissions in the platform's results format (`fields`: the page's fields, the columns'
        order); `append`: added to the file (made when missing), else the file written whole."""

    def confirm(self, plan, count: int) -> str:
        """The question asked before publishing `count` tasks live (what they cost)."""
        return f"Publish {count} tasks live on {self.name}? Type yes: "

    @abstractmethod
    def publish(self, batch: Path, plan, live: bool, client, log, keep_out: list[str]) -> dict:
        """Publish the batch's tasks that its record (`published.json`) does not hold yet, keeping
        the participants of `keep_out` out; returns the record."""
