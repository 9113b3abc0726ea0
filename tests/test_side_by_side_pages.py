"""The side-by-side designs' page in a real browser (Chromium through Selenium), served by the
study server as a pilot, with real stimuli of the small corpus (the appropriateness design's
mismatched ones among them): answers locked until every video has played to its end at its
normal speed, every slider moved or an option chosen before the next page, the attention check's
message read off the video and followed, the form recorded and passing the checks; the videos
muted where the study asks; on a phone, nothing wider than the screen."""

import re
import shutil
import time

import pytest

from tests_helpers import (at_each_size, axe_missing, chromium_driver, chromium_missing, every_step_accessible,
                           pass_briefing, play_videos, wait_for)

pytestmark = pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))
METHODS = {"parallel": ("proposed", "manual", "random"), "appropriateness": ("proposed", "manual"),
           "pairwise": ("proposed", "manual", "random")}


@pytest.fixture(scope="module")
def batches(small_corpus, tmp_path_factory):
    """Each design's batch of 3 slots on real stimuli (two short texts, eSpeak at its own pace: videos
    of a second or two, so the pages play quickly)."""
    from conftest import cache_at
    from study.batch import build_batch
    from study.stimulus_set import build_stimuli
    from study.study_file import load_study

    folder = tmp_path_factory.mktemp("side_by_side")
    made = {}
    with cache_at(folder / "cache"):
        for design, methods in METHODS.items():
            path = small_corpus.parent / f"{design}_pages.toml"
            names = ", ".join(f'"{m}"' for m in methods)
            own = {"pairwise": "comparisons = 2\n"}.get(design, "")
            path.write_text(f'[study]\nseed = 5\ndesign = "{design}"\nsentences_per_participant = 1\n'
                            f'[sentences]\ntexts = ["we hold the world", "never give up on it"]\ncorpus = "{small_corpus.name}"\n'
                            f'[methods]\nnames = [{names}]\n'
                            f'[stimuli]\ntts = "espeak"\npace = "engine"\n[{design}]\n{own}')
            study = load_study(path)
            manifest = build_stimuli(study, folder / f"stimuli_{design}", progress=False, log=lambda *a: None)
            build_batch(study, folder / f"stimuli_{design}", 3, "https://example.org/s", folder / design)
            made[design] = {"manifest": manifest, "batch": folder / design, "stimuli": folder / f"stimuli_{design}",
                            "study": path, "cache": folder / "cache"}
    return made


def test_the_mismatched_stimuli_are_made_with_the_speech_of_their_own_sentence(batches):
    from study.stimulus_set import read_manifest

    made = batches["appropriateness"]
    manifest = made["manifest"]
    assert manifest["complete"] and len(manifest["stimuli"]) == 2 * 2 * 2
    own = {(e["sentence_id"], e["method"]): e for e in manifest["stimuli"] if "motion_of" not in e}
    mismatched = [e for e in manifest["stimuli"] if "motion_of" in e]
    ids = [s["id"] for s in manifest["sentences"]]
    for entry in mismatched:
        matched = own[entry["sentence_id"], entry["method"]]
        assert entry["motion_of"] == next(i for i in ids if i != entry["sentence_id"])  # the other of the two
        assert entry["duration"] == matched["duration"] and entry["sha256"] != matched["sha256"]
        other = own[entry["motion_of"], entry["method"]]
        # the other motion is cut to this speech, or its last pose held for what it lacks
        assert entry["held_s"] == pytest.approx(max(0.0, matched["duration"] - other["duration"]), abs=0.1)
    folder = made["stimuli"]
    before = [(e["video"], e["sha256"]) for e in read_manifest(folder)["stimuli"]]
    from conftest import cache_at
    from study.stimulus_set import build_stimuli
    from study.study_file import load_study

    lines = []
    with cache_at(made["cache"]):
        build_stimuli(load_study(made["study"]), folder, progress=False, log=lines.append)
    assert [(e["video"], e["sha256"]) for e in read_manifest(folder)["stimuli"]] == before  # a rerun makes nothing
    assert any("4 already complete, 0 to make" in line for line in lines)


