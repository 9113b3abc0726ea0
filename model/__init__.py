"""Text to gesture: corpus loading, the synthetic corpus, pose normalisation and PCA, word vectors,
the seq2seq network, training, generation and objective motion metrics.

The shared types (`Word`, `Transcript`, `Motion`) live here; this package imports nothing else of
the toolkit, and importing it does not import torch.
"""

from model.errors import UserError
from model.types import Motion, Transcript, Word

__all__ = ["Motion", "Transcript", "UserError", "Word"]
