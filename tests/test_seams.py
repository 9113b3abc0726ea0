"""The two seams: a study design and a crowd platform added from the test folder alone (no file of
the toolkit edited), each run through plan, page, simulated answers and ingestion; the design's
page in a real browser; a design declared as an entry point found by the command line."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from analysis.simulate import SimulationConfig
from cli.study import answer_model
from core import UserError
from study.batch import build_batch
from study.designs import DESIGNS, get_design, register_design
from study.ingest import ingest
from study.plan import load_plan
from study.platforms import PLATFORMS, register_platform
from study.publish import publish
from study.simulate_workers import simulate_results
from study.study_file import load_study
from study.topup import top_up
from tests_helpers import chromium_driver, chromium_missing
from toy_seams.seams import YES_NO_ANALYSIS, JsonLines, YesNo, YesNoAnswers

HERE = Path(__file__).parent


@pytest.fixture
def toys():
    from analysis.designs import register_analysis, unregister_analysis

    design, platform = register_design(YesNo), register_platform(JsonLines)
    register_analysis(YES_NO_ANALYSIS)  # its analysis, under the same name, from this folder too
    yield design, platform
    DESIGNS.unregister("yes_no")
    PLATFORMS.unregister("jsonl")
    unregister_analysis("yes_no")


def fake_stimuli(tmp_path, study, texts):
    """A complete stimulus set's manifest for `study`, its videos stand-ins (copied, never played)."""
    import hashlib

    folder = tmp_path / "stimuli"
    folder.mkdir()
    sentences = [{"id": f"talk{i}:{i}", "text": text, "test_clip": True} for i, text in enumerate(texts)]
    stimuli = []
    for s in sentences:
        for m in study.methods:
            name = f"{s['id'].replace(':', '-')}__{m}.mp4"
            (folder / name).write_bytes(name.encode())
            stimuli.append({"sentence_id": s["id"], "text": s["text"], "method": m, "renderer": "stick", "seed": 1,
                            "video": name, "duration": 4.0, "sha256": hashlib.sha256(name.encode()).hexdigest()})
    manifest = {"study_sha256": hashlib.sha256(study.text.encode()).hexdigest(), "complete": True,
                "sentences": sentences, "stimuli": stimuli}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder, manifest


