"""The robot: NAO kinematics and retargeting, the lifting network, the simulated NAO, its videos."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from core import Motion, UserError
from robot_sim.lifting import (LIFTED, LiftConfig, LiftWeights, _fold, evaluate_lifting, lift, load_panoptic,
                               normalise_3d, rotate_about_vertical, train_lifting, training_poses)
from robot_sim import mjcf
from robot_sim.nao import HOWS, retarget
from robot_sim.nao_spec import HIGH, JOINTS, LIMITS, LOW, MAX_SPEED, forward_kinematics
from robot_sim.simulator import NaoSimulator, tracking_error


def body(v):
    """NAO axes (X forward, Y left, Z up) -> body coordinates (x left, y up, z forward)."""
    return v[..., [1, 2, 0]]


def poses_of(angles, upper=0.78, fore=0.67, rng=None):
    """Body-coordinate poses whose arms point along the forward kinematics' links, with human
    arm lengths (so only the directions match the robot's)."""
    fk = forward_kinematics(angles)
    poses = np.zeros((len(angles), 8, 3))
    poses[:, 0] = [0, 0.45, 0.12]
    for side, (s, e, w) in (("L", (5, 6, 7)), ("R", (2, 3, 4))):
        poses[:, s] = body(fk[side + "_shoulder"]) / 0.196
        poses[:, e] = poses[:, s] + upper * body(fk[side + "_upper_arm"])
        poses[:, w] = poses[:, e] + fore * body(fk[side + "_forearm"])
    return poses


def angle_between(a, b):
    return np.arccos(np.clip((a * b).sum(-1), -1, 1))


def test_retargeting_round_trip_inside_the_workspace():
    rng = np.random.default_rng(0)
    angles = rng.uniform(LOW, HIGH, (3000, 12))
    angles[:, [1, 6, 11]] = 0  # head pitch and wrist yaw are 0 in the retargeting, as in the paper
    result = retarget(poses_of(angles), how="direction")  # the paper's way (ik: tests/test_robot_ik.py)
    assert not any(result.clamped.values())  # poses the robot can take need no clamping
    again = forward_kinematics(result.angles)
    truth = forward_kinematics(angles)
    for side, first in (("L", 2), ("R", 7)):
        assert np.degrees(angle_between(truth[side + "_upper_arm"], again[side + "_upper_arm"])).max() < 1e-4
        # the forearm: exact where the elbow is bent; within 5 degrees where it is nearly straight (under
        # 7 degrees), where elbow yaw is ill-defined and blended with the previous frame's
        bent = np.abs(angles[:, first + 3]) > 0.12
        error = np.degrees(angle_between(truth[side + "_forearm"], again[side + "_forearm"]))
        assert error[bent].max() < 0.05 and error[~bent].max() < 5.0, side


def test_known_poses_give_known_angles():
    hanging = np.zeros((1, 8, 3))
    hanging[0, :, 0] = [0, 0, -0.5, -0.5, -0.5, 0.5, 0.5, 0.5]
    hanging[0, :, 1] = [0.45, 0, 0, -0.8, -1.5, 0, -0.8, -1.5]
    a = dict(zip(JOINTS, retarget(hanging, how="direction").angles[0]))
    assert a["LShoulderPitch"] == pytest.approx(np.pi / 2) and a["RShoulderPitch"] == pytest.approx(np.pi / 2)
    assert a["LShoulderRoll"] == pytest.approx(0) and a["HeadYaw"] == pytest.approx(0)
    # placing the wrist: the arm hangs as the human's, its hand kept its clearance from the thigh
    # beside it (a hand hanging straight down is within 1 cm of it): the elbow bends out, up to NAO's
    # own stance (its REST posture: elbow roll 0.5)
    placed = retarget(hanging).angles
    a = dict(zip(JOINTS, placed[0]))
    assert a["LShoulderPitch"] == pytest.approx(np.pi / 2, abs=0.035) and -0.5 < a["LElbowRoll"] <= -0.0349
    from robot_sim.ik import arm_points, penetration

    assert penetration(arm_points(placed[0, 2:6], "L")).max() < 1e-3
    forward = hanging.copy()
    forward[0, [3, 6], 1], forward[0, [3, 6], 2] = 0, 0.8  # upper arms straight forward
    forward[0, [4, 7], 1], forward[0, [4, 7], 2] = 0.7, 0.8  # forearms straight up
    a = dict(zip(JOINTS, retarget(forward, how="direction").angles[0]))
    assert a["LShoulderPitch"] == pytest.approx(0, abs=1e-9) and a["LElbowRoll"] == pytest.approx(-np.pi / 2 + 0.0262, abs=0.03)
    assert retarget(forward).clamped["LElbowRoll"] == 1  # a right angle is past NAO's 88.5 degrees: it binds
    turned = hanging.copy()
    turned[0, 0, 0] = 0.2  # the nose to the person's left: the head turns left (positive yaw)
    assert dict(zip(JOINTS, retarget(turned).angles[0]))["HeadYaw"] > 0.3


coordinates = st.floats(-3, 3, allow_nan=False, width=32)


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, (5, 8, 3), elements=coordinates), st.lists(st.tuples(st.integers(0, 4), st.integers(0, 7),
                                                                                st.integers(0, 7)), max_size=6),
       st.sampled_from(HOWS))
