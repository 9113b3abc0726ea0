"""Small helpers the tests share."""

import re
import shutil
import subprocess

import imageio_ffmpeg
import numpy as np


def browser(base: str) -> dict:
    """The headers a browser sends on the study server's pages: it asks for HTML when it opens a
    page, and names the page's origin when it posts a form (the server needs both)."""
    return {"Accept": "text/html,application/xhtml+xml,application/xml;q=0.9,*/*;q=0.8",
            "User-Agent": "Mozilla/5.0 (X11; Linux x86_64) AppleWebKit/537.36 (KHTML, like Gecko) Chrome/140.0",
            "Origin": base.rstrip("/")}


def colour_share(image: np.ndarray, rgb, tolerance: int = 30) -> float:
    """Share of pixels within `tolerance` of a colour."""
    return float(np.mean(np.all(np.abs(image.astype(int) - np.array(rgb)) <= tolerance, axis=-1)))


def chromium_missing() -> str | None:
    """Why a real-browser test cannot run here, or None when it can."""
    if shutil.which("chromium") is None or shutil.which("chromedriver") is None:
        return "Chromium and chromedriver are not installed (./dev test installs them where apt-get can)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "Selenium is not installed"
    return None


def chromium_driver():
    """Headless Chromium through Selenium, videos allowed to play without a click."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                     "--autoplay-policy=no-user-gesture-required", "--window-size=1400,1000"):
        options.add_argument(argument)
    options.binary_location = shutil.which("chromium")
    return webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)


def decoded_seconds(path) -> dict[str, float]:
    """Each stream's decoded length in seconds ("video", "audio"), by decoding every frame and
    sample with ffmpeg (a stream that does not decode is missing)."""
    lengths = {}
    for kind, selector in (("video", "0:v:0"), ("audio", "0:a:0")):
        result = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-stats", "-i", str(path),
                                 "-map", selector, "-f", "null", "-"], capture_output=True, text=True)
        times = re.findall(r"time=(\d+):(\d+):(\d+\.\d+)", result.stderr)
        if result.returncode == 0 and times:
            h, m, s = times[-1]
            lengths[kind] = 3600 * int(h) + 60 * int(m) + float(s)
    return lengths


def wait_for(event, what: str = "the event", limit: float = 300.0) -> None:
    """Wait until `event()` is true: an event, not a time, decides (`limit` only keeps a broken
    build from hanging the suite; a loaded machine is slow, never wrong)."""
    import time

    deadline = time.monotonic() + limit
    while not event():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} did not happen within {limit:.0f} s")
        time.sleep(0.02)


def living_descendants(pid: int) -> set[int]:
    """The processes below `pid` that still run (Linux's /proc; zombies, dead but not yet reaped,
    do not count)."""
    from pathlib import Path

    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # ended while being read
        if fields[0] != "Z":
            parents[int(stat.parent.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def alive(pid: int) -> bool:
    """Whether `pid` runs (a zombie does not)."""
    from pathlib import Path

    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def play_videos(driver, page, rate: float = 16.0) -> None:
    """Play every video of a design's page (`page`: its section) one after another with its own
    Play button, once each can play, asking `rate` (which the page undoes), each to its end; then
    wait until the page counts every one as watched (`data-ended`)."""
    for button in page.find_elements("css selector", ".player .play"):
        wait_for(button.is_enabled, "a video ready to play")
        driver.execute_script("var video = arguments[0].closest('.player').querySelector('video');"
                              "arguments[0].click(); video.playbackRate = arguments[1];", button, rate)
        wait_for(lambda: button.text == "Play again", "the video's end")
    wait_for(lambda: page.get_attribute("data-ended") == "1", "every video's end")


AXE = __import__("pathlib").Path(__file__).resolve().parents[1] / ".venv" / "axe" / "node_modules" / "axe-core" / "axe.min.js"
SIZES = {"desktop": (1366, 768, False), "phone": (412, 915, True)}  # the sizes the pages are checked at


def axe_missing() -> str | None:
    """Why the accessibility checks cannot run here, or None when they can."""
    return chromium_missing() or (None if AXE.is_file() else "axe-core is not installed (./dev test installs it with npm)")


def emulate(driver, size: str) -> None:
    """The browser as a desktop (1366x768) or a phone (412x915, touch)."""
    width, height, phone = SIZES[size]
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                           {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": phone})
    driver.execute_cdp_cmd("Emulation.setTouchEmulationEnabled", {"enabled": phone, "maxTouchPoints": 5})


def at_each_size(driver, address):
    """The page at `address(size)` opened as a desktop, then as a phone: yields each size's name."""
    for size in SIZES:
        emulate(driver, size)
        driver.get(address(size))
        yield size


def accessibility_problems(driver) -> list[str]:
    """axe-core's serious and critical violations on the page as it is now: "rule: target" each."""
    if not driver.execute_script("return typeof axe !== 'undefined'"):
        driver.execute_script(AXE.read_text(encoding="utf-8"))
    driver.set_script_timeout(120)
    found = driver.execute_async_script(
        "var done = arguments[arguments.length - 1];"
        "axe.run(document, {resultTypes: ['violations']}).then(function (r) {"
        "  done(r.violations.filter(function (v) { return v.impact === 'serious' || v.impact === 'critical'; })"
        "    .map(function (v) { return v.id + ': ' + v.nodes.map(function (n) { return n.target.join(' '); })"
        "      .slice(0, 3).join(', '); })); }).catch(function (e) { done(['axe failed: ' + e]); });")
    return found


