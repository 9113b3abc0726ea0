"""The collection path against what a forger, a resending browser and a careless operator do: CSV
files any spreadsheet opens safely in any locale, arrivals that cannot be forged cheaply, every
recorded participant sent on, secrets kept, and hostile ids unchanged through every route; over
real HTTP, on SQLite and on PostgreSQL where the server takes part."""

import csv
import io
import json
import os
import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import httpx
import pandas as pd
import pytest

from test_mturk_external import SANDBOX, external, mturk_arrival  # noqa: F401 - the ExternalQuestion batch
from test_pilot import batch  # noqa: F401 - the stimuli the server's tests share
from test_prolific import arrive, prolific_batch  # noqa: F401
from test_server_app import answers_for, big_batch, page_data, serving  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"[+-]?\d+(\.\d+)?([eE][+-]?\d+)?")
HOSTILE_TEXT = ["fine\r=1+1 more", "one\ntwo", "x\r\ny", "fine;=1+1;more", 'say "=2+2"', "\t=3", '=HYPERLINK("x")',
                "+1+1", "-x", "@SUM(A1)", "tab\t-2\t@x", "bell\x07esc\x1b", "ünïcödé 😀", "'=quoted", "1;-2",
                'q";=1+1', "a,\"=1\",b"]
HOSTILE_IDS = ["<script>alert(1)</script>", '=HYPERLINK("http://x")', "😀🎉", "W" * 300, "cr\rid", "lf\nid",
               "crlf\r\nid", "ls\u2028id", "ps\u2029id", "nel\x85id", "semi;=1+1", "nul\x00id", "  spaced  "]
STUDY = "6a1b" + "b" * 20  # the study id test_prolific's arrivals name


def formula_cells(text: str) -> list[tuple[str, str]]:
    """Cells of a CSV text a spreadsheet would run, read with `,`, `;` or a tab as the separator,
    both as a CSV reader reads it and cut at every separator and line break regardless of quotes."""
    found = []
    for sep in (",", ";", "\t"):
        cells = [cell for row in csv.reader(io.StringIO(text, newline=""), delimiter=sep) for cell in row]
        cells += [cell for line in re.split(r"\r\n|\r|\n", text) for cell in line.split(sep)]
        for cell in cells:
            bare = cell.lstrip('"')
            if bare[:1] in ("=", "+", "-", "@") and not NUMBER.fullmatch(bare.rstrip('"')):
                found.append((sep, cell))
    return found


def read_csv_text(text: str) -> list[dict]:
    from core.spreadsheet import spreadsheet_unsafe_row

    return [spreadsheet_unsafe_row(row) for row in csv.DictReader(io.StringIO(text, newline=""))]


def line_ends(text: str) -> set[str]:
    """The line ends between records (outside quotes)."""
    outside = re.sub(r'"(?:[^"]|"")*"', '""', text)
    return set(re.findall(r"\r\n|\r|\n", outside))


def text_fields(store, slot: int) -> list[str]:
    from study.designs import get_design
    from study.plan import load_plan

    plan = load_plan(store.folder)
    return [n for n, f in get_design(plan.design).fields(plan, plan.slots[slot]).items() if f.kind == "text"]


def test_the_shared_writer_round_trips_hostile_text_and_no_locale_sees_a_formula():
    from analysis.data import _spreadsheet_text, spreadsheet_csv
    from core.spreadsheet import csv_text, spreadsheet_safe, spreadsheet_unsafe

    for text in HOSTILE_TEXT + HOSTILE_IDS:
        assert spreadsheet_unsafe(spreadsheet_safe(text)) == text, text
    written = csv_text(["a", "b"], [{"a": t, "b": t[::-1]} for t in HOSTILE_TEXT])
    assert line_ends(written) == {"\r\n"} and formula_cells(written) == []
    assert [(r["a"], r["b"]) for r in read_csv_text(written)] == [(t, t[::-1]) for t in HOSTILE_TEXT]
    assert formula_cells("a,b\r\n" + 'fine;=1+1,"x\r=2"\r\n') != []  # the check itself sees the old file's cells
    table = pd.DataFrame({"method": HOSTILE_TEXT, "mean": [k / 3 for k in range(len(HOSTILE_TEXT))]})
    analysed = spreadsheet_csv(table)  # the analysis's own copy of the rule
    assert line_ends(analysed) == {"\r\n"} and formula_cells(analysed) == []
    back = _spreadsheet_text(pd.read_csv(io.StringIO(analysed, newline=""), keep_default_na=False))
    assert list(back["method"]) == HOSTILE_TEXT and back["mean"].round(12).tolist() == table["mean"].round(12).tolist()