def test_angles_always_inside_the_ranges(poses, collapse, how):
    for t, a, b in collapse:  # zero-length bones: two joints in one place
        poses[t, a] = poses[t, b]
    result = retarget(poses, how=how, fps=12)
    assert np.isfinite(result.angles).all()
    assert (result.angles >= LOW).all() and (result.angles <= HIGH).all()
    assert result.angles[:, [1, 6, 11]].max() == 0 and result.angles[:, [1, 6, 11]].min() == 0


def test_missing_joints_are_refused_with_the_fix():
    poses = np.zeros((4, 8, 3))
    poses[2, 4, 1] = np.nan
    with pytest.raises(ValueError, match=r"the 3D pose of frame 2 has missing \(NaN or infinite\) joints; fill them in"):
        retarget(poses)
    with pytest.raises(ValueError, match=r"3D poses must have shape \(T, 8, 3\)"):
        retarget(np.zeros((4, 8, 2)))
    with pytest.raises(ValueError, match="has missing"):
        lift(np.full((3, 8, 2), np.inf))


def test_the_simulated_robot_is_the_kinematic_model():
    simulator = NaoSimulator(160, 120)
    rng = np.random.default_rng(1)
    for angles in rng.uniform(LOW, HIGH, (5, 12)):
        simulator.data.qpos[simulator.qpos] = angles
        simulator.mujoco.mj_forward(simulator.model, simulator.data)
        fk = forward_kinematics(angles)
        for side in "LR":
            assert np.abs(simulator.data.body(side + "_elbow").xpos - fk[side + "_elbow"][0]).max() < 1e-6
            assert np.abs(simulator.data.body(side + "_hand").xpos - fk[side + "_wrist"][0]).max() < 1e-4
    for name in JOINTS:
        assert tuple(simulator.model.jnt_range[simulator.model.joint(name).id]) == pytest.approx(LIMITS[name], abs=1e-4)
    simulator.close()


def test_the_simulator_follows_commands_no_faster_than_nao():
    simulator = NaoSimulator(160, 120)
    target = simulator.angles.copy()
    target[2], target[9] = -1.0, 0.0  # left arm up, right elbow yaw turned: far from rest
    trace = []
    for _ in range(60):
        before = simulator.data.ctrl.copy()
        simulator.step(target, 1 / 30)
        trace.append(simulator.angles)
        assert (np.abs(simulator.data.ctrl - before) <= MAX_SPEED / 30 + 1e-9).all()
    assert np.abs(trace[-1] - target).max() < 0.02  # there within two seconds
    assert trace[3][2] > 0.5  # not at once: 2.45 rad at 8.27 rad/s takes 0.3 s
    error = tracking_error(np.repeat(target[None], 60, 0), np.array(trace))
    assert error["worst_joint"] == "LShoulderPitch" and error["max"] == pytest.approx(2.45, abs=0.1)
    simulator.close()


def test_batch_norm_folds_into_the_layers_exactly():
    import torch

    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(14, 30), torch.nn.BatchNorm1d(30), torch.nn.ReLU(),
                              torch.nn.Linear(30, 20), torch.nn.BatchNorm1d(20), torch.nn.ReLU(), torch.nn.Linear(20, 7))
    for module in (net[1], net[4]):  # running statistics and affine parts far from their defaults
        module.running_mean.uniform_(-1, 1), module.running_var.uniform_(0.5, 2)
        module.weight.data.uniform_(0.5, 2), module.bias.data.uniform_(-1, 1)
    net.eval()
    x = torch.randn(50, 14)
    folded = _fold(net, 0.1, {})
    assert np.abs(folded.depths(x.numpy().reshape(50, 7, 2)) - net(x).detach().numpy()).max() < 1e-5


