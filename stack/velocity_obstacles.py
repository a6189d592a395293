"""Velocity-obstacle geometry for the CDCA: truncated VOs, swept manoeuvre paths, the resolve-time kernel.

Velocity obstacles after Fiorini & Shiller 1998 (*Motion planning in dynamic environments using
velocity obstacles*, IJRR 17(7)), time-truncated and with the manoeuvre delay of a sluggish ship;
the swept path is a straight-arc-straight (Dubins-like) manoeuvre on the turning circle. The planner
that uses them is :mod:`pytest_mass_baseline.cdca`. The candidate x obstacle distances are one numba pass
(``_vo_kernel``) with the IEEE operations of the NumPy form it replaced, in its order: the results are
bit-identical (``tests/test_stack_vo_kernel.py`` keeps the NumPy form as the oracle). The chart check of the swept
paths is two passes (``swept_chi``, ``swept_free``: the points of ``swept_path`` and the grid lookups of
``OccupancyGrid.is_blocked``, stopping each path at its first blocked sample) around NumPy's ``sin`` and ``cos`` of
the courses along the paths, once each where the NumPy form took each three times (oracle:
``tests/test_cdca_kernels.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pytest_mass.interfaces import wrap_angle

from .scan_kernels import drop_stale_cache

# the kernels below compile the seam's wrap_angle into themselves (see scan_kernels.drop_stale_cache)
drop_stale_cache(__file__, wrap_angle.__code__.co_filename)


@njit(cache=True, inline="always")
def _segment_min(p0e, p0n, we, wn, t_max):  # pragma: no cover - jit
    """min over 0 <= t <= t_max of |p0 + w t| (t_max < 0 gives +inf)."""
    # t* = clip(-p0.w / max(|w|^2, 1e-12), 0, max(t_max, 0))
    w2 = max(we * we + wn * wn, 1e-12)
    t = min(max(-(p0e * we + p0n * wn) / w2, 0.0), max(t_max, 0.0))
    if not t_max >= 0.0:
        return math.inf
    return math.hypot(p0e + we * t, p0n + wn * t)


@njit(cache=True)
def _vo_kernel(p_rel, v_t, v_cand, horizon, v_now, delay, delayed, look_ahead_s):  # pragma: no cover - jit
    """(C, M) ``d_min``, ``m`` and ``d_look`` of :func:`vo_min_distance` (one pass over the pairs)."""
    C, M = v_cand.shape[0], p_rel.shape[0]
    d_min = np.empty((C, M))
    miss = np.empty((C, M))
    d_look = np.empty((C, M))
    for c in range(C):
        h = horizon[c]
        tau = min(delay[c], h) if delayed else 0.0
        # the separation after the manoeuvre: at t_look = min(delay + T_look, T_h), having held v_now for tau
        t_look = min((delay[c] if delayed else 0.0) + look_ahead_s, h)
        tau_l = min(delay[c], t_look) if delayed else 0.0
        for m in range(M):
            pe, pn = p_rel[m, 0], p_rel[m, 1]
            we, wn = v_t[m, 0] - v_cand[c, 0], v_t[m, 1] - v_cand[c, 1]
            if delayed:
                w0e, w0n = v_t[m, 0] - v_now[0], v_t[m, 1] - v_now[1]
                d1 = _segment_min(pe, pn, w0e, w0n, tau)
                p2e, p2n = pe + w0e * tau, pn + w0n * tau
                d2 = _segment_min(p2e, p2n, we, wn, h - tau)
                d = d1 if (d1 <= d2 or d1 != d1) else d2  # np.minimum: NaN propagates
                re = (pe + w0e * tau_l) + we * (t_look - tau_l)
                rn = (pn + w0n * tau_l) + wn * (t_look - tau_l)
            else:
                p2e, p2n = pe, pn
                d = _segment_min(pe, pn, we, wn, h)
                re, rn = pe + we * t_look, pn + wn * t_look
            d_min[c, m] = d
            # m = (p2 x w) / |w|
            miss[c, m] = (p2e * wn - p2n * we) / math.sqrt(max(we * we + wn * wn, 1e-12))
            d_look[c, m] = math.hypot(re, rn)
    return d_min, miss, d_look


@njit(cache=True)
def obstacle_terms(d_min, miss, d_sep, radius, comfort_factor, give_way, side_range_m):  # pragma: no cover - jit
    """Per candidate, from the (C, M) distances of :func:`vo_min_distance` and the radii ``R`` (M,): the VO
    violation now and after the manoeuvre, whether it is outside every VO, the (C, M) risk terms and
    whether it passes a give-way threat on the wrong side (see ``VelocityObstacleCDCA._obstacle_cost``)."""
    C, M = d_min.shape
    violation = np.empty(C)
    free = np.empty(C, np.bool_)
    risk = np.empty((C, M))
    wrong_side = np.zeros(C, np.bool_)
    for c in range(C):
        v_now = -math.inf
        v_look = -math.inf
        inside = False
        for m in range(M):
            r = radius[m]
            d = d_min[c, m]
            inside = inside or d < r
            # violation = max_m max((R - d_min) / R, 0) + max_m max((R - d_look) / R, 0)
            v_now = max(v_now, max((r - d) / r, 0.0))
            # d_look = min(d_sep, d_min + 1e9 [d_min >= R]): outside the VO, the distance within the horizon
            d_look = min(d_sep[c, m], d + (1e9 if d >= r else 0.0))
            v_look = max(v_look, max((r - d_look) / r, 0.0))
            # risk = clip(1 - (d_min - R) / ((k_comfort - 1) R), 0, 1)
            risk[c, m] = min(max(1.0 - (d - r) / ((comfort_factor - 1.0) * r), 0.0), 1.0)
            if give_way[m] and miss[c, m] <= 0.0 and d < max(comfort_factor * r, side_range_m):
                wrong_side[c] = True
        violation[c] = v_now + v_look
        free[c] = not inside
    return violation, free, risk, wrong_side


def vo_min_distance(p_rel: np.ndarray, v_target: np.ndarray, v_cand: np.ndarray, horizon_s: float | np.ndarray,
                    v_now: np.ndarray | None = None, delay_s: np.ndarray | None = None, look_ahead_s: float = 0.0
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum distance within the horizon, the signed miss distance and the distance after the manoeuvre,
    candidates x obstacles.

    ``p_rel`` (M, 2) target positions relative to the own ship, ``v_target`` (M, 2), ``v_cand``
    (C, 2), ``horizon_s`` a scalar or one per candidate (C,). With ``v_now`` and ``delay_s`` (C,) the own
    ship keeps ``v_now`` for the candidate's delay (the time a sluggish ship needs to come round) before it
    takes ``v_cand``; without them this is the plain truncated VO of Fiorini & Shiller 1998. Returns (C, M)
    arrays ``d_min``, ``m = (p x w)/|w|`` with ``w = v_t - v`` (m > 0: the target passes on the own port
    side, i.e. port-to-port, or crosses ahead from starboard to port, the own ship passing astern of it;
    ``p`` the relative position when the candidate is taken), and ``d_look``, the distance at
    ``t_look = min(delay + look_ahead_s, horizon)``.
    """
    C = len(v_cand)
    h = np.ascontiguousarray(np.broadcast_to(np.asarray(horizon_s, float).reshape(-1), (C,)))
    delayed = v_now is not None and delay_s is not None
    now = np.asarray(v_now if delayed else (0.0, 0.0), float)
    delay = np.ascontiguousarray(delay_s if delayed else np.zeros(C), float)
    return _vo_kernel(np.ascontiguousarray(p_rel, float), np.ascontiguousarray(v_target, float),
                      np.ascontiguousarray(v_cand, float), h, now, delay, delayed, float(look_ahead_s))


