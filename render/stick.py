"""Stick figures like the paper's stimuli: the 8-joint upper body as thick coloured limbs (one
colour per side, the same in every video), a head, a neutral background; a fixed scale and
placement so that methods compare side by side. Frames are numpy RGB arrays (drawn with Pillow).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.skeleton import BONES, NECK, NOSE, SIDE_COLOURS, bone_side

BACKGROUND = (235, 235, 230)


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    return tuple(int(hex_colour[i : i + 2], 16) for i in (1, 3, 5))


@dataclass(frozen=True)
class StickStyle:
    size: tuple[int, int] = (640, 480)  # width, height in pixels
    shoulder_px: float = 0.0  # pixels per shoulder width; 0: a third of the height
    neck_at: tuple[float, float] = (0.5, 0.38)  # neck position as a share of width, height
    line_px: float = 0.0  # limb thickness; 0: a tenth of the shoulder width
    subtitles: bool = False  # off by default, as in the paper

    def scale(self) -> float:
        return self.shoulder_px or self.size[1] / 3.0

    def thickness(self) -> int:
        return max(2, round(self.line_px or self.scale() / 10.0))


def to_pixels(poses: np.ndarray, style: StickStyle = StickStyle()) -> np.ndarray:
    """Body coordinates (T, 8, 2+) -> pixel coordinates (T, 8, 2), y down."""
    width, height = style.size
    x = style.neck_at[0] * width + style.scale() * poses[..., 0]
    y = style.neck_at[1] * height - style.scale() * poses[..., 1]
    return np.stack([x, y], axis=-1)


def draw_frame(pixels: np.ndarray, style: StickStyle = StickStyle(), text: str = "") -> np.ndarray:
    """One frame (H, W, 3) uint8 from one pose in pixels (8, 2)."""
    from PIL import Image, ImageDraw

    image = Image.new("RGB", style.size, BACKGROUND)
    draw = ImageDraw.Draw(image)
    width = style.thickness()
    for bone in BONES:
        if bone == (NECK, NOSE):
            continue
        a, b = pixels[bone[0]], pixels[bone[1]]
        colour = _rgb(SIDE_COLOURS[bone_side(bone)])
        draw.line([tuple(a), tuple(b)], fill=colour, width=width)
        for point in (a, b):  # round joints
            draw.ellipse([point[0] - width / 2, point[1] - width / 2, point[0] + width / 2, point[1] + width / 2], fill=colour)
    head = _rgb(SIDE_COLOURS["centre"])
    draw.line([tuple(pixels[NECK]), tuple(pixels[NOSE])], fill=head, width=width)
    radius = 0.22 * style.scale()
    cx, cy = pixels[NOSE]
    draw.ellipse([cx - radius, cy - radius, cx + radius, cy + radius], outline=head, width=max(2, width // 2))
    if style.subtitles and text:
        draw.text((10, style.size[1] - 24), text, fill=(20, 20, 20))
    return np.asarray(image)


def render_frames(poses: np.ndarray, style: StickStyle = StickStyle(), text: str = ""):
    """Frames for every pose, one at a time (a generator: nothing is held in memory)."""
    pixels = to_pixels(poses, style)
    for p in pixels:
        yield draw_frame(p, style, text)
