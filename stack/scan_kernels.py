"""The per-scan numba kernels of the tracker and the awareness, bit-identical to the Python/NumPy forms they replace.

Issue 19: the tracker's gating (:func:`gate_pairs`), the initiation's pair distances (:func:`pair_mahalanobis`),
the merge test's candidate pairs (:func:`merge_pairs`) and the awareness' CPA geometry of every track
(:func:`cpa_geometry`, :func:`cpa_sigma`) ran as many tiny NumPy calls or as Python per track. The kernels do
the same IEEE operations in the same order (no fastmath), so every result is the same to the last bit:
``math.atan2``, ``math.sqrt`` and the float modulo of :func:`pytest_mass.interfaces.wrap_angle` are the C
library's / Python's here too; ``math.hypot`` is not (numba calls the C library's ``hypot``, CPython 3.11 has
its own, ``Modules/mathmodule.c`` ``vector_norm``), so :func:`py_hypot` is CPython's algorithm (Veltkamp-Dekker
squaring, compensated sum, differential correction of the square root; the seam's ``cpython_hypot``, which
the harness's kernels compile too). NumPy's ``log`` and the BLAS products
(the Kalman filter, the DCPA variance) stay in NumPy: its SIMD ``log`` and OpenBLAS' fused multiply-adds round
differently. ``tests/test_stack_scan_kernels.py`` keeps the former forms as oracles.
"""

from __future__ import annotations

import math
from pathlib import Path

import numba
import numpy as np
from numba import njit

from pytest_mass import interfaces
from pytest_mass.interfaces import cpython_hypot, wrap_angle


def drop_stale_cache(module_file: str, *compiled_in_files: str) -> None:
    """Delete ``module_file``'s numba cache files older than any of ``compiled_in_files``: numba keys a cached
    kernel on its own source only, and the stack's kernels compile in ``interfaces.wrap_angle`` and each other's
    helpers (the harness's ``world/numba_cache.py`` does the same for its kernels; the stack may import only the
    seam). Call at import, before the kernels are compiled or loaded. File-system errors are ignored."""
    try:
        newest = max(Path(f).stat().st_mtime for f in compiled_in_files)
        src = Path(module_file).resolve()
        dirs = [src.parent / "__pycache__"] + ([Path(numba.config.CACHE_DIR)] if numba.config.CACHE_DIR else [])
        for d in dirs:
            if d.is_dir():
                for f in d.rglob(f"{src.stem}.*.nb[ic]"):
                    if f.stat().st_mtime < newest:
                        f.unlink(missing_ok=True)
    except OSError:
        pass


drop_stale_cache(__file__, interfaces.__file__)

py_hypot = njit(cache=True)(cpython_hypot)
"""CPython 3.11's ``math.hypot(a, b)``, bit for bit (not the C library's ``hypot``): the seam's
:func:`pytest_mass.interfaces.cpython_hypot`, compiled for the stack's kernels."""

wrap = njit(cache=True)(wrap_angle)
"""The one angle-wrap helper (:func:`pytest_mass.interfaces.wrap_angle`), compiled for the stack's kernels."""


# ------------------------------------------------------------------------------------------- tracker
@njit(cache=True)
def gate_pairs(z, X, Pp, R, bound):  # pragma: no cover - jit
    """The association's candidate pairs (``fusion.gate_screen`` of y = z - H x with trace(P) + trace(R)) and
    their squared Mahalanobis distance and determinant (``fusion._mahalanobis2`` of S = P + R), tracks x
    detections in row-major order; also the full (T, D) ``d2`` (inf off the candidates) and ``det`` (1 there)."""
    T, D = X.shape[0], z.shape[0]
    d2 = np.full((T, D), np.inf)
    det = np.ones((T, D))
    ci = np.empty(T * D, np.int64)
    cj = np.empty(T * D, np.int64)
    cd2 = np.empty(T * D)
    cdet = np.empty(T * D)
    n = 0
    for i in range(T):
        tr_a = Pp[i, 0, 0] + Pp[i, 1, 1]
        for j in range(D):
            y0 = z[j, 0] - X[i, 0]
            y1 = z[j, 1] - X[i, 1]
            yy = y0 * y0 + y1 * y1
            if yy > bound * (tr_a + (R[j, 0, 0] + R[j, 1, 1])):
                continue
            s00, s01 = Pp[i, 0, 0] + R[j, 0, 0], Pp[i, 0, 1] + R[j, 0, 1]
            s10, s11 = Pp[i, 1, 0] + R[j, 1, 0], Pp[i, 1, 1] + R[j, 1, 1]
            dt = s00 * s11 - s01 * s10
            dd = (s11 * (y0 * y0) - 2.0 * s01 * y0 * y1 + s00 * (y1 * y1)) / dt
            d2[i, j], det[i, j] = dd, dt
            ci[n], cj[n], cd2[n], cdet[n] = i, j, dd, dt
            n += 1
    return d2, det, ci[:n], cj[:n], cd2[:n], cdet[:n]


