"""The fused numba stages of one scan of the realistic radar (:meth:`pytest_mass.sensors.radar.Radar.scan`).

Issue 19: a scan of three targets made some eighty NumPy, generator and kernel calls on arrays of a few
elements, so its cost (about 250 us) was call overhead. Here the scan is six kernels between the calls
that must stay NumPy calls, each covering the arithmetic between two of them:

1. :func:`clutter_angles`: the clutter plots' cells, offsets and bearings (as ``radar_kernels.clutter_plots``)
   and one angle array, the targets' headings followed by the plots' compass bearings and the own ship's roll,
   so that one ``np.sin`` and one ``np.cos`` serve the hull occlusion, the echo centroids, the plots' unit
   vectors and the roll error;
2. :func:`candidates`: range, range gate and hull occlusion of every target, and the gathered candidates;
3. :func:`snr_inputs`: the aspect (wrapped), the clutter interpolation, and the bases and exponents of one
   ``np.power`` call for D_kt^1.5, R^4 and 10^(A_w / 10);
4. :func:`scan_snr`: the SNR with the Swerling I factor and the non-centrality of the detection draws;
5. :func:`measure_front` / :func:`measure_end`: the measurement of the detected echoes around the one
   ``np.arctan2`` of their centroids (and the roll error's NumPy calls);
6. :func:`finish`: the window velocity fit and the output columns, clutter plots appended.

The scan runs :func:`scan_start` (1. with the error state's step and the clutter plots' draws),
:func:`candidates`, :func:`snr_inputs`, :func:`detect_measure` (4. and 5.'s front with the fluctuation,
measurement-noise and detection draws; Albersheim's detection keeps NumPy's draws in the radar module),
:func:`measure_end` and :func:`finish_drawn` (6. with the clutter plots' range-rate draws): the random draws
are made in the kernels, from the generators' streams in the order of the NumPy formulation
(:mod:`pytest_mass.sensors.bitgen`, numba's ports of NumPy's distributions: the same bits, tested), since
numba's own unboxing of a Generator argument costs about 7 us per call. Each kernel returns one array where it
can (a returned array costs about 1 us of boxing, measured): :func:`measure_front`'s rows carry the echo
centroids and the target indices, :func:`measure_end`'s the wrapped bearings, :func:`finish` returns the
velocities and positions as the two halves of one array.

Bit-identical to the NumPy formulation they replace (the former ``Radar.scan``, kept as the oracle in
tests/test_radar_scan_forms.py): the same rules as :mod:`pytest_mass.sensors.radar_kernels` (IEEE-exact
operations in the order of the NumPy expressions, no fastmath). Every transcendental function that NumPy
evaluates with SIMD code (sin, cos, arctan2, power, log10) stays a NumPy call; one call over the
concatenation of several of the former calls' inputs gives each element the value the separate calls gave
(the SIMD functions compute each lane alone; tested). ``hypot`` is libm's in both NumPy and numba, and
numba's ``np.interp`` is NumPy's algorithm (both tested bit for bit). Angles are wrapped between the kernels, by
``interfaces.wrap_angle`` (the one helper).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.np.random.distributions import (
    random_exponential,
    random_noncentral_chisquare,
    random_standard_normal,
)
from numba.np.random.generator_core import next_double

from pytest_mass.interfaces import wrap_angle
from pytest_mass.sensors import bitgen as _bitgen_module
from pytest_mass.sensors import radar_kernels as _radar_kernels_module
from pytest_mass.sensors.bitgen import bitgen, poisson
from pytest_mass.sensors.radar_kernels import (
    _maximum,
    gather,
    visible_targets,
    window_fit,
    with_clutter_into,
)
from pytest_mass.world.numba_cache import drop_stale_kernel_cache

# the kernels below compile radar_kernels' and bitgen's functions and interfaces.wrap_angle into themselves
drop_stale_kernel_cache(__file__, _radar_kernels_module.__file__, _bitgen_module.__file__,
                        wrap_angle.__code__.co_filename)
_wrap = njit(wrap_angle)  # the project's one angle-wrap helper, compiled: on an array, the array form


@njit(cache=True)
def clutter_angles(u, n, cdf, range_m, resolution_m, th, heading, roll):
    """Ranges and bow-relative bearings of n clutter plots from 3 n uniforms (``radar_kernels.clutter_plots``),
    and the angles whose sines and cosines the scan needs: the k headings, heading + each plot's bearing, and the
    own ship's roll angle (the cosine of :func:`radar.deck_bearing_rad`)."""
    k = th.size
    r = np.empty(n)
    b = np.empty(n)
    ang = np.empty(k + n + 1)
    for j in range(k):
        ang[j] = th[j]
    last = range_m.size - 1
    for i in range(n):
        cell = min(np.searchsorted(cdf, u[i]), last)
        r[i] = range_m[cell] + (u[n + i] - 0.5) * resolution_m
        b[i] = u[2 * n + i] * 2.0 * np.pi
        ang[k + i] = heading + b[i]
    ang[k + n] = roll
    return r, b, ang


