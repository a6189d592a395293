"""The ``/stack`` entities: what the stack under test reports (own-ship estimate, desired heading and
speed, tracks with 95 % covariance ellipses, global path and reroutes, the CA trigger state)."""

from __future__ import annotations

import numpy as np
import rerun as rr

from pytest_mass.judge.rowwise import rows_finite, rows_where
from pytest_mass.record.arrow import columns
from pytest_mass.record.columns import log_grouped_points, log_style, send, strips2d
from pytest_mass.record.style import (
    CA_STATE_COLORS,
    DESIRED_COLOR,
    GLOBAL_PLAN_COLOR,
    REROUTE_COLOR,
    STACK_OWN_COLOR,
    TENTATIVE_COLOR,
    TRACK_COLORS,
)
from pytest_mass.trace import Trace

COV_ELLIPSE_CHI2_95 = 5.991464547107979
"""Chi-square quantile (2 dof, 95 %): the track ellipse is the 95 % position confidence region."""
ELLIPSE_POINTS = 33  # closed polygon: 32 segments
DESIRED_ARROW_S = 60.0
"""The ``/stack/desired`` arrow is the distance covered in this time at the desired speed."""
TENTATIVE_TRACKS = "/stack/tracks/tentative"


def covariance_ellipses(center_m: np.ndarray, cov_xy: np.ndarray, chi2: float = COV_ELLIPSE_CHI2_95,
                        n_points: int = ELLIPSE_POINTS) -> np.ndarray:
    """(M, n_points, 2) closed polygons of the ``chi2`` confidence ellipse of each 2x2 covariance."""
    cov = 0.5 * (cov_xy + np.swapaxes(cov_xy, -1, -2))
    vals, vecs = np.linalg.eigh(cov)
    radii = np.sqrt(np.clip(vals, 0.0, None) * chi2)  # (M, 2)
    th = np.linspace(0.0, 2.0 * np.pi, n_points)
    unit = np.stack([np.cos(th), np.sin(th)], axis=0)  # (2, P)
    pts = np.einsum("mij,mj,jp->mpi", vecs, radii, unit)
    return center_m[:, None, :] + pts


def log_plan(rec: rr.RecordingStream, entity: str, plans: list[tuple[float, np.ndarray]],
             color: tuple[int, int, int, int]) -> None:
    """One row per plan change: the path as a line strip plus its waypoints; an empty plan clears."""
    if not plans:
        return
    plans = sorted(plans, key=lambda p: p[0])
    times = np.array([p[0] for p in plans], np.float64)
    wps = [np.asarray(p[1], np.float64).reshape(-1, 2) for p in plans]
    n_pts = np.array([len(w) for w in wps])
    all_pts = np.concatenate(wps) if n_pts.sum() else np.zeros((0, 2))
    strips = [w for w in wps if len(w) >= 1]
    strip_counts = np.array([1 if len(w) >= 1 else 0 for w in wps])
    send(rec, entity, times, [
        *columns(rr.Points2D, lengths=n_pts, positions=all_pts),
        *columns(rr.LineStrips2D, lengths=strip_counts, strips=strips2d(strips)),
    ])
    log_style(rec, entity, rr.Points2D.from_fields, colors=[color], radii=[-3.0])
    log_style(rec, entity, rr.LineStrips2D.from_fields, colors=[color], radii=[-1.5])


def log_stack(rec: rr.RecordingStream, trace: Trace, t: np.ndarray) -> None:
    """Every ``/stack`` entity."""
    own = np.asarray(trace.own_position_m, np.float64)
    send(rec, "/stack/own_ship", t, columns(rr.Points2D, positions=np.asarray(trace.stack_position_m, np.float64)))
    log_style(rec, "/stack/own_ship", rr.Points2D.from_fields, colors=[STACK_OWN_COLOR], radii=[-2.0])
    # desired heading and speed: an arrow from the true own position, DESIRED_ARROW_S of travel long
    psi = np.asarray(trace.desired_heading_rad, np.float64)
    v = np.nan_to_num(np.asarray(trace.desired_speed_mps, np.float64)) * DESIRED_ARROW_S
    vec = np.stack([v * np.sin(psi), v * np.cos(psi)], axis=-1)
    ok = rows_finite(vec)
    send(rec, "/stack/desired", t[ok], columns(rr.Arrows2D, origins=rows_where(own, ok), vectors=rows_where(vec, ok)))
    log_style(rec, "/stack/desired", rr.Arrows2D.from_fields, colors=[DESIRED_COLOR], radii=[-1.0])
    log_tracks(rec, trace)
    log_plan(rec, "/stack/plan/global", trace.global_paths, GLOBAL_PLAN_COLOR)
    log_plan(rec, "/stack/plan/reroute", trace.reroutes, REROUTE_COLOR)
    log_ca_trigger(rec, trace, t)


def log_tracks(rec: rr.RecordingStream, trace: Trace) -> None:
    """Tracks that were ever confirmed get an entity each (estimate + covariance ellipse); tentative-only
    tracks (mostly sea clutter) share one point-cloud entity, so clutter cannot explode the entity count."""
    trk_id = np.asarray(trace.trk_id, np.int64)
    trk_t = np.asarray(trace.trk_t_s, np.float64)
    trk_pos = np.asarray(trace.trk_position_m, np.float64).reshape(-1, 2)
    trk_cov = np.asarray(trace.trk_covariance, np.float64).reshape(-1, 4, 4)
    confirmed = np.asarray(trace.trk_confirmed, bool)
    ever_confirmed = np.unique(trk_id[confirmed])
    for j, tid in enumerate(ever_confirmed):
        sel = np.flatnonzero(trk_id == tid)
        sel = sel[np.argsort(trk_t[sel], kind="stable")]
        ent = f"/stack/tracks/{int(tid)}"
        color = np.array(TRACK_COLORS[j % len(TRACK_COLORS)], np.uint8)
        colors = np.repeat(color[None, :], len(sel), axis=0)
        colors[~confirmed[sel], 3] = 110  # tentative samples are faint
        ell = covariance_ellipses(trk_pos[sel], trk_cov[sel, :2, :2])
        send(rec, ent, trk_t[sel], [
            *columns(rr.Points2D, positions=trk_pos[sel], colors=colors),
            *columns(rr.LineStrips2D, strips=strips2d(ell), colors=colors),
        ])
        log_style(rec, ent, rr.Points2D.from_fields, radii=[-3.0], labels=[f"track {int(tid)}"], show_labels=False)
        log_style(rec, ent, rr.LineStrips2D.from_fields, radii=[-1.0])
    tentative = ~np.isin(trk_id, ever_confirmed)
    log_grouped_points(rec, TENTATIVE_TRACKS, trk_t[tentative], trk_pos[tentative])
    log_style(rec, TENTATIVE_TRACKS, rr.Points2D.from_fields, colors=[TENTATIVE_COLOR], radii=[-2.0])


def log_ca_trigger(rec: rr.RecordingStream, trace: Trace, t: np.ndarray) -> None:
    """The CA trigger as a state timeline: one row per change (plus the initial state)."""
    ca = np.asarray(trace.ca_active, bool)
    if len(ca):
        change = np.flatnonzero(np.r_[True, ca[1:] != ca[:-1]])
        states = np.where(ca[change], "active", "inactive")
        log_style(rec, "/stack/ca/trigger", rr.StateConfiguration, values=list(CA_STATE_COLORS),
                  labels=["CA inactive", "CA active"], colors=list(CA_STATE_COLORS.values()))
        send(rec, "/stack/ca/trigger", t[change], columns(rr.StateChange, state=states.tolist()))