@pytest.fixture
def served(batches, tmp_path):
    from study.plan import load_plan
    from test_server_app import serving

    def serve(design):
        copy = tmp_path / design
        shutil.copytree(batches[design]["batch"], copy)
        return serving(copy), load_plan(copy)
    return serve


def listed(letters) -> str:
    """As the page lists videos: "A", "A and B", "A, B and C"."""
    return letters[0] if len(letters) == 1 else ", ".join(letters[:-1]) + " and " + letters[-1]


def play_all(driver, page):
    """Play every video of the page (asking 16x, which the page undoes) and wait for their ends."""
    play_videos(driver, page)


def set_slider(slider, value: int) -> None:
    from selenium.webdriver.common.keys import Keys

    slider.send_keys(Keys.HOME)
    slider.send_keys(*[Keys.ARROW_RIGHT] * value)


@pytest.mark.parametrize("design", ["parallel", "appropriateness", "pairwise"])
def test_a_participant_in_a_real_browser(served, design):
    from selenium.webdriver.common.by import By

    from study.designs import get_design

    server, plan = served(design)
    with server as (client, store, port):
        driver = chromium_driver()
        script = lambda code, *args: driver.execute_script(code, *args)  # noqa: E731
        seen_message = None
        try:
            driver.get(f"http://127.0.0.1:{port}/start?participant=A-{design.upper()}")
            pass_briefing(driver)
            started = time.monotonic()
            for number in range(1, 20):
                page = driver.find_element(By.CSS_SELECTOR, "section.step.current")
                if page.get_attribute("data-kind") == "debrief":  # the briefing's last page, then Submit
                    assert page.find_element(By.TAG_NAME, "h2").text == "Thank you" and "Press Submit" in page.text
                    driver.find_element(By.ID, "next").click()
                    break
                assert page.find_element(By.TAG_NAME, "h2").text.startswith(f"Page {number} of ")
                videos = page.find_elements(By.TAG_NAME, "video")
                fieldsets = page.find_elements(By.TAG_NAME, "fieldset")
                assert fieldsets and all(f.get_attribute("disabled") is not None for f in fieldsets)  # locked
                driver.find_element(By.ID, "next").click()
                letters = listed("ABCDE"[:len(videos)])
                assert driver.find_element(By.ID, "error").text == f"Please play videos {letters} to the end first."
                if design == "parallel":  # GENEA's human-likeness: the motion alone
                    assert all(script("return arguments[0].muted", v) for v in videos)
                    script("arguments[0].muted = false;", videos[0])
                    assert script("return arguments[0].muted", videos[0])
                else:
                    assert not any(script("return arguments[0].muted", v) for v in videos)
                play_all(driver, page)
                assert all(script("return arguments[0].playbackRate", v) == 1 for v in videos)
                assert all(f.get_attribute("disabled") is None for f in fieldsets)
                messages = [m for m in page.find_elements(By.CLASS_NAME, "message") if m.is_displayed()]
                message = messages[0].text if messages else None
                if design == "parallel":
                    sliders = page.find_elements(By.CSS_SELECTOR, "input[type=range]")
                    assert len(sliders) == len(videos) == len(plan.methods)
                    driver.find_element(By.ID, "next").click()
                    assert driver.find_element(By.ID, "error").text == (
                        f"Please move the slider of videos {letters} (marked in red) to your rating.")
                    asked = int(re.search(r"to (\d+)\.", message).group(1)) if message else None
                    carrier = messages_index(page, messages[0]) if message else None
                    sliders[0].click()  # a press on the thumb where it stands (50) sets it
                    assert page.find_elements(By.TAG_NAME, "output")[0].text == "50 \u00b7 Fair"
                    driver.find_element(By.ID, "next").click()
                    assert driver.find_element(By.ID, "error").text == (
                        f"Please move the slider of video{'s' if len(sliders) > 2 else ''} "
                        f"{listed('ABCDE'[1:len(sliders)])} (marked in red) to your rating.")
                    assert len(page.find_elements(By.CSS_SELECTOR, ".slider.open .row-error")) == len(sliders) - 1
                    for j, slider in enumerate(sliders):
                        set_slider(slider, asked if j == carrier else 20 + 30 * j)
                    bands = ["Bad", "Poor", "Fair", "Good", "Excellent"]
                    values = [asked if j == carrier else 20 + 30 * j for j in range(len(sliders))]
                    assert [o.text for o in page.find_elements(By.TAG_NAME, "output")] == [
                        f"{v} \u00b7 {bands[min(4, v // 20)]}" for v in values]
                    assert driver.find_element(By.ID, "error").text == ""  # the message went once all moved
                else:
                    driver.find_element(By.ID, "next").click()
                    assert driver.find_element(By.ID, "error").text == "Please choose one of the answers."
                    options = page.find_elements(By.CSS_SELECTOR, "label.option")
                    expected = {"appropriateness": 5, "pairwise": 3}[design]
                    assert len(options) == expected
                    wanted = re.search(r"\u201c(.*)\u201d", message).group(1) if message else options[0].text
                    next(o for o in options if o.text == wanted).click()
                    assert driver.find_element(By.ID, "error").text == ""
                if message:
                    seen_message = message
                driver.find_element(By.ID, "next").click()
            wait_for(lambda: "recorded as" in driver.page_source, "the end page")
            session = time.monotonic() - started
        finally:
            driver.quit()
        [sub] = store.submissions()
    # the fastest honest participant (each video played as soon as it may, one at a time, answers at
    # once) takes at least every video's length: none can be skipped, sped up or played together
    every = [s.duration for t in plan.slots[int(sub.slot)].trials for s in t.shown]
    trials = {t.position: t for t in plan.slots[int(sub.slot)].trials}
    every += [s.duration for c in plan.slots[int(sub.slot)].design["checks"] for s in trials[c["copy_of"]].shown]
    assert session >= sum(every) - 0.3 * len(every)
    assert seen_message and "Attention: please" in seen_message  # the check page showed its message
    slot = plan.slots[int(sub.slot)]
    design_ = get_design(design)
    assert design_.failed_checks(plan, slot, sub.answers, {"failed_checks": True, "check_tolerance": 5}) == []
    rows = design_.score(plan, slot, sub.answers)
    assert len(rows["method"]) == {"parallel": len(plan.methods), "appropriateness": 1, "pairwise": 2}[design] * len(
        slot.trials)
    for trial in slot.trials:  # each video played at 1x from start to end, once
        for j, shown in enumerate(trial.shown, 1):
            assert shown.duration - 0.6 <= float(sub.answers[f"p{trial.position}_v{j}_watched"]) <= shown.duration + 0.1
            assert sub.answers[f"p{trial.position}_v{j}_plays"] == "1"
        assert float(sub.answers[f"p{trial.position}_seconds"]) >= max(s.duration for s in trial.shown) - 0.6
    if design == "parallel":  # the sliders as set, left to right, on every scored page
        assert rows["score"] == [20, 50, 80] * len(slot.trials)


