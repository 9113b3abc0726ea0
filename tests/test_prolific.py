"""Prolific as a platform (`study.platforms.prolific`): the study's URL and request made from the
study file, publishing a draft (and only with --live a live study) against a fake of Prolific's
API that holds every request to the documented fields (`fake_prolific`), and a participant
arriving through Prolific's URL at the study server, leaving through Prolific's completion URL."""

import json
import shutil

import pytest

from core.errors import UserError
from fake_prolific import FakeProlific, study_problems
from test_pilot import batch  # noqa: F401 - the stimuli the server's tests share
from test_server_app import answers_for, page_data
from tests_helpers import chromium_driver, chromium_missing, pass_briefing, play_videos

SERVER = "https://study.example.org/rating"
PLATFORM = f'[platform]\nname = "prolific"\nserver_url = "{SERVER}"\nreward = "2.40"\nestimated_minutes = 12\n'


def prolific_study(small_corpus, extra=PLATFORM):
    from test_stimulus_set import make_study

    return make_study(small_corpus, "pilot_study", methods=("proposed", "manual"), per=1, extra=extra)


@pytest.fixture(scope="module")
def prolific_batch(batch, small_corpus, tmp_path_factory):  # noqa: F811
    from study.batch import build_batch
    from study.stimulus_set import build_stimuli

    out = tmp_path_factory.mktemp("prolific")
    study = prolific_study(small_corpus, PLATFORM + 'failed_check_code = "CHECKFAIL"\n')
    with pytest.MonkeyPatch.context() as patch:  # the pilot's renders, from its cache
        patch.setenv("GESTURE_STUDY_CACHE", str(batch.parent / "cache"))
        build_stimuli(study, out / "stimuli", progress=False, log=lambda *a: None)
    build_batch(study, out / "stimuli", 4, "https://example.org/s1", out / "batch")
    return out / "batch"


def test_the_batch_holds_the_draft_studys_request_as_prolific_documents_it(prolific_batch):
    from study.plan import load_plan
    from study.platforms.prolific import completion_code

    body = json.loads((prolific_batch / "prolific_study.json").read_text())
    assert study_problems(body) == []
    plan = load_plan(prolific_batch)
    assert body["external_study_url"] == (f"{SERVER}/start?PROLIFIC_PID={{{{%PROLIFIC_PID%}}}}"
                                          "&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}")
    assert body["total_available_places"] == 4 and body["reward"] == 240 and body["estimated_completion_time"] == 12
    assert body["prolific_id_option"] == "url_parameters" and body["peripheral_requirements"] == ["audio"]
    codes = {c["code_type"]: c for c in body["completion_codes"]}
    assert codes["COMPLETED"]["code"] == completion_code(plan) and codes["COMPLETED"]["code"].isalnum()
    assert codes["FAILED_ATTENTION_CHECK"] == {"code": "CHECKFAIL", "code_type": "FAILED_ATTENTION_CHECK",
                                               "actions": [{"action": "MANUALLY_REVIEW"}]}
    assert "filters" not in body


@pytest.mark.parametrize("line, says", [
    ('reward = "2.5"', 'reward = \'2.5\'; the reward in the account\'s currency as text, e.g. "2.50"'),
    ('server_url = "http://study.example.org"', "server_url = 'http://study.example.org'; the study server's public"),
    ('devices = "desktop, phone"', "devices = 'desktop, phone'; some of desktop, tablet, mobile"),
    ('completion_code = "no spaces"', "completion_code = 'no spaces'; 4 to 40 letters and digits"),
    ('estimated_minutes = 0', "estimated_minutes = 0; minutes, 1 to 1440"),
])
def test_settings_prolific_would_refuse_are_refused_in_the_study_file(small_corpus, line, says):
    base = '[platform]\nname = "prolific"\n'
    with pytest.raises(UserError) as err:
        prolific_study(small_corpus, base + line + "\n")
    assert says in str(err.value) and "[platform]" in str(err.value)


def publish(batch_folder, fake, live=False, keep_out=(), token=None):
    from study.plan import load_plan

    logged = []
    plan = load_plan(batch_folder)
    record = plan_platform(plan).publish(batch_folder, plan, live, fake.client(token), logged.append, list(keep_out))
    return record, logged


def plan_platform(plan):
    from study.platforms import get_platform

    return get_platform(plan.platform)


