"""The briefing every design's session has (`study.briefing`, `study/designs/briefing.js`): the
sound check's clips say their digits (read back from the files as a listener would) and the page's
own SHA-256 agrees with Python's; the estimate; [briefing] in the study file; a participant who
declines or fails the check leaves with the platform's end and gives the slot back (the store, the
server, Prolific); in a real browser through the pilot: a participant without sound cannot pass
the check, one with sound can, the practice page's answers are never sent, a reload in the
briefing resumes there."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import types
from urllib.parse import parse_qs, urlsplit

import pytest

from tests_helpers import chromium_driver, chromium_missing, digits_in, pass_briefing, wait_for


@pytest.fixture(scope="module")
def batch(small_corpus, tmp_path_factory):
    """A pilot batch of four slots of one sentence each (of two), with a practice page."""
    from conftest import cache_at
    from study.batch import build_batch
    from study.stimulus_set import build_stimuli
    from test_stimulus_set import make_study

    folder = tmp_path_factory.mktemp("briefing")
    with cache_at(folder / "cache"):
        study = make_study(small_corpus, "briefing_study", methods=("proposed", "manual"), per=1,
                           extra="[briefing]\npractice = true\nwelcome = \"Thank you for coming. 😀\"\n")
        build_stimuli(study, folder / "stimuli", progress=False, log=lambda *a: None)
        build_batch(study, folder / "stimuli", 4, "https://example.org/s1", folder / "batch")
    return folder / "batch"


@pytest.fixture
def server(batch, tmp_path):
    from test_server_app import serving

    copy = tmp_path / "batch"
    shutil.copytree(batch, copy)
    with serving(copy) as (client, store, port):
        yield client, store, f"http://127.0.0.1:{port}", copy


def test_each_clip_says_its_digits_and_only_the_salted_hash_is_kept(tmp_path):
    from study.briefing import CLIPS, answer_hash, draw_digits, make_clips

    study = types.SimpleNamespace(seed=3, tts="espeak", voice="en-us")
    kept, files = make_clips(study, "https://example.org/s1", tmp_path)
    digits = draw_digits(3)
    assert len(kept) == len(files) == CLIPS == len(set(digits))
    assert all(len(d) == 4 and all(a != b for a, b in zip(d, d[1:])) for d in digits)  # no digit twice in a row
    for clip, said in zip(kept, digits):
        assert set(clip) == {"name", "url", "salt", "sha256"} and clip["url"] == "https://example.org/s1/" + clip["name"]
        assert said not in clip["name"] and said not in json.dumps(clip)  # the digits are nowhere but in the sound
        heard = digits_in(files[clip["name"]].read_bytes(), "espeak")
        assert heard == said and clip["sha256"] == answer_hash(clip["salt"], heard)
        assert clip["sha256"] == hashlib.sha256((clip["salt"] + said).encode()).hexdigest()
    again, _ = make_clips(study, "https://example.org/s1", tmp_path / "again")
    assert again == kept  # seeded: the same clips, names, salts


def test_the_pages_sha256_agrees_with_pythons():
    from pathlib import Path

    if shutil.which("node") is None:
        pytest.skip("node is not installed here (./dev test installs npm, which brings it)")
    source = (Path(__file__).resolve().parents[1] / "study" / "designs" / "briefing.js").read_text()
    function = source[source.index("function sha256Hex"):source.index("  function paragraphs")]
    texts = ["", "a", "abc", "x" * 55, "y" * 56, "z" * 63, "w" * 64, "q" * 65, "0f3a9c11d2e4b5a64861", "v" * 300]
    script = function + f"\nconsole.log(JSON.stringify({json.dumps(texts)}.map(sha256Hex)));"
    out = json.loads(subprocess.run(["node", "-e", script], capture_output=True, text=True, check=True).stdout)
    assert out == [hashlib.sha256(t.encode()).hexdigest() for t in texts]


def test_the_estimate_counts_videos_answers_and_the_briefing(batch):
    from study.briefing import ANSWER_SECONDS, BRIEFING_SECONDS, TEXT_SECONDS, estimated_minutes
    from study.designs import get_design
    from study.plan import load_plan

    plan = load_plan(batch)
    design = get_design(plan.design)
    slot = plan.slots[0]
    videos = [s.duration for t in slot.trials for s in t.shown]
    # by hand: two videos of 13 items and an impression each, the instructed item, one word question
    chosen, written = 13 * 2 + 2, 2
    answers = ANSWER_SECONDS * chosen + TEXT_SECONDS * written
    practice = slot.practice[0].shown[0].duration + answers / 2  # a video and a rated page's answers
    expected = (sum(videos) + answers + BRIEFING_SECONDS + practice) / 60
    assert len(videos) == 2 and len(slot.practice) == 1
    assert slot.practice[0].sentence_id not in {s.id for s in slot.sentences}  # a sentence this slot does not rate
    assert estimated_minutes(plan, design, slot) == int(-(-expected // 1)) and 4 <= expected <= 10


def test_the_study_file_s_briefing_is_checked(small_corpus):
    from core.errors import UserError
    from test_stimulus_set import make_study

    study = make_study(small_corpus, "briefing_defaults", per=1)
    assert study.briefing["audio_check"] is True and study.briefing["consent"].startswith("This is")
    with pytest.raises(UserError, match=r"\[briefing\] practice.*each participant rates all 2; add a sentence"):
        make_study(small_corpus, "briefing_no_spare", per=2, extra="[briefing]\npractice = true\n")
    with pytest.raises(UserError, match=r"\[briefing\] consnet: unknown key; \[briefing\] has welcome, consent"):
        make_study(small_corpus, "briefing_typo", per=1, extra="[briefing]\nconsnet = \"\"\n")


def test_who_leaves_gives_the_slot_back_and_is_not_given_another(server):
    from study.server.store import AlreadyRecorded, HasLeft
    from test_server_app import page_data

    client, store, url, folder = server
    data = page_data(client.get("/start", params={"participant": "LEAVER"}).text)
    token = data["submit"]["values"]["token"]
    lease = store.lease_of_token(token)
    assert store.progress()["held"] == 1 and data["leave"] == "/leave"
    bad = client.post("/leave", data={"token": token, "slot": str(lease.slot), "reason": "bored"})
    assert bad.status_code == 400 and "reason 'bored' is not one of no_consent, screened_out" in bad.text
    gone = client.post("/leave", data={"token": token, "slot": str(lease.slot), "reason": "no_consent"})
    assert gone.status_code == 200 and "You chose not to take part" in gone.text
    assert store.progress()["held"] == 0 and store.progress()["left"] == {"no_consent": 1, "screened_out": 0}
    again = client.get("/start", params={"participant": "LEAVER"})
    assert "The study ends here" in again.text and "page-data" not in again.text  # no slot again
    with pytest.raises(HasLeft, match=r"left the study before \(no consent\)"):
        store.record(lease, {"slot": str(lease.slot)}, "local")
    with pytest.raises(HasLeft):
        store.save_progress(lease, 3, {})
    store.leave(lease, "screened_out")  # twice: the first reason stays
    assert store.progress()["left"] == {"no_consent": 1, "screened_out": 0}
    other = page_data(client.get("/start", params={"participant": "NEXT"}).text)
    assert store.lease_of_token(other["submit"]["values"]["token"]).slot == lease.slot  # the slot went on at once
    done = store.lease_of_token(other["submit"]["values"]["token"])
    store.record(done, {"slot": str(done.slot)}, "local")
    with pytest.raises(AlreadyRecorded):
        store.leave(done, "no_consent")


def test_prolific_sends_who_leaves_with_its_own_codes(batch, tmp_path):
    from study.platforms import get_platform
    from study.platforms.prolific import COMPLETE_URL, completion_code, leaving_code, study_request
    from study.plan import load_plan

    plan = load_plan(batch).replace(platform="prolific", platform_settings={
        **{k: d for k, (_, d) in get_platform("prolific").settings.items()}, "no_consent_code": "NOCONSENT1"})
    prolific = get_platform("prolific")
    assert prolific.leave(plan, None, "no_consent") == {"redirect": COMPLETE_URL.format(code="NOCONSENT1")}
    screened = prolific.leave(plan, None, "screened_out")["redirect"]
    code = parse_qs(urlsplit(screened).query)["cc"][0]
    assert code == leaving_code(plan, "screened_out") and code not in ("NOCONSENT1", completion_code(plan))
    codes = {c["code_type"]: c for c in study_request(plan)["completion_codes"]}
    assert codes["NO_CONSENT"]["code"] == "NOCONSENT1" and codes["INCOMPATIBLE_DEVICE"]["code"] == code
    assert codes["NO_CONSENT"]["actions"] == [{"action": "REQUEST_RETURN"}]
    quiet = plan.replace(briefing={**plan.briefing, "consent": "", "clips": []})
    assert set(c["code_type"] for c in study_request(quiet)["completion_codes"]) == {"COMPLETED"}


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_a_participant_without_sound_cannot_pass_the_check_and_one_with_sound_can(server):
    """Muted, a participant can only guess: two wrong answers (each to its own clip) end the
    session at the screened-out end and the slot goes back. With sound (the digits read from the
    clip the page plays), the check passes and the practice page comes, whose answers are never
    sent; the welcome says the estimate and the study file's own words."""
    from study.plan import load_plan

    client, store, url, folder = server
    plan = load_plan(folder)
    driver = chromium_driver()
    try:
        driver.get(url + "/start?participant=MUTED")
        wait_for(lambda: driver.find_elements("css selector", "section.step.current"), "the page's script")
        driver.find_element("id", "next").click()  # the welcome
        driver.find_element("css selector", "section.step.current input[value=yes]").click()
        driver.find_element("id", "next").click()
        page = driver.find_element("css selector", "section.step.current")
        assert page.get_attribute("data-kind") == "audio"
        box = page.find_element("css selector", "input.digits")
        driver.find_element("id", "next").click()
        assert driver.find_element("id", "error").text == "Please press Play and listen to the four digits first."
        assert not box.is_enabled()  # nothing to type before the clip has played
        page.find_element("css selector", ".play-clip").click()
        wait_for(box.is_enabled, "the first clip's end")
        first = driver.execute_script("return arguments[0].querySelector('audio').src", page)
        box.send_keys("12")
        driver.find_element("id", "next").click()
        assert driver.find_element("id", "error").text == "Please type the four digits you heard (2 so far)."
        box.clear()
        box.send_keys("0 0 0 0" if digits_in(client.get(urlsplit(first).path).content) != "0000" else "1111")
        driver.find_element("id", "next").click()
        error = driver.find_element("id", "error").text
        assert error == "Those were not the digits. Press Play to hear four other digits and try once more."
        assert not box.get_attribute("value") and not box.is_enabled()
        page.find_element("css selector", ".play-clip").click()
        wait_for(box.is_enabled, "the second clip's end")
        second = driver.execute_script("return arguments[0].querySelector('audio').src", page)
        assert second != first  # other digits for the last try
        box.send_keys("1234" if digits_in(client.get(urlsplit(second).path).content) != "1234" else "4321")
        driver.find_element("id", "next").click()
        wait_for(lambda: "The study ends here" in driver.page_source, "the screened-out end")
        assert "sound check did not pass" in driver.page_source
        assert store.progress()["left"] == {"no_consent": 0, "screened_out": 1} and store.progress()["held"] == 0

        driver.delete_all_cookies()
        driver.get(url + "/start?participant=HEARS")
        wait_for(lambda: driver.find_elements("css selector", "section.step.current"), "the page's script")
        welcome = driver.find_element("css selector", "section.step.current").text
        assert "It takes about" in welcome and "Thank you for coming. 😀" in welcome and "sound: headphones" in welcome
        pass_briefing(driver)
        page = driver.find_element("css selector", "section.step.current")
        assert page.find_element("tag name", "h2").text == "Practice" and "not kept" in page.text
        assert driver.execute_script("return document.querySelectorAll('[name^=practice_]').length") > 13
        names = driver.execute_script("return Array.prototype.map.call(document.getElementById('answers').elements,"
                                      " function (e) { return e.name; }).filter(Boolean)")
        assert set(n for n in names if not n.startswith(("practice_", "briefing_"))) >= {"slot", "token", "batch"}
    finally:
        driver.quit()
    assert not any(name.startswith(("practice_", "briefing_")) for name in
                   __import__("study.submissions", fromlist=["page_fields"]).page_fields(
                       plan, __import__("study.designs", fromlist=["get_design"]).get_design(plan.design), plan.slots[0]))


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_declining_consent_ends_the_session_and_a_reload_in_the_briefing_resumes_there(server):
    client, store, url, folder = server
    driver = chromium_driver()
    try:
        driver.get(url + "/start?participant=RELOADS")
        wait_for(lambda: driver.find_elements("css selector", "section.step.current"), "the page's script")
        driver.find_element("id", "next").click()  # past the welcome
        wait_for(lambda: store.progress_of(store.arrive("RELOADS", "x")[0])[0] == 1, "the welcome's save")
        driver.refresh()
        wait_for(lambda: driver.find_elements("css selector", "section.step.current"), "the page's script")
        assert driver.find_element("css selector", "section.step.current").get_attribute("data-kind") == "consent"
        driver.find_element("id", "next").click()
        assert driver.find_element("id", "error").text == "Please choose whether you agree to take part."
        driver.find_element("css selector", "section.step.current input[value=no]").click()
        assert driver.find_element("id", "error").text == "You chose not to take part: the study ends here."
        driver.find_element("id", "next").click()
        wait_for(lambda: "The study ends here" in driver.page_source, "the no-consent end")
        assert "You chose not to take part" in driver.page_source and "A pilot" in driver.page_source
    finally:
        driver.quit()
    assert store.progress()["left"] == {"no_consent": 1, "screened_out": 0} and store.progress()["held"] == 0


@pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
def test_a_page_the_platform_hosts_says_at_once_when_the_device_is_not_one_the_study_runs_on(batch, tmp_path):
    """An MTurk HIT's own page (no study server to turn the browser away): with `devices =
    "desktop"`, a phone is told before anything else and has nothing to go on to; a computer gets
    the welcome."""
    from study.designs import get_design
    from study.pages import Pages
    from study.platforms import get_platform
    from study.plan import load_plan

    plan = load_plan(batch)
    plan = plan.replace(platform_settings={**plan.platform_settings, "devices": "desktop"})
    page = tmp_path / "hit.html"
    page.write_text(Pages(plan, get_design(plan.design), get_platform("mturk")).html(plan.slots[0]))
    driver = chromium_driver()
    try:
        for agent, kind in (("Mozilla/5.0 (Linux; Android 14; Pixel 7) AppleWebKit/537.36 (KHTML, like Gecko) "
                             "Chrome/120.0 Mobile Safari/537.36", "device"),
                            ("Mozilla/5.0 (X11; Linux x86_64) AppleWebKit/537.36 (KHTML, like Gecko) Chrome/120.0 "
                             "Safari/537.36", "welcome")):
            driver.execute_cdp_cmd("Network.setUserAgentOverride", {"userAgent": agent})
            driver.get(page.as_uri() + "?assignmentId=A1&workerId=W1")
            wait_for(lambda: driver.find_elements("css selector", "section.step.current"), "the page's script")
            shown = driver.find_element("css selector", "section.step.current")
            assert shown.get_attribute("data-kind") == kind
            assert driver.find_element("id", "next").is_displayed() == (kind == "welcome")
            if kind == "device":
                assert "runs on a desktop only, and this browser is on a mobile" in shown.text
                assert len(driver.find_elements("css selector", "section.step")) == 1
    finally:
        driver.quit()
