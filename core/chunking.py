"""The model's frame rate and Algorithm 1's chunking, shared by the network and the methods that
follow its chunks (nearest neighbour) or its timing rule (manual).

The paper works at 12 fps and cuts a text into chunks, one inference each: chunk k covers output
frames [k m, k m + n + m) and gets the words spoken in that time. Without word timings the words
are spread evenly over the speech, which gives the paper's s = S (m + n) frame_duration /
speech_duration words per chunk.
"""

from __future__ import annotations

import math

from core.errors import UserError
from core.types import Transcript, Word

FPS = 12.0  # the model's frame rate (the paper's Algorithm 1); videos interpolate to 24 or 30
WORDS_PER_SECOND = 2.5  # assumed speaking rate when neither timings nor a duration are known


def plan_chunks(transcript: Transcript | str, duration: float | None, n: int = 10, m: int = 20):
    """Algorithm 1's chunks: (transcript, output frames, the word positions of each chunk).

    Chunk k covers frames [k m, k m + n + m) at 12 fps and gets the words spoken in that time
    (evenly spread over the duration when the transcript has no timings).

    >>> _, frames, chunks = plan_chunks("we can hold the whole world", 3.0)
    >>> frames, chunks
    (36, [[0, 1, 2, 3, 4], [3, 4, 5]])
    """
    if isinstance(transcript, str):
        transcript = Transcript.from_text(transcript)
    if len(transcript) == 0:
        raise UserError("nothing to gesture to: the text has no words")
    if duration is None:
        duration = transcript.duration if transcript.timed else len(transcript) / WORDS_PER_SECOND
    if not duration > 0:
        raise UserError(f"the duration must be positive, got {duration}")
    n_frames = max(1, round(duration * FPS))
    n_chunks = max(1, math.ceil((n_frames - n) / m))
    timed = transcript if transcript.timed else spread_words(transcript, duration)
    chunks = [[i for i, w in enumerate(timed.words) if w.end > k * m / FPS and w.start < (k * m + n + m) / FPS]
              for k in range(n_chunks)]
    return transcript, n_frames, chunks


def spread_words(transcript: Transcript, duration: float) -> Transcript:
    """Untimed words spread evenly over the duration (Algorithm 1's words-per-chunk rule)."""
    step = duration / len(transcript)
    return Transcript(tuple(Word(w.text, i * step, (i + 1) * step) for i, w in enumerate(transcript.words)))
