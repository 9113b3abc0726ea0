"""Results in: a platform's results files (or the pilot's) -> the tidy responses table `analyze` reads.

The batch's platform reads its results into neutral submissions (`study.submissions.Submission`);
each is matched to its slot of the plan, and the batch's design scores it (`Design.score`: the
Likert design unflips its answers) into rows of the tidy table: participant, sentence_id, method,
position, the design's columns (index, item, score, flipped), batch, assignment. Participants
appear only as keyed pseudonyms (HMAC-SHA256 with a secret made on the first ingest and kept in
the batch folder, never in an output), the same on every ingest, so a returning participant is
recognised. Ingesting is idempotent: assignments already in the output are left as they are and
counted; only new ones are added. And all or nothing: a run's tables, problems and list of
participants replace the old ones together (`core.file_sets`), so an ingest interrupted anywhere
(Ctrl-C, kill -9, a full disk) and run again adds every assignment once; one ingest at a time
writes into a folder. Each submission is held to its page's fields as the pilot holds a form
(`check_submission`): a column missing from the file is every row's problem (not a failed check
of each person), a value no page sends ("03") is refused, as are rows of another batch (every page
says its batch) and rows whose page says another slot than its HIT was made for (`Input.slot`).
Cells a spreadsheet would run as formulas are written as text (`core.spreadsheet`). A record that cannot be used (a missing column, broken answer
JSON, a score off the scale, an unknown slot, a duplicate assignment with other answers, an empty
answer) is never dropped silently: it goes to `problems.csv` with its file, row, column and reason,
and no participant id.

    responses/
      responses.csv, responses.parquet   the tidy table (the same rows)
      participants.csv                   who is excluded and why (`study.exclusions`)
      assignments.csv                    each assignment's slot and the answers the exclusions read
      problems.csv                       the records that could not be used (of every file ingested, kept
                                         until that file is ingested again)
      study.json                         what the analysis needs to know of the study, as data
"""

from __future__ import annotations

import csv
import hashlib
import hmac
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from core.errors import UserError
from core.file_sets import recover, replaced_together
from core.paths import write_text_atomically
from core.processes import folder_lock
from core.spreadsheet import spreadsheet_safe_table, spreadsheet_unsafe_row, write_csv
from study.batch_folder import DATABASE_FILE, PARTICIPANTS_FILE, batch_key
from study.definitions import (ASSIGNMENT_COLUMNS, colour_of, label_of, PARTICIPANT_COLUMNS, PROBLEM_COLUMNS,
                               response_columns)
from study.designs import get_design
from study.plan import load_plan
from study.platforms import get_platform
from study.platforms.export import is_export, read_export
from study.submissions import answers_digest, check_submission

JOURNAL = ".ingest-journal"  # in the responses folder while an ingest replaces its tables (`core.file_sets`)
OUTPUTS = ("responses.csv", "responses.parquet", "assignments.csv", "participants.csv", "problems.csv", "study.json")


@dataclass
class Ingested:
    """What an ingest did: assignments added, already present, and the problems found."""

    added: list[str] = field(default_factory=list)
    already: list[str] = field(default_factory=list)
    problems: list[dict] = field(default_factory=list)
    recovered: str | None = None  # what an interrupted ingest before it left: "finished" or "discarded"


def pseudonymiser(batch: Path):
    """A platform's participant id -> a stable pseudonym, keyed by the batch folder's secret."""
    key = batch_key(batch)
    return lambda person: "P" + hmac.new(key, person.encode(), hashlib.sha256).hexdigest()[:12]


PLAIN_ID = re.compile(r'[!#-~]+')  # printable ASCII but the space and the quote: written as it is


def people_text(people) -> str:
    """Platform ids one per line: as they are when plain (`PLAIN_ID`), else a JSON string with
    every character past ASCII escaped (`"\\u2028"`), so no line break of any kind (CR, LF,
    U+2028, U+2029, U+0085, ...) is inside a line and every id comes back as it was."""
    return "".join((p if PLAIN_ID.fullmatch(p) else json.dumps(p, ensure_ascii=True)) + "\n" for p in sorted(people))


def read_people(path: Path) -> list[str]:
    """The ids of a list `people_text` wrote (empty when there is none), or an older version: plain
    ids as they are, the others JSON-quoted. Split at LF only: an older list held U+2028 and its
    kind unescaped inside its quotes."""
    if not path.exists():
        return []
    lines = (line.removesuffix("\r") for line in path.read_text(encoding="utf-8").split("\n"))
    return [json.loads(line) if line.startswith('"') else line for line in lines if line]


