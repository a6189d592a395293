"""The per-scan numba kernels of the picture after the tracker (AIS fusion), bit-identical to the NumPy forms.

Issue 19, session 6: ``AisFusion.fuse`` ran the AIS targets' dead reckoning, the AIS-radar association's gate,
solves and Mahalanobis costs, the Kalman update of the fused tracks and the suppression test as many small NumPy
calls. The kernels do the matrix work in the order of the NumPy code they replace with ``small_linalg``'s products,
inverse and solve (session 7: BLAS's and LAPACK's rounding written out, without their ~0.5-1 us per call; where
that module's model does not apply it calls the BLAS/LAPACK routine NumPy uses). No fastmath. Two details keep the
last bit:

* the powers of ``kalman.cv_matrices`` are Python's ``d**4`` etc., i.e. the C library's ``pow``: the kernels call
  ``pow`` with the exponents passed at run time (:data:`CV_EXPONENTS`), because LLVM folds a constant
  ``d ** 2.0`` into ``d * d``, which rounds differently;
* NumPy's ``einsum("arj,arj->ar")`` of four products sums them as ``(p0 + p2) + (p1 + p3)`` (two SIMD lanes).

``tests/test_situation_kernels.py`` keeps the former forms as oracles and compares them bit for bit.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from pytest_mass import interfaces

from .scan_kernels import ais_pairs, cpa_geometry, cpa_sigma, drop_stale_cache, py_hypot, track_polar, wrap
from .small_linalg import dot, inv, joseph, matmul, matmul_bt, matmul_bt_to, matvec, solve_to, vecmat

drop_stale_cache(__file__, interfaces.__file__, str(Path(__file__).with_name("scan_kernels.py")),
                 str(Path(__file__).with_name("small_linalg.py")))

CV_EXPONENTS = np.array([4.0, 3.0, 2.0])
"""The exponents of ``kalman.cv_matrices``' ``dt**4 / 4``, ``dt**3 / 2`` and ``dt**2``, passed at run time."""


@njit(cache=True)
def ais_states(rows, t_s, P0, q, expo):  # pragma: no cover - jit
    """``ais_fusion.states_many`` of the rows (A, 5) = (east, north, t_tx, ve, vn): x (A, 4) = [p + v dt, v] with
    dt = max(t - t_tx, 0) (NaN propagates, as ``np.maximum``) and P (A, 4, 4) = F P0 F' + Q where dt > 0, else P0
    (``kalman.cv_matrices`` with ``q`` = accel_sigma^2 and the exponents ``expo`` = :data:`CV_EXPONENTS`)."""
    A = rows.shape[0]
    x = np.empty((A, 4))
    P = np.empty((A, 4, 4))
    F = np.eye(4)
    Q = np.empty((4, 4))
    # P0 diagonal (+0.0 off it) with finite non-negative entries: F @ P0 has one non-zero term per entry, F_ij P0_jj,
    # and exact +0 terms, so BLAS gives F_ij * P0_jj whatever its order or fused multiply-adds
    dg = np.empty(4)
    diag = True
    for i in range(4):
        dg[i] = P0[i, i]
        if not (math.isfinite(P0[i, i]) and P0[i, i] >= 0.0):
            diag = False
        for j in range(4):
            if i != j and not (P0[i, j] == 0.0 and math.copysign(1.0, P0[i, j]) > 0.0):
                diag = False
    for k in range(A):
        d = t_s - rows[k, 2]
        d = d if (d >= 0.0 or d != d) else 0.0
        x[k, 0] = rows[k, 0] + rows[k, 3] * d
        x[k, 1] = rows[k, 1] + rows[k, 4] * d
        x[k, 2] = rows[k, 3]
        x[k, 3] = rows[k, 4]
        if d > 0.0:
            F[0, 2] = F[1, 3] = d
            FP = F * dg if diag and math.isfinite(d) else matmul(F, P0)  # F @ P0 (column j of F scaled by P0_jj)
            a, b, c = d ** expo[0] / 4.0, d ** expo[1] / 2.0, d ** expo[2]
            for i in range(4):
                for j in range(4):
                    Q[i, j] = q * 0.0
            Q[0, 0] = Q[1, 1] = q * a
            Q[0, 2] = Q[1, 3] = Q[2, 0] = Q[3, 1] = q * b
            Q[2, 2] = Q[3, 3] = q * c
            matmul_bt_to(FP, F, P[k])  # FP @ F.T, then + Q
            P[k] += Q
        else:
            P[k] = P0
    return x, P


