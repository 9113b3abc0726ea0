"""The retargeting of a 3D human pose onto NAO H25's upper body (the paper's Section VI), whose
joints, ranges and kinematics are `robot_sim.nao_spec`'s.

The toolkit's body coordinates (x toward the person's left, which the viewer sees on the right; y
up; z toward the camera, in shoulder widths from the neck) map onto NAO's torso frame by X = z,
Y = x, Z = y, a proper rotation.

Two ways to retarget (`retarget(how=...)`). The default, "ik" (`robot_sim.ik`), places the elbow
and wrist where the human arm points within the joints' ranges, the motors' speeds and outside the
body. "direction", the paper's, is analytic: the upper arm's direction gives pitch and roll, the
forearm's direction in the upper arm's frame gives elbow yaw and roll, and each angle is clamped
to its range. Only directions are used either way, so the human's and the robot's arm lengths
need not match. Head yaw comes from the nose's sideways offset; head pitch and wrist yaw are 0, as
in the paper. How often the human pose passes each range is counted (`Retargeted.clamped`). Where a direction is undefined (a bone of zero length, an arm straight out to
the side for pitch, a straight elbow for elbow yaw) the previous frame's angle is kept (the rest
posture's on the first frame), so the result is always defined and inside the ranges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.skeleton import L_ELBOW, L_SHOULDER, L_WRIST, R_ELBOW, R_SHOULDER, R_WRIST
from robot_sim.directions import arm_angles, head_yaw, to_nao_axes
from robot_sim.ik import retarget_ik
from robot_sim.nao_spec import HIGH, JOINTS, LOW, REST


@dataclass
class Retargeted:
    """Joint angles (T, 12) in JOINTS' order, and how often each joint's range bound (copying
    directions: the frames where the human pose asks for more than the range)."""

    angles: np.ndarray
    beyond: np.ndarray  # (T, 12) bool: copying the human arm's directions would pass the range here
    how: str = "direction"

    @property
    def clamped(self) -> dict:
        """joint name -> the frames where its range bound."""
        return {name: int(self.beyond[:, j].sum()) for j, name in enumerate(JOINTS)}

    def summary(self) -> str:
        bound = {k: v for k, v in self.clamped.items() if v}
        if not bound:
            return f"{len(self.angles)} poses, all within NAO's ranges"
        listed = ", ".join(f"{k} {v}" for k, v in bound.items())
        if self.how == "direction":
            return f"{len(self.angles)} poses; ranges bound: {listed}"
        return f"{len(self.angles)} poses; past NAO's ranges (placed as near as its arm allows): {listed}"


HOWS = ("ik", "direction")


def retarget(poses3d: np.ndarray, how: str = "ik", fps: float | None = None) -> Retargeted:
    """3D poses (T, 8, 3) in body coordinates -> NAO's 12 angles (T, 12), inside the ranges.

    `how`: "ik" (default) places elbow and wrist within the ranges, the motors' speeds (at `fps`,
    the poses' rate; None: no speed bound) and outside the body (`robot_sim.ik`); "direction"
    copies the arm's directions and clamps each angle (the paper's way).

    >>> pose = np.zeros((1, 8, 3)); pose[0, :, 1] = [0.45, 0, 0, -0.8, -1.5, 0, -0.8, -1.5]
    >>> pose[0, :, 0] = [0, 0, -0.5, -0.5, -0.5, 0.5, 0.5, 0.5]
    >>> np.round(retarget(pose, how="direction").angles[0, [2, 3, 7, 8]], 3)  # arms down: pitch pi/2, roll 0
    array([1.571, 0.   , 1.571, 0.   ])
    >>> retarget(pose).summary()  # a straight elbow is 2 degrees past NAO's range
    "1 poses; past NAO's ranges (placed as near as its arm allows): LElbowRoll 1, RElbowRoll 1"
    """
    if how not in HOWS:
        raise ValueError(f"how = {how!r}; choose one of: {', '.join(HOWS)}")
    poses3d = np.asarray(poses3d, dtype=np.float64)
    if poses3d.ndim != 3 or poses3d.shape[1:] != (8, 3):
        raise ValueError(f"3D poses must have shape (T, 8, 3), got {poses3d.shape}")
    bad = ~np.isfinite(poses3d).all(axis=(1, 2))
    if bad.any():
        raise ValueError(f"the 3D pose of frame {int(np.argmax(bad))} has missing (NaN or infinite) joints; "
                         "fill them in (interpolate) before retargeting")
    p = to_nao_axes(poses3d)
    raw = np.empty((len(p), len(JOINTS)))
    previous = REST.copy()
    for t in range(len(p)):
        angles = previous.copy()
        angles[0] = head_yaw(p[t], previous[0])
        angles[1] = 0.0
        for side, (s, e, w), first in (("L", (L_SHOULDER, L_ELBOW, L_WRIST), 2), ("R", (R_SHOULDER, R_ELBOW, R_WRIST), 7)):
            angles[first:first + 4] = arm_angles(p[t, s], p[t, e], p[t, w], side, previous[first:first + 4])
            angles[first + 4] = 0.0  # wrist yaw, as in the paper
        raw[t] = angles
        previous = np.clip(angles, LOW, HIGH)
    bound = (raw < LOW - 1e-9) | (raw > HIGH + 1e-9)
    if how == "direction":
        return Retargeted(np.clip(raw, LOW, HIGH), bound, how)
    return Retargeted(retarget_ik(p, fps, REST.copy()), bound, how)
