"""``rgb_array`` rendering of any wheelgym environment.

Every task describes what to draw of one env as a *scene* (``env-core/src/scene.rs``): panels
side by side, each a square view of the plane (x right, y up) with polylines, polygons,
circles, markers, text and oriented bodies, in metres. The scene comes from the native batch
as JSON, unchanged whether the batch runs in this process or in an env server, and
:func:`draw_scene` draws any of them. Drawn with Pillow (``pip install pillow``, or
``wheelgym[render]``).
"""

from __future__ import annotations

import json
import math
from typing import Any, Sequence

import numpy as np

from .errors import ConfigError

#: Smallest and largest ``render_size`` (pixels per panel side).
MIN_RENDER_SIZE = 16
MAX_RENDER_SIZE = 4096
#: Most envs tiled in one image (``render_envs``).
MAX_RENDER_ENVS = 256
#: Most pixels of one tiled image (about 200 MB of RGB).
MAX_RENDER_PIXELS = 1 << 26


def check_render_size(size: Any) -> int:
    """``size`` as an int in ``[MIN_RENDER_SIZE, MAX_RENDER_SIZE]``, or a ``ConfigError``."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not MIN_RENDER_SIZE <= size <= MAX_RENDER_SIZE:
        raise ConfigError(f"render_size: expected an integer in [{MIN_RENDER_SIZE}, {MAX_RENDER_SIZE}] (pixels), got {size!r}")
    return int(size)


def check_render_envs(envs: Sequence[int] | int, num_envs: int, size: int) -> list[int]:
    """``envs`` as a list of env indices in ``[0, num_envs)`` whose tiled image at ``size``
    stays within ``MAX_RENDER_PIXELS``, or a ``ConfigError``."""
    items = [envs] if isinstance(envs, (int, np.integer)) and not isinstance(envs, bool) else envs
    try:
        out = [int(i) for i in items if isinstance(i, (int, np.integer)) and not isinstance(i, bool)]
        complete = len(out) == len(items)
    except TypeError:
        complete = False
    if not complete or not out:
        raise ConfigError(f"render_envs: expected an env index or a non-empty list of them, got {envs!r}")
    bad = [i for i in out if not 0 <= i < num_envs]
    if bad:
        raise ConfigError(f"render_envs: index {bad[0]} out of range for {num_envs} envs")
    if len(out) > MAX_RENDER_ENVS or len(out) * size * size > MAX_RENDER_PIXELS:
        raise ConfigError(
            f"render_envs: {len(out)} tiles of {size}x{size} pixels exceed the limit of {MAX_RENDER_ENVS} tiles "
            f"and {MAX_RENDER_PIXELS} pixels; render fewer envs or a smaller render_size"
        )
    return out


def _pil():
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError as e:  # pragma: no cover - exercised only without Pillow
        raise ImportError("rendering needs Pillow: pip install pillow (or wheelgym[render])") from e
    return Image, ImageDraw, ImageFont


def scene_of(batch: Any, index: int) -> dict[str, Any]:
    """The scene of env ``index`` of a native batch (in-process or server) as a dict."""
    return json.loads(batch.scene_json(int(index)))


def draw_scene(scene: dict[str, Any], size: int = 480) -> np.ndarray:
    """An ``(size, size * panels, 3)`` uint8 image of a scene."""
    image_cls, draw_cls, font_mod = _pil()
    panels = scene["panels"]
    img = image_cls.new("RGB", (size * len(panels), size), (255, 255, 255))
    d = draw_cls.Draw(img)
    for k, panel in enumerate(panels):
        _Panel(d, font_mod, panel, size, k * size).draw()
    return np.asarray(img, dtype=np.uint8)


def render(batch: Any, index: int, size: int = 480) -> np.ndarray:
    """The image of env ``index`` of a native batch."""
    return draw_scene(scene_of(batch, index), size)


class _Panel:
    """Draws one panel's shapes into its square of the image."""

    def __init__(self, d: Any, font_mod: Any, panel: dict[str, Any], size: int, x0: int) -> None:
        self.d, self.font_mod, self.panel, self.size, self.x0 = d, font_mod, panel, size, x0
        self.cx, self.cy = panel["centre"]
        self.scale = size / float(panel["width"])

    def px(self, p: Sequence[float]) -> tuple[float, float]:
        s, h = self.scale, self.size / 2
        return ((p[0] - self.cx) * s + h + self.x0, h - (p[1] - self.cy) * s)

    def width(self, stroke: dict[str, Any]) -> int:
        return max(int(stroke["min_px"]), int(stroke["width"] * self.scale))

    def draw(self) -> None:
        bg = tuple(self.panel["background"])
        self.d.rectangle([self.x0, 0, self.x0 + self.size - 1, self.size - 1], fill=bg)
        for shape in self.panel["shapes"]:
            self.shape(shape, lambda p: p)

    def shape(self, sh: dict[str, Any], to_world: Any) -> None:
        kind, d = sh["kind"], self.d
        if kind == "polyline":
            pts = [self.px(to_world(p)) for p in sh["points"]]
            if sh["closed"] and pts:
                pts.append(pts[0])
            d.line(pts, fill=tuple(sh["stroke"]["color"]), width=self.width(sh["stroke"]), joint="curve")
        elif kind == "polygon":
            stroke = sh.get("stroke")
            d.polygon(
                [self.px(to_world(p)) for p in sh["points"]],
                fill=None if sh.get("fill") is None else tuple(sh["fill"]),
                outline=None if stroke is None else tuple(stroke["color"]),
                width=1 if stroke is None else self.width(stroke),
            )
        elif kind == "circle":
            x, y = self.px(to_world(sh["centre"]))
            r = sh["radius"] * self.scale
            stroke = sh.get("stroke")
            d.ellipse(
                [x - r, y - r, x + r, y + r],
                fill=None if sh.get("fill") is None else tuple(sh["fill"]),
                outline=None if stroke is None else tuple(stroke["color"]),
                width=1 if stroke is None else self.width(stroke),
            )
        elif kind == "marker":
            x, y = self.px(to_world(sh["at"]))
            r = sh["radius_px"]
            d.ellipse([x - r, y - r, x + r, y + r], fill=tuple(sh["color"]))
        elif kind == "text":
            font = self.font_mod.load_default(size=max(1, int(sh["size_px"])))
            d.text(self.px(to_world(sh["at"])), sh["text"], fill=tuple(sh["color"]), font=font)
        elif kind == "body":
            x, y, psi = sh["pose"]
            c, s = math.cos(psi), math.sin(psi)

            def body_to_world(p: Sequence[float], outer: Any = to_world) -> Sequence[float]:
                return outer((x + p[0] * c - p[1] * s, y + p[0] * s + p[1] * c))

            for inner in sh["shapes"]:
                self.shape(inner, body_to_world)
        else:
            raise ValueError(f"scene: unknown shape kind {kind!r} (a newer wheelgym core than this renderer?)")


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