@njit(cache=True)
def candidates(own, tp, th, sin_a, cos_a, n_c, lengths, beams, min_r, max_r, occlude, gamma, dkt_coeff, with_cand):
    """The indices of the targets within [min_r, max_r] whose ray crosses no other hull
    (``radar_kernels.visible_targets``), and one array (each kernel output costs its own boxing) of the targets
    relative to the own ship (``rel``, (k, 2)), their range (``rng_true``, (k,)), the n_c clutter plots' unit
    vectors from the angles' sines and cosines past the k headings (``uc``, (n_c, 2)) and, when ``with_cand`` (no
    land to test), the J gathered candidates (``radar_kernels.gather``, (8, J)), in that order."""
    k = tp.shape[0]
    rel = np.empty((k, 2))
    rng_true = np.empty(k)
    for j in range(k):
        rel[j, 0] = tp[j, 0] - own[0]
        rel[j, 1] = tp[j, 1] - own[1]
        rng_true[j] = math.hypot(rel[j, 0], rel[j, 1])
    idx = visible_targets(own, tp, rel, rng_true, sin_a, cos_a, lengths, beams, min_r, max_r, occlude)
    cand = gather(idx if with_cand else idx[:0], rng_true, rel, th, lengths, beams, gamma, dkt_coeff)
    off = 3 * k + 2 * n_c
    aux = np.empty(off + cand.size)
    for j in range(k):
        aux[2 * j] = rel[j, 0]
        aux[2 * j + 1] = rel[j, 1]
        aux[2 * k + j] = rng_true[j]
    for i in range(n_c):
        aux[3 * k + 2 * i] = sin_a[k + i]
        aux[3 * k + 2 * i + 1] = cos_a[k + i]
    aux[off:] = cand.ravel()
    return idx, aux


@njit(cache=True)
def snr_inputs(brg, cand, clutter_range_m, interference, clutter):
    """One array (2, 4 n): row 0 the aspect brg + pi - heading, wrapped (``interfaces.wrap_angle`` of the
    array), then the bases of the one power call (D_kt^1.5, R^4, 10^(A_w / 10)); row 1 the interference in
    the candidate's cell (``np.interp`` over the clutter table; the range itself without clutter), then the
    exponents."""
    n = cand.shape[1]
    aspect = np.empty(n)
    out = np.empty((2, 4 * n))
    base = out[0, n:]
    expo = out[1, n:]
    for i in range(n):
        aspect[i] = brg[i] + np.pi - cand[3, i]
        base[i] = cand[6, i]
        expo[i] = 1.5
        base[n + i] = cand[0, i]
        expo[n + i] = 4.0
        base[2 * n + i] = 10.0
        expo[2 * n + i] = cand[7, i]
    out[0, :n] = _wrap(aspect, -np.pi)
    if clutter:
        out[1, :n] = np.interp(cand[0], clutter_range_m, interference)
    else:
        out[1, :n] = cand[0]
    return out


