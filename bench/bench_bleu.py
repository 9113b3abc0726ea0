"""Benchmark: nearest-neighbour search by sentence BLEU, the n-gram index against brute force.

    ./dev run python bench/bench_bleu.py [--queries 200] [--large 1000000]

1. The default corpus's training windows: for random queries (word runs from test clips), the
   index and brute force with sacrebleu's sentence_bleu over every training text must give the
   same top-1 (first of equals); time per query for both and the ratio (target: >= 100x).
2. A synthetic set of `--large` chunks from the corpus grammar: build time and time per query
   (target: under 50 ms).
"""

import argparse
import statistics
import time

import numpy as np
from sacrebleu import sentence_bleu

from baselines.bleu import BleuIndex
from model.synthetic.corpus import default_corpus
from model.synthetic.text import Lexicon, SentenceMaker
from model.corpus.ted import load_corpus
from model.corpus.windows import make_samples


def brute_force(query, texts):
    hypothesis = " ".join(query).lower()
    scores = [sentence_bleu(hypothesis, [" ".join(t).lower()]).score for t in texts]
    return int(np.argmax(scores))  # the first of equals, as the index


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--queries", type=int, default=200)
    parser.add_argument("--brute-queries", type=int, default=20, help="queries timed by brute force (slow)")
    parser.add_argument("--large", type=int, default=1_000_000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    corpus = load_corpus(default_corpus())
    texts = make_samples(corpus.split("train")).words
    test_words = [c.transcript.tokens() for c in corpus.split("test")]
    queries = []
    for _ in range(args.queries):
        words = test_words[rng.integers(len(test_words))]
        start = rng.integers(max(1, len(words) - 8))
        queries.append(words[start : start + rng.integers(3, 9)])

    started = time.perf_counter()
    index = BleuIndex(texts)
    build = time.perf_counter() - started
    index_times, agree = [], 0
    brute_times = []
    for i, query in enumerate(queries):
        t = time.perf_counter()
        best, _ = index.best(query)
        index_times.append(time.perf_counter() - t)
        t = time.perf_counter()
        reference = brute_force(query, texts)
        if i < args.brute_queries:
            brute_times.append(time.perf_counter() - t)
        agree += best == reference
    index_ms, brute_ms = 1000 * statistics.median(index_times), 1000 * statistics.median(brute_times)
    print(f"default corpus: {len(texts):,} training windows; index built in {build:.2f} s")
    print(f"top-1 identical to brute-force sacrebleu on {agree} of {len(queries)} queries")
    print(f"per query: index {index_ms:.2f} ms, brute force {brute_ms:.0f} ms -> {brute_ms / index_ms:.0f}x "
          f"(target >= 100x: {'met' if brute_ms / index_ms >= 100 and agree == len(queries) else 'NOT met'})")

    maker = SentenceMaker(Lexicon.load())
    started = time.perf_counter()
    large = [maker.sentence(rng)[: rng.integers(3, 10)] for _ in range(args.large)]
    made = time.perf_counter() - started
    started = time.perf_counter()
    big = BleuIndex(large)
    build = time.perf_counter() - started
    times = []
    for query in queries[:50]:
        t = time.perf_counter()
        big.best(query)
        times.append(time.perf_counter() - t)
    large_ms = 1000 * statistics.median(times)
    print(f"{args.large:,} synthetic chunks (made in {made:.1f} s): index built in {build:.1f} s; "
          f"{large_ms:.1f} ms per query (target < 50 ms: {'met' if large_ms < 50 else 'NOT met'})")


if __name__ == "__main__":
    main()
