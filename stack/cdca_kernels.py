"""The CDCA's decision in two numba passes (issue 19), bit-identical to the Python/NumPy form it replaced.

:meth:`pytest_mass_baseline.cdca.VelocityObstacleCDCA.decide` ran the range filter, the candidate grid, the VO
distances (``velocity_obstacles._vo_kernel``), the per-candidate terms (``obstacle_terms``), the resolve time,
the risk sum, the COLREG port/side terms, the Rule 19(d) and Rule 13 masks (``_rule_cost``,
``_overtaking_cost``) and the selection (``_select``) as ~40 NumPy calls and Python loops over the obstacles.
Here :func:`prepare` is the range filter and the grid, and :func:`decide_core` all the rest in one pass over
the candidates x obstacles, with NumPy's ``sin``/``cos`` of the courses and the chart's swept-path check
(NumPy) in between. Every operation is the one of the form it replaces, in its order (no fastmath):
CPython's ``math.hypot`` where the Python used it (:func:`pytest_mass_baseline.scan_kernels.py_hypot`), the C
library's ``hypot`` where NumPy's ``np.hypot`` was used, BLAS ``np.dot`` where NumPy's ``@`` was, NumPy's
pairwise summation of the risk row (:func:`pairwise_sum`). Savings that do not change a bit: the first
segment's CPA parameter of each obstacle is computed once (it does not depend on the candidate), and a
(candidate, obstacle) pair whose three squared distances all exceed ``(max(k R, side range, R) + 1 m)^2`` is
not finished: its risk term, VO violations and wrong-side flag are then provably exactly zero (the hypot of a
squared distance beyond that bound exceeds the bound, rounding is ~1e-11 m), so only the zeros are written; that
test runs per obstacle over all candidates in one vectorised pass, and of the pairs left only the hypots and
divisions whose results matter are computed (:func:`_vo_terms`, issue 19, session 7).
The former form is the oracle in ``tests/test_cdca_kernels.py`` (captured decisions of real runs, bit for bit).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from pytest_mass.interfaces import wrap_angle

from .scan_kernels import drop_stale_cache, py_hypot
from .velocity_obstacles import candidate_costs, candidate_grid, resolve_kernel

drop_stale_cache(__file__, wrap_angle.__code__.co_filename,
                 *(str(Path(__file__).with_name(f)) for f in ("scan_kernels.py", "velocity_obstacles.py")))

# columns of the obstacle rows (VelocityObstacleCDCA._rows)
PE, PN, VE, VN, SIGMA, ENC, ACTIVE, FORBID, REF, TCPA_NOW, CQ, MIN_RANGE = range(12)
N_COLS = 12
ENCOUNTER_CODE = {"overtaking": 1.0, "head_on": 2.0, "crossing_give_way": 3.0, "crossing_stand_on": 4.0}
# the per-call scalars of decide_core (VelocityObstacleCDCA.decide)
(Q_HAS_GOAL, Q_GE, Q_GN, Q_GOAL_R, Q_HORIZON, Q_ROUTE_U, Q_M_SPEED, Q_HAS_PC, Q_PC, Q_HAS_PS, Q_PS, Q_OWN_E,
 Q_OWN_N, Q_DELAYED, Q_VNOW_E, Q_VNOW_N, Q_CHI_NOW, Q_U_NOW, Q_HAS_RP, Q_RP_E, Q_RP_N, Q_RESTRICTED,
 Q_HAS_GRID) = range(23)
# the configuration's scalars (VelocityObstacleCDCA._params)
(C_D_VO, C_OVERTAKING_FACTOR, C_K_SIGMA, C_COMFORT, C_SIDE_RANGE, C_DELAY_BASE, C_TWO_RATE, C_T_SPEED, C_LOOK,
 C_RELEASE, C_RESOLVE_MAX, C_RESOLVE_REF, C_W_RESOLVE, C_W_RISK, C_W_PORT, C_W_SIDE, C_W_FORBID, C_MARGIN,
 C_SIDE_RISK, C_OVERTAKE_CLEAR, C_OVERTAKE_MARGIN, C_STATIC_L, C_MILD, C_W_SLOW, C_W_COURSE, C_W_SPEED, C_W_HYST,
 C_W_HYST_SPEED) = range(28)

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def pairwise_sum(a, n):  # pragma: no cover - jit
    """NumPy's sum of the first ``n`` elements of a contiguous float64 row (``add.reduce``: the identity 0 plus
    ``pairwise_sum`` of ``numpy/_core/src/umath/loops_utils.h.src``: eight accumulators in blocks of up to 128,
    longer rows split in two halves (a multiple of 8 first) and the halves' sums added; the recursion is an
    explicit stack here, as numba's disk cache cannot load a recursive function)."""
    if n <= 128:
        return 0.0 + _block_sum(a, 0, n)
    st_i, st_n, st_f = np.empty(128, np.int64), np.empty(128, np.int64), np.empty(128, np.bool_)
    vals = np.empty(128)
    sp, vp = 1, 0
    st_i[0], st_n[0], st_f[0] = 0, n, False
    while sp > 0:
        sp -= 1
        i, k, combine = st_i[sp], st_n[sp], st_f[sp]
        if combine:  # both halves done: left + right
            vp -= 1
            vals[vp - 1] = vals[vp - 1] + vals[vp]
        elif k <= 128:
            vals[vp] = _block_sum(a, i, k)
            vp += 1
        else:
            k2 = k // 2
            k2 -= k2 % 8
            st_i[sp], st_n[sp], st_f[sp] = i, k, True
            st_i[sp + 1], st_n[sp + 1], st_f[sp + 1] = i + k2, k - k2, False  # right, summed second
            st_i[sp + 2], st_n[sp + 2], st_f[sp + 2] = i, k2, False  # left, summed first
            sp += 3
    return 0.0 + vals[0]


