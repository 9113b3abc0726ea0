"""One stimulus path: a sentence spoken and gestured by a method, and the methods side by side.

`gesture-study generate`, `gesture-study compare` and the demo all come here, and so will the
study's stimulus builder: which speech is made, which duration wins and which methods need a
corpus are decided in this module only.

- The speech comes first (eSpeak NG by default): its duration and word timings drive every
  method, so gestures meet their words and every method gets the same length.
- A sentence with its own recording (`study.sentences`: `audio`, a GENEA segment) speaks with it,
  untouched, and its word timings (given, or aligned to it: `render.recorded`); no engine is used.
- A duration given by hand (`duration=`) replaces the speech's for the motion; the words are
  then spread evenly over it (Algorithm 1's rule), as there is no audio to time them.
- The corpus is loaded only for the methods that draw on it (those whose class `needs` it,
  `baselines.registry`): the default synthetic corpus unless a folder is named.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines import GENERATIVE_METHODS, METHODS, get_method, sentence_rng
from baselines.registry import needs
from model.corpus.source import CorpusSource
from core.errors import UserError
from core.types import Motion, Speech, Transcript
from study.definitions import FRAME_SIZE, PACES, RENDERERS


@dataclass
class Stimulus:
    """One method's motion for one sentence, with the speech it was timed to (None when the
    duration was given by hand and no audio was asked for)."""

    text: str
    method: str
    motion: Motion
    speech: Speech | None


class MethodCache:
    """The registry's methods and the study's own systems, built once each (once per sentence for
    those that need it), with the corpus loaded on first need (a stimulus set of many sentences
    builds each method once). `sentences`: the study's (`study.sentences.Sentence`), whose
    recordings and GENEA spans the stimuli use."""

    def __init__(self, corpus=None, source: CorpusSource = CorpusSource(), checkpoint: str | Path | None = None,
                 sentence: str | None = None, systems=(), sentences=()):
        self._corpus, self.source, self.checkpoint, self.sentence = corpus, source, checkpoint, sentence
        self.systems = {s.name: s for s in systems}
        self.sentences = {s.id: s for s in sentences}
        self._built, self._hashes, self._speech = {}, {}, {}  # methods, files' sha256, recordings: made once
        self._clips, self._pace = None, None  # the test clips by sentence id, the speakers' pace: found once

    @property
    def corpus(self):
        if self._corpus is None:
            self._corpus = self.source.load()
        return self._corpus

    def pace(self) -> float:
        """The corpus's speakers' words per second (`corpus_pace`), found once."""
        if self._pace is None:
            self._pace = corpus_pace(self.corpus)
        return self._pace

    def clip(self, sentence: str | None):
        """The test clip of sentence id `sentence` ("vid:clip"), or None (no id, or not one of them)."""
        if sentence is None:
            return None
        if self._clips is None:
            from model.corpus.ted import sentence_id

            self._clips = {sentence_id(c): c for c in self.corpus.split("test")}
        return self._clips.get(sentence)

    def __getitem__(self, name: str):
        return self.get(name)

    def get(self, name: str, sentence: str | None = None):
        """The method `name`, built once (once per sentence for a method that needs the sentence,
        such as ground truth): for sentence `sentence` (default: the one given). A GENEA segment's
        ground truth is its take's own motion over the segment's span."""
        from baselines.systems import system_method

        sentence = sentence if sentence is not None else self.sentence
        system = self._system(name, sentence)
        if system is not None:
            key = (name, sentence)
            if key not in self._built:
                own = self.sentences.get(sentence)
                self._built[key] = system_method(system, sentence, own.span if own else None)
            return self._built[key]
        wants = needs(name)
        key = (name, sentence if "sentence" in wants else None)
        if key not in self._built:
            corpus = self.corpus if "corpus" in wants else None
            self._built[key] = get_method(name, corpus=corpus, checkpoint=self.checkpoint, sentence=key[1])
        return self._built[key]

    def _system(self, name: str, sentence: str | None):
        """The `baselines.systems.System` that plays `name` for `sentence`: a lab's [[systems]]
        entry, or a GENEA segment's ground truth (its take's BVH); None for a registry method."""
        if name in self.systems:
            return self.systems[name]
        own = self.sentences.get(sentence)
        if name == "ground_truth" and own is not None and own.truth:
            from baselines.ground_truth import GroundTruth
            from baselines.systems import System

            return System("ground_truth", GroundTruth.label, GroundTruth.colour, own.truth)
        return None

    def speech(self, sentence: str | None, text: str):
        """The recording of study sentence `sentence` as a `Speech` (read once: every method of the
        sentence speaks with it), or None when it has none."""
        own = self.sentences.get(sentence)
        if own is None or not own.audio:
            return None
        if sentence not in self._speech:
            from render.recorded import recorded_speech

            self._speech[sentence] = recorded_speech(own.audio, text, own.words or None,
                                                     (own.start, own.end) if own.take else None)
        return self._speech[sentence]

    def inputs(self, name: str, sentence: str | None) -> dict:
        """The files a stimulus of `name` for `sentence` is made from, beyond the study file, by role
        (audio, words, motion, function) -> sha256: its recording and word timings, a system's motion
        file or function module, so a changed file remakes its video (each file hashed once)."""
        own = self.sentences.get(sentence)
        files = {role: self._hash(path) for role, path in (("audio", own.audio), ("words", own.words)) if path} \
            if own else {}
        if self._system(name, sentence) is not None:
            method = self.get(name, sentence)
            files.update({role: self._hash(path) for role, path in method.inputs().items()})
        return files

    def _hash(self, path: str) -> str:
        from core.cache import sha256

        if path not in self._hashes:
            self._hashes[path] = sha256(Path(path)) if Path(path).is_file() else ""
        return self._hashes[path]


def make_stimulus(text: str, method: str, methods: MethodCache | None = None, seed: int = 0, tts: str = "espeak",
                  duration: float | None = None, with_speech: bool = True, voice: str = "en-us",
                  sentence: str | None = None, pace: str = "engine") -> Stimulus:
    """`method`'s motion for `text`, timed to its synthesised speech (or to `duration`); ground
    truth from test sentence `sentence` (default: the one `methods` was given).

    `pace`: "engine" speaks at the engine's own pace; "corpus" as the corpus's speakers do: a test
    sentence (`sentence`) lasts as long as its speaker took (so its ground truth plays at its own
    speed), other text at the corpus's mean words per second (`corpus_pace`).
    `with_speech=False` with a `duration` makes no audio at all (a motion file only)."""
    from render.speech import synthesize, synthesize_for

    transcript = Transcript.from_text(text)
    if len(transcript) == 0:
        raise UserError("nothing to gesture to: the text has no words")
    if pace not in PACES:
        raise UserError(f"pace = {pace!r}; choose one of: {', '.join(PACES)}")
    methods = methods or MethodCache()
    generator = methods.get(method, sentence)
    speech = methods.speech(sentence, text) if duration is None else None  # the sentence's own recording
    if speech is None and (with_speech or duration is None):
        if pace == "corpus":
            clip = methods.clip(sentence or methods.sentence)
            target = clip.motion.duration if clip is not None else len(transcript) / methods.pace()
            speech = synthesize_for(text, target, engine=tts, voice=voice)
        else:
            speech = synthesize(text, engine=tts, voice=voice)
    if duration is None:
        transcript, duration = speech.transcript, speech.duration
    motion = generator.generate(transcript, duration, sentence_rng(seed, text))
    return Stimulus(text, method, motion, speech)


def make_mismatched(text: str, method: str, other_text: str, methods: MethodCache | None = None, seed: int = 0,
                    tts: str = "espeak", voice: str = "en-us", sentence: str | None = None, other: str | None = None,
                    pace: str = "engine") -> tuple[Stimulus, float]:
    """`text`'s speech with the motion `method` made for `other_text` (test sentence `other`): a
    mismatched stimulus of the appropriateness design. The motion is cut to the speech's length,
    or, when it is shorter, its last pose held to the end; returns the stimulus and the seconds held."""
    methods = methods or MethodCache()
    own = make_stimulus(text, method, methods, seed, tts, voice=voice, sentence=sentence, pace=pace)
    theirs = make_stimulus(other_text, method, methods, seed, tts, voice=voice, sentence=other, pace=pace).motion
    frames = max(1, round(own.speech.duration * theirs.fps))
    poses = theirs.poses[:frames]
    held = frames - len(poses)
    if held:
        poses = np.concatenate([poses, np.repeat(poses[-1:], held, axis=0)])
    motion = Motion(poses, theirs.fps, {**theirs.meta, "motion_of": other_text})
    return Stimulus(text, method, motion, own.speech), held / theirs.fps


def corpus_pace(corpus) -> float:
    """The corpus's speakers' words per second over its training clips (their words over their
    length: the corpus's own rate, not a number from elsewhere)."""
    clips = corpus.split("train") or corpus.clips
    words = sum(len(c.transcript) for c in clips)
    seconds = sum(c.motion.duration for c in clips)
    if not words or not seconds > 0:
        raise UserError("the corpus has no words or no length to take the speakers' pace from; "
                        "set [stimuli] pace = \"engine\"")
    return words / seconds


@dataclass(frozen=True)
class EncodeJob:
    """One stimulus video to encode, in this process, a worker process or a cluster's worker (so
    it is plain data: picklable, its speech a file the cluster ships): `write_stimulus_video`'s
    arguments."""

    stimulus: Stimulus
    path: str  # the video's final name
    renderer: str = "stick"
    retarget: str = "ik"
    size: tuple[int, int] = FRAME_SIZE

    def encode(self):
        """The video, written (`write_stimulus_video`)."""
        return write_stimulus_video(self.stimulus, self.path, self.renderer, self.retarget, self.size)


def write_stimulus_video(stimulus: Stimulus, path: str | Path, renderer: str = "stick", retarget: str = "ik",
                         size: tuple[int, int] = FRAME_SIZE):
    """The stimulus as an mp4 with its speech, `size` (width, height) pixels: the stick figure
    (returns the path), or the simulated NAO (returns `robot_sim.video.RobotVideo`, with the
    tracking error and how faithfully it plays the motion); `retarget`: how the NAO's angles are
    found (`robot_sim.nao.retarget`)."""
    if renderer == "nao":
        from robot_sim.video import write_robot_video

        return write_robot_video(stimulus.motion, stimulus.speech, path, size=tuple(size), how=retarget)
    if renderer != "stick":
        raise UserError(f"unknown renderer {renderer!r}; choose one of: {', '.join(RENDERERS)}")
    from render.stick import StickStyle
    from render.video import write_video

    return write_video(stimulus.motion, stimulus.speech, path, style=StickStyle(size=tuple(size)))


def comparison_methods(sentence: str | None) -> tuple[str, ...]:
    """The methods a comparison shows: all five when a test sentence is named, else all but ground truth."""
    return METHODS if sentence is not None else GENERATIVE_METHODS


def make_comparison(text: str, path: str | Path, methods: MethodCache | None = None, seed: int = 0,
                    tts: str = "espeak", voice: str = "en-us") -> tuple[Path, list[str]]:
    """Every method side by side over one audio track; ground truth too when `methods` names a
    test sentence. Returns the video's path and the methods shown."""
    from render.speech import synthesize
    from render.video import write_comparison

    methods = methods or MethodCache()
    speech = synthesize(text, engine=tts, voice=voice)
    names = list(comparison_methods(methods.sentence))
    motions = {name: methods[name].generate(speech.transcript, speech.duration, sentence_rng(seed, text))
               for name in names}
    return write_comparison(motions, speech, path), names
