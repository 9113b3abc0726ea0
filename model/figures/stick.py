"""What both figures share: one 8-joint stick pose drawn on matplotlib axes with the side
colours, new figures that touch no global state, and writing a figure as PNG and PDF.

Figures are `matplotlib.figure.Figure` objects, not pyplot's: making one neither switches the
process's backend nor registers it with pyplot, so a notebook shows the returned figure inline
and a script may save it, or both.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.skeleton import BONES, NOSE, SIDE_COLOURS, bone_side


def new_figure(**kwargs):
    """A `Figure` with its Agg canvas (`Figure(**kwargs)`), not registered with pyplot."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def draw_stick(ax, pose: np.ndarray, x0: float = 0.0, y0: float = 0.0, lw: float = 2.5) -> None:
    """One 8-joint pose (body coordinates, y up) drawn at (x0, y0) with the side colours."""
    for bone in BONES:
        a, b = pose[bone[0]], pose[bone[1]]
        ax.plot([x0 + a[0], x0 + b[0]], [y0 + a[1], y0 + b[1]], color=SIDE_COLOURS[bone_side(bone)],
                lw=lw, solid_capstyle="round")
    ax.plot(x0 + pose[NOSE, 0], y0 + pose[NOSE, 1], "o", color=SIDE_COLOURS["centre"], ms=lw * 2)


def save_figure(fig, out_prefix: str | Path, dpi: int = 150) -> list[Path]:
    """Write `<prefix>.png` and `<prefix>.pdf`; returns the two paths."""
    from core.paths import atomic_output, with_suffix

    paths = [with_suffix(out_prefix, ".png"), with_suffix(out_prefix, ".pdf")]
    for path in paths:
        with atomic_output(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=path.suffix[1:])
    return paths
