"""The synthetic corpus's gestures: a lexicon of gesture kinds, a scheduler that times them to
words, and 3D arm poses by two-link inverse kinematics.

Each gesture has preparation, stroke, hold and retraction (McNeill's phases). The stroke starts
slightly before or on its word. Wrist targets are given in "outward" coordinates of one hand:
x away from the body's midline, y up, z toward the camera, in shoulder widths from the neck.
Everything per frame is vectorised; only the per-word scheduling is a Python loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.skeleton import L_ELBOW, L_SHOULDER, L_WRIST, NECK, NOSE, R_ELBOW, R_SHOULDER, R_WRIST
from core.types import Word

GESTURE_KINDS = ("rest", "self", "other", "wide", "raise", "negate", "hold", "beat")
PHASES = ("none", "preparation", "stroke", "hold", "retraction")

REST = np.array([0.6, -1.38, 0.2])  # arms hanging nearly straight
NEUTRAL = np.array([0.45, -0.75, 0.3])  # amplitude scales targets about this point

# kind: (hands, stroke start, stroke end); hands = "dominant" or "both".
STROKES = {
    "self": ("dominant", (0.25, -0.55, 0.45), (0.08, -0.35, 0.25)),  # hand toward the chest
    "other": ("dominant", (0.35, -0.45, 0.5), (0.3, -0.15, 1.15)),  # pointing forward
    "wide": ("both", (0.3, -0.5, 0.55), (1.25, -0.25, 0.45)),  # arms opening wide
    "raise": ("both", (0.45, -0.6, 0.5), (0.55, 0.45, 0.55)),  # raising
    "negate": ("dominant", (-0.1, -0.45, 0.6), (1.05, -0.5, 0.55)),  # horizontal sweep
    "hold": ("both", (0.35, -0.75, 0.45), (0.22, -0.55, 0.7)),  # cupped hands forward
    "beat": ("dominant", (0.4, -0.45, 0.5), (0.4, -0.62, 0.5)),  # small downward flick
}


@dataclass(frozen=True)
class Speaker:
    """A virtual speaker: body proportions and gesture style."""

    name: str
    shoulder_width_m: float
    upper_arm: float  # in shoulder widths
    forearm: float
    neck_to_nose: float
    amplitude: float  # gesture size about NEUTRAL
    tempo: float  # > 1: slower speech and gestures
    handedness: str  # "right" or "left"
    lexical_rate: float  # chance that a lexicon word gets its gesture
    beat_rate: float  # chance that another content word gets a beat
    sway: float  # idle sway amplitude
    # Peak wrist speed of a move, in shoulder widths per second (None: as scheduled; the
    # synthetic corpus's shots open a second into the talk, where every gesture has had time).
    max_wrist_speed: float | None = None

    @classmethod
    def random(cls, name: str, rng: np.random.Generator) -> "Speaker":
        return cls(
            name=name,
            shoulder_width_m=rng.uniform(0.33, 0.41),
            upper_arm=rng.uniform(0.74, 0.86),
            forearm=rng.uniform(0.62, 0.72),
            neck_to_nose=rng.uniform(0.42, 0.55),
            amplitude=rng.uniform(0.75, 1.25),
            tempo=rng.uniform(0.85, 1.15),
            handedness="left" if rng.random() < 0.25 else "right",
            lexical_rate=rng.uniform(0.8, 0.95),
            beat_rate=rng.uniform(0.25, 0.55),
            sway=rng.uniform(0.01, 0.03),
        )


@dataclass
class GestureEvent:
    kind: str
    hands: tuple[str, ...]  # subset of ("right", "left")
    prep_start: float
    stroke_start: float
    stroke_end: float
    hold_end: float
    retract_end: float | None = None  # None: goes straight into the next gesture
    start_pos: dict = field(default_factory=dict)  # hand -> outward xyz
    end_pos: dict = field(default_factory=dict)


def schedule(
    words: list[Word],
    speaker: Speaker,
    gestures: dict[str, str],
    content_words: frozenset[str],
    rng: np.random.Generator,
    strokes: dict | None = None,
) -> list[GestureEvent]:
    """Gesture events for timed words, never overlapping.

    Lexical gestures come first: each on its word, cutting the previous one's hold short when
    they crowd each other. Beats then fill the gaps on other content words. A hand retracts to
    rest only when the next gesture is far off; otherwise it goes straight into it.
    """
    tempo = speaker.tempo
    lexical: list[GestureEvent] = []
    for word in words:
        kind = gestures.get(word.text.lower())
        if kind is None or rng.random() >= speaker.lexical_rate:
            continue
        event = _timed_event(kind, word, speaker, rng, strokes)
        if lexical and event.prep_start < lexical[-1].hold_end + 0.02:
            # Crowded: shorten the previous hold and this preparation (co-articulation), but
            # never below a preparation the arm can make at a human speed.
            previous = lexical[-1]
            event.prep_start = max(event.prep_start, previous.stroke_end + 0.07)
            if event.stroke_start - event.prep_start < 0.3 * tempo:
                continue
            previous.hold_end = event.prep_start - 0.02
        lexical.append(event)

    events = list(lexical)
    for word in words:
        token = word.text.lower()
        if token in gestures or token not in content_words or rng.random() >= speaker.beat_rate:
            continue
        beat = _timed_event("beat", word, speaker, rng, strokes)
        if all(beat.hold_end + 0.05 < e.prep_start or beat.prep_start > e.hold_end + 0.05 for e in events):
            events.append(beat)
    events.sort(key=lambda e: e.prep_start)

    retract = 0.5 * tempo
    for event, following in zip(events, events[1:] + [None]):
        if following is None or following.prep_start - event.hold_end > retract + 0.1:
            event.retract_end = event.hold_end + retract
    return events


def _timed_event(kind: str, word: Word, speaker: Speaker, rng: np.random.Generator, strokes: dict | None = None) -> GestureEvent:
    """One gesture timed to its word: the stroke starts up to 0.15 s before the word."""
    tempo, beat = speaker.tempo, kind == "beat"
    hands_rule, start, end = (strokes or STROKES)[kind]
    # Longer strokes take longer, so that peak hand speed stays human (about 2 m/s).
    distance = speaker.amplitude * np.linalg.norm(np.subtract(end, start))
    stroke_start = word.start - rng.uniform(0.0, 0.15) * tempo
    stroke_end = stroke_start + (0.2 if beat else (0.15 + 0.22 * distance) * rng.uniform(0.9, 1.15)) * tempo
    prep_start = stroke_start - (0.25 if beat else 0.45) * tempo
    hold_end = stroke_end + (0.05 if beat else rng.uniform(0.15, 0.45)) * tempo
    hands = (speaker.handedness,) if hands_rule == "dominant" else ("right", "left")
    event = GestureEvent(kind, hands, prep_start, stroke_start, stroke_end, hold_end)
    jitter = rng.normal(0.0, 0.05, 3)  # no two instances identical
    for hand in hands:
        event.start_pos[hand] = NEUTRAL + speaker.amplitude * (np.array(start) - NEUTRAL) + jitter
        event.end_pos[hand] = NEUTRAL + speaker.amplitude * (np.array(end) - NEUTRAL) + jitter
    return event


MIN_JERK_PEAK = 1.875  # a minimum-jerk move over distance d in time T peaks at 1.875 d / T


def wrist_keyframes(events: list[GestureEvent], hand: str, speaker: Speaker) -> tuple[np.ndarray, np.ndarray]:
    """Keyframe times and outward wrist positions of one hand, starting at rest.

    With `speaker.max_wrist_speed`, every move gets the time its distance needs: a preparation
    starts earlier, into the time the hand waits or holds before it; where there is no such time
    (a gesture on the first word, from rest) it goes only part of the way, so that the stroke
    still starts on its word, from nearer, and takes the longer time its longer path needs.
    """
    times, positions, waits = [0.0], [REST], set()  # waits: keyframes that end a wait or a hold

    def need(a, b) -> float:
        return MIN_JERK_PEAK * float(np.linalg.norm(np.subtract(a, b))) / speaker.max_wrist_speed

    def add(t: float, pos: np.ndarray, wait: bool = False, preparation: bool = False) -> None:
        t = max(t, times[-1] + 1e-3)  # keep times strictly increasing
        if speaker.max_wrist_speed:
            move = need(pos, positions[-1])
            if t - times[-1] < move and len(times) - 1 in waits:  # start the move earlier: a shorter wait
                times[-1] = max(times[-2] + need(positions[-1], positions[-2]) + 1e-3, t - move)
            if t - times[-1] < move and preparation:  # no more time: prepare part of the way
                pos = positions[-1] + (t - times[-1]) / move * (np.asarray(pos) - positions[-1])
                move = need(pos, positions[-1])
            t = max(t, times[-1] + move)
        times.append(t)
        positions.append(np.asarray(pos, dtype=float))
        if wait:
            waits.add(len(times) - 1)

    retract = 0.5 * speaker.tempo
    for event in events:
        if hand in event.hands:
            add(event.prep_start, positions[-1], wait=True)
            add(event.stroke_start, event.start_pos[hand], preparation=True)
            add(event.stroke_end, event.end_pos[hand])
            add(event.hold_end, event.end_pos[hand] + np.array([0.0, -0.03, 0.0]), wait=True)
            if event.retract_end is not None:
                add(event.retract_end, REST)
        elif not np.array_equal(positions[-1], REST):
            # A one-handed gesture follows a two-handed one: the idle hand goes down.
            add(event.prep_start, positions[-1], wait=True)
            add(event.prep_start + retract, REST)
    return np.array(times), np.array(positions)


def minimum_jerk_path(times: np.ndarray, positions: np.ndarray, frame_times: np.ndarray) -> np.ndarray:
    """Positions at `frame_times`, moving between keyframes along minimum-jerk profiles."""
    if len(times) == 1:
        return np.repeat(positions[:1], len(frame_times), axis=0)
    i = np.clip(np.searchsorted(times, frame_times, side="right") - 1, 0, len(times) - 2)
    u = np.clip((frame_times - times[i]) / (times[i + 1] - times[i]), 0.0, 1.0)
    s = (10 * u**3 - 15 * u**4 + 6 * u**5)[:, None]
    return positions[i] + s * (positions[i + 1] - positions[i])


def elbow_by_ik(shoulder: np.ndarray, wrist: np.ndarray, upper: float, fore: float, pole: np.ndarray):
    """Two-link inverse kinematics: (elbow, reachable wrist) for wrist targets (T, 3).

    The elbow lies on the circle of solutions, on the side of `pole` ((3,) or (T, 3)).
    """
    reach = wrist - shoulder
    dist = np.linalg.norm(reach, axis=1, keepdims=True)
    # A wrist closer than 0.4 shoulder widths to its shoulder needs a contorted arm: keep it out.
    dist_ok = np.clip(dist, max(abs(upper - fore) + 1e-3, 0.4), upper + fore - 1e-3)
    axis = reach / np.maximum(dist, 1e-9)
    wrist = shoulder + axis * dist_ok
    along = (upper**2 - fore**2 + dist_ok**2) / (2 * dist_ok)
    across = np.sqrt(np.maximum(upper**2 - along**2, 0.0))
    pole = np.broadcast_to(pole, axis.shape)
    normal = pole - np.sum(pole * axis, axis=1, keepdims=True) * axis
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9)
    return shoulder + along * axis + across * normal, wrist


def sway(frame_times: np.ndarray, amplitude: float, rng: np.random.Generator, dims: int = 3) -> np.ndarray:
    """Smooth idle movement: a sum of slow sinusoids with random phases, shape (T, dims)."""
    freqs = rng.uniform(0.1, 0.6, (3, dims))
    phases = rng.uniform(0, 2 * np.pi, (3, dims))
    waves = np.sin(2 * np.pi * freqs[None] * frame_times[:, None, None] + phases[None])
    return amplitude * waves.sum(axis=1) / 3


def body_poses(
    events: list[GestureEvent], speaker: Speaker, n_frames: int, fps: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3D poses (T, 8, 3) in body coordinates, plus per-frame gesture-kind and phase labels."""
    t = np.arange(n_frames) / fps
    poses = np.zeros((n_frames, 8, 3))
    # The speaker faces the camera: their right shoulder is on the image's left (x < 0).
    sides = {"right": (-1.0, R_SHOULDER, R_ELBOW, R_WRIST), "left": (1.0, L_SHOULDER, L_ELBOW, L_WRIST)}
    for hand, (sign, i_sh, i_el, i_wr) in sides.items():
        flip = np.array([sign, 1.0, 1.0])
        times, outward = wrist_keyframes(events, hand, speaker)
        wrist = minimum_jerk_path(times, outward, t) * flip + sway(t, speaker.sway, rng)
        # Shoulders sway and follow the hand a little (they lift when it rises, come forward
        # when it reaches).
        base = np.array([0.5 * sign, 0.0, 0.0])
        shoulder = base + sway(t, 0.015, rng) + 0.06 * (wrist - base - np.array([0.0, -1.0, 0.0]))
        # Elbows point out (a little down and back); this pole is far from every arm direction the
        # gestures use, so the elbow never flips between frames.
        pole = (np.array([1.0, -0.4, -0.3]) + sway(t, 0.25, rng)) * flip
        elbow, wrist = elbow_by_ik(shoulder, wrist, speaker.upper_arm, speaker.forearm, pole)
        poses[:, i_sh], poses[:, i_el], poses[:, i_wr] = shoulder, elbow, wrist
    # Head: idle sway plus a small nod on each stroke.
    nod = np.zeros(n_frames)
    for event in events:
        nod += np.exp(-0.5 * ((t - event.stroke_end) / 0.12) ** 2)
    poses[:, NOSE] = np.array([0.0, speaker.neck_to_nose, 0.12]) + sway(t, 0.02, rng)
    poses[:, NOSE, 1] -= 0.04 * np.minimum(nod, 1.0)
    poses[:, NECK] = 0.0
    # Whole upper body: slow yaw and roll about the neck.
    yaw, roll = (sway(t, 0.06, rng, dims=2) * np.array([1.0, 0.5])).T
    poses = _rotate(poses, yaw, roll)

    kinds = np.zeros(n_frames, dtype=np.int8)
    phases = np.zeros(n_frames, dtype=np.int8)
    for event in events:
        kind = GESTURE_KINDS.index(event.kind) if event.kind in GESTURE_KINDS else -1  # -1: not a corpus kind
        bounds = [event.prep_start, event.stroke_start, event.stroke_end, event.hold_end,
                  event.retract_end if event.retract_end is not None else event.hold_end]
        frames = np.clip(np.round(np.array(bounds) * fps).astype(int), 0, n_frames)
        kinds[frames[0] : frames[3]] = kind
        for phase, (a, b) in enumerate(zip(frames[:-1], frames[1:]), start=1):
            phases[a:b] = phase
    return poses.astype(np.float32), kinds, phases


def _rotate(poses: np.ndarray, yaw: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Rotate (T, J, 3) poses per frame: yaw about the vertical axis, then roll about depth."""
    cy, sy, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(roll), np.sin(roll)
    x, y, z = poses[..., 0], poses[..., 1], poses[..., 2]
    x1 = cy[:, None] * x + sy[:, None] * z
    z1 = -sy[:, None] * x + cy[:, None] * z
    x2 = cr[:, None] * x1 - sr[:, None] * y
    y2 = sr[:, None] * x1 + cr[:, None] * y
    return np.stack([x2, y2, z1], axis=-1)


def rotate_yaw(poses: np.ndarray, yaw: float) -> np.ndarray:
    """The same poses turned by a fixed yaw (radians) about the vertical axis."""
    yaws = np.full(len(poses), float(yaw))
    return _rotate(poses, yaws, np.zeros_like(yaws))
