"""`gesture-study demo`: the paper's whole study on the embedded defaults, end to end.

Each stage is the toolkit's own function for a step a user runs by hand (the README's commands),
so the demo is also the check that they fit together:

  1 corpus      the synthetic TED-format corpus (cached) and its Table I
  2 poses       word-vector coverage, the PCA pose space, Fig. 3
  3 model       the shipped checkpoint's gestures and attention for a sentence, Fig. 5
  4 evaluation  every method against ground truth on the test split
  5 stimuli     the study file (the paper's: 5 test sentences x 5 methods) as stick-figure and
                simulated-NAO videos with speech
  6 batch       the counterbalanced MTurk batch and its HIT page
  7 crowd       SIMULATED workers (a quarter careless), ingested, exclusions applied
  8 top-up      the slots the exclusions emptied, asked again (simulated), until the balance is back
  9 analysis    the report: reliability, ANOVA, Fisher's LSD, Figure 6 (of simulated ratings)
 10 index.html  the videos next to the report

`--design NAME` runs a study of one of the field's other designs instead (`cli.demo_design`).

`--quick` makes fewer, shorter stimuli (the 2 shortest test sentences, 20 participants) and
evaluates 12 test clips. A rerun reuses what it can and says so: the corpus from the cache, the
evaluation by the hash of what shapes it, every stimulus whose manifest entry still matches, and
the batch with its simulated crowd while the study file and stimuli are unchanged (the ingest of
the same results adds nothing). Every output is written under a temporary name and renamed.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

from cli.demo_stages import (BASE_URL, SIMULATED, Stages, batch_reusable, check_out, clear_downstream, demo_corpus,
                             exclusions_of, set_line, stimulus_files)
from cli.options import positive_float
from core.errors import UserError
from core.paths import check_output_folder, write_text_atomically

DEMO_SENTENCE = "so today i want to show you how we can hold the whole world in our hands and never give up on big ideas"


def add_commands(commands, common) -> None:
    demo = commands.add_parser("demo", parents=[common], help="the main job on the embedded defaults, end to end")
    demo.add_argument("--out", type=Path, default=None,
                      help="output folder (default ./gesture-study-demo, or ./gesture-study-demo-DESIGN)")
    demo.add_argument("--design", default="likert", metavar="NAME",
                      help="the study's design, any with a shipped study file and an analysis: the paper's (likert, "
                           "default), GENEA's human-likeness sliders (parallel), matched/mismatched appropriateness, "
                           "pairwise preference, or one a package adds")
    demo.add_argument("--hours", type=positive_float, default=8.0, help="size of the synthetic corpus in hours (default 8)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the synthetic corpus and the simulated study (default 0)")
    demo.add_argument("--quick", action="store_true",
                      help="fewer, shorter stimuli (the 2 shortest test sentences, 20 simulated participants)")
    demo.set_defaults(run=_run_demo)


def demo_designs() -> list[str]:
    """The designs a demo can run: those with a study file to start from and an analysis (found
    in the registries, so a design a package adds can be demoed too)."""
    from analysis.designs import analysis_names
    from study.designs import DESIGNS, get_design

    analysed = set(analysis_names())
    return [n for n in DESIGNS.names() if get_design(n).study_file and n in analysed]


def _run_demo(args) -> None:
    if args.design not in demo_designs():  # looked up here, not when every command's parser is made
        raise UserError(f"--design {args.design}: no such design to demo; choose {', '.join(demo_designs())}")
    out = args.out or Path("gesture-study-demo" + ("" if args.design == "likert" else f"-{args.design}"))
    check_output_folder(out, "--out")
    if args.design == "likert":
        run_demo(out, hours=args.hours, seed=args.seed, quick=args.quick)
    else:
        from cli.demo_design import run_design_demo

        run_design_demo(out, args.design, hours=args.hours, seed=args.seed, quick=args.quick)


@dataclass(frozen=True)
class DemoSize:
    shortest_sentences: int | None  # None: the paper's draw of 5 test sentences; n: the n shortest
    participants: int  # slots of the first batch (a multiple of the design's cycle)
    inattentive: float  # share of careless simulated workers
    eval_clips: int | None  # test clips of the objective evaluation (None: all)
    top_up_rounds: int = 4


NAO_WORKERS = 2  # processes rendering the simulated NAO's stimuli
FULL = DemoSize(None, 60, 0.25, None)
QUICK = DemoSize(2, 20, 0.25, 12)


def run_demo(out: Path, hours: float = 8.0, seed: int = 0, quick: bool = False) -> dict:
    """Run the whole study on the embedded defaults into `out`; returns the summary (also
    `out/summary.json`)."""
    import pandas as pd

    from model.synthetic.corpus import SyntheticConfig

    out = Path(out)
    check_out(out)
    size = QUICK if quick else FULL
    config = SyntheticConfig(hours=hours, seed=seed)
    stage, note = Stages(10), Stages.note
    started = time.perf_counter()
    summary: dict = {"quick": quick, "hours": hours, "seed": seed, "simulated": SIMULATED}

    with stage("corpus: the synthetic TED-format corpus and its Table I") as record:
        corpus_dir, record["reused"] = demo_corpus(out, config)
        from model.corpus.stats import corpus_stats
        from model.corpus.ted import load_corpus

        corpus = load_corpus(corpus_dir, progress=True)
        stats = corpus_stats(corpus)
        note(f"{corpus_dir} ({'from the cache' if record['reused'] else 'generated'})")
        note(stats.table())
        summary.update(corpus=str(corpus_dir), table_1=stats.to_dict(), table_1_text=stats.table())

    with stage("poses: word vectors and the PCA pose space (Fig. 3)"):
        from model.corpus.stats import word_vector_coverage
        from model.figures import save_figure
        from model.figures.pca_poses import pca_figure
        from model.pca import fit_training_poses

        coverage = word_vector_coverage(corpus)
        pca = fit_training_poses(corpus)
        fig3 = save_figure(pca_figure(pca), out / "fig3_pca")
        note(coverage.summary())
        note(f"10 components explain {100 * pca.explained_variance_ratio.sum():.2f}% of the variance; wrote {fig3[0]}")
        summary.update(word_vector_coverage=coverage.to_dict(),
                       pca_explained_variance_ratio=pca.explained_variance_ratio.tolist())

    with stage("the proposed model (the shipped checkpoint): gestures and attention for a sentence (Fig. 5)"):
        from model.figures.attention import generation_figure
        from model.seq2seq.generate import GestureGenerator
        from model.synthetic.text import Lexicon
        from render.speech import synthesize

        generator = GestureGenerator()
        speech = synthesize(DEMO_SENTENCE)  # timed as a stimulus is: by its speech
        generation = generator.generate_detailed(speech.transcript, speech.duration)
        generation.motion.save(out / "demo_sentence_proposed.npz")
        fig5 = save_figure(generation_figure(generation, set(Lexicon.load().gestures), title=DEMO_SENTENCE),
                           out / "fig5_attention", dpi=130)
        note(f"{len(generation.motion)} frames at 12 fps in {len(generation.chunks)} chunks; wrote {fig5[0]}")
        summary["checkpoint"] = str(generator.path)

    with stage("objective evaluation of every method on the test split") as record:
        evaluation, record["reused"] = _evaluation(out, corpus_dir, corpus, seed, size.eval_clips)
        note(("reused evaluation.json (same corpus, checkpoint and settings)\n" if record["reused"] else "")
             + evaluation["table"])
        summary["evaluation"] = evaluation["result"]

    with stage("stimuli: the study's sentences x methods, stick figure and simulated NAO, with speech") as record:
        from study.stimulus_set import build_stimuli
        from study.study_file import load_study

        studies = _write_studies(out, corpus, config, size)
        manifests, reused = {}, []
        for renderer, path in studies.items():
            folder = out / f"stimuli_{renderer}"
            before = stimulus_files(folder)
            # the robot's videos in two processes: the renderer leaves a core part idle (1.35x the videos
            # a second on 2 cores, bench/bench_robot.py's machine); the stick figure's gain nothing
            workers = NAO_WORKERS if renderer == "nao" else 1
            manifests[renderer] = build_stimuli(load_study(path), folder, corpus=corpus, workers=workers,
                                                log=lambda line: note(f"{renderer}: {line}"))
            reused.append(before == stimulus_files(folder))
        record["reused"] = all(reused)
        summary["stimuli"] = {r: {"folder": str(out / f"stimuli_{r}"), "videos": len(m["stimuli"])}
                              for r, m in manifests.items()}

    with stage("batch: the counterbalanced MTurk batch and its HIT page (of the stick-figure stimuli)") as record:
        from study.batch import balance_table, build_batch
        from study.plan import load_plan

        study = load_study(studies["stick"])
        record["reused"] = batch_reusable(out / "batch", study, manifests["stick"], size.participants)
        if not record["reused"]:
            clear_downstream(out)
            build_batch(study, out / "stimuli_stick", size.participants, BASE_URL, out / "batch")
        plan = load_plan(out / "batch")
        note(("reused the batch (same study file and stimuli)\n" if record["reused"] else "")
             + balance_table(plan))
        note(f"try its page as a participant: gesture-study serve --local {out / 'batch'}")
        summary["batch"] = {"folder": str(out / "batch"), "participants": len(plan.slots), "cycle": plan.cycle}

    with stage(f"crowd: {size.participants} SIMULATED workers ({size.inattentive:.0%} careless), ingested") as record:
        added = _simulate_and_ingest(out, out / "batch", size.participants, size.inattentive, seed, note)
        record["reused"] = not added

    with stage("top-up: the slots left without a kept participant, asked again (SIMULATED)") as record:
        rounds = _top_ups(out, size, seed, note)
        record["reused"] = all(r["reused"] for r in rounds) if rounds else not added  # none needed: as the crowd
        participants = pd.read_csv(out / "responses" / "participants.csv")
        kept = int((~participants["excluded"]).sum())
        said, counts = exclusions_of(participants)
        note(f"{len(participants)} simulated participants, {kept} kept; {said}")
        summary["responses"] = {"folder": str(out / "responses"), "participants": len(participants), "kept": kept,
                                "exclusions": counts, "top_ups": rounds}

    with stage("analysis: reliability, ANOVA, Fisher's LSD and Figure 6 of the simulated ratings"):
        from analysis import analyze, read_responses, read_study

        report = analyze(read_responses(out / "responses" / "responses.parquet"), out / "analysis",
                         participants=participants, title=f"Analysis of a simulated study ({SIMULATED})",
                         note="The ratings come from simulated workers (gesture-study simulate, effects shaped like "
                              "the paper's Fig. 6) answering the demo's batch; they show the analysis, not a result.",
                         study=read_study(out / "responses"))
        for line in report.primary_lines() + report.anova_lines():  # the primary test, then the paper's
            note(line)
        summary["analysis"] = {"report": str(out / "analysis" / "report.html"),
                               "primary": report.primary_lines(),
                               "anova": report.tables["anova"][["index", "F", "df1", "df2", "p"]].to_dict("records")}

    with stage("index.html: the videos next to the report"):
        from cli.demo_page import write_index

        summary["stages"] = stage.done  # this one's time is not in it yet
        summary["figures"] = [str(p) for p in fig3 + fig5] + [str(out / "analysis" / "figure6.png")]
        write_index(out, summary, manifests, plan)
    summary["seconds"] = round(time.perf_counter() - started, 1)
    write_text_atomically(out / "summary.json", json.dumps(summary, indent=1, ensure_ascii=False))
    _print_summary(out, summary)
    return summary


def _evaluation(out: Path, corpus_dir: Path, corpus, seed: int, max_clips: int | None) -> tuple[dict, bool]:
    """Every method's metrics; reused from OUT/evaluation.json when its key still matches."""
    from model.evaluation.feature_model import DEFAULT_PATH as FEATURE_MODEL
    from model.evaluation.harness import BOOTSTRAP
    from model.seq2seq.generate import DEFAULT_CHECKPOINT, GENERATION_VERSION
    from core.version import tool_version
    from study.stimulus_set import corpus_fingerprint, sha256

    key = hashlib.sha256(json.dumps([tool_version(), sha256(Path(DEFAULT_CHECKPOINT)), GENERATION_VERSION,
                                     sha256(FEATURE_MODEL), corpus_fingerprint(corpus_dir), seed, max_clips,
                                     BOOTSTRAP]).encode()).hexdigest()
    path = out / "evaluation.json"
    if path.exists():
        try:
            cached = json.loads(path.read_text())
            if cached.get("key") == key:
                return cached, True
        except ValueError:
            pass  # unreadable: made again
    from baselines.evaluation import evaluate_methods

    result = evaluate_methods(corpus_dir, seed=seed, max_clips=max_clips, progress=True, corpus=corpus)
    made = {"key": key, "table": result.table(), "result": result.to_dict()}
    write_text_atomically(path, json.dumps(made, indent=1))
    return made, False


