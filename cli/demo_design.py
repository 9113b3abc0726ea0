"""`gesture-study demo --design NAME`: a study of one of the field's side-by-side designs
(parallel, appropriateness, pairwise) on the embedded defaults, end to end, each stage the
toolkit's own function for a step a user runs by hand:

  1 corpus      the synthetic TED-format corpus (cached)
  2 stimuli     the design's shipped study file (`study init --design NAME`) as stick-figure videos
                with speech (the appropriateness design's mismatched ones among them)
  3 batch       the counterbalanced MTurk batch of the design's pages
  4 crowd       SIMULATED participants with the design's known effects (a fifth careless), ingested,
                the design's exclusion rules applied
  5 analysis    the design's report and figures (of simulated answers)
  6 index.html  the participant's page (a preview), the figures and the report

`--quick`: the two shortest test sentences and 20 participants (40 in full). A rerun reuses the
stimuli whose manifest entries still match and the batch with its answers while the study file and
the stimuli are unchanged (the ingest of the same results adds nothing).
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

from core.paths import write_text_atomically

CARELESS = 0.2  # share of careless simulated participants
PARTICIPANTS = {False: 40, True: 20}  # full, --quick: multiples of each design's cycle for five methods


def run_design_demo(out: Path, design: str, hours: float = 8.0, seed: int = 0, quick: bool = False) -> dict:
    """Run a `design` study on the embedded defaults into `out`; returns the summary (also
    `out/summary.json`)."""
    import pandas as pd

    from analysis import analyze, read_responses, read_study
    from cli.demo_stages import (BASE_URL, SIMULATED, Stages, batch_reusable, check_out, clear_downstream, demo_corpus,
                                 exclusions_of, stimulus_files)
    from cli.study import answer_model
    from model.corpus.ted import load_corpus
    from model.synthetic.corpus import SyntheticConfig
    from study.batch import balance_table, build_batch
    from study.ingest import ingest
    from study.plan import load_plan
    from study.simulate_workers import simulate_results
    from study.stimulus_set import build_stimuli
    from study.study_file import load_study

    out = Path(out)
    check_out(out)
    config = SyntheticConfig(hours=hours, seed=seed)
    stage, note = Stages(6), Stages.note
    started = time.perf_counter()
    participants = PARTICIPANTS[quick]
    summary: dict = {"design": design, "quick": quick, "hours": hours, "seed": seed, "simulated": SIMULATED}

    with stage("corpus: the synthetic TED-format corpus") as record:
        corpus_dir, record["reused"] = demo_corpus(out, config)
        corpus = load_corpus(corpus_dir, progress=True)
        note(f"{corpus_dir} ({'from the cache' if record['reused'] else 'generated'})")

    with stage(f"stimuli: the {design} study's sentences x methods as stick figures with speech") as record:
        study_path = _write_study(out, design, corpus, config, quick)
        study = load_study(study_path)
        folder = out / "stimuli"
        before = stimulus_files(folder)
        manifest = build_stimuli(study, folder, corpus=corpus, log=note)
        record["reused"] = before == stimulus_files(folder)
        summary["stimuli"] = {"folder": str(folder), "videos": len(manifest["stimuli"]), "study": str(study_path)}

    with stage(f"batch: the counterbalanced MTurk batch of {design} pages") as record:
        record["reused"] = batch_reusable(out / "batch", study, manifest, participants)
        if not record["reused"]:
            clear_downstream(out)
            build_batch(study, folder, participants, BASE_URL, out / "batch")
        plan = load_plan(out / "batch")
        note(balance_table(plan))
        note(f"try its page as a participant: gesture-study serve --local {out / 'batch'}")
        summary["batch"] = {"folder": str(out / "batch"), "participants": len(plan.slots), "cycle": plan.cycle}

    with stage(f"crowd: {participants} SIMULATED participants ({CARELESS:.0%} careless), ingested") as record:
        model = answer_model(plan)
        results = out / "results_batch.csv"
        simulate_results(plan, participants, results, model, inattentive=CARELESS, seed=seed)
        done = ingest([results], out / "batch", out / "responses")
        record["reused"] = not done.added
        kept = pd.read_csv(out / "responses" / "participants.csv")
        said, counts = exclusions_of(kept)
        note(f"{len(done.added)} added, {len(done.already)} already there; {int((~kept['excluded']).sum())} of "
             f"{len(kept)} kept; {said}")
        summary["effects"] = dict(model.effects)
        summary["responses"] = {"participants": len(kept), "kept": int((~kept["excluded"]).sum()), "exclusions": counts}

    with stage(f"analysis: the {design} design's report (of simulated answers)"):
        study_record = read_study(out / "responses")
        report = analyze(read_responses(out / "responses" / "responses.parquet", design), out / "analysis",
                         participants=kept, note=f"{SIMULATED}: simulated participants with known effects "
                         f"({_effects_text(model.effects)}) answered the demo's batch; the report shows the "
                         "analysis, not a result.", study=study_record)
        for line in report.headlines:
            note(line)
        summary["analysis"] = {"report": str(out / "analysis" / "report.html"), "headlines": report.headlines}

    with stage("index.html: the participant's page, the figures and the report"):
        from analysis.designs import get_analysis
        from cli.demo_page import write_design_index

        summary["stages"] = stage.done
        write_design_index(out, summary, report, plan, get_analysis(design).title, _effects_text(summary["effects"]))
    summary["seconds"] = round(time.perf_counter() - started, 1)
    write_text_atomically(out / "summary.json", json.dumps(summary, indent=1, ensure_ascii=False))
    print(f"\ndone in {summary['seconds']:.0f} s ({SIMULATED}); open {out / 'index.html'} (the page, the figures, the "
          f"report); the batch: {out / 'batch'}; the tidy responses: {out / 'responses'}")
    return summary


def _write_study(out: Path, design: str, corpus, config, quick: bool) -> Path:
    """The design's shipped study file (the two shortest test sentences with --quick)."""
    from model.corpus.ted import sentence_id
    from cli.demo_stages import set_line
    from model.synthetic.corpus import SyntheticConfig
    from study.study_file import default_study_text

    text = default_study_text(design)
    if quick:
        clips = sorted(corpus.split("test"), key=lambda c: (c.motion.duration, sentence_id(c)))
        ids = [sentence_id(c) for c in clips[:2]]
        text = set_line(text, "draw", f"ids = {json.dumps(ids)}  # the demo's --quick: its shortest test sentences")
        text = re.sub(r"^sentences_per_participant = \d+", "sentences_per_participant = "
                      f"{1 if design == 'pairwise' else 2}", text, count=1, flags=re.M)
    if config != SyntheticConfig():
        text = set_line(text, "corpus", 'corpus = "corpus"  # the demo\'s own corpus (--hours, --seed)')
    path = out / f"study_{design}.toml"
    if not path.exists() or path.read_text() != text:
        write_text_atomically(path, text)
    return path


def _effects_text(effects: dict) -> str:
    return ", ".join(f"{m} {v:g}" for m, v in effects.items())