@njit(cache=True)
def ais_costs(xa, Pa, xr, Pr, bound, gate):  # pragma: no cover - jit
    """``AisFusion._associate`` up to the assignment: the pairs that can gate (``scan_kernels.ais_pairs``'
    screen), the (A, R) ``d2`` = y' S^-1 y of them (inf elsewhere; ``np.linalg.solve`` and ``einsum``'s sum), and
    ``status``: 0 the gated pairs share no target and no track (the assignment is them), 1 the assignment must be
    solved, 2 a candidate's y or S is not finite (numba's solve would raise where NumPy's does not: use the NumPy
    form). Raises ``np.linalg.LinAlgError`` where NumPy's solve does (a singular S)."""
    A, Rn = xa.shape[0], xr.shape[0]
    d2 = np.full((A, Rn), np.inf)
    ia, ir, ys, Ss = ais_pairs(xa, Pa, xr, Pr, bound)
    n = ia.shape[0]
    if not (np.isfinite(ys).all() and np.isfinite(Ss).all()):
        return ia[:0], ir[:0], d2, 2
    s = np.empty(4)  # np.linalg.solve(S, y) and its scratch
    lu = np.empty((4, 4))
    piv = np.empty(4, np.int64)
    for m in range(n):
        y = ys[m]
        solve_to(Ss[m], y, s, lu, piv)
        d2[ia[m], ir[m]] = (y[0] * s[0] + y[2] * s[2]) + (y[1] * s[1] + y[3] * s[3])
    row = np.zeros(A, np.bool_)
    col = np.zeros(Rn, np.bool_)
    for m in range(n):
        a, r = ia[m], ir[m]
        if d2[a, r] <= gate:
            if row[a] or col[r]:
                return ia, ir, d2, 1
            row[a] = col[r] = True
    return ia, ir, d2, 0


@njit(cache=True)
def _exact_operand(a):  # pragma: no cover - jit
    """Whether every entry of ``a`` is finite and none is -0.0: then a product with the identity matrix is ``a``
    itself in any BLAS (each entry is one exact product ``a_ij * 1`` plus exact +-0 terms, whatever the order or
    the fused multiply-adds; only a -0.0 entry could come out +0.0, and inf * 0 would give NaN)."""
    for v in a.ravel():  # noqa: SIM110 - numba has no all() of a generator
        if not math.isfinite(v) or (v == 0.0 and math.copysign(1.0, v) < 0.0):
            return False
    return True


@njit(cache=True)
def _is_eye(H):  # pragma: no cover - jit
    """Whether ``H`` is the 4 x 4 identity (ones, and +0.0 elsewhere)."""
    if H.shape[0] != 4 or H.shape[1] != 4:
        return False
    for i in range(4):
        for j in range(4):
            v = H[i, j]
            if (i == j and v != 1.0) or (i != j and not (v == 0.0 and math.copysign(1.0, v) > 0.0)):
                return False
    return True


@njit(cache=True)
def kf_update(x, P, z, R, H):  # pragma: no cover - jit
    """``kalman.update_many`` (= ``KalmanCV.update`` per track) of N tracks with one ``H`` (m, 4): y = z - H x,
    S = H P H' + R, K = P H' S^-1 (``solve(S, I)``: NumPy's ``inv``), x + K y and the Joseph-form P. With
    ``H = I`` the products with ``H`` are their other operand exactly where :func:`_exact_operand` holds (then not
    computed); every other product and the inverse are ``small_linalg``'s, the bits of the NumPy form's BLAS."""
    N = x.shape[0]
    eye4 = np.eye(4)
    eye_h = _is_eye(H)
    xo = np.empty((N, 4))
    Po = np.empty((N, 4, 4))
    T = np.empty((4, 4 + H.shape[0]))  # the Joseph form's scratch
    for k in range(N):
        xk = np.ascontiguousarray(x[k])
        Pk = np.ascontiguousarray(P[k])
        Rk = np.ascontiguousarray(R[k])
        if eye_h and _exact_operand(xk) and _exact_operand(Pk):
            y = z[k] - xk  # z - H x
            PHT = Pk.copy()  # P H'
            S = Pk + Rk  # H P H' + R
        else:
            y = z[k] - matvec(H, xk)  # z - H @ x
            PHT = matmul_bt(Pk, H)  # P @ H.T
            S = matmul(H, PHT) + Rk
        K = matmul(PHT, inv(S))  # PHT @ solve(S, I)
        xo[k] = xk + matvec(K, y)
        I_KH = eye4 - (K.copy() if eye_h and _exact_operand(K) else matmul(K, H))
        joseph(I_KH, Pk, K, Rk, Po[k], T)  # (I_KH @ P) @ I_KH.T + (K @ R) @ K.T
    return xo, Po


