"""Benchmark: ingesting 10,000 simulated assignments (the paper's design: 10 videos x 13 items
each, 1.3 million tidy rows) into an empty folder, then the same file again (nothing new: the
idempotent path), then a second file of 1,000 new assignments added to the 10,000. Target: the
first ingest in under 10 s on one of these 2-core machines.

    ./dev run python bench/bench_ingest.py [--assignments N]
"""

import argparse
import tempfile
import time
from pathlib import Path

from analysis.simulate import SimulationConfig
from study.batch import plan_batch
from study.ingest import ingest
from study.simulate_workers import simulate_results
from study.study_file import default_study_text, load_study


def fake_manifest(study):
    """The plan needs only the stimulus set's manifest (no videos are read)."""
    import hashlib

    texts = ["we can hold the whole world in our hands", "never give up on big ideas today",
             "so today i want to show you something", "people would reach every bridge", "she said no and left fast"]
    sentences = [{"id": f"talk{i}:0", "text": text} for i, text in enumerate(texts)]
    stimuli = [{"sentence_id": s["id"], "method": m, "renderer": study.renderer, "video": f"{s['id']}_{m}.mp4",
                "duration": 8.0, "sha256": hashlib.sha256(f"{s['id']}{m}".encode()).hexdigest()}
               for s in sentences for m in study.methods]
    return {"study_sha256": hashlib.sha256(study.text.encode()).hexdigest(), "complete": True, "sentences": sentences,
            "stimuli": stimuli}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--assignments", type=int, default=10_000)
    n = parser.parse_args().assignments
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        (folder / "paper.toml").write_text(default_study_text())
        study = load_study(folder / "paper.toml")
        plan = plan_batch(study, fake_manifest(study), n + 1000, "https://example.org/v", batch_id="bench")
        batch = folder / "batch"
        batch.mkdir()
        (batch / "batch.json").write_text(plan.to_json())
        simulate_results(plan, n + 1000, folder / "all.csv", SimulationConfig(), inattentive=0.2, seed=1)
        lines = (folder / "all.csv").read_text().splitlines(keepends=True)
        (folder / "first.csv").write_text("".join(lines[:n + 1]))
        (folder / "more.csv").write_text(lines[0] + "".join(lines[n + 1:]))
        size = (folder / "first.csv").stat().st_size / 1e6
        for label, files in ((f"{n:,} assignments into an empty folder", ["first.csv"]),
                             ("the same file again (nothing new)", ["first.csv"]),
                             ("1,000 new assignments added to them", ["more.csv"])):
            started = time.perf_counter()
            done = ingest([folder / f for f in files], batch, folder / "out")
            seconds = time.perf_counter() - started
            print(f"{label}: {seconds:.2f} s ({len(done.added):,} added, {len(done.already):,} already there, "
                  f"{len(done.problems)} problems)")
        rows = sum(1 for _ in open(folder / "out" / "responses.csv")) - 1
        print(f"results file {size:.0f} MB; responses.csv {rows:,} rows")


if __name__ == "__main__":
    main()
