"""Small helpers the tests share."""

import numpy as np


def colour_share(image: np.ndarray, rgb, tolerance: int = 30) -> float:
    """Share of pixels within `tolerance` of a colour."""
    return float(np.mean(np.all(np.abs(image.astype(int) - np.array(rgb)) <= tolerance, axis=-1)))
