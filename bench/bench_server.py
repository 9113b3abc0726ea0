"""Benchmark: the study server under 500 participants at once, twice.

A batch of 1,000 slots (three sentences, one a participant, two methods, eSpeak, from the default
corpus) served by `gesture-study serve` in its own process, on SQLite, then on PostgreSQL (a
server started as the tests start theirs, `tests/postgres.py`; skipped, saying why, where none
can run), then by two server processes on one new PostgreSQL database (`--processes 2`). 500 simulated participants
fetch their page and the first 64 KB of a video and submit a complete form:
- as a burst: all 500 start in the same instant and submit at once (a worst case no study sees:
  it measures the server's throughput, the latency being the queue);
- as people come: all 500 arrive within 30 s (a study just published to a waiting pool) and each
  watches for 20-40 s before submitting, all 500 in the server at once.
Printed for each: submissions answered with success and held by the database (goal: 0 lost, none
twice), the requests sent again because their connection broke (a browser resends those; a
submission sent twice must still be recorded once) and the latency of pages and submissions (goal:
p99 under 200 ms for submissions).

    ./dev run python bench/bench_server.py
"""

import asyncio
import base64
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

PARTICIPANTS = 500  # in each of the two runs
ARRIVALS_S, WATCHING_S = 30.0, (20.0, 40.0)
ROOT = Path(__file__).resolve().parents[1]


def make_batch(folder: Path) -> Path:
    from study.batch import build_batch
    from study.stimulus_set import build_stimuli
    from study.study_file import default_study_text, load_study

    text = default_study_text().replace("draw = 5", "draw = 3").replace("sentences_per_participant = 2",
                                                                        "sentences_per_participant = 1")
    text = re.sub(r'names = \[[^\]]*\]', 'names = ["proposed", "manual"]', text, count=1)
    text = text.replace('tts = "piper"', 'tts = "espeak"').replace('pace = "corpus"', 'pace = "engine"')
    path = folder / "study.toml"
    path.write_text(text)
    study = load_study(path)
    build_stimuli(study, folder / "stimuli", progress=False, log=lambda *a: None)
    build_batch(study, folder / "stimuli", 2 * PARTICIPANTS, "https://example.org/bench", folder / "batch")
    return folder / "batch"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def valid_form(plan, design, data: dict, slot: int) -> dict:
    form = {}
    for name, field in design.fields(plan, plan.slots[slot]).items():
        form[name] = {"choice": lambda: str(list(field.allowed)[-1]), "text": lambda: "smooth and human",
                      "number": lambda: "9.5", "int": lambda: "1"}[field.kind]()
    return {**form, "slot": str(slot), **data["submit"]["values"]}


async def send(client, method: str, url: str, times: dict, **kwargs):
    """One request, sent again (at most twice) when its connection breaks before an answer, as a
    browser resends a request whose reused connection the server closed or reset; each counted."""
    for attempt in range(3):
        try:
            return await client.request(method, url, **kwargs)
        except httpx.TransportError:
            times["resent"].append(url)
            if attempt == 2:
                raise


async def participant(client, name: str, plan, design, store, times: dict, arrive: float, watch: float) -> bool:
    await asyncio.sleep(arrive)
    started = time.perf_counter()
    page = await send(client, "GET", "/start", times, params={"participant": name})
    times["page"].append(time.perf_counter() - started)
    found = re.search(r'<script id="page-data" type="application/octet-stream">([^<]*)</script>', page.text)
    data = json.loads(base64.b64decode(found.group(1)))
    video = next(iter(plan.videos))
    await send(client, "GET", f"/videos/{video}", times, headers={"Range": "bytes=0-65535"})
    slot = store.lease_of_token(data["submit"]["values"]["token"]).slot
    await asyncio.sleep(watch)
    started = time.perf_counter()
    answer = await send(client, "POST", "/submit", times, data=valid_form(plan, design, data, slot))
    times["submit"].append(time.perf_counter() - started)
    return answer.status_code == 200


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


