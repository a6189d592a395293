"""Stream one run (a :class:`~pytest_mass.trace.Trace`) to a Rerun ``.rrd`` recording.

One call of :func:`write_recording` writes one complete, self-describing file: every time series
on the ``sim_time`` timeline, the scenario, weather and radar parameters and the final PIs as
recording properties, a markdown PI table, and the default blueprint, so that opening the file in
the viewer (``rerun FILE.rrd``) tells the story without any clicking. The entity paths are fixed
and documented in ``docs/RECORDINGS.md``; each entity root has its own module (``world``,
``sensors``, ``stack``, ``metrics``, ``maps``, ``report``, ``geo``, ``properties``).

* One :class:`rerun.RecordingStream` per call, never the global or thread-local recording, so
  many calls per process and ``pytest -n`` workers never mix content; it is opened and freed by
  :func:`~pytest_mass.record.stream.write_stream` (rerun 0.41 would keep every stream in memory). The recording id is
  ``uuid5(RECORDING_NAMESPACE, item_id)``: the same item always gets the same id.
* Atomic files (:func:`~pytest_mass.record.files.atomic_file`): the stream writes to a hidden
  temporary file, is flushed and disconnected (which writes the RRD footer), and only then renamed
  over the final path.

Frame: the data are logged in the local east-north frame in metres (``x = east``, ``y = north``).
Rerun's 2-D view draws ``y`` downwards, so each top-level spatial entity (``/world``,
``/sensors``, ``/stack``, ``/map``) carries a static ``Transform3D`` with scale ``(1, -1, 1)``:
the stored numbers stay east-north, the view shows north up.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from pytest_mass.record.ais import log_ais
from pytest_mass.record.blueprint import default_blueprint, map_bounds_m
from pytest_mass.record.colreg import log_colreg
from pytest_mass.record.columns import log_style
from pytest_mass.record.files import atomic_file, recording_id
from pytest_mass.record.geo import log_geo
from pytest_mass.record.legend import LEGEND_FRACTION, Entry, log_legend, track_entries
from pytest_mass.record.maps import MAP_CACHE, DepthBand, log_maps
from pytest_mass.record.metrics import log_metrics
from pytest_mass.record.properties import log_properties
from pytest_mass.record.report import log_report
from pytest_mass.record.scene3d import log_scene, vertical_exaggeration
from pytest_mass.record.sensors import log_sensors
from pytest_mass.record.stack import log_stack
from pytest_mass.record.stream import write_stream
from pytest_mass.record.style import COAST_COLOR, DRAFT_CONTOUR_COLOR, LAND_COLOR, SAFETY_CONTOUR_COLOR
from pytest_mass.record.world import MARKER_FRACTION, log_world
from pytest_mass.trace import Trace

if TYPE_CHECKING:
    from pytest_mass.interfaces import OccupancyGrid

APPLICATION_ID = "pytest_mass"
SPATIAL_ROOTS = ("/world", "/sensors", "/stack", "/map")
"""Top-level entities of the 2-D map; each carries the north-up flip transform."""


@dataclass(frozen=True)
class Verdict:
    """What the recording shows of the judge: ``pi_rows`` ``(pi name, value, threshold text, verdict)``
    with verdict ``'pass'``, ``'FAIL'`` or ``'info'``; ``pis`` the raw PI values; ``properties`` groups
    of plain values (``{"scenario": {...}, "weather": {...}, "radar": {...}, "colreg": {...}}``) stored
    as recording properties."""

    pi_rows: list[tuple[str, object, str, str]]
    pis: Mapping[str, float | bool | str]
    properties: Mapping[str, Mapping]


def write_recording(
    path: Path | None,
    *,
    item_id: str,
    trace: Trace,
    pi_rows: list[tuple[str, object, str, str]] | None = None,
    pis: dict[str, float | bool | str] | None = None,
    properties: dict[str, dict] | None = None,
    severity: float,
    origin_lat_lon: tuple[float, float] | None = None,
    bathymetry: tuple[np.ndarray, float, float, float] | None = None,
    occupancy: OccupancyGrid | None = None,
    live_url: str | None = None,
    verdict: Callable[[], Verdict] | None = None,
) -> Path | None:
    """Write the whole run to ``path`` atomically (and/or stream it to ``live_url``); return ``path``.

    ``pi_rows``, ``pis`` and ``properties`` as in :class:`Verdict`; or ``verdict``, a function that
    returns them, which is called once the trace is logged, so that the judge runs while rerun's
    threads encode and write the trace (the same messages; an exception in it leaves no file).
    ``severity`` (0..1) colours the radar detections; ``origin_lat_lon`` (degrees) adds
    geographic entities under ``/geo`` for the map view; ``bathymetry`` is ``(depth_m (ny, nx),
    east0_m, north0_m, cell_m)`` with row 0 the southern edge and cell centres at
    ``east0_m + j * cell_m``, ``north0_m + i * cell_m`` (the :class:`OccupancyGrid` convention).
    ``live_url`` (a ``rerun+http://HOST:PORT/proxy`` URL): the same stream also goes to that
    viewer or server (one tee, so file and live view hold the same messages).
    """
    if path is None and live_url is None:
        raise ValueError("write_recording: give a path, a live_url or both")
    given = (pi_rows, pis, properties)
    if (verdict is None and None in given) or (verdict is not None and given != (None, None, None)):
        raise ValueError("write_recording: give pi_rows, pis and properties, or verdict")
    if verdict is None:
        fixed = Verdict(*given)
        verdict = lambda: fixed  # noqa: E731
    layout = plan_layout(trace, bathymetry, occupancy)
    blueprint = default_blueprint(trace, geo=origin_lat_lon is not None, pi_table=True, bounds_m=layout.bounds_m,
                                  exaggeration=layout.exaggeration)
    args = dict(item_id=item_id, trace=trace, verdict=verdict, severity=severity, origin_lat_lon=origin_lat_lon,
                bathymetry=bathymetry, occupancy=occupancy, layout=layout)
    live = [rr.GrpcSink(live_url)] if live_url is not None else []
    stream = dict(application_id=APPLICATION_ID, recording_id=recording_id(item_id), blueprint=blueprint)
    if path is None:
        write_stream(live, lambda rec: _log_run(rec, **args), **stream)
        return None
    path = Path(path)
    with atomic_file(path) as tmp:
        write_stream([rr.FileSink(tmp), *live], lambda rec: _log_run(rec, **args), **stream)
    return path


@dataclass(frozen=True)
class Layout:
    """What the initial view depends on: its east-north bounds, the ship-marker size, the 3-D
    vertical exaggeration and the safe depth (draft + minimum UKC)."""

    bounds_m: tuple[float, float, float, float] | None
    marker_m: float
    exaggeration: float
    safe_depth_m: float


def plan_layout(trace: Trace, bathymetry: tuple[np.ndarray, float, float, float] | None,
                occupancy: OccupancyGrid | None) -> Layout:
    """The :class:`Layout` of a run (bounds cover the tracks and, in port, the coast near them)."""
    safe = float(occupancy.safe_depth_m) if occupancy is not None else float(trace.own_draft_m)
    bounds = map_bounds_m(trace, bathymetry, shallow_m=safe)
    span = 0.0 if bounds is None else max(bounds[1] - bounds[0], bounds[3] - bounds[2])
    if bounds is not None:  # a strip at the left for the legend
        bounds = (bounds[0] - LEGEND_FRACTION * (bounds[1] - bounds[0]), *bounds[1:])
    max_depth = 0.0
    if bathymetry is not None:
        d = np.asarray(bathymetry[0])  # float32 for a port: its maximum is the same in float64
        max_depth = MAP_CACHE.get("max_depth", d, (), lambda: float(np.nanmax(d)) if np.isfinite(d).any() else 0.0)
    return Layout(bounds, MARKER_FRACTION * span, vertical_exaggeration(max_depth, span), safe)


def legend_entries(trace: Trace, severity: float, bands: list[DepthBand], safe_depth_m: float) -> list[Entry]:
    """The map key: ships, sensors and stack overlays, then (in port) the chart's bands and lines."""
    out = track_entries(trace.target_ids, severity)
    if bands:
        draft = float(trace.own_draft_m)
        out += [(b.color, f"depth {b.label}", "fill") for b in bands]
        out += [(LAND_COLOR, "land, breakwaters", "fill"), (COAST_COLOR, "coastline", "line"),
                (DRAFT_CONTOUR_COLOR, f"draft contour {draft:g} m", "line"),
                (SAFETY_CONTOUR_COLOR, f"safety contour {safe_depth_m:g} m (draft + UKC)", "line")]
    return out


def _log_run(rec: rr.RecordingStream, *, item_id: str, trace: Trace, verdict: Callable[[], Verdict],
             severity: float, origin_lat_lon: tuple[float, float] | None,
             bathymetry: tuple[np.ndarray, float, float, float] | None,
             occupancy: OccupancyGrid | None, layout: Layout) -> None:
    """The trace's entities first, then (once ``verdict()`` returns) the properties, PI table and COLREG."""
    rec.send_recording_name(item_id)
    for root in SPATIAL_ROOTS:
        log_style(rec, root, rr.Transform3D, scale=[1.0, -1.0, 1.0])
    t = np.asarray(trace.t_s, dtype=np.float64)
    log_world(rec, trace, t, layout.marker_m)
    log_sensors(rec, trace, t, severity)
    log_ais(rec, trace, t)
    log_stack(rec, trace, t)
    log_metrics(rec, trace, t)
    bands = log_maps(rec, bathymetry, occupancy, float(trace.own_draft_m))
    log_legend(rec, layout.bounds_m, legend_entries(trace, severity, bands, layout.safe_depth_m))
    log_scene(rec, trace, t, layout.exaggeration, bathymetry, bands,
              layout.bounds_m or (-500.0, 500.0, -500.0, 500.0))
    if origin_lat_lon is not None:
        log_geo(rec, trace, t, origin_lat_lon)
    judged = verdict()
    log_properties(rec, item_id=item_id, trace=trace, pis=judged.pis, pi_rows=judged.pi_rows,
                   properties=judged.properties, severity=severity, origin_lat_lon=origin_lat_lon)
    log_report(rec, item_id, judged.pi_rows)
    log_colreg(rec, judged.properties.get("colreg"))
