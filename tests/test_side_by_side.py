"""The field's side-by-side designs (parallel sliders, matched/mismatched appropriateness, pairwise
preference) from the study file to the report: what each plan balances, checked on the generated
plan; scoring and its refusals; the exclusion rules on answers made for them; and simulated
participants with known effects through ingestion and the analysis, which must recover the
effects' order. The pages in a browser: test_side_by_side_pages.py."""

import hashlib
import json
import re
from collections import Counter

import numpy as np
import pandas as pd
import pytest

from cli.main import main
from cli.study import answer_model
from core import UserError
from study.batch import build_batch
from study.designs import get_design
from study.designs.appropriateness import mismatch_partners
from study.ingest import ingest
from study.simulate_workers import simulate_results
from study.study_file import default_study_text, load_study

DESIGNS = ("parallel", "appropriateness", "pairwise")
METHODS = ("ground_truth", "proposed", "nearest_neighbour", "random")


def design_study(tmp_path, design, sentences=5, per=None, extra=None):
    """The design's shipped study file with `sentences` test sentences by id, METHODS, and the
    values of `extra` (key -> TOML value) for its keys."""
    text = default_study_text(design)
    ids = json.dumps([f"talk{i}:{i}" for i in range(sentences)])
    text = text.replace("draw = 5\n", f"ids = {ids}\n")
    text = text.replace('names = ["ground_truth", "proposed", "nearest_neighbour", "random", "manual"]',
                        f"names = {json.dumps(list(METHODS))}")
    if per is not None:
        text = re.sub(r"^sentences_per_participant = \d+", f"sentences_per_participant = {per}", text, flags=re.M)
    for key, value in (extra or {}).items():
        text, n = re.subn(rf"^{key} = [^#\n]*", f"{key} = {value} ", text, count=1, flags=re.M)
        assert n == 1, key
    path = tmp_path / f"{design}.toml"
    path.write_text(text)
    return load_study(path)


def fake_stimuli(tmp_path, study, lengths=None):
    """A complete stimulus set's manifest for `study` (its sentences' speech `lengths`, the
    mismatched stimuli its design asks for), the videos stand-ins (copied, never played)."""
    folder = tmp_path / "stimuli"
    folder.mkdir()
    ids = list(study.sentence_ids)
    lengths = lengths or {s: 3.0 + 0.5 * k for k, s in enumerate(ids)}
    partners = get_design(study.design).mismatches(study, lengths)
    sentences = [{"id": s, "text": f"the words of sentence {k}", "test_clip": True} for k, s in enumerate(ids)]
    stimuli = []
    for s in ids:
        for m in study.methods:
            for other in [None] + ([partners[s]] if s in partners else []):
                name = f"{s.replace(':', '-')}__{m}__{other}.mp4"
                (folder / name).write_bytes(name.encode())
                entry = {"sentence_id": s, "method": m, "renderer": "stick", "video": name, "duration": lengths[s],
                         "sha256": hashlib.sha256(name.encode()).hexdigest()}
                if other:
                    entry["motion_of"] = other
                stimuli.append(entry)
    manifest = {"study_sha256": hashlib.sha256(study.text.encode()).hexdigest(), "complete": True,
                "sentences": sentences, "stimuli": stimuli}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


def batch_of(tmp_path, design, participants, **study_options):
    tmp_path.mkdir(parents=True, exist_ok=True)
    study = design_study(tmp_path, design, **study_options)
    return build_batch(study, fake_stimuli(tmp_path, study), participants, "https://example.org/v", tmp_path / "batch")


@pytest.mark.parametrize("design", DESIGNS)
def test_each_design_ships_a_commented_study_file_that_loads(design, tmp_path, capsys):
    out = tmp_path / "study.toml"
    assert main(["study", "init", "--design", design, "--out", str(out)]) == 0
    assert f"a study of the {design} design" in capsys.readouterr().out
    study = load_study(out)
    assert study.design == design and study.tables[design]["attention_checks"] == 1
    assert "# " in out.read_text() and f"[{design}]" in out.read_text()
    assert main(["study", "init", "--design", "nope", "--out", str(tmp_path / "x.toml")]) == 2
    assert "--design: no design 'nope'; the designs are likert, parallel" in capsys.readouterr().err