@njit(cache=True)
def _block_sum(a, i0, n):  # pragma: no cover - jit
    """NumPy's ``pairwise_sum`` of ``n <= 128`` elements from ``i0``: a plain loop below 8, else 8 accumulators."""
    if n < 8:
        res = 0.0
        for i in range(i0, i0 + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[i0], a[i0 + 1], a[i0 + 2], a[i0 + 3]
    r4, r5, r6, r7 = a[i0 + 4], a[i0 + 5], a[i0 + 6], a[i0 + 7]
    i = 8
    while i < n - (n % 8):
        j = i0 + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i0 + i]
        i += 1
    return res


@njit(cache=True)
def prepare(rows, own_e, own_n, max_range, offs, speed_factors, overtake_factor, route_speed, max_speed,
            route_course):  # pragma: no cover - jit
    """The obstacles in range (CPython's ``math.hypot`` of the offset below ``max_range``, in list order) and the
    candidate grid (``velocity_obstacles.candidate_grid``; with the overtaking speed first while an active
    overtaking is in range): (kept row indices, dchi, speed, course)."""
    n = rows.shape[0]
    keep = np.empty(n, np.int64)
    k = 0
    overtaking = False
    for i in range(n):
        if py_hypot(rows[i, PE] - own_e, rows[i, PN] - own_n) < max_range:
            keep[k] = i
            k += 1
            if rows[i, ACTIVE] != 0.0 and rows[i, ENC] == 1.0:
                overtaking = True
    if overtaking:
        factors = np.empty(speed_factors.shape[0] + 1)
        factors[0] = overtake_factor
        factors[1:] = speed_factors
    else:
        factors = speed_factors
    dchi, speed, course = candidate_grid(offs, factors, route_speed, max_speed, route_course)
    return keep[:k], dchi, speed, course


