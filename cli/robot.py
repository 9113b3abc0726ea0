"""The robot's commands of the command line: the lifting network (`robot lift-train`,
`robot lift-eval`) and speaking while gesturing on the simulated NAO (`robot speak`)."""

from __future__ import annotations

import json
from pathlib import Path

from cli.options import checkpoint_option, corpus_options, retarget_option, speech_options
from core.errors import UserError
from core.paths import check_output_file

PANOPTIC_NOSE_DEPTH = 0.12  # shoulder widths in front of the neck: Panoptic's joints15 have no nose (the synthetic truth's mean)


def add_commands(commands, common) -> None:
    """The robot's subcommands on the main parser's `commands`."""
    robot = commands.add_parser("robot", parents=[common], help="the simulated NAO: lifting, speaking, NAOqi export")
    robot_commands = robot.add_subparsers(dest="robot_command", metavar="ACTION", required=True)

    def data_options(p):
        corpus_options(p)
        p.add_argument("--panoptic", type=Path, default=None,
                       help="CMU Panoptic hdPose3d_stage1 files instead of the synthetic corpus's 3D truth "
                            "(their last tenth held out)")

    train = robot_commands.add_parser("lift-train", parents=[common], help="train the 2D->3D lifting network")
    data_options(train)
    train.add_argument("--out", type=Path, required=True, help="the weights file to write (.npz)")
    train.add_argument("--epochs", type=int, default=20, help="passes over the augmented poses (default 20)")
    train.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    train.set_defaults(run=_run_lift_train)
    evaluate = robot_commands.add_parser("lift-eval", parents=[common],
                                         help="depth error on held-out poses, against two baselines")
    data_options(evaluate)
    evaluate.add_argument("--weights", type=Path, default=None, help="lifting weights (default: the shipped ones)")
    evaluate.add_argument("--held-out-speakers", type=int, default=0, metavar="N",
                          help="also train a network afresh without the corpus's last N speakers and test it on "
                               "them (about 40 s; default 0: not done)")
    evaluate.add_argument("--json", action="store_true", help="print JSON instead of a table")
    evaluate.set_defaults(run=_run_lift_eval)

    speak = robot_commands.add_parser("speak", parents=[common],
                                      help="Algorithm 1: speech, gestures and NAO's joints, played on the simulator "
                                           "in real time or exported for a real NAO")
    speak.add_argument("text", help="what the robot says")
    checkpoint_option(speak)
    speech_options(speak)
    retarget_option(speak)
    speak.add_argument("--export", type=Path, default=None,
                       help="write ALMotion.angleInterpolation's arguments as JSON (and play_on_nao.py beside it)")
    speak.add_argument("--video", type=Path, default=None, help="write the simulated run as an mp4 with the speech")
    speak.add_argument("--no-play", action="store_true", help="plan (and export) only; do not run the simulator")
    speak.set_defaults(run=_run_speak)


def _poses(args):
    """(training poses, held-out poses, nose depth, what they are) of the command's data."""
    from robot_sim.lifting import load_panoptic, training_poses

    if args.panoptic is not None:
        poses = load_panoptic(args.panoptic)
        if len(poses) < 20:
            raise UserError(f"{args.panoptic}: {len(poses)} bodies are too few to train and hold some out (20 or more)")
        cut = len(poses) * 9 // 10
        return poses[:cut], poses[cut:], PANOPTIC_NOSE_DEPTH, f"CMU Panoptic poses under {args.panoptic}"
    from model.corpus.source import CorpusSource

    location = CorpusSource(args.corpus, args.source_fps, args.word_times).location()
    train, nose_depth = training_poses(location, "train")
    test, _ = training_poses(location, "test")
    return train, test, nose_depth, f"the 3D truth of {location}"


def _run_lift_train(args) -> None:
    from robot_sim.lifting import LiftConfig, evaluate_lifting, train_lifting

    check_output_file(args.out, "--out", (".npz",))
    if not 1 <= args.epochs <= 1000:
        raise UserError(f"--epochs must be 1 to 1000, not {args.epochs}")
    train, test, nose_depth, source = _poses(args)
    weights = train_lifting(train, nose_depth, LiftConfig(epochs=args.epochs, seed=args.seed), source=source)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    weights.save(args.out)
    error = evaluate_lifting(weights, train, test)["lifting network"]
    print(f"wrote {args.out}: trained on {len(train):,} poses of {source}; held-out depth error of the elbows "
          f"and wrists {error['arm']:.4f} shoulder widths (90th percentile {error['arm_p90']:.4f})")


