"""The AIS receiver's kernels (numba): every target's reporting interval, the schedule check and the due targets
of one call of :meth:`pytest_mass.sensors.ais.AisSimulator.step`; the due targets' fixes (GNSS bias, antenna
position, velocity, heading, reception) of ``AisSimulator._transmit`` (:func:`decay_args`, :func:`fixes`).

Bit-identical to the NumPy formulation it replaces (``AisSimulator.intervals_s`` and the schedule update
of ``AisSimulator._schedule``; the intervals are ITU-R M.1371-5 Annex 1 Table 1, see
:mod:`pytest_mass.sensors.ais`): only IEEE-exact operations (division, multiplication, comparisons,
``np.minimum``'s NaN rule), in the order of the NumPy expressions; ``np.degrees`` is NumPy's
``x * (180 / pi)``. With a hundred targets the NumPy form cost some twenty array calls per step
(issue 19); the kernel is one call. The fixes are the former per-target float loop (tests/test_ais_schedule.py
keeps it as the oracle): libm's sin, cos, hypot and radians in both; NumPy's exp and arctan2 stay outside.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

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
_RAD2DEG = 180.0 / math.pi  # NumPy's degrees(x) = x * (180 / pi)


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
        a = decay[j]
        s = math.sqrt(1.0 - a * a)
        be = a * bias[i, 0] + s * (0.0 + s_b * z[2 * j])
        bn = a * bias[i, 1] + s * (0.0 + s_b * z[2 * j + 1])
        bias[i, 0] = be
        bias[i, 1] = bn
        bias_t_s[i] = t
        hdg = headings[i]
        sh = math.sin(hdg)
        ch = math.cos(hdg)
        off_f = offsets[i, 0]
        off_s = offsets[i, 1]
        pe = positions[i, 0]
        pn = positions[i, 1]
        east = pe + off_f * sh + off_s * ch + be + (0.0 + s_p * z[2 * n + 2 * j])
        north = pn + off_f * ch + off_s * -sh + bn + (0.0 + s_p * z[2 * n + 2 * j + 1])
        cog = courses[i]
        spd = speeds[i]
        ve = spd * math.sin(cog) + (0.0 + s_v * z[4 * n + 2 * j])
        vn = spd * math.cos(cog) + (0.0 + s_v * z[4 * n + 2 * j + 1])
        if u[j] < slot_loss or math.hypot(pe - own[0], pn - own[1]) > range_m[i]:
            continue
        ids[h] = i
        out[0, h] = east
        out[1, h] = north
        out[2, h] = ve
        out[3, h] = vn
        out[4, h] = math.hypot(ve, vn) / _KN_MPS
        out[5, h] = hdg + math.radians(0.0 + s_h * z[6 * n + j])
        out[6, h] = lat_lo + lat_range * u[n + j]
        h += 1
    return out[:, :h].copy(), ids[:h].copy()
