"""The paper's Fig. 5: a strip of stick frames for one sentence, with distinctive words marked,
and the attention map (words x output frames) of the network for it."""

from __future__ import annotations

import numpy as np

from model.figures.stick import draw_stick, new_figure


def generation_figure(generation, marked_words: set[str] | None = None, n_frames_shown: int = 12, title: str = ""):
    """The stick-frame strip above the attention map, as a new figure (two panels, so no `ax=`);
    save it with `model.figures.save_figure(fig, prefix)`."""
    motion = generation.motion
    matrix, words = generation.attention_matrix(), generation.words
    marked = {w.lower() for w in (marked_words or set())}
    fig = new_figure(figsize=(12, 3 + 0.22 * len(words)))
    strip, heat = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1.2, max(1.0, 0.12 * len(words))]})
    frames = np.linspace(0, len(motion) - 1, n_frames_shown).round().astype(int)
    for i, f in enumerate(frames):
        draw_stick(strip, motion.poses[f], i * 3.0, 0.0, lw=1.8)
        strip.text(i * 3.0, -2.0, f"{f / motion.fps:.1f}s", ha="center", fontsize=7)
        dominant = int(matrix[:, f].argmax()) if matrix[:, f].any() else None
        if dominant is not None:
            word = words[dominant]
            strip.text(i * 3.0, 1.1, word, ha="center", fontsize=8,
                       color="#d62728" if word in marked else "#333333", weight="bold" if word in marked else None)
    strip.set_aspect("equal")
    strip.axis("off")
    heat.imshow(matrix, aspect="auto", cmap="Greys", interpolation="nearest")
    heat.set_yticks(range(len(words)))
    heat.set_yticklabels(words, fontsize=7)
    for label in heat.get_yticklabels():
        if label.get_text() in marked:
            label.set_color("#d62728")
            label.set_fontweight("bold")
    heat.set_xlabel(f"output frame ({motion.fps:g} fps)")
    heat.set_title("attention (words x output frames)", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
