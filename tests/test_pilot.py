"""The pilot server: only the batch's own files, checked submissions in the platform's results
format (MTurk's here), broken ones kept aside; and the whole page in a real browser (Chromium
through Selenium)."""

import csv
import json
import shutil
import threading
import time
import urllib.error
import urllib.parse
import urllib.request

import pytest

from study.pilot import MAX_BODY, Pilot, make_server
from tests_helpers import chromium_driver, chromium_missing, wait_for


@pytest.fixture(scope="module")
def batch(small_corpus, tmp_path_factory):
    import os

    from study.batch import build_batch
    from study.stimulus_set import build_stimuli
    from test_stimulus_set import make_study

    folder = tmp_path_factory.mktemp("pilot")
    old = os.environ.get("GESTURE_STUDY_CACHE")
    os.environ["GESTURE_STUDY_CACHE"] = str(folder / "cache")
    try:
        study = make_study(small_corpus, "pilot_study", methods=("proposed", "manual"), per=1)
        build_stimuli(study, folder / "stimuli", progress=False, log=lambda *a: None)
        build_batch(study, folder / "stimuli", 4, "https://example.org/s1", folder / "batch")
    finally:
        os.environ.pop("GESTURE_STUDY_CACHE") if old is None else os.environ.update(GESTURE_STUDY_CACHE=old)
    return folder / "batch"


@pytest.fixture
def server(batch, tmp_path):
    copy = tmp_path / "batch"
    shutil.copytree(batch, copy)
    pilot = Pilot(copy)
    httpd = make_server(pilot, 0)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield pilot, f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


def get(url):
    try:
        with urllib.request.urlopen(url, timeout=10) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as err:
        return err.code, err.read()


def post(url, fields=None, body=None):
    data = body if body is not None else urllib.parse.urlencode(fields).encode()
    request = urllib.request.Request(url + "/submit", data=data, method="POST")
    return get(request)


def full_answers(pilot, slot=0):
    plan_slot = pilot.plan.slots[slot]
    answers = {}
    for name, field in pilot.design.fields(pilot.plan, plan_slot).items():
        answers[name] = {"choice": lambda: str(list(field.allowed)[-1]), "text": lambda: "smooth and human",
                         "number": lambda: "9.5", "int": lambda: "1"}[field.kind]()
    answers["slot"], answers["assignmentId"] = str(slot), "A-TEST-1"
    return answers


def test_only_the_batchs_own_files_are_served(server):
    pilot, url = server
    assert get(url + "/")[0] == 200 and get(url + "/slot/0")[0] == 200
    video = next(iter(pilot.plan.videos))
    status, body = get(url + "/videos/" + video)
    assert status == 200 and body[4:8] == b"ftyp"
    for path in ("/videos/../batch.json", "/videos/%2e%2e/batch.json", "/batch.json", "/slot/99", "/slot/-1",
                 "/videos/" + pilot.plan.videos[video], "/../../etc/passwd", "/questions/slot0000.xml"):
        assert get(url + path)[0] == 404, path


