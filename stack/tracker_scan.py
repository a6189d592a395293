"""The radar tracker's scan in three numba calls over one packed array of the scan's detections (issue 19, session 8).

``fusion.Tracker.update`` called ``scan_kernels.measurements``, ``amplitude_clip``, ``track_kernels.track_scan``
and ``track_kernels.initiate`` with some twenty arrays each, took a dozen new arrays back from each (boxing one
costs ~0.9 us), and cut, re-stacked and concatenated its stacks in NumPy between them. Here the scan's detections
are one array (D, :data:`N_COLS`), columns :data:`C_Z` ... :data:`C_ASG`: :func:`detections` fills it from
``measurements``; :func:`scan_tracks` adds the amplitude LLR of NumPy's ``10 ** expo`` and Python's ``sig_v ** 2``
(both are computed outside: numba's power would round otherwise), runs ``track_scan`` and returns the stack with
its survivors first; :func:`initiate_scan` runs ``initiate`` against the packed pending detections of the previous
scan and returns the scan's whole stack (survivors, revived tracks, new tracks) and the new pending block. Where
the GNN needs ``linear_sum_assignment`` (its costs take NumPy's SIMD ``log``), the candidates go into scratch
arrays and :func:`apply_scan` / :func:`start_scan` finish after it. The arithmetic is that of the kernels called
(``track_kernels``, ``scan_kernels``, ``small_linalg``); this module only moves the numbers (copies are exact), so
the tracks are the same bits (``tests/test_track_kernels.py`` runs the former Python tracker next to it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from pytest_mass import interfaces

from .scan_kernels import amplitude_clip, drop_stale_cache, measurements
from .track_kernels import apply_pairs, initiate, predict_all, start_tracks, track_scan, update_detection

_HERE = Path(__file__).parent
drop_stale_cache(__file__, interfaces.__file__, *(str(_HERE / f) for f in ("scan_kernels.py", "track_kernels.py",
                                                                            "small_linalg.py")))

# columns of the packed detections: z (east, north), R (00, 01, 10, 11), the radar velocity (east, north), its
# inflated sigma, its validity (1.0 / 0.0), the clutter density, the amplitude LLR, Python's sig_v ** 2 where valid
# (else 0), the range, used by a track this scan (1.0 / 0.0)
C_Z, C_R, C_VEL, C_SIGV, C_VOK, C_BETA, C_AMP, C_SV2, C_RNG, C_ASG = 0, 2, 6, 8, 9, 10, 11, 12, 13, 14
N_COLS = 15


@njit(cache=True)
def detections(r, s, c, sigma_r, sigma_b, heading_sigma, own_e, own_n, extra2, vel, sigma_v, inflation, use_v,
               edges, count, area, floor, snr, thr_prev):  # pragma: no cover - jit
    """``scan_kernels.measurements`` (the same arguments) packed: the detections (D, N_COLS) (amplitude LLR and
    sig_v ** 2 zero, filled by :func:`scan_tracks`), the SNR exponents, the sigmas of the valid radar velocities in
    order (for Python's power) and the new SNR threshold."""
    z, R, sig_v, v_ok, beta, expo, thr = measurements(r, s, c, sigma_r, sigma_b, heading_sigma, own_e, own_n, extra2,
                                                      vel, sigma_v, inflation, use_v, edges, count, area, floor, snr,
                                                      thr_prev)
    D = r.shape[0]
    M = np.zeros((D, N_COLS))
    nv = 0
    for k in range(D):
        M[k, C_Z], M[k, C_Z + 1] = z[k, 0], z[k, 1]
        M[k, C_R], M[k, C_R + 1], M[k, C_R + 2], M[k, C_R + 3] = R[k, 0, 0], R[k, 0, 1], R[k, 1, 0], R[k, 1, 1]
        M[k, C_VEL], M[k, C_VEL + 1] = vel[k, 0], vel[k, 1]
        M[k, C_SIGV] = sig_v[k]
        M[k, C_VOK] = 1.0 if v_ok[k] else 0.0
        M[k, C_BETA] = beta[k]
        M[k, C_RNG] = r[k]
        if v_ok[k]:
            nv += 1
    sv = np.empty(nv)
    nv = 0
    for k in range(D):
        if v_ok[k]:
            sv[nv] = sig_v[k]
            nv += 1
    return M, expo, sv, thr


@njit(cache=True)
def columns(M):  # pragma: no cover - jit
    """The packed detections as the arrays ``track_kernels`` takes: z (D, 2), R (D, 2, 2), vel (D, 2), v_ok, sig_v,
    sv2, beta, amp, range, assigned (copies)."""
    D = M.shape[0]
    z = np.empty((D, 2))
    R = np.empty((D, 2, 2))
    vel = np.empty((D, 2))
    v_ok = np.empty(D, np.bool_)
    assigned = np.empty(D, np.bool_)
    sig_v, sv2, beta, amp, rng = np.empty(D), np.empty(D), np.empty(D), np.empty(D), np.empty(D)
    for k in range(D):
        z[k, 0], z[k, 1] = M[k, C_Z], M[k, C_Z + 1]
        R[k, 0, 0], R[k, 0, 1], R[k, 1, 0], R[k, 1, 1] = M[k, C_R], M[k, C_R + 1], M[k, C_R + 2], M[k, C_R + 3]
        vel[k, 0], vel[k, 1] = M[k, C_VEL], M[k, C_VEL + 1]
        v_ok[k] = M[k, C_VOK] != 0.0
        assigned[k] = M[k, C_ASG] != 0.0
        sig_v[k], sv2[k], beta[k], amp[k], rng[k] = M[k, C_SIGV], M[k, C_SV2], M[k, C_BETA], M[k, C_AMP], M[k, C_RNG]
    return z, R, vel, v_ok, sig_v, sv2, beta, amp, rng, assigned


@njit(cache=True)
def _survivors_first(X, P, Fl, In, fate, assigned, new_count, M, count):  # pragma: no cover - jit
    """After ``apply_pairs``: the used detections into ``M``, the clutter counts into ``count``, and the stack with
    the kept tracks (fate 0) first, then the others, each in order; those as 4 k + fate (k their row before)."""
    for j in range(M.shape[0]):
        M[j, C_ASG] = 1.0 if assigned[j] else 0.0
    count[:] = new_count
    n = fate.shape[0]
    n_keep = 0
    for k in range(n):
        if fate[k] == 0:
            n_keep += 1
    gone = np.empty(n - n_keep, np.int64)
    if n_keep == n:
        return X, P, Fl, In, gone, n_keep
    order = np.empty(n, np.int64)
    a, b = 0, n_keep
    for k in range(n):
        if fate[k] == 0:
            order[a] = k
            a += 1
        else:
            order[b] = k
            gone[b - n_keep] = 4 * k + fate[k]
            b += 1
    Xo, Po, Fo, Io = np.empty_like(X), np.empty_like(P), np.empty_like(Fl), np.empty_like(In)
    for r in range(n):
        Xo[r], Po[r], Fo[r], Io[r] = X[order[r]], P[order[r]], Fl[order[r]], In[order[r]]
    return Xo, Po, Fo, Io, gone, n_keep


@njit(cache=True)
def scan_tracks(X, P, Fl, In, F, Q, predict, M, p10, T, amp_prm, sq, edges, count, t, prm, iprm, si,
                sf):  # pragma: no cover - jit
    """``Tracker._scan_tracks``: the amplitude LLR (``scan_kernels.amplitude_clip`` of ``p10`` = NumPy's 10 ** expo
    and ``T`` = 10 ** (threshold / 10), ``amp_prm`` = [s0, -ln(1 + s0), cap, on]) and ``sq`` (Python's sig_v ** 2
    of the valid velocities) into ``M``, then ``track_kernels.track_scan``. When the GNN keeps exactly the gated
    pairs, :func:`_survivors_first` of its result: (X, P, F, I, gone, n_keep, 0). Otherwise the predicted X and P,
    the inputs F and I, no gone, n_keep -1, and the number of candidates nc, whose rows and columns are in
    ``si[:nc]``, ``si[nc:2 nc]`` and d2, det in ``sf[:nc]``, ``sf[nc:2 nc]`` (room for 2 T D each)."""
    D = M.shape[0]
    if amp_prm[3] != 0.0:
        amp = amplitude_clip(p10, T, amp_prm[0], amp_prm[1], amp_prm[2])
        for k in range(D):
            M[k, C_AMP] = amp[k]
    n = 0
    for k in range(D):
        if M[k, C_VOK] != 0.0:
            M[k, C_SV2] = sq[n]
            n += 1
    z, R, vel, v_ok, _sig, sv2, beta, amp, rng, _asg = columns(M)
    Xp, Pp, ci, cj, d2c, detc, sep, Xo, Po, Fo, Io, fate, assigned, new_count = track_scan(
        X, P, Fl, In, F, Q, predict, z, R, vel, v_ok, sv2, beta, amp, rng, edges, count, t, prm, iprm)
    if not sep:
        nc = ci.shape[0]
        for k in range(nc):
            si[k], si[nc + k], sf[k], sf[nc + k] = ci[k], cj[k], d2c[k], detc[k]
        return Xp, Pp, Fl, In, np.zeros(0, np.int64), -1, nc
    Xo, Po, Fo, Io, gone, n_keep = _survivors_first(Xo, Po, Fo, Io, fate, assigned, new_count, M, count)
    return Xo, Po, Fo, Io, gone, n_keep, 0


@njit(cache=True)
def apply_scan(X, P, Fl, In, pi, pj, d2, det, M, edges, count, t, prm, iprm):  # pragma: no cover - jit
    """:func:`scan_tracks` after ``linear_sum_assignment``: ``track_kernels.apply_pairs`` of the pairs and
    :func:`_survivors_first`."""
    z, R, vel, v_ok, _sig, sv2, beta, amp, rng, _asg = columns(M)
    Xo, Po, Fo, Io, fate, assigned, new_count = apply_pairs(X, P, Fl, In, pi, pj, d2, det, z, R, vel, v_ok, sv2, beta,
                                                            amp, rng, edges, count, t, prm, iprm)
    return _survivors_first(Xo, Po, Fo, Io, fate, assigned, new_count, M, count)


@njit(cache=True)
def _assemble(Xs, Ps, Fs, Is, Xv, Pv, Fv, Iv, Xn, Pn, llr, free, cols, M, next_id, t):  # pragma: no cover - jit
    """The scan's stack: the survivors (``Xs`` ...), the revived tracks (``Xv`` ...) and the new ones (``Xn``,
    ``Pn``, scores ``llr``: F = [llr, llr, t, inf], I = [id, 2 hits, 0, tentative, history 0b11, 2], ids from
    ``next_id``), and the pending block: the rows of ``M`` of the free detections ``free`` not used (``cols``)."""
    ns, nv, nn = Xs.shape[0], Xv.shape[0], Xn.shape[0]
    if nv == 0 and nn == 0:
        X, P, Fo, Io = Xs, Ps, Fs, Is
    else:
        N = ns + nv + nn
        X, P, Fo, Io = np.empty((N, 4)), np.empty((N, 4, 4)), np.empty((N, 4)), np.empty((N, 6), np.int64)
        for k in range(ns):
            X[k], P[k], Fo[k], Io[k] = Xs[k], Ps[k], Fs[k], Is[k]
        for k in range(nv):
            X[ns + k], P[ns + k], Fo[ns + k], Io[ns + k] = Xv[k], Pv[k], Fv[k], Iv[k]
        for k in range(nn):
            r = ns + nv + k
            X[r], P[r] = Xn[k], Pn[k]
            Fo[r, 0], Fo[r, 1], Fo[r, 2], Fo[r, 3] = llr[k], llr[k], t, np.inf
            Io[r, 0], Io[r, 1], Io[r, 2], Io[r, 3], Io[r, 4], Io[r, 5] = next_id + k, 2, 0, 0, 3, 2
    used = np.zeros(free.shape[0], np.bool_)
    for k in range(cols.shape[0]):
        used[cols[k]] = True
    nr = 0
    for k in range(free.shape[0]):
        if not used[k]:
            nr += 1
    Mp = np.empty((nr, M.shape[1]))
    nr = 0
    for k in range(free.shape[0]):
        if not used[k]:
            Mp[nr] = M[free[k]]
            nr += 1
    return X, P, Fo, Io, Mp, nn


@njit(cache=True)
def initiate_scan(Xs, Ps, Fs, Is, Xv, Pv, Fv, Iv, Mp, pr01, pending, M, dt, F, Q, prm, next_id, t, si,
                  sf):  # pragma: no cover - jit
    """``Tracker._initiate`` and the scan's stack: without ``pending`` detections (the first scan) every free one
    (unassigned, beyond ``prm[0]``) becomes pending; else ``track_kernels.initiate`` of the pending block ``Mp``
    (``pr01`` Python's R01 ** 2 of its rows) and, when the GNN keeps exactly its gated pairs, :func:`_assemble`:
    (X, P, F, I, the new pending block, the number of new tracks). Otherwise the inputs, ``Mp``, -1 - nf, with
    d2 and det (P, nf) row-major in ``sf[:P nf]``, ``sf[P nf:2 P nf]``, sigma_v^2 in ``sf[2 P nf:2 P nf + P]``
    and the free detections in ``si[:nf]`` (room for 2 P D + P)."""
    z, R, vel, v_ok, _, sv2, beta, amp, rng, assigned = columns(M)
    if not pending:
        free = np.empty(M.shape[0], np.int64)
        nf = 0
        for j in range(M.shape[0]):
            if not assigned[j] and rng[j] >= prm[0]:
                free[nf] = j
                nf += 1
        return _assemble(Xs, Ps, Fs, Is, Xv, Pv, Fv, Iv, np.zeros((0, 4)), np.zeros((0, 4, 4)), np.zeros(0), free[:nf],
                         np.zeros(0, np.int64), M, next_id, t)
    pz, pR, pv, pok, psig, _psv2, _pbeta, pamp, _prng, _pasg = columns(Mp)
    free, d2, det, var_v, rows, cols, sep, Xn, Pn, llr = initiate(
        pz, pR, pv, pok, psig, pamp, pr01, np.arange(Mp.shape[0]), z, R, vel, v_ok, sv2, beta, amp, assigned, rng,
        dt, F, Q, prm)
    if not sep:
        n, nf = d2.shape[0], d2.shape[1]
        for i in range(n):
            sf[2 * n * nf + i] = var_v[i]
            for j in range(nf):
                sf[i * nf + j], sf[n * nf + i * nf + j] = d2[i, j], det[i, j]
        si[:nf] = free
        return Xs, Ps, Fs, Is, Mp, -1 - nf
    return _assemble(Xs, Ps, Fs, Is, Xv, Pv, Fv, Iv, Xn, Pn, llr, free, cols, M, next_id, t)


@njit(cache=True)
def start_scan(Xs, Ps, Fs, Is, Xv, Pv, Fv, Iv, Mp, pr01, M, rows, cols, d2, det, var_v, free, F, Q, prm, next_id,
               t):  # pragma: no cover - jit
    """:func:`initiate_scan` after ``linear_sum_assignment``: ``track_kernels.start_tracks`` of the pairs (pending
    ``rows``, free indices ``cols``, their d2 and det) and :func:`_assemble`."""
    z, R, vel, v_ok, _sig, sv2, beta, amp, _rng, _asg = columns(M)
    pz, pR, pv, pok, _psig, _psv2, _pbeta, pamp, _prng, _pasg = columns(Mp)
    js = np.empty(cols.shape[0], np.int64)
    for k in range(cols.shape[0]):
        js[k] = free[cols[k]]
    Xn, Pn, llr = start_tracks(pz, pR, pv, pok, pamp, pr01, np.arange(Mp.shape[0]), rows, var_v, js, d2, det, F, Q,
                               z, R, vel, v_ok, sv2, beta, amp, prm[3], prm[4], prm[5])
    return _assemble(Xs, Ps, Fs, Is, Xv, Pv, Fv, Iv, Xn, Pn, llr, free, cols, M, next_id, t)


@njit(cache=True)
def revive(X, P, pred, F, Q, M, bound, gate):  # pragma: no cover - jit
    """``Tracker._revive`` of the lost tracks ``X``, ``P`` (in order) against the free detections of ``M`` (unused,
    amplitude LLR >= 0): those with ``pred`` predicted (``track_kernels.predict_all``); the candidates of each
    (``fusion.gate_screen``: |y|^2 not above ``bound`` (trace P + trace R)); in order, while free detections
    remain, the nearest candidate by d2 (``fusion._mahalanobis2`` of S = P + R, NumPy's argmin: the first minimum,
    or the first NaN) if d2 <= ``gate``: ``update_detection`` with it (Python's sig_v ** 2 of ``M``), the detection
    marked used. Returns every track's final x, P and its detection (-1: not revived)."""
    n, D = X.shape[0], M.shape[0]
    Xp, Pp = predict_all(X, P, F, Q)
    Xo, Po = X.copy(), P.copy()
    for k in range(n):
        if pred[k]:
            Xo[k], Po[k] = Xp[k], Pp[k]
    js = np.full(n, -1, np.int64)
    free = np.empty(D, np.bool_)
    n_free = 0
    for j in range(D):
        free[j] = M[j, C_ASG] == 0.0 and M[j, C_AMP] >= 0.0
        n_free += free[j]
    near = np.zeros((n, D), np.bool_)  # the pre-test on the states before any revival
    for k in range(n):
        tr_a = Po[k, 0, 0] + Po[k, 1, 1]
        for j in range(D):
            y0, y1 = M[j, C_Z] - Xo[k, 0], M[j, C_Z + 1] - Xo[k, 1]
            near[k, j] = not (y0 * y0 + y1 * y1 > bound * (tr_a + (M[j, C_R] + M[j, C_R + 3])))
    z, R, vel, v_ok, _sig, sv2, _beta, _amp, _rng, _asg = columns(M)
    for k in range(n):
        if n_free == 0:
            break
        best, kb = np.inf, -1
        for j in range(D):
            if not (near[k, j] and free[j]):
                continue
            s00, s01 = Po[k, 0, 0] + R[j, 0, 0], Po[k, 0, 1] + R[j, 0, 1]
            s10, s11 = Po[k, 1, 0] + R[j, 1, 0], Po[k, 1, 1] + R[j, 1, 1]
            y0, y1 = z[j, 0] - Xo[k, 0], z[j, 1] - Xo[k, 1]
            dd = (s11 * (y0 * y0) - 2.0 * s01 * y0 * y1 + s00 * (y1 * y1)) / (s00 * s11 - s01 * s10)
            if kb < 0 or (best == best and (dd != dd or dd < best)):  # np.argmin: the first minimum or NaN
                best, kb = dd, j
        if kb >= 0 and best <= gate:
            Xo[k], Po[k] = update_detection(Xo[k], Po[k], z[kb], R[kb], vel[kb], v_ok[kb], sv2[kb])
            js[k] = kb
            M[kb, C_ASG] = 1.0
            free[kb] = False
            n_free -= 1
    return Xo, Po, js