def messages_index(page, message) -> int:
    """Which video (0-based) of the page carries `message`."""
    tiles = page.find_elements("css selector", ".tile")
    return next(k for k, tile in enumerate(tiles) if message in tile.find_elements("class name", "message"))


def test_on_a_phone_the_videos_stack_and_nothing_overflows(served):
    from selenium.webdriver.common.by import By

    server, plan = served("parallel")
    with server as (client, store, port):
        driver = chromium_driver()
        try:
            driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                                   {"width": 390, "height": 844, "deviceScaleFactor": 3, "mobile": True})
            driver.execute_cdp_cmd("Emulation.setTouchEmulationEnabled", {"enabled": True, "maxTouchPoints": 5})
            driver.get(f"http://127.0.0.1:{port}/start?participant=A-PHONE")
            pass_briefing(driver)
            tiles = driver.find_elements(By.CSS_SELECTOR, "section.step.current .tile")
            assert len(tiles) == 3 and tiles[0].rect["y"] < tiles[1].rect["y"] < tiles[2].rect["y"]  # one above another
            assert driver.execute_script("return document.documentElement.scrollWidth") <= 390
            slider = driver.find_element(By.CSS_SELECTOR, "section.step.current input[type=range]")
            assert slider.rect["height"] >= 44 and slider.rect["width"] > 250
        finally:
            driver.quit()