def test_normalising_is_blind_to_place_size_and_turn():
    rng = np.random.default_rng(2)
    poses = rng.normal(0, 0.5, (20, 7, 3))
    moved = rotate_about_vertical(poses * 3.0 + [1, 2, 3], rng.uniform(-3, 3, 20))
    assert np.allclose(normalise_3d(poses), normalise_3d(moved))
    n = normalise_3d(poses)
    assert np.allclose((n[:, 1] + n[:, 4]) / 2, 0) and np.allclose(np.linalg.norm(n[:, 4] - n[:, 1], axis=1), 1)
    assert np.allclose(n[:, 4, 2], 0) and (n[:, 4, 0] > 0).all()  # the left shoulder on +x, at depth 0


def test_the_lifting_network_learns_depths(small_corpus, tmp_path):
    train, nose_depth = training_poses(small_corpus, "train")
    test, _ = training_poses(small_corpus, "test")
    weights = train_lifting(train, nose_depth, LiftConfig(epochs=40, batch_size=256), progress=False, source="small")
    table = evaluate_lifting(weights, train, test)
    assert table["lifting network"]["arm"] < 0.6 * table["mean depth"]["arm"]
    assert table["lifting network"]["arm_p90"] < table["mean depth"]["arm_p90"]
    # noise in the 2D input costs the network accuracy; the mean depth ignores its input
    assert table["lifting network"]["arm"] < table["lifting network"]["arm_noisy"]
    assert table["mean depth"]["arm"] == table["mean depth"]["arm_noisy"]
    # the arms' error is the error over the arms: recomputed by hand
    truth, guess = test[..., 2], weights.depths(test[..., :2])
    assert table["lifting network"]["arm"] == pytest.approx(np.abs(guess - truth)[:, [2, 3, 5, 6]].mean())
    assert table["lifting network"]["every"] == pytest.approx(np.abs(guess - truth).mean())
    again = LiftWeights.load(weights.save(tmp_path / "w.npz"))
    assert np.array_equal(again.depths(test[:5, :, :2]), weights.depths(test[:5, :, :2]))
    assert again.meta["source"] == "small" and again.meta["config"]["epochs"] == 40
    # the shipped weights (trained on the default corpus) on this corpus's held-out poses
    shipped = evaluate_lifting(LiftWeights.load(), train, test)
    assert shipped["lifting network"]["arm"] < 0.5 * shipped["mean depth"]["arm"]
    (tmp_path / "bad.npz").write_bytes(b"not weights")
    with pytest.raises(UserError, match="not lifting weights `gesture-study robot lift-train` wrote"):
        LiftWeights.load(tmp_path / "bad.npz")


def test_lifting_keeps_the_2d_pose_and_adds_depth():
    poses = np.zeros((2, 8, 2))
    poses[:, :, 0] = [0, 0, -0.5, -0.6, -0.6, 0.5, 0.6, 0.6]
    poses[:, :, 1] = [0.45, 0, 0, -0.75, -1.4, 0, -0.75, -1.4]
    poses[1, [4, 7], 1] = -0.75  # forearms foreshortened to nothing: they point at the camera
    lifted = lift(poses)
    assert np.array_equal(lifted[..., :2], poses)
    assert lifted[1, 4, 2] - lifted[1, 3, 2] > 0.3  # a foreshortened forearm comes toward the camera
    assert abs(lifted[0, 4, 2] - lifted[0, 3, 2]) < 0.3  # a hanging one does not
    assert lifted[0, 0, 2] > lifted[0, 1, 2]  # the nose in front of the neck


def panoptic_frame(joints_cm, confidence=0.9):
    """A hand-made Panoptic frame: 15 joints, y pointing down, centimetres."""
    flat = []
    for x, y, z in joints_cm:
        flat += [x, y, z, confidence]
    return {"version": 0.7, "univTime": 1.0, "fpsType": "hd_29_97", "bodies": [{"id": 0, "joints15": flat}]}