@njit(cache=True)
def suppressed(xs, xr, d_max, v_max):  # pragma: no cover - jit
    """Per row of ``xs`` (A, 4): whether a row of ``xr`` (R, 4) is closer than ``d_max`` in position and
    ``v_max`` in velocity (CPython's ``math.hypot``: :func:`scan_kernels.py_hypot`)."""
    out = np.zeros(xs.shape[0], np.bool_)
    for i in range(xs.shape[0]):
        for j in range(xr.shape[0]):
            if py_hypot(xs[i, 0] - xr[j, 0], xs[i, 1] - xr[j, 1]) < d_max and \
                    py_hypot(xs[i, 2] - xr[j, 2], xs[i, 3] - xr[j, 3]) < v_max:
                out[i] = True
                break
    return out



@njit(cache=True)
def ais_associate(rows, t_s, P0, q, expo, xr, Pr, bound, gate):  # pragma: no cover - jit
    """The AIS targets' states (:func:`ais_states`) and their association costs to the radar tracks ``xr``, ``Pr``
    (:func:`ais_costs`): ``xs``, ``Ps``, ``pair`` (A,) the radar index of each target where the gated pairs share
    no target and no track (else -1), the (A, R) ``d2`` and :func:`ais_costs`' ``status`` (0 with no tracks or
    no targets). Raises ``np.linalg.LinAlgError`` where NumPy's solve does."""
    xs, Ps = ais_states(rows, t_s, P0, q, expo)
    A, Rn = xs.shape[0], xr.shape[0]
    pair = np.full(A, -1, np.int64)
    if A == 0 or Rn == 0:
        return xs, Ps, pair, np.full((A, Rn), np.inf), 0
    ia, ir, d2, status = ais_costs(xs, Ps, xr, Pr, bound, gate)
    if status == 0:
        for m in range(ia.shape[0]):
            if d2[ia[m], ir[m]] <= gate:
                pair[ia[m]] = ir[m]
    return xs, Ps, pair, d2, status


