"""Play a gesture-study export on a real NAO: the speech through ALTextToSpeech while ALMotion
interpolates the exported joint angles. Needs naoqi's Python SDK (Python 2.7 for NAOqi 2.x).

    python play_on_nao.py nao.json --ip 192.168.1.12 [--port 9559]
"""
from __future__ import print_function

import argparse
import json


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("export", help="the JSON `gesture-study robot speak --export` wrote")
    parser.add_argument("--ip", required=True, help="the robot's address")
    parser.add_argument("--port", type=int, default=9559, help="NAOqi's port (default 9559)")
    args = parser.parse_args()
    with open(args.export) as f:
        plan = json.load(f)
    from naoqi import ALProxy  # imported here so --help works without naoqi

    motion = ALProxy("ALMotion", args.ip, args.port)
    speech = ALProxy("ALTextToSpeech", args.ip, args.port)
    call = plan["angleInterpolation"]
    motion.wakeUp()
    motion.setStiffnesses(call["names"], 1.0)
    speech.post.say(plan["text"])  # in the background, so the gestures start with it
    motion.angleInterpolation(call["names"], call["angleLists"], call["timeLists"], call["isAbsolute"])
    print("played %d keys of %d joints (%.1f s)" % (len(call["timeLists"][0]), len(call["names"]),
                                                   call["timeLists"][0][-1]))


if __name__ == "__main__":
    main()
