"""All five methods behind one interface: `get_method(name, **resources)`.

A method has a `name` and `generate(transcript, duration, rng) -> Motion` (12 fps, exactly
round(duration * 12) frames, normalised body coordinates).
"""

from __future__ import annotations

import zlib

import numpy as np

from core.errors import UserError

METHODS = ("ground_truth", "proposed", "nearest_neighbour", "random", "manual")  # the paper's Fig. 6 order
# how figures and reports name and colour them (the paper's labels)
METHOD_LABELS = {"ground_truth": "GT", "proposed": "Proposed", "nearest_neighbour": "NN", "random": "Random",
                 "manual": "Manual"}
# the Okabe-Ito palette (told apart with the common colour-vision deficiencies)
METHOD_COLOURS = {"ground_truth": "#999999", "proposed": "#D55E00", "nearest_neighbour": "#0072B2",
                  "random": "#E69F00", "manual": "#009E73"}
# Every method that makes motion for any text: all but ground truth, which needs a test sentence.
GENERATIVE_METHODS = tuple(m for m in METHODS if m != "ground_truth")
CORPUS_METHODS = ("ground_truth", "nearest_neighbour", "random")  # those that draw on a corpus


def sentence_rng(seed: int, text: str) -> np.random.Generator:
    """A generator for one sentence: the same seed gives the same draws, another sentence other ones."""
    return np.random.default_rng([seed, zlib.crc32(text.encode("utf-8"))])


def get_method(name: str, **resources):
    """The method called `name`.

    Resources: `corpus` (a loaded `model.corpus.ted.Corpus`) for ground_truth, nearest_neighbour and random, `sentence` (an id
    from `sentence_ids(corpus)`) for ground_truth, `checkpoint` (a path; default: the shipped one)
    for proposed, `library` (a gesture library file; default the shipped one) for manual.
    """
    if name == "proposed":
        from baselines.proposed import Proposed

        return Proposed(resources.get("checkpoint"))
    if name == "ground_truth":
        from baselines.ground_truth import GroundTruth

        return GroundTruth(_corpus(name, resources), resources.get("sentence"))
    if name == "random":
        from baselines.random_motion import RandomMotion

        return RandomMotion(_corpus(name, resources))
    if name == "nearest_neighbour":
        from baselines.nearest_neighbour import NearestNeighbour

        return NearestNeighbour(_corpus(name, resources))
    if name == "manual":
        from baselines.manual import Manual

        return Manual(resources.get("library"))
    raise UserError(f"unknown method {name!r}; choose one of: {', '.join(METHODS)}")


def _corpus(name: str, resources: dict):
    corpus = resources.get("corpus")
    if corpus is None:
        raise UserError(f"method {name!r} needs a corpus (get_method({name!r}, corpus=load_corpus(...)))")
    return corpus
