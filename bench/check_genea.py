"""Check the evaluation's numerical measures against GENEA's own code on the same arrays.

    GENEA_EVALUATIONS=PATH ./dev run python bench/check_genea.py   # PATH: a checkout of genea_numerical_evaluations

GENEA's scripts read folders of .npy files at 30 fps; their functions are called here directly on
the default corpus's test clips (ground truth and the shipped checkpoint's motion, 12 fps, 2D):
each joint's mean acceleration and jerk (their figures rescaled from their fixed 30 fps), the
joints' speeds, the Hellinger distance of the pooled speed histograms, the Fréchet distance (their
pytorch-fid routine, on the step windows), and the canonical correlation of the generated and true
frames. Printed: the largest relative difference of each.
Nothing of GENEA's is kept in this repository; the checkout is only imported from.
"""

import sys
from pathlib import Path

import numpy as np


def main(genea: Path) -> None:
    sys.path[:0] = [str(genea), str(genea / "FGD")]
    import calc_histogram
    import calk_jerk_or_acceleration as theirs
    from cca import calculate_CCA_score
    from embedding_space_evaluator import EmbeddingSpaceEvaluator
    from hellinger_distance import hellinger as their_hellinger

    from baselines.evaluation import as_evaluated
    from baselines.registry import get_method
    from model.corpus.source import CorpusSource
    from model.evaluation.numerical import (SPEED_BIN, SPEED_TOP, _norms, canonical_correlation, clip_statistics,
                                            frechet_distance, hellinger, histogram, step_windows)

    corpus = CorpusSource().load(progress=False, splits=("train", "test"))
    clips = corpus.split("test")
    fps, to_ours = corpus.fps, corpus.fps / 30  # their figures assume 30 fps
    generate = as_evaluated(get_method("proposed", corpus=corpus))
    rng = np.random.default_rng(0)
    proposed = [np.asarray(generate(c, rng)) for c in clips]
    truth = [c.motion.poses for c in clips]

    worst = {"acceleration": 0.0, "jerk": 0.0, "speed": 0.0}
    for poses in truth + proposed:
        flat = poses.reshape(len(poses), -1)
        for name, order, theirs_of in (("acceleration", 2, theirs.compute_acceleration), ("jerk", 3, theirs.compute_jerks)):
            ours = _norms(poses, order, fps).mean(axis=0)
            moving = ours > 0  # the neck is fixed: 0 in both
            ratio = theirs_of(flat, dim=2)[moving] * to_ours ** order / ours[moving]
            worst[name] = max(worst[name], float(np.max(np.abs(ratio - 1))))
        speeds = calc_histogram.compute_velocity(flat, dim=2) * to_ours
        worst["speed"] = max(worst["speed"], float(np.max(np.abs(speeds - _norms(poses, 1, fps)))))
    print(f"each joint's mean acceleration, per clip: largest relative difference {worst['acceleration']:.1e}")
    print(f"each joint's mean jerk, per clip: largest relative difference {worst['jerk']:.1e}")
    print(f"the joints' speeds, per frame: largest absolute difference {worst['speed']:.1e} shoulder widths / s")

    counts = [sum(histogram(_norms(p, 1, fps), SPEED_BIN, SPEED_TOP) for p in group) for group in (truth, proposed)]
    print(f"Hellinger distance of the pooled speed histograms: ours {hellinger(*counts):.12f}, "
          f"GENEA's {their_hellinger(*counts):.12f}")

    ours_windows = [np.concatenate([step_windows(p, fps) for p in group]) for group in (proposed, truth)]
    a, b = ours_windows
    theirs_fd = EmbeddingSpaceEvaluator.calculate_frechet_distance(a.mean(0), np.cov(a, rowvar=False), b.mean(0),
                                                                   np.cov(b, rowvar=False))
    print(f"Fréchet distance of the step windows (pytorch-fid's code, as GENEA's raw FGD computes it): ours "
          f"{frechet_distance(a, b):.9f}, GENEA's {theirs_fd:.9f}")

    generated = np.concatenate([p[:min(len(p), len(t))].reshape(-1, 16) for p, t in zip(proposed, truth)])
    true = np.concatenate([t[:min(len(p), len(t))].reshape(-1, 16) for p, t in zip(proposed, truth)])
    ours = canonical_correlation(clip_statistics(proposed, fps, truth).paired, np.ones(len(clips)), 16)
    print(f"canonical correlation, all frames: ours {ours:.6f}, GENEA's (sklearn CCA, in-sample) "
          f"{calculate_CCA_score(generated, true):.6f}")


if __name__ == "__main__":
    import os

    checkout = Path(os.environ.get("GENEA_EVALUATIONS", ""))
    if not (checkout / "cca.py").is_file():
        sys.exit("set GENEA_EVALUATIONS to a checkout of genea_numerical_evaluations (its cca.py was not found there)")
    main(checkout)
