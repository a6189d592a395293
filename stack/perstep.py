"""The baseline's per-step work as one numba kernel: own-ship filter, ILOS guidance, final goal approach,
crab angle, heading autopilot and speed controller, bit-identical to their Python forms.

Source: the Python forms it compiles, operation for operation and in the same order (no fastmath, so no
contraction into fused multiply-adds): ``navigation.OwnShipFilter.update`` (and its dead reckoning),
``guidance.ILOSGuidance.update``, ``baseline.BaselineStack._goal_approach`` and ``_crab``,
``control.HeadingAutopilot.update`` and ``control.SpeedController.update``. ``min``/``max`` are written as
the conditional expressions CPython evaluates (``max(a, b)`` is ``b if b > a else a``); ``math.hypot`` is
CPython's own algorithm (``vector_norm`` of ``Modules/mathmodule.c``: exact squares, compensated sum, one
correction step), not the C library's, which differs in the last bit; ``x ** 2`` is the C library's
``pow`` (CPython's), not ``x * x``, which also differs; the angle wrap is ``interfaces.wrap_angle`` itself,
compiled. ``tests/test_perstep_kernel.py`` checks every piece and whole runs against the Python forms bit
for bit.

The state lives in one float64 array (layout below) that :func:`pack` fills from the Python objects and
:func:`unpack` writes back, so the objects are the truth whenever Python code reads them (the stack runs
its Python forms on the steps with a radar scan, at the first step and when the route has fewer than two
waypoints, between an ``unpack`` and a ``pack``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numba import carray, cfunc, njit, types

from pytest_mass import interfaces

from .scan_kernels import drop_stale_cache, py_hypot, wrap

# the kernels compile in interfaces.wrap_angle and scan_kernels' hypot
drop_stale_cache(__file__, interfaces.__file__, str(Path(__file__).with_name("scan_kernels.py")))

_wrap = wrap  # the one angle-wrap helper, compiled (scan_kernels.wrap)
hypot = py_hypot  # CPython's math.hypot, bit for bit (scan_kernels.py_hypot)

# state X: own-ship filter, autopilot, speed controller, stack (crab, approach, reroute mode), two ILOS
EAST, NORTH, VE, VN, HDG, YAWR, SPD, T_S, NAV_INIT = range(9)
PSI_REF, R_REF, A_REF, FF, AP_Z, AP_INIT, RUDDER = range(9, 16)
SP_Z = 16
CRAB, CRAB_N, APP_ACTIVE, APP_HOLD, APP_SLOW, REROUTE_SPD, REROUTED, FOLLOW = range(17, 25)
G_ROUTE, G_REROUTE = 25, 33  # + 0 index, 1 y_int, 2 cross-track, 3 finished, 4 lookahead, 5 kappa, 6 acceptance, 7 y_int limit
N_STATE = 41
# parameters P: filter gains, autopilot config, speed controller, stack config, speed -> rpm map from MAP
K_POS, K_VEL, K_PSI, K_RATE = range(4)
(NOM_K, NOM_T, REF_U, WN, ZETA, DMAX, REF_R, FULL_RUD, MAX_RATE, MIN_RATE, REF_TC, REF_ORDER, REF_WN, REF_ZETA,
 REF_FRAC, REF_EXP, RPM_PER_MPS, RACE_FLOOR, I_ZONE, FEEDFWD) = range(4, 24)
SP_KP, SP_KI, SP_MIN, SP_MAX = range(24, 28)
(GOAL_E, GOAL_N, GOAL_R, APP_DIST, REACH, APP_FAC, CRUISE, STEERAGE, R_MIN, CRAB_TC, CRAB_LIM, DT, CRAB_ON,
 ON_CHART, TWO) = range(28, 43)
N_MAP, MAP = 43, 44

@njit(cache=True)
def _filter(X, P, pe, pn, sog, cog, hdg, yr, spd, t, gnss_ok):  # noqa: ANN001, ANN202 - numba
    """``OwnShipFilter.update``."""
    initialised = X[NAV_INIT] != 0.0
    if initialised and (not gnss_ok or not math.isfinite(pe)):
        d = t - X[T_S]  # _dead_reckon
        dt = 0.0 if d < 0.0 else d
        X[T_S] = t
        v = hypot(X[VE], X[VN])
        crab = _wrap(math.atan2(X[VE], X[VN]) - X[HDG], -math.pi) if v > 0.1 else 0.0
        X[YAWR] += P[K_RATE] * (yr - X[YAWR])
        psi_pred = X[HDG] + yr * dt
        X[HDG] = _wrap(psi_pred + P[K_PSI] * _wrap(hdg - psi_pred, -math.pi), 0.0)
        X[SPD] += 0.2 * (spd - X[SPD])
        X[VE] = v * math.sin(X[HDG] + crab)
        X[VN] = v * math.cos(X[HDG] + crab)
        X[EAST] += X[VE] * dt
        X[NORTH] += X[VN] * dt
        return
    ve_m = sog * math.sin(cog)
    vn_m = sog * math.cos(cog)
    if not initialised:
        X[EAST], X[NORTH], X[VE], X[VN] = pe, pn, ve_m, vn_m
        X[HDG] = _wrap(hdg, 0.0)
        X[YAWR], X[SPD], X[T_S], X[NAV_INIT] = yr, spd, t, 1.0
        return
    dt = t - X[T_S]
    if dt <= 0.0:
        dt = 0.0
    X[T_S] = t
    kv = P[K_VEL]
    ve = X[VE]
    vn = X[VN]
    ve += kv * (ve_m - ve)
    vn += kv * (vn_m - vn)
    X[VE] = ve
    X[VN] = vn
    e_pred = X[EAST] + ve * dt
    n_pred = X[NORTH] + vn * dt
    kp = P[K_POS]
    X[EAST] = e_pred + kp * (pe - e_pred)
    X[NORTH] = n_pred + kp * (pn - n_pred)
    X[YAWR] += P[K_RATE] * (yr - X[YAWR])
    psi_pred = X[HDG] + yr * dt
    X[HDG] = _wrap(psi_pred + P[K_PSI] * _wrap(hdg - psi_pred, -math.pi), 0.0)
    X[SPD] += 0.2 * (spd - X[SPD])


@njit(cache=True)
def _ilos(X, G, S, east, north, dt_s, two):  # noqa: ANN001, ANN202 - numba
    """``ILOSGuidance.update`` on the guidance state ``X[G:G + 8]`` and its segment table ``S``."""
    n_wp = S.shape[0]
    k = int(X[G])
    e0, n0, e1, n1, seg, pi_h, sp, cp = S[k, 0], S[k, 1], S[k, 2], S[k, 3], S[k, 4], S[k, 5], S[k, 6], S[k, 7]
    if seg < 1e-9:
        return _wrap(math.atan2(e1 - east, n1 - north), 0.0)
    re, rn = east - e0, north - n0
    along = rn * cp + re * sp
    while k < n_wp - 1 and seg - along < X[G + 6]:
        k += 1
        X[G] = k
        X[G + 1] = 0.0
        e0, n0, e1, n1, seg = S[k, 0], S[k, 1], S[k, 2], S[k, 3], S[k, 4]
        if seg < 1e-9:
            continue
        pi_h, sp, cp = S[k, 5], S[k, 6], S[k, 7]
        re, rn = east - e0, north - n0
        along = rn * cp + re * sp
    if k == n_wp - 1 and along >= seg:
        X[G + 3] = 1.0
    y_e = -rn * sp + re * cp
    X[G + 2] = y_e
    delta = X[G + 4]
    kap = X[G + 5]
    yi = X[G + 1]
    yi += dt_s * delta * y_e / (delta * delta + (y_e + kap * yi) ** two)
    lim = X[G + 7]
    yi = lim if yi > lim else (-lim if yi < -lim else yi)
    X[G + 1] = yi
    return _wrap(pi_h - math.atan((y_e + kap * yi) / delta), 0.0)


@njit(cache=True)
def turn_rate_limit(P, speed_mps):  # noqa: ANN001, ANN201 - numba
    """``HeadingAutopilot.turn_rate_limit``."""
    q = P[FULL_RUD] / P[DMAX]
    R = P[REF_R] * (q if q > 1.0 else 1.0)
    r = (0.0 if speed_mps < 0.0 else speed_mps) / R
    return P[MIN_RATE] if r < P[MIN_RATE] else (P[MAX_RATE] if r > P[MAX_RATE] else r)


@njit(cache=True)
def _goal_approach(X, P, psi_d, u_d):  # noqa: ANN001, ANN202 - numba
    """``BaselineStack._goal_approach`` up to the chart's line-of-sight test: (angle, speed, angle is a
    heading, the line to the goal must be tested, the goal's bearing wrapped)."""
    goal_e, goal_n = P[GOAL_E], P[GOAL_N]
    ge, gn = goal_e - X[EAST], goal_n - X[NORTH]
    dist = hypot(ge, gn)
    finished = X[G_ROUTE + 3] != 0.0
    off_route = abs(X[G_ROUTE + 2]) > 0.5 * P[GOAL_R] or finished
    if X[APP_ACTIVE] != 0.0:
        active = dist <= 2.0 * P[APP_DIST] or finished
    else:
        active = (dist <= P[APP_DIST] and off_route) or finished
    X[APP_ACTIVE] = 1.0 if active else 0.0
    if not active or dist <= P[GOAL_R] * 0.5:
        X[APP_HOLD] = X[APP_SLOW] = 0.0
        return psi_d, u_d, False, False, 0.0
    bearing = math.atan2(ge, gn)
    psi = X[HDG]
    rel = _wrap(bearing - psi, -math.pi)
    sig = 1.0 if rel >= 0.0 else -1.0
    u = 0.5 if X[SPD] < 0.5 else X[SPD]
    uu = 0.0 if u < 0.0 else u  # turning_radius_m
    a = uu / turn_rate_limit(P, uu)
    R = P[R_MIN] if P[R_MIN] > a else a
    ce = X[EAST] + sig * R * math.cos(psi)
    cn = X[NORTH] - sig * R * math.sin(psi)
    d_c = hypot(goal_e - ce, goal_n - cn)
    hold = d_c < P[REACH] * R if X[APP_HOLD] != 0.0 else d_c < 0.8 * R
    X[APP_HOLD] = 1.0 if hold else 0.0
    if hold:
        X[APP_SLOW] = 1.0
    cruise, steer = P[CRUISE], P[STEERAGE]
    m = steer if steer < cruise else cruise
    a = P[APP_FAC] * cruise
    u_slow = m if m > a else a
    u_out = (u_slow if u_slow < u_d else u_d) if X[APP_SLOW] != 0.0 else u_d
    if hold:
        return X[PSI_REF], u_out, True, False, 0.0
    if P[ON_CHART] != 0.0:  # the caller tests the line to the goal with the hull margin
        return psi_d, u_out, False, True, _wrap(bearing, 0.0)
    return _wrap(bearing, 0.0), u_out, False, False, 0.0


