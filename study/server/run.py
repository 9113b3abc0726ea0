"""Serving the study server's app with uvicorn, with the limits a public server needs: request
headers at most `MAX_HEADERS` bytes and complete within `HEADER_SECONDS` of the connection's first
byte (or of the previous response: a keep-alive connection too), bodies as `study.server.app`
limits them, a deep listen backlog (50 submissions at once to the old pilot lost up to 31 of them
to its backlog of 5), idle connections closed after a few seconds.

With `processes` N > 1 (PostgreSQL only), N server processes listen on one port (the kernel's
SO_REUSEPORT shares the connections among them), each with its own connection to the one
database, which alone decides who holds a slot and which submission is in: a lease or a
submission is one transaction, so two processes never hand out one slot or record one
submission twice. This process prints the progress, starts a new server process in place of one
that died, and the server processes end with it.
"""

from __future__ import annotations

import asyncio
import os
import secrets
from pathlib import Path
from urllib.parse import urlsplit

from uvicorn.protocols.http.h11_impl import H11Protocol

from study.server.app import MAX_HEADERS

HEADER_SECONDS = 10.0
PROGRESS_SECONDS = 5.0  # how often the terminal's progress line is looked at (printed when it changed)
BACKLOG = 2048
KEEP_ALIVE_SECONDS = 5


class DeadlineProtocol(H11Protocol):
    """uvicorn's HTTP/1.1 protocol, closing a connection whose request headers have not all
    arrived `HEADER_SECONDS` after it opened or after its last response (slow clients dropped)."""

    def connection_made(self, transport) -> None:
        super().connection_made(transport)
        self._deadline = None
        self._arm()

    def _arm(self) -> None:
        self._waiting = True
        if self._deadline is not None:
            self._deadline.cancel()
        self._deadline = self.loop.call_later(HEADER_SECONDS, self._too_slow)

    def _too_slow(self) -> None:
        if self._waiting and not self.transport.is_closing():
            self.transport.close()

    def handle_events(self) -> None:
        before = self.cycle
        super().handle_events()
        if self.cycle is not None and self.cycle is not before:  # a request's headers are in
            self._waiting = False

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._arm()

    def connection_lost(self, exc) -> None:
        if self._deadline is not None:
            self._deadline.cancel()
        super().connection_lost(exc)


def config(app, host: str = "127.0.0.1", port: int = 8000):
    """uvicorn's configuration of `app` with the module's limits."""
    import uvicorn

    return uvicorn.Config(app, host=host, port=port, http=DeadlineProtocol, backlog=BACKLOG,
                          h11_max_incomplete_event_size=MAX_HEADERS, timeout_keep_alive=KEEP_ALIVE_SECONDS,
                          server_header=False, log_level="warning", lifespan="off")


def build(batch: str | Path, db: str | None = None, admin_token: str | None = None, base_url: str = "",
          local: bool = False, limits=None):
    """The app for a batch folder and its store, and the admin token (a new one unless given);
    `local`: a pilot, `limits`: `study.server.limits.ArrivalLimits` (`make_app`)."""
    from study.designs import get_design
    from study.plan import load_plan
    from study.platforms import get_platform
    from study.server.app import make_app
    from study.server.store import Store

    plan = load_plan(batch)
    store = Store.open(plan, db)
    token = admin_token or secrets.token_urlsafe(24)
    public = plan.platform_settings.get("server_url", "")  # behind its TLS proxy: the origin pages post from
    if public and not base_url:
        parts = urlsplit(public)
        base_url = f"{parts.scheme}://{parts.netloc}"
    app = make_app(plan, get_design(plan.design), get_platform(plan.platform), store, token, base_url, local, limits)
    return app, store, token


MIN_TOKEN_CHARACTERS, MIN_TOKEN_BITS = 24, 100


def token_bits(token: str) -> float:
    """An estimate of a token's entropy: its length times the Shannon entropy of its characters
    (a random hex or base64 token of 32 characters: about 120-150 bits; "change-me": 27)."""
    import math
    from collections import Counter

    counts = Counter(token)
    return len(token) * sum(n / len(token) * math.log2(len(token) / n) for n in counts.values()) if token else 0.0


def check_admin_token(token: str, variable: str) -> None:
    """Refuse a given admin token a script could guess, in one line."""
    from core.errors import UserError

    bits = token_bits(token)
    if len(token) < MIN_TOKEN_CHARACTERS or bits < MIN_TOKEN_BITS:
        raise UserError(f"{variable} is too weak to guard the admin routes ({len(token)} characters, about {bits:.0f} "
                        f"bits); give one of at least {MIN_TOKEN_CHARACTERS} characters and {MIN_TOKEN_BITS} bits, "
                        "e.g. $(openssl rand -hex 24), or leave it unset for a new one at each start")


