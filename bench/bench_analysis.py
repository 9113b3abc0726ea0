"""Benchmark: the analysis at scale, 10,000 participants (100,000 ratings, 1.3 million answers).

    ./dev run python bench/bench_analysis.py [--participants 10000]

Printed: the time for Cronbach's alpha, the one-way ANOVA and Fisher's LSD on all three indexes
(target: under 5 s), and for the mixed model with crossed participant and sentence intercepts on
one index (target: under 60 s). For scale, statsmodels' MixedLM fitting the same crossed model
on a 300-participant subset is timed too, with its estimates beside ours. Then the whole report
(`analyze`, every model it prints, all three indexes) on 10,000 participants for each of 8 seeds
(target: under 60 s each, none failing), with each procedure's time on the first, the process's
peak memory, and what the report skipped at that size and why.
"""

import argparse
import resource
import time
import warnings

import statsmodels.formula.api as smf

from analysis import anova_oneway, cronbach_alpha, fisher_lsd, index_scores, mixed_model, simulate_ratings


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--participants", type=int, default=10_000)
    parser.add_argument("--seeds", type=int, default=8, help="whole analyses to run, seeds 0, 1, ...")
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
    print(f"mixed model (with random slopes), {s['n_obs']:,} ratings, {s['n_participants']:,} participants x "
          f"{s['n_items']} sentences: "
          f"{mixed:.2f} s (target under 60 s: {'met' if mixed < 60 else 'NOT met'})")

    subset = part[part["participant"].isin(part["participant"].unique()[:300])].assign(one=1)
    started = time.perf_counter()
    ours = mixed_model(subset, reference="proposed", slopes=False)  # the model MixedLM fits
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


    whole_report(args.participants, args.seeds)


def whole_report(participants: int, seeds: int) -> None:
    """`analyze` on each seed's study, timed; each procedure's time on the first (by wrapping the
    report's own calls), and the skipped ones with their reasons."""
    import analysis.report as report

    times: dict[str, float] = {}
    wrapped = {}
    for name in ("cronbach_alpha", "rm_anova", "paired_comparisons", "anova_oneway", "fisher_lsd", "mixed_model",
                 "ordinal_model", "ordinal_mixed_model", "friedman_test", "wilcoxon_holm", "index_scores"):
        original = getattr(report, name)

        def timed(*a, _original=original, _name=name, **k):
            started = time.perf_counter()
            try:
                return _original(*a, **k)
            finally:
                times[_name] = times.get(_name, 0.0) + time.perf_counter() - started
        wrapped[name] = original
        setattr(report, name, timed)
    totals = []
    try:
        for seed in range(seeds):
            responses = simulate_ratings(participants=participants, seed=seed)
            started = time.perf_counter()
            result = report.analyze(responses)
            totals.append(time.perf_counter() - started)
            skipped = result.tables["skipped"]
            left = "; ".join(f"{name} ({', '.join(group['index'])}; e.g. {group['reason'].iloc[0]})"
                             for name, group in skipped.groupby("analysis", sort=False))
            print(f"analyze, seed {seed}: {totals[-1]:.1f} s; skipped: {left or 'nothing'}", flush=True)
            if seed == 0:
                print("  each procedure, all three indexes: " + ", ".join(
                    f"{n} {t:.1f} s" for n, t in sorted(times.items(), key=lambda kv: -kv[1])), flush=True)
    finally:
        for name, original in wrapped.items():
            setattr(report, name, original)
    from analysis.report import ORDINAL_MIXED_LIMIT

    answers = simulate_ratings(participants=ORDINAL_MIXED_LIMIT // 50, seed=0)  # 50 answers of one index each
    answers = answers[answers["index"] == "anthropomorphism"]
    started = time.perf_counter()
    report.ordinal_mixed_model(answers, reference="proposed")
    print(f"the mixed ordinal model at the report's limit ({len(answers):,} answers of one index): "
          f"{time.perf_counter() - started:.1f} s", flush=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    worst = max(totals)
    print(f"the whole report on {participants:,} participants, {len(totals)} seeds, none failed: slowest {worst:.1f} s, "
          f"median {sorted(totals)[len(totals) // 2]:.1f} s (target under 60 s: {'met' if worst < 60 else 'NOT met'}); "
          f"peak memory {peak:,.0f} MiB")


if __name__ == "__main__":
    main()
