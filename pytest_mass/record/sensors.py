"""The ``/sensors`` entities: GNSS fixes and radar echoes (target detections and clutter) per scan."""

from __future__ import annotations

import numpy as np
import rerun as rr

from pytest_mass.record.arrow import columns
from pytest_mass.record.columns import held_rows, log_grouped_points, log_style, send
from pytest_mass.record.style import CLUTTER_COLOR, GNSS_COLOR, severity_color
from pytest_mass.trace import Trace


def log_sensors(rec: rr.RecordingStream, trace: Trace, t: np.ndarray, severity: float) -> None:
    """``/sensors/gnss`` (one row per fix: the trace holds each fix until the next, ``columns.held_rows``)
    and ``/sensors/radar/{detections,clutter}`` (one row per scan)."""
    gnss = np.asarray(trace.gnss_position_m, np.float64)
    fix = held_rows(gnss)
    send(rec, "/sensors/gnss", t[fix], columns(rr.Points2D, positions=gnss[fix]))
    log_style(rec, "/sensors/gnss", rr.Points2D.from_fields, colors=[GNSS_COLOR], radii=[-1.5])
    det_t = np.asarray(trace.det_t_s, np.float64)
    det_pos = np.asarray(trace.det_position_m, np.float64).reshape(-1, 2)
    truth = np.asarray(trace.det_truth_index, np.int64)
    real = truth >= 0
    log_grouped_points(rec, "/sensors/radar/detections", det_t[real], det_pos[real])
    log_style(rec, "/sensors/radar/detections", rr.Points2D.from_fields, colors=[severity_color(severity)],
              radii=[-2.5])
    log_grouped_points(rec, "/sensors/radar/clutter", det_t[~real], det_pos[~real])
    log_style(rec, "/sensors/radar/clutter", rr.Points2D.from_fields, colors=[CLUTTER_COLOR], radii=[-2.0])
