"""Where a stimulus set's videos are encoded: in this process, in a pool of processes on this
machine (`--workers N`), or on a Dask cluster (`--cluster local:N`, or a running scheduler's
address: workers started by dask-jobqueue's SLURMCluster, or `dask scheduler` and `dask worker`
on several workstations).

What a task needs travels with it. The client (the build) makes every motion and every speech, so
the corpus, the checkpoint and the speech cache stay where the client is; a task carries one
stimulus (its poses, its speech as bytes) and the path its video goes to. A worker needs only the
toolkit at the client's version and the output folder at the same path on storage it shares with
the client. Both are checked on every worker before the first video, and again by each task (a
worker that joins later), each failure one line naming the worker and the fix.

Each task writes its video under a temporary name of its own and renames it; the client alone
writes the manifest. A worker that dies costs only the video it was making (the scheduler gives
the task to another worker), a client that is interrupted costs only the videos not yet recorded
(a rerun keeps the rest), and two attempts at one video never write one file.
"""

from __future__ import annotations

import multiprocessing
import os
import tempfile
import uuid
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

from core.errors import UserError
from core.processes import die_with_parent, exit_when_orphaned

VISIBLE = ".cluster-{token}"  # the client's mark in the output folder, which every worker must see


def parse_cluster(text: str | None) -> str | int | None:
    """`--cluster`: None, "local:N" (N workers on this machine: returns N) or a scheduler's
    address (tcp://host:port, tls://..., or host:port; returned as given)."""
    if text is None:
        return None
    if text.startswith("local:"):
        count = text.removeprefix("local:")
        if not count.isdigit() or not 1 <= int(count) <= 256:
            raise UserError(f"--cluster {text!r}: local:N takes 1 to 256 workers, e.g. local:4")
        return int(count)
    if "://" not in text and ":" not in text:
        raise UserError(f"--cluster {text!r}: give local:N or the scheduler's address, e.g. tcp://10.0.0.5:8786")
    return text


class Encoders:
    """Submit videos to encode and collect them as they finish, wherever they run. `submit(fn,
    job)` (a `study.stimuli.EncodeJob`) returns a `concurrent.futures.Future`; `capacity` says how
    many may be in flight at once (so the client never holds the whole set's stimuli)."""

    def __init__(self, pool=None, client=None, folder: Path | None = None, capacity: int = 1):
        self.pool, self.client, self.folder, self.capacity = pool, client, folder, capacity
        self.token, self.version = None, None  # (a cluster's: the client's mark, what workers must run)
        self._running = {}  # Dask's futures not yet settled, by their concurrent twin

    @property
    def serial(self) -> bool:
        return self.pool is None and self.client is None

    def submit(self, fn, job) -> Future:
        if self.client is None:
            return self.pool.submit(fn, job)
        wav = Path(job.stimulus.speech.wav_path).read_bytes()  # shipped: the speech cache is the client's
        task = self.client.submit(_run_shipped, fn, job, wav, str(self.folder), self.token, self.version,
                                  pure=False)
        # a Dask future as a concurrent one, settled (in the client's thread) when the task ends
        future = Future()
        future.set_running_or_notify_cancel()
        self._running[future] = task

        def settle(done):
            self._running.pop(future, None)
            try:
                future.set_result(done.result())
            except BaseException as err:  # the task's error, a worker that died too often, a cancellation
                if type(err).__name__ == "KilledWorker":
                    err = UserError(f"{Path(job.path).name}: every worker that took it died while encoding it "
                                    f"({err}); look at the workers' logs (memory, time limits), then build again")
                future.set_exception(err)

        task.add_done_callback(settle)
        return future

    def cancel(self) -> None:
        """Drop what has not begun and wait for what is being encoded (on Dask: drop everything
        not finished; a video being encoded then may still be renamed into place, whole, and a
        rerun makes it again under a temporary name of its own)."""
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
        if self.client is not None:
            self.client.cancel(list(self._running.values()))


def wait_for_room(encoders: Encoders, pending: dict, collect) -> None:
    """Collect finished videos; while as many are in flight as `encoders.capacity`, wait for one."""
    for future in [f for f in pending if f.done()]:
        collect(future)
    while len(pending) >= encoders.capacity:
        done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
        for future in done:
            collect(future)


