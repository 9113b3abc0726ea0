"""Ingestion: results matched to their slots, unflipped, pseudonymised, idempotent, every bad row reported."""

import csv
import json

from cli.main import main
from study.batch import plan_batch
from study.ingest import ingest
from study.platforms.mturk import RESULT_COLUMNS
from test_batch_plan import study_and_manifest


def a_batch(tmp_path):
    study, manifest = study_and_manifest(tmp_path)
    plan = plan_batch(study, manifest, 4, "https://x")
    batch = tmp_path / "batch"
    batch.mkdir()
    (batch / "batch.json").write_text(plan.to_json())
    return batch, plan


def answers(plan, slot, value="2"):
    s = plan.slots[slot]
    out = {"slot": str(slot), "check_instructed": "2"}
    out.update({f"check_word_{k}": str(q["answer"]) for k, q in enumerate(s.design["checks"].get("words", []))})
    for trial in s.trials:
        out.update({f"v{trial.position}_{f}": value for f in s.design["items"]})
        out.update({f"v{trial.position}_impression": "fine", f"v{trial.position}_seconds": "6.0",
                    f"v{trial.position}_plays": "1"})
    return out


def results_file(path, rows, task_answers=False):
    names = sorted({k for r in rows for k in r["answers"]})
    columns = RESULT_COLUMNS + (["Answer.taskAnswers"] if task_answers else [f"Answer.{n}" for n in names])
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            row = {"AssignmentId": r["assignment"], "WorkerId": r["worker"], "WorkTimeInSeconds": "600"}
            if task_answers:
                row["Answer.taskAnswers"] = r.get("raw") or json.dumps([r["answers"]])
            else:
                row.update({f"Answer.{k}": v for k, v in r["answers"].items()})
            writer.writerow(row)
    return path


def test_rows_are_unflipped_and_pseudonymised_the_same_every_time(tmp_path):
    batch, plan = a_batch(tmp_path)
    first = results_file(tmp_path / "a.csv", [{"assignment": "A1", "worker": "WORKER1", "answers": answers(plan, 0)}])
    done = ingest([first], batch, tmp_path / "out")
    assert done.added == ["A1"] and not done.problems
    rows = list(csv.DictReader(open(tmp_path / "out" / "responses.csv")))
    assert len(rows) == 10 * 13
    flips = dict(zip(plan.slots[0].design["items"], plan.slots[0].design["flipped"]))
    assert {r["score"] for r in rows if r["flipped"] == "true"} == {"4"} and {r["score"] for r in rows if r["flipped"] == "false"} == {"2"}
    assert sum(flips.values()) * 10 == sum(r["flipped"] == "true" for r in rows)
    pseudonym = rows[0]["participant"]
    assert pseudonym.startswith("P") and "WORKER1" not in pseudonym
    # a later download holding the first assignment and a new one from the same worker
    later = results_file(tmp_path / "b.csv", [{"assignment": "A1", "worker": "WORKER1", "answers": answers(plan, 0)},
                                             {"assignment": "A2", "worker": "WORKER1", "answers": answers(plan, 1)}])
    done = ingest([later], batch, tmp_path / "out")
    assert done.added == ["A2"] and done.already == ["A1"]
    people = list(csv.DictReader(open(tmp_path / "out" / "participants.csv")))
    assert len(people) == 1 and people[0]["participant"] == pseudonym and people[0]["assignments"] == "A1 A2"
    for name in ("responses.csv", "participants.csv", "assignments.csv", "problems.csv"):
        assert "WORKER1" not in (tmp_path / "out" / name).read_text()


def test_crowd_form_answers_in_task_answers_json(tmp_path):
    batch, plan = a_batch(tmp_path)
    radio = {k: ({str(v): v == 3 for v in range(1, 6)} if k.startswith("v") and k[-1].isdigit() else v)
             for k, v in answers(plan, 2).items()}
    path = results_file(tmp_path / "c.csv", [{"assignment": "A3", "worker": "W3", "answers": radio}], task_answers=True)
    done = ingest([path], batch, tmp_path / "out")
    assert done.added == ["A3"]
    assert {r["score"] for r in csv.DictReader(open(tmp_path / "out" / "responses.csv"))} == {"3"}


