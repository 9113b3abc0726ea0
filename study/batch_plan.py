"""The plan of a crowd batch: who sees what, in which order, with which questions (`batch.json`).

For each participant slot of the counterbalanced design (`study.counterbalance`): the trials in
order (sentence, method, video), the questionnaire's item order and flips (`study.questionnaire`),
and the attention checks' right answers. The videos are published under opaque names
(`v_<sha256 prefix>.mp4`), so a worker reading the page cannot tell the methods apart by their
file names. Everything a results file needs to be matched back is here, keyed by slot; the batch
input CSV carries each slot's page data as one base64 JSON value (no quoting or escaping can break
it on the way through the crowd site's `${...}` substitution).
"""

from __future__ import annotations

import base64
import csv
import hashlib
import io
import json

import numpy as np

from core.errors import UserError
from core.types import Transcript
from study.counterbalance import make_design
from study.questionnaire import INSTRUCTED_RESPONSE, presentation, word_question

PLAN_VERSION = 1


def words_of(text: str) -> list[str]:
    """The words of a sentence as the toolkit splits them (no punctuation attached)."""
    return [w.text for w in Transcript.from_text(text)]


def opaque_name(entry: dict) -> str:
    """A video's published name: its content's hash, telling nothing of the method."""
    return f"v_{entry['sha256'][:16]}.mp4"