@njit(cache=True)
def guide(X, P, S_route, S_reroute):  # noqa: ANN001, ANN201 - numba
    """The guidance part of ``BaselineStack.step`` after the filter: (heading or course setpoint, speed,
    it is a heading, the line to the goal must be tested on the chart, the goal's bearing)."""
    rerouted = X[REROUTED] != 0.0
    on_reroute = rerouted and X[FOLLOW] == 0.0
    if on_reroute:
        psi_d = _ilos(X, G_REROUTE, S_reroute, X[EAST], X[NORTH], P[DT], P[TWO])
    else:
        psi_d = _ilos(X, G_ROUTE, S_route, X[EAST], X[NORTH], P[DT], P[TWO])
    u_d = X[REROUTE_SPD] if rerouted else P[CRUISE]
    if not on_reroute:
        return _goal_approach(X, P, psi_d, u_d)
    return psi_d, u_d, False, False, 0.0


@njit(cache=True)
def _crab(X, P):  # noqa: ANN001, ANN202 - numba
    """``BaselineStack._crab``."""
    if X[SPD] < 1.0 or hypot(X[VE], X[VN]) < 1.0:
        return X[CRAB]
    beta = _wrap(math.atan2(X[VE], X[VN]) - X[HDG], -math.pi)
    X[CRAB_N] += 1.0
    a, b = P[DT] / P[CRAB_TC], 1.0 / X[CRAB_N]
    a = b if b > a else a
    c = X[CRAB] + a * (beta - X[CRAB])
    lim = P[CRAB_LIM]
    c = c if c < lim else lim
    c = c if c > -lim else -lim
    X[CRAB] = c
    return c