@njit(cache=True)
def pair_mahalanobis(pz, pR, pred, q, z, R):  # pragma: no cover - jit
    """The initiation's (P, F) ``d2`` and ``det`` of y = z_j - pred_i, S = pR_i + R_j + q_i I
    (``fusion._mahalanobis2`` of the broadcast NumPy form: the same sums in the same order)."""
    P, F = pz.shape[0], z.shape[0]
    d2 = np.empty((P, F))
    det = np.empty((P, F))
    for i in range(P):
        qi = q[i]
        for j in range(F):
            s00 = (pR[i, 0, 0] + R[j, 0, 0]) + qi * 1.0
            s01 = (pR[i, 0, 1] + R[j, 0, 1]) + qi * 0.0
            s10 = (pR[i, 1, 0] + R[j, 1, 0]) + qi * 0.0
            s11 = (pR[i, 1, 1] + R[j, 1, 1]) + qi * 1.0
            y0 = z[j, 0] - pred[i, 0]
            y1 = z[j, 1] - pred[i, 1]
            dt = s00 * s11 - s01 * s10
            det[i, j] = dt
            d2[i, j] = (s11 * (y0 * y0) - 2.0 * s01 * y0 * y1 + s00 * (y1 * y1)) / dt
    return d2, det


@njit(cache=True)
def is_matching(ci, cj, ok, n_rows, n_cols):  # pragma: no cover - jit
    """Whether the pairs ``(ci[k], cj[k])`` with ``ok[k]`` share no row and no column (then the optimal
    assignment of a cost matrix whose other entries all cost more than the gap to 1e9 contains exactly them)."""
    row = np.zeros(n_rows, np.bool_)
    col = np.zeros(n_cols, np.bool_)
    for k in range(ci.shape[0]):
        if ok[k]:
            if row[ci[k]] or col[cj[k]]:
                return False
            row[ci[k]] = True
            col[cj[k]] = True
    return True


@njit(cache=True)
def merge_pairs(x, d_thr2, v_thr2):  # pragma: no cover - jit
    """The merge test's candidate pairs a < b (row-major) of the states ``x`` (C, 4): squared position and
    velocity differences below the thresholds (the vectorised pre-test of ``Tracker._merge``)."""
    C = x.shape[0]
    ia = np.empty(C * C, np.int64)
    ib = np.empty(C * C, np.int64)
    n = 0
    for a in range(C):
        for b in range(a + 1, C):
            de, dn = x[a, 0] - x[b, 0], x[a, 1] - x[b, 1]
            if not de * de + dn * dn < d_thr2:
                continue
            dve, dvn = x[a, 2] - x[b, 2], x[a, 3] - x[b, 3]
            if dve * dve + dvn * dvn < v_thr2:
                ia[n], ib[n] = a, b
                n += 1
    return ia[:n], ib[:n]