def test_publishing_makes_one_draft_and_goes_live_only_when_asked(prolific_batch, tmp_path):
    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    fake = FakeProlific()
    record, logged = publish(folder, fake)
    assert record["where"] == "draft" and list(fake.studies) == [record["study"]]
    assert fake.studies[record["study"]]["status"] == "UNPUBLISHED" and "draft" in logged[-1]
    assert json.loads((folder / "published.json").read_text())["study"] == record["study"]
    publish(folder, fake)  # again: nothing new
    assert len(fake.studies) == 1 and [r[0] for r in fake.requests].count("POST") == 1
    record, logged = publish(folder, fake, live=True)
    assert record["where"] == "live" and fake.studies[record["study"]]["status"] == "ACTIVE"
    assert fake.requests[-1] == ("POST", f"/api/v1/studies/{record['study']}/transition/", {"action": "PUBLISH"})
    assert all(problem == [] for problem in (study_problems(b) for m, p, b in fake.requests if p.endswith("studies/")
                                             and m == "POST"))


def test_a_run_that_died_before_recording_its_study_finds_it_instead_of_making_another(prolific_batch, tmp_path):
    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    fake = FakeProlific()
    record, _ = publish(folder, fake)
    (folder / "published.json").unlink()  # as if killed between Prolific's answer and the record
    again, logged = publish(folder, fake)
    assert again["study"] == record["study"] and len(fake.studies) == 1 and "found" in logged[0]


def test_past_participants_are_kept_out_by_the_accounts_block_list(prolific_batch, tmp_path):
    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    fake = FakeProlific()
    record, _ = publish(folder, fake, keep_out=["5f0c" + "1" * 20, "5f0c" + "2" * 20, "5f0c" + "1" * 20])
    assert fake.studies[record["study"]]["filters"] == [
        {"filter_id": "custom_blocklist", "selected_values": ["5f0c" + "1" * 20, "5f0c" + "2" * 20]}]
    fake.filters = [f for f in fake.filters if f["data_type"] != "ParticipantID"]  # an account without one
    shutil.copytree(prolific_batch, tmp_path / "c")
    with pytest.raises(UserError, match="lists no participant block list among this account's filters"):
        publish(tmp_path / "c", fake, keep_out=["5f0c" + "3" * 20])


def test_no_token_a_refused_token_and_no_server_url_are_one_line_each(prolific_batch, tmp_path, monkeypatch, capsys):
    from study.platforms.prolific import prolific_client

    from cli.main import main

    monkeypatch.delenv("PROLIFIC_TOKEN", raising=False)
    with pytest.raises(UserError, match="no Prolific API token: set PROLIFIC_TOKEN"):
        prolific_client()
    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    assert main(["batch", "publish", str(folder)]) == 2  # before any request is made
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("gesture-study: error:")]
    assert len(errors) == 1 and "no Prolific API token: set PROLIFIC_TOKEN" in errors[0]
    fake = FakeProlific()
    with pytest.raises(UserError, match=r"Prolific refused the token \(401\); make a new one and set PROLIFIC_TOKEN"):
        publish(folder, fake, token="ANOTHER")
    assert not (folder / "published.json").exists()
    fake = FakeProlific()
    fake.fail_next = 422
    with pytest.raises(UserError, match=r"Prolific refused GET studies/ \(422\)"):
        publish(folder, fake)
    plan = json.loads((folder / "batch.json").read_text())
    plan["platform_settings"]["server_url"] = ""
    (folder / "batch.json").write_text(json.dumps(plan))
    with pytest.raises(UserError, match=r"\[platform\] server_url is empty"):
        publish(folder, FakeProlific())


def arrive(client, pid="5f0c" + "a" * 20, study="6a1b" + "b" * 20, session="7c2d" + "c" * 20, headers=None, **more):
    return client.get("/start", params={"PROLIFIC_PID": pid, "STUDY_ID": study, "SESSION_ID": session, **more},
                      headers=headers)


