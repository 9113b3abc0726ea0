"""Files that change together or not at all: a run's outputs replaced as one.

`replaced_together(journal)` yields `stage(path)`, the temporary name to write `path`'s new content
to (beside it, so the rename stays within one file system). When the block ends the change is
committed by one rename (`JOURNAL.begun`, which names every staged file, becomes `JOURNAL`), then
each staged file is renamed over its final name and the journal removed. However the run ends
(Ctrl-C, kill -9, a full disk), the next writer's `recover(journal)` finishes a committed change
or discards an uncommitted one, so a reader finds all of a run's files or none of them.

>>> with replaced_together("run.journal") as stage:
...     _ = stage("a.txt").write_text("one"); _ = stage("b.txt").write_text("two")
>>> Path("a.txt").read_text(), Path("b.txt").read_text(), Path("run.journal").exists()
('one', 'two', False)
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from core.errors import UserError
from core.paths import write_text_atomically


def _begun(journal: Path) -> Path:
    return journal.with_name(journal.name + ".begun")


def _pairs(path: Path) -> list[tuple[Path, Path]]:
    """A journal's (final, staged) paths; it holds them relative to its folder, so a folder moved
    or copied whole (a project, a backup) is recovered where it is now."""
    here = path.parent
    return [(here / final, here / temp) for final, temp in json.loads(path.read_text(encoding="utf-8"))]


def _apply(journal: Path) -> None:
    """Every staged file of a committed journal over its final name, then the journal removed."""
    for final, temp in _pairs(journal):
        if temp.exists():  # else renamed already, before an interruption
            os.replace(temp, final)
    journal.unlink()


def recover(journal: str | Path) -> str | None:
    """Finish or undo what an interrupted run left: "finished" (it had committed), "discarded" (it
    had not), None (nothing was left)."""
    journal = Path(journal)
    if journal.exists():
        _apply(journal)
        return "finished"
    begun = _begun(journal)
    if begun.exists():
        try:
            for _, temp in _pairs(begun):
                temp.unlink(missing_ok=True)
        except ValueError:
            pass  # cut off while being written: it named nothing that was staged yet
        begun.unlink()
        return "discarded"
    return None


@contextmanager
def replaced_together(journal: str | Path) -> Iterator[Callable[[str | Path], Path]]:
    """The files staged in the block replace their final names together, or none does (see the
    module). A final name that is a folder is refused before anything is written; a write that
    fails undoes the run and says so in one line."""
    journal = Path(journal).absolute()
    recover(journal)
    run = uuid.uuid4().hex[:12]
    staged: list[tuple[Path, Path]] = []

    def stage(path: str | Path) -> Path:
        final = Path(path).absolute()
        if final.is_dir():
            raise UserError(f"{final} is a folder where a file goes; move it away and run again")
        temp = final.with_name(f".{final.name}.{run}.pending")
        staged.append((final, temp))
        write_text_atomically(_begun(journal), json.dumps([[os.path.relpath(p, journal.parent) for p in pair]
                                                           for pair in staged]))
        final.parent.mkdir(parents=True, exist_ok=True)
        return temp

    try:
        yield stage
    except BaseException as err:
        recover(journal)  # nothing committed: every staged file goes
        if isinstance(err, OSError):
            raise UserError(f"could not write {err.filename or 'the output'} ({err.strerror}); nothing was "
                            "changed: make room or fix the permissions and run again") from err
        raise
    if not staged:
        return
    os.replace(_begun(journal), journal)  # the commit
    try:
        _apply(journal)
    except BaseException:
        if journal.exists():  # a Ctrl-C between two renames: the rest is renamed before leaving
            _apply(journal)
        raise
