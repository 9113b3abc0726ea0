"""Does every test the report prints hold its level? Each one's false-positive rate at 5% under no
effect, and its power under a stated effect, by simulated studies: of the toolkit's own answer
model and of departures from it, for the paper's design and the three side-by-side ones.

    ./dev run python bench/bench_validity.py [--likert 400] [--ordinal-mixed 200] [--side 1000] [--seed 0] [--workers 2]

The paper's design: 20 participants, two sentences each under every method (the paper's shape),
one index of five items; no effect (every method alike) under the toolkit's model
(`analysis.SimulationConfig`: the items of one rating share its impression), under one method
eight times as variable across participants (a participant x method deviation of sd 0.25, one
method's 0.25 sqrt 8: `method_sd`), and under a strong per-rating impression (rating sd 1.6, twice
the model's); power under the model's default effects (shaped like the paper's Fig. 6). A family
corrected as one (Holm over pairs) counts once, as any of its pairs found; a table of contrasts
printed each with its own p counts each contrast (the share of contrasts found). The side-by-side
designs: 20 participants, 8 pages, four methods (`analysis.DesignSimulation`), under no effect, and
for parallel and appropriateness with one method's noise eight times the others' variance, for
pairwise with participants who disagree (each their own log-strengths, sd 1 around equal ones).
Rows marked "not printed" are the tests the report used to print (the naive likelihood ratio of
the clustered ordinal model, the mixed ordinal model without each rating's intercept), kept to
show why. The mixed ordinal model, which takes a second a fit, on the first `--ordinal-mixed` of
the studies. A rate is within Monte Carlo error of 5% when its 99% Clopper-Pearson interval reaches
5% (99%, not 95%: some forty rates are judged at once). Seeded: the same figures on every run (docs/measure.py writes them into
docs/measured/validity.md and the rates the report cites into analysis/validity.json).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

PARTICIPANTS = 20
INDEX = "anthropomorphism"
REFERENCE = "proposed"
LIKERT_CASES = {  # name -> (the model's settings changed, with the effects)
    "no effect": ({"effects": {}}, False),
    "no effect, one method 8x as variable": ({"effects": {}, "method_sd": {
        "ground_truth": 0.25, "proposed": 0.25, "nearest_neighbour": 0.25, "random": 0.25 * 8 ** 0.5,
        "manual": 0.25}}, False),
    "no effect, strong per-rating impression": ({"effects": {}, "rating_sd": 1.6}, False),
    "the model's effects (power)": ({}, True),
}
TITLES = {"likert": "The paper's design", "parallel": "Parallel sliders", "appropriateness": "Appropriateness",
          "pairwise": "Pairwise preference"}
NOT_PRINTED = {"ordinal model: likelihood ratio (naive)", "mixed ordinal model without the rating's intercept: "
                                                          "likelihood ratio"}


def likert_pvalues(case: str, seed: int, ordinal_mixed: bool = True) -> dict:
    """One simulated study's p values of every test the report prints (and the two it no longer does)."""
    import warnings

    from analysis import (SimulationConfig, anova_oneway, fisher_lsd, friedman_test, index_scores, mixed_model,
                          ordinal_mixed_model, ordinal_model, paired_comparisons, rm_anova, simulate_ratings,
                          wilcoxon_holm)

    changes, _ = LIKERT_CASES[case]
    config = SimulationConfig(participants=PARTICIPANTS, seed=seed, **changes)
    answers = simulate_ratings(config)
    items = answers[answers["index"] == INDEX]
    scores = index_scores(items)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out["rm-ANOVA, Greenhouse-Geisser (the primary test)"] = [rm_anova(scores)["p_gg"].iloc[0]]
        paired = paired_comparisons(scores)
        out["paired t tests, Holm (any pair)"] = [paired["p_holm"].min()]
        out["paired, Tukey-style (any pair)"] = [paired["p_tukey"].min()]
        out["one-way ANOVA (the paper's)"] = [anova_oneway(scores)["p"].iloc[0]]
        out["Fisher's LSD (the paper's; any pair)"] = [fisher_lsd(scores)["p"].min()]
        mixed = mixed_model(scores, reference=REFERENCE)
        out["mixed model: F, Satterthwaite"] = [mixed.attrs["settings"]["f_p"]]
        out["mixed model: each contrast, t"] = list(mixed["p"].iloc[1:])
        ordinal = ordinal_model(items, reference=REFERENCE)
        out["ordinal model: Wald F on the clustered covariance"] = [ordinal.attrs["settings"].get("wald_p", np.nan)]
        out["ordinal model: each contrast, clustered t"] = list(ordinal["p"])
        out["ordinal model: likelihood ratio (naive)"] = [ordinal.attrs["settings"]["lr_p"]]
        if ordinal_mixed:
            clmm = ordinal_mixed_model(items, reference=REFERENCE)
            out["mixed ordinal model: likelihood ratio"] = [clmm.attrs["settings"]["lr_p"]]
            out["mixed ordinal model: each contrast, z"] = list(clmm["p"])
        if case == "no effect" and ordinal_mixed:
            old = ordinal_mixed_model(items, reference=REFERENCE, rating=False)
            out["mixed ordinal model without the rating's intercept: likelihood ratio"] = [old.attrs["settings"]["lr_p"]]
        out["Friedman"] = [friedman_test(scores)["p"].iloc[0]]
        out["Wilcoxon against the reference, Holm (any)"] = [wilcoxon_holm(scores, reference=REFERENCE)["p_holm"].min()]
    return out