# ------------------------------------------------------------------------------------------- awareness
@njit(cache=True)
def cpa_geometry(X, ope, opn, rve, rvn, ve, vn, course, horizon, head_on, overtaking):  # pragma: no cover - jit
    """Per track of ``X`` (N, 4): the geometry of ``Awareness.update`` (``cpa_with_sigma`` with the route velocity
    up to its variance, range and range rate, relative bearing, ``cpa`` with the actual velocity, the horizon
    distance, ``classify_encounter`` as an index into ``awareness.GEOMETRIES``). Returns the (N, 9) floats
    [tcpa, dcpa, rng, rdot, beta, tcpa_now, dcpa_now, d_eff, low-speed sigma or NaN], the (N,) class index and
    the (N, 4) gradient of the signed miss distance (zero where the relative speed is below 1e-4 m/s)."""
    N = X.shape[0]
    out = np.empty((N, 9))
    geo = np.empty(N, np.int64)
    g = np.zeros((N, 4))
    for k in range(N):
        pe = X[k, 0] - ope
        pn = X[k, 1] - opn
        we = X[k, 2] - rve
        wn = X[k, 3] - rvn
        w2 = we * we + wn * wn
        low = math.nan
        if w2 < 1e-8:  # cpa_with_sigma: the range never changes
            tcpa, dcpa = 0.0, py_hypot(pe, pn)
            low = 0.0  # sqrt(max(0, (P00 + P11) / 2)) in cpa_sigma
        else:
            w = math.sqrt(w2)
            m = (pe * wn - pn * we) / w
            tcpa = -(pe * we + pn * wn) / w2
            dcpa = abs(m)
            g[k, 0], g[k, 1] = wn / w, -we / w
            g[k, 2], g[k, 3] = -pn / w - m * we / w2, pe / w - m * wn / w2
        rng = py_hypot(pe, pn)
        rdot = (pe * we + pn * wn) / (1e-6 if rng < 1e-6 else rng)  # Python's max(rng, 1e-6)
        bearing = math.atan2(pe, pn)
        beta = wrap(bearing - course, -math.pi)
        # cpa() with the actual own velocity
        ue, un = X[k, 2] - ve, X[k, 3] - vn
        u2 = ue * ue + un * un
        if u2 < 1e-12:
            tn, dn = 0.0, py_hypot(pe, pn)
        else:
            tn = -(pe * ue + pn * un) / u2
            dn = py_hypot(pe + ue * tn, pn + un * tn)
        d_eff = dcpa
        if tcpa > horizon:
            d_eff = py_hypot(pe + we * horizon, pn + wn * horizon)
        # classify_encounter (0 head_on, 1 crossing_give_way, 2 crossing_stand_on, 3 overtaking, 4 overtaken)
        if py_hypot(X[k, 2], X[k, 3]) < 0.3:
            c = 0 if abs(beta) < head_on else (1 if beta >= 0 else 2)
        else:
            alpha = wrap(bearing + math.pi - math.atan2(X[k, 2], X[k, 3]), -math.pi)
            if abs(alpha) > overtaking and abs(beta) < math.pi / 2:
                c = 3
            elif abs(beta) > overtaking and abs(alpha) < math.pi / 2:
                c = 4
            elif abs(beta) < head_on and abs(alpha) < head_on:
                c = 0
            else:
                c = 1 if beta >= 0 else 2
        geo[k] = c
        out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4] = tcpa, dcpa, rng, rdot, beta
        out[k, 5], out[k, 6], out[k, 7], out[k, 8] = tn, dn, d_eff, low
    return out, geo, g


@njit(cache=True)
def cpa_sigma(var_m, low, P):  # pragma: no cover - jit
    """sigma_DCPA of ``cpa_with_sigma``: ``sqrt(max(var_m, 0))``, or where ``low`` is not NaN (relative speed below
    1e-4 m/s) ``sqrt(max(0, (P00 + P11) / 2))``, with Python's ``max`` (its first argument unless the second is
    greater)."""
    N = var_m.shape[0]
    out = np.empty(N)
    for k in range(N):
        if low[k] == low[k]:
            v = (P[k, 0, 0] + P[k, 1, 1]) / 2.0
            out[k] = math.sqrt(v if v > 0.0 else 0.0)
        else:
            v = var_m[k]
            out[k] = math.sqrt(0.0 if v < 0.0 else v)
    return out


