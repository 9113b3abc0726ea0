"""The user guide's pages run as written: every bash line and Python block of docs/*.md, in order,
in one folder per page, so the guide stays true.

A bash line marked `# runs until Ctrl-C` is started, its page fetched from the address it prints,
then stopped with Ctrl-C; one marked `# without AWS credentials` is run without any and must stop
at once with one line naming the fix (exit 2). Every other command must succeed."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
BLOCK = re.compile(r"^```(bash|python)\n(.*?)^```", re.M | re.S)


def blocks(page: str) -> list[tuple[str, str]]:
    return BLOCK.findall((DOCS / page).read_text())


def environment(cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("AWS_")}
    bin_dir = str(Path(sys.executable).parent)  # gesture-study of this environment
    env.update(PATH=bin_dir + os.pathsep + env.get("PATH", ""), GESTURE_STUDY_CACHE=str(cache),
               AWS_SHARED_CREDENTIALS_FILE="/nonexistent", AWS_CONFIG_FILE="/nonexistent",
               AWS_EC2_METADATA_DISABLED="true", PYTHONUNBUFFERED="1")
    return env


def run_bash_line(line: str, folder: Path, env: dict) -> str:
    if "# runs until Ctrl-C" in line:
        return serve_then_stop(line, folder, env)
    result = subprocess.run(["bash", "-c", line], cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    if "# without AWS credentials" in line:
        assert result.returncode == 2, (line, result.stderr[-2000:])
        errors = [x for x in result.stderr.splitlines() if x.startswith("gesture-study: error:")]
        assert len(errors) == 1 and "credentials" in errors[0], result.stderr[-2000:]
        return result.stdout
    assert result.returncode == 0, (line, result.stdout[-2000:], result.stderr[-3000:])
    return result.stdout


def serve_then_stop(line: str, folder: Path, env: dict) -> str:
    server = subprocess.Popen(["bash", "-c", f"exec {line.split('#')[0]}"], cwd=folder, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              # Ctrl-C as at a terminal, even where this suite runs with SIGINT ignored
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        first = server.stdout.readline()
        address = re.search(r"on (http://127\.0\.0\.1:\d+/)start", first)
        assert address, (first, server.stderr.read() if not first else "")  # no line: it stopped; why
        for _ in range(50):
            try:
                page = urllib.request.urlopen(address.group(1), timeout=5).read().decode()
                break
            except OSError:
                time.sleep(0.1)
        assert 'href="/start?new=1"' in page, page[:500]  # the pilot's way in
        opened = urllib.request.Request(address.group(1) + "start", headers={"Accept": "text/html"})  # as a browser
        hit = urllib.request.urlopen(opened, timeout=5).read().decode()
        assert "<form" in hit and "setUpSubmission" in hit  # the page, posting back to the server
        video = next(iter(json.loads((folder / "batch" / "batch.json").read_text())["videos"]))
        data = urllib.request.urlopen(f"{address.group(1)}videos/{video}", timeout=5).read()
        assert data[4:8] == b"ftyp"  # its videos, from the pilot
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
            raise
    assert server.returncode == 130 and "interrupted" in server.stderr.read()  # Ctrl-C: stopped, said so
    return first


def test_the_experimenters_guide_runs_as_written(tmp_path, fresh_cache):
    env = environment(fresh_cache)
    commands = 0
    for kind, text in blocks("experimenter.md"):
        assert kind == "bash"
        for line in text.replace("\\\n", " ").splitlines():
            if line.strip() and not line.lstrip().startswith("#"):
                run_bash_line(line, tmp_path, env)
                commands += 1
    assert commands == 13
    # what the guide says each step leaves behind
    assert len(list((tmp_path / "stimuli").glob("*.mp4"))) == 25
    assert len(list((tmp_path / "batch" / "questions").glob("*.xml"))) == 20
    assert (tmp_path / "responses" / "participants.csv").exists() and (tmp_path / "topup" / "batch.json").exists()
    assert "ANOVA" in (tmp_path / "analysis" / "report.html").read_text()


def test_the_own_study_guide_runs_as_written(tmp_path):
    """A lab's own study: the example material, the paper's design and GENEA's, every command."""
    env = environment(tmp_path / "cache")
    commands = 0
    for kind, text in blocks("own_study.md"):
        if kind == "python":
            exec(compile(text, "own_study.md", "exec"), {})  # the method class is valid Python
            continue
        for line in text.replace("\\\n", " ").splitlines():
            if line.strip() and not line.lstrip().startswith("#"):
                run_bash_line(line, tmp_path, env)
                commands += 1
    assert commands == 14
    lab = tmp_path / "lab"
    assert len(list((lab / "stimuli").glob("*.mp4"))) == 3 * 3 and len(list((lab / "stimuli_genea").glob("*.mp4"))) == 4
    assert "Our system" in (lab / "analysis" / "report.md").read_text()
    assert "Submission A" in (lab / "analysis_genea" / "report.md").read_text()


