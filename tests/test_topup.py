"""Counterbalance repair: the top-up batch re-asks exactly the slots left without a kept participant,
keeps past workers out, and once answered restores the planned balance."""

import csv
import json
import os
from collections import Counter

import pandas as pd
import pytest

from core import UserError
from cli.main import main
from study.batch import balance_table, plan_batch, write_batch
from study.plan import load_plan
from study.platforms.mturk import hit_request
from study.publish import publish
from test_batch_plan import study_and_manifest
from test_publish import stubbed_client


def a_batch(tmp_path, participants=20, batch_id="parentbatch000000001"):
    tmp_path.mkdir(exist_ok=True)
    study, manifest = study_and_manifest(tmp_path)
    plan = plan_batch(study, manifest, participants, "https://example.org/v", batch_id=batch_id)
    source = tmp_path / "stimuli"
    source.mkdir()
    videos = {}
    for opaque in plan.videos:
        (source / opaque).write_bytes(opaque.encode())  # stands in for the video: only copied
        videos[opaque] = source / opaque
    write_batch(plan, videos, tmp_path / "batch")
    return tmp_path / "batch", plan


def run(args):
    assert main([str(a) for a in args]) in (0, 3), args


def slots_kept(responses):
    people = pd.read_csv(responses / "participants.csv")
    kept = set(people.loc[~people["excluded"], "participant"])
    assignments = pd.read_csv(responses / "assignments.csv")
    return Counter(assignments.loc[assignments["participant"].isin(kept), "slot"])


def test_the_top_up_restores_the_balance(tmp_path, capsys):
    batch, plan = a_batch(tmp_path)
    responses, topup = tmp_path / "responses", tmp_path / "topup"
    run(["simulate", batch, "--participants", 17, "--inattentive", 0.3, "--seed", 5, "--out", tmp_path / "a.csv"])
    run(["responses", "ingest", tmp_path / "a.csv", "--batch", batch, "--out", responses])
    kept = slots_kept(responses)
    short = sorted(set(range(20)) - set(kept))  # excluded ones and the 3 slots nobody took
    assert {17, 18, 19} <= set(short) and len(short) > 3
    capsys.readouterr()
    assert main(["batch", "top-up", str(batch), "--responses", str(responses), "--out", str(topup)]) == 0
    out = capsys.readouterr().out
    top = load_plan(topup)
    assert top.open_slots == tuple(short) and top.parents == (plan.batch_id,) and top.batch_id != plan.batch_id
    assert top.slots == plan.slots  # the same design, slot N still at N
    with open(topup / "input.csv", newline="") as f:
        assert [int(r["slot"]) for r in csv.DictReader(f)] == short
    assert sorted(p.name for p in (topup / "questions").iterdir()) == [f"slot{n:04d}.xml" for n in short]
    used = {t.shown[0].video for n in short for t in plan.slots[n].trials}
    assert {p.name for p in (topup / "videos").iterdir()} == used
    # the same key (a returning worker keeps their pseudonym); the 17 who took part are kept out
    assert (topup / ".pseudonym_key").read_text() == (batch / ".pseudonym_key").read_text()
    assert (topup / ".keep_out").read_text().split() == sorted(pd.read_csv(tmp_path / "a.csv")["WorkerId"])
    assert oct(os.stat(topup / ".keep_out").st_mode & 0o777) == "0o600"
    before = [plan.slots[n] for n, k in kept.items() for _ in range(k)]
    assert "before the top-up:\n" + balance_table(plan, before) in out
    assert "after the top-up (once its tasks are answered):\n" + balance_table(plan) in out
    sets = Counter(", ".join(s.id for s in plan.slots[n].sentences) for n in short)
    for name, missing in sets.items():
        assert f"sentence set {name}: {4 - missing} of 4 kept, {missing} short" in out
    assert "17 past participants kept out when it is published" in out

    # the top-up answered (attentive workers this time), into the same responses folder
    run(["simulate", topup, "--participants", len(short), "--seed", 6, "--out", tmp_path / "b.csv"])
    second = pd.read_csv(tmp_path / "b.csv")
    assert sorted(second["Input.slot"]) == short and not set(second["WorkerId"]) & set(pd.read_csv(tmp_path / "a.csv")["WorkerId"])
    run(["responses", "ingest", tmp_path / "b.csv", "--batch", topup, "--out", responses])
    assert slots_kept(responses) == Counter(range(20))  # every planned slot has one kept participant again
    table = pd.read_csv(responses / "responses.csv")
    assert set(table["batch"]) == {plan.batch_id, top.batch_id}
    people = pd.read_csv(responses / "participants.csv")
    kept_responses = table[table["participant"].isin(people.loc[~people["excluded"], "participant"])]
    shown = kept_responses.drop_duplicates(["participant", "sentence_id", "method"])
    assert set(shown.groupby(["method", "position"]).size()) == {4}  # 20 slots: each method 4 times at each position
    capsys.readouterr()
    assert main(["batch", "top-up", str(topup), "--responses", str(responses), "--out", str(tmp_path / "again")]) == 0
    assert "every planned slot has a kept participant: nothing to top up" in capsys.readouterr().out
    assert not (tmp_path / "again").exists()
    assert (topup / ".past_workers").read_text().split() == sorted(set(pd.read_csv(tmp_path / "a.csv")["WorkerId"])
                                                                   | set(second["WorkerId"]))


