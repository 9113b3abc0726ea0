"""The simulated NAO's MuJoCo model (MJCF), built from NAO H25's documented dimensions.

Torso fixed in the world, head and both arms jointed as in `robot_sim.nao` (the same offsets, axes
and ranges, so the simulator's angles mean what the retargeting's mean), the legs static, standing. Position actuators hold each joint's commanded angle, their control range the joint's
range.

The look is NAO's, from its published dimensions (574 mm tall, the torso's origin 333 mm above the
floor: the legs' HipOffsetZ 85, thigh 100, tibia 102.9 and foot height 45.19) and its photographs:
a white head shell with a dark face plate, two round LED eyes (blue, with a dark pupil), grey ear
discs and the tactile plate on top; a rounded chest with the chest button and the two sonar
openings; grey shoulder caps over white upper arms, grey elbows and wrists, white forearms, hands
with a white back, two fingers and a thumb; grey hips, white thighs and shins, grey knees and
ankles, rounded feet. The rounded shapes (head, face, chest, belly, thighs, shins, feet, hand backs)
are meshes made here (`rounded_box`: no mesh file is needed); the rest is MuJoCo's primitives. Matte materials
(little specular light), so no highlight moves across the body as a limb turns. The visible
body stays inside the shapes the retargeting keeps the arms out of (`robot_sim.nao`'s torso and
thighs boxes and head sphere; the ear discs and face plate stand out of the sphere by less than the
retargeting's 1 cm clearance; no hand reaches below the thighs' box), so a hand that keeps out of
those keeps out of what the participant sees (`tests/test_robot_look.py`).

Framing (`tests/test_robot_look.py` checks it): the camera shows the whole robot, feet to raised
hands, with the hands' every reachable position inside the frame at 4:3 and 16:9.

Light (each choice measured or looked at, `bench/bench_robot.py`): a directional key light from
above, to the front and the robot's left casts the shadows that show the arms' depth; its shadow
map spans only the robot (+-0.38 m) with texels about a pixel's size on the robot
(`shadow_map_size`), so shadow edges show no stair steps. Ambient light and the headlight along
the camera's axis keep the shadowed side readable. No floor takes the shadow: the feet stand in
a soft shadow of stacked translucent discs on the backdrop (a floor receiving the key light's
shadow showed the edge of the shadow map's range and acne, and a spotlight's cone drew a bright
pool). Multisampling (4x) smooths every outline; MuJoCo's 28 x 16 facets per round shape took
twice the render time of its 12 x 8 (the software rasteriser is bound by vertices), so the head
and face, where facets would show, are finer meshes of their own.
"""

from __future__ import annotations

import numpy as np

from robot_sim.nao_spec import (ELBOW_OFFSET_Y, FOOT, FOREARM_RADIUS, HAND_OFFSET_X, HAND_OFFSET_Z, HEAD_CENTRE,
                           HEAD_RADIUS, HIP_Y, HIP_Z, LIMITS, LOWER_ARM, NECK_OFFSET_Z, SHOULDER_OFFSET_Y,
                           SHOULDER_OFFSET_Z, THIGH, THIGH_HALF, THIGHS_CENTRE, TIBIA, TORSO_CENTRE, TORSO_HALF,
                           UPPER_ARM, UPPER_ARM_RADIUS)

TIMESTEP = 1 / 600  # s: 20 steps a frame at 30 fps
CAMERA_DISTANCE = 1.45  # m, in front of the torso
CAMERA_HEIGHT = -0.013  # m: the middle between the feet and the highest the hands reach (tests/test_robot_look.py)
CAMERA_FOVY = 29.0  # degrees: feet and raised hands in frame with 4% to spare (0.75 m visible at the robot)
SLICES, STACKS = 12, 8  # facets of MuJoCo's round shapes (the module's docstring says why so few)
EXTENT, SHADOW_CLIP = 0.45, 0.85  # m, share: the model's declared size; the shadow map spans +-0.38 m about the robot
SAMPLES = 4  # multisampling: smooth outlines (bench/bench_robot.py measures its cost)
FLOOR_Z = HIP_Z - THIGH - TIBIA - FOOT  # -0.333 m: NAO stands with its torso's origin this far above the floor
LINK = '<inertial pos="0 0 0" mass="0.02" diaginertia="2e-6 2e-6 2e-6"/>'  # a joint's housing between two joints
STIFFNESS, DAMPING, ARMATURE = 8.0, 0.2, 0.005  # N m / rad, N m s / rad, kg m^2: stiff, well damped
BACKDROP = "0.88 0.89 0.9"  # RGB: a light grey seamless backdrop
# the lights' brightness: ambient, the headlight along the camera's axis (lights what the camera sees
# and so softens the shadows) and the key light (a second, shadowless fill light cost 15% of the
# render time: the rasteriser lights every vertex for every light)
AMBIENT, HEADLIGHT, KEY = 0.32, 0.35, 0.5
LIGHT_DISTANCE = 0.9  # m: the key light from the robot (a directional light: only its depth range depends on it)
KEY_DIR, KEY_AIM = np.array([-0.67, -0.37, -0.65]) / np.linalg.norm([-0.67, -0.37, -0.65]), np.array([0.0, 0.0, -0.03])
# colours (RGBA): NAO's white shell, its grey joints, the near-black face plate, the eyes' blue LEDs
SHELL, GREY, DARK, LED = "0.92 0.92 0.90 1", "0.50 0.52 0.55 1", "0.22 0.23 0.25 1", "0.2 0.5 1.0 1"


