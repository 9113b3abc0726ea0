"""Play a gesture-study export on a real NAO: the robot speaks the text with its own voice while
its arms play the exported gestures, kept on their words.

    python play_on_nao.py nao.json --ip 192.168.1.12 [--port 9559]

Needs NAOqi's Python 3 SDK (`pip install qi`); `--legacy` uses NAOqi 2.x's Python 2.7 `naoqi`
instead (no word synchronisation: speech and gestures start together). This file stands alone:
it needs nothing of gesture-study, so it can be copied to any machine that reaches the robot.

What it does, in order: Autonomous Life off (its state is put back at the end), motors on, the
"Stand" posture; the arms moved to the first pose at most SAFE of each motor's top speed; then
the text is said with a bookmark before each word (ALTextToSpeech's `\\mrk=N\\`), and at each
bookmark the gestures of that word are sent (ALMotion.angleInterpolation, asynchronous), timed by
the robot's own pace so far; no move asks a joint for more than its top speed. Afterwards the
robot stands and rests (motors off).
"""
from __future__ import print_function

import argparse
import json
import sys
import threading
import time

SAFE = 0.6  # the share of a motor's top speed the moves this player adds (to the first pose) use
BOOKMARK = "ALTextToSpeech/CurrentBookMark"
PACE_RANGE = (0.5, 2.0)  # the robot's speech against the export's timing: how far the gestures follow it


def marked_text(words):
    """The text with a bookmark before each word, as ALTextToSpeech reads it."""
    return " ".join("\\mrk=%d\\ %s" % (k, word["text"]) for k, word in enumerate(words))


def word_keys(plan, k):
    """The keys (indices) from word k's start up to the next word's (the last word: to the end)."""
    times = plan["angleInterpolation"]["timeLists"][0]
    words = plan["words"]
    start = words[k]["start"] if k > 0 else float("-inf")  # the first word takes the keys before it too
    end = words[k + 1]["start"] if k + 1 < len(words) else float("inf")
    return [i for i, t in enumerate(times) if start <= t < end]


def safe_times(angle_lists, times, start_angles, max_speeds, share=1.0):
    """`times` (seconds from now, increasing) stretched where needed so that no joint moves faster
    than `share` of its top speed, from `start_angles` through every key."""
    out, now, previous = [], 0.0, list(start_angles)
    for i, t in enumerate(times):
        need = max(abs(angles[i] - p) / (share * v) for angles, p, v in zip(angle_lists, previous, max_speeds))
        now = max(t, now + need, now + 1e-3)
        out.append(round(float(now), 4))
        previous = [angles[i] for angles in angle_lists]
    return out


def segment(plan, k, pace, start_angles):
    """angleInterpolation's arguments for word k's gestures, sent when the robot begins the word:
    the export's times after the word's start, scaled by `pace`, made safe."""
    call = plan["angleInterpolation"]
    keys = word_keys(plan, k)
    if not keys:
        return None
    start = plan["words"][k]["start"]
    angles = [[lst[i] for i in keys] for lst in call["angleLists"]]
    times = [max(1e-3, (call["timeLists"][0][i] - start) * pace) for i in keys]  # safe_times keeps them increasing
    speeds = [plan["max_speed"][name] for name in call["names"]]
    return call["names"], angles, [safe_times(angles, times, start_angles, speeds)] * len(call["names"])


