"""The study server over real HTTP (uvicorn on a free port, the limits of `study.server.run`): a
participant's arrival, page and submission, and what an attacker tries: replays, slot swaps,
forged tokens, forms from other sites, fields sent twice, oversized and slow requests, script in
every place a value can come back; 50 submissions at once, all recorded."""

import base64
import contextlib
import json
import re
import shutil
import socket
import threading
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from study.server import app as app_module
from study.server import run
from test_pilot import batch  # noqa: F401 - the module's batch fixture: two methods, one sentence each
from tests_helpers import browser, chromium_driver, chromium_missing, pass_briefing, wait_for


@pytest.fixture(scope="module")
def big_batch(batch, small_corpus, tmp_path_factory):  # noqa: F811
    """The same stimuli in a batch of 60 participants."""
    from study.batch import build_batch
    from test_stimulus_set import make_study

    study = make_study(small_corpus, "pilot_study", methods=("proposed", "manual"), per=1)
    out = tmp_path_factory.mktemp("big") / "batch"
    build_batch(study, batch.parent / "stimuli", 60, "https://example.org/s1", out)
    return out


@contextlib.contextmanager
def serving(folder, local=True, db=None, limits=None):
    """The study server of a batch folder on a free port, in this process: (an httpx client of
    it sending what a browser sends, its store, its port); `db`: its database's URL (None: SQLite
    in the folder); `limits`: how often an address may take a place (None: no limits, as the
    tests of one address arrive as many participants)."""
    import uvicorn

    from study.server.limits import NO_LIMITS

    app, store, token = run.build(folder, db, admin_token="ADMIN", local=local, limits=limits or NO_LIMITS)
    server = uvicorn.Server(run.config(app, "127.0.0.1", 0))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:  # the server's own flag, set once it listens (not a clock)
        thread.join(0.01)
    port = server.servers[0].sockets[0].getsockname()[1]
    try:
        base = f"http://127.0.0.1:{port}"
        with httpx.Client(base_url=base, timeout=30, headers=browser(base)) as client:
            yield client, store, port
    finally:
        server.should_exit = True
        thread.join()


@pytest.fixture
def served(request, batch, tmp_path, monkeypatch, database):  # noqa: F811
    """A pilot's server of a copy of the batch, on SQLite and on PostgreSQL (each test twice)."""
    monkeypatch.setattr(app_module, "BODY_SECONDS", 1.0)
    monkeypatch.setattr(run, "HEADER_SECONDS", 1.0)
    folder = tmp_path / "batch"
    shutil.copytree(request.getfixturevalue("big_batch") if "fifty" in request.node.name else batch, folder)
    with serving(folder, db=database) as running:
        yield running


def page_data(text: str) -> dict:
    found = re.search(r'<script id="page-data" type="application/octet-stream">([^<]*)</script>', text)
    return json.loads(base64.urlsafe_b64decode(found.group(1))) if found else {}


def answers_for(store, data: dict, slot: int) -> dict:
    """A complete, valid form for the page `data` describes, as an attentive participant's page
    would send it."""
    from study.designs import get_design
    from study.plan import load_plan

    plan = load_plan(store_folder(store))
    design = get_design(plan.design)
    form = {}
    for name, field in design.fields(plan, plan.slots[slot]).items():
        form[name] = {"choice": lambda: str(list(field.allowed)[-1]), "text": lambda: "smooth and human",
                      "number": lambda: "9.5", "int": lambda: "1"}[field.kind]()
    checks = plan.slots[slot].design.get("checks", {})  # answered right, as an attentive participant would
    if "instructed" in checks:
        form["check_instructed"] = str(checks["instructed"]["answer"])
    for k, question in enumerate(checks.get("words", [])):
        form[f"check_word_{k}"] = str(question["answer"])
    return {**form, "slot": str(slot), **data["submit"]["values"]}


def store_folder(store):
    return str(store.folder)


def db_arguments(store) -> list[str]:
    """`--db` as the command line gives this store's database: alone for the batch's SQLite file."""
    return ["--db"] + ([store.url] if store.url.startswith("postgresql") else [])


