"""`gesture-study corpus make|stats|sentences`: the synthetic TED-format corpus, the paper's Table I
for any corpus, and the test sentences' ids."""

from __future__ import annotations

import json
from pathlib import Path

from cli.options import corpus_options, corpus_source, positive_float
from core.errors import UserError
from core.paths import check_output_folder


def add_commands(commands, common) -> None:
    corpus = commands.add_parser("corpus", parents=[common], help="make or inspect a TED-format corpus")
    corpus_commands = corpus.add_subparsers(dest="corpus_command", metavar="ACTION", required=True)
    make = corpus_commands.add_parser("make", parents=[common], help="write the synthetic TED-format corpus")
    make.add_argument("--out", type=Path, required=True, help="folder to write (must not hold a corpus yet)")
    make.add_argument("--hours", type=positive_float, default=8.0, help="total length of its shots in hours (default 8)")
    make.add_argument("--seed", type=int, default=0, help="random seed; the same seed writes the same corpus (default 0)")
    make.set_defaults(run=_run_make)
    stats = corpus_commands.add_parser("stats", parents=[common], help="the paper's Table I for a corpus")
    stats.add_argument("path", type=Path, help="a corpus folder or one TED-format pickle")
    stats.add_argument("--json", action="store_true", help="print JSON instead of the table")
    stats.add_argument("--vectors", type=Path, default=None,
                       help="a GloVe text file for the coverage report (default: packaged GloVe 6B 50d)")
    corpus_options(stats, folder=False)
    stats.set_defaults(run=_run_stats)
    sentences = corpus_commands.add_parser("sentences", parents=[common],
                                           help="the test sentences' ids (for --sentence), with their length and words")
    sentences.add_argument("--split", default="test", choices=("train", "val", "test"),
                           help="which split's clips (default test: ground truth and the study use those)")
    sentences.add_argument("--json", action="store_true", help="print JSON instead of the table")
    corpus_options(sentences)
    sentences.set_defaults(run=_run_sentences)


def _run_make(args) -> None:
    from model.synthetic.corpus import SyntheticConfig, make_corpus

    check_output_folder(args.out, "--out", empty=True)
    out = make_corpus(args.out, SyntheticConfig(hours=args.hours, seed=args.seed))
    print(f"wrote the synthetic corpus to {out}")


def _run_stats(args) -> None:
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


def _run_sentences(args) -> None:
    from model.corpus.ted import sentence_id

    clips = corpus_source(args).load(progress=not args.json, splits=(args.split,)).split(args.split)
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