# the squared magnitudes inside which the shortcuts' comparisons below hold with room to spare (rounding of a
# square or a sum ~1e-16 relative, of the C library's hypot below 1 ulp), and their relative margins
_LO, _HI = 1e-200, 1e200
_TIGHT, _WIDE = 1.0 - 1e-9, 1.0 + 1e-9


@njit(cache=True)
def _far_pass(pe, pn, w0e, w0n, a0, x0e, x0n, vte, vtn, vce, vcn, tau, tmax1, tau_l, t_look, tm2, f2, delayed,
              far):  # pragma: no cover - jit
    """One obstacle against every candidate: whether the pair is far (its three points' squared distances all
    beyond ``f2``), the points computed as :func:`_vo_terms` computes them, without branches (LLVM vectorises it)."""
    for c in range(vce.shape[0]):
        we, wn = vte - vce[c], vtn - vcn[c]
        if delayed:
            t1 = min(a0, tmax1[c])
            x1 = x0e if t1 == a0 else pe + w0e * t1
            y1 = x0n if t1 == a0 else pn + w0n * t1
            p2e, p2n = pe + w0e * tau[c], pn + w0n * tau[c]
            re = (pe + w0e * tau_l[c]) + we * (t_look[c] - tau_l[c])
            rn = (pn + w0n * tau_l[c]) + wn * (t_look[c] - tau_l[c])
        else:
            x1 = y1 = 0.0
            p2e, p2n = pe, pn
            re, rn = pe + we * t_look[c], pn + wn * t_look[c]
        w2 = max(we * we + wn * wn, 1e-12)
        t2 = min(max(-(p2e * we + p2n * wn) / w2, 0.0), tm2[c])
        x2, y2 = p2e + we * t2, p2n + wn * t2
        far[c] = (x2 * x2 + y2 * y2 > f2) & (re * re + rn * rn > f2) & ((not delayed) | (x1 * x1 + y1 * y1 > f2))