@njit(cache=True)
def scan_snr(median_k, pw, cand, sin_a, cos_a, ip, const, clutter, fluct, use_fluct, two_n):
    """SNR = C sigma / R^4 / L_w (/ (1 + CNR)), times this scan's Swerling I factor when ``use_fluct``
    (``radar_kernels.mean_snr``, then the product), and the non-centrality 2 N max(S, 0) of each echo."""
    n = cand.shape[1]
    snr = np.empty(n)
    nonc = np.empty(n)
    for i in range(n):
        tl = cand[4, i]
        tb = cand[5, i]
        g = math.pi * (tl * abs(sin_a[i]) + tb * abs(cos_a[i])) / (2.0 * (tl + tb))
        s = const * (median_k * pw[i] * g) / pw[n + i] / pw[2 * n + i]
        if clutter:
            s = s / (1.0 + ip[i])
        if use_fluct:
            s = s * fluct[i]
        snr[i] = s
        nonc[i] = two_n * _maximum(s, 0.0)
    return snr, nonc


@njit(cache=True)
def measure_front(det, idx, cand, snr, aspect, sin_a, cos_a, sin_h, cos_h, noise, glint, tp, own, n_pulses,
                  coherent, two_b, bw_rad, wl, two_dwell, along, across, floor_r, floor_b):
    """The detected echoes, rows (22, D): those of ``radar_kernels.measure_prep`` (0-13), then the sigmas with the
    accuracy floors (``hypot``) and the echo centroids (with the headings' and aspects' sines and cosines of the
    candidates: ``Radar._measure_real`` before its arctan2): 14 the centroid's range r_c, 15 sr, 16 sb, 17 g_r,
    18 g_x, 19 and 20 the centroid east and north of the own ship, 21 the target index (as a float)."""
    d = 0
    for n in range(det.size):
        if det[n]:
            d += 1
    out = np.empty((22, d))
    rows = out[14:]
    m = 0
    for n in range(det.size):
        if not det[n]:
            continue
        j = idx[n]
        out[21, m] = j
        s = snr[n]
        out[0, m] = cand[0, n]
        out[1, m] = s
        out[2, m] = aspect[n]
        out[3, m] = cand[3, n]
        length = cand[4, n]
        beam = cand[5, n]
        out[4, m] = length
        out[5, m] = beam
        out[6, m] = noise[0, n]
        out[7, m] = noise[1, n]
        out[8, m] = noise[2, n]
        if coherent or n_pulses == 1:
            s_eq = n_pulses * s
        else:
            q = n_pulses * s * s / (1.0 + 2.0 * s)
            s_eq = q + np.sqrt(q * q + q)
        root = np.sqrt(2.0 * s_eq)
        out[9, m] = 299_792_458.0 / (two_b * root)
        out[10, m] = bw_rad / (1.6 * root)
        out[11, m] = wl / (two_dwell * root)
        sa = along * length
        sc = across * beam
        a = sa * glint[j, 0]
        c = sc * glint[j, 1]
        out[12, m] = a
        out[13, m] = c
        sh = sin_h[j]
        ch = cos_h[j]
        ce = tp[j, 0] + (a * sh + c * ch) - own[0]
        cn = tp[j, 1] + (a * ch - c * sh) - own[1]
        out[19, m] = ce
        out[20, m] = cn
        ca = cos_a[n]
        sn = sin_a[n]
        rows[0, m] = math.hypot(ce, cn)
        rows[1, m] = math.hypot(out[9, m], floor_r)
        rows[2, m] = math.hypot(out[10, m], floor_b)
        rows[3, m] = math.hypot(sa * ca, sc * sn)
        rows[4, m] = math.hypot(sa * sn, sc * ca)
        m += 1
    return out


