"""The study server killed with kill -9 in the middle of submissions and started again: every
submission answered with success is in the database, none twice, and the rest go in when sent
again; every participant gets their own slot back, and one recorded whose answer never came gets
their end page (their code) when the browser sends the form again."""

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

from test_pilot import batch  # noqa: F401 - the fixtures the server's tests share
from test_server_app import answers_for, big_batch, page_data  # noqa: F401
from tests_helpers import browser

ROOT = Path(__file__).resolve().parents[1]


def start_server(folder: Path, port: int, db: str | None = None) -> subprocess.Popen:
    command = [sys.executable, "-m", "cli.main", "serve", str(folder), "--local", "--port", str(port)]
    process = subprocess.Popen(command + (["--db", db] if db else []), cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "PYTHONPATH": str(ROOT)})
    line = process.stdout.readline()  # printed once it listens
    assert line.startswith("serving "), line
    return process


def test_a_server_killed_mid_submission_loses_nothing_and_doubles_nothing(big_batch, tmp_path, database):  # noqa: F811
    from study.plan import load_plan
    from study.server.store import Store

    folder = tmp_path / "batch"
    shutil.copytree(big_batch, folder)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = start_server(folder, port, database)
    store = Store.open(load_plan(folder), database)
    base = f"http://127.0.0.1:{port}"
    forms = {}
    with httpx.Client(base_url=base, timeout=30, headers=browser(base)) as client:
        for n in range(40):
            data = page_data(client.get("/start", params={"participant": f"K{n}"}).text)
            forms[f"K{n}"] = answers_for(store, data, store.lease_of_token(data["submit"]["values"]["token"]).slot)
    succeeded, half = set(), threading.Event()

    def submit(person):
        try:
            with httpx.Client(base_url=base, timeout=30, headers=browser(base)) as own:
                if own.post("/submit", data=forms[person]).status_code == 200:
                    succeeded.add(person)
                    if len(succeeded) >= 15:
                        half.set()
        except httpx.HTTPError:
            pass  # the server died under it: the answer never came

    with ThreadPoolExecutor(8) as pool:
        futures = [pool.submit(submit, person) for person in forms]
        assert half.wait(120)  # a third of them answered: now kill it without warning
        server.send_signal(signal.SIGKILL)
        server.wait()
        for future in futures:
            future.result()
    recorded = {s.participant for s in store.submissions()}
    assert succeeded <= recorded  # every success answered is in the database
    assert len(recorded) < len(forms)  # and it died before all were in
    server = start_server(folder, port, database)
    try:
        with httpx.Client(base_url=base, timeout=30, headers=browser(base)) as client:
            for person, form in forms.items():
                again = page_data(client.get("/start", params={"participant": person}).text)
                if person not in recorded:  # their own lease back, the same token
                    assert again["submit"]["values"]["token"] == form["token"]
                    assert client.post("/submit", data=form).status_code == 200
                else:  # recorded, though their answer may have been lost: the end again, their code, not doubled
                    assert again == {}  # "already done": no page
                    resent = client.post("/submit", data=form)
                    assert resent.status_code == 200 and "Your answers are recorded as PILOT-" in resent.text
    finally:
        server.terminate()
        server.wait()
    final = store.submissions()
    assert sorted(s.participant for s in final) == sorted(forms)  # each once
    assert len({s.slot for s in final}) == len(forms)