@njit(cache=True)
def _vo_terms(p, vt, radius, give_way, v_cand, h, delay, q, par, violation, free, risk_sum,
              wrong_side):  # pragma: no cover - jit
    """``_vo_kernel`` and ``obstacle_terms`` in one pass, the risk row summed as NumPy does; far pairs skipped.

    Obstacle by obstacle (each candidate's maxima still taken in obstacle order), the far pairs first in one
    vectorised pass (:func:`_far_pass`). The rest skip work whose result is known: of the two segments' minimum
    distances only the smaller one's hypot (their squares differ by more than the margin), no hypot of the
    separation after the manoeuvre where its square shows it beyond R (outside the VO: that term is then exactly 0)
    or beyond the minimum distance (it is then not the minimum), no division where a term is exactly 0 (outside R:
    ``max((R - d) / R, 0)``; beyond the comfort range: the risk), the miss distance only for a give-way threat
    near enough to need it. The former form is the oracle in tests/test_cdca_speed.py."""
    C, M = v_cand.shape[0], p.shape[0]
    delayed = q[Q_DELAYED] != 0.0
    comfort, side_range, look = par[C_COMFORT], par[C_SIDE_RANGE], par[C_LOOK]
    vce, vcn = np.empty(C), np.empty(C)
    tau_a, tmax1_a, tau_l_a, t_look_a, tm2_a, tmax2_a = (np.empty(C), np.empty(C), np.empty(C), np.empty(C),
                                                         np.empty(C), np.empty(C))
    for c in range(C):  # per candidate: the times of the manoeuvre
        vce[c], vcn[c] = v_cand[c, 0], v_cand[c, 1]
        hc = h[c]
        tau = min(delay[c], hc) if delayed else 0.0
        t_look = min((delay[c] if delayed else 0.0) + look, hc)
        tau_a[c], t_look_a[c] = tau, t_look
        tau_l_a[c] = min(delay[c], t_look) if delayed else 0.0
        tmax1_a[c] = max(tau, 0.0)
        tmax2_a[c] = hc - tau if delayed else hc
        tm2_a[c] = max(tmax2_a[c], 0.0)
    v_now_a, v_look_a, inside_a = np.full(C, -math.inf), np.full(C, -math.inf), np.zeros(C, np.bool_)
    risk = np.zeros((C, M))  # the risk rows (0 where the pair is far)
    far = np.zeros(C, np.bool_)
    for m in range(M):
        pe, pn, vte, vtn, r = p[m, 0], p[m, 1], vt[m, 0], vt[m, 1], radius[m]
        # the first segment's clipped CPA parameter and its point (the same for every candidate)
        w0e, w0n = vte - q[Q_VNOW_E], vtn - q[Q_VNOW_N]
        w2 = max(w0e * w0e + w0n * w0n, 1e-12)
        a0 = max(-(pe * w0e + pn * w0n) / w2, 0.0)
        x0e, x0n = pe + w0e * a0, pn + w0n * a0
        d0 = math.hypot(x0e, x0n)
        bound = max(max(comfort * r, side_range), r) + 1.0
        skip = comfort > 1.0 and r > 0.0 and r < 1e9
        den, gwb, r2 = (comfort - 1.0) * r, max(comfort * r, side_range), r * r
        fast = r > 0.0 and r < 1e9 and den > 0.0 and den < 1e100 and r2 > _LO
        if skip:
            _far_pass(pe, pn, w0e, w0n, a0, x0e, x0n, vte, vtn, vce, vcn, tau_a, tmax1_a, tau_l_a, t_look_a, tm2_a,
                      bound * bound, delayed, far)
        for c in range(C):
            if skip and far[c]:
                v_now_a[c] = max(v_now_a[c], 0.0)
                v_look_a[c] = max(v_look_a[c], 0.0)
                continue
            we, wn = vte - vce[c], vtn - vcn[c]
            tau, tau_l, t_look, tm2, tmax2 = tau_a[c], tau_l_a[c], t_look_a[c], tm2_a[c], tmax2_a[c]
            x1 = y1 = 0.0
            hoisted = False
            if delayed:
                t1 = min(a0, tmax1_a[c])
                if t1 == a0:  # the hoisted point (a signed zero of t gives the same point's hypot)
                    x1, y1, hoisted = x0e, x0n, True
                else:
                    x1, y1 = pe + w0e * t1, pn + w0n * t1
                p2e, p2n = pe + w0e * tau, pn + w0n * tau
                re = (pe + w0e * tau_l) + we * (t_look - tau_l)
                rn = (pn + w0n * tau_l) + wn * (t_look - tau_l)
            else:
                p2e, p2n = pe, pn
                re, rn = pe + we * t_look, pn + wn * t_look
            w2 = max(we * we + wn * wn, 1e-12)
            t2 = min(max(-(p2e * we + p2n * wn) / w2, 0.0), tm2)
            x2, y2 = p2e + we * t2, p2n + wn * t2
            s2, sr, s1 = x2 * x2 + y2 * y2, re * re + rn * rn, x1 * x1 + y1 * y1
            if delayed:
                sure = tau >= 0.0 and tmax2 >= 0.0 and s1 > _LO and s1 < _HI and s2 > _LO and s2 < _HI
                if sure and s1 < s2 * _TIGHT:  # d1 < d2
                    d = d0 if hoisted else math.hypot(x1, y1)
                elif sure and s2 < s1 * _TIGHT:  # d2 < d1
                    d = math.hypot(x2, y2)
                else:
                    d2 = math.hypot(x2, y2) if tmax2 >= 0.0 else math.inf
                    d1 = (d0 if hoisted else math.hypot(x1, y1)) if tau >= 0.0 else math.inf
                    d = d1 if (d1 <= d2 or d1 != d1) else d2  # np.minimum: NaN propagates
            else:
                d = math.hypot(x2, y2) if tmax2 >= 0.0 else math.inf
            inside_a[c] = inside_a[c] or d < r
            v_now, v_look = v_now_a[c], v_look_a[c]
            if fast and d >= r and d < _HI:  # outside R: max((R - d) / R, 0) is 0
                v_now = max(v_now, 0.0)
                if sr > r2 * _WIDE and sr < _HI:  # d_look = min(d_sep, d + 1e9) >= R: 0
                    v_look = max(v_look, 0.0)
                else:
                    d_look = min(math.hypot(re, rn), d + 1e9)
                    v_look = max(v_look, max((r - d_look) / r, 0.0))
                dr = d - r
                risk[c, m] = 0.0 if dr >= den else min(max(1.0 - dr / den, 0.0), 1.0)  # (d - R) / den >= 1: 0
            else:
                v_now = max(v_now, max((r - d) / r, 0.0))
                dd = d * d
                if fast and d < r and dd > _LO and sr < _HI and sr > dd * _WIDE:  # d_sep > d: d_look = d + 0
                    d_look = d + 0.0
                else:
                    d_look = min(math.hypot(re, rn), d + (1e9 if d >= r else 0.0))
                v_look = max(v_look, max((r - d_look) / r, 0.0))
                risk[c, m] = min(max(1.0 - (d - r) / den, 0.0), 1.0)
            v_now_a[c], v_look_a[c] = v_now, v_look
            if give_way[m] and d < gwb and (p2e * wn - p2n * we) / math.sqrt(w2) <= 0.0:  # miss <= 0
                wrong_side[c] = True
    for c in range(C):
        violation[c] = v_now_a[c] + v_look_a[c]
        free[c] = not inside_a[c]
        risk_sum[c] = pairwise_sum(risk[c], M)


