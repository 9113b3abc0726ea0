"""The simulated NAO as a participant sees it: the whole robot in frame wherever its hands go,
its visible body inside what the retargeting keeps the hands out of, smooth outlines, no shadow
speckles, and the meshes it is made of closed and the right size."""

import numpy as np
import pytest

from robot_sim import mjcf
from robot_sim.nao_spec import (HEAD_CENTRE, HEAD_RADIUS, HIGH, JOINTS, LOW, REST, THIGHS_CENTRE, THIGHS_HALF, TORSO_CENTRE,
                           TORSO_HALF)
from robot_sim.simulator import NaoSimulator, despeckle, import_mujoco

CLEARANCE = 0.01  # m: how far the retargeting keeps the arms from the torso box and head sphere


def _model():
    mujoco = import_mujoco()
    model = mujoco.MjModel.from_xml_string(mjcf.nao_mjcf())
    return mujoco, model, mujoco.MjData(model)


def _geom_corners(model, data) -> np.ndarray:
    """Every geom's bounding box corners (ngeom, 8, 3) in the world, where the data puts them."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    local = model.geom_aabb[:, None, :3] + signs[None] * model.geom_aabb[:, None, 3:]
    return data.geom_xpos[:, None, :] + np.einsum("gij,gkj->gki", data.geom_xmat.reshape(-1, 3, 3), local)


def test_the_whole_robot_stays_in_frame_wherever_the_hands_go():
    mujoco, model, data = _model()
    qpos = [model.joint(name).qposadr[0] for name in JOINTS]
    rng = np.random.default_rng(0)
    corners = np.array([[LOW[j] if (k >> j) & 1 else HIGH[j] for j in range(12)] for k in range(4096)])
    poses = np.concatenate([rng.uniform(LOW, HIGH, (3000, 12)), corners, REST[None]])
    extremes = {size: [np.inf, np.inf, -np.inf, -np.inf] for size in ((640, 480), (1280, 720))}
    for angles in poses:
        data.qpos[qpos] = angles
        mujoco.mj_kinematics(model, data)
        points = _geom_corners(model, data)
        for (width, height), box in extremes.items():
            pixels = mjcf.camera_pixels(points, width, height)
            box[0], box[1] = min(box[0], pixels[..., 0].min()), min(box[1], pixels[..., 1].min())
            box[2], box[3] = max(box[2], pixels[..., 0].max()), max(box[3], pixels[..., 1].max())
    for (width, height), (left, top, right, bottom) in extremes.items():
        margin = 0.02 * height  # nothing closer to the edge than 2% of the height
        assert left > margin and right < width - margin, (width, height, left, right)
        assert top > margin and bottom < height - margin, (width, height, top, bottom)
        assert bottom - top > 0.85 * height  # and the frame is not mostly empty: feet to raised hands fill it


def test_the_camera_projection_is_the_renderers():
    """`camera_pixels` (which the framing test relies on) puts a body where the rendered frame has it."""
    simulator = NaoSimulator(320, 240)
    angles = REST.copy()
    angles[[2, 3]] = (-1.2, 1.0)  # the left arm up and out, its hand against the backdrop
    simulator.reset(angles)
    frame = simulator.render().astype(int)
    hand = simulator.data.body("L_hand").xpos + simulator.data.body("L_hand").xmat.reshape(3, 3) @ [0.03, 0, 0]
    x, y = np.round(mjcf.camera_pixels(hand, 320, 240)).astype(int)
    backdrop = frame[2, 2]
    assert np.abs(frame[y, x] - backdrop).sum() > 60  # the hand is drawn where the projection says
    simulator.close()


def test_what_is_seen_of_the_body_lies_within_what_the_hands_are_kept_out_of():
    """The retargeting keeps every arm surface CLEARANCE away from its torso and thighs boxes and head
    sphere (`robot_sim.ik.body_distance`), so a visible point of the body nearer to those shapes than
    that cannot be touched: every point of the torso's, head's and thighs' shapes is."""
    from robot_sim.ik import body_distance

    mujoco, model, data = _model()
    mujoco.mj_kinematics(model, data)
    arms = {model.body(f"{side}_{part}").id for side in "LR"
            for part in ("shoulder", "upper_arm", "elbow", "forearm", "hand")}
    lowest = THIGHS_CENTRE[2] - THIGHS_HALF[2]
    checked = 0
    for g in range(model.ngeom):
        if model.geom_bodyid[g] in arms or model.geom_rgba[g, 3] < 1:  # the arms; the floor's shadow
            continue
        points = data.geom_xpos[g] + _surface(model, g) @ data.geom_xmat[g].reshape(3, 3).T
        if points[:, 2].max() < lowest:  # knees, shins and feet: out of every hand's reach (below)
            continue
        points = points[points[:, 2] >= lowest]
        assert body_distance(points).max() < CLEARANCE + 0.001, model.geom(g).name or g
        checked += 1
    assert checked >= 25


