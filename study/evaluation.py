"""`gesture-study evaluate`: the objective evaluation of the proposed model on the test split.

The comparison methods join this table when the method registry (baselines/) lands; until then
the semantic check's reference is a random stretch of training motion.
"""

from __future__ import annotations

from pathlib import Path


def evaluate_checkpoint(checkpoint: Path | None, corpus_dir: Path, seed: int = 0, max_clips: int | None = None,
                        progress: bool = True, corpus=None):
    """The proposed model (and, for now, random training motion) on the test split of the corpus
    at `corpus_dir` (`corpus`: that corpus, when it is already loaded)."""
    from model.evaluate import evaluate_methods, random_segments
    from model.generate import GestureGenerator
    from model.ted import load_corpus

    generator = GestureGenerator(checkpoint)
    corpus = corpus if corpus is not None else load_corpus(corpus_dir)
    methods = {
        "proposed": lambda clip, rng: generator.generate(clip.transcript, clip.motion.duration).poses,
        "random": random_segments(corpus.split("train")),
    }
    result = evaluate_methods(corpus_dir, methods, seed=seed, max_clips=max_clips, progress=progress, corpus=corpus)
    result.settings["checkpoint"] = generator.path.name
    return result
