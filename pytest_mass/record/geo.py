"""The ``/geo`` entities for the map view: ships, target echoes and plans in latitude/longitude.

Local east-north metres are converted with :class:`pytest_mass.world.geo.LocalFrame` (transverse
Mercator on WGS84 around the scenario origin), at most once per ``GEO_PERIOD_S`` of sim time for
the ships.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from pytest_mass.record.arrow import columns, log_static
from pytest_mass.record.columns import entity_part, log_style, send
from pytest_mass.record.style import GLOBAL_PLAN_COLOR, OWN_COLOR, REROUTE_COLOR, TARGET_COLORS, dim
from pytest_mass.record.world import hull_rows
from pytest_mass.trace import Trace
from pytest_mass.world.geo import LocalFrame

GEO_PERIOD_S = 1.0
"""Geographic positions (``/geo``, for the map view) are logged once per this much sim time."""


def to_lat_lon(origin_lat_lon: tuple[float, float], east_m: np.ndarray, north_m: np.ndarray) -> np.ndarray:
    """(..., 2) [lat, lon] in degrees of local east-north points around ``origin_lat_lon`` (degrees)."""
    lat0, lon0 = float(origin_lat_lon[0]), float(origin_lat_lon[1])
    lon, lat = LocalFrame(lat0, lon0).to_lonlat(np.asarray(east_m, np.float64), np.asarray(north_m, np.float64))
    return np.stack([np.asarray(lat, np.float64), np.asarray(lon, np.float64)], axis=-1)


def log_geo(rec: rr.RecordingStream, trace: Trace, t: np.ndarray, origin: tuple[float, float]) -> None:
    """Every ``/geo`` entity (only written when the scenario has a geographic origin)."""
    def ll(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, np.float64).reshape(-1, 2)
        return to_lat_lon(origin, p[:, 0], p[:, 1])

    g = hull_rows(t, GEO_PERIOD_S)
    tg = t[g]
    own = ll(np.asarray(trace.own_position_m, np.float64)[g])
    send(rec, "/geo/own_ship", tg, columns(rr.GeoPoints, positions=own))
    log_style(rec, "/geo/own_ship", rr.GeoPoints.from_fields, colors=[OWN_COLOR], radii=[-5.0])
    log_static(rec, "/geo/own_ship/trajectory", rr.GeoLineStrings(lat_lon=[own], colors=[dim(OWN_COLOR)], radii=[-1.5]))
    for k, tid in enumerate(trace.target_ids):
        color = TARGET_COLORS[k % len(TARGET_COLORS)]
        pos = ll(np.asarray(trace.target_position_m[k], np.float64)[g])
        ent = f"/geo/targets/{entity_part(tid)}"
        send(rec, ent, tg, columns(rr.GeoPoints, positions=pos))
        log_style(rec, ent, rr.GeoPoints.from_fields, colors=[color], radii=[-5.0])
        log_static(rec, f"{ent}/trajectory", rr.GeoLineStrings(lat_lon=[pos], colors=[dim(color)], radii=[-1.5]))
    truth = np.asarray(trace.det_truth_index, np.int64)
    det_t = np.asarray(trace.det_t_s, np.float64)
    if len(det_t):
        det = ll(trace.det_position_m)
        real = truth >= 0
        order = np.argsort(det_t[real], kind="stable")
        times, counts = np.unique(det_t[real][order], return_counts=True)
        send(rec, "/geo/radar/detections", times,
             columns(rr.GeoPoints, lengths=counts, positions=det[real][order]))
        log_style(rec, "/geo/radar/detections", rr.GeoPoints.from_fields, radii=[-2.0])
    for name, plans, color in (("global", trace.global_paths, GLOBAL_PLAN_COLOR),
                               ("reroute", trace.reroutes, REROUTE_COLOR)):
        if not plans:
            continue
        plans = sorted(plans, key=lambda p: p[0])
        wps = [ll(p[1]) for p in plans]
        send(rec, f"/geo/plan/{name}", np.array([p[0] for p in plans], np.float64),
             columns(rr.GeoLineStrings, lengths=[1 if len(w) else 0 for w in wps], line_strings=[w for w in wps if len(w)]))
        log_style(rec, f"/geo/plan/{name}", rr.GeoLineStrings.from_fields, colors=[color], radii=[-2.0])
