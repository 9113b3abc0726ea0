"""A lab pilot: the study server as `serve --local` (and `pilot serve`, its old name) on
127.0.0.1: only the batch's own files, checked submissions in the batch's database, refusals
logged; the whole page in a real browser (Chromium through Selenium), on a desktop and a phone;
and the pilot's answers through ingestion."""

import csv
import shutil
import socket

import pytest

from tests_helpers import (at_each_size, axe_missing, chromium_driver, chromium_missing, every_step_accessible,
                           briefing_step, pass_briefing, play_videos, wait_for)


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
    """The study server as a pilot of a copy of the batch: (an httpx client, its store, the
    address, the plan)."""
    from study.plan import load_plan
    from test_server_app import serving

    copy = tmp_path / "batch"
    shutil.copytree(batch, copy)
    with serving(copy) as (client, store, port):
        yield client, store, f"http://127.0.0.1:{port}", load_plan(copy)


def full_answers(store, client, participant="A-TEST-1"):
    """A participant's arrival and a complete, valid form for their page: (form, slot)."""
    from test_server_app import answers_for, page_data

    data = page_data(client.get("/start", params={"participant": participant}).text)
    slot = store.lease_of_token(data["submit"]["values"]["token"]).slot
    return answers_for(store, data, slot), slot


def recorded(store) -> list:
    return store.submissions()


def test_only_the_batchs_own_files_are_served(server):
    client, store, url, plan = server
    assert client.get("/").status_code == 200 and 'href="/start?new=1"' in client.get("/").text
    assert client.get("/start").status_code == 200
    video = next(iter(plan.videos))
    answer = client.get("/videos/" + video)
    assert answer.status_code == 200 and answer.content[4:8] == b"ftyp"
    for path in ("/videos/../batch.json", "/videos/%2e%2e/batch.json", "/batch.json", "/slot/0", "/study.sqlite",
                 "/videos/" + plan.videos[video], "/../../etc/passwd", "/questions/slot0000.xml", "/videos/"):
        assert client.get(path).status_code == 404, path