def rounded_box(half: tuple[float, float, float], power: float = 4.0, taper: float = 0.0,
                rows: int = 12, columns: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """A superellipsoid |x/a|^p + |y/b|^p + |z/c|^p = 1 (p = `power`: 2 an ellipsoid, larger a box
    with rounded edges) as a closed mesh: vertices (n, 3) and triangles (m, 3). `taper` narrows the
    width (y) toward the bottom: by that share at z = -c. Convex for power >= 1 and taper < 1."""
    a, b, c = half
    e = 2.0 / power

    def signed(value, exponent):
        return np.sign(value) * np.abs(value) ** exponent

    v = np.linspace(-np.pi / 2, np.pi / 2, rows + 1)[1:-1]  # latitudes, the poles added apart
    u = np.linspace(-np.pi, np.pi, columns, endpoint=False)
    vv, uu = np.meshgrid(v, u, indexing="ij")
    x = a * signed(np.cos(vv), e) * signed(np.cos(uu), e)
    y = b * signed(np.cos(vv), e) * signed(np.sin(uu), e)
    z = c * signed(np.sin(vv), e)
    y = y * (1.0 - taper * (1.0 - z / c) / 2.0)
    ring = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    vertices = np.concatenate([ring, [[0.0, 0.0, -c], [0.0, 0.0, c]]])
    bottom, top = len(ring), len(ring) + 1
    faces = []
    for i in range(rows - 2):
        for j in range(columns):
            k, right = i * columns + j, i * columns + (j + 1) % columns
            faces += [(k, right, right + columns), (k, right + columns, k + columns)]
    for j in range(columns):
        faces += [(bottom, (j + 1) % columns, j)]
        last = (rows - 2) * columns
        faces += [(top, last + j, last + (j + 1) % columns)]
    return vertices, np.array(faces)


def _mesh(name: str, half, power: float = 4.0, taper: float = 0.0, rows: int = 12, columns: int = 24) -> str:
    vertices, faces = rounded_box(half, power, taper, rows, columns)
    return (f'<mesh name="{name}" vertex="{" ".join(f"{x:.5f}" for x in vertices.ravel())}" '
            f'face="{" ".join(str(int(i)) for i in faces.ravel())}"/>')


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


def _hand(y: float) -> list[str]:
    """NAO's hand in the wrist's frame (x along the forearm; at WristYaw 0 the palm faces the body's
    middle, the thumb up): a white back, a grey palm, two grey fingers and a thumb, all within
    the retargeting's hand radius of the wrist-to-hand segment."""
    inward = -y  # the palm's side
    tip_x, low_z = HAND_OFFSET_X + 0.009, -HAND_OFFSET_Z
    fingers = [f'<geom type="capsule" fromto="{HAND_OFFSET_X - 0.012:.4f} {inward * 0.002:.4f} {z:.4f} '
               f'{tip_x:.4f} {inward * 0.008:.4f} {z - 0.003:.4f}" size="0.0055" material="grey"/>'
               for z in (low_z - 0.006, low_z + 0.006)]
    return [
        '<geom type="cylinder" fromto="0 0 0 0.008 0 0" size="0.017" material="grey"/>',  # the wrist ring
        f'<geom type="mesh" mesh="hand_back" pos="0.030 {-inward * 0.003:.4f} {low_z / 2:.4f}" material="shell"/>',
        f'<geom type="ellipsoid" pos="0.032 {inward * 0.007:.4f} {low_z / 2:.4f}" size="0.022 0.007 0.017" '
        'material="grey"/>',
        *fingers,
        f'<geom type="capsule" fromto="0.030 {inward * 0.008:.4f} 0.006 0.048 {inward * 0.012:.4f} 0.012" '
        'size="0.0055" material="grey"/>',  # the thumb
    ]


def _arm(side: str) -> str:
    y = 1.0 if side == "L" else -1.0
    elbow = f"{UPPER_ARM:.4f} {y * ELBOW_OFFSET_Y:.4f} 0"
    return _chain([
        (f"{side}_shoulder", f"0 {y * SHOULDER_OFFSET_Y:.4f} {SHOULDER_OFFSET_Z:.4f}", side + "ShoulderPitch", "0 1 0",
         [f'<geom type="ellipsoid" pos="0 {y * 0.012:.4f} 0.004" size="0.036 0.030 0.036" material="grey"/>']),
        (f"{side}_upper_arm", "0 0 0", side + "ShoulderRoll", "0 0 1",
         [f'<geom type="capsule" fromto="0.02 {y * 0.006:.4f} 0 {UPPER_ARM - 0.012:.4f} {y * ELBOW_OFFSET_Y:.4f} 0" '
          f'size="{UPPER_ARM_RADIUS}" material="shell"/>']),
        (f"{side}_elbow", elbow, side + "ElbowYaw", "1 0 0",
         ['<geom type="sphere" size="0.023" material="grey"/>']),
        (f"{side}_forearm", "0 0 0", side + "ElbowRoll", "0 0 1",
         [f'<geom type="capsule" fromto="0.016 0 0 {LOWER_ARM - 0.006:.4f} 0 0" size="{FOREARM_RADIUS}" '
          'material="shell"/>']),
        (f"{side}_hand", f"{LOWER_ARM:.4f} 0 0", side + "WristYaw", "1 0 0", _hand(y)),
    ])


def _leg(y: float) -> str:
    knee, ankle = HIP_Z - THIGH, HIP_Z - THIGH - TIBIA
    side = 1.0 if y > 0 else -1.0
    return f"""
    <geom type="ellipsoid" pos="0 {y:.4f} {HIP_Z:.4f}" size="0.034 0.032 0.030" material="grey"/>
    <geom type="mesh" mesh="thigh" pos="{THIGHS_CENTRE[0]:.4f} {y:.4f} {THIGHS_CENTRE[2]:.4f}" material="shell"/>
    <geom type="cylinder" fromto="0 {y - 0.03:.4f} {knee:.4f} 0 {y + 0.03:.4f} {knee:.4f}" size="0.026" material="grey"/>
    <geom type="mesh" mesh="shin" pos="0.004 {y:.4f} {knee - TIBIA / 2:.4f}" material="shell"/>
    <geom type="ellipsoid" pos="0.004 {y + side * 0.004:.4f} {knee - TIBIA / 2 + 0.01:.4f}" size="0.026 0.022 0.03"
          material="grey"/>
    <geom type="cylinder" fromto="0 {y - 0.026:.4f} {ankle:.4f} 0 {y + 0.026:.4f} {ankle:.4f}" size="0.02" material="grey"/>
    <geom type="mesh" mesh="foot" pos="0.022 {y + side * 0.006:.4f} {FLOOR_Z + 0.022:.4f}" material="shell"/>
    <geom type="box" pos="0.022 {y + side * 0.006:.4f} {FLOOR_Z + 0.0035:.4f}" size="0.078 0.043 0.0025" material="grey"/>"""


SKULL_HALF = np.array([0.055, HEAD_RADIUS, 0.056])  # the head shell, an ellipsoid inside the retargeting's head sphere
FACE_CENTRE, FACE_HALF = np.array([0.021, 0.0, 0.0]), np.array([0.037, 0.047, 0.040])  # the dark plate, an ellipsoid


def _on_face(y: float, z: float, out: float, size: str, material: str) -> str:
    """A disc lying on the face plate at (y, z), its axis along the plate's normal there, its
    centre `out` metres in front of the surface."""
    u, w = (y - FACE_CENTRE[1]) / FACE_HALF[1], (z - FACE_CENTRE[2]) / FACE_HALF[2]
    x = FACE_CENTRE[0] + FACE_HALF[0] * np.sqrt(1.0 - u * u - w * w)
    point = np.array([x, y, z])
    normal = (point - FACE_CENTRE) / FACE_HALF ** 2
    normal /= np.linalg.norm(normal)
    return (f'\n          <geom type="cylinder" pos="{_xyz(point + out * normal)}" zaxis="{_xyz(normal)}" size="{size}" '
            f'material="{material}"/>')


def _head() -> str:
    """The head's shapes about its centre (NAO's head is about as deep as it is wide, its face a
    dark plate with the eyes in it: LED rings around dark pupils)."""
    eyes = "".join(_on_face(y, 0.010, 0.0005, "0.0125 0.0025", "led") + _on_face(y, 0.010, 0.0025, "0.0058 0.0012", "dark")
                   for y in (0.024, -0.024))
    ears = "".join(f"""
          <geom type="cylinder" pos="-0.004 {y:.4f} 0.000" euler="1.5708 0 0" size="0.027 0.005" material="grey"/>
          <geom type="cylinder" pos="-0.004 {1.06 * y:.4f} 0.000" euler="1.5708 0 0" size="0.017 0.003" material="dark"/>"""
                   for y in (0.055, -0.055))
    return f"""
          <geom type="mesh" mesh="skull" material="shell"/>
          <geom type="mesh" mesh="face" pos="{_xyz(FACE_CENTRE)}" material="dark"/>{eyes}{ears}
          <geom type="ellipsoid" pos="-0.006 0 0.050" size="0.030 0.020 0.010" material="grey"/>"""


SHADOW_RINGS = range(8, 0, -1)  # the floor shadow's discs, largest first


def _floor_shadow_meshes() -> str:
    return "\n    ".join(_mesh(f"shadow{k}", (0.07 + 0.01 * k, 0.11 + 0.01 * k, 0.0002), 2.0, rows=2, columns=40)
                          for k in SHADOW_RINGS)


def _floor_shadow() -> str:
    """The soft shadow the robot stands in: stacked translucent discs on the floor, darker toward
    the feet (a floor receiving the key light's shadow showed the shadow map's edge and acne where
    the floor left its range, and doubled the render time)."""
    return "".join(f'<geom type="mesh" mesh="shadow{k}" pos="0.01 0 {FLOOR_Z + 0.0002 * k:.4f}" rgba="0.2 0.2 0.22 0.06"/>'
                   for k in SHADOW_RINGS)


def camera_pixels(points: np.ndarray, width: int = 640, height: int = 480) -> np.ndarray:
    """Where points (..., 3) in the torso frame (m) appear in the front camera's frames of
    `width` x `height`: pixel coordinates (..., 2), x to the right, y down."""
    points = np.asarray(points, dtype=np.float64)
    depth = CAMERA_DISTANCE - points[..., 0]
    focal = height / 2 / np.tan(np.radians(CAMERA_FOVY / 2))
    x = width / 2 + focal * points[..., 1] / depth  # the robot's left is the viewer's right
    y = height / 2 - focal * (points[..., 2] - CAMERA_HEIGHT) / depth
    return np.stack([x, y], axis=-1)


def shadow_map_size(height: int) -> int:
    """The shadow map's size (texels, a power of two) for frames `height` pixels high: its texels
    about as fine as the pixels on the robot, at least 512."""
    pixel = 2 * CAMERA_DISTANCE * np.tan(np.radians(CAMERA_FOVY / 2)) / height
    span = 2 * SHADOW_CLIP * EXTENT
    return int(max(512, 2 ** np.ceil(np.log2(span / pixel))))


def nao_mjcf(width: int = 640, height: int = 480, shadow_map: int | None = None, samples: int = SAMPLES,
             shadows: bool = True) -> str:
    """The model's XML, with an offscreen buffer of `width` x `height` (the shadow map's size by
    `shadow_map_size` unless given; `shadows=False`: the key light casts none)."""
    shadow_map = shadow_map or shadow_map_size(height)
    actuators = "\n".join(f'    <position name="{j}" joint="{j}" kp="{STIFFNESS}" kv="{DAMPING}" ctrlrange="{_range(j)}"/>'
                          for j in LIMITS)
    chest_top = TORSO_CENTRE[2] + TORSO_HALF[2]
    chest_half = (TORSO_HALF[0] - 0.002, TORSO_HALF[1] - 0.002, 0.075)
    chest_z = chest_top - chest_half[2] - 0.002
    front = TORSO_CENTRE[0] + chest_half[0]
    head_z = HEAD_CENTRE[2] - NECK_OFFSET_Z
    return f"""<mujoco model="nao">
  <compiler angle="radian"/>
  <option timestep="{TIMESTEP:.6f}" gravity="0 0 -9.81" integrator="implicitfast"/>
  <statistic center="0 0 -0.03" extent="{EXTENT}"/>
  <visual>
    <global offwidth="{width}" offheight="{height}"/>
    <quality shadowsize="{shadow_map}" offsamples="{samples}" numslices="{SLICES}" numstacks="{STACKS}"/>
    <map znear="0.05" zfar="8" shadowclip="{SHADOW_CLIP}"/>
    <headlight ambient="{AMBIENT} {AMBIENT} {AMBIENT}" diffuse="{HEADLIGHT} {HEADLIGHT} {HEADLIGHT}" specular="0 0 0"/>
  </visual>
  <default>
    <joint damping="0.02" armature="{ARMATURE}"/>
    <geom density="600" contype="0" conaffinity="0"/>
  </default>
  <asset>
    <material name="shell" rgba="{SHELL}" specular="0.08" shininess="0.1"/>
    <material name="grey" rgba="{GREY}" specular="0.05" shininess="0.1"/>
    <material name="dark" rgba="{DARK}" specular="0.1" shininess="0.2"/>
    <material name="led" rgba="{LED}" emission="0.35" specular="0"/>
    <texture name="backdrop" type="skybox" builtin="flat" rgb1="{BACKDROP}" rgb2="{BACKDROP}" width="8" height="8"/>
    {_mesh("skull", SKULL_HALF, 2.0, rows=16, columns=32)}
    {_mesh("face", FACE_HALF, 2.0, rows=16, columns=32)}
    {_mesh("chest", chest_half, 3.5, 0.22)}
    {_mesh("belly", (0.040, 0.058, 0.030), 3.0, 0.1)}
    {_mesh("thigh", THIGH_HALF, 3.0, 0.1)}
    {_mesh("shin", (0.034, 0.031, 0.048), 3.0, 0.15)}
    {_mesh("foot", (0.080, 0.044, 0.021), 3.5)}
    {_mesh("hand_back", (0.024, 0.009, 0.019), 3.0)}
    {_floor_shadow_meshes()}
  </asset>
  <worldbody>
    <light name="key" pos="{_xyz(KEY_AIM - LIGHT_DISTANCE * KEY_DIR)}" dir="{_xyz(KEY_DIR)}" directional="true" castshadow="{str(shadows).lower()}"
           diffuse="{KEY} {KEY} {KEY}" specular="0.05 0.05 0.05"/>
    {_floor_shadow()}
    <camera name="front" pos="{CAMERA_DISTANCE} 0 {CAMERA_HEIGHT:.4f}" xyaxes="0 1 0 0 0 1" fovy="{CAMERA_FOVY}"/>
    <body name="torso">
      <geom type="mesh" mesh="chest" pos="{TORSO_CENTRE[0]:.4f} 0 {chest_z:.4f}" material="shell"/>
      <geom type="mesh" mesh="belly" pos="{TORSO_CENTRE[0]:.4f} 0 {chest_z - chest_half[2] - 0.012:.4f}" material="grey"/>
      <geom type="ellipsoid" pos="{TORSO_CENTRE[0]:.4f} 0 {HIP_Z:.4f}" size="0.040 0.075 0.028" material="grey"/>
      <geom type="cylinder" pos="{front:.4f} 0 0.050" euler="0 1.5708 0" size="0.021 0.004" material="grey"/>
      <geom type="cylinder" pos="{front + 0.002:.4f} 0 0.050" euler="0 1.5708 0" size="0.012 0.003" material="led"/>
      <geom type="cylinder" pos="{front - 0.004:.4f} 0.036 0.006" euler="0 1.5708 0" size="0.011 0.004" material="dark"/>
      <geom type="cylinder" pos="{front - 0.004:.4f} -0.036 0.006" euler="0 1.5708 0" size="0.011 0.004" material="dark"/>
      <body name="head" pos="0 0 {NECK_OFFSET_Z:.4f}">
        <joint name="HeadYaw" type="hinge" axis="0 0 1" range="{_range("HeadYaw")}" limited="true"/>
        {LINK}
        <geom type="cylinder" pos="0 0 -0.004" size="0.021 0.014" material="grey"/>
        <body name="head_pitch">
          <joint name="HeadPitch" type="hinge" axis="0 1 0" range="{_range("HeadPitch")}" limited="true"/>
          {LINK}
          <body name="skull" pos="0 0 {head_z:.4f}">{_head()}
          </body>
        </body>
      </body>{_arm("L")}{_arm("R")}{_leg(HIP_Y)}{_leg(-HIP_Y)}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""
