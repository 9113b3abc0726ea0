"""Amazon Mechanical Turk: one HIT per participant slot.

The batch's files: `input.csv` (one row per HIT: `slot` and `page`, the layout's `${slot}` and
`${page}`), `layout.html` (the page for the requester site, `${page}` where the slot's base64 data
goes) and `questions/slotNNNN.xml` (one HTMLQuestion per slot, for the API, under MTurk's 64 KB).
The page posts to MTurk's externalSubmit at the host MTurk names (`turkSubmitTo`), with the
`assignmentId` MTurk gives it; a preview (no assignment yet) shows but cannot start.

Through the study server instead (`[platform] question = "external"` with `server_url`): one
HIT with an assignment per slot, an ExternalQuestion MTurk shows in a frame of the worker's page
(`questions/external.xml`), so slots are handed out live. MTurk adds `assignmentId`, `hitId`,
`workerId` and `turkSubmitTo` to the server's /start; a preview takes no slot; the page may be
framed by MTurk's two worker sites only, and its end page posts the assignment to
`turkSubmitTo/mturk/externalSubmit` at one of them. The answers stay in the server's database
(`responses ingest --db`); MTurk's results hold only the slot.

Results: MTurk's batch-results CSV (`Answer.name` columns, or crowd-form's `Answer.taskAnswers`
JSON) read into Submissions; simulated participants and the lab pilot write the same format.

Publishing (boto3): the sandbox unless live; credentials from boto3's own sources, never written
anywhere. Each created HIT is recorded in `published.json` (rewritten atomically after each), so an
interrupted publish, run again, creates only the HITs still missing; should it die between MTurk
making a HIT and the record, the rerun's `UniqueRequestToken` (the batch's id and the slot) makes
MTurk answer HitAlreadyExists with the HIT's id, which is recorded, not made twice. Past
participants of a top-up are kept out by a qualification type of the batch's own, granted to each
of them (without notifying them) and required not to exist, guarding discovery, preview and
accepting; its id and how many have it are recorded as they go, so a rerun continues.
"""

from __future__ import annotations

import csv
import json
import re
from datetime import datetime
from pathlib import Path

from core.errors import UserError
from core.paths import atomic_output
from core.spreadsheet import csv_text
from study.batch_folder import PUBLISHED, read_published, save_published
from study.platforms.base import check_devices, Arrival, Platform, plain_id, read_results_csv, row_submission
from study.submissions import Submission, seconds_of

SANDBOX_ENDPOINT = "https://mturk-requester-sandbox.us-east-1.amazonaws.com"
LIVE_ENDPOINT = "https://mturk-requester.us-east-1.amazonaws.com"
REGION = "us-east-1"  # MTurk's API lives in this region only
HTML_QUESTION_LIMIT = 65535  # bytes of an HTMLQuestion, MTurk's limit
SCHEMA = "http://mechanicalturk.amazonaws.com/AWSMechanicalTurkDataSchemas/2011-11-11/HTMLQuestion.xsd"
EXTERNAL_SCHEMA = "http://mechanicalturk.amazonaws.com/AWSMechanicalTurkDataSchemas/2006-07-14/ExternalQuestion.xsd"
WORKER_SITES = ("https://www.mturk.com", "https://workersandbox.mturk.com")  # turkSubmitTo: where a HIT ends
PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE"  # MTurk's assignmentId while a worker only previews the HIT
RESULT_COLUMNS = ["HITId", "HITTypeId", "Title", "Description", "Keywords", "Reward", "CreationTime", "MaxAssignments",
                  "RequesterAnnotation", "AssignmentDurationInSeconds", "AutoApprovalDelayInSeconds", "Expiration",
                  "NumberOfSimilarHITs", "LifetimeInSeconds", "AssignmentId", "WorkerId", "AssignmentStatus",
                  "AcceptTime", "SubmitTime", "AutoApprovalTime", "ApprovalTime", "RejectionTime", "RequesterFeedback",
                  "WorkTimeInSeconds", "LifetimeApprovalRate", "Last30DaysApprovalRate", "Last7DaysApprovalRate"]
