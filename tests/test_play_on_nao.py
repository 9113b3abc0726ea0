"""The real robot's player (`robot_sim/play_on_nao.py`) against a stand-in NAO: a local qi session
(libqi's standalone mode) whose ALMotion, ALTextToSpeech, ALMemory, ALRobotPosture and
ALAutonomousLife check and record every call."""

import json
import re
import threading

import numpy as np
import pytest

from robot_sim import play_on_nao
from robot_sim.nao_spec import HIGH, JOINTS, LOW, MAX_SPEED

qi = pytest.importorskip("qi", reason="NAOqi's Python 3 SDK (qi) is installed by ./dev test")


class Robot:
    """The stand-in NAO's services, all recording into `calls`."""

    def __init__(self):
        self.calls, self.angles, self.life = [], dict(zip(JOINTS, np.zeros(12).tolist())), "solitary"
        self.bookmark = qi.Signal("m")
        self.heard = threading.Event()  # the player has handled the last bookmark


class Motion:
    def __init__(self, robot):
        self.robot = robot

    def wakeUp(self):
        self.robot.calls.append(("wakeUp",))

    def rest(self):
        self.robot.calls.append(("rest",))

    def getAngles(self, names, sensors):
        assert list(names) == list(JOINTS) and sensors is True
        return [self.robot.angles[n] for n in names]

    def angleInterpolation(self, names, angles, times, absolute):
        assert list(names) == list(JOINTS) and absolute is True and len(angles) == len(times) == len(names)
        for name, a, t in zip(names, angles, times):
            assert len(a) == len(t) and all(b > c for b, c in zip(t[1:], t)) and t[0] > 0
            low, high = LOW[JOINTS.index(name)], HIGH[JOINTS.index(name)]
            assert all(low - 1e-6 <= x <= high + 1e-6 for x in a)
        self.robot.calls.append(("angleInterpolation", [list(x) for x in angles], [list(x) for x in times],
                                 dict(self.robot.angles)))
        self.robot.angles.update({n: a[-1] for n, a in zip(names, angles)})


class Speech:
    def __init__(self, robot):
        self.robot = robot

    def say(self, text):
        self.robot.calls.append(("say", text))
        for mark in re.findall(r"\\mrk=(\d+)\\", text):  # the robot reaches each word in turn
            self.robot.heard.clear()
            self.robot.bookmark(int(mark))
            assert self.robot.heard.wait(60), "the player never handled a bookmark"


class Subscriber:
    def __init__(self, robot):
        self.signal = robot.bookmark


class Memory:
    def __init__(self, robot):
        self.robot = robot

    def subscriber(self, event):
        assert event == "ALTextToSpeech/CurrentBookMark"
        return Subscriber(self.robot)


class Posture:
    def __init__(self, robot):
        self.robot = robot

    def goToPosture(self, name, speed):
        assert name == "Stand" and 0 < speed <= 1
        self.robot.calls.append(("goToPosture", name))
        return True


class Life:
    def __init__(self, robot):
        self.robot = robot

    def getState(self):
        return self.robot.life

    def setState(self, state):
        self.robot.calls.append(("setState", state))
        self.robot.life = state


@pytest.fixture
def stand_in():
    robot = Robot()
    server = qi.Session()
    server.listenStandalone("tcp://127.0.0.1:0")
    for name, service in (("ALMotion", Motion), ("ALTextToSpeech", Speech), ("ALMemory", Memory),
                          ("ALRobotPosture", Posture), ("ALAutonomousLife", Life)):
        server.registerService(name, service(robot))
    client = qi.Session()
    client.connect(server.endpoints()[0])
    yield robot, client
    client.close()
    server.close()


def exported(tmp_path):
    from robot_sim.speak import export_naoqi, plan_speech

    plan = plan_speech("we can hold the whole world in our hands, and never let it go")
    path, script = export_naoqi(plan, tmp_path / "nao.json")
    return json.loads(path.read_text()), script


