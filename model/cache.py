"""The toolkit's cache folder, for what it generates once and reuses (the default corpus,
synthesised speech)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """Where generated defaults are kept: $GESTURE_STUDY_CACHE or ~/.cache/gesture-study."""
    return Path(os.environ.get("GESTURE_STUDY_CACHE") or Path.home() / ".cache" / "gesture-study")
