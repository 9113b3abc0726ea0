"""Benchmark: the simulated NAO's video rate and Algorithm 1's planning time.

1. Render + encode: a 19 s timeline at 30 fps, written as an mp4 with its speech, at 640x480 and
   1280x720 with the toolkit's settings (4x multisampling, the shadow map sized to the frame,
   speckles filled), against real time (goal: faster than real time at 640x480); then the render
   alone at 640x480 without multisampling, without shadows, and with other shadow-map sizes, so
   each setting's cost is on the record.
2. Planning a 25-word sentence (`robot speak`'s plan): text to the first joint command (TTS, one
   inference per chunk, lifting, retargeting; everything is planned before the first command),
   cold (the model loaded, the speech not cached) and warm, retargeting by the default "ik" and
   by the paper's "direction"; the paper: 0.14 s for its inferences.

    ./dev run python bench/bench_robot.py
"""

import tempfile
import time
from pathlib import Path

import numpy as np

from model.seq2seq.generate import GestureGenerator
from render.speech import synthesize
from render.video import encode_frames
from robot_sim import mjcf
from robot_sim.nao_spec import HIGH, LOW
from robot_sim.simulator import NaoSimulator
from robot_sim.speak import plan_speech

SENTENCE = ("so today I want to show you something that will change the way you think about the whole world "
            "and every big idea in it")


def timeline(seconds: float, fps: int = 30) -> np.ndarray:
    """Smooth random joint angles inside the ranges."""
    t = np.arange(int(seconds * fps)) / fps
    rng = np.random.default_rng(0)
    phase, speed = rng.uniform(0, 6.3, 12), rng.uniform(0.5, 2.0, 12)
    return LOW + (HIGH - LOW) * (0.5 + 0.35 * np.sin(speed * t[:, None] + phase))


def render_only(angles, **settings):
    """Milliseconds a frame to step and render (speckles filled), best of two passes."""
    simulator = NaoSimulator(**settings)
    simulator.render()
    best = float("inf")
    for _ in range(2):
        started = time.perf_counter()
        for a in angles:
            simulator.step(a, 1 / 30)
            simulator.render()
        best = min(best, (time.perf_counter() - started) / len(angles))
    simulator.close()
    return 1000 * best


def main():
    speech = synthesize(" ".join([SENTENCE] * 3))  # about 19 s
    angles = timeline(speech.duration)
    seconds = len(angles) / 30
    with tempfile.TemporaryDirectory() as folder:
        for size in ((640, 480), (1280, 720)):
            runs = []
            for _ in range(2):
                simulator = NaoSimulator(*size)

                def frames():
                    for a in angles:
                        simulator.step(a, 1 / 30)
                        yield simulator.render().tobytes()

                started = time.perf_counter()
                encode_frames(frames(), size, 30, speech, Path(folder) / "nao.mp4", "rgb24")
                runs.append(time.perf_counter() - started)
                simulator.close()
            goal = " (goal: faster than real time)" if size == (640, 480) else ""
            print(f"render + encode, {seconds:.0f} s at {size[0]}x{size[1]}, 30 fps, with speech, 4x multisampling, "
                  f"shadow map {mjcf.shadow_map_size(size[1])}: {min(runs):.1f} s (best of 2: "
                  f"{', '.join(f'{r:.1f}' for r in runs)}), {seconds / min(runs):.2f}x real time{goal}")
    short = angles[:150]
    print(f"render alone, 640x480, the toolkit's settings: {render_only(short):.1f} ms a frame")
    for label, settings in (("no multisampling", {"samples": 0}), ("no shadows", {"shadows": False}),
                            ("shadow map 1024", {"shadow_map": 1024}), ("shadow map 2048", {"shadow_map": 2048})):
        print(f"render alone, 640x480, {label}: {render_only(short, **settings):.1f} ms a frame")

    started = time.perf_counter()
    generator = GestureGenerator()
    load = time.perf_counter() - started
    cold = plan_speech(SENTENCE + " now", generator)  # a sentence the speech cache has not seen
    warm = [plan_speech(SENTENCE, generator).timings for _ in range(5)]
    words = len(SENTENCE.split())
    print(f"plan, {words} words, cold (speech synthesised): first command after "
          f"{1000 * cold.timings['first_command']:.0f} ms (TTS {1000 * cold.timings['tts']:.0f}, inference "
          f"{1000 * cold.timings['inference']:.0f}, lifting + retargeting {1000 * cold.timings['retargeting']:.0f}); "
          f"model load {load:.1f} s once")
    best = min(warm, key=lambda t: t["first_command"])
    print(f"plan, warm (speech cached), best of 5: first command after {1000 * best['first_command']:.0f} ms "
          f"(inference {1000 * best['inference']:.0f} ms, lifting + retargeting {1000 * best['retargeting']:.0f} ms "
          f"for {len(cold.times)} keys; the paper: 140 ms for its inferences)")
    direction = min((plan_speech(SENTENCE, generator, retarget="direction").timings for _ in range(5)),
                    key=lambda t: t["first_command"])
    print(f"plan, warm, --retarget direction (the paper's): first command after "
          f"{1000 * direction['first_command']:.0f} ms (lifting + retargeting {1000 * direction['retargeting']:.0f} ms)")


if __name__ == "__main__":
    main()
