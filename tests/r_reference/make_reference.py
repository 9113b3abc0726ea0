"""Write the data sets the statistics are checked on, and R's answers for them (expected.csv).

    ./dev run python tests/r_reference/make_reference.py

The data are seeded, so running this again rewrites the same files; R must be installed (see
reference.R). The tests compare the toolkit with expected.csv always, and rerun R when it is there.
Three data sets are kept as a review found them, not made here: mixed_boundary_sentence.csv and
mixed_boundary_participant.csv, where the optimum has a variance near zero (a bounded gradient
search stopped at zero), and mixed_far_theta.csv, where a search far out once made the system
numerically singular.
"""

from pathlib import Path
import subprocess

import numpy as np
import pandas as pd

import analysis
from analysis import index_scores, simulate_ratings

HERE = Path(__file__).parent
METHODS = list(analysis.PAPER_LIKE_METHODS)  # the order the seeded data were made in

# Dobson (1983), an annual's dry weight of plants under a control and two treatments; the
# textbook one-way ANOVA (R's PlantGrowth): F(2, 27) = 4.846, p = .0159.
PLANT_GROWTH = {
    "ctrl": [4.17, 5.58, 5.18, 6.11, 4.50, 4.61, 5.17, 4.53, 5.33, 5.14],
    "trt1": [4.81, 4.17, 4.41, 3.59, 5.87, 3.83, 6.03, 4.89, 4.32, 4.69],
    "trt2": [6.31, 5.12, 5.54, 5.50, 5.37, 5.29, 4.92, 6.15, 5.80, 5.26],
}


def groups(rng, sizes, shifts):
    return pd.DataFrame([{"method": m, "score": float(np.round(3 + s + rng.normal(0, 0.8), 4))}
                         for m, n, s in zip(METHODS, sizes, shifts) for _ in range(n)])


PREFERENCE_STRENGTHS = {"proposed": 0.8, "ground_truth": 1.2, "nearest_neighbour": 0.3, "random": 0.0}  # log-strengths


def preferences(rng, participants, strengths, no_preference):
    """Pairwise judgements by the Bradley-Terry model: each participant judges every pair once,
    sides random; a share of answers is "none"."""
    methods = list(strengths)
    rows = []
    for p in range(participants):
        for i, a in enumerate(methods):
            for b in methods[i + 1:]:
                left, right = (a, b) if rng.random() < 0.5 else (b, a)
                won = left if rng.random() < 1 / (1 + np.exp(strengths[right] - strengths[left])) else right
                rows.append({"participant": f"p{p:03d}", "method_a": left, "method_b": right,
                             "preferred": "none" if rng.random() < no_preference else won})
    return pd.DataFrame(rows)


SLIDER_MEANS = {"ground_truth": 70.0, "proposed": 55.0, "nearest_neighbour": 50.0, "random": 35.0}


def sliders(rng, participants, segments, whole):
    """Parallel-slider ratings (0-100) of every method on each participant's pages; `whole`:
    rounded to whole points, as a slider gives them."""
    rows = []
    for p in range(participants):
        bias = rng.normal(0, 8)
        for s in range(segments):
            for method, mean in SLIDER_MEANS.items():
                value = float(np.clip(mean + bias + rng.normal(0, 15), 0, 100))
                rows.append({"participant": f"p{p:03d}", "sentence_id": f"s{s}", "method": method,
                             "score": round(value) if whole else round(value, 3)})
    return pd.DataFrame(rows)


MATCHED_MEANS = {"ground_truth": 0.8, "proposed": 0.4, "nearest_neighbour": 0.1, "random": 0.0}


def matched(rng, participants, pages):
    """Matched/mismatched answers (-2..2 for the matched video): each participant sees `pages`
    pages of every method, the answer a rounded, clipped normal around the method's mean."""
    rows = []
    for p in range(participants):
        for s in range(pages):
            for method, mean in MATCHED_MEANS.items():
                rows.append({"participant": f"p{p:03d}", "sentence_id": f"s{s}", "method": method,
                             "response": int(np.clip(np.rint(mean + rng.normal(0, 1.1)), -2, 2))})
    return pd.DataFrame(rows)


