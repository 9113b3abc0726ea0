"""Processes that die with the build that started them, and one build per folder at a time.

A stimulus build's workers and encoders are its own children: when the build dies, however it
dies (kill -9 included), they die too, so no orphan goes on writing into a set that a rerun is
rebuilding. And a folder is written by one build at a time (`folder_lock`): the lock is the
kernel's (`flock` on the folder itself), so a build that dies does not leave it held, and its
workers, which share it, hold it as long as any of them lives.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from core.errors import UserError


def _killed_with_parent() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; False where that is not offered."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    PR_SET_PDEATHSIG = 1
    return ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL) == 0


def die_with_parent(parent: int) -> None:
    """Make this process end when `parent` (the process that started it) does: on Linux the kernel
    kills it the moment the parent dies; elsewhere a watcher thread checks every half second.
    Called first thing in a child (a process pool's initializer)."""
    if not _killed_with_parent():
        exit_when_orphaned(parent)
    elif os.getppid() != parent:  # the parent died before the line above
        os._exit(1)


def exit_when_orphaned(parent: int) -> None:
    """End this process within half a second of `parent`'s end: a watcher thread. For children
    whose starter is a thread that may end before the process does (Linux's parent-death signal
    follows the thread), such as a local Dask cluster's workers."""
    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, daemon=True, name="exit-when-orphaned").start()


CHILD_SETUP = {"preexec_fn": _killed_with_parent} if sys.platform.startswith("linux") else {}
"""Keyword arguments for `subprocess.Popen` that make a program (ffmpeg) die with this process
(on Linux; elsewhere it ends when its input closes)."""


@contextmanager
def folder_lock(folder: str | Path, what: str = "build", param: str = "out") -> Iterator[None]:
    """Hold `folder` for this process (and the children it forks) while the block runs; another
    process holding it is one line naming the way out. Released when the block ends or the process
    dies, whatever kills it."""
    import fcntl

    folder = Path(folder)
    handle = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UserError(f"{{param}} {folder}: another {what} is writing into this folder; wait for it to "
                            "end (or stop it), or choose another folder", param=param) from None
        yield
    finally:
        os.close(handle)  # releases the lock (children that share it hold it until they end)
