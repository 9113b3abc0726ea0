"""Benchmark: latency of one whole `generate` call for a 25-word sentence on the CPU.

    ./dev run python bench/bench_inference.py [--checkpoint CKPT] [--rounds 20]

The paper reports 0.14 s for its 7 inferences. Printed: the median of many calls for the fast
path (the default engine: model/seq2seq/fast_encoder.py and the lock-step fast_decoder.py), the
same generator running the eager torch network, and the straightforward reference network
(model/seq2seq/reference_network.py) decoding the same 7 chunks step by step. The three are timed in
turns, round after round, so that a slow spell of this shared machine falls on all of them.
Target (issue: proposed model): at most 15 ms for the whole call.
"""

import argparse
import statistics
import time

import numpy as np
import torch

from model.seq2seq.generate import GestureGenerator
from core.types import Transcript
from model.seq2seq.reference_network import ReferenceSeq2Seq

SENTENCE = ("so today i want to show you how we can hold the whole world in our hands "
            "and never give up on the big ideas")


def median_ms(fns, rounds, calls_per_round=10):
    """Median wall time of each function, timed in turns: `rounds` rounds of a few calls each,
    after one untimed call that brings the function's weights back into the caches."""
    times = [[] for _ in fns]
    for _ in range(rounds):
        for fn, record in zip(fns, times):
            fn()
            for _ in range(calls_per_round):
                start = time.perf_counter()
                fn()
                record.append(time.perf_counter() - start)
    return [1000 * statistics.median(t) for t in times]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    transcript = Transcript.from_text(SENTENCE)
    assert len(transcript) == 25
    duration = 12.5  # 150 frames at 12 fps: 7 chunks of n + m = 30 frames, as in the paper
    fast = GestureGenerator(args.checkpoint)
    eager = GestureGenerator(args.checkpoint, engine="torch")
    detail = fast.generate_detailed(transcript, duration)
    assert len(detail.chunks) == 7
    diff = np.abs(detail.motion.poses - eager.generate(transcript, duration).poses).max()

    reference = ReferenceSeq2Seq(fast.model).eval()
    ids, lengths = fast.vocabulary.batch([c.words for c in detail.chunks])
    ids, lengths = torch.from_numpy(ids), torch.from_numpy(lengths)

    def reference_call():
        seed = torch.zeros(1, 30, fast.config.pose_dim)
        with torch.no_grad():
            for k in range(7):
                out, _ = reference(ids[k : k + 1, : lengths[k]], lengths[k : k + 1], seed)
                seed = torch.zeros(1, 30, fast.config.pose_dim)
                seed[:, :10] = out[:, -10:]

    fast_ms, torch_ms, reference_ms = median_ms(
        [lambda: fast.generate(transcript, duration), lambda: eager.generate(transcript, duration), reference_call],
        args.rounds)

    print(f"25 words, 12.5 s, 7 chunks, {args.threads} torch threads; fast vs torch engine max diff {diff:.1e}")
    print(f"generate, fast path (default):    {fast_ms:7.2f} ms")
    print(f"generate, eager torch network:    {torch_ms:7.2f} ms  ({torch_ms / fast_ms:.1f}x the fast path)")
    print(f"reference network, 7 chunks:      {reference_ms:7.2f} ms  ({reference_ms / fast_ms:.1f}x the fast path)")
    print(f"paper: 140 ms; target: at most 15 ms -> {'met' if fast_ms <= 15 else 'NOT met'}")
    for words in (100, 1000):  # time grows linearly with the text (2.5 words a second)
        long = Transcript.from_text(" ".join((SENTENCE.split() * 40)[:words]))
        (long_ms,) = median_ms([lambda: fast.generate(long, words / 2.5)], rounds=3, calls_per_round=3)
        print(f"{words:5d} words: {long_ms:7.1f} ms, {long_ms / words:.3f} ms a word")


if __name__ == "__main__":
    main()
