"""`gesture-study demo --design NAME --quick` for each of the field's side-by-side designs: every
stage runs, the simulated effects come back in their order, the careless are excluded, the page
preview and the index link only what is there, and a second run reuses everything."""

import contextlib
import io
import json
import re

import pandas as pd
import pytest

from cli.main import main
from conftest import cache_at

ORDER = {"parallel": ("summary.csv", "mean"), "appropriateness": ("summary.csv", "mas"),
         "pairwise": ("strengths.csv", "log_strength")}


@pytest.fixture(scope="module", params=["parallel", "appropriateness", "pairwise"])
def run(request, tmp_path_factory, fresh_cache):
    out = tmp_path_factory.mktemp(f"demo_{request.param}") / "out"
    text = io.StringIO()
    with cache_at(fresh_cache), contextlib.redirect_stdout(text):
        code = main(["demo", "--design", request.param, "--quick", "--out", str(out)])
    return request.param, out, code, text.getvalue()


def test_the_design_demo_runs_every_stage_and_recovers_the_effects_order(run):
    design, out, code, text = run
    assert code == 0
    assert [int(n) for n in re.findall(r"^(\d+)/6\. ", text, re.M)] == list(range(1, 7))
    assert "SIMULATED" in text and f"open {out / 'index.html'}" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["design"] == design and summary["responses"]["participants"] == 20
    assert 0 < summary["responses"]["kept"] < 20  # the careless fifth excluded, mostly
    table, column = ORDER[design]
    found = pd.read_csv(out / "analysis" / table).set_index("method")[column]
    effects = summary["effects"]  # the simulated model's, in the design's unit
    top = [m for m, v in effects.items() if v == max(effects.values())]
    bottom = [m for m, v in effects.items() if v == min(effects.values())]  # methods not named tie at the default
    assert found.idxmax() in top and found.idxmin() in bottom
    plan = json.loads((out / "batch" / "batch.json").read_text())
    assert plan["design"] == design and plan["platform"] == "mturk"
    assert (out / "batch" / "layout.html").is_file() and len(list((out / "batch" / "questions").iterdir())) == 20


def test_the_index_and_the_page_preview_link_only_what_is_there(run):
    design, out, code, text = run
    index = (out / "index.html").read_text()
    links = re.findall(r"(?:src|href)='([^'#]+)'", index)
    assert "page.html" in links and "analysis/report.html" in links
    assert all((out / link).exists() for link in links), [link for link in links if not (out / link).exists()]
    import base64

    page = (out / "page.html").read_text()
    encoded = re.search(r'<script id="page-data" type="application/octet-stream">([^<]*)</script>', page).group(1)
    data = json.loads(base64.urlsafe_b64decode(encoded))
    urls = [u for t in data["trials"] for u in t["urls"]]
    assert urls and all(u.startswith("batch/videos/v_") and (out / u).is_file() for u in urls)


def test_a_second_run_reuses_everything(run, fresh_cache):
    design, out, code, text = run
    again = io.StringIO()
    with cache_at(fresh_cache), contextlib.redirect_stdout(again):
        assert main(["demo", "--design", design, "--quick", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [s["reused"] for s in summary["stages"][:4]] == [True] * 4
    assert "0 added, 20 already there" in again.getvalue()
