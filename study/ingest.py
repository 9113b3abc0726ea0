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
import secrets
from dataclasses import dataclass, field
from pathlib import Path

from core.errors import UserError
from core.paths import atomic_output, write_text_atomically
from study.batch_plan import slot_of
from study.questionnaire import table_ii

KEY_FILE = ".pseudonym_key"  # in the batch folder; outputs never hold it
WORKERS_FILE = ".past_workers"  # in the batch folder: the WorkerIds that took part (this batch and before)
KEEP_OUT_FILE = ".keep_out"  # in a top-up's folder: the WorkerIds it keeps out, fixed when it is made
RESPONSE_COLUMNS = ["participant", "sentence_id", "method", "position", "index", "item", "score", "flipped", "batch",
                    "assignment"]
PARTICIPANT_COLUMNS = ["participant", "excluded", "reason", "assignments", "slots", "work_seconds"]
PROBLEM_COLUMNS = ["file", "row", "column", "reason"]
ASSIGNMENT_COLUMNS = ["assignment", "participant", "slot", "work_seconds", "answers_sha256", "answers"]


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
        write_text_atomically(key_path, secrets.token_hex(32), private=True)
    key = bytes.fromhex(key_path.read_text().strip())
    return lambda worker: "P" + hmac.new(key, worker.encode(), hashlib.sha256).hexdigest()[:12]


def past_workers(batch: Path) -> set[str]:
    """The WorkerIds that took part in this batch (and, for a top-up, in the batches before it)."""
    path = batch / WORKERS_FILE
    return set(path.read_text().split()) if path.exists() else set()


def record_workers(batch: Path, workers: set[str]) -> None:
    """Add `workers` to the batch's private list (mode 0600, rewritten atomically)."""
    known = past_workers(batch)
    if workers <= known:
        return
    write_text_atomically(batch / WORKERS_FILE, "".join(w + "\n" for w in sorted(known | workers)), private=True)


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


SCALE_ANSWERS = {"1": 1, "2": 2, "3": 3, "4": 4, "5": 5}  # a form's answer on the 1-5 scale, exactly


def slot_columns(plan: dict, slot: dict) -> tuple[list[str], dict[str, list]]:
    """A slot's answer fields in order (video by video, item by item), and the columns its tidy
    rows share whatever was answered."""
    trials, fields, k = slot["trials"], slot["items"], len(slot["items"])
    items = [_ITEMS[f] for f in fields]
    names = [f"v{t['position']}_{f}" for t in trials for f in fields]
    columns = {"sentence_id": [t["sentence_id"] for t in trials for _ in range(k)],
               "method": [t["method"] for t in trials for _ in range(k)],
               "position": [t["position"] for t in trials for _ in range(k)],
               "index": [item.index for item in items] * len(trials), "item": [item.name for item in items] * len(trials),
               "flipped": [bool(f) for f in slot["flipped"]] * len(trials)}
    return names, columns


_ITEMS = {item.field: item for item in table_ii()}


def assignment_scores(plan: dict, answers: dict[str, str], layouts: dict) -> tuple[int, list[int]]:
    """(slot number, the unflipped scores in the slot's field order) of one assignment; a
    ValueError names the field at fault. `layouts` caches `slot_columns` by slot number."""
    slot = slot_of(plan, answers.get("slot", ""))
    if slot["slot"] not in layouts:
        layouts[slot["slot"]] = slot_columns(plan, slot)
    names, columns = layouts[slot["slot"]]
    scores = []
    for name, flipped in zip(names, columns["flipped"]):
        value = answers.get(name, "")
        if value not in SCALE_ANSWERS:
            raise ValueError(f"{name}: no answer" if value == "" else f"{name}: {value!r} is not an answer on the 1-5 scale")
        scores.append(6 - SCALE_ANSWERS[value] if flipped else SCALE_ANSWERS[value])
    return slot["slot"], scores


