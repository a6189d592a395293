"""The ``/map`` entities: the port chart (depth bands, depth contours, coastline) and the occupancy raster.

The chart is drawn like an ECDIS display (IEC 62288 / IHO S-52 in spirit, not their colour tables):
water in depth bands, lighter where shallower, the band edges tied to the own ship's draft ``T`` and
safe depth ``S = T + UKC`` (the scenario's ``min_ukc_m``); the safety contour (depth ``S``) is drawn
white and thick, the draft contour red, the coastline yellow, further depth contours thin. The
band image is one lossless palette PNG (:class:`rerun.EncodedImage`), contours come from ``contourpy``
(matplotlib's contouring engine). What is drawn from a port's read-only depth grid and occupancy
raster (image, contours, and the seabed of ``scene3d``) is made once per process and port
(:class:`ArrayCache`), as every item in one port draws the same chart.

Pixel ``(j, i)`` spans ``[j, j+1] x [i, i+1]`` in image space; the entity's transform, translation
``(east0 - cell/2, north0 - cell/2)`` and scale ``cell``, puts its centre at
``(east0 + j*cell, north0 + i*cell)``, i.e. row 0 at the southern edge (the :class:`OccupancyGrid`
convention).
"""

from __future__ import annotations

import io
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import contourpy
import numpy as np
import rerun as rr
from PIL import Image

from pytest_mass.record.arrow import log_static
from pytest_mass.record.style import (
    COAST_COLOR,
    DEPTH_BAND_COLORS,
    DEPTH_CONTOUR_COLOR,
    DRAFT_CONTOUR_COLOR,
    LAND_COLOR,
    SAFETY_CONTOUR_COLOR,
)

if TYPE_CHECKING:
    from pytest_mass.interfaces import OccupancyGrid

CONTOUR_MAX_PX = 800
"""Contours are traced on the depth grid decimated to at most this many cells per side."""
ROUND_CONTOURS_M = (5.0, 10.0, 20.0, 50.0, 100.0, 200.0)
"""Further depth contours drawn thin (those not within 1 m of the draft or safe-depth contour)."""


class ArrayCache:
    """What a recording derives from a large read-only array (a port's depth grid, an occupancy
    raster), kept per process: every item in one port logs the same chart, mesh and raster, so they
    are drawn and converted to Arrow once (a 20 M-cell depth grid took ~1.5 s per recording).

    Keyed by the array's identity (the entry holds the array, so the id cannot be reused) and the
    caller's parameters; only read-only arrays are cached (a writeable one may change in place,
    so its products are made anew each time). At most ``size`` entries per kind, least recently
    used first out."""

    def __init__(self, size: int = 4) -> None:
        self.size = size
        self.entries: OrderedDict[tuple, tuple[np.ndarray, Any]] = OrderedDict()

    def get(self, kind: str, array: np.ndarray, key: tuple, make: Callable[[], Any]) -> Any:
        if not isinstance(array, np.ndarray) or array.flags.writeable:
            return make()
        k = (kind, id(array), key)
        hit = self.entries.get(k)
        if hit is not None and hit[0] is array:
            self.entries.move_to_end(k)
            return hit[1]
        value = make()
        self.entries[k] = (array, value)
        while sum(1 for e in self.entries if e[0] == kind) > self.size:
            del self.entries[next(e for e in self.entries if e[0] == kind)]
        return value

    def clear(self) -> None:
        self.entries.clear()


MAP_CACHE = ArrayCache()
"""The process's cache of chart, seabed and occupancy products (:class:`ArrayCache`)."""


@dataclass(frozen=True)
class DepthBand:
    """Water of ``lower_m <= depth < upper_m`` is drawn in ``color``."""

    lower_m: float
    upper_m: float
    color: tuple[int, int, int, int]
    label: str


def depth_bands(draft_m: float, safe_depth_m: float) -> list[DepthBand]:
    """The five water bands: < T, T..S, S..2S, 2S..4S, >= 4S (``T`` draft, ``S`` safe depth)."""
    t, s = float(draft_m), max(float(safe_depth_m), float(draft_m))
    edges = [0.0, t, s, 2.0 * s, 4.0 * s, np.inf]
    labels = [f"0-{t:g} m (< draft {t:g} m)", f"{t:g}-{s:g} m (< safe depth, UKC {s - t:g} m)",
              f"{s:g}-{2 * s:g} m", f"{2 * s:g}-{4 * s:g} m", f">= {4 * s:g} m"]
    return [DepthBand(edges[k], edges[k + 1], DEPTH_BAND_COLORS[k], labels[k]) for k in range(5)]