def plan_batch(study, manifest: dict, participants: int, base_url: str) -> dict:
    """The batch's plan for `participants` slots; `manifest` is the study's complete stimulus set."""
    if manifest.get("study_sha256") != hashlib.sha256(study.text.encode()).hexdigest():
        raise UserError("the stimulus set was built from another study file (or another version of it); "
                        "build it again with `gesture-study stimuli build`")
    if not manifest.get("complete"):
        raise UserError("the stimulus set is incomplete; finish it with `gesture-study stimuli build`")
    if participants < 1:
        raise UserError(f"--participants must be at least 1, not {participants}")
    base_url = base_url.rstrip("/")
    videos = {(e["sentence_id"], e["method"]): e for e in manifest["stimuli"] if e["renderer"] == study.renderer}
    sentences = manifest["sentences"]
    design = make_design(study.methods, [s["id"] for s in sentences], study.sentences_per_participant)
    texts = {s["id"]: s["text"] for s in sentences}
    slots = []
    for slot in design.slots(participants):
        rng = np.random.default_rng([study.seed, slot.index, 0xB47C])
        order = presentation(study.seed, slot.index)
        trials = []
        for position, sentence, method in slot.trials():
            entry = videos[sentence, method]
            trials.append({"position": position, "sentence_id": sentence, "method": method, "video": opaque_name(entry),
                           "url": f"{base_url}/{opaque_name(entry)}", "duration": entry["duration"]})
        checks = {"instructed": {**INSTRUCTED_RESPONSE, "after_trial": len(trials) // 2 or 1}}
        if study.attention_checks:
            words = []
            for sentence, _ in slot.blocks:
                others = [w for s in texts if s != sentence for w in words_of(texts[s])]
                try:
                    options, right = word_question(words_of(texts[sentence]), others, rng)
                except ValueError as err:
                    raise UserError(f"{study.path}: {err} (or set [questionnaire] attention_checks = false)") from err
                words.append({"sentence_id": sentence, "options": options, "answer": right})
            checks["words"] = words
        slots.append({"slot": slot.index, "sentences": [{"id": s, "text": texts[s]} for s, _ in slot.blocks],
                      "trials": trials, "items": [i.field for i in order.items], "flipped": list(order.flipped),
                      "checks": checks})
    return {"plan_version": PLAN_VERSION, "study": study.name, "study_sha256": manifest["study_sha256"],
            "design": study.design, "methods": list(study.methods), "renderer": study.renderer,
            "sentences": sentences, "participants": participants, "cycle": design.cycle,
            "full_cycle": design.full_cycle, "base_url": base_url,
            "impressions": study.impressions, "seed": study.seed, "hit": dict(study.hit),
            "exclusions": dict(study.exclusions), "slots": slots,
            "videos": {opaque_name(e): e["video"] for e in videos.values()}}


def whole_number(text: str) -> bool:
    """A plain whole number as a form sends it: digits only, no sign, no exponent, not huge."""
    return text.isascii() and text.isdigit() and len(text) < 10


def published_slots(plan: dict) -> list[dict]:
    """The slots this batch publishes: all of them, or a top-up's `open_slots` (its plan keeps
    every slot of the design, so slot N is always `plan["slots"][N]`)."""
    if "open_slots" not in plan:
        return plan["slots"]
    return [plan["slots"][n] for n in plan["open_slots"]]


def slot_of(plan: dict, text: str) -> dict:
    """The plan's slot named by a submission's `slot` answer; a ValueError when this batch did not
    publish it."""
    if not whole_number(text) or int(text) >= len(plan["slots"]):
        raise ValueError(f"slot: {text!r} is no slot of this batch")
    if "open_slots" in plan and int(text) not in plan["open_slots"]:
        raise ValueError(f"slot: {text} is not one this top-up batch published")
    return plan["slots"][int(text)]


def page_data(slot: dict, plan: dict) -> dict:
    """What a slot's page needs, and no more: no method names, no right answers."""
    return {"slot": slot["slot"], "sentences": slot["sentences"], "impressions": plan["impressions"],
            "trials": [{"position": t["position"], "sentence_id": t["sentence_id"], "url": t["url"]} for t in slot["trials"]],
            "items": slot["items"], "flipped": slot["flipped"],
            "instructed": {k: v for k, v in slot["checks"]["instructed"].items() if k != "answer"},
            "words": [{"sentence_id": w["sentence_id"], "options": w["options"]} for w in slot["checks"].get("words", [])]}


def encode_page_data(data: dict) -> str:
    """Base64 (URL-safe) of the JSON: safe through any CSV and `${...}` substitution."""
    return base64.urlsafe_b64encode(json.dumps(data, ensure_ascii=False).encode()).decode()


def input_csv(plan: dict) -> str:
    """The batch input CSV: one row (one HIT) per slot, its columns the layout's `${...}` variables."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["slot", "page"])
    for slot in published_slots(plan):
        writer.writerow([slot["slot"], encode_page_data(page_data(slot, plan))])
    return out.getvalue()


def balance_table(plan: dict, slots: list[dict] | None = None) -> str:
    """Method x position counts and method-after-method counts of `slots` (default: the planned
    ones; a slot listed twice counts twice), as text."""
    methods = plan["methods"]
    slots = plan["slots"] if slots is None else slots
    positions = sorted({t["position"] for s in plan["slots"] for t in s["trials"]})
    count = {(m, p): 0 for m in methods for p in positions}
    after = {(a, b): 0 for a in methods for b in methods if a != b}
    for slot in slots:
        for trial in slot["trials"]:
            count[trial["method"], trial["position"]] += 1
        for block in _blocks(slot):
            for first, second in zip(block, block[1:]):
                after[first, second] += 1
    width = max(len(m) for m in methods)
    lines = ["method x position (videos shown):", " " * width + "".join(f"{p:>4}" for p in positions)]
    lines += [f"{m:<{width}}" + "".join(f"{count[m, p]:>4}" for p in positions) for m in methods]
    lines += ["method (row) shown right after method (column), within a sentence:",
              " " * width + "".join(f"{m[:6]:>7}" for m in methods)]
    lines += [f"{a:<{width}}" + "".join(f"{after[b, a] if a != b else '-':>7}" for b in methods) for a in methods]
    return "\n".join(lines)


def cycle_warning(plan: dict) -> str | None:
    """A warning when the participant count breaks the balance, or None."""
    if plan["participants"] % plan["cycle"]:
        return (f"{plan['participants']} participants is not a multiple of the design's cycle ({plan['cycle']}): "
                f"the counts are not all equal; run a multiple of it (of {plan['full_cycle']} for every sentence "
                "to meet every order equally often too)")
    return None


def _blocks(slot: dict) -> list[list[str]]:
    blocks: dict[str, list[str]] = {}
    for trial in slot["trials"]:
        blocks.setdefault(trial["sentence_id"], []).append(trial["method"])
    return list(blocks.values())