def test_submissions_are_checked_recorded_once_or_refused_and_logged(server):
    client, store, url, plan = server
    form, slot = full_answers(store, client)
    broken = {**form, "v1_likeability_2": "7"}
    answer = client.post("/submit", data=broken)
    assert answer.status_code == 400 and answer.text == "not recorded: v1_likeability_2: '7' is not one of the choices"
    missing = {k: v for k, v in form.items() if k != "v2_correlation_1"}
    assert client.post("/submit", data=missing).status_code == 400
    odd = {"check_instructed": "inf", "v1_plays": "1.5", "v1_seconds": "nan", "v2_plays": "1e400"}
    for name, value in odd.items():  # each answered with an error and logged, none recorded
        assert client.post("/submit", data={**form, name: value}).status_code == 400, name
    assert recorded(store) == [] and store.progress()["refused"] == 2 + len(odd)
    done = client.post("/submit", data=form)
    [sub] = recorded(store)
    assert done.status_code == 200 and f"recorded as {sub.assignment}" in done.text and "A-TEST-1" not in done.text
    assert (sub.participant, sub.slot, sub.answers["check_instructed"]) == (
        "A-TEST-1", str(slot), str(plan.slots[slot].design["checks"]["instructed"]["answer"]))
    again = client.post("/submit", data=form)  # a resend after a lost answer: the same end, recorded once
    assert (again.status_code, again.text) == (200, done.text) and len(recorded(store)) == 1


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_a_participant_in_a_real_browser(server):
    """A participant's whole task: the questions locked until the video has played to its end at
    its normal speed (a 16x rate is undone), points chosen by their numbers and by the words beside
    them, the open row named and marked until it is answered, the end page; then the row in
    database with the seconds each video played."""
    from selenium.webdriver.common.by import By

    client, store, url, plan = server
    driver = chromium_driver()
    script = lambda code, *args: driver.execute_script(code, *args)  # noqa: E731
    try:
        driver.get(url + "/start?participant=A-BROWSER")
        pass_briefing(driver)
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
                play_videos(driver, page)
                assert script("return arguments[0].playbackRate", video) == 1 and fieldset.get_attribute("disabled") is None
                assert not below.text  # the message went with what it asked for
                videos_seen += 1
                rows = page.find_elements(By.CSS_SELECTOR, "div.item")
                assert len(rows) == 13
                rows[0].find_element(By.CSS_SELECTOR, "label.anchor.low").click()  # the words choose their point
                for k, row in enumerate(rows[1:], start=2):
                    if k != 4:
                        row.find_elements(By.CSS_SELECTOR, "label.point span")[videos_seen % 5].click()  # the number
                box = page.find_element(By.TAG_NAME, "textarea")
                box.send_keys("natural,")
                driver.find_element(By.ID, "next").click()
                assert driver.find_element(By.ID, "error").text == "Please answer row 4 (marked in red)."
                assert "open" in rows[3].get_attribute("class") and rows[3].find_element(By.CLASS_NAME, "row-error")
                rows[3].find_elements(By.CSS_SELECTOR, "label.point")[2].click()
                assert "open" not in rows[3].get_attribute("class")  # the row's message goes, the next need is said:
                assert driver.find_element(By.ID, "error").text == \
                    "Please write at least 3 words about your impression (1 so far)."
                box.send_keys(" with the words")
                assert driver.find_element(By.ID, "error").text == ""
            elif kind in ("check", "sentence"):  # the instructed response; the sentence's comprehension question
                page.find_elements(By.CSS_SELECTOR, "label.point, label.option")[1].click()
            next_button = driver.find_element(By.ID, "next")
            last = next_button.text == "Submit"
            next_button.click()
            if last:
                break
        wait_for(lambda: "recorded as" in driver.page_source, "the end page")  # the form posts, the browser loads
        assert driver.find_element(By.TAG_NAME, "h1").text == "Thank you"
        assert "you can close this tab now" in driver.page_source and "recorded as PILOT-" in driver.page_source
    finally:
        driver.quit()
    [sub] = recorded(store)
    assert sub.participant == "A-BROWSER" and sub.slot == "0"  # the first open slot
    slot = plan.slots[0]
    assert videos_seen == len(slot.trials) == 2
    assert sub.answers["check_instructed"] == "2" and sub.answers["v1_impression"] == "natural, with the words"
    answers = sub.answers
    for trial in slot.trials:
        assert answers[f"v{trial.position}_{slot.design['items'][0]}"] == "1"  # the left words' point
        assert answers[f"v{trial.position}_{slot.design['items'][3]}"] == "3"
        # played at 1x from start to end: its whole length, not the 1/16 a speed-watcher would take
        assert trial.duration - 0.6 <= float(answers[f"v{trial.position}_watched"]) <= trial.duration + 0.1
        assert float(answers[f"v{trial.position}_seconds"]) >= float(answers[f"v{trial.position}_watched"])
        assert answers[f"v{trial.position}_plays"] == "1"
    assert answers["batch"] == plan.batch_id


