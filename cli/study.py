"""The study's commands of the command line: the study file, the stimulus set, the crowd batch,
the lab pilot (the study server's `--local`), results in and simulated workers (`study init|check`, `stimuli build`,
`batch build|top-up|publish`, `pilot serve`, `responses ingest`, `simulate`)."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

from core.errors import UserError, UserNotice
from core.paths import check_output_file, check_output_folder, write_text_atomically


def add_commands(commands, common) -> None:
    """The study's subcommands on the main parser's `commands`."""
    responses = commands.add_parser("responses", parents=[common], help="results from the crowd or a pilot")
    responses_commands = responses.add_subparsers(dest="responses_command", metavar="ACTION", required=True)
    ingest = responses_commands.add_parser("ingest", parents=[common],
                                           help="the platform's (or the pilot's) results -> the tidy responses table "
                                                "analyze reads")
    ingest.add_argument("results", type=Path, nargs="*",
                        help="results files in the batch platform's format (MTurk's batch results, the pilot's)")
    ingest.add_argument("--db", nargs="?", const="", default=None, metavar="URL",
                        help="also what the study server recorded: its SQLite file in the batch (no URL) or its "
                             "database (postgresql://...)")
    ingest.add_argument("--batch", type=Path, required=True, help="the batch the results came from")
    ingest.add_argument("--out", type=Path, required=True,
                        help="folder of responses.csv/.parquet, participants.csv, problems.csv (added to)")
    ingest.set_defaults(run=_run_responses_ingest)
    simulate = commands.add_parser("simulate", parents=[common],
                                   help="simulated participants for a batch, written as its platform's results "
                                        "(a dry run)")
    simulate.add_argument("batch", type=Path, help="the batch folder (batch build)")
    simulate.add_argument("--participants", type=int, default=None,
                          help="simulated assignments, for the batch's slots in order (default: one per slot; "
                               "for a top-up, its open slots)")
    simulate.add_argument("--out", type=Path, required=True, help="the results file to write (.csv)")
    simulate.add_argument("--inattentive", type=float, default=0.0,
                          help="share of careless workers: random answers, missed checks, rushed videos (default 0)")
    simulate.add_argument("--careless-kinds", nargs="+", default=None, metavar="KIND",
                          help="the careless workers' kinds, in turn: for the paper's design caricature (default: "
                               "random answers, missed checks, rushed videos, one-word impressions), or ones who pass "
                               "the checks: straight, random, pattern, fast, partial")
    simulate.add_argument("--effects", nargs="+", metavar="[INDEX:]METHOD=POINTS", default=None,
                          help="method effects: for the paper's design in scale points, for every index or one (e.g. "
                               "proposed=0.4 likeability:random=-0.3; default: shaped like the paper's Fig. 6); "
                               "parallel: a method's mean rating 0-100 (unnamed 50); appropriateness: its latent "
                               "answer for the matched video, -2 to 2 (unnamed 0); pairwise: its log-strength "
                               "(unnamed 0)")
    simulate.add_argument("--noise", type=float, default=None,
                          help="standard deviation of each answer's own noise, in the design's units (default: the "
                               "paper's design 0.5 points, parallel 15, appropriateness 1.1)")
    simulate.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    simulate.set_defaults(run=_run_simulate)

    study = commands.add_parser("study", parents=[common], help="the study file")
    study_commands = study.add_subparsers(dest="study_command", metavar="ACTION", required=True)
    init = study_commands.add_parser("init", parents=[common], help="write a design's study file (the paper's), with comments")
    init.add_argument("--out", type=Path, default=Path("study.toml"), help="the file to write (default study.toml)")
    init.add_argument("--design", default="likert",
                      help="the study design: likert (the paper's, default), parallel (GENEA's human-likeness "
                           "sliders), appropriateness (matched/mismatched speech) or pairwise (preference)")
    init.set_defaults(run=_run_study_init)
    example = study_commands.add_parser("example", parents=[common],
                                        help="a lab's own study to start from: recordings with word timings, a "
                                             "system's BVH files, GENEA's layout, two study files")
    example.add_argument("--out", type=Path, required=True, help="the folder to write (new or empty)")
    example.set_defaults(run=_run_study_example)
    check = study_commands.add_parser("check", parents=[common], help="read a study file and say what it holds")
    check.add_argument("study", type=Path, help="the study file (TOML)")
    check.set_defaults(run=_run_study_check)

    stimuli = commands.add_parser("stimuli", parents=[common], help="a study's stimulus set")
    stimuli_commands = stimuli.add_subparsers(dest="stimuli_command", metavar="ACTION", required=True)
    build = stimuli_commands.add_parser("build", parents=[common],
                                        help="every sentence x method video with its speech, and manifest.json "
                                             "(resumable)")
    build.add_argument("study", type=Path, help="the study file (TOML)")
    build.add_argument("--out", type=Path, required=True, help="the stimulus folder (made; a rerun finishes it)")
    build.add_argument("--workers", type=int, default=1, help="processes encoding videos (default 1)")
    build.add_argument("--cluster", default=None, metavar="ADDRESS|local:N",
                       help="encode on a Dask cluster: local:N workers on this machine, or a running scheduler's "
                            "address (tcp://host:8786); the output folder must be on storage every worker sees")
    build.set_defaults(run=_run_stimuli_build)

    batch = commands.add_parser("batch", parents=[common], help="a crowd batch")
    batch_commands = batch.add_subparsers(dest="batch_command", metavar="ACTION", required=True)
    batch_build = batch_commands.add_parser("build", parents=[common],
                                            help="the counterbalanced batch: batch.json, the videos under opaque "
                                                 "names and the platform's files (MTurk: input CSV, layout, "
                                                 "HTMLQuestions)")
    batch_build.add_argument("study", type=Path, help="the study file (TOML)")
    batch_build.add_argument("--stimuli", type=Path, required=True, help="the study's stimulus set (stimuli build)")
    batch_build.add_argument("--participants", type=int, required=True,
                             help="participant slots, one task each (a multiple of the design's cycle keeps the "
                                  "balance)")
    batch_build.add_argument("--base-url", required=True, help="where the videos/ folder will be served from (https://...)")
    batch_build.add_argument("--out", type=Path, required=True, help="the batch folder to write (new or empty)")
    batch_build.set_defaults(run=_run_batch_build)
    topup = batch_commands.add_parser("top-up", parents=[common],
                                      help="the batch that restores the balance: the slots left without a kept "
                                           "participant, past participants kept out")
    topup.add_argument("batch", type=Path, help="the batch the responses came from (or its last top-up)")
    topup.add_argument("--responses", type=Path, required=True, help="the folder responses ingest wrote")
    topup.add_argument("--out", type=Path, required=True, help="the top-up batch folder to write (new or empty)")
    topup.set_defaults(run=_run_batch_top_up)
    publish = batch_commands.add_parser("publish", parents=[common],
                                        help="publish the batch's tasks on its platform (the sandbox unless --live)")
    publish.add_argument("batch", type=Path, help="the batch folder (batch build)")
    where = publish.add_mutually_exclusive_group()
    where.add_argument("--sandbox", action="store_true",
                       help="where nothing is paid: MTurk's requester sandbox, a draft study on Prolific (default)")
    where.add_argument("--live", action="store_true",
                       help="live (MTurk's marketplace, a published Prolific study): participants are paid; asks to "
                            "confirm")
    publish.add_argument("--yes", action="store_true", help="with --live: confirmed beforehand (for scripts)")
    publish.set_defaults(run=_run_batch_publish)

    pilot = commands.add_parser("pilot", parents=[common], help="a lab pilot of a batch")
    pilot_commands = pilot.add_subparsers(dest="pilot_command", metavar="ACTION", required=True)
    serve = pilot_commands.add_parser("serve", parents=[common],
                                      help="the study server as a pilot on 127.0.0.1 (the same as serve --local)")
    serve.add_argument("batch", type=Path, help="the batch folder (batch build)")
    serve.add_argument("--port", type=int, default=8765, help="the port on 127.0.0.1 (default 8765; 0: any free one)")
    serve.set_defaults(run=_run_pilot_serve)


def _run_responses_ingest(args) -> int:
    from study.ingest import ingest

    check_output_folder(args.out, "--out")
    if not args.results and args.db is None:
        raise UserError("nothing to ingest: give results files, or --db for what the study server recorded")
    done = ingest(args.results, args.batch, args.out, args.db)
    if done.recovered:  # an ingest interrupted before this one
        print({"finished": "an interrupted ingest had written everything: it was put in place first",
               "discarded": "an interrupted ingest had not finished: what it wrote was discarded first"}[done.recovered])
    print(f"{len(done.added)} assignments added, {len(done.already)} already there; "
          f"{len(done.problems)} rows with problems" + (f" (see {args.out / 'problems.csv'})" if done.problems else ""))
    return 3 if done.problems else 0  # 3: done, but some rows could not be used


def answer_model(plan, effects: list[str] | None = None, noise: float | None = None):
    """The simulated participants' answer model for `plan`'s design, its analysis's (`answers`,
    found by the design's name, `analysis.designs.AnswerModel`), with `--effects` and `--noise`
    applied: for the Likert design `analysis.SimulationConfig` (effects per index in scale points,
    shaped like the paper's Fig. 6 by default), for a side-by-side design `analysis.DesignSimulation`
    (effects per method in the design's unit, every method's said)."""
    from analysis.designs import get_analysis
    from analysis.errors import AnalysisError
    from study.designs import get_design
    from study.simulate_workers import parse_effects

    design = get_design(plan.design)
    try:
        model = get_analysis(plan.design).answers
    except AnalysisError as err:
        raise UserError(str(err)) from None
    if model is None:
        raise UserError(f"the {plan.design} design's analysis has no answer model, so its participants cannot be "
                        "simulated: give its DesignAnalysis an AnswerModel (analysis.designs)")
    config, (low, high) = model.settings(), model.limits
    indexes = design.analysis().get("indexes") or list(config.effects if model.per_index else ["effect"])
    if model.per_index:
        if effects is not None:  # the indexes the design asks about (the Likert design: Table II's)
            config.effects = parse_effects(effects, list(plan.methods), indexes, (low, high))
    else:
        given = config.effects  # the model's defaults (for some of the methods)
        if effects is not None:
            given = parse_effects(effects, list(plan.methods), indexes[:1], (low, high))[indexes[0]]
        config.effects = {m: given.get(m, model.unnamed) for m in plan.methods}  # every method's, said
    if noise is not None:
        limit = max(10.0, high - low)
        if not 0 <= noise <= limit:
            unit = model.unit if model.unit == "scale points" else f"the units of {model.unit}"
            raise UserError(f"--noise is a standard deviation in {unit}, 0 to {limit:g}, not {noise}")
        config.noise_sd = noise
    return config


def _run_simulate(args) -> None:
    from study.plan import load_plan
    from study.simulate_workers import simulate_results

    check_output_file(args.out, "--out", (".csv",))
    plan = load_plan(args.batch)
    config = answer_model(plan, args.effects, args.noise)
    participants = len(plan.published_slots()) if args.participants is None else args.participants
    path = simulate_results(plan, participants, args.out, config, inattentive=args.inattentive, seed=args.seed,
                            kinds=args.careless_kinds)
    print(f"wrote {path}: {participants} simulated assignments (SIMULATED, no person answered them)")


def _run_study_example(args) -> None:
    from study.example import write_example

    check_output_folder(args.out, "--out", empty=True)
    write_example(args.out)
    print(f"wrote {args.out}/: speech/ (recordings and their words), systems/ours/ (BVH), genea/tst/ and "
          f"submissions/SA/ (GENEA's layout), study.toml (the paper's design), study_genea.toml (GENEA's, on "
          f"Prolific); next: `gesture-study study check {args.out}/study.toml`")


def _run_study_init(args) -> None:
    from study.study_file import default_study_text

    check_output_file(args.out, "--out", (".toml",))
    if args.out.exists():
        raise UserError(f"{args.out} exists; choose another --out or delete it")
    text = default_study_text(args.design)
    write_text_atomically(args.out, text)
    what = "the paper's study" if args.design == "likert" else f"a study of the {args.design} design"
    print(f"wrote {args.out}: {what}; edit it, then `gesture-study stimuli build {args.out} --out DIR`")


def _run_study_check(args) -> None:
    from study.designs import DESIGNS, get_design
    from study.platforms import PLATFORMS, get_platform
    from study.study_file import load_study

    study = load_study(args.study)
    sentences = (f"{study.draw} drawn from the test split" if study.draw else
                 f"{len(study.sentence_ids)} test sentences" if study.sentence_ids else
                 f"{len(study.texts)} texts" if study.texts else
                 f"{len(study.segments)} segments of GENEA's takes" if study.genea else
                 f"{study.n_sentences} recordings")
    speech = f"{study.tts} ({study.voice})" if not (study.audio or study.recordings or study.genea) else "recorded"
    print(f"{study.path}: study {study.name!r} (seed {study.seed}, design {study.design}, platform {study.platform}): "
          f"{sentences}, {study.sentences_per_participant} per participant; methods "
          f"{', '.join(f'{m} ({study.label(m)})' if study.label(m) != m else m for m in study.methods)}; "
          f"renderer {study.renderer}, speech {speech}")
    if study.recordings or study.genea or study.audio and study.texts or study.systems and not study.draw and \
            not study.sentence_ids:  # the lab's own files, checked now (test sentences need the corpus loaded)
        from model.corpus.source import CorpusSource
        from study.sentences import study_sentences
        from study.stimuli import MethodCache
        from study.stimulus_set import check_lab_files

        found = study_sentences(study)
        methods = MethodCache(source=CorpusSource(study.corpus, study.source_fps, study.word_times),
                          checkpoint=study.checkpoint, systems=study.systems, sentences=found)
        check_lab_files(study, methods, found)  # each recording with its words, each system's motion read
        print(f"files: every sentence's recording and words, and every system's motion, read and fitted to its "
              f"speech ({len(found)} sentences)")
    print("designs: " + "; ".join(f"{n} ({get_design(n).description})" for n in DESIGNS.names()))
    print("platforms: " + "; ".join(f"{n} ({get_platform(n).description})" for n in PLATFORMS.names()))


def _run_stimuli_build(args) -> None:
    from study.cluster import parse_cluster
    from study.stimulus_set import build_stimuli
    from study.study_file import load_study

    study = load_study(args.study)
    if not 1 <= args.workers <= 64:
        raise UserError(f"--workers must be 1 to 64, not {args.workers}")
    cluster = parse_cluster(args.cluster)
    if cluster is not None and args.workers != 1:
        raise UserError("--workers and --cluster both say where videos are encoded; give one (local:N for N workers)")
    check_output_folder(args.out, "--out")
    manifest = build_stimuli(study, args.out, workers=args.workers, cluster=cluster)
    print(f"wrote {len(manifest['stimuli'])} stimuli and {args.out / 'manifest.json'}")


def _run_batch_build(args) -> None:
    from study.batch import balance_table, build_batch, cycle_warning
    from study.study_file import load_study

    study = load_study(args.study)
    if not args.base_url.startswith(("https://", "http://")):
        raise UserError(f"--base-url {args.base_url!r}: give the address the videos will be served from, "
                        "e.g. https://example.org/study1")
    check_output_folder(args.out, "--out", empty=True)
    plan = build_batch(study, args.stimuli, args.participants, args.base_url, args.out)
    print(balance_table(plan))
    if cycle_warning(plan):
        warnings.warn(UserNotice(cycle_warning(plan)))
    minutes = session_minutes(plan)
    print(f"a session takes about {minutes[0]}{f' to {minutes[1]}' if minutes[1] != minutes[0] else ''} minutes "
          "(the welcome page says so)")
    stated = plan.platform_settings.get("estimated_minutes")
    if stated and stated < minutes[1]:
        warnings.warn(UserNotice(f"[platform] estimated_minutes = {stated}, but a session takes about {minutes[1]} "
                                 "minutes; raise it (and the reward) so participants are told and paid for the time"))
    files = sorted(p.relative_to(args.out).parts[0] for p in args.out.iterdir() if not p.name.startswith("."))
    clips = len(plan.briefing.get("clips", []))
    print(f"wrote {args.out}/: {', '.join(files)} for {len(plan.slots)} slots ({plan.design} on {plan.platform}); "
          f"{len(plan.videos)} videos{f' and {clips} sound-check clips' if clips else ''} in videos/ to upload to "
          f"{plan.base_url}/")


def session_minutes(plan) -> tuple[int, int]:
    """The shortest and longest estimated session of the plan's slots, in minutes."""
    from study.briefing import estimated_minutes
    from study.designs import get_design

    design = get_design(plan.design)
    found = [estimated_minutes(plan, design, slot) for slot in plan.slots]
    return min(found), max(found)


def _run_batch_top_up(args) -> None:
    from study.batch import balance_table
    from study.ingest import past_participants
    from study.topup import shortfall, top_up

    check_output_folder(args.out, "--out", empty=True)
    plan, kept = top_up(args.batch, args.responses, args.out)
    before = [s for s in plan.slots for _ in range(kept[s.number])]
    print(f"{sum(kept.values())} kept assignments for the {len(plan.slots)} planned slots")
    print("before the top-up:\n" + balance_table(plan, before))
    for line in shortfall(plan, kept):
        print(line)
    over = [f"slot {n} ({k} kept)" for n, k in sorted(kept.items()) if k > 1]
    if over:
        warnings.warn(UserNotice(f"slots answered by more than one kept participant: {', '.join(over)}; "
                                 "they count more than once, so the balance cannot come back exactly"))
    if not plan.open_slots:
        print(f"every planned slot has a kept participant: nothing to top up, nothing written to {args.out}")
        return
    print("after the top-up (once its tasks are answered):\n" + balance_table(plan, before + plan.published_slots()))
    print(f"wrote {args.out}/: {len(plan.open_slots)} tasks (slots {', '.join(map(str, plan.open_slots))}); "
          f"{len(past_participants(args.out))} past participants kept out when it is published")


def _run_batch_publish(args) -> None:
    from study.plan import load_plan
    from study.platforms import get_platform
    from study.publish import publish

    if args.live and not args.yes:
        plan = load_plan(args.batch)
        if not sys.stdin.isatty():
            raise UserError("--live spends money: confirm at a terminal, or add --yes")
        answer = input(get_platform(plan.platform).confirm(plan, len(plan.published_slots())))
        if answer.strip().lower() != "yes":
            raise UserError("not confirmed; nothing was published")
    publish(args.batch, live=args.live)


def _run_pilot_serve(args) -> None:
    """The study server as a pilot (`serve --local` on 127.0.0.1), under the pilot's old name."""
    from cli.serve import _run_serve

    print("pilot serve is the study server as a pilot (gesture-study serve --local); its answers go to the batch's "
          "database: responses ingest --db", file=sys.stderr)
    args.local, args.db, args.host, args.processes = True, None, "127.0.0.1", 1
    _run_serve(args)
