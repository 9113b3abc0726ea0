"""Robot stimuli: a motion played by the simulated NAO, filmed, with the speech.

The same path as the stick-figure videos up to the poses: the 12 fps motion is fitted to the
speech and interpolated to the video's rate (`render.video.fit_to_speech`); then each frame is
lifted to 3D (`robot_sim.lifting`), retargeted to NAO's joints (`robot_sim.nao`), commanded to
the simulator for one frame's time, and the camera's view is encoded with the audio
(`render.video.encode_frames`, under a temporary name, renamed when complete). Measured here
(bench/bench_robot.py): the render dominates, about 20 ms a frame at 640x480 with the 512-texel
shadow map and no multisampling (4x multisampling doubles it; the shadow map costs about 12 ms
whatever its size once a wall behind the robot receives it, so the backdrop is a sky box, which
takes no shadow, and the shadow falls on the robot itself).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.types import Motion, Speech
from robot_sim.lifting import lift
from robot_sim.nao import Retargeted, retarget


@dataclass
class RobotVideo:
    """A robot stimulus: its file, the angles commanded and reached, and the tracking error."""

    path: Path
    commanded: np.ndarray  # (frames, 12) rad
    simulated: np.ndarray  # (frames, 12) rad
    retargeted: Retargeted
    tracking: dict = field(default_factory=dict)


def robot_angles(motion: Motion) -> Retargeted:
    """A 2D (or 3D) motion's NAO joint angles, frame by frame."""
    poses = motion.poses if motion.poses.shape[2] == 3 else lift(motion.poses)
    return retarget(poses)


def write_robot_video(motion: Motion, speech: Speech | None, path: str | Path, fps: float = 30,
                      size: tuple[int, int] = (640, 480)) -> RobotVideo:
    """Write an mp4 of the simulated NAO moving as `motion`, with `speech`'s audio when given."""
    from render.video import encode_frames, fit_to_speech
    from robot_sim.simulator import NaoSimulator, tracking_error

    poses, _ = fit_to_speech(motion, speech, fps)
    retargeted = robot_angles(Motion(poses, fps))
    commanded = retargeted.angles
    simulator = NaoSimulator(*size)
    simulator.reset(commanded[0])
    simulated = np.empty_like(commanded)

    def frames():
        for i, command in enumerate(commanded):
            simulator.step(command, 1 / fps)
            simulated[i] = simulator.angles
            yield simulator.render().tobytes()

    try:
        written = encode_frames(frames(), size, fps, speech, path, "rgb24")
    finally:
        simulator.close()
    return RobotVideo(written, commanded, simulated, retargeted, tracking_error(commanded, simulated))
