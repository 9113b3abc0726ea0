"""`gesture-study generate` and `gesture-study compare`: one sentence gestured by a method (a motion
file, a stick-figure or simulated-NAO video), or every method side by side."""

from __future__ import annotations

from pathlib import Path

from cli.options import (checkpoint_option, corpus_options, corpus_source, positive_float, retarget_option,
                         size_option, speech_options)
from core.errors import UserError
from core.motion_io import MOTION_SUFFIXES
from core.paths import check_output_file


def add_commands(commands, common) -> None:
    generate = commands.add_parser("generate", parents=[common], help="one sentence -> a motion file, any method")
    generate.add_argument("text", help="the sentence")
    generate.add_argument("--method", default="proposed",
                          help="the method that gestures: ground_truth, proposed, nearest_neighbour, random, manual, "
                               "or one an installed package declares (default proposed)")
    generate.add_argument("--out", type=Path, default=None, help="motion file: .npz, .json or .bvh")
    generate.add_argument("--video", type=Path, default=None, help="also (or only) a stick-figure mp4 with the speech")
    generate.add_argument("--robot", action="store_true",
                          help="with --video: the simulated NAO gestures instead of the stick figure")
    retarget_option(generate)
    size_option(generate)
    generate.add_argument("--seed", type=int, default=0,
                          help="seed of the random and manual methods; each sentence draws its own (default 0)")
    generate.add_argument("--sentence", default=None, help="ground_truth: a test sentence id (vid:clip)")
    generate.add_argument("--duration", type=positive_float, default=None,
                          help="speech duration in seconds (default: that of the synthesised speech)")
    speech_options(generate, "speech engine that sets the duration and word timings")
    checkpoint_option(generate, "proposed")
    corpus_options(generate)
    generate.set_defaults(run=_run_generate)

    compare = commands.add_parser("compare", parents=[common], help="all methods side by side in one video")
    compare.add_argument("text", help="the sentence")
    compare.add_argument("--video", type=Path, required=True, help="the mp4 to write")
    compare.add_argument("--sentence", default=None, help="a test sentence id (vid:clip), to include ground truth")
    compare.add_argument("--seed", type=int, default=0, help="seed of the random and manual methods (default 0)")
    speech_options(compare)
    checkpoint_option(compare, "proposed")
    corpus_options(compare)
    compare.set_defaults(run=_run_compare, flags={"path": "--video"})


def _run_generate(args) -> None:
    from core.motion_io import write_motion
    from study.stimuli import MethodCache, make_stimulus, write_stimulus_video

    if args.out is None and args.video is None:
        raise UserError("say where to write: --out FILE.{npz,json,bvh} and/or --video FILE.mp4")
    if args.duration is not None and args.duration > 3600:
        raise UserError(f"--duration {args.duration:g}: a stimulus of more than an hour is no stimulus; give seconds "
                        "(such as 8.5)")
    if args.robot and args.video is None:
        raise UserError("--robot films the simulated NAO: give --video FILE.mp4 too")
    if args.duration is not None and args.video is not None:
        raise UserError("--duration sets a motion's length, but a video lasts as long as its speech: "
                        "leave --duration out, or write the motion alone (--out)")
    if args.out is not None:
        check_output_file(args.out, "--out", MOTION_SUFFIXES)
    if args.video is not None:
        check_output_file(args.video, "--video", (".mp4",))
    methods = MethodCache(source=corpus_source(args), checkpoint=args.checkpoint, sentence=args.sentence)
    stimulus = make_stimulus(args.text, args.method, methods, seed=args.seed, tts=args.tts, voice=args.voice,
                             duration=args.duration, with_speech=args.video is not None)
    motion = stimulus.motion
    if args.out is not None:
        path = write_motion(motion, args.out)
        print(f"wrote {path}: {len(motion)} frames at {motion.fps:g} fps ({args.method})")
    if args.video is not None and args.robot:
        video = write_stimulus_video(stimulus, args.video, "nao", args.retarget, args.size)
        t, q = video.tracking, video.quality
        print(f"wrote {video.path}: {stimulus.speech.duration:.2f} s simulated-NAO video with speech ({args.method}); "
              f"tracking error mean {t['mean']:.3f} rad, 95th percentile {t['p95']:.3f}, largest {t['max']:.3f} "
              f"({t['worst_joint']}); {video.retargeted.summary()}; a joint at its limit in {q['at_limit']:.0%} of the "
              f"poses (out of reach {q['out_of_reach']:.0%}), wrist {100 * q['wrist_error']:.1f} cm from where the arm "
              f"points, an arm inside the body in {q['inside']:.0%}")
    elif args.video is not None:
        path = write_stimulus_video(stimulus, args.video, size=args.size)
        print(f"wrote {path}: {stimulus.speech.duration:.2f} s stick-figure video with speech ({args.method})")


def _run_compare(args) -> None:
    from study.stimuli import MethodCache, make_comparison

    check_output_file(args.video, "--video", (".mp4",))
    methods = MethodCache(source=corpus_source(args), checkpoint=args.checkpoint, sentence=args.sentence)
    path, names = make_comparison(args.text, args.video, methods, seed=args.seed, tts=args.tts, voice=args.voice)
    left_out = "" if args.sentence else " (ground truth needs --sentence)"
    print(f"wrote {path}: {', '.join(names)}{left_out}")