def _write_studies(out: Path, corpus, config, size: DemoSize) -> dict[str, Path]:
    """The demo's study files: the paper's (stick figures) and the same with the simulated NAO."""
    from model.corpus.ted import sentence_id
    from model.synthetic.corpus import SyntheticConfig
    from study.study_file import default_study_text

    text = default_study_text()
    if size.shortest_sentences:  # the shortest test sentences with enough words for the word question
        clips = sorted((c for c in corpus.split("test") if len(c.transcript.words) >= 6),
                       key=lambda c: (c.motion.duration, sentence_id(c)))
        ids = [sentence_id(c) for c in clips[:size.shortest_sentences]]
        if len(ids) < size.shortest_sentences:
            raise UserError(f"the corpus's test split has {len(ids)} sentences of 6 words or more; --quick needs "
                            f"{size.shortest_sentences}: give a larger --hours")
        text = set_line(text, "draw", f"ids = {json.dumps(ids)}  # the demo's --quick: its shortest test sentences")
    if config != SyntheticConfig():
        text = set_line(text, "corpus", 'corpus = "corpus"  # the demo\'s own corpus (--hours, --seed)')
    paths = {}
    for renderer in ("stick", "nao"):
        path = out / f"study_{renderer}.toml"
        wanted = set_line(text, "renderer", f'renderer = "{renderer}"')
        if not path.exists() or path.read_text() != wanted:
            write_text_atomically(path, wanted)
        paths[renderer] = path
    return paths


