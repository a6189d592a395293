"""The CDCA kernels of session 7 (issue 19) against the forms they replaced, bit for bit.

``former_vo_terms`` is ``cdca_kernels._vo_terms`` and ``former_resolve_kernel`` is
``velocity_obstacles.resolve_kernel`` as of commit 9984ea4, kept here as the oracles: the new ``_vo_terms`` runs
obstacle by obstacle with a vectorised far-pair pass and skips hypots and divisions whose results are known, the new
``resolve_kernel`` tests the obstacle that failed last first. Both must give the same bits on the inputs of every
decision of real runs (rebuilt from ``decide_core``'s arguments as ``decide_core`` builds them) and on random ones
(every branch: delayed or not, far and near pairs, negative and tiny horizons, zero and huge radii, NaN).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from pytest_mass_baseline import cdca
from pytest_mass_baseline.cdca_kernels import (
    ACTIVE,
    C_COMFORT,
    C_D_VO,
    C_DELAY_BASE,
    C_K_SIGMA,
    C_LOOK,
    C_OVERTAKING_FACTOR,
    C_RELEASE,
    C_RESOLVE_MAX,
    C_SIDE_RANGE,
    C_T_SPEED,
    C_TWO_RATE,
    C_W_COURSE,
    C_W_HYST,
    C_W_HYST_SPEED,
    C_W_SPEED,
    ENC,
    Q_CHI_NOW,
    Q_DELAYED,
    Q_GE,
    Q_GN,
    Q_GOAL_R,
    Q_HAS_GOAL,
    Q_HAS_PC,
    Q_HAS_PS,
    Q_HORIZON,
    Q_M_SPEED,
    Q_OWN_E,
    Q_OWN_N,
    Q_PC,
    Q_PS,
    Q_ROUTE_U,
    Q_RP_E,
    Q_RP_N,
    Q_U_NOW,
    Q_VNOW_E,
    Q_VNOW_N,
    SIGMA,
    _vo_terms,
    pairwise_sum,
)
from pytest_mass_baseline.velocity_obstacles import candidate_costs, resolve_kernel

import pytest_mass


@njit(cache=False)
def former_vo_terms(p, vt, radius, give_way, v_cand, h, delay, q, par, violation, free, risk_sum,
              wrong_side):  # pragma: no cover - jit
    """``cdca_kernels._vo_terms`` before session 7 (commit 9984ea4)."""
    C, M = v_cand.shape[0], p.shape[0]
    delayed = q[Q_DELAYED] != 0.0
    comfort, side_range, look = par[C_COMFORT], par[C_SIDE_RANGE], par[C_LOOK]
    # per obstacle: the first segment's clipped CPA parameter and its point (the same for every candidate)
    w0e, w0n, a0, x0e, x0n, far2, skip = (np.empty(M), np.empty(M), np.empty(M), np.empty(M), np.empty(M),
                                          np.empty(M), np.empty(M, np.bool_))
    for m in range(M):
        w0e[m], w0n[m] = vt[m, 0] - q[Q_VNOW_E], vt[m, 1] - q[Q_VNOW_N]
        w2 = max(w0e[m] * w0e[m] + w0n[m] * w0n[m], 1e-12)
        a0[m] = max(-(p[m, 0] * w0e[m] + p[m, 1] * w0n[m]) / w2, 0.0)
        x0e[m], x0n[m] = p[m, 0] + w0e[m] * a0[m], p[m, 1] + w0n[m] * a0[m]
        r = radius[m]
        bound = max(max(comfort * r, side_range), r) + 1.0
        far2[m] = bound * bound
        skip[m] = comfort > 1.0 and r > 0.0 and r < 1e9
    row = np.empty(M)
    for c in range(C):
        hc = h[c]
        tau = min(delay[c], hc) if delayed else 0.0
        t_look = min((delay[c] if delayed else 0.0) + look, hc)
        tau_l = min(delay[c], t_look) if delayed else 0.0
        tmax1 = max(tau, 0.0)
        tmax2 = hc - tau if delayed else hc
        tm2 = max(tmax2, 0.0)
        v_now = -math.inf
        v_look = -math.inf
        inside = False
        for m in range(M):
            pe, pn = p[m, 0], p[m, 1]
            we, wn = vt[m, 0] - v_cand[c, 0], vt[m, 1] - v_cand[c, 1]
            x1 = y1 = 0.0
            if delayed:
                t1 = min(a0[m], tmax1)
                if t1 == a0[m]:  # the hoisted point (a signed zero of t gives the same point's hypot)
                    x1, y1 = x0e[m], x0n[m]
                else:
                    x1, y1 = pe + w0e[m] * t1, pn + w0n[m] * t1
                p2e, p2n = pe + w0e[m] * tau, pn + w0n[m] * tau
                re = (pe + w0e[m] * tau_l) + we * (t_look - tau_l)
                rn = (pn + w0n[m] * tau_l) + wn * (t_look - tau_l)
            else:
                p2e, p2n = pe, pn
                re, rn = pe + we * t_look, pn + wn * t_look
            w2 = max(we * we + wn * wn, 1e-12)
            t2 = min(max(-(p2e * we + p2n * wn) / w2, 0.0), tm2)
            x2, y2 = p2e + we * t2, p2n + wn * t2
            if skip[m]:
                f2 = far2[m]
                if (x2 * x2 + y2 * y2 > f2 and re * re + rn * rn > f2
                        and (not delayed or x1 * x1 + y1 * y1 > f2)):
                    v_now = max(v_now, 0.0)
                    v_look = max(v_look, 0.0)
                    row[m] = 0.0
                    continue
            d2 = math.hypot(x2, y2) if tmax2 >= 0.0 else math.inf
            if delayed:
                d1 = math.hypot(x1, y1) if tau >= 0.0 else math.inf
                d = d1 if (d1 <= d2 or d1 != d1) else d2  # np.minimum: NaN propagates
            else:
                d = d2
            miss = (p2e * wn - p2n * we) / math.sqrt(w2)
            d_sep = math.hypot(re, rn)
            r = radius[m]
            inside = inside or d < r
            v_now = max(v_now, max((r - d) / r, 0.0))
            d_look = min(d_sep, d + (1e9 if d >= r else 0.0))
            v_look = max(v_look, max((r - d_look) / r, 0.0))
            row[m] = min(max(1.0 - (d - r) / ((comfort - 1.0) * r), 0.0), 1.0)
            if give_way[m] and miss <= 0.0 and d < max(comfort * r, side_range):
                wrong_side[c] = True
        violation[c] = v_now + v_look
        free[c] = not inside
        risk_sum[c] = pairwise_sum(row, M)


@njit(cache=False)
def former_resolve_kernel(p_rel, v_t, r2_release, v_cand, rp_e, rp_n, speed, horizon, ts, never):
    """``velocity_obstacles.resolve_kernel`` before session 7 (commit 9984ea4): the obstacles tested in order."""
    C, M, K = v_cand.shape[0], p_rel.shape[0], ts.shape[0]
    out = np.empty(C)
    for c in range(C):
        vce, vcn = v_cand[c, 0], v_cand[c, 1]
        out[c] = never
        for k in range(K):
            t = ts[k]
            re = rp_e - vce * t  # own -> route point after holding the candidate for t
            rn = rp_n - vcn * t
            dist = math.sqrt(re * re + rn * rn)
            f = speed / (dist if dist > 1e-6 else 1e-6)
            vre, vrn = re * f, rn * f
            rem = horizon[c] - t
            if rem < 0.0:
                rem = 0.0
            ok = True
            for m in range(M):
                we = v_t[m, 0] - vre
                wn = v_t[m, 1] - vrn
                pe = p_rel[m, 0] + (v_t[m, 0] - vce) * t
                pn = p_rel[m, 1] + (v_t[m, 1] - vcn) * t
                w2 = we * we + wn * wn
                tc = -(pe * we + pn * wn) / (w2 if w2 > 1e-12 else 1e-12)
                if tc <= 0.0:
                    continue
                tcl = tc if tc < rem else rem
                de = pe + we * tcl
                dn = pn + wn * tcl
                if not de * de + dn * dn > r2_release[m]:
                    ok = False
                    break
            if ok:
                out[c] = t
                break
    return out


def _vo_both(args: tuple) -> None:
    """Both forms of the VO terms on ``args`` (p, vt, radius, give_way, v_cand, h, delay, q, par): the same bits."""
    C = len(args[4])
    outs = []
    for f in (_vo_terms, former_vo_terms):
        out = (np.zeros(C), np.ones(C, bool), np.empty(C), np.zeros(C, bool))
        f(*args, *out)
        outs.append(out)
    for got, want in zip(*outs, strict=True):
        assert got.tobytes() == want.tobytes()


def _res_both(args: tuple) -> None:
    assert resolve_kernel(*args).tobytes() == former_resolve_kernel(*args).tobytes()


def _kernel_inputs(a: tuple) -> tuple[tuple, tuple]:
    """From ``decide_core``'s arguments to those of ``_vo_terms`` and ``resolve_kernel``, as ``decide_core`` builds
    them (the same operations)."""
    rows, keep, dchi, speed, course, sn, cs, _, _, q, par, ts = a
    C = len(course)
    v_cand, h, _ = candidate_costs(dchi, speed, course, sn, cs, q[Q_HAS_GOAL] != 0.0, q[Q_GE], q[Q_GN], q[Q_GOAL_R],
                                   q[Q_HORIZON], q[Q_ROUTE_U], q[Q_M_SPEED], par[C_W_COURSE], par[C_W_SPEED],
                                   q[Q_HAS_PC] != 0.0, q[Q_PC], par[C_W_HYST], q[Q_HAS_PS] != 0.0, q[Q_PS],
                                   par[C_W_HYST_SPEED])
    kept = rows[keep]
    p = np.ascontiguousarray(np.column_stack((kept[:, 0] - q[Q_OWN_E], kept[:, 1] - q[Q_OWN_N])))
    vt = np.ascontiguousarray(kept[:, 2:4])
    enc, act = kept[:, ENC], kept[:, ACTIVE] != 0.0
    radius = np.array([par[C_D_VO] * (par[C_OVERTAKING_FACTOR] if e == 1.0 else 1.0) + par[C_K_SIGMA] * s
                       for e, s in zip(enc.tolist(), kept[:, SIGMA].tolist(), strict=True)])
    give_way = act & ((enc == 2.0) | (enc == 3.0))
    delay = np.empty(C)
    for k in range(C):
        x = par[C_DELAY_BASE] + abs((course[k] - q[Q_CHI_NOW] - (-math.pi)) % (2.0 * math.pi) + (-math.pi)) \
            / par[C_TWO_RATE]
        y = par[C_T_SPEED] * abs(speed[k] - q[Q_U_NOW]) / q[Q_U_NOW]
        delay[k] = x if (x >= y or x != x) else y
    r2 = np.array([(par[C_RELEASE] * r) ** 2 for r in radius[act].tolist()])
    res = (np.ascontiguousarray(p[act]), np.ascontiguousarray(vt[act]), r2, v_cand, q[Q_RP_E], q[Q_RP_N],
           q[Q_ROUTE_U], h, ts, par[C_RESOLVE_MAX] * 1.5)
    return (p, vt, radius, give_way, v_cand, h, delay, q, par), res


@pytest.mark.parametrize(("case", "weather"), [
    ("scenarios/imazu/imazu_14.yaml", "moderate"),  # restricted visibility, close quarters, three targets
    ("benchmarks/open_sea/open_sea_030.yaml", None),  # 30 targets: far and near pairs, up to 8 active
])
def test_the_kernels_of_every_decision_of_a_run_equal_the_former_ones(case: str, weather: str | None,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[tuple] = []
    core = cdca.decide_core

    def decide_core(*a):
        seen.append(tuple(x.copy() if isinstance(x, np.ndarray) else x for x in a))
        return core(*a)

    monkeypatch.setattr(cdca, "decide_core", decide_core)
    pytest_mass.run(case, weather=weather)
    assert len(seen) > 100, len(seen)
    for a in seen:
        vo, res = _kernel_inputs(a)
        _vo_both(vo)
        _res_both(res)


def _random_vo(rng: np.random.Generator, M: int, C: int, delayed: bool) -> tuple:
    r, b = rng.uniform(50.0, 14000.0, M), rng.uniform(-math.pi, math.pi, M)
    p = np.column_stack((r * np.sin(b), r * np.cos(b)))
    vt = rng.uniform(-12.0, 12.0, (M, 2))
    radius = rng.uniform(200.0, 1500.0, M)
    radius[rng.random(M) < 0.05] = 1e-3  # (a zero radius divides by zero in both forms)
    radius[rng.random(M) < 0.03] = 1e12
    give_way = rng.random(M) < 0.5
    course, speed = rng.uniform(0.0, 2.0 * math.pi, C), rng.choice((0.0, 2.5, 5.0, 10.0, 11.5), C)
    v_cand = np.column_stack((speed * np.sin(course), speed * np.cos(course)))
    h = rng.uniform(-50.0, 1200.0, C)
    h[rng.random(C) < 0.1] = 900.0
    delay = rng.uniform(0.0, 600.0, C)
    q = np.zeros(23)
    q[Q_DELAYED] = delayed
    q[Q_VNOW_E], q[Q_VNOW_N] = rng.uniform(-10.0, 10.0, 2)
    par = np.zeros(28)
    par[C_COMFORT] = rng.choice((1.0 + 1e-12, 1.4, 2.0))  # (1 divides by zero in both forms)
    par[C_SIDE_RANGE] = rng.choice((0.0, 2500.0))
    par[C_LOOK] = rng.choice((0.0, 120.0))
    return p, vt, radius, give_way, v_cand, h, delay, q, par


@pytest.mark.parametrize("seed", range(60))
def test_random_vo_terms_equal_the_former_ones(seed: int) -> None:
    rng = np.random.default_rng(7000 + seed)
    M, C = int(rng.choice((0, 1, 3, 9, 40, 130))), int(rng.choice((1, 183, 244)))
    args = _random_vo(rng, M, C, bool(seed % 3))
    if seed % 7 == 6 and M:  # NaN positions and velocities
        args[0][0, 0] = math.nan
        args[1][-1, 1] = math.nan
    _vo_both(args)
    p, vt = args[0], args[1]
    if M:  # a threat dead ahead inside its radius, one on the own track line, both segments equal
        p[0] = (0.0, 300.0)
        vt[-1] = (0.0, 0.0)
        _vo_both(args)


@pytest.mark.parametrize("seed", range(40))
def test_random_resolve_times_equal_the_former_ones(seed: int) -> None:
    rng = np.random.default_rng(9000 + seed)
    M, C = int(rng.choice((0, 1, 2, 5, 12))), int(rng.choice((1, 183, 244)))
    p, vt, radius, _, v_cand, h, _, _, _ = _random_vo(rng, M, C, True)
    r2 = (1.25 * radius) ** 2
    ts = np.arange(0.0, 800.0 + 1e-9, 20.0)
    rp = rng.uniform(-8000.0, 8000.0, 2)
    _res_both((p, vt, r2, v_cand, float(rp[0]), float(rp[1]), float(rng.choice((0.05, 5.0, 10.0))), h, ts, 1200.0))


def test_pairwise_sum_of_a_matrix_row_is_numpys() -> None:
    rng = np.random.default_rng(1)
    a = rng.uniform(0.0, 1.0, (7, 131)) * (rng.random((7, 131)) < 0.4)
    assert [pairwise_sum(a[k], 131) for k in range(7)] == a.sum(axis=1).tolist()
