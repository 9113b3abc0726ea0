"""The briefing every design's session has around its rated pages, from the study file's
[briefing] table: a welcome page (what the study asks, how long it takes, what the participant
needs), information and consent, an audio check, practice pages, and a debrief before Submit.

- **Consent**: the study file's text (the experimenter's ethics-approved wording; the default is a
  neutral starting point). Declining ends the session at once with the platform's "no consent"
  end (`Platform.leave`): the slot goes back to the study.
- **Audio check** (where the design needs sound, `Design.needs_sound`), HEMVIP's approach: a voice
  says four digits, the participant types them; two tries, each with other digits, then the
  platform's screened-out end. The clips are spoken by the study's own speech engine when the
  batch is built (`make_clips`), published under opaque names beside the videos, and the page
  holds only a salted SHA-256 of each answer: neither the digits nor the file names are on the page.
  A pool of `CLIPS` clips per batch, two for each slot, so one participant's answer does not pass
  everyone.
- **Practice** (`practice = true`): one page as the rated ones, not scored, with a sentence the
  participant does not rate (`practice_trials`); its answers never leave the page.
- **Estimated time** (`estimated_minutes`), on the welcome page: the videos' lengths, a few seconds
  per answer and most of a minute per written answer, plus the briefing itself.

The briefing's answers (consent, the digits, practice) are the page's own: nothing of them is
submitted or saved (`steps.js`); a participant who submits has consented and passed the check.
"""

from __future__ import annotations

import hashlib
import math
import wave
from pathlib import Path

import numpy as np

DEFAULT_CONSENT = (
    "This is a research study about how people judge the gestures of animated speakers. You will watch short "
    "videos with sound and answer questions about each.\n\n"
    "Taking part is voluntary. You may stop at any time by closing this page; on a crowd platform, return the "
    "task there.\n\n"
    "We record your answers, the time you spend on each page and how the videos were played. We do not record "
    "your name, voice or picture. Your platform's id is kept only to pay you; the data we analyse carry a "
    "pseudonym instead. The researcher's contact is on the platform's page of this study: ask them anything "
    "before you begin.")
DEFAULT_DEBRIEF = (
    "Thank you for taking part. The videos showed gestures made in different ways, some by computer programs "
    "that turn speech into gestures; your answers help us compare them. Please do not tell others what the "
    "videos showed before they take part.")
# [briefing]: key -> (type, default)
TABLE = {"welcome": (str, ""), "consent": (str, DEFAULT_CONSENT), "audio_check": (bool, True),
         "practice": (bool, False), "debrief": (str, DEFAULT_DEBRIEF)}
CLIPS = 8  # the audio check's clips per batch
DIGITS = 4  # digits a clip says
DIGIT_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")
LEAD, GAP = 0.5, 0.6  # seconds of quiet before the first digit and between digits
CLIP_VERSION = 1  # raised when how a clip is made changes (its cache key)
# seconds the estimate allows: per answer chosen, per answer written, for the welcome, consent,
# sound check and debrief pages together
ANSWER_SECONDS, TEXT_SECONDS, BRIEFING_SECONDS = 4.0, 45.0, 120.0


def settings(study) -> dict:
    """What the plan keeps of [briefing] (the audio clips are added when the batch is built)."""
    return {**{key: default for key, (_, default) in TABLE.items()}, **study.briefing}


def check_study(study, where) -> None:
    """Refuse a [briefing] the study cannot run (practice without a sentence to spare)."""
    from core.errors import UserError

    brief = settings(study)
    if brief["practice"] and study.n_sentences is not None and study.sentences_per_participant >= study.n_sentences:
        raise UserError(f"{where('briefing', 'practice')}: a practice page shows a sentence the participant does not "
                        f"rate, and each participant rates all {study.n_sentences}; add a sentence, lower "
                        "[study] sentences_per_participant, or set practice = false")


def practice_trials(study, design, slot, videos: dict, settings: dict) -> tuple:
    """A schedule slot's practice trial (`study.plan.Trial`, position 0): the design's first trial
    of this slot laid out with a sentence the slot does not rate (chosen by the study's seed);
    none when [briefing] practice is off or no sentence is spare."""
    from study.counterbalance import Slot as ScheduleSlot
    from study.plan import Trial

    if not study.briefing.get("practice"):
        return ()
    rated = {s for s, _ in slot.blocks}
    spare = sorted({key[0] for key in videos} - rated)
    if not spare:
        return ()
    sentence = spare[int(np.random.default_rng([study.seed, slot.index, 0x9AC7]).integers(len(spare)))]
    first = design.trials(ScheduleSlot(slot.index, ((sentence, slot.blocks[0][1]),), slot.cycle), videos, settings)[0]
    return (Trial(0, first.sentence_id, first.shown),)