NO_CREDENTIALS = ("no AWS credentials: give them as boto3 reads them (AWS_ACCESS_KEY_ID and AWS_SECRET_ACCESS_KEY, "
                  "~/.aws/credentials or AWS_PROFILE)")
TIME_FORMAT = "%a %b %d %H:%M:%S %Z %Y"  # MTurk's, e.g. "Thu Dec 17 14:51:35 UTC 2026"


class MTurk(Platform):
    name = "mturk"
    description = "Amazon Mechanical Turk: one HIT per participant slot (the paper's platform)"
    settings = {"title": (str, "Rate the gestures of an animated speaker"),
                "description": (str, "Watch short videos and answer questions about each."),
                "keywords": (str, "gesture"), "reward": (str, "1.00"), "assignment_duration_s": (int, 3600),
                "lifetime_s": (int, 604800), "auto_approval_delay_s": (int, 259200),
                "question": (str, "html"), "server_url": (str, ""), "devices": (str, "")}
    submit = {"action": "{turkSubmitTo}/mturk/externalSubmit", "defaults": {"turkSubmitTo": "https://www.mturk.com"},
              "fields": {"assignmentId": "assignmentId"}, "preview": {"assignmentId": ["", "ASSIGNMENT_ID_NOT_AVAILABLE"]}}
    form_fields = ("assignmentId",)
    frame_ancestors = WORKER_SITES  # an ExternalQuestion's page is shown in a frame of MTurk's worker site
    end_origins = WORKER_SITES

    def check_settings(self, settings, where):
        if not re.fullmatch(r"\d+(\.\d\d)?", settings["reward"]):
            raise UserError(f"{where('platform', 'reward')}: reward = {settings['reward']!r}; US dollars as text, "
                            'e.g. "1.50"')
        if settings["question"] not in ("html", "external"):
            raise UserError(f"{where('platform', 'question')}: question = {settings['question']!r}; \"html\" (each "
                            "HIT carries its page) or \"external\" (one HIT framing the study server's page)")
        check_devices(settings, where, allow_any=True)
        url = settings["server_url"]
        if settings["question"] == "external" and not re.fullmatch(r"https://[A-Za-z0-9.-]+(:\d+)?(/[^?#\s]*)?", url):
            raise UserError(f"{where('platform', 'server_url')}: server_url = {url!r}; an ExternalQuestion needs the "
                            "study server's public https address (MTurk frames only https pages)")

    # the batch's files ------------------------------------------------------------------------------
    def batch_files(self, plan, pages):
        if plan.platform_settings.get("question") == "external":
            return {"questions/external.xml": external_question(plan.platform_settings["server_url"])}
        files = {f"questions/slot{slot.number:04d}.xml": html_question(pages.html(slot))
                 for slot in plan.published_slots()}
        rows = ({"slot": slot.number, "page": pages.encoded(slot)} for slot in plan.published_slots())
        inputs = csv_text(["slot", "page"], rows, safe=False)  # base64 MTurk reads, no spreadsheet
        return {**files, "layout.html": pages.layout("${page}"), "input.csv": inputs}

    # the study server (an ExternalQuestion) ------------------------------------------------------
    def arrival(self, plan, query):
        if plan.platform_settings.get("question") != "external":
            raise ValueError("This study's HITs carry their own pages; open it through its HIT on MTurk.")
        assignment, site = query.get("assignmentId", ""), query.get("turkSubmitTo", "")
        if assignment == PREVIEW:
            return Arrival("", "", preview=True)
        ids = {"assignment": assignment, "worker": query.get("workerId", ""), "hit": query.get("hitId", "")}
        if not all(plain_id(v) for v in ids.values()) or site.rstrip("/") not in WORKER_SITES:
            raise ValueError("This page opens inside its HIT on MTurk: please accept the HIT there.")
        return Arrival(ids["worker"], ids["assignment"], details={"task": ids["hit"], "turkSubmitTo": site.rstrip("/")})

    def lease_seconds(self, plan):
        return float(plan.platform_settings["assignment_duration_s"])  # MTurk's time for the assignment

    def finish(self, plan, lease, failed_check):
        site = (lease.details or {}).get("turkSubmitTo", WORKER_SITES[0])
        return {"post": f"{site}/mturk/externalSubmit", "fields": {"assignmentId": lease.assignment,
                                                                     "slot": str(lease.slot)}}

    # results ----------------------------------------------------------------------------------------
    def read_results(self, paths):
        return read_results_csv(paths, ("AssignmentId", "WorkerId"), "an MTurk results file", _submission)

    def write_results(self, plan, submissions, path, fields, append=False):
        path = Path(path)
        fields = [f for f in fields if f not in self.form_fields]
        columns = RESULT_COLUMNS + ["Input.slot"] + [f"Answer.{f}" for f in fields] + ["Approve", "Reject"]
        rows = []
        for sub in submissions:
            row = dict.fromkeys(columns, "")
            row.update({"HITId": sub.task, "AssignmentId": sub.assignment, "WorkerId": sub.participant,
                        "AssignmentStatus": "Submitted", "AcceptTime": _mturk_time(sub.started),
                        "SubmitTime": _mturk_time(sub.submitted),
                        "WorkTimeInSeconds": "" if sub.seconds is None else str(round(sub.seconds)),
                        "Input.slot": sub.slot, **{f"Answer.{f}": sub.answers.get(f, "") for f in fields}})
            rows.append(row)
        if append:  # a line at a time (the pilot's): the header when the file is new
            new = not path.exists()
            if not new:
                with open(path, newline="", encoding="utf-8-sig") as f:
                    header = next(csv.reader(f), [])
                if header != columns:
                    raise ValueError("it has other columns than this batch's results (another version wrote it)")
            with open(path, "a", newline="", encoding="utf-8") as f:
                f.write(csv_text(columns, rows, header=new))  # an id or impression such as "=HYPERLINK(...)" stays text
            return path
        with atomic_output(path) as tmp:
            tmp.write_text(csv_text(columns, rows), encoding="utf-8", newline="")
        return path

    # publishing -------------------------------------------------------------------------------------
    def confirm(self, plan, count):
        reward = plan.platform_settings["reward"]
        return (f"Create {count} live HITs at ${reward} each (${count * float(reward):.2f} before fees)? "
                "Type yes: ")

    def publish(self, batch, plan, live, client, log, keep_out):
        from botocore.exceptions import BotoCoreError, ClientError, NoCredentialsError

        where = "live" if live else "sandbox"
        record_path = batch / PUBLISHED
        record = read_published(batch) or {"hits": {}}
        if record.get("hits") and record.get("where") not in (None, where):
            raise UserError(f"{batch} was published to the {record['where']}; a batch goes to one place "
                            "(build another for the other)")
        record["where"] = where
        client = client if client is not None else mturk_client(live)
        if plan.platform_settings.get("question") == "external":
            return self._publish_external(batch, plan, where, client, record, record_path, log, keep_out)
        slots = plan.published_slots()
        todo = [s for s in slots if str(s.number) not in record["hits"]]
        log(f"{len(slots)} HITs: {len(slots) - len(todo)} already published, {len(todo)} to create ({where})")
        try:
            qualification = _keep_out(client, batch, plan, record, keep_out, log) if todo else None
        except NoCredentialsError as err:
            raise UserError(NO_CREDENTIALS) from err
        except (ClientError, BotoCoreError) as err:
            raise UserError(f"MTurk refused the qualification that keeps past workers out: {err}") from err
        for slot in todo:
            question = (batch / "questions" / f"slot{slot.number:04d}.xml").read_text()
            hit = _create_hit(client, hit_request(plan, slot, question, qualification), f"HIT {slot.number}")
            record["hits"][str(slot.number)] = {"HITId": hit["HITId"], "HITTypeId": hit.get("HITTypeId", ""),
                                                "HITGroupId": hit.get("HITGroupId", "")}
            save_published(batch, record)
        log(f"{len(record['hits'])} HITs in the {where}; their ids are in {record_path}")
        return record


    def _publish_external(self, batch, plan, where, client, record, record_path, log, keep_out):
        """One HIT with an assignment per slot, framing the study server's page."""
        from botocore.exceptions import BotoCoreError, ClientError, NoCredentialsError

        if "external" in record["hits"]:
            log(f"the HIT is published already ({where}); its id is in {record_path}")
            return record
        slots = len(plan.published_slots())
        try:
            qualification = _keep_out(client, batch, plan, record, keep_out, log)
        except NoCredentialsError as err:
            raise UserError(NO_CREDENTIALS) from err
        except (ClientError, BotoCoreError) as err:
            raise UserError(f"MTurk refused the qualification that keeps past workers out: {err}") from err
        request = hit_request(plan, None, (batch / "questions" / "external.xml").read_text(), qualification)
        hit = _create_hit(client, {**request, "MaxAssignments": slots}, "the HIT")
        record["hits"]["external"] = {"HITId": hit["HITId"], "HITTypeId": hit.get("HITTypeId", ""),
                                      "HITGroupId": hit.get("HITGroupId", ""), "assignments": slots}
        save_published(batch, record)
        log(f"1 HIT with {slots} assignments in the {where}, framing {plan.platform_settings['server_url']}/start; "
            f"its id is in {record_path}")
        return record