# ------------------------------------------------------------------------------------------- visibility, CDCA
@njit(cache=True)
def track_polar(X, P, ope, opn):  # pragma: no cover - jit
    """Per track of ``X`` (N, 4), ``P`` (N, 4, 4): the position sigma ``sqrt(max(P00, P11))`` (Python's ``max``), and
    the range (``math.hypot``) and bearing (``math.atan2``) from the own position (``VisibilityEstimator.update``,
    the CDCA's obstacles)."""
    N = X.shape[0]
    sig = np.empty(N)
    rng = np.empty(N)
    brg = np.empty(N)
    for k in range(N):
        a, b = P[k, 0, 0], P[k, 1, 1]
        sig[k] = math.sqrt(b if b > a else a)
        de, dn = X[k, 0] - ope, X[k, 1] - opn
        rng[k] = py_hypot(de, dn)
        brg[k] = math.atan2(de, dn)
    return sig, rng, brg


# ------------------------------------------------------------------------------------------- tracker measurements
@njit(cache=True)
def measurements(r, s, c, sigma_r, sigma_b, heading_sigma, own_e, own_n, extra2, vel, sigma_v, inflation, use_v,
                 edges, count, area, floor, snr, thr_prev):  # pragma: no cover - jit
    """``Tracker._measurements`` after the sines and cosines of the absolute bearings: ``polar_to_enu`` (z, R),
    the inflated radar-velocity sigma and its validity, ``clutter_density``, and of ``amplitude_llr`` the new SNR
    threshold (the lowest finite SNR so far; NaN: none yet) and the exponent min(SNR, 60) / 10 of each detection."""
    D = r.shape[0]
    z = np.empty((D, 2))
    R = np.empty((D, 2, 2))
    sig_v = np.empty(D)
    v_ok = np.empty(D, np.bool_)
    beta = np.empty(D)
    expo = np.empty(D)
    nb = area.shape[0]
    lo = math.nan
    for k in range(D):
        x = snr[k]
        if math.isfinite(x) and not (lo <= x):  # the minimum of the finite SNRs (NaN: none)
            lo = x
    thr = thr_prev
    if lo == lo:
        thr = lo if (thr_prev != thr_prev or lo < thr_prev) else thr_prev  # Python's min(thr_prev, lo)
    for k in range(D):
        rk, sk, ck = r[k], s[k], c[k]
        sb = math.hypot(sigma_b[k], heading_sigma)
        z[k, 0] = own_e + rk * sk
        z[k, 1] = own_n + rk * ck
        vr = sigma_r[k] * sigma_r[k]
        rb = rk * sb
        vb = rb * rb
        R[k, 0, 0] = sk * sk * vr + ck * ck * vb + extra2
        R[k, 1, 1] = ck * ck * vr + sk * sk * vb + extra2
        R[k, 0, 1] = R[k, 1, 0] = sk * ck * (vr - vb)
        sv = sigma_v[k] * inflation
        sig_v[k] = sv
        v_ok[k] = math.isfinite(vel[k, 0]) and math.isfinite(vel[k, 1]) and math.isfinite(sv) and sv > 0 and use_v
        # ring k: np.searchsorted(edges, r, "right") - 1, clipped (NaN sorts last)
        j = edges.shape[0]
        if rk == rk:
            j = 0
            while j < edges.shape[0] and edges[j] <= rk:
                j += 1
        j = min(max(j - 1, 0), nb - 1)
        v = count[j] / area[j]
        beta[k] = v if (v > floor or v != v) else floor  # np.maximum(v, floor)
        x = snr[k] if math.isfinite(snr[k]) else thr
        expo[k] = (x if x < 60.0 else 60.0) / 10.0  # np.minimum(x, 60) / 10
    return z, R, sig_v, v_ok, beta, expo, thr


@njit(cache=True)
def amplitude_clip(X, T, s0, a, cap):  # pragma: no cover - jit
    """``np.clip(a + (X - T) * s0 / (1 + s0), -cap, cap)`` of ``Tracker.amplitude_llr``."""
    out = np.empty(X.shape[0])
    d = 1.0 + s0
    for k in range(X.shape[0]):
        v = a + (X[k] - T) * s0 / d
        out[k] = v if v != v else (-cap if v < -cap else (cap if v > cap else v))
    return out


