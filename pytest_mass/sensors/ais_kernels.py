"""The AIS receiver's kernels (numba): every target's reporting interval, the schedule check and the due targets
of one call of :meth:`pytest_mass.sensors.ais.AisSimulator.step`; the due targets' fixes (GNSS bias, antenna
position, velocity, heading, reception) of ``AisSimulator._transmit`` (:func:`decay_args`, :func:`fixes`), and
the heard reports' values as AIS sends them (:func:`receive`: lon/lat, quantisation).

Bit-identical to the NumPy formulation it replaces (``AisSimulator.intervals_s`` and the schedule update
of ``AisSimulator._schedule``; the intervals are ITU-R M.1371-5 Annex 1 Table 1, see
:mod:`pytest_mass.sensors.ais`): only IEEE-exact operations (division, multiplication, comparisons,
``np.minimum``'s NaN rule), in the order of the NumPy expressions; ``np.degrees`` is NumPy's
``x * (180 / pi)``. With a hundred targets the NumPy form cost some twenty array calls per step
(issue 19); the kernel is one call. The fixes are the former per-target float loop (tests/test_ais_schedule.py
keeps it as the oracle): libm's sin, cos, hypot and radians in both; NumPy's exp and arctan2 stay outside. The
reports' values are the former per-report floats (oracle in the same file): ``geo.lonlat_point`` compiled in,
Python's ``round`` as ``np.rint`` (plus 0.0: no rounded -0.0), Python's float ``%``, ``x * (180 / pi)`` for degrees.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pytest_mass.interfaces import wrap_angle
from pytest_mass.world import geo as _geo_module
from pytest_mass.world.geo import lonlat_point
from pytest_mass.world.numba_cache import drop_stale_kernel_cache

# receive() compiles interfaces.wrap_angle and geo.lonlat_point into itself (see numba_cache)
drop_stale_kernel_cache(__file__, wrap_angle.__code__.co_filename, _geo_module.__file__)
_wrap = njit(wrap_angle)  # the project's one angle-wrap helper, compiled (its float form: tests/test_perstep_forms.py)

# ITU-R M.1371-5 Annex 1 Table 1, seconds (the values of pytest_mass.sensors.ais)
_A_ANCHORED_S = 180.0
_A_SLOW_S = 10.0
_A_SLOW_TURNING_S = 10.0 / 3.0
_A_MEDIUM_S = 6.0
_A_MEDIUM_TURNING_S = 2.0
_A_FAST_S = 2.0
_B_SLOW_S = 180.0
_B_S = 30.0
_KN_MPS = 1852.0 / 3600.0
_RAD2DEG = 180.0 / math.pi  # NumPy's degrees(x) = x * (180 / pi), and CPython's math.degrees
_LATLON_UNITS_PER_DEG = 600_000.0  # 1/10000 min (pytest_mass.sensors.ais.LATLON_UNITS_PER_DEG)


@njit(cache=True)
def interval_of(speed_mps, yaw_rate_rad_s, class_a, enabled, anchored, turn_threshold_deg_min):
    """The nominal reporting interval of one target (s; inf for AIS off): ``AisSimulator.intervals_s``."""
    if not enabled:
        return np.inf
    sog_kn = speed_mps / _KN_MPS
    if not class_a:  # class B "CS": 3 min below 2 kn, otherwise 30 s
        return _B_SLOW_S if sog_kn < 2.0 else _B_S
    if anchored and sog_kn <= 3.0:
        return _A_ANCHORED_S
    turning = abs(yaw_rate_rad_s * _RAD2DEG * 60.0) > turn_threshold_deg_min
    if sog_kn <= 14.0:
        return _A_SLOW_TURNING_S if turning else _A_SLOW_S
    if sog_kn <= 23.0:
        return _A_MEDIUM_TURNING_S if turning else _A_MEDIUM_S
    return _A_FAST_S


@njit(cache=True)
def schedule(t, speeds_mps, yaw_rates_rad_s, class_a, enabled, anchored, turn_threshold_deg_min, last_s, next_s,
             interval_s, check_s, bias_t_s, tau_s, transmitted):
    """One schedule check at ``t``, in place: ``interval_s`` of every target, ``next_s = min(next_s, last_s +
    interval)`` (a shorter interval brings the next report forward), and for every due target (``t >= next_s``)
    the next slot (``last = next``, ``next += interval``; more than one interval late: restart at ``t``).
    Returns the due targets' indices (ascending), the earliest time of the next check and the due targets'
    exponents of the GNSS-bias decay, :func:`decay_args` (which also counts their transmissions)."""
    k = speeds_mps.shape[0]
    due = np.empty(k, np.int64)
    n_due = 0
    earliest = np.inf
    for i in range(k):
        iv = interval_of(speeds_mps[i], yaw_rates_rad_s[i], class_a[i], enabled[i], anchored[i],
                         turn_threshold_deg_min)
        interval_s[i] = iv
        if enabled[i]:
            a, b = next_s[i], last_s[i] + iv
            nxt = a if (a < b or a != a) else b  # np.minimum (NaN propagates)
        else:
            nxt = np.inf
        if enabled[i] and t >= nxt:
            last_s[i] = nxt
            step = nxt + iv
            if step <= t:  # more than one interval late (a long step): restart the schedule
                last_s[i] = t
                nxt = t + iv
            else:
                nxt = step
            due[n_due] = i
            n_due += 1
        next_s[i] = nxt
        if nxt < earliest or nxt != nxt:  # np.min (NaN propagates)
            earliest = nxt
    ids = due[:n_due]
    decay = decay_args(ids, bias_t_s, t, tau_s, transmitted)
    check = t + check_s
    if not (check < earliest):  # min(np.min(next_s), t + check_s) with Python's min
        return ids, earliest, decay
    return ids, check, decay


@njit(cache=True)
def decay_args(due, bias_t_s, t, tau_s, transmitted):
    """The exponents -(t - t_last) / tau of the due targets' GNSS-bias decay (0 before their first fix; one
    ``np.exp`` of them follows), and one more transmission counted for each."""
    out = np.empty(due.size)
    for j in range(due.size):
        i = due[j]
        transmitted[i] += 1
        t_last = bias_t_s[i]
        out[j] = -(0.0 if t_last != t_last else t - t_last) / tau_s
    return out


@njit(cache=True)
def _fix(bias, bias_t_s, i, a, z, n, j, t, hdg, cog, spd, pe, pn, offsets, s_b, s_p, s_v):
    """Target ``i``'s fix as the ``j``-th of ``n`` due targets (the draws ``z`` of their call): its GNSS bias
    ``b = a b + sqrt(1 - a^2) w`` (in place, with its time ``t``), the antenna position with the bias and noise,
    and the GNSS velocity with noise (east, north, v_east, v_north): the former per-target float loop."""
    s = math.sqrt(1.0 - a * a)
    be = a * bias[i, 0] + s * (0.0 + s_b * z[2 * j])
    bn = a * bias[i, 1] + s * (0.0 + s_b * z[2 * j + 1])
    bias[i, 0] = be
    bias[i, 1] = bn
    bias_t_s[i] = t
    sh = math.sin(hdg)
    ch = math.cos(hdg)
    off_f = offsets[i, 0]
    off_s = offsets[i, 1]
    east = pe + off_f * sh + off_s * ch + be + (0.0 + s_p * z[2 * n + 2 * j])
    north = pn + off_f * ch + off_s * -sh + bn + (0.0 + s_p * z[2 * n + 2 * j + 1])
    ve = spd * math.sin(cog) + (0.0 + s_v * z[4 * n + 2 * j])
    vn = spd * math.cos(cog) + (0.0 + s_v * z[4 * n + 2 * j + 1])
    return east, north, ve, vn


@njit(cache=True)
def fixes(due, decay, z, u, bias, bias_t_s, t, headings, courses, speeds, positions, offsets, own, range_m, s_b,
          s_p, s_v, s_h, slot_loss, lat_lo, lat_range):
    """The due targets' fixes, as the former per-target loop of ``AisSimulator._transmit`` computed them in
    floats: the GNSS bias ``b = a b + sqrt(1 - a^2) w`` (in place, with its time), the antenna position with
    the bias and noise, the GNSS velocity, the gyro heading with noise (before wrapping), whether the report
    is heard (no slot loss, within VHF range), SOG (kn) and the latency; the noise ``0 + sigma z`` from the
    7 n normals and the 2 n uniforms in the order they were drawn. Returns, for the heard reports only, the
    rows (7, h) east, north, v_east, v_north, SOG, heading, latency, and their target indices (h,)."""
    n = due.size
    out = np.empty((7, n))
    ids = np.empty(n, np.int64)
    h = 0
    for j in range(n):
        i = due[j]
        pe = positions[i, 0]
        pn = positions[i, 1]
        east, north, ve, vn = _fix(bias, bias_t_s, i, decay[j], z, n, j, t, headings[i], courses[i], speeds[i], pe, pn,
                                   offsets, s_b, s_p, s_v)
        if u[j] < slot_loss or math.hypot(pe - own[0], pn - own[1]) > range_m[i]:
            continue
        ids[h] = i
        out[0, h] = east
        out[1, h] = north
        out[2, h] = ve
        out[3, h] = vn
        out[4, h] = math.hypot(ve, vn) / _KN_MPS
        out[5, h] = headings[i] + math.radians(0.0 + s_h * z[6 * n + j])
        out[6, h] = lat_lo + lat_range * u[n + j]
        h += 1
    return out[:, :h].copy(), ids[:h].copy()


@njit(cache=True)
def _round(x):
    """``float(round(x))`` of Python for a finite float: round half to even, and a rounded -0.0 is 0.0 (an int
    has no sign); ``np.rint`` keeps the sign."""
    return np.rint(x) + 0.0


@njit(cache=True)
def receive(t, ids, fx, cogs, yaw_rates, class_a, sends_heading, lonlat, lon0_rad, y0_m, two):
    """The heard reports' values as AIS sends them (the former per-report float loop of ``AisSimulator._transmit``,
    tests/test_ais_schedule.py): rows (9, h) reception time t + latency, latitude and longitude on the 1/10000 min
    grid (when ``lonlat``: :func:`pytest_mass.world.geo.lonlat_point` of the frame ``lon0_rad``, ``y0_m``; else
    NaN, the caller converts), east, north, SOG (0.1 kn, at most 102.2), COG (0.1 deg), heading (1 deg; NaN
    without a heading sensor) and ROT (class A: ``ais._quantised_rot``; else NaN). ``fx`` and ``ids`` are
    :func:`fixes`' output, ``cogs`` NumPy's arctan2 of its velocities. Python's ``float(round(x))`` is
    :func:`_round`; ``%`` of floats is Python's in numba; ``min(a, b)`` keeps ``a`` unless ``b < a``."""
    h = ids.size
    out = np.empty((9, h))
    for m in range(h):
        i = ids[m]
        east = fx[0, m]
        north = fx[1, m]
        out[0, m] = t + fx[6, m]
        if lonlat:
            lon, lat = lonlat_point(east, north + y0_m, lon0_rad, two)
            out[1, m] = _round(lat * _LATLON_UNITS_PER_DEG) / _LATLON_UNITS_PER_DEG
            out[2, m] = _round(lon * _LATLON_UNITS_PER_DEG) / _LATLON_UNITS_PER_DEG
        else:
            out[1, m] = np.nan
            out[2, m] = np.nan
        out[3, m] = east
        out[4, m] = north
        sog = _round(fx[4, m] * 10.0)
        out[5, m] = (1022.0 if sog > 1022.0 else sog) / 10.0
        cog_deg = _wrap(cogs[m], 0.0) * _RAD2DEG
        out[6, m] = _round(cog_deg * 10.0) % 3600.0 / 10.0
        if sends_heading[i]:
            out[7, m] = _round(_wrap(fx[5, m], 0.0) * _RAD2DEG) % 360.0
        else:
            out[7, m] = np.nan
        if class_a[i]:
            rot = yaw_rates[i] * _RAD2DEG * 60.0
            code = _round(4.733 * math.sqrt(abs(rot)))
            code = 126.0 if code > 126.0 else code
            q = code / 4.733
            out[8, m] = math.copysign(_round(q * q), rot) * (1.0 if code > 0 else 0.0)
        else:
            out[8, m] = np.nan
    return out


