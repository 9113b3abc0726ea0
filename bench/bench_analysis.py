"""Benchmark: the analysis at scale, 10,000 participants (100,000 ratings, 1.3 million answers).

    ./dev run python bench/bench_analysis.py [--participants 10000]

Printed: the time for Cronbach's alpha, the one-way ANOVA and Fisher's LSD on all three indexes
(target: under 5 s), and for the mixed model with crossed participant and sentence intercepts on
one index (target: under 60 s). For scale, statsmodels' MixedLM fitting the same crossed model
on a 300-participant subset is timed too, with its estimates beside ours.
"""

import argparse
import time
import warnings

import statsmodels.formula.api as smf

from analysis import anova_oneway, cronbach_alpha, fisher_lsd, index_scores, mixed_model, simulate_ratings


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--participants", type=int, default=10_000)
    args = parser.parse_args()
    responses = simulate_ratings(participants=args.participants, seed=0)
    print(f"{args.participants} participants, {len(responses):,} answered items")

    started = time.perf_counter()
    alpha = cronbach_alpha(responses)
    scores = index_scores(responses)
    for _, part in scores.groupby("index"):
        anova_oneway(part)
        fisher_lsd(part)
    paper_tests = time.perf_counter() - started
    print(f"alpha + index scores + ANOVA + LSD, 3 indexes: {paper_tests:.2f} s "
          f"(target under 5 s: {'met' if paper_tests < 5 else 'NOT met'}); alpha {alpha['alpha'].round(3).tolist()}")

    part = scores[scores["index"] == "correlation"]
    started = time.perf_counter()
    fit = mixed_model(part, reference="proposed")
    mixed = time.perf_counter() - started
    s = fit.attrs["settings"]
    print(f"mixed model, {s['n_obs']:,} ratings, {s['n_participants']:,} participants x {s['n_items']} sentences: "
          f"{mixed:.2f} s (target under 60 s: {'met' if mixed < 60 else 'NOT met'})")

    subset = part[part["participant"].isin(part["participant"].unique()[:300])].assign(one=1)
    started = time.perf_counter()
    ours = mixed_model(subset, reference="proposed")
    ours_time = time.perf_counter() - started
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = smf.mixedlm("score ~ C(method, Treatment('proposed'))", subset, groups="one",
                             vc_formula={"participant": "0 + C(participant)", "sentence": "0 + C(sentence_id)"}).fit(reml=True)
    theirs_time = time.perf_counter() - started
    print(f"300 participants: ours {ours_time:.3f} s, statsmodels MixedLM (crossed, one group) {theirs_time:.1f} s "
          f"({theirs_time / ours_time:.0f}x); residual variance {ours.attrs['settings']['var_residual']:.4f} vs "
          f"{theirs.scale:.4f}, REML criterion {ours.attrs['settings']['reml_criterion']:.3f} vs {-2 * theirs.llf:.3f}")


if __name__ == "__main__":
    main()
