"""A crowd batch: its plan made from a study file and its stimulus set, and its folder.

For each participant slot of the counterbalanced design (`study.counterbalance`) the study's
design lays out the trials and adds its own data (`study.designs`); the plan is one
`study.plan.Plan`. The videos are published under opaque names (`v_<sha256 prefix>.mp4`), so a
participant reading the page cannot tell the methods apart by their file names.

    batch/
      batch.json        the plan: for each slot its trials (with methods), the design's data
      videos/           the stimuli under their opaque names, and the audio check's clips
                        (`study.briefing`), to upload to --base-url
      ...               the platform's files (MTurk: input.csv, layout.html, questions/)
"""

from __future__ import annotations

import hashlib
import shutil
import uuid
from pathlib import Path

from core.errors import UserError
from core.paths import atomic_folder, write_text_atomically
from study.designs import get_design
from study.pages import Pages
from study.batch_folder import PLAN_FILE, VIDEOS
from study.plan import Plan, Sentence, Shown, Slot
from study.platforms import get_platform


def opaque_name(entry: dict) -> str:
    """A video's published name: its content's hash, telling nothing of the method."""
    return f"v_{entry['sha256'][:16]}.mp4"


def new_batch_id() -> str:
    """A batch's own id: its tasks' request tokens carry it."""
    return uuid.uuid4().hex[:20]


def plan_batch(study, manifest: dict, participants: int, base_url: str, batch_id: str | None = None) -> Plan:
    """The batch's plan for `participants` slots; `manifest` is the study's complete stimulus set."""
    if manifest.get("study_sha256") != hashlib.sha256(study.text.encode()).hexdigest():
        raise UserError("the stimulus set was built from another study file (or another version of it); "
                        "build it again with `gesture-study stimuli build`")
    if not manifest.get("complete"):
        raise UserError("the stimulus set is incomplete; finish it with `gesture-study stimuli build`")
    if participants < 1:
        raise UserError(f"{{param}} must be at least 1, not {participants}", param="participants")
    from study import briefing

    design = get_design(study.design)
    base_url = base_url.rstrip("/")
    # (sentence, method) -> its video; (sentence, method, "mismatched") -> its mismatched one
    entries = {(e["sentence_id"], e["method"], *(("mismatched",) if e.get("motion_of") else ())): e
               for e in manifest["stimuli"] if e["renderer"] == study.renderer}
    videos = {key: Shown(e["method"], opaque_name(e), f"{base_url}/{opaque_name(e)}", e["duration"],
                         e.get("motion_of", "")) for key, e in entries.items()}
    texts = {s["id"]: s["text"] for s in manifest["sentences"]}
    balanced = design.schedule(study, list(texts))
    settings = design.settings(study)
    slots = []
    for slot in balanced.slots(participants):
        trials = tuple(design.trials(slot, videos, settings))
        sentences = dict.fromkeys(s for s, _ in slot.blocks)  # each once, in order (a pairwise page may repeat one)
        slots.append(Slot(slot.index, tuple(Sentence(s, texts[s]) for s in sentences), trials,
                          design.slot_data(study, slot, trials, texts),
                          briefing.practice_trials(study, design, slot, videos, settings)))
    return Plan(study=study.name, study_sha256=manifest["study_sha256"], batch_id=batch_id or new_batch_id(),
                design=study.design, platform=study.platform, methods=tuple(study.methods), renderer=study.renderer,
                sentences=tuple(Sentence(s, t) for s, t in texts.items()), participants=participants,
                cycle=balanced.cycle, full_cycle=balanced.full_cycle, base_url=base_url, seed=study.seed,
                settings=settings, platform_settings=dict(study.platform_settings), exclusions=dict(study.exclusions),
                slots=tuple(slots), videos={opaque_name(e): e["video"] for e in entries.values()},
                labels={m: study.label(m) for m in study.methods},
                colours={m: c for m in study.methods if (c := study.colour(m))}, reference=study.reference,
                briefing=briefing.settings(study))


