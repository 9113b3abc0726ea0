"""The toolkit's own version, as its installed package records it: part of every manifest and
cache key that the toolkit's code shapes, so a changed toolkit remakes what it made."""

from __future__ import annotations

from importlib import metadata


def tool_version() -> str:
    """The installed toolkit's version ("unknown" when it runs from a folder never installed)."""
    try:
        return metadata.version("gesture-study")
    except metadata.PackageNotFoundError:
        return "unknown"
