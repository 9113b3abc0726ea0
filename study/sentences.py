"""A study's sentences, from whichever source the study file's [sentences] names (exactly one):

- `draw = N` or `ids = [...]`: test sentences of the corpus (ground truth exists for them);
- `texts = [...]`: any text (ids "text1", "text2", ...);
- `recordings = "speech/*.wav"`: a lab's recordings, one sentence each, its id the file's stem, its
  words from the timing file beside it (`NAME.tsv`, `NAME.TextGrid` or `NAME.json`) or the
  `words` pattern, else its transcript `NAME.txt`, aligned to the recording;
- `genea = "genea/val"` with `segments = ["TAKE@START-END", ...]`: segments of GENEA's long takes
  (`wav/TAKE.wav`, `tsv/TAKE.tsv`, `bvh/TAKE.bvh`): the speech is the recording's span, the words
  those inside it, the ground truth the take's own motion over the same span.

With draw, ids or texts, `audio = "speech/{sentence}.wav"` (and `words`) gives each sentence a
recording instead of synthesised speech; `{sentence}` is its id as a part of a file name
(`core.paths.file_part`: "talk_03:2" is "talk_03-2").
"""

from __future__ import annotations

import glob
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import UserError
from core.paths import file_part

SEGMENT = re.compile(r"^(?P<take>.+)@(?P<start>\d+(?:\.\d+)?)-(?P<end>\d+(?:\.\d+)?)$")
TIMING_SUFFIXES = (".tsv", ".TextGrid", ".textgrid", ".json")


@dataclass(frozen=True)
class Sentence:
    id: str  # a test sentence's "vid:clip", "text1", ..., a recording's stem, a segment's "TAKE@START-END"
    text: str
    test_clip: bool  # ground truth exists for it in the corpus
    audio: str = ""  # its recording ("": synthesised speech)
    words: str = ""  # the recording's word timings ("": its text is aligned to it)
    take: str = ""  # a GENEA segment's take, and its span in seconds
    start: float = 0.0
    end: float = 0.0
    truth: str = ""  # a GENEA segment's ground truth: the take's BVH

    @property
    def span(self):
        """The segment's `baselines.systems.Span`, or None for a whole sentence."""
        from baselines.systems import Span

        return Span(self.take, self.start, self.end) if self.take else None


def study_sentences(study, corpus=None) -> list[Sentence]:
    """The study's sentences (see the module's docstring)."""
    if study.genea:
        return genea_segments(study)
    if study.recordings:
        return recorded_sentences(study)
    if study.texts:
        found = [Sentence(f"text{i + 1}", text, False) for i, text in enumerate(study.texts)]
    else:
        found = test_sentences(study, corpus)
    if not study.audio:
        return found
    return [_with_recording(s, study) for s in found]


def test_sentences(study, corpus) -> list[Sentence]:
    """Test sentences of the corpus: drawn at random (seeded) or named by id."""
    from model.corpus.ted import sentence_id

    clips = {sentence_id(c): c for c in corpus.split("test")}
    if study.draw:
        if study.draw > len(clips):
            raise UserError(f"{study.path}: draw = {study.draw}, but the corpus has only {len(clips)} test sentences")
        ids = sorted(clips)
        chosen = np.random.default_rng([study.seed, 0x5E7]).choice(len(ids), study.draw, replace=False)
        names = [ids[i] for i in sorted(chosen)]
    else:
        missing = [i for i in study.sentence_ids if i not in clips]
        if missing:
            raise UserError(f"{study.where('sentences', 'ids')}: {', '.join(map(repr, missing))} not in the corpus's "
                            "test split; `gesture-study corpus sentences` lists them")
        names = list(study.sentence_ids)
    return [Sentence(name, clips[name].transcript.text, True) for name in names]


def _with_recording(sentence: Sentence, study) -> Sentence:
    from core.paths import inside

    audio = inside(study.folder, Path(study.audio.format(sentence=file_part(sentence.id))), study.where("sentences", "audio"))
    if not audio.is_file():
        raise UserError(f"{study.where('sentences', 'audio')}: no recording for sentence {sentence.id!r}: {audio}")
    words = inside(study.folder, Path(study.words.format(sentence=file_part(sentence.id))),
                   study.where("sentences", "words")) if study.words else None
    if words is not None and not words.is_file():
        raise UserError(f"{study.where('sentences', 'words')}: no word timings for sentence {sentence.id!r}: {words}")
    return Sentence(sentence.id, sentence.text, sentence.test_clip, str(audio), str(words or ""))


def recorded_sentences(study) -> list[Sentence]:
    """One sentence per recording matched by the `recordings` pattern, with its words."""
    from render.recorded import read_timings

    files = sorted(Path(p) for p in glob.glob(str(study.recordings)))
    folders = [f for f in files if f.is_dir()]
    if folders:
        raise UserError(f"{study.where('sentences', 'recordings')}: {folders[0]} is a folder; the pattern must match "
                        "recordings only (such as \"speech/*.wav\")")
    if not files:
        raise UserError(f"{study.where('sentences', 'recordings')}: no recording matches {study.recordings}")
    sentences, seen = [], {}
    for audio in files:
        stem = audio.stem
        if stem in seen:
            raise UserError(f"{audio}: the same name as {seen[stem]}; each recording's name is its sentence's id")
        seen[stem] = audio
        beside = [audio.with_suffix(s) for s in TIMING_SUFFIXES if audio.with_suffix(s).exists()]
        if not study.words and len({p.suffix.lower() for p in beside}) > 1:
            raise UserError(f"{audio}: two word-timing files beside it ({', '.join(p.name for p in beside)}); keep one")
        words = Path(study.words.format(sentence=file_part(stem))) if study.words else (beside[0] if beside else None)
        if words is not None and words.is_dir():
            raise UserError(f"{words} is a folder; the words of {audio.name} go in a file (.tsv, .TextGrid or .json)")
        if words is not None and words.is_file():
            text = read_timings(words, float("inf")).text  # checked against the audio when the speech is made
        elif words is not None:
            raise UserError(f"{study.where('sentences', 'words')}: no word timings for {audio.name}: {words}")
        else:
            transcript = audio.with_suffix(".txt")
            if not transcript.is_file():
                raise UserError(f"{audio}: no word timings ({stem}.tsv, .TextGrid or .json) and no transcript "
                                f"({stem}.txt) beside it; add one")
            try:
                text = transcript.read_text(encoding="utf-8-sig").strip()
            except UnicodeDecodeError:
                raise UserError(f"{transcript}: not UTF-8 text; save it as UTF-8") from None
        sentences.append(Sentence(stem, text, False, str(audio), str(words or "")))
    return sentences


def genea_segments(study) -> list[Sentence]:
    """The segments of GENEA's takes the study names, each checked against the take's files."""
    from render.recorded import read_timings

    folder = Path(study.genea)
    if not folder.is_dir():
        raise UserError(f"{study.where('sentences', 'genea')}: {folder} is not a folder of wav/, tsv/ and bvh/")
    if not study.segments:
        raise UserError(f"{study.where('sentences', 'segments')}: name the segments to show, as "
                        "[\"TAKE@START-END\", ...] (seconds; GENEA's studies cut 8-12 s)")
    sentences = []
    for segment in study.segments:
        match = SEGMENT.match(segment)
        if not match:
            raise UserError(f"{study.where('sentences', 'segments')}: {segment!r} is not TAKE@START-END "
                            "(such as \"val_2023_v0_000_main-agent@12.5-22.5\")")
        take, start, end = match["take"], float(match["start"]), float(match["end"])
        if not end > start:
            raise UserError(f"{study.where('sentences', 'segments')}: {segment!r} ends before it starts")
        files = {kind: folder / kind / f"{take}.{kind}" for kind in ("wav", "tsv", "bvh")}
        for kind, path in files.items():
            if not path.is_file():
                raise UserError(f"{study.where('sentences', 'segments')}: {segment!r}: no {path} "
                                f"(a GENEA folder holds wav/, tsv/ and bvh/ of each take)")
        length = _audio_length(files["wav"])
        if end > length:
            raise UserError(f"{study.where('sentences', 'segments')}: {segment!r} ends after its take's recording "
                            f"({length:.2f} s)")
        words = read_timings(files["tsv"], length).between(start, end)
        if not len(words):
            raise UserError(f"{study.where('sentences', 'segments')}: {segment!r}: no words are spoken in it")
        if any(s.id == segment for s in sentences):
            raise UserError(f"{study.where('sentences', 'segments')}: {segment!r} is listed twice; list each once")
        sentences.append(Sentence(segment, words.text, False, str(files["wav"]), str(files["tsv"]), take, start, end,
                                  str(files["bvh"])))
    return sentences


def _audio_length(path: Path) -> float:
    """A recording's length in seconds from its header (unknown, so infinite, for a format only ffmpeg
    reads: the speech's own check then says it)."""
    import soundfile

    try:
        return soundfile.info(str(path)).duration
    except (RuntimeError, soundfile.LibsndfileError):
        return float("inf")
