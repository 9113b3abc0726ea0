"""Stick figures like the paper's stimuli: the 8-joint upper body as thick coloured limbs (one
colour per side, the same in every video), a head, a neutral background; a fixed scale and
placement so that methods compare side by side. Frames are numpy RGB arrays (drawn with Pillow).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.skeleton import L_ELBOW, L_SHOULDER, L_WRIST, NECK, NOSE, R_ELBOW, R_SHOULDER, R_WRIST, SIDE_COLOURS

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


class StickPainter:
    """Draws frames into one reused image: three polylines (arms through the shoulders, the neck)
    and the head, with rounded joints; about a third of a millisecond a frame at 640x480."""

    def __init__(self, style: StickStyle = StickStyle()):
        from PIL import Image, ImageDraw

        self.style = style
        self.background = Image.new("RGB", style.size, BACKGROUND)
        self.image = self.background.copy()
        self.draw = ImageDraw.Draw(self.image)
        self.width = style.thickness()
        self.colours = {side: _rgb(c) for side, c in SIDE_COLOURS.items()}

    def paint(self, pixels: np.ndarray, text: str = "") -> bytes:
        """One frame as raw RGB bytes (H x W x 3) from one pose in pixels (8, 2)."""
        self.image.paste(self.background)
        p = [tuple(map(float, q)) for q in pixels]
        w, draw = self.width, self.draw
        draw.line([p[NECK], p[R_SHOULDER], p[R_ELBOW], p[R_WRIST]], fill=self.colours["right"], width=w, joint="curve")
        draw.line([p[NECK], p[L_SHOULDER], p[L_ELBOW], p[L_WRIST]], fill=self.colours["left"], width=w, joint="curve")
        head = self.colours["centre"]
        draw.line([p[NECK], p[NOSE]], fill=head, width=w)
        r = 0.22 * self.style.scale()
        draw.ellipse([p[NOSE][0] - r, p[NOSE][1] - r, p[NOSE][0] + r, p[NOSE][1] + r], outline=head, width=max(2, w // 2))
        for end, side in ((R_WRIST, "right"), (L_WRIST, "left")):  # round hands
            draw.ellipse([p[end][0] - w / 2, p[end][1] - w / 2, p[end][0] + w / 2, p[end][1] + w / 2], fill=self.colours[side])
        if self.style.subtitles and text:
            draw.text((10, self.style.size[1] - 24), text, fill=(20, 20, 20))
        return self.image.tobytes()


def draw_frame(pixels: np.ndarray, style: StickStyle = StickStyle(), text: str = "") -> np.ndarray:
    """One frame (H, W, 3) uint8 from one pose in pixels (8, 2)."""
    frame = StickPainter(style).paint(pixels, text)
    return np.frombuffer(frame, np.uint8).reshape(style.size[1], style.size[0], 3)


def render_frames(poses: np.ndarray, style: StickStyle = StickStyle(), text: str = ""):
    """Raw RGB frames (bytes) for every pose, one at a time: nothing is held in memory."""
    painter = StickPainter(style)
    for p in to_pixels(poses, style):
        yield painter.paint(p, text)
