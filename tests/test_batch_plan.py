"""The batch plan: the counterbalanced design, questionnaire orders and checks, per slot."""

import base64
import csv
import hashlib
import io
import json

import pytest

from core import UserError
from study.batch import balance_table, cycle_warning, plan_batch
from study.designs import encode_page_data, get_design
from study.designs.likert import words_of
from study.pages import Pages
from study.platforms.mturk import MTURK
from study.study_file import load_study


def page_data(slot, plan):
    return Pages(plan, get_design(plan.design), MTURK).data(slot)


def input_csv(plan):
    return MTURK.batch_files(plan, Pages(plan, get_design(plan.design), MTURK))["input.csv"]

METHODS = ["ground_truth", "proposed", "nearest_neighbour", "random", "manual"]
TEXTS = ['she said "no" & left <fast>', "we can hold the whole world, in our hands", "never give up on big ideas today",
         "so today i want to show you something", "people would reach every bridge"]


def study_and_manifest(tmp_path, extra=""):
    path = tmp_path / "study.toml"
    path.write_text('[study]\nseed = 4\n[sentences]\ndraw = 5\n' + extra)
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
    plan = plan_batch(study, manifest, 20, "https://example.org/videos/", batch_id="b1")
    assert plan.cycle == 10 and len(plan.slots) == 20 and plan.base_url == "https://example.org/videos"
    for slot in plan.slots:
        assert len(slot.trials) == 10 and [t.position for t in slot.trials] == list(range(1, 11))
        for sentence in {t.sentence_id for t in slot.trials}:
            assert sorted(t.method for t in slot.trials if t.sentence_id == sentence) == sorted(METHODS)
        items, flipped = slot.design["items"], slot.design["flipped"]
        assert len(items) == len(set(items)) == 13 and len(flipped) == 13
        for check in slot.design["checks"]["words"]:
            text = next(s.text for s in slot.sentences if s.id == check["sentence_id"])
            assert check["options"][check["answer"]] in words_of(text)
        assert all(t.shown[0].url == "https://example.org/videos/" + t.shown[0].video for t in slot.trials)
        assert not any(m in t.shown[0].video for t in slot.trials for m in METHODS)  # opaque names
    table = balance_table(plan)
    assert cycle_warning(plan) is None
    counts = [line.split()[1:] for line in table.splitlines()[2:7]]
    assert {c for row in counts for c in row} == {"4"}  # 20 participants: each method 4 times at each position
    assert "not a multiple of the design's cycle (10)" in cycle_warning(plan_batch(study, manifest, 7, "https://x"))
    assert plan_batch(study, manifest, 20, "https://example.org/videos", batch_id="b1") == plan  # reproducible


def test_the_page_data_tells_no_method_and_no_answer_and_survives_the_csv(tmp_path):
    study, manifest = study_and_manifest(tmp_path)
    plan = plan_batch(study, manifest, 3, "https://x")
    text = json.dumps([page_data(s, plan) for s in plan.slots])
    assert not any(m in text for m in METHODS) and '"answer"' not in text
    rows = list(csv.DictReader(io.StringIO(input_csv(plan))))
    assert [r["slot"] for r in rows] == ["0", "1", "2"]
    for row, slot in zip(rows, plan.slots):
        assert set(row["page"]) <= set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_=")
        assert json.loads(base64.urlsafe_b64decode(row["page"])) == page_data(slot, plan)
    assert any(s["text"] == TEXTS[0] for slot in plan.slots for s in page_data(slot, plan)["sentences"])
    assert encode_page_data(page_data(plan.slots[0], plan)) == rows[0]["page"]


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
    for slot in plan.slots:
        for check in slot.design["checks"]["words"]:
            assert all(o.isalnum() for o in check["options"])  # no "hands." beside "hands"
            assert len({o.lower() for o in check["options"]}) == 4
    single = tmp_path / "one"
    single.mkdir()
    (single / "study.toml").write_text('[study]\nsentences_per_participant = 1\n[sentences]\ndraw = 1\n')
    one = load_study(single / "study.toml")
    lone = {**manifest, "study_sha256": hashlib.sha256(one.text.encode()).hexdigest(),
            "sentences": manifest["sentences"][:1]}
    with pytest.raises(UserError, match="too few words for a comprehension question.*attention_checks = false"):
        plan_batch(one, lone, 2, "https://x")