@njit(cache=True)
def fuse_rest(xr, Pr, xs, Ps, H, pair, ids, tid_r, next_id, base, d_max, v_max):  # pragma: no cover - jit
    """The rest of ``AisFusion.fuse`` once each target has its radar index ``pair[k]`` (-1: none).

    * sticky ids, target by target as ``fuse`` did: ``ids`` (A, 2) = (track id, used) of the targets, ``tid_r``
      (R,) the radar tracks' ids, ``next_id`` the last AIS id given (ids are ``base + n``);
    * the Kalman update (:func:`kf_update`) of the radar track of each target with a fresh report (not used
      yet; ``xr``, ``Pr`` updated in place);
    * the suppression (:func:`suppressed`) of the targets without a radar track against the radar tracks no target
      took;
    * the picture's stacks X (N, 4), P (N, 4, 4) in the order of ``fuse``'s list: the targets with a radar track
      (its updated row), the shown AIS-only targets, the radar-only tracks.

    Returns (A, 4) ints (radar index, track id, radar id, flags: 1 fresh, 2 no radar track, 4 shown), X, P, the
    radar-only indices and ``next_id``."""
    A, Rn = xs.shape[0], xr.shape[0]
    out = np.zeros((A, 4), np.int64)
    taken = np.zeros(Rn, np.bool_)
    nf = 0
    for k in range(A):
        j = pair[k]
        rid = tid_r[j] if j >= 0 else 0
        tid = ids[k, 0]
        live = False
        for r in range(Rn):
            if tid_r[r] == tid:
                live = True
                break
        if tid == 0 or (live and tid != rid):
            took = False
            if j >= 0:
                for r in range(Rn):
                    if taken[r] and tid_r[r] == rid:
                        took = True
                        break
            if j >= 0 and not took:
                tid = rid
            else:
                next_id += 1
                tid = base + next_id
        flag = 0 if rid else 2
        if j >= 0:
            taken[j] = True
            if not ids[k, 1]:
                flag |= 1
                nf += 1
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = j, tid, rid, flag
    if nf:
        js = np.empty(nf, np.int64)
        xf = np.empty((nf, 4))
        Pf = np.empty((nf, 4, 4))
        zf = np.empty((nf, 4))
        Rf = np.empty((nf, 4, 4))
        n = 0
        for k in range(A):
            if out[k, 3] & 1:
                j = pair[k]
                js[n] = j
                xf[n], Pf[n], zf[n], Rf[n] = xr[j], Pr[j], xs[k], Ps[k]
                n += 1
        xo, Po = kf_update(xf, Pf, zf, Rf, H)
        for n in range(nf):
            xr[js[n]], Pr[js[n]] = xo[n], Po[n]
    n_lone = 0
    for j in range(Rn):
        if not taken[j]:
            n_lone += 1
    lone = np.empty(n_lone, np.int64)
    x_lone = np.empty((n_lone, 4))
    n = 0
    for j in range(Rn):
        if not taken[j]:
            lone[n] = j
            x_lone[n] = xr[j]
            n += 1
    n_fused = 0
    n_shown = 0
    for k in range(A):
        if pair[k] >= 0:
            n_fused += 1
        if out[k, 3] & 2 and not suppressed(xs[k:k + 1], x_lone, d_max, v_max)[0]:
            out[k, 3] |= 4
            n_shown += 1
    N = n_fused + n_shown + n_lone
    X = np.empty((N, 4))
    P = np.empty((N, 4, 4))
    n = 0
    for k in range(A):
        if pair[k] >= 0:
            X[n], P[n] = xr[pair[k]], Pr[pair[k]]
            n += 1
    for k in range(A):
        if out[k, 3] & 4:
            X[n], P[n] = xs[k], Ps[k]
            n += 1
    for j in lone:
        X[n], P[n] = xr[j], Pr[j]
        n += 1
    return out, X, P, lone, next_id


@njit(cache=True)
def fuse_picture(rows, t_s, P0, q, expo, xr, Pr, bound, gate, H, ids, tid_r, next_id, base, d_max,
                 v_max):  # pragma: no cover - jit
    """``AisFusion.fuse`` in one call where the association needs no assignment solver: :func:`ais_associate`,
    then (status 0) :func:`fuse_rest`. Returns the status and :func:`fuse_rest`'s results (empty, ``next_id``
    unchanged, for status 1 or 2: the caller then assigns and calls :func:`fuse_rest` itself)."""
    xs, Ps, pair, _, status = ais_associate(rows, t_s, P0, q, expo, xr, Pr, bound, gate)
    if status != 0:
        return status, np.zeros((0, 4), np.int64), np.empty((0, 4)), np.empty((0, 4, 4)), np.empty(0, np.int64), \
            next_id
    out, X, P, lone, next_id = fuse_rest(xr, Pr, xs, Ps, H, pair, ids, tid_r, next_id, base, d_max, v_max)
    return status, out, X, P, lone, next_id


# ------------------------------------------------------------------------------------------- awareness, visibility
@njit(cache=True)
def cpa_picture(X, P, ope, opn, rve, rvn, ve, vn, course, horizon, head_on, overtaking):  # pragma: no cover - jit
    """``Awareness._geometry`` in one call: :func:`scan_kernels.cpa_geometry` of the tracks ``X`` (N, 4), the
    variance ``g' P g`` of the signed miss distance (``cpa_with_sigma``'s ``g_m @ P @ g_m``: gemv, then dot) and
    :func:`scan_kernels.cpa_sigma`. Returns the (N, 9) geometry, the (N,) class index and the (N,) sigma_DCPA."""
    out, geo, g = cpa_geometry(X, ope, opn, rve, rvn, ve, vn, course, horizon, head_on, overtaking)
    N = X.shape[0]
    var_m = np.empty(N)
    for k in range(N):
        gk = g[k]
        var_m[k] = dot(vecmat(gk, P[k]), gk)  # (g @ P) @ g
    return out, geo, cpa_sigma(var_m, np.ascontiguousarray(out[:, 8]), P)