@njit(cache=True)
def _autopilot(X, P, psi_d, psi, r_rps, speed, dt_s, shaft_rpm):  # noqa: ANN001, ANN202 - numba
    """``HeadingAutopilot.update`` with a shaft-speed feedback."""
    if X[AP_INIT] == 0.0:
        X[PSI_REF], X[R_REF], X[A_REF], X[AP_Z], X[AP_INIT] = psi, 0.0, 0.0, 0.0, 1.0
    u = speed if speed > 2.0 else 2.0
    u_ref = P[REF_U]
    k = P[NOM_K] * u / u_ref
    t = P[NOM_T] * u_ref / u
    dmax = P[DMAX]
    lim = turn_rate_limit(P, speed)
    e_ref = _wrap(psi_d - X[PSI_REF], -math.pi)
    if P[REF_ORDER] == 1.0:
        rr = e_ref / P[REF_TC]
        rr = lim if rr > lim else (-lim if rr < -lim else rr)
        a_ref = 0.0
        k_ff = k
    else:
        g = u / u_ref
        g = (g if g < 1.0 else 1.0) ** P[REF_EXP]
        rho = shaft_rpm / (P[RPM_PER_MPS] * u)
        rho = 0.0 if rho < 0.0 else (1.0 if rho > 1.0 else rho)
        floor = P[RACE_FLOOR]
        g *= floor + (1.0 - floor) * rho * rho
        k_ref = k * g
        wn, zeta = P[REF_WN], P[REF_ZETA]
        kd = k_ref * P[REF_FRAC] * dmax
        a_brake = kd / t
        ae = abs(e_ref)
        rc = wn / (2.0 * zeta) * ae
        rb = math.sqrt(2.0 * a_brake * ae)
        if rb < rc:
            rc = rb
        if lim < rc:
            rc = lim
        if e_ref < 0.0:
            rc = -rc
        r = X[R_REF]
        a_ref = 2.0 * zeta * wn * (rc - r)
        t1 = t + dt_s
        lo, hi = (-kd - r) / t1, (kd - r) / t1
        a_ref = hi if a_ref > hi else (lo if a_ref < lo else a_ref)
        rr = r + a_ref * dt_s
        k_ff = k_ref
    X[R_REF] = rr
    X[A_REF] = a_ref
    psi_ref = _wrap(X[PSI_REF] + rr * dt_s, 0.0)
    X[PSI_REF] = psi_ref
    wn = P[WN]
    kp = t * wn * wn / k
    kd = (2.0 * P[ZETA] * wn * t - 1.0) / k
    if kd < 0.0:
        kd = 0.0
    ki = wn * kp / 10.0
    e = _wrap(psi - psi_ref, -math.pi)
    ff = (t * a_ref + rr) / k_ff if P[FEEDFWD] != 0.0 else 0.0
    X[FF] = ff
    unsat = ff - (kp * e + kd * (r_rps - rr) + ki * X[AP_Z])
    delta = dmax if unsat > dmax else (-dmax if unsat < -dmax else unsat)
    if abs(e) < P[I_ZONE] and (delta == unsat or (unsat > dmax) == (e < 0.0)):
        X[AP_Z] += e * dt_s
    X[RUDDER] = delta
    return delta


