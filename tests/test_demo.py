"""`gesture-study demo --quick` end to end, as CI runs it, and its outputs checked: every video
decodes with audio of its speech's length, the batch's CSV and pages parse, the report has the
ANOVA and LSD tables, the figures are images, index.html shows every video and figure in a real
browser; a second run reuses every step and changes nothing."""

import base64
import csv
import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pandas as pd
import pytest

from cli.main import main
from study.plan import load_plan
from study.topup import kept_slots
from tests_helpers import (SIZES, accessibility_problems, axe_missing, chromium_driver, chromium_missing, decoded_seconds,
                           emulate, pass_briefing)

VOID = {"meta", "img", "br", "input", "link", "hr", "source", "col", "area", "base", "wbr", "track", "embed"}


class StrictPage(HTMLParser):
    """Every element closed in order (no stray or crossed tags); the local links and sources found."""

    def __init__(self):
        super().__init__()
        self.open, self.errors, self.links = [], [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for key in ("src", "href"):
            if attrs.get(key) and not re.match(r"[a-z]+:", attrs[key]) and not attrs[key].startswith("#"):
                self.links.append(attrs[key])
        if tag not in VOID:
            self.open.append(tag)

    def handle_endtag(self, tag):
        if not self.open or self.open[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.open[-1] if self.open else 'nothing'}")
        else:
            self.open.pop()


def parsed(path: Path) -> StrictPage:
    page = StrictPage()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    assert page.errors == [] and page.open == [], (path, page.errors[:3], page.open)
    return page


@pytest.fixture
def demo(quick_demo, fresh_cache, monkeypatch):
    """The quick demo (run once per session, in a cache of its own as on a fresh machine)."""
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(fresh_cache))
    return quick_demo


def test_the_quick_demo_runs_every_stage_and_says_where_everything_is(demo):
    out, code, text = demo
    assert code == 0
    assert [int(n) for n in re.findall(r"^(\d+)/10\. ", text, re.M)] == list(range(1, 11))
    assert "TABLE I" in text and "SIMULATED" in text and f"results in {out}/" in text
    for name in ("index.html", "analysis/report.html", "stimuli_stick/, stimuli_nao/", "batch/", "summary.json"):
        assert name in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["quick"] and summary["simulated"].startswith("SIMULATED")
    assert [s["reused"] for s in summary["stages"]][1:] == [False] * 9  # the first run made everything
    evaluation = summary["evaluation"]
    assert set(evaluation["rows"]) == {"ground_truth", "proposed", "nearest_neighbour", "random", "manual", "real_vs_real"}
    assert evaluation["settings"]["clips"] == 12 and evaluation["settings"]["feature_model"].startswith("default:")
    assert set(evaluation["differences"]) == {"ground_truth", "nearest_neighbour", "random", "manual"}  # from proposed
    low, high = evaluation["intervals"]["proposed"]["fgd"]
    assert low <= evaluation["rows"]["proposed"]["fgd"] <= high


def test_every_video_decodes_with_audio_of_its_speechs_length(demo):
    out = demo[0]
    checked = 0
    for renderer in ("stick", "nao"):
        manifest = json.loads((out / f"stimuli_{renderer}" / "manifest.json").read_text())
        assert manifest["complete"] and len(manifest["stimuli"]) == 10  # 2 sentences x 5 methods
        assert {e["renderer"] for e in manifest["stimuli"]} == {renderer}
        for entry in manifest["stimuli"]:
            lengths = decoded_seconds(out / f"stimuli_{renderer}" / entry["video"])
            assert abs(lengths["video"] - entry["duration"]) < 0.1, (entry["video"], lengths)
            assert abs(lengths["audio"] - entry["duration"]) < 0.1, (entry["video"], lengths)
            checked += 1
    plan = load_plan(out / "batch")
    for opaque in plan.videos:  # the batch's copies under opaque names
        assert set(decoded_seconds(out / "batch" / "videos" / opaque)) == {"video", "audio"}
    assert checked == 20 and len(plan.videos) == 10