def _run_lift_eval(args) -> None:
    from robot_sim.lifting import NOISE_2D, LiftWeights, evaluate_lifting, held_out_speakers

    weights = LiftWeights.load(args.weights)
    if args.held_out_speakers and args.panoptic is not None:
        raise UserError("--held-out-speakers needs the synthetic corpus's speakers; leave --panoptic out")
    train, test, _, source = _poses(args)
    report = {"source": source, "held_out_poses": len(test), "noise_2d": NOISE_2D,
              "depth_error": evaluate_lifting(weights, train, test)}
    if args.held_out_speakers:
        from model.corpus.source import CorpusSource

        location = CorpusSource(args.corpus, args.source_fps, args.word_times).location()
        unseen, table, n = held_out_speakers(location, args.held_out_speakers)
        report["held_out_speakers"] = {"speakers": unseen, "poses": n, "depth_error": table}
    if args.json:
        print(json.dumps(report, indent=1))
        return
    print(f"depth error on {len(test):,} held-out poses of {source}, in shoulder widths; the elbows and wrists "
          f"(shoulders and neck lie at depth 0 by construction), clean 2D and with {NOISE_2D} of 2D noise:")
    _print_lifting(report["depth_error"])
    if args.held_out_speakers:
        unseen = report["held_out_speakers"]
        print(f"a network trained without speakers {', '.join(unseen['speakers'])}, on their {unseen['poses']:,} "
              "held-out poses:")
        _print_lifting(unseen["depth_error"])


def _print_lifting(table: dict) -> None:
    print(f"{'':30}{'arms':>8}{'90th pct':>10}{'noisy 2D':>10}{'every joint':>13}")
    for name, row in table.items():
        print(f"{name:30}{row['arm']:>8.4f}{row['arm_p90']:>10.4f}{row['arm_noisy']:>10.4f}{row['every']:>13.4f}")


def _run_speak(args) -> None:
    from model.seq2seq.generate import GestureGenerator
    from robot_sim.simulator import NaoSimulator, tracking_error
    from robot_sim.speak import export_naoqi, play, plan_speech, write_playback_video

    if args.export is not None:
        check_output_file(args.export, "--export", (".json",))
    if args.video is not None:
        check_output_file(args.video, "--video", (".mp4",))
        if args.no_play:
            raise UserError("--video films the simulated run: leave --no-play out")
    plan = plan_speech(args.text, GestureGenerator(args.checkpoint), tts=args.tts, voice=args.voice,
                       retarget=args.retarget)
    t = plan.timings
    print(f"planned {plan.speech.duration:.2f} s of speech: {len(plan.times)} keys at 12 Hz; first command after "
          f"{1000 * t['first_command']:.0f} ms (speech {1000 * t['tts']:.0f}, inference {1000 * t['inference']:.0f}, "
          f"lifting + retargeting {1000 * t['retargeting']:.0f}); {plan.retargeted.summary()}")
    if args.export is not None:
        path, script = export_naoqi(plan, args.export)
        print(f"wrote {path} (ALMotion.angleInterpolation's arguments, the words' times, the motors' speeds) and "
              f"{script} (python {script.name} {path.name} --ip ROBOT where NAOqi's Python 3 SDK is: pip install qi)")
    if args.no_play:
        return
    simulator = NaoSimulator()
    try:
        playback = play(plan, simulator)
        error = tracking_error(playback.commanded, playback.simulated)
        print(f"played on the simulated NAO in real time ({playback.audio}); commands at most "
              f"{1000 * playback.lateness.max():.1f} ms late; tracking error mean {error['mean']:.3f} rad, largest "
              f"{error['max']:.3f} ({error['worst_joint']})")
        if args.video is not None:
            print(f"wrote {write_playback_video(plan, playback, simulator, args.video)}")
    finally:
        simulator.close()