def test_the_export_names_its_words_and_never_asks_more_than_a_motor_gives(tmp_path):
    data, script = exported(tmp_path)
    assert [w["text"] for w in data["words"]][:3] == ["we", "can", "hold"]
    assert all(a["start"] < b["start"] for a, b in zip(data["words"], data["words"][1:]))
    call = data["angleInterpolation"]
    times = np.array(call["timeLists"][0])
    for name, angles in zip(call["names"], call["angleLists"]):
        speed = np.abs(np.diff(angles)) / np.diff(times)
        assert speed.max() <= data["max_speed"][name] + 1e-3, name
    text = script.read_text()
    assert "import qi" in text and "gesture_study" not in text and "from robot_sim" not in text  # stands alone


def test_the_player_speaks_with_bookmarks_and_keeps_every_move_within_the_motors(stand_in, tmp_path):
    robot, session = stand_in
    data, _ = exported(tmp_path)
    robot.angles = dict(zip(JOINTS, [0.0, 0.0, 0.0, 1.0, 0.0, -1.2, 0.0, 0.0, -1.0, 0.0, 1.2, 0.0]))  # arms raised
    ticks = iter(np.arange(0, 100, 0.35))  # the robot's clock: a word every 0.35 s, slower than eSpeak

    class Player(play_on_nao.Player):
        def on_bookmark(self, value):
            try:
                super().on_bookmark(value)
            finally:
                robot.heard.set()

    sent = Player(session, data, clock=lambda: next(ticks), log=lambda *a: None).run()
    kinds = [c[0] for c in robot.calls]
    # Autonomous Life off first and back at the end; standing, the first pose, speech, rest
    assert kinds[:4] == ["setState", "wakeUp", "goToPosture", "angleInterpolation"] and robot.calls[0][1] == "disabled"
    assert robot.calls[-1] == ("setState", "solitary") and kinds[-3:-1] == ["goToPosture", "rest"]
    said = next(c[1] for c in robot.calls if c[0] == "say")
    assert said.startswith("\\mrk=0\\ we \\mrk=1\\ can") and said.count("\\mrk=") == len(data["words"])
    moves = [c for c in robot.calls if c[0] == "angleInterpolation"]
    assert len(sent) >= 1 and len(moves) == 1 + len(sent)
    for _, angles, times, before in moves:  # from where the arms were, no joint past its top speed
        for j, name in enumerate(JOINTS):
            path = np.r_[before[name], angles[j]]
            speed = np.abs(np.diff(path)) / np.diff(np.r_[0.0, times[j]])
            assert speed.max() <= MAX_SPEED[j] + 1e-3, (name, speed.max())
    first = moves[0]  # to the first pose at most SAFE of the top speeds, from the raised arms
    step = max(abs(first[1][j][0] - first[3][n]) / MAX_SPEED[j] for j, n in enumerate(JOINTS))
    assert first[2][0][0] >= step / play_on_nao.SAFE - 1e-3
    # each word's gestures followed the robot's pace (slower than the export's: stretched, within range)
    assert all(play_on_nao.PACE_RANGE[0] <= pace <= play_on_nao.PACE_RANGE[1] for _, pace, _ in sent)
    played = sorted(k for k, _, _ in sent)
    assert played == sorted(set(played)) and played[0] == 0


def test_the_script_says_what_is_wrong_in_one_line(tmp_path):
    """A file that is no export and a robot that does not answer: one line each, exit 2."""
    import subprocess
    import sys

    _, script = exported(tmp_path)
    (tmp_path / "bad.json").write_text("{}")
    run = subprocess.run([sys.executable, str(script), str(tmp_path / "bad.json"), "--ip", "127.0.0.1"],
                         capture_output=True, text=True)
    assert run.returncode == 2 and run.stderr.strip() == (
        f"play_on_nao.py: {tmp_path / 'bad.json'} is not an export of `gesture-study robot speak --export` "
        "('angleInterpolation')")
    run = subprocess.run([sys.executable, str(script), str(tmp_path / "nao.json"), "--ip", "127.0.0.1", "--port", "1"],
                         capture_output=True, text=True)
    last = run.stderr.strip().splitlines()[-1]  # libqi logs its own lines before
    assert run.returncode == 2 and last.startswith("play_on_nao.py: no NAOqi at 127.0.0.1:1 (") and \
        last.endswith("check the robot's address and that it is on")
