"""Results in: MTurk batch-results CSVs (or the pilot's) -> the tidy responses table `analyze` reads.

Every assignment is matched to its slot's plan in `batch.json` (its sentences, method orders,
item order and flips), its answers are unflipped (an answer a on a flipped item scores 6 - a), and
each answered item becomes one row: participant, sentence_id, method, position, index, item, score,
flipped, batch. Workers appear only as keyed pseudonyms (HMAC-SHA256 with a secret made on the
first ingest and kept in the batch folder, never in an output), the same on every ingest, so a
returning worker is recognised. Ingesting is idempotent: assignments already in the output are
left as they are and counted; only new ones are added. A row that cannot be used (a missing
column, broken answer JSON, a score off the scale, an unknown slot, a duplicate assignment with
other answers, an empty answer) is never dropped silently: it goes to `problems.csv` with its file,
row, column and reason, and no WorkerId.
"""

from __future__ import annotations

import csv
import hashlib
import hmac
import json
import os
import secrets
from dataclasses import dataclass, field
from pathlib import Path

from model.errors import UserError
from study.batch_plan import slot_of, whole_number
from study.questionnaire import table_ii

KEY_FILE = ".pseudonym_key"  # in the batch folder; outputs never hold it
RESPONSE_COLUMNS = ["participant", "sentence_id", "method", "position", "index", "item", "score", "flipped", "batch",
                    "assignment"]
PARTICIPANT_COLUMNS = ["participant", "excluded", "reason", "assignments", "slots", "work_seconds"]
PROBLEM_COLUMNS = ["file", "row", "column", "reason"]


@dataclass
class Ingested:
    """What an ingest did: assignments added, already present, and the problems found."""

    added: list[str] = field(default_factory=list)
    already: list[str] = field(default_factory=list)
    problems: list[dict] = field(default_factory=list)