def test_the_analysts_guide_runs_as_written(tmp_path, quick_demo, fresh_cache, monkeypatch, capsys):
    shutil.copytree(quick_demo[0], tmp_path / "gesture-study-demo", symlinks=True)
    env = environment(fresh_cache)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(fresh_cache))
    namespace: dict = {}
    ran = {"bash": 0, "python": 0}
    for kind, text in blocks("analyst.md"):
        if kind == "bash":
            for line in text.splitlines():
                if line.strip():
                    out = run_bash_line(line, tmp_path, env)
                    ran["bash"] += 1
                    if line.startswith("gesture-study demo"):  # the quick demo again: everything reused
                        assert "reused from an earlier run: corpus, objective evaluation" in out
        else:
            exec(compile(text, "analyst.md", "exec"), namespace)
            ran["python"] += 1
    assert ran == {"bash": 2, "python": 8}
    printed = capsys.readouterr().out
    assert "kept of" in printed and "correlation: F(4," in printed and "eps_gg" in printed and "bf10" in printed
    assert (tmp_path / "figure6_mine.png").exists() and (tmp_path / "analysis_mine" / "report.html").exists()
    assert (tmp_path / "analysis_cli" / "anova.csv").read_text() == (tmp_path / "analysis_mine" / "anova.csv").read_text()


PAGES = sorted([*DOCS.glob("*.md"), DOCS.parent / "README.md"])


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_pages_links_lead_somewhere(page):
    targets = [t for t in re.findall(r"\]\(([^)#\s]+)\)", page.read_text()) if not t.startswith("http")]
    assert targets or page.name != "README.md"
    for target in targets:
        assert (page.parent / target).exists(), target


def test_the_readme_is_a_readme():
    """The two commands first, then what it is, what works and where to read on: about 150-250 lines."""
    text = (DOCS.parent / "README.md").read_text()
    assert text.splitlines()[3:5] == ["./dev demo      # sets up .venv on first use, then runs the paper's whole "
                                      "study: open gesture-study-demo/index.html",
                                      "./dev test      # sets up .venv on first use, then runs the whole test suite on every core"]
    assert 120 <= text.count("\n") <= 250
    assert all(f"docs/{page}" in text for page in ("experimenter.md", "analyst.md", "design.md", "model.md"))


def measure_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("measure", DOCS / "measure.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_measured_number_on_a_page_is_its_fragment_as_made():
    """A marked block shows its fragment exactly (edited by hand, or a fragment remade and not
    included, fails), every fragment is shown somewhere, and each names the command that made it."""
    measure = measure_module()
    shown = {}
    for page in measure.PAGES:
        for name, block in measure.blocks(page):
            fragment = measure.MEASURED / f"{name}.md"
            assert fragment.exists(), f"{page.name} shows {name}, which no fragment holds"
            assert block == fragment.read_text(), f"{page.name}'s {name} is not docs/measured/{name}.md as made"
            shown[name] = page
    made = {path.stem for path in measure.MEASURED.glob("*.md")}
    assert made == set(shown), f"fragments no page shows: {made - set(shown)}"
    assert made >= set(measure.MEASUREMENTS)
    for path in measure.MEASURED.glob("*.md"):
        assert path.read_text().startswith("*Made by `./dev run python docs/measure.py"), path.name
        name = path.stem
        assert name in measure.MEASUREMENTS or name in measure.BENCHMARKS, name


@pytest.mark.parametrize("name", ["evaluation", "table_1", "fine_tune_curve", "lifting", "design_rankings",
                                  "careless_rules"])
def test_the_deterministic_numbers_are_what_the_code_measures_today(name, fresh_cache):
    """Remeasured now (on the default corpus of a fresh cache, as a new machine has it): a change of
    the code that moves a figure fails here until the page is remade (`docs/measure.py`)."""
    from conftest import cache_at

    measure = measure_module()
    with cache_at(fresh_cache):
        assert_same_figures(measure.MEASUREMENTS[name](), (measure.MEASURED / f"{name}.md").read_text())


NUMBER = re.compile(r"-?\d+(?:,\d{3})*(?:\.\d+)?")


def assert_same_figures(made: str, stored: str) -> None:
    """The same text with the same figures, each within 1% or 1 in its last digit, where
    another CPU's arithmetic (AVX-512 or AVX2 sums in another order) moves a trained network's
    figures: the lifting network's depth errors differ in their fourth decimal between an Intel
    and an AMD machine. A change of the code that moves a figure more fails."""
    assert NUMBER.sub("#", made) == NUMBER.sub("#", stored)
    for a, b in zip(NUMBER.findall(made), NUMBER.findall(stored)):
        x, y = float(a.replace(",", "")), float(b.replace(",", ""))
        last_digit = 10.0 ** -len(b.split(".")[1]) if "." in b else 1.0
        assert abs(x - y) <= max(0.01 * abs(y), last_digit) + 1e-12, f"{a} where the page has {b}"