def test_mturk_results_and_their_input_open_safely(batch, tmp_path):  # noqa: F811
    from study.platforms.mturk import MTURK
    from study.plan import load_plan
    from study.submissions import Submission
    from test_ingest import answers

    plan = load_plan(batch)
    subs = [Submission(participant=worker, assignment=f"A{k}", task="HIT", started="2026-12-25T09:00:00+00:00",
                       submitted="2026-12-25T09:10:00+00:00", seconds=600.0,
                       answers={**answers(plan, 0), "v1_impression": HOSTILE_TEXT[k % len(HOSTILE_TEXT)]})
            for k, worker in enumerate(HOSTILE_IDS)]
    path = MTURK.write_results(plan, subs, tmp_path / "r.csv", list(subs[0].answers))
    text = path.read_bytes().decode("utf-8")
    assert line_ends(text) == {"\r\n"} and formula_cells(text) == []
    back = MTURK.read_results([path])
    assert [(s.participant, s.answers["v1_impression"], s.problem) for s in back] == \
        [(s.participant, s.answers["v1_impression"], None) for s in subs]
    assert line_ends((batch / "input.csv").read_bytes().decode()) == {"\r\n"}


def test_hostile_answers_leave_the_server_and_every_ingest_table_as_they_came(big_batch, tmp_path, database):  # noqa: F811
    """A lone CR, a `;` before a formula, quotes, tabs and emoji in the answers: the admin export,
    and every table an ingest of it writes, reads back exactly and shows no formula in any locale."""
    from study.ingest import ingest

    folder = tmp_path / "batch"
    shutil.copytree(big_batch, folder)
    sent = {}
    with serving(folder, db=database) as (client, store, _):
        texts = list(HOSTILE_TEXT)
        person = 0
        while texts:
            data = page_data(client.get("/start", params={"participant": f"H{person}"}).text)
            slot = store.lease_of_token(data["submit"]["values"]["token"]).slot
            form = answers_for(store, data, slot)
            for name in text_fields(store, slot):
                form[name] = texts.pop() if texts else "plain"
            assert client.post("/submit", data=form).status_code == 200
            sent[form["slot"]] = form
            person += 1
        export = client.get("/admin/export.csv", headers={"Authorization": "Bearer ADMIN"})
    text = export.content.decode("utf-8")
    assert line_ends(text) == {"\r\n"} and formula_cells(text) == []
    rows = read_csv_text(text)
    assert len(rows) == len(sent)
    for row in rows:
        form = sent[row["answer.slot"]]
        assert {k: row["answer." + k] for k in form if k != "token"} == {k: v for k, v in form.items() if k != "token"}
    (tmp_path / "export.csv").write_bytes(export.content)
    done = ingest([tmp_path / "export.csv"], folder, tmp_path / "responses")
    assert len(done.added) == len(sent) and done.problems == []
    for name in ("responses.csv", "assignments.csv", "participants.csv", "problems.csv"):
        written = (tmp_path / "responses" / name).read_bytes().decode("utf-8")
        assert line_ends(written) <= {"\r\n"} and formula_cells(written) == [], name
    kept = {r["slot"]: json.loads(r["answers"]) for r in read_csv_text((tmp_path / "responses" / "assignments.csv")
                                                                          .read_bytes().decode())}
    for slot, form in sent.items():
        for name in text_fields(store, int(slot)):
            assert kept[slot][name] == form[name]