def test_submissions_are_checked_recorded_or_kept_aside(server):
    pilot, url = server
    status, body = post(url, full_answers(pilot))
    assert status == 200 and b"recorded as A-TEST-1" in body
    rows = list(csv.DictReader(open(pilot.results, newline="")))
    assert len(rows) == 1 and rows[0]["AssignmentId"] == "A-TEST-1" and rows[0]["Input.slot"] == "0"
    assert rows[0]["Answer.check_instructed"] == "5" and rows[0]["AssignmentStatus"] == "Submitted"
    assert list(rows[0])[:3] == ["HITId", "HITTypeId", "Title"] and "Answer.v1_anthropomorphism_0" in rows[0]
    broken = full_answers(pilot)
    broken["v1_likeability_2"] = "7"
    status, body = post(url, broken)
    assert status == 400 and b"v1_likeability_2: '7' is not one of the choices" in body
    missing = full_answers(pilot)
    del missing["v2_correlation_1"]
    assert post(url, missing)[0] == 400
    assert post(url, body=b"x" * (MAX_BODY + 10))[0] == 413
    odd = {"check_instructed": "inf", "v1_plays": "1.5", "v1_seconds": "nan", "slot": "-1", "v2_plays": "1e400"}
    for name, value in odd.items():  # each answered with an error and kept, none recorded
        assert post(url, {**full_answers(pilot), name: value})[0] == 400, name
    reasons = sorted(json.loads(p.read_text())["reason"] for p in pilot.rejected.iterdir())
    assert len(reasons) == 3 + len(odd) and any("is not one of the choices" in r for r in reasons)
    assert any("slot: '-1' is no slot of this batch" in r for r in reasons)
    assert any("v2_correlation_1: missing" in r for r in reasons) and any("over" in r for r in reasons)
    assert len(list(csv.DictReader(open(pilot.results, newline="")))) == 1  # nothing broken in the results


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_a_participant_in_a_real_browser(server):
    """A participant's whole task: the questions locked until the video has played to its end at
    its normal speed (a 16x rate is undone), points chosen by their numbers and by the words beside
    them, the open row named and marked until it is answered, the end page; then the row in
    results.csv with the seconds each video played."""
    from selenium.webdriver.common.by import By

    pilot, url = server
    driver = chromium_driver()
    script = lambda code, *args: driver.execute_script(code, *args)  # noqa: E731
    try:
        driver.get(url + "/slot/1?assignmentId=A-BROWSER")
        shown = driver.find_element(By.CSS_SELECTOR, "section.step.current .sentence").text
        assert shown[0].isupper() and shown.endswith(".")  # the corpus's lowercase text, as a sentence
        videos_seen = 0
        for _ in range(60):
            page = driver.find_element(By.CSS_SELECTOR, "section.step.current")
            kind = page.get_attribute("data-kind")
            if kind == "video":
                fieldset = page.find_element(By.TAG_NAME, "fieldset")
                video = page.find_element(By.TAG_NAME, "video")
                instruction = page.find_element(By.CLASS_NAME, "instruction")
                assert instruction.rect["y"] < video.rect["y"]  # said before the video, not under it
                assert video.rect["y"] + video.rect["height"] <= script("return window.innerHeight")
                assert fieldset.get_attribute("disabled") is not None  # locked before the video has played
                driver.find_element(By.ID, "next").click()
                below = page.find_element(By.CLASS_NAME, "video-error")
                assert below.text == "Please play the video to its end first."
                assert 0 <= below.rect["y"] - (video.rect["y"] + video.rect["height"]) < 60  # beside the video
                script("arguments[0].currentTime = arguments[0].duration - 0.5;", video)  # no skipping
                script("arguments[0].muted = true; arguments[0].playbackRate = 16; arguments[0].play();", video)
                wait_for(lambda: page.get_attribute("data-ended") == "1", "the video's end")
                assert script("return arguments[0].playbackRate", video) == 1 and fieldset.get_attribute("disabled") is None
                assert not below.text  # the message went with what it asked for
                videos_seen += 1
                rows = page.find_elements(By.CSS_SELECTOR, "div.item")
                assert len(rows) == 13
                rows[0].find_element(By.CSS_SELECTOR, "label.anchor.low").click()  # the words choose their point
                for k, row in enumerate(rows[1:], start=2):
                    if k != 4:
                        row.find_elements(By.CSS_SELECTOR, "label.point span")[videos_seen % 5].click()  # the number
                page.find_element(By.TAG_NAME, "textarea").send_keys("natural, with the words")
                driver.find_element(By.ID, "next").click()
                assert driver.find_element(By.ID, "error").text == "Please answer row 4 (marked in red)."
                assert "open" in rows[3].get_attribute("class") and rows[3].find_element(By.CLASS_NAME, "row-error")
                rows[3].find_elements(By.CSS_SELECTOR, "label.point")[2].click()
                assert driver.find_element(By.ID, "error").text == "" and "open" not in rows[3].get_attribute("class")
            elif kind == "check":
                page.find_elements(By.CSS_SELECTOR, "label.point, label.option")[1].click()
            next_button = driver.find_element(By.ID, "next")
            last = next_button.text == "Submit"
            next_button.click()
            if last:
                break
        wait_for(lambda: "recorded as" in driver.page_source, "the end page")  # the form posts, the browser loads
        assert driver.find_element(By.TAG_NAME, "h1").text == "Thank you"
        assert "you can close this tab now" in driver.page_source and "A-BROWSER" in driver.page_source
    finally:
        driver.quit()
    rows = list(csv.DictReader(open(pilot.results, newline="")))
    assert len(rows) == 1 and rows[0]["AssignmentId"] == "A-BROWSER" and rows[0]["Input.slot"] == "1"
    slot = pilot.plan.slots[1]
    assert videos_seen == len(slot.trials) == 2
    assert rows[0]["Answer.check_instructed"] == "2" and rows[0]["Answer.v1_impression"] == "natural, with the words"
    for trial in slot.trials:
        answers = {k[len("Answer."):]: v for k, v in rows[0].items() if k.startswith("Answer.")}
        assert answers[f"v{trial.position}_{slot.design['items'][0]}"] == "1"  # the left words' point
        assert answers[f"v{trial.position}_{slot.design['items'][3]}"] == "3"
        # played at 1x from start to end: its whole length, not the 1/16 a speed-watcher would take
        assert trial.duration - 0.6 <= float(answers[f"v{trial.position}_watched"]) <= trial.duration + 0.1
        assert float(answers[f"v{trial.position}_seconds"]) >= float(answers[f"v{trial.position}_watched"])
        assert answers[f"v{trial.position}_plays"] == "1"
    assert rows[0]["Answer.batch"] == pilot.plan.batch_id


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_on_a_phone_every_target_is_large_and_nothing_overflows(server):
    """390x844, touch: every point at least 44 px square, the words above their row, no sideways
    scrolling; the flip notice on every video page."""
    from selenium.webdriver.common.by import By

    pilot, url = server
    driver = chromium_driver()
    try:
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": 390, "height": 844, "deviceScaleFactor": 3, "mobile": True})
        driver.execute_cdp_cmd("Emulation.setTouchEmulationEnabled", {"enabled": True, "maxTouchPoints": 5})
        driver.get(url + "/slot/1?assignmentId=A-PHONE")
        driver.execute_script("document.querySelectorAll('section.step').forEach(function (s) {"
                              "s.classList.add('current'); });"
                              "document.querySelectorAll('fieldset').forEach(function (f) { f.disabled = false; });")
        points = driver.find_elements(By.CSS_SELECTOR, "label.point, label.option")
        assert len(points) >= 2 * 13 * 5
        sizes = [(p.rect["width"], p.rect["height"]) for p in points]
        assert min(w for w, _ in sizes) >= 44 and min(h for _, h in sizes) >= 44, min(sizes)
        assert driver.execute_script("return document.documentElement.scrollWidth") <= 390
        row = driver.find_element(By.CSS_SELECTOR, "div.item")
        low, high = row.find_element(By.CSS_SELECTOR, ".anchor.low"), row.find_element(By.CSS_SELECTOR, ".anchor.high")
        first = row.find_elements(By.CSS_SELECTOR, "label.point")[0]
        assert low.rect["y"] + low.rect["height"] <= first.rect["y"] + 1 and high.rect["y"] == low.rect["y"]
        notices = driver.find_elements(By.CSS_SELECTOR, "section[data-kind=video] .notice")
        assert len(notices) == 2 and all("change sides" in n.text for n in notices)
    finally:
        driver.quit()


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_seeking_back_works_as_behind_a_range_capable_server(server):
    """The pilot serves byte ranges, so a participant who seeks back lands where they asked (a
    server without them snaps every seek to 0)."""
    from selenium.webdriver.common.by import By

    pilot, url = server
    video = next(iter(pilot.plan.videos))
    whole = (pilot.batch / "videos" / video).read_bytes()
    request = urllib.request.Request(f"{url}/videos/{video}", headers={"Range": "bytes=100-199"})
    with urllib.request.urlopen(request, timeout=10) as answer:
        assert answer.status == 206 and answer.read() == whole[100:200]
        assert answer.headers["Content-Range"] == f"bytes 100-199/{len(whole)}"
    request = urllib.request.Request(f"{url}/videos/{video}", headers={"Range": f"bytes={len(whole)}-"})
    assert get(request)[0] == 416
    driver = chromium_driver()
    try:
        driver.get(url + "/slot/1?assignmentId=A-SEEK")
        driver.find_element(By.ID, "next").click()
        element = driver.find_element(By.CSS_SELECTOR, "section.step.current video")
        driver.execute_script("arguments[0].muted = true; arguments[0].play();", element)
        wait_for(lambda: driver.execute_script("return arguments[0].currentTime", element) > 1.2, "a second played")
        driver.execute_script("arguments[0].pause(); window.seekedTo = null; arguments[0].addEventListener('seeked',"
                              "function () { window.seekedTo = arguments[0].target.currentTime; });"
                              "arguments[0].currentTime = 0.6;", element)
        wait_for(lambda: driver.execute_script("return window.seekedTo") is not None, "the seek")
        assert abs(driver.execute_script("return window.seekedTo") - 0.6) < 0.1
    finally:
        driver.quit()


