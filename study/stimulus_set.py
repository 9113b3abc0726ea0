"""A study's stimulus set: every sentence x method x renderer as a video with its speech, and
`manifest.json` saying what each file is.

Built on the one stimulus path (`study.stimuli`), so a stimulus in a set is the file
`gesture-study generate --video` makes for the same sentence, method and seed. The motions are
made in this process (the corpus is loaded once); the videos, most of the time, are encoded by
`workers` processes, or on a Dask cluster (`study.cluster`: what a task carries, what a worker
must see). Resumable: each video is written under a temporary name and renamed, and
the manifest, rewritten atomically after each one, names only finished files with their sha256;
a rerun keeps every entry whose file still matches and makes the rest. Interrupted anywhere (Ctrl-C
or kill -9), nothing half-written has a final name and nothing the manifest names is incomplete.
The workers and their encoders die with the build, however it dies, and one build at a time
writes into a folder (`core.processes`): a second is refused while the first, or any of its
workers, lives.
"""

from __future__ import annotations

import hashlib
import json
from concurrent.futures import as_completed
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from core.cache import sha256
from core.errors import UserError
from core.paths import file_stem, write_text_atomically
from core.processes import folder_lock
from core.version import tool_version
from study.sentences import Sentence, study_sentences

MANIFEST = "manifest.json"


def stimulus_name(sentence: Sentence, method: str, renderer: str, motion_of: Sentence | None = None) -> str:
    """The video's file name: the sentence id made safe for file systems, the method, the renderer
    (and for a mismatched stimulus the sentence whose motion it plays)."""
    other = f"__motion-of-{file_stem(motion_of.id)}" if motion_of is not None else ""
    return f"{file_stem(sentence.id)}__{method}__{renderer}{other}.mp4"


def read_manifest(folder: Path) -> dict:
    """The manifest of a stimulus folder, or an empty one when there is none yet."""
    path = Path(folder) / MANIFEST
    if not path.exists():
        return {"stimuli": []}
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise UserError(f"{path}: not a readable manifest ({err}); delete it to rebuild the set") from err


def build_stimuli(study, out: str | Path, workers: int = 1, progress: bool = True, log=print, corpus=None,
                  cluster: str | int | None = None) -> dict:
    """Every video of the study in `out`, with `manifest.json`; returns the manifest. `corpus`:
    the study's corpus when it is already loaded; `cluster`: a Dask cluster to encode on
    (`study.cluster.parse_cluster`: N local workers or a scheduler's address; `workers` is then
    unused). Another build writing into `out` is refused."""
    from study.cluster import encoders

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out, "stimulus build"):  # one build per folder; its workers share the lock
        # an interrupted video (never a stimulus), a killed cluster build's mark for its workers
        for leftover in [*out.glob("*.part"), *out.glob(".cluster-*")]:
            leftover.unlink(missing_ok=True)
        # the sentences first: a study's mistake is one line before any worker or cluster starts
        methods, sentences, header = _prepare(study, corpus, progress)
        with encoders(workers, cluster, out, log) as pool:
            return _build_locked(study, out, pool, progress, log, methods, sentences, header)


def _prepare(study, corpus, progress: bool = True):
    """What a build makes its stimuli from: the methods, the study's sentences and the manifest's header."""
    from model.corpus.source import CorpusSource
    from study.stimuli import MethodCache

    source = CorpusSource(study.corpus, study.source_fps, study.word_times)
    # the corpus is loaded when first needed: for test sentences, or a method that draws on it
    methods = MethodCache(corpus, source=source, checkpoint=study.checkpoint, systems=study.systems)
    sentences = study_sentences(study, methods.corpus if study.draw or study.sentence_ids else None)
    methods.sentences = {s.id: s for s in sentences}
    check_lab_files(study, methods, sentences, progress)
    header = {"study": study.name, "study_sha256": hashlib.sha256(study.text.encode()).hexdigest(),
              "inputs_sha256": _inputs_fingerprint(study, source), "tool_version": tool_version(), "seed": study.seed,
              "renderer": study.renderer, "retarget": study.retarget, "tts": study.tts, "voice": study.voice,
              "pace": study.pace, "size": list(study.size),
              "sentences": [vars(s) for s in sentences]}
    return methods, sentences, header