def _create_hit(client, request: dict, what: str) -> dict:
    """`create_hit`, its refusals as one line; a HIT a run that died before recording it made (its
    UniqueRequestToken answered HitAlreadyExists) is found, not made twice."""
    from botocore.exceptions import BotoCoreError, ClientError, NoCredentialsError

    try:
        return client.create_hit(**request)["HIT"]
    except NoCredentialsError as err:
        raise UserError(NO_CREDENTIALS) from err
    except ClientError as err:
        made = re.search(r"\b[A-Z0-9]{30}\b", str(err)) if "AlreadyExists" in str(err) else None
        if made is None:
            raise UserError(f"MTurk refused {what}: {err}") from err
        return {"HITId": made.group()}
    except BotoCoreError as err:
        raise UserError(f"MTurk refused {what}: {err}") from err


def external_question(server_url: str) -> str:
    """The ExternalQuestion of a batch served by the study server: MTurk frames its /start."""
    from xml.sax.saxutils import escape

    return (f'<ExternalQuestion xmlns="{EXTERNAL_SCHEMA}"><ExternalURL>{escape(server_url.rstrip("/"))}/start'
            "</ExternalURL><FrameHeight>0</FrameHeight></ExternalQuestion>")


def _submission(row: dict, source: tuple[str, int]) -> Submission:
    """One row of a batch-results CSV as a Submission (with its problem, when it has one)."""
    sub, row = row_submission(row, source, {"participant": "WorkerId", "assignment": "AssignmentId", "task": "HITId",
                                            "started": "AcceptTime", "submitted": "SubmitTime"})
    if sub.problem:
        return sub
    try:
        sub.answers = answers_of(row)
    except ValueError as err:
        sub.problem = ("Answer.taskAnswers", str(err))
        return sub
    made_for, says = row.get("Input.slot") or "", sub.answers.get("slot", "")
    if made_for and says and made_for != says:  # a page edited, or another HIT's answers
        sub.problem = ("Answer.slot", f"Answer.slot: the page says slot {says!r}, its HIT was made for slot "
                                      f"{made_for!r} (Input.slot)")
        return sub
    try:
        sub.seconds = seconds_of(row.get("WorkTimeInSeconds", ""))
    except ValueError as err:
        sub.problem = ("WorkTimeInSeconds", f"WorkTimeInSeconds: {err}")
    return sub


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