def serve(batch: str | Path, db: str | None = None, host: str = "127.0.0.1", port: int = 8000,
          admin_token: str | None = None, log=None, local: bool = False, processes: int = 1, limits=None,
          token_variable: str = "the admin token") -> None:
    """Serve a batch until interrupted, printing its progress as it changes; `local`: a pilot,
    `limits`: how often an address may take a place (`make_app`); `processes`: server processes
    on one port (PostgreSQL only). A given `admin_token` (from `token_variable`) is checked and
    never printed; a new one is printed."""
    log = log or (lambda line: print(line, flush=True))
    import uvicorn

    from core.errors import UserError

    if processes > 1 and not (db or "").startswith(("postgresql:", "postgresql+")):
        raise UserError(f"--processes {processes} needs a PostgreSQL database (--db postgresql://...): SQLite takes "
                        "one writer at a time; serve SQLite with one process")
    if admin_token is not None:
        check_admin_token(admin_token, token_variable)
    app, store, token = build(batch, db, admin_token, local=local, limits=limits)  # checked (and migrated) once, here
    listening = _socket(host, port, shared=processes > 1)
    port = listening.getsockname()[1]
    progress = store.progress()
    started = (f"serving {Path(batch)}{' as a pilot' if local else ''} on http://{host}:{port}/start "
               f"({progress['done']} of {progress['slots']} slots done)")
    told = f"admin token from {token_variable}" if admin_token is not None else f"admin token {token}"
    if not local:
        from study.plan import load_plan
        from study.platforms import get_platform

        plan = load_plan(batch)
        for note in get_platform(plan.platform).serving_notes(plan):
            log(f"note: {note}")
    if processes == 1:
        listening.listen(BACKLOG)
        log(f"{started}; {told}; Ctrl-C stops")
        asyncio.run(_serve(uvicorn.Server(config(app, host, port)), listening, store, log))
        return
    _serve_processes(processes, (str(batch), db, token, host, port, local, limits), listening, store, log,
                     f"{started} by {processes} processes; {told}; Ctrl-C stops")


def _socket(host: str, port: int, shared: bool):
    """A socket bound to host:port (`shared`: one of several on that port, SO_REUSEPORT)."""
    import socket

    from core.errors import UserError

    listening = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET)
    listening.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if shared:
        listening.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    try:
        listening.bind((host, port))
    except OSError as err:
        listening.close()
        raise UserError(f"cannot listen on {host}:{port} ({err.strerror}); choose another --port or --host") from None
    return listening


def _serve_processes(count: int, settings: tuple, held, store, log, started: str) -> None:
    """`count` server processes on one port; the port stays held (bound, not listening) here
    meanwhile, a dead one is started again, and all end when this process does."""
    import multiprocessing
    import time

    spawn = multiprocessing.get_context("spawn")
    ready = spawn.Queue()

    def start():
        process = spawn.Process(target=_serve_one, args=(*settings, os.getpid(), ready), daemon=True)
        process.start()
        return process

    children = [start() for _ in range(count)]
    try:
        for _ in range(count):
            _wait_ready(ready, children)
        log(started)
        last, looked = progress_line(store.progress()), time.monotonic()
        while True:
            time.sleep(0.5)
            for k, child in enumerate(children):
                if not child.is_alive():
                    log(f"server process {child.pid} ended (exit code {child.exitcode}); starting another")
                    children[k] = start()
                    _wait_ready(ready, children)
            if time.monotonic() - looked >= PROGRESS_SECONDS:
                last, looked = report_progress(store, last, log), time.monotonic()
    finally:
        for child in children:
            child.terminate()
        for child in children:
            child.join(timeout=30)
        held.close()


def _wait_ready(ready, children) -> None:
    import queue

    from core.errors import UserError

    while True:
        try:
            problem = ready.get(timeout=1)
        except queue.Empty:
            if not any(child.is_alive() for child in children):
                raise UserError("the server processes ended before they listened; run with --processes 1 to see why") from None
            continue
        if problem:
            raise UserError(problem)
        return


def _serve_one(batch, db, token, host, port, local, limits, parent, ready) -> None:
    """One of several server processes (spawned): its own app and database connection, its own
    socket on the shared port; it ends when the process that started it does."""
    import uvicorn

    from core.errors import UserError
    from core.processes import die_with_parent

    die_with_parent(parent)
    try:
        app, _, _ = build(batch, db, token, local=local, limits=limits)
        listening = _socket(host, port, shared=True)
        listening.listen(BACKLOG)
    except UserError as err:
        ready.put(str(err))
        return
    ready.put(None)
    asyncio.run(uvicorn.Server(config(app, host, port)).serve(sockets=[listening]))


def progress_line(progress: dict) -> str:
    """The terminal's line of a store's progress."""
    return (f"{progress['done']} of {progress['slots']} slots done, {progress['held']} held, {progress['open']} open; "
            f"{progress['submissions']} submissions, {progress['refused']} refused")


def report_progress(store, last: str | None, log) -> str:
    """Print the progress line when it differs from `last`; returns the line."""
    line = progress_line(store.progress())
    if line != last:
        log(line)
    return line


async def _serve(server, listening, store, log) -> None:
    """The server, with its progress line printed as it changes."""

    async def reporting():
        last = progress_line(store.progress())
        while True:
            await asyncio.sleep(PROGRESS_SECONDS)
            last = await asyncio.to_thread(report_progress, store, last, log)

    reporter = asyncio.create_task(reporting())
    try:
        await server.serve(sockets=[listening])
    finally:
        reporter.cancel()
