"""The simulated NAO's MuJoCo model (MJCF), built from NAO H25's documented dimensions.

Torso fixed in the world, head and both arms jointed as in `robot_sim.nao` (the same offsets, axes
and ranges, so the simulator's angles mean what the retargeting's mean), legs static. Position
actuators hold each joint's commanded angle, their control range the joint's range. The shapes
are simple (boxes, capsules, spheres) in NAO's white and grey, with eyes so the head's turn shows.

Lighting shows depth, since arms move toward and away from the camera: a key light above, to the
front and side casts shadows on the torso and the floor; a dim headlight fills the rest. The
camera frames the upper body as the stick-figure videos do: the neck at 38% of the height from
the top and the shoulders a third of the height apart.
"""

from __future__ import annotations

from robot_sim.nao import (ELBOW_OFFSET_Y, FOREARM_RADIUS, HAND_OFFSET_X, HAND_OFFSET_Z, HAND_RADIUS, HEAD_CENTRE,
                           HEAD_RADIUS, LIMITS, LOWER_ARM, NECK_OFFSET_Z, SHOULDER_OFFSET_Y, SHOULDER_OFFSET_Z,
                           TORSO_CENTRE, TORSO_HALF, UPPER_ARM, UPPER_ARM_RADIUS)

TIMESTEP = 1 / 600  # s: 20 steps a frame at 30 fps
CAMERA_DISTANCE = 1.0  # m
CAMERA_FOVY = 32.8  # degrees: 0.588 m visible at 1 m, so the 0.196 m shoulders are a third of the height
CAMERA_HEIGHT = NECK_OFFSET_Z - 0.0706  # the neck 12% of the height above the image centre
SLICES, STACKS = 12, 8  # facets of the round shapes: MuJoCo's 28 x 16 took 60% more render time for no visible gain
SHADOW_MAP = 512  # texels: bench/bench_robot.py measures the render time at this size and others
HIP_Z, THIGH, TIBIA, FOOT = -0.085, 0.100, 0.1029, 0.04519  # NAO's legs (m), static here
LINK = '<inertial pos="0 0 0" mass="0.02" diaginertia="2e-6 2e-6 2e-6"/>'  # a joint's housing between two joints
STIFFNESS, DAMPING, ARMATURE = 8.0, 0.2, 0.005  # N m / rad, N m s / rad, kg m^2: stiff, well damped


def _xyz(v) -> str:
    return " ".join(f"{x:.4f}" for x in v)


def _range(joint: str) -> str:
    low, high = LIMITS[joint]
    return f"{low:.4f} {high:.4f}"


def _chain(links: list[tuple[str, str, str, str, list[str]]]) -> str:
    """Nested bodies, each (name, position, joint, joint axis, geoms) inside the one before."""
    if not links:
        return ""
    name, pos, joint, axis, geoms = links[0]
    inner = "\n".join(geoms or [LINK]) + _chain(links[1:])
    return (f'\n<body name="{name}" pos="{pos}">\n<joint name="{joint}" type="hinge" axis="{axis}" '
            f'range="{_range(joint)}" limited="true"/>\n{inner}\n</body>')


def _arm(side: str) -> str:
    y = 1.0 if side == "L" else -1.0
    elbow = f"{UPPER_ARM:.4f} {y * ELBOW_OFFSET_Y:.4f} 0"
    hand = (f'<geom type="capsule" fromto="0.008 0 {-HAND_OFFSET_Z / 2:.4f} {HAND_OFFSET_X - 0.012:.4f} 0 '
            f'{-HAND_OFFSET_Z:.4f}" size="{HAND_RADIUS}" material="joint"/>')
    return _chain([
        (f"{side}_shoulder", f"0 {y * SHOULDER_OFFSET_Y:.4f} {SHOULDER_OFFSET_Z:.4f}", side + "ShoulderPitch", "0 1 0", []),
        (f"{side}_upper_arm", "0 0 0", side + "ShoulderRoll", "0 0 1",
         ['<geom type="sphere" size="0.032" material="joint"/>',
          f'<geom type="capsule" fromto="0 0 0 {elbow}" size="{UPPER_ARM_RADIUS}" material="shell"/>']),
        (f"{side}_elbow", elbow, side + "ElbowYaw", "1 0 0", []),
        (f"{side}_forearm", "0 0 0", side + "ElbowRoll", "0 0 1",
         ['<geom type="sphere" size="0.028" material="joint"/>',
          f'<geom type="capsule" fromto="0 0 0 {LOWER_ARM:.4f} 0 0" size="{FOREARM_RADIUS}" material="shell"/>']),
        (f"{side}_hand", f"{LOWER_ARM:.4f} 0 0", side + "WristYaw", "1 0 0", [hand]),
    ])