class Player(object):
    """One export played through a qi session (the robot's, or a stand-in's)."""

    def __init__(self, session, plan, clock=getattr(time, "monotonic", time.time), log=print):
        self.session, self.plan, self.clock, self.log = session, plan, clock, log
        self.motion = session.service("ALMotion")
        self.lock = threading.Lock()
        self.last, self.started, self.sent, self.pending = -1, None, [], []
        call = plan["angleInterpolation"]
        self.names = call["names"]
        self.commanded = [lst[0] for lst in call["angleLists"]]  # where the arms are headed

    def on_bookmark(self, value):
        k = int(value)
        with self.lock:
            if k <= self.last or k >= len(self.plan["words"]):  # late or foreign: the gestures moved on
                return
            self.last = k
            now = float(self.clock())
            if self.started is None:
                self.started = (now, self.plan["words"][k]["start"])
            began, at = self.started
            spoken = self.plan["words"][k]["start"] - at
            pace = (now - began) / spoken if spoken > 0.05 else 1.0
            pace = min(max(pace, PACE_RANGE[0]), PACE_RANGE[1])
            arguments = segment(self.plan, k, pace, self.commanded)
            if arguments is None:
                return
            names, angles, times = arguments
            self.commanded = [lst[-1] for lst in angles]
            self.sent.append((k, pace, times[0]))
            self.pending.append(self.motion.angleInterpolation(names, angles, times, True, _async=True))

    def run(self):
        life = self.session.service("ALAutonomousLife")
        posture = self.session.service("ALRobotPosture")
        speech = self.session.service("ALTextToSpeech")
        memory = self.session.service("ALMemory")
        before = life.getState()
        life.setState("disabled")
        try:
            self.motion.wakeUp()
            posture.goToPosture("Stand", 0.5)
            current = self.motion.getAngles(self.names, True)
            first = [[a] for a in self.commanded]
            speeds = [self.plan["max_speed"][name] for name in self.names]
            ramp = safe_times(first, [0.5], current, speeds, SAFE)
            self.motion.angleInterpolation(self.names, first, [ramp] * len(self.names), True)
            subscriber = memory.subscriber(BOOKMARK)
            link = subscriber.signal.connect(self.on_bookmark)
            try:
                speech.say(marked_text(self.plan["words"]))
                if self.pending:  # each word's gestures replace the rest of the one before: wait for the last
                    self.pending[-1].value()
            finally:
                subscriber.signal.disconnect(link)
            posture.goToPosture("Stand", 0.5)
            self.motion.rest()
        finally:
            life.setState(before)
        self.log("said %d words; gestures sent for %d of them" % (len(self.plan["words"]), len(self.sent)))
        return self.sent


def play_legacy(plan, ip, port):
    """NAOqi 2.x's Python 2.7 SDK: to the first pose safely, then speech and gestures together."""
    from naoqi import ALProxy  # imported here so --help works without naoqi

    motion = ALProxy("ALMotion", ip, port)
    speech = ALProxy("ALTextToSpeech", ip, port)
    call = plan["angleInterpolation"]
    motion.wakeUp()
    current = motion.getAngles(call["names"], True)
    first = [[lst[0]] for lst in call["angleLists"]]
    speeds = [plan["max_speed"][name] for name in call["names"]]
    motion.angleInterpolation(call["names"], first, [safe_times(first, [0.5], current, speeds, SAFE)] * len(first),
                              True)
    speech.post.say(plan["text"])
    motion.angleInterpolation(call["names"], call["angleLists"], call["timeLists"], call["isAbsolute"])
    motion.rest()


def fail(message):
    """One line naming the fix, exit 2 (nothing was sent to the robot)."""
    sys.stderr.write("play_on_nao.py: %s\n" % message)
    sys.exit(2)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("export", help="the JSON `gesture-study robot speak --export` wrote")
    parser.add_argument("--ip", required=True, help="the robot's address")
    parser.add_argument("--port", type=int, default=9559, help="NAOqi's port (default 9559)")
    parser.add_argument("--legacy", action="store_true", help="NAOqi 2.x's Python 2.7 naoqi SDK instead of qi")
    args = parser.parse_args()
    try:
        with open(args.export) as f:
            plan = json.load(f)
        plan["angleInterpolation"], plan["words"], plan["max_speed"]
    except (IOError, OSError, ValueError, KeyError) as err:
        fail("%s is not an export of `gesture-study robot speak --export` (%s)" % (args.export, err))
    if args.legacy:
        try:
            return play_legacy(plan, args.ip, args.port)
        except ImportError:
            fail("--legacy needs NAOqi 2.x's Python 2.7 SDK (naoqi); without it, leave --legacy out "
                     "and pip install qi")
    try:
        import qi  # imported here so --help works without it
    except ImportError:
        fail("needs NAOqi's Python 3 SDK: pip install qi (or --legacy where naoqi is installed)")
    session = qi.Session()
    try:
        session.connect("tcp://%s:%d" % (args.ip, args.port))
    except RuntimeError as err:
        fail("no NAOqi at %s:%d (%s); check the robot's address and that it is on"
                 % (args.ip, args.port, str(err).splitlines()[0] if str(err) else "no answer"))
    Player(session, plan).run()


if __name__ == "__main__":
    main()