def honest_session(driver, url, store, participant, reload_each_page):
    """A scripted honest participant's whole session from the welcome (agreeing, passing the sound
    check, every video played through with its own button, the same answers each time), with a
    reload after every page finished when `reload_each_page`; returns their recorded answers and
    the page indexes seen."""
    from selenium.webdriver.common.by import By

    driver.get(f"{url}/start?participant={participant}")
    seen = []
    for _ in range(40):
        wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, "section.step.current"), "the page's script")
        page = driver.find_element(By.CSS_SELECTOR, "section.step.current")
        briefing_step(driver, page)  # the welcome, consent and sound check are pages like the others
        seen.append(driver.execute_script("return Array.from(document.querySelectorAll('section.step'))"
                                          ".indexOf(arguments[0])", page))
        if page.get_attribute("data-kind") == "video":
            play_videos(driver, page, rate=1)
            for k, row in enumerate(page.find_elements(By.CSS_SELECTOR, "div.item")):
                row.find_elements(By.CSS_SELECTOR, "label.point span")[(k + len(seen)) % 5].click()
            page.find_element(By.TAG_NAME, "textarea").send_keys(f"calm gestures, page {len(seen)}")
        elif page.get_attribute("data-kind") in ("check", "sentence"):
            page.find_elements(By.CSS_SELECTOR, "label.point, label.option")[1].click()
        button = driver.find_element(By.ID, "next")
        if button.text == "Submit":
            button.click()
            break
        button.click()
        if reload_each_page:  # once the server has the page finished (an event, not a clock), reload
            lease = store.arrive(participant, "")[0]
            wait_for(lambda: store.progress_of(lease)[0] == seen[-1] + 1, f"page {seen[-1]} saved")
            driver.refresh()
    wait_for(lambda: "recorded as" in driver.page_source, "the end page")
    [sub] = [s for s in store.submissions() if s.participant == participant]
    return sub.answers, seen


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_a_reload_at_every_page_resumes_there_and_records_what_a_session_without_reloads_does(batch, tmp_path):
    from test_server_app import serving

    records = {}
    for reloads in (False, True):
        copy = tmp_path / f"batch_{reloads}"
        shutil.copytree(batch, copy)
        with serving(copy) as (client, store, port):
            driver = chromium_driver()
            try:
                records[reloads] = honest_session(driver, f"http://127.0.0.1:{port}", store, "A-RELOAD", reloads)
            finally:
                driver.quit()
    (plain, pages), (reloaded, resumed) = records[False], records[True]
    assert resumed == pages == list(range(len(pages)))  # each reload came back at the next page, none repeated
    timing = ("_seconds", "_watched", "_plays", "_hidden", "_muted")
    assert {k: v for k, v in reloaded.items() if not k.endswith(timing)} == \
        {k: v for k, v in plain.items() if not k.endswith(timing)}
    assert set(reloaded) == set(plain) and all(reloaded[k] == "1" for k in reloaded if k.endswith("_plays"))
    for name in (k for k in plain if k.endswith("_watched")):  # every video watched whole, either way
        assert abs(float(reloaded[name]) - float(plain[name])) < 0.6


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_on_a_phone_every_target_is_large_and_nothing_overflows(server):
    """390x844, touch: every point at least 44 px square, the words above their row, no sideways
    scrolling; the flip notice on every video page."""
    from selenium.webdriver.common.by import By

    client, store, url, plan = server
    driver = chromium_driver()
    try:
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": 390, "height": 844, "deviceScaleFactor": 3, "mobile": True})
        driver.execute_cdp_cmd("Emulation.setTouchEmulationEnabled", {"enabled": True, "maxTouchPoints": 5})
        driver.get(url + "/start?participant=A-PHONE")
        pass_briefing(driver)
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
def test_a_phone_on_its_side_keeps_the_video_and_its_controls_on_one_screen(server):
    """915x412, touch: the sentence beside the video, the picture large and its Play button above
    the screen's bottom edge (the page before had shrunk it to 173 px under its paused controls)."""
    from selenium.webdriver.common.by import By

    client, store, url, plan = server
    driver = chromium_driver()
    try:
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": 915, "height": 412, "deviceScaleFactor": 3, "mobile": True})
        driver.get(url + "/start?participant=A-SIDEWAYS")
        pass_briefing(driver)
        driver.find_element(By.CSS_SELECTOR, "section.step.current label.option").click()
        driver.find_element(By.ID, "next").click()
        page = driver.find_element(By.CSS_SELECTOR, "section.step.current")
        video, play = page.find_element(By.TAG_NAME, "video"), page.find_element(By.CSS_SELECTOR, ".play")
        sentence = page.find_element(By.CSS_SELECTOR, ".sentence")
        assert video.rect["height"] >= 250 and play.rect["y"] + play.rect["height"] <= 412
        assert sentence.rect["x"] + sentence.rect["width"] <= video.rect["x"]  # beside it, not above
        assert play.rect["height"] >= 44
    finally:
        driver.quit()


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_seeking_back_works_as_behind_a_range_capable_server(server):
    """The server answers byte ranges, so a participant who seeks back lands where they asked (a
    server without them snaps every seek to 0)."""
    from selenium.webdriver.common.by import By

    client, store, url, plan = server
    video = next(iter(plan.videos))
    whole = (store.folder / "videos" / video).read_bytes()
    answer = client.get(f"/videos/{video}", headers={"Range": "bytes=100-199"})
    assert answer.status_code == 206 and answer.content == whole[100:200]
    assert answer.headers["Content-Range"] == f"bytes 100-199/{len(whole)}"
    assert client.get(f"/videos/{video}", headers={"Range": f"bytes={len(whole)}-"}).status_code == 416
    driver = chromium_driver()
    try:
        driver.get(url + "/start?participant=A-SEEK")
        pass_briefing(driver)
        driver.find_element(By.CSS_SELECTOR, "section.step.current label.option").click()  # the sentence's question
        driver.find_element(By.ID, "next").click()
        element = driver.find_element(By.CSS_SELECTOR, "section.step.current video")
        driver.execute_script("arguments[0].play();", element)
        wait_for(lambda: driver.execute_script("return arguments[0].currentTime", element) > 1.2, "a second played")
        driver.execute_script("arguments[0].pause(); window.seekedTo = null; arguments[0].addEventListener('seeked',"
                              "function () { window.seekedTo = arguments[0].target.currentTime; });"
                              "arguments[0].currentTime = 0.6;", element)
        wait_for(lambda: driver.execute_script("return window.seekedTo") is not None, "the seek")
        assert abs(driver.execute_script("return window.seekedTo") - 0.6) < 0.1
    finally:
        driver.quit()