def test_a_form_without_this_servers_origin_is_refused(served_pilot):
    client, store = served_pilot
    data = page_data(client.get("/start", params={"participant": "O1"}).text)
    form = answers_for(store, data, store.lease_of_token(data["submit"]["values"]["token"]).slot)
    headers = {k: v for k, v in client.headers.items() if k.lower() != "origin"}
    for origin in (None, "null", "https://evil.example"):  # none; a sandboxed frame of another site; another site
        answer = httpx.post(f"{client.base_url}/submit", data=form,
                            headers={**headers, **({"Origin": origin} if origin else {})})
        assert (answer.status_code, answer.text) == (403, "not recorded: submissions come from this server's own pages")
    assert store.submissions() == [] and store.progress()["refused"] == 3
    assert client.post("/submit", data=form).status_code == 200


def test_bad_utf8_and_nul_are_refused_and_logged_on_either_database(served_pilot):
    client, store = served_pilot
    data = page_data(client.get("/start", params={"participant": "U1"}).text)
    slot = store.lease_of_token(data["submit"]["values"]["token"]).slot
    form = answers_for(store, data, slot)
    impression = text_fields(store, slot)[0]
    body = "&".join(f"{k}={v}" for k, v in form.items() if k != impression)
    for bad, says in (("nat%ff%feral", "could not be read"), ("%ED%A0%80", "could not be read"),
                      ("nat%00ural", "NUL character")):
        answer = client.post("/submit", content=f"{body}&{impression}={bad}",
                             headers={"Content-Type": "application/x-www-form-urlencoded"})
        assert answer.status_code == 400 and says in answer.text, bad
    forged = client.post("/submit", content=f"token=1.2.3&{impression}=a%00b",
                         headers={"Content-Type": "application/x-www-form-urlencoded"})
    assert forged.status_code == 400  # no 500 on PostgreSQL, whose text holds no NUL
    store.refuse("/submit", "a reason", "a\x00detail")  # the log itself takes a NUL
    assert store.submissions() == [] and store.progress()["refused"] == 5
    assert store.recent_refusals(1)[0]["reason"] == "a reason"
    assert client.post("/submit", data=form).status_code == 200
    assert store.submissions()[0].answers[impression] == form[impression]


def test_a_resend_or_a_second_tab_after_recording_gets_the_end_again(prolific_batch, tmp_path, database):  # noqa: F811
    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    with serving(folder, local=False, db=database) as (client, store, _):
        data = page_data(arrive(client).text)
        form = answers_for(store, data, store.lease_of_token(data["submit"]["values"]["token"]).slot)
        first = client.post("/submit", data=form)
        again = client.post("/submit", data=form)  # the browser resends after the answer was lost
        other_tab = client.post("/submit", data={**form, "v1_likeability_0": "1"})
        assert first.status_code == again.status_code == other_tab.status_code == 303
        assert first.headers["location"] == again.headers["location"] == other_tab.headers["location"]
        left = client.post("/leave", data={**{k: form[k] for k in ("token", "slot")}, "reason": "no_consent"})
        assert left.headers.get("location") == first.headers["location"]  # recorded: never "left" after it
        assert len(store.submissions()) == 1 and store.progress()["left"] == {"no_consent": 0, "screened_out": 0}


