"""What training needs from a corpus, encoded: the vocabulary, the PCA pose space, the word
embeddings and the training and validation windows as tensors; and the augmentation of a training
batch (word dropout, noise on the seed poses)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from core.errors import UserError
from model.corpus.windows import Samples, make_samples
from model.pca import PosePCA, fit_training_poses
from model.seq2seq.vocabulary import SPECIALS, UNK, Vocabulary


@dataclass
class Batches:
    """Encoded samples: word ids (N, L), lengths (N,), PCA poses (N, n + m, k)."""

    words: torch.Tensor
    lengths: torch.Tensor
    poses: torch.Tensor

    def __len__(self) -> int:
        return len(self.lengths)

    @classmethod
    def from_samples(cls, samples: Samples, vocabulary: Vocabulary, pca: PosePCA) -> "Batches":
        ids, lengths = vocabulary.batch(samples.words)
        return cls(torch.from_numpy(ids), torch.from_numpy(lengths), torch.from_numpy(pca.transform(samples.poses)))

    def take(self, index, device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        lengths = self.lengths[index]
        width = int(lengths.max())
        return self.words[index, :width].to(device), lengths.to(device), self.poses[index].to(device)


@dataclass
class Prepared:
    """What training needs from a corpus: the vocabulary, the PCA pose space, the embedding matrix
    (from `vector_source`) and the encoded windows (`val` is None without a validation split)."""

    vocabulary: Vocabulary
    pca: PosePCA
    embeddings: torch.Tensor
    vector_source: str
    train: Batches
    val: Batches | None


def prepare(corpus, config, vectors=None) -> Prepared:
    """Vocabulary, PCA, embedding matrix and the encoded train/val windows of a corpus."""
    from model.wordvec import load_word_vectors

    train = make_samples(corpus.split("train"), config.window)
    val = make_samples(corpus.split("val"), config.window)
    if len(train) < config.batch_size:
        raise UserError(f"only {len(train)} training windows (need at least one batch of {config.batch_size}); "
                        "use a larger corpus or a smaller {param}", param="batch_size")
    pca = fit_training_poses(corpus, config.n_components, config.pca_clip)
    vocabulary = Vocabulary.build(train.words)
    vectors = vectors if vectors is not None else load_word_vectors(vocabulary=vocabulary.words)
    embeddings = torch.from_numpy(vectors.lookup(vocabulary.words))
    embeddings[: len(SPECIALS)] = 0.0  # special tokens start at zero and are learnt
    return Prepared(vocabulary, pca, embeddings, vectors.source, Batches.from_samples(train, vocabulary, pca),
                    Batches.from_samples(val, vocabulary, pca) if len(val) else None)


def augment_batch(words: torch.Tensor, poses: torch.Tensor, config, spread: torch.Tensor):
    """A training batch's inputs: `config.word_dropout` of the words (not the special tokens)
    replaced by <unk>, and noise of `config.seed_noise` times each component's `spread` on the
    seed poses. The targets (the poses after the seed) are left as they are."""
    if config.word_dropout > 0:
        dropped = (torch.rand(words.shape, device=words.device) < config.word_dropout) & (words >= len(SPECIALS))
        words = words.masked_fill(dropped, UNK)
    if config.seed_noise > 0:
        n_seed = config.window.n_seed
        noise = torch.zeros_like(poses)
        noise[:, :n_seed] = torch.randn_like(poses[:, :n_seed]) * spread * config.seed_noise
        poses = poses + noise
    return words, poses
