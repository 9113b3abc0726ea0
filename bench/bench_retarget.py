"""Benchmark: how faithfully NAO plays each method's motion (the retargeting, not the render).

Per method, on the first test sentences of the default corpus (each at its own duration, its
poses at 12 fps as the robot videos retarget them), for each way of retargeting: the share of
poses with an arm joint at its limit (and the share where the human pose is out of NAO's reach,
so a limit must bind), the elbow and wrist distance from where the human arm points (its
directions times NAO's links), the poses with some part of an arm inside the torso or head, the
fastest joint speed asked for, and the time a pose takes.

    ./dev run python bench/bench_retarget.py [--sentences N] [--how direction ik]
"""

import argparse
import time


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sentences", type=int, default=10)
    parser.add_argument("--how", nargs="+", default=["direction", "ik"], choices=("ik", "direction"))
    args = parser.parse_args()
    for how in args.how:
        print(f"--retarget {how}:")
        measure(how, args.sentences)


def measure(how: str, n_sentences: int) -> None:

    from model.corpus.ted import sentence_id
    from core.types import Transcript
    from model.corpus.source import CorpusSource
    from robot_sim.lifting import lift
    from robot_sim import ik, nao
    from study.stimuli import METHODS, MethodCache, sentence_rng

    source = CorpusSource()
    corpus = source.load()
    clips = corpus.split("test")[:n_sentences]
    methods = MethodCache(corpus, source=source)
    rows = {}
    for clip in clips:
        text = clip.transcript.text
        duration = clip.motion.duration
        for name in METHODS:
            method = methods.get(name, sentence_id(clip))
            motion = method.generate(Transcript.from_text(text), duration, sentence_rng(0, text))
            poses = motion.time_stretch(duration).poses  # at the motion's 12 fps, as the robot videos retarget
            poses3d = lift(poses) if poses.shape[2] == 2 else poses
            started = time.perf_counter()
            result = nao.retarget(poses3d, how=how, fps=12)
            seconds = time.perf_counter() - started
            quality = ik.quality(poses3d, result, fps=12)
            rows.setdefault(name, []).append((quality, seconds, len(poses3d)))
    for name, found in rows.items():
        frames = sum(n for _, _, n in found)
        merged = {k: sum(q[k] * n for q, _, n in found) / frames for k in found[0][0]
                  if k not in ("speed", "joints_at_limit", "deepest")}
        deepest = max(q["deepest"] for q, _, _ in found)
        joints = {j: sum(q["joints_at_limit"][j] * n for q, _, n in found) / frames for j in found[0][0]["joints_at_limit"]}
        worst = max(joints, key=joints.get)
        speed = max(q["speed"] for q, _, _ in found)
        seconds = sum(s for _, s, _ in found)
        print(f"  {name:18s} at a limit {merged['at_limit']:.1%} (out of reach {merged['out_of_reach']:.1%}); "
              f"within reach {merged['at_limit_within_reach']:.1%}; most {worst} {joints[worst]:.1%}; "
              f"elbow {100 * merged['elbow_error']:.1f} cm, wrist {100 * merged['wrist_error']:.1f} cm; "
              f"inside the body {merged['inside']:.1%} (deepest {1000 * deepest:.0f} mm); fastest {speed:.1f} rad/s; "
              f"{1000 * seconds / frames:.2f} ms a pose")


if __name__ == "__main__":
    main()
