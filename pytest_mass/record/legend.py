"""The ``/legend`` entity: a key to the map's colours, drawn as an image in the map's initial view.

Rerun's 2-D view has no legend widget, so the key is a picture (Pillow): one row per entry (a dot,
a line or a filled swatch in the entity's colour, then its text), on a dark translucent card. It is
placed in the strip the layout reserves at the left of the initial bounds (:data:`LEGEND_FRACTION`),
in display coordinates (``x = east``, ``y = -north``; ``/legend`` has no north-up flip of its own).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from functools import lru_cache
from typing import Literal

import numpy as np
import rerun as rr
from PIL import Image, ImageDraw, ImageFont

from pytest_mass.record.arrow import log_static
from pytest_mass.record.style import (
    CLUTTER_COLOR,
    GLOBAL_PLAN_COLOR,
    GNSS_COLOR,
    OWN_COLOR,
    REROUTE_COLOR,
    STACK_OWN_COLOR,
    TARGET_COLORS,
    TRACK_COLORS,
    severity_color,
)

LEGEND = "/legend"
LEGEND_FRACTION = 0.26
"""Width of the legend as a fraction of the width of the initial view bounds."""
ROW_PX, WIDTH_PX, FONT_PX = 34, 560, 22

Kind = Literal["dot", "line", "fill"]
Entry = tuple[tuple[int, int, int, int], str, Kind]


def track_entries(target_ids: Sequence[object], severity: float) -> list[Entry]:
    """Keys of the ships, sensors and stack overlays."""
    out: list[Entry] = [(OWN_COLOR, "own ship (triangle: heading; outline: hull)", "line")]
    out += [(TARGET_COLORS[k % len(TARGET_COLORS)], f"target {tid}", "line") for k, tid in enumerate(target_ids)]
    out += [(GNSS_COLOR, "GNSS fixes", "dot"), (severity_color(severity), "radar echoes (colour: weather)", "dot"),
            (CLUTTER_COLOR, "clutter echoes", "dot"), (STACK_OWN_COLOR, "stack's own-ship estimate", "dot"),
            (TRACK_COLORS[0], "stack tracks (95 % ellipse)", "dot"), (GLOBAL_PLAN_COLOR, "global plan", "line"),
            (REROUTE_COLOR, "avoidance reroute", "line")]
    return out


def legend_image(entries: list[Entry]) -> np.ndarray:
    """(rows * ROW_PX + pad, WIDTH_PX, 4) uint8 RGBA picture of the key."""
    pad = 10
    img = Image.new("RGBA", (WIDTH_PX, pad * 2 + ROW_PX * len(entries)), (18, 20, 26, 215))
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=FONT_PX)
    for k, (color, label, kind) in enumerate(entries):
        y = pad + k * ROW_PX + ROW_PX // 2
        if kind == "dot":
            draw.ellipse((22, y - 7, 36, y + 7), fill=tuple(color[:3]))
        elif kind == "line":
            draw.line((12, y, 46, y), fill=tuple(color[:3]), width=5)
        else:
            draw.rectangle((12, y - 11, 46, y + 11), fill=tuple(color[:3]), outline=(200, 200, 200))
        draw.text((60, y), label, fill=(235, 235, 235), font=font, anchor="lm")
    return np.asarray(img)


def log_legend(rec: rr.RecordingStream, bounds_m: tuple[float, float, float, float] | None,
               entries: list[Entry]) -> None:
    """The key as a static PNG in the upper-left corner of ``bounds_m`` (east-north box)."""
    if bounds_m is None or not entries:
        return
    e0, e1, _, n1 = bounds_m
    png = legend_png(tuple(entries))
    scale = LEGEND_FRACTION * (e1 - e0) / WIDTH_PX * 0.96
    margin = 0.01 * (e1 - e0)
    log_static(rec, LEGEND, rr.Transform3D(translation=[e0 + margin, -n1 + margin, 0.0], scale=[scale, scale, 1.0]))
    log_static(rec, LEGEND, rr.EncodedImage(contents=png, media_type="image/png", draw_order=50.0))


@lru_cache(maxsize=64)
def legend_png(entries: tuple[Entry, ...]) -> bytes:
    """PNG bytes of :func:`legend_image` (cached: runs of one session mostly share their key)."""
    buf = io.BytesIO()
    Image.fromarray(legend_image(list(entries)), "RGBA").save(buf, format="PNG", compress_level=1)
    return buf.getvalue()