def test_a_participant_arrives_gets_a_slot_and_submits_once(served):
    client, store, _ = served
    first = client.get("/start", params={"participant": "P1"})
    assert first.status_code == 200
    csp = first.headers["content-security-policy"]
    nonce = re.search(r"'nonce-([^']+)'", csp).group(1)
    assert f'<script nonce="{nonce}">' in first.text and "default-src 'none'" in csp and "frame-ancestors 'none'" in csp
    assert first.headers["referrer-policy"] == "same-origin" and first.headers["x-content-type-options"] == "nosniff"
    data = page_data(first.text)
    assert data["submit"]["action"] == "/submit" and set(data["submit"]["values"]) == {"batch", "token"}
    again = page_data(client.get("/start", params={"participant": "P1"}).text)
    assert again["submit"]["values"]["token"] == data["submit"]["values"]["token"]  # their own lease back
    form = answers_for(store, data, store.lease_of_token(data["submit"]["values"]["token"]).slot)
    done = client.post("/submit", data=form)
    assert done.status_code == 200 and "Your answers are recorded as PILOT-" in done.text and "P1" not in done.text
    replay = client.post("/submit", data={**form, "v1_likeability_0": "1"})  # a second tab's other answers
    assert replay.status_code == 200 and replay.text == done.text  # sent on as the first was: never unpaid
    assert "Already done" in client.get("/start", params={"participant": "P1"}).text
    records = store.submissions()
    assert len(records) == 1 and records[0].participant == "P1" and records[0].answers["slot"] == form["slot"]
    assert "token" not in records[0].answers and records[0].answers["v1_likeability_0"] == form["v1_likeability_0"]
    assert store.progress()["refused"] == 0


def test_finished_pages_are_saved_with_the_lease_and_the_page_resumes_from_them(served):
    """`/progress` keeps the answers of the pages finished (only the page's own fields, a page
    number, the lease's token); the page served again resumes at the first page not finished with
    them; a save behind the last one changes nothing; after the submission a save is refused."""
    client, store, _ = served
    data = page_data(client.get("/start", params={"participant": "P-SAVE"}).text)
    assert "resume" not in data and data["progress"] == "/progress"
    token, lease = data["submit"]["values"]["token"], store.lease_of_token(data["submit"]["values"]["token"])
    form = answers_for(store, data, lease.slot)
    first = {k: v for k, v in form.items() if k.startswith("v1_")}
    base = {"token": token, "slot": form["slot"], "batch": form["batch"]}
    assert client.post("/progress", data={**base, "page": "2", **first}).status_code == 204
    assert client.post("/progress", data={**base, "page": "1"}).status_code == 204  # a tab behind: ignored
    again = page_data(client.get("/start", params={"participant": "P-SAVE"}).text)
    assert again["resume"] == {"page": 2, "answers": {"slot": form["slot"], "batch": form["batch"], **first}}
    assert store.progress_of(lease) == (2, {"slot": form["slot"], "batch": form["batch"], **first})
    for bad, says in ((dict(base, page="2", v99_x="1"), "not fields of this page: v99_x"),
                      (dict(base, page="two"), "page 'two' is not a page number"),
                      (dict(base, token="1.2.3", page="2"), "the form carries no token of this server")):
        refused = client.post("/progress", data=bad)
        assert refused.status_code in (400, 403) and refused.text == f"not recorded: {says}"
    assert client.post("/submit", data=form).status_code == 200
    late = client.post("/progress", data={**base, "page": "3"})
    assert late.status_code == 409 and late.text == "not recorded: this page's answers were recorded already"


def test_a_pilots_reload_without_an_id_keeps_its_participant_and_new_takes_the_next_slot(served):
    client, store, _ = served
    first = page_data(client.get("/start").text)["submit"]["values"]["token"]
    again = page_data(client.get("/start").text)["submit"]["values"]["token"]  # the browser's cookie
    assert store.lease_of_token(again) == store.lease_of_token(first)
    other = page_data(client.get("/start", params={"new": "1"}).text)["submit"]["values"]["token"]
    assert store.lease_of_token(other).slot != store.lease_of_token(first).slot
    assert client.cookies.get("pilot_participant") == store.lease_of_token(other).participant


