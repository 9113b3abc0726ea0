"""The synthetic corpus: the embedded default, written in the TED Gesture Dataset's pickle format.

Virtual speakers give talks (videos); each talk is cut into shots (clips) of timed sentences with
gestures from the lexicon. Poses are made in 3D, seen by a slightly varying camera, projected to
720p pixels and given OpenPose-like jitter, low confidences and missing joints. Some shots are bad
on purpose (back-facing, sideways, too short, still pictures, ...) so the loader's filters have
something to reject. Beside the three pickles goes a side file per split with the 3D truth and
per-frame gesture labels, and `synthetic.json` with the settings and counts.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from core.cache import cache_dir
from core.errors import UserError, UserNotice
from core.paths import atomic_folder
from core.types import Word
from model.synthetic.gestures import GESTURE_KINDS, PHASES, Speaker, body_poses, rotate_yaw, schedule
from model.synthetic.text import Lexicon, SentenceMaker, lexicon_text, speak

GENERATOR_VERSION = 1
SPLITS = ("train", "val", "test")
BAD_SHOT_KINDS = ("short", "back", "sideways", "still", "missing", "tiny", "static_arms", "jumpy", "empty")


@dataclass(frozen=True)
class SyntheticConfig:
    hours: float = 8.0  # total length of all shots (2 h was too little: the network memorised it)
    seed: int = 0
    fps: float = 25.0  # the source videos' frame rate
    n_speakers: int = 12
    clips_per_video: tuple[int, int] = (8, 16)
    clip_seconds: tuple[float, float] = (8.0, 30.0)
    bad_shot_share: float = 0.12
    image_size: tuple[int, int] = (1280, 720)
    jitter_px: float = 1.5
    missing_joint_rate: float = 0.004  # per joint and frame, in short bursts
    empty_frame_rate: float = 0.002


def split_of(clip_no: int) -> str:
    """The TED dataset's split rule on a video's clip counter."""
    return "test" if clip_no % 10 == 9 else "val" if clip_no % 10 == 8 else "train"


def make_corpus(out_dir: str | Path, config: SyntheticConfig = SyntheticConfig(), progress: bool = True) -> Path:
    """Write the synthetic corpus into `out_dir`, which must not exist yet or be empty.

    It is built in a hidden folder beside `out_dir` and renamed when complete, so an interrupted
    run (Ctrl-C, kill -9) never leaves a partial corpus under the final name; `synthetic.json`,
    written last, is its completion record. A corpus too small for a validation and a test split
    is written with a warning (`UserNotice`): training and evaluation need them."""
    from tqdm import tqdm

    out_dir = Path(out_dir)
    if not config.hours > 0:
        raise UserError(f"{{param}} must be positive, got {config.hours}", param="hours")
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        what = "already holds a corpus" if (out_dir / "synthetic.json").exists() else "already holds files"
        raise UserError(f"{out_dir} {what}; choose another {{param}} or delete it", param="out_dir")
    rng = np.random.default_rng(config.seed)
    lexicon = Lexicon.load()
    sentences = SentenceMaker(lexicon)
    content = lexicon.content_words()
    speakers = [Speaker.random(f"speaker{i:02d}", rng) for i in range(config.n_speakers)]

    videos = {split: [] for split in SPLITS}
    truth = {split: [] for split in SPLITS}
    bad_counts = dict.fromkeys(BAD_SHOT_KINDS, 0)
    n_clips, total_s, video_no = 0, 0.0, 0
    budget = config.hours * 3600.0
    with tqdm(total=round(budget), unit="s", desc="synthetic corpus", disable=not progress) as bar:
        while total_s < budget:
            speaker = speakers[video_no % len(speakers)]
            vid = f"synth{video_no:04d}_{speaker.name}"
            clips = {split: [] for split in SPLITS}
            frame = int(rng.uniform(20, 120) * config.fps)  # the talk opens with other shots
            for clip_no in range(rng.integers(*config.clips_per_video, endpoint=True)):
                bad = BAD_SHOT_KINDS[rng.integers(len(BAD_SHOT_KINDS))] if rng.random() < config.bad_shot_share else ""
                clip, poses3d, kinds, phases = _make_shot(config, speaker, bad, frame, vid, lexicon, sentences, content, rng)
                split = split_of(clip_no)
                clips[split].append(clip)
                truth[split].append((vid, len(clips[split]) - 1, bad, poses3d, kinds, phases))
                if bad:
                    bad_counts[bad] += 1
                seconds = len(clip["skeletons"]) / config.fps
                total_s += seconds
                n_clips += 1
                bar.update(round(seconds))
                frame = clip["end_frame_no"] + int(rng.uniform(3, 40) * config.fps)  # other shots between
                if total_s >= budget:
                    break
            for split in SPLITS:
                if clips[split]:
                    videos[split].append({"vid": vid, "clips": clips[split]})
            video_no += 1

    meta = {
        "generator": "gesture-study synthetic corpus",
        "generator_version": GENERATOR_VERSION,
        "config": asdict(config),
        "word_times": "frames",
        "gesture_kinds": list(GESTURE_KINDS),
        "phases": list(PHASES),
        "gesture_lexicon": lexicon.gestures,
        "speakers": [asdict(s) for s in speakers],
        "videos": video_no,
        "clips": n_clips,
        "bad_shots": bad_counts,
        "seconds": round(total_s, 3),
        "clips_per_split": {split: len(truth[split]) for split in SPLITS},
    }
    missing = [split for split in SPLITS if not truth[split]]
    if missing:
        warnings.warn(UserNotice(
            f"the corpus ({n_clips} shots, {total_s / 3600:.2g} h) has no {' and no '.join(missing)} split (the TED rule "
            "puts a video's 9th, 19th, ... shot in val and its 10th, 20th, ... in test); training needs a val split "
            "and the evaluation a test split: make it 0.2 hours or more"), stacklevel=2)
    with atomic_folder(out_dir, record="synthetic.json") as tmp:
        for split in SPLITS:
            _write_pickle(videos[split], tmp / f"ted_gesture_dataset_{split}.pickle")
            _write_truth(truth[split], tmp / f"ted_gesture_dataset_{split}_synthetic.npz")
        (tmp / "synthetic.json").write_text(json.dumps(meta, indent=1))  # the completion record
    return out_dir


def _make_shot(config, speaker, bad, start_frame, vid, lexicon, sentences, content, rng):
    """One shot: TED-format clip dict plus its 3D truth and labels."""
    fps = config.fps
    target = rng.uniform(1.0, 2.8) if bad == "short" else rng.uniform(*config.clip_seconds)
    spoken: list = []
    words = []
    while not words or words[-1].end < target - 0.5:
        spoken.append(sentences.sentence(rng))
        words = speak(spoken, rng, tempo=speaker.tempo, start=0.3)
    duration = max(target, words[-1].end + 0.4)
    if bad == "short":
        words = [w for w in words if w.end < target]
        duration = target
    n_frames = int(round(duration * fps))

    style = speaker
    if bad == "static_arms":  # a speaker who does not move their arms at all in this shot
        style = Speaker(**{**asdict(speaker), "lexical_rate": 0.0, "beat_rate": 0.0, "sway": 0.004})
    # The talk goes on before the cut: make a second more and drop it, so a shot may open
    # mid-gesture but never with a jump.
    lead = int(fps)
    early = [Word(w.text, w.start + lead / fps, w.end + lead / fps) for w in words]
    events = schedule(early, style, lexicon.gestures, content, rng)
    poses3d, kinds, phases = (a[lead:] for a in body_poses(events, style, n_frames + lead, fps, rng))
    if bad == "still":  # a still picture: one pose, held
        poses3d[:] = poses3d[n_frames // 2]

    yaw = {"back": np.pi, "sideways": rng.choice([-1, 1]) * rng.uniform(1.2, 1.45)}.get(bad, rng.uniform(-0.25, 0.25))
    camera_view = rotate_yaw(poses3d, yaw + rng.uniform(-0.15, 0.15) * (bad == "back"))
    pixels = _project(camera_view, speaker, config, bad, n_frames, rng)
    skeletons = _openpose_noise(pixels, config, bad, rng)

    clip = {
        "vid": vid,
        "start_frame_no": int(start_frame),
        "end_frame_no": int(start_frame + n_frames),
        "words": [[w.text, int(round(start_frame + w.start * fps)), int(round(start_frame + w.end * fps))] for w in words],
        "skeletons": skeletons.reshape(n_frames, 24).round(2).tolist(),
    }
    return clip, camera_view.astype(np.float32), kinds, phases


def _project(view: np.ndarray, speaker: Speaker, config: SyntheticConfig, bad: str, n_frames: int, rng) -> np.ndarray:
    """Perspective projection of body-coordinate poses (shoulder widths) to pixels (T, 8, 2)."""
    width, height = config.image_size
    focal = rng.uniform(1500, 2000)
    depth = rng.uniform(2.6, 3.4)
    if bad == "tiny":  # a long shot: the speaker far away and small
        focal, depth = rng.uniform(300, 400), rng.uniform(5.5, 7.0)
    metres = view * speaker.shoulder_width_m
    t = np.arange(n_frames) / config.fps
    pan = rng.uniform(-0.005, 0.005) * t * (bad != "still")  # slow camera drift (m/s); none in a still
    x0 = rng.uniform(-0.3, 0.3) + pan
    y0 = rng.uniform(0.15, 0.25)  # neck above the optical axis
    z = depth - metres[..., 2]
    u = width / 2 + focal * (metres[..., 0] + x0[:, None]) / z
    v = height / 2 - focal * (metres[..., 1] + y0) / z
    return np.stack([u, v], axis=-1)


def _openpose_noise(pixels: np.ndarray, config: SyntheticConfig, bad: str, rng) -> np.ndarray:
    """Jitter, confidences and missing joints like OpenPose output: (T, 8, 3) x, y, confidence."""
    n_frames = len(pixels)
    jitter = 0.1 if bad == "still" else config.jitter_px
    scale = np.array([1.0, 0.8, 1.0, 1.2, 1.6, 1.0, 1.2, 1.6])[None, :, None]  # wrists wobble most
    xy = pixels + rng.normal(0.0, jitter, pixels.shape) * scale
    conf = rng.uniform(0.55, 0.95, pixels.shape[:2]) - np.array([0, 0, 0, 0.05, 0.15, 0, 0.05, 0.15])
    out = np.concatenate([xy, conf[..., None]], axis=-1)

    missing = np.zeros((n_frames, 8), dtype=bool)
    n_bursts = rng.binomial(n_frames * 8, config.missing_joint_rate / 3)
    for _ in range(n_bursts):
        start, joint = rng.integers(n_frames), rng.integers(8)
        missing[start : start + rng.integers(1, 6), joint] = True
    if bad == "missing":  # hands out of the picture for most of the shot
        missing[: int(0.7 * n_frames), [4, 7]] = True
    out[missing] = 0.0
    empty = rng.random(n_frames) < (0.2 if bad == "empty" else config.empty_frame_rate)
    out[empty] = 0.0
    if bad == "jumpy":  # the tracker switches to someone else for a moment
        at = rng.integers(n_frames // 4, 3 * n_frames // 4)
        out[at : at + 3, :, 0] += 300.0
    return out


def _write_pickle(obj, path: Path) -> None:
    with open(path, "wb") as f:
        pickle.dump(obj, f, protocol=pickle.HIGHEST_PROTOCOL)


def _write_truth(rows: list, path: Path) -> None:
    lengths = np.array([len(r[3]) for r in rows], dtype=np.int64)
    empty3 = np.zeros((0, 8, 3), np.float32)
    np.savez_compressed(
        path,
        vid=np.array([r[0] for r in rows], dtype=str),
        clip_index=np.array([r[1] for r in rows], dtype=np.int64),
        bad=np.array([r[2] for r in rows], dtype=str),
        offsets=np.concatenate([[0], np.cumsum(lengths)]),
        poses3d=np.concatenate([r[3] for r in rows]) if rows else empty3,
        kinds=np.concatenate([r[4] for r in rows]) if rows else np.zeros(0, np.int8),
        phases=np.concatenate([r[5] for r in rows]) if rows else np.zeros(0, np.int8),
    )


@dataclass
class ClipTruth:
    """The generator's truth for one clip, at the source frame rate."""

    vid: str
    clip_index: int  # position among the video's clips in this split's pickle
    bad: str  # '' for a good shot, else the kind of bad shot
    poses3d: np.ndarray  # (T, 8, 3), camera-aligned body coordinates
    kinds: np.ndarray  # (T,) index into GESTURE_KINDS
    phases: np.ndarray  # (T,) index into PHASES


