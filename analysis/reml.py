"""The profiled REML criterion (Bates et al. 2015, lme4), shared by the mixed models: a model's
profile gives `solve(theta)` -> (..., the penalised residual sum of squares r2, log det of the
random effects' system) and its rows n and fixed effects k; the criterion is
log det + (n - k) (1 + log(2 pi r2 / (n - k)))."""

from __future__ import annotations

import math

import numpy as np

__all__: list[str] = []  # the mixed models' own


class ProfiledREML:
    """A profile's REML criterion at theta (inf where the system is numerically singular: far out,
    never the optimum)."""

    n: int
    k: int

    def reml(self, theta) -> float:
        try:
            _, _, _, r2, logdet = self.solve(theta)
        except np.linalg.LinAlgError:
            return math.inf
        dof = self.n - self.k
        return logdet + dof * (1 + math.log(2 * math.pi * r2 / dof))
