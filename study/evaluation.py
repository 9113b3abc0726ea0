"""`gesture-study evaluate --study STUDY.toml`: a study's own methods and systems against its own
ground truth, on the same measures, intervals and paired differences as `evaluate`
(`model.evaluation.harness`).

The judged clips are the study's sentences that have ground truth: GENEA segments (the take's BVH
over the span) or the corpus's test sentences (`draw`, `ids`). Each method makes the motion for a
sentence's words and length, as its stimulus would (a system's file read by the same rules); the
speech's length is the ground truth's, so no speech is synthesised. Motions are compared in the
ground truth's dimensions: FGD's shipped feature model was trained on the corpus's 2D poses, so a
3D motion (a BVH) is judged by its x and y, the image plane of the stimuli.
"""

from __future__ import annotations

from core.errors import UserError


def study_clips(study, methods) -> list:
    """The study's sentences with ground truth as `model.corpus.ted.Clip`s (motion at 12 fps)."""
    from core.chunking import FPS
    from core.types import Motion
    from model.corpus.ted import Clip
    from study.sentences import study_sentences

    sentences = study_sentences(study, methods.corpus if study.draw or study.sentence_ids else None)
    methods.sentences = {s.id: s for s in sentences}
    clips = []
    for k, sentence in enumerate(sentences):
        if sentence.truth:
            speech = methods.speech(sentence.id, sentence.text)
            truth = methods.get("ground_truth", sentence.id).generate(speech.transcript, speech.duration)
            poses = truth.poses[..., :2]
            clips.append(Clip(sentence.id, k, "test", speech.transcript, Motion(poses, FPS), sentence.start))
        elif sentence.test_clip:
            clips.append(methods.clip(sentence.id))
    if not clips:
        raise UserError(f"{study.path}: no sentence of the study has ground truth to judge against (GENEA segments "
                        "or the corpus's test sentences have it; recordings and texts do not)")
    return clips


def evaluate_study(study, seed: int = 0, bootstrap: int = 2000, features="default", reference: str | None = None,
                   progress: bool = True):
    """Every method of the study but ground truth against its ground truth (see the module's
    docstring); returns a `model.evaluation.harness.EvaluationResult`."""
    from model.corpus.ted import sentence_id
    from model.corpus.source import CorpusSource
    from model.corpus.ted import Corpus
    from model.evaluation.harness import evaluate_generators
    from study.stimuli import MethodCache

    source = CorpusSource(study.corpus, study.source_fps, study.word_times)
    methods = MethodCache(source=source, checkpoint=study.checkpoint, systems=study.systems)
    clips = study_clips(study, methods)
    names = [m for m in study.methods if m != "ground_truth"]
    if not names:
        raise UserError(f"{study.path}: the study has no method but ground truth to judge")

    def evaluated(name):
        def generate(clip, rng):
            sentence = clip.vid if clip.vid in methods.sentences else sentence_id(clip)
            motion = methods.get(name, sentence).generate(clip.transcript, clip.motion.duration, rng)
            return motion.poses[..., :clip.motion.poses.shape[-1]]
        return generate

    corpus = Corpus(clips=clips, fps=clips[0].motion.fps, source_fps=clips[0].motion.fps, total_clips=len(clips),
                    rejected={}, video_seconds={})
    reference = reference or study.reference
    result = evaluate_generators(study.folder / study.path.stem, {n: evaluated(n) for n in names}, seed=seed,
                                 progress=progress, corpus=corpus, features=features, bootstrap=bootstrap,
                                 reference=reference if reference in names else names[0])
    result.settings.update(study=study.path.name, labels={n: study.label(n) for n in ["ground_truth", *names]})
    return result