def _simulate_and_ingest(out: Path, batch: Path, participants: int, inattentive: float, seed: int, note) -> int:
    """Simulated results for `batch` (the same file on a rerun), ingested into OUT/responses;
    returns the assignments added."""
    from analysis.simulate import SimulationConfig
    from study.ingest import ingest
    from study.plan import load_plan
    from study.simulate_workers import simulate_results

    results = out / f"results_{batch.name}.csv"
    plan = load_plan(batch)
    before = results.read_bytes() if results.exists() else None
    simulate_results(plan, participants, results, SimulationConfig(), inattentive=inattentive, seed=seed)
    if before is not None and results.read_bytes() != before:  # other answers (another version of the toolkit)
        if batch.name != "batch":
            raise RuntimeError(f"{results} was simulated with other answers after its batch's were ingested")
        note(f"{results.name} has other answers than when it was ingested: the responses are made anew")
        kept = results.read_bytes()
        clear_downstream(out, keep_batch=True)
        results.write_bytes(kept)
    done = ingest([results], batch, out / "responses")
    if done.problems:
        first = done.problems[0]
        raise RuntimeError(f"the simulated results of {batch} had {len(done.problems)} unusable rows, the first: "
                           f"{first.get('column')}: {first.get('reason')}")
    note(f"{results.name}: {participants} SIMULATED assignments; ingested: {len(done.added)} added, "
         f"{len(done.already)} already there")
    return len(done.added)


