"""The ``/metrics`` entities: scalar time series for the plots (speed, heading, rudder, shaft, UKC,
distance to each target, TCPA/DCPA per track)."""

from __future__ import annotations

import numpy as np
import rerun as rr

from pytest_mass.interfaces import wrap_angles
from pytest_mass.judge.rowwise import row_norm
from pytest_mass.record.columns import log_scalars, log_series
from pytest_mass.record.style import DESIRED_COLOR, OWN_COLOR, TARGET_COLORS, TRACK_COLORS, UKC_COLOR
from pytest_mass.trace import Trace


def signed_deg(angle_rad: np.ndarray) -> np.ndarray:
    """Compass angles as signed degrees, so that courses near north do not jump 0 <-> 360."""
    return np.degrees(wrap_angles(np.asarray(angle_rad, np.float64)))


def log_metrics(rec: rr.RecordingStream, trace: Trace, t: np.ndarray) -> None:
    """Every ``/metrics`` series: one entity per plot, the actual value and the demand as two series of
    it (``columns.log_series``), the distance to each target as one series each of ``/metrics/distance_m``."""
    pair = [OWN_COLOR, DESIRED_COLOR]
    log_series(rec, "/metrics/speed", t, [trace.own_sog_mps, trace.desired_speed_mps],
               names=["SOG actual [m/s]", "desired [m/s]"], colors=pair)
    log_series(rec, "/metrics/heading", t, [signed_deg(trace.own_heading_rad), signed_deg(trace.desired_heading_rad)],
               names=["heading actual [deg]", "desired [deg]"], colors=pair)
    log_series(rec, "/metrics/rudder", t, [np.degrees(trace.rudder_rad), np.degrees(trace.rudder_cmd_rad)],
               names=["rudder actual [deg]", "rudder command [deg]"], colors=pair)
    log_series(rec, "/metrics/shaft", t, [trace.shaft_rpm, trace.shaft_cmd_rpm],
               names=["shaft actual [rpm]", "shaft command [rpm]"], colors=pair)
    log_scalars(rec, "/metrics/ukc_m", t, trace.ukc_m, name="UKC [m]", color=UKC_COLOR)
    own = np.asarray(trace.own_position_m, np.float64)
    ids = list(trace.target_ids)
    if ids:
        log_series(rec, "/metrics/distance_m", t,
                   [row_norm(np.asarray(trace.target_position_m[k], np.float64) - own)
                    for k in range(len(ids))],
                   names=[f"{tid} [m]" for tid in ids], colors=[TARGET_COLORS[k % len(TARGET_COLORS)]
                                                                for k in range(len(ids))])
    log_track_series(rec, trace)


def log_track_series(rec: rr.RecordingStream, trace: Trace) -> None:
    """``/metrics/tcpa_s/<track>`` and ``/metrics/dcpa_m/<track>``: each track's samples in time order
    (ties in their trace order), coloured by the track's rank among all track ids. Sorted once for all
    tracks; only tracks with a finite sample are visited (a run has hundreds of clutter tracks)."""
    trk_id = np.asarray(trace.trk_id, np.int64)
    trk_t = np.asarray(trace.trk_t_s, np.float64)
    order = np.argsort(trk_t, kind="stable")
    order = order[np.argsort(trk_id[order], kind="stable")]  # by id, then time, then trace order
    ids, starts = np.unique(trk_id[order], return_index=True)
    if len(ids) == 0:
        return
    bounds, t = np.r_[starts, len(order)], trk_t[order]
    tcpa = np.asarray(trace.trk_tcpa_s, np.float64)[order]
    dcpa = np.asarray(trace.trk_dcpa_m, np.float64)[order]
    visit = np.add.reduceat(np.isfinite(tcpa) | np.isfinite(dcpa), starts) > 0
    for j in np.flatnonzero(visit):
        tid, sel, color = int(ids[j]), slice(bounds[j], bounds[j + 1]), TRACK_COLORS[j % len(TRACK_COLORS)]
        log_scalars(rec, f"/metrics/tcpa_s/{tid}", t[sel], tcpa[sel], name=f"track {tid} TCPA [s]", color=color)
        log_scalars(rec, f"/metrics/dcpa_m/{tid}", t[sel], dcpa[sel], name=f"track {tid} DCPA [m]", color=color)
