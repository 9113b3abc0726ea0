"""How training judges an epoch beyond its validation loss (`TrainConfig.select`).

The validation MSE prefers damped motion, so the epoch kept is chosen by how the motion compares
with people's. Two judges:

- `ValidationWindows` (`--select val_fgd`): the validation windows, each seeded with its true
  poses, as training sees them; FGD on an autoencoder fitted to training windows. Cheap, but it
  does not see the chunked generation.
- `ValidationClips` (`--select val_clip_fgd`): whole validation clips generated as
  `gesture-study evaluate` generates them (chunk after chunk, each seeded by the one before),
  judged by the same feature model and gesture classifier as `gesture-study evaluate --split val`.
  On the default corpus the window FGD and the clip FGD disagree (an epoch with window FGD 0.84
  had a clip semantic check of 0.51 against 0.60), so this is the judge that picks what a study
  shows.
"""

from __future__ import annotations

import numpy as np
import torch


class ValidationWindows:
    """FGD and mean acceleration of the validation windows the network generates, against their
    ground truth. The FGD features come from `model.evaluation.metrics.MotionAutoencoder` fitted
    once on training windows (the m generated frames of each)."""

    def __init__(self, data, config, fit_windows: int = 8000):
        from model.evaluation.feature_model import MotionAutoencoder

        self.data, self.config, n = data, config, config.window.n_seed
        rng = np.random.default_rng(config.seed)
        train = data.train.poses[rng.permutation(len(data.train))[:fit_windows], n:].numpy()
        self.autoencoder = MotionAutoencoder(seed=config.seed).fit(self._poses(train))
        self.truth = self._poses(data.val.poses[:, n:].numpy())
        self.truth_features = self.autoencoder.features(self.truth)
        self.truth_acceleration = float(np.abs(np.diff(self.truth, 2, axis=1)).mean())

    def _poses(self, pca_windows: np.ndarray) -> np.ndarray:
        b, t, d = pca_windows.shape
        return self.data.pca.inverse_transform(pca_windows.reshape(b * t, d)).reshape(b, t, -1)

    @torch.no_grad()
    def __call__(self, model, device, contents=None) -> dict:
        """`contents` (the clip judge's) is not needed here: the windows run on `model` itself."""
        from model.evaluation.numerical import frechet_distance

        model.eval()
        n, outputs = self.config.window.n_seed, []
        for start in range(0, len(self.data.val), 256):
            words, lengths, poses = self.data.val.take(torch.arange(start, min(start + 256, len(self.data.val))), device)
            outputs.append(model(words, lengths, poses)[0][:, n:].cpu().numpy())
        generated = self._poses(np.concatenate(outputs))
        acceleration = float(np.abs(np.diff(generated, 2, axis=1)).mean())
        return {"val_fgd": frechet_distance(self.truth_features, self.autoencoder.features(generated)),
                "val_acceleration_ratio": acceleration / self.truth_acceleration}


class ValidationClips:
    """FGD, acceleration ratio and semantic check of the whole validation clips, generated from the
    epoch's checkpoint contents as `gesture-study evaluate --split val` generates and judges them
    (`model.evaluation.harness.SplitJudge`, fitted once)."""

    def __init__(self, location, corpus, seed: int = 0):
        from model.evaluation.harness import SplitJudge

        # the evaluation's seed (0 by default), not the run's: runs of any seed are judged alike
        self.judge = SplitJudge(location, corpus, "val", seed)

    def __call__(self, model, device, contents) -> dict:
        """`contents()`: the epoch's checkpoint contents, made only when a judge needs them."""
        from model.seq2seq.generate import GestureGenerator

        generator = GestureGenerator("epoch", loaded=contents())
        result = self.judge.evaluate({"proposed": lambda clip, rng: generator.generate(clip.transcript,
                                                                                         clip.motion.duration).poses},
                                     progress=False)
        row = result.rows["proposed"]
        return {"val_clip_fgd": row["fgd"], "val_clip_acceleration_ratio": row["acceleration_ratio"],
                "val_clip_semantic": row["semantic"]}