def test_prolific_arrivals_are_held_to_the_published_study_and_limited_per_address(prolific_batch, tmp_path,  # noqa: F811
                                                                                    database):
    from study.server.limits import ArrivalLimits

    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    (folder / "published.json").write_text(json.dumps({"where": "live", "study": STUDY}))
    limits = ArrivalLimits(per_address=2, per_minute=0)
    with serving(folder, local=False, db=database, limits=limits) as (client, store, _):
        def held():
            return store.progress()["held"]

        for hostile in HOSTILE_IDS:  # no platform makes such ids: a page saying where to start, no place taken
            for key in ("pid", "session"):
                page = arrive(client, **{key: hostile})
                assert page.status_code == 400 and "start the study there" in page.text, (key, hostile)
        other = arrive(client, study="6a1bOTHERSTUDY")
        assert other.status_code == 400 and "not this study&#x27;s link on Prolific" in other.text and held() == 0
        twice = client.get(f"/start?PROLIFIC_PID=P1&PROLIFIC_PID=P2&STUDY_ID={STUDY}&SESSION_ID=S1")
        assert twice.status_code == 400 and "names PROLIFIC_PID twice" in twice.text and held() == 0
        assert client.head("/start", params={"PROLIFIC_PID": "P1", "STUDY_ID": STUDY, "SESSION_ID": "S1"}) \
            .status_code == 200 and held() == 0
        script = arrive(client, pid="P1", session="S1", headers={"Accept": "*/*"})
        assert script.status_code == 400 and "open this page in a web browser" in script.text.lower() and held() == 0
        there = {"X-Forwarded-For": "203.0.113.5"}
        assert [arrive(client, pid=f"P{k}", session=f"S{k}", headers=there).status_code for k in (1, 2)] == [200, 200]
        full = arrive(client, pid="P3", session="S3", headers=there)
        assert full.status_code == 429 and "from your network" in full.text and int(full.headers["retry-after"]) > 0
        assert held() == 2
        assert arrive(client, pid="P1", session="S1", headers=there).status_code == 200  # a reload: their own place
        assert arrive(client, pid="P3", session="S3", headers={"X-Forwarded-For": "198.51.100.7"}).status_code == 200
        reused = arrive(client, pid="P4", session="S1", headers={"X-Forwarded-For": "198.51.100.8"})
        assert reused.status_code == 409 and "belongs to another participant" in reused.text and held() == 3
        assert client.get("/start/").status_code == 404 and "location" not in client.get("/start/").headers
    crowded = ArrivalLimits(per_address=0, per_minute=1)
    with serving(folder, local=False, db=database, limits=crowded) as (client, store, _):
        assert arrive(client, pid="P5", session="S5").status_code == 200
        crowd = arrive(client, pid="P6", session="S6", headers={"X-Forwarded-For": "192.0.2.9"})
        assert crowd.status_code == 429 and "at once" in crowd.text


def test_an_mturk_worker_who_accepts_again_submits_the_latest_assignment(external, database):  # noqa: F811
    with serving(external, local=False, db=database) as (client, store, _):
        first = page_data(mturk_arrival(client, assignment="ASSIGNFIRST1", site=SANDBOX).text)
        second = page_data(mturk_arrival(client, assignment="ASSIGNSECOND2", site="https://www.mturk.com").text)
        lease = store.lease_of_token(second["submit"]["values"]["token"])
        assert first["slot"] == second["slot"] and lease.assignment == "ASSIGNSECOND2"
        assert lease.details["turkSubmitTo"] == "https://www.mturk.com"
        end = client.post("/submit", data=answers_for(store, second, lease.slot))
        assert 'action="https://www.mturk.com/mturk/externalSubmit"' in end.text
        assert 'name="assignmentId" value="ASSIGNSECOND2"' in end.text
        assert [s.assignment for s in store.submissions()] == ["ASSIGNSECOND2"]


def test_wrong_admin_tokens_are_limited_per_address(served_pilot_limited):
    client, _ = served_pilot_limited
    wrong = [client.get("/admin", headers={"Authorization": "Bearer WRONG"}).status_code for _ in range(3)]
    assert wrong == [401, 401, 401]
    locked = client.get("/admin", headers={"Authorization": "Bearer ADMIN"})  # even the right one, for a while
    assert locked.status_code == 429 and "too many wrong admin tokens" in locked.text
    assert int(locked.headers["retry-after"]) > 0
    elsewhere = client.get("/admin", headers={"Authorization": "Bearer ADMIN", "X-Forwarded-For": "198.51.100.1"})
    assert elsewhere.status_code == 200


def start_serve(folder, token: str) -> subprocess.Popen:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return subprocess.Popen([sys.executable, "-m", "cli.main", "serve", str(folder), "--local", "--port", str(port)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT), "GESTURE_STUDY_ADMIN_TOKEN": token})