def slopes_data() -> dict:
    """Index scores whose methods spread differently across participants (a participant x method
    effect with its own standard deviation per method, one eight times the variance of another), so
    the mixed model's random slopes for method by participant are there to be found."""
    out = {}
    for name, participants, seed, spreads in (("slopes_1", 30, 31, (0.1, 0.3, 0.6, 1.0, 0.2)),
                                              ("slopes_2", 16, 32, (0.25, 0.25, 0.25, 0.25 * 8 ** 0.5, 0.25))):
        scores = index_scores(simulate_ratings(participants=participants, seed=seed))
        scores = scores[scores["index"] == "anthropomorphism"][["participant", "sentence_id", "method", "score"]].copy()
        rng = np.random.default_rng(seed)
        shift = {(p, m): rng.normal(0, spreads[METHODS.index(m)])
                 for p in sorted(scores["participant"].unique()) for m in METHODS}
        scores["score"] = [round(s + shift[p, m], 6) for s, p, m in zip(scores["score"], scores["participant"],
                                                                          scores["method"])]
        out[name] = scores
    return out


def main():
    rng = np.random.default_rng(2019)
    data = {}
    for i in (1, 2, 3):
        data[f"anova_balanced_{i}"] = groups(rng, [20] * 5, rng.normal(0, 0.3, 5))
    for i in (1, 2):
        data[f"anova_unbalanced_{i}"] = groups(rng, rng.integers(3, 30, 5), rng.normal(0, 0.3, 5))
    data["anova_two_methods"] = groups(rng, [12, 17], [0.0, 0.5])
    data["anova_one_rating"] = groups(rng, [1, 9, 11, 8, 10], [0, 0, 0.4, 0, 0])
    data["anova_plant_growth"] = pd.DataFrame([{"method": g, "score": w} for g, ws in PLANT_GROWTH.items() for w in ws])
    for i, k in ((1, 5), (2, 3), (3, 4)):
        common = rng.normal(0, 1, (60, 1))
        data[f"alpha_{i}"] = pd.DataFrame(np.clip(np.rint(3 + common + rng.normal(0, 0.7 + 0.3 * i, (60, k))), 1, 5),
                                          columns=[f"item{j + 1}" for j in range(k)]).astype(int)
    for i, (participants, seed) in enumerate(((30, 11), (80, 12)), 1):
        scores = index_scores(simulate_ratings(participants=participants, seed=seed))
        data[f"mixed_{i}"] = scores[scores["index"] == "anthropomorphism"][["participant", "sentence_id", "method", "score"]]
    responses = simulate_ratings(participants=40, seed=13)
    data["ordinal_1"] = responses[responses["index"] == "correlation"][["participant", "method", "score"]]
    data["preference_1"] = preferences(np.random.default_rng(2021), 60, PREFERENCE_STRENGTHS, no_preference=0.15)
    data["preference_2"] = preferences(np.random.default_rng(2022), 25, {"a": 0.0, "b": 0.2, "c": 0.5}, 0.0)
    data["parallel_1"] = sliders(np.random.default_rng(2023), 20, 3, whole=True)  # ties and zeros: R's normal approximation
    data["parallel_2"] = sliders(np.random.default_rng(2024), 12, 2, whole=False)  # exact
    data["appropriateness_1"] = matched(np.random.default_rng(2025), 30, 4)
    for i, (participants, seed, index) in enumerate(((12, 3, "anthropomorphism"), (40, 14, "likeability")), 1):
        scores = index_scores(simulate_ratings(participants=participants, seed=seed))
        data[f"repeated_{i}"] = scores[scores["index"] == index][["participant", "sentence_id", "method", "score"]]
    # a participant who missed a method is left out (listwise) by R's aov and the toolkit alike
    data["repeated_2"] = data["repeated_2"].drop(data["repeated_2"].index[
        (data["repeated_2"]["participant"] == data["repeated_2"]["participant"].iloc[0])
        & (data["repeated_2"]["method"] == "random")])
    # item answers with their sentences, for the mixed ordinal model (clmm); the second small, its
    # sentences' variance near zero
    for i, (participants, seed, index) in enumerate(((40, 15, "likeability"), (12, 16, "correlation")), 1):
        responses = simulate_ratings(participants=participants, seed=seed)
        data[f"clmm_{i}"] = responses[responses["index"] == index][["participant", "sentence_id", "method", "score"]]
    data.update(slopes_data())
    for name, table in data.items():
        table.to_csv(HERE / f"{name}.csv", index=False)
    subprocess.run(["Rscript", str(HERE / "reference.R"), str(HERE)], check=True)
    print(f"wrote {len(data)} data sets and {HERE / 'expected.csv'}")


if __name__ == "__main__":
    main()