def test_a_top_up_refuses_what_does_not_belong_together(tmp_path, capsys):
    batch, plan = a_batch(tmp_path, participants=10)
    responses = tmp_path / "responses"
    out = ["--out", str(tmp_path / "topup")]
    assert main(["batch", "top-up", str(batch), "--responses", str(responses)] + out) == 2
    assert "no results were ingested with this batch yet; run `gesture-study responses ingest" in capsys.readouterr().err
    run(["simulate", batch, "--participants", 4, "--out", tmp_path / "a.csv"])
    run(["responses", "ingest", tmp_path / "a.csv", "--batch", batch, "--out", responses])
    assert main(["batch", "top-up", str(batch), "--responses", str(tmp_path / "nothing")] + out) == 2
    assert "no participants.csv here; give the folder `gesture-study responses ingest` wrote" in capsys.readouterr().err
    other, _ = a_batch(tmp_path / "other", participants=10, batch_id="otherbatch0000000001")
    (other / ".pseudonym_key").write_text("00" * 32)
    assert main(["batch", "top-up", str(other), "--responses", str(responses)] + out) == 2
    assert f"holds responses of batch {plan.batch_id}, which is neither" in capsys.readouterr().err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    assert main(["batch", "top-up", str(batch), "--responses", str(responses), "--out", str(tmp_path / "full")]) == 2
    assert not (tmp_path / "topup").exists()


def a_top_up(tmp_path, answered):
    """A batch of 10 slots, `answered` of them by attentive simulated workers, and its top-up."""
    batch, plan = a_batch(tmp_path, participants=10)
    responses, topup = tmp_path / "responses", tmp_path / "topup"
    run(["simulate", batch, "--participants", answered, "--out", tmp_path / "a.csv"])
    run(["responses", "ingest", tmp_path / "a.csv", "--batch", batch, "--out", responses])
    run(["batch", "top-up", batch, "--responses", responses, "--out", topup])
    return plan, topup, load_plan(topup)