def test_a_negative_length_is_refused_at_once(server):
    import socket

    pilot, url = server
    host, port = url.rsplit("/", 1)[1].split(":")
    with socket.create_connection((host, int(port)), timeout=5) as connection:
        connection.sendall(b"POST /submit HTTP/1.0\r\nContent-Length: -1\r\n\r\nslot=0")
        answer = connection.recv(200)  # no waiting for the client to close
    assert b"411" in answer.split(b"\r\n")[0] and not pilot.results.exists()


def test_pilot_serve_refuses_a_port_in_use_and_a_folder_without_a_batch(server, tmp_path, capsys):
    from cli.main import main

    pilot, url = server
    port = url.rsplit(":", 1)[1]
    assert main(["pilot", "serve", str(pilot.batch), "--port", port]) == 2
    assert f"cannot listen on 127.0.0.1:{port}" in capsys.readouterr().err
    assert main(["pilot", "serve", str(tmp_path / "nothing")]) == 2
    assert "no batch.json here" in capsys.readouterr().err


def test_the_pilots_results_go_through_ingest_unflipped(server, tmp_path, capsys):
    """Every answer 5 (the rightmost circle): the score is 5 where the item was shown as in Table
    II and 1 where it was flipped; WorkerIds appear nowhere; a second ingest adds nothing."""
    from cli.main import main

    pilot, url = server
    assert post(url, full_answers(pilot, slot=2))[0] == 200
    out = tmp_path / "responses"
    assert main(["responses", "ingest", str(pilot.results), "--batch", str(pilot.batch), "--out", str(out)]) == 0
    assert "1 assignments added, 0 already there; 0 rows with problems" in capsys.readouterr().out
    rows = list(csv.DictReader(open(out / "responses.csv", newline="")))
    slot = pilot.plan.slots[2]
    assert len(rows) == len(slot.trials) * 13
    flips = dict(zip(slot.design["items"], slot.design["flipped"]))
    from study.questionnaire import table_ii

    field_of = {item.name: item.field for item in table_ii()}
    for row in rows:
        assert row["score"] == ("1" if flips[field_of[row["item"]]] else "5")
        assert row["flipped"] == str(flips[field_of[row["item"]]]).lower()
    worker = list(csv.DictReader(open(pilot.results, newline="")))[0]["WorkerId"]
    for name in ("responses.csv", "participants.csv", "assignments.csv", "problems.csv"):
        assert worker not in (out / name).read_text()
    assert main(["responses", "ingest", str(pilot.results), "--batch", str(pilot.batch), "--out", str(out)]) == 0
    assert "0 assignments added, 1 already there" in capsys.readouterr().out
    assert len(list(csv.DictReader(open(out / "responses.csv", newline="")))) == len(rows)
    import analysis

    responses = analysis.read_responses(out / "responses.parquet")
    assert set(responses["method"]) == set(pilot.plan.methods) and responses["score"].between(1, 5).all()


