"""Where a corpus is and how to read it, one specification for every command that loads one.

The TED pickles store neither the videos' frame rate nor the unit of the word times, so a real
corpus whose videos are not 25 fps, or whose times are seconds, needs both said; `train`,
`evaluate`, `generate`, `compare`, `figure pca` and `corpus stats` all take them the same way
(`--corpus`, `--source-fps`, `--word-times`) through this record.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class CorpusSource:
    """A corpus folder or pickle (None: the default synthetic corpus, made on first use and
    cached), the frame rate of its videos and how its pickles store word times."""

    path: Path | None = None
    source_fps: float = 25.0
    word_times: str = "frames"  # "frames" (video frame numbers) or "seconds"

    @classmethod
    def of(cls, corpus) -> "CorpusSource":
        """A CorpusSource as it is, or one for a path (None: the default corpus)."""
        return corpus if isinstance(corpus, CorpusSource) else cls(None if corpus is None else Path(corpus))

    def location(self, progress: bool = True) -> Path:
        """The folder or pickle, making the default synthetic corpus when it is not cached yet."""
        if self.path is not None:
            return Path(self.path)
        from model.synthetic.corpus import default_corpus

        return default_corpus(progress=progress)

    def load(self, progress: bool = True, splits: tuple[str, ...] = ("train", "val", "test")):
        """The loaded, filtered and resampled corpus (`model.corpus.ted.load_corpus`)."""
        from model.corpus.ted import load_corpus

        return load_corpus(self.location(progress), source_fps=self.source_fps, word_times=self.word_times,
                           progress=progress, splits=splits)
