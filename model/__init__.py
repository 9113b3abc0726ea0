"""Text to gesture. At the top, the pieces every room and package shares: the types (`Word`,
`Transcript`, `Motion`, `Speech`), the skeleton, motion files, the PCA pose space, word vectors,
the error type, the cache folder and Algorithm 1's chunking at the model's 12 fps. In rooms:
`corpus` (the TED-format loader, windows, Table I), `synthetic` (the synthetic corpus),
`seq2seq` (the proposed network, its training and generation), `evaluation` (objective metrics)
and `figures` (Fig. 3 and Fig. 5).

This package imports nothing else of the toolkit, and importing it does not import torch.
"""

from model.errors import UserError
from model.types import Motion, Transcript, Word

__all__ = ["Motion", "Transcript", "UserError", "Word"]