def test_panoptic_files_are_read_right_way_up_and_facing_front(tmp_path):
    # a person 170 cm tall, seen in Panoptic's frame (y down), turned 30 degrees, elsewhere in the room
    ours = np.zeros((15, 3))
    ours[[0, 1, 2]] = [[0, 0, 0], [0, 25, 0], [0, -50, 0]]  # neck, head top, body centre
    ours[3], ours[4], ours[5] = [20, 0, 0], [28, -28, 5], [30, -52, 20]  # left arm
    ours[9], ours[10], ours[11] = [-20, 0, 0], [-25, -28, -3], [-26, -55, 5]  # right arm
    turned = rotate_about_vertical(ours[None], np.radians(30))[0]
    panoptic = turned * [1, -1, -1] + [100, -120, 40]  # y (and z) flipped: a proper turn
    folder = tmp_path / "171204_pose1" / "hdPose3d_stage1"
    folder.mkdir(parents=True)
    (folder / "body3DScene_00000001.json").write_text(json.dumps(panoptic_frame(panoptic)))
    (folder / "body3DScene_00000002.json").write_text(json.dumps(panoptic_frame(panoptic, confidence=0.01)))
    poses = load_panoptic(tmp_path / "171204_pose1")
    assert poses.shape == (1, 7, 3)  # the unseen body is left out
    expected = normalise_3d(ours[[0, 9, 10, 11, 3, 4, 5]][None])
    assert np.allclose(poses, expected)
    assert poses[0, 4, 0] > 0 and poses[0, 3, 1] < 0 and poses[0, 6, 2] > 0  # left on +x, elbows down, left wrist forward
    (folder / "body3DScene_00000003.json").write_text("{broken")
    with pytest.raises(UserError, match="body3DScene_00000003.json: not a Panoptic hdPose3d_stage1 frame"):
        load_panoptic(tmp_path / "171204_pose1")
    with pytest.raises(UserError, match="no hdPose3d_stage1 JSON files under it"):
        load_panoptic(tmp_path / "nothing")


def waving(n=36):
    """A 2D motion: the left arm waves overhead, the right stays down."""
    t = np.arange(n) / 12
    poses = np.zeros((n, 8, 2), np.float32)
    poses[:, 0], poses[:, 2], poses[:, 5] = [0, 0.45], [-0.5, 0], [0.5, 0]
    poses[:, 3], poses[:, 4] = [-0.55, -0.75], [-0.6, -1.4]
    poses[:, 6] = np.stack([0.5 + 0.7 * np.cos(1.2 + 0.8 * np.sin(4 * t)), 0.7 * np.sin(1.2 + 0.8 * np.sin(4 * t))], 1)
    poses[:, 7] = poses[:, 6] + [0, 0.6]
    return Motion(poses, 12.0)


def test_a_robot_video_has_the_speech_and_moves_only_the_arms(tmp_path):
    from render.speech import synthesize
    from robot_sim.video import write_robot_video
    from test_video import decode

    speech = synthesize("we can hold the whole world in our hands", cache=tmp_path / "tts")
    video = write_robot_video(waving(), speech, tmp_path / "nao.mp4")
    meta, frames, info = decode(video.path)
    assert meta["size"] == (640, 480) and meta["fps"] == 30 and "Audio: aac" in info
    assert len(frames) == math.ceil(speech.duration * 30) and abs(meta["duration"] - speech.duration) < 0.1
    assert not list(tmp_path.glob("*.part"))
    frames = np.array(frames, dtype=np.int16)
    change = np.abs(np.diff(frames, axis=0)).max(axis=3)  # per pixel and frame pair
    fk = forward_kinematics(video.commanded)
    (x0, y0), (x1, y1) = mjcf.camera_pixels(np.concatenate([fk["L_elbow"], fk["L_hand"]])).min(0), \
        mjcf.camera_pixels(np.concatenate([fk["L_elbow"], fk["L_hand"]])).max(0)
    arm = change[:, int(y0):int(y1) + 1, int(x0):int(x1) + 1]  # where the robot's left arm went
    (lx0, ly0), (lx1, ly1) = mjcf.camera_pixels(np.array([[0, mjcf.HIP_Y + 0.03, mjcf.HIP_Z - 0.04],
                                                          [0, -mjcf.HIP_Y - 0.03, mjcf.FLOOR_Z]]))
    legs = change[:, int(ly0):int(ly1), int(lx1):int(lx0)]  # from below the hands' reach to the feet
    assert (arm > 40).mean(axis=(1, 2)).max() > 0.01  # the waving arm moves pixels
    assert (legs > 40).mean() < 1e-4  # the legs are still
    assert video.tracking["mean"] < 0.05 and (video.commanded >= LOW).all() and (video.commanded <= HIGH).all()


