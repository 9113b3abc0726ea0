"""Ground truth: the human poses of a test-set clip, time-stretched to the speech duration (the
paper adjusted playback speed to the synthesised audio)."""

from __future__ import annotations

import warnings

from baselines.registry import Method
from core.errors import UserError, UserNotice
from core.types import Motion, Transcript
from model.corpus.ted import sentence_id


MAX_STRETCH = 1.5  # beyond this speed-up or slow-down, generate warns


class GroundTruth(Method):
    name = "ground_truth"
    label, colour = "GT", "#999999"  # the paper's label; Okabe-Ito
    needs = ("corpus", "sentence")

    def __init__(self, corpus, sentence: str | None = None):
        self.clips = {sentence_id(c): c for c in corpus.split("test")}
        if not self.clips:
            raise UserError("the corpus has no test clips; ground truth comes from the test split")
        if sentence is not None and sentence not in self.clips:
            shown = ", ".join(list(self.clips)[:5])
            raise UserError(f"no test sentence {sentence!r}; valid ids look like: {shown} "
                            f"({len(self.clips)} in all; list them with `gesture-study corpus sentences`)")
        self.sentence = sentence

    def clip_for(self, transcript: Transcript):
        """The clip of the chosen sentence, or the test clip whose words are `transcript`'s."""
        if self.sentence is not None:
            return self.clips[self.sentence]
        tokens = transcript.tokens()
        for clip in self.clips.values():
            if clip.transcript.tokens() == tokens:
                return clip
        raise UserError("ground truth needs a test sentence: give its id as {param} (`gesture-study corpus "
                        "sentences` lists them), or the exact words of a test clip", param="sentence")

    def generate(self, transcript: Transcript, duration: float, rng=None) -> Motion:
        """The clip played faster or slower to last `duration`; beyond 1.5x either way (`MAX_STRETCH`)
        a `UserNotice` says so: people move at that speed only in the study's stimulus."""
        clip = self.clip_for(transcript)
        speed = clip.motion.duration / duration
        if not 1 / MAX_STRETCH <= speed <= MAX_STRETCH:
            how = f"{speed:.1f}x faster" if speed > 1 else f"{1 / speed:.1f}x slower"
            warnings.warn(UserNotice(f"ground truth {sentence_id(clip)} ({clip.motion.duration:.1f} s) is played {how} "
                                     f"to last {duration:.1f} s; its own words keep it near its speed"), stacklevel=2)
        motion = clip.motion.time_stretch(duration)
        motion.meta.update(method=self.name, sentence=sentence_id(clip))
        return motion
