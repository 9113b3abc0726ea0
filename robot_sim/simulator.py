"""The simulated NAO: MuJoCo stepping the model of `robot_sim.mjcf` toward commanded joint angles,
rendered offscreen.

Commands are limited to NAO's documented motor speeds (no-load: 8.27 rad/s for the head yaw,
shoulder pitch and elbow yaw motors, 7.19 rad/s for head pitch, shoulder and elbow roll, 24.6 rad/s
for wrist yaw) before the position actuators see them, so the simulated robot cannot move faster
than the real one, and what it does is recorded: `tracking_error` compares the commanded angles
with the simulated ones.

Offscreen rendering needs an OpenGL context without a screen: EGL (Mesa's software rasteriser on
these machines) first, OSMesa when EGL is missing; `MUJOCO_GL` set by the user wins.
"""

from __future__ import annotations

import os

import numpy as np

from core.errors import UserError
from robot_sim.mjcf import TIMESTEP, nao_mjcf
from robot_sim.nao import HIGH, JOINTS, LOW, REST

MAX_SPEED = np.array([8.27, 7.19, 8.27, 7.19, 8.27, 7.19, 24.6, 8.27, 7.19, 8.27, 7.19, 24.6])  # rad/s, JOINTS' order


def import_mujoco():
    """mujoco, with an offscreen GL backend chosen (EGL, else OSMesa) unless MUJOCO_GL is set."""
    if "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = "egl" if _has_library("libEGL.so.1") else "osmesa"
        os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
    try:
        import mujoco
    except ImportError as err:
        raise UserError(f"MuJoCo cannot be loaded ({err}); reinstall the toolkit (`./dev` does it)") from err
    return mujoco


def _has_library(name: str) -> bool:
    import ctypes

    try:
        ctypes.CDLL(name)
        return True
    except OSError:
        return False


class NaoSimulator:
    """One simulated NAO; `step(command, seconds)` moves it, `render()` draws the front camera."""

    def __init__(self, width: int = 640, height: int = 480, shadow_map: int | None = None):
        mujoco = import_mujoco()
        self.mujoco = mujoco
        xml = nao_mjcf(width, height) if shadow_map is None else nao_mjcf(width, height, shadow_map)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.qpos = np.array([self.model.joint(name).qposadr[0] for name in JOINTS])
        self.width, self.height = width, height
        self.renderer = None
        self.reset(REST)

    def reset(self, angles: np.ndarray) -> None:
        """Put the robot at `angles` at rest, its commands there too."""
        self.mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos] = np.clip(angles, LOW, HIGH)
        self.data.ctrl[:] = self.data.qpos[self.qpos]
        self.mujoco.mj_forward(self.model, self.data)

    @property
    def angles(self) -> np.ndarray:
        return self.data.qpos[self.qpos].copy()

    def step(self, command: np.ndarray, seconds: float) -> None:
        """Drive toward `command` (clipped to the ranges) for `seconds`, the actuators' set point
        moving no faster than NAO's motors."""
        target = np.clip(command, LOW, HIGH)
        steps = max(1, round(seconds / TIMESTEP))
        for _ in range(steps):
            ctrl = self.data.ctrl
            ctrl[:] = ctrl + np.clip(target - ctrl, -MAX_SPEED * TIMESTEP, MAX_SPEED * TIMESTEP)
            self.mujoco.mj_step(self.model, self.data)

    def render(self) -> np.ndarray:
        """The front camera's view, RGB (height, width, 3) uint8."""
        if self.renderer is None:
            try:
                self.renderer = self.mujoco.Renderer(self.model, self.height, self.width)
            except Exception as err:  # noqa: BLE001 - any GL failure means the same to the user
                raise UserError(f"MuJoCo cannot render offscreen with MUJOCO_GL={os.environ.get('MUJOCO_GL')} ({err}); "
                                "install Mesa's EGL (apt-get install libegl1 libgl1-mesa-dri) or OSMesa "
                                "(libosmesa6)") from err
        self.renderer.update_scene(self.data, camera="front")
        return self.renderer.render()

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


def tracking_error(commanded: np.ndarray, simulated: np.ndarray) -> dict[str, float]:
    """Mean and largest absolute difference (rad) between commanded and simulated angles, over all
    joints and frames, and the joint where it is largest."""
    error = np.abs(np.asarray(commanded) - np.asarray(simulated))
    worst = int(np.argmax(error.max(axis=0)))
    return {"mean": float(error.mean()), "max": float(error.max()), "worst_joint": JOINTS[worst],
            "p95": float(np.percentile(error, 95))}
