"""Benchmark: training throughput, ours against the straightforward reference, same process.

    ./dev run python bench/bench_training.py [--device cpu|cuda] [--steps 20]

Both networks hold the same weights and get the same batch (64 windows of the default corpus).
Printed: the largest output difference (eval mode), the arithmetic of one training step (forward
and backward, counted by torch.utils.flop_counter), median time per training step (forward, loss,
backward, clipping, Adam), samples/s, and the ratio. Target (issue: proposed model): ours at least
2x faster per training step. The FLOP ratio bounds what any implementation of the same arithmetic
can reach: only by doing the same work faster per FLOP could ours beat it.
"""

import argparse
import statistics
import time

import torch
from torch.utils.flop_counter import FlopCounterMode

from model.seq2seq.network import NetworkConfig, Seq2SeqGesture, gesture_loss
from model.synthetic.corpus import default_corpus
from model.seq2seq.train import TrainConfig
from model.seq2seq.training_data import prepare
from model.corpus.ted import load_corpus
from model.seq2seq.reference_network import ReferenceSeq2Seq


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--batch-size", type=int, default=64)
    args = parser.parse_args()
    device = torch.device(args.device)
    config = TrainConfig(batch_size=args.batch_size)
    prepared = prepare(load_corpus(default_corpus()), config)
    vocabulary, embeddings, data = prepared.vocabulary, prepared.embeddings, prepared.train
    torch.manual_seed(0)
    ours = Seq2SeqGesture(NetworkConfig(vocab_size=len(vocabulary), embed_dim=embeddings.shape[1]), embeddings).to(device)
    reference = ReferenceSeq2Seq(ours.cpu()).to(device)
    ours.to(device)
    words, lengths, poses = data.take(torch.arange(args.batch_size), device)

    ours.eval(), reference.eval()
    with torch.no_grad():
        a, wa = ours(words, lengths, poses)
        b, wb = reference(words, lengths, poses)
    diff = max((a - b).abs().max().item(), (wa - wb).abs().max().item())
    ours.train(), reference.train()

    def stepper(model):
        optimizer = torch.optim.Adam(model.parameters(), lr=1e-4)

        def step():
            predicted, _ = model(words, lengths, poses)
            loss, _ = gesture_loss(predicted[:, 10:], poses[:, 10:])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_value_(model.parameters(), 5.0)
            optimizer.step()
            if device.type == "cuda":
                torch.cuda.synchronize()
        return step

    def training_flops(model):
        with FlopCounterMode(display=False) as counter:
            predicted, _ = model(words, lengths, poses)
            gesture_loss(predicted[:, 10:], poses[:, 10:])[0].backward()
        model.zero_grad(set_to_none=True)
        return counter.get_total_flops()

    flops = {"ours": training_flops(ours), "reference": training_flops(reference)}
    steps = {"ours": stepper(ours), "reference": stepper(reference)}
    times = {name: [] for name in steps}
    for _ in range(3):
        for step in steps.values():
            step()
    for _ in range(args.steps):  # interleaved, so both see the same machine load
        for name, step in steps.items():
            start = time.perf_counter()
            step()
            times[name].append(time.perf_counter() - start)
    median = {name: statistics.median(t) for name, t in times.items()}
    print(f"device {device}, batch {args.batch_size}, {torch.get_num_threads()} threads; max output difference {diff:.1e}")
    for name, t in median.items():
        print(f"{name:10s} {1000 * t:7.1f} ms/step  {args.batch_size / t:7.0f} samples/s  "
              f"{flops[name] / 1e9:5.1f} GFLOP/step  {flops[name] / t / 1e9:5.1f} GFLOP/s")
    print(f"the reference does {flops['reference'] / flops['ours']:.2f}x our arithmetic: the most any "
          "implementation of ours could gain at the same speed per FLOP")
    ratio = median["reference"] / median["ours"]
    print(f"ours is {ratio:.2f}x faster per training step; target at least 2x -> {'met' if ratio >= 2 else 'NOT met'}")


if __name__ == "__main__":
    main()
