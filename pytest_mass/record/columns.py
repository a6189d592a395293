"""Bulk logging on the ``sim_time`` timeline: the helpers every entity logger uses.

Every time series goes out as one chunk per entity (all of that entity's components in the same
chunk, so an entity's row count is its number of time samples; :func:`send`, rerun's
``send_columns`` without its objects, see ``record/arrow.py``); never one ``log()`` per step.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

from pytest_mass.judge.rowwise import rows_all, rows_any
from pytest_mass.record.arrow import Column, columns, log_message, message_arrays, send_chunk

TIMELINE = "sim_time"
"""The duration timeline of every recording (seconds since the start of the run)."""


def send(rec: rr.RecordingStream, entity: str, times_s: np.ndarray, cols: Iterable[Column]) -> None:
    """One chunk of ``len(times_s)`` rows on the ``sim_time`` timeline (nothing for no rows); ``cols``
    from :func:`~pytest_mass.record.arrow.columns`."""
    if len(times_s) == 0:
        return
    send_chunk(rec, entity, TIMELINE, np.asarray(times_s, np.float64), cols)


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
    v = np.column_stack([np.asarray(x, dtype=np.float64) for x in values])  # a new array: ours to change
    finite = np.isfinite(v)
    if not len(v):
        return
    if not finite.all():  # (a whole run's series are mostly finite: then nothing to leave out or replace)
        keep = rows_any(finite)
        if not keep.any():
            return
        v[~finite] = np.nan
        t, v = t[keep], v[keep]
    log_style(rec, entity, rr.SeriesLines, names=names, colors=colors)
    send(rec, entity, t, columns(rr.Scalars, scalars=v))


STYLE_CACHE_SIZE = 4096
"""At most this many distinct styles are kept per process (then the cache starts afresh)."""
_STYLES: dict[tuple, dict[Any, pa.Array]] = {}


def log_style(rec: rr.RecordingStream, entity: str, build: Callable[..., Any], **fields: Any) -> None:
    """``rec.log(entity, build(**fields), static=True)`` for a style: an archetype of a few constant
    fields (colours, radii, labels, series names), as ``rr.Points2D.from_fields`` or ``rr.SeriesLines``.

    The same message, but each distinct style is converted to Arrow once per process (keyed by
    ``build`` and the fields' values) and sent with rerun's native call: building the archetype and
    its Arrow arrays costs ~150 us a call, the native call ~20 us, and a run logs ~100 styles, most of
    them the same in every run."""
    key = _style_key(build, fields)
    comps = None if key is None else _STYLES.get(key)
    if comps is None:
        comps = message_arrays(build(**fields))
        if key is not None:
            if len(_STYLES) >= STYLE_CACHE_SIZE:
                _STYLES.clear()
            _STYLES[key] = comps
    log_message(rec, entity, comps)


def _style_key(build: Callable[..., Any], fields: dict[str, Any]) -> tuple | None:
    """A hashable key of a style's values (types included: 1 and 1.0 are different Arrow data), or
    None for values it does not know (that style is then converted every time)."""
    try:
        return (getattr(build, "__module__", None), getattr(build, "__qualname__", repr(build)),
                *((k, _frozen(v)) for k, v in sorted(fields.items())))
    except TypeError:
        return None


def _frozen(v: Any) -> Any:
    """A hashable form of one style value, with its type (raises TypeError for other values)."""
    if isinstance(v, (list, tuple)):
        return (type(v).__name__, *(_frozen(x) for x in v))
    if isinstance(v, np.ndarray):
        return ("ndarray", v.dtype.str, v.shape, v.tobytes())
    if v is None or isinstance(v, (str, bool, int, float, np.generic)):
        return (type(v).__name__, v)
    raise TypeError(type(v).__name__)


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
    send(rec, entity, times, columns(rr.Points2D, lengths=counts, positions=pos[order],
                                     **{k: np.asarray(v)[order] for k, v in extra.items()}))


def strips2d(strips: np.ndarray | Sequence[np.ndarray]) -> pa.Array:
    """Polylines as rerun's ``LineStrip2D`` Arrow array: an (N, P, 2) array of N strips of P points, or
    a sequence of (P_i, 2) arrays. The same array ``rr.LineStrips2D.columns(strips=...)`` builds from
    them, without its Python loop over the strips (one offset per strip; ~8 ms for a run's 1,000 hull
    outlines)."""
    from rerun.components import LineStrip2DBatch
    from rerun.encodings import Vec2DBatch

    if isinstance(strips, np.ndarray):
        pts = np.ascontiguousarray(strips)
        if pts.ndim != 3 or pts.shape[2] != 2:
            raise ValueError(f"strips2d: expected an (N, P, 2) array, got shape {pts.shape}")
        n, p = pts.shape[:2]
        offsets = np.arange(n + 1, dtype=np.int32) * np.int32(p)
    else:
        parts = [np.asarray(s).reshape(-1, 2) for s in strips]
        pts = np.concatenate(parts) if parts else np.zeros((0, 2))
        offsets = np.concatenate(([0], np.cumsum([len(s) for s in parts]))).astype(np.int32)
    return pa.ListArray.from_arrays(pa.array(offsets), Vec2DBatch(pts.reshape(-1)).as_arrow_array(),
                                    type=LineStrip2DBatch._ARROW_DATATYPE)


def entity_part(name: object) -> str:
    """One entity-path part (escaped; ids like 'T1' pass unchanged)."""
    return rr.escape_entity_path_part(str(name))