def side_pvalues(design: str, departure: bool, seed: int) -> dict:
    """One simulated side-by-side study's p values (no effect; `departure`: the design's departure)."""
    from analysis import (DesignSimulation, appropriateness_pairs, appropriateness_summary, page_wilcoxon,
                          preference_tests, simulate_design)

    equal = {"parallel": 50.0, "appropriateness": 0.0, "pairwise": 0.0}[design]  # MAS 0: matched = mismatched
    methods = ["ground_truth", "proposed", "nearest_neighbour", "random"]
    config = DesignSimulation(design, effects={m: equal for m in methods}, participants=PARTICIPANTS, pages=8,
                              seed=seed)
    rng = np.random.default_rng([seed, 77])
    if design == "pairwise" and departure:  # participants who disagree: each their own strengths around equal ones
        rows = []
        for p in range(PARTICIPANTS):
            strength = dict(zip(methods, rng.normal(0, 1, len(methods))))
            for _ in range(config.pages):
                for i, a in enumerate(methods):
                    for b in methods[i + 1:]:
                        left, right = (a, b) if rng.random() < 0.5 else (b, a)
                        if rng.random() < config.no_preference:
                            won = "none"
                        else:
                            won = left if rng.random() < 1 / (1 + np.exp(strength[right] - strength[left])) else right
                        rows.append((f"P{p}", left, right, won))
        table = pd.DataFrame(rows, columns=["participant", "method_a", "method_b", "preferred"])
    else:
        table = simulate_design(config)
        if departure:  # one method's answers with the noise of eight times the variance
            column = "score" if design == "parallel" else "response"
            extra = rng.normal(0, config.noise_sd * (8 - 1) ** 0.5, len(table)) * (table["method"] == "random")
            low, high = (0, 100) if design == "parallel" else (-2, 2)
            table[column] = np.clip(np.rint(table[column] + extra), low, high).astype(int)
    if design == "parallel":
        return {"per-page Wilcoxon tests, Holm (any pair)": [page_wilcoxon(table)["p_holm"].min()]}
    if design == "appropriateness":
        return {"MAS against 0, Holm (any method)": [appropriateness_summary(table, n_boot=1)["p_holm"].min()],
                "Mann-Whitney between methods, Holm (any pair)": [appropriateness_pairs(table)["p_holm"].min()]}
    return {"binomial tests of each pair, Holm (any pair)": [preference_tests(table)["p_holm"].min()]}