def test_forged_swapped_and_foreign_forms_are_refused_and_logged(served):
    client, store, _ = served
    data = page_data(client.get("/start", params={"participant": "P2"}).text)
    token = data["submit"]["values"]["token"]
    lease = store.lease_of_token(token)
    form = answers_for(store, data, lease.slot)
    swapped = {**form, "slot": str(lease.slot + 1)}
    assert client.post("/submit", data=swapped).status_code == 403
    forged = {**form, "token": token[:-1] + ("0" if token[-1] != "0" else "1")}
    assert client.post("/submit", data=forged).text == "not recorded: the form carries no token of this server"
    foreign = client.post("/submit", data=form, headers={"Origin": "https://evil.example"})
    assert foreign.status_code == 403 and "this server's own pages" in foreign.text
    twice = client.post("/submit", content="&".join(f"{k}={v}" for k, v in form.items()) + "&slot=0",
                        headers={"Content-Type": "application/x-www-form-urlencoded"})
    assert twice.status_code == 400 and twice.text == "not recorded: a field sent twice: slot"
    impression = next(k for k in form if k.endswith("impression"))
    too_long = client.post("/submit", data={**form, impression: "x" * 2001})  # the page's box takes 2,000
    assert too_long.status_code == 400 and "2001 characters, more than the page's 2000" in too_long.text
    huge = client.post("/submit", data={**form, impression: "x" * 300_000})  # larger than any page sends
    assert huge.status_code == 413
    assert store.submissions() == []  # none of these recorded
    assert store.progress()["refused"] == 5  # the oversized one was turned away before it was read
    assert client.post("/submit", data=form).status_code == 200  # the real page still can


def test_no_value_comes_back_as_markup(served):
    client, store, _ = served
    script = "<script>alert(1)</script>"
    start = client.get("/start", params={"participant": script})
    assert script not in start.text
    data = page_data(start.text)
    form = {**answers_for(store, data, store.lease_of_token(data["submit"]["values"]["token"]).slot), "slot": script}
    refused = client.post("/submit", data=form)
    assert refused.headers["content-type"].startswith("text/plain") and refused.status_code == 403
    for path in (f"/{script}", f"/videos/{script}", "/start?participant=%3Cb%3E"):
        response = client.get(path)
        assert "<script>" not in response.text and "<b>" not in response.text, path