@contextmanager
def encoders(workers: int = 1, cluster: str | int | None = None, folder: Path | None = None, log=print):
    """The `Encoders` of a build: this process (workers 1, no cluster), a process pool whose
    workers die with this process, or a Dask cluster (`parse_cluster`'s answer), checked first."""
    if cluster is None:
        if workers <= 1:
            yield Encoders()
            return
        # the workers die with this process, however it dies: no orphan goes on writing into the set;
        # started fresh (spawn), not forked: a fork of a process that has rendered the robot (its
        # OpenGL threads) or run torch waits forever on a lock one of those threads held
        pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=die_with_parent, initargs=(os.getpid(),))
        try:
            yield Encoders(pool=pool, capacity=4 * workers)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    with _dask_client(cluster, log) as client:
        made = Encoders(client=client, folder=Path(folder).resolve())
        made.token, made.version = uuid.uuid4().hex, _version()
        mark = made.folder / VISIBLE.format(token=made.token)
        mark.write_text("written by the client of a stimulus build; every worker must see this file\n")
        try:
            _check_workers(client, made.folder, made.token, made.version)
            threads = sum(client.nthreads().values())
            made.capacity = max(8, 4 * threads)
            log(f"cluster {client.scheduler.address}: {len(client.nthreads())} workers, {threads} threads")
            yield made
        finally:
            mark.unlink(missing_ok=True)


@contextmanager
def _dask_client(cluster, log):
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - a dependency of the toolkit
        raise UserError("--cluster needs Dask's distributed package; reinstall gesture-study") from None
    if isinstance(cluster, int):
        # one thread a worker: an encode holds its core (the renderer and ffmpeg run one thread each)
        # and each worker ends with this process, however it ends (`dask_setup` below)
        local = LocalCluster(n_workers=cluster, threads_per_worker=1, processes=True, dashboard_address=None,
                             silence_logs=40, preload=["study.cluster"], env={"GESTURE_STUDY_CLIENT": str(os.getpid())})
        client = Client(local)
    else:
        local = None
        try:
            client = Client(cluster, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise UserError(f"--cluster {cluster}: no Dask scheduler answers there ({err.__class__.__name__}); "
                            "start one (`dask scheduler`) or check the address") from None
    try:
        yield client
    finally:
        client.close()
        if local is not None:
            local.close()


def _version() -> str:
    """What must be the same on a worker as on the client: the toolkit's version, its video format."""
    from render.video import FORMAT_VERSION
    from core.version import tool_version

    return f"{tool_version()}/{FORMAT_VERSION}"


def _check_worker(folder: str, token: str, version: str) -> str | None:
    """On a worker: what it lacks for the build's tasks (None: nothing)."""
    if _version() != version:
        return f"it runs gesture-study {_version()}, the client {version}; install the same version on every worker"
    if not (Path(folder) / VISIBLE.format(token=token)).exists():
        return (f"it cannot see the output folder {folder}; put it on storage every worker shares, at the same "
                "path (or run the build where the workers can see it)")
    try:
        probe = Path(folder) / f".probe-{uuid.uuid4().hex}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        return f"it cannot write into {folder} ({err.strerror}); give the workers' user write access"
    return None


def _check_workers(client, folder: Path, token: str, version: str) -> None:
    answers = client.run(_check_worker, str(folder), token, version)
    for worker, problem in sorted(answers.items()):
        if problem:
            raise UserError(f"--cluster: worker {worker}: {problem}")


def _run_shipped(fn, job, wav: bytes, folder: str, token: str, version: str):
    """On a worker: one video from a shipped stimulus (its speech written to a file of the worker's own)."""
    problem = _check_worker(folder, token, version)
    if problem:
        raise UserError(f"--cluster: worker on {os.uname().nodename}: {problem}")
    with tempfile.TemporaryDirectory(prefix="gesture-study-task-") as here:
        wav_path = Path(here) / "speech.wav"
        wav_path.write_bytes(wav)
        speech = replace(job.stimulus.speech, wav_path=wav_path)
        return fn(replace(job, stimulus=replace(job.stimulus, speech=speech)))


def dask_setup(worker) -> None:
    """Run in each worker of a local cluster as it starts (Dask's preload): the worker, and so
    the encoders it starts, end when the build that started the cluster ends, kill -9 included,
    so no orphan goes on writing into the set."""
    client = os.environ.get("GESTURE_STUDY_CLIENT")
    if client:
        exit_when_orphaned(int(client))
