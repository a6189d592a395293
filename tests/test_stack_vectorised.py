"""The baseline stack's vectorised per-scan code equals the one-by-one forms it replaced, bit for bit.

The tracker predicts and updates all tracks of a scan as one stack (stack/kalman.py), the AIS fusion
dead-reckons all AIS targets as one stack and screens its pairs as arrays (stack/ais_fusion.py), and
the visibility estimate screens track/sighting pairs as arrays (stack/visibility.py) (issue 19). The
PIs stay bit-identical only if every track gets the numbers the single-track code gives:
``np.matmul`` of a stack must run the same BLAS routine per matrix as ``np.dot`` of one matrix, and a
screen with a margin must keep every pair the exact test keeps. These tests compare the bits on
random tracks of realistic size (positions of kilometres, covariances of metres to hundreds of
metres) and on pairs placed at the thresholds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pytest_mass_baseline.ais_fusion import AisFusion, AisFusionConfig, AisTarget, states_many
from pytest_mass_baseline.fusion import Track
from pytest_mass_baseline.kalman import KalmanCV, cv_matrices, cv_matrices_many, predict_many, update_many
from pytest_mass_baseline.situation_kernels import suppressed
from pytest_mass_baseline.visibility import VisibilityEstimator

from pytest_mass.interfaces import AisReport, Sighting, wrap_angle

H_POS = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
H_FULL = np.eye(4)


def _spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    a = rng.normal(0.0, scale, (n, n))
    return a @ a.T + np.eye(n) * float(rng.uniform(0.01, 4.0))


def _tracks(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    x = rng.normal(0.0, 1.0, (n, 4)) * np.array([8000.0, 8000.0, 6.0, 6.0])
    P = np.array([_spd(rng, 4, float(rng.lognormal(1.0, 1.5))) for _ in range(n)]).reshape(n, 4, 4)
    return x, P


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("n", [1, 2, 5, 37, 100])
def test_stacked_predict_and_update_equal_one_by_one(n: int) -> None:
    rng = np.random.default_rng(1900 + n)
    for _round in range(20):
        x, P = _tracks(rng, n)
        F, Q = cv_matrices(float(rng.uniform(0.5, 5.0)), 0.05)
        xp, Pp = predict_many(x, P, F, Q)
        kfs = [KalmanCV(x[i].copy(), P[i].copy()) for i in range(n)]
        for k in kfs:
            k.predict(F, Q)
        assert all(_same(k.x, xp[i]) and _same(k.P, Pp[i]) for i, k in enumerate(kfs))
        if rng.random() < 0.5:
            z = xp[:, :2] + rng.normal(0.0, 30.0, (n, 2))
            R = np.array([_spd(rng, 2, 20.0) for _ in range(n)])
            H = H_POS
        else:
            z = xp + rng.normal(0.0, 1.0, (n, 4)) * np.array([30.0, 30.0, 1.0, 1.0])
            R = np.zeros((n, 4, 4))
            R[:, :2, :2] = [_spd(rng, 2, 20.0) for _ in range(n)]
            R[:, 2, 2] = R[:, 3, 3] = rng.uniform(0.1, 4.0, n)
            H = H_FULL
        xu, Pu = update_many(xp, Pp, z, R, H)
        for i, k in enumerate(kfs):
            k.update(z[i], R[i], H)
            assert _same(k.x, xu[i]) and _same(k.P, Pu[i])


def test_stacked_transitions_equal_cv_matrices_and_their_products() -> None:
    rng = np.random.default_rng(19)
    dts = [float(d) for d in rng.uniform(0.01, 120.0, 300)] + [0.1, 2.5, 1.0 / 3.0]
    F, Q = cv_matrices_many(dts, 0.05)
    x, P = _tracks(rng, len(dts))
    xp, Pp = predict_many(x, P, F, Q)
    for i, d in enumerate(dts):
        f, q = cv_matrices(d, 0.05)
        assert _same(f, F[i]) and _same(q, Q[i])
        kf = KalmanCV(x[i].copy(), P[i].copy())
        kf.predict(f, q)
        assert _same(kf.x, xp[i]) and _same(kf.P, Pp[i])


def _report(rng: np.random.Generator, mmsi: int, t_tx_s: float) -> AisReport:
    return AisReport(t_tx_s=t_tx_s, t_rx_s=t_tx_s + 0.5, mmsi=mmsi, ais_class="class_a", msg_type=1, nav_status=0,
                     lat_deg=0.0, lon_deg=0.0, east_m=float(rng.uniform(-9e3, 9e3)), north_m=float(rng.uniform(-9e3, 9e3)),
                     sog_kn=round(float(rng.uniform(0.0, 25.0)), 1), cog_deg=round(float(rng.uniform(0.0, 360.0)), 1),
                     heading_deg=math.nan, rot_deg_min=0.0)


def test_stacked_ais_states_equal_the_target_state() -> None:
    rng = np.random.default_rng(7)
    cfg = AisFusionConfig()
    t_s = 500.0
    targets = [AisTarget(m, _report(rng, m, t_s - (0.0 if m % 7 == 0 else float(rng.uniform(0.0, 120.0)))))
               for m in range(1, 200)]
    xs, Ps = states_many(targets, t_s, cfg)
    for k, a in enumerate(targets):
        x, P = a.state(t_s, cfg)
        assert _same(x, xs[k]) and _same(P, Ps[k])
    assert states_many([], t_s, cfg)[0].shape == (0, 4)


def test_suppression_equals_the_pairwise_test() -> None:
    """The AIS-only suppression (``situation_kernels.suppressed``, CPython's hypot) keeps exactly the targets of
    the plain pair loop, also with pairs at the threshold distance and speed difference."""
    rng = np.random.default_rng(11)
    fusion = AisFusion()
    cfg = fusion.config
    for _round in range(30):
        xs = rng.normal(0.0, 1.0, (40, 4)) * np.array([2000.0, 2000.0, 3.0, 3.0])
        lone = []
        for i in range(25):
            x = xs[rng.integers(0, 40)].copy()
            ang = float(rng.uniform(0.0, 2 * math.pi))
            r = cfg.suppress_m * (1.0 + float(rng.choice([-1e-16, 0.0, 1e-16, -0.01, 0.01])))
            x[:2] += r * np.array([math.sin(ang), math.cos(ang)])
            x[2:] += float(rng.uniform(0.0, 1.2)) * cfg.suppress_v_mps * np.array([math.sin(ang), math.cos(ang)])
            lone.append(Track(i + 1, KalmanCV(x, np.eye(4)), 0.0))
        alone = sorted(rng.choice(40, 30, replace=False).tolist())
        plain = {k for k in alone if any(math.hypot(xs[k][0] - t.x[0], xs[k][1] - t.x[1]) < cfg.suppress_m
                                         and math.hypot(xs[k][2] - t.x[2], xs[k][3] - t.x[3]) < cfg.suppress_v_mps
                                         for t in lone)}
        near = suppressed(xs[alone], np.array([t.x for t in lone]), cfg.suppress_m, cfg.suppress_v_mps)
        assert {alone[i] for i in np.flatnonzero(near).tolist()} == plain


def test_sighting_match_equals_the_pairwise_test() -> None:
    """The visibility estimate's array screen of track/sighting pairs keeps exactly the tracks the plain pair
    loop (bearing within the gate, range within the ratio) keeps, also at the gate and ratio edges."""
    rng = np.random.default_rng(23)
    est = VisibilityEstimator()
    cfg = est.config
    gate = math.radians(cfg.bearing_gate_deg)
    for _round in range(40):
        rows = [(k + 1, float(rng.uniform(0.0, 9000.0)), float(rng.uniform(-math.pi, math.pi))) for k in range(30)]
        sightings = []
        for _ in range(12):
            _, r, b = rows[rng.integers(0, 30)]
            edge = float(rng.choice([-1e-15, 0.0, 1e-15, -0.02, 0.02, 0.5]))
            sightings.append(Sighting(t_s=0.0, bearing_rad=float(wrap_angle(b + gate * (1.0 + edge) * rng.choice([-1, 1]), 0.0)),
                                      range_m=r * float(rng.choice([1.0, cfg.range_ratio, 1.0 / cfg.range_ratio,
                                                                    cfg.range_ratio * (1.0 + edge)]))))
        est.ingest(sightings)
        plain = {k for k, (_, r, b) in enumerate(rows)
                 if any(abs(wrap_angle(s.bearing_rad - b)) < gate
                        and 1.0 / cfg.range_ratio <= s.range_m / max(r, 1.0) <= cfg.range_ratio for s in sightings)}
        assert est._sighted(rows) == plain
        est._sightings.clear()


def test_association_screens_keep_every_pair_inside_the_gate() -> None:
    """The pre-tests of the tracker's association and revival (2-D) and of the AIS fusion (4-D) drop only pairs
    outside the chi-square gate: ``d2 = y' S^-1 y >= |y|^2 / trace(S)``, screened at twice the gate. Pairs are
    drawn near the gate (d2 from 0 to 3 gates) with covariances from well to badly conditioned."""
    from pytest_mass_baseline.fusion import _mahalanobis2, gate_screen

    rng = np.random.default_rng(31)
    gate2, gate4 = 11.83, 18.47
    for _round in range(50):
        a, b = 40, 30
        Pa = np.array([_spd(rng, 2, float(rng.lognormal(2.0, 2.0))) for _ in range(a)])
        Rb = np.array([_spd(rng, 2, float(rng.lognormal(1.0, 1.0))) for _ in range(b)])
        S = Pa[:, None] + Rb[None, :]
        # y with y' S^-1 y = c^2 along a random direction: y = c L u, S = L L', |u| = 1
        u = rng.normal(size=(a, b, 2))
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        y = np.einsum("abij,abj->abi", np.linalg.cholesky(S), u) * np.sqrt(rng.uniform(0.0, 3.0 * gate2, (a, b)))[..., None]
        d2, _ = _mahalanobis2(y, S)
        i, j = gate_screen(y, Pa[:, 0, 0] + Pa[:, 1, 1], Rb[:, 0, 0] + Rb[:, 1, 1], 2.0 * gate2)
        kept = np.zeros((a, b), bool)
        kept[i, j] = True
        assert kept[d2 <= gate2].all() and (~kept).any()
        # the AIS fusion's 4-D form
        Pa4 = np.array([_spd(rng, 4, float(rng.lognormal(2.0, 2.0))) for _ in range(a)])
        Pr4 = np.array([_spd(rng, 4, float(rng.lognormal(1.0, 1.0))) for _ in range(b)])
        S4 = Pa4[:, None] + Pr4[None, :]
        u4 = rng.normal(size=(a, b, 4))
        u4 /= np.linalg.norm(u4, axis=-1, keepdims=True)
        y4 = np.einsum("abij,abj->abi", np.linalg.cholesky(S4), u4) * np.sqrt(rng.uniform(0.0, 3.0 * gate4, (a, b)))[..., None]
        d24 = np.einsum("abj,abj->ab", y4, np.linalg.solve(S4, y4[..., None])[..., 0])
        i4, j4 = gate_screen(y4, np.trace(Pa4, axis1=1, axis2=2), np.trace(Pr4, axis1=1, axis2=2), 2.0 * gate4)
        kept4 = np.zeros((a, b), bool)
        kept4[i4, j4] = True
        assert kept4[d24 <= gate4].all()
