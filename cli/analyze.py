"""`gesture-study analyze`: the study's statistics, Figure 6 and the report from the tidy responses."""

from __future__ import annotations

import warnings
from pathlib import Path

from core.errors import UserError, UserNotice
from core.paths import check_output_folder


def add_commands(commands, common) -> None:
    analyze = commands.add_parser("analyze", parents=[common],
                                  help="alpha, ANOVA, Fisher's LSD, mixed/ordinal/nonparametric models, Figure 6, report")
    analyze.add_argument("responses", type=Path, help="the tidy responses table (CSV or Parquet)")
    analyze.add_argument("--out", type=Path, required=True, help="folder for the tables, Figure 6 and report.md/.html")
    analyze.add_argument("--participants", type=Path, default=None,
                         help="participants table (participant, excluded, reason): only the kept participants are "
                              "analysed, and the report summarises the exclusions")
    analyze.add_argument("--keep-excluded", action="store_true",
                         help="with --participants: analyse the excluded participants too (a sensitivity check)")
    analyze.add_argument("--title", default=None,
                         help="the report's title (default: Gesture rating study, or the design's kind of study)")
    analyze.add_argument("--reference", default=None,
                         help="the method the others are compared with (default: the study's, [methods] reference: "
                              "the proposed model where the study has it, else its first [[systems]])")
    analyze.add_argument("--scale", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"),
                         help="the lowest and highest answer (default: the study's, from study.json beside the "
                              "responses, which ingest writes; without it, not checked)")
    analyze.add_argument("--bayes-factors", action="store_true",
                         help="each paired comparison of the primary analysis also with its JZS Bayes factor (BF10)")
    analyze.set_defaults(run=_run_analyze)


def _run_analyze(args) -> None:
    import pandas as pd

    from analysis import AnalysisError, analyze, read_responses, read_study

    check_output_folder(args.out, "--out")
    study = read_study(args.responses.parent)  # the study's design, scale, method order, labels and index names
    responses = read_responses(args.responses, study.design if study else "likert")
    if not study and args.scale is None:
        warnings.warn(UserNotice(f"no study.json beside {args.responses} (ingest writes it): the scores are not "
                                 "checked against a scale and the methods come in the data's order; give --scale LOW "
                                 "HIGH, or ingest the results again"))
    participants = None
    if args.participants is not None:
        if not args.participants.exists():
            raise AnalysisError(f"{args.participants}: no such file; give the participants table or leave --participants out")
        participants = pd.read_csv(args.participants)
    if args.scale is not None and not args.scale[0] < args.scale[1]:
        raise UserError(f"--scale {args.scale[0]:g} {args.scale[1]:g}: the lowest answer must be below the highest")
    design = study.design if study else "likert"
    if args.bayes_factors and design != "likert":
        raise UserError("--bayes-factors is for the paper's design's paired comparisons; leave it out for a "
                        f"{design} study")
    report = analyze(responses, args.out, participants=participants, study=study, title=args.title,
                     reference=args.reference, scale=tuple(args.scale) if args.scale else None,
                     keep_excluded=args.keep_excluded, bayes_factors=args.bayes_factors)
    for line in report.primary_lines() + report.anova_lines():
        print(line)
    figures = ", ".join(sorted(p.name for p in report.files if p.suffix == ".png"))
    print(f"wrote {len(report.files)} files to {args.out}/ (report.html, report.md, {figures}, tables)")