def test_a_given_admin_token_is_never_printed_and_a_weak_one_is_refused(batch, tmp_path):  # noqa: F811
    from study.server.run import token_bits

    assert (token_bits("aaaa"), token_bits("abcd"), round(token_bits("change-me"))) == (0.0, 8.0, 27)
    folder = tmp_path / "batch"
    shutil.copytree(batch, folder)
    weak = start_serve(folder, "change-me")
    out, err = weak.communicate(timeout=120)
    assert weak.returncode == 2 and out == ""
    assert err.strip().splitlines() == ["gesture-study: error: GESTURE_STUDY_ADMIN_TOKEN is too weak to guard the admin routes "
                                        "(9 characters, about 27 bits); give one of at least 24 characters and 100 "
                                        "bits, e.g. $(openssl rand -hex 24), or leave it unset for a new one at "
                                        "each start"]
    strong = "9f2c1d7e4b8a6f3e0d5c2b9a8f7e6d5c"
    server = start_serve(folder, strong)
    try:
        line = server.stdout.readline()
        assert line.startswith("serving ") and "admin token from GESTURE_STUDY_ADMIN_TOKEN" in line and strong not in line
    finally:
        server.terminate()
        rest, errors = server.communicate(timeout=60)
    assert strong not in rest + errors


def test_the_database_file_is_its_owners_only(batch, tmp_path):  # noqa: F811
    from study.plan import load_plan
    from study.server.store import Store

    folder = tmp_path / "batch"
    shutil.copytree(batch, folder)
    old = os.umask(0o022)
    try:
        store = Store.open(load_plan(folder))
        store.arrive("P1", "A1")  # the WAL and its index exist once something was written
    finally:
        os.umask(old)
    made = [p for p in folder.iterdir() if p.name.startswith("study.sqlite")]
    assert {p.name for p in made} >= {"study.sqlite", "study.sqlite-wal"}
    assert {p.name: oct(p.stat().st_mode & 0o777) for p in made} == {p.name: "0o600" for p in made}
    store.engine.dispose()
    os.chmod(folder / "study.sqlite", 0o644)  # a database made by an older version is made private on opening
    Store.open(load_plan(folder)).engine.dispose()
    assert oct((folder / "study.sqlite").stat().st_mode & 0o777) == "0o600"


