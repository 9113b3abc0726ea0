"""Output paths checked before the work starts: one rule for every command.

A mistake in an output path (a folder where a file goes, a parent that is a file, a place that
cannot be written, a wrong file type) is found before minutes of work, not after, and is one
line naming the fix. Missing parent folders are created when the output is written, in every
command alike; the check only makes sure they can be.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from model.errors import UserError


def _looked_at(function):
    """A check that meets a folder it may not look into says so in one line."""
    def checked(path, option="--out", *args, **kwargs):
        try:
            return function(path, option, *args, **kwargs)
        except PermissionError as err:
            raise UserError(f"{option} {path}: cannot look into {err.filename or 'a folder on the way'} "
                            f"({err.strerror}); choose another place") from err
    checked.__doc__, checked.__name__ = function.__doc__, function.__name__
    return checked


@_looked_at
def check_output_file(path: str | Path, option: str = "--out", suffixes: tuple[str, ...] = ()) -> Path:
    """`path` as a file that can be written: not a folder, of one of `suffixes` (when given), in a
    folder that exists or can be made, and writable. Returns it as a Path.

    >>> check_output_file("/proc/stimulus.mp4", "--video")
    Traceback (most recent call last):
    ...
    model.errors.UserError: --video /proc/stimulus.mp4: cannot write into /proc (...); choose another place
    """
    path = Path(path)
    if path.is_dir():
        example = path / f"output{suffixes[0] if suffixes else ''}"
        raise UserError(f"{option} {path} is a folder; give a file name (e.g. {example})")
    if suffixes and path.suffix.lower() not in suffixes:
        kinds = suffixes[0] if len(suffixes) == 1 else ", ".join(suffixes[:-1]) + " or " + suffixes[-1]
        raise UserError(f"{option} {path}: must be a {kinds} file (e.g. {path.with_suffix(suffixes[0]).name})")
    _check_writable_parent(path, option)
    return path


@_looked_at
def check_output_prefix(prefix: str | Path, option: str = "--out", suffixes: tuple[str, ...] = (".png", ".pdf")) -> Path:
    """A figure's output prefix: PREFIX.png and PREFIX.pdf must both be writable files."""
    prefix = Path(prefix)
    if prefix.is_dir():
        raise UserError(f"{option} {prefix} is a folder; give a prefix for the files (e.g. {prefix / 'figure'})")
    for suffix in suffixes:
        check_output_file(with_suffix(prefix, suffix), option)
    return prefix


def with_suffix(prefix: str | Path, suffix: str) -> Path:
    """PREFIX + suffix, keeping a dot in the prefix ("pca_0.5" -> "pca_0.5.png"); a prefix that
    already ends in .png or .pdf has that replaced."""
    prefix = Path(prefix)
    if prefix.suffix.lower() in (".png", ".pdf"):
        return prefix.with_suffix(suffix)
    return prefix.with_name(prefix.name + suffix)


@_looked_at
def check_output_folder(path: str | Path, option: str = "--out", empty: bool = False) -> Path:
    """`path` as a folder that can be written (made when missing); `empty=True` also refuses a
    folder that already holds files."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserError(f"{option} {path} is a file; give a folder")
    if path.is_dir():
        if empty and any(path.iterdir()):
            raise UserError(f"{option} {path} already holds files; choose a new folder or empty it")
        _probe(path, option, path)
        return path
    _check_writable_parent(path, option)
    return path


def _check_writable_parent(path: Path, option: str) -> None:
    """The nearest existing folder above `path` must be a folder and writable."""
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise UserError(f"{option} {path}: {parent} is a file, not a folder; choose another place")
    _probe(parent, option, path)


def _probe(folder: Path, option: str, path: Path) -> None:
    """Write and remove a small file: permissions, read-only mounts and pseudo file systems
    (/proc, /sys) all say no the same way, where `os.access` would answer yes to root."""
    try:
        handle, name = tempfile.mkstemp(prefix=".gesture-study-probe-", dir=folder)
        os.close(handle)
        os.unlink(name)
    except OSError as err:
        raise UserError(f"{option} {path}: cannot write into {folder} ({err.strerror}); choose another place") from err


def write_text_atomically(path: str | Path, text: str) -> None:
    """Write a text file under a temporary name (`NAME.part`) and rename it into place, so a
    reader never sees it half-written; the temporary file goes when the write fails."""
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