def test_parallel_pages_show_every_method_with_places_balanced(tmp_path):
    plan = batch_of(tmp_path, "parallel", 8, per=4)  # 4 methods: a Williams cycle of 4 (and 5 sentences: 20)
    assert plan.cycle == 20
    slot = plan.slots[0]
    assert [t.position for t in slot.trials] == [1, 2, 3, 4] and len({t.sentence_id for t in slot.trials}) == 4
    assert all(sorted(s.method for s in t.shown) == sorted(METHODS) for t in slot.trials)
    plan = build_batch(load_study(tmp_path / "parallel.toml"), tmp_path / "stimuli", plan.cycle, "https://e.org/v",
                       tmp_path / "batch2")
    places, neighbours = Counter(), Counter()
    for s in plan.slots:
        for trial in s.trials:
            methods = [v.method for v in trial.shown]
            places.update((m, j) for j, m in enumerate(methods))
            neighbours.update(zip(methods, methods[1:]))
    assert len(places) == 16 and len(set(places.values())) == 1  # every method at every place equally often
    assert len(neighbours) == 12 and len(set(neighbours.values())) == 1  # and left of every other equally often
    [check] = plan.slots[0].design["checks"]
    assert 10 <= check["answer"] <= 90 and 1 <= check["video"] <= 4 and check["copy_of"] in (1, 2, 3, 4)


def test_appropriateness_pairs_each_speech_with_its_own_and_another_motion_sides_balanced(tmp_path):
    assert mismatch_partners({"a": 2.0, "b": 3.0, "c": 2.5, "d": 2.5}) == {"a": "c", "b": "c", "c": "d", "d": "c"}
    plan = batch_of(tmp_path, "appropriateness", 1, per=2)
    assert plan.cycle == 2 * 20  # the sides balance over two cycles of the Williams design
    plan = build_batch(load_study(tmp_path / "appropriateness.toml"), tmp_path / "stimuli", plan.cycle,
                       "https://e.org/v", tmp_path / "batch2")
    lengths = {f"talk{k}:{k}": 3.0 + 0.5 * k for k in range(5)}
    partners = mismatch_partners(lengths)
    sides = Counter()
    for slot in plan.slots:
        left = []
        for trial in slot.trials:
            own, other = sorted(trial.shown, key=lambda v: v.motion_of)
            assert own.method == other.method and own.motion_of == "" and other.motion_of == partners[trial.sentence_id]
            assert own.video != other.video
            left.append(trial.shown[0] is own)
            sides[own.method, trial.shown[0] is own] += 1
        assert abs(sum(left) - (len(left) - sum(left))) <= 1  # within a participant the sides alternate
    assert len(sides) == 8 and len(set(sides.values())) == 1


def test_appropriateness_needs_two_sentences(tmp_path):
    with pytest.raises(UserError, match="the appropriateness design needs two sentences or more"):
        design_study(tmp_path, "appropriateness", sentences=1, per=1)


def test_pairwise_pages_follow_the_pair_schedule(tmp_path):
    plan = batch_of(tmp_path, "pairwise", 12)
    assert plan.cycle == 60  # 12 ordered pairs, 5 sentences
    for slot in plan.slots:
        pairs = [frozenset(v.method for v in t.shown) for t in slot.trials]
        assert len(slot.trials) == 6 and len(set(pairs)) == 6  # every pair of the 4 methods once
        assert [s.id for s in slot.sentences] == list(dict.fromkeys(t.sentence_id for t in slot.trials))
    plan = batch_of(tmp_path / "more", "pairwise", 2, extra={"comparisons": "3", "no_preference": "false"})
    assert len(plan.slots[0].trials) == 3 and plan.settings["no_preference"] is False
    fields = get_design("pairwise").fields(plan, plan.slots[0])
    assert list(fields["p1_answer"].allowed) == [0, 2]  # left or right only


def answers_for(plan, slot, values):
    """A slot's complete form with the design's answers from `values(name)`."""
    form = {}
    for name, field in get_design(plan.design).fields(plan, slot).items():
        form[name] = str(slot.number) if name == "slot" else {"number": "9.5", "int": "1"}.get(field.kind) or values(name)
    return form


