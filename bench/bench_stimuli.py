"""Benchmark: the paper's stimulus set (5 sentences x 5 methods, the default corpus) built with
--workers 1 and --workers 2 in one run, each into a fresh folder, the corpus loaded once and the
speech cache warm for both (a first build of the set also loads the corpus, about 8 s).

    ./dev run python bench/bench_stimuli.py
"""

import tempfile
import time
from pathlib import Path

from model.corpus.source import CorpusSource
from study.stimulus_set import build_stimuli
from study.study_file import default_study_text, load_study


def main():
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        (folder / "paper.toml").write_text(default_study_text())
        study = load_study(folder / "paper.toml")
        corpus = CorpusSource().load(progress=False)  # loaded once: the figures are the set's own making
        build_stimuli(study, folder / "warm", workers=1, progress=False, log=lambda *a: None, corpus=corpus)
        times = {}
        for round_ in range(2):  # interleaved: a busy spell of this shared machine falls on both
            for workers in (1, 2):
                started = time.perf_counter()
                manifest = build_stimuli(study, folder / f"set{workers}-{round_}", workers=workers, progress=False,
                                         log=lambda *a: None, corpus=corpus)
                times.setdefault(workers, []).append(time.perf_counter() - started)
        seconds = sum(e["duration"] for e in manifest["stimuli"])
        print(f"the paper's set: {len(manifest['stimuli'])} videos, {seconds:.0f} s of speech")
        for workers, runs in times.items():
            print(f"--workers {workers}: {min(runs):.1f} s (best of {len(runs)}; runs {', '.join(f'{r:.1f}' for r in runs)})")
        print(f"--workers 2 takes {min(times[2]) / min(times[1]):.2f}x the time of --workers 1")


if __name__ == "__main__":
    main()