@njit(cache=True)
def feedforward_rpm(P, speed_mps):  # noqa: ANN001, ANN201 - numba
    """``SpeedController.feedforward_rpm``."""
    n = int(P[N_MAP])
    xs, ys = P[MAP:MAP + n], P[MAP + n:MAP + 2 * n]
    if speed_mps <= xs[0]:
        return ys[0]
    for i in range(1, n):
        if speed_mps <= xs[i]:
            f = (speed_mps - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + f * (ys[i] - ys[i - 1])
    return ys[n - 1] + (speed_mps - xs[n - 1]) * (ys[n - 1] - ys[n - 2]) / (xs[n - 1] - xs[n - 2])


@njit(cache=True)
def control(X, P, psi_d, u_d, is_heading, shaft_rpm):  # noqa: ANN001, ANN201 - numba
    """The rest of ``BaselineStack.step``: crab compensation, autopilot, speed controller; (rudder, rpm,
    the guidance heading, the autopilot's reference heading)."""
    if P[CRAB_ON] != 0.0:
        crab = _crab(X, P)
        if not is_heading:
            psi_d = _wrap(psi_d - crab, 0.0)
    speed = X[SPD]
    dt = P[DT]
    rudder = _autopilot(X, P, psi_d, X[HDG], X[YAWR], speed, dt, shaft_rpm)
    err = u_d - speed  # SpeedController.update
    unsat = feedforward_rpm(P, u_d) + P[SP_KP] * err + P[SP_KI] * X[SP_Z]
    hi, lo = P[SP_MAX], P[SP_MIN]
    cmd = hi if unsat > hi else (lo if unsat < lo else unsat)
    if cmd == unsat or (unsat > hi) == (err < 0.0):
        X[SP_Z] += err * dt
    return rudder, cmd, psi_d, X[PSI_REF]


@njit(cache=True)
def step(X, P, S_route, S_reroute, pos, sog, cog, hdg, yr, spd, t, gnss_ok, shaft_rpm):  # noqa: ANN001, ANN201
    """One ordinary step: filter, guidance, control. (0, rudder, rpm, guidance heading, reference heading,
    desired speed), or, when the line to the goal must be tested on the chart first, (1, LOS angle, speed,
    goal bearing, nan, nan): then :func:`control` finishes the step."""
    _filter(X, P, pos[0], pos[1], sog, cog, hdg, yr, spd, t, gnss_ok)
    psi_d, u_d, is_heading, test_line, psi_goal = guide(X, P, S_route, S_reroute)
    if test_line:
        return 1, psi_d, u_d, psi_goal, math.nan, math.nan
    rudder, rpm, psi_g, psi_ref = control(X, P, psi_d, u_d, is_heading, shaft_rpm)
    return 0, rudder, rpm, psi_g, psi_ref, u_d


@njit(cache=True)
def filter_update(X, P, pe, pn, sog, cog, hdg, yr, spd, t, gnss_ok):  # noqa: ANN001, ANN201
    """:func:`step`'s filter alone (``OwnShipFilter.update``; a step with a scan, which runs in Python after it)."""
    _filter(X, P, pe, pn, sog, cog, hdg, yr, spd, t, gnss_ok)


@njit(cache=True)
def steer(X, P, S_route, S_reroute, shaft_rpm):  # noqa: ANN001, ANN201
    """:func:`step` after the filter (a step whose filter update and scan ran in Python): guidance and control,
    with :func:`step`'s results."""
    psi_d, u_d, is_heading, test_line, psi_goal = guide(X, P, S_route, S_reroute)
    if test_line:
        return 1, psi_d, u_d, psi_goal, math.nan, math.nan
    rudder, rpm, psi_g, psi_ref = control(X, P, psi_d, u_d, is_heading, shaft_rpm)
    return 0, rudder, rpm, psi_g, psi_ref, u_d


Q_NX, Q_NP, Q_NROUTE, Q_NREROUTE, Q_TARGETS, Q_LAST_SCAN, Q_PERIOD, Q_LAST_TICK, Q_GUIDANCE, Q_DESIRED, Q_SPEED = range(11)
Q_HEADER = 11
"""The quiet-step state (``BaselineStack.quiet_kernel``): this header, then X, P, the route's and the reroute's
segment tables (row-major, 8 columns)."""


_dbl = types.CPointer(types.float64)


@cfunc(types.int64(_dbl, types.int64, _dbl, _dbl), cache=True)
def quiet_step(state_p, n_state, reading_p, out_p):  # noqa: ANN001, ANN201 - numba
    """``BaselineStack.step`` on a quiet step (pytest_mass.interfaces.QuietSteps): 1 (state unchanged) when the
    AIS fusion's tracking cycle is due (``AisFusion.tick_due``) or the line to the goal must be tested on the
    chart, else :func:`step` and 0."""
    state, reading, out = carray(state_p, (n_state,)), carray(reading_p, (11,)), carray(out_p, (6,))
    t = reading[0]
    if state[Q_TARGETS] != 0.0 and not (t - state[Q_LAST_SCAN] < 1.5 * state[Q_PERIOD]) \
            and not (t - state[Q_LAST_TICK] < state[Q_PERIOD]):
        return 1
    nx, n_p = int(state[Q_NX]), int(state[Q_NP])
    a = Q_HEADER + nx + n_p
    b = a + 8 * int(state[Q_NROUTE])
    X = state[Q_HEADER:Q_HEADER + nx]
    P = state[Q_HEADER + nx:a]
    S_route = state[a:b].reshape((int(state[Q_NROUTE]), 8))
    S_reroute = state[b:b + 8 * int(state[Q_NREROUTE])].reshape((int(state[Q_NREROUTE]), 8))
    before = X.copy()
    code, rudder, rpm, psi_g, psi_ref, u_d = step(X, P, S_route, S_reroute, reading[1:3], reading[3], reading[4],
                                                  reading[5], reading[6], reading[7], t, reading[10] != 0.0,
                                                  reading[9])
    if code != 0:
        X[:] = before
        return 1
    out[0], out[1], out[2], out[3], out[4], out[5] = rudder, rpm, psi_ref, u_d, X[EAST], X[NORTH]
    state[Q_GUIDANCE], state[Q_DESIRED], state[Q_SPEED] = psi_g, psi_ref, u_d
    return 0


# ----------------------------------------------------------------------------------------- the Python side
_GUIDANCE = ("index", "y_int_m", "cross_track_m", "finished", "lookahead_m", "kappa", "acceptance_radius_m",
             "y_int_limit_m")


def params(stack: Any) -> np.ndarray:
    """The parameter array of a reset and started :class:`~pytest_mass_baseline.baseline.BaselineStack`."""
    own, c, sc, cfg = stack.own, stack.autopilot.config, stack.speed_ctl.config, stack.config
    xs, ys = (tuple(float(v) for v in m) for m in (sc.map_speed_mps, sc.map_rpm))
    if len(xs) != len(ys) or len(xs) < 2:
        raise ValueError(f"speed controller map: {len(xs)} speeds and {len(ys)} rpm; expected as many, at least 2")
    values = (own.k_pos, own.k_vel, own.k_psi, own.k_rate,
              c.nomoto_k_per_s, c.nomoto_t_s, c.ref_speed_mps, c.wn_rps, c.zeta, c.max_rudder_rad, c.ref_turn_radius_m,
              c.full_rudder_rad, c.max_ref_rate_rps, c.min_ref_rate_rps, c.ref_time_constant_s, c.ref_order,
              c.ref_wn_rps, c.ref_zeta, c.ref_rudder_fraction, c.ref_speed_exponent, c.rpm_per_mps, c.race_floor,
              c.integral_zone_rad, bool(c.feedforward),
              sc.kp_rpm_per_mps, sc.ki_rpm_per_m, sc.min_rpm, sc.max_rpm,
              stack.goal[0], stack.goal[1], stack.goal_radius_m, cfg.approach_distance_m, cfg.reach_margin,
              cfg.approach_speed_factor, stack.cruise_mps, cfg.min_steerage_speed_mps, cfg.turn_radius_min_m,
              cfg.crab_time_constant_s, cfg.crab_limit_rad, stack.dt_s, bool(stack.on_chart and cfg.crab_compensation),
              bool(stack.on_chart), 2.0, len(xs), *xs, *ys)
    return np.array(values, float)


def segments(guidance: Any) -> np.ndarray:
    """The ILOS segment table (row k: waypoint k-1 -> k, the terms of ``ILOSGuidance._segment(k)``; row 0 unused)."""
    n = len(guidance.waypoints)
    return np.array([(math.nan,) * 8] + [guidance._segment(k) for k in range(1, n)], float).reshape(n if n else 1, 8)


def pack(stack: Any) -> None:
    """The objects' state into ``stack._x`` (and the segment tables of new paths)."""
    own, ap = stack.own, stack.autopilot
    row = [own.east_m, own.north_m, own.v_east_mps, own.v_north_mps, own.heading_rad, own.yaw_rate_rps, own.speed_mps,
           own.t_s, own.initialised, ap.psi_ref, ap.r_ref, ap.a_ref, ap.ff_rad, ap.z, ap.initialised, ap.rudder_rad,
           stack.speed_ctl.z, stack.crab_rad, stack._crab_n, stack.approach_active, stack.approach_hold,
           stack.approach_slow, stack.reroute_speed_mps, len(stack.reroute) > 0, stack.follow_route]
    for g in (stack.route_guidance, stack.reroute_guidance):
        row += [getattr(g, name) for name in _GUIDANCE]
    stack._x[:] = row
    for name in ("route_guidance", "reroute_guidance"):
        g = getattr(stack, name)
        if stack._seg_of.get(name) is not g.waypoints:
            stack._seg_of[name] = g.waypoints
            stack._seg[name] = segments(g)
    stack._seg_route, stack._seg_reroute = stack._seg["route_guidance"], stack._seg["reroute_guidance"]


def unpack(stack: Any) -> None:
    """``stack._x`` into the objects (the types they hold: floats, bools, ints)."""
    x = stack._x.tolist()
    own, ap = stack.own, stack.autopilot
    (own.east_m, own.north_m, own.v_east_mps, own.v_north_mps, own.heading_rad, own.yaw_rate_rps, own.speed_mps,
     own.t_s) = x[EAST:NAV_INIT]
    own.initialised = x[NAV_INIT] != 0.0
    ap.psi_ref, ap.r_ref, ap.a_ref, ap.ff_rad, ap.z = x[PSI_REF:AP_INIT]
    ap.initialised = x[AP_INIT] != 0.0
    ap.rudder_rad = x[RUDDER]
    stack.speed_ctl.z = x[SP_Z]
    stack.crab_rad, stack._crab_n = x[CRAB], int(x[CRAB_N])
    stack.approach_active, stack.approach_hold, stack.approach_slow = (v != 0.0 for v in x[APP_ACTIVE:REROUTE_SPD])
    for g, base in ((stack.route_guidance, G_ROUTE), (stack.reroute_guidance, G_REROUTE)):
        g.index = int(x[base])
        g.y_int_m, g.cross_track_m = x[base + 1], x[base + 2]
        g.finished = x[base + 3] != 0.0
