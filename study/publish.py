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
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from model.errors import UserError

SANDBOX_ENDPOINT = "https://mturk-requester-sandbox.us-east-1.amazonaws.com"
LIVE_ENDPOINT = "https://mturk-requester.us-east-1.amazonaws.com"
REGION = "us-east-1"  # MTurk's API lives in this region only


def mturk_client(live: bool = False):
    """boto3's MTurk client for the sandbox (default) or the live marketplace."""
    import boto3

    return boto3.client("mturk", region_name=REGION, endpoint_url=LIVE_ENDPOINT if live else SANDBOX_ENDPOINT)


def hit_request(plan: dict, slot: dict, question: str) -> dict:
    """The `create_hit` parameters of one slot."""
    hit = plan["hit"]
    return {"Title": hit["title"], "Description": hit["description"], "Keywords": hit["keywords"],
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
    todo = [s for s in plan["slots"] if str(s["slot"]) not in record["hits"]]
    log(f"{len(plan['slots'])} HITs: {len(plan['slots']) - len(todo)} already published, {len(todo)} to create "
        f"({where})")
    for slot in todo:
        question = (batch / "questions" / f"slot{slot['slot']:04d}.xml").read_text()
        try:
            hit = client.create_hit(**hit_request(plan, slot, question))["HIT"]
        except NoCredentialsError as err:
            raise UserError("no AWS credentials: give them as boto3 reads them (AWS_ACCESS_KEY_ID and "
                            "AWS_SECRET_ACCESS_KEY, ~/.aws/credentials or AWS_PROFILE)") from err
        except ClientError as err:
            made = re.search(r"\b[A-Z0-9]{30}\b", str(err)) if "AlreadyExists" in str(err) else None
            if made is None:
                raise UserError(f"MTurk refused HIT {slot['slot']}: {err}") from err
            hit = {"HITId": made.group()}  # made by a run that died before recording it
        except BotoCoreError as err:
            raise UserError(f"MTurk refused HIT {slot['slot']}: {err}") from err
        record["hits"][str(slot["slot"])] = {"HITId": hit["HITId"], "HITTypeId": hit.get("HITTypeId", ""),
                                             "HITGroupId": hit.get("HITGroupId", "")}
        tmp = record_path.with_name(record_path.name + ".part")
        tmp.write_text(json.dumps(record, indent=1))
        os.replace(tmp, record_path)
    return record