def test_scores_are_the_answers_unscrambled_and_a_bad_answer_is_named(tmp_path):
    plan = batch_of(tmp_path / "p", "parallel", 1, per=2)
    slot = plan.slots[0]
    design = get_design("parallel")
    form = answers_for(plan, slot, lambda name: str(10 * int(name.split("_v")[1].split("_")[0])))
    rows = design.score(plan, slot, form)
    assert rows["score"] == [10, 20, 30, 40] * 2 and rows["screen"] == [1, 2, 3, 4] * 2
    assert rows["method"][:4] == [v.method for v in slot.trials[0].shown]
    for bad, reason in (("101", "'101' is not one of the page's answers"), ("07", "'07' is not one of the page's"),
                        ("", "no answer")):
        with pytest.raises(ValueError, match=f"^p1_v2_rating: {reason}"):
            design.score(plan, slot, {**form, "p1_v2_rating": bad})

    plan = batch_of(tmp_path / "a", "appropriateness", 2, per=1)
    design = get_design("appropriateness")
    for slot in plan.slots:
        rows = design.score(plan, slot, answers_for(plan, slot, lambda name: "0"))  # "the left clearly better"
        for trial, response, side in zip(slot.trials, rows["response"], rows["matched_side"]):
            matched_left = trial.shown[0].motion_of == ""
            assert (response, side) == ((2, "left") if matched_left else (-2, "right"))
        assert rows["mismatched_with"] == [next(v.motion_of for v in t.shown if v.motion_of) for t in slot.trials]

    plan = batch_of(tmp_path / "w", "pairwise", 1)
    slot = plan.slots[0]
    rows = get_design("pairwise").score(plan, slot, answers_for(plan, slot, lambda name: "2"))  # the right one
    first = slot.trials[0]
    assert rows["method"][:2] == [first.shown[0].method, first.shown[1].method]
    assert rows["preferred"][:2] == [first.shown[1].method] * 2 and rows["outcome"][:2] == [0.0, 1.0]
    rows = get_design("pairwise").score(plan, slot, answers_for(plan, slot, lambda name: "1"))
    assert set(rows["preferred"]) == {"none"} and set(rows["outcome"]) == {0.5}


