"""The ``/world`` entities: true positions, true-size hull outlines, heading markers and trajectories.

At the default zoom a 175 m hull is a few pixels wide, so every ship also carries a marker of at
least ``marker_m`` (a few per cent of the initial view): an isosceles triangle pointing along the
heading (the shape of the IEC 62288 AIS target symbol), and its label sits on an anchor beside the
ship instead of on top of the hull.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from pytest_mass.record.arrow import columns, log_static
from pytest_mass.record.columns import entity_part, log_style, send, strips2d
from pytest_mass.record.style import OWN_COLOR, TARGET_COLORS, dim
from pytest_mass.trace import Trace

HULL_PERIOD_S = 1.0
"""Hull outlines are logged once per this much sim time (positions are logged every step)."""
MARKER_FRACTION = 0.03
"""The heading triangle is this fraction of the larger side of the initial view (at least the hull)."""


def hull_outline(position_m: np.ndarray, heading_rad: np.ndarray, length_m: float, beam_m: float) -> np.ndarray:
    """(N, 6, 2) closed hull polygons (pointed bow) at each pose, true size, east-north."""
    half_l, half_b = 0.5 * float(length_m), 0.5 * float(beam_m)
    # body frame: x forward, y starboard
    body = np.array([[half_l, 0.0], [0.45 * half_l, half_b], [-half_l, half_b], [-half_l, -half_b],
                     [0.45 * half_l, -half_b], [half_l, 0.0]])
    s, c = np.sin(heading_rad)[:, None], np.cos(heading_rad)[:, None]
    east = position_m[:, None, 0] + body[None, :, 0] * s + body[None, :, 1] * c
    north = position_m[:, None, 1] + body[None, :, 0] * c - body[None, :, 1] * s
    return np.stack([east, north], axis=-1)


def heading_marker(position_m: np.ndarray, heading_rad: np.ndarray, length_m: float) -> np.ndarray:
    """(N, 4, 2) closed isosceles triangles (apex forward, base half the length) at each pose."""
    half = 0.5 * float(length_m)
    body = np.array([[half, 0.0], [-half, 0.25 * length_m], [-half, -0.25 * length_m], [half, 0.0]])
    s, c = np.sin(heading_rad)[:, None], np.cos(heading_rad)[:, None]
    east = position_m[:, None, 0] + body[None, :, 0] * s + body[None, :, 1] * c
    north = position_m[:, None, 1] + body[None, :, 0] * c - body[None, :, 1] * s
    return np.stack([east, north], axis=-1)


def hull_rows(t_s: np.ndarray, period_s: float = HULL_PERIOD_S) -> np.ndarray:
    """Indices of the steps kept when decimating to one every ``period_s`` (plus the last step)."""
    n = len(t_s)
    if n == 0:
        return np.zeros(0, np.int64)
    dt = float(np.median(np.diff(t_s))) if n > 1 else period_s
    stride = max(1, int(round(period_s / dt))) if dt > 0 else 1
    idx = np.arange(0, n, stride)
    return idx if idx[-1] == n - 1 else np.r_[idx, n - 1]


def log_ship(rec: rr.RecordingStream, ent: str, t: np.ndarray, pos: np.ndarray, heading: np.ndarray,
             length_m: float, beam_m: float, color: tuple[int, int, int, int], label: str,
             marker_m: float, rows: np.ndarray) -> None:
    """Position (every step); hull outline, heading marker and label anchor at the steps ``rows`` (every
    HULL_PERIOD_S: :func:`hull_rows` of ``t``); the whole trajectory (static)."""
    send(rec, ent, t, columns(rr.Points2D, positions=pos))
    log_style(rec, ent, rr.Points2D.from_fields, colors=[color], radii=[-3.0], labels=[label],
              show_labels=False)
    send(rec, f"{ent}/hull", t[rows], columns(rr.LineStrips2D, strips=strips2d(hull_outline(pos[rows], heading[rows], length_m, beam_m))))
    log_style(rec, f"{ent}/hull", rr.LineStrips2D.from_fields, colors=[color], radii=[-1.5])
    size = max(float(marker_m), float(length_m))
    send(rec, f"{ent}/marker", t[rows], columns(rr.LineStrips2D, strips=strips2d(heading_marker(pos[rows], heading[rows], size))))
    log_style(rec, f"{ent}/marker", rr.LineStrips2D.from_fields, colors=[color], radii=[-1.0])
    anchor = pos[rows] + np.array([1.1 * size, 0.0])
    send(rec, f"{ent}/label", t[rows], columns(rr.Points2D, positions=anchor))
    log_style(rec, f"{ent}/label", rr.Points2D.from_fields, colors=[color], radii=[0.0], labels=[label],
              show_labels=True)
    if len(pos) >= 2:
        log_static(rec, f"{ent}/trajectory", rr.LineStrips2D([pos], colors=[dim(color)], radii=[-1.0]))


def log_world(rec: rr.RecordingStream, trace: Trace, t: np.ndarray, marker_m: float = 0.0) -> None:
    """``/world/own_ship`` and ``/world/targets/<id>`` (markers at least ``marker_m`` long)."""
    h = hull_rows(t)
    log_ship(rec, "/world/own_ship", t, np.asarray(trace.own_position_m, np.float64),
             np.asarray(trace.own_heading_rad, np.float64), trace.own_length_m, trace.own_beam_m, OWN_COLOR,
             "own ship", marker_m, h)
    for k, tid in enumerate(trace.target_ids):
        log_ship(rec, f"/world/targets/{entity_part(tid)}", t, np.asarray(trace.target_position_m[k], np.float64),
                 np.asarray(trace.target_heading_rad[k], np.float64), float(trace.target_length_m[k]),
                 float(trace.target_beam_m[k]), TARGET_COLORS[k % len(TARGET_COLORS)], str(tid), marker_m, h)
