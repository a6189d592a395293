"""The default blueprint saved into every recording: map tabs, time series, CA trigger, PI table.

The first render tells the story of the whole run: the time panel is in *following* mode, so the
cursor goes to the end of the run as soon as the data are in (the final positions on the map, every
plot over the whole run); the 2-D views start at :func:`map_bounds_m` (the ships' tracks plus the
coast, breakwaters and channel banks near them). Built from entity origins and the trace (target
ids for the noise-cloud tab, whose query must name each trajectory: rerun's entity filters allow
``/**`` only at the end of a path).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pytest_mass.judge.rowwise import column_max, column_min, rows_finite, rows_where
from pytest_mass.record.columns import TIMELINE, entity_part
from pytest_mass.record.maps import nearby_features_m
from pytest_mass.trace import Trace

FEATURE_REACH_M = 3000.0
"""Land and water shallower than the safe depth within this distance of the tracks join the view."""


def track_points_m(trace: Trace) -> np.ndarray:
    """(M, 2) finite east-north positions of the own ship and the targets."""
    pts = [np.asarray(trace.own_position_m, np.float64).reshape(-1, 2)]
    if len(trace.target_ids):
        pts.append(np.asarray(trace.target_position_m, np.float64).reshape(-1, 2))
    p = np.concatenate(pts)
    return rows_where(p, rows_finite(p))


def map_bounds_m(trace: Trace, bathymetry: tuple[np.ndarray, float, float, float] | None = None,
                 shallow_m: float = 0.0, margin: float = 0.12,
                 min_span_m: float = 500.0) -> tuple[float, float, float, float] | None:
    """Initial east-north box ``(east_min, east_max, north_min, north_max)`` of the 2-D views: the
    tracks, plus land and water shallower than ``shallow_m`` within ``FEATURE_REACH_M`` of them
    (when a depth grid is given), plus ``margin`` on each side."""
    p = track_points_m(trace)
    if len(p) == 0:
        return None
    lo, hi = column_min(p), column_max(p)
    if bathymetry is not None:
        near = nearby_features_m(bathymetry, (lo[0], hi[0], lo[1], hi[1]), FEATURE_REACH_M, max(shallow_m, 0.0))
        if len(near):
            lo, hi = np.minimum(lo, column_min(near)), np.maximum(hi, column_max(near))
    center, span = 0.5 * (lo + hi), np.maximum(hi - lo, min_span_m) * (1.0 + 2.0 * margin)
    return (float(center[0] - span[0] / 2), float(center[0] + span[0] / 2),
            float(center[1] - span[1] / 2), float(center[1] + span[1] / 2))


def to_visual_bounds(bounds_m: tuple[float, float, float, float] | None) -> rrb.VisualBounds2D | None:
    """East-north box -> 2-D view bounds in display coordinates (the north-up flip: ``y = -north``)."""
    if bounds_m is None:
        return None
    e0, e1, n0, n1 = bounds_m
    return rrb.VisualBounds2D(x_range=[e0, e1], y_range=[-n1, -n0])


def view_bounds(trace: Trace, margin: float = 0.12, min_span_m: float = 500.0) -> rrb.VisualBounds2D | None:
    """Initial 2-D bounds covering the tracks only (see :func:`map_bounds_m` for charts)."""
    return to_visual_bounds(map_bounds_m(trace, margin=margin, min_span_m=min_span_m))


def scene_view(bounds_m: tuple[float, float, float, float] | None, exaggeration: float) -> rrb.Spatial3DView:
    """The 3-D tab: looking north-east and down onto ``bounds_m`` (the tracks) from the south-west."""
    eye = None
    if bounds_m is not None:
        e0, e1, n0, n1 = bounds_m
        cx, cy, span = 0.5 * (e0 + e1), 0.5 * (n0 + n1), max(e1 - e0, n1 - n0)
        eye = rrb.EyeControls3D(kind="Orbital", position=[cx - 0.3 * span, cy - 0.6 * span, 0.35 * span],
                                look_target=[cx, cy, 0.0], eye_up=[0.0, 0.0, 1.0])
    return rrb.Spatial3DView(name=f"3-D scene (vertical exaggeration x{exaggeration:g})", origin="/scene",
                             eye_controls=eye, background=[12, 16, 24, 255])


def default_blueprint(trace: Trace | None = None, *, geo: bool = False, pi_table: bool = True,
                      bounds_m: tuple[float, float, float, float] | None = None,
                      exaggeration: float | None = None) -> rrb.Blueprint:
    """The layout saved into every file.

    Left: tabs with the 2-D map (state at the time cursor, legend, chart), the radar noise cloud
    (every detection up to the cursor over the true trajectories), the 3-D scene (when
    ``exaggeration`` is given) and, when geo-referenced, the map view. Right: a grid of time series
    (speed, heading, rudder, shaft, distance to targets, UKC, TCPA, DCPA) over the whole run, the
    collision-avoidance trigger and the PI table.
    """
    if bounds_m is None and trace is not None:
        bounds_m = map_bounds_m(trace)
    bounds = to_visual_bounds(bounds_m)
    map_view = rrb.Spatial2DView(
        name="Map (north up)", origin="/", visual_bounds=bounds,
        contents=["+ /world/**", "+ /sensors/**", "+ /stack/**", "+ /map/**", "+ /legend/**", "- /map/occupancy"],
    )
    trajectories = ["+ /world/own_ship/trajectory"]
    if trace is None:
        trajectories = ["+ /world/**"]
    else:
        trajectories += [f"+ /world/targets/{entity_part(tid)}/trajectory" for tid in trace.target_ids]
    cloud_view = rrb.Spatial2DView(
        name="Radar noise cloud over true tracks (all scans to cursor)", origin="/", visual_bounds=bounds,
        contents=["+ /sensors/radar/**", *trajectories, "+ /map/bathymetry", "+ /map/contours/**"],
        time_ranges=rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                         end=rrb.TimeRangeBoundary.cursor_relative(seconds=0.0)),
    )
    left: list[rrb.View] = [map_view, cloud_view]
    if exaggeration is not None:
        tracks = None if trace is None else map_bounds_m(trace, margin=0.0)
        left.append(scene_view(tracks or bounds_m, exaggeration))
    if geo:
        left.append(rrb.MapView(name="Chart (geographic)", origin="/geo", zoom=13.0))
    whole_run = rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())

    def plot(name: str, origin: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(name=name, origin=origin, axis_x=rrb.TimeAxis(view_range=whole_run))

    series = [
        plot("Speed [m/s]: actual vs desired", "/metrics/speed"),
        plot("Heading [deg, -180..180]: actual vs desired", "/metrics/heading"),
        plot("Rudder [deg]", "/metrics/rudder"),
        plot("Shaft [rpm]", "/metrics/shaft"),
        plot("Distance to targets [m]", "/metrics/distance_m"),
        plot("UKC [m]", "/metrics/ukc_m"),
        plot("TCPA per track [s]", "/metrics/tcpa_s"),
        plot("DCPA per track [m]", "/metrics/dcpa_m"),
    ]
    right_parts: list[Any] = [
        rrb.Grid(*series, grid_columns=2),
        rrb.StateTimelineView(name="CA trigger", origin="/stack/ca", time_view=rrb.TimeAxis(view_range=whole_run)),
        rrb.StateTimelineView(name="Sensor faults, stack's visibility estimate", origin="/",
                              contents=["+ /sensors/faults/**", "+ /stack/visibility/**"],
                              time_view=rrb.TimeAxis(view_range=whole_run)),
    ]
    shares = [6.0, 1.0, 1.0]
    if pi_table:
        right_parts.append(rrb.TextDocumentView(name="PIs", origin="/report"))
        shares.append(2.5)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(*left, active_tab=0),
            rrb.Vertical(*right_parts, row_shares=shares),
            column_shares=[1.1, 1.0],
        ),
        # following: the cursor goes to the end of the data as soon as they are loaded
        rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state="following"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )
