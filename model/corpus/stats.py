"""The paper's Table I for any TED-format corpus, plus the training-sample count."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from model.corpus.ted import Corpus
from model.corpus.windows import WindowConfig, make_samples


@dataclass
class CorpusStats:
    videos: int
    average_video_minutes: float  # each video measured up to the end of its last shot
    shots_kept: int  # the paper's "shots of interest"
    shots_all: int
    kept_ratio: float
    kept_hours: float
    shots_per_video: float
    samples: int  # training windows in the train split
    samples_dropped_few_words: int
    rejected: dict[str, int]
    source_fps: float
    fps: float
    window: dict

    def to_dict(self) -> dict:
        return asdict(self)

    def table(self) -> str:
        """Table I as plain text."""
        rows = [
            ("Number of videos", f"{self.videos:,}"),
            ("Average length of videos", f"{self.average_video_minutes:.1f} min"),
            ("Shots of interest", f"{self.shots_kept:,} ({self.shots_per_video:.1f} per video on average)"),
            ("Ratio of shots of interest", f"{100 * self.kept_ratio:.1f}% ({self.shots_kept:,} / {self.shots_all:,})"),
            ("Total length of shots of interest", f"{self.kept_hours:.2f} h"),
            (f"Training samples (n={self.window['n_seed']}, m={self.window['n_target']}, stride {self.window['stride']})",
             f"{self.samples:,}"),
        ]
        width = max(len(r[0]) for r in rows)
        lines = ["TABLE I. STATISTICS OF THE CORPUS"] + [f"{a:<{width}}  {b}" for a, b in rows]
        rejected = ", ".join(f"{k} {v}" for k, v in self.rejected.items() if v) or "none"
        lines.append(f"Rejected shots by filter: {rejected}")
        return "\n".join(lines)


def corpus_stats(corpus: Corpus, window: WindowConfig = WindowConfig()) -> CorpusStats:
    kept = len(corpus.clips)
    videos = len(corpus.video_seconds)
    kept_seconds = sum(c.motion.duration for c in corpus.clips)
    samples = make_samples(corpus.split("train"), window)
    return CorpusStats(
        videos=videos,
        average_video_minutes=sum(corpus.video_seconds.values()) / max(videos, 1) / 60,
        shots_kept=kept,
        shots_all=corpus.total_clips,
        kept_ratio=kept / corpus.total_clips,
        kept_hours=kept_seconds / 3600,
        shots_per_video=kept / max(videos, 1),
        samples=len(samples),
        samples_dropped_few_words=samples.dropped_few_words,
        rejected=dict(corpus.rejected),
        source_fps=corpus.source_fps,
        fps=corpus.fps,
        window=asdict(window),
    )


def word_vector_coverage(corpus: Corpus, vectors_path=None):
    """How many of the corpus's word tokens the word vectors know (`model.wordvec.Coverage`);
    the packaged GloVe 6B 50d unless `vectors_path` names a GloVe text file."""
    from model.wordvec import load_word_vectors

    tokens = [t for clip in corpus.clips for t in clip.transcript.tokens()]
    return load_word_vectors(vectors_path, vocabulary=set(tokens)).coverage(tokens)
