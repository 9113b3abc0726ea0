"""Publishing with boto3, checked by botocore's Stubber against MTurk's API model: nothing is sent."""

import json

import pytest

from core import UserError
from study.batch import plan_batch, write_batch
from study.platforms.mturk import SANDBOX_ENDPOINT, hit_request
from study.publish import publish
from test_batch_plan import study_and_manifest


def a_batch(tmp_path, participants=3, batch_id=None, extra=""):
    study, manifest = study_and_manifest(tmp_path, extra)
    plan = plan_batch(study, manifest, participants, "https://example.org/v", batch_id=batch_id)
    batch = tmp_path / "batch"
    write_batch(plan, {}, batch)  # its questions and plan (the videos are not needed to publish)
    return batch, plan


def stubbed_client():
    import boto3
    from botocore.stub import Stubber

    client = boto3.client("mturk", region_name="us-east-1", endpoint_url=SANDBOX_ENDPOINT,
                          aws_access_key_id="testing", aws_secret_access_key="testing")
    return client, Stubber(client)


def test_every_slot_becomes_one_hit_with_the_studys_settings(tmp_path):
    batch, plan = a_batch(tmp_path)
    client, stubber = stubbed_client()
    for slot in plan.slots:
        question = (batch / "questions" / f"slot{slot.number:04d}.xml").read_text()
        expected = hit_request(plan, slot, question)
        assert expected["Reward"] == "1.00" and expected["MaxAssignments"] == 1
        stubber.add_response("create_hit", {"HIT": {"HITId": f"HIT{slot.number}", "HITTypeId": "TYPE1"}}, expected)
    with stubber:
        record = publish(batch, client=client, log=lambda *a: None)
    stubber.assert_no_pending_responses()
    assert record["where"] == "sandbox" and record["hits"]["2"]["HITId"] == "HIT2"
    assert json.loads((batch / "published.json").read_text()) == record
    # again: nothing more is created (the stubber has no responses left and would fail a call)
    with stubber:
        assert publish(batch, client=client, log=lambda *a: None) == record
    with pytest.raises(UserError, match="was published to the sandbox"):
        publish(batch, live=True, client=client, log=lambda *a: None)


def test_a_refusal_mid_way_keeps_what_was_made(tmp_path):
    batch, plan = a_batch(tmp_path)
    client, stubber = stubbed_client()
    first = plan.slots[0]
    stubber.add_response("create_hit", {"HIT": {"HITId": "HIT0"}},
                         hit_request(plan, first, (batch / "questions" / "slot0000.xml").read_text()))
    stubber.add_client_error("create_hit", service_error_code="ServiceFault", service_message="try later")
    with stubber, pytest.raises(UserError, match="MTurk refused HIT 1: .*try later"):
        publish(batch, client=client, log=lambda *a: None)
    assert list(json.loads((batch / "published.json").read_text())["hits"]) == ["0"]


def test_live_needs_confirmation(tmp_path, capsys, monkeypatch):
    from cli.main import main

    batch, _ = a_batch(tmp_path)
    monkeypatch.setattr("sys.stdin.isatty", lambda: False)
    assert main(["batch", "publish", str(batch), "--live"]) == 2
    assert "--live spends money: confirm at a terminal, or add --yes" in capsys.readouterr().err
    assert not (batch / "published.json").exists()


def test_a_hit_made_by_a_run_that_died_is_recorded_not_made_twice(tmp_path):
    batch, plan = a_batch(tmp_path, participants=1, batch_id="b123")
    client, stubber = stubbed_client()
    request = hit_request(plan, plan.slots[0], (batch / "questions" / "slot0000.xml").read_text())
    assert request["UniqueRequestToken"] == "b123-0" and "batch b123 slot 0" in request["RequesterAnnotation"]
    stubber.add_client_error("create_hit", service_error_code="ParameterValidationError",
                             service_message="AWS.MechanicalTurk.HitAlreadyExists: The HIT with ID "
                                             "3ABCDEFGHIJKLMNOPQRSTUVWXYZ012 already exists.",
                             expected_params=request)
    with stubber:
        record = publish(batch, client=client, log=lambda *a: None)
    assert record["hits"]["0"]["HITId"] == "3ABCDEFGHIJKLMNOPQRSTUVWXYZ012"


EXTERNAL = '[platform]\nquestion = "external"\nserver_url = "https://study.example.org/gs"\n'


def test_an_external_question_batch_is_one_hit_with_an_assignment_per_slot(tmp_path):
    from study.platforms.mturk import EXTERNAL_SCHEMA

    batch, plan = a_batch(tmp_path, participants=5, extra=EXTERNAL)
    assert sorted(p.name for p in (batch / "questions").iterdir()) == ["external.xml"]
    assert not (batch / "input.csv").exists()  # no per-slot pages: the server hands slots out
    question = (batch / "questions" / "external.xml").read_text()
    assert question == (f'<ExternalQuestion xmlns="{EXTERNAL_SCHEMA}"><ExternalURL>https://study.example.org/gs/start'
                        "</ExternalURL><FrameHeight>0</FrameHeight></ExternalQuestion>")
    client, stubber = stubbed_client()
    expected = {**hit_request(plan, None, question), "MaxAssignments": 5}
    assert expected["UniqueRequestToken"] == f"{plan.batch_id}-external"
    stubber.add_response("create_hit", {"HIT": {"HITId": "H" * 30, "HITTypeId": "TYPE1"}}, expected)
    logged = []
    with stubber:
        record = publish(batch, client=client, log=logged.append)
        assert publish(batch, client=client, log=logged.append) == record  # again: nothing is made
    stubber.assert_no_pending_responses()
    assert record["hits"] == {"external": {"HITId": "H" * 30, "HITTypeId": "TYPE1", "HITGroupId": "",
                                           "assignments": 5}}
    assert "1 HIT with 5 assignments in the sandbox" in logged[0] and "published already" in logged[1]


@pytest.mark.parametrize("extra, says", [
    ('[platform]\nquestion = "framed"\n', "question = 'framed'; \"html\" (each HIT carries its page) or \"external\""),
    ('[platform]\nquestion = "external"\nserver_url = "http://study.example.org"\n',
     "server_url = 'http://study.example.org'; an ExternalQuestion needs the study server's public https address"),
])
def test_an_external_question_needs_the_servers_https_address(tmp_path, extra, says):
    with pytest.raises(UserError) as err:
        study_and_manifest(tmp_path, extra)
    assert says in str(err.value)


def test_a_publishing_record_that_cannot_be_read_stops_publishing_in_one_line(tmp_path):
    """Taken for "not published", a damaged record would publish the batch a second time."""
    batch, _ = a_batch(tmp_path)
    (batch / "published.json").write_text('{"hits": {"0": {"HITId": "HIT0"')  # cut off mid-write by an old copy
    client, stubber = stubbed_client()  # no call expected: any would fail the stub
    with stubber, pytest.raises(UserError, match=r"published.json: cannot read the batch's publishing record \("
                                                 r".*\); restore it from a backup"):
        publish(batch, client=client, log=lambda *a: None)
    stubber.assert_no_pending_responses()