def test_speaking_plans_a_timeline_as_long_as_the_speech_and_exports_it(tmp_path):
    from robot_sim.speak import export_naoqi, play, plan_speech, write_playback_video

    plan = plan_speech("so today I want to show you the whole world and every big idea in it")
    assert abs(plan.times[-1] - plan.speech.duration) <= 1 / 12 and len(plan.times) == len(plan.angles)
    assert plan.timings["first_command"] > 0 and plan.timings["inference"] > 0
    path, script = export_naoqi(plan, tmp_path / "out" / "nao.json")
    call = json.loads(path.read_text())["angleInterpolation"]
    assert call["names"] == list(JOINTS) and set(call["names"]) <= set(LIMITS) and call["isAbsolute"] is True
    assert len(call["angleLists"]) == len(call["timeLists"]) == 12
    for name, angles, times in zip(call["names"], call["angleLists"], call["timeLists"]):
        assert len(angles) == len(times) == len(plan.times)
        assert times[0] > 0 and all(b > a for a, b in zip(times, times[1:]))
        assert LIMITS[name][0] <= min(angles) and max(angles) <= LIMITS[name][1]
    assert "angleInterpolation(call[\"names\"]" in script.read_text()
    compile(script.read_text(), str(script), "exec")  # the real-NAO script is valid Python
    # played against a clock that jumps to each moment: every command on time, the robot following
    now = [0.0]
    simulator = NaoSimulator(160, 120)
    playback = play(plan, simulator, clock=lambda: now[0], sleep=lambda s: now.__setitem__(0, now[0] + s), audio=False)
    assert len(playback.lateness) == len(plan.times) and np.abs(playback.lateness).max() < 1e-9
    assert len(playback.simulated) == int(plan.speech.duration * 30)
    assert tracking_error(playback.commanded, playback.simulated)["mean"] < 0.05
    from test_video import decode

    meta, frames, _ = decode(write_playback_video(plan, playback, simulator, tmp_path / "played.mp4"))
    assert len(frames) == len(playback.simulated) and meta["size"] == (160, 120)
    simulator.close()


def test_robot_commands_say_what_is_wrong(tmp_path, capsys):
    from cli.main import main

    assert main(["generate", "hello", "--robot", "--out", str(tmp_path / "m.npz")]) == 2
    assert "--robot films the simulated NAO: give --video FILE.mp4 too" in capsys.readouterr().err
    assert main(["robot", "speak", "hello", "--export", str(tmp_path / "x.txt"), "--no-play"]) == 2
    assert "--export" in capsys.readouterr().err
    assert main(["robot", "speak", "!!!", "--no-play"]) == 2
    assert "the text has no words" in capsys.readouterr().err
    assert main(["robot", "speak", "hello there", "--no-play", "--video", str(tmp_path / "v.mp4")]) == 2
    assert "--video films the simulated run: leave --no-play out" in capsys.readouterr().err
    assert main(["robot", "speak", "hello there, 🙂 it's 2019", "--no-play", "--export", str(tmp_path / "n.json")]) == 0
    assert "first command after" in capsys.readouterr().out and (tmp_path / "play_on_nao.py").exists()
    assert main(["robot", "lift-eval", "--weights", str(tmp_path / "none.npz")]) == 2
    assert "no lifting weights here; train them with `gesture-study robot lift-train`" in capsys.readouterr().err


def test_lift_eval_reports_the_network_and_both_baselines(small_corpus, capsys):
    from cli.main import main

    assert main(["robot", "lift-eval", "--corpus", str(small_corpus), "--json", "--held-out-speakers", "1"]) == 0
    report = json.loads(capsys.readouterr().out)
    table = report["depth_error"]
    assert set(table) == {"lifting network", "mean depth", "nearest training pose in 2D"}
    assert table["lifting network"]["arm"] < table["mean depth"]["arm"] and report["held_out_poses"] > 100
    unseen = report["held_out_speakers"]
    assert len(unseen["speakers"]) == 1 and unseen["poses"] > 0
    assert unseen["depth_error"]["lifting network"]["arm"] < unseen["depth_error"]["mean depth"]["arm"]
    assert main(["robot", "lift-eval", "--corpus", str(small_corpus), "--held-out-speakers", "99"]) == 2
    assert "--held-out-speakers must be 1 to" in capsys.readouterr().err
    assert len(LIFTED) == 7
