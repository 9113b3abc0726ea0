"""Benchmark: `gesture-study demo` on a fresh machine and again (every step reused).
    ./dev run python bench/bench_demo.py [--full]
Each run goes into a new output folder with a new, empty cache folder, as on a fresh machine (the
corpus and the speech are generated), then the same command again (the corpus, evaluation,
stimuli, batch and crowd reused). Printed: the wall time of both runs and of each stage.
Targets (issue: the demo): --quick under 2 minutes, the full demo under 10 minutes, on one of
these 2-core machines.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed_demo(out: Path, cache: Path, quick: bool) -> tuple[float, dict]:
    command = [str(Path(sys.executable).parent / "gesture-study"), "demo", "--out", str(out)] + (["--quick"] if quick else [])
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env={**os.environ, "GESTURE_STUDY_CACHE": str(cache)})
    return time.perf_counter() - start, json.loads((out / "summary.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="the full demo (default: --quick)")
    args = parser.parse_args()
    quick = not args.full
    with tempfile.TemporaryDirectory() as tmp:
        out, cache = Path(tmp) / "demo", Path(tmp) / "cache"
        first, summary = timed_demo(out, cache, quick)
        again, summary_again = timed_demo(out, cache, quick)
    name = "demo --quick" if quick else "demo"
    print(f"{name}, fresh cache: {first:.1f} s (target {'120' if quick else '600'} s)")
    for stage in summary["stages"]:
        print(f"   {stage['seconds']:6.1f} s  {stage['stage']}")
    reused = [s["stage"].split(":")[0] for s in summary_again["stages"] if s["reused"]]
    print(f"{name}, again: {again:.1f} s (reused: {', '.join(reused)})")


if __name__ == "__main__":
    main()
