"""Loader for the TED Gesture Dataset pickles (real data and the synthetic corpus alike).

A pickle is a list of `{'vid', 'clips': [{'words': [[word, start, end], ...], 'skeletons':
[[24 floats] per frame], 'start_frame_no', 'end_frame_no', 'vid'}]}`. Word times are the
video's frame numbers; skeletons are raw pixels, 8 joints x (x, y, confidence), a frame without a
person all zeros. The pickle stores no frame rate, so the source fps is a parameter (25 by default,
as the dataset's own filters assume).

Loading runs the dataset's clip and motion filters (counting what each rejects), interpolates
missing joints, normalises poses (neck at the origin, shoulder width 1, y up) and resamples them
to the model's 12 fps.

Pickle files can run code when loaded: load only files you trust.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.chunking import FPS
from core.errors import UserError
from core.skeleton import L_SHOULDER, L_WRIST, NECK, NOSE, R_SHOULDER, R_WRIST
from core.types import Motion, Transcript

SPLITS = ("train", "val", "test")
SKELETON_WIDTH = 24


@dataclass(frozen=True)
class FilterConfig:
    """Thresholds of the clip filters and motion filters, in the order they are applied."""

    min_frames: int = 75  # shorter shots are rejected
    max_back_facing: float = 0.3  # share of frames with the right shoulder right of the left
    max_missing: float = 0.5  # share of frames with any joint missing
    max_sideways: float = 0.5  # share of frames where the shoulders look narrow next to the head
    sideways_ratio: float = 1.0  # shoulder width / neck-nose distance below this: sideways
    min_shoulder_px: float = 30.0  # median shoulder width in pixels
    still_px: float = 1.0  # no joint moves more than this (std, px, about the neck): a still picture
    max_empty: float = 0.1  # share of frames without a person
    min_arm_motion: float = 0.06  # largest wrist std (shoulder widths) below this: static arms
    max_jump: float = 0.5  # largest frame-to-frame joint jump (shoulder widths)
    min_confidence: float = 0.05  # a joint below this confidence counts as missing


FILTERS = ("too_short", "back_facing", "missing_joints", "sideways", "shoulders_too_narrow",
           "still_picture", "empty_frames", "static_arms", "jumps")


@dataclass
class Clip:
    """One shot of interest: its words (seconds from the clip's start) and normalised motion."""

    vid: str
    clip_index: int  # position among the video's clips in its split's pickle
    split: str
    transcript: Transcript
    motion: Motion  # (T, 8, 2) at the corpus fps
    start_time: float  # seconds into the video

    @property
    def key(self) -> tuple[str, int]:
        return (self.vid, self.clip_index)


@dataclass
class Corpus:
    clips: list[Clip]
    fps: float
    source_fps: float
    total_clips: int  # all shots in the pickles, before the filters
    rejected: dict[str, int]  # filter -> shots it rejected (each shot counted once, first filter)
    video_seconds: dict[str, float]  # vid -> length of the video up to its last shot
    sources: list[str] = field(default_factory=list)

    def split(self, name: str) -> list[Clip]:
        return [c for c in self.clips if c.split == name]


def sentence_id(clip: Clip) -> str:
    """A clip as a sentence of a study: "vid:clip_index", as study files, manifests and results
    name it."""
    return f"{clip.vid}:{clip.clip_index}"


def sentence_ids(corpus: Corpus, split: str = "test") -> list[str]:
    """The ids of the sentences a study can use: the test split's clips."""
    return [sentence_id(c) for c in corpus.split(split)]


def corpus_files(path: str | Path) -> dict[str, Path]:
    """The split pickles at `path`: a folder of `ted_gesture_dataset_{split}.pickle` or one file."""
    path = Path(path)
    if path.is_file():
        split = next((s for s in SPLITS if path.stem.endswith(s)), "train")
        return {split: path}
    if path.is_dir():
        leftovers = list(path.glob("ted_gesture_dataset_*_synthetic.npz")) + list(path.glob("*.part"))
        if leftovers and not (path / "synthetic.json").exists():
            raise UserError(f"{path}: an incomplete synthetic corpus (it lacks synthetic.json, the record written "
                            "when a corpus is complete): its writing was interrupted; make it again with "
                            "`gesture-study corpus make`")
        found = {s: path / f"ted_gesture_dataset_{s}.pickle" for s in SPLITS}
        found = {s: p for s, p in found.items() if p.exists()}
        if found:
            return found
        raise UserError(f"{path}: no ted_gesture_dataset_{{train,val,test}}.pickle here; make one with `gesture-study corpus make`")
    raise UserError(f"{path}: no such file or folder; give a corpus folder or a TED-format pickle")


def read_pickle(path: Path) -> list:
    """The raw list of videos in one pickle, checked for the dataset's shape."""
    try:
        with open(path, "rb") as f:
            videos = pickle.load(f)
    except OSError as err:
        raise UserError(f"{path}: cannot read ({err.strerror})") from err
    except Exception as err:  # unpickling errors come in many types
        raise UserError(f"{path}: not a readable pickle ({type(err).__name__}); the file may be damaged") from err
    if not isinstance(videos, list) or not all(isinstance(v, dict) and "clips" in v for v in videos):
        raise UserError(f"{path}: not a TED Gesture Dataset pickle (expected a list of {{'vid', 'clips'}})")
    return videos


def skeleton_array(clip: dict, where: str) -> np.ndarray:
    """A clip's skeletons as (T, 8, 3): x, y, confidence."""
    rows = clip.get("skeletons")
    if rows is None:
        raise UserError(f"{where}: clip has no 'skeletons'")
    bad = next((i for i, r in enumerate(rows) if len(r) != SKELETON_WIDTH), None)
    if bad is not None:
        raise UserError(f"{where} frame {bad}: skeleton row has {len(rows[bad])} values, expected {SKELETON_WIDTH} (8 joints x, y, confidence)")
    return np.asarray(rows, dtype=np.float64).reshape(len(rows), 8, 3)


def reject_reason(skel: np.ndarray, cfg: FilterConfig) -> tuple[str | None, np.ndarray | None]:
    """The first filter a clip fails (or None) and, when it passes, its normalised 2D poses."""
    n = len(skel)
    if n < cfg.min_frames:
        return "too_short", None
    valid = (skel[..., 2] >= cfg.min_confidence) & ~((skel[..., 0] == 0) & (skel[..., 1] == 0))
    xy = np.where(valid[..., None], skel[..., :2], np.nan)

    both = valid[:, R_SHOULDER] & valid[:, L_SHOULDER]
    if both.any() and np.mean(xy[both, R_SHOULDER, 0] > xy[both, L_SHOULDER, 0]) > cfg.max_back_facing:
        return "back_facing", None
    if np.mean(~valid.all(axis=1)) > cfg.max_missing or not valid.any(axis=0).all():
        return "missing_joints", None
    shoulder_px = np.linalg.norm(xy[:, R_SHOULDER] - xy[:, L_SHOULDER], axis=1)
    head_px = np.linalg.norm(xy[:, NOSE] - xy[:, NECK], axis=1)
    seen = np.isfinite(shoulder_px) & np.isfinite(head_px)
    if seen.any() and np.mean(shoulder_px[seen] < cfg.sideways_ratio * head_px[seen]) > cfg.max_sideways:
        return "sideways", None
    if np.nanmedian(shoulder_px) < cfg.min_shoulder_px:
        return "shoulders_too_narrow", None
    centred = xy - xy[:, NECK : NECK + 1]
    if np.nanmax(np.nanstd(centred, axis=0)) < cfg.still_px:
        return "still_picture", None

    if np.mean(~valid.any(axis=1)) > cfg.max_empty:
        return "empty_frames", None
    filled = interpolate_missing(xy)
    poses = normalise(filled)
    wrists = poses[:, [R_WRIST, L_WRIST]]
    if wrists.std(axis=0).max() < cfg.min_arm_motion:
        return "static_arms", None
    # Jumps in the picture, not relative to the neck: a tracker that switches to another person
    # moves the whole skeleton at once.
    scale = np.median(np.linalg.norm(filled[:, R_SHOULDER] - filled[:, NECK], axis=1)
                      + np.linalg.norm(filled[:, L_SHOULDER] - filled[:, NECK], axis=1))
    if np.linalg.norm(np.diff(filled, axis=0), axis=-1).max(initial=0.0) > cfg.max_jump * scale:
        return "jumps", None
    return None, poses


def interpolate_missing(xy: np.ndarray) -> np.ndarray:
    """Fill NaN joints (T, J, 2) linearly in time from the nearest seen frames."""
    out = xy.copy()
    frames = np.arange(len(xy))
    for j in range(xy.shape[1]):
        for d in range(xy.shape[2]):
            seen = np.isfinite(xy[:, j, d])
            if seen.any() and not seen.all():
                out[:, j, d] = np.interp(frames, frames[seen], xy[seen, j, d])
    return out


def normalise(xy: np.ndarray) -> np.ndarray:
    """Pixels (T, 8, 2), y down -> body coordinates: neck at the origin, shoulder width 1, y up.

    The scale is the clip's median of |neck - right shoulder| + |neck - left shoulder| (the
    dataset's own measure), so depth changes within a shot survive normalisation.
    """
    centred = xy - xy[:, NECK : NECK + 1]
    width = np.linalg.norm(centred[:, R_SHOULDER], axis=1) + np.linalg.norm(centred[:, L_SHOULDER], axis=1)
    scale = float(np.median(width))
    if not scale > 0:
        raise ValueError("shoulder width is zero")
    return centred * np.array([1.0, -1.0]) / scale


def load_corpus(
    path: str | Path,
    fps: float = FPS,
    source_fps: float = 25.0,
    filters: FilterConfig = FilterConfig(),
    word_times: str = "frames",
    splits: tuple[str, ...] = SPLITS,
    progress: bool = False,
) -> Corpus:
    """Load, filter, normalise and resample a TED-format corpus (a folder or one pickle).

    `word_times` says how the pickle stores word start/end: "frames" (video frame numbers) or
    "seconds" (seconds into the video).
    """
    from tqdm import tqdm

    if word_times not in ("frames", "seconds"):
        raise UserError(f"word_times must be 'frames' or 'seconds', not {word_times!r}")
    if not source_fps > 0 or not fps > 0:
        raise UserError("frame rates must be positive")
    files = {s: p for s, p in corpus_files(path).items() if s in splits}
    clips: list[Clip] = []
    rejected = dict.fromkeys(FILTERS, 0)
    video_seconds: dict[str, float] = {}
    total = 0
    for split, file in files.items():
        videos = read_pickle(file)
        for video in tqdm(videos, desc=f"loading {split}", unit="video", disable=not progress):
            vid = str(video.get("vid", ""))
            for index, raw in enumerate(video["clips"]):
                where = f"{file}: video {vid} clip {index}"
                total += 1
                try:
                    start_frame = float(raw["start_frame_no"])
                    end_frame = float(raw.get("end_frame_no", start_frame + len(raw["skeletons"])))
                except (KeyError, TypeError, ValueError) as err:
                    raise UserError(f"{where}: clip lacks a numeric 'start_frame_no'") from err
                video_seconds[vid] = max(video_seconds.get(vid, 0.0), end_frame / source_fps)
                skel = skeleton_array(raw, where)
                reason, poses = reject_reason(skel, filters)
                if reason is not None:
                    rejected[reason] += 1
                    continue
                transcript = _clip_words(raw.get("words", []), start_frame, len(skel), source_fps, word_times, where)
                motion = Motion(poses, source_fps).resample(fps)
                clips.append(Clip(vid, index, split, transcript, motion, start_frame / source_fps))
    if total == 0:
        raise UserError(f"{path}: the corpus holds no clips")
    return Corpus(clips, fps, source_fps, total, rejected, video_seconds, [str(p) for p in files.values()])


def _clip_words(words, start_frame, n_frames, source_fps, word_times, where) -> Transcript:
    """Word timings in seconds from the clip's start, keeping words that fall inside it."""
    try:
        items = [(str(w[0]), float(w[1]), float(w[2])) for w in words]
    except (IndexError, TypeError, ValueError) as err:
        raise UserError(f"{where}: words must be [word, start, end] triples") from err
    offset = start_frame / source_fps
    to_s = (lambda f: f / source_fps - offset) if word_times == "frames" else (lambda s: s - offset)
    duration = n_frames / source_fps
    timed = [(t, to_s(a), to_s(b)) for t, a, b in items]
    return Transcript.from_timed([(t, a, b) for t, a, b in timed if b > 0 and a < duration and b >= a])
