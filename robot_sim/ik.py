"""Retargeting that respects NAO: each frame's arm angles placing the elbow and wrist where the
human arm points, inside the joints' ranges, no faster than the motors, and outside the body.

Copying directions (`robot_sim.nao.retarget(how="direction")`, the paper's way) clamps each angle
to its range on its own: where a human elbow bends past NAO's 88.5 degrees, the elbow is pinned at
its limit and the forearm points wherever the other angles leave it, and a hand can pass through
the torso. Here, per frame and arm, the four angles (shoulder pitch and roll, elbow yaw and roll)
solve a bounded least-squares problem (`scipy.optimize.least_squares`):

- the targets: the elbow at the human upper arm's direction times NAO's upper arm, the wrist at
  the forearm's direction times NAO's forearm from there (so a reachable pose is reproduced
  exactly, as by copying directions);
- the bounds: each joint's range intersected with what its motor reaches from the previous
  frame's angle within one frame (`robot_sim.nao_spec.MAX_SPEED`);
- no penetration: points along the upper arm, forearm and hand kept `CLEARANCE` outside the torso
  (a box) and the head (a sphere), the simulated NAO's own shapes (`robot_sim.nao`), as a steep
  penalty;
- smoothness: a small pull toward the previous frame's angles, which also settles the elbow's yaw
  where a straight elbow leaves it free.

Where the human pose is out of NAO's reach (an elbow bent past its range), the solution sits at
the limit with the wrist as near its target as the arm allows; `quality` reports how often that
happens, separately from the limits the solution touches on poses the robot could take.
"""

from __future__ import annotations

import numpy as np

from core.skeleton import L_ELBOW, L_SHOULDER, L_WRIST, R_ELBOW, R_SHOULDER, R_WRIST
from robot_sim import nao_spec as spec
from robot_sim.directions import arm_angles, head_yaw, to_nao_axes

CLEARANCE = 0.01  # m: the arm's surface at least this far from the torso's and head's
POSITION_UNIT = 0.01  # m: residuals in centimetres
SMOOTHNESS = 0.5  # residual per radian of change from the previous frame (1 cm of error weighs 2 rad)
COLLISION = 30.0  # residual per centimetre inside the clearance: steep, so it wins over the targets
AT_LIMIT = np.radians(0.5)  # an angle this near its range's end is "at the limit"
ARM = {"L": slice(2, 6), "R": slice(7, 11)}  # the four solved angles of each arm in JOINTS' order


def _max_speed() -> np.ndarray:
    return spec.MAX_SPEED


def arm_points(q: np.ndarray, side: str) -> dict[str, np.ndarray]:
    """One arm's elbow, wrist and hand positions and its collision points (torso frame, metres)
    for its four angles `q` (pitch, roll, elbow yaw, elbow roll), wrist yaw 0."""
    y = 1.0 if side == "L" else -1.0
    pitch, roll, yaw, bend = q
    shoulder = np.array([0.0, y * spec.SHOULDER_OFFSET_Y, spec.SHOULDER_OFFSET_Z])
    r_shoulder = spec.rot_y(pitch) @ spec.rot_z(roll)
    elbow = shoulder + r_shoulder @ np.array([spec.UPPER_ARM, y * spec.ELBOW_OFFSET_Y, 0.0])
    r_elbow = r_shoulder @ spec.rot_x(yaw) @ spec.rot_z(bend)
    wrist = elbow + r_elbow[:, 0] * spec.LOWER_ARM
    hand = wrist + r_elbow @ np.array([spec.HAND_OFFSET_X, 0.0, -spec.HAND_OFFSET_Z])
    # the arm as its axes see it (the elbow's 15 mm side offset left out): where the human arm's
    # directions are copied exactly, these are exactly on the targets
    axis_elbow = shoulder + r_shoulder[:, 0] * spec.UPPER_ARM
    touch = np.array([0.5 * (shoulder + elbow), elbow, 0.5 * (elbow + wrist), wrist, 0.5 * (wrist + hand), hand])
    return {"shoulder": shoulder, "elbow": elbow, "wrist": wrist, "hand": hand,
            "axis_elbow": axis_elbow, "axis_wrist": axis_elbow + r_elbow[:, 0] * spec.LOWER_ARM, "touch": touch}


