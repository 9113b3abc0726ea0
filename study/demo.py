"""`gesture-study demo`: the main job on the embedded defaults, end to end.

So far: the synthetic corpus (generated once and cached), its Table I, the word vectors'
coverage, the PCA pose space with the paper's Fig. 3, the proposed model's gestures and attention
for a sentence (Fig. 5), the objective evaluation of every method, and a stimulus video with the
methods side by side. Later stages join as they land.
"""

from __future__ import annotations

import json
from pathlib import Path

from model.errors import UserError

DEMO_SENTENCE = "so today i want to show you how we can hold the whole world in our hands and never give up on big ideas"


def run_demo(out: Path, hours: float = 8.0, seed: int = 0) -> dict:
    """Run every stage that exists on the embedded defaults; write results into `out`."""
    from model.corpus.stats import corpus_stats, word_vector_coverage
    from model.corpus.ted import load_corpus
    from model.figures import save_figure
    from model.figures.pca_poses import pca_figure
    from model.pca import fit_training_poses
    from model.synthetic.corpus import SyntheticConfig, default_corpus

    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"{out}: cannot create the output folder ({err.strerror}); choose another --out") from err

    print("1. corpus: the synthetic TED-format corpus (cached after the first run)")
    corpus_dir = default_corpus(SyntheticConfig(hours=hours, seed=seed))
    corpus = load_corpus(corpus_dir, progress=True)
    stats = corpus_stats(corpus)
    print(f"   {corpus_dir}")
    print("   " + stats.table().replace("\n", "\n   "))

    print("2. word vectors")
    coverage = word_vector_coverage(corpus)
    print("   " + coverage.summary())

    print("3. pose representation: PCA on the training poses (the paper's Fig. 3)")
    pca = fit_training_poses(corpus)
    paths = save_figure(pca_figure(pca), out / "fig3_pca")
    print(f"   10 components explain {100 * pca.explained_variance_ratio.sum():.2f}% of the variance")
    print(f"   wrote {paths[0]} and {paths[1]}")

    print("4. the proposed model (the shipped default checkpoint): gestures for a sentence, Fig. 5")
    from model.seq2seq.generate import GestureGenerator
    from model.figures.attention import generation_figure
    from model.synthetic.text import Lexicon
    from render.speech import synthesize

    generator = GestureGenerator()
    speech = synthesize(DEMO_SENTENCE)  # timed as the stimulus video below is: by its speech
    generation = generator.generate_detailed(speech.transcript, speech.duration)
    motion_path = out / "demo_sentence_proposed.npz"
    generation.motion.save(motion_path)
    fig5 = save_figure(generation_figure(generation, set(Lexicon.load().gestures), title=DEMO_SENTENCE),
                       out / "fig5_attention", dpi=130)
    print(f"   {len(generation.motion)} frames at 12 fps in {len(generation.chunks)} chunks -> {motion_path}")
    print(f"   wrote {fig5[0]} and {fig5[1]}")

    print("5. objective evaluation on the test split")
    from baselines.evaluation import evaluate_methods

    evaluation = evaluate_methods(corpus_dir, seed=seed, progress=True, corpus=corpus)
    print("   " + evaluation.table().replace("\n", "\n   "))

    print("6. stimuli: the demo sentence spoken (eSpeak NG), every method side by side in one video")
    from study.stimuli import Methods, make_comparison

    video, shown = make_comparison(DEMO_SENTENCE, out / "compare_methods.mp4", Methods(corpus=corpus), seed=seed)
    print(f"   {', '.join(shown)}; wrote {video}")

    print("7. analysis of a SIMULATED study shaped like the paper's (5 methods, 2 sentences each, 46 participants)")
    from analysis import analyze, simulate_ratings

    responses = simulate_ratings(participants=46, seed=seed)
    report = analyze(responses, out / "analysis", title="Analysis of a simulated study (not real participants)",
                     note="Simulated ratings (analysis.simulate_ratings, effects shaped like the paper's Fig. 6), "
                          "to show the analysis; no person rated these stimuli.")
    for line in report.anova_lines():
        print(f"   {line}")
    print(f"   wrote {out / 'analysis' / 'report.html'} (and report.md, figure6.png/.pdf, the tables as CSV)")

    summary = {
        "corpus": str(corpus_dir),
        "video": str(video),
        "evaluation": evaluation.to_dict(),
        "table_1": stats.to_dict(),
        "word_vector_coverage": coverage.to_dict(),
        "pca_explained_variance_ratio": pca.explained_variance_ratio.tolist(),
        "figures": [str(p) for p in paths + fig5],
        "simulated_analysis": {"report": str(out / "analysis" / "report.html"),
                               "anova": report.tables["anova"][["index", "F", "df1", "df2", "p"]].to_dict("records")},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(f"done: results in {out}/")
    return summary