def _mturk_time(when: str) -> str:
    """A time of a Submission (ISO 8601 when the toolkit made it) as MTurk's results write times;
    a time read from MTurk's own file is kept as it is."""
    try:
        return datetime.fromisoformat(when).strftime(TIME_FORMAT)
    except ValueError:
        return when


def html_question(page: str) -> str:
    """The page as an HTMLQuestion for `create_hit`; refused when over MTurk's limit."""
    if "]]>" in page:
        raise UserError("the page holds ']]>', which cannot go inside the question's CDATA section")
    xml = (f'<HTMLQuestion xmlns="{SCHEMA}"><HTMLContent><![CDATA[{page}]]></HTMLContent>'
           "<FrameHeight>0</FrameHeight></HTMLQuestion>")
    size = len(xml.encode("utf-8"))
    if size > HTML_QUESTION_LIMIT:
        raise UserError(f"a HIT's question is {size:,} bytes, over MTurk's {HTML_QUESTION_LIMIT:,}: "
                        "fewer sentences per participant make it smaller")
    return xml


def mturk_client(live: bool = False):
    """boto3's MTurk client for the sandbox (default) or the live marketplace."""
    import boto3

    return boto3.client("mturk", region_name=REGION, endpoint_url=LIVE_ENDPOINT if live else SANDBOX_ENDPOINT)


