"""The paper's Fig. 3: stick poses along each principal component, plus the mean pose."""

from __future__ import annotations

import numpy as np

from model.figures.stick import draw_stick, new_figure
from model.pca import PosePCA


def pca_figure(pca: PosePCA, sigmas=(-2, -1, 0, 1, 2), ax=None):
    """Component k varied by `sigmas` standard deviations (columns: components, rows: values), and
    the mean pose on the right. Draws on `ax` when given, else on a new figure; returns the figure
    (save it with `model.figures.save_figure(fig, prefix)`)."""
    k = pca.n_components
    step_x, step_y = 3.2, 3.0
    # the labels above the top row and left of the first column are inside the drawing's limits
    xlim = (-0.65 * step_x - 1.2, (k + 0.6) * step_x + 1.2)
    ylim = (-(len(sigmas) - 1) * step_y - 1.8, 2.3)
    if ax is None:
        width = 1.3 * (k + 1.5)  # inches; the height keeps the sticks' aspect without empty bands
        fig = new_figure(figsize=(width, width * (ylim[1] - ylim[0]) / (xlim[1] - xlim[0]) + 0.2))
        ax = fig.add_subplot()
    fig = ax.figure
    std = np.sqrt(pca.explained_variance)
    for c in range(k):
        for r, s in enumerate(sigmas):
            z = np.zeros(k)
            z[c] = s * std[c]
            draw_stick(ax, pca.inverse_transform(z), c * step_x, -r * step_y, lw=1.6)
        ax.text(c * step_x, 1.3, f"PC{c + 1}\n{100 * pca.explained_variance_ratio[c]:.1f}%", ha="center", fontsize=8)
    mid = (len(sigmas) - 1) / 2
    draw_stick(ax, pca.inverse_transform(np.zeros(k)), (k + 0.6) * step_x, -mid * step_y, lw=1.6)
    ax.text((k + 0.6) * step_x, -mid * step_y + 1.3, "mean", ha="center", fontsize=8)
    for r, s in enumerate(sigmas):
        ax.text(-0.65 * step_x, -r * step_y - 0.4, f"{s:+g}σ" if s else "0", ha="right", fontsize=8)
    total = 100 * pca.explained_variance_ratio.sum()
    ax.set_title(f"PCA subspace of upper-body poses: {k} components explain {total:.2f}% of the variance", fontsize=9)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    return fig