@njit(cache=True)
def measure_end(prep, b_true, tv, vown, range_bias, quantised, cell, bearing_bias, gyro, vu, cell_var,
                range_bias_var, bias_var_b, clutter_b, heading):
    """``radar_kernels.measure_final`` on :func:`measure_front`'s rows: rows (8, D + n), the first D columns of rows
    0-6 the measured range, bearing (unwrapped), aliased range rate, stated range and bearing sigmas, random
    position sigma, and ``heading`` + the wrapped bearing (the compass bearing whose sine and cosine follow);
    row 7 the wrapped bearings (``interfaces.wrap_angle`` of the array), the detections' followed by the n clutter
    plots'."""
    d = prep.shape[1]
    out = np.empty((8, d + clutter_b.size))
    bw = np.empty(d + clutter_b.size)
    for i in range(clutter_b.size):
        bw[d + i] = clutter_b[i]
    for m in range(d):
        j = int(prep[21, m])
        r_c = prep[14, m]
        srm, sbm, grm, gxm = prep[15, m], prep[16, m], prep[17, m], prep[18, m]
        r_m = r_c + srm * prep[6, m] + range_bias
        if quantised:
            r_m = (np.floor(r_m / cell) + 0.5) * cell
        r_m = _maximum(r_m, 0.0)
        b_m = b_true[m] + sbm * prep[7, m] + bearing_bias + gyro
        inv = _maximum(r_c, 1e-9)
        dot = 0.0
        dot += prep[19, m] / inv * (tv[j, 0] - vown[0])
        dot += prep[20, m] / inv * (tv[j, 1] - vown[1])
        rr = (dot + prep[11, m] * prep[8, m] + vu) % (2.0 * vu) - vu
        r = prep[0, m]
        out[0, m] = r_m
        out[1, m] = b_m
        out[2, m] = rr
        out[3, m] = np.sqrt(srm * srm + grm * grm + cell_var + range_bias_var)
        q = gxm / _maximum(r, 1.0)
        out[4, m] = np.sqrt(sbm * sbm + q * q + bias_var_b)
        rs = r * sbm
        out[5, m] = np.sqrt((srm * srm + grm * grm + cell_var + rs * rs + gxm * gxm) / 2.0)
        bw[m] = b_m
    out[7] = _wrap(bw, -np.pi)
    for m in range(d):
        out[6, m] = heading + out[7, m]
    return out


@njit(cache=True)
def finish(t_s, prep, meas, sin_b, cos_b, own, hist_t, hist_p, hist_i, depth, window_s, period_s, clutter_r, uc, mv,
           z, s_r, s_b, s_v, snr_c, vu):
    """The window fit (``radar_kernels.window_fit``) and the scan's output (``radar_kernels.with_clutter``,
    aliased) from :func:`measure_front`'s and :func:`measure_end`'s rows: rows (7, N) range, bearing, range rate,
    range / bearing / velocity sigma, SNR; velocity and position in one (2 N, 2) array (rows :N, N:); truth indices
    (N,); and whether every SNR is > 0 (then its log needs no errstate)."""
    d = prep.shape[1]
    n = clutter_r.size
    ids = np.empty(d, np.int64)
    for m in range(d):
        ids[m] = int(prep[21, m])
    pos, vel, svel = window_fit(t_s, ids, meas[0, :d], sin_b, cos_b, own, meas[5, :d], hist_t, hist_p, hist_i,
                                depth, window_s, period_s)
    snr = prep[1]
    positive = True
    for i in range(d):
        positive = positive and snr[i] > 0.0
    if n:
        positive = positive and snr_c > 0.0
    vp = np.empty((2 * (d + n), 2))
    cols, idx_o = with_clutter_into(vp[:d + n], vp[d + n:], meas[0, :d], meas[7, :d], meas[2, :d], vel,
                                    meas[3, :d], meas[4, :d], svel, snr, pos, ids, clutter_r, meas[7, d:], uc, mv, z,
                                    own, s_r, s_b, s_v, snr_c, vu, True)
    return cols, vp, idx_o, positive


# --- the scan's draws inside the kernels (bitgen.py: the generators' own streams, no unboxing per call) ---


@njit(cache=True)
def error_step(main, k, glint, gyro, dt, glint_tau_s, gyro_tau_s, gyro_sigma_rad):
    """``ErrorState.advance`` after its centroids' growth: when ``dt`` > 0, 2 k + 1 normals of the main stream
    (``main``, :func:`bitgen.pointers`; the former ``standard_normal(2 k + 1)``), the k centroid offsets'
    Gauss-Markov step (``radar_kernels.gauss_markov_step``, ``glint`` in place) and the gyro's (``gyro[0]`` in
    place), with the correlation times' decay factors exp(-dt / tau) (libm's exp, as ``math.exp``)."""
    if dt > 0.0:
        bg = bitgen(main)
        z = np.empty(2 * k + 1)
        for i in range(2 * k + 1):
            z[i] = random_standard_normal(bg)
        rho = math.exp(-dt / glint_tau_s)
        gain = math.sqrt(1.0 - rho * rho)
        for i in range(k):
            for j in range(glint.shape[1]):
                glint[i, j] = rho * glint[i, j] + gain * z[i * glint.shape[1] + j]
        rho = math.exp(-dt / gyro_tau_s)
        gyro[0] = rho * gyro[0] + math.sqrt(1.0 - rho * rho) * gyro_sigma_rad * z[2 * k]