def check_lab_files(study, methods, sentences, progress: bool = True) -> None:
    """The lab's own files read once before any video is made, so a missing or damaged one is one
    line at once: every recording with its words, and every system's motion (read and fitted to its
    speech by the length rule)."""
    from tqdm import tqdm

    from study.stimuli import make_stimulus

    own = [m for m in study.methods if study.system(m) or m == "ground_truth" and study.genea]
    if not own and not any(s.audio for s in sentences):
        return
    for sentence in tqdm(sentences, desc="checking the lab's files", unit="sentence", disable=not progress,
                         leave=False):
        methods.speech(sentence.id, sentence.text)
        for method in own:
            make_stimulus(sentence.text, method, methods, seed=study.seed, tts=study.tts, voice=study.voice,
                          sentence=sentence.id, pace=study.pace)


def _build_locked(study, out: Path, pool, progress: bool, log, methods, sentences, header) -> dict:
    from study.designs import get_design

    previous = read_manifest(out)
    # another study file, corpus, checkpoint or tool version: every video is made anew
    same = all(previous.get(k) == header[k] for k in ("study_sha256", "inputs_sha256"))
    entries = {_entry_key(e): e for e in previous.get("stimuli", []) if same and _intact(out, e)
               and e.get("inputs", {}) == methods.inputs(e["method"], e["sentence_id"])}
    wanted = [(s, m, None) for s in sentences for m in study.methods]
    build = _Build(out, study, methods, header, entries, pool, progress, log)
    _make(build, wanted, wanted)
    # what the design asks for besides (the appropriateness design: each sentence's speech with another
    # sentence's motion), once every speech's length is known
    durations = {s.id: entries[s.id, study.methods[0], study.renderer, ""]["duration"] for s in sentences}
    partners = get_design(study.design).mismatches(study, durations)
    by_id = {s.id: s for s in sentences}
    more = [(s, m, by_id[partners[s.id]]) for s in sentences if s.id in partners for m in study.methods]
    _make(build, wanted + more, more, final=True, what="mismatched stimuli (a sentence's speech, another's motion)")
    manifest = read_manifest(out)
    notice = unequal_distortion(manifest["stimuli"])
    if notice:
        log(notice)
    return manifest


@dataclass
class _Build:
    """What one build's steps share: its folder, study, methods (`study.stimuli.MethodCache`), the
    manifest's header and its entries so far (by `_entry_key`), where videos are encoded
    (`study.cluster.Encoders`), whether a progress bar shows, and where lines are said."""

    out: Path
    study: object
    methods: object
    header: dict
    entries: dict
    pool: object
    progress: bool
    log: object


