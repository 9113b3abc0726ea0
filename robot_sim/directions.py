"""The paper's retargeting, pose by pose: NAO's joint angles copied from the directions of a 3D
human arm (`robot_sim.nao.retarget(how="direction")`), also where `robot_sim.ik`'s search starts.

The upper arm's direction gives shoulder pitch and roll, the forearm's direction in the upper
arm's frame gives elbow yaw and roll, and head yaw comes from the nose's sideways offset; only
directions are used, so the human's and the robot's arm lengths need not match.
"""

from __future__ import annotations

import numpy as np

from core.skeleton import NECK, NOSE
from robot_sim.nao_spec import HEAD_REACH, LIMITS, rot_y, rot_z, unit


def to_nao_axes(poses: np.ndarray) -> np.ndarray:
    """Body coordinates (..., 3) -> NAO's torso axes: X = z (forward), Y = x (left), Z = y (up)."""
    return poses[..., [2, 0, 1]]


def head_yaw(p: np.ndarray, previous: float) -> float:
    """Yaw from the nose's sideways offset from the neck (NAO axes: Y sideways)."""
    offset = p[NOSE] - p[NECK]
    if not np.linalg.norm(offset) > 1e-6:
        return previous
    return float(np.arcsin(np.clip(offset[1] / HEAD_REACH, -1.0, 1.0)))


def arm_angles(shoulder, elbow, wrist, side: str, previous: np.ndarray) -> np.ndarray:
    """(ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll) of one arm from its joint positions.

    Pitch is undefined for an arm straight out to the side and elbow yaw for a straight elbow; near
    those poses the new angle is blended with the previous frame's by how well it is defined (so
    the forearm does not spin as the elbow straightens), and taken nearest the previous one modulo
    a full turn (so it does not jump across +-pi)."""
    pitch, roll, yaw, elbow_roll = previous
    upper = unit(elbow - shoulder)
    if upper is not None:
        # upper = RotY(pitch) RotZ(roll) X = (cos p cos r, sin r, -sin p cos r)
        roll = float(np.arcsin(np.clip(upper[1], -1.0, 1.0)))
        pitch = _settle(np.arctan2(-upper[2], upper[0]), pitch, np.hypot(upper[0], upper[2]) / 0.1,
                        LIMITS[side + "ShoulderPitch"])
    fore = unit(wrist - elbow)
    if fore is not None:
        # the forearm in the upper arm's frame: RotX(yaw) RotZ(elbow roll) X
        local = rot_z(-roll) @ rot_y(-pitch) @ fore
        bend = float(np.arccos(np.clip(local[0], -1.0, 1.0)))
        sign = -1.0 if side == "L" else 1.0  # the left elbow bends with negative roll
        elbow_roll = sign * bend
        yaw = _settle(np.arctan2(sign * local[2], sign * local[1]), yaw, np.sin(bend) / 0.1, LIMITS[side + "ElbowYaw"])
    return np.array([pitch, roll, yaw, elbow_roll])


def _settle(angle: float, previous: float, defined: float, limits: tuple[float, float]) -> float:
    """`angle` modulo 2 pi: the turn inside `limits` nearest `previous` (or nearest `previous` when
    no turn is inside), blended toward `previous` where `defined` < 1."""
    turns = angle + 2 * np.pi * np.arange(-2, 3)
    inside = turns[(turns >= limits[0]) & (turns <= limits[1])]
    choices = inside if len(inside) else turns
    angle = choices[np.argmin(np.abs(choices - previous))]
    weight = float(np.clip(defined, 0.0, 1.0))
    return float(weight * angle + (1 - weight) * previous)