# --------------------------------------------------------------------------------------------
# a whole run's reception, planned at its start (pytest_mass.sensors.ais_plan)

@njit(cache=True)
def _grown(a, n):
    """``a`` if it holds ``n`` elements, else a copy twice as long (at least ``n``) with ``a`` at its start."""
    if n <= a.size:
        return a
    b = np.empty(max(2 * a.size, n), a.dtype)
    b[:a.size] = a
    return b


@njit(cache=True)
def plan_schedule(rng, dt, n_steps, speeds, yaw_rates, class_a, enabled, anchored, thr, last_s, next_s, interval_s,
                  check_s, bias_t_s, tau_s, transmitted):
    """Every schedule check of a run whose target states are known for all its ``n_steps`` steps (``speeds``,
    ``yaw_rates`` (K, N)), as ``AisSimulator.step`` makes them at the steps' times ``i * dt``: a check when
    ``t >= `` the earliest time of the next one (:func:`schedule`, from -inf; the random phase is drawn before),
    and for each call with due targets the draws of ``AisSimulator._transmit``, ``rng.standard_normal(7 n)``
    then ``rng.random(2 n)`` (numba's Generator methods: the same bits from the same stream as NumPy's, tested).
    Returns the calls' steps (C,), their first transmission (C + 1,), the transmissions' targets (M,) and
    exponents of the GNSS-bias decay (M,), and the draws (7 M,) and (2 M,), call after call."""
    call_step = np.empty(64, np.int64)
    call_lo = np.zeros(65, np.int64)
    target = np.empty(64, np.int64)
    arg = np.empty(64)
    z = np.empty(7 * 64)
    u = np.empty(2 * 64)
    c = 0
    m = 0
    earliest = -np.inf
    for i in range(n_steps):
        t = i * dt
        if not t >= earliest:
            continue
        due, earliest, decay = schedule(t, speeds[:, i], yaw_rates[:, i], class_a, enabled, anchored, thr, last_s,
                                        next_s, interval_s, check_s, bias_t_s, tau_s, transmitted)
        n = due.size
        if n == 0:
            continue
        call_step = _grown(call_step, c + 1)
        call_lo = _grown(call_lo, c + 2)
        target = _grown(target, m + n)
        arg = _grown(arg, m + n)
        z = _grown(z, 7 * (m + n))
        u = _grown(u, 2 * (m + n))
        zz = rng.standard_normal(7 * n)
        uu = rng.random(2 * n)
        for j in range(7 * n):
            z[7 * m + j] = zz[j]
        for j in range(2 * n):
            u[2 * m + j] = uu[j]
        for j in range(n):
            target[m + j] = due[j]
            arg[m + j] = decay[j]
            bias_t_s[due[j]] = t  # the fix's time (_fix)
        call_step[c] = i
        m += n
        c += 1
        call_lo[c] = m
    return call_step[:c].copy(), call_lo[:c + 1].copy(), target[:m].copy(), arg[:m].copy(), z[:7 * m].copy(), \
        u[:2 * m].copy()