def _leg(y: float) -> str:
    knee, ankle = HIP_Z - THIGH, HIP_Z - THIGH - TIBIA
    return f"""
    <geom type="capsule" fromto="0 {y} {HIP_Z} 0 {y} {knee:.4f}" size="0.03" material="shell"/>
    <geom type="capsule" fromto="0 {y} {knee:.4f} 0 {y} {ankle:.4f}" size="0.028" material="shell"/>
    <geom type="box" pos="0.02 {y} {ankle - FOOT / 2:.4f}" size="0.07 0.04 {FOOT / 2:.4f}" material="joint"/>"""


def nao_mjcf(width: int = 640, height: int = 480, shadow_map: int = SHADOW_MAP, samples: int = 0) -> str:
    """The model's XML, with an offscreen buffer of `width` x `height`."""
    actuators = "\n".join(f'    <position name="{j}" joint="{j}" kp="{STIFFNESS}" kv="{DAMPING}" ctrlrange="{_range(j)}"/>'
                          for j in LIMITS)
    return f"""<mujoco model="nao_upper_body">
  <compiler angle="radian"/>
  <option timestep="{TIMESTEP:.6f}" gravity="0 0 -9.81" integrator="implicitfast"/>
  <visual>
    <global offwidth="{width}" offheight="{height}"/>
    <quality shadowsize="{shadow_map}" offsamples="{samples}" numslices="{SLICES}" numstacks="{STACKS}"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <default>
    <joint damping="0.02" armature="{ARMATURE}"/>
    <geom density="600" contype="0" conaffinity="0"/>
  </default>
  <asset>
    <material name="shell" rgba="0.93 0.93 0.91 1" specular="0.3" shininess="0.4"/>
    <material name="joint" rgba="0.42 0.44 0.47 1" specular="0.2"/>
    <material name="eye" rgba="0.15 0.45 0.95 1" emission="0.4"/>
    <texture name="backdrop" type="skybox" builtin="flat" rgb1="0.88 0.89 0.9" rgb2="0.88 0.89 0.9" width="8" height="8"/>
  </asset>
  <worldbody>
    <light name="key" pos="1.0 0.55 1.35" dir="-0.578 -0.318 -0.751" directional="false" castshadow="true"
           diffuse="0.6 0.6 0.6" specular="0.15 0.15 0.15" cutoff="24" exponent="2"/>
    <camera name="front" pos="{CAMERA_DISTANCE} 0 {CAMERA_HEIGHT:.4f}" xyaxes="0 1 0 0 0 1" fovy="{CAMERA_FOVY}"/>
    <body name="torso">
      <geom type="box" pos="{_xyz(TORSO_CENTRE)}" size="{_xyz(TORSO_HALF)}" material="shell"/>
      <geom type="cylinder" pos="0.043 0 0.045" euler="0 1.5708 0" size="0.022 0.006" material="joint"/>
      <body name="head" pos="0 0 {NECK_OFFSET_Z:.4f}">
        <joint name="HeadYaw" type="hinge" axis="0 0 1" range="{_range("HeadYaw")}" limited="true"/>
        {LINK}
        <body name="head_pitch">
          <joint name="HeadPitch" type="hinge" axis="0 1 0" range="{_range("HeadPitch")}" limited="true"/>
          <geom type="cylinder" pos="0 0 0.012" size="0.02 0.015" material="joint"/>
          <geom type="sphere" pos="0 0 {HEAD_CENTRE[2] - NECK_OFFSET_Z:.4f}" size="{HEAD_RADIUS}" material="shell"/>
          <geom type="sphere" pos="0.05 0.022 0.072" size="0.011" material="eye"/>
          <geom type="sphere" pos="0.05 -0.022 0.072" size="0.011" material="eye"/>
        </body>
      </body>{_arm("L")}{_arm("R")}{_leg(0.05)}{_leg(-0.05)}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""