def test_the_database_and_its_export_agree_and_an_edited_export_row_is_refused(batch, tmp_path, database):  # noqa: F811
    from study.ingest import ingest

    folder = tmp_path / "batch"
    shutil.copytree(batch, folder)
    with serving(folder, db=database) as (client, store, _):
        for person in ("E1", "E2"):
            data = page_data(client.get("/start", params={"participant": person}).text)
            form = answers_for(store, data, store.lease_of_token(data["submit"]["values"]["token"]).slot)
            form = {k: v for k, v in form.items() if not k.endswith("_watched")}  # optional: not sent by older pages
            assert client.post("/submit", data=form).status_code == 200
        export = client.get("/admin/export.csv", headers={"Authorization": "Bearer ADMIN"}).content
    (tmp_path / "export.csv").write_bytes(export)
    db = [store.url] if store.url.startswith("postgresql") else [""]
    first = ingest([], folder, tmp_path / "responses", db=db[0])
    second = ingest([tmp_path / "export.csv"], folder, tmp_path / "responses")
    assert (len(first.added), first.problems) == (2, []) and (len(second.already), second.problems) == (2, [])
    rows = list(csv.DictReader(io.StringIO(export.decode(), newline="")))
    assert all(re.fullmatch(r"[0-9a-f]{32}", r["check"]) for r in rows)
    rows[1]["answer.slot"] = rows[0]["answer.slot"]  # relabelled in a spreadsheet
    with open(tmp_path / "edited.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    edited = ingest([tmp_path / "edited.csv"], folder, tmp_path / "fresh")
    assert len(edited.added) == 1 and [(p["row"], p["column"]) for p in edited.problems] == [(3, "check")]
    assert "differ from what the study server exported" in edited.problems[0]["reason"]


def test_hostile_ids_go_through_every_ingest_route_top_up_and_block_list_unchanged(batch, prolific_batch,  # noqa: F811
                                                                                    tmp_path):
    """Markup, formula text, emoji, 300 characters, CR, LF, U+2028/2029/0085 and NUL as platform ids:
    an MTurk results file, the server's export, and (but NUL, which PostgreSQL's text holds not)
    the database, ingested twice each; a top-up; the Prolific block list of that top-up."""
    from study.ingest import ingest, past_participants, read_people
    from study.plan import load_plan
    from study.platforms.export import write_export
    from study.platforms.mturk import MTURK
    from study.platforms.prolific import study_request
    from study.server.store import Store
    from study.submissions import Submission
    from study.topup import top_up
    from test_ingest import answers

    folder = tmp_path / "batch"
    shutil.copytree(batch, folder)
    plan = load_plan(folder)
    mturk_ids = ["<script>alert(1)</script>", "W" * 300, "nul\x00id", "ls\u2028id", "  spaced  "]
    export_ids = ["cr\rid", "lf\nid", "crlf\r\nid", "ps\u2029id"]
    db_ids = ["nel\x85id", "semi;=1+1", "😀🎉", '=HYPERLINK("http://x")']  # no NUL: PostgreSQL's text holds none
    assert set(mturk_ids + export_ids + db_ids) == set(HOSTILE_IDS)

    def failed(slot):  # the instructed item answered wrong: everyone excluded, so the top-up asks every slot again
        right = plan.slots[slot].design["checks"]["instructed"]["answer"]
        return {**answers(plan, slot), "check_instructed": "1" if right != 1 else "2"}

    def subs(ids, prefix):
        return [Submission(participant=person, assignment=f"{prefix}{k}", answers=failed(k % 4), seconds=60.0,
                           started="2026-12-25T09:00:00+00:00", submitted="2026-12-25T09:01:00+00:00")
                for k, person in enumerate(ids)]

    MTURK.write_results(plan, subs(mturk_ids, "M"), tmp_path / "mturk.csv", list(answers(plan, 0)))
    write_export(subs(export_ids, "X"), tmp_path / "export.csv", list(answers(plan, 0)))
    store = Store.open(plan)
    for k, person in enumerate(db_ids):
        lease, _ = store.arrive(person, f"D{k}")
        store.record(lease, failed(lease.slot), "local")
    everyone = set(mturk_ids) | set(export_ids) | set(db_ids)
    for _ in range(2):  # a later ingest into the batch reads what the first wrote
        for results, db in (([tmp_path / "mturk.csv"], None), ([tmp_path / "export.csv"], None), ([], "")):
            done = ingest(results, folder, tmp_path / "responses", db=db)
            assert done.problems == [], done.problems
    assert past_participants(folder) == everyone
    assert not any(set(line) & {"\u2028", "\u2029", "\x85", "\r"} for line in
                   (folder / ".past_workers").read_text(encoding="utf-8").split("\n"))
    top_up(folder, tmp_path / "responses", tmp_path / "topup")
    assert set(read_people(tmp_path / "topup" / ".keep_out")) == everyone
    prolific = load_plan(prolific_batch)  # the block list a Prolific top-up's draft study carries
    blocked = study_request(prolific, read_people(tmp_path / "topup" / ".keep_out"))["filters"][0]["selected_values"]
    assert set(blocked) == everyone
    from study.batch_folder import PRIVATE

    private = [path for folder_ in (folder, tmp_path / "topup") for path in folder_.iterdir() if path.name in PRIVATE]
    assert {p.name for p in private} == set(PRIVATE)  # the database, the key, the ids taken part, the keep-out list
    assert {oct(p.stat().st_mode & 0o777) for p in private} == {"0o600"}
    old = tmp_path / "old_list"  # a list an older version wrote: plain ids, the others JSON with U+2028 raw
    old.write_text('PLAIN1\n"two words"\n"ls\u2028id"\n', encoding="utf-8")
    assert read_people(old) == ["PLAIN1", "two words", "ls\u2028id"]


@pytest.fixture
def served_pilot(batch, tmp_path, database):  # noqa: F811
    folder = tmp_path / "batch"
    shutil.copytree(batch, folder)
    with serving(folder, db=database) as (client, store, _):
        yield client, store


@pytest.fixture
def served_pilot_limited(batch, tmp_path):  # noqa: F811
    from study.server.limits import ArrivalLimits

    folder = tmp_path / "batch"
    shutil.copytree(batch, folder)
    with serving(folder, limits=ArrivalLimits(per_address=0, per_minute=0, wrong_tokens=3)) as (client, store, _):
        yield client, store
