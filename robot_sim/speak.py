"""Speaking while gesturing (the paper's Algorithm 1): text -> speech -> gestures -> NAO's joints,
played on the simulated robot in real time, or exported for a real NAO.

Planning: the speech is synthesised first; its duration (and, with eSpeak NG or piper, its word
timings) decides the words of each 12 fps chunk, one inference each (`core.chunking`); the 2D
poses are lifted to 3D and retargeted, giving a timeline of 12 angles at 12 Hz as long as the
speech. Everything is planned before the first command, so the time to the first command is the
whole planning time (`SpeechPlan.timings`).

Playing: a loop driven by the clock sends the timeline's command for each moment (interpolated
between its 12 Hz keys, as NAOqi's angleInterpolation does) to the simulator while the audio
plays, stepping the physics by the time that really passed; each command's lateness and the
simulated angles at 30 fps are recorded, so the played run can be written as a video afterwards.

Export: the timeline as the arguments of `ALMotion.angleInterpolation(names, angleLists,
timeLists, isAbsolute)` in JSON, with the words' times and each motor's top speed, and a script
(`play_on_nao.py`, written beside it, standing alone) that plays it on a real NAO through NAOqi's
Python 3 SDK (`qi`): Autonomous Life off, the Stand posture, the arms to the first pose at a safe
speed, then the robot's own voice saying the text with a bookmark before each word, each word's
gestures sent as the robot reaches it (timed by its pace), no move past a motor's top speed, and
rest afterwards.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from core.chunking import FPS
from core.paths import write_text_atomically
from core.types import Speech
from robot_sim.nao import Retargeted
from robot_sim.nao_spec import HIGH, JOINTS, LOW, MAX_SPEED

VIDEO_FPS = 30


@dataclass
class SpeechPlan:
    """What the robot will say and do: the speech, and the joint angles at 12 Hz over its length."""

    text: str
    speech: Speech
    times: np.ndarray  # (N,) seconds from the start of the speech, strictly increasing
    angles: np.ndarray  # (N, 12) rad, JOINTS' order, inside the ranges
    retargeted: Retargeted
    timings: dict = field(default_factory=dict)  # seconds: tts, inference, retargeting, first_command

    def command(self, t: float) -> np.ndarray:
        """The commanded angles at `t` seconds: linear between the keys, held before and after."""
        return np.array([np.interp(t, self.times, self.angles[:, j]) for j in range(len(JOINTS))])


def plan_speech(text: str, generator=None, tts: str = "espeak", voice: str = "en-us", retarget: str = "ik") -> SpeechPlan:
    """Algorithm 1's plan for `text`: speech, one inference per chunk, lifting and retargeting
    (`retarget`: how, `robot_sim.nao.retarget`)."""
    from model.seq2seq.generate import GestureGenerator
    from render.speech import synthesize
    from robot_sim.video import robot_angles

    started = time.perf_counter()
    speech = synthesize(text, engine=tts, voice=voice)
    spoken = time.perf_counter()
    generator = generator or GestureGenerator()
    inferred_start = time.perf_counter()
    motion = generator.generate(speech.transcript, speech.duration)
    inferred = time.perf_counter()
    retargeted, _ = robot_angles(motion, retarget)
    done = time.perf_counter()
    n = len(retargeted.angles)
    times = (np.arange(n) + 1) / FPS  # NAOqi wants each time after the call, so the first key is 1/12 s in
    return SpeechPlan(text, speech, times, retargeted.angles, retargeted,
                      {"tts": spoken - started, "inference": inferred - inferred_start, "retargeting": done - inferred,
                       "first_command": (spoken - started) + (done - inferred_start)})


def naoqi_arguments(plan: SpeechPlan) -> dict:
    """The arguments of ALMotion.angleInterpolation for the plan (angles clipped to the ranges)."""
    angles = np.clip(plan.angles, LOW, HIGH)
    times = [round(float(t), 4) for t in plan.times]
    return {"names": list(JOINTS), "angleLists": [[round(float(a), 5) for a in angles[:, j]] for j in range(len(JOINTS))],
            "timeLists": [times for _ in JOINTS], "isAbsolute": True}


def export_naoqi(plan: SpeechPlan, path: str | Path) -> tuple[Path, Path]:
    """The plan as JSON for a real NAO, and `play_on_nao.py` beside it; both written atomically."""
    path = Path(path)
    from core.chunking import spread_words

    transcript = plan.speech.transcript
    if not transcript.timed:  # an engine without word times: the paper's even spread
        transcript = spread_words(transcript, plan.speech.duration)
    words = [{"text": w.text, "start": round(float(w.start), 4), "end": round(float(w.end), 4)} for w in transcript]
    data = {"text": plan.text, "speech_seconds": round(plan.speech.duration, 4), "fps": FPS, "words": words,
            "max_speed": dict(zip(JOINTS, MAX_SPEED.tolist())), "angleInterpolation": naoqi_arguments(plan)}
    write_text_atomically(path, json.dumps(data, indent=1, ensure_ascii=False))
    script = write_text_atomically(path.with_name("play_on_nao.py"),
                                   resources.files("robot_sim").joinpath("play_on_nao.py").read_text())
    return path, script


@dataclass
class Playback:
    """What a real-time run did: the commands' lateness, the simulated angles at 30 fps, audio."""

    commanded: np.ndarray  # (frames, 12) the command at each video frame's time
    simulated: np.ndarray  # (frames, 12) the simulated angles then
    lateness: np.ndarray  # (commands,) seconds each command was sent after its time
    audio: str  # how the audio was played, or why not