@njit(cache=True)
def plan_fixes(dt, call_step, call_lo, target, decay, z, u, bias, bias_t_s, headings, speeds, positions, offsets,
               s_b, s_p, s_v, s_h, slot_loss, lat_lo, lat_range):
    """The fixes of all transmissions of :func:`plan_schedule` (``decay``: NumPy's exp of its exponents), target
    after target as :func:`fixes` computes them (:func:`_fix`, the course over ground being the heading), but for
    every transmission: rows (10, M) east, north, v_east, v_north, SOG (kn), heading, latency (the rows of
    :func:`fixes`), 1.0 where the slot is not lost (else 0.0), and the target's true east and north (for the VHF
    range, which needs the own ship's position of the step)."""
    m_all = target.size
    out = np.empty((10, m_all))
    for c in range(call_step.size):
        i_step = call_step[c]
        t = i_step * dt
        lo = call_lo[c]
        n = call_lo[c + 1] - lo
        zc = z[7 * lo:7 * (lo + n)]
        uc = u[2 * lo:2 * (lo + n)]
        for j in range(n):
            m = lo + j
            i = target[m]
            hdg = headings[i, i_step]
            pe = positions[i, i_step, 0]
            pn = positions[i, i_step, 1]
            east, north, ve, vn = _fix(bias, bias_t_s, i, decay[m], zc, n, j, t, hdg, hdg, speeds[i, i_step], pe, pn,
                                       offsets, s_b, s_p, s_v)
            out[0, m] = east
            out[1, m] = north
            out[2, m] = ve
            out[3, m] = vn
            out[4, m] = math.hypot(ve, vn) / _KN_MPS
            out[5, m] = hdg + math.radians(0.0 + s_h * zc[6 * n + j])
            out[6, m] = lat_lo + lat_range * uc[n + j]
            out[7, m] = 0.0 if uc[j] < slot_loss else 1.0
            out[8, m] = pe
            out[9, m] = pn
    return out


@njit(cache=True)
def plan_values(dt, call_step, call_lo, target, fx, cogs, yaw_rates, class_a, sends_heading, lon0_rad, y0_m, two):
    """The values as AIS sends them of all transmissions (:func:`receive` per call, at the call's time with the
    targets' rates of turn of its step; ``fx`` :func:`plan_fixes`' rows, ``cogs`` NumPy's arctan2 of their
    velocities): rows (9, M) as :func:`receive`'s."""
    out = np.empty((9, target.size))
    for c in range(call_step.size):
        i_step = call_step[c]
        lo = call_lo[c]
        hi = call_lo[c + 1]
        v = receive(i_step * dt, target[lo:hi], fx[:, lo:hi], cogs[lo:hi], yaw_rates[:, i_step], class_a,
                    sends_heading, True, lon0_rad, y0_m, two)
        out[:, lo:hi] = v
    return out


@njit(cache=True)
def hypot(x, y):
    """libm's hypot, as :func:`fixes` takes the VHF range (CPython's ``math.hypot`` can differ in the last bit)."""
    return math.hypot(x, y)
