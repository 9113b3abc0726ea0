"""The method registry (all five methods behind one interface) and the four non-learned methods:
ground truth, BLEU nearest neighbour, random and manual."""

from baselines.registry import CORPUS_METHODS, GENERATIVE_METHODS, METHODS, get_method, sentence_rng

__all__ = ["CORPUS_METHODS", "GENERATIVE_METHODS", "METHODS", "get_method", "sentence_rng"]
