"""The per-scan kernels (pytest_mass_baseline.scan_kernels) against the Python / NumPy forms they replaced, bit for bit.

The oracles below are the tracker's and the awareness' code before the kernels (commit 9728014): the kernels do the
same IEEE operations in the same order, so every output must be identical, not close.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pytest_mass_baseline.fusion import _mahalanobis2, _separate, gate_screen
from pytest_mass_baseline.scan_kernels import gate_pairs, merge_pairs, pair_mahalanobis, py_hypot, wrap
from scipy.optimize import linear_sum_assignment

from pytest_mass.interfaces import wrap_angle


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit (NaN where NaN, the sign of zeros too)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _cov(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    A = rng.normal(size=(n, 2, 2)) * scale
    return A @ A.swapaxes(1, 2) + np.eye(2) * scale


def test_py_hypot_is_cpythons_hypot() -> None:
    rng = np.random.default_rng(11)
    n = 200_000
    a = rng.normal(size=n) * 10.0 ** rng.integers(-9, 9, n)
    b = rng.normal(size=n) * 10.0 ** rng.integers(-9, 9, n)
    a[:8] = [0.0, -0.0, np.inf, np.nan, 1e-310, 5e-324, 1e308, 3.0]
    b[:8] = [0.0, 0.0, 1.0, 1.0, 1e-311, 0.0, 1e308, -4.0]
    got = np.array([py_hypot(x, y) for x, y in zip(a.tolist()[:2000], b.tolist()[:2000], strict=True)])
    want = np.array([math.hypot(x, y) for x, y in zip(a.tolist()[:2000], b.tolist()[:2000], strict=True)])
    assert _same(got, want)
    # and on the whole sample through a compiled loop (on this machine the C library's hypot, NumPy's and numba's
    # math.hypot, differs from CPython's on ~0.1 % of it: the reason for py_hypot; not asserted, as that is the platform's)
    from numba import njit

    many = njit(lambda a, b: np.array([py_hypot(a[k], b[k]) for k in range(a.shape[0])]))
    want = np.array([math.hypot(x, y) for x, y in zip(a.tolist(), b.tolist(), strict=True)])
    assert _same(many(a, b), want)


@pytest.mark.parametrize("start", [-math.pi, 0.0])
def test_wrap_is_wrap_angle(start: float) -> None:
    rng = np.random.default_rng(12)
    a = rng.normal(size=20_000) * 10.0 ** rng.integers(-17, 3, 20_000)
    a[:6] = [0.0, -0.0, -1e-18, math.pi, -math.pi, 2.0 * math.pi]
    assert _same(np.array([wrap(x, start) for x in a.tolist()]), np.array([wrap_angle(x, start) for x in a.tolist()]))


@pytest.mark.parametrize("n_trk, n_det", [(1, 1), (3, 12), (30, 40), (100, 130), (5, 0)])
def test_gate_pairs_equal_the_screen_and_mahalanobis(n_trk: int, n_det: int) -> None:
    rng = np.random.default_rng(n_trk * 1000 + n_det)
    gate = 11.83
    X = rng.uniform(-8000.0, 8000.0, (n_trk, 4))[:, :2]  # a strided view, as the tracker's predicted stack
    Pp = np.ascontiguousarray(_cov(rng, n_trk, 400.0))
    z = np.vstack((X[: min(n_trk, n_det)] + rng.normal(size=(min(n_trk, n_det), 2)) * 20.0,
                   rng.uniform(-8000.0, 8000.0, (max(n_det - n_trk, 0), 2))))
    R = _cov(rng, n_det, 200.0)
    # the former form (Tracker._associate before the kernel)
    y = z[None, :, :] - X[:, None, :]
    i, j = gate_screen(y, Pp[:, 0, 0] + Pp[:, 1, 1], R[:, 0, 0] + R[:, 1, 1], 2.0 * gate)
    d2c, detc = _mahalanobis2(y[i, j], Pp[i] + R[j])
    d2 = np.full((n_trk, n_det), np.inf)
    det = np.ones((n_trk, n_det))
    d2[i, j], det[i, j] = d2c, detc
    got = gate_pairs(z, X, Pp, R, 2.0 * gate)
    for g, w in zip(got, (d2, det, i.astype(np.int64), j.astype(np.int64), d2c, detc), strict=True):
        assert _same(g, w)


@pytest.mark.parametrize("n_p, n_f", [(1, 1), (13, 13), (40, 35)])
def test_pair_mahalanobis_equals_the_broadcast_form(n_p: int, n_f: int) -> None:
    rng = np.random.default_rng(n_p * 100 + n_f)
    pz = rng.uniform(-5000.0, 5000.0, (n_p, 2))
    pR = _cov(rng, n_p, 300.0)
    pok = rng.random(n_p) < 0.5
    pv = rng.normal(size=(n_p, 2)) * 5.0
    psig = rng.uniform(0.5, 2.0, n_p)
    dt = 2.5
    z = np.vstack((pz[: min(n_p, n_f)] + 20.0, rng.uniform(-5000.0, 5000.0, (max(n_f - n_p, 0), 2))))
    R = _cov(rng, n_f, 150.0)
    var_v = np.where(pok, psig**2, 8.0**2)
    pred = pz + np.where(pok[:, None], pv, 0.0) * dt
    # the former form (Tracker._initiate before the kernel)
    S = pR[:, None] + R[None] + (var_v * dt * dt)[:, None, None, None] * np.eye(2)
    y = z[None, :, :] - pred[:, None, :]
    d2, det = _mahalanobis2(y, S)
    got = pair_mahalanobis(pz, pR, pred, var_v * dt * dt, z, R)
    assert _same(got[0], d2) and _same(got[1], det)


@pytest.mark.parametrize("n", [2, 5, 40, 120])
def test_merge_pairs_give_the_drops_of_the_former_pretest(n: int) -> None:
    rng = np.random.default_rng(n)
    x = np.column_stack((rng.uniform(-400.0, 400.0, (n, 2)), rng.normal(size=(n, 2)) * 2.0))
    x[1] = x[0] + (30.0, -20.0, 0.5, -0.4)  # one pair to merge
    if n > 2:
        x[-1, 3] = np.nan  # a NaN state never merges
    d_thr2, v_thr2 = (1.001 * 60.0) ** 2, 2.002**2
    # the former form (Tracker._merge before the kernel): the pairs it tested exactly, in order
    xt = x.T.copy()
    de, dn = xt[0][:, None] - xt[0][None, :], xt[1][:, None] - xt[1][None, :]
    near = de * de + dn * dn < d_thr2
    if near.sum() > len(x):
        dve, dvn = xt[2][:, None] - xt[2][None, :], xt[3][:, None] - xt[3][None, :]
        near &= dve * dve + dvn * dvn < v_thr2
    old = list(zip(*(a.tolist() for a in np.nonzero(np.triu(near, 1))), strict=True))
    new = list(zip(*(a.tolist() for a in merge_pairs(x, d_thr2, v_thr2)), strict=True))
    assert set(new) <= set(old) and new == [p for p in old if p in set(new)]

    def exact(pairs: list[tuple[int, int]]) -> list[tuple[int, int]]:
        return [(a, b) for a, b in pairs if math.hypot(x[a, 0] - x[b, 0], x[a, 1] - x[b, 1]) < 60.0
                and math.hypot(x[a, 2] - x[b, 2], x[a, 3] - x[b, 3]) < 2.0]

    assert exact(new) == exact(old) and len(exact(new)) >= 1


@pytest.mark.parametrize("seed", range(40))
def test_separate_pairs_are_the_assignment(seed: int) -> None:
    """Where _separate holds, linear_sum_assignment (with the tentative rows' bias) returns the gated pairs."""
    rng = np.random.default_rng(seed)
    n_r, n_c = rng.integers(1, 12), rng.integers(1, 12)
    gate = 11.83
    d2 = np.full((n_r, n_c), np.inf)
    m = rng.random((n_r, n_c)) < 0.25
    d2[m] = rng.uniform(0.0, 2.5 * gate, m.sum())
    det = rng.uniform(1e2, 1e8, (n_r, n_c))
    i, j = np.nonzero(m)
    d2c, detc = d2[i, j], det[i, j]
    gated = d2c <= gate
    cc = np.where(gated, d2c + np.log(detc), 1e9)
    cost = np.full((n_r, n_c), 1e9)
    cost[i, j] = cc
    bias = np.where(rng.random(n_r) < 0.5, 0.0, 1e3)[:, None]
    rows, cols = linear_sum_assignment(cost + bias)
    lsa = [(a, b) for a, b in zip(rows.tolist(), cols.tolist(), strict=True) if not d2[a, b] > gate]
    if _separate(d2c, cc, i, j, gated, n_r, n_c):
        assert lsa == list(zip(i[gated].tolist(), j[gated].tolist(), strict=True))
    else:  # some gated pairs share a row or a column
        assert len(set(i[gated].tolist())) < gated.sum() or len(set(j[gated].tolist())) < gated.sum()


def _geometry_one_by_one(tracks, own_pos_m, route_vel_mps, own_course_rad, horizon_s, own_vel_mps):
    """The former per-track body of Awareness.update (before the kernel), with the module's functions."""
    from pytest_mass_baseline.awareness import classify_encounter, cpa, cpa_with_sigma

    rows, classes, sigmas = [], [], []
    for x, P in tracks:
        tcpa, dcpa, sig, _ = cpa_with_sigma(own_pos_m, route_vel_mps, x, P)
        pe, pn = float(x[0]) - own_pos_m[0], float(x[1]) - own_pos_m[1]
        we, wn = float(x[2]) - route_vel_mps[0], float(x[3]) - route_vel_mps[1]
        rng = math.hypot(pe, pn)
        rdot = (pe * we + pn * wn) / max(rng, 1e-6)
        beta = wrap_angle(math.atan2(pe, pn) - own_course_rad)
        ve, vn = own_vel_mps if own_vel_mps is not None else route_vel_mps
        tcpa_now, dcpa_now = cpa((pe, pn), (float(x[2]) - ve, float(x[3]) - vn))
        d_eff = dcpa
        if tcpa > horizon_s:
            d_eff = math.hypot(pe + we * horizon_s, pn + wn * horizon_s)
        rows.append([tcpa, dcpa, rng, rdot, beta, tcpa_now, dcpa_now, d_eff])
        classes.append(classify_encounter(own_pos_m, own_course_rad, (float(x[0]), float(x[1])),
                                          (float(x[2]), float(x[3]))))
        sigmas.append(sig)
    return rows, classes, sigmas


@pytest.mark.parametrize("n", [1, 3, 30, 100])
@pytest.mark.parametrize("horizon_s, own_vel", [(math.inf, None), (300.0, (1.5, 9.0))])
def test_awareness_geometry_equals_the_per_track_functions(n: int, horizon_s: float, own_vel) -> None:
    from pytest_mass_baseline.awareness import GEOMETRIES, Awareness

    class _T:
        def __init__(self, x: np.ndarray, P: np.ndarray) -> None:
            self.x, self.P = x, P

    rng = np.random.default_rng(n + (0 if own_vel is None else 7))
    own, course = (120.5, -33.25), 0.3
    route_vel = (10.0 * math.sin(course), 10.0 * math.cos(course))
    X = np.column_stack((rng.uniform(-9000.0, 9000.0, (n, 2)), rng.normal(size=(n, 2)) * 6.0))
    X[0, 2:] = route_vel  # no relative velocity (the low-speed branch)
    if n > 2:
        X[1, 2:] = (0.1, -0.1)  # a target with (almost) no speed
        X[2, :2] = own  # on top of the own ship
    A = rng.normal(size=(n, 4, 4)) * 10.0
    P = A @ A.swapaxes(1, 2)
    tracks = [_T(X[k].copy(), P[k].copy()) for k in range(n)]
    (rows, classes), sigmas = Awareness._geometry(tracks, own, route_vel, course, horizon_s, own_vel)
    w_rows, w_classes, w_sigmas = _geometry_one_by_one([(t.x, t.P) for t in tracks], own, route_vel, course,
                                                       horizon_s, own_vel)
    assert _same(np.array([r[:8] for r in rows]), np.array(w_rows))
    assert [GEOMETRIES[c] for c in classes] == w_classes
    assert _same(np.array(sigmas), np.array(w_sigmas))
    assert all(type(v) is float for v in rows[0] + sigmas)


@pytest.mark.parametrize("n", [1, 4, 40])
def test_track_polar_equals_the_per_track_rows(n: int) -> None:
    from pytest_mass_baseline.scan_kernels import track_polar

    rng = np.random.default_rng(50 + n)
    X = np.column_stack((rng.uniform(-9000.0, 9000.0, (n, 2)), rng.normal(size=(n, 2))))
    A = rng.normal(size=(n, 4, 4)) * rng.uniform(1.0, 300.0, (n, 1, 1))
    P = A @ A.swapaxes(1, 2)
    P[0, 0, 0] = P[0, 1, 1]  # a tie of the two variances
    own = (-12.5, 40.125)
    # the former rows of VisibilityEstimator.update (and the CDCA obstacles' sigma in BaselineStack._scan)
    sig = [math.sqrt(max(float(P[k, 0, 0]), float(P[k, 1, 1]))) for k in range(n)]
    de = [(float(X[k, 0]) - own[0], float(X[k, 1]) - own[1]) for k in range(n)]
    got = track_polar(X, P, own[0], own[1])
    assert _same(got[0], np.array(sig))
    assert _same(got[1], np.array([math.hypot(*d) for d in de]))
    assert _same(got[2], np.array([math.atan2(*d) for d in de]))


def _measurements_former(trk, scan, own_e, own_n, heading):
    """Tracker._measurements before the kernel (its helpers polar_to_enu, clutter_density, amplitude_llr)."""
    from pytest_mass_baseline.fusion import polar_to_enu

    cfg = trk.config
    n = len(scan)
    r = np.asarray(scan.range_m, float).reshape(n)
    z, R = polar_to_enu(r, np.asarray(scan.bearing_rad, float).reshape(n) + heading,
                        np.asarray(scan.sigma_range_m, float).reshape(n),
                        np.hypot(np.asarray(scan.sigma_bearing_rad, float).reshape(n), cfg.heading_sigma_rad),
                        own_e, own_n, cfg.gnss_sigma_m)
    vel = np.asarray(scan.velocity_mps, float).reshape(n, 2)
    sig_v = np.asarray(scan.sigma_velocity_mps, float).reshape(n) * cfg.radar_velocity_inflation
    v_ok = np.isfinite(vel).all(axis=1) & np.isfinite(sig_v) & (sig_v > 0) & cfg.use_radar_velocity
    return z, R, sig_v, v_ok, trk.clutter_density(r), trk.amplitude_llr(np.asarray(scan.snr_db, float).reshape(n))


@pytest.mark.parametrize("n_det", [0, 1, 12, 150])
def test_measurements_kernel_equals_the_former_form(n_det: int) -> None:
    from pytest_mass_baseline.fusion import Tracker

    from pytest_mass.interfaces import RadarDetections

    rng = np.random.default_rng(300 + n_det)
    old, new = Tracker(), Tracker()
    for k in range(4):  # successive scans: the SNR threshold and the clutter map carry over
        r = rng.uniform(0.0, 60000.0, n_det)
        vel = rng.normal(size=(n_det, 2)) * 4.0
        snr = rng.uniform(8.0, 70.0, n_det)
        if n_det > 3:
            r[:3] = (500.0, 50000.0, 0.0)  # on a ring edge, on the last edge, at the antenna
            vel[1] = np.nan
            snr[2] = np.nan if k < 2 else -np.inf
        if n_det and k == 0:
            snr[:] = np.nan  # no threshold yet
        scan = RadarDetections(float(k), r, rng.uniform(-math.pi, math.pi, n_det), rng.uniform(5.0, 30.0, n_det),
                               vel, rng.uniform(0.0, 2.0, n_det), rng.uniform(0.001, 0.02, n_det),
                               rng.uniform(0.1, 1.0, n_det), snr)
        own = (rng.normal() * 100.0, rng.normal() * 100.0, rng.uniform(0.0, 6.28))
        want = _measurements_former(old, scan, *own)
        got = new._measurements(scan, *own)
        for g, w in zip((got.z, got.R, got.sig_v, got.v_ok, got.beta, got.amp), want, strict=True):
            assert _same(g, w)
        assert old._threshold_db == new._threshold_db or (old._threshold_db is None and new._threshold_db is None)
        used = rng.random(n_det) < 0.3
        old._update_clutter_map(r, used)
        new._update_clutter_map(r, used)


def test_cv_stack_and_dead_reckoning_equal_the_former_arrays() -> None:
    from pytest_mass_baseline.kalman import cv_matrices_many
    from pytest_mass_baseline.scan_kernels import dead_reckon

    rng = np.random.default_rng(77)
    dt_s = [2.5, 0.1, 37.25, 1e-3, 119.9]
    # the former cv_matrices_many (array assignments)
    n = len(dt_s)
    F = np.zeros((n, 4, 4))
    F[:, 0, 0] = F[:, 1, 1] = F[:, 2, 2] = F[:, 3, 3] = 1.0
    F[:, 0, 2] = F[:, 1, 3] = dt_s
    coef = np.array([(d**4 / 4.0, d**3 / 2.0, d**2) for d in dt_s], float).reshape(n, 3)
    M = np.zeros((n, 4, 4))
    M[:, 0, 0] = M[:, 1, 1] = coef[:, 0]
    M[:, 0, 2] = M[:, 1, 3] = M[:, 2, 0] = M[:, 3, 1] = coef[:, 1]
    M[:, 2, 2] = M[:, 3, 3] = coef[:, 2]
    got = cv_matrices_many(dt_s, 0.05)
    assert _same(got[0], F) and _same(got[1], 0.05**2 * M)
    # the former dead reckoning of states_many
    rows = np.column_stack((rng.uniform(-9e3, 9e3, (6, 2)), [10.0, 12.5, 14.0, np.nan, 3.0, 12.5],
                            rng.normal(size=(6, 2)) * 5.0))
    t = 12.5
    dt = np.maximum(t - rows[:, 2], 0.0)
    x = np.empty((6, 4))
    x[:, 0] = rows[:, 0] + rows[:, 3] * dt
    x[:, 1] = rows[:, 1] + rows[:, 4] * dt
    x[:, 2:] = rows[:, 3:]
    gx, gdt = dead_reckon(rows, t)
    assert _same(gx, x) and _same(gdt, dt)


def test_hit_llr_equals_the_tracker_formula() -> None:
    from pytest_mass_baseline.fusion import _LN_2PI, Tracker
    from pytest_mass_baseline.scan_kernels import hit_llr

    rng = np.random.default_rng(5)
    trk = Tracker()
    d2, det = rng.uniform(0.0, 12.0, (7, 9)), rng.uniform(1e2, 1e9, (7, 9))
    beta, amp = rng.uniform(1e-9, 1e-5, 9), rng.uniform(-4.0, 4.0, 9)
    i, j = np.array([0, 2, 3, 6], np.int64), np.array([4, 0, 8, 1], np.int64)
    want = [trk._hit_llr(float(d2[a, b]), float(det[a, b]), float(beta[b]), float(amp[b]))
            for a, b in zip(i, j, strict=True)]
    assert _same(hit_llr(math.log(trk.config.p_detect), _LN_2PI, d2, det, beta, amp, i, j), np.array(want))


@pytest.mark.parametrize("n_a, n_r", [(1, 1), (3, 3), (30, 28), (100, 97), (4, 0)])
def test_ais_pairs_equal_the_screen_and_its_arrays(n_a: int, n_r: int) -> None:
    from pytest_mass_baseline.scan_kernels import ais_pairs

    rng = np.random.default_rng(900 + n_a + n_r)
    gate = 18.47
    xr = np.column_stack((rng.uniform(-9e3, 9e3, (n_r, 2)), rng.normal(size=(n_r, 2)) * 5.0))
    xa = np.vstack((xr[: min(n_a, n_r)] + rng.normal(size=(min(n_a, n_r), 4)) * (15.0, 15.0, 0.4, 0.4),
                    np.column_stack((rng.uniform(-9e3, 9e3, (max(n_a - n_r, 0), 2)),
                                     rng.normal(size=(max(n_a - n_r, 0), 2))))))
    A = rng.normal(size=(n_a, 4, 4)) * 8.0
    Pa = A @ A.swapaxes(1, 2)
    B = rng.normal(size=(n_r, 4, 4)) * rng.uniform(1.0, 60.0, (n_r, 1, 1))
    Pr = B @ B.swapaxes(1, 2)
    # the former form (AisFusion._associate before the kernel)
    y = xa[:, None, :] - xr[None, :, :]
    ia, ir = gate_screen(y, np.trace(Pa, axis1=1, axis2=2), np.trace(Pr, axis1=1, axis2=2), 2.0 * gate)
    got = ais_pairs(xa, Pa, xr.reshape(-1, 4), Pr.reshape(-1, 4, 4), 2.0 * gate)
    for g, w in zip(got, (ia.astype(np.int64), ir.astype(np.int64), y[ia, ir], Pa[ia] + Pr[ir]), strict=True):
        assert _same(g, w)


@pytest.mark.parametrize("case", range(8))
def test_cdca_grid_equals_candidates_goal_horizon_and_route_cost(case: int) -> None:
    from pytest_mass_baseline.cdca import VelocityObstacleCDCA

    rng = np.random.default_rng(40 + case)
    cdca = VelocityObstacleCDCA()
    route_course = [0.0, 2.0 * math.pi - 1e-12, math.pi, 1.234][case % 4]
    route_speed = [10.0, 0.05, 7.3][case % 3]
    max_speed = [math.inf, 4.5][case % 2]
    overtaking = case % 3 == 1
    if case >= 2:  # a previous decision (hysteresis), once exactly opposite the route course
        cdca.prev_course_rad = route_course + math.pi if case == 4 else float(rng.uniform(0.0, 2.0 * math.pi))
        cdca.prev_speed_mps = float(rng.uniform(3.0, 11.0))
    own = (float(rng.normal() * 1e3), float(rng.normal() * 1e3))
    goal = None if case == 5 else (own[0] + 900.0 * math.sin(route_course), own[1] + 900.0 * math.cos(route_course))
    horizon = 900.0
    # the former calls in decide
    dchi, speed, course, v_cand = cdca._candidates(route_course, route_speed, max_speed, overtaking)
    h = horizon if goal is None else cdca._goal_horizon(own, goal, 200.0, course, speed, horizon)
    cost = cdca._route_cost(dchi, speed, course, route_speed)
    got = cdca._grid(own, route_course, route_speed, max_speed, overtaking, goal, 200.0, horizon)
    for g, w in zip(got, (dchi, speed, course, v_cand, h, cost), strict=True):
        assert _same(np.asarray(g), np.asarray(w))
    if goal is not None and route_speed > 1.0:  # some candidate is judged up to its arrival
        assert (np.asarray(h) < horizon).any()


def test_candidate_delay_and_obstacle_rows_equal_the_former_arrays() -> None:
    from pytest_mass_baseline.cdca import CDCAConfig, VelocityObstacleCDCA
    from pytest_mass_baseline.velocity_obstacles import candidate_delay

    cfg = CDCAConfig()
    cdca = VelocityObstacleCDCA(cfg)
    for chi_route, v_now in ((0.3, (2.0, 9.5)), (math.pi, (-0.4, -7.0)), (6.2, (0.0, 0.3))):
        _, speed, course, _ = cdca._candidates(chi_route, 10.0, overtaking=True)
        chi_now = math.atan2(*np.asarray(v_now, float))
        u_now = max(float(np.hypot(*np.asarray(v_now, float))), 0.5)
        # the former delay of _obstacle_cost
        want = np.maximum(cfg.delay_base_s + np.abs(wrap_angle(course - chi_now)) / (2.0 * cfg.turn_rate_rps),
                          cfg.speed_time_constant_s * np.abs(speed - u_now) / u_now)
        got = candidate_delay(course, speed, chi_now, u_now, cfg.delay_base_s, 2.0 * cfg.turn_rate_rps,
                              cfg.speed_time_constant_s)
        assert _same(got, want)
