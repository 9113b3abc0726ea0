"""Publishing a batch on Mechanical Turk with boto3: one HIT per participant slot, each with its
slot's HTMLQuestion (`questions/slotNNNN.xml`) and the study file's [hit] settings.

The sandbox is the default; the live marketplace costs money and is only reached when asked for
(the command asks again). Credentials come from boto3's own sources (its environment variables,
~/.aws, a profile) and are never written anywhere. Each created HIT is recorded in
`published.json` (rewritten atomically after each), so an interrupted publish, run again, creates
only the HITs still missing. Should it die between MTurk making a HIT and the record, the rerun's
call carries the same `UniqueRequestToken` (the batch's id and the slot), which MTurk answers with
a HitAlreadyExists error naming the HIT: that HIT is recorded, not made twice. Another batch of
the same study has another id, so its tokens are its own.

A top-up batch (`study.topup`) keeps out the workers who took part before: the batch gets its own
qualification type, granted to each of them (without notifying them), and every HIT requires that
the qualification does not exist, guarding discovery, preview and accepting. The qualification's
id and how many workers have it are recorded as they go, so a rerun continues where it stopped.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from core.errors import UserError
from core.paths import write_text_atomically
from study.batch_plan import published_slots
from study.ingest import KEEP_OUT_FILE

SANDBOX_ENDPOINT = "https://mturk-requester-sandbox.us-east-1.amazonaws.com"
LIVE_ENDPOINT = "https://mturk-requester.us-east-1.amazonaws.com"
REGION = "us-east-1"  # MTurk's API lives in this region only


def mturk_client(live: bool = False):
    """boto3's MTurk client for the sandbox (default) or the live marketplace."""
    import boto3

    return boto3.client("mturk", region_name=REGION, endpoint_url=LIVE_ENDPOINT if live else SANDBOX_ENDPOINT)


def hit_request(plan: dict, slot: dict, question: str, keep_out: str | None = None) -> dict:
    """The `create_hit` parameters of one slot; `keep_out`: a qualification type whose holders may
    not see the HIT."""
    hit = plan["hit"]
    requirements = [{"QualificationTypeId": keep_out, "Comparator": "DoesNotExist",
                     "ActionsGuarded": "DiscoverPreviewAndAccept"}] if keep_out else []
    return {**({"QualificationRequirements": requirements} if requirements else {}),"Title": hit["title"], "Description": hit["description"], "Keywords": hit["keywords"],
            "Reward": hit["reward"], "MaxAssignments": 1, "LifetimeInSeconds": hit["lifetime_s"],
            "AssignmentDurationInSeconds": hit["assignment_duration_s"],
            "AutoApprovalDelayInSeconds": hit["auto_approval_delay_s"], "Question": question,
            "RequesterAnnotation": f"{plan['study']} batch {batch_id(plan)} slot {slot['slot']}"[:255],
            "UniqueRequestToken": f"{batch_id(plan)}-{slot['slot']}"}


def batch_id(plan: dict) -> str:
    """The batch's own id (made when it was built), or its study's hash for older plans."""
    return plan.get("batch_id") or plan["study_sha256"][:20]


def publish(batch: str | Path, live: bool = False, client=None, log=print) -> dict:
    """Create the batch's HITs that `published.json` does not yet hold; returns that record."""
    from botocore.exceptions import BotoCoreError, ClientError, NoCredentialsError

    batch = Path(batch)
    try:
        plan = json.loads((batch / "batch.json").read_text())
    except FileNotFoundError as err:
        raise UserError(f"{batch}: no batch.json here; build a batch with `gesture-study batch build`") from err
    where = "live" if live else "sandbox"
    record_path = batch / "published.json"
    record = json.loads(record_path.read_text()) if record_path.exists() else {"hits": {}}
    if record.get("hits") and record.get("where") not in (None, where):
        raise UserError(f"{batch} was published to the {record['where']}; a batch goes to one place "
                        "(build another for the other)")
    record["where"] = where
    client = client if client is not None else mturk_client(live)
    slots = published_slots(plan)
    todo = [s for s in slots if str(s["slot"]) not in record["hits"]]
    log(f"{len(slots)} HITs: {len(slots) - len(todo)} already published, {len(todo)} to create ({where})")
    try:
        keep_out = _keep_out_past_workers(client, batch, plan, record, log) if todo else None
    except NoCredentialsError as err:
        raise UserError(NO_CREDENTIALS) from err
    except (ClientError, BotoCoreError) as err:
        raise UserError(f"MTurk refused the qualification that keeps past workers out: {err}") from err
    for slot in todo:
        question = (batch / "questions" / f"slot{slot['slot']:04d}.xml").read_text()
        try:
            hit = client.create_hit(**hit_request(plan, slot, question, keep_out))["HIT"]
        except NoCredentialsError as err:
            raise UserError(NO_CREDENTIALS) from err
        except ClientError as err:
            made = re.search(r"\b[A-Z0-9]{30}\b", str(err)) if "AlreadyExists" in str(err) else None
            if made is None:
                raise UserError(f"MTurk refused HIT {slot['slot']}: {err}") from err
            hit = {"HITId": made.group()}  # made by a run that died before recording it
        except BotoCoreError as err:
            raise UserError(f"MTurk refused HIT {slot['slot']}: {err}") from err
        record["hits"][str(slot["slot"])] = {"HITId": hit["HITId"], "HITTypeId": hit.get("HITTypeId", ""),
                                             "HITGroupId": hit.get("HITGroupId", "")}
        _save(record, record_path)
    return record


NO_CREDENTIALS = ("no AWS credentials: give them as boto3 reads them (AWS_ACCESS_KEY_ID and AWS_SECRET_ACCESS_KEY, "
                  "~/.aws/credentials or AWS_PROFILE)")


def _save(record: dict, path: Path) -> None:
    write_text_atomically(path, json.dumps(record, indent=1))


def _keep_out_past_workers(client, batch: Path, plan: dict, record: dict, log) -> str | None:
    """A top-up's qualification type, granted to every past worker; its id (None: nobody to keep out)."""
    from botocore.exceptions import ClientError

    keep_out = batch / KEEP_OUT_FILE
    workers = keep_out.read_text().split() if keep_out.exists() else []  # fixed when the top-up was made
    if not workers:
        return None
    done = record.setdefault("keep_out", {"qualification": None, "granted": 0, "unknown": 0})
    name = f"gesture-study {plan['study']} {batch_id(plan)}: took part before"[:100]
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
        _save(record, batch / "published.json")
    for worker in workers[done["granted"] + done["unknown"]:]:
        try:
            client.associate_qualification_with_worker(QualificationTypeId=done["qualification"], WorkerId=worker,
                                                       IntegerValue=1, SendNotification=False)
            done["granted"] += 1
        except ClientError as err:
            if "does not exist" not in str(err).lower():
                raise
            done["unknown"] += 1  # a WorkerId MTurk does not know (a simulated one): nobody to keep out
        _save(record, batch / "published.json")
    log(f"{done['granted']} past workers kept out by qualification {done['qualification']}"
        + (f" ({done['unknown']} WorkerIds MTurk does not know)" if done["unknown"] else ""))
    return done["qualification"]
