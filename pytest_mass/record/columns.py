"""Bulk logging on the ``sim_time`` timeline: the helpers every entity logger uses.

Every time series goes out in one :meth:`rerun.RecordingStream.send_columns` call per entity (all
of that entity's components in the same call, so an entity's row count is its number of time
samples); never one ``log()`` per step.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

from pytest_mass.judge.rowwise import rows_all, rows_any

TIMELINE = "sim_time"
"""The duration timeline of every recording (seconds since the start of the run)."""


def send(rec: rr.RecordingStream, entity: str, times_s: np.ndarray, columns: Iterable[Any]) -> None:
    """One ``send_columns`` call: one chunk, ``len(times_s)`` rows."""
    if len(times_s) == 0:
        return
    rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(times_s, np.float64))],
                     columns=list(columns))


def log_scalars(rec: rr.RecordingStream, entity: str, t: np.ndarray, values: np.ndarray, *, name: str,
                color: tuple[int, int, int, int] | None = None) -> None:
    """A scalar series; non-finite samples (e.g. UKC in open sea) are left out (:func:`log_series` of one)."""
    log_series(rec, entity, t, [values], names=[name], colors=None if color is None else [color])


def log_series(rec: rr.RecordingStream, entity: str, t: np.ndarray, values: list[np.ndarray], *, names: list[str],
               colors: list[tuple[int, int, int, int]] | None) -> None:
    """Several scalar series of one plot as one entity, one scalar per series in each row (rerun's
    ``Scalars`` batch: one ``SeriesLines`` name and colour per series), so a plot is one chunk
    instead of one per series. Rows where no series is finite are left out; a non-finite sample of
    one series stays in its row as NaN."""
    v = np.column_stack([np.asarray(x, dtype=np.float64) for x in values])
    finite = np.isfinite(v)
    keep = rows_any(finite)
    if not keep.any():
        return
    rec.log(entity, rr.SeriesLines(names=names, colors=colors), static=True)
    send(rec, entity, t[keep], rr.Scalars.columns(scalars=np.where(finite[keep], v[keep], np.nan)))


def held_rows(values: np.ndarray) -> np.ndarray:
    """Indices of the rows of a sample-and-hold series (N, ...) that differ from the row before (the
    first row always; NaN equals NaN): the viewer shows, at any time, the latest row logged at or
    before it, so logging only these rows shows exactly what logging every row would."""
    if len(values) == 0:
        return np.zeros(0, np.int64)
    v = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    same = (v[1:] == v[:-1]) | (np.isnan(v[1:]) & np.isnan(v[:-1]))
    return np.r_[0, 1 + np.flatnonzero(~rows_all(same))]


def log_grouped_points(rec: rr.RecordingStream, entity: str, t: np.ndarray, pos: np.ndarray,
                       **extra: Any) -> None:
    """Points grouped into one row per distinct time (a radar scan)."""
    if len(t) == 0:
        return
    order = np.argsort(t, kind="stable")
    times, counts = np.unique(t[order], return_counts=True)
    cols = rr.Points2D.columns(positions=pos[order], **{k: np.asarray(v)[order] for k, v in extra.items()})
    send(rec, entity, times, cols.partition(lengths=counts))


def strips2d(strips: np.ndarray) -> pa.Array:
    """(N, P, 2) polylines of P points each as rerun's ``LineStrip2D`` Arrow array: the same array
    ``rr.LineStrips2D.columns(strips=...)`` builds from them, without its Python loop over the N
    strips (one offset per strip; ~8 ms for a run's 1,000 hull outlines)."""
    from rerun.components import LineStrip2DBatch
    from rerun.encodings import Vec2DBatch

    pts = np.ascontiguousarray(strips)
    if pts.ndim != 3 or pts.shape[2] != 2:
        raise ValueError(f"strips2d: expected an (N, P, 2) array, got shape {pts.shape}")
    n, p = pts.shape[:2]
    offsets = pa.array(np.arange(n + 1, dtype=np.int32) * np.int32(p))
    return pa.ListArray.from_arrays(offsets, Vec2DBatch(pts.reshape(-1)).as_arrow_array(),
                                    type=LineStrip2DBatch._ARROW_DATATYPE)


def entity_part(name: object) -> str:
    """One entity-path part (escaped; ids like 'T1' pass unchanged)."""
    return rr.escape_entity_path_part(str(name))