@njit(cache=True)
def scan_start(main, clutter_gen, lam, cdf, range_m, resolution_m, th, heading, roll, glint, gyro, dt, glint_tau_s,
               gyro_tau_s, gyro_sigma_rad, clutter):
    """:func:`error_step` of the k targets, and :func:`clutter_angles` with its draws: when ``clutter``, the plots'
    Poisson count (mean ``lam``) and 3 n uniforms of the clutter stream.
    Returns (out, n): out = :func:`clutter_angles`' angles (k + n + 1), the plots' ranges (n) and bow-relative
    bearings (n)."""
    k = th.size
    error_step(main, k, glint, gyro, dt, glint_tau_s, gyro_tau_s, gyro_sigma_rad)
    n = 0
    u = np.empty(0)
    if clutter:
        cg = bitgen(clutter_gen)
        n = poisson(cg, lam)
        u = np.empty(3 * n)
        for i in range(3 * n):
            u[i] = next_double(cg)
    r, b, ang = clutter_angles(u, n, cdf, range_m, resolution_m, th, heading, roll)
    out = np.empty(k + 3 * n + 1)
    out[:k + n + 1] = ang
    out[k + n + 1:k + 2 * n + 1] = r
    out[k + 2 * n + 1:] = b
    return out, n


@njit(cache=True)
def detect_measure(main, median_k, pw, cand, sin_a, cos_a, ip, const, clutter, two_n, df, threshold2, detect, idx,
                   aspect, sin_h, cos_h, glint, tp, own, n_pulses, coherent, two_b, bw_rad, wl, two_dwell, along,
                   across, floor_r, floor_b):
    """The Swerling I scan from its SNR to the measurement's front: the candidates' n exponentials (this scan's
    fluctuation) and (3, n) normals of the main stream, :func:`scan_snr`, the detection (``Radar._detect``: one
    non-central chi-square draw chi'^2(df, nonc) per candidate against ``threshold2``, when ``detect``; else all
    detected) and :func:`measure_front`'s rows."""
    n = cand.shape[1]
    bg = bitgen(main)
    fluct = np.empty(n)
    for i in range(n):
        fluct[i] = random_exponential(bg, 1.0)
    noise = np.empty((3, n))
    for q in range(3):
        for i in range(n):
            noise[q, i] = random_standard_normal(bg)
    snr, nonc = scan_snr(median_k, pw, cand, sin_a, cos_a, ip, const, clutter, fluct, True, two_n)
    det = np.ones(n, np.bool_)
    if detect and n:
        for i in range(n):
            det[i] = random_noncentral_chisquare(bg, df, nonc[i]) > threshold2
    return measure_front(det, idx, cand, snr, aspect, sin_a, cos_a, sin_h, cos_h, noise, glint, tp, own, n_pulses,
                         coherent, two_b, bw_rad, wl, two_dwell, along, across, floor_r, floor_b)


@njit(cache=True)
def finish_drawn(main, t_s, prep, meas, sin_b, cos_b, own, hist_t, hist_p, hist_i, depth, window_s, period_s,
                 clutter_r, uc, mv, s_r, s_b, s_v, snr_c, vu):
    """:func:`finish` after the clutter plots' n range-rate normals of the main stream (``main``)."""
    n = clutter_r.size
    z = np.empty(n)
    if n:
        bg = bitgen(main)
        for i in range(n):
            z[i] = random_standard_normal(bg)
    return finish(t_s, prep, meas, sin_b, cos_b, own, hist_t, hist_p, hist_i, depth, window_s, period_s, clutter_r,
                  uc, mv, z, s_r, s_b, s_v, snr_c, vu)