def _top_ups(out: Path, size: DemoSize, seed: int, note) -> list[dict]:
    """Top-up rounds until every slot has a kept participant (or the rounds run out)."""
    from study.batch_folder import PLAN_FILE
    from study.plan import load_plan
    from study.topup import kept_slots, top_up

    rounds, parent = [], out / "batch"
    for k in range(1, size.top_up_rounds + 1):
        folder = out / ("topup" if k == 1 else f"topup{k}")
        reused = (folder / PLAN_FILE).exists()
        if reused:
            plan = load_plan(folder)
        else:
            plan, _ = top_up(parent, out / "responses", folder)
            if not plan.open_slots:
                break
        note(f"{folder.name}: slots {', '.join(map(str, plan.open_slots))} asked again")
        added = _simulate_and_ingest(out, folder, len(plan.open_slots), size.inattentive, seed + k, note)
        rounds.append({"folder": folder.name, "slots": len(plan.open_slots), "reused": reused and not added})
        parent = folder
    last = load_plan(parent)  # knows every batch before it
    kept = kept_slots(last, out / "responses")
    short = [s.number for s in last.slots if kept[s.number] == 0]
    note("every slot has a kept participant: the design's balance is back" if not short else
         f"after {len(rounds)} top-ups, slots {', '.join(map(str, short))} still have no kept participant")
    return rounds


def _print_summary(out: Path, summary: dict) -> None:
    print(f"\ndone in {summary['seconds']:.0f} s ({SIMULATED}); results in {out}/:")
    where = [("index.html", "open it in a browser: the videos next to the report"),
             ("analysis/report.html", "the analysis report (Table of ANOVA, LSD, Figure 6)"),
             ("fig3_pca.png, fig5_attention.png", "Figures 3 and 5"),
             ("stimuli_stick/, stimuli_nao/", "the stimulus sets with manifest.json"),
             ("batch/", "the MTurk batch (input.csv, layout.html, questions/, videos/)"),
             ("responses/", "the tidy responses and the participants with their exclusions"),
             ("evaluation.json", "the objective evaluation"), ("summary.json", "all of the above as data")]
    for name, what in where:
        print(f"   {name:34} {what}")
    reused = [s["stage"].split(":")[0] for s in summary["stages"] if s["reused"]]
    if reused:
        print(f"   reused from an earlier run: {', '.join(reused)}")
