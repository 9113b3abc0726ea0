"""The study server as several processes on one PostgreSQL database (`serve --processes 2`):
60 participants at once, one server process killed with kill -9 half-way: every participant gets a
slot of their own, every submission is recorded exactly once, both processes serve, and the dead
one is replaced."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from test_pilot import batch  # noqa: F401 - the fixtures the server's tests share
from test_server_app import answers_for, big_batch, page_data  # noqa: F401
from tests_helpers import alive, browser, living_descendants, wait_for

ROOT = Path(__file__).resolve().parents[1]


def server_processes(pid: int) -> list[int]:
    """The server processes `serve --processes` started (not multiprocessing's resource tracker)."""
    found = []
    for child in living_descendants(pid):
        try:
            command = open(f"/proc/{child}/cmdline", "rb").read().decode(errors="replace")
        except OSError:
            continue
        if "spawn_main" in command:
            found.append(child)
    return found


def cpu_ticks(pid: int) -> int:
    fields = open(f"/proc/{pid}/stat").read().split(") ")[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime


def test_two_server_processes_on_one_database_share_the_work_and_double_nothing(big_batch, tmp_path,  # noqa: F811
                                                                                  postgres_cluster):
    from study.plan import load_plan
    from study.server.store import Store

    db = postgres_cluster.create()
    folder = tmp_path / "batch"
    shutil.copytree(big_batch, folder)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "cli.main", "serve", str(folder), "--local", "--port", str(port),
                               "--db", db, "--processes", "2"], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        line = server.stdout.readline()  # printed once every process listens
        assert line.startswith("serving ") and "by 2 processes" in line, line
        first = server_processes(server.pid)
        assert len(first) == 2
        before = {pid: cpu_ticks(pid) for pid in first}
        store = Store.open(load_plan(folder), db)
        base = f"http://127.0.0.1:{port}"
        people = [f"M{n}" for n in range(60)]
        submitted, leases, half = {}, {}, threading.Event()
        lock = threading.Lock()

        def participate(person):
            """Fetch the page and submit, again after a connection the killed process dropped."""
            for _ in range(20):
                try:
                    with httpx.Client(base_url=base, timeout=30, headers=browser(base)) as own:
                        data = page_data(own.get("/start", params={"participant": person}).text)
                        if not data:  # "already done": their submission is in
                            return
                        token = data["submit"]["values"]["token"]
                        slot = store.lease_of_token(token).slot
                        with lock:
                            leases.setdefault(person, set()).add(slot)
                        answer = own.post("/submit", data=answers_for(store, data, slot))
                        if answer.status_code in (200, 409):  # 409: it went in, the answer was lost
                            with lock:
                                submitted[person] = answer.status_code
                                if len(submitted) >= 20:
                                    half.set()
                            return
                except httpx.HTTPError:
                    continue
            raise AssertionError(f"{person} never got through")

        with ThreadPoolExecutor(12) as pool:
            futures = [pool.submit(participate, person) for person in people]
            assert half.wait(300)
            assert cpu_ticks(first[0]) > before[first[0]]  # it served its share
            os.kill(first[0], signal.SIGKILL)  # a third in: one server process dies without warning
            for future in futures:
                future.result()
        wait_for(lambda: len(server_processes(server.pid)) == 2 and not alive(first[0]), "a new server process")
        assert first[1] in server_processes(server.pid)  # the other one served on
        assert all(cpu_ticks(pid) > before[pid] for pid in first[1:])
        final = store.submissions()
        assert sorted(s.participant for s in final) == sorted(people)  # each exactly once
        assert len({s.slot for s in final}) == len(people)  # no slot for two people
        held_by = {}
        for person, slots in leases.items():
            assert len(slots) == 1, (person, slots)  # a participant kept their own slot across retries
            for slot in slots:
                assert held_by.setdefault(slot, person) == person  # and no slot was leased to two
    finally:
        server.terminate()
        server.wait(timeout=60)
    assert not any(alive(pid) for pid in first[1:])  # they end with the server


def test_several_processes_need_postgresql(big_batch, capsys):  # noqa: F811
    from cli.main import main

    assert main(["serve", str(big_batch), "--processes", "2"]) == 2
    assert "--processes 2 needs a PostgreSQL database (--db postgresql://...)" in capsys.readouterr().err
    assert main(["serve", str(big_batch), "--processes", "0"]) == 2
    assert "--processes must be 1 to 64, not 0" in capsys.readouterr().err


pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")