def every_step_accessible(driver) -> dict[int, list[str]]:
    """A design's page, each of its steps shown in turn with its answers open (the checks see the
    colours a participant meets once a video has played): step -> its serious or critical
    violations, where it has any. A control first: a low-contrast line must be found."""
    driver.execute_script("var p = document.createElement('p'); p.id = 'axe-control'; p.textContent = 'pale';"
                          "p.style.color = '#bbb'; document.body.appendChild(p);")
    control = accessibility_problems(driver)
    assert any(problem.startswith("color-contrast: #axe-control") for problem in control), control
    driver.execute_script("document.getElementById('axe-control').remove();")
    found = {}
    for k in range(driver.execute_script("return document.querySelectorAll('section.step').length")):
        driver.execute_script("document.querySelectorAll('section.step').forEach(function (s, j) {"
                              "  s.classList.toggle('current', j === arguments[0]); });"
                              "document.querySelectorAll('fieldset').forEach(function (f) { f.disabled = false; });", k)
        problems = accessibility_problems(driver)
        if problems:
            found[k] = problems
    return found


def digits_in(wav: bytes, engine: str = "espeak", voice: str = "en-us") -> str:
    """The digits a sound-check clip says, read from its WAV bytes as a listener would hear them:
    each stretch of sound between quiet gaps matched with the engine's own spoken digits (the one
    that correlates best)."""
    import io
    import wave

    import numpy as np

    from study.briefing import spoken_digit

    with wave.open(io.BytesIO(wav), "rb") as w:
        pcm = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").astype(float)
        rate = w.getframerate()
    quiet = np.abs(pcm) < 1
    stretches, start, run = [], None, 0
    for k, q in enumerate(quiet):  # sound between quiet runs of 0.3 s or more
        run = run + 1 if q else 0
        if not q and start is None:
            start = k
        if start is not None and (run >= 0.3 * rate or k == len(pcm) - 1):
            stretches.append(pcm[start:k - run + 1])
            start = None
    def bands(sound):  # per 20 ms frame, the log energy of 24 frequency bands: how it sounds, not its samples
        frame = int(0.02 * rate)
        frames = sound[:len(sound) // frame * frame].reshape(-1, frame) * np.hanning(frame)
        power = np.abs(np.fft.rfft(frames, axis=1)) ** 2
        edges = np.unique(np.geomspace(2, power.shape[1], 25).astype(int))
        return np.log(np.stack([power[:, a:b].sum(axis=1) for a, b in zip(edges, edges[1:])], axis=1) + 1e-3)

    def distance(x, y):  # dynamic time warping of two frame sequences, per step
        cost = np.full((len(x) + 1, len(y) + 1), np.inf)
        cost[0, 0] = 0
        local = np.linalg.norm(x[:, None] - y[None], axis=2)
        for i in range(1, len(x) + 1):
            for j in range(1, len(y) + 1):
                cost[i, j] = local[i - 1, j - 1] + min(cost[i - 1, j], cost[i, j - 1], cost[i - 1, j - 1])
        return cost[-1, -1] / (len(x) + len(y))

    templates = [bands(spoken_digit(d, engine, voice)[0].astype(float)) for d in range(10)]
    return "".join(str(min(range(10), key=lambda d: distance(bands(s), templates[d]))) for s in stretches)


def briefing_step(driver, page, engine: str = "espeak", digits=None) -> None:
    """A briefing page's part as a participant who hears does it, short of Next: agree to take
    part; play the sound check's clip and type the digits it says (read from its served file;
    `digits`: type these instead)."""
    import urllib.request

    kind = page.get_attribute("data-kind")
    if kind == "consent":
        page.find_element("css selector", "input[value=yes]").click()
    if kind == "audio":
        page.find_element("css selector", ".play-clip").click()
        box = page.find_element("css selector", "input.digits")
        wait_for(box.is_enabled, "the clip's end")
        url = driver.execute_script("return arguments[0].querySelector('audio').src", page)
        with urllib.request.urlopen(url) as response:
            heard = digits_in(response.read(), engine)
        box.send_keys(digits if digits is not None else heard)


def pass_briefing(driver, engine: str = "espeak", digits=None) -> None:
    """Through a session's briefing (welcome, consent, sound check: `briefing_step`) on to the
    first page after it; `digits`: typed for the sound check instead of what it says (then only
    as far as that check's first answer)."""
    def current():
        return driver.find_element("css selector", "section.step.current")

    wait_for(lambda: driver.find_elements("css selector", "section.step.current"), "the page's script")
    while current().get_attribute("data-kind") in ("welcome", "consent", "audio"):
        kind = current().get_attribute("data-kind")
        briefing_step(driver, current(), engine, digits)
        driver.find_element("id", "next").click()
        if kind == "audio" and digits is not None:
            return
