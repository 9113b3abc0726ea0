"""Benchmark: make the default synthetic corpus (8 h) and load it; prints the figures.

    ./dev run python bench/bench_corpus.py [--hours 2]

Target (issue: foundation): `corpus make` at the default size in under 60 s on a 2-core machine.
"""

import argparse
import tempfile
import time
from pathlib import Path

from model.corpus.stats import corpus_stats
from model.synthetic.corpus import SyntheticConfig, make_corpus
from model.corpus.ted import load_corpus


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--hours", type=float, default=8.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "corpus"
        t0 = time.perf_counter()
        make_corpus(out, SyntheticConfig(hours=args.hours, seed=args.seed), progress=False)
        made = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in out.iterdir()) / 2**20
        t0 = time.perf_counter()
        corpus = load_corpus(out)
        loaded = time.perf_counter() - t0
        t0 = time.perf_counter()
        stats = corpus_stats(corpus)
        counted = time.perf_counter() - t0
    print(f"corpus make  {args.hours:g} h of shots: {made:6.2f} s  ({args.hours * 3600 / made:,.0f} s of video per s; {size:.1f} MiB on disk)")
    print(f"load+filter  {stats.shots_all} shots -> {stats.shots_kept} kept: {loaded:6.2f} s")
    print(f"Table I + {stats.samples:,} training windows: {counted:6.2f} s")
    print(f"target: corpus make under 60 s -> {'met' if made < 60 else 'NOT met'}")


if __name__ == "__main__":
    main()