def test_the_batch_csv_and_pages_parse_and_the_crowd_is_balanced_again(demo):
    out = demo[0]
    plan = load_plan(out / "batch")
    with open(out / "batch" / "input.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["slot"]) for r in rows] == list(range(20))
    for row in rows:  # each page's data is the slot's, as base64 JSON
        data = json.loads(base64.b64decode(row["page"]))
        assert [t["url"].rsplit("/", 1)[-1] for t in data["trials"]] == \
               [t.shown[0].video for t in plan.slots[int(row["slot"])].trials]
    parsed(out / "batch" / "layout.html")
    assert len(list((out / "batch" / "questions").glob("slot*.xml"))) == 20
    participants = pd.read_csv(out / "responses" / "participants.csv")
    assert len(participants) > 20 and participants["excluded"].sum() > 0  # careless workers were excluded
    last = sorted(out.glob("topup*"))[-1]  # the last top-up knows every batch before it
    kept = kept_slots(load_plan(last), out / "responses")
    assert all(kept[s.number] >= 1 for s in plan.slots)  # the top-ups filled every emptied slot
    responses = pd.read_parquet(out / "responses" / "responses.parquet")
    assert set(responses["batch"]) == {load_plan(p).batch_id for p in [out / "batch", *out.glob("topup*")]}


def test_the_report_has_the_anova_and_lsd_tables_and_the_figures_exist(demo):
    out = demo[0]
    anova = pd.read_csv(out / "analysis" / "anova.csv")
    assert sorted(anova["index"]) == ["anthropomorphism", "correlation", "likeability"]
    assert (anova["df1"] == 4).all()
    lsd = pd.read_csv(out / "analysis" / "lsd.csv")
    assert len(lsd) == 3 * 10  # every pair of 5 methods on each index
    report = (out / "analysis" / "report.html").read_text()
    assert "ANOVA" in report and "LSD" in report and report.count("<table") >= 3 and "simulated" in report
    parsed(out / "analysis" / "report.html")
    for name in ("fig3_pca.png", "fig5_attention.png", "analysis/figure6.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name
    assert (out / "fig3_pca.pdf").read_bytes()[:5] == b"%PDF-"


def test_index_html_links_only_what_is_there(demo):
    out = demo[0]
    page = parsed(out / "index.html")
    assert len([link for link in page.links if link.endswith(".mp4")]) == 20
    missing = [link for link in page.links if not (out / link).exists()]
    assert missing == []
    assert "SIMULATED participants" in (out / "index.html").read_text()


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_index_html_in_a_real_browser_shows_every_video_figure_and_the_report(demo):
    import time

    out = demo[0]
    driver = chromium_driver()
    try:
        driver.get((out / "index.html").as_uri())
        for _ in range(100):  # the videos' metadata load in the background
            states = driver.execute_script(
                "return Array.from(document.querySelectorAll('video'))"
                ".map(v => [v.readyState, v.duration, Number(v.dataset.duration), v.error && v.error.code])")
            if all(s[0] >= 1 for s in states):
                break
            time.sleep(0.1)
        assert len(states) == 20
        for ready, duration, expected, error in states:
            assert error is None and ready >= 1 and abs(duration - expected) < 0.1
        images = driver.execute_script("return Array.from(document.images).map(i => [i.alt, i.naturalWidth])")
        assert len(images) == 3 and all(width > 600 for _, width in images), images
        assert "SIMULATED participants" in driver.find_element("css selector", ".simulated").text
        driver.get((out / "analysis" / "report.html").as_uri())  # what the page's frame shows
        assert "ANOVA" in driver.find_element("tag name", "body").text
    finally:
        driver.quit()


@pytest.mark.skipif(axe_missing() is not None, reason=str(axe_missing()))
def test_the_index_the_report_and_the_page_preview_read_on_a_laptop_and_a_phone(demo):
    """No serious or critical accessibility problem (axe-core), nothing wider than a phone's screen
    but the tables, each scrolling in its own box, and no number broken across lines; the
    participant's page previewed page after page (a walkthrough that submits nothing)."""
    out = demo[0]
    driver = chromium_driver()
    try:
        for size in SIZES:
            emulate(driver, size)
            for page in ("index.html", "analysis/report.html"):
                driver.get((out / page).as_uri())
                assert accessibility_problems(driver) == [], (size, page)
                assert driver.execute_script("return document.documentElement.lang") == "en"
                width = driver.execute_script("return window.innerWidth")
                assert width == SIZES[size][0], (size, page)  # laid out at the screen's width, not zoomed out
                assert driver.execute_script("return document.documentElement.scrollWidth") <= width, (size, page)
                cells = driver.execute_script("return Array.from(document.querySelectorAll('td'))"
                                              ".filter(td => /^[-+\u2212]?[\\d.,e+-]+%?$/.test(td.textContent.trim()))"
                                              ".map(td => { var r = document.createRange(); r.selectNodeContents(td);"
                                              "  return r.getClientRects().length === 1; })")  # its text on one line
                assert all(cells) and (cells or page == "index.html"), (size, page)  # each number on one line
        driver.get((out / "page.html").as_uri())
        # the briefing first: the welcome, consent, the sound check (its clip beside the videos)
        kinds = driver.execute_script("return Array.from(document.querySelectorAll('section.step'), s => s.dataset.kind)")
        assert kinds[:3] == ["welcome", "consent", "audio"] and kinds[-1] == "debrief"
        pass_briefing(driver, engine="piper")
        assert driver.find_element("css selector", "section.step.current").get_attribute("data-kind") == "sentence"
        driver.find_element("css selector", "section.step.current label.option").click()
        driver.find_element("id", "next").click()  # a walkthrough goes on to the video
        assert driver.find_element("css selector", "section.step.current").get_attribute("data-kind") == "video"
    finally:
        driver.quit()


def test_a_second_run_reuses_every_step_and_changes_nothing(demo, capsys):
    out = demo[0]
    before = {p: p.stat().st_mtime_ns for p in [*out.glob("stimuli_*/*.mp4"), out / "responses" / "responses.csv",
                                              out / "batch" / "batch.json", out / "evaluation.json"]}
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "reused from an earlier run: corpus, objective evaluation" in text
    assert "10 already complete, 0 to make" in text and "0 added, 20 already there" in text
    assert {p: p.stat().st_mtime_ns for p in before} == before
    summary = json.loads((out / "summary.json").read_text())
    assert all(s["reused"] for s in summary["stages"] if s["stage"].split(":")[0] in
               ("corpus", "objective evaluation of every method on the test split", "stimuli", "batch", "crowd",
                "top-up"))


def test_a_demo_folder_whose_simulation_changed_is_answered_anew(demo, tmp_path, monkeypatch, capsys):
    """A demo folder from another version of the toolkit, whose simulated workers answer otherwise:
    the responses are made again from the new answers instead of conflicting with the old."""
    import shutil

    import study.simulate_workers

    out = tmp_path / "copy"
    shutil.copytree(demo[0], out, symlinks=True)
    before = pd.read_parquet(out / "responses" / "responses.parquet")
    simulate = study.simulate_workers.simulate_results
    monkeypatch.setattr(study.simulate_workers, "simulate_results",  # workers who answer otherwise
                        lambda *args, seed=0, **kw: simulate(*args, seed=seed + 100, **kw))
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    assert "results_batch.csv has other answers than when it was ingested: the responses are made anew" in \
        capsys.readouterr().out
    after = pd.read_parquet(out / "responses" / "responses.parquet")
    assert (out / "responses" / "problems.csv").read_text().count("\n") == 1  # the header: no conflicts
    first = json.loads((out / "batch" / "batch.json").read_text())["batch_id"]
    assert (after["batch"] == first).sum() == (before["batch"] == first).sum()  # the same slots, answered anew
    assert not after[after["batch"] == first]["score"].reset_index(drop=True).equals(
        before[before["batch"] == first]["score"].reset_index(drop=True))


def test_the_demo_refuses_a_folder_it_did_not_make(tmp_path, capsys):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    assert main(["demo", "--quick", "--out", str(tmp_path / "mine")]) == 2
    assert "is not empty and not a demo's folder; choose another --out" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main(["demo", "--out", str(tmp_path / "file")]) == 2
    assert "file" in capsys.readouterr().err
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"


def test_another_corpus_size_lives_in_the_demos_folder_where_its_study_files_find_it(tmp_path, capsys):
    from core.errors import UserError
    from model.synthetic.corpus import SyntheticConfig
    from model.corpus.ted import load_corpus
    from cli.demo import QUICK, _write_studies
    from cli.demo_stages import demo_corpus
    from study.study_file import load_study

    with pytest.raises(UserError, match="test split has 0 sentences of 6 words or more; --quick needs 2: give a larger"):
        _write_studies(tmp_path, load_corpus(demo_corpus(tmp_path / "tiny", SyntheticConfig(0.02, seed=3))[0],
                                             progress=False), SyntheticConfig(0.02, seed=3), QUICK)
    config = SyntheticConfig(hours=0.3, seed=4)
    path, reused = demo_corpus(tmp_path, config)
    assert path == tmp_path / "corpus" and not reused and (path / "synthetic.json").exists()
    assert demo_corpus(tmp_path, config) == (path, True)
    with pytest.raises(UserError, match="holds a corpus of other --hours or --seed; choose another --out"):
        demo_corpus(tmp_path, SyntheticConfig(hours=0.4, seed=4))
    studies = _write_studies(tmp_path, load_corpus(path, progress=False), config, QUICK)
    for renderer, study_path in studies.items():
        study = load_study(study_path)
        assert study.corpus == path.resolve() and study.renderer == renderer and len(study.sentence_ids) == 2