def test_every_bad_row_is_reported_never_dropped(tmp_path, capsys):
    batch, plan = a_batch(tmp_path)
    good = answers(plan, 0)
    off_scale = {**good, "v1_likeability_0": "7"}
    empty = {**good, "v2_correlation_1": ""}
    unknown = {**good, "slot": "99"}
    rows = [{"assignment": "G", "worker": "W1", "answers": good},
            {"assignment": "S", "worker": "W2", "answers": off_scale},
            {"assignment": "E", "worker": "W3", "answers": empty},
            {"assignment": "U", "worker": "W4", "answers": unknown},
            {"assignment": "", "worker": "W5", "answers": good},
            {"assignment": "G", "worker": "W1", "answers": {**good, "v1_likeability_0": "1"}}]
    path = results_file(tmp_path / "d.csv", rows)
    assert main(["responses", "ingest", str(path), "--batch", str(batch), "--out", str(tmp_path / "out")]) == 3
    assert "1 assignments added, 0 already there; 5 rows with problems" in capsys.readouterr().out
    problems = list(csv.DictReader(open(tmp_path / "out" / "problems.csv")))
    reasons = {p["row"]: p["reason"] for p in problems}
    assert "not an answer on the 1-5 scale" in reasons["3"] and "no answer" in reasons["4"]
    assert "no slot of this batch" in reasons["5"] and reasons["6"] == "empty"
    assert "a second copy of this assignment with other answers" in reasons["7"]
    assert not any(f"W{i}" in (tmp_path / "out" / "problems.csv").read_text() for i in range(1, 6))
    broken = results_file(tmp_path / "e.csv", [{"assignment": "B", "worker": "W6", "answers": {}, "raw": "{not json"}],
                          task_answers=True)
    assert ingest([broken], batch, tmp_path / "out").problems[0]["reason"].startswith("Answer.taskAnswers is not")
    watched = results_file(tmp_path / "g.csv", [{"assignment": "V", "worker": "W8",
                                                 "answers": {**answers(plan, 1), "v3_seconds": "abc"}}])
    problem = ingest([watched], batch, tmp_path / "out").problems[0]
    assert problem["column"] == "v3_seconds" and "'abc' is not a number of seconds" in problem["reason"]
    slow = results_file(tmp_path / "f.csv", [{"assignment": "T", "worker": "W7", "answers": answers(plan, 1)}])
    slow.write_text(slow.read_text().replace(",600,", ",12 minutes,"))
    problem = ingest([slow], batch, tmp_path / "out").problems[0]
    assert problem["column"] == "WorkTimeInSeconds" and "'12 minutes' is not a number of seconds" in problem["reason"]
    # a later ingest with nothing new leaves the tables as they are, byte for byte
    before = {name: (tmp_path / "out" / name).read_bytes() for name in ("responses.csv", "participants.csv")}
    assert ingest([path], batch, tmp_path / "out").already == ["G"]
    assert before == {name: (tmp_path / "out" / name).read_bytes() for name in before}
    not_results = tmp_path / "x.csv"
    not_results.write_text("a,b\n1,2\n")
    assert main(["responses", "ingest", str(not_results), "--batch", str(batch), "--out", str(tmp_path / "out")]) == 2
    assert "not an MTurk results file (no AssignmentId, WorkerId column)" in capsys.readouterr().err


