"""The batch plan: the counterbalanced design, questionnaire orders and checks, per slot."""

import base64
import csv
import hashlib
import io
import json

import pytest

from core import UserError
from study.batch_plan import balance_table, cycle_warning, input_csv, page_data, plan_batch, words_of
from study.study_file import load_study

METHODS = ["ground_truth", "proposed", "nearest_neighbour", "random", "manual"]
TEXTS = ['she said "no" & left <fast>', "we can hold the whole world, in our hands", "never give up on big ideas today",
         "so today i want to show you something", "people would reach every bridge"]


def study_and_manifest(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text('[study]\nseed = 4\n[sentences]\ndraw = 5\n')
    study = load_study(path)
    sentences = [{"id": f"talk{i}:{i}", "text": text, "test_clip": True} for i, text in enumerate(TEXTS)]
    stimuli = [{"sentence_id": s["id"], "text": s["text"], "method": m, "renderer": "stick", "seed": 4,
                "video": f"{s['id']}__{m}.mp4", "duration": 5.0,
                "sha256": hashlib.sha256(f"{s['id']}{m}".encode()).hexdigest()} for s in sentences for m in METHODS]
    manifest = {"study_sha256": hashlib.sha256(study.text.encode()).hexdigest(), "complete": True,
                "sentences": sentences, "stimuli": stimuli}
    return study, manifest


def test_a_plan_for_a_full_cycle(tmp_path):
    study, manifest = study_and_manifest(tmp_path)
    plan = plan_batch(study, manifest, 20, "https://example.org/videos/")
    assert plan["cycle"] == 10 and len(plan["slots"]) == 20 and plan["base_url"] == "https://example.org/videos"
    for slot in plan["slots"]:
        assert len(slot["trials"]) == 10 and [t["position"] for t in slot["trials"]] == list(range(1, 11))
        for sentence in {t["sentence_id"] for t in slot["trials"]}:
            assert sorted(t["method"] for t in slot["trials"] if t["sentence_id"] == sentence) == sorted(METHODS)
        assert len(slot["items"]) == len(set(slot["items"])) == 13 and len(slot["flipped"]) == 13
        for check in slot["checks"]["words"]:
            text = next(s["text"] for s in slot["sentences"] if s["id"] == check["sentence_id"])
            assert check["options"][check["answer"]] in words_of(text)
        assert all(t["url"] == "https://example.org/videos/" + t["video"] for t in slot["trials"])
        assert not any(m in t["video"] for t in slot["trials"] for m in METHODS)  # opaque names
    table = balance_table(plan)
    assert cycle_warning(plan) is None
    counts = [line.split()[1:] for line in table.splitlines()[2:7]]
    assert {c for row in counts for c in row} == {"4"}  # 20 participants: each method 4 times at each position
    assert "not a multiple of the design's cycle (10)" in cycle_warning(plan_batch(study, manifest, 7, "https://x"))
    assert plan_batch(study, manifest, 20, "https://example.org/videos") == plan  # reproducible


def test_the_page_data_tells_no_method_and_no_answer_and_survives_the_csv(tmp_path):
    study, manifest = study_and_manifest(tmp_path)
    plan = plan_batch(study, manifest, 3, "https://x")
    text = json.dumps([page_data(s, plan) for s in plan["slots"]])
    assert not any(m in text for m in METHODS) and '"answer"' not in text
    rows = list(csv.DictReader(io.StringIO(input_csv(plan))))
    assert [r["slot"] for r in rows] == ["0", "1", "2"]
    for row, slot in zip(rows, plan["slots"]):
        assert set(row["page"]) <= set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_=")
        assert json.loads(base64.urlsafe_b64decode(row["page"])) == page_data(slot, plan)
    assert any(s["text"] == TEXTS[0] for slot in plan["slots"] for s in page_data(slot, plan)["sentences"])


def test_a_stimulus_set_of_another_study_or_unfinished_is_refused(tmp_path):
    study, manifest = study_and_manifest(tmp_path)
    with pytest.raises(UserError, match="built from another study file"):
        plan_batch(study, {**manifest, "study_sha256": "0" * 64}, 10, "https://x")
    with pytest.raises(UserError, match="the stimulus set is incomplete"):
        plan_batch(study, {**manifest, "complete": False}, 10, "https://x")
    with pytest.raises(UserError, match="at least 1"):
        plan_batch(study, manifest, 0, "https://x")


def test_word_questions_have_one_right_answer_and_small_studies_say_why(tmp_path):
    study, manifest = study_and_manifest(tmp_path)
    manifest["sentences"][1]["text"] = "we hold the world, in our hands."
    manifest["sentences"][2]["text"] = "the world is big and full of hands today"
    plan = plan_batch(study, manifest, 10, "https://x")
    for slot in plan["slots"]:
        for check in slot["checks"]["words"]:
            assert all(o.isalnum() for o in check["options"])  # no "hands." beside "hands"
            assert len({o.lower() for o in check["options"]}) == 4
    single = tmp_path / "one"
    single.mkdir()
    (single / "study.toml").write_text('[study]\nsentences_per_participant = 1\n[sentences]\ndraw = 1\n')
    one = load_study(single / "study.toml")
    lone = {**manifest, "study_sha256": hashlib.sha256(one.text.encode()).hexdigest(),
            "sentences": manifest["sentences"][:1]}
    with pytest.raises(UserError, match="too few words for an attention question.*attention_checks = false"):
        plan_batch(one, lone, 2, "https://x")