def test_a_reload_after_a_page_resumes_at_the_next_with_its_sliders_as_set(served):
    from selenium.webdriver.common.by import By

    server, plan = served("parallel")
    with server as (client, store, port):
        driver = chromium_driver()
        try:
            driver.get(f"http://127.0.0.1:{port}/start?participant=A-RELOAD")
            pass_briefing(driver)
            page = driver.find_element(By.CSS_SELECTOR, "section.step.current")
            play_all(driver, page)
            sliders = page.find_elements(By.CSS_SELECTOR, "input[type=range]")
            for j, slider in enumerate(sliders):
                set_slider(slider, 15 + 30 * j)
            driver.find_element(By.ID, "next").click()
            lease = store.arrive("A-RELOAD", "")[0]
            first = driver.execute_script("return Array.from(document.querySelectorAll('section.step'))"
                                          ".findIndex(s => s.dataset.kind === 'videos')")  # after the briefing's
            wait_for(lambda: store.progress_of(lease)[0] == first + 1, "the first page saved")
            driver.refresh()
            current = driver.find_element(By.CSS_SELECTOR, "section.step.current h2").text
            assert current.startswith("Page 2 of ")
            first = driver.find_elements(By.CSS_SELECTOR, "section.step")[first]
            values = driver.execute_script("return Array.from(arguments[0].querySelectorAll('input[type=range]'))"
                                           ".map(s => [s.value, s.closest('.slider').dataset.moved])", first)
            assert values == [[str(15 + 30 * j), "1"] for j in range(len(sliders))]
            assert first.get_attribute("data-ended") == "1"
        finally:
            driver.quit()


@pytest.mark.skipif(axe_missing() is not None, reason=str(axe_missing()))
@pytest.mark.parametrize("design", ["parallel", "appropriateness", "pairwise"])
def test_every_page_has_no_serious_accessibility_problem_on_a_desktop_and_a_phone(served, design):
    server, plan = served(design)
    with server as (client, store, port):
        driver = chromium_driver()
        try:
            for size in at_each_size(driver, lambda size: f"http://127.0.0.1:{port}/start?participant=A-AXE-{size}"):
                assert every_step_accessible(driver) == {}, size
        finally:
            driver.quit()


@pytest.mark.parametrize("design", ["appropriateness", "pairwise"])
def test_ordered_options_stay_in_order_in_one_row_or_one_column(served, design):
    from selenium.webdriver.common.by import By

    from study.designs import get_design

    server, plan = served(design)
    with server as (client, store, port):
        driver = chromium_driver()
        try:
            for size in at_each_size(driver, lambda size: f"http://127.0.0.1:{port}/start?participant=A-ORDER-{size}"):
                driver.execute_script("var first = document.querySelector('section.step[data-kind=videos]');"
                                      "document.querySelectorAll('section.step').forEach(function (s) {"
                                      "  s.classList.toggle('current', s === first); });"  # past the briefing
                                      "document.querySelectorAll('fieldset').forEach(function (f) { f.disabled = false; });")
                boxes = [o.rect for o in driver.find_elements(By.CSS_SELECTOR, "section.step.current label.option")]
                assert [o.text for o in driver.find_elements(By.CSS_SELECTOR, "section.step.current label.option")] \
                    == [label for _, label in get_design(design).options(plan)]
                if size == "desktop":  # one row, left to right
                    assert len({b["y"] for b in boxes}) == 1 and [b["x"] for b in boxes] == sorted(b["x"] for b in boxes)
                else:  # one column, top to bottom, each a thumb's size
                    assert len({b["x"] for b in boxes}) == 1 and [b["y"] for b in boxes] == sorted(b["y"] for b in boxes)
                    assert min(b["height"] for b in boxes) >= 44
        finally:
            driver.quit()
