"""The page's video player and watch script (`study/designs/watch.js` with `player.css`, every
design's) in a real browser: whatever a participant does to get ahead (a click, a tap or a drag on
the player's bar, a script setting `currentTime` or `playbackRate`, hiding the tab, the sound off
where the design needs it), the video counts as watched only for what played at normal speed in
view, and its end unlocks nothing until it was so watched to its end (before, one click on
Chromium's native timeline ended a video). A tap on the picture plays and pauses it; the videos
download only when asked, in order. `tests/test_pilot.py` and `tests/test_side_by_side_pages.py`
drive the same script through the study server's pages."""

import time
from importlib import resources

import numpy as np
import pytest

from tests_helpers import chromium_driver, chromium_missing, wait_for

PAGE = """<!doctype html><html lang="en"><head><style>{style}</style></head><body style="margin:0; width:640px">
<div id="here"></div><div id="later"></div>
<input id="watched" value="0"><input id="plays" value="0"><input id="hidden" value="0"><input id="muted" value="0">
<span id="ended"></span>
<script>{steps}{script}
var sound = location.hash !== "#silent";
var made = player("v.mp4", "the video", sound), later = player("v.mp4?2", "the next video", sound);
document.getElementById("here").appendChild(made.box);
document.getElementById("later").appendChild(later.box);
var v = made.video, fields = {{}};
["watched", "plays", "hidden", "muted"].forEach(function (k) {{ fields[k] = document.getElementById(k); }});
watchVideo(made, fields, function () {{ document.getElementById("ended").textContent = "ended at " + v.currentTime; }},
           sound);
var want = deliver([[made], [later]]);
if (location.search !== "?wait") {{ want(0); }}
</script></body></html>"""
needs_chromium = pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    from core.types import Motion
    from render.speech import synthesize
    from render.video import write_video

    folder = tmp_path_factory.mktemp("watch")
    speech = synthesize("We walked down to the river and counted the boats.", engine="espeak",
                        cache=folder / "speech")
    write_video(Motion(np.zeros((round(speech.duration * 12), 8, 2)), 12.0), speech, folder / "v.mp4")
    designs = resources.files("study.designs")
    (folder / "page.html").write_text(PAGE.format(
        script=designs.joinpath("watch.js").read_text(), steps=designs.joinpath("steps.js").read_text(),
        style=designs.joinpath("player.css").read_text()))
    return folder / "page.html", speech.duration


@pytest.fixture
def browser(page):
    driver = chromium_driver()
    yield driver, page[0], page[1]
    driver.quit()


def value(driver, name: str) -> float:
    return float(driver.find_element("id", name).get_attribute("value"))


def ended(driver) -> str:
    return driver.find_element("id", "ended").text


def start(driver, path, hash_=""):
    """The page, once the video can play: press its Play button and let a second play."""
    driver.get(path.as_uri() + hash_)
    button = driver.find_element("css selector", "#here .play")
    wait_for(button.is_enabled, "the video ready to play")
    button.click()
    wait_for(lambda: driver.execute_script("return v.currentTime") > 0.8, "a second played")
    return button


def watch_to_the_end(driver, duration, since):
    wait_for(lambda: ended(driver), "the end, watched")
    assert value(driver, "watched") >= duration - 0.5  # it ended because it was watched, all of it
    assert time.monotonic() - since >= duration - 1.0 - 0.3  # played, not jumped: the clock says so


def tap(driver, x, y):
    """A finger's tap at page coordinates (touch events, as a phone sends them)."""
    driver.execute_cdp_cmd("Emulation.setTouchEmulationEnabled", {"enabled": True, "maxTouchPoints": 1})
    for kind, points in (("touchStart", [{"x": x, "y": y}]), ("touchEnd", [])):
        driver.execute_cdp_cmd("Input.dispatchTouchEvent", {"type": kind, "touchPoints": points})


def track_point(driver, share):
    box = driver.execute_script("return document.querySelector('#here .track').getBoundingClientRect().toJSON()")
    return box["x"] + share * box["width"], box["y"] + box["height"] / 2


@needs_chromium
@pytest.mark.parametrize("how", ["click", "tap", "drag", "currentTime", "playbackRate"])
def test_nothing_gets_a_participant_ahead_of_what_they_watched(browser, how):
    from selenium.webdriver.common.action_chains import ActionChains

    driver, path, duration = browser
    start(driver, path)
    since = time.monotonic() - driver.execute_script("return v.currentTime")
    track = driver.find_element("css selector", "#here .track")
    if how == "click":
        ActionChains(driver).move_to_element_with_offset(track, int(0.4 * track.rect["width"]), 0).click().perform()
    elif how == "tap":
        tap(driver, *track_point(driver, 0.9))
    elif how == "drag":
        ActionChains(driver).move_to_element_with_offset(track, int(-0.45 * track.rect["width"]), 0).click_and_hold() \
            .move_by_offset(int(0.9 * track.rect["width"]), 0).release().perform()
    elif how == "currentTime":
        driver.execute_script("v.currentTime = v.duration - 0.1;")
    else:
        driver.execute_script("v.playbackRate = 16;")
        assert driver.execute_script("return v.playbackRate") == 1  # undone at once
    assert driver.execute_script("return v.currentTime") < 2.2  # pulled back, or never ahead
    watch_to_the_end(driver, duration, since)


