"""The toolkit's cache folder, for what it generates once and reuses (the default corpus,
synthesised speech), and the content hash that keys what depends on a file."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def cache_dir() -> Path:
    """Where generated defaults are kept: $GESTURE_STUDY_CACHE or ~/.cache/gesture-study."""
    return Path(os.environ.get("GESTURE_STUDY_CACHE") or Path.home() / ".cache" / "gesture-study")


def sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, read a megabyte at a time."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
