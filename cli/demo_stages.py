"""What both demos (`cli.demo`, the paper's; `cli.demo_design`, a side-by-side design's) share:
their numbered stages, the output folder they own, the corpus, the study file's lines they set,
and what tells a rerun it may reuse the batch and the stimuli."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import time
from contextlib import contextmanager
from pathlib import Path

from core.errors import UserError
from core.paths import check_output_folder

BASE_URL = "https://example.org/gesture-study-demo"  # a placeholder: the demo's batch is piloted, not published
MARK = ".gesture-study-demo"  # says OUT is a demo's folder, whose outputs a rerun may replace
SIMULATED = "SIMULATED participants: no person rated these videos"


class Stages:
    """Numbered stage headers, their times and whether each made or reused its outputs."""

    def __init__(self, total: int):
        self.total, self.done = total, []

    @contextmanager
    def __call__(self, title: str):
        print(f"{len(self.done) + 1}/{self.total}. {title}", flush=True)
        record = {"stage": title, "reused": False}
        start = time.perf_counter()
        yield record
        record["seconds"] = round(time.perf_counter() - start, 1)
        self.done.append(record)

    @staticmethod
    def note(text: str) -> None:
        print("   " + str(text).replace("\n", "\n   "), flush=True)


def check_out(out: Path) -> None:
    check_output_folder(out, "--out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"{out}: cannot create the output folder ({err.strerror}); choose another --out") from err
    if not (out / MARK).exists():
        if any(out.iterdir()):
            raise UserError(f"{out} is not empty and not a demo's folder; choose another --out (a new or empty folder)")
        (out / MARK).write_text("made by gesture-study demo: a rerun reuses and replaces what is here\n")


def demo_corpus(out: Path, config) -> tuple[Path, bool]:
    """The default corpus from the cache; another size or seed in OUT/corpus (the study file's
    paths stay inside its folder)."""
    from model.synthetic.corpus import SyntheticConfig, default_corpus, default_corpus_path, make_corpus

    if config == SyntheticConfig():
        cached = (default_corpus_path(config) / "synthetic.json").exists()
        return default_corpus(config), cached
    path = out / "corpus"
    if (path / "synthetic.json").exists():
        made_with = json.loads((path / "synthetic.json").read_text()).get("config", {})
        if made_with.get("hours") != config.hours or made_with.get("seed") != config.seed:
            raise UserError(f"{path} holds a corpus of other --hours or --seed; choose another --out")
        return path, True
    return make_corpus(path, config), False


def set_line(text: str, key: str, line: str) -> str:
    """The study file's text with the line of `key` replaced."""
    new, n = re.subn(rf"^{key} = .*$", line.replace("\\", r"\\"), text, count=1, flags=re.M)
    assert n == 1, f"the shipped study file has no {key} line"
    return new


def batch_reusable(batch: Path, study, manifest: dict, participants: int) -> bool:
    """Whether OUT/batch was built from this study file, these stimuli and these settings."""
    from study.batch import opaque_name
    from study.plan import load_plan

    try:
        plan = load_plan(batch)
    except UserError:
        return False
    return (plan.study_sha256 == hashlib.sha256(study.text.encode()).hexdigest()
            and len(plan.slots) == participants and plan.base_url == BASE_URL
            and set(plan.videos) == {opaque_name(e) for e in manifest["stimuli"]})


def clear_downstream(out: Path, keep_batch: bool = False) -> None:
    """A new batch (or new answers to it): the old simulated results, responses, top-ups and
    analysis go (the demo's own outputs: `check_out` made sure OUT is a demo's folder)."""
    for path in [*([] if keep_batch else [out / "batch"]), out / "responses", out / "analysis", *out.glob("topup*"),
                 *out.glob("results_*.csv")]:
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()


def stimulus_files(folder: Path) -> list:
    """The stimulus set's finished files (name, sha256), as its manifest lists them."""
    from study.stimulus_set import read_manifest

    return [(e["video"], e["sha256"]) for e in read_manifest(folder)["stimuli"]] if folder.is_dir() else []


def exclusions_of(participants) -> tuple[str, dict[str, int]]:
    """The participants table's exclusions as the demos say them: "excluded for: RULE (N), ..."
    (`analysis.reporting.exclusion_counts`: by rule, with the range of its figures), and the
    counts for the summary."""
    from analysis.reporting import exclusion_counts

    counts = exclusion_counts(participants.loc[participants["excluded"], "reason"])
    said = ", ".join(f"{rule} ({n})" for rule, n in counts.items()) or "nothing"
    return f"excluded for: {said}", {str(rule): int(n) for rule, n in counts.items()}