def past_participants(batch: Path) -> set[str]:
    """The platform ids that took part in this batch (and, for a top-up, in the batches before it)."""
    return set(read_people(batch / PARTICIPANTS_FILE))


def record_participants(batch: Path, people: set[str], stage=None) -> None:
    """Add `people` to the batch's private list (mode 0600, rewritten whole; `stage`: a
    `replaced_together` run it is part of)."""
    known = past_participants(batch)
    if people <= known:
        return
    if stage is None:
        write_text_atomically(batch / PARTICIPANTS_FILE, people_text(known | people), private=True)
        return
    path = stage(batch / PARTICIPANTS_FILE)
    os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))  # private before anything is in it
    path.write_text(people_text(known | people), encoding="utf-8")


def ingest(results: list[str | Path], batch: str | Path, out: str | Path, db: str | None = None) -> Ingested:
    """Add the results' new assignments to the tidy responses in `out`; returns what was done.
    `db`: also the submissions the study server recorded (`study.server`): "" for its SQLite file
    in the batch folder, or its database's URL.

    All or nothing per run: the tables, the problems and the batch's list of participants change
    together (`core.file_sets`), so an ingest interrupted anywhere, run again, adds every
    assignment once. One ingest at a time writes into `out` and the batch folder."""
    batch, out = Path(batch), Path(out)
    plan = load_plan(batch)
    design, platform = get_design(plan.design), get_platform(plan.platform)
    for name in OUTPUTS:  # before any work: a folder where a table goes
        if (out / name).is_dir():
            raise UserError(f"{{param}} {out}: {out / name} is a folder where the {name} table goes; move it away",
                            param="out")
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out, "ingest", "out"), folder_lock(batch, "ingest", "batch"):
        recovered = recover(out / JOURNAL)  # what an interrupted ingest left: finished, or undone
        submissions, key = [], batch_key(batch)  # the key checks the server's exports' rows
        for path in map(Path, results):  # the platform's results, or the study server's export of any batch
            submissions += read_export([path], platform.name, key) if is_export(path) else platform.read_results([path])
        if db is not None:
            submissions += _server_submissions(plan, batch, db)
        done = _ingest_locked(submissions, results, plan, design, batch, out)
        done.recovered = recovered
    return done


def _server_submissions(plan, batch: Path, db: str) -> list:
    from study.server.store import Store

    if not db and not (batch / DATABASE_FILE).is_file():
        raise UserError(f"{{param}}: {batch} has no study server database ({DATABASE_FILE}); serve the batch first "
                        "(gesture-study serve) or give the database's URL", param="db")
    return Store.open(plan, db or None).submissions()


def _ingest_locked(submissions, results, plan, design, batch: Path, out: Path) -> Ingested:
    pseudonym = pseudonymiser(batch)
    known = _read_csv(out / "assignments.csv")
    seen = {r["assignment"]: r["answers_sha256"] for r in known}  # assignment -> the hash of its answers
    done = Ingested()
    columns = response_columns(design)
    new = {c: [] for c in columns}  # the new tidy rows, column by column
    new_assignments, people = [], set()
    for sub in submissions:
        where = {"file": sub.source[0], "row": sub.source[1]}
        if sub.participant:  # took part, even if their answers are unusable: kept out of a top-up, whatever the id
            people.add(sub.participant)
        if sub.problem is not None:
            done.problems.append({**where, "column": sub.problem[0], "reason": sub.problem[1]})
            continue
        try:
            digest = answers_digest(sub.answers)
            if sub.assignment in seen:
                if seen[sub.assignment] not in (digest, answers_digest(sub.answers, legacy=True)):
                    raise ValueError("a second copy of this assignment with other answers")
                done.already.append(sub.assignment)
                continue
            slot = plan.slot_of(sub.slot)
            rows = design.score(plan, slot, sub.answers)  # its own words for an answer it cannot score
            check_submission(plan, design, slot, sub.answers, also=None)
        except ValueError as err:
            column = str(err).split(": ")[0] if ": " in str(err) else "Answer"
            done.problems.append({**where, "column": column, "reason": str(err)})
            continue
        seen[sub.assignment] = digest
        participant = pseudonym(sub.participant)
        n = len(rows["sentence_id"])
        for column, values in rows.items():
            new[column] += values
        for column, value in (("participant", participant), ("batch", plan.batch_id), ("assignment", sub.assignment)):
            new[column] += [value] * n
        new_assignments.append({"assignment": sub.assignment, "participant": participant, "slot": str(slot.number),
                                "work_seconds": "" if sub.seconds is None else f"{sub.seconds:g}",
                                "answers_sha256": digest,
                                "answers": json.dumps(design.kept_answers(sub.answers), ensure_ascii=False)})
        done.added.append(sub.assignment)
    read_now = {Path(p).name for p in results}  # a file read again has its problems found again
    earlier = [p for p in _read_csv(out / "problems.csv") if p["file"] not in read_now]
    responses = _read_responses(out, new, columns) if done.added else None
    with replaced_together(out / JOURNAL) as stage:
        if done.added:
            _write(stage, out, plan, design, responses, known + new_assignments)
        _write_table(stage(out / "problems.csv"), PROBLEM_COLUMNS, earlier + done.problems)
        record_participants(batch, people, stage)
    return done