def load_truth(corpus_dir: str | Path, split: str) -> dict[tuple[str, int], ClipTruth]:
    """The side file of one split, keyed by (vid, clip index)."""
    path = Path(corpus_dir) / f"ted_gesture_dataset_{split}_synthetic.npz"
    if not path.exists():
        raise UserError(f"{path}: no synthetic truth here; only corpora from `gesture-study corpus make` have it")
    with np.load(path) as d:
        arrays = {k: d[k] for k in d.files}  # each access of an .npz member reads it again: once only
    offsets, out = arrays["offsets"], {}
    for i, (vid, idx, bad) in enumerate(zip(arrays["vid"], arrays["clip_index"], arrays["bad"])):
        a, b = offsets[i], offsets[i + 1]
        out[(str(vid), int(idx))] = ClipTruth(str(vid), int(idx), str(bad), arrays["poses3d"][a:b],
                                               arrays["kinds"][a:b], arrays["phases"][a:b])
    return out


def default_corpus_path(config: SyntheticConfig = SyntheticConfig()) -> Path:
    """Where `default_corpus` keeps the corpus of `config` (made or not yet)."""
    shaped_by = json.dumps([GENERATOR_VERSION, asdict(config), lexicon_text()], sort_keys=True)
    digest = hashlib.sha256(shaped_by.encode()).hexdigest()[:12]
    return cache_dir() / f"corpus-v{GENERATOR_VERSION}-seed{config.seed}-{config.hours:g}h-{digest}"


def default_corpus(config: SyntheticConfig = SyntheticConfig(), progress: bool = True) -> Path:
    """The default synthetic corpus, generated on first use and cached (never committed).

    The cache entry is keyed by everything that shapes the corpus: the generator's version, every
    setting and the lexicon's text (an edited lexicon makes a new corpus)."""
    path = default_corpus_path(config)
    if (path / "synthetic.json").exists():
        return path
    from core.paths import check_output_folder

    check_output_folder(path.parent, "the cache ($GESTURE_STUDY_CACHE)")  # before minutes of work
    try:
        make_corpus(path, config, progress=progress)  # built aside and renamed: never half there
    except (OSError, UserError):
        if not (path / "synthetic.json").exists():  # not a race lost to another process
            raise
    return path