def answers_digest(answers: dict[str, str]) -> str:
    """A hash of an assignment's answers, whatever the order of the file's columns."""
    return hashlib.sha256("\x1e".join(sorted(f"{k}\x1f{v}" for k, v in answers.items())).encode()).hexdigest()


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
    known = _read_csv(out / "assignments.csv")
    seen = {r["assignment"]: r["answers_sha256"] for r in known}  # assignment -> the hash of its answers
    done = Ingested()
    new = {c: [] for c in RESPONSE_COLUMNS}  # the new tidy rows, column by column
    new_assignments, workers, layouts = [], set(), {}
    for file, number, row in rows:
        assignment, worker = row.get("AssignmentId", ""), row.get("WorkerId", "")
        where = {"file": file, "row": number}
        if not assignment or not worker:
            done.problems.append({**where, "column": "AssignmentId" if not assignment else "WorkerId", "reason": "empty"})
            continue
        if worker.isascii() and worker.isalnum():  # took part, even if their answers are unusable
            workers.add(worker)
        try:
            answers = answers_of(row)
            digest = answers_digest(answers)
            if assignment in seen:
                if seen[assignment] != digest:
                    raise ValueError("a second copy of this assignment with other answers")
                done.already.append(assignment)
                continue
            seconds = (row.get("WorkTimeInSeconds") or "").strip()
            if seconds and not _number(seconds):
                raise ValueError(f"WorkTimeInSeconds: {seconds!r} is not a number of seconds")
            slot, scores = assignment_scores(plan, answers, layouts)
        except ValueError as err:
            column = str(err).split(":")[0] if ":" in str(err) else "Answer"
            done.problems.append({**where, "column": column, "reason": str(err)})
            continue
        seen[assignment] = digest
        participant = pseudonym(worker)
        for column, values in layouts[slot][1].items():
            new[column] += values
        for column, value in (("participant", participant), ("batch", plan.get("batch_id") or plan["study"]),
                              ("assignment", assignment)):
            new[column] += [value] * len(scores)
        new["score"] += scores
        new_assignments.append({"assignment": assignment, "participant": participant, "slot": str(slot),
                                "work_seconds": seconds, "answers_sha256": digest,
                                "answers": json.dumps(_kept_answers(answers), ensure_ascii=False)})
        done.added.append(assignment)
    if done.added:
        _write(out, plan, _read_responses(out, new), known + new_assignments)
    _write_table(out / "problems.csv", PROBLEM_COLUMNS, done.problems)
    record_workers(batch, workers)
    return done


def _number(text: str) -> bool:
    """A non-negative, finite number of seconds."""
    try:
        return 0 <= float(text) < float("inf")
    except ValueError:
        return False


def _read_responses(out: Path, new: dict[str, list]):
    """The responses already in `out` (its Parquet copy, quicker to read than the CSV) with the new
    rows, as one arrow table."""
    import pyarrow as pa
    import pyarrow.csv
    import pyarrow.parquet

    types = {"position": pa.int64(), "score": pa.int64(), "flipped": pa.bool_()}
    schema = pa.schema([(c, types.get(c, pa.string())) for c in RESPONSE_COLUMNS])
    table = pa.table(new, schema=schema)
    if (out / "responses.parquet").exists():
        old = pyarrow.parquet.read_table(out / "responses.parquet")
    elif (out / "responses.csv").exists():
        old = pyarrow.csv.read_csv(out / "responses.csv", convert_options=pyarrow.csv.ConvertOptions(
            column_types=schema))
    else:
        return table
    return pa.concat_tables([old.select(RESPONSE_COLUMNS).cast(schema), table])


def _kept_answers(answers: dict) -> dict:
    """The answers the exclusions need besides the ratings (checks, free text, times)."""
    return {k: v for k, v in answers.items() if k.startswith("check_") or k.endswith(("_impression", "_seconds",
                                                                                      "_plays"))}


def _read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _write(out: Path, plan: dict, responses, assignments: list[dict]) -> None:  # responses: an arrow table
    """The responses (CSV and Parquet), assignments and participants tables, each under a temporary
    name, renamed when complete. The participants table says who is excluded and why
    (`study.exclusions`)."""
    from study.exclusions import exclusion_reasons

    reasons = exclusion_reasons(plan, assignments, responses.select(["participant", "assignment", "position", "index",
                                                                     "score"]).to_pandas())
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
    import pyarrow.csv
    import pyarrow.parquet

    for name, write in (("responses.csv", pyarrow.csv.write_csv), ("responses.parquet", pyarrow.parquet.write_table)):
        with atomic_output(out / name) as tmp:
            write(responses, tmp)  # arrow writes the CSV 7x faster than pandas
    _write_table(out / "assignments.csv", ASSIGNMENT_COLUMNS, assignments)
    _write_table(out / "participants.csv", PARTICIPANT_COLUMNS, list(participants.values()))


def _write_table(path: Path, columns: list[str], rows: list[dict]) -> None:
    with atomic_output(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
