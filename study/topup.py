"""Counterbalance repair: the top-up batch that restores a design's balance after exclusions.

A batch is balanced over its slots: each slot is one participant's sentence set, method orders and
the design's own orders, and the planned slots together show every method equally often at every
position, after every other method, with every sentence. Excluded participants (the paper
excluded 18 of 64) and tasks nobody finished leave slots without a kept participant, and with them
sentence sets and orders short. The top-up batch asks again for exactly those slots, with the
same design, so that once they are answered every planned slot has a kept participant and the
planned balance is back.

Its plan is the parent's: every slot of the design (slot N is still `plan.slots[N]`, so the
responses of both batches go into one folder and the exclusions read either), its own batch id,
`open_slots` (the slots it publishes) and `parents` (the batch ids before it). It carries the
parent's pseudonym key, so a participant who comes back keeps their pseudonym and the one-task
rule still sees them, and the platform ids of everyone who took part (`.past_workers`, private
like the key, one per line; `.keep_out` is the same list, fixed when the top-up is made, while
`.past_workers` grows as the top-up's own results are ingested): `batch publish` hands them to the
platform to keep out (MTurk: a qualification they are granted and the tasks require not to have).
"""

from __future__ import annotations

import csv
from collections import Counter
from pathlib import Path

from core.errors import UserError
from study.batch import new_batch_id, write_batch
from study.batch_folder import KEEP_OUT_FILE, KEY_FILE, PARTICIPANTS_FILE, video_path
from study.ingest import past_participants, people_text
from study.plan import Plan, load_plan


def kept_slots(plan: Plan, responses: Path) -> Counter:
    """slot number -> how many kept (not excluded) assignments answered it, from an ingest's folder."""
    try:
        with open(responses / "participants.csv", newline="", encoding="utf-8") as f:
            excluded = {r["participant"] for r in csv.DictReader(f) if r["excluded"] == "True"}
        with open(responses / "assignments.csv", newline="", encoding="utf-8") as f:
            assignments = list(csv.DictReader(f))
        batches = _batches(responses)
    except FileNotFoundError as err:
        raise UserError(f"{responses}: no {Path(err.filename).name} here; give the folder `gesture-study "
                        "responses ingest` wrote") from err
    family = {plan.batch_id, *plan.parents}
    foreign = sorted(batches - family)
    if foreign:
        raise UserError(f"{responses} holds responses of batch {foreign[0]}, which is neither {plan.batch_id} "
                        "nor a batch before it; give the batch those responses came from")
    return Counter(int(a["slot"]) for a in assignments if a["participant"] not in excluded)


def shortfall(plan: Plan, kept: Counter) -> list[str]:
    """Lines naming the sentence sets and method orders with fewer kept participants than planned."""
    lines = []
    for name, key in (("sentence set", lambda s: ", ".join(x.id for x in s.sentences)),
                      ("method order (first sentence)", lambda s: " > ".join(_first_block(s)))):
        planned, have = Counter(), Counter()
        for slot in plan.slots:
            planned[key(slot)] += 1
            have[key(slot)] += min(kept[slot.number], 1)
        lines += [f"{name} {k}: {have[k]} of {planned[k]} kept, {planned[k] - have[k]} short"
                  for k in planned if have[k] < planned[k]]
    return lines


def top_up(batch: str | Path, responses: str | Path, out: str | Path) -> tuple[Plan, Counter]:
    """The top-up plan for `batch` given the ingested `responses`, written to `out` when a slot is
    short; returns (plan, kept slots). A plan with no open slots means nothing is short and
    nothing was written."""
    batch, responses = Path(batch), Path(responses)
    parent = load_plan(batch)
    if not (batch / KEY_FILE).exists():
        raise UserError(f"{batch}: no results were ingested with this batch yet; run `gesture-study responses "
                        "ingest RESULTS.csv --batch BATCH --out DIR` first")
    kept = kept_slots(parent, responses)
    unknown = sorted(n for n in kept if n >= len(parent.slots))
    if unknown:
        raise UserError(f"{responses} has answers for slot {unknown[0]}, which {batch} does not have; "
                        "give the batch those responses came from")
    plan = parent.replace(batch_id=new_batch_id(), parents=(*parent.parents, parent.batch_id),
                          open_slots=tuple(s.number for s in parent.slots if kept[s.number] == 0), folder=None)
    if plan.open_slots:
        used = plan.served()
        people = people_text(past_participants(batch))
        private = {KEY_FILE: (batch / KEY_FILE).read_text(), PARTICIPANTS_FILE: people, KEEP_OUT_FILE: people}
        write_batch(plan, {v: video_path(batch, v) for v in sorted(used)}, out, private=private)
    return plan, kept


def _batches(responses: Path) -> set[str]:
    """The batch ids in the responses: one column of the Parquet copy (a million rows' CSV is slow)."""
    import pyarrow.parquet

    if (responses / "responses.parquet").exists():
        return set(pyarrow.parquet.read_table(responses / "responses.parquet", columns=["batch"])["batch"].to_pylist())
    with open(responses / "responses.csv", newline="", encoding="utf-8") as f:
        return {r["batch"] for r in csv.DictReader(f)}


def _first_block(slot) -> list[str]:
    first = slot.sentences[0].id
    return [v.method for t in slot.trials if t.sentence_id == first for v in t.shown]
