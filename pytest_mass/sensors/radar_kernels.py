"""The radar scan's numba kernels: visible candidates (range gate, hull occlusion), the SNR arithmetic, the
window velocity fit and the output assembly of the reference study's (``thermal_only``) scan of
:meth:`pytest_mass.sensors.radar.Radar.scan`, and the pieces the realistic model's fused stages
(:mod:`pytest_mass.sensors.radar_scan_kernels`) share with it.

Bit-identical to the NumPy formulation they replace (docs/RADAR.md and :mod:`pytest_mass.sensors.radar`
give the equations): only IEEE-exact operations run here (+ - * /, sqrt, floor, the fmod-based floor
remainder of ``np.mod``, comparisons), each in the order of the NumPy expression, never fused (numba
without fastmath contracts no multiply-add). Angles are wrapped by the caller (``interfaces.wrap_angle``,
the one helper). Every transcendental function (sin, cos, arctan2, power, log10) stays a NumPy
call, in the radar module, because NumPy may evaluate them with SIMD code (SVML) whose last bit differs
from libm's. Sums over the tracking window follow NumPy's pairwise summation (``_pairwise_sum``), the
velocity fit's ``einsum`` the sequential order it uses. The random draws all stay in the radar module,
in their original order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

HULL_MARGIN_M = 10.0
"""Margin of the bounding-circle pre-test of :func:`visible_targets`: a hull whose circumscribed circle
(plus this margin) misses the ray is skipped; any pair the exact slab test could call a hit (rounding
errors there are ~1e-9 m) passes the pre-test."""


@njit(cache=True)
def _minimum(a, b):
    """np.minimum of two floats (NaN propagates)."""
    if a < b or a != a:
        return a
    return b


@njit(cache=True)
def _maximum(a, b):
    """np.maximum of two floats (NaN propagates)."""
    if a > b or a != a:
        return a
    return b


@njit(cache=True)
def _block_sum(a, lo, n):
    """NumPy's pairwise-sum leaf for n <= 128 terms: plain below 8, else 8 accumulators (0.0 for none)."""
    if n == 0:
        return 0.0
    if n < 8:
        res = -0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    m = n - n % 8
    for i in range(8, m, 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for i in range(m, n):
        res += a[lo + i]
    return res


@njit(cache=True)
def _pairwise_sum(a, lo, n):
    """NumPy's pairwise sum of a[lo:lo + n] (numpy/_core/src/umath/loops_utils.h.src): leaves of at most 128
    terms (:func:`_block_sum`), above that the two halves (split at a multiple of 8) added. Without recursion
    (numba's on-disk cache cannot hold recursive kernels): an explicit stack of (lo, n, children done)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    los = np.empty(64, np.int64)
    ns = np.empty(64, np.int64)
    stage = np.zeros(64, np.int64)
    left = np.empty(64)
    right = np.empty(64)
    los[0], ns[0], sp = lo, n, 1
    while True:
        f = sp - 1
        if ns[f] <= 128 or stage[f] == 2:
            v = _block_sum(a, los[f], ns[f]) if ns[f] <= 128 else left[f] + right[f]
            sp -= 1
            if sp == 0:
                return v
            if stage[sp - 1] == 0:
                left[sp - 1] = v
            else:
                right[sp - 1] = v
            stage[sp - 1] += 1
            continue
        n2 = ns[f] // 2
        n2 -= n2 % 8
        los[sp], ns[sp], stage[sp] = (los[f], n2, 0) if stage[f] == 0 else (los[f] + n2, ns[f] - n2, 0)
        sp += 1


@njit(cache=True)
def _slab(o, d, h):
    """The segment parameters (t_enter, t_exit) of o + t d within the slab |x| <= h (all t, or none, if d = 0)."""
    if d == 0:
        inside = abs(o) <= h
        return (-np.inf, np.inf) if inside else (np.inf, -np.inf)
    inv = 1.0 / d
    t1 = (-h - o) * inv
    t2 = (h - o) * inv
    return _minimum(t1, t2), _maximum(t1, t2)


@njit(cache=True)
def _slab_hit(d0, d1, o0, o1, s, c, hx, hy):
    """The slab test of the segment own + t d, t in [0, 1], against one hull (x along the bow, y to
    starboard; o = own - centre): the NumPy formulation of ``radar.hull_occlusion``, element by element."""
    ox = o0 * s + o1 * c
    oy = o0 * c - o1 * s
    dx = d0 * s + d1 * c
    dy = d0 * c - d1 * s
    tminx, tmaxx = _slab(ox, dx, hx)
    tminy, tmaxy = _slab(oy, dy, hy)
    tmin = _maximum(tminx, tminy)
    tmax = _minimum(tmaxx, tmaxy)
    return tmin <= tmax and tmax >= 0.0 and tmin <= 1.0


@njit(cache=True)
def occluded(p0, p1, centers, sin_h, cos_h, lengths, beams, targets):
    """For each segment p0 -> p1[j]: True if it crosses any hull i != targets[j] (exact slab test)."""
    out = np.zeros(p1.shape[0], np.bool_)
    for j in range(p1.shape[0]):
        d0 = p1[j, 0] - p0[0]
        d1 = p1[j, 1] - p0[1]
        for i in range(centers.shape[0]):
            if i != targets[j] and _slab_hit(d0, d1, p0[0] - centers[i, 0], p0[1] - centers[i, 1], sin_h[i],
                                             cos_h[i], lengths[i] / 2.0, beams[i] / 2.0):
                out[j] = True
                break
    return out


@njit(cache=True)
def visible_targets(own, tp, rel, rng_true, sin_h, cos_h, lengths, beams, min_r, max_r, occlude):
    """Indices of the targets within [min_r, max_r] whose ray from ``own`` crosses no other hull (when
    ``occlude``). Pairs whose hull's bounding circle (half length + half beam + HULL_MARGIN_M) misses
    the ray are skipped before the exact slab test, so the cost is about linear in the targets."""
    k = tp.shape[0]
    keep = np.empty(k, np.int64)
    m = 0
    for j in range(k):
        r = rng_true[j]
        if not (r >= min_r and r <= max_r):
            continue
        hit = False
        if occlude:
            d0 = tp[j, 0] - own[0]
            d1 = tp[j, 1] - own[1]
            for i in range(k):
                if i == j:
                    continue
                rad = (0.5 * (lengths[i] + beams[i]) + HULL_MARGIN_M) * r
                w0 = rel[i, 0]
                w1 = rel[i, 1]
                along = w0 * d0 + w1 * d1
                if not (abs(w0 * d1 - w1 * d0) <= rad and along >= -rad and along <= r * r + rad):
                    continue
                if _slab_hit(d0, d1, own[0] - tp[i, 0], own[1] - tp[i, 1], sin_h[i], cos_h[i],
                             lengths[i] / 2.0, beams[i] / 2.0):
                    hit = True
                    break
        if not hit:
            keep[m] = j
            m += 1
    return keep[:m].copy()


@njit(cache=True)
def gather(idx, rng_true, rel, th, tl, tb, gamma, dkt_coeff):
    """The candidates' range, relative east/north, heading, length, beam, displacement (kt; Skolnik) and
    the weather-loss exponent 2 R / 1000 gamma / 10 (rows of one (8, J) array, each contiguous)."""
    out = np.empty((8, idx.size))
    for n in range(idx.size):
        j = idx[n]
        r = rng_true[j]
        out[0, n] = r
        out[1, n] = rel[j, 0]
        out[2, n] = rel[j, 1]
        out[3, n] = th[j]
        out[4, n] = tl[j]
        out[5, n] = tb[j]
        out[6, n] = dkt_coeff * tl[j] * tb[j] * tb[j] / 1000.0
        out[7, n] = 2.0 * r / 1000.0 * gamma / 10.0
    return out


@njit(cache=True)
def mean_snr(median_k, p15, tl, tb, sin_a, cos_a, r4, loss, interference, const, clutter):
    """SNR = C sigma / R^4 / L_w (/ (1 + CNR) with clutter), sigma = Skolnik's median times the aspect factor."""
    out = np.empty(p15.size)
    for n in range(p15.size):
        g = math.pi * (tl[n] * abs(sin_a[n]) + tb[n] * abs(cos_a[n])) / (2.0 * (tl[n] + tb[n]))
        s = const * (median_k * p15[n] * g) / r4[n] / loss[n]
        if clutter:
            s = s / (1.0 + interference[n])
        out[n] = s
    return out


@njit(cache=True)
def window_fit(t_s, ids, r_m, sin_b, cos_b, own, sigma_pos, hist_t, hist_p, hist_i, depth, window_s, period_s):
    """World positions of the detections, appended to each echo's history; velocity by a least-squares
    line over the last ``window_s`` (NaN until filled) and its sigma. Returns pos (D, 2), vel (D, 2), (D,)."""
    d = ids.size
    pos = np.empty((d, 2))
    vel = np.empty((d, 2))
    sv = np.empty(d)
    wt = np.empty(depth)
    dt = np.empty(depth)
    dd = np.empty(depth)
    thr = t_s - window_s - 1e-6
    need = window_s - 0.5 * period_s
    for m in range(d):
        j = ids[m]
        pos[m, 0] = own[0] + r_m[m] * sin_b[m]
        pos[m, 1] = own[1] + r_m[m] * cos_b[m]
        slot = hist_i[j] % depth
        hist_t[j, slot] = t_s
        hist_p[j, slot, 0] = pos[m, 0]
        hist_p[j, slot, 1] = pos[m, 1]
        hist_i[j] += 1
        cnt = 0
        tmin = np.inf
        for q in range(depth):
            h = hist_t[j, q]
            if h >= thr:
                cnt += 1
                if h < tmin:
                    tmin = h
                wt[q] = 1.0 * (h - t_s)
            else:
                wt[q] = 0.0 * 0.0
        filled = cnt >= 2 and t_s - tmin >= need
        tbar = _pairwise_sum(wt, 0, depth) / max(cnt, 1)
        for q in range(depth):
            w = 1.0 if hist_t[j, q] >= thr else 0.0
            tt = hist_t[j, q] - t_s if w == 1.0 else 0.0
            dt[q] = (tt - tbar) * w
            dd[q] = dt[q] * dt[q]
        sxx = _pairwise_sum(dd, 0, depth)
        if filled:
            v0 = 0.0
            v1 = 0.0
            for q in range(depth):
                v0 += dt[q] * hist_p[j, q, 0]
                v1 += dt[q] * hist_p[j, q, 1]
            vel[m, 0] = v0 / sxx
            vel[m, 1] = v1 / sxx
            sv[m] = sigma_pos[m] / np.sqrt(sxx)
        else:
            vel[m, 0] = np.nan
            vel[m, 1] = np.nan
            sv[m] = np.nan
    return pos, vel, sv


@njit(cache=True)
def with_clutter(r_m, b_m, rr, vel, sr, sb, svel, snr, pos, ids, clutter_r, clutter_b, uc, m, z, own, s_r, s_b, s_v,
                 snr_c, vu, alias):
    """The detections followed by the clutter plots: range rate own motion + noise (aliased when ``alias``),
    world position, the constant sigmas and SNR of the threshold, no velocity, truth index -1. Returns the
    rows (7, N) range, bearing, range rate, range / bearing / velocity sigma, SNR; velocity and position
    (N, 2); truth indices (N,)."""
    n_out = ids.size + clutter_r.size
    vel_o = np.empty((n_out, 2))
    pos_o = np.empty((n_out, 2))
    cols, idx_o = with_clutter_into(vel_o, pos_o, r_m, b_m, rr, vel, sr, sb, svel, snr, pos, ids, clutter_r,
                                    clutter_b, uc, m, z, own, s_r, s_b, s_v, snr_c, vu, alias)
    return cols, vel_o, pos_o, idx_o


@njit(cache=True)
def with_clutter_into(vel_o, pos_o, r_m, b_m, rr, vel, sr, sb, svel, snr, pos, ids, clutter_r, clutter_b, uc, m, z,
                      own, s_r, s_b, s_v, snr_c, vu, alias):
    """:func:`with_clutter` with the velocity and position rows written into ``vel_o`` and ``pos_o`` ((N, 2)
    each); returns the rows (7, N) and the truth indices (N,)."""
    d = ids.size
    n = clutter_r.size
    cols = np.empty((7, d + n))
    idx_o = np.empty(d + n, np.int64)
    for i in range(d):
        cols[0, i] = r_m[i]
        cols[1, i] = b_m[i]
        cols[2, i] = rr[i]
        cols[3, i] = sr[i]
        cols[4, i] = sb[i]
        cols[5, i] = svel[i]
        cols[6, i] = snr[i]
        vel_o[i, 0] = vel[i, 0]
        vel_o[i, 1] = vel[i, 1]
        pos_o[i, 0] = pos[i, 0]
        pos_o[i, 1] = pos[i, 1]
        idx_o[i] = ids[i]
    for i in range(n):
        q = d + i
        rate = -m[i] + s_v * z[i]
        if alias:
            rate = (rate + vu) % (2.0 * vu) - vu
        cols[0, q] = clutter_r[i]
        cols[1, q] = clutter_b[i]
        cols[2, q] = rate
        cols[3, q] = s_r
        cols[4, q] = s_b
        cols[5, q] = np.nan
        cols[6, q] = snr_c
        vel_o[q, 0] = np.nan
        vel_o[q, 1] = np.nan
        pos_o[q, 0] = own[0] + uc[i, 0] * clutter_r[i]
        pos_o[q, 1] = own[1] + uc[i, 1] * clutter_r[i]
        idx_o[q] = -1
    return cols, idx_o


@njit(cache=True)
def clutter_plots(u, n, cdf, range_m, resolution_m):
    """Ranges and bow-relative bearings of n clutter plots from 3 n uniforms (cell draws by the cells'
    false-alarm CDF, the offsets in the cell, the bearings), in the order they were drawn."""
    r = np.empty(n)
    b = np.empty(n)
    last = range_m.size - 1
    for i in range(n):
        cell = min(np.searchsorted(cdf, u[i]), last)
        r[i] = range_m[cell] + (u[n + i] - 0.5) * resolution_m
        b[i] = u[2 * n + i] * 2.0 * np.pi
    return r, b


@njit(cache=True)
def gauss_markov_step(state, k, rho, gain, z):
    """state[:k] = rho state[:k] + gain z, in place (the centroid offsets' first-order Gauss-Markov step)."""
    for i in range(k):
        for j in range(state.shape[1]):
            state[i, j] = rho * state[i, j] + gain * z[i, j]