@needs_chromium
def test_the_bar_goes_back_to_what_was_watched_and_a_tap_on_the_picture_plays_and_pauses(browser):
    driver, path, duration = browser
    start(driver, path)
    box = driver.execute_script("return v.getBoundingClientRect().toJSON()")
    tap(driver, box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    wait_for(lambda: driver.execute_script("return v.paused"), "paused by a tap on the picture")
    assert driver.find_element("css selector", "#here .play").text == "Play"
    at = driver.execute_script("return v.currentTime")
    driver.execute_script("v.addEventListener('seeked', function () { window.seekedTo = v.currentTime; });")
    tap(driver, *track_point(driver, 0.1 / duration))  # back to the first tenth of a second
    wait_for(lambda: driver.execute_script("return window.seekedTo !== undefined"), "the seek back")
    assert driver.execute_script("return window.seekedTo") < 0.3 < at
    tap(driver, box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    wait_for(lambda: not driver.execute_script("return v.paused"), "played again by a tap")
    # the button follows the video's own events: waited for, as a loaded machine delivers them late
    # (or the short video may have played to its end meanwhile, the button back at Play)
    wait_for(lambda: driver.find_element("css selector", "#here .play").text == "Pause" or
             driver.execute_script("return v.ended"), "the button saying Pause while it plays")
    assert driver.execute_script("return v.ended") or driver.find_element("css selector", "#here .play").text == "Pause"


@needs_chromium
def test_time_with_the_tab_hidden_or_the_sound_off_is_recorded_and_not_watched(browser):
    driver, path, duration = browser
    start(driver, path)
    first = driver.current_window_handle
    driver.switch_to.new_window("tab")  # the participant goes to another tab
    driver.switch_to.window(first)
    assert driver.execute_script("return v.paused")  # it waited for them
    assert driver.find_element("css selector", "#here .overlay").text == \
        "Paused while the page was hidden: press Play to go on."
    at = driver.execute_script("return v.currentTime")
    driver.execute_script("Object.defineProperty(document, 'hidden', {value: true, configurable: true});"
                          "v.play();")  # a browser that plays on while hidden
    wait_for(lambda: value(driver, "hidden") >= 1.0, "a second played hidden")
    assert driver.execute_script("return v.currentTime") <= at + 0.5  # held where watching stopped
    assert value(driver, "watched") <= at + 0.3
    driver.execute_script("delete document.hidden; v.muted = true;")  # in view again, the sound off
    wait_for(lambda: driver.execute_script("return v.paused"), "the video waiting for its sound")
    assert driver.find_element("css selector", "#here .overlay").text == \
        "The sound is off: press Unmute under the video to go on."
    assert driver.find_element("css selector", "#here .sound").text == "Unmute"
    driver.execute_script("v.play();")
    wait_for(lambda: driver.execute_script("return v.paused"), "no playing without sound")
    driver.find_element("css selector", "#here .sound").click()
    assert driver.find_element("css selector", "#here .sound").text == "Mute"
    since = time.monotonic() - driver.execute_script("return v.currentTime")
    driver.find_element("css selector", "#here .play").click()
    watch_to_the_end(driver, duration, since)
    assert value(driver, "hidden") >= 1.0 and value(driver, "muted") < 0.5  # recorded, and not watched


@needs_chromium
def test_without_sound_in_the_design_muted_time_is_watched_and_the_sound_stays_off(browser):
    driver, path, duration = browser
    driver.get(path.as_uri() + "#silent")
    assert driver.find_element("css selector", "#here .nosound").text == "No sound"
    assert not driver.find_elements("css selector", "#here .sound")
    driver.execute_script("v.muted = false;")
    assert driver.execute_script("return v.muted")
    button = driver.find_element("css selector", "#here .play")
    wait_for(button.is_enabled, "ready")
    since = time.monotonic()
    button.click()
    watch_to_the_end(driver, duration, since)


@needs_chromium
def test_videos_download_only_when_asked_one_after_another(browser):
    driver, path, duration = browser
    driver.get(path.as_uri().replace("page.html", "page.html?wait"))
    sources = "return [v.getAttribute('src'), later.video.getAttribute('src')]"
    assert driver.execute_script(sources) == [None, None]
    assert not driver.find_element("css selector", "#here .play").is_enabled()  # nothing to play yet
    asked = driver.execute_script("want(0); " + sources)
    assert asked[0] and asked[1] is None  # the first, alone
    wait_for(lambda: driver.execute_script(sources)[1] is not None, "the next video asked for once the first loaded")
    assert driver.execute_script("return made.state.loaded")
