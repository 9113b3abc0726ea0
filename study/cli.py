"""The `gesture-study` command line: one entry point, each step also a Python function.

Mistakes a user can fix end with a one-line message naming the fix and exit code 2;
`--debug` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
import warnings
from pathlib import Path

from analysis.errors import AnalysisError
from baselines.registry import METHODS
from model.errors import UserError, UserNotice
from model.motion_io import MOTION_SUFFIXES
from model.paths import check_output_file, check_output_folder, check_output_prefix
from render.speech import ENGINES
from study.cli_robot import add_robot_commands
from study.cli_study import add_study_commands


def _positive_float(text: str) -> float:
    value = float(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _corpus_options(p: argparse.ArgumentParser, folder: bool = True) -> None:
    """The corpus specification every command that loads a corpus takes (`CorpusSource`)."""
    if folder:
        p.add_argument("--corpus", type=Path, default=None,
                       help="a TED-format corpus folder or pickle (default: the synthetic default corpus)")
    p.add_argument("--source-fps", type=_positive_float, default=25.0,
                   help="frame rate of the corpus videos; the pickles do not store it (default 25)")
    p.add_argument("--word-times", choices=("frames", "seconds"), default="frames",
                   help="how the pickles store word start/end (default: video frame numbers)")


def _corpus_source(args):
    from model.corpus.source import CorpusSource

    return CorpusSource(getattr(args, "corpus", None), args.source_fps, args.word_times)


def build_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the full traceback of an error")
    parser = argparse.ArgumentParser(
        prog="gesture-study",
        description="Co-speech gesture user studies end to end (Yoon et al., ICRA 2019, re-implemented).",
        parents=[common],
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    demo = commands.add_parser("demo", parents=[common], help="the main job on the embedded defaults, end to end")
    demo.add_argument("--out", type=Path, default=Path("gesture-study-demo"), help="output folder (default ./gesture-study-demo)")
    demo.add_argument("--hours", type=_positive_float, default=8.0, help="size of the synthetic corpus in hours (default 8)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the synthetic corpus and the simulated study (default 0)")
    demo.add_argument("--quick", action="store_true",
                      help="fewer, shorter stimuli (the 2 shortest test sentences, 20 simulated participants)")
    demo.set_defaults(run=_run_demo)

    corpus = commands.add_parser("corpus", parents=[common], help="make or inspect a TED-format corpus")
    corpus_commands = corpus.add_subparsers(dest="corpus_command", metavar="ACTION", required=True)
    make = corpus_commands.add_parser("make", parents=[common], help="write the synthetic TED-format corpus")
    make.add_argument("--out", type=Path, required=True, help="folder to write (must not hold a corpus yet)")
    make.add_argument("--hours", type=_positive_float, default=8.0, help="total length of its shots in hours (default 8)")
    make.add_argument("--seed", type=int, default=0, help="random seed; the same seed writes the same corpus (default 0)")
    make.set_defaults(run=_run_corpus_make)
    stats = corpus_commands.add_parser("stats", parents=[common], help="the paper's Table I for a corpus")
    stats.add_argument("path", type=Path, help="a corpus folder or one TED-format pickle")
    stats.add_argument("--json", action="store_true", help="print JSON instead of the table")
    stats.add_argument("--vectors", type=Path, default=None,
                       help="a GloVe text file for the coverage report (default: packaged GloVe 6B 50d)")
    _corpus_options(stats, folder=False)
    stats.set_defaults(run=_run_corpus_stats)
    sentences = corpus_commands.add_parser("sentences", parents=[common],
                                           help="the test sentences' ids (for --sentence), with their length and words")
    sentences.add_argument("--split", default="test", choices=("train", "val", "test"),
                           help="which split's clips (default test: ground truth and the study use those)")
    sentences.add_argument("--json", action="store_true", help="print JSON instead of the table")
    _corpus_options(sentences)
    sentences.set_defaults(run=_run_corpus_sentences)

    add_study_commands(commands, common)
    add_robot_commands(commands, common, _corpus_options, ENGINES)

    figure = commands.add_parser("figure", parents=[common], help="the paper's figures")
    figure_commands = figure.add_subparsers(dest="figure_command", metavar="FIGURE", required=True)
    pca = figure_commands.add_parser("pca", parents=[common], help="Fig. 3: poses along each principal component")
    pca.add_argument("--out", type=Path, default=Path("pca"), help="output prefix; writes PREFIX.png and PREFIX.pdf (default pca)")
    pca.add_argument("--components", type=int, default=10, help="principal components to show (default 10, as the paper)")
    _corpus_options(pca)
    pca.set_defaults(run=_run_figure_pca)
    attention = figure_commands.add_parser("attention", parents=[common],
                                           help="Fig. 5: stick frames and the attention map for a sentence")
    attention.add_argument("text", help="the sentence")
    attention.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped checkpoint")
    attention.add_argument("--duration", type=_positive_float, default=None,
                           help="speech duration in seconds, the words spread evenly (default: the synthesised "
                                "speech's duration and word timings)")
    attention.add_argument("--tts", default="espeak", choices=ENGINES, help="speech engine (default espeak, offline)")
    attention.add_argument("--mark", default="", help="comma-separated words to mark (default: the gesture lexicon's)")
    attention.add_argument("--out", type=Path, default=Path("fig5_attention"),
                           help="output prefix; writes PREFIX.png and PREFIX.pdf (default fig5_attention)")
    attention.set_defaults(run=_run_figure_attention)

    train = commands.add_parser("train", parents=[common], help="train the proposed model")
    train.add_argument("--out", type=Path, required=True, help="checkpoint to write (the best epoch); OUT.state resumes")
    train.add_argument("--epochs", type=int, default=30, help="passes over the training windows (default 30)")
    train.add_argument("--device", default="auto", choices=("auto", "cpu", "cuda"),
                       help="where to train; auto takes CUDA when present (default auto)")
    train.add_argument("--seed", type=int, default=0, help="seed of the weights, batch order and dropout (default 0)")
    train.add_argument("--resume", action="store_true", help="continue from OUT.state")
    train.add_argument("--lr", type=_positive_float, default=1e-4, help="Adam learning rate (the paper: 1e-4)")
    train.add_argument("--batch-size", type=int, default=64, help="windows per step, per process (default 64, as the paper)")
    train.add_argument("--stride", type=int, default=10, help="frames between training windows (default 10)")
    train.add_argument("--continuity-weight", type=float, default=0.01, help="alpha (the paper: 0.01)")
    train.add_argument("--variance-weight", type=float, default=1.0, help="beta (default 1, as the paper)")
    train.add_argument("--variance-mode", default="match", choices=("match", "reward"),
                       help="match: the motion's spread against the truth's (default); reward: the paper's -variance")
    train.add_argument("--velocity-weight", type=float, default=1.0,
                       help="gamma: the steps' and their changes' spread against the truth's (default 1; the paper: 0)")
    train.add_argument("--spread-space", default="joints", choices=("joints", "pca"),
                       help="match spreads per joint coordinate (default) or per PCA component")
    train.add_argument("--word-dropout", type=float, default=0.2,
                       help="share of training words replaced by <unk> (default 0.2; the paper: 0)")
    train.add_argument("--seed-noise", type=float, default=0.5,
                       help="noise on the seed poses, in PCA standard deviations (default 0.5; the paper: 0)")
    train.add_argument("--lr-schedule", default="cosine", choices=("cosine", "constant"),
                       help="learning rate over the epochs (default cosine; the paper: constant)")
    train.add_argument("--select", default="val_clip_fgd", choices=("val_clip_fgd", "val_fgd", "val_loss"),
                       help="the epoch kept: lowest FGD of the whole validation clips generated as `evaluate "
                            "--split val` judges them (default), of single validation windows, or lowest "
                            "validation loss (the paper)")
    train.add_argument("--adversarial-weight", type=float, default=0.0,
                       help="weight of a motion critic's term (default 0: none, as the paper)")
    train.add_argument("--weight-average", type=float, default=0.0, metavar="DECAY",
                       help="validate, judge and save a moving average of the weights over the steps, "
                            "with this decay per step (default 0: the weights themselves)")
    train.add_argument("--keep-epochs", action="store_true",
                       help="also write every epoch's checkpoint, OUT with .epochNN before its suffix")
    train.add_argument("--init", type=Path, default=None,
                       help="start from this checkpoint's weights (fine-tuning; same corpus and vectors)")
    train.add_argument("--vectors", type=Path, default=None, help="a GloVe text file (default: packaged GloVe 6B 50d)")
    _corpus_options(train)
    train.set_defaults(run=_run_train)

    evaluate = commands.add_parser("evaluate", parents=[common],
                                   help="objective evaluation on the test split (or the validation split)")
    evaluate.add_argument("checkpoint", type=Path, nargs="?", default=None, help="default: the shipped checkpoint")
    evaluate.add_argument("--max-clips", type=int, default=None, help="evaluate on the first N clips only")
    evaluate.add_argument("--split", default="test", choices=("test", "val"),
                          help="the clips judged: test (default), or val to choose among checkpoints")
    evaluate.add_argument("--seed", type=int, default=0, help="seed of the random methods and the feature model (default 0)")
    evaluate.add_argument("--json", action="store_true", help="print JSON instead of the table")
    evaluate.add_argument("--also", nargs="+", action="extend", default=[], metavar="NAME=CKPT",
                          help="more checkpoints of the proposed model, each a row NAME in the same table")
    _corpus_options(evaluate)
    evaluate.set_defaults(run=_run_evaluate)

    generate = commands.add_parser("generate", parents=[common], help="one sentence -> a motion file, any method")
    generate.add_argument("text", help="the sentence")
    generate.add_argument("--method", default="proposed", choices=METHODS, help="the method that gestures (default proposed)")
    generate.add_argument("--out", type=Path, default=None, help="motion file: .npz, .json or .bvh")
    generate.add_argument("--video", type=Path, default=None, help="also (or only) a stick-figure mp4 with the speech")
    generate.add_argument("--robot", action="store_true",
                          help="with --video: the simulated NAO gestures instead of the stick figure")
    generate.add_argument("--seed", type=int, default=0,
                          help="seed of the random and manual methods; each sentence draws its own (default 0)")
    generate.add_argument("--sentence", default=None, help="ground_truth: a test sentence id (vid:clip)")
    generate.add_argument("--duration", type=_positive_float, default=None,
                          help="speech duration in seconds (default: that of the synthesised speech)")
    generate.add_argument("--tts", default="espeak", choices=ENGINES,
                          help="speech engine that sets the duration and word timings (default espeak, offline)")
    generate.add_argument("--checkpoint", type=Path, default=None, help="proposed: default the shipped checkpoint")
    _corpus_options(generate)
    generate.set_defaults(run=_run_generate)

    compare = commands.add_parser("compare", parents=[common], help="all methods side by side in one video")
    compare.add_argument("text", help="the sentence")
    compare.add_argument("--video", type=Path, required=True, help="the mp4 to write")
    compare.add_argument("--sentence", default=None, help="a test sentence id (vid:clip), to include ground truth")
    compare.add_argument("--seed", type=int, default=0, help="seed of the random and manual methods (default 0)")
    compare.add_argument("--tts", default="espeak", choices=ENGINES, help="speech engine (default espeak, offline)")
    compare.add_argument("--checkpoint", type=Path, default=None, help="proposed: default the shipped checkpoint")
    _corpus_options(compare)
    compare.set_defaults(run=_run_compare)

    analyze = commands.add_parser("analyze", parents=[common],
                                  help="alpha, ANOVA, Fisher's LSD, mixed/ordinal/nonparametric models, Figure 6, report")
    analyze.add_argument("responses", type=Path, help="the tidy responses table (CSV or Parquet)")
    analyze.add_argument("--out", type=Path, required=True, help="folder for the tables, Figure 6 and report.md/.html")
    analyze.add_argument("--participants", type=Path, default=None,
                         help="participants table (participant, excluded, reason): only the kept participants are "
                              "analysed, and the report summarises the exclusions")
    analyze.add_argument("--keep-excluded", action="store_true",
                         help="with --participants: analyse the excluded participants too (a sensitivity check)")
    analyze.add_argument("--title", default="Gesture rating study", help="the report's title (default: Gesture rating study)")
    analyze.add_argument("--reference", default="proposed", help="the method the others are compared with (default proposed)")
    analyze.add_argument("--scale", type=float, nargs=2, default=(1, 5), metavar=("LOW", "HIGH"),
                         help="the lowest and highest answer of the questionnaire (default 1 5)")
    analyze.set_defaults(run=_run_analyze)
    return parser


def _terminated(signum, frame):
    raise KeyboardInterrupt  # SIGTERM unwinds like Ctrl-C, so every temporary file is removed


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = getattr(args, "debug", False)
    on_main_thread = threading.current_thread() is threading.main_thread()
    previous_handler = signal.signal(signal.SIGTERM, _terminated) if on_main_thread else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", UserNotice)
            others = warnings.showwarning

            def show(message, category, *where, **options):  # a notice for the user is one plain line
                if issubclass(category, UserNotice):
                    print(f"gesture-study: warning: {message}", file=sys.stderr)
                else:
                    others(message, category, *where, **options)

            warnings.showwarning = show
            code = args.run(args)
    except (UserError, AnalysisError) as err:
        if debug:
            raise
        print(f"gesture-study: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gesture-study: interrupted", file=sys.stderr)
        return 130
    finally:
        if previous_handler is not None:
            signal.signal(signal.SIGTERM, previous_handler)
    return code or 0


def _run_demo(args) -> None:
    from study.demo import run_demo

    check_output_folder(args.out)
    run_demo(args.out, hours=args.hours, seed=args.seed, quick=args.quick)


def _run_corpus_make(args) -> None:
    from model.synthetic.corpus import SyntheticConfig, make_corpus

    check_output_folder(args.out, empty=True)
    out = make_corpus(args.out, SyntheticConfig(hours=args.hours, seed=args.seed))
    print(f"wrote the synthetic corpus to {out}")


def _run_corpus_stats(args) -> None:
    from model.corpus.stats import corpus_stats, word_vector_coverage
    from model.corpus.ted import load_corpus

    corpus = load_corpus(args.path, source_fps=args.source_fps, word_times=args.word_times, progress=not args.json)
    stats = corpus_stats(corpus)
    coverage = word_vector_coverage(corpus, args.vectors)
    if args.json:
        print(json.dumps(stats.to_dict() | {"word_vector_coverage": coverage.to_dict()}, indent=1))
    else:
        print(stats.table())
        print(coverage.summary())


def _run_corpus_sentences(args) -> None:
    from baselines.ground_truth import sentence_id

    clips = _corpus_source(args).load(progress=not args.json, splits=(args.split,)).split(args.split)
    rows = [{"id": sentence_id(c), "seconds": round(c.motion.duration, 2), "words": c.transcript.text} for c in clips]
    if args.json:
        print(json.dumps(rows, indent=1, ensure_ascii=False))
        return
    if not rows:
        raise UserError(f"the corpus has no {args.split} clips")
    width = max(len(r["id"]) for r in rows)
    for r in rows:
        words = r["words"] if len(r["words"]) <= 70 else r["words"][: r["words"].rfind(" ", 0, 70)] + " ..."
        print(f"{r['id']:<{width}}  {r['seconds']:6.2f} s  {words}")


def _run_figure_pca(args) -> None:
    from model.figures import save_figure
    from model.figures.pca_poses import pca_figure
    from model.pca import fit_training_poses
    check_output_prefix(args.out)
    corpus = _corpus_source(args).load()
    for path in save_figure(pca_figure(fit_training_poses(corpus, args.components)), args.out):
        print(f"wrote {path}")


def _run_figure_attention(args) -> None:
    from model.figures import save_figure
    from model.figures.attention import generation_figure
    from model.seq2seq.generate import GestureGenerator
    from model.synthetic.text import Lexicon
    from model.types import Transcript
    from render.speech import synthesize

    check_output_prefix(args.out)
    generator = GestureGenerator(args.checkpoint)
    if args.duration is None:  # timed like the videos: by the synthesised speech
        speech = synthesize(args.text, engine=args.tts)
        generation = generator.generate_detailed(speech.transcript, speech.duration)
    else:
        generation = generator.generate_detailed(Transcript.from_text(args.text), args.duration)
    marked = {w.strip() for w in args.mark.split(",") if w.strip()} or set(Lexicon.load().gestures)
    for path in save_figure(generation_figure(generation, marked, title=args.text), args.out, dpi=130):
        print(f"wrote {path}")


def _run_train(args) -> None:
    from model.seq2seq.network import LossWeights
    from model.seq2seq.train import TrainConfig, train
    from model.corpus.windows import WindowConfig

    if args.epochs < 1 or args.batch_size < 1 or args.stride < 1:
        raise UserError("--epochs, --batch-size and --stride must be at least 1")
    check_output_file(args.out, "--out")
    check_output_file(args.out.with_name(args.out.name + ".state"), "--out")
    if not (0 <= args.word_dropout < 1 and 0 <= args.seed_noise <= 10):
        raise UserError("--word-dropout is a share below 1 and --seed-noise 0 to 10 standard deviations")
    config = TrainConfig(epochs=args.epochs, batch_size=args.batch_size, lr=args.lr, seed=args.seed, device=args.device,
                         window=WindowConfig(stride=args.stride), word_dropout=args.word_dropout,
                         seed_noise=args.seed_noise, lr_schedule=args.lr_schedule, select=args.select,
                         adversarial_weight=args.adversarial_weight, weight_average=args.weight_average,
                         loss=LossWeights(continuity=args.continuity_weight, variance=args.variance_weight,
                                          variance_mode=args.variance_mode, velocity=args.velocity_weight,
                                          spread_space=args.spread_space))
    if not (0 <= args.adversarial_weight < math.inf):
        raise UserError("--adversarial-weight must be 0 (no critic) or a finite positive number")
    if not (0 <= args.weight_average < 1):
        raise UserError("--weight-average is a decay per step from 0 (none) to below 1, such as 0.998")
    if args.init is not None and args.resume:
        raise UserError("--init starts a new run from a checkpoint's weights; --resume continues OUT.state: use one")
    if args.init is not None:  # a wrong file is said before the corpus loads
        from model.seq2seq.checkpoint import load_file

        load_file(args.init)
    result = train(_corpus_source(args), args.out, config, resume=args.resume, vectors_path=args.vectors,
                   init=args.init, keep_epochs=args.keep_epochs)
    print(f"best epoch by {result['best_by']}: {result['best_val']:.5f}; checkpoint {result['checkpoint']}")


def _run_evaluate(args) -> None:
    from baselines.evaluation import evaluate_methods

    if args.max_clips is not None and args.max_clips < 1:
        raise UserError("--max-clips must be at least 1")
    also = {}
    for text in args.also:
        name, equals, path = text.partition("=")
        if not (name and equals and path):
            raise UserError(f"--also {text!r}: write NAME=CHECKPOINT, e.g. paper_recipe=paper.pt")
        if not Path(path).is_file():
            raise UserError(f"--also {text!r}: no checkpoint file {path}")
        also[name] = Path(path)
    result = evaluate_methods(_corpus_source(args), args.checkpoint, seed=args.seed, max_clips=args.max_clips,
                              progress=not args.json, also=also, split=args.split)
    print(json.dumps(result.to_dict(), indent=1) if args.json else result.table())


def _run_generate(args) -> None:
    from model.motion_io import write_motion
    from study.stimuli import Methods, make_stimulus, write_stimulus_video

    if args.out is None and args.video is None:
        raise UserError("say where to write: --out FILE.{npz,json,bvh} and/or --video FILE.mp4")
    if args.robot and args.video is None:
        raise UserError("--robot films the simulated NAO: give --video FILE.mp4 too")
    if args.duration is not None and args.video is not None:
        raise UserError("--duration sets a motion's length, but a video lasts as long as its speech: "
                        "leave --duration out, or write the motion alone (--out)")
    if args.out is not None:
        check_output_file(args.out, "--out", MOTION_SUFFIXES)
    if args.video is not None:
        check_output_file(args.video, "--video", (".mp4",))
    methods = Methods(source=_corpus_source(args), checkpoint=args.checkpoint, sentence=args.sentence)
    stimulus = make_stimulus(args.text, args.method, methods, seed=args.seed, tts=args.tts, duration=args.duration,
                             with_speech=args.video is not None)
    motion = stimulus.motion
    if args.out is not None:
        path = write_motion(motion, args.out)
        print(f"wrote {path}: {len(motion)} frames at {motion.fps:g} fps ({args.method})")
    if args.video is not None and args.robot:
        video = write_stimulus_video(stimulus, args.video, "nao")
        t = video.tracking
        print(f"wrote {video.path}: {stimulus.speech.duration:.2f} s simulated-NAO video with speech ({args.method}); "
              f"tracking error mean {t['mean']:.3f} rad, 95th percentile {t['p95']:.3f}, largest {t['max']:.3f} "
              f"({t['worst_joint']}); {video.retargeted.summary()}")
    elif args.video is not None:
        path = write_stimulus_video(stimulus, args.video)
        print(f"wrote {path}: {stimulus.speech.duration:.2f} s stick-figure video with speech ({args.method})")


def _run_compare(args) -> None:
    from study.stimuli import Methods, make_comparison

    check_output_file(args.video, "--video", (".mp4",))
    methods = Methods(source=_corpus_source(args), checkpoint=args.checkpoint, sentence=args.sentence)
    path, names = make_comparison(args.text, args.video, methods, seed=args.seed, tts=args.tts)
    left_out = "" if args.sentence else " (ground truth needs --sentence)"
    print(f"wrote {path}: {', '.join(names)}{left_out}")


def _run_analyze(args) -> None:
    import pandas as pd

    from analysis import analyze, read_responses

    check_output_folder(args.out)
    responses = read_responses(args.responses)
    participants = None
    if args.participants is not None:
        if not args.participants.exists():
            raise AnalysisError(f"{args.participants}: no such file; give the participants table or leave --participants out")
        participants = pd.read_csv(args.participants)
    if not args.scale[0] < args.scale[1]:
        raise UserError(f"--scale {args.scale[0]:g} {args.scale[1]:g}: the lowest answer must be below the highest")
    report = analyze(responses, args.out, participants=participants, title=args.title, reference=args.reference,
                     scale=tuple(args.scale), keep_excluded=args.keep_excluded)
    for line in report.anova_lines():
        print(line)
    print(f"wrote {len(report.files)} files to {args.out}/ (report.html, report.md, figure6.png/.pdf, tables)")


if __name__ == "__main__":
    sys.exit(main())