def test_the_exclusion_rules(tmp_path):
    batch, plan = a_batch(tmp_path)

    def attentive(slot):  # varied answers (2, 3, 4 down the items: no long string, no opposed pair)
        s = plan.slots[slot]
        varied = {f"v{t.position}_{f}": str(2 + (k + t.position) % 3) for t in s.trials
                  for k, f in enumerate(s.design["items"])}
        return {**answers(plan, slot), **varied,
                **{f"check_word_{k}": str(q["answer"]) for k, q in enumerate(s.design["checks"]["words"])},
                **{f"v{t.position}_impression": f"gestures fitted the words number {t.position}" for t in s.trials}}

    slot0 = plan.slots[0]
    keep = attentive(0)
    careless = {**keep, "check_instructed": "4"}
    wrong_word = {**keep, "check_word_0": str((slot0.design["checks"]["words"][0]["answer"] + 1) % 4)}
    vague = {**keep, "v1_impression": "ok"}
    same = {**keep, **{f"v{t.position}_impression": "it was fine i guess" for t in slot0.trials}}
    fast = {**keep, "v3_seconds": "0.5"}
    # a speed-watcher: long on the page, the video played 0.4 s at normal speed (the page records it)
    speed_watcher = {**keep, "v2_seconds": "600", "v2_watched": "0.4"}
    whole = {**attentive(2), **{f"v{t.position}_watched": f"{t.duration:.1f}" for t in plan.slots[2].trials},
             **{f"v{t.position}_seconds": "0.5" for t in plan.slots[2].trials}}  # its own record wins over time on page
    opposed = dict(keep)
    flipped = dict(zip(slot0.design["items"], slot0.design["flipped"]))
    raw = lambda field, score: str(6 - score if flipped[field] else score)  # noqa: E731 - the answer that scores so
    for trial in slot0.trials[:4]:  # 4 of 10 ratings with a 1 and a 5 in one index
        first, second = [f for f in slot0.design["items"] if f.startswith("likeability")][:2]
        opposed[f"v{trial.position}_{first}"] = raw(first, 1)
        opposed[f"v{trial.position}_{second}"] = raw(second, 5)
    straight = {**keep, **{f"v{t.position}_{f}": "3" for t in slot0.trials for f in slot0.design["items"]}}
    cases = {"keep": keep, "careless": careless, "wrong_word": wrong_word, "vague": vague, "same": same, "fast": fast,
             "opposed": opposed, "speed_watcher": speed_watcher, "whole": whole, "straight": straight}
    rows = [{"assignment": name, "worker": f"W-{name}", "answers": a} for name, a in cases.items()]
    rows.append({"assignment": "twice", "worker": "W-keep", "answers": attentive(1)})
    ingest([results_file(tmp_path / "r.csv", rows)], batch, tmp_path / "out")
    people = {p["assignments"].split()[0]: p for p in csv.DictReader(open(tmp_path / "out" / "participants.csv"))}
    assert people["careless"]["reason"] == "failed the instructed-response item"
    assert people["wrong_word"]["reason"] == "wrong answer to 1 of 2 comprehension question(s)"
    assert people["vague"]["reason"].startswith("vague impressions (1 of 10)")
    assert people["same"]["reason"] == "the same impression for 10 of 10 videos"
    assert people["fast"]["reason"] == "too fast on 1 video(s)"
    assert people["opposed"]["reason"] == "inconsistent answers in 40% of ratings"
    assert people["speed_watcher"]["reason"] == "too fast on 1 video(s)"
    assert people["whole"]["reason"] == "" and people["whole"]["excluded"] == "False"
    assert people["straight"]["reason"] == ("the same answer 8 or more times in a row in 100% of ratings; too little "
                                            "variability (SD 0.00 points)")  # every check passed, no opposed pair
    assert people["keep"]["reason"] == "took part 2 times"  # and nothing else: varied answers pass the new rules
    del people["whole"]
    assert people["straight"]["reason"] == ("the same answer 8 or more times in a row in 100% of ratings; too little "
                                            "variability (SD 0.00 points)")  # every check passed, no opposed pair
    assert people["keep"]["reason"] == "took part 2 times" and people["keep"]["assignments"] == "keep twice"
    assert all(p["excluded"] == "True" for p in people.values())


def test_a_ragged_or_huge_row_is_that_rows_problem_and_the_rest_is_ingested(tmp_path):
    batch, plan = a_batch(tmp_path)
    path = results_file(tmp_path / "h.csv", [{"assignment": f"A{k}", "worker": f"W{k}", "answers": answers(plan, k)}
                                             for k in range(3)])
    lines = path.read_text().splitlines()
    lines[1] += ",one,two"  # more cells than the header
    cells = lines[2].split(",")
    cells[-1] = "x" * 200_000  # over csv's default field limit, which made the whole file unreadable
    lines[2] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    done = ingest([path], batch, tmp_path / "out")
    assert done.added == ["A2"]
    reasons = {p["row"]: (p["column"], p["reason"]) for p in done.problems}
    assert reasons[2] == ("row", "2 more cell(s) than the header has columns")
    assert reasons[3][1].endswith("a cell of 200,000 characters, over the 131,072 a page sends")


def test_problems_stay_with_the_file_they_came_from(tmp_path):
    batch, plan = a_batch(tmp_path)
    bad = results_file(tmp_path / "bad.csv", [{"assignment": "B", "worker": "W1",
                                               "answers": {**answers(plan, 0), "v1_likeability_0": "9"}}])
    good = results_file(tmp_path / "good.csv", [{"assignment": "G", "worker": "W2", "answers": answers(plan, 1)}])
    assert len(ingest([bad], batch, tmp_path / "out").problems) == 1
    ingest([good], batch, tmp_path / "out")  # a later, clean file: the earlier problem is still reported
    problems = list(csv.DictReader(open(tmp_path / "out" / "problems.csv")))
    assert [(p["file"], p["column"]) for p in problems] == [("bad.csv", "v1_likeability_0")]
    fixed = results_file(tmp_path / "bad.csv", [{"assignment": "B", "worker": "W1", "answers": answers(plan, 0)}])
    assert ingest([fixed], batch, tmp_path / "out").added == ["B"]  # the file again, corrected: its problem goes
    assert list(csv.DictReader(open(tmp_path / "out" / "problems.csv"))) == []
