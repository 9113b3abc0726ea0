"""NAO H25's upper body as Aldebaran documents it: its 12 joints in NAOqi's names and order, their
ranges and no-load speeds, the links' lengths, the shapes the arms must not pass through, the rest
posture, and the forward kinematics of an arm. Every module that moves, draws or simulates the
robot reads them here (`robot_sim.nao` retargets onto them, `robot_sim.ik` searches within them,
`robot_sim.mjcf` builds the simulated body from them, `robot_sim.simulator` and `robot_sim.speak`
bound speeds by them).

Frames: NAO's torso frame has X forward, Y to the robot's left, Z up, in metres. The kinematic
chain of an arm: shoulder at (0, +-ShoulderOffsetY, ShoulderOffsetZ), ShoulderPitch about Y (0:
the arm points forward; positive lowers it), ShoulderRoll about Z (positive moves the arm to the
robot's left), the upper arm along X with ElbowOffsetY to the side, ElbowYaw about the upper arm,
ElbowRoll about Z (the left arm bends with negative roll, the right with positive), the forearm
along X, WristYaw about the forearm, then the hand offset.
"""

from __future__ import annotations

import numpy as np

# NAOqi's names, in the order of every angle array here
JOINTS = ("HeadYaw", "HeadPitch",
          "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw",
          "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw")
LIMITS = {  # rad
    "HeadYaw": (-2.0857, 2.0857), "HeadPitch": (-0.6720, 0.5149),
    "LShoulderPitch": (-2.0857, 2.0857), "LShoulderRoll": (-0.3142, 1.3265),
    "LElbowYaw": (-2.0857, 2.0857), "LElbowRoll": (-1.5446, -0.0349), "LWristYaw": (-1.8238, 1.8238),
    "RShoulderPitch": (-2.0857, 2.0857), "RShoulderRoll": (-1.3265, 0.3142),
    "RElbowYaw": (-2.0857, 2.0857), "RElbowRoll": (0.0349, 1.5446), "RWristYaw": (-1.8238, 1.8238),
}
LOW = np.array([LIMITS[j][0] for j in JOINTS])
HIGH = np.array([LIMITS[j][1] for j in JOINTS])
# metres
SHOULDER_OFFSET_Y, SHOULDER_OFFSET_Z = 0.098, 0.100
UPPER_ARM, ELBOW_OFFSET_Y, LOWER_ARM = 0.105, 0.015, 0.05595
HAND_OFFSET_X, HAND_OFFSET_Z = 0.05775, 0.01231
NECK_OFFSET_Z = 0.1265
HIP_Y, HIP_Z, THIGH, TIBIA, FOOT = 0.05, -0.085, 0.100, 0.1029, 0.04519  # the legs (static in simulation)
# the body the arms must not pass through (the simulated NAO's shapes, `robot_sim.mjcf`): the torso
# and the thighs' upper part as boxes (centre, half sizes), the head as a sphere (centre, radius), the
# arm links' radii
TORSO_CENTRE, TORSO_HALF = np.array([-0.005, 0.0, 0.0025]), np.array([0.048, 0.072, 0.1125])
THIGH_HALF = np.array([0.036, 0.034, THIGH / 2])  # one thigh's shell
THIGHS_CENTRE = np.array([0.002, 0.0, HIP_Z - THIGH / 2])
THIGHS_HALF = np.array([THIGH_HALF[0], HIP_Y + THIGH_HALF[1], THIGH_HALF[2]])  # both thighs in one box
HEAD_CENTRE, HEAD_RADIUS = np.array([0.0, 0.0, NECK_OFFSET_Z + 0.065]), 0.058
UPPER_ARM_RADIUS, FOREARM_RADIUS, HAND_RADIUS = 0.024, 0.021, 0.016
# the rest posture: arms hanging, elbows slightly bent, palms in (NAO's usual stand, upper body)
REST = np.array([0.0, 0.0, 1.45, 0.15, -1.2, -0.5, 0.0, 1.45, -0.15, 1.2, 0.5, 0.0])
HEAD_REACH = 0.45  # shoulder widths: the nose's distance from the neck's vertical axis for head yaw
# the motors' no-load speeds (rad/s, JOINTS' order): a commanded angle moves at most this fast
MAX_SPEED = np.array([8.27, 7.19, 8.27, 7.19, 8.27, 7.19, 24.6, 8.27, 7.19, 8.27, 7.19, 24.6])


def unit(v: np.ndarray) -> np.ndarray | None:
    """`v` at unit length (None when it has none)."""
    n = np.linalg.norm(v)
    return v / n if n > 1e-6 else None


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def forward_kinematics(angles: np.ndarray) -> dict[str, np.ndarray]:
    """Per frame, in the torso frame (metres): each arm's shoulder, elbow, wrist and hand
    positions and its upper-arm and forearm axes (unit vectors), e.g. "L_elbow", "R_forearm"."""
    angles = np.atleast_2d(np.asarray(angles, dtype=np.float64))
    out = {f"{s}_{k}": np.empty((len(angles), 3)) for s in "LR" for k in
           ("shoulder", "elbow", "wrist", "hand", "upper_arm", "forearm")}
    index = {name: j for j, name in enumerate(JOINTS)}
    for t, a in enumerate(angles):
        for side, y in (("L", 1.0), ("R", -1.0)):
            shoulder = np.array([0.0, y * SHOULDER_OFFSET_Y, SHOULDER_OFFSET_Z])
            r_shoulder = rot_y(a[index[side + "ShoulderPitch"]]) @ rot_z(a[index[side + "ShoulderRoll"]])
            elbow = shoulder + r_shoulder @ np.array([UPPER_ARM, y * ELBOW_OFFSET_Y, 0.0])
            r_elbow = r_shoulder @ rot_x(a[index[side + "ElbowYaw"]]) @ rot_z(a[index[side + "ElbowRoll"]])
            wrist = elbow + r_elbow @ np.array([LOWER_ARM, 0.0, 0.0])
            hand = wrist + r_elbow @ rot_x(a[index[side + "WristYaw"]]) @ np.array([HAND_OFFSET_X, 0.0, -HAND_OFFSET_Z])
            for key, value in (("shoulder", shoulder), ("elbow", elbow), ("wrist", wrist), ("hand", hand),
                               ("upper_arm", r_shoulder[:, 0]), ("forearm", r_elbow[:, 0])):
                out[f"{side}_{key}"][t] = value
    return out