def _likert_job(args):
    return args[0], likert_pvalues(*args)


def _side_job(args):
    return args, side_pvalues(*args)


def rates(results: list[dict]) -> dict:
    """test -> (share found at 5%, how many p values)."""
    pooled: dict[str, list[float]] = {}
    for result in results:
        for test, values in result.items():
            pooled.setdefault(test, []).extend(v for v in values if v == v)
    return {test: (float(np.mean(np.array(v) < 0.05)), len(v)) for test, v in pooled.items()}


def validity_table(likert_sims: int = 400, ordinal_mixed_sims: int = 200, side_sims: int = 1000, seed: int = 0,
                   workers: int = 2, progress: bool = True) -> pd.DataFrame:
    """One row per design, case and test: the share of p values below .05, how many, and the 99%
    Clopper-Pearson interval of that share."""
    from statsmodels.stats.proportion import proportion_confint
    from tqdm import tqdm

    jobs = [(case, seed + k, k < ordinal_mixed_sims) for case in LIKERT_CASES for k in range(likert_sims)]
    side_jobs = [(design, departure, seed + k) for design in ("parallel", "appropriateness", "pairwise")
                 for departure in (False, True) for k in range(side_sims)]
    grouped: dict[tuple, list] = {}
    with ProcessPoolExecutor(workers) as pool:
        for case, result in tqdm(pool.map(_likert_job, jobs, chunksize=4), total=len(jobs), desc="the paper's design",
                                 disable=not progress):
            grouped.setdefault(("likert", case), []).append(result)
        for (design, departure, _), result in tqdm(pool.map(_side_job, side_jobs, chunksize=50), total=len(side_jobs),
                                                   desc="side-by-side designs", disable=not progress):
            case = "no effect" if not departure else {"pairwise": "no effect, participants who disagree"}.get(
                design, "no effect, one method 8x as variable")
            grouped.setdefault((design, case), []).append(result)
    rows = []
    for (design, case), results in grouped.items():
        for test, (share, n) in rates(results).items():
            low, high = proportion_confint(round(share * n), n, alpha=0.01, method="beta")
            rows.append({"design": design, "case": case, "test": test, "rate": share, "n": n, "ci_low": low,
                         "ci_high": high, "printed": test not in NOT_PRINTED})
    return pd.DataFrame(rows)


def holds(row) -> bool:
    """Whether a no-effect rate is within Monte Carlo error of 5%: its 99% interval reaches 5% or below."""
    return row["ci_low"] <= 0.05


def markdown(table: pd.DataFrame) -> str:
    lines = []
    for design in table["design"].unique():
        part = table[table["design"] == design]
        cases = list(part["case"].unique())
        lines += [f"**{TITLES[design]}** (false positives at 5%, or power, with 99% intervals)", "",
                  "| test | " + " | ".join(cases) + " |", "| --- |" + " --- |" * len(cases)]
        for test in part["test"].unique():
            cells = []
            for case in cases:
                hit = part[(part["test"] == test) & (part["case"] == case)]
                if hit.empty:
                    cells.append("")
                    continue
                row = hit.iloc[0]
                mark = "" if "power" in case or holds(row) else " **(above 5%)**"
                cells.append(f"{row['rate']:.1%} ({row['ci_low']:.1%}-{row['ci_high']:.1%}){mark}")
            name = test + ("" if part.loc[part["test"] == test, "printed"].iloc[0] else " *(not printed)*")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--likert", type=int, default=400, help="simulated studies per case, the paper's design")
    parser.add_argument("--ordinal-mixed", type=int, default=200, help="of those, how many fit the mixed ordinal model")
    parser.add_argument("--side", type=int, default=1000, help="simulated studies per case, each side-by-side design")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    print(markdown(validity_table(args.likert, args.ordinal_mixed, args.side, args.seed, args.workers)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