def test_a_participant_comes_from_prolific_and_is_sent_back_with_the_completion_code(prolific_batch, tmp_path):
    from study.plan import load_plan
    from study.platforms.prolific import completion_code
    from test_server_app import serving

    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    code = completion_code(load_plan(folder))
    with serving(folder, local=False) as (client, store, _):
        # without Prolific's ids (a link passed around, a pilot's habit): no slot, a plain request to start there
        for params in ({}, {"PROLIFIC_PID": "x"}, {"PROLIFIC_PID": "<script>", "STUDY_ID": "s", "SESSION_ID": "t"}):
            page = client.get("/start", params=params)
            assert page.status_code == 400 and "through the study&#x27;s link on Prolific" in page.text
            assert "<script>" not in page.text
        assert store.progress()["held"] == 0
        from study.server.app import device_of
        assert [device_of(ua) for ua in ("Mozilla/5.0 (iPhone; CPU iPhone OS 18_0 like Mac OS X) Mobile/15E148",
                                         "Mozilla/5.0 (iPad; CPU OS 18_0 like Mac OS X)",
                                         "Mozilla/5.0 (Windows NT 10.0; Win64; x64) Chrome/150.0")] == \
            ["mobile", "tablet", "desktop"]
        # the study's devices (desktop, its default), said to a phone before any slot is taken
        phone = "Mozilla/5.0 (Linux; Android 14; Pixel 7) AppleWebKit/537.36 (KHTML, like Gecko) Chrome/150.0 Mobile Safari/537.36"
        page = arrive(client, headers={"User-Agent": phone})
        assert page.status_code == 403 and "runs on a desktop only, and this browser is on a mobile" in page.text
        assert store.progress()["held"] == 0
        page = arrive(client)
        assert page.status_code == 200 and "form-action 'self' https://app.prolific.com" in \
            page.headers["content-security-policy"]
        data = page_data(page.text)
        lease = store.lease_of_token(data["submit"]["values"]["token"])
        assert (lease.participant, lease.assignment, lease.details) == ("5f0c" + "a" * 20, "7c2d" + "c" * 20,
                                                                        {"task": "6a1b" + "b" * 20})
        assert page_data(arrive(client).text)["slot"] == data["slot"]  # a reload: the same slot
        answers = answers_for(store, data, lease.slot)
        done = client.post("/submit", data=answers)
        assert done.status_code == 303
        assert done.headers["location"] == f"https://app.prolific.com/submissions/complete?cc={code}"
        again = arrive(client)  # back from a redirect that failed: sent on again, nothing recorded twice
        assert again.status_code == 303 and again.headers["location"] == done.headers["location"]
        # failing the instructed-response item: the study's failed-check code, for review on Prolific
        page = arrive(client, pid="5f0c" + "d" * 20, session="7c2d" + "e" * 20)
        data = page_data(page.text)
        answers = answers_for(store, data, int(data["slot"]))
        right = load_plan(folder).slots[int(data["slot"])].design["checks"]["instructed"]["answer"]
        answers["check_instructed"] = str(1 if right != 1 else 2)
        failed = client.post("/submit", data=answers)
        assert failed.headers["location"] == "https://app.prolific.com/submissions/complete?cc=CHECKFAIL"
        subs = store.submissions()
    assert [(s.participant, s.task) for s in subs] == [("5f0c" + "a" * 20, "6a1b" + "b" * 20),
                                                       ("5f0c" + "d" * 20, "6a1b" + "b" * 20)]


def test_prolific_results_go_through_ingest_from_the_database_and_from_an_export(prolific_batch, tmp_path):
    from study.ingest import ingest
    from study.plan import load_plan
    from study.platforms import get_platform
    from study.submissions import page_fields
    from study.designs import get_design
    from test_server_app import serving

    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    with serving(folder, local=False) as (client, store, _):
        for k in range(3):
            data = page_data(arrive(client, pid=f"PID{k:021d}", session=f"S{k:023d}").text)
            assert client.post("/submit", data=answers_for(store, data, int(data["slot"]))).status_code == 303
        subs = store.submissions()
    from_db = ingest([], folder, tmp_path / "r1", db="")
    plan = load_plan(folder)
    export = get_platform("prolific").write_results(plan, subs, tmp_path / "export.csv",
                                                    page_fields(plan, get_design(plan.design), plan.slots[0]))
    assert get_platform("prolific").read_results([export])[0].answers == subs[0].answers
    from_file = ingest([export], folder, tmp_path / "r2")
    assert len(from_db.added) == len(from_file.added) == 3 and not from_db.problems and not from_file.problems
    assert (tmp_path / "r1" / "responses.csv").read_text() == (tmp_path / "r2" / "responses.csv").read_text()


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_a_participant_in_chromium_from_prolifics_link_to_its_completion_url(prolific_batch, tmp_path):
    """The whole way in a real browser: Prolific's link (its placeholders filled in as Prolific
    fills them), the page under the server's Content-Security-Policy, every video played, every
    row answered, the checks answered right, the submission, and the browser sent on to Prolific's
    completion URL with the study's code (a policy that held the form's redirect would stop it)."""
    from selenium.webdriver.common.by import By

    from study.plan import load_plan
    from study.platforms.prolific import completion_code, study_url
    from test_server_app import serving
    from tests_helpers import wait_for

    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    plan = load_plan(folder)
    with serving(folder, local=False) as (client, store, port):
        link = study_url(plan).replace(SERVER, f"http://127.0.0.1:{port}")
        link = link.replace("{{%PROLIFIC_PID%}}", "5f0c" + "9" * 20).replace("{{%STUDY_ID%}}", "6a1b" + "8" * 20)
        link = link.replace("{{%SESSION_ID%}}", "7c2d" + "7" * 20)
        driver = chromium_driver()
        script = lambda code, *args: driver.execute_script(code, *args)  # noqa: E731
        try:
            driver.get(link)
            pass_briefing(driver)
            lease = store.arrive("5f0c" + "9" * 20, "7c2d" + "7" * 20)[0]  # the participant's own lease, returned
            slot = plan.slots[lease.slot]
            checks = slot.design["checks"]
            for _ in range(40):
                page = driver.find_element(By.CSS_SELECTOR, "section.step.current")
                if page.get_attribute("data-kind") == "video":
                    play_videos(driver, page, rate=1)
                    for row in page.find_elements(By.CSS_SELECTOR, "div.item"):
                        row.find_elements(By.CSS_SELECTOR, "label.point span")[3].click()
                    for box in page.find_elements(By.TAG_NAME, "textarea"):
                        box.send_keys("calm and natural gestures")
                elif page.get_attribute("data-kind") in ("check", "sentence"):
                    right = {"check_instructed": checks["instructed"]["answer"],
                             **{f"check_word_{k}": q["answer"] for k, q in enumerate(checks.get("words", []))}}
                    for name, value in right.items():
                        script("const input = arguments[0].querySelector(`input[name='${arguments[1]}']"
                               "[value='${arguments[2]}']`); if (input) input.click();", page, name, str(value))
                button = driver.find_element(By.ID, "next")
                last = button.text == "Submit"
                button.click()
                if last:
                    break
            wait_for(lambda: driver.current_url.startswith("https://app.prolific.com/"), "the completion redirect", limit=120)
            assert driver.current_url == f"https://app.prolific.com/submissions/complete?cc={completion_code(plan)}"
            refused = [e["message"] for e in driver.get_log("browser") if "Content Security Policy" in e["message"]]
            assert refused == []
        finally:
            driver.quit()
        subs = store.submissions()
    assert len(subs) == 1 and subs[0].participant == "5f0c" + "9" * 20 and subs[0].task == "6a1b" + "8" * 20
    assert subs[0].answers["check_instructed"] == str(checks["instructed"]["answer"])