@njit(cache=True)
def sighted(rng, brg, sb, sr, gate, lo, hi):  # pragma: no cover - jit
    """Per track (range ``rng``, bearing ``brg``): whether a sighting (bearing ``sb``, range ``sr``) matches it,
    ``|wrap(sb - brg)| < gate`` and ``lo <= sr / max(rng, 1) <= hi`` (``VisibilityEstimator._sighted``'s exact test
    with Python's ``max``)."""
    out = np.zeros(rng.shape[0], np.bool_)
    for k in range(rng.shape[0]):
        r = 1.0 if rng[k] < 1.0 else rng[k]  # Python's max(r, 1.0): r unless 1.0 is greater (NaN stays)
        for m in range(sb.shape[0]):
            if abs(wrap(sb[m] - brg[k], -math.pi)) < gate:
                q = sr[m] / r
                if lo <= q <= hi:
                    out[k] = True
                    break
    return out


# ------------------------------------------------------------------------------------------- one call per scan
# the rows of scene()'s (N_SCENE, N) result: track_polar's three, cpa_picture's (N, 9) geometry, class, sigma
S_SIG, S_RNG, S_BRG, S_GEO, S_CLS, S_SIGMA, N_SCENE = 0, 1, 2, 3, 12, 13, 14


@njit(cache=True)
def scene(X, P, ope, opn, rve, rvn, ve, vn, course, horizon, head_on, overtaking):  # pragma: no cover - jit
    """``scan_kernels.track_polar`` and :func:`cpa_picture` of the tracks ``X`` (N, 4), ``P`` (N, 4, 4) in one call
    (the same functions, so the same numbers) as one (:data:`N_SCENE`, N) array: the rows :data:`S_SIG`,
    :data:`S_RNG`, :data:`S_BRG` (position sigma, range, bearing), the nine geometry rows from :data:`S_GEO`, the
    class index (as a float) and sigma_DCPA."""
    sig, rng, brg = track_polar(X, P, ope, opn)
    geo, cls, sigma = cpa_picture(X, P, ope, opn, rve, rvn, ve, vn, course, horizon, head_on, overtaking)
    N = X.shape[0]
    out = np.empty((N_SCENE, N))
    for k in range(N):
        out[S_SIG, k], out[S_RNG, k], out[S_BRG, k] = sig[k], rng[k], brg[k]
        for j in range(9):
            out[S_GEO + j, k] = geo[k, j]
        out[S_CLS, k], out[S_SIGMA, k] = cls[k], sigma[k]
    return out


@njit(cache=True)
def fuse_scene(rows, t_s, P0, q, expo, xr, Pr, bound, gate, H, ids, tid_r, next_id, base, d_max, v_max,
               view):  # pragma: no cover - jit
    """:func:`fuse_picture` and, where it fused (status 0), the :func:`scene` of its picture from the own-ship
    ``view`` (8,) = (east, north, route ve, route vn, ve, vn, course, horizon) with the class sectors ``view[8:10]``,
    as four arrays (ten fewer than the three calls): the ints (status, next_id, the number of radar-only tracks,
    :func:`fuse_rest`'s (A, 4) rows flat, the radar-only indices), the picture's X (N, 4) and P (N, 4, 4), and
    the scene (no columns unless status 0)."""
    status, got, X, P, lone, nid = fuse_picture(rows, t_s, P0, q, expo, xr, Pr, bound, gate, H, ids, tid_r,
                                                next_id, base, d_max, v_max)
    A, n_lone = got.shape[0], lone.shape[0]
    ints = np.empty(3 + 4 * A + n_lone, np.int64)
    ints[0], ints[1], ints[2] = status, nid, n_lone
    for k in range(A):
        for j in range(4):
            ints[3 + 4 * k + j] = got[k, j]
    for k in range(n_lone):
        ints[3 + 4 * A + k] = lone[k]
    if status != 0:
        return ints, X, P, np.empty((N_SCENE, 0))
    sc = scene(X, P, view[0], view[1], view[2], view[3], view[4], view[5], view[6], view[7], view[8], view[9])
    return ints, X, P, sc
