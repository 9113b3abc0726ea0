"""A lab pilot of a batch: the same page and videos served on 127.0.0.1 only, and each submission
appended to `results.csv` in MTurk's batch-results format, so ingestion reads pilots and crowd
results alike.

Only the batch's own files are served: a slot's page (`/slot/N`, with the videos pointed at this
server) and the videos the plan names (`/videos/NAME`); any other path is 404, so nothing escapes
the batch folder. A submission's body is size-limited and checked against the slot's plan (every
answer present and in range); a broken one is answered with an error and kept aside in
`rejected/`, never lost.
"""

from __future__ import annotations

import csv
import json
import re
import threading
import time
import uuid
from datetime import datetime, timezone
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from core.errors import UserError
from study.batch_plan import encode_page_data, page_data, published_slots, slot_of, whole_number
from study.hit_page import page_html

MAX_BODY = 512 * 1024  # bytes: a full session's answers are a few kilobytes
RESULT_COLUMNS = ["HITId", "HITTypeId", "Title", "Description", "Keywords", "Reward", "CreationTime", "MaxAssignments",
                  "RequesterAnnotation", "AssignmentDurationInSeconds", "AutoApprovalDelayInSeconds", "Expiration",
                  "NumberOfSimilarHITs", "LifetimeInSeconds", "AssignmentId", "WorkerId", "AssignmentStatus",
                  "AcceptTime", "SubmitTime", "AutoApprovalTime", "ApprovalTime", "RejectionTime", "RequesterFeedback",
                  "WorkTimeInSeconds", "LifetimeApprovalRate", "Last30DaysApprovalRate", "Last7DaysApprovalRate"]


def answer_fields(plan: dict, slot: dict) -> dict[str, tuple]:
    """The form fields a slot's page submits: name -> (kind, allowed values or None)."""
    fields = {"slot": ("int", None)}
    for trial in slot["trials"]:
        prefix = f"v{trial['position']}_"
        fields.update({prefix + field: ("choice", range(1, 6)) for field in slot["items"]})
        fields[prefix + "seconds"] = ("number", None)
        fields[prefix + "plays"] = ("int", None)
        if plan["impressions"]:
            fields[prefix + "impression"] = ("text", None)
    fields["check_instructed"] = ("choice", range(1, 6))
    for k, question in enumerate(slot["checks"].get("words", [])):
        fields[f"check_word_{k}"] = ("choice", range(len(question["options"])))
    return fields


def check_submission(plan: dict, form: dict[str, str]) -> dict:
    """The slot's answers, checked; a ValueError says what is wrong."""
    slot = slot_of(plan, form.get("slot", ""))
    fields = answer_fields(plan, slot)
    missing = [name for name in fields if name not in form]
    if missing:
        raise ValueError(f"missing answers: {', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''}")
    for name, (kind, allowed) in fields.items():
        value = form[name]
        whole = whole_number(value)
        if kind == "choice" and not (whole and int(value) in allowed):
            raise ValueError(f"{name}: {value!r} is not one of the choices")
        if kind == "int" and not whole:
            raise ValueError(f"{name}: {value!r} is not a whole number")
        if kind == "number" and not re.fullmatch(r"\d{1,7}(\.\d{1,3})?", value):  # seconds, e.g. 12.5
            raise ValueError(f"{name}: {value!r} is not a number of seconds")
        if kind == "text" and not value.strip():
            raise ValueError(f"{name}: empty")
    unknown = [name for name in form if name not in fields and name != "assignmentId"]
    if unknown:
        raise ValueError(f"unknown fields: {', '.join(unknown[:5])}")
    return slot


