"""Simulated rating studies, for planning (power by simulation) and for trying the analysis before
real data exist. The output is the tidy responses table (`analysis.data`). The study simulated by
default is shaped like the paper's: its five methods, three indexes of 5, 5 and 3 items
(`PAPER_LIKE_ITEMS`; the items named by their index and number), effects like its Fig. 6.

Each answer is a latent value rounded to the 1-5 scale: base + method effect (per index) +
participant offset + sentence offset + the rating's impression (shared by the items of one index in
one rating, which is what makes an index reliable) + item offset + noise. Each participant rates
`sentences_per_participant` sentences under every method, in an order rotated across participants;
the questionnaire direction of each item is flipped at random (the table stores the unflipped
score and the `flipped` flag, as after ingestion).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd

from analysis.data import AnalysisError

__all__ = [  # what `analysis` offers of this module
    "PAPER_LIKE_EFFECTS", "PAPER_LIKE_ITEMS", "PAPER_LIKE_METHODS", "SimulationConfig", "power_analysis",
    "simulate_ratings"]

PAPER_LIKE_METHODS = ("ground_truth", "proposed", "nearest_neighbour", "random", "manual")
PAPER_LIKE_ITEMS = {"anthropomorphism": 5, "likeability": 5, "correlation": 3}  # items per index, as Table II
# Shaped like the paper's Fig. 6 (GT best, then proposed, NN, manual, random), in scale points.
PAPER_LIKE_EFFECTS = {
    "anthropomorphism": {"ground_truth": 0.35, "proposed": 0.25, "nearest_neighbour": 0.0, "manual": -0.05, "random": -0.3},
    "likeability": {"ground_truth": 0.2, "proposed": 0.15, "nearest_neighbour": 0.05, "manual": 0.0, "random": -0.2},
    "correlation": {"ground_truth": 0.45, "proposed": 0.3, "nearest_neighbour": 0.1, "manual": 0.05, "random": -0.5},
}


@dataclass
class SimulationConfig:
    methods: tuple = PAPER_LIKE_METHODS
    items: dict = field(default_factory=lambda: dict(PAPER_LIKE_ITEMS))  # index -> its number of items
    scale: tuple = (1, 5)  # the lowest and highest answer
    participants: int = 46
    sentences: int = 5
    sentences_per_participant: int = 2
    effects: dict = field(default_factory=lambda: {k: dict(v) for k, v in PAPER_LIKE_EFFECTS.items()})
    base: float = 3.0
    participant_sd: float = 0.6
    sentence_sd: float = 0.2
    rating_sd: float = 0.8
    item_sd: float = 0.2
    noise_sd: float = 0.5
    flip_probability: float = 0.5
    seed: int = 0
    # a departure from the model, for checking the tests: a participant x method deviation with its
    # own sd per method (shared by the participant's ratings of that method), none by default
    method_sd: dict = field(default_factory=dict)

    def check(self):
        if self.participants < 1 or self.sentences < 1:
            raise AnalysisError("a simulated study needs at least one participant and one sentence")
        if not 1 <= self.sentences_per_participant <= self.sentences:
            raise AnalysisError(f"sentences_per_participant must be between 1 and sentences ({self.sentences})")
        unknown = [index for index in self.effects if index not in self.items]
        if unknown:
            raise AnalysisError(f"effects for unknown index(es) {', '.join(unknown)}; the indexes are {', '.join(self.items)}")
        if min(self.participant_sd, self.sentence_sd, self.rating_sd, self.item_sd, self.noise_sd) < 0:
            raise AnalysisError("standard deviations cannot be negative")

    def answer(self, effect, offsets, rng, size=None, scale=None) -> np.ndarray:
        """Answers on the scale (`scale`, default this model's): base + the method's effect + the
        other `offsets` + noise, rounded and clipped; the one rule the study's simulated
        participants (page by page) and `simulate_ratings` (a whole study at once) answer by."""
        low, high = scale or self.scale
        return np.clip(np.rint(self.base + effect + offsets + rng.normal(0, self.noise_sd, size)), low, high).astype(int)


def simulate_ratings(config: SimulationConfig | None = None, **overrides) -> pd.DataFrame:
    """A simulated study in the tidy responses format; `.attrs["settings"]` holds the config.

    >>> r = simulate_ratings(participants=4, seed=1)
    >>> len(r), r["participant"].nunique(), bool(r["score"].between(1, 5).all())
    (520, 4, True)
    """
    config = config or SimulationConfig()
    config = SimulationConfig(**{**asdict(config), **overrides})
    config.check()
    rng = np.random.default_rng(config.seed)
    methods = list(config.methods)
    n_p, per = config.participants, config.sentences_per_participant
    sentence_ids = [f"s{i + 1}" for i in range(config.sentences)]
    participant_offset = rng.normal(0, config.participant_sd, n_p)
    sentence_offset = rng.normal(0, config.sentence_sd, config.sentences)

    # every participant: `per` sentences (a rotating window, so sentences are used evenly), each
    # under every method; the order of the stimuli rotates with the participant
    stimuli = []
    for p in range(n_p):
        chosen = [(p * per + j) % config.sentences for j in range(per)]
        trials = [(s, m) for s in chosen for m in range(len(methods))]
        shift = p % len(trials)
        stimuli.append(trials[shift:] + trials[:shift])
    participant = np.repeat(np.arange(n_p), per * len(methods))
    sentence = np.array([s for trials in stimuli for s, _ in trials])
    method = np.array([m for trials in stimuli for _, m in trials])
    position = np.tile(np.arange(1, per * len(methods) + 1), n_p)

    spread = np.zeros(len(participant))  # each participant's own deviation for a method, where asked for
    if config.method_sd:
        deviation = rng.normal(0, 1, (n_p, len(methods))) * np.array([config.method_sd.get(m, 0.0) for m in methods])
        spread = deviation[participant, method]
    frames = []
    for index, n_items in config.items.items():
        items = range(n_items)
        effect = config.effects.get(index, {})
        shift = np.array([effect.get(m, 0.0) for m in methods])
        item_offset = rng.normal(0, config.item_sd, len(items))
        impression = rng.normal(0, config.rating_sd, len(method))
        offsets = (participant_offset[participant] + sentence_offset[sentence] + impression + spread)[:, None] \
            + item_offset[None, :]
        score = config.answer(shift[method][:, None], offsets, rng, size=(len(method), len(items)))
        n = len(method)
        frames.append(pd.DataFrame({
            "participant": np.repeat([f"P{p + 1:05d}" for p in range(n_p)], per * len(methods) * len(items)),
            "sentence_id": np.repeat(np.array(sentence_ids)[sentence], len(items)),
            "method": np.repeat(np.array(methods)[method], len(items)),
            "position": np.repeat(position, len(items)),
            "index": index,
            "item": np.tile([f"{index} {i + 1}" for i in items], n),
            "score": score.ravel(),
            "flipped": rng.random(n * len(items)) < config.flip_probability,
            "batch": "simulated",
        }))
    out = pd.concat(frames, ignore_index=True).sort_values(["participant", "position", "index"], kind="stable")
    out = out.reset_index(drop=True)
    out.attrs["settings"] = {"procedure": "simulated ratings", **asdict(config)}
    return out


def power_analysis(test: str = "anova", index: str = "anthropomorphism", pair: tuple[str, str] = ("proposed", "random"),
                   n_simulations: int = 200, alpha: float = 0.05, progress: bool = True,
                   config=None, design: str = "likert", **overrides) -> pd.DataFrame:
    """Power of a planned design by simulation: the share of simulated studies in which `test`
    is significant at `alpha` for `index`.

    test: "rm_anova" (the method effect, within participants, Greenhouse-Geisser corrected: the
    report's primary test), "paired" (the `pair` by the paired comparisons, Holm), "anova" (the
    paper's one-way ANOVA), "lsd" (the `pair` by Fisher's LSD) or "mixed" (the `pair`'s contrast
    in the mixed model). The simulations use seeds seed, seed + 1, ...
    Returns power with a 95% Clopper-Pearson interval and the settings.

    `design`: "likert" (the paper's, above) or a side-by-side design ("parallel",
    "appropriateness", "pairwise"): then the `pair` is separated by the design's own test
    (`analysis.planning.design_power`; `test` and `index` are not used), and `config` is an
    `analysis.DesignSimulation` (or made from `overrides`: effects, participants, pages, ...).

    >>> row = power_analysis(design="parallel", n_simulations=20, progress=False, participants=6,
    ...                      effects={"proposed": 70.0, "random": 40.0})
    >>> float(row["power"].iloc[0]), int(row["participants"].iloc[0])
    (1.0, 6)
    """
    if design != "likert":
        from dataclasses import replace

        from analysis.planning import DesignSimulation, design_power

        if config is None:
            config = DesignSimulation(design, **overrides)
        elif not isinstance(config, DesignSimulation) or config.design != design:
            raise AnalysisError(f"config: give an analysis.DesignSimulation of the {design} design (or none)")
        else:
            config = replace(config, **overrides)
        return design_power(config, pair, n_simulations, alpha, progress)
    from statsmodels.stats.proportion import proportion_confint
    from tqdm import tqdm

    from analysis.anova import anova_oneway, fisher_lsd
    from analysis.data import index_scores
    from analysis.mixed import mixed_model
    from analysis.repeated import paired_comparisons, rm_anova

    if test not in ("rm_anova", "paired", "anova", "lsd", "mixed"):
        raise AnalysisError(f"unknown test {test!r}; choose rm_anova, paired, anova, lsd or mixed")
    if n_simulations < 1:
        raise AnalysisError("n_simulations must be at least 1")
    config = SimulationConfig(**{**asdict(config or SimulationConfig()), **overrides})
    if index not in config.items:
        raise AnalysisError(f"unknown index {index!r}; the indexes are {', '.join(config.items)}")
    hits = 0
    for i in tqdm(range(n_simulations), desc=f"power ({test}, {index})", disable=not progress, leave=False):
        responses = simulate_ratings(config, seed=config.seed + i)
        scores = index_scores(responses[responses["index"] == index])
        if test == "rm_anova":
            p = float(rm_anova(scores)["p_gg"].iloc[0])
        elif test == "paired":
            table = paired_comparisons(scores)
            row = table[((table["A"] == pair[0]) & (table["B"] == pair[1])) | ((table["A"] == pair[1]) & (table["B"] == pair[0]))]
            p = float(row["p_holm"].iloc[0])
        elif test == "anova":
            p = float(anova_oneway(scores)["p"].iloc[0])
        elif test == "lsd":
            table = fisher_lsd(scores, alpha=alpha)
            row = table[((table["A"] == pair[0]) & (table["B"] == pair[1])) | ((table["A"] == pair[1]) & (table["B"] == pair[0]))]
            p = float(row["p"].iloc[0])
        else:
            table = mixed_model(scores, reference=pair[1])
            p = float(table.loc[table["term"] == f"method[{pair[0]}]", "p"].iloc[0])
        hits += p < alpha
    low, high = proportion_confint(hits, n_simulations, alpha=0.05, method="beta")
    out = pd.DataFrame([{"test": test, "index": index, "power": hits / n_simulations, "ci_low": low, "ci_high": high,
                         "n_simulations": n_simulations, "participants": config.participants}])
    out.attrs["settings"] = {"procedure": "power by simulation", "alpha": alpha, "pair": pair, **asdict(config)}
    return out
