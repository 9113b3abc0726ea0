"""The objective evaluation of every method on the test split (`gesture-study evaluate`).

The methods come from the registry; ground truth is the reference row. The metrics and the
harness are `model.evaluation`'s; this module only wires the five methods into it.
"""

from __future__ import annotations

from pathlib import Path

from model.corpus.ted import sentence_id
from baselines.registry import GENERATIVE_METHODS, get_method
from core.errors import UserError


def evaluate_methods(source=None, checkpoint: str | Path | None = None, methods=GENERATIVE_METHODS,
                     seed: int = 0, max_clips: int | None = None, progress: bool = True, corpus=None,
                     also: dict[str, str | Path] | None = None, split: str = "test", features="default",
                     bootstrap: int = 2000, reference: str = "proposed"):
    """Every method (the proposed one from `checkpoint`, default the shipped one) against ground
    truth on the test split of a corpus: `source`, a `model.corpus.source.CorpusSource` or a path
    (None: the default synthetic corpus); `corpus`: that corpus, when it is already loaded;
    `also`: more rows by name: a checkpoint of the proposed model, or a folder of a system's motion
    files named after the clips' ids (`FolderSystem`), all judged by the same feature model and
    classifier, on the clips every folder covers; `split`: "test", or "val" to choose among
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
    folders = {}
    for name, path in (also or {}).items():
        if name in built or name == "ground_truth":
            raise UserError(f"{{param}} {name}=...: that row name is taken; name the row otherwise", param="also")
        if Path(path).is_dir():
            folders[name] = FolderSystem(name, path, corpus.split(split))
        else:
            built[name] = get_method("proposed", checkpoint=path)
    covered = set.intersection(*(set(f.covers) for f in folders.values())) if folders else None
    if covered is not None and not covered:
        raise UserError("{param}: no clip of the split has a motion file in every folder given; compare folders "
                        "that cover the same clips", param="also")
    evaluated = {name: as_evaluated(m) for name, m in built.items()}
    evaluated.update({name: folder.evaluated for name, folder in folders.items()})
    only = None if covered is None else (lambda clip: sentence_id(clip) in covered)
    result = evaluate_generators(location, evaluated, seed=seed, max_clips=max_clips, progress=progress,
                                 corpus=corpus, split=split, features=features, bootstrap=bootstrap,
                                 reference=reference, only=only)
    if "proposed" in built:
        result.settings["checkpoint"] = built["proposed"].generator.path.name
    if also:
        result.settings["also"] = {name: Path(path).name for name, path in also.items()}
    if covered is not None:
        result.settings["clips_covered_by_folders"] = sorted(covered)
    return result


def as_evaluated(method):
    """A registry method as the evaluation calls it: (clip, rng) -> poses for the clip's words and length."""
    return lambda clip, rng: method.generate(clip.transcript, clip.motion.duration, rng).poses


class FolderSystem:
    """A system's motion files for the evaluation: `folder/ID.bvh` (or .npz, .json) per clip, the
    clip's id as a file name (`core.paths.file_part`: "vid:3" is "vid-3.bvh"), read by the same
    rules as a study's [[systems]] (`baselines.systems`), in the corpus's dimensions (x and y of a
    3D motion for a 2D corpus)."""

    def __init__(self, name: str, folder: Path, clips):
        from baselines.systems import System
        from core.motion_io import MOTION_SUFFIXES
        from core.paths import file_part

        self.name, self.folder = name, Path(folder)
        counts = {s: sum((self.folder / f"{file_part(sentence_id(c))}{s}").is_file() for c in clips)
                  for s in MOTION_SUFFIXES}
        suffix = max(counts, key=counts.get)
        self.system = System(name, motion=str(self.folder / ("{sentence}" + suffix)))
        self.covers = [sentence_id(c) for c in clips if self.system.path_for(sentence_id(c)).is_file()]
        named = {self.system.path_for(sentence_id(c)).name for c in clips}
        strays = sorted(p.name for p in self.folder.iterdir() if p.suffix.lower() in MOTION_SUFFIXES and p.name not in named)
        if strays and self.covers:
            import warnings

            from core.errors import UserNotice

            warnings.warn(UserNotice(f"{folder}: {len(strays)} motion file(s) name no clip of the split and are not "
                                     f"judged (such as {strays[0]}); name each after its clip's id"), stacklevel=2)
        if not self.covers:
            shown = ", ".join(f"{file_part(sentence_id(c))}.bvh" for c in clips[:3])
            raise UserError(f"{{param}} {name}={folder}: no motion file named after a clip of the split (such as "
                            f"{shown}); `gesture-study corpus sentences` lists the ids", param="also")

    def evaluated(self, clip, rng):
        from baselines.systems import SystemFiles

        poses = SystemFiles(self.system, sentence_id(clip)).generate(clip.transcript, clip.motion.duration).poses
        return poses[..., :clip.motion.poses.shape[-1]]