@njit(cache=True)
def _forbidden(rows, keep, course, v_cand, q, par, forbidden):  # pragma: no cover - jit
    """``_rule_cost(...) + _overtaking_cost(...) > 0`` of ``decide``: Rule 19(d) (the restricted-visibility
    closing test only with ``restricted``), Rule 13 (only without); close quarters clear the Rule 19(d) part."""
    C = course.shape[0]
    restricted = q[Q_RESTRICTED] != 0.0
    own_e, own_n = q[Q_OWN_E], q[Q_OWN_N]
    cq = False
    for i in keep:
        if rows[i, ACTIVE] != 0.0 and rows[i, CQ] != 0.0:
            cq = True  # close quarters exist: the action that best avoids collision (Rules 17(b), 2(b))
    for i in keep:
        if cq or not (rows[i, ACTIVE] != 0.0 and rows[i, FORBID] != 0.0):
            continue
        fs, ref, margin = rows[i, FORBID], rows[i, REF], par[C_MARGIN]
        closing_test = not (rows[i, TCPA_NOW] > 0.0)
        if closing_test and not restricted:
            continue
        pe, pn = rows[i, PE] - own_e, rows[i, PN] - own_n
        for c in range(C):
            if forbidden[c] or not fs * ((course[c] - ref - (-math.pi)) % _TWO_PI + (-math.pi)) > -margin:
                continue
            if closing_test:  # _closing: TCPA > 0 and DCPA < side_risk with the candidate's velocity
                we, wn = rows[i, VE] - v_cand[c, 0], rows[i, VN] - v_cand[c, 1]
                w2 = we * we + wn * wn
                w2 = w2 if (w2 >= 1e-12 or w2 != w2) else 1e-12  # np.maximum
                tc = -(pe * we + pn * wn) / w2
                if not (tc > 0.0 and math.hypot(pe + we * tc, pn + wn * tc) < par[C_SIDE_RISK]):
                    continue
            forbidden[c] = True
    if restricted or not par[C_OVERTAKE_CLEAR] > 0.0:
        return
    d = np.empty((C, 2))
    vt, q0 = np.empty(2), np.empty(2)
    for i in keep:  # closes_ahead of each vessel being overtaken
        if not (rows[i, ACTIVE] != 0.0 and rows[i, ENC] == 1.0):
            continue
        lim_b = rows[i, MIN_RANGE] + par[C_OVERTAKE_MARGIN]
        limit = lim_b if lim_b < par[C_OVERTAKE_CLEAR] else par[C_OVERTAKE_CLEAR]  # Python's min
        vt[0], vt[1] = rows[i, VE], rows[i, VN]
        q0[0], q0[1] = own_e - rows[i, PE], own_n - rows[i, PN]
        if py_hypot(vt[0], vt[1]) < 0.3 or py_hypot(q0[0], q0[1]) >= limit or np.dot(q0, vt) <= 0.0:
            continue
        for c in range(C):
            d[c, 0], d[c, 1] = v_cand[c, 0] - vt[0], v_cand[c, 1] - vt[1]
        rate = np.dot(d, q0)
        for c in range(C):
            if rate[c] < 0.0:
                forbidden[c] = True