def _make(build: _Build, wanted: list, asked: list, final: bool = False, what: str = "stimuli") -> None:
    """Make the stimuli of `asked` not already in the build's entries (each (sentence, method, the
    sentence whose motion it plays, or None)) on its pool; the manifest lists `wanted` and is
    complete only when `final` and every one of them is made."""
    from tqdm import tqdm

    from study.cluster import wait_for_room
    from study.stimuli import EncodeJob, make_mismatched, make_stimulus

    out, study, methods, header, entries, pool, log = (build.out, build.study, build.methods, build.header,
                                                       build.entries, build.pool, build.log)
    todo = [w for w in asked if _wanted_key(w, study.renderer) not in entries]
    if asked:
        log(f"{len(asked)} {what} ({len({s.id for s, _, _ in asked})} sentences x {len(study.methods)} methods): "
            f"{len(asked) - len(todo)} already complete, {len(todo)} to make")
    _write_manifest(out, header, entries, wanted, study.renderer, final and not todo)
    if not todo:
        return
    bar = tqdm(total=len(todo), desc="stimuli", unit="video", disable=not build.progress)
    pending = {}

    def finish(entry) -> None:
        _finish(out, entry, entries, header, wanted, study.renderer, bar, final)

    def collect(future) -> None:  # a finished video into the manifest
        fidelity = future.result()
        entry = pending.pop(future)
        entry["fidelity"] = fidelity
        finish(entry)

    options = dict(seed=study.seed, tts=study.tts, voice=study.voice, pace=study.pace)
    try:
        for sentence, method, other in todo:
            if other is None:
                stimulus, held = make_stimulus(sentence.text, method, methods, sentence=sentence.id, **options), None
            else:
                stimulus, held = make_mismatched(sentence.text, method, other.text, methods, sentence=sentence.id,
                                                 other=other.id, **options)
            name = stimulus_name(sentence, method, study.renderer, other)
            job = EncodeJob(stimulus, str(out / name), study.renderer, study.retarget, study.size)
            entry = {"sentence_id": sentence.id, "text": sentence.text, "method": method, "renderer": study.renderer,
                     "seed": study.seed, "video": name, "duration": round(stimulus.speech.duration, 4),
                     **({"audio": Path(sentence.audio).name} if stimulus.speech.recorded else
                        {"tts": study.tts, "voice": study.voice})}
            if stimulus.motion.meta.get("trimmed_s"):  # a system's motion cut at the speech's end
                entry["trimmed_s"] = stimulus.motion.meta["trimmed_s"]
            inputs = methods.inputs(method, sentence.id)
            if inputs:  # the files it was made from, by hash: a changed recording or motion file remakes it
                entry["inputs"] = inputs
            if other is not None:
                entry.update(motion_of=other.id, held_s=round(held, 4))
            if pool.serial:
                entry["fidelity"] = _encode_one(job)
                finish(entry)
            else:
                pending[pool.submit(_encode_one, job)] = entry
                wait_for_room(pool, pending, collect)  # recorded as they finish, not at the end
        for future in as_completed(list(pending)):
            collect(future)
    except BaseException:
        # interrupted, or one video failed: the videos not begun are dropped, those being encoded
        # end (in a pool of this machine), and every one that finished is recorded before leaving
        pool.cancel()
        for future in [f for f in pending if f.done() and not f.cancelled() and f.exception() is None]:
            collect(future)
        raise
    finally:
        bar.close()


def _entry_key(entry: dict) -> tuple:
    """A manifest entry's key: sentence, method, renderer and the sentence whose motion it plays ("": its own)."""
    return entry["sentence_id"], entry["method"], entry["renderer"], entry.get("motion_of", "")


def _wanted_key(wanted: tuple, renderer: str) -> tuple:
    """The manifest key (`_entry_key`) of a video asked for: (sentence, method, the sentence whose
    motion it plays or None) drawn by `renderer`."""
    sentence, method, other = wanted
    return sentence.id, method, renderer, other.id if other is not None else ""


def _encode_one(job) -> dict | None:
    """One video (`study.stimuli.EncodeJob`, in a worker process or this one); a robot video's
    fidelity (`robot_sim.ik.quality`), rounded for the manifest."""
    made = job.encode()
    quality = getattr(made, "quality", None)
    if not quality:
        return None
    return {k: ({j: round(v, 4) for j, v in value.items()} if isinstance(value, dict) else round(value, 4))
            for k, value in quality.items()}


DISTORTION_MARGIN = {"at_limit": 0.10, "wrist_error": 0.01}  # share of frames, metres


