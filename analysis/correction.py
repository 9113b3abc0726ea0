"""Holm's step-down correction of a family of p-values, the one every pairwise table reports.

Written out rather than taken from statsmodels' `multipletests(method="holm")`, which gives the
same numbers but runs a full garbage collection on every call: about 0.1 s in an interpreter that
holds a study's tables, which was most of the time of a simulated study in a power analysis.

>>> holm([0.01, 0.04, 0.03]).round(3).tolist()
[0.03, 0.06, 0.06]
"""

from __future__ import annotations

import numpy as np


def holm(p_values) -> np.ndarray:
    """Holm-adjusted p-values in the order given: the k-th smallest of m is multiplied by
    m - k + 1, kept from falling below the one before it, and capped at 1 (R's
    `p.adjust(p, "holm")`)."""
    p = np.asarray(p_values, dtype=float)
    if p.ndim != 1:
        raise ValueError("holm takes one family of p-values (a 1-D sequence)")
    order = np.argsort(p, kind="stable")
    stepped = np.maximum.accumulate(p[order] * np.arange(len(p), 0, -1))
    adjusted = np.empty_like(p)
    adjusted[order] = np.minimum(stepped, 1.0)
    return adjusted