def chart_index(depth_m: np.ndarray, bands: list[DepthBand]) -> np.ndarray:
    """(ny, nx) uint8 palette index: band ``k`` for water, ``len(bands)`` land (depth <= 0),
    ``len(bands) + 1`` no data."""
    d = np.asarray(depth_m, np.float32)
    idx = np.zeros(d.shape, np.uint8)
    for b in bands[1:]:
        idx += d >= np.float32(b.lower_m)  # NaN compares False everywhere
    idx[d <= 0.0] = len(bands)
    idx[~np.isfinite(d)] = len(bands) + 1
    return idx


def chart_palette(bands: list[DepthBand]) -> np.ndarray:
    """(len(bands) + 2, 4) uint8 RGBA colours of :func:`chart_index` (no data transparent)."""
    return np.array([*(b.color for b in bands), LAND_COLOR, (0, 0, 0, 0)], np.uint8)


def chart_rgba(depth_m: np.ndarray, bands: list[DepthBand]) -> np.ndarray:
    """(ny, nx, 4) uint8 chart colours: water by band, land (depth <= 0) khaki, no data transparent."""
    return chart_palette(bands)[chart_index(depth_m, bands)]


def chart_png(depth_m: np.ndarray, bands: list[DepthBand]) -> bytes:
    """The chart as a lossless palette PNG (7 colours; a 2000 x 2000 port raster is about 100 kB)."""
    palette = chart_palette(bands)
    img = Image.fromarray(chart_index(depth_m, bands), "P")
    img.putpalette(palette[:, :3].ravel().tolist(), rawmode="RGB")
    img.info["transparency"] = bytes(palette[:, 3].tolist())
    buf = io.BytesIO()
    img.save(buf, format="PNG", compress_level=1, transparency=bytes(palette[:, 3].tolist()))
    return buf.getvalue()


def contour_levels(draft_m: float, safe_depth_m: float, max_depth_m: float) -> list[tuple[str, float]]:
    """``(name, depth)`` of the contours: coastline (0 m), draft, safety contour and round depths."""
    levels = [("coastline", 0.0), ("draft", float(draft_m)), ("safety", float(safe_depth_m))]
    levels += [(f"depth_{v:g}m", v) for v in ROUND_CONTOURS_M
               if v < max_depth_m and min(abs(v - draft_m), abs(v - safe_depth_m)) > 1.0]
    return levels


def depth_contours(depth_m: np.ndarray, east0_m: float, north0_m: float, cell_m: float,
                   levels_m: list[float]) -> list[list[np.ndarray]]:
    """East-north polylines of each depth contour in ``levels_m`` (no-data cells masked; traced on
    the grid decimated to at most ``CONTOUR_MAX_PX`` cells per side)."""
    step = max(1, int(np.ceil(max(np.shape(depth_m)) / CONTOUR_MAX_PX)))
    d = np.asarray(np.asarray(depth_m)[::step, ::step], np.float64)  # decimated first: a port grid is ~20 M cells
    x = east0_m + cell_m * step * np.arange(d.shape[1])
    y = north0_m + cell_m * step * np.arange(d.shape[0])
    gen = contourpy.contour_generator(x, y, np.ma.masked_invalid(d), line_type=contourpy.LineType.Separate)
    return [[np.asarray(line, np.float64) for line in gen.lines(float(v)) if len(line) >= 3] for v in levels_m]


def chart_logs(bathymetry: tuple[np.ndarray, float, float, float], draft_m: float,
               safe_depth_m: float) -> tuple[list[tuple[str, Any]], list[DepthBand]]:
    """The static ``(entity, archetype)`` logs of ``/map/bathymetry`` (band image) and
    ``/map/contours/<name>``, and the bands for the legend; cached per process for a read-only depth
    array (:data:`MAP_CACHE`), since every item in one port draws the same chart."""
    depth, east0, north0, cell = bathymetry
    key = (float(east0), float(north0), float(cell), float(draft_m), float(safe_depth_m))
    return MAP_CACHE.get("chart", depth, key, lambda: _chart_logs(depth, *key))


def _chart_logs(depth_m: np.ndarray, east0: float, north0: float, cell: float, draft_m: float,
                safe_depth_m: float) -> tuple[list[tuple[str, Any]], list[DepthBand]]:
    depth = np.asarray(depth_m)
    bands = depth_bands(draft_m, safe_depth_m)
    logs: list[tuple[str, Any]] = [
        ("/map/bathymetry", raster_transform(east0, north0, cell)),
        ("/map/bathymetry", rr.EncodedImage(contents=chart_png(depth, bands), media_type="image/png",
                                            draw_order=-20.0))]
    max_depth = float(np.nanmax(depth)) if np.isfinite(depth).any() else 0.0
    style = {"coastline": (COAST_COLOR, -1.6, "coastline"),
             "draft": (DRAFT_CONTOUR_COLOR, -1.2, f"draft contour {draft_m:g} m"),
             "safety": (SAFETY_CONTOUR_COLOR, -2.0, f"safety contour {safe_depth_m:g} m (draft + UKC)")}
    levels = contour_levels(draft_m, safe_depth_m, max_depth)
    for (name, level), lines in zip(levels, depth_contours(depth, east0, north0, cell, [v for _, v in levels]),
                                    strict=True):
        if not lines:
            continue
        color, radius, label = style.get(name, (DEPTH_CONTOUR_COLOR, -0.7, f"{level:g} m contour"))
        logs.append((f"/map/contours/{name}", rr.LineStrips2D(lines, colors=[color], radii=[radius], labels=[label],
                                                               show_labels=False, draw_order=-5.0)))
    return logs, bands


