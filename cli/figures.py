"""`gesture-study figure pca|attention`: the paper's Fig. 3 (poses along each principal component)
and Fig. 5 (the proposed model's poses and attention for a sentence)."""

from __future__ import annotations

from pathlib import Path

from cli.options import checkpoint_option, corpus_options, corpus_source, positive_float, speech_options
from core.paths import check_output_prefix


def add_commands(commands, common) -> None:
    figure = commands.add_parser("figure", parents=[common], help="the paper's figures")
    figure_commands = figure.add_subparsers(dest="figure_command", metavar="FIGURE", required=True)
    pca = figure_commands.add_parser("pca", parents=[common], help="Fig. 3: poses along each principal component")
    pca.add_argument("--out", type=Path, default=Path("pca"),
                     help="output prefix; writes PREFIX.png and PREFIX.pdf (default pca)")
    pca.add_argument("--components", type=int, default=10, help="principal components to show (default 10, as the paper)")
    corpus_options(pca)
    pca.set_defaults(run=_run_pca)
    attention = figure_commands.add_parser("attention", parents=[common],
                                           help="Fig. 5: stick frames and the attention map for a sentence")
    attention.add_argument("text", help="the sentence")
    checkpoint_option(attention)
    attention.add_argument("--duration", type=positive_float, default=None,
                           help="speech duration in seconds, the words spread evenly (default: the synthesised "
                                "speech's duration and word timings)")
    speech_options(attention)
    attention.add_argument("--mark", default="", help="comma-separated words to mark (default: the gesture lexicon's)")
    attention.add_argument("--out", type=Path, default=Path("fig5_attention"),
                           help="output prefix; writes PREFIX.png and PREFIX.pdf (default fig5_attention)")
    attention.set_defaults(run=_run_attention)


def _run_pca(args) -> None:
    from model.figures import save_figure
    from model.figures.pca_poses import pca_figure
    from model.pca import fit_training_poses

    check_output_prefix(args.out, "--out")
    corpus = corpus_source(args).load()
    for path in save_figure(pca_figure(fit_training_poses(corpus, args.components)), args.out):
        print(f"wrote {path}")


def _run_attention(args) -> None:
    from core.types import Transcript
    from model.figures import save_figure
    from model.figures.attention import generation_figure
    from model.seq2seq.generate import GestureGenerator
    from model.synthetic.text import Lexicon
    from render.speech import synthesize

    check_output_prefix(args.out, "--out")
    generator = GestureGenerator(args.checkpoint)
    if args.duration is None:  # timed like the videos: by the synthesised speech
        speech = synthesize(args.text, engine=args.tts, voice=args.voice)
        generation = generator.generate_detailed(speech.transcript, speech.duration)
    else:
        generation = generator.generate_detailed(Transcript.from_text(args.text), args.duration)
    marked = {w.strip() for w in args.mark.split(",") if w.strip()} or set(Lexicon.load().gestures)
    for path in save_figure(generation_figure(generation, marked, title=args.text), args.out, dpi=130):
        print(f"wrote {path}")