# ------------------------------------------------------------------------------------------- AIS fusion
@njit(cache=True)
def dead_reckon(rows, t_s):  # pragma: no cover - jit
    """``ais_fusion.states_many``'s states: rows (A, 5) of (east, north, t_tx, ve, vn) -> x (A, 4) = [p + v dt, v]
    with dt = np.maximum(t - t_tx, 0) (NaN propagates), and dt."""
    A = rows.shape[0]
    x = np.empty((A, 4))
    dt = np.empty(A)
    for k in range(A):
        d = t_s - rows[k, 2]
        d = d if (d >= 0.0 or d != d) else 0.0  # np.maximum(d, 0.0)
        dt[k] = d
        x[k, 0] = rows[k, 0] + rows[k, 3] * d
        x[k, 1] = rows[k, 1] + rows[k, 4] * d
        x[k, 2] = rows[k, 3]
        x[k, 3] = rows[k, 4]
    return x, dt


@njit(cache=True)
def cv_stack(dt, coef, q):  # pragma: no cover - jit
    """``kalman.cv_matrices_many``: F (N, 4, 4) and Q = q M (N, 4, 4) from the intervals and their Python-power
    coefficients ``coef`` (N, 3) = (dt^4 / 4, dt^3 / 2, dt^2)."""
    n = dt.shape[0]
    F = np.zeros((n, 4, 4))
    Q = np.empty((n, 4, 4))
    for k in range(n):
        F[k, 0, 0] = F[k, 1, 1] = F[k, 2, 2] = F[k, 3, 3] = 1.0
        F[k, 0, 2] = F[k, 1, 3] = dt[k]
        a, b, c = coef[k, 0], coef[k, 1], coef[k, 2]
        for i in range(4):
            for j in range(4):
                Q[k, i, j] = q * 0.0
        Q[k, 0, 0] = Q[k, 1, 1] = q * a
        Q[k, 0, 2] = Q[k, 1, 3] = Q[k, 2, 0] = Q[k, 3, 1] = q * b
        Q[k, 2, 2] = Q[k, 3, 3] = q * c
    return F, Q


@njit(cache=True)
def hit_llr(ln_pd, ln_2pi, d2, det, beta, amp, i, j):  # pragma: no cover - jit
    """``Tracker._hit_llr`` of the pairs (i[k], j[k]): ln Pd - ln beta_j - ln 2 pi - ln|S| / 2 - d2 / 2 + amp_j."""
    out = np.empty(i.shape[0])
    for k in range(i.shape[0]):
        a, b = i[k], j[k]
        out[k] = ln_pd - math.log(beta[b]) - ln_2pi - 0.5 * math.log(det[a, b]) - 0.5 * d2[a, b] + amp[b]
    return out


@njit(cache=True)
def ais_pairs(xa, Pa, xr, Pr, bound):  # pragma: no cover - jit
    """The AIS-radar pairs that can gate (``fusion.gate_screen`` of y = x_a - x_r against ``bound`` times
    trace(P_a) + trace(P_r), NumPy's trace summing the diagonal in order), row-major, with their y (M, 4) and
    S = P_a + P_r (M, 4, 4): the former ``AisFusion._associate`` arrays before the solve."""
    A, Rn = xa.shape[0], xr.shape[0]
    n_max = A * Rn
    ia = np.empty(n_max, np.int64)
    ir = np.empty(n_max, np.int64)
    tr_r = np.empty(Rn)
    for r in range(Rn):
        tr_r[r] = ((Pr[r, 0, 0] + Pr[r, 1, 1]) + Pr[r, 2, 2]) + Pr[r, 3, 3]
    n = 0
    for a in range(A):
        tr_a = ((Pa[a, 0, 0] + Pa[a, 1, 1]) + Pa[a, 2, 2]) + Pa[a, 3, 3]
        for r in range(Rn):
            yy = 0.0
            for k in range(4):
                y = xa[a, k] - xr[r, k]
                yy = y * y if k == 0 else yy + y * y
            if not yy > bound * (tr_a + tr_r[r]):
                ia[n], ir[n] = a, r
                n += 1
    ys = np.empty((n, 4))
    Ss = np.empty((n, 4, 4))
    for m in range(n):
        a, r = ia[m], ir[m]
        for k in range(4):
            ys[m, k] = xa[a, k] - xr[r, k]
            for j in range(4):
                Ss[m, k, j] = Pa[a, k, j] + Pr[r, k, j]
    return ia[:n], ir[:n], ys, Ss