TOUCH_RADII = np.array([spec.UPPER_ARM_RADIUS, spec.UPPER_ARM_RADIUS, spec.FOREARM_RADIUS, spec.FOREARM_RADIUS,
                        spec.HAND_RADIUS, spec.HAND_RADIUS])  # the arm's surface around each point of `touch`


def body_distance(points: np.ndarray) -> np.ndarray:
    """The distance (m) from each point (..., 3) to NAO's torso box, thighs box or head sphere,
    whichever is nearest; negative inside."""
    head = np.sqrt(((points - spec.HEAD_CENTRE) ** 2).sum(-1)) - spec.HEAD_RADIUS
    return np.minimum(np.minimum(_box_distance(points, spec.TORSO_CENTRE, spec.TORSO_HALF),
                                 _box_distance(points, spec.THIGHS_CENTRE, spec.THIGHS_HALF)), head)


def _box_distance(points: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    offset = np.abs(points - centre) - half
    outside = np.sqrt((np.maximum(offset, 0.0) ** 2).sum(-1))
    return np.where(outside > 0, outside, offset.max(-1))


def penetration(points: dict) -> np.ndarray:
    """How far (m) the arm's surface comes inside the clearance around the body, at each point."""
    return np.maximum(0.0, TOUCH_RADII + CLEARANCE - body_distance(points["touch"]))


def arm_targets(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray, side: str, previous: dict | None = None):
    """Where NAO's elbow and wrist go for one human arm (NAO axes): its directions times NAO's
    link lengths from NAO's shoulder; a bone of no length keeps the previous target's direction."""
    y = 1.0 if side == "L" else -1.0
    base = np.array([0.0, y * spec.SHOULDER_OFFSET_Y, spec.SHOULDER_OFFSET_Z])
    upper = spec.unit(elbow - shoulder)
    fore = spec.unit(wrist - elbow)
    if upper is None:
        upper = previous["upper"] if previous else np.array([0.0, 0.0, -1.0])
    if fore is None:
        fore = previous["fore"] if previous else upper
    target_elbow = base + upper * spec.UPPER_ARM
    return {"elbow": target_elbow, "wrist": target_elbow + fore * spec.LOWER_ARM, "upper": upper, "fore": fore}


def solve_arm(target: dict, side: str, previous: np.ndarray, low: np.ndarray, high: np.ndarray,
              copied: np.ndarray | None = None) -> np.ndarray:
    """The four angles nearest the targets within [low, high] and outside the body; `copied`: the
    angles copying the arm's directions, taken as they are when they already fit."""
    from scipy.optimize import least_squares

    def residuals(q):
        points = arm_points(q, side)
        return np.concatenate([(points["axis_elbow"] - target["elbow"]) / POSITION_UNIT,
                               (points["axis_wrist"] - target["wrist"]) / POSITION_UNIT,
                               SMOOTHNESS * (q - previous), COLLISION * penetration(points) / POSITION_UNIT])

    if copied is not None and np.all(copied >= low) and np.all(copied <= high) and \
            not penetration(arm_points(copied, side)).any():
        return copied  # the human arm's directions, exactly: nothing to solve
    margin = 1e-9 + 1e-6 * (high - low)
    start = np.clip(previous, low + margin, high - margin)
    return least_squares(residuals, start, bounds=(low, high), method="trf", x_scale=1.0, xtol=1e-6,
                         ftol=1e-6, max_nfev=60).x


def retarget_ik(poses3d: np.ndarray, fps: float | None, previous: np.ndarray) -> np.ndarray:
    """NAO's 12 angles (T, 12) for 3D poses (T, 8, 3) in NAO's axes; `fps`: the poses' rate (None:
    no speed bound); `previous`: the angles before the first frame. Head as by copying directions."""

    step = None if fps is None else _max_speed() / fps
    out = np.empty((len(poses3d), len(spec.JOINTS)))
    targets = {"L": None, "R": None}
    for t, p in enumerate(poses3d):
        angles = previous.copy()
        angles[0] = head_yaw(p, previous[0])
        angles[[1, 6, 11]] = 0.0  # head pitch and wrist yaw, as in the paper
        for side, (s, e, w) in (("L", (L_SHOULDER, L_ELBOW, L_WRIST)), ("R", (R_SHOULDER, R_ELBOW, R_WRIST))):
            joints = ARM[side]
            low, high = spec.LOW[joints].copy(), spec.HIGH[joints].copy()
            if step is not None and t > 0:  # what the motors reach in one frame
                low = np.maximum(low, previous[joints] - step[joints])
                high = np.minimum(high, previous[joints] + step[joints])
            targets[side] = arm_targets(p[s], p[e], p[w], side, targets[side])
            copied = arm_angles(p[s], p[e], p[w], side, previous[joints])
            angles[joints] = solve_arm(targets[side], side, previous[joints], low, high, copied)
        if step is not None and t > 0:
            angles[0] = np.clip(angles[0], previous[0] - step[0], previous[0] + step[0])
        out[t] = np.clip(angles, spec.LOW, spec.HIGH)
        previous = out[t]
    return out


def quality(poses3d: np.ndarray, retargeted, fps: float) -> dict:
    """How faithfully a retargeting's angles (`nao.Retargeted`, either way) play the 3D poses
    (T, 8, 3, body coordinates) it was made from: shares of
    frames with an arm joint at its limit (`at_limit`, per joint in `joints_at_limit`) and with
    the human pose out of NAO's reach (`out_of_reach`: copying directions would pass a limit), the
    mean elbow and wrist distance (m) from their targets, the share of frames with some part of an
    arm inside the torso or head (`inside`), the deepest such point (m), and the fastest joint (rad/s)."""
    p = to_nao_axes(np.asarray(poses3d, dtype=np.float64))
    angles = retargeted.angles
    arm = np.r_[2:6, 7:11]
    near = (angles[:, arm] < spec.LOW[arm] + AT_LIMIT) | (angles[:, arm] > spec.HIGH[arm] - AT_LIMIT)
    beyond = retargeted.beyond[:, arm].any(axis=1)  # found while retargeting, either way

    elbow_error, wrist_error, inside, deepest = [], [], 0, 0.0
    for t in range(len(p)):
        hit = False
        for side, (s, e, w) in (("L", (L_SHOULDER, L_ELBOW, L_WRIST)), ("R", (R_SHOULDER, R_ELBOW, R_WRIST))):
            target = arm_targets(p[t, s], p[t, e], p[t, w], side)
            points = arm_points(angles[t, ARM[side]], side)
            elbow_error.append(np.linalg.norm(points["axis_elbow"] - target["elbow"]))
            wrist_error.append(np.linalg.norm(points["axis_wrist"] - target["wrist"]))
            depth = (TOUCH_RADII - body_distance(points["touch"])).max()
            if depth > 0:
                hit, deepest = True, max(deepest, float(depth))
        inside += hit
    speed = np.abs(np.diff(angles, axis=0)).max() * fps if len(angles) > 1 else 0.0
    return {"at_limit": float(near.any(axis=1).mean()), "out_of_reach": float(beyond.mean()),
            "at_limit_within_reach": float(near.any(axis=1)[~beyond].mean()) if (~beyond).any() else 0.0,
            "joints_at_limit": {spec.JOINTS[j]: float(near[:, k].mean()) for k, j in enumerate(arm)},
            "elbow_error": float(np.mean(elbow_error)), "wrist_error": float(np.mean(wrist_error)),
            "inside": inside / len(p), "deepest": deepest, "speed": float(speed)}