def test_the_exclusion_rules_of_the_parallel_design(tmp_path):
    plan = batch_of(tmp_path, "parallel", 3, per=4)
    design = get_design("parallel")
    rules = {"failed_checks": True, "check_tolerance": 5, "flat_spread": 5, "flat_share": 0.5,
             "hidden_reference": "ground_truth", "reference_low_share": 0.5, "min_watch_share": 0.9}

    def reasons(slot, rating):  # one participant's reasons, their sliders from rating(page, method)
        form = answers_for(plan, slot, lambda name: "50")
        for trial in slot.trials:
            for j, shown in enumerate(trial.shown, 1):
                form[f"p{trial.position}_v{j}_rating"] = str(rating(trial.position, shown.method))
                form[f"p{trial.position}_v{j}_watched"] = f"{shown.duration:.1f}"
        check = slot.design["checks"][0]
        form[f"c1_v{check['video']}_rating"] = str(check["answer"] + 4)  # within the tolerance
        rows = pd.DataFrame(design.score(plan, slot, form)).assign(participant="P", assignment="A")
        record = {"participant": "P", "slot": str(slot.number), "answers": json.dumps(design.kept_answers(form))}
        return design.exclusion_reasons(plan, [record], rows, rules)["P"], form

    slot = plan.slots[0]
    good = {"ground_truth": 80, "proposed": 60, "nearest_neighbour": 50, "random": 20}
    assert reasons(slot, lambda page, m: good[m])[0] == []
    # flat on 3 of 4 pages: more than half
    found, _ = reasons(slot, lambda page, m: 50 + (page == 1) * good[m] // 4 + (m == "random"))
    assert found == ["all sliders within 5 points on 75% of pages"]
    # the reference below the others' median on 3 of 4 pages
    found, _ = reasons(slot, lambda page, m: {**good, "ground_truth": 10 if page > 1 else 90}[m])
    assert found == ["the hidden reference rated below the others' median on 75% of pages"]
    # a check's slider off by more than the tolerance, a video played for half its length
    _, form = reasons(slot, lambda page, m: good[m])
    check = slot.design["checks"][0]
    form[f"c1_v{check['video']}_rating"] = str(check["answer"] + 6)
    form["p2_v3_watched"] = "1.0"
    record = {"participant": "P", "slot": "0", "answers": json.dumps(design.kept_answers(form))}
    rows = pd.DataFrame(design.score(plan, slot, form)).assign(participant="P", assignment="A")
    assert design.exclusion_reasons(plan, [record], rows, rules)["P"] == [
        "failed 1 of 1 attention check(s)", "too fast on 1 video(s)"]
    assert design.exclusion_reasons(plan, [record], rows, {**rules, "failed_checks": False, "min_watch_share": 0.0})[
        "P"] == []


EFFECTS = {"parallel": ["ground_truth=75", "proposed=60", "nearest_neighbour=50", "random=30"],
           "appropriateness": ["ground_truth=1.2", "proposed=0.6", "nearest_neighbour=0.2", "random=-0.4"],
           "pairwise": ["ground_truth=1.5", "proposed=0.8", "nearest_neighbour=0.2", "random=-0.8"]}


@pytest.mark.parametrize("design", DESIGNS)
def test_simulated_participants_with_known_effects_are_recovered_in_order(design, tmp_path):
    from analysis import analyze, read_responses, read_study

    plan = batch_of(tmp_path, design, 40, per=2)
    model = answer_model(plan, EFFECTS[design])
    results = simulate_results(plan, 40, tmp_path / "results.csv", model, seed=4)
    done = ingest([results], tmp_path / "batch", tmp_path / "responses")
    assert len(done.added) == 40 and not done.problems
    participants = pd.read_csv(tmp_path / "responses" / "participants.csv")
    assert not participants["excluded"].any(), participants["reason"].dropna().tolist()  # attentive: all kept
    study = read_study(tmp_path / "responses")
    assert study.design == design and study.methods == tuple(METHODS)
    from dataclasses import fields

    from analysis import StudyRecord

    written = json.loads((tmp_path / "responses" / "study.json").read_text())  # the same names on both sides
    assert written["version"] == study.version and set(written) - set(study.extra) <= {f.name for f in fields(StudyRecord)}
    assert (written["methods"], written["method_labels"], written["indexes"]) == \
        (list(study.methods), study.method_labels, list(study.indexes))
    responses = read_responses(tmp_path / "responses" / "responses.parquet", design)
    report = analyze(responses, tmp_path / "analysis", participants=participants, study=study)
    measure = {"parallel": ("summary", "mean"), "appropriateness": ("summary", "mas"),
               "pairwise": ("strengths", "log_strength")}[design]
    table = report.tables[measure[0]]
    assert table.sort_values(measure[1], ascending=False)["method"].tolist() == list(METHODS)
    figure = {"parallel": "ratings.png", "appropriateness": "responses.png", "pairwise": "strengths.png"}[design]
    assert (tmp_path / "analysis" / figure).stat().st_size > 10_000
    assert "![" in (tmp_path / "analysis" / "report.md").read_text() and report.headlines
    from analysis import AnalysisError, figure6

    with pytest.raises(AnalysisError, match=f"Figure 6 is the paper's design's figure; a {design} study's figures"):
        figure6(responses, {}, study)


FIXED_ANSWERS = {"parallel": lambda config, means, *_: np.full(np.shape(means), 42),
                 "appropriateness": lambda config, means, *_: np.full(np.shape(means), -1),
                 "pairwise": lambda config, means, *_: np.zeros(np.shape(means)[:-1], dtype=int)}  # the left


@pytest.mark.parametrize("design", DESIGNS)
def test_the_pages_are_answered_by_the_answer_model_the_analysis_registers(design, tmp_path):
    """The study side has no answer model of its own: with the analysis's model replaced by one
    giving fixed answers, every simulated page says them, and so does the ingested table."""
    from dataclasses import replace

    from analysis.designs import get_analysis, register_analysis, unregister_analysis

    plan = batch_of(tmp_path, design, 6, per=2)
    shipped = get_analysis(design)
    register_analysis(replace(shipped, answers=replace(shipped.answers, answer=FIXED_ANSWERS[design])))
    try:
        results = simulate_results(plan, 6, tmp_path / "results.csv", answer_model(plan), seed=3)
    finally:
        unregister_analysis(design)
    assert get_analysis(design) is shipped
    ingest([results], tmp_path / "batch", tmp_path / "responses")
    rows = pd.read_csv(tmp_path / "responses" / "responses.csv")
    per_page = 1 if design == "appropriateness" else len(plan.slots[0].trials[0].shown)  # a row per answer
    assert len(rows) == 6 * len(plan.slots[0].trials) * per_page
    if design == "parallel":
        assert set(rows["score"]) == {42}
    elif design == "appropriateness":
        assert set(rows["response"]) == {-1}  # the matched video's answer, whichever side it is on
        assert set(rows["matched_side"]) == {"left", "right"}
    else:
        assert (rows["preferred"] == rows["method"].where(rows["side"] == "left", rows["opponent"])).all()


@pytest.mark.parametrize("design", DESIGNS)
def test_careless_participants_are_excluded_by_the_designs_rules(design, tmp_path):
    plan = batch_of(tmp_path, design, 10, per=2)
    results = simulate_results(plan, 10, tmp_path / "results.csv", answer_model(plan), inattentive=1.0, seed=2)
    ingest([results], tmp_path / "batch", tmp_path / "responses")
    participants = pd.read_csv(tmp_path / "responses" / "participants.csv")
    assert participants["excluded"].all()
    reasons = " ".join(participants["reason"])
    assert "too fast on" in reasons and "attention check(s)" in reasons


def test_simulate_refuses_an_effect_outside_the_designs_unit(tmp_path, capsys):
    plan = batch_of(tmp_path, "parallel", 2, per=2)
    assert main(["simulate", str(tmp_path / "batch"), "--out", str(tmp_path / "r.csv"), "--effects", "proposed=120"]) == 2
    assert "'proposed=120': write [INDEX:]METHOD=POINTS with points between 0 and 100" in capsys.readouterr().err
    assert answer_model(plan, ["proposed=70"]).effects == {"ground_truth": 50.0, "proposed": 70.0,
                                                           "nearest_neighbour": 50.0, "random": 50.0}


@pytest.mark.parametrize("design", DESIGNS)
def test_each_design_runs_on_prolific_through_the_study_server(design, tmp_path):
    """A side-by-side batch on Prolific: the draft's request written, a participant arriving with
    Prolific's ids gets a slot's page, passing the attention check sends them on with the study's
    completion code, failing it with the failed-check code."""
    from study.plan import load_plan
    from study.platforms.prolific import completion_code
    from test_server_app import serving

    def page_data(text):
        import base64

        found = re.search(r'<script id="page-data" type="application/octet-stream">([^<]*)</script>', text)
        return json.loads(base64.urlsafe_b64decode(found.group(1)))

    study = design_study(tmp_path, design, per=2)
    text = study.path.read_text()
    text = text[:text.index("[platform]")] + ('[platform]\nname = "prolific"\nserver_url = "https://study.example.org"\n'
                                              'failed_check_code = "CHECKFAIL"\n')
    study.path.write_text(text)
    study = load_study(study.path)
    build_batch(study, fake_stimuli(tmp_path, study), 4, "https://example.org/v", tmp_path / "batch")
    assert json.loads((tmp_path / "batch" / "prolific_study.json").read_text())["total_available_places"] == 4
    plan = load_plan(tmp_path / "batch")
    with serving(tmp_path / "batch", local=False) as (client, store, _):
        ends = []
        for k, failing in enumerate((False, True)):
            page = client.get("/start", params={"PROLIFIC_PID": f"5f0c{k}" + "a" * 19, "STUDY_ID": "6a1b" + "b" * 20,
                                                "SESSION_ID": f"7c2d{k}" + "c" * 19})
            assert page.status_code == 200 and "watchVideo" in page.text
            data = page_data(page.text)
            slot = plan.slots[int(data["slot"])]
            assert data["answer_control"] == get_design(design).answer_control and len(data["checks"]) == 1
            assert "answer" not in data["checks"][0]  # what it asks is shown on the video, not a right answer
            check = slot.design["checks"][0]

            def value(name):  # the check answered as asked (or, failing, otherwise)
                if name.startswith("c1_") and (name.endswith(f"v{check['video']}_rating") or name.endswith("answer")):
                    wrong = {"parallel": (check["answer"] + 40) % 100, "appropriateness": (check["answer"] + 1) % 5,
                             "pairwise": 2 - check["answer"] if check["answer"] != 1 else 0}[design]
                    return str(wrong if failing else check["answer"])
                return "2" if design != "parallel" else "60"
            form = {**answers_for(plan, slot, value), **{k: v for k, v in data["submit"]["values"].items()}}
            done = client.post("/submit", data=form)
            assert done.status_code == 303, done.text
            ends.append(done.headers["location"])
    assert ends == [f"https://app.prolific.com/submissions/complete?cc={completion_code(plan)}",
                    "https://app.prolific.com/submissions/complete?cc=CHECKFAIL"]
    assert len(store.submissions()) == 2


@pytest.mark.parametrize("design, change, says", [
    ("parallel", ('names = ["ground_truth", "proposed", "nearest_neighbour", "random"]', 'names = ["proposed"]'),
     "[methods] names: the parallel design compares 2 methods or more"),
    ("pairwise", ('names = ["ground_truth", "proposed", "nearest_neighbour", "random"]', 'names = ["random"]'),
     "[methods] names: the pairwise design compares 2 methods or more"),
    ("parallel", ("attention_checks = 1", "attention_checks = -1"), "[parallel] attention_checks: must be 0 (none) or more"),
    ("pairwise", ("comparisons = 0", "comparisons = -3"), "[pairwise] comparisons: must be 0 (every pair once) or more"),
    ("parallel", ("muted = true", 'muted = "yes"'), "[parallel] muted: must be a bool, e.g. true"),
])
def test_a_study_file_a_design_cannot_run_is_one_line_naming_the_key(design, change, says, tmp_path, capsys):
    study = design_study(tmp_path, design)
    study.path.write_text(study.path.read_text().replace(*change))
    assert main(["study", "check", str(study.path)]) == 2
    error = capsys.readouterr().err
    assert says in error and error.count("\n") == 1 and str(study.path) in error


def test_a_one_method_appropriateness_study_is_analysed_without_pairs(tmp_path):
    from analysis import analyze_design

    study = design_study(tmp_path, "appropriateness", per=2)
    study.path.write_text(study.path.read_text().replace(
        'names = ["ground_truth", "proposed", "nearest_neighbour", "random"]', 'names = ["proposed"]'))
    study = load_study(study.path)
    plan = build_batch(study, fake_stimuli(tmp_path, study), 4, "https://example.org/v", tmp_path / "batch")
    ingest([simulate_results(plan, 4, tmp_path / "r.csv", answer_model(plan), seed=1)], tmp_path / "batch",
           tmp_path / "responses")
    report = analyze_design(pd.read_parquet(tmp_path / "responses" / "responses.parquet"), "appropriateness")
    assert report.tables["summary"]["method"].tolist() == ["proposed"] and report.tables["pairs"].empty
    assert "Methods compared" not in report.markdown()


def test_analyze_on_the_command_line_runs_the_designs_report_and_names_a_missing_column(tmp_path, capsys):
    plan = batch_of(tmp_path, "parallel", 10, per=2)
    ingest([simulate_results(plan, 10, tmp_path / "r.csv", answer_model(plan), seed=1)], tmp_path / "batch",
           tmp_path / "responses")
    responses = tmp_path / "responses"
    assert main(["analyze", str(responses / "responses.csv"), "--participants", str(responses / "participants.csv"),
                 "--out", str(tmp_path / "analysis")]) == 0
    printed = capsys.readouterr().out
    assert "GT: median" in printed and "ratings.png, significance.png" in printed
    assert "Human-likeness study (parallel sliders)" in (tmp_path / "analysis" / "report.md").read_text()
    broken = pd.read_csv(responses / "responses.csv").drop(columns="score")
    (tmp_path / "broken").mkdir()
    broken.to_csv(tmp_path / "broken" / "responses.csv", index=False)
    (tmp_path / "broken" / "study.json").write_text((responses / "study.json").read_text())
    assert main(["analyze", str(tmp_path / "broken" / "responses.csv"), "--out", str(tmp_path / "a2")]) == 2
    error = capsys.readouterr().err
    assert "missing column(s) score for the parallel analysis" in error and not (tmp_path / "a2").exists()