def build_batch(study, stimuli: str | Path, participants: int, base_url: str, out: str | Path) -> Plan:
    """Write the batch's folder `out` (made; must be empty or new); returns the plan."""
    from study.stimulus_set import read_manifest

    stimuli = Path(stimuli)
    manifest = read_manifest(stimuli)
    if not manifest.get("stimuli"):
        raise UserError(f"{stimuli}: no stimulus set here; build one with `gesture-study stimuli build`")
    plan = plan_batch(study, manifest, participants, base_url)
    files = {opaque: stimuli / name for opaque, name in plan.videos.items()}
    if plan.briefing.get("audio_check") and get_design(plan.design).needs_sound(plan):
        from core.cache import cache_dir
        from study.briefing import make_clips

        folder = cache_dir() / "audio_check"
        folder.mkdir(parents=True, exist_ok=True)
        clips, made = make_clips(study, plan.base_url, folder)
        plan = plan.replace(briefing={**plan.briefing, "clips": clips})
        files.update(made)
    write_batch(plan, files, out)
    return plan


def write_batch(plan: Plan, videos: dict[str, Path], out: str | Path, private: dict[str, str] | None = None) -> None:
    """The batch folder of `plan`: the plan, the videos and the audio check's clips (opaque name ->
    source file), the platform's
    files for its published slots and `private` files (mode 0600: the pseudonym key, past
    participants), built in a hidden sibling and renamed into place (`out` must be empty or new)."""
    platform = get_platform(plan.platform)
    files = platform.batch_files(plan, Pages(plan, get_design(plan.design), platform))
    with atomic_folder(out, record=PLAN_FILE) as tmp:
        (tmp / VIDEOS).mkdir()
        for opaque, source in videos.items():
            shutil.copyfile(source, tmp / VIDEOS / opaque)
        for name, text in files.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_text(text, encoding="utf-8")
        for name, text in (private or {}).items():
            write_text_atomically(tmp / name, text, private=True)
        (tmp / PLAN_FILE).write_text(plan.to_json(), encoding="utf-8")  # the record, last


def balance_table(plan: Plan, slots: list[Slot] | None = None) -> str:
    """Method x position counts and method-after-method counts of `slots` (default: the planned
    ones; a slot listed twice counts twice), as text; for pages of several videos, method x place
    on the page (A: the left) instead of the carryover."""
    methods = plan.methods
    slots = plan.slots if slots is None else slots
    positions = sorted({t.position for s in plan.slots for t in s.trials})
    side_by_side = any(len(t.shown) > 1 for s in plan.slots for t in s.trials)
    count = {(m, p): 0 for m in methods for p in positions}
    places = max((len(t.shown) for s in plan.slots for t in s.trials), default=1)
    place = {(m, k): 0 for m in methods for k in range(places)}
    after = {(a, b): 0 for a in methods for b in methods if a != b}
    for slot in slots:
        for trial in slot.trials:
            for k, shown in enumerate(trial.shown):
                count[shown.method, trial.position] += 1
                place[shown.method, k] += 1
        for block in _blocks(slot):
            for first, second in zip(block, block[1:]):
                after[first, second] += 1
    width = max(len(m) for m in methods)
    lines = ["method x position (videos shown):" if not side_by_side else "method x page (videos shown):",
             " " * width + "".join(f"{p:>4}" for p in positions)]
    lines += [f"{m:<{width}}" + "".join(f"{count[m, p]:>4}" for p in positions) for m in methods]
    if side_by_side:
        lines += ["method x place on the page (A: the left):", " " * width + "".join(f"{'ABCDEFGHIJ'[k]:>4}"
                                                                                     for k in range(places))]
        lines += [f"{m:<{width}}" + "".join(f"{place[m, k]:>4}" for k in range(places)) for m in methods]
        return "\n".join(lines)
    lines += ["method (row) shown right after method (column), within a sentence:",
              " " * width + "".join(f"{m[:6]:>7}" for m in methods)]
    lines += [f"{a:<{width}}" + "".join(f"{after[b, a] if a != b else '-':>7}" for b in methods) for a in methods]
    return "\n".join(lines)


def cycle_warning(plan: Plan) -> str | None:
    """A warning when the participant count breaks the balance, or None."""
    if plan.participants % plan.cycle:
        return (f"{plan.participants} participants is not a multiple of the design's cycle ({plan.cycle}): "
                f"the counts are not all equal; run a multiple of it (of {plan.full_cycle} for every sentence "
                "to meet every order equally often too)")
    return None


def _blocks(slot: Slot) -> list[list[str]]:
    """Each sentence's methods in the order shown (the carryover the Williams orders balance; none
    for pages of several videos)."""
    blocks: dict[str, list[str]] = {}
    for trial in slot.trials:
        if len(trial.shown) > 1:
            continue
        blocks.setdefault(trial.sentence_id, []).extend(s.method for s in trial.shown)
    return list(blocks.values())
