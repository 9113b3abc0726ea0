"""The paper's Fig. 3: stick poses along each principal component, plus the mean pose."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from model.pca import PosePCA
from model.skeleton import BONES, NOSE, SIDE_COLOURS, bone_side


def draw_stick(ax, pose: np.ndarray, x0: float = 0.0, y0: float = 0.0, lw: float = 2.5) -> None:
    """One 8-joint pose (body coordinates, y up) drawn at (x0, y0) with the side colours."""
    for bone in BONES:
        a, b = pose[bone[0]], pose[bone[1]]
        ax.plot([x0 + a[0], x0 + b[0]], [y0 + a[1], y0 + b[1]], color=SIDE_COLOURS[bone_side(bone)],
                lw=lw, solid_capstyle="round")
    ax.plot(x0 + pose[NOSE, 0], y0 + pose[NOSE, 1], "o", color=SIDE_COLOURS["centre"], ms=lw * 2)


def save_figure(fig, out_prefix: str | Path, dpi: int = 150) -> list[Path]:
    """Write `<prefix>.png` and `<prefix>.pdf` and close the figure."""
    import matplotlib.pyplot as plt

    out_prefix = Path(out_prefix)
    out_prefix.parent.mkdir(parents=True, exist_ok=True)
    paths = [out_prefix.with_suffix(".png"), out_prefix.with_suffix(".pdf")]
    for path in paths:
        fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return paths


def pca_figure(pca: PosePCA, out_prefix: str | Path, sigmas=(-2, -1, 0, 1, 2)) -> list[Path]:
    """Write `<prefix>.png` and `<prefix>.pdf`: component k varied by `sigmas` standard deviations
    (columns: components, rows: values), and the mean pose on the right."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = pca.n_components
    std = np.sqrt(pca.explained_variance)
    fig, ax = plt.subplots(figsize=(1.3 * (k + 1.5), 1.6 * len(sigmas) + 0.8))
    step_x, step_y = 3.2, 3.0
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
    fig.suptitle(f"PCA subspace of upper-body poses: {k} components explain {total:.2f}% of the variance", fontsize=9)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return save_figure(fig, out_prefix, dpi=150)
