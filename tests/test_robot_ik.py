"""Retargeting that respects NAO (`robot_sim.ik`): exact where the robot can take the pose, inside
the ranges and the motors' speeds always, never through the body, and as near as the arm allows
where the pose is out of reach (checked against a brute-force search)."""

import itertools

import numpy as np

from robot_sim import ik
from robot_sim.directions import to_nao_axes
from robot_sim.nao import retarget
from robot_sim.nao_spec import HIGH, LOW, MAX_SPEED, forward_kinematics
from study.stimulus_set import unequal_distortion
from test_robot import angle_between, body, poses_of


def clear_of_the_body(angles):
    """Which rows of `angles` keep both arms' surfaces clear of the torso and head."""
    keep = []
    for a in angles:
        keep.append(all(not ik.penetration(ik.arm_points(a[ik.ARM[s]], s)).any() for s in "LR"))
    return np.array(keep)


def test_a_pose_the_robot_can_take_is_reproduced_exactly():
    rng = np.random.default_rng(1)
    angles = rng.uniform(LOW, HIGH, (1500, 12))
    angles[:, [1, 6, 11]] = 0
    angles[:, [5, 10]] = np.clip(angles[:, [5, 10]], LOW[[5, 10]] + 0.15, HIGH[[5, 10]] - 0.15)  # bent, in range
    angles = angles[clear_of_the_body(angles)][:400]
    result = retarget(poses_of(angles), how="ik")  # no speed bound: each frame on its own
    again, truth = forward_kinematics(result.angles), forward_kinematics(angles)
    for side in "LR":
        for link in ("upper_arm", "forearm"):
            error = np.degrees(angle_between(truth[f"{side}_{link}"], again[f"{side}_{link}"]))
            assert error.max() < 0.05, (side, link, error.max())


def test_ranges_speeds_and_the_body_hold_on_any_motion():
    """Random, jerky human motion: every angle in its range, no joint faster than its motor at the
    poses' rate, no part of an arm inside the torso or head."""
    rng = np.random.default_rng(2)
    poses = np.zeros((120, 8, 3))
    poses[:, 0] = [0, 0.45, 0.1]
    poses[:, 2], poses[:, 5] = [-0.5, 0, 0], [0.5, 0, 0]
    for s, e, w in ((2, 3, 4), (5, 6, 7)):
        poses[:, e] = poses[:, s] + rng.normal(0, 0.5, (120, 3))
        poses[:, w] = poses[:, e] + rng.normal(0, 0.5, (120, 3))
    result = retarget(poses, how="ik", fps=12)
    assert (result.angles >= LOW - 1e-9).all() and (result.angles <= HIGH + 1e-9).all()
    assert (np.abs(np.diff(result.angles, axis=0)) * 12 <= MAX_SPEED + 1e-6).all()
    quality = ik.quality(poses, result, 12)
    assert quality["inside"] == 0 and quality["speed"] <= MAX_SPEED.max() + 1e-6
    copied = retarget(poses, how="direction")
    assert ik.quality(poses, copied, 12)["inside"] > 0.2  # copying directions went through the body


def test_a_hand_reaching_across_the_chest_stays_in_front_of_it():
    """The right forearm pointing across to the left, close to the chest: copying directions puts
    the hand inside the torso; the solution keeps it in front, near where it points."""
    pose = np.zeros((1, 8, 3))
    pose[0, 0] = [0, 0.45, 0.1]
    pose[0, 2], pose[0, 5] = [-0.5, 0, 0], [0.5, 0, 0]
    pose[0, 3] = pose[0, 2] + [0.0, -0.75, 0.08]  # upper arm down, a little forward
    pose[0, 4] = pose[0, 3] + [0.7, 0.15, 0.0]  # forearm straight across the belly
    pose[0, 6], pose[0, 7] = pose[0, 5] + [0, -0.78, 0], pose[0, 5] + [0, -1.4, 0.1]
    copied = ik.quality(pose, retarget(pose, how="direction"), 12)
    solved = ik.quality(pose, retarget(pose, how="ik"), 12)
    assert copied["inside"] == 1 and copied["deepest"] > 0.01
    assert solved["inside"] == 0 and solved["wrist_error"] < 0.05


def test_out_of_reach_the_wrist_is_as_near_as_a_brute_force_search_finds():
    """An elbow bent 130 degrees (NAO's bends 88.5): the solution sits at the limit, the quality
    says the pose is out of reach, and no angles on a fine grid place the arm better."""
    pose = np.zeros((1, 8, 3))
    pose[0, 0] = [0, 0.45, 0.1]
    pose[0, 2], pose[0, 5] = [-0.5, 0, 0], [0.5, 0, 0]
    pose[0, 3] = pose[0, 2] + [-0.2, -0.7, 0.3]
    bend = np.radians(130)
    pose[0, 4] = pose[0, 3] + 0.65 * np.array([np.sin(bend) * 0.3, -np.cos(bend), np.sin(bend) * 0.95])
    pose[0, 6], pose[0, 7] = pose[0, 5] + [0, -0.78, 0], pose[0, 5] + [0, -1.4, 0.1]
    result = retarget(pose, how="ik")
    quality = ik.quality(pose, result, 12)
    assert quality["out_of_reach"] == 1 and quality["joints_at_limit"]["RElbowRoll"] == 1
    p = to_nao_axes(pose)[0]
    target = ik.arm_targets(p[2], p[3], p[4], "R")

    def cost(q):
        points = ik.arm_points(q, "R")
        if ik.penetration(points).any():
            return np.inf
        return (np.sum((points["axis_elbow"] - target["elbow"]) ** 2) + np.sum((points["axis_wrist"] - target["wrist"]) ** 2))

    grid = [np.linspace(LOW[j], HIGH[j], 15) for j in range(7, 11)]
    best = min(cost(np.array(q)) for q in itertools.product(*grid))
    assert cost(result.angles[0, 7:11]) <= best + 1e-6


def test_the_robot_video_keeps_its_fidelity_and_a_set_warns_when_methods_differ():
    entries = [{"method": "proposed", "fidelity": {"at_limit": 0.8, "wrist_error": 0.012}},
               {"method": "proposed", "fidelity": {"at_limit": 0.7, "wrist_error": 0.010}},
               {"method": "nearest_neighbour", "fidelity": {"at_limit": 0.5, "wrist_error": 0.011}},
               {"method": "manual", "video": "stick.mp4"}]
    notice = unequal_distortion(entries)
    assert notice.startswith("note: NAO plays the methods unequally (frames with a joint at its limit: "
                             "proposed 75%, nearest_neighbour 50% (margin 10%))")
    assert unequal_distortion([dict(e, fidelity=dict(e["fidelity"], at_limit=0.6)) for e in entries[:3]]) is None