@njit(cache=True)
def _select(cost, violation, free, static_ok, free_dist, speed, forbidden, route_speed, par):  # pragma: no cover
    """``_select``: the pools in their order, ``np.argmin`` (first minimum; a NaN wins) of the pool's score."""
    C = cost.shape[0]
    m_speed = 0.1 if route_speed < 0.1 else route_speed
    mild = par[C_MILD]
    pool_a = pool_b = pool_c = pool_d = False
    for c in range(C):
        ok = static_ok[c]
        pool_a = pool_a or (free[c] and ok and not forbidden[c])
        pool_b = pool_b or (not forbidden[c] and ok and violation[c] < mild)
        pool_c = pool_c or (free[c] and ok)
        pool_d = pool_d or ok
    s_min = speed[0]
    for c in range(1, C):
        s = speed[c]
        if s < s_min or s != s:
            s_min = s
            if s != s:
                break
    best, best_v = 0, math.inf
    for c in range(C):
        if pool_a:
            inp, v = free[c] and static_ok[c] and not forbidden[c], cost[c]
        elif pool_b:
            inp = not forbidden[c] and static_ok[c] and violation[c] < mild
            v = cost[c] + 100.0 * violation[c] + par[C_W_SLOW] * speed[c] / m_speed
        elif pool_c:
            inp, v = free[c] and static_ok[c], cost[c]
        elif pool_d:
            inp, v = static_ok[c], cost[c] + 100.0 * violation[c] + par[C_W_SLOW] * speed[c] / m_speed
        else:
            inp, v = speed[c] <= s_min + 1e-9, -free_dist[c] + 1e-3 * (cost[c] + 100.0 * violation[c])
        v = v if inp else math.inf
        if v != v:
            return c
        if v < best_v:
            best, best_v = c, v
    return best