def unequal_distortion(entries: list[dict], margin: dict = DISTORTION_MARGIN) -> str | None:
    """A warning when the robot plays the methods unequally: the methods' mean share of frames at a
    joint limit, or their mean wrist error, further apart than `margin` (the retargeting, not the
    method, would then differ between the videos participants compare); None when they agree."""
    by_method: dict[str, list[dict]] = {}
    for entry in entries:
        if entry.get("fidelity"):
            by_method.setdefault(entry["method"], []).append(entry["fidelity"])
    if len(by_method) < 2:
        return None
    said = []
    for key, limit in margin.items():
        means = {m: float(np.mean([f[key] for f in found])) for m, found in by_method.items()}
        low, high = min(means, key=means.get), max(means, key=means.get)
        if means[high] - means[low] > limit:
            unit = (lambda v: f"{v:.0%}") if key == "at_limit" else (lambda v: f"{100 * v:.1f} cm")
            what = "frames with a joint at its limit" if key == "at_limit" else "wrist error"
            said.append(f"{what}: {high} {unit(means[high])}, {low} {unit(means[low])} (margin {unit(limit)})")
    if not said:
        return None
    return ("note: NAO plays the methods unequally (" + "; ".join(said) + "); the manifest's \"fidelity\" has "
            "each video's figures. Where the human poses are out of NAO's reach this is the methods' own doing.")


def _finish(out: Path, entry: dict, entries: dict, header: dict, wanted, renderer: str, bar, final: bool) -> None:
    entry["sha256"] = sha256(out / entry["video"])
    entries[_entry_key(entry)] = entry
    _write_manifest(out, header, entries, wanted, renderer, final)
    bar.update(1)


def _write_manifest(out: Path, header: dict, entries: dict, wanted, renderer: str, final: bool) -> None:
    """The manifest in the study's order, written under a temporary name and renamed; complete
    when `final` (nothing more will be asked for) and every wanted stimulus is in it."""
    keys = [_wanted_key(w, renderer) for w in wanted]
    ordered = [entries[k] for k in keys if k in entries]
    data = dict(header, complete=final and len(ordered) == len(wanted), stimuli=ordered)
    write_text_atomically(out / MANIFEST, json.dumps(data, indent=1, ensure_ascii=False))


def _inputs_fingerprint(study, source) -> str:
    """What besides the study file shapes the videos: the tool's version, the proposed model's
    checkpoint (its content) and the corpus (its files' names, sizes and times)."""
    from model.seq2seq.generate import DEFAULT_CHECKPOINT, GENERATION_VERSION

    from render.video import FORMAT_VERSION

    parts = [tool_version(), FORMAT_VERSION]
    if study.renderer == "nao":  # the robot's look and the lifting weights shape its videos
        from robot_sim.lifting import DEFAULT_WEIGHTS
        from robot_sim.mjcf import nao_mjcf

        parts += [hashlib.sha256(nao_mjcf().encode()).hexdigest(),
                  hashlib.sha256(resources.files("robot_sim").joinpath(DEFAULT_WEIGHTS).read_bytes()).hexdigest()]
    if "proposed" in study.methods:
        parts += [sha256(Path(study.checkpoint or DEFAULT_CHECKPOINT)), GENERATION_VERSION]
    from baselines.registry import needs

    registered = [m for m in study.methods if not study.system(m)]
    if study.draw or study.sentence_ids or any("corpus" in needs(m) for m in registered if not (
            m == "ground_truth" and study.genea)):
        parts.append(corpus_fingerprint(source.location(progress=False)))
    return hashlib.sha256(json.dumps(parts).encode()).hexdigest()


def corpus_fingerprint(location: Path) -> list:
    """A corpus's pickles by name, size and modification time (hashing 200 MB on every build would
    cost seconds; a regenerated or replaced corpus changes them)."""
    files = sorted(location.glob("ted_gesture_dataset_*")) if location.is_dir() else [location]
    return [(f.name, f.stat().st_size, f.stat().st_mtime_ns) for f in files]


def _intact(out: Path, entry: dict) -> bool:
    path = out / entry.get("video", "")
    return path.is_file() and entry.get("video") and sha256(path) == entry.get("sha256")

