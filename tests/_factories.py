"""Hand-built traces for unit tests of the PI engine and the recorder (no simulation involved)."""

from __future__ import annotations

import types

import numpy as np

from pytest_mass.trace import Trace


def straight_trace(*, dt_s: float = 1.0, n: int = 101, own_speed_mps: float = 10.0,
                   targets: list[tuple[str, tuple[float, float], float, float]] | None = None,
                   depth_m: float = np.inf, draft_m: float = 9.5) -> Trace:
    """Own ship from (0, 0) due north at ``own_speed_mps``; targets as (id, start, heading_rad, speed)."""
    t = np.arange(n) * dt_s
    own = np.stack([np.zeros(n), own_speed_mps * t], axis=1)
    targets = targets or []
    k = len(targets)
    tp = np.zeros((k, n, 2))
    th = np.zeros((k, n))
    ts = np.zeros((k, n))
    for j, (_, start, hdg, spd) in enumerate(targets):
        tp[j] = np.asarray(start) + spd * t[:, None] * np.array([np.sin(hdg), np.cos(hdg)])
        th[j] = hdg
        ts[j] = spd
    z = np.zeros(n)
    return Trace(
        t_s=t, own_position_m=own, own_heading_rad=z.copy(), own_sog_mps=np.full(n, own_speed_mps),
        own_u_mps=np.full(n, own_speed_mps), own_yaw_rate_rps=z.copy(), own_roll_rad=z.copy(),
        rudder_rad=z.copy(), shaft_rpm=np.full(n, 80.0), rudder_cmd_rad=z.copy(), shaft_cmd_rpm=np.full(n, 80.0),
        depth_m=np.full(n, depth_m), ukc_m=np.full(n, depth_m) - draft_m, gnss_position_m=own.copy(),
        desired_heading_rad=z.copy(), desired_speed_mps=np.full(n, own_speed_mps), ca_active=np.zeros(n, bool),
        stack_position_m=own.copy(), target_ids=[x[0] for x in targets], target_position_m=tp,
        target_heading_rad=th, target_speed_mps=ts, target_length_m=np.full(k, 175.0),
        target_beam_m=np.full(k, 25.4), own_length_m=175.0, own_beam_m=25.4, own_draft_m=draft_m,
        det_t_s=np.zeros(0), det_position_m=np.zeros((0, 2)), det_range_m=np.zeros(0), det_bearing_rad=np.zeros(0),
        det_snr_db=np.zeros(0), det_truth_index=np.zeros(0, np.int64), scan_t_s=np.zeros(0),
        trk_t_s=np.zeros(0), trk_id=np.zeros(0, np.int64), trk_position_m=np.zeros((0, 2)),
        trk_velocity_mps=np.zeros((0, 2)), trk_covariance=np.zeros((0, 4, 4)), trk_confirmed=np.zeros(0, bool),
        trk_tcpa_s=np.zeros(0), trk_dcpa_m=np.zeros(0), trk_encounter=np.zeros(0, str),
    )


def env_weather(**kw: float) -> types.SimpleNamespace:
    """The weather attributes the environment reads (calm by default), as a plain namespace."""
    base = dict(hs_m=0.0, tp_s=8.0, wind_speed_mps=0.0, wind_from_deg=0.0, current_speed_mps=0.0,
                current_to_deg=0.0)
    base.update(kw)
    return types.SimpleNamespace(**base)
