"""Simulated studies of the field's other designs, and their power by simulation: how many
participants a parallel-slider, matched/mismatched or pairwise study needs to separate two methods.

Each design's answers come from one plain model (its `answer` function below, which the study's
simulated participants use too, page by page), with the spreads stated in `DesignSimulation`:
- parallel: a 0-100 rating = the method's mean + the participant's offset + the page's offset +
  noise, rounded to whole points and clipped to 0-100 (as a slider gives them);
- appropriateness: an answer -2..2 for the matched video = the method's latent mean + the
  participant's offset + noise, rounded and clipped (so a method's MAS is a little nearer 0 than
  its latent mean: `true_effects` computes the MAS it implies);
- pairwise: each judgement by the Bradley-Terry model on the methods' log-strengths, with a share
  of "none" answers.
A design's model is its analysis's `answers` (`analysis.designs.AnswerModel`), found by name.

>>> config = DesignSimulation("parallel", effects={"proposed": 60.0, "random": 50.0}, participants=6, pages=4)
>>> table = simulate_design(config)
>>> len(table), sorted(table.columns)
(48, ['method', 'participant', 'score', 'sentence_id'])
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import pandas as pd

from analysis.designs import AnswerModel, analysis_names, get_analysis
from analysis.errors import AnalysisError

__all__ = [  # what `analysis` offers of this module
    "DesignSimulation", "design_power", "participants_needed", "simulate_design", "true_effects"]


def parallel_answers(config: DesignSimulation, means, person, page, rng) -> np.ndarray:
    """0-100 ratings, whole points: the method's mean + the participant's and the page's offsets + noise."""
    offsets = config.participant_sd * np.asarray(person) + config.page_sd * np.asarray(page)
    noise = rng.normal(0, config.noise_sd, np.broadcast_shapes(np.shape(means), offsets.shape))
    return np.clip(np.rint(means + offsets + noise), 0, 100).astype(int)


def appropriateness_answers(config: DesignSimulation, means, person, page, rng) -> np.ndarray:
    """An answer -2..2 for the matched video: the method's latent mean + the participant's offset + noise."""
    offset = config.participant_sd * np.asarray(person)  # the page's offset is not used: it only broadcasts
    noise = rng.normal(0, config.noise_sd, np.broadcast_shapes(np.shape(means), offset.shape, np.shape(page)))
    return np.clip(np.rint(means + offset + noise), -2, 2).astype(int)


def pairwise_answers(config: DesignSimulation, means, person, page, rng) -> np.ndarray:
    """Which of a page's two videos is preferred (`means`' last axis: their log-strengths): 0 the
    first, 1 the second (Bradley-Terry), -1 neither (on `config.no_preference` of the pages)."""
    means = np.asarray(means, dtype=float)
    first = 1 / (1 + np.exp(means[..., 1] - means[..., 0]))
    none = rng.random(first.shape) < config.no_preference
    return np.where(none, -1, np.where(rng.random(first.shape) < first, 0, 1))


def rating_table(config: DesignSimulation) -> pd.DataFrame:
    """A study where every participant answers `pages` pages of every method (parallel: the methods
    of a page on one screen): participant, sentence_id, method and the design's measure."""
    rng = _rng(config)
    methods, means = list(config.effects), np.array(list(config.effects.values()), dtype=float)
    people = [f"SIM{p:04d}" for p in range(config.participants)]
    person = rng.standard_normal((config.participants, 1, 1))
    page = rng.standard_normal((1, config.pages, 1))
    values = config.model.answer(config, means, person, page, rng)
    return pd.DataFrame({"participant": np.repeat(people, config.pages * len(methods)),
                         "sentence_id": np.tile(np.repeat([f"s{k}" for k in range(config.pages)], len(methods)),
                                                config.participants),
                         "method": np.tile(methods, config.participants * config.pages),
                         get_analysis(config.design).measure: values.ravel()})


def pairwise_table(config: DesignSimulation) -> pd.DataFrame:
    """A study where every participant judges every pair of methods `pages` times, each side at
    random: participant, method_a (left), method_b (right), preferred (a method or "none")."""
    rng = _rng(config)
    methods = list(config.effects)
    pairs = np.array([(i, j) for i in range(len(methods)) for j in range(i + 1, len(methods))])
    shape = (config.participants, config.pages, len(pairs))
    swap = rng.random(shape) < 0.5
    left = np.where(swap, pairs[:, 1], pairs[:, 0])
    right = np.where(swap, pairs[:, 0], pairs[:, 1])
    strengths = np.array(list(config.effects.values()), dtype=float)
    chosen = config.model.answer(config, np.stack([strengths[left], strengths[right]], axis=-1), 0.0, 0.0, rng)
    names = np.array(methods + ["none"])
    preferred = np.where(chosen == 0, left, np.where(chosen == 1, right, len(methods)))
    return pd.DataFrame({"participant": np.repeat([f"SIM{p:04d}" for p in range(config.participants)],
                                                  config.pages * len(pairs)),
                         "method_a": names[left.ravel()], "method_b": names[right.ravel()],
                         "preferred": names[preferred.ravel()]})


def _rng(config: DesignSimulation) -> np.random.Generator:
    return np.random.default_rng([config.seed, zlib.crc32(config.design.encode())])