@njit(cache=True)
def decide_core(rows, keep, dchi, speed, course, sn, cs, free_dist, static_ok, q, par, ts):  # pragma: no cover
    """From the grid and NumPy's sin/cos of its courses to the chosen candidate: (index, free, static_ok).

    The route and hysteresis cost (``velocity_obstacles.candidate_costs``), the manoeuvre delay, the VO terms
    (:func:`_vo_terms`), the resolve time (``resolve_kernel``) of the active obstacles, the risk, port and side
    costs, the forbidden sides (:func:`_forbidden`) and the selection (:func:`_select`), as ``decide`` did."""
    C, M = course.shape[0], keep.shape[0]
    route_speed = q[Q_ROUTE_U]
    v_cand, h, cost = candidate_costs(dchi, speed, course, sn, cs, q[Q_HAS_GOAL] != 0.0, q[Q_GE], q[Q_GN],
                                      q[Q_GOAL_R], q[Q_HORIZON], route_speed, q[Q_M_SPEED], par[C_W_COURSE],
                                      par[C_W_SPEED], q[Q_HAS_PC] != 0.0, q[Q_PC], par[C_W_HYST],
                                      q[Q_HAS_PS] != 0.0, q[Q_PS], par[C_W_HYST_SPEED])
    violation, free = np.zeros(C), np.ones(C, np.bool_)
    if M:
        p, vt, radius = np.empty((M, 2)), np.empty((M, 2)), np.empty(M)
        give_way, any_gw, any_so, n_act = np.empty(M, np.bool_), False, False, 0
        for j in range(M):
            i = keep[j]
            p[j, 0], p[j, 1] = rows[i, PE] - q[Q_OWN_E], rows[i, PN] - q[Q_OWN_N]
            vt[j, 0], vt[j, 1] = rows[i, VE], rows[i, VN]
            enc, act = rows[i, ENC], rows[i, ACTIVE] != 0.0
            radius[j] = par[C_D_VO] * (par[C_OVERTAKING_FACTOR] if enc == 1.0 else 1.0) + par[C_K_SIGMA] * rows[i, SIGMA]
            give_way[j] = act and (enc == 2.0 or enc == 3.0)
            any_gw = any_gw or give_way[j]
            any_so = any_so or (act and enc == 4.0)
            if act:
                n_act += 1
        delay = np.empty(C)
        if q[Q_DELAYED] != 0.0:  # candidate_delay
            for k in range(C):
                a = par[C_DELAY_BASE] + abs((course[k] - q[Q_CHI_NOW] - (-math.pi)) % _TWO_PI + (-math.pi)) \
                    / par[C_TWO_RATE]
                b = par[C_T_SPEED] * abs(speed[k] - q[Q_U_NOW]) / q[Q_U_NOW]
                delay[k] = a if (a >= b or a != a) else b
        risk, wrong_side = np.empty(C), np.zeros(C, np.bool_)
        _vo_terms(p, vt, radius, give_way, v_cand, h, delay, q, par, violation, free, risk, wrong_side)
        if n_act and q[Q_HAS_RP] != 0.0:
            pa, va, r2 = np.empty((n_act, 2)), np.empty((n_act, 2)), np.empty(n_act)
            k = 0
            for j in range(M):
                if rows[keep[j], ACTIVE] != 0.0:
                    pa[k, 0], pa[k, 1], va[k, 0], va[k, 1] = p[j, 0], p[j, 1], vt[j, 0], vt[j, 1]
                    rr = par[C_RELEASE] * radius[j]
                    r2[k] = rr * rr
                    k += 1
            t_res = resolve_kernel(pa, va, r2, v_cand, q[Q_RP_E], q[Q_RP_N], route_speed, h, ts,
                                   par[C_RESOLVE_MAX] * 1.5)
            for k in range(C):
                cost[k] *= 0.5 + t_res[k] / par[C_RESOLVE_REF]
                cost[k] += par[C_W_RESOLVE] * t_res[k] / par[C_RESOLVE_REF]
        for k in range(C):
            cost[k] += par[C_W_RISK] * risk[k]
            if any_gw or any_so:
                x = -dchi[k]
                cost[k] += par[C_W_PORT] * (x if (x >= 0.0 or x != x) else 0.0)  # np.clip(-dchi, 0, None)
            if any_gw:
                cost[k] += par[C_W_SIDE] * (1.0 if wrong_side[k] else 0.0)
    forbidden = np.zeros(C, np.bool_)
    _forbidden(rows, keep, course, v_cand, q, par, forbidden)
    for k in range(C):
        cost[k] += par[C_W_FORBID] * (1.0 if forbidden[k] else 0.0)
    if q[Q_HAS_GRID] == 0.0:  # no chart: every candidate static-safe over the full static horizon
        free_dist, static_ok = np.full(C, par[C_STATIC_L]), np.ones(C, np.bool_)
    idx = _select(cost, violation, free, static_ok, free_dist, speed, forbidden, route_speed, par)
    return idx, free[idx], static_ok[idx]
