"""The objective evaluation of every method on the test split (`gesture-study evaluate`).

The methods come from the registry; ground truth is the reference row. The metrics and the
harness are `model.evaluation`'s; this module only wires the five methods into it.
"""

from __future__ import annotations

from pathlib import Path

from baselines.registry import GENERATIVE_METHODS, get_method
from core.errors import UserError


def evaluate_methods(source=None, checkpoint: str | Path | None = None, methods=GENERATIVE_METHODS,
                     seed: int = 0, max_clips: int | None = None, progress: bool = True, corpus=None,
                     also: dict[str, str | Path] | None = None, split: str = "test", features="default",
                     bootstrap: int = 2000, reference: str = "proposed"):
    """Every method (the proposed one from `checkpoint`, default the shipped one) against ground
    truth on the test split of a corpus: `source`, a `model.corpus.source.CorpusSource` or a path
    (None: the default synthetic corpus); `corpus`: that corpus, when it is already loaded;
    `also`: more checkpoints of the proposed model, by row name, in the same table (the same
    feature model and classifier judge them all); `split`: "test", or "val" to choose among
    checkpoints without looking at the test; `features`: FGD's feature model (default, refit or a
    file); `bootstrap` clip resamples for the intervals and each method's paired difference from
    `reference` (0: none). Returns a
    `model.evaluation.harness.EvaluationResult`."""
    from model.corpus.source import CorpusSource
    from model.evaluation.harness import evaluate_generators

    source = CorpusSource.of(source)
    location = source.location(progress)
    corpus = corpus if corpus is not None else source.load(progress)
    built = {name: get_method(name, checkpoint=checkpoint, corpus=corpus) for name in methods}
    for name, path in (also or {}).items():
        if name in built or name == "ground_truth":
            raise UserError(f"{{param}} {name}=...: that row name is taken; name the checkpoint's row otherwise",
                            param="also")
        built[name] = get_method("proposed", checkpoint=path)
    result = evaluate_generators(location, {name: as_evaluated(m) for name, m in built.items()}, seed=seed,
                                 max_clips=max_clips, progress=progress, corpus=corpus, split=split,
                                 features=features, bootstrap=bootstrap, reference=reference)
    if "proposed" in built:
        result.settings["checkpoint"] = built["proposed"].generator.path.name
    if also:
        result.settings["also"] = {name: Path(path).name for name, path in also.items()}
    return result


def as_evaluated(method):
    """A registry method as the evaluation calls it: (clip, rng) -> poses for the clip's words and length."""
    return lambda clip, rng: method.generate(clip.transcript, clip.motion.duration, rng).poses
