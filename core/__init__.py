"""What every package of the toolkit shares, and nothing heavy: the types (`Word`, `Transcript`,
`Motion`, `Speech`), the error types, output paths and the one atomic writer, the cache folder,
the skeleton, motion files and Algorithm 1's chunking at the model's 12 fps.

This package imports nothing else of the toolkit, and importing it does not import torch.
"""

from core.errors import UserError, UserNotice
from core.types import Motion, Speech, Transcript, Word

__all__ = ["Motion", "Speech", "Transcript", "UserError", "UserNotice", "Word"]
