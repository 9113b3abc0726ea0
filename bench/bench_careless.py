"""How the paper's design's exclusion rules catch careless participants who are not caricatures,
and how many careful ones they exclude wrongly: per rule and overall, at the study file's default
thresholds.

    ./dev run python bench/bench_careless.py [--per-kind 200] [--seed 0]

Simulated participants (`study.designs.likert.Likert.simulate`) answer a batch of the paper's
study file (four methods, five texts, two per participant): careful ones by the answer model, and
careless ones of each kind: the caricature (random answers, one-word impressions, rushed videos,
checks mostly missed) and five that pass the attention checks and write plausible impressions:
straight-lining (one answer everywhere), random clicking, a 1-2-3-4-5 pattern, fast but complete
(videos played for 40-80% of their length), partial attention (careful for half the videos, at
random after). Each is scored and put through the design's rules (`Likert.exclusion_reasons`) as
ingestion does. Seeded: the same figures on every run (docs/measure.py shows them in docs/study.md).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TEXTS = ["so today i want to show you how we can hold the whole world in our hands",
         "never give up on the big ideas that you believe in",
         "we built this machine in a small garage with our friends",
         "think about the last time you were really happy at work",
         "the numbers tell a story that nobody wanted to hear"]
METHODS = ["proposed", "nearest_neighbour", "random", "manual"]
RULES = {  # the rule's name -> the start of its reason
    "instructed response": "failed the instructed-response item", "word question": "wrong answer to",
    "inconsistent": "inconsistent answers", "vague impressions": "vague impressions",
    "same impression": "the same impression", "straight-lining": "the same answer", "low variability": "too little",
    "too fast": "too fast"}
KINDS = ("careful", "caricature", "straight", "random", "pattern", "fast", "partial")


def _plan(folder: Path, participants: int):
    from study.batch import plan_batch
    from study.study_file import default_study_text, load_study

    text = default_study_text().replace("draw = 5\n", f"texts = {TEXTS!r}\n".replace("'", '"'))
    text = text.replace('names = ["ground_truth", "proposed", "nearest_neighbour", "random", "manual"]',
                        f"names = {METHODS!r}".replace("'", '"'))
    path = folder / "study.toml"
    path.write_text(text)
    study = load_study(path)
    sentences = [{"id": f"text{k + 1}", "text": t, "test_clip": False} for k, t in enumerate(TEXTS)]
    stimuli = [{"sentence_id": s["id"], "text": s["text"], "method": m, "renderer": "stick", "video": f"{s['id']}_{m}.mp4",
                "duration": 4.0 + k * 0.5, "sha256": hashlib.sha256(f"{s['id']}{m}".encode()).hexdigest()}
               for k, s in enumerate(sentences) for m in METHODS]
    manifest = {"study_sha256": hashlib.sha256(study.text.encode()).hexdigest(), "complete": True,
                "sentences": sentences, "stimuli": stimuli}
    return plan_batch(study, manifest, participants, "https://example.org/v")


def careless_table(per_kind: int = 200, seed: int = 0) -> pd.DataFrame:
    """Rows: each kind of participant; columns: the share each rule excludes, and overall."""
    from analysis.simulate import SimulationConfig
    from study.designs import get_design
    from study.exclusions import exclusion_reasons

    design = get_design("likert")
    with tempfile.TemporaryDirectory() as folder:
        plan = _plan(Path(folder), per_kind * len(KINDS))
    model = SimulationConfig()
    rng = np.random.default_rng([seed, 0xCA7E])
    shared = design.simulation(plan, model, rng)
    records, tables, kind_of = [], [], {}
    for k, slot in enumerate(plan.slots):
        kind = KINDS[k % len(KINDS)]
        answers, _ = design.simulate(plan, slot, model, rng, False if kind == "careful" else kind, shared)
        person = f"P{k:05d}"
        kind_of[person] = kind
        rows = design.score(plan, slot, answers)
        n = len(rows["sentence_id"])
        tables.append(pd.DataFrame({**rows, "participant": [person] * n, "assignment": [f"A{k:05d}"] * n}))
        records.append({"participant": person, "assignment": f"A{k:05d}", "slot": str(slot.number),
                        "answers": json.dumps(design.kept_answers(answers))})
    reasons = exclusion_reasons(plan, records, pd.concat(tables, ignore_index=True))
    rows = []
    for kind in KINDS:
        people = [p for p, k in kind_of.items() if k == kind]
        row = {"participants": kind}
        for rule, start in RULES.items():
            row[rule] = np.mean([any(r.startswith(start) for r in reasons.get(p, [])) for p in people])
        row["excluded (any rule)"] = np.mean([bool(reasons.get(p)) for p in people])
        rows.append(row)
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, per_kind: int) -> str:
    head = "| " + " | ".join(table.columns) + " |\n|" + " --- |" * len(table.columns) + "\n"
    body = "".join("| " + " | ".join([row.iloc[0]] + [f"{v:.0%}" for v in row.iloc[1:]]) + " |\n"
                   for _, row in table.iterrows())
    return (head + body + f"\n{per_kind} simulated participants of each kind; the first row is the share of careful "
            "participants each rule excludes wrongly.")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-kind", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(markdown(careless_table(args.per_kind, args.seed), args.per_kind))


if __name__ == "__main__":
    main()
