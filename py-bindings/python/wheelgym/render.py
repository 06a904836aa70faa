"""rgb_array rendering of LineFollow envs: the course, the robot and its rulers.

Drawn with Pillow (a light, fast rasterizer); ``pip install pillow`` (or ``wheelgym[render]``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _pil():
    try:
        from PIL import Image, ImageDraw
    except ImportError as e:  # pragma: no cover - exercised only without Pillow
        raise ImportError("rendering needs Pillow: pip install pillow (or wheelgym[render])") from e
    return Image, ImageDraw


def render_env(info: dict[str, Any], size: int = 480, view: float | None = None) -> np.ndarray:
    """An ``(size, size, 3)`` uint8 image of one env from ``Batch.render_info``.

    ``view`` is the width of the shown square in metres; ``None`` frames the whole course.
    """
    image_cls, draw_cls = _pil()
    course = np.asarray(info["course"], dtype=np.float64)
    x, y, psi = info["x"], info["y"], info["heading"]
    if view is None:
        lo = np.minimum(course.min(axis=0), [x, y])
        hi = np.maximum(course.max(axis=0), [x, y])
        centre = 0.5 * (lo + hi)
        span = float(max(hi - lo)) * 1.1 + 0.6
    else:
        centre, span = np.array([x, y]), float(view)
    scale = size / span

    def px(p: np.ndarray | tuple[float, float]) -> tuple[float, float]:
        return ((p[0] - centre[0]) * scale + size / 2, size / 2 - (p[1] - centre[1]) * scale)

    img = image_cls.new("RGB", (size, size), (246, 246, 240))
    d = draw_cls.Draw(img)
    line_w = max(2, int(0.02 * scale))
    pts = [px(p) for p in course]
    if info.get("course_closed"):
        pts.append(pts[0])
    d.line(pts, fill=(40, 40, 40), width=line_w, joint="curve")

    # The platform: a rectangle around the axle, the wheels as dark bars.
    l, r = info["half_track"], info["wheel_radius"]
    c, s = math.cos(psi), math.sin(psi)

    def body(u: float, v: float) -> tuple[float, float]:
        return px((x + u * c - v * s, y + u * s + v * c))

    front, back = max(0.1, 1.2 * r), -max(0.25, 3.0 * abs(info.get("com_offset", 0.1)))
    d.polygon([body(front, l), body(front, -l), body(back, -l), body(back, l)], fill=(70, 130, 200), outline=(20, 50, 90))
    for side in (l, -l):
        d.line([body(-r, side), body(r, side)], fill=(15, 15, 15), width=max(3, int(0.035 * scale)))
    d.ellipse([body(0, 0)[0] - 3, body(0, 0)[1] - 3, body(0, 0)[0] + 3, body(0, 0)[1] + 3], fill=(255, 255, 255))

    for a, b, hit in info["rulers"]:
        d.line([px(a), px(b)], fill=(230, 120, 20), width=max(2, int(0.012 * scale)))
        if hit is not None:
            h = px(hit)
            d.ellipse([h[0] - 4, h[1] - 4, h[0] + 4, h[1] + 4], fill=(220, 30, 30))
    return np.asarray(img, dtype=np.uint8)


def tile(images: list[np.ndarray]) -> np.ndarray:
    """Images of equal size tiled in a near-square grid."""
    n = len(images)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    h, w, ch = images[0].shape
    out = np.full((rows * h, cols * w, ch), 255, dtype=np.uint8)
    for k, im in enumerate(images):
        i, j = divmod(k, cols)
        out[i * h : (i + 1) * h, j * w : (j + 1) * w] = im
    return out
