"""The study server's results file: every recorded submission as one CSV row, in the toolkit's own
terms, for platforms whose answers never pass through the platform (Prolific sends participants to
the server and keeps only who took part). `responses ingest` reads it, whatever the batch's
platform, as it reads MTurk's batch results; the admin page exports it; simulated participants of
a Prolific batch are written in it.

    participant, assignment, task, started, submitted, seconds, answer.slot, answer.batch, answer.q1, ..., check

`check` is a keyed hash (HMAC-SHA256 with the batch folder's secret, `study.batch_folder.batch_key`) of
the row's values: `responses ingest` refuses a row whose cells were changed after the export (a
slot number edited would score its answers with another slot's order), as a problem of that row.
A file without the column (exported before it was added) is read unchecked.

Times are ISO 8601 (UTC); written by the toolkit's CSV writer (`core.spreadsheet`: CRLF line ends,
every cell a spreadsheet of any locale would split or run quoted or marked as text).
"""

from __future__ import annotations

import csv
import hashlib
import hmac
import json
from pathlib import Path

from core.paths import atomic_output
from core.spreadsheet import csv_text
from study.platforms.base import read_results_csv, row_submission
from study.submissions import Submission, seconds_of

COLUMNS = ["participant", "assignment", "task", "started", "submitted", "seconds"]
ANSWER = "answer."  # the prefix of an answer's column
CHECK = "check"  # the last column: the row's keyed hash


def row_check(row: dict, key: bytes) -> str:
    """The keyed hash of a row's values as written (an empty answer counts as none, as an
    optional field the page did not send)."""
    kept = sorted((k, v) for k, v in row.items() if k != CHECK and v not in ("", None))
    text = json.dumps(kept, ensure_ascii=False)
    return hmac.new(key, b"export\x1f" + text.encode(), hashlib.sha256).hexdigest()[:32]


def export_text(submissions: list, fields: list[str], key: bytes | None = None) -> str:
    """The results file's text of `submissions`; `fields`: the page's fields, the columns' order
    (a field a submission has and `fields` lacks gets a column after them); `key`: the batch's
    secret, which signs each row in a last `check` column."""
    names = list(dict.fromkeys([*fields, *(name for sub in submissions for name in sub.answers)]))
    rows = [{"participant": sub.participant, "assignment": sub.assignment, "task": sub.task,
             "started": sub.started, "submitted": sub.submitted,
             "seconds": "" if sub.seconds is None else f"{sub.seconds:g}",
             **{ANSWER + name: sub.answers.get(name, "") for name in names}} for sub in submissions]
    if key is not None:
        rows = [{**row, CHECK: row_check(row, key)} for row in rows]
    return csv_text(COLUMNS + [ANSWER + name for name in names] + ([CHECK] if key is not None else []), rows)


def write_export(submissions: list, path: Path, fields: list[str], append: bool = False,
                 key: bytes | None = None) -> Path:
    """`export_text` written to `path` whole (atomically), or its rows added (`append`; the header
    when the file is new, refused when the file has other columns); `key`: as `export_text`."""
    path = Path(path)
    text = export_text(submissions, fields, key)
    if append and path.exists():
        header, _, rows = text.partition("\r\n")
        with open(path, newline="", encoding="utf-8-sig") as f:
            if next(csv.reader(f), []) != next(csv.reader([header])):
                raise ValueError("it has other columns than this batch's results (another version wrote it)")
        with open(path, "a", encoding="utf-8", newline="") as f:
            f.write(rows)
        return path
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8", newline="")
    return path


def is_export(path: Path) -> bool:
    """Whether `path` is a results file of the study server (its header starts with `COLUMNS`)."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            return next(csv.reader(f), [])[:len(COLUMNS)] == COLUMNS
    except (OSError, UnicodeDecodeError, csv.Error):
        return False  # the platform's reader says what is wrong with it


def read_export(paths: list[Path], platform: str, key: bytes | None = None) -> list:
    """Every row of the results files as Submissions (a row it cannot use carries its problem);
    `key`: the batch's secret, against which each row's `check` is held."""
    return read_results_csv(paths, tuple(COLUMNS), f"a study server results file of {platform}; export it from the "
                            "server (its admin page) or ingest with --db",
                            lambda row, source: _submission(row, source, key))


def _submission(row: dict, source: tuple[str, int], key: bytes | None = None) -> Submission:
    sub, row = row_submission(row, source, {name: name for name in COLUMNS[:5]})
    if sub.problem:
        return sub
    if key is not None and CHECK in row and not hmac.compare_digest(row[CHECK] or "", row_check(row, key)):
        sub.problem = (CHECK, f"{CHECK}: the row's cells differ from what the study server exported (edited after "
                              "the export, or exported for another batch); ingest the file as exported, or --db")
        return sub
    sub.answers = {k[len(ANSWER):]: v for k, v in row.items() if k.startswith(ANSWER) and v is not None}
    try:
        sub.seconds = seconds_of(row.get("seconds", ""))
    except ValueError as err:
        sub.problem = ("seconds", f"seconds: {err}")
    return sub
