"""`gesture-study evaluate`: the objective evaluation of the proposed model on the test split.

The methods come from the registry (baselines/); ground truth is the reference row.
"""

from __future__ import annotations

from pathlib import Path


def evaluate_checkpoint(checkpoint: Path | None, corpus_dir: Path, seed: int = 0, max_clips: int | None = None,
                        progress: bool = True, corpus=None):
    """Every method on the test split of the corpus
    at `corpus_dir` (`corpus`: that corpus, when it is already loaded)."""
    from baselines import get_method
    from model.evaluate import evaluate_methods
    from model.ted import load_corpus

    corpus = corpus if corpus is not None else load_corpus(corpus_dir)
    methods = {name: get_method(name, checkpoint=checkpoint, corpus=corpus)
               for name in ("proposed", "nearest_neighbour", "random", "manual")}
    result = evaluate_methods(corpus_dir, {name: as_evaluated(m) for name, m in methods.items()}, seed=seed,
                              max_clips=max_clips, progress=progress, corpus=corpus)
    result.settings["checkpoint"] = methods["proposed"].generator.path.name
    return result


def as_evaluated(method):
    """A registry method as the evaluation calls it: (clip, rng) -> poses for the clip's words and length."""
    return lambda clip, rng: method.generate(clip.transcript, clip.motion.duration, rng).poses