def test_oversized_and_slow_requests_are_dropped(served):
    client, store, port = served
    assert client.post("/submit", content=b"x" * (app_module.MAX_BODY + 1),
                       headers={"Content-Type": "application/x-www-form-urlencoded"}).status_code == 413
    with socket.create_connection(("127.0.0.1", port), timeout=30) as slow:  # announces 1,000,000 bytes, sends 6
        slow.sendall(b"POST /submit HTTP/1.1\r\nHost: x\r\nContent-Length: 1000000\r\n\r\nslot=0")
        assert slow.recv(4096).startswith(b"HTTP/1.1 413")
    with socket.create_connection(("127.0.0.1", port), timeout=30) as slow:  # a body that never arrives
        slow.sendall(b"POST /submit HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n\r\nslot=0")
        assert slow.recv(4096).startswith(b"HTTP/1.1 408")  # answered when the body's time is up
    with socket.create_connection(("127.0.0.1", port), timeout=30) as slow:  # headers that never end
        slow.sendall(b"GET /start HTTP/1.1\r\nHost: x\r\n")
        assert slow.recv(4096) == b""  # the server closed the connection
    with socket.create_connection(("127.0.0.1", port), timeout=30) as big:
        big.sendall(b"GET /start HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * (run.MAX_HEADERS + 10) + b"\r\n\r\n")
        assert big.recv(4096).startswith(b"HTTP/1.1 4")
    assert store.submissions() == []


def test_fifty_submissions_at_once_are_all_recorded(served):
    client, store, _ = served
    people = [f"C{i}" for i in range(50)]
    forms = []
    for person in people:
        data = page_data(client.get("/start", params={"participant": person}).text)
        forms.append(answers_for(store, data, store.lease_of_token(data["submit"]["values"]["token"]).slot))

    def submit(form):
        with httpx.Client(base_url=client.base_url, timeout=60, headers=client.headers) as own:
            return own.post("/submit", data=form).status_code

    with ThreadPoolExecutor(50) as pool:
        statuses = list(pool.map(submit, forms))
    assert statuses == [200] * len(forms)
    assert len(store.submissions()) == len(forms) == 50
    assert len({s.slot for s in store.submissions()}) == 50


def test_videos_come_with_byte_ranges_and_the_admin_page_needs_its_token(served, batch):  # noqa: F811
    client, store, _ = served
    from study.plan import load_plan

    name = next(iter(load_plan(batch).videos))
    part = client.get(f"/videos/{name}", headers={"Range": "bytes=0-99"})
    assert part.status_code == 206 and len(part.content) == 100 and part.headers["cache-control"].startswith("public")
    assert client.get("/videos/batch.json").status_code == 404
    assert client.get("/admin").status_code == 401
    assert client.get("/admin", headers={"Authorization": "Bearer wrong"}).status_code == 401
    progress = client.get("/admin", headers={"Authorization": "Bearer ADMIN"}).json()
    assert progress["slots"] == store.progress()["slots"] and progress["submissions"] == 0
    for route in ("/admin/exclusions", "/admin/export.csv"):
        assert client.get(route).status_code == 401 and client.get(route + "?token=ADMIN").status_code == 401


def test_the_admin_routes_show_each_slot_the_exclusions_to_come_and_export_everything(served, tmp_path):
    """Two participants done (one failing the instructed-response item), one holding a slot:
    the slots' states, the preview of the exclusion rules (as ingestion would apply them), and
    the export read back by ingestion as the database is."""
    from study.ingest import ingest
    from study.plan import load_plan

    client, store, _ = served
    plan = load_plan(store.folder)
    admin = {"Authorization": "Bearer ADMIN"}
    for person in ("GOOD", "CARELESS"):
        data = page_data(client.get("/start", params={"participant": person}).text)
        form = answers_for(store, data, int(data["slot"]))
        if person == "CARELESS":
            right = plan.slots[int(data["slot"])].design["checks"]["instructed"]["answer"]
            form["check_instructed"] = str(1 if right != 1 else 2)
        assert client.post("/submit", data=form).status_code == 200
    client.get("/start", params={"participant": "HOLDING"})
    client.post("/submit", data={"token": "forged"})
    states = client.get("/admin", headers=admin).json()
    assert [(s["state"], s["participant"]) for s in states["slot_states"]] == [
        ("done", "GOOD"), ("done", "CARELESS"), ("held", "HOLDING"), ("open", None)]
    assert states["recent_refusals"][0]["reason"] == "the form carries no token of this server"
    preview = {p["participant"]: p for p in client.get("/admin/exclusions", headers=admin).json()}
    assert sorted(preview) == ["CARELESS", "GOOD"]
    assert "failed the instructed-response item" in preview["CARELESS"]["reasons"]
    assert "failed the instructed-response item" not in preview["GOOD"]["reasons"]
    export = client.get("/admin/export.csv", headers=admin)
    assert export.headers["content-type"].startswith("text/csv") and "attachment" in export.headers["content-disposition"]
    (tmp_path / "export.csv").write_bytes(export.content)
    from_export = ingest([tmp_path / "export.csv"], store.folder, tmp_path / "r1")
    from_db = ingest([], store.folder, tmp_path / "r2", db=store.url if store.url.startswith("postgresql") else "")
    assert len(from_export.added) == len(from_db.added) == 2 and not from_export.problems
    for name in ("responses.csv", "participants.csv"):
        assert (tmp_path / "r1" / name).read_text() == (tmp_path / "r2" / name).read_text()
    import csv

    pseudonym = {r["assignment"]: r["participant"] for r in csv.DictReader(open(tmp_path / "r1" / "assignments.csv"))}
    verdict = {r["participant"]: r["reason"] for r in csv.DictReader(open(tmp_path / "r1" / "participants.csv"))}
    for entry in preview.values():  # the preview says what ingestion then decides, reason for reason
        assert "; ".join(entry["reasons"]) == verdict[pseudonym[entry["assignment"]]]


def test_the_terminal_shows_the_progress_as_it_changes(served):
    client, store, _ = served
    said = []
    last = run.report_progress(store, None, said.append)
    assert run.report_progress(store, last, said.append) == last  # nothing new: nothing printed
    client.get("/start", params={"participant": "PROGRESS"})
    run.report_progress(store, last, said.append)
    assert said == ["0 of 4 slots done, 0 held, 4 open; 0 submissions, 0 refused",
                    "0 of 4 slots done, 1 held, 3 open; 0 submissions, 0 refused"]


def test_serve_says_what_is_wrong_in_one_line(batch, tmp_path, capsys):  # noqa: F811
    from cli.main import main

    folder = tmp_path / "batch"
    shutil.copytree(batch, folder)
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        assert main(["serve", str(folder), "--port", str(port)]) == 2
        assert capsys.readouterr().err.strip().endswith(f"cannot listen on 127.0.0.1:{port} (Address already in use); "
                                                        "choose another --port or --host")
    assert main(["serve", str(folder), "--db", "mysql://u@h/d"]) == 2
    assert "the server keeps its data in SQLite or PostgreSQL" in capsys.readouterr().err
    assert main(["serve", str(tmp_path / "nowhere")]) == 2
    assert "no batch.json here" in capsys.readouterr().err


def test_what_the_server_recorded_is_ingested_once(served, tmp_path, capsys):
    from cli.main import main

    client, store, _ = served
    for person in ("I1", "I2"):
        data = page_data(client.get("/start", params={"participant": person}).text)
        form = answers_for(store, data, store.lease_of_token(data["submit"]["values"]["token"]).slot)
        assert client.post("/submit", data=form).status_code == 200
    batch_folder = store_folder(store)
    out = tmp_path / "responses"
    assert main(["responses", "ingest", "--batch", batch_folder, "--out", str(out), *db_arguments(store)]) == 0
    assert capsys.readouterr().out.strip().endswith("2 assignments added, 0 already there; 0 rows with problems")
    assert main(["responses", "ingest", "--batch", batch_folder, "--out", str(out), *db_arguments(store)]) == 0
    assert "0 assignments added, 2 already there" in capsys.readouterr().out
    import csv

    rows = list(csv.DictReader(open(out / "assignments.csv", newline="")))
    assert sorted(r["assignment"] for r in rows) == sorted(s.assignment for s in store.submissions())
    assert not any(person in (out / name).read_text() for person in ("I1", "I2")
                   for name in ("assignments.csv", "responses.csv", "participants.csv"))  # pseudonyms only
    assert main(["responses", "ingest", "--batch", batch_folder, "--out", str(out)]) == 2
    assert "nothing to ingest: give results files, or --db" in capsys.readouterr().err


def test_ingesting_a_batch_never_served_says_so(batch, tmp_path, capsys):  # noqa: F811
    from cli.main import main

    folder = tmp_path / "batch"
    shutil.copytree(batch, folder)
    assert main(["responses", "ingest", "--batch", str(folder), "--out", str(tmp_path / "r"), "--db"]) == 2
    assert "--db: " in capsys.readouterr().err and not (folder / "study.sqlite").exists()


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_the_served_page_runs_under_its_content_security_policy(served):
    """In Chromium: the page's own script runs (its first step and button are built), its videos
    load from the server, and the browser reports no Content-Security-Policy violation."""
    from selenium.webdriver.common.by import By

    client, _, _ = served
    driver = chromium_driver()
    try:
        driver.get(f"{client.base_url}/start?participant=BROWSER1")
        pass_briefing(driver)
        wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, "section.step.current .sentence"), "the page's script")
        wait_for(lambda: driver.execute_script(
            "var asked = Array.from(document.querySelectorAll('video[src]'));"
            "return asked.length > 0 && asked.every(v => v.readyState >= 1)"), "the videos asked for first")
        refused = [entry["message"] for entry in driver.get_log("browser") if "Content Security Policy" in entry["message"]]
        assert refused == []
    finally:
        driver.quit()


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_the_admin_page_in_a_browser_shows_the_slots_and_exclusions_once_given_the_token(served):
    """In Chromium: a wrong token is said to be wrong; the right one fills the tables (a
    participant's id with markup shown as text), under the page's own CSP."""
    from selenium.webdriver.common.by import By

    client, store, _ = served
    data = page_data(client.get("/start", params={"participant": "ADMIN_SEES_ME"}).text)
    assert client.post("/submit", data=answers_for(store, data, int(data["slot"]))).status_code == 200
    driver = chromium_driver()
    try:
        driver.get(f"{client.base_url}/admin/page")
        driver.find_element(By.ID, "token").send_keys("wrong")
        driver.find_element(By.CSS_SELECTOR, "#login button[type=submit]").click()
        wait_for(lambda: driver.find_element(By.ID, "error").text, "the refusal", limit=60)
        assert driver.find_element(By.ID, "error").text == "That is not the admin token."
        box = driver.find_element(By.ID, "token")
        box.clear()
        box.send_keys("ADMIN")
        driver.find_element(By.CSS_SELECTOR, "#login button[type=submit]").click()
        wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, "#slots tbody tr"), "the slots", limit=60)
        rows = [r.text for r in driver.find_elements(By.CSS_SELECTOR, "#slots tbody tr")]
        assert len(rows) == store.progress()["slots"] and rows[0].startswith("0 done ADMIN_SEES_ME")
        excluded = driver.find_elements(By.CSS_SELECTOR, "#exclusions tbody tr")
        assert len(excluded) == 1 and excluded[0].text.startswith("ADMIN_SEES_ME")
        assert driver.find_element(By.ID, "summary").text.startswith("1 of 4 slots done")
        assert driver.find_element(By.ID, "export").is_enabled()
        refused = [e["message"] for e in driver.get_log("browser") if "Content Security Policy" in e["message"]]
        assert refused == []
    finally:
        driver.quit()