def _surface(model, g) -> np.ndarray:
    """Points on geom g's surface in its own frame (a mesh's vertices; a primitive sampled)."""
    kind, size = model.geom_type[g], model.geom_size[g]
    if kind == 7:  # mesh
        mesh = model.geom_dataid[g]
        start = model.mesh_vertadr[mesh]
        return model.mesh_vert[start:start + model.mesh_vertnum[mesh]].astype(float)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 36), np.linspace(-1, 1, 19))
    u, v = u.ravel(), v.ravel()
    ring = np.stack([np.cos(u), np.sin(u)], axis=1)
    if kind in (2, 4):  # sphere, ellipsoid
        radius = np.sqrt(1 - v ** 2)[:, None]
        return np.column_stack([ring * radius, v]) * (size if kind == 4 else size[0])
    if kind == 5:  # cylinder: its side and both caps
        side = np.column_stack([ring * size[0], v * size[1]])
        caps = np.column_stack([ring * size[0] * np.abs(v)[:, None], np.sign(v + 1e-9) * size[1]])
        return np.concatenate([side, caps])
    if kind == 3:  # capsule
        radius = np.sqrt(1 - v ** 2)[:, None]
        return np.column_stack([ring * radius * size[0], v * size[0] + np.sign(v) * size[1]])
    if kind == 6:  # box: its corners and edge midpoints are enough for a box
        grid = np.array([[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)], dtype=float)
        return grid * size
    raise AssertionError(f"no sampler for geom type {kind}")


def test_no_hand_reaches_below_the_thighs_box():
    """The retargeting knows the torso and thighs boxes and the head sphere: nothing lower (knees,
    shins, feet) is within any hand's reach, and a hand that touches the thighs is kept out."""
    from robot_sim.ik import body_distance
    from robot_sim.nao_spec import forward_kinematics

    rng = np.random.default_rng(3)
    angles = np.concatenate([rng.uniform(LOW, HIGH, (20000, 12)), REST[None]])
    fk = forward_kinematics(angles)
    lowest = min(fk[side + "_hand"][:, 2].min() for side in "LR")
    assert lowest - 0.03 > THIGHS_CENTRE[2] - THIGHS_HALF[2]  # a hand and its radius, with room to spare
    on_thigh = np.array([[0.0, 0.06, -0.11]])  # a point on the left thigh's front, below the torso box
    assert body_distance(on_thigh)[0] < 0


def test_outlines_are_antialiased_like_a_supersampled_reference():
    """The 4x multisampled frame is close to a 4x supersampled one along the robot's outline; the
    frame without multisampling is not."""
    from PIL import Image

    angles = REST.copy()
    angles[[2, 3, 7]] = (0.2, 0.8, 0.6)

    def render(width, height, samples):
        simulator = NaoSimulator(width, height, shadow_map=1024, samples=samples)
        simulator.reset(angles)
        frame = simulator.render()
        simulator.close()
        return frame.astype(float)

    smooth, jagged = render(320, 240, 4), render(320, 240, 0)
    big = render(1280, 960, 0).astype(np.uint8)
    reference = np.asarray(Image.fromarray(big).reduce(4), dtype=float)
    edges = np.abs(np.diff(reference.mean(-1), axis=1))[:, :-1] > 20  # the outline, and other edges
    error = {name: np.abs(frame[:, 1:-1] - reference[:, 1:-1]).mean(-1)[edges].mean()
             for name, frame in (("smooth", smooth), ("jagged", jagged))}
    assert error["smooth"] < 0.7 * error["jagged"], error


