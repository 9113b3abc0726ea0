"""Benchmark: how the participant's videos arrive over slow and ordinary links.

A Likert batch of three sentences (8-11 s of the default voice each, stick figures of about
1.4 Mbit/s, two methods) served by the study server as a pilot, and one participant in headless
Chromium whose link is held by Chromium's own network conditions (DevTools'
`Network.emulateNetworkConditions`) at 1.6 Mbit/s with 150 ms latency (a slow mobile link), at
9 Mbit/s with 40 ms (an ordinary one) and at 0.8 Mbit/s with 300 ms (slower than the videos play). The participant plays each of the first three videos with
the page's Play button as soon as the page allows it, watches it to its end at normal speed, and
spends `ANSWER_S` seconds on its questions (an attentive participant's 13 items and an
impression; the next video downloads meanwhile). Printed for each video: its size and length, how
long after its page was shown it could be played (the page lets it play once the rest will arrive
before it is needed), the first frame after Play, and the stalls (the video stopping for data)
after it started, with their seconds. Goal: at 1.6 Mbit/s the first video plays without a stall.

    ./dev run python bench/bench_delivery.py
"""

import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
LINKS = {"1.6 Mbit/s, 150 ms": (1.6e6, 150), "9 Mbit/s, 40 ms": (9e6, 40),
         "0.8 Mbit/s, 300 ms": (0.8e6, 300)}  # the last slower than the videos play: the page must wait
ANSWER_S = 20.0  # seconds an attentive participant spends on a video's questions
VIDEOS = 3
TEXTS = ["so today i want to show you how we can hold the whole world in our hands and never let it go",
         "we built this machine in a small garage with our friends, and it took us three long years to get it right",
         "think about the last time you were really happy at work, and what made that day different from all "
         "the others that came before it and after it"]
WATCH = """var v = arguments[0], m = {shown: performance.now(), ready: null, clicked: null, playing: null,
  stalls: 0, stalled: 0, since: null};
window.measured = m;
v.addEventListener("playing", function () {
  var now = performance.now();
  if (m.playing === null) { m.playing = now; }
  if (m.since !== null) { m.stalled += now - m.since; m.since = null; }
});
v.addEventListener("waiting", function () { if (m.playing !== null) { m.stalls += 1; m.since = performance.now(); } });
"""


def make_batch(folder: Path) -> Path:
    from study.batch import build_batch
    from study.stimulus_set import build_stimuli
    from study.study_file import load_study

    texts = ", ".join(f'"{t}"' for t in TEXTS)
    path = folder / "study.toml"
    path.write_text(f'[study]\nseed = 1\nsentences_per_participant = 3\n[sentences]\ntexts = [{texts}]\n'
                    '[methods]\nnames = ["manual", "random"]\n'
                    # the rated pages from a cold start: only the welcome before them (Next at once), no
                    # consent or sound check during which the first video would already arrive
                    '[briefing]\nconsent = ""\naudio_check = false\ndebrief = ""\n')
    study = load_study(path)
    build_stimuli(study, folder / "stimuli", progress=False, log=lambda *a: None)
    build_batch(study, folder / "stimuli", 2, "https://example.org/bench", folder / "batch")
    return folder / "batch"


def until(event, limit: float = 300.0, every: float = 0.05):
    deadline = time.monotonic() + limit
    while not event():
        if time.monotonic() > deadline:
            raise TimeoutError("the page did not get there in time")
        time.sleep(every)


def session(batch: Path, rate: float, latency: float) -> list[dict]:
    """One participant's first `VIDEOS` videos over the link: a row of figures for each."""
    import uvicorn
    from selenium.webdriver.common.by import By

    from study.plan import load_plan
    from study.server import run
    sys.path.insert(0, str(ROOT / "tests"))
    from tests_helpers import chromium_driver

    plan = load_plan(batch)
    app, store, _ = run.build(batch, None, admin_token="ADMIN", local=True)
    server = uvicorn.Server(run.config(app, "127.0.0.1", 0))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    until(lambda: server.started)
    port = server.servers[0].sockets[0].getsockname()[1]
    driver = chromium_driver()
    rows = []
    try:
        driver.execute_cdp_cmd("Network.enable", {})
        driver.execute_cdp_cmd("Network.emulateNetworkConditions", {
            "offline": False, "latency": latency, "downloadThroughput": rate / 8, "uploadThroughput": rate / 8})
        driver.get(f"http://127.0.0.1:{port}/start?participant=BENCH")
        slot = plan.slots[store.arrive("BENCH", "")[0].slot]
        durations = {t.position: t.duration for t in slot.trials}
        sizes = {t.position: (batch / "videos" / Path(t.shown[0].url).name).stat().st_size for t in slot.trials}
        while len(rows) < VIDEOS:
            page = driver.find_element(By.CSS_SELECTOR, "section.step.current")
            kind = page.get_attribute("data-kind")
            if kind == "video":
                position = int(page.get_attribute("data-position"))
                video, button = page.find_element(By.TAG_NAME, "video"), page.find_element(By.CSS_SELECTOR, ".play")
                driver.execute_script(WATCH, video)
                until(button.is_enabled)
                driver.execute_script("window.measured.ready = performance.now(); arguments[0].click();"
                                      "window.measured.clicked = performance.now();", button)
                until(lambda: page.get_attribute("data-ended") == "1")
                m = driver.execute_script("return window.measured")
                rows.append({"video": len(rows) + 1, "MB": sizes[position] / 1e6, "length s": durations[position],
                             "playable after s": (m["ready"] - m["shown"]) / 1000,
                             "first frame after Play s": (m["playing"] - m["clicked"]) / 1000,
                             "stalls": m["stalls"], "stalled s": m["stalled"] / 1000})
                time.sleep(ANSWER_S)  # the participant answers; the next video downloads meanwhile
                driver.execute_script("arguments[0].querySelectorAll('div.item').forEach(function (row) {"
                                      "row.querySelectorAll('input')[2].click(); });"
                                      "arguments[0].querySelector('textarea').value = 'calm gestures, fitting words';",
                                      page)
            else:
                for choice in page.find_elements(By.CSS_SELECTOR, "label.point, label.option")[1:2]:
                    choice.click()
            driver.find_element(By.ID, "next").click()
    finally:
        driver.quit()
        server.should_exit = True
        thread.join()
    return rows


def main() -> None:
    import pandas as pd

    with tempfile.TemporaryDirectory() as tmp:
        batch = make_batch(Path(tmp))
        for name, (rate, latency) in LINKS.items():
            copy = Path(tmp) / f"served_{rate:.0f}"
            shutil.copytree(batch, copy)
            table = pd.DataFrame(session(copy, rate, latency))
            print(f"\n{name} (each video's page shown, played at once when it may, {ANSWER_S:.0f} s of answering):")
            print(table.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
            if name.startswith("1.6"):
                first = table.iloc[0]
                print(f"goal, the first video without a stall at {name}: "
                      f"{'met' if first['stalls'] == 0 else 'NOT met'} ({int(first['stalls'])} stalls)")


if __name__ == "__main__":
    main()
