"""Benchmark: the paper's 25 stimuli on the simulated NAO (5 sentences x 5 methods, the default
corpus, the study's default speech) built with --workers 1, --workers 2 and a local Dask cluster
of 2 workers (`--cluster local:2`) in one run, each into a fresh folder, with the corpus loaded
once and the speech cache warm for all three. Also the client's own share (every motion and
speech made, nothing encoded), from which the time on 16 workers is estimated: the client makes
the motions one after another while the workers encode, so a build takes about the longer of the
two, plus the last video's encode.

    ./dev run python bench/bench_cluster.py
"""

import tempfile
import time
from pathlib import Path

from model.corpus.source import CorpusSource
from study.stimuli import MethodCache, make_stimulus
from study.stimulus_set import build_stimuli, study_sentences
from study.study_file import default_study_text, load_study


def client_seconds(study, corpus) -> float:
    """Making every motion and speech of the set, as the client does, without encoding any."""
    methods = MethodCache(corpus, checkpoint=study.checkpoint)
    started = time.perf_counter()
    for sentence in study_sentences(study, corpus):
        for method in study.methods:
            make_stimulus(sentence.text, method, methods, sentence=sentence.id if sentence.test_clip else None,
                          seed=study.seed, tts=study.tts, voice=study.voice, pace=study.pace)
    return time.perf_counter() - started


def main():
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        (folder / "paper.toml").write_text(default_study_text().replace('renderer = "stick"', 'renderer = "nao"', 1))
        study = load_study(folder / "paper.toml")
        assert study.renderer == "nao"
        corpus = CorpusSource().load(progress=False)  # loaded once: the figures are the set's own making
        client = client_seconds(study, corpus)  # (and the speech cache made warm for every build)
        times, sets = {}, {}
        for how, options in (("--workers 1", {"workers": 1}), ("--workers 2", {"workers": 2}),
                             ("--cluster local:2", {"cluster": 2})):
            started = time.perf_counter()
            sets[how] = build_stimuli(study, folder / how.replace(" ", "_"), progress=False, log=lambda *a: None,
                                      corpus=corpus, **options)
            times[how] = time.perf_counter() - started
        manifest = sets["--workers 1"]
        same = all([e["sha256"] for e in m["stimuli"]] == [e["sha256"] for e in manifest["stimuli"]] for m in sets.values())
        videos, speech = len(manifest["stimuli"]), sum(e["duration"] for e in manifest["stimuli"])
        print(f"the paper's set on the simulated NAO: {videos} videos, {speech:.0f} s of speech")
        for how, seconds in times.items():
            print(f"{how}: {seconds:.1f} s ({times['--workers 1'] / seconds:.2f}x the speed of --workers 1)")
        print(f"every build's files byte for byte the same: {'yes' if same else 'NO'}")
        encode = times["--workers 1"] - client  # one worker: the encodes, one after another
        print(f"the client's share (motions and speech, no video): {client:.1f} s; "
              f"encoding: {encode:.1f} s, {encode / videos:.1f} s a video ({encode / speech:.2f} s per second of speech)")
        for workers in (16,):
            estimate = max(client, encode / workers) + encode / videos
            print(f"estimated on {workers} workers (cores): {estimate:.0f} s, the longer of the client's "
                  f"{client:.0f} s and {encode / workers:.0f} s of encodes a worker, plus the last video")


if __name__ == "__main__":
    main()
