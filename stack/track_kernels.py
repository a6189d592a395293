"""The radar tracker's per-scan numba kernels over its stacked track states, bit-identical to the NumPy forms.

Issue 19 (session 6): ``fusion.Tracker`` holds its tracks as stacks (``x`` (N, 4), ``P`` (N, 4, 4), the scores
and times as (N, 4) floats and the counters as (N, 6) integers, columns :data:`F_LLR` ... :data:`I_NHIST`). A scan
is two kernel calls instead of the Python per-track work and the re-stacking of ``kalman.predict_many`` /
``update_many`` they replaced: :func:`track_scan` (prediction, gating, and when the GNN keeps exactly the gated
pairs, :func:`apply_pairs`: the pairs' scores and Kalman updates, the clutter map, confirmation, deletion and the
merge) and :func:`initiate` (the two-point initiation's gate and, likewise, :func:`start_tracks`); where gated
pairs compete, ``linear_sum_assignment`` runs in Python between the two halves. Since session 8 the tracker calls
them through ``tracker_scan`` (one packed array of the scan's detections, the stacks assembled there).

The Kalman equations are filterpy's (``kalman.KalmanCV``) in the order of its ``@`` and ``np.linalg.solve(S, I)``,
computed by ``small_linalg`` (session 7), whose products, inverse and solve round as the BLAS (gemv, gemm) and
LAPACK ``gesv`` that NumPy's ``dot``/``matmul`` and ``linalg.inv`` use, without their fixed cost per call, so the
results are NumPy's bit for bit (re-checked against ``KalmanCV``, ``predict_many`` and ``update_many`` in
``tests/test_track_kernels.py``). The products with the measurement matrix (rows of the identity) are exact
selections where that is provable (:func:`_passes`). The scalar
arithmetic is the Python's in the same order (no fastmath): ``math.log`` is the C library's in both; Python's
``min``/``max`` keep their first argument on ties and NaN; Python's ``x ** 2`` (the C library's ``pow``, which
differs from ``x * x`` in rare cases) stays in Python and comes in as an argument; CPython's ``math.hypot`` is
``scan_kernels.py_hypot``. NumPy's SIMD ``log`` of the assignment costs stays in NumPy (the kernels decide
whether the assignment is needed without it). ``tests/test_track_kernels.py`` runs the former Python tracker
next to the new one on captured scans.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from pytest_mass import interfaces

from .scan_kernels import drop_stale_cache, gate_pairs, is_matching, py_hypot
from .small_linalg import fma, inv_to, joseph, matmul_bt_to, matmul_to, matvec_to

drop_stale_cache(__file__, interfaces.__file__, str(Path(__file__).with_name("scan_kernels.py")),
                 str(Path(__file__).with_name("small_linalg.py")))

# columns of the float block (N, 4) and of the integer block (N, 6) of the track stack
F_LLR, F_PEAK, F_T, F_TLOST = 0, 1, 2, 3
I_ID, I_HITS, I_MISSES, I_CONF, I_HIST, I_NHIST = 0, 1, 2, 3, 4, 5
HIST_MASK = (1 << 62) - 1  # the history keeps its last 62 entries (confirmation reads the last confirm_n)
_HP = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
_I4 = np.eye(4)


@njit(cache=True)
def predict_all(X, P, F, Q):  # pragma: no cover - jit
    """``KalmanCV.predict`` of every track: x = F x, P = F P F' + Q (new arrays): ``small_linalg``'s matvec_to,
    matmul_to and matmul_bt_to written out for 4 x 4 with constant sizes (3x faster than the calls on views of the
    stacks, the same operations)."""
    n = X.shape[0]
    Xo = np.empty((n, 4))
    Po = np.empty((n, 4, 4))
    FP = np.empty((4, 4))
    for k in range(n):
        for i in range(4):  # F @ x (dgemv_t's two lanes)
            Xo[k, i] = ((0.0 + F[i, 0] * X[k, 0]) + F[i, 2] * X[k, 2]) + ((0.0 + F[i, 1] * X[k, 1]) + F[i, 3] * X[k, 3])
        for i in range(4):  # F @ P
            for j in range(4):
                acc = 0.0
                for p in range(4):
                    acc = fma(F[i, p], P[k, p, j], acc)
                FP[i, j] = acc
        for i in range(4):  # (F @ P) @ F.T, then + Q
            for j in range(4):
                acc = 0.0
                for p in range(4):
                    acc = fma(FP[i, p], F[j, p], acc)
                Po[k, i, j] = acc + Q[i, j]
    return Xo, Po


@njit(cache=True)
def kf_update(x, P, z, R, H):  # pragma: no cover - jit
    """``KalmanCV.update``: y = z - H x, S = H P H' + R, K = P H' S^-1, x + K y, Joseph-form P (``small_linalg``'s
    products and inverse: NumPy's bits), in one scratch array W = [S | S^-1 | LU | K | I - K H | the Joseph
    form's scratch | y | P H']."""
    m = H.shape[0]
    W = np.empty((4, 33))
    S, Si, LU, K, I_KH, T = W[:m, 0:m], W[:m, 4:4 + m], W[:m, 8:8 + m], W[:, 12:12 + m], W[:, 16:20], W[:, 20:24 + m]
    y, PHT = W[:m, 28], W[:, 29:29 + m]
    matvec_to(H, x, y)
    for i in range(m):
        y[i] = z[i] - y[i]  # z - H @ x
    matmul_bt_to(P, H, PHT)  # P @ H.T
    matmul_to(H, PHT, S)
    for i in range(m):
        for j in range(m):
            S[i, j] = S[i, j] + R[i, j]  # H @ PHT + R
    inv_to(S, Si, LU, np.empty(m, np.int64))
    matmul_to(PHT, Si, K)  # PHT @ solve(S, I)
    _minus_kh(K, H, I_KH, T)
    return _updated(x, P, K, y, R, I_KH, T)


@njit(cache=True)
def _minus_kh(K, H, I_KH, T):  # pragma: no cover - jit
    """``I_KH[:] = I - K @ H`` (4 x 4), the product in ``T[:, :4]``."""
    KH = T[:, :4]
    matmul_to(K, H, KH)
    for i in range(4):
        for j in range(4):
            I_KH[i, j] = _I4[i, j] - KH[i, j]


@njit(cache=True)
def _updated(x, P, K, y, R, I_KH, T):  # pragma: no cover - jit
    """The updated state ``x + K @ y`` and the Joseph-form covariance (new arrays; ``T`` the scratch)."""
    xo = np.empty(4)
    Po = np.empty((4, 4))
    _updated_to(x, P, K, y, R, I_KH, T, xo, Po)
    return xo, Po


@njit(cache=True)
def _updated_to(x, P, K, y, R, I_KH, T, xo, Po):  # pragma: no cover - jit
    """:func:`_updated` into ``xo`` and ``Po`` (overlapping no operand)."""
    matvec_to(K, y, xo)
    for i in range(4):
        xo[i] = x[i] + xo[i]  # x + K @ y
    joseph(I_KH, P, K, R, Po, T)


@njit(cache=True)
def _passes(v, m):  # pragma: no cover - jit
    """Whether selector products (by rows or columns of an identity) pass the first ``m`` entries (1-D) or columns
    (2-D) of ``v`` on unchanged: each entry of such a product is one term ``v * 1`` plus terms ``0 * finite = +-0``,
    and a sum of a nonzero finite number and zeros is that number in any order, with or without fused multiply-adds.
    A selected zero (whose sign would depend on the order) or a non-finite entry anywhere is left to BLAS."""
    w = v.reshape(-1, v.shape[-1]) if v.ndim > 1 else v.reshape(1, -1)
    for i in range(w.shape[0]):
        for j in range(w.shape[1]):
            a = w[i, j]
            if not np.isfinite(a) or (j < m and a == 0.0):
                return False
    return True


@njit(cache=True)
def _kf_update_selected_to(x, P, z, R, m, xo, Po, W, piv):  # pragma: no cover - jit
    """:func:`kf_update` with H = the first ``m`` rows of I (m = 2: [I 0], m = 4: I), its selector products
    H x, P H', H (P H') and K H taken as the entries they select where :func:`_passes` says BLAS gives exactly
    those (I - K H: the columns beyond m are I's whatever the sign of BLAS' zeros, 0 - (+-0) = +0); the other
    products and the inverse are ``small_linalg``'s, in one scratch array (numba's allocations cost ~0.3 us
    each): W = [S | S^-1 | LU | K | I - K H | the Joseph form's scratch | y] (4 x 29) and ``piv`` (4 integers) given,
    the results into ``xo`` and ``Po`` (overlapping no operand)."""
    if not (_passes(x, m) and _passes(P, m)):
        xo[:], Po[:] = kf_update(x, P, z, R, _HP if m == 2 else _I4)
        return
    S, Si, LU, K, I_KH, T = W[:m, 0:m], W[:m, 4:4 + m], W[:m, 8:8 + m], W[:, 12:12 + m], W[:, 16:20], W[:, 20:24 + m]
    y = W[:m, 28]
    for i in range(m):
        y[i] = z[i] - x[i]  # z - H x
        for j in range(m):
            S[i, j] = P[i, j] + R[i, j]  # (P H')[:m] + R
    inv_to(S, Si, LU, piv[:m])
    matmul_to(P[:, :m], Si, K)  # (P H') @ S^-1
    k_ok = True  # _passes(K, m)
    for i in range(4):
        for j in range(m):
            if not np.isfinite(K[i, j]) or K[i, j] == 0.0:
                k_ok = False
    if k_ok:
        for i in range(4):
            for j in range(4):
                I_KH[i, j] = _I4[i, j] - K[i, j] if j < m else _I4[i, j]  # I - K H
    else:
        _minus_kh(K, _HP if m == 2 else _I4, I_KH, T)
    _updated_to(x, P, K, y, R, I_KH, T, xo, Po)


@njit(cache=True)
def update_detection(x, P, z, R, vel, v_ok, sv2):  # pragma: no cover - jit
    """``Tracker._update_track``: the update with detection z (R) and, if ``v_ok``, its radar velocity (sigma^2
    ``sv2``): z = [e, n, v_e, v_n], R = blockdiag(R, sv2 I), H = I; else z = [e, n], H = [I 0]. New arrays
    (:func:`update_detection_to`)."""
    xo, Po = np.empty(4), np.empty((4, 4))
    update_detection_to(x, P, z, R, vel, v_ok, sv2, xo, Po, np.empty((4, 34)), np.empty(4, np.int64))
    return xo, Po


@njit(cache=True)
def update_detection_to(x, P, z, R, vel, v_ok, sv2, xo, Po, U, piv):  # pragma: no cover - jit
    """:func:`update_detection` into ``xo`` and ``Po`` (overlapping no operand), with the scratch ``U`` (4 x 34:
    :func:`_kf_update_selected_to`'s W, then z and R of the velocity update) and ``piv`` (4 integers): a
    scan's updates in its stacks without two new arrays each (~0.6 us per update)."""
    if v_ok:
        zz, RR = U[:, 29], U[:, 30:34]
        zz[0], zz[1], zz[2], zz[3] = z[0], z[1], vel[0], vel[1]
        RR[:, :] = 0.0
        RR[:2, :2] = R
        RR[2, 2] = RR[3, 3] = sv2
        _kf_update_selected_to(x, P, zz, RR, 4, xo, Po, U[:, :29], piv)
    else:
        _kf_update_selected_to(x, P, np.ascontiguousarray(z), np.ascontiguousarray(R), 2, xo, Po, U[:, :29], piv)


@njit(cache=True)
def apply_pairs(X, P, Fl, In, pi, pj, d2, det, z, R, vel, v_ok, sv2, beta, amp, rng_m, edges, count, t, prm,
                iprm):  # pragma: no cover - jit
    """One scan of ``Tracker`` after the assignment: the pairs' score increments (``hit_llr``, capped), their Kalman
    updates (``_update_tracks``), the clutter map (``_update_clutter_map``), ``_score_and_delete`` and ``_merge``.

    ``X``, ``P`` the predicted stack, ``Fl``/``In`` its scores and counters; the pairs (pi[k], pj[k]) with their
    ``d2[k]``/``det[k]``; the detections (``sv2`` = Python's sig_v ** 2 where the velocity is valid); ``prm`` =
    [ln Pd, ln 2 pi, llr cap, ln(1 - Pd), llr_confirm, llr_drop_tentative, llr_drop_confirmed, max_pos_sigma,
    clutter_forget, merge pre-test's squared distance and speed, merge distance, merge speed, gate, screen bound],
    ``iprm`` = [confirm_n, confirm_m, max_misses_tentative, max_misses_confirmed]. Returns the new stack (X, P, Fl,
    In), each track's fate (0 kept, 1 deleted, 2 lost, 3 merged into another), the used detections and the clutter
    counts."""
    n, D = X.shape[0], z.shape[0]
    Xo, Po, Fo, Io = X.copy(), P.copy(), Fl.copy(), In.copy()
    hit = np.zeros(n, np.bool_)
    assigned = np.zeros(D, np.bool_)
    used_conf = np.zeros(D, np.bool_)
    ln_pd, ln_2pi, cap, ln_miss = prm[0], prm[1], prm[2], prm[3]
    U, piv = np.empty((4, 34)), np.empty(4, np.int64)  # update_detection_to's scratch
    for k in range(pi.shape[0]):
        a, b = pi[k], pj[k]
        add = ln_pd - math.log(beta[b]) - ln_2pi - 0.5 * math.log(det[k]) - 0.5 * d2[k] + amp[b]
        v = Fo[a, F_LLR] + add
        Fo[a, F_LLR] = v if v < cap else cap  # Python's min(cap, v)
        hit[a] = True
        assigned[b] = True
        used_conf[b] = Io[a, I_CONF] != 0
        update_detection_to(X[a], P[a], z[b], R[b], vel[b], v_ok[b], sv2[b], Xo[a], Po[a], U, piv)
    # clutter map: counts per ring of the detections no confirmed track explains (np.histogram, last ring closed),
    # c = (1 - a) c + a n
    nb = edges.shape[0] - 1
    counts = np.zeros(nb, np.int64)
    for j in range(D):
        r = rng_m[j]
        if used_conf[j] or r != r:
            continue
        i = 0
        while i < edges.shape[0] and edges[i] <= r:
            i += 1
        i -= 1
        if r == edges[nb]:
            i = nb - 1
        if 0 <= i < nb:
            counts[i] += 1
    forget = prm[8]
    new_count = np.empty(nb)
    for i in range(nb):
        new_count[i] = (1.0 - forget) * count[i] + forget * counts[i]
    # scores, M-of-N + SPRT confirmation, deletion
    fate = np.zeros(n, np.int8)
    confirm_n, confirm_m, max_miss_t, max_miss_c = iprm[0], iprm[1], iprm[2], iprm[3]
    mask_n = (1 << confirm_n) - 1
    for k in range(n):
        Fo[k, F_T] = t
        if hit[k]:
            Io[k, I_MISSES] = 0
            Io[k, I_HITS] += 1
        else:
            Io[k, I_MISSES] += 1
            Fo[k, F_LLR] += ln_miss
        llr = Fo[k, F_LLR]
        if llr > Fo[k, F_PEAK]:  # Python's max(peak, llr)
            Fo[k, F_PEAK] = llr
        peak = Fo[k, F_PEAK]
        misses = Io[k, I_MISSES]
        if Io[k, I_CONF] == 0:
            Io[k, I_HIST] = ((Io[k, I_HIST] << 1) | (1 if hit[k] else 0)) & HIST_MASK
            Io[k, I_NHIST] += 1
            h = Io[k, I_HIST] & mask_n
            ones = 0
            while h:
                ones += h & 1
                h >>= 1
            if llr >= prm[4] and ones >= confirm_m:
                Io[k, I_CONF] = 1
            elif llr < peak - prm[5] or misses > max_miss_t:
                fate[k] = 1
                continue
        elif misses >= max_miss_c or llr < peak - prm[6]:
            Fo[k, F_TLOST] = t
            fate[k] = 2
            continue
        p00, p11 = Po[k, 0, 0], Po[k, 1, 1]
        if math.sqrt(p11 if p11 > p00 else p00) > prm[7]:  # Python's max(P00, P11)
            fate[k] = 1
    rows = np.flatnonzero((fate == 0) & (Io[:, I_CONF] != 0))
    if rows.shape[0] >= 2:
        drop = merge_drop(Xo, rows, Io[rows, I_ID], prm[9], prm[10], prm[11], prm[12])
        for a in range(rows.shape[0]):
            if drop[a]:
                fate[rows[a]] = 3
    return Xo, Po, Fo, Io, fate, assigned, new_count


@njit(cache=True)
def gnn_separable(d2c, detc, ci, cj, gate, n_rows, n_cols):  # pragma: no cover - jit
    """``fusion._separate`` of the candidates (``d2c``, ``detc``) of rows ``ci`` and columns ``cj`` with their cost
    d2 + ln|S| inside the gate (d2 <= ``gate``), 1e9 outside: no NaN distance, every gated cost finite (exactly when
    d2 is finite and 0 < |S| < inf: the logarithm of such a |S| is finite in NumPy as in libm), and no two gated
    pairs share a row or a column. Returns that flag and the gated candidates' indices."""
    gated = np.empty(d2c.shape[0], np.bool_)
    ok = True
    for k in range(d2c.shape[0]):
        d, s = d2c[k], detc[k]
        gated[k] = d <= gate
        if d != d or (gated[k] and not (np.isfinite(d) and 0.0 < s < np.inf)):
            ok = False
    return ok and is_matching(ci, cj, gated, n_rows, n_cols), np.flatnonzero(gated)


@njit(cache=True)
def gate_assign(z, X, P, R, bound, gate):  # pragma: no cover - jit
    """The association's ``scan_kernels.gate_pairs`` (tracks ``X``, ``P`` against the detections) and
    :func:`gnn_separable` of its candidates: (T, D) d2 and det, the candidates (i, j, d2, det), the flag and the
    gated candidates' indices."""
    d2, det, ci, cj, d2c, detc = gate_pairs(z, X, P, R, bound)
    sep, g = gnn_separable(d2c, detc, ci, cj, gate, X.shape[0], z.shape[0])
    return d2, det, ci, cj, d2c, detc, sep, g


@njit(cache=True)
def track_scan(X, P, Fl, In, F, Q, predict, z, R, vel, v_ok, sv2, beta, amp, rng_m, edges, count, t, prm,
               iprm):  # pragma: no cover - jit
    """``Tracker.update`` up to the revival: the prediction (:func:`predict_all`, if ``predict``), the gating
    (:func:`gate_assign`) and, when the GNN keeps exactly the gated pairs, :func:`apply_pairs` of them. Returns the
    predicted X and P, the candidates (i, j, d2, det), whether they were applied, and :func:`apply_pairs`' results
    (the inputs when not)."""
    if predict:
        X, P = predict_all(X, P, F, Q)
    T, D = X.shape[0], z.shape[0]
    if T and D:
        _, _, ci, cj, d2c, detc, sep, g = gate_assign(z, X, P, R, prm[14], prm[13])
    else:
        ci, cj, d2c, detc, sep, g = np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0), True, \
            np.zeros(0, np.int64)
    if not sep:
        return X, P, ci, cj, d2c, detc, False, X, P, Fl, In, np.zeros(T, np.int8), np.zeros(D, np.bool_), count
    Xo, Po, Fo, Io, fate, assigned, new_count = apply_pairs(X, P, Fl, In, ci[g], cj[g], d2c[g], detc[g], z, R, vel,
                                                            v_ok, sv2, beta, amp, rng_m, edges, count, t, prm, iprm)
    return X, P, ci, cj, d2c, detc, True, Xo, Po, Fo, Io, fate, assigned, new_count


@njit(cache=True)
def initiation_gate(pz, pR, pv, pok, psig, prest, var0, dt, z, R, free, gate):  # pragma: no cover - jit
    """``Tracker._initiate``'s distances of the pending detections (rows ``prest`` of the previous scan's z, R,
    velocity, its validity, sigma_v) to the free detections ``free`` of this scan: sigma_v^2 = sig_v^2 if the
    velocity is valid, else ``var0``; x_pred = z_prev + v dt (v = 0 without one); S = R_prev + R + sigma_v^2 dt^2 I,
    y = z - x_pred, d2 = y' S^-1 y (``scan_kernels.pair_mahalanobis``, the same sums). Returns the (P, F) d2 and
    det, sigma_v^2 (P,), the gated pairs (row-major) and whether the GNN would keep exactly them."""
    n, m = prest.shape[0], free.shape[0]
    d2 = np.empty((n, m))
    det = np.empty((n, m))
    var_v = np.empty(n)
    gi = np.empty(n * m, np.int64)
    gj = np.empty(n * m, np.int64)
    ng = 0
    ok = True
    for i in range(n):
        p = prest[i]
        var_v[i] = psig[p] * psig[p] if pok[p] else var0
        qi = var_v[i] * dt * dt
        e0 = pz[p, 0] + (pv[p, 0] if pok[p] else 0.0) * dt
        e1 = pz[p, 1] + (pv[p, 1] if pok[p] else 0.0) * dt
        for jj in range(m):
            j = free[jj]
            s00 = (pR[p, 0, 0] + R[j, 0, 0]) + qi * 1.0
            s01 = (pR[p, 0, 1] + R[j, 0, 1]) + qi * 0.0
            s10 = (pR[p, 1, 0] + R[j, 1, 0]) + qi * 0.0
            s11 = (pR[p, 1, 1] + R[j, 1, 1]) + qi * 1.0
            y0 = z[j, 0] - e0
            y1 = z[j, 1] - e1
            dt_ = s00 * s11 - s01 * s10
            dd = (s11 * (y0 * y0) - 2.0 * s01 * y0 * y1 + s00 * (y1 * y1)) / dt_
            det[i, jj] = dt_
            d2[i, jj] = dd
            if dd != dd:
                ok = False
            elif dd <= gate:
                gi[ng], gj[ng] = i, jj
                ng += 1
                if not (np.isfinite(dd) and 0.0 < dt_ < np.inf):
                    ok = False
    gi, gj = gi[:ng], gj[:ng]
    return d2, det, var_v, gi, gj, ok and is_matching(gi, gj, np.ones(ng, np.bool_), n, m)


@njit(cache=True)
def merge_drop(X, rows, ids, d_thr2, v_thr2, d_max, v_max):  # pragma: no cover - jit
    """``Tracker._merge`` of the confirmed tracks ``rows`` of ``X``: the candidate pairs a < b in row-major order
    (``scan_kernels.merge_pairs``' pre-test with a margin), then the exact test (CPython's hypot) in that order;
    of a pair of the same ship the larger id is dropped unless one of them already is. Returns the drop mask."""
    C = rows.shape[0]
    drop = np.zeros(C, np.bool_)
    for a in range(C):
        xa = X[rows[a]]
        for b in range(a + 1, C):
            xb = X[rows[b]]
            de, dn = xa[0] - xb[0], xa[1] - xb[1]
            if not de * de + dn * dn < d_thr2:
                continue
            dve, dvn = xa[2] - xb[2], xa[3] - xb[3]
            if not dve * dve + dvn * dvn < v_thr2:
                continue
            if drop[a] or drop[b]:
                continue
            dp = py_hypot(xa[0] - xb[0], xa[1] - xb[1])
            dv = py_hypot(xa[2] - xb[2], xa[3] - xb[3])
            if dp < d_max and dv < v_max:
                if ids[a] > ids[b]:
                    drop[a] = True
                else:
                    drop[b] = True
    return drop


@njit(cache=True)
def start_tracks(pz, pR, pv, pok, pamp, pr01sq, prest, rows, var_v, js, d2, det, F, Q, z, R, vel, v_ok, sv2, beta,
                 amp, ln_pd, ln_2pi, llr_max):  # pragma: no cover - jit
    """``Tracker._start_tracks``: tentative tracks from the pending detections ``prest[rows]`` (rows of the previous
    scan's z, R, velocity, its validity, amplitude LLR; ``var_v[rows]`` their sigma_v^2 and ``pr01sq[rows]`` Python's
    R01 ** 2) and the detections ``js`` with the pairs' ``d2``/``det``: x0 = [z_prev, v], P0 = blockdiag(R_prev,
    sigma_v^2 I), predicted; the score of the two hits (capped below ``llr_max``); the update with detection js[k]
    (``sv2`` Python's sig_v ** 2 per detection). Returns x (n, 4), P (n, 4, 4), llr (n,)."""
    n = js.shape[0]
    X0 = np.zeros((n, 4))
    P0 = np.zeros((n, 4, 4))
    for k in range(n):
        p = prest[rows[k]]
        X0[k, 0], X0[k, 1] = pz[p, 0], pz[p, 1]
        if pok[p]:
            X0[k, 2], X0[k, 3] = pv[p, 0], pv[p, 1]
        P0[k, :2, :2] = pR[p]
        P0[k, 2, 2] = P0[k, 3, 3] = var_v[rows[k]]
    X0, P0 = predict_all(X0, P0, F, Q)
    Xo = np.empty((n, 4))
    Po = np.empty((n, 4, 4))
    llr = np.empty(n)
    U, piv = np.empty((4, 34)), np.empty(4, np.int64)  # update_detection_to's scratch
    for k in range(n):
        j = js[k]
        lb = math.log(beta[j])
        p = prest[rows[k]]
        llr0 = ln_pd - lb - ln_2pi - 0.5 * math.log(pR[p, 0, 0] * pR[p, 1, 1] - pr01sq[rows[k]]) - 0.5 * 0.0 + pamp[p]
        v = llr0 + (ln_pd - lb - ln_2pi - 0.5 * math.log(det[k]) - 0.5 * d2[k] + amp[j])
        llr[k] = llr_max if llr_max < v else v  # Python's min(v, llr_max)
        update_detection_to(X0[k], P0[k], z[j], R[j], vel[j], v_ok[j], sv2[j], Xo[k], Po[k], U, piv)
    return Xo, Po, llr


@njit(cache=True)
def initiate(pz, pR, pv, pok, psig, pamp, pr01sq, prest, z, R, vel, v_ok, sv2, beta, amp, assigned, rng_m, dt, F, Q,
             prm):  # pragma: no cover - jit
    """``Tracker._initiate`` up to the assignment: the free detections (unassigned, beyond ``prm[0]``), their
    :func:`initiation_gate` with the pending ones (``prm`` = [init_min_range, sigma_v0^2, gate, ln Pd, ln 2 pi,
    llr max]) and, when the GNN keeps exactly the gated pairs, :func:`start_tracks` of them. Returns the free
    detections, the (P, F) d2 and det, sigma_v^2, the pairs (pending index, free index), whether they are final, and
    the new tracks' x, P, llr (empty when not)."""
    D = z.shape[0]
    free = np.empty(D, np.int64)
    nf = 0
    for j in range(D):
        if not assigned[j] and rng_m[j] >= prm[0]:
            free[nf] = j
            nf += 1
    free = free[:nf]
    d2, det, var_v, gi, gj, sep = initiation_gate(pz, pR, pv, pok, psig, prest, prm[1], dt, z, R, free, prm[2])
    if not sep or gi.shape[0] == 0:
        return free, d2, det, var_v, gi, gj, sep, np.zeros((0, 4)), np.zeros((0, 4, 4)), np.zeros(0)
    d2p = np.empty(gi.shape[0])
    detp = np.empty(gi.shape[0])
    for k in range(gi.shape[0]):
        d2p[k], detp[k] = d2[gi[k], gj[k]], det[gi[k], gj[k]]
    X, P, llr = start_tracks(pz, pR, pv, pok, pamp, pr01sq, prest, gi, var_v, free[gj], d2p, detp, F, Q, z, R, vel,
                             v_ok, sv2, beta, amp, prm[3], prm[4], prm[5])
    return free, d2, det, var_v, gi, gj, True, X, P, llr