def test_the_study_templates_prolific_table_is_one_prolific_accepts(tmp_path):
    """`study init`'s file shows a Prolific [platform] in comments: uncommented in place of
    MTurk's, it loads, and its draft study is one the fake API takes."""
    from types import SimpleNamespace

    from study.platforms.prolific import study_request
    from study.study_file import default_study_text, load_study

    text = default_study_text()
    mturk, prolific = text.index("[platform]\n"), text.index("# [platform]\n")
    block = "\n".join(line[2:] for line in text[prolific:].splitlines() if line.startswith("# "))
    path = tmp_path / "study.toml"
    path.write_text(text[:mturk] + block + "\n")
    study = load_study(path)
    assert study.platform == "prolific" and study.platform_settings["estimated_minutes"] == 20
    plan = SimpleNamespace(platform_settings=study.platform_settings, study=study.name, batch_id="b" * 20,
                           published_slots=lambda: [0] * 60, briefing={"consent": "...", "clips": [{}]})
    request = study_request(plan)
    assert study_problems(request) == []
    assert [c["code_type"] for c in request["completion_codes"]] == ["COMPLETED", "NO_CONSENT", "INCOMPATIBLE_DEVICE"]


def test_a_lease_lasts_prolifics_time_limit_and_a_late_page_is_told_to_return(prolific_batch, tmp_path):
    """With `maximum_minutes`, a slot is held as long as Prolific lets the participant finish; a
    participant whose slot went to someone else after that is told in a page what to do (409),
    and nothing is recorded."""
    import time

    from test_server_app import serving

    folder = tmp_path / "b"
    shutil.copytree(prolific_batch, folder)
    plan = json.loads((folder / "batch.json").read_text())
    plan["platform_settings"]["maximum_minutes"] = 30
    (folder / "batch.json").write_text(json.dumps(plan))
    with serving(folder, local=False) as (client, store, _):
        data = page_data(arrive(client).text)
        lease = store.lease_of_token(data["submit"]["values"]["token"])
        assert lease.expires - lease.issued == pytest.approx(30 * 60)
        later, how = store.arrive("5f0c" + "f" * 20, "7c2d" + "f" * 20, now=time.time() + 31 * 60)
        assert (later.slot, how) == (lease.slot, "new")  # the slot went on once the time limit passed
        late = client.post("/submit", data=answers_for(store, data, lease.slot))
        assert late.status_code == 409 and "Your time for this task ran out" in late.text
        assert "on Prolific: &quot;Return&quot;" in late.text and late.headers["content-type"].startswith("text/html")
        assert store.submissions() == [] and store.recent_refusals()[0]["reason"].startswith("this page's slot went")
