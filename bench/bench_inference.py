"""Benchmark: latency of one whole `generate` call for a 25-word sentence on the CPU.

    ./dev run python bench/bench_inference.py [--checkpoint CKPT] [--repeats 50]

The paper reports 0.14 s for its 7 inferences. Printed: the median of many calls for the numpy
decoder (the default engine), the same generator with the eager torch decoder, and the
straightforward reference network (bench/reference_network.py) decoding the same 7 chunks step
by step. Target (issue: proposed model): at most 15 ms for the whole call.
"""

import argparse
import statistics
import time

import numpy as np
import torch

from model.generate import GestureGenerator
from model.types import Transcript
from reference_network import ReferenceSeq2Seq

SENTENCE = ("so today i want to show you how we can hold the whole world in our hands "
            "and never give up on the big ideas")


def median_ms(fn, repeats):
    for _ in range(3):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--repeats", type=int, default=50)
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

    numpy_ms = median_ms(lambda: fast.generate(transcript, duration), args.repeats)
    torch_ms = median_ms(lambda: eager.generate(transcript, duration), args.repeats)
    reference_ms = median_ms(reference_call, max(5, args.repeats // 5))
    print(f"25 words, 12.5 s, 7 chunks, {args.threads} torch threads; numpy vs torch engine max diff {diff:.1e}")
    print(f"generate, numpy decoder (default): {numpy_ms:7.2f} ms")
    print(f"generate, eager torch decoder:     {torch_ms:7.2f} ms")
    print(f"reference network, 7 chunks:       {reference_ms:7.2f} ms  ({reference_ms / numpy_ms:.1f}x the numpy path)")
    print(f"paper: 140 ms; target: at most 15 ms -> {'met' if numpy_ms <= 15 else 'NOT met'}")


if __name__ == "__main__":
    main()