def estimated_minutes(plan, design, slot) -> int:
    """About how long the slot's session takes, in whole minutes (rounded up)."""
    fields = design.fields(plan, slot)
    shown = [s.duration for t in slot.trials for s in t.shown]
    per_video = sum(shown) / max(len(shown), 1)
    videos = sum(1 for name in fields if name.endswith("_watched")) or len(shown)  # check pages' videos too
    chosen = sum(1 for name, f in fields.items() if f.kind == "choice")
    written = sum(1 for f in fields.values() if f.kind == "text")
    seconds = per_video * videos + ANSWER_SECONDS * chosen + TEXT_SECONDS * written + BRIEFING_SECONDS
    if slot.practice:
        pages = max(len(slot.trials), 1)
        seconds += sum(s.duration for t in slot.practice for s in t.shown) + (ANSWER_SECONDS * chosen
                                                                           + TEXT_SECONDS * written) / pages
    return max(1, math.ceil(seconds / 60))


def page_data(plan, design, slot) -> dict:
    """What the page's briefing needs (`briefing.js`): its texts, the estimate, the requirements,
    the slot's two audio clips (address, salt, salted hash), its practice trials."""
    brief = plan.briefing
    devices = [d.strip() for d in str(plan.platform_settings.get("devices", "")).split(",") if d.strip()]
    clips = brief.get("clips", [])
    data = {"welcome": brief.get("welcome", ""), "consent": brief.get("consent", ""),
            "debrief": brief.get("debrief", ""), "minutes": estimated_minutes(plan, design, slot),
            "devices": devices, "sound": design.needs_sound(plan),
            "practice": [{"sentence_id": t.sentence_id, "text": _text(plan, t.sentence_id),
                          "urls": [s.url for s in t.shown]} for t in slot.practice]}
    if clips and design.needs_sound(plan):
        first = slot.number % len(clips)
        second = (first + 1 + slot.number % (len(clips) - 1)) % len(clips) if len(clips) > 1 else first
        data["audio"] = [{k: clips[n][k] for k in ("url", "salt", "sha256")} for n in (first, second)]
    return data


def _text(plan, sentence_id: str) -> str:
    return next((s.text for s in plan.sentences if s.id == sentence_id), "")


# the audio check's clips ------------------------------------------------------------------------------
def draw_digits(seed: int, count: int = CLIPS) -> list[str]:
    """`count` strings of `DIGITS` digits, no digit twice in a row (two alike are easily heard as
    one), drawn from the study's seed."""
    rng = np.random.default_rng([seed, 0xA0D1])
    out = []
    while len(out) < count:
        digits = [int(rng.integers(10))]
        while len(digits) < DIGITS:
            d = int(rng.integers(10))
            if d != digits[-1]:
                digits.append(d)
        text = "".join(map(str, digits))
        if text not in out:
            out.append(text)
    return out


def answer_hash(salt: str, digits: str) -> str:
    """What the page compares a typed answer with: SHA-256 of the salt and the digits, in hex."""
    return hashlib.sha256((salt + digits).encode("ascii")).hexdigest()


def spoken_digit(digit: int, engine: str, voice: str):
    """(pcm int16, sample rate) of one digit's word spoken by the engine, quiet at its ends cut."""
    from render.speech import synthesize

    speech = synthesize(DIGIT_WORDS[digit], engine, voice)
    with wave.open(str(speech.wav_path), "rb") as w:
        rate = w.getframerate()
        pcm = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
    loud = np.flatnonzero(np.abs(pcm.astype(np.int32)) > max(int(np.abs(pcm).max()) // 50, 1))
    return pcm[loud[0]:loud[-1] + 1] if loud.size else pcm, rate


def clip_pcm(digits: str, engine: str, voice: str):
    """(pcm int16, sample rate) of a clip: quiet, then each digit with quiet between, then quiet."""
    parts, rate = [], None
    for d in digits:
        pcm, rate = spoken_digit(int(d), engine, voice)
        parts += [np.zeros(int(rate * (LEAD if not parts else GAP)), dtype="<i2"), pcm]
    parts.append(np.zeros(int(rate * LEAD), dtype="<i2"))
    return np.concatenate(parts), rate


def clip_engine(study) -> str:
    """The engine that speaks the clips: the study's own, but offline (gTTS's needs the internet
    at build time; piper speaks instead)."""
    return "piper" if study.tts == "gtts" else study.tts


def make_clips(study, base_url: str, folder: Path) -> tuple[list[dict], dict[str, Path]]:
    """The batch's audio-check clips: (what the plan keeps of each: its opaque name, address, salt
    and salted hash of its digits; opaque name -> the WAV file made in `folder`)."""
    from core.cache import sha256
    from render.speech import CACHE_VERSION, write_wav

    engine, rng = clip_engine(study), np.random.default_rng([study.seed, 0x5A17])
    kept, files = [], {}
    for digits in draw_digits(study.seed):
        key = hashlib.sha256(f"{CLIP_VERSION} {CACHE_VERSION} {engine} {study.voice} {digits}".encode()).hexdigest()
        path = folder / f"clip_{key[:24]}.wav"
        if not path.exists():  # made once per cache: eSpeak NG's samples depend on what it said before
            write_wav(path, *clip_pcm(digits, engine, study.voice))
        name = f"a_{sha256(path)[:16]}.wav"
        salt = "".join(f"{b:02x}" for b in rng.integers(0, 256, 8))
        kept.append({"name": name, "url": f"{base_url}/{name}", "salt": salt, "sha256": answer_hash(salt, digits)})
        files[name] = path
    return kept, files
