"""``tracker_scan``'s kernels against the forms they replaced in ``fusion.Tracker`` (session 7), bit for bit, on random
inputs with the edge cases the captured runs rarely reach (NaN detections, equal distances, no free detection).

The whole tracker is compared with the former Python tracker on captured runs in ``tests/test_track_kernels.py``, and
here on synthetic scans in dense clutter (up to ~80 detections, empty scans).
"""

from __future__ import annotations

import numpy as np
import pytest
from pytest_mass_baseline import small_linalg, tracker_scan
from pytest_mass_baseline.fusion import _mahalanobis2, gate_screen
from pytest_mass_baseline.kalman import cv_matrices
from pytest_mass_baseline.track_kernels import predict_all, update_detection
from pytest_mass_baseline.tracker_scan import C_AMP, C_ASG, C_R, C_SIGV, C_SV2, C_VEL, C_VOK, C_Z, N_COLS

needs_modelled_blas = pytest.mark.skipif(small_linalg.numpy_mismatches() != 0,
                                         reason="the Kalman update's products are small_linalg's (the modelled BLAS)")


def _former_revive(X, P, old, F, Q, M, gate):  # noqa: ANN001, ANN202, N803
    """``Tracker._revive``'s loop before the kernel (session 7), on arrays: the old tracks predicted, gate_screen's
    candidates, the nearest free one by _mahalanobis2 (np.argmin), the update, in track order."""
    X, P = X.copy(), P.copy()  # noqa: N806
    if old.any():
        x, p = predict_all(X[old], P[old], F, Q)
        X[old], P[old] = x, p
    z, R = M[:, C_Z:C_Z + 2], M[:, C_R:C_R + 4].reshape(-1, 2, 2)  # noqa: N806
    Pl = P[:, :2, :2]  # noqa: N806
    li, lj = gate_screen(z[None, :, :] - X[:, None, :2], Pl[:, 0, 0] + Pl[:, 1, 1], R[:, 0, 0] + R[:, 1, 1],
                         2.0 * gate)
    near: list[list[int]] = [[] for _ in X]
    for n, j in zip(li.tolist(), lj.tolist(), strict=True):
        near[n].append(j)
    free = ((M[:, C_ASG] == 0.0) & (M[:, C_AMP] >= 0.0)).tolist()
    n_free = sum(free)
    js = [-1] * len(X)
    for n in range(len(X)):
        if not n_free:
            break
        cand = np.array([j for j in near[n] if free[j]], np.int64)
        if not len(cand):
            continue
        d2, _ = _mahalanobis2(z[cand] - X[n, None, :2], P[n, None, :2, :2] + R[cand])
        k = int(np.argmin(d2))
        if d2[k] <= gate:
            j = int(cand[k])
            v_ok, sig_v = bool(M[j, C_VOK]), float(M[j, C_SIGV])
            X[n], P[n] = update_detection(X[n], P[n], z[j].copy(), R[j].copy(), M[j, C_VEL:C_VEL + 2].copy(), v_ok,
                                          sig_v**2 if v_ok else 0.0)
            js[n] = j
            M[j, C_ASG] = 1.0
            free[j] = False
            n_free -= 1
    return X, P, np.array(js, np.int64)


def _lost_and_detections(rng: np.random.Generator, n: int, d: int) -> tuple[np.ndarray, ...]:
    X = np.column_stack((rng.uniform(-3000.0, 3000.0, (n, 2)), rng.normal(0.0, 4.0, (n, 2))))  # noqa: N806
    A = rng.normal(size=(n, 4, 4)) * np.array([20.0, 20.0, 1.0, 1.0])[:, None]  # noqa: N806
    P = A @ A.swapaxes(1, 2) + np.eye(4)  # noqa: N806
    M = np.zeros((d, N_COLS))  # noqa: N806
    src = rng.integers(0, n, d)
    M[:, C_Z:C_Z + 2] = X[src, :2] + rng.normal(0.0, 1.0, (d, 1)) * rng.choice([5.0, 40.0, 400.0], (d, 1))
    B = rng.normal(size=(d, 2, 2)) * 8.0  # noqa: N806
    M[:, C_R:C_R + 4] = (B @ B.swapaxes(1, 2) + np.eye(2)).reshape(d, 4)
    if d > 3:
        M[1] = M[0]  # two equal detections: equal distances, the first one wins
        M[2, C_Z] = np.nan  # a NaN distance: np.argmin picks it, and it does not gate
        M[3, C_ASG] = 1.0  # already used
    M[:, C_AMP] = rng.choice([-1.0, 0.0, 2.0], d, p=[0.15, 0.15, 0.7])
    v_ok = rng.random(d) < 0.5
    M[:, C_VEL:C_VEL + 2] = np.where(v_ok[:, None], rng.normal(0.0, 4.0, (d, 2)), np.nan)
    M[:, C_SIGV] = rng.uniform(0.2, 2.0, d)
    M[:, C_VOK] = v_ok
    M[:, C_SV2] = np.where(v_ok, [v**2 for v in M[:, C_SIGV].tolist()], 0.0)
    return X, P, M