def test_publishing_a_top_up_keeps_past_workers_out(tmp_path):
    plan, topup, top = a_top_up(tmp_path, answered=8)
    assert top.open_slots == (8, 9)
    workers = (topup / ".keep_out").read_text().split()
    client, stubber = stubbed_client()
    stubber.add_response("create_qualification_type", {"QualificationType": {"QualificationTypeId": "QUAL1"}},
                         {"Name": f"gesture-study {plan.study} {top.batch_id}: took part before",
                          "Keywords": "gesture-study", "QualificationTypeStatus": "Active",
                          "Description": "Took part in an earlier batch of this study, so may not take part again."})
    for worker in workers[:5]:
        stubber.add_response("associate_qualification_with_worker", {},
                             {"QualificationTypeId": "QUAL1", "WorkerId": worker, "IntegerValue": 1,
                              "SendNotification": False})
    stubber.add_client_error("associate_qualification_with_worker", service_error_code="ServiceFault",
                             service_message="try later")
    with stubber, pytest.raises(UserError, match="MTurk refused the qualification that keeps past workers out: .*try later"):
        publish(topup, client=client, log=lambda *a: None)
    record = json.loads((topup / "published.json").read_text())
    assert record["keep_out"] == {"qualification": "QUAL1", "granted": 5, "unknown": 0} and record["hits"] == {}
    # the rerun grants the rest (one WorkerId MTurk does not know), then makes the HITs with the requirement
    for worker in workers[5:7]:
        stubber.add_response("associate_qualification_with_worker", {},
                             {"QualificationTypeId": "QUAL1", "WorkerId": worker, "IntegerValue": 1,
                              "SendNotification": False})
    stubber.add_client_error("associate_qualification_with_worker", service_error_code="RequestError",
                             service_message=f"Worker {workers[7]} does not exist.")
    for n in (8, 9):
        request = hit_request(top, top.slots[n], (topup / "questions" / f"slot{n:04d}.xml").read_text(), "QUAL1")
        assert request["QualificationRequirements"] == [{"QualificationTypeId": "QUAL1", "Comparator": "DoesNotExist",
                                                         "ActionsGuarded": "DiscoverPreviewAndAccept"}]
        assert request["UniqueRequestToken"] == f"{top.batch_id}-{n}"
        stubber.add_response("create_hit", {"HIT": {"HITId": f"HIT{n}"}}, request)
    lines = []
    with stubber:
        record = publish(topup, client=client, log=lines.append)
    stubber.assert_no_pending_responses()
    assert record["keep_out"] == {"qualification": "QUAL1", "granted": 7, "unknown": 1}
    assert sorted(record["hits"]) == ["8", "9"]
    assert "7 past workers kept out by qualification QUAL1 (1 WorkerIds MTurk does not know)" in lines


def test_a_qualification_made_by_a_run_that_died_is_found_by_its_name(tmp_path):
    _, topup, top = a_top_up(tmp_path, answered=9)
    name = f"gesture-study {top.study} {top.batch_id}: took part before"
    client, stubber = stubbed_client()
    stubber.add_client_error("create_qualification_type", service_error_code="ParameterValidationError",
                             service_message="You have already created a QualificationType with this name.")
    stubber.add_response("list_qualification_types",
                         {"QualificationTypes": [{"QualificationTypeId": "OTHER", "Name": name + " (copy)"},
                                                 {"QualificationTypeId": "QUAL9", "Name": name}]},
                         {"Query": name, "MustBeRequestable": False, "MustBeOwnedByCaller": True})
    for worker in (topup / ".keep_out").read_text().split():
        stubber.add_response("associate_qualification_with_worker", {},
                             {"QualificationTypeId": "QUAL9", "WorkerId": worker, "IntegerValue": 1,
                              "SendNotification": False})
    stubber.add_response("create_hit", {"HIT": {"HITId": "HIT9"}})
    with stubber:
        record = publish(topup, client=client, log=lambda *a: None)
    assert record["keep_out"]["qualification"] == "QUAL9" and record["hits"]["9"]["HITId"] == "HIT9"


def test_every_id_that_took_part_is_kept_out_as_it_was(tmp_path, monkeypatch):
    """Ids a platform may give (or a pilot's participant type): markup, spaces, accents and CJK, a
    leading '=', quotes and separators, very long ones, all reach the keep-out list unchanged."""
    from study.ingest import ingest, past_participants, read_people
    from study.topup import top_up
    from test_ingest import answers, results_file

    batch, plan = a_batch(tmp_path, participants=10)
    ids = ["<script>", "two words", "CAFÉ日本", "=SUM(A1)", ';,"', "W" * 302, "PLAIN1"]
    rows = [{"assignment": f"A{k}", "worker": worker, "answers": answers(plan, k)} for k, worker in enumerate(ids)]
    ingest([results_file(tmp_path / "r.csv", rows)], batch, tmp_path / "responses")
    assert past_participants(batch) == set(ids)
    top, _ = top_up(batch, tmp_path / "responses", tmp_path / "topup")
    assert sorted(read_people(tmp_path / "topup" / ".keep_out")) == sorted(ids)
    sent = []  # what the platform is asked to keep out when the top-up is published
    from study.platforms.mturk import MTurk

    monkeypatch.setattr(MTurk, "publish", lambda self, batch, plan, live, client, log, keep_out: sent.append(keep_out))
    publish(tmp_path / "topup", log=lambda *a: None)
    assert sorted(sent[0]) == sorted(ids)