def pseudonymiser(batch: Path):
    """WorkerId -> a stable pseudonym, keyed by the batch folder's secret (made on first use)."""
    key_path = batch / KEY_FILE
    if not key_path.exists():
        fd = os.open(key_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(secrets.token_hex(32))
    key = bytes.fromhex(key_path.read_text().strip())
    return lambda worker: "P" + hmac.new(key, worker.encode(), hashlib.sha256).hexdigest()[:12]


def answers_of(row: dict) -> dict[str, str]:
    """A result row's answers: plain `Answer.name` columns, or crowd-form's `Answer.taskAnswers`
    JSON (a list whose first element maps names to values; a radio group {"1": false, "2": true})."""
    answers = {k[len("Answer."):]: v for k, v in row.items() if k.startswith("Answer.") and k != "Answer.taskAnswers"}
    task = row.get("Answer.taskAnswers")
    if task:
        try:
            parsed = json.loads(task)
            values = parsed[0] if isinstance(parsed, list) else parsed
            if not isinstance(values, dict):
                raise ValueError("not an object")
        except (ValueError, IndexError, TypeError) as err:
            raise ValueError(f"Answer.taskAnswers is not the JSON crowd-form writes ({err})") from err
        for name, value in values.items():
            if isinstance(value, dict):  # a radio group: the chosen key
                chosen = [k for k, on in value.items() if on is True]
                value = chosen[0] if len(chosen) == 1 else ""
            answers[name] = "" if value is None else str(value)
    return answers


def assignment_rows(plan: dict, answers: dict[str, str], participant: str, assignment: str) -> list[dict]:
    """The tidy rows of one assignment; a ValueError names the field at fault."""
    slot = slot_of(plan, answers.get("slot", ""))
    items = {item.field: item for item in table_ii()}
    rows = []
    for trial in slot["trials"]:
        for field_name, flipped in zip(slot["items"], slot["flipped"]):
            name = f"v{trial['position']}_{field_name}"
            value = answers.get(name, "")
            if value == "":
                raise ValueError(f"{name}: no answer")
            if not (whole_number(value) and 1 <= int(value) <= 5):
                raise ValueError(f"{name}: {value!r} is not an answer on the 1-5 scale")
            item = items[field_name]
            rows.append({"participant": participant, "sentence_id": trial["sentence_id"], "method": trial["method"],
                         "position": trial["position"], "index": item.index, "item": item.name,
                         "score": 6 - int(value) if flipped else int(value), "flipped": bool(flipped),
                         "batch": plan.get("batch_id") or plan["study"], "assignment": assignment})
    return rows


def read_results(paths: list[Path]) -> list[tuple[str, int, dict]]:
    """(file name, row number, row) of every results file; a file that is not a results CSV is an error."""
    out = []
    for path in paths:
        try:
            with open(path, newline="", encoding="utf-8-sig") as f:
                reader = csv.DictReader(f)
                missing = [c for c in ("AssignmentId", "WorkerId") if c not in (reader.fieldnames or [])]
                if missing:
                    raise UserError(f"{path}: not an MTurk results file (no {', '.join(missing)} column)")
                out += [(path.name, number, row) for number, row in enumerate(reader, start=2)]
        except FileNotFoundError as err:
            raise UserError(f"{path}: no such results file") from err
        except (OSError, UnicodeDecodeError, csv.Error) as err:
            raise UserError(f"{path}: cannot read it as CSV ({err})") from err
    return out


def ingest(results: list[str | Path], batch: str | Path, out: str | Path) -> Ingested:
    """Add the results' new assignments to the tidy responses in `out`; returns what was done."""
    batch, out = Path(batch), Path(out)
    try:
        plan = json.loads((batch / "batch.json").read_text())
    except FileNotFoundError as err:
        raise UserError(f"{batch}: no batch.json here; give the batch the results came from") from err
    rows = read_results([Path(p) for p in results])
    out.mkdir(parents=True, exist_ok=True)
    pseudonym = pseudonymiser(batch)
    responses = _read_csv(out / "responses.csv")
    known = _read_csv(out / "assignments.csv")
    seen = {r["assignment"]: r["answers_sha256"] for r in known}  # assignment -> the hash of its answers
    done = Ingested()
    new_rows, new_assignments = [], []
    for file, number, row in rows:
        assignment, worker = row.get("AssignmentId", ""), row.get("WorkerId", "")
        where = {"file": file, "row": number}
        if not assignment or not worker:
            done.problems.append({**where, "column": "AssignmentId" if not assignment else "WorkerId", "reason": "empty"})
            continue
        try:
            answers = answers_of(row)
            digest = hashlib.sha256(json.dumps(answers, sort_keys=True).encode()).hexdigest()
            if assignment in seen:
                if seen[assignment] != digest:
                    raise ValueError("a second copy of this assignment with other answers")
                done.already.append(assignment)
                continue
            participant = pseudonym(worker)
            tidy = assignment_rows(plan, answers, participant, assignment)
        except ValueError as err:
            column = str(err).split(":")[0] if ":" in str(err) else "Answer"
            done.problems.append({**where, "column": column, "reason": str(err)})
            continue
        seen[assignment] = digest
        new_rows += tidy
        new_assignments.append({"assignment": assignment, "participant": participant, "slot": answers["slot"],
                                "work_seconds": row.get("WorkTimeInSeconds", ""), "answers_sha256": digest,
                                "answers": json.dumps(_kept_answers(answers), ensure_ascii=False)})
        done.added.append(assignment)
    _write(out, plan, responses + new_rows, known + new_assignments, done.problems)
    return done


def _kept_answers(answers: dict) -> dict:
    """The answers the exclusions need besides the ratings (checks, free text, times)."""
    return {k: v for k, v in answers.items() if k.startswith("check_") or k.endswith(("_impression", "_seconds",
                                                                                      "_plays"))}


def _read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _write(out: Path, plan: dict, responses: list[dict], assignments: list[dict], problems: list[dict]) -> None:
    """Every output under a temporary name, renamed when complete; problems.csv is this ingest's.
    The participants table says who is excluded and why (`study.exclusions`)."""
    from study.exclusions import exclusion_reasons

    reasons = exclusion_reasons(plan, assignments, responses)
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
    tables = {"responses.csv": (RESPONSE_COLUMNS, responses),
              "assignments.csv": (["assignment", "participant", "slot", "work_seconds", "answers_sha256", "answers"],
                                  assignments),
              "participants.csv": (PARTICIPANT_COLUMNS, list(participants.values())),
              "problems.csv": (PROBLEM_COLUMNS, problems)}
    for name, (columns, rows) in tables.items():
        tmp = out / (name + ".part")
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, out / name)
    import pandas as pd

    table = pd.read_csv(out / "responses.csv")
    tmp = out / "responses.parquet.part"
    table.to_parquet(tmp, index=False)
    os.replace(tmp, out / "responses.parquet")