def play(plan: SpeechPlan, simulator, clock=time.monotonic, sleep=time.sleep, audio: bool = True) -> Playback:
    """Play the plan on `simulator` in real time: commands at 12 Hz while the speech plays."""
    audio_note = _start_audio(plan.speech.wav_path) if audio else "audio off"
    frames = max(1, int(plan.speech.duration * VIDEO_FPS))
    commanded = np.empty((frames, len(JOINTS)))
    simulated = np.empty_like(commanded)
    simulator.reset(plan.command(0.0))
    lateness = []
    start = last = clock()
    frame = 0
    ticks = sorted(set(np.round(np.concatenate([plan.times, np.arange(frames) / VIDEO_FPS]), 6)))
    for tick in ticks:
        wait = start + tick - clock()
        if wait > 0:
            sleep(wait)
        now = clock()
        simulator.step(plan.command(now - start), max(now - last, 1e-6))
        last = now
        if np.isclose(plan.times, tick, atol=1e-6).any():
            lateness.append(now - start - tick)
        while frame < frames and frame / VIDEO_FPS <= tick + 1e-6:
            commanded[frame], simulated[frame] = plan.command(frame / VIDEO_FPS), simulator.angles
            frame += 1
    commanded[frame:], simulated[frame:] = commanded[frame - 1], simulated[frame - 1]
    return Playback(commanded, simulated, np.array(lateness), audio_note)


def _start_audio(wav: str | Path) -> str:
    """Start playing the wav in the background with the system's player; why not, if not."""
    for player in ("aplay", "paplay", "afplay"):
        if shutil.which(player):
            process = subprocess.Popen([player, str(wav)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            try:
                process.wait(timeout=0.2)
            except subprocess.TimeoutExpired:
                return f"playing through {player}"
            return f"no audio: {player} failed ({(process.stderr.read() or b'').decode(errors='replace').strip()[:80]})"
    return "no audio player here (aplay, paplay or afplay): played silently"


def write_playback_video(plan: SpeechPlan, playback: Playback, simulator, path: str | Path) -> Path:
    """The played run as a video: the recorded simulated angles at 30 fps, with the speech."""
    from render.video import encode_frames

    def frames():
        for angles in playback.simulated:
            simulator.data.qpos[simulator.qpos] = angles
            simulator.mujoco.mj_forward(simulator.model, simulator.data)
            yield simulator.render().tobytes()

    return encode_frames(frames(), (simulator.width, simulator.height), VIDEO_FPS, plan.speech, path, "rgb24")