def test_despeckle_fills_lone_dark_pixels_and_keeps_lines_and_shapes():
    frame = np.full((40, 40, 3), 200, np.uint8)
    frame[5, 5] = 40  # a lone speckle
    frame[10, 10:12] = 40  # a pair
    frame[20, 2:38] = 40  # a one-pixel line
    frame[30:33, 30:33] = 40  # a small dark shape
    frame[:, 36:] = 90  # a darker region's edge
    cleaned = despeckle(frame)
    assert (cleaned[5, 5] == 200).all() and (cleaned[10, 10:12] == 200).all()
    assert (cleaned[20, 2:36] == 40).all() and (cleaned[30:33, 30:33] == 40).all()
    assert (cleaned[:, 36:] == frame[:, 36:]).all()
    assert despeckle(cleaned) is cleaned  # nothing left to change: the same array back


def test_rendered_frames_have_no_shadow_speckles():
    """Against the same frame without shadows (independent of how `despeckle` finds them): a speckle
    is a pixel on a smooth surface (no edge in the unshadowed frame around it) that the key light's
    shadow darkens while at most one of the eight around it is darkened too. The raw render has
    them; the frames the simulator returns have next to none. (Along edges, where two shapes meet,
    a dotted line of them can remain: it reads as the edge's outline.)"""
    from scipy.ndimage import maximum_filter, minimum_filter, uniform_filter

    shadowed, unshadowed = NaoSimulator(640, 480), NaoSimulator(640, 480, shadows=False)
    raw_specks = clean_specks = 0
    for angles in (REST, np.where(np.arange(12) % 2, LOW, HIGH) * 0.4 + REST * 0.6):
        frames = []
        for simulator in (shadowed, unshadowed):
            simulator.reset(angles)
            simulator.render()
            simulator.renderer.update_scene(simulator.data, camera="front")
            frames.append(simulator.renderer.render())
        raw, reference = frames

        def specks(frame):
            darkened = reference[..., 1].astype(int) - frame[..., 1].astype(int)
            shaded = uniform_filter((darkened > 20).astype(float), size=3) * 9  # darkened pixels in each 3x3
            green = reference[..., 1].astype(int)
            smooth = maximum_filter(green, size=3) - minimum_filter(green, size=3) < 25
            return int(((darkened > 40) & (shaded < 2.5) & smooth).sum())

        raw_specks += specks(raw)
        clean_specks += specks(despeckle(raw))
    shadowed.close()
    unshadowed.close()
    assert raw_specks > 20  # the test can see them
    assert clean_specks <= 0.05 * raw_specks


@pytest.mark.parametrize("power", [2.0, 4.0])
def test_rounded_box_is_a_closed_outward_mesh_of_the_right_size(power):
    from math import gamma, pi

    half = (0.03, 0.02, 0.05)
    vertices, faces = mjcf.rounded_box(half, power)
    a, b, c = half
    on_surface = np.abs(vertices[:, 0] / a) ** power + np.abs(vertices[:, 1] / b) ** power + np.abs(vertices[:, 2] / c) ** power
    assert np.allclose(on_surface, 1.0, atol=1e-9)
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()  # closed: every edge between two triangles
    v0, v1, v2 = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    volume = np.einsum("ij,ij->i", v0, np.cross(v1, v2)).sum() / 6  # positive: the triangles face outward
    exact = 8 * a * b * c * gamma(1 + 1 / power) ** 3 / gamma(1 + 3 / power)  # a superellipsoid's volume
    assert exact == pytest.approx(4 / 3 * pi * a * b * c if power == 2 else exact)
    assert 0.9 * exact < volume < exact  # inscribed facets: a little less than the smooth shape


def test_the_shadow_map_is_as_fine_as_the_frame():
    assert mjcf.shadow_map_size(480) == 512 and mjcf.shadow_map_size(720) == 1024
    assert mjcf.shadow_map_size(120) == 512  # never coarser than 512