def test_a_toy_design_from_the_test_folder_runs_plan_simulate_ingest_and_its_analysis(toys, tmp_path):
    study_file = tmp_path / "toy.toml"
    study_file.write_text('[study]\ndesign = "yes_no"\nsentences_per_participant = 1\n[sentences]\n'
                          'texts = ["we hold the world", "never give up"]\n[methods]\nnames = ["proposed", "random"]\n'
                          '[exclusions]\nmin_yes = 1\n')
    study = load_study(study_file)
    assert study.design == "yes_no" and study.exclusions["min_yes"] == 1 and study.tables == {}
    folder, _ = fake_stimuli(tmp_path, study, ["we hold the world", "never give up"])
    plan = build_batch(study, folder, 4, "https://example.org/v", tmp_path / "batch")
    assert load_plan(tmp_path / "batch") == plan and plan.design == "yes_no"
    assert [len(s.trials) for s in plan.slots] == [2, 2, 2, 2]  # one sentence, both methods
    layout = (tmp_path / "batch" / "layout.html").read_text()
    assert "Did the gestures fit the words?" in layout and "setUpSubmission" in layout and "{{" not in layout
    # simulated participants, written as MTurk's results, ingested into the design's own columns
    model = answer_model(plan, ["proposed=4", "random=-4"])  # the design's own answer model, by its name
    assert model == YesNoAnswers(effects={"proposed": 4.0, "random": -4.0})
    results = simulate_results(plan, 4, tmp_path / "results.csv", model, seed=2)
    done = ingest([results], tmp_path / "batch", tmp_path / "responses")
    assert len(done.added) == 4 and not done.problems
    responses = pd.read_csv(tmp_path / "responses" / "responses.csv")
    assert list(responses.columns) == ["participant", "sentence_id", "method", "position", "answer", "batch",
                                       "assignment"]
    means = responses.groupby("method")["answer"].mean()
    assert means["proposed"] > 0.7 and means["random"] < 0.3  # the simulated effect comes back
    people = pd.read_csv(tmp_path / "responses" / "participants.csv")
    no_yes = {p for p, group in responses.groupby("participant") if group["answer"].sum() == 0}
    assert set(people.loc[people["excluded"], "participant"]) == no_yes  # the design's own rule
    assert json.loads((tmp_path / "responses" / "study.json").read_text())["scale"] == [0, 1]
    # its analysis, found by the name the study recorded, and its report
    from analysis import analyze, read_responses, read_study

    study_record = read_study(tmp_path / "responses")
    report = analyze(read_responses(tmp_path / "responses" / "responses.parquet", study_record.design),
                     tmp_path / "analysis", participants=people, study=study_record, keep_excluded=True)
    assert list(report.tables["yes"]["method"]) == ["proposed", "random"]  # the effect, in order
    assert report.tables["yes"]["yes_share"].tolist() == [means["proposed"], means["random"]]
    written = (tmp_path / "analysis" / "report.md").read_text()
    assert written.startswith("# Yes/no study") and "Yes answers per method" in written
    assert (tmp_path / "analysis" / "yes.csv").exists()
    broken = results.read_text().replace(",1,", ",7,", 1)
    (tmp_path / "broken.csv").write_text(broken)
    problems = ingest([tmp_path / "broken.csv"], tmp_path / "batch", tmp_path / "other").problems
    assert problems and "is neither yes (1) nor no (0)" in problems[0]["reason"]
    from dataclasses import replace

    from analysis.designs import register_analysis

    register_analysis(replace(YES_NO_ANALYSIS, answers=None))  # an analysis without an answer model
    with pytest.raises(UserError, match="^the yes_no design's analysis has no answer model, so its participants "
                                        "cannot be simulated: give its DesignAnalysis an AnswerModel"):
        answer_model(plan)


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_the_toy_designs_page_in_a_real_browser(toys, small_corpus, tmp_path, monkeypatch):
    """Its page, served by the study server as a pilot, answered in Chromium and ingested."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    from study.stimulus_set import build_stimuli
    from test_server_app import serving
    from test_stimulus_set import make_study

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    study = make_study(small_corpus, "toy_browser", methods=("proposed", "manual"), per=1, sentences="draw = 1")
    study_file = study.path.with_name("toy_browser_yes_no.toml")
    study_file.write_text(study.path.read_text().replace("[study]\n", '[study]\ndesign = "yes_no"\n'))
    study = load_study(study_file)
    build_stimuli(study, tmp_path / "stimuli", progress=False, log=lambda *a: None)
    build_batch(study, tmp_path / "stimuli", 2, "https://example.org/v", tmp_path / "batch")
    with serving(tmp_path / "batch") as (client, store, port):
        driver = chromium_driver()
        try:
            driver.get(f"http://127.0.0.1:{port}/start?participant=TOY")
            assert driver.find_element(By.TAG_NAME, "h1").text == "Did the gestures fit the words?"
            sections = driver.find_elements(By.CSS_SELECTOR, "section.trial")
            assert len(sections) == 2
            for k, section in enumerate(sections):  # yes to the first video, no to the second
                section.find_elements(By.CSS_SELECTOR, "input[type=radio]")[k].click()
            driver.find_element(By.ID, "send").click()
            WebDriverWait(driver, 60).until(lambda d: "recorded as" in d.page_source)  # the browser's load, not a clock
            assert "recorded as PILOT-" in driver.page_source
        finally:
            driver.quit()
    assert ingest([], tmp_path / "batch", tmp_path / "responses", db="").added == [store.submissions()[0].assignment]
    rows = list(csv.DictReader(open(tmp_path / "responses" / "responses.csv")))
    slot = load_plan(tmp_path / "batch").slots[0]  # the first open slot
    assert [(r["method"], r["answer"]) for r in rows] == [(slot.trials[0].method, "1"), (slot.trials[1].method, "0")]


def test_a_toy_platform_from_the_test_folder_runs_plan_simulate_ingest_and_publish(toys, tmp_path):
    study_file = tmp_path / "toy.toml"
    study_file.write_text('[study]\nsentences_per_participant = 1\n[sentences]\ndraw = 2\n'
                          '[methods]\nnames = ["proposed", "random"]\n[platform]\nname = "jsonl"\nreward_cents = 5\n'
                          '[questionnaire]\nattention_checks = false\n')
    study = load_study(study_file)
    assert study.platform == "jsonl" and study.platform_settings == {"reward_cents": 5}
    folder, _ = fake_stimuli(tmp_path, study, ["we can hold the whole world", "never give up on big ideas"])
    plan = build_batch(study, folder, 4, "https://example.org/v", tmp_path / "batch")
    batch = tmp_path / "batch"
    assert (batch / "links.txt").read_text().splitlines()[0] == "0 pages/slot0.html"
    page = (batch / "pages" / "slot0.html").read_text()
    assert "setUpSubmission" in page and not (batch / "input.csv").exists()  # no MTurk files
    import base64
    import re

    data = json.loads(base64.urlsafe_b64decode(re.search(r'id="page-data"[^>]*>([^<]*)<', page).group(1)))
    assert data["submit"]["action"] == "{returnTo}/finish" and data["submit"]["fields"] == {"pid": "PID"}
    results = simulate_results(plan, 3, tmp_path / "results.jsonl", SimulationConfig(), inattentive=0.0, seed=1)
    lines = [json.loads(line) for line in results.read_text().splitlines()]
    assert len(lines) == 3 and {"pid", "submission", "answers", "seconds"} <= set(lines[0])
    with open(results, "a") as f:
        f.write("{not json\n")
    done = ingest([results], batch, tmp_path / "responses")
    assert len(done.added) == 3 and [p["column"] for p in done.problems] == ["line"]
    responses = pd.read_csv(tmp_path / "responses" / "responses.csv")
    assert len(responses) == 3 * 2 * 13 and responses["score"].between(1, 5).all()
    assert not any(line["pid"] in (tmp_path / "responses" / "responses.csv").read_text() for line in lines)
    # the top-up asks again for the slot nobody took, and publishing keeps the 3 past participants out
    plan_up, _ = top_up(batch, tmp_path / "responses", tmp_path / "topup")
    assert plan_up.open_slots == (3,) and plan_up.platform == "jsonl"
    sent = []
    assert publish(tmp_path / "topup", client=sent, log=lambda *a: None) == {"published": 1}
    assert sent == [{"slots": [3], "keep_out": sorted(line["pid"] for line in lines), "live": False}]
    bad = study_file.read_text().replace("reward_cents = 5", "reward_cents = 0")
    study_file.write_text(bad)
    with pytest.raises(UserError, match=r"reward_cents: pay at least a cent"):
        load_study(study_file)


def test_a_design_declared_as_an_entry_point_is_found_by_the_command_line(tmp_path):
    """An installed package declares it (here: a dist-info folder on the path, as pip writes one)."""
    info = tmp_path / "toy_seams-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-seams\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[gesture_study.designs]\nyes_no = toy_seams.seams:YesNo\n\n"
                                           "[gesture_study.platforms]\njsonl = toy_seams.seams:JsonLines\n")
    study_file = tmp_path / "toy.toml"
    study_file.write_text('[study]\ndesign = "yes_no"\nsentences_per_participant = 1\n[sentences]\ndraw = 2\n'
                          '[platform]\nname = "jsonl"\n')
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(HERE), os.environ.get("PYTHONPATH", "")])}
    result = subprocess.run([sys.executable, "-m", "cli.main", "study", "check", str(study_file)], capture_output=True,
                            text=True, env=env)
    assert result.returncode == 0, result.stderr
    assert "design yes_no, platform jsonl" in result.stdout
    assert "yes_no (one video per page, one yes/no question)" in result.stdout
    unknown = study_file.read_text().replace('"yes_no"', '"nope"')
    study_file.write_text(unknown)
    result = subprocess.run([sys.executable, "-m", "cli.main", "study", "check", str(study_file)], capture_output=True,
                            text=True, env=env)
    assert result.returncode == 2
    assert "no design 'nope'; the designs are likert, parallel, appropriateness, pairwise, yes_no" in result.stderr


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_the_toy_platforms_page_submits_where_the_platform_says_in_a_real_browser(toys, tmp_path):
    """The toy design's page on the toy platform, opened as the platform sends participants there
    (?PID=...&returnTo=...): Chromium posts the form to the platform's own address, with the
    participant's id the page read from its address; the platform's results then ingest."""
    import threading
    import urllib.parse
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    from selenium.webdriver.common.by import By

    study_file = tmp_path / "toy.toml"
    study_file.write_text('[study]\ndesign = "yes_no"\nsentences_per_participant = 1\n[sentences]\n'
                          'texts = ["we hold the world", "never give up"]\n[methods]\nnames = ["proposed", "random"]\n'
                          '[platform]\nname = "jsonl"\n')
    study = load_study(study_file)
    folder, _ = fake_stimuli(tmp_path, study, ["we hold the world", "never give up"])
    plan = build_batch(study, folder, 2, "https://example.org/v", tmp_path / "batch")
    posted, arrived = [], threading.Event()

    class Platform(BaseHTTPRequestHandler):  # the platform's side: the batch's pages, and where forms go
        def log_message(self, *args):
            pass

        def do_GET(self):
            body = (tmp_path / "batch" / urllib.parse.urlsplit(self.path).path.lstrip("/")).read_bytes()
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.end_headers()
            self.wfile.write(body)

        def do_POST(self):
            length = int(self.headers["Content-Length"])
            posted.append((self.path, dict(urllib.parse.parse_qsl(self.rfile.read(length).decode()))))
            arrived.set()
            self.send_response(200)
            self.end_headers()
            self.wfile.write(b"<p>finished</p>")

    server = ThreadingHTTPServer(("127.0.0.1", 0), Platform)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    here = f"http://127.0.0.1:{server.server_address[1]}"
    driver = chromium_driver()
    try:
        driver.get(f"{here}/pages/slot1.html")  # no PID: a preview
        assert driver.find_element(By.ID, "preview").is_displayed()
        crafted = urllib.parse.quote("javascript:alert(1)//")  # a link that would make the form run script
        driver.get(f"{here}/pages/slot1.html?PID=W42&returnTo={crafted}")
        assert driver.find_element(By.ID, "preview").is_displayed()
        assert driver.execute_script("return document.getElementById('answers').getAttribute('action')") == ""
        driver.get(f"{here}/pages/slot1.html?PID=W42&returnTo={urllib.parse.quote(here)}")
        assert not driver.find_element(By.ID, "preview").is_displayed()
        for section in driver.find_elements(By.CSS_SELECTOR, "section.trial"):
            section.find_elements(By.CSS_SELECTOR, "input[type=radio]")[0].click()  # yes, yes
        driver.find_element(By.ID, "send").click()
        assert arrived.wait(60), "the form never reached the platform"
    finally:
        driver.quit()
        server.shutdown()
        server.server_close()
    path, form = posted[0]
    batch_id = load_plan(tmp_path / "batch").batch_id  # every page says which batch it belongs to
    assert path == "/finish" and form == {"slot": "1", "pid": "W42", "batch": batch_id, "v1_fit": "1", "v2_fit": "1"}
    from study.platforms import get_platform
    from study.submissions import Submission

    answers = {k: v for k, v in form.items() if k != "pid"}
    get_platform("jsonl").write_results(plan, [Submission(form["pid"], "S1", answers)], tmp_path / "r.jsonl", [])
    assert ingest([tmp_path / "r.jsonl"], tmp_path / "batch", tmp_path / "responses").added == ["S1"]
    rows = pd.read_csv(tmp_path / "responses" / "responses.csv")
    assert rows["answer"].tolist() == [1, 1] and "W42" not in (tmp_path / "responses" / "responses.csv").read_text()


def test_a_design_or_platform_lacking_a_method_cannot_be_registered():
    from study.designs import Design
    from study.platforms import Platform

    class Half(Design):  # no score, simulate, ...
        name = "half"

        def trials(self, slot, videos, settings):
            return []

    with pytest.raises(TypeError, match="abstract method.*(fields|page_data|score|simulate)"):
        register_design(Half)
    with pytest.raises(TypeError, match="abstract method.*publish"):
        register_platform(type("NoPublish", (Platform,), {"name": "nopub", "read_results": lambda self, p: [],
                                                          "write_results": lambda self, *a, **k: None}))
    assert "half" not in DESIGNS.names() and "nopub" not in PLATFORMS.names()


def test_every_shipped_design_has_its_analysis_and_its_demo_and_an_unknown_one_is_named(tmp_path, capsys):
    from analysis import AnalysisError, analysis_names, analyze

    shipped = {n for n in DESIGNS.names() if get_design(n).study_file}
    assert shipped == {"likert", "parallel", "appropriateness", "pairwise"} and shipped <= set(analysis_names())
    from cli.demo import demo_designs
    from cli.main import main

    assert set(demo_designs()) == shipped  # found in the registries, not listed
    assert main(["demo", "--design", "wavy", "--out", str(tmp_path / "d")]) == 2
    assert capsys.readouterr().err.strip().endswith(
        "--design wavy: no such design to demo; choose likert, parallel, appropriateness, pairwise")
    assert not (tmp_path / "d").exists()
    with pytest.raises(AnalysisError, match=r"no analysis of a 'wavy' design; designs with one: likert, parallel"):
        analyze(pd.DataFrame({"participant": ["p"], "method": ["m"], "score": [1]}), design="wavy")