async def load(port, plan, design, store, mode: str):
    import random

    rng = random.Random(0)
    times = {"page": [], "submit": [], "resent": []}
    # connections idle longer than the server keeps them (5 s) are not reused, as a browser would not
    limits = httpx.Limits(max_connections=PARTICIPANTS, max_keepalive_connections=PARTICIPANTS, keepalive_expiry=1.0)
    base = f"http://127.0.0.1:{port}"
    browser = {"Accept": "text/html,*/*;q=0.8", "Origin": base}  # what a browser sends: the server needs both
    async with httpx.AsyncClient(base_url=base, limits=limits, timeout=300, headers=browser) as client:
        started = time.perf_counter()
        answered = await asyncio.gather(*(
            participant(client, f"{mode}{n}", plan, design, store, times,
                        0.0 if mode == "burst" else rng.uniform(0, ARRIVALS_S),
                        0.0 if mode == "burst" else rng.uniform(*WATCHING_S)) for n in range(PARTICIPANTS)))
        wall = time.perf_counter() - started
    return answered, times, wall


def databases():
    """(name, URL or None, server processes) of each run, and the PostgreSQL cluster to stop."""
    sys.path.insert(0, str(ROOT / "tests"))
    from postgres import Cluster, postgres_missing

    why = postgres_missing()
    if why:
        print(f"PostgreSQL: not measured ({why})")
        return [("SQLite", None, 1)], None
    cluster = Cluster()
    return [("SQLite", None, 1), ("PostgreSQL", cluster.create(), 1), ("PostgreSQL", cluster.create(), 2)], cluster


def main():
    from study.designs import get_design
    from study.plan import load_plan
    from study.server.store import Store

    with tempfile.TemporaryDirectory() as folder:
        batch = make_batch(Path(folder))
        plan = load_plan(batch)
        design = get_design(plan.design)
        measured, cluster = databases()
        try:
            for name, url, processes in measured:
                store = Store.open(plan, url)  # the same database the server opens (its token secret too)
                port = free_port()
                server = subprocess.Popen(
                    [sys.executable, "-m", "cli.main", "serve", str(batch), "--local", "--port", str(port)]
                    + (["--db", url] if url else []) + ["--processes", str(processes)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                    text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
                server.stdout.readline()  # "serving ..." once it listens
                try:
                    for mode, label in (("burst", "as a burst (all at the same instant)"),
                                        ("people", f"as people come (arriving within {ARRIVALS_S:.0f} s, watching "
                                                   f"{WATCHING_S[0]:.0f}-{WATCHING_S[1]:.0f} s)")):
                        answered, times, wall = asyncio.run(load(port, plan, design, store, mode))
                        recorded = [s for s in store.submissions() if s.participant.startswith(mode)]
                        ok = sum(answered)
                        servers = "one server process" if processes == 1 else f"{processes} server processes"
                        print(f"{PARTICIPANTS} participants {label}, {servers} on {name}: {ok} answered "
                              f"with success, {len(recorded)} recorded ({len({s.assignment for s in recorded})} "
                              f"distinct), lost {ok - len(recorded)}; {wall:.1f} s in all; "
                              f"{len(times['resent'])} requests sent again after a broken connection")
                        for what in ("page", "submit"):
                            ms = [1000 * t for t in times[what]]
                            print(f"  {what}: p50 {percentile(ms, 0.5):.0f} ms, p99 {percentile(ms, 0.99):.0f} ms, "
                                  f"max {max(ms):.0f} ms" + (" (goal on SQLite: p99 under 200 ms)"
                                                             if what == "submit" else ""))
                finally:
                    server.terminate()
                    server.wait()
                    store.engine.dispose()
        finally:
            if cluster is not None:
                cluster.stop()


if __name__ == "__main__":
    main()
