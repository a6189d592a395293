"""The kernels of the picture after the tracker (stack/situation_kernels.py) equal the NumPy forms they replaced.

Issue 19, session 6: the AIS fusion's dead reckoning, association costs, Kalman update and suppression test run
as numba kernels whose matrix work is ``@`` and ``np.linalg.solve`` (the BLAS/LAPACK routines NumPy calls). The
PIs stay bit-identical only if every number is the former one: the former forms are kept here and compared bit
for bit (``tobytes``) on random inputs of realistic size and on whole fusion sequences (AIS targets, radar tracks
near some of them, reports arriving, tracks appearing and vanishing).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from pytest_mass_baseline import small_linalg
from pytest_mass_baseline.ais_fusion import AisFusion, AisFusionConfig, AisTarget, FusedTrack, states_many
from pytest_mass_baseline.fusion import Track
from pytest_mass_baseline.kalman import KalmanCV, cv_matrices_many, update_many
from pytest_mass_baseline.scan_kernels import ais_pairs, dead_reckon, is_matching
from pytest_mass_baseline.situation_kernels import CV_EXPONENTS, ais_costs, ais_states, kf_update, suppressed
from scipy.optimize import linear_sum_assignment

from pytest_mass.interfaces import AisReport

H_FULL = np.eye(4)

_BLAS_MISMATCHES = small_linalg.numpy_mismatches()
needs_modelled_blas = pytest.mark.skipif(
    _BLAS_MISMATCHES != 0, reason="the kernels' products and solves are small_linalg's, which equal NumPy's BLAS only "
    f"where it is the modelled OpenBLAS kernel ({_BLAS_MISMATCHES} of 300 probes differ on this machine)")


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    a = rng.normal(0.0, scale, (n, n))
    return a @ a.T + np.eye(n) * float(rng.uniform(0.01, 4.0))


# ------------------------------------------------------------------------------------------- the former forms
def _states_former(rows: np.ndarray, t_s: float, P0: np.ndarray, accel_sigma: float):  # noqa: N803
    """``ais_fusion.states_many`` before the kernel (session 5)."""
    x, dt = dead_reckon(rows, float(t_s))
    dts = dt.tolist()
    P = np.empty((len(rows), 4, 4))
    P[:] = P0
    moved = [k for k, d in enumerate(dts) if d > 0.0]
    if moved:
        F, Q = cv_matrices_many([dts[k] for k in moved], accel_sigma)
        P[moved] = np.matmul(np.matmul(F, P0), F.swapaxes(-1, -2)) + Q
    return x, P


def _costs_former(xa, Pa, xr, Pr, gate):  # noqa: N803
    """``AisFusion._associate`` before the kernel, up to the assignment: (rows, cols) or None (singular)."""
    big = 1e9
    ia, ir, ys, Ss = ais_pairs(np.ascontiguousarray(xa, float), np.ascontiguousarray(Pa, float), xr, Pr, 2.0 * gate)
    d2 = np.full((len(xa), len(xr)), np.inf)
    if len(ia):
        ys, Ss = ys[None], Ss[None]
        try:
            d2[ia, ir] = np.einsum("arj,arj->ar", ys, np.linalg.solve(Ss, ys[..., None])[..., 0])[0]
        except np.linalg.LinAlgError:
            return None, d2
    cost = np.where(d2 <= gate, d2, big)
    ok = d2[ia, ir] <= gate
    if bool(np.isfinite(d2[ia, ir][ok]).all()) and is_matching(ia, ir, ok, *d2.shape):
        rows, cols = ia[ok], ir[ok]
    else:
        rows, cols = linear_sum_assignment(cost)
    return [(i, j) for i, j in zip(rows.tolist(), cols.tolist(), strict=True) if cost[i, j] < big], d2


class _FormerFusion(AisFusion):
    """``AisFusion.fuse`` as it was before the kernels (session 5), the oracle of the whole fusion step."""

    def fuse(self, tracker, t_s):
        cfg = self.config
        self.targets = {m: a for m, a in self.targets.items() if t_s - a.report.t_tx_s <= cfg.max_age_s}
        radar = tracker.confirmed()
        targets = list(self.targets.values())
        rows = np.array([(a.report.east_m, a.report.north_m, a.report.t_tx_s, *a.velocity()) for a in targets],
                        float).reshape(len(targets), 5)
        P0 = np.diag([cfg.pos_sigma_m**2, cfg.pos_sigma_m**2, cfg.vel_sigma_mps**2, cfg.vel_sigma_mps**2])
        xs, Ps = _states_former(rows, t_s, P0, cfg.accel_sigma_mps2)
        pairs = {}
        if targets and radar:
            xr = np.array([trk.x for trk in radar], float).reshape(-1, 4)
            Pr = np.array([trk.P for trk in radar], float).reshape(-1, 4, 4)
            got, _ = _costs_former(xs, Ps, xr, Pr, cfg.gate_chi2)
            pairs = {targets[i].mmsi: radar[j] for i, j in (got or [])}
        live = {trk.track_id for trk in radar}
        fused, fresh, taken = [], [], set()
        for k, a in enumerate(targets):
            trk = pairs.get(a.mmsi)
            a.radar_id = trk.track_id if trk is not None else 0
            if a.track_id == 0 or (a.track_id in live and a.track_id != a.radar_id):
                a.track_id = a.radar_id if trk is not None and a.radar_id not in taken else self._new_id()
            if trk is not None:
                taken.add(trk.track_id)
                fused.append((a, trk))
                if not a.used:
                    fresh.append((k, trk))
                    a.used = True
        if fresh:
            ks = [k for k, _ in fresh]
            x, P = update_many(np.array([trk.kf.x for _, trk in fresh]), np.array([trk.kf.P for _, trk in fresh]),
                               xs[ks], Ps[ks], H_FULL)
            for n, (_, trk) in enumerate(fresh):
                trk.kf.x, trk.kf.P = x[n], P[n]
        out = [FusedTrack(a.track_id, trk.x, trk.P, max(trk.hits, a.n_reports), "radar+ais", a.mmsi)
               for a, trk in fused]
        lone = [trk for trk in radar if trk.track_id not in taken]
        alone = [k for k, a in enumerate(targets) if not a.radar_id]
        hidden = {k for k in alone if any(math.hypot(xs[k][0] - t.x[0], xs[k][1] - t.x[1]) < cfg.suppress_m
                                          and math.hypot(xs[k][2] - t.x[2], xs[k][3] - t.x[3]) < cfg.suppress_v_mps
                                          for t in lone)}
        out.extend(FusedTrack(targets[k].track_id, xs[k], Ps[k], targets[k].n_reports, "ais", targets[k].mmsi)
                   for k in alone if k not in hidden)
        out.extend(FusedTrack(t.track_id, t.x, t.P, t.hits, "radar") for t in lone)
        self.tracks = out
        self._states_of = None
        return out


# ------------------------------------------------------------------------------------------- kernels
@needs_modelled_blas
def test_ais_states_equal_the_former_stack_and_the_target_state() -> None:
    rng = np.random.default_rng(61)
    cfg = AisFusionConfig()
    P0 = np.diag([cfg.pos_sigma_m**2, cfg.pos_sigma_m**2, cfg.vel_sigma_mps**2, cfg.vel_sigma_mps**2])
    for _round in range(40):
        n = int(rng.integers(1, 60))
        t_s = float(rng.uniform(0.0, 3000.0))
        age = np.where(rng.random(n) < 0.15, 0.0, rng.exponential(20.0, n))
        age[rng.random(n) < 0.05] *= -1.0  # a report stamped after t (dt clipped to 0)
        rows = np.column_stack([rng.uniform(-9e3, 9e3, n), rng.uniform(-9e3, 9e3, n), t_s - age,
                                rng.normal(0.0, 5.0, n), rng.normal(0.0, 5.0, n)])
        x, P = ais_states(rows, t_s, P0, cfg.accel_sigma_mps2**2, CV_EXPONENTS)
        xo, Po = _states_former(rows, t_s, P0, cfg.accel_sigma_mps2)
        assert _same(x, xo) and _same(P, Po)
    targets = [AisTarget(m, AisReport(500.0 - float(rng.uniform(0.0, 120.0)) * (m % 5 != 0), 501.0, m, "class_a", 1,
                                      0, 0.0, 0.0, float(rng.uniform(-9e3, 9e3)), float(rng.uniform(-9e3, 9e3)),
                                      round(float(rng.uniform(0.0, 25.0)), 1), round(float(rng.uniform(0, 360)), 1),
                                      math.nan, 0.0)) for m in range(1, 120)]
    xs, Ps = states_many(targets, 500.0, cfg)
    for k, a in enumerate(targets):
        x1, P1 = a.state(500.0, cfg)
        assert _same(x1, xs[k]) and _same(P1, Ps[k])


@needs_modelled_blas
@pytest.mark.parametrize(("n_a", "n_r"), [(1, 1), (3, 3), (5, 2), (30, 30), (60, 45)])
def test_ais_costs_equal_the_former_solve_and_assignment(n_a: int, n_r: int) -> None:
    rng = np.random.default_rng(62 + n_a * n_r)
    gate = AisFusionConfig().gate_chi2
    n_lsap = 0
    for _round in range(30):
        xa = rng.normal(0.0, 1.0, (n_a, 4)) * np.array([3000.0, 3000.0, 5.0, 5.0])
        Pa = np.array([_spd(rng, 4, float(rng.lognormal(1.0, 1.0))) for _ in range(n_a)]).reshape(n_a, 4, 4)
        pick = rng.integers(0, n_a, n_r)
        xr = xa[pick] + rng.normal(0.0, 1.0, (n_r, 4)) * np.array([30.0, 30.0, 0.5, 0.5]) * rng.uniform(0.1, 3.0)
        Pr = np.array([_spd(rng, 4, float(rng.lognormal(1.5, 1.0))) for _ in range(n_r)]).reshape(n_r, 4, 4)
        ia, ir, d2, status = ais_costs(xa, Pa, xr, Pr, 2.0 * gate, gate)
        got, d2o = _costs_former(xa, Pa, xr, Pr, gate)
        assert _same(d2, d2o) and status in (0, 1)
        if status == 0:
            ok = d2[ia, ir] <= gate
            assert sorted(zip(ia[ok].tolist(), ir[ok].tolist(), strict=True)) == sorted(got)
        else:
            n_lsap += 1
    assert n_lsap > 0 or n_a * n_r < 10  # the assignment branch is exercised where tracks crowd


def test_ais_costs_flag_non_finite_and_raise_on_singular() -> None:
    xa = np.zeros((1, 4))
    Pa = np.eye(4)[None].copy()
    xr = np.zeros((1, 4))
    assert ais_costs(xa, Pa, xr, np.full((1, 4, 4), np.nan), 40.0, 20.0)[3] == 2
    with pytest.raises(np.linalg.LinAlgError):
        ais_costs(xa, np.zeros((1, 4, 4)), xr, np.zeros((1, 4, 4)), 40.0, 20.0)


@needs_modelled_blas
@pytest.mark.parametrize("n", [1, 2, 3, 7, 30])
def test_kf_update_equals_update_many_and_the_single_filter(n: int) -> None:
    rng = np.random.default_rng(63 + n)
    for _round in range(40):
        x = rng.normal(0.0, 1.0, (n, 4)) * np.array([8000.0, 8000.0, 6.0, 6.0])
        P = np.array([_spd(rng, 4, float(rng.lognormal(1.0, 1.5))) for _ in range(n)]).reshape(n, 4, 4)
        z = x + rng.normal(0.0, 20.0, (n, 4))
        R = np.array([_spd(rng, 4, float(rng.lognormal(1.0, 1.0))) for _ in range(n)]).reshape(n, 4, 4)
        xk, Pk = kf_update(x, P, z, R, H_FULL)
        xo, Po = update_many(x, P, z, R, H_FULL)
        assert _same(xk, xo) and _same(Pk, Po)
        for i in range(n):
            kf = KalmanCV(x[i].copy(), P[i].copy())
            kf.update(z[i], R[i], H_FULL)
            assert _same(kf.x, xk[i]) and _same(kf.P, Pk[i])


def test_suppressed_equals_the_pair_loop_at_the_thresholds() -> None:
    rng = np.random.default_rng(64)
    cfg = AisFusionConfig()
    for _round in range(40):
        xs = rng.normal(0.0, 1.0, (30, 4)) * np.array([2000.0, 2000.0, 3.0, 3.0])
        xr = xs[rng.integers(0, 30, 20)].copy()
        ang = rng.uniform(0.0, 2 * math.pi, 20)
        r = cfg.suppress_m * (1.0 + rng.choice([-1e-16, 0.0, 1e-16, -0.01, 0.01], 20))
        xr[:, 0] += r * np.sin(ang)
        xr[:, 1] += r * np.cos(ang)
        xr[:, 2:] += (rng.uniform(0.0, 1.2, 20) * cfg.suppress_v_mps)[:, None] * np.column_stack([np.sin(ang),
                                                                                                   np.cos(ang)])
        got = suppressed(xs, xr, cfg.suppress_m, cfg.suppress_v_mps)
        plain = [any(math.hypot(a[0] - b[0], a[1] - b[1]) < cfg.suppress_m
                     and math.hypot(a[2] - b[2], a[3] - b[3]) < cfg.suppress_v_mps for b in xr) for a in xs]
        assert got.tolist() == plain


# ------------------------------------------------------------------------------------------- the whole fusion
class _Tracker:
    def __init__(self, tracks: list[Track]) -> None:
        self.tracks = tracks

    def confirmed(self) -> list[Track]:
        return [t for t in self.tracks if t.confirmed]


def _fused_rows(out: list[FusedTrack]) -> list[tuple]:
    return [(f.track_id, np.asarray(f.x).tobytes(), np.asarray(f.P).tobytes(), f.hits, f.source, f.mmsi) for f in out]


@needs_modelled_blas
@pytest.mark.parametrize("seed", range(6))
def test_fuse_equals_the_former_fusion_step_by_step(seed: int) -> None:
    """Both fusions, fed the same AIS reports and (copies of) the same radar tracks for 120 scans: the same fused
    tracks (ids, sources, states, covariances, hits), the same radar filters afterwards, the stacks the same."""
    rng = np.random.default_rng(6500 + seed)
    n_ships = int(rng.integers(1, 35))
    pos = rng.uniform(-8e3, 8e3, (n_ships, 2))
    vel = rng.normal(0.0, 4.0, (n_ships, 2))
    new, old = AisFusion(), _FormerFusion()
    trk_new: list[Track] = []
    next_id = 1
    for step in range(120):
        t = 2.0 * step
        reports = []
        for m in range(n_ships):
            if rng.random() < 0.3:
                p = pos[m] + vel[m] * t + rng.normal(0.0, 8.0, 2)
                sog = float(np.hypot(*vel[m])) / (1852.0 / 3600.0)
                cog = math.degrees(math.atan2(vel[m, 0], vel[m, 1])) % 360.0
                reports.append(AisReport(t - float(rng.uniform(0.0, 3.0)), t, 200000 + m, "class_a", 1, 0, 0.0, 0.0,
                                         float(p[0]), float(p[1]), round(sog, 1), round(cog, 1), math.nan, 0.0))
        new.ingest(reports)
        old.ingest(reports)
        for trk in trk_new:  # the radar tracks move, and a few vanish or appear
            trk.kf.x = trk.kf.x + np.array([trk.kf.x[2], trk.kf.x[3], 0.0, 0.0]) * 2.0 + rng.normal(0.0, 2.0, 4)
            trk.kf.P = trk.kf.P + np.eye(4) * 0.5
        trk_new = [trk for trk in trk_new if rng.random() > 0.01]
        if rng.random() < 0.2 or step == 0:
            for m in rng.choice(n_ships, int(rng.integers(1, n_ships + 1)), replace=False).tolist():
                x = np.concatenate([pos[m] + vel[m] * t, vel[m]]) + rng.normal(0.0, 1.0, 4) * [40.0, 40.0, 0.4, 0.4]
                if rng.random() < 0.1:  # a clutter track far from every ship
                    x[:2] += 5e4
                trk_new.append(Track(next_id, KalmanCV(x, _spd(rng, 4, 4.0)), t, hits=int(rng.integers(2, 30)),
                                     confirmed=bool(rng.random() < 0.9)))
                next_id += 1
        trk_old = copy.deepcopy(trk_new)
        view = _view(rng) if seed % 2 else None
        out_new = new.fuse(_Tracker(trk_new), t, view)
        out_old = old.fuse(_Tracker(trk_old), t)
        assert _fused_rows(out_new) == _fused_rows(out_old)
        assert all(_same(a.kf.x, b.kf.x) and _same(a.kf.P, b.kf.P) for a, b in zip(trk_new, trk_old, strict=True))
        X, P = new.states
        assert new.scene is None if view is None else _same(new.scene, _scene_former(X, P, view))
        assert _same(X, np.array([f.x for f in out_old], float).reshape(-1, 4))
        assert _same(P, np.array([f.P for f in out_old], float).reshape(-1, 4, 4))
        reps_new = new.reports(_Reporter(), {})
        reps_old = old.reports(_Reporter(), {})
        assert [(r.track_id, r.position_m.tobytes(), r.velocity_mps.tobytes(), r.covariance.tobytes())
                for r in reps_new] == [(r.track_id, r.position_m.tobytes(), r.velocity_mps.tobytes(),
                                        r.covariance.tobytes()) for r in reps_old]
        assert {m: (a.track_id, a.radar_id, a.used) for m, a in new.targets.items()} == \
            {m: (a.track_id, a.radar_id, a.used) for m, a in old.targets.items()}


class _Reporter:
    @staticmethod
    def reports(tentative_only: bool = True) -> tuple:
        return ()


@needs_modelled_blas
def test_fuse_with_a_non_finite_candidate_takes_the_numpy_form() -> None:
    """A radar track with a NaN in its covariance next to an AIS target: the kernel hands the association to the
    NumPy form (numba's solve rejects NaN, NumPy's returns it), so the result is the former one."""
    rng = np.random.default_rng(66)
    new, old = AisFusion(), _FormerFusion()
    reports = [AisReport(9.0, 10.0, 300 + m, "class_a", 1, 0, 0.0, 0.0, 500.0 * m, 100.0, 10.0, 45.0, math.nan, 0.0)
               for m in range(3)]
    new.ingest(reports)
    old.ingest(reports)
    tracks = []
    for m in range(3):
        P = _spd(rng, 4, 3.0)
        if m == 1:
            P[2, 3] = P[3, 2] = math.nan
        x = np.array([500.0 * m + 3.0, 103.0, 3.6, 3.6])
        tracks.append(Track(m + 1, KalmanCV(x, P), 10.0, hits=9, confirmed=True))
    tracks_old = copy.deepcopy(tracks)
    view = _view(rng)
    out_new = new.fuse(_Tracker(tracks), 10.0, view)
    out_old = old.fuse(_Tracker(tracks_old), 10.0)
    assert _fused_rows(out_new) == _fused_rows(out_old)
    assert {f.source for f in out_new} >= {"radar+ais"}
    assert _same(new.scene, _scene_former(*new.states, view))


def _view(rng: np.random.Generator) -> np.ndarray:
    """A random own-ship view of ``situation_kernels.scene`` (awareness.view's layout)."""
    from pytest_mass_baseline.awareness import view

    return view((float(rng.uniform(-1e3, 1e3)), float(rng.uniform(-1e3, 1e3))),
                (float(rng.normal(0, 5)), float(rng.normal(0, 5))), float(rng.uniform(-4, 4)),
                float(rng.choice([math.inf, 300.0])), (float(rng.normal(0, 5)), float(rng.normal(0, 5))))


def _scene_former(X: np.ndarray, P: np.ndarray, view: np.ndarray) -> np.ndarray:  # noqa: N803
    """The scene as the scan glue of session 7 had it: ``track_polar`` and ``cpa_picture``, separate calls."""
    from pytest_mass_baseline.scan_kernels import track_polar
    from pytest_mass_baseline.situation_kernels import cpa_picture

    v = view.tolist()
    sig, rng_m, brg = track_polar(X, P, v[0], v[1])
    geo, cls, sigma = cpa_picture(np.ascontiguousarray(X), np.ascontiguousarray(P), *v)
    return np.vstack((sig, rng_m, brg, geo.T, cls.astype(float), sigma))


# ------------------------------------------------------------------------------------------- awareness, visibility
@needs_modelled_blas
@pytest.mark.parametrize("n", [1, 3, 30, 100])
def test_cpa_picture_equals_the_former_geometry_and_stacked_variance(n: int) -> None:
    """``cpa_picture`` = the former ``Awareness._geometry``: ``cpa_geometry``, then ``g' P g`` as NumPy's stacked
    ``matmul`` (gemv, then dot) and ``cpa_sigma``, bit for bit; also with tracks at the own velocity."""
    from pytest_mass_baseline.awareness import _HEAD_ON_RAD, _OVERTAKING_RAD
    from pytest_mass_baseline.scan_kernels import cpa_geometry, cpa_sigma
    from pytest_mass_baseline.situation_kernels import cpa_picture

    rng = np.random.default_rng(67 + n)
    for _round in range(30):
        X = rng.normal(0.0, 1.0, (n, 4)) * np.array([6000.0, 6000.0, 5.0, 5.0])
        P = np.array([_spd(rng, 4, float(rng.lognormal(1.0, 1.5))) for _ in range(n)]).reshape(n, 4, 4)
        args = (float(rng.uniform(-1e3, 1e3)), float(rng.uniform(-1e3, 1e3)), float(rng.normal(0, 5)),
                float(rng.normal(0, 5)), float(rng.normal(0, 5)), float(rng.normal(0, 5)),
                float(rng.uniform(-4, 4)), float(rng.choice([math.inf, 300.0])), _HEAD_ON_RAD, _OVERTAKING_RAD)
        X[0, 2:] = args[2:4]  # zero relative speed: the low-speed sigma
        out, cls, g = cpa_geometry(X, *args)
        var_m = np.matmul(np.matmul(g[:, None, :], P), g[:, :, None])[:, 0, 0]
        sig = cpa_sigma(var_m, out[:, 8].copy(), P)
        out2, cls2, sig2 = cpa_picture(X, P, *args)
        assert _same(out, out2) and _same(cls, cls2) and _same(sig, sig2)


def _sighted_former(rows, sightings, cfg) -> set[int]:
    """``VisibilityEstimator._sighted`` of session 5: the array screen with a margin, then the exact pair test."""
    from pytest_mass.interfaces import wrap_angle

    if not rows or not sightings:
        return set()
    gate = math.radians(cfg.bearing_gate_deg)
    lo, hi = 1.0 / cfg.range_ratio, cfg.range_ratio
    sb = np.array([s.bearing_rad for s in sightings], float)
    sr = np.array([s.range_m for s in sightings], float)
    rng = np.array([max(r[1], 1.0) for r in rows], float)
    brg = np.array([r[2] for r in rows], float)
    q = sr[None, :] / rng[:, None]
    near = (np.abs(wrap_angle(sb[None, :] - brg[:, None])) < 1.001 * gate) & (q >= 0.999 * lo) & (q <= 1.001 * hi)
    out = set()
    for k, m in zip(*(a.tolist() for a in np.nonzero(near)), strict=True):
        _, r, b = rows[k]
        s = sightings[m]
        if abs(wrap_angle(s.bearing_rad - b)) < gate and lo <= s.range_m / max(r, 1.0) <= hi:
            out.add(k)
    return out


def test_sighted_equals_the_former_screen_and_pair_test_at_the_gates() -> None:
    from pytest_mass_baseline.visibility import VisibilityConfig, VisibilityEstimator

    from pytest_mass.interfaces import Sighting

    rng = np.random.default_rng(68)
    cfg = VisibilityConfig()
    gate = math.radians(cfg.bearing_gate_deg)
    n_hit = 0
    for _round in range(200):
        n_t, n_s = int(rng.integers(1, 40)), int(rng.integers(1, 12))
        rows = [(k + 1, float(rng.choice([rng.uniform(0.0, 9000.0), rng.uniform(0.0, 2.0)])),
                 float(rng.uniform(-math.pi, math.pi))) for k in range(n_t)]
        sightings = []
        for _ in range(n_s):
            _, r, b = rows[int(rng.integers(0, n_t))]
            db = gate * float(rng.choice([0.0, 1.0 - 1e-15, 1.0, 1.0 + 1e-15, rng.uniform(-1.5, 1.5)]))
            f = float(rng.choice([1.0, cfg.range_ratio, 1.0 / cfg.range_ratio, rng.uniform(0.2, 3.0)]))
            sightings.append(Sighting(0.0, float(b + db + rng.choice([0.0, 2 * math.pi])), max(r, 1.0) * f))
        est = VisibilityEstimator(cfg)
        est.ingest(sightings)
        got = est._sighted(rows)
        assert got == _sighted_former(rows, sightings, cfg)
        n_hit += len(got)
    assert n_hit > 100


def test_identity_products_are_skipped_only_where_exact() -> None:
    """``kf_update`` skips the products with ``H = I`` and ``ais_states`` the product ``F P0`` where the result is
    provably the same bits; with exact zeros of either sign, an infinity, or a non-identity H the BLAS calls of the
    NumPy form are made: the results equal ``update_many`` / the former states either way."""
    rng = np.random.default_rng(69)
    for _round in range(60):
        n = int(rng.integers(1, 6))
        x = rng.normal(0.0, 1.0, (n, 4)) * np.array([8000.0, 8000.0, 6.0, 6.0])
        P = np.array([_spd(rng, 4, float(rng.lognormal(1.0, 1.5))) for _ in range(n)]).reshape(n, 4, 4)
        R = np.array([np.diag(rng.uniform(1.0, 100.0, 4)) for _ in range(n)])  # +0.0 off the diagonal (AIS)
        kind = _round % 4
        if kind == 1:
            P[0, 0, 1] = P[0, 1, 0] = 0.0
            x[0, 2] = -0.0
        elif kind == 2:
            P[0, 1, 2] = P[0, 2, 1] = -0.0
        elif kind == 3:
            R[0, 0, 1] = R[0, 1, 0] = -0.0
        z = x + rng.normal(0.0, 20.0, (n, 4))
        xk, Pk = kf_update(x, P, z, R, H_FULL)
        xo, Po = update_many(x, P, z, R, H_FULL)
        assert _same(xk, xo) and _same(Pk, Po)
    H = np.eye(4)
    H[1, 1] = 1.0 + 2.0**-52  # not the identity: every product by BLAS
    xk, Pk = kf_update(x, P, z, R, H)
    xo, Po = update_many(x, P, z, R, H)
    assert _same(xk, xo) and _same(Pk, Po)
    rows = np.array([[100.0, 200.0, 90.0, 3.0, -4.0], [0.0, 0.0, 95.0, 0.0, 0.0]])
    for P0 in (np.diag([100.0, 100.0, 0.09, 0.09]), np.diag([100.0, 0.0, 0.09, 0.09]),
               np.array([[100.0, 1.0, 0, 0], [1.0, 100.0, 0, 0], [0, 0, 0.09, 0], [0, 0, 0, 0.09]])):
        x, P = ais_states(rows, 100.0, P0, 0.05**2, CV_EXPONENTS)
        xo, Po = _states_former(rows, 100.0, P0, 0.05)
        assert _same(x, xo) and _same(P, Po)