def test_answers_are_plain_text_and_other_sites_cannot_post(server):
    """Nothing a form sent comes back as HTML, and a form on another site's page (the browser says
    so in Origin) is refused: no page elsewhere adds rows to the results."""
    pilot, url = server
    script = "<script>alert(1)</script>"
    request = urllib.request.Request(url + "/submit", data=urllib.parse.urlencode({"slot": script}).encode(),
                                     method="POST")
    try:
        urllib.request.urlopen(request, timeout=10)
    except urllib.error.HTTPError as err:
        assert err.code == 400 and err.headers["Content-Type"].startswith("text/plain")
    forged = urllib.request.Request(url + "/submit", data=urllib.parse.urlencode(full_answers(pilot)).encode(),
                                    method="POST", headers={"Origin": "https://elsewhere.example"})
    assert get(forged) == (403, b"submissions come from this pilot's own pages")
    named = {**full_answers(pilot), "assignmentId": script}  # the one value the end page shows, escaped
    own = urllib.request.Request(url + "/submit", data=urllib.parse.urlencode(named).encode(),
                                 method="POST", headers={"Origin": url})
    with urllib.request.urlopen(own, timeout=10) as answer:
        page = answer.read().decode()
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page and "<script>" not in page
    assert "<h1>Thank you</h1>" in page and "you can close this tab now" in page
    assert len(list(csv.DictReader(open(pilot.results, newline="")))) == 1


def test_results_of_another_version_are_not_appended_to(server):
    from core import UserError

    pilot, _ = server
    pilot.results.write_text("HITId,AssignmentId,WorkerId,Input.page,Answer.slot\nH,A,W,x,0\n")
    with pytest.raises(UserError, match="results.csv: it has other columns than this batch's results .*move it aside"):
        Pilot(pilot.batch)