def in_velocity_obstacle(p_rel: np.ndarray, v_target: np.ndarray, radius_m: np.ndarray, v_cand: np.ndarray,
                         horizon_s: float, v_now: np.ndarray | None = None,
                         delay_s: np.ndarray | None = None) -> np.ndarray:
    """(C,) True where a candidate velocity lies in the truncated VO of any obstacle."""
    if len(p_rel) == 0:
        return np.zeros(len(v_cand), bool)
    d_min, _, _ = vo_min_distance(p_rel, v_target, v_cand, horizon_s, v_now, delay_s)
    return (d_min < np.asarray(radius_m)[None, :]).any(axis=1)


def swept_path(own_m: tuple[float, float], course0_rad: float, courses_rad: np.ndarray, length_m: float,
               step_m: float, turn_radius_m: float, delay_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre line of the manoeuvre to each candidate course, sampled along the arc length.

    The ship holds ``course0_rad`` for ``delay_m``, turns the short way on a circle of radius
    ``turn_radius_m`` until it heads ``courses_rad[c]``, then runs straight (a Dubins-like
    straight-arc-straight path). Returns east, north and course at every sample, (C, S) each.
    """
    s = np.arange(0.0, length_m + step_m / 2.0, step_m)[None, :]
    chi0 = float(course0_rad)
    dchi = wrap_angle(np.asarray(courses_rad, float) - chi0)[:, None]
    sig = np.where(dchi >= 0.0, 1.0, -1.0)
    R = float(turn_radius_m)
    arc = np.abs(dchi) * R
    p0 = np.asarray(own_m, float)
    h0 = np.array((math.sin(chi0), math.cos(chi0)))
    n0 = np.array((math.cos(chi0), -math.sin(chi0)))  # starboard normal
    p1 = p0 + delay_m * h0
    ce = p1[0] + sig * R * n0[0]
    cn = p1[1] + sig * R * n0[1]
    theta = np.clip((s - delay_m) / R, 0.0, np.abs(dchi))
    chi = chi0 + sig * theta
    e = ce - sig * R * np.cos(chi)
    n = cn + sig * R * np.sin(chi)
    # straight part before the turn
    before = s < delay_m
    e = np.where(before, p0[0] + s * h0[0], e)
    n = np.where(before, p0[1] + s * h0[1], n)
    # straight part after the turn
    after = s > delay_m + arc
    rest = s - delay_m - arc
    e = np.where(after, e + rest * np.sin(chi), e)
    n = np.where(after, n + rest * np.cos(chi), n)
    return e, n, np.broadcast_to(chi, e.shape)


@njit(cache=True)
def resolve_kernel(p_rel, v_t, r2_release, v_cand, rp_e, rp_n, speed, horizon, ts, never):  # pragma: no cover - jit
    """Numba kernel of :meth:`VelocityObstacleCDCA._resolve_time`: per candidate, the first grid time
    at which resuming the route is safe (early exit), else ``never``.

    A time is safe when every obstacle's test passes, each computed on its own from the same numbers, so the order
    in which the obstacles are tested does not change the verdict: the obstacle that failed last is tested first
    (it usually fails again at the next time and for the next candidate), which saves most of the tests."""
    C, M, K = v_cand.shape[0], p_rel.shape[0], ts.shape[0]
    out = np.empty(C)
    first = 0  # the obstacle that was unsafe last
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
            for j in range(M):
                m = first if j == 0 else (j - 1 if j <= first else j)  # first, then the others in order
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
                    first = m
                    break
            if ok:
                out[c] = t
                break
    return out


_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def candidate_grid(offs, factors, route_speed, max_speed, route_course):  # pragma: no cover - jit
    """``VelocityObstacleCDCA._candidates`` up to the velocities: dchi (``np.repeat`` of the offsets), speed
    (``np.tile`` of ``np.minimum(route_speed * factors, max_speed)``) and course (``wrap_angle(chi + dchi, 0)``, the
    array form: no fix of a result at 2 pi)."""
    S, n_off = factors.shape[0], offs.shape[0]
    spd = np.empty(S)
    for s in range(S):
        a = route_speed * factors[s]
        spd[s] = a if (a < max_speed or a != a) else max_speed  # np.minimum (NaN propagates)
    dchi = np.empty(n_off * S)
    speed = np.empty(n_off * S)
    course = np.empty(n_off * S)
    for i in range(n_off):
        for s in range(S):
            k = i * S + s
            dchi[k] = offs[i]
            speed[k] = spd[s]
            course[k] = ((route_course + offs[i]) - 0.0) % _TWO_PI + 0.0
    return dchi, speed, course


@njit(cache=True)
def candidate_costs(dchi, speed, course, sn, cs, has_goal, ge, gn, goal_radius, horizon, route_speed, m_speed,
                    w_course, w_speed, has_pc, prev_course, w_hyst, has_ps, prev_speed,
                    w_hyst_speed):  # pragma: no cover - jit
    """Per candidate, from NumPy's sin and cos of its course: the velocity (``_candidates``), the horizon
    (``_goal_horizon``: the arrival time where the course line passes the goal) and the route cost
    (``_route_cost``: deviation and hysteresis; ``m_speed`` = max(route speed, 0.1))."""
    C = dchi.shape[0]
    v = np.empty((C, 2))
    h = np.empty(C)
    cost = np.empty(C)
    for k in range(C):
        u, s, c = speed[k], sn[k], cs[k]
        v[k, 0] = u * s
        v[k, 1] = u * c
        h[k] = horizon
        if has_goal:
            along = ge * s + gn * c
            cross = abs(ge * c - gn * s)
            if along > 0.0 and cross <= goal_radius:
                q = along / (u if (u >= 0.1 or u != u) else 0.1)  # np.maximum(speed, 0.1)
                h[k] = horizon if (horizon < q or horizon != horizon) else q  # np.minimum (NaN propagates)
        d = dchi[k]
        r = (route_speed - u) / m_speed
        j = w_course * (d * d) + w_speed * (r * r)
        if has_pc:
            w = (course[k] - prev_course - (-math.pi)) % _TWO_PI + (-math.pi)  # wrap_angle, the array form
            j = j + w_hyst * (w * w)
        if has_ps:
            p = (u - prev_speed) / m_speed
            j = j + w_hyst_speed * (p * p)
        cost[k] = j
    return v, h, cost


@njit(cache=True)
def candidate_delay(course, speed, chi_now, u_now, base_s, two_rate, t_speed):  # pragma: no cover - jit
    """The manoeuvre delay of each candidate, ``np.maximum(t0 + |wrap(chi - chi_now)| / (2 r), T_u |U - U_now| /
    U_now)`` of ``VelocityObstacleCDCA._obstacle_cost`` (``wrap_angle``'s array form)."""
    out = np.empty(course.shape[0])
    for k in range(course.shape[0]):
        a = base_s + abs((course[k] - chi_now - (-math.pi)) % _TWO_PI + (-math.pi)) / two_rate
        b = t_speed * abs(speed[k] - u_now) / u_now
        out[k] = a if (a >= b or a != a) else b  # np.maximum (NaN propagates)
    return out


@njit(cache=True)
def swept_chi(courses, chi0, s, delay_m, R):  # pragma: no cover - jit
    """The course along each swept path of :func:`swept_path` (U, S): ``chi0 + sig clip((s - delay) / R, 0, |dchi|)``
    with ``dchi = wrap_angle(courses - chi0)`` (the array form) and ``sig`` its sign (+1 at 0)."""
    U, S = courses.shape[0], s.shape[0]
    chi = np.empty((U, S))
    for u in range(U):
        d = (courses[u] - chi0 - (-math.pi)) % _TWO_PI + (-math.pi)
        sig = 1.0 if d >= 0.0 else -1.0
        hi = abs(d)
        for j in range(S):
            x = (s[j] - delay_m) / R
            t = x if (x >= 0.0 or x != x) else 0.0  # np.clip: max with 0, then min with |dchi|
            t = t if (t <= hi or t != t) else hi
            chi[u, j] = chi0 + sig * t
    return chi


@njit(cache=True)
def _blocked(blocked, east0, north0, cell, e, n):  # pragma: no cover - jit
    """``OccupancyGrid.is_blocked`` of one point: outside the grid, or its nearest cell (``np.rint``) blocked."""
    c = np.rint((e - east0) / cell)
    r = np.rint((n - north0) / cell)
    ny, nx = blocked.shape
    if not (r >= 0.0 and r < ny and c >= 0.0 and c < nx):
        return True
    return blocked[int(r), int(c)]


@njit(cache=True)
def swept_free(courses, sn, cs, s, s_row, own_e, own_n, chi0, h0e, h0n, n0e, n0n, delay_m, R, lat, blocked, east0,
               north0, cell, length_m):  # pragma: no cover - jit
    """Free distance of each swept path (``VelocityObstacleCDCA.static_free_distance`` with the turn): the sample
    points of :func:`swept_path` (its operations in its order, with NumPy's ``sin``/``cos`` of ``chi``), the centre
    line and both lines at ``lat``; the first sample where any of the three is blocked stops the row."""
    U, S = sn.shape
    out = np.empty(U)
    p1e, p1n = own_e + delay_m * h0e, own_n + delay_m * h0n
    for u in range(U):
        d = (courses[u] - chi0 - (-math.pi)) % _TWO_PI + (-math.pi)
        sig = 1.0 if d >= 0.0 else -1.0
        arc = abs(d) * R
        ce, cn = p1e + sig * R * n0e, p1n + sig * R * n0n
        out[u] = length_m
        for j in range(S):
            sj = s[j]
            e = ce - sig * R * cs[u, j]
            n = cn + sig * R * sn[u, j]
            if sj < delay_m:
                e, n = own_e + sj * h0e, own_n + sj * h0n
            if sj > delay_m + arc:
                rest = sj - delay_m - arc
                e, n = e + rest * sn[u, j], n + rest * cs[u, j]
            ne, nn = cs[u, j] * lat, -sn[u, j] * lat
            if (_blocked(blocked, east0, north0, cell, e, n) or _blocked(blocked, east0, north0, cell, e + ne, n + nn)
                    or _blocked(blocked, east0, north0, cell, e - ne, n - nn)):
                out[u] = s_row[j]  # np.arange(S) * step
                break
    return out