def test_a_negative_length_is_refused_at_once(server):
    client, store, url, plan = server
    host, port = url.rsplit("/", 1)[1].split(":")
    with socket.create_connection((host, int(port)), timeout=5) as connection:
        connection.sendall(b"POST /submit HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\nslot=0")
        answer = connection.recv(200)  # no waiting for the client to close
    assert answer.split(b"\r\n")[0].split(b" ")[1] in (b"400", b"413") and recorded(store) == []


def test_a_port_in_use_and_a_folder_without_a_batch_are_one_line_each(server, tmp_path, capsys):
    from cli.main import main

    client, store, url, plan = server
    port = url.rsplit(":", 1)[1]
    for command in (["pilot", "serve", str(store.folder), "--port", port],
                    ["serve", "--local", str(store.folder), "--port", port]):
        assert main(command) == 2
        assert f"cannot listen on 127.0.0.1:{port} (Address already in use); choose another --port" in \
            capsys.readouterr().err
    assert main(["pilot", "serve", str(tmp_path / "nothing")]) == 2
    assert "no batch.json here" in capsys.readouterr().err


def test_the_pilots_results_go_through_ingest_unflipped(server, tmp_path, capsys):
    """Every answer 5 (the rightmost circle): the score is 5 where the item was shown as in Table
    II and 1 where it was flipped; participants' ids appear nowhere; a second ingest adds nothing."""
    from cli.main import main

    client, store, url, plan = server
    form, number = full_answers(store, client, "WORKER-7")
    assert client.post("/submit", data=form).status_code == 200
    out = tmp_path / "responses"
    assert main(["responses", "ingest", "--db", "--batch", str(store.folder), "--out", str(out)]) == 0
    assert "1 assignments added, 0 already there; 0 rows with problems" in capsys.readouterr().out
    rows = list(csv.DictReader(open(out / "responses.csv", newline="")))
    slot = plan.slots[number]
    assert len(rows) == len(slot.trials) * 13
    flips = dict(zip(slot.design["items"], slot.design["flipped"]))
    from study.questionnaire import table_ii

    field_of = {item.name: item.field for item in table_ii()}
    for row in rows:
        assert row["score"] == ("1" if flips[field_of[row["item"]]] else "5")
        assert row["flipped"] == str(flips[field_of[row["item"]]]).lower()
    worker = "WORKER-7"
    for name in ("responses.csv", "participants.csv", "assignments.csv", "problems.csv"):
        assert worker not in (out / name).read_text()
    assert main(["responses", "ingest", "--db", "--batch", str(store.folder), "--out", str(out)]) == 0
    assert "0 assignments added, 1 already there" in capsys.readouterr().out
    assert len(list(csv.DictReader(open(out / "responses.csv", newline="")))) == len(rows)
    import analysis

    responses = analysis.read_responses(out / "responses.parquet")
    assert set(responses["method"]) == set(plan.methods) and responses["score"].between(1, 5).all()


@pytest.mark.skipif(axe_missing() is not None, reason=str(axe_missing()))
def test_every_page_has_no_serious_accessibility_problem_on_a_desktop_and_a_phone(server):
    client, store, url, plan = server
    driver = chromium_driver()
    try:
        for size in at_each_size(driver, lambda size: f"{url}/start?participant=A-AXE-{size}"):
            assert every_step_accessible(driver) == {}, size
    finally:
        driver.quit()