def hit_request(plan, slot, question: str, keep_out: str | None = None) -> dict:
    """The `create_hit` parameters of one slot (None: the ExternalQuestion's one HIT); `keep_out`: a
    qualification type whose holders may not see the HIT."""
    hit = plan.platform_settings
    requirements = [{"QualificationTypeId": keep_out, "Comparator": "DoesNotExist",
                     "ActionsGuarded": "DiscoverPreviewAndAccept"}] if keep_out else []
    return {**({"QualificationRequirements": requirements} if requirements else {}),
            "Title": hit["title"], "Description": hit["description"], "Keywords": hit["keywords"],
            "Reward": hit["reward"], "MaxAssignments": 1, "LifetimeInSeconds": hit["lifetime_s"],
            "AssignmentDurationInSeconds": hit["assignment_duration_s"],
            "AutoApprovalDelayInSeconds": hit["auto_approval_delay_s"], "Question": question,
            "RequesterAnnotation": f"{plan.study} batch {plan.batch_id} "
                                   f"{'slot ' + str(slot.number) if slot else 'on the study server'}"[:255],
            "UniqueRequestToken": f"{plan.batch_id}-{slot.number if slot else 'external'}"}


def _keep_out(client, batch: Path, plan, record: dict, workers: list[str], log) -> str | None:
    """A top-up's qualification type, granted to every past worker; its id (None: nobody to keep out)."""
    from botocore.exceptions import ClientError

    if not workers:
        return None
    done = record.setdefault("keep_out", {"qualification": None, "granted": 0, "unknown": 0})
    name = f"gesture-study {plan.study} {plan.batch_id}: took part before"[:100]
    if done["qualification"] is None:
        try:
            made = client.create_qualification_type(
                Name=name, Keywords="gesture-study", QualificationTypeStatus="Active",
                Description="Took part in an earlier batch of this study, so may not take part again.")
            done["qualification"] = made["QualificationType"]["QualificationTypeId"]
        except ClientError as err:  # made by a run that died before recording it: find it by its name
            if "already" not in str(err).lower():
                raise
            found = client.list_qualification_types(Query=name, MustBeRequestable=False, MustBeOwnedByCaller=True)
            ids = [q["QualificationTypeId"] for q in found["QualificationTypes"] if q["Name"] == name]
            if not ids:
                raise
            done["qualification"] = ids[0]
        save_published(batch, record)
    for worker in workers[done["granted"] + done["unknown"]:]:
        try:
            client.associate_qualification_with_worker(QualificationTypeId=done["qualification"], WorkerId=worker,
                                                       IntegerValue=1, SendNotification=False)
            done["granted"] += 1
        except ClientError as err:
            if "does not exist" not in str(err).lower():
                raise
            done["unknown"] += 1  # a WorkerId MTurk does not know (a simulated one): nobody to keep out
        save_published(batch, record)
    log(f"{done['granted']} past workers kept out by qualification {done['qualification']}"
        + (f" ({done['unknown']} WorkerIds MTurk does not know)" if done["unknown"] else ""))
    return done["qualification"]


MTURK = MTurk()