def _read_responses(out: Path, new: dict[str, list], columns: dict[str, str]):
    """The responses already in `out` (its Parquet copy, quicker to read than the CSV) with the new
    rows, as one arrow table."""
    import pyarrow as pa
    import pyarrow.csv
    import pyarrow.parquet

    schema = pa.schema([(c, pa.type_for_alias(kind)) for c, kind in columns.items()])
    table = pa.table(new, schema=schema)
    if (out / "responses.parquet").exists():
        old = pyarrow.parquet.read_table(out / "responses.parquet")
    elif (out / "responses.csv").exists():
        old = pyarrow.csv.read_csv(out / "responses.csv", convert_options=pyarrow.csv.ConvertOptions(
            column_types=schema))
    else:
        return table
    return pa.concat_tables([old.select(list(columns)).cast(schema), table])


def _read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return [spreadsheet_unsafe_row(row) for row in csv.DictReader(f)]


def _write(stage, out: Path, plan, design, responses, assignments: list[dict]) -> None:  # responses: an arrow table
    """The responses (CSV and Parquet), assignments, participants and study tables, staged
    (`stage`) to replace the old ones together. The participants table says who is excluded and
    why (`study.exclusions`)."""
    import pyarrow.csv
    import pyarrow.parquet

    from study.exclusions import exclusion_reasons

    reasons = exclusion_reasons(plan, assignments, responses.to_pandas())
    participants = {}
    for record in assignments:
        entry = participants.setdefault(record["participant"], {"participant": record["participant"], "excluded": False,
                                                                "reason": "", "assignments": [], "slots": [],
                                                                "work_seconds": 0.0})
        entry["assignments"].append(record["assignment"])
        entry["slots"].append(record["slot"])
        entry["work_seconds"] += float(record["work_seconds"] or 0)
    for entry in participants.values():
        entry["assignments"], entry["slots"] = " ".join(entry["assignments"]), " ".join(entry["slots"])
        entry["reason"] = "; ".join(reasons.get(entry["participant"], []))
        entry["excluded"] = bool(entry["reason"])
    pyarrow.csv.write_csv(spreadsheet_safe_table(responses), stage(out / "responses.csv"),  # 7x pandas' speed
                          pyarrow.csv.WriteOptions(eol="\r\n"))  # every text cell quoted, as `core.spreadsheet` asks
    pyarrow.parquet.write_table(responses, stage(out / "responses.parquet"))
    _write_table(stage(out / "assignments.csv"), ASSIGNMENT_COLUMNS, assignments)
    _write_table(stage(out / "participants.csv"), PARTICIPANT_COLUMNS, list(participants.values()))
    # analysis.data.StudyRecord's names and version
    study = {"version": 2, "study": plan.study, "design": plan.design,
             "scale": list(design.scale) if design.scale else None,
             "methods": list(plan.methods), "method_labels": {m: plan.labels.get(m) or label_of(m) for m in plan.methods},
             "method_colours": {m: c for m in plan.methods if (c := plan.colours.get(m) or colour_of(m))},
             "reference": plan.reference,
             **design.analysis()}
    stage(out / "study.json").write_text(json.dumps(study, indent=1, ensure_ascii=False), encoding="utf-8")


def _write_table(path: Path, columns: list[str], rows: list[dict]) -> None:
    write_csv(path, columns, rows)