@dataclass
class DesignSimulation:
    design: str  # a design whose analysis simulates its pages: "parallel", "appropriateness", "pairwise"
    effects: dict = field(default_factory=dict)  # method -> its mean (see the module); empty: the design's defaults
    participants: int = 30
    pages: int = 8  # per participant: parallel, pages of every method; appropriateness, pages per method;
    #                 pairwise, rounds of every pair
    participant_sd: float | None = None  # None: the design's default (parallel 8 points, appropriateness 0.3)
    page_sd: float = 5.0  # parallel: how much a segment's pages differ (slider points)
    noise_sd: float | None = None  # None: the design's default (parallel 15 points, appropriateness 1.1)
    no_preference: float = 0.1  # pairwise: the share of "none" answers
    seed: int = 0

    def __post_init__(self):
        simulated = simulated_designs()
        if self.design not in simulated:
            raise AnalysisError(f"unknown design {self.design!r}; choose {', '.join(simulated)}")
        defaults = self.model.defaults
        self.effects = dict(self.effects or defaults["effects"])
        self.participant_sd = defaults["participant_sd"] if self.participant_sd is None else self.participant_sd
        self.noise_sd = defaults["noise_sd"] if self.noise_sd is None else self.noise_sd
        if self.participants < 1 or self.pages < 1 or len(self.effects) < 2:
            raise AnalysisError("a simulated study needs a participant, a page and two methods")
        if min(self.participant_sd, self.page_sd, self.noise_sd) < 0 or not 0 <= self.no_preference < 1:
            raise AnalysisError("standard deviations cannot be negative, and no_preference is a share below 1")

    @property
    def model(self) -> AnswerModel:
        """The design's answer model (its analysis's `answers`)."""
        return get_analysis(self.design).answers

    def answers(self, methods: list[str], person, page, rng) -> np.ndarray:
        """The answers to one page showing `methods` (a method without an effect: the design's
        unnamed one), for a participant and a page with standard-normal offsets `person`, `page`."""
        means = np.array([self.effects.get(m, self.model.unnamed) for m in methods], dtype=float)
        return self.model.answer(self, means, person, page, rng)


def simulated_designs() -> list[str]:
    """The designs `DesignSimulation` simulates: those whose answer model answers pages."""
    models = ((name, get_analysis(name).answers) for name in analysis_names())
    return [name for name, model in models if model is not None and model.answer is not None]


def simulate_design(config: DesignSimulation) -> pd.DataFrame:
    """One simulated study's tidy table, as the design's analysis reads it (`analysis.parallel`,
    `analysis.appropriateness`, `analysis.preference`)."""
    return config.model.table(config)


def true_effects(config: DesignSimulation, draws: int = 400_000) -> dict:
    """What each method's effect is in the design's own measure: the mean rating (parallel), the
    MAS (appropriateness) or the log-strength (pairwise) the model implies, by a large draw."""
    if config.model.answer is pairwise_answers:  # its effects are already in its measure
        return dict(config.effects)
    rng = np.random.default_rng(12345)
    person, page = rng.standard_normal(draws), rng.standard_normal(draws)
    return {m: float(config.model.answer(config, np.array(mean), person, page, rng).mean())
            for m, mean in config.effects.items()}


def design_power(config: DesignSimulation, pair: tuple[str, str], n_simulations: int = 200, alpha: float = 0.05,
                 progress: bool = True) -> pd.DataFrame:
    """The share of simulated studies in which `pair` is separated at `alpha` (Holm-corrected
    over every pair of the study's methods, as the design's analysis reports it): the per-page
    Wilcoxon tests (parallel), Mann-Whitney on the answers (appropriateness), the binomial test
    of the pair (pairwise). Seeds seed, seed + 1, ...; power with a 95% Clopper-Pearson interval,
    the true difference the pair's effects imply, and the settings."""
    from statsmodels.stats.proportion import proportion_confint
    from tqdm import tqdm

    if any(m not in config.effects for m in pair) or pair[0] == pair[1]:
        raise AnalysisError(f"pair {pair}: two of the simulated methods ({', '.join(config.effects)})")
    if n_simulations < 1:
        raise AnalysisError("n_simulations must be at least 1")
    hits = 0
    for k in tqdm(range(n_simulations), desc=f"power ({config.design}, {config.participants} participants)",
                  disable=not progress, leave=False):
        table = config.model.test(simulate_design(replace(config, seed=config.seed + k)))
        row = table[((table["A"] == pair[0]) & (table["B"] == pair[1])) | ((table["A"] == pair[1]) & (table["B"] == pair[0]))]
        hits += bool(row["p_holm"].iloc[0] < alpha)
    low, high = proportion_confint(hits, n_simulations, alpha=0.05, method="beta")
    effects = true_effects(config)
    out = pd.DataFrame([{"design": config.design, "participants": config.participants, "pages": config.pages,
                         "power": hits / n_simulations, "ci_low": low, "ci_high": high, "n_simulations": n_simulations,
                         "difference": effects[pair[0]] - effects[pair[1]]}])
    out.attrs["settings"] = {"procedure": "power by simulation", "alpha": alpha, "pair": pair,
                             "correction": "Holm over every pair of the simulated methods", **asdict(config)}
    return out


def participants_needed(config: DesignSimulation, pair: tuple[str, str], target: float = 0.8,
                        counts=(4, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60, 80), n_simulations: int = 200,
                        alpha: float = 0.05, progress: bool = True) -> pd.DataFrame:
    """Power at each participant count in `counts` (ascending), stopping at the first that reaches
    `target`; the last row's `participants` is the answer (`reached` says whether any did)."""
    rows = []
    for count in counts:
        row = design_power(replace(config, participants=count), pair, n_simulations, alpha, progress)
        rows.append(row)
        if row["power"].iloc[0] >= target:
            break
    out = pd.concat(rows, ignore_index=True)
    out["reached"] = out["power"] >= target
    out.attrs["settings"] = {**rows[-1].attrs["settings"], "target": target, "counts": list(counts)}
    return out
