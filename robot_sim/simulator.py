"""The simulated NAO: MuJoCo stepping the model of `robot_sim.mjcf` toward commanded joint angles,
rendered offscreen.

Commands are limited to NAO's documented motor speeds (no-load: 8.27 rad/s for the head yaw,
shoulder pitch and elbow yaw motors, 7.19 rad/s for head pitch, shoulder and elbow roll, 24.6 rad/s
for wrist yaw) before the position actuators see them, so the simulated robot cannot move faster
than the real one, and what it does is recorded: `tracking_error` compares the commanded angles
with the simulated ones.

Offscreen rendering needs an OpenGL context without a screen: EGL (Mesa's software rasteriser on
these machines) first, OSMesa when EGL is missing; `MUJOCO_GL` set by the user wins.

Frames are cleaned of shadow speckles (`despeckle`): with Mesa's rasteriser, MuJoCo's shadowed
light leaves scattered single dark pixels on lit surfaces (about 40 a frame at 640x480, mostly on
the feet and soles; the same at every shadow-map size, light distance and depth range tried, so
not the shadow map's resolution but its depth test). A pixel much darker than the surface around
it (all four neighbours, or three with the fourth dark too: pairs of such pixels) takes its
brightest neighbour's colour; edges, lines and anything two pixels wide stay as rendered.
"""

from __future__ import annotations

import os

import numpy as np

from core.errors import UserError
from robot_sim.mjcf import CAMERA_DISTANCE, CAMERA_FOVY, SAMPLES, TIMESTEP, camera_pixels, nao_mjcf
from robot_sim.nao_spec import HIGH, JOINTS, LOW, MAX_SPEED, REST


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

    def __init__(self, width: int = 640, height: int = 480, shadow_map: int | None = None, samples: int = SAMPLES,
                 shadows: bool = True):
        mujoco = import_mujoco()
        self.mujoco = mujoco
        xml = nao_mjcf(width, height, shadow_map, samples, shadows)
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
        frame = self.renderer.render()  # a new array
        top, bottom, left, right = self._robot_box()  # speckles lie on the robot's lit shell, not the backdrop
        frame[top:bottom, left:right] = despeckle(frame[top:bottom, left:right])
        return frame

    def _robot_box(self) -> tuple[int, int, int, int]:
        """The pixel rows and columns (top, bottom, left, right) that every shape of the robot lies
        within in the front camera's frame, from each shape's bounding sphere."""
        centres = self.data.geom_xpos
        pixels = camera_pixels(centres, self.width, self.height)
        focal = self.height / 2 / np.tan(np.radians(CAMERA_FOVY / 2))
        reach = self.model.geom_rbound * focal / np.maximum(CAMERA_DISTANCE - centres[:, 0] - self.model.geom_rbound, 0.1)
        low, high = (pixels - reach[:, None]).min(0) - 2, (pixels + reach[:, None]).max(0) + 2
        left, top = np.clip(np.floor(low), 0, [self.width, self.height]).astype(int)
        right, bottom = np.clip(np.ceil(high), 0, [self.width, self.height]).astype(int)
        return top, bottom, left, right

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


SPECKLE = 40  # green levels: a pixel this much darker than the surface around it is a speckle


def despeckle(frame: np.ndarray, margin: int = SPECKLE) -> np.ndarray:
    """`frame` (H, W, 3) uint8 with isolated dark pixels, and isolated pairs of them, filled from
    their brightest neighbour (see the module's docstring); a new array where anything changed."""
    green = frame[..., 1].astype(np.int16)
    padded = np.pad(green, 1, mode="edge")
    limit = green + margin
    up, down = padded[:-2, 1:-1] > limit, padded[2:, 1:-1] > limit  # each neighbour much brighter?
    left, right = padded[1:-1, :-2] > limit, padded[1:-1, 2:] > limit
    but_left, but_right = up & down & right, up & down & left  # all brighter but the one named
    but_up, but_down = down & left & right, up & left & right
    speck = up & down & left & right
    speck[:, 1:] |= but_left[:, 1:] & but_right[:, :-1]  # a pair side by side: each dark toward the other
    speck[:, :-1] |= but_right[:, :-1] & but_left[:, 1:]
    speck[1:] |= but_up[1:] & but_down[:-1]  # a pair one above the other
    speck[:-1] |= but_down[:-1] & but_up[1:]
    rows, cols = np.nonzero(speck)
    if not len(rows):
        return frame
    colours = np.pad(frame, ((1, 1), (1, 1), (0, 0)), mode="edge")
    around = np.stack([colours[rows, cols + 1], colours[rows + 2, cols + 1], colours[rows + 1, cols],
                       colours[rows + 1, cols + 2]])  # up, down, left, right
    brightest = around[..., 1].argmax(axis=0)
    out = frame.copy()
    out[rows, cols] = around[brightest, np.arange(len(rows))]
    return out


def tracking_error(commanded: np.ndarray, simulated: np.ndarray) -> dict[str, float]:
    """Mean and largest absolute difference (rad) between commanded and simulated angles, over all
    joints and frames, and the joint where it is largest."""
    error = np.abs(np.asarray(commanded) - np.asarray(simulated))
    worst = int(np.argmax(error.max(axis=0)))
    return {"mean": float(error.mean()), "max": float(error.max()), "worst_joint": JOINTS[worst],
            "p95": float(np.percentile(error, 95))}