def log_chart(rec: rr.RecordingStream, bathymetry: tuple[np.ndarray, float, float, float], draft_m: float,
              safe_depth_m: float) -> list[DepthBand]:
    """``/map/bathymetry`` (band image) and ``/map/contours/<name>``; returns the bands for the legend."""
    logs, bands = chart_logs(bathymetry, draft_m, safe_depth_m)
    for entity, archetype in logs:
        log_static(rec, entity, archetype)
    return bands


def log_occupancy(rec: rr.RecordingStream, occupancy: OccupancyGrid) -> None:
    """``/map/occupancy``: the stack's blocked cells (brown, translucent), free cells transparent."""
    key = (float(occupancy.east0_m), float(occupancy.north0_m), float(occupancy.cell_m),
           float(occupancy.safe_depth_m))
    for archetype in MAP_CACHE.get("occupancy", occupancy.blocked, key, lambda: _occupancy_logs(occupancy)):
        log_static(rec, "/map/occupancy", archetype)


def _occupancy_logs(occupancy: OccupancyGrid) -> list[Any]:
    blocked = np.asarray(occupancy.blocked, bool)
    return [raster_transform(occupancy.east0_m, occupancy.north0_m, occupancy.cell_m),
            rr.AnnotationContext([
                rr.AnnotationInfo(id=0, label="free", color=(0, 0, 0, 0)),
                rr.AnnotationInfo(id=1, label=f"blocked (< {occupancy.safe_depth_m:g} m)", color=(140, 90, 60, 170))]),
            rr.SegmentationImage(blocked.astype(np.uint8), draw_order=-10.0)]


def log_maps(rec: rr.RecordingStream, bathymetry: tuple[np.ndarray, float, float, float] | None,
             occupancy: OccupancyGrid | None, draft_m: float = 0.0) -> list[DepthBand]:
    """The chart (when ``bathymetry`` is given) and ``/map/occupancy``; returns the depth bands drawn.

    The safe depth is the occupancy grid's ``safe_depth_m`` (draft + minimum UKC), else the draft.
    """
    bands: list[DepthBand] = []
    if bathymetry is not None:
        safe = occupancy.safe_depth_m if occupancy is not None else draft_m
        bands = log_chart(rec, bathymetry, draft_m, safe)
    if occupancy is not None:
        log_occupancy(rec, occupancy)
    return bands


def nearby_features_m(bathymetry: tuple[np.ndarray, float, float, float], box_m: tuple[float, float, float, float],
                      reach_m: float, shallow_m: float) -> np.ndarray:
    """(M, 2) east-north centres of land and water shallower than ``shallow_m`` within ``reach_m`` of
    ``box_m`` = (east_min, east_max, north_min, north_max): the coast, breakwaters and channel banks
    the default view should include."""
    depth, east0, north0, cell = bathymetry
    step = max(1, int(np.ceil(max(np.shape(depth)) / CONTOUR_MAX_PX)))
    d = np.asarray(np.asarray(depth)[::step, ::step], np.float64)
    e = east0 + cell * step * np.arange(d.shape[1])
    n = north0 + cell * step * np.arange(d.shape[0])
    cols = (e >= box_m[0] - reach_m) & (e <= box_m[1] + reach_m)
    rows = (n >= box_m[2] - reach_m) & (n <= box_m[3] + reach_m)
    sub = d[np.ix_(rows, cols)]
    ii, jj = np.nonzero(np.isfinite(sub) & (sub < shallow_m))
    return np.stack([e[cols][jj], n[rows][ii]], axis=-1)


def raster_transform(east0_m: float, north0_m: float, cell_m: float) -> rr.Transform3D:
    """Image pixel (col, row) -> (east, north) of a grid whose cell (0, 0) is centred at (east0, north0)."""
    h = 0.5 * float(cell_m)
    return rr.Transform3D(translation=[float(east0_m) - h, float(north0_m) - h, 0.0],
                          scale=[float(cell_m), float(cell_m), 1.0])
