"""The paper's figures: Fig. 3 (`pca_poses`), Fig. 5 (`attention`) and the stick drawing both use.
Each returns a `matplotlib.figure.Figure`; `save_figure` writes PNG and PDF."""

from model.figures.stick import save_figure

__all__ = ["save_figure"]
