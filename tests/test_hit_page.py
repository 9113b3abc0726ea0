"""The Likert design's page and MTurk's batch files: self-contained, escaped, under MTurk's limit,
matching the plan."""

import base64
import csv
import io
import json
import re
import xml.etree.ElementTree as ElementTree
from html.parser import HTMLParser

import pytest

from core import UserError
from study.batch import plan_batch
from study.designs import encode_page_data, get_design, page_html
from study.platforms.mturk import HTML_QUESTION_LIMIT, html_question
from test_batch_plan import TEXTS, page_data, study_and_manifest

LIKERT = get_design("likert")


class Sources(HTMLParser):
    """Every src/href and every tag of a page."""

    def __init__(self):
        super().__init__()
        self.links, self.tags = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.links += [value for name, value in attrs if name in ("src", "href") and value]


def test_the_page_is_self_contained_and_carries_its_data_as_base64(tmp_path):
    study, manifest = study_and_manifest(tmp_path)
    plan = plan_batch(study, manifest, 2, "https://example.org/v")
    data = page_data(plan.slots[0], plan)
    page = page_html(LIKERT, encode_page_data(data))
    parser = Sources()
    parser.feed(page)
    assert parser.links == [] and "link" not in parser.tags  # no script, style or font from anywhere
    assert "<form" in page and "setUpSubmission" in page and data["submit"]["action"].endswith("/mturk/externalSubmit")
    encoded = re.search(r'<script id="page-data" type="application/octet-stream">([^<]*)</script>', page).group(1)
    assert json.loads(base64.urlsafe_b64decode(encoded)) == data
    assert TEXTS[0] not in page and '"no" & left <fast>' not in page  # texts only inside the base64 data
    layout = page_html(LIKERT, "${page}")
    assert "${page}" in layout and "{{" not in layout


def test_html_questions_are_valid_xml_under_the_limit(tmp_path):
    study, manifest = study_and_manifest(tmp_path)
    plan = plan_batch(study, manifest, 1, "https://example.org/v")
    page = page_html(LIKERT, encode_page_data(page_data(plan.slots[0], plan)))
    xml = html_question(page)
    root = ElementTree.fromstring(xml)
    assert root.tag.endswith("HTMLQuestion") and root.find("{*}HTMLContent").text == page
    assert len(xml.encode()) < HTML_QUESTION_LIMIT
    with pytest.raises(UserError, match="over MTurk's 65,535"):
        html_question("x" * HTML_QUESTION_LIMIT)
    with pytest.raises(UserError, match="CDATA"):
        html_question("a ]]> b")


def test_batch_build_writes_every_file(small_corpus, tmp_path, monkeypatch, capsys):
    from cli.main import main
    from study.plan import load_plan
    from study.stimulus_set import build_stimuli
    from test_stimulus_set import make_study

    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(tmp_path / "cache"))
    study = make_study(small_corpus, "batch_study", methods=("proposed", "manual", "random"))
    build_stimuli(study, tmp_path / "stimuli", progress=False, log=lambda *a: None)
    out = tmp_path / "batch"
    assert main(["batch", "build", str(study.path), "--stimuli", str(tmp_path / "stimuli"), "--participants", "7",
                 "--base-url", "https://example.org/s1/", "--out", str(out)]) == 0
    printed, err = capsys.readouterr()
    assert "method x position" in printed and "not a multiple of the design's cycle (6)" in err
    plan = load_plan(out)
    assert len(plan.slots) == 7 and sorted(p.name for p in (out / "questions").iterdir())[0] == "slot0000.xml"
    assert "for 7 slots (likert on mturk)" in printed and "and 8 sound-check clips in videos/" in printed
    assert re.search(r"a session takes about \d+( to \d+)? minutes \(the welcome page says so\)", printed)
    rows = list(csv.DictReader(io.StringIO((out / "input.csv").read_text())))
    assert len(rows) == 7 and "${page}" in (out / "layout.html").read_text()
    # the stimuli under opaque names, and the sound check's clips (`study.briefing`)
    assert sorted(p.name for p in (out / "videos").iterdir()) == sorted(plan.served())
    assert set(plan.served()) == set(plan.videos) | {c["name"] for c in plan.briefing["clips"]}
    assert len(plan.briefing["clips"]) == 8 and all(c["name"].startswith("a_") for c in plan.briefing["clips"])
    assert all(not any(m in name for m in study.methods) for name in plan.videos)
    assert main(["batch", "build", str(study.path), "--stimuli", str(tmp_path / "stimuli"), "--participants", "7",
                 "--base-url", "https://example.org/s1", "--out", str(out)]) == 2
    assert "already holds files" in capsys.readouterr().err
    assert main(["batch", "build", str(study.path), "--stimuli", str(tmp_path / "stimuli"), "--participants", "7",
                 "--base-url", "example.org", "--out", str(tmp_path / "b2")]) == 2
    assert "--base-url 'example.org'" in capsys.readouterr().err