@needs_modelled_blas
def test_revive_equals_the_former_loop() -> None:
    rng = np.random.default_rng(8)
    F, Q = cv_matrices(2.5, 0.05)  # noqa: N806
    gate = 11.83
    revived = 0
    for it in range(600):
        n, d = int(rng.integers(1, 6)), int(rng.integers(1, 12))
        X, P, M = _lost_and_detections(rng, n, d)  # noqa: N806
        old = rng.random(n) < 0.6
        want = _former_revive(X, P, old, F, Q, M.copy(), gate)
        M2 = M.copy()  # noqa: N806
        got = tracker_scan.revive(X, P, old, F, Q, M2, 2.0 * gate, gate)
        assert all(g.tobytes() == w.tobytes() for g, w in zip(got, want, strict=True)), it
        assert M2[:, C_ASG].tolist() == [1.0 if (j in got[2] or M[j, C_ASG]) else 0.0 for j in range(d)]
        revived += int((got[2] >= 0).sum())
    assert revived > 200, revived  # the revival path ran, not only the misses


def test_survivors_first_equals_the_former_cut() -> None:
    """The stack with the kept tracks first (the former Tracker._survivors cut them with fancy indexing) and the
    others after them, the used detections and the clutter counts written back."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        n, d = int(rng.integers(0, 9)), int(rng.integers(0, 6))
        X, P = rng.normal(size=(n, 4)), rng.normal(size=(n, 4, 4))  # noqa: N806
        Fl, In = rng.normal(size=(n, 4)), rng.integers(0, 99, (n, 6))  # noqa: N806
        fate = rng.choice(np.array([0, 0, 1, 2, 3], np.int8), n)
        assigned, new_count, M, count = rng.random(d) < 0.5, rng.random(9), np.zeros((d, N_COLS)), np.zeros(9)
        Xo, Po, Fo, Io, gone, n_keep = tracker_scan._survivors_first(X, P, Fl, In, fate, assigned, new_count, M,  # noqa: N806
                                                                     count)
        keep, rest = np.flatnonzero(fate == 0), np.flatnonzero(fate)
        order = np.concatenate((keep, rest))
        assert n_keep == len(keep) and gone.tolist() == [4 * k + int(fate[k]) for k in rest]
        for got, arr in ((Xo, X), (Po, P), (Fo, Fl), (Io, In)):
            assert got.tobytes() == arr[order].tobytes()
        assert M[:, C_ASG].tolist() == assigned.astype(float).tolist() and count.tobytes() == new_count.tobytes()


def _synthetic_scans(rng: np.random.Generator, n_scans: int) -> list:
    """Scans of a few straight-running targets among dense clutter (up to ~120 detections, some scans empty,
    radar velocities on some detections), for the tracker against the former one."""
    from pytest_mass.interfaces import RadarDetections

    n_tg = int(rng.integers(1, 6))
    p0 = rng.uniform(-4000.0, 4000.0, (n_tg, 2))
    v = rng.normal(0.0, 6.0, (n_tg, 2))
    scans = []
    for k in range(n_scans):
        t = 2.5 * k
        tg = p0 + v * t
        tg = tg[rng.random(n_tg) < 0.85]
        n_cl = int(rng.poisson(rng.choice([0.0, 5.0, 60.0])))
        if rng.random() < 0.05:
            tg, n_cl = tg[:0], 0
        cl = rng.uniform(-1.0, 1.0, (n_cl, 2)) * rng.uniform(300.0, 6000.0, (n_cl, 1))
        pos = np.vstack((tg + rng.normal(0.0, 8.0, tg.shape), cl))
        d = len(pos)
        vel = np.full((d, 2), np.nan)
        has_v = rng.random(d) < 0.4
        vel[has_v] = rng.normal(0.0, 5.0, (int(has_v.sum()), 2))
        snr = np.concatenate((rng.uniform(18.0, 40.0, len(tg)), rng.uniform(12.0, 14.0, n_cl)))
        scans.append(RadarDetections(t, np.hypot(pos[:, 0], pos[:, 1]), np.arctan2(pos[:, 0], pos[:, 1]),
                                     np.zeros(d), vel, np.full(d, 7.5), np.full(d, 0.004), rng.uniform(0.3, 1.5, d),
                                     snr))
    return scans


@needs_modelled_blas
@pytest.mark.parametrize("seed", range(6))
def test_tracker_equals_the_former_tracker_in_dense_clutter(seed: int) -> None:
    """The packed scan (scratch arrays sized per scan, the assignment fallbacks, empty scans, many detections)
    against the former Python tracker, the whole state after every scan."""
    from pytest_mass_baseline.fusion import Tracker
    from test_track_kernels import _FormerTracker, _same_float, _state

    rng = np.random.default_rng(1900 + seed)
    old, new = _FormerTracker(), Tracker()
    for scan in _synthetic_scans(rng, 70):
        for tr in (old, new):
            tr.update(scan, 0.0, 0.0, 0.0)
        a, b = _state(old), _state(new)
        assert a[:6] == b[:6] and _same_float(a[6] if a[6] is not None else np.nan,
                                              b[6] if b[6] is not None else np.nan), f"scan at {scan.t_s} s"