class Pilot:
    """The batch folder being piloted: its plan, the results file and who got which slot."""

    def __init__(self, batch: str | Path):
        self.batch = Path(batch)
        try:
            self.plan = json.loads((self.batch / "batch.json").read_text())
        except FileNotFoundError as err:
            raise UserError(f"{self.batch}: no batch.json here; build a batch with `gesture-study batch build`") from err
        except (OSError, ValueError) as err:
            raise UserError(f"{self.batch / 'batch.json'}: not a readable batch plan ({err})") from err
        self.results = self.batch / "results.csv"
        self.rejected = self.batch / "rejected"
        self.lock = threading.Lock()
        self.started: dict[str, float] = {}  # assignment -> when its page was first served
        slots = published_slots(self.plan)
        names = list(answer_fields(self.plan, slots[0])) if slots else []
        self.columns = RESULT_COLUMNS + ["Input.slot", "Input.page"] + [f"Answer.{n}" for n in names] + ["Approve", "Reject"]

    def page(self, index: int) -> str:
        slot = self.plan["slots"][index]
        data = page_data(slot, self.plan)
        for trial in data["trials"]:  # the videos from this server, not from the batch's base URL
            trial["url"] = "/videos/" + trial["url"].rsplit("/", 1)[-1]
        return page_html(encode_page_data(data))

    def record(self, form: dict[str, str]) -> str:
        """Append a checked submission to results.csv; returns its assignment id."""
        slot = check_submission(self.plan, form)
        assignment = form.get("assignmentId") or f"PILOT-{uuid.uuid4().hex[:12]}"
        now = datetime.now(timezone.utc)
        accepted = self.started.get(assignment, time.time())
        row = {c: "" for c in self.columns}
        row.update({
            "HITId": f"PILOT-{self.plan['study']}-{slot['slot']:04d}", "Title": "pilot", "AssignmentId": assignment,
            "WorkerId": form.get("workerId") or f"PILOT-{assignment[-6:]}", "AssignmentStatus": "Submitted",
            "AcceptTime": datetime.fromtimestamp(accepted, timezone.utc).strftime("%a %b %d %H:%M:%S %Z %Y"),
            "SubmitTime": now.strftime("%a %b %d %H:%M:%S %Z %Y"), "WorkTimeInSeconds": str(round(time.time() - accepted)),
            "Input.slot": str(slot["slot"]), "Input.page": encode_page_data(page_data(slot, self.plan))})
        row.update({f"Answer.{name}": form[name] for name in answer_fields(self.plan, slot)})
        with self.lock:
            new = not self.results.exists()
            with open(self.results, "a", newline="", encoding="utf-8") as f:
                writer = csv.DictWriter(f, fieldnames=self.columns)
                if new:
                    writer.writeheader()
                writer.writerow(row)
        return assignment

    def keep_aside(self, body: bytes, reason: str) -> Path:
        """A submission that could not be recorded, kept whole with the reason."""
        self.rejected.mkdir(exist_ok=True)
        path = self.rejected / f"{datetime.now(timezone.utc):%Y%m%dT%H%M%S}-{uuid.uuid4().hex[:8]}.json"
        path.write_text(json.dumps({"reason": reason, "body": body.decode("utf-8", "replace")}, ensure_ascii=False))
        return path


def make_server(pilot: Pilot, port: int = 0) -> ThreadingHTTPServer:
    """The pilot's server on 127.0.0.1 (port 0: any free one)."""

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format, *args):  # quiet: the command prints what matters
            pass

        def send(self, status, body: bytes, kind="text/html; charset=utf-8"):
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self):
            path = urlsplit(self.path).path
            slots = published_slots(pilot.plan)
            if path == "/":
                links = "".join(f'<li><a href="/slot/{s["slot"]}?assignmentId=PILOT-{s["slot"]:04d}-'
                                f'{uuid.uuid4().hex[:6]}&amp;turkSubmitTo=/">slot {s["slot"]}</a></li>' for s in slots)
                return self.send(HTTPStatus.OK, f"<!DOCTYPE html><title>pilot</title><ul>{links}</ul>".encode())
            if path.startswith("/slot/") and whole_number(path[6:]) and int(path[6:]) in {s["slot"] for s in slots}:
                assignment = parse_qs(urlsplit(self.path).query).get("assignmentId", [""])[0]
                pilot.started.setdefault(assignment, time.time())
                return self.send(HTTPStatus.OK, pilot.page(int(path[6:])).encode())
            name = path[len("/videos/"):] if path.startswith("/videos/") else None
            if name in pilot.plan["videos"] and (pilot.batch / "videos" / name).is_file():  # the plan's own only
                return self.send(HTTPStatus.OK, (pilot.batch / "videos" / name).read_bytes(), "video/mp4")
            self.send(HTTPStatus.NOT_FOUND, b"not found")

        def do_POST(self):
            if urlsplit(self.path).path != "/mturk/externalSubmit":
                return self.send(HTTPStatus.NOT_FOUND, b"not found")
            text = self.headers.get("Content-Length", "")
            if not (text.isascii() and text.isdigit()):  # no sign: a negative length would read without end
                return self.send(HTTPStatus.LENGTH_REQUIRED, b"a submission needs its length")
            length = int(text)
            if length > MAX_BODY:
                pilot.keep_aside(self.rfile.read(min(length, MAX_BODY)), f"body of {length} bytes, over {MAX_BODY}")
                return self.send(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, b"too large; kept aside")
            body = self.rfile.read(length)
            try:
                form = {k: v[0] for k, v in parse_qs(body.decode("utf-8"), keep_blank_values=True).items()}
                assignment = pilot.record(form)
            except (ValueError, UnicodeDecodeError) as err:
                kept = pilot.keep_aside(body, str(err))
                return self.send(HTTPStatus.BAD_REQUEST, f"not recorded: {err}; kept as {kept.name}".encode())
            self.send(HTTPStatus.OK, f"<!DOCTYPE html><title>thank you</title><p>Thank you: recorded as "
                                     f"{assignment}.</p>".encode())

    return ThreadingHTTPServer(("127.0.0.1", port), Handler)

