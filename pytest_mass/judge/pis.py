"""The PI engine: performance indicators computed from ground truth after a run.

Every PI is scored on the true trajectories in a :class:`~pytest_mass.trace.Trace` (never on the
stack's estimates), except that speed and heading errors compare truth with the stack's *desired*
values, as in the reference framework. The formulas are documented in ``docs/PIS.md``; the names
below are the fixed set a scenario's ``expect`` block may use.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pytest_mass.interfaces import wrap_angles
from pytest_mass.judge.colreg import ColregResult, evaluate_trace
from pytest_mass.judge.colreg_pis import colreg_pis, gate_exemptions
from pytest_mass.judge.hull import hull_corners, hull_distance_m, segment_point_distance
from pytest_mass.judge.rowwise import row_norm
from pytest_mass.trace import Trace

CHATTER_GAP_S = 60.0
"""CA episodes separated by less than this belong to one encounter window (see docs/PIS.md)."""
TRACK_MATCH_M = 500.0
"""A track sample is scored against the nearest true target within this distance."""


def _path_length(points: np.ndarray) -> float:
    return float(row_norm(np.diff(points, axis=0)).sum()) if len(points) > 1 else 0.0


MIN_LEG_M = 10.0
"""Route legs shorter than this (e.g. from the true start to the stack's estimated start) are dropped."""


def _simplify_route(points: np.ndarray) -> np.ndarray:
    """Drop points closer than MIN_LEG_M to the previous kept one (the last point always stays)."""
    keep = [points[0]]
    for p in points[1:]:
        if np.hypot(*(p - keep[-1])) >= MIN_LEG_M:
            keep.append(p)
    if len(keep) == 1:
        keep.append(points[-1])
    return np.array(keep, float)


def ca_episodes(t_s: np.ndarray, active: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) times of each maximal run of ``active``."""
    a = np.concatenate([[False], active.astype(bool), [False]])
    edges = np.flatnonzero(np.diff(a.astype(np.int8)))
    starts, ends = edges[0::2], edges[1::2] - 1
    return [(float(t_s[s]), float(t_s[e])) for s, e in zip(starts, ends, strict=True)]


def ca_chatter(episodes: list[tuple[float, float]], n_encounters: int, gap_s: float = CHATTER_GAP_S) -> int:
    """Transitions beyond one activation and one deactivation per encounter.

    Episodes whose gap is shorter than ``gap_s`` form one encounter window; each extra episode
    inside a window is 2 chattering transitions; windows beyond ``n_encounters`` add 2 each.
    """
    if not episodes:
        return 0
    windows = 1
    extra = 0
    for (_, prev_end), (start, _) in zip(episodes, episodes[1:], strict=False):
        if start - prev_end < gap_s:
            extra += 2
        else:
            windows += 1
    return extra + 2 * max(0, windows - max(n_encounters, 1))


def compute_pis(trace: Trace, *, goal_m: np.ndarray, goal_radius_m: float, restricted_visibility: bool = False,
                narrow_channel: bool | np.ndarray = False,
                colreg: tuple[Sequence[ColregResult], dict[str, str]] | None = None) -> dict[str, float | bool | int]:
    """All PIs of one run as plain Python values (float, bool, int) keyed as in ``expect``.

    ``restricted_visibility`` (Rule 19) and ``narrow_channel`` (Rule 9; one flag or one per step) go
    to the COLREG judge; ``colreg`` passes its verdicts and the gate exemptions
    (:func:`~pytest_mass.judge.colreg_pis.gate_exemptions`) when the caller has them already (:func:`pytest_mass.judge.judgement.judge_run`)."""
    t = trace.t_s
    pos = trace.own_position_m
    hdg = trace.own_heading_rad
    pis: dict[str, float | bool | int] = {}

    # --- passing distances
    def own_corners(rows: slice | np.ndarray) -> np.ndarray:  # only where a target is near (element-wise: the same)
        return hull_corners(pos[rows], hdg[rows], trace.own_length_m, trace.own_beam_m)

    r_own = math.hypot(trace.own_length_m / 2.0, trace.own_beam_m / 2.0)
    mpd_all, hull_all = math.inf, math.inf
    for k, tid in enumerate(trace.target_ids):
        d = row_norm(trace.target_position_m[k] - pos)
        i_min = int(np.argmin(d))
        t_len, t_beam = float(trace.target_length_m[k]), float(trace.target_beam_m[k])
        # the hull distance is at least the centre distance less both half diagonals, so only the steps
        # with d < (hull distance at the closest centres) + r_own + r_target can hold its minimum
        i = slice(i_min, i_min + 1)
        hd_cpa = float(hull_distance_m(own_corners(i), hull_corners(trace.target_position_m[k][i],
                                                                    trace.target_heading_rad[k][i], t_len, t_beam))[0])
        near = d <= hd_cpa + r_own + math.hypot(t_len / 2.0, t_beam / 2.0) + 1e-6
        tc = hull_corners(trace.target_position_m[k][near], trace.target_heading_rad[k][near], t_len, t_beam)
        hd = float(hull_distance_m(own_corners(near), tc).min())
        pis[f"mpd_m.{tid}"] = float(d[i_min])
        pis[f"mpd_hull_m.{tid}"] = hd
        mpd_all, hull_all = min(mpd_all, float(d[i_min])), min(hull_all, hd)
    pis["mpd_m"] = mpd_all
    pis["mpd_hull_m"] = hull_all

    # --- goal
    # squared distances, exactly as the runner's stop test, so the two never disagree at the boundary
    d = pos - np.asarray(goal_m, float)
    reached = np.flatnonzero(d[:, 0] ** 2 + d[:, 1] ** 2 <= goal_radius_m**2)
    i_end = int(reached[0]) if reached.size else len(t) - 1
    pis["goal_reached"] = bool(reached.size)
    pis["time_to_goal_s"] = float(t[reached[0]]) if reached.size else math.nan

    # --- tracking of desired values (until the goal, when the run stops mattering)
    sl = slice(0, i_end + 1)
    pis["rmse_speed_mps"] = float(np.sqrt(np.mean((trace.own_sog_mps[sl] - trace.desired_speed_mps[sl]) ** 2)))
    herr = wrap_angles(hdg[sl] - trace.desired_heading_rad[sl])
    pis["rmse_heading_deg"] = float(np.degrees(np.sqrt(np.mean(herr**2))))

    # --- depth
    pis["min_depth_m"] = float(np.min(trace.depth_m))
    pis["min_ukc_m"] = float(np.min(trace.ukc_m))
    pis["grounded"] = bool(np.any(trace.ukc_m < 0.0))

    # --- path
    path_len = _path_length(pos[sl])
    pis["path_length_m"] = path_len
    route = trace.global_paths[0][1] if trace.global_paths else np.zeros((0, 2))
    route = _simplify_route(np.vstack([pos[:1], route if len(route) else np.asarray(goal_m, float)[None]]))
    pis["path_ratio"] = path_len / max(_path_length(route), 1e-9)
    a, b = route[:-1], route[1:]
    seg_d = segment_point_distance(pos[sl, None, :], a[None], b[None])  # (n, legs)
    leg = np.argmin(seg_d, axis=1)
    leg_course = np.arctan2(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])[leg]
    pis["max_heading_deviation_deg"] = float(np.degrees(np.max(np.abs(wrap_angles(hdg[sl] - leg_course)))))

    # --- collision-avoidance trigger
    episodes = ca_episodes(t, trace.ca_active)
    pis["ca_triggers"] = len(episodes)
    pis["ca_chatter"] = ca_chatter(episodes, len(trace.target_ids))

    # --- track accuracy (confirmed tracks vs nearest true target at the sample time)
    pis.update(_track_rmse(trace))

    # --- COLREG per target (judge/colreg.py, docs/COLREG.md)
    if colreg is None:
        results = evaluate_trace(trace, restricted_visibility=restricted_visibility, narrow_channel=narrow_channel)
        exempt = gate_exemptions(trace, restricted_visibility=restricted_visibility, narrow_channel=narrow_channel)
    else:
        results, exempt = colreg
    pis.update(colreg_pis(results, trace.target_ids, exempt))
    return pis


def _track_rmse(trace: Trace) -> dict[str, float]:
    conf = trace.trk_confirmed.astype(bool) if trace.trk_t_s.size else np.zeros(0, bool)
    if not conf.any() or not trace.target_ids:
        return {"track_rmse_position_m": math.nan, "track_rmse_velocity_mps": math.nan}
    ts = trace.trk_t_s[conf]
    idx = np.clip(np.searchsorted(trace.t_s, ts - 1e-9), 0, trace.n_steps - 1)
    truth = trace.target_position_m[:, idx, :]  # (K, m, 2)
    err = row_norm(truth - trace.trk_position_m[conf][None])  # (K, m)
    k = np.argmin(err, axis=0)
    cols = np.arange(ts.size)
    e_pos = err[k, cols]
    ok = e_pos < TRACK_MATCH_M
    if not ok.any():
        return {"track_rmse_position_m": math.nan, "track_rmse_velocity_mps": math.nan}
    hdg = trace.target_heading_rad[k, idx]
    spd = trace.target_speed_mps[k, idx]
    v_true = np.stack([spd * np.sin(hdg), spd * np.cos(hdg)], axis=1)
    e_vel = row_norm(v_true - trace.trk_velocity_mps[conf])
    return {"track_rmse_position_m": float(np.sqrt(np.mean(e_pos[ok] ** 2))),
            "track_rmse_velocity_mps": float(np.sqrt(np.mean(e_vel[ok] ** 2)))}