def test_the_plan_is_one_type_read_in_one_place_and_its_version_checked(tmp_path):
    from study.plan import PLAN_VERSION, load_plan

    study, manifest = study_and_manifest(tmp_path)
    plan = plan_batch(study, manifest, 3, "https://x", batch_id="b2")
    folder = tmp_path / "batch"
    folder.mkdir()
    (folder / "batch.json").write_text(plan.to_json())
    assert load_plan(folder) == plan and load_plan(folder).folder == folder
    data = json.loads(plan.to_json())
    (folder / "batch.json").write_text(json.dumps({**data, "plan_version": PLAN_VERSION + 1}))
    with pytest.raises(UserError, match=f"plan version {PLAN_VERSION + 1}, which this gesture-study .* does not know"):
        load_plan(folder)
    (folder / "batch.json").write_text(plan.to_json()[:200])
    with pytest.raises(UserError, match="not a readable batch plan .*; build the batch again"):
        load_plan(folder)
    (folder / "batch.json").write_text(json.dumps({k: v for k, v in data.items() if k != "slots"}))
    with pytest.raises(UserError, match="not a complete batch plan \\(KeyError: 'slots'\\)"):
        load_plan(folder)
    with pytest.raises(UserError, match="no batch.json here; give the folder `gesture-study batch build` wrote"):
        load_plan(tmp_path)
    with pytest.raises(UserError, match="is a file; give the batch's folder"):
        load_plan(folder / "batch.json")


def test_a_plan_of_version_1_reads_as_the_same_plan_made_today(tmp_path):
    """tests/data/v1: the first slots of a batch the toolkit built before designs and platforms
    were seams (plan version 1, its study file with [hit]), and its stimulus set's manifest."""
    import shutil
    import warnings

    from core import UserNotice
    from study.plan import load_plan

    data = __import__("pathlib").Path(__file__).parent / "data" / "v1"
    for name in ("batch.json", "study.toml"):
        shutil.copy(data / name, tmp_path / name)
    old = load_plan(tmp_path)
    assert old.design == "likert" and old.platform == "mturk" and old.platform_settings["reward"] == "3.00"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        study = load_study(tmp_path / "study.toml")
    assert any(issubclass(w.category, UserNotice) and "[hit] is now [platform]" in str(w.message) for w in caught)
    assert study.platform == "mturk" and study.platform_settings == old.platform_settings
    manifest = json.loads((data / "manifest.json").read_text())
    today = plan_batch(study, manifest, old.participants, old.base_url, batch_id=old.batch_id)
    # every slot, order, flip and check as the old toolkit planned them; the exclusion rules added
    # since (straight-lining, variability) are today's study file's, at their defaults
    added = {"long_string": 8, "long_string_share": 0.5, "min_irv": 0.6}
    assert today.exclusions == {**old.exclusions, **added}
    # and the briefing, which plans gained since (an old plan has none: its pages show none)
    assert old.briefing == {} and today.briefing["audio_check"] is True
    assert today.replace(folder=tmp_path, exclusions=old.exclusions, briefing={}) == old


def test_a_damaged_or_older_version_1_plan(tmp_path):
    from study.plan import load_plan

    data = json.loads((__import__("pathlib").Path(__file__).parent / "data" / "v1" / "batch.json").read_text())
    del data["slots"][1]["items"]
    (tmp_path / "batch.json").write_text(json.dumps(data))
    with pytest.raises(UserError, match="not a complete batch plan \\(KeyError: 'items'\\); build the batch again"):
        load_plan(tmp_path)
    data = json.loads((__import__("pathlib").Path(__file__).parent / "data" / "v1" / "batch.json").read_text())
    del data["batch_id"]  # the first plans had none: their responses carry the study's name
    (tmp_path / "batch.json").write_text(json.dumps(data))
    assert load_plan(tmp_path).batch_id == data["study"]
