"""The CDCA's compiled decision (pytest_mass_baseline.cdca_kernels) against the Python/NumPy form it replaced, bit for bit.

``_Former`` below is ``VelocityObstacleCDCA.decide`` and its ``static_free_distance``, ``_obstacle_cost``,
``_rule_cost``, ``_overtaking_cost``, ``_closing`` and ``_select`` before the kernels (commit 97e832e), kept as the oracle (its
own kernels, ``vo_min_distance``, ``obstacle_terms``, ``candidate_delay``, have their NumPy oracles in
tests/test_stack_vo_kernel.py and tests/test_stack_scan_kernels.py). The compiled form does the same IEEE
operations in the same order, so every decision must be identical (course and speed to the last bit, the flags,
the hysteresis state): on every decision of real closed-loop runs (the decisions the runs took are the new
ones; each call's inputs are also given to the oracle) and on random situations (1-150 obstacles, every
encounter, flag and option, with and without a chart).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pytest_mass_baseline.awareness import closes_ahead
from pytest_mass_baseline.cdca import GIVE_WAY, CDCAConfig, Decision, Obstacle, VelocityObstacleCDCA
from pytest_mass_baseline.cdca_kernels import (
    ACTIVE,
    CQ,
    ENC,
    ENCOUNTER_CODE,
    FORBID,
    MIN_RANGE,
    PE,
    PN,
    REF,
    SIGMA,
    TCPA_NOW,
    VE,
    VN,
    pairwise_sum,
)
from pytest_mass_baseline.velocity_obstacles import (
    candidate_delay,
    obstacle_terms,
    swept_path,
    vo_min_distance,
)

import pytest_mass
from pytest_mass.interfaces import OccupancyGrid, wrap_angle


class _Former(VelocityObstacleCDCA):
    """The planner's decision before the kernels (the oracle)."""

    def static_free_distance(self, own_m: tuple[float, float], courses_rad: np.ndarray,
                             course_now_rad: float | None = None, speed_mps: float = 0.0) -> np.ndarray:
        cfg = self.config
        L = cfg.static_horizon_m
        courses_rad = np.asarray(courses_rad, float)
        if self.grid is None:
            return np.full(len(courses_rad), L)
        step = self.grid.cell_m / 2.0
        uniq, inv = np.unique(np.round(courses_rad, 9), return_inverse=True)
        if course_now_rad is None:
            s = np.arange(0.0, L + step / 2.0, step)[None, :]
            e = own_m[0] + np.sin(uniq)[:, None] * s
            n = own_m[1] + np.cos(uniq)[:, None] * s
            chi = np.broadcast_to(uniq[:, None], e.shape)
            s_row = s[0]
        else:
            R = max(speed_mps / cfg.turn_rate_rps, cfg.turn_radius_min_m)
            e, n, chi = swept_path(own_m, course_now_rad, uniq, L, step, R, cfg.delay_base_s * speed_mps)
            s_row = np.arange(e.shape[1]) * step
        lat = self.lateral_m
        ne, nn = np.cos(chi) * lat, -np.sin(chi) * lat
        blocked = self.grid.is_blocked(e, n) | self.grid.is_blocked(e + ne, n + nn) | self.grid.is_blocked(e - ne, n - nn)
        first = np.where(blocked.any(axis=1), s_row[np.argmax(blocked, axis=1)], L)
        return first[inv]

    def decide(self, own_m: tuple[float, float], route_course_rad: float, route_speed_mps: float,
               obstacles: list[Obstacle], horizon_s: float | None = None,
               own_vel_mps: tuple[float, float] | None = None,
               route_point_m: tuple[float, float] | None = None, route_feasible: bool = False,
               goal_m: tuple[float, float] | None = None, goal_radius_m: float = 200.0,
               max_speed_mps: float = math.inf, restricted: bool = False) -> Decision:
        cfg = self.config
        horizon = cfg.horizon_s if horizon_s is None else min(cfg.horizon_s, horizon_s)
        obs = [o for o in obstacles
               if math.hypot(o.position_m[0] - own_m[0], o.position_m[1] - own_m[1]) < cfg.max_range_m]
        overtaking = any(o.active and o.encounter == "overtaking" for o in obs)
        dchi, speed, course, v_cand, horizon, cost = self._grid(own_m, route_course_rad, route_speed_mps, max_speed_mps,
                                                                overtaking, goal_m, goal_radius_m, horizon)
        if obs:
            violation, free = self._obstacle_cost(cost, obs, own_m, dchi, speed, course, v_cand, horizon,
                                                  own_vel_mps, route_point_m, route_speed_mps)
        else:
            violation = np.zeros(len(course))
            free = np.ones(len(course), bool)
        forbidden = (self._rule_cost(obs, course, own_m, v_cand if restricted else None)
                     + (0.0 if restricted else self._overtaking_cost(obs, own_m, v_cand))) > 0.0
        cost += self.config.w_forbid * forbidden
        route_cand = np.abs(dchi) < 1e-9
        free_dist, static_ok = self._static_check(own_m, course, own_vel_mps, route_cand, route_feasible)
        idx = self._select(cost, violation, free, static_ok, free_dist, speed, route_speed_mps, forbidden)
        self.prev_course_rad = float(course[idx])
        self.prev_speed_mps = float(speed[idx])
        follow = bool(route_feasible and self.grid is not None and route_cand[idx])
        return Decision(float(course[idx]), float(speed[idx]), bool(free[idx]), bool(static_ok[idx]), follow)

    def _obstacle_cost(self, cost: np.ndarray, obs: list[Obstacle], own_m: tuple[float, float],
                       dchi: np.ndarray, speed: np.ndarray, course: np.ndarray, v_cand: np.ndarray,
                       horizon: float | np.ndarray, own_vel_mps: tuple[float, float] | None,
                       route_point_m: tuple[float, float] | None, route_speed_mps: float
                       ) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        # per obstacle: relative position, velocity, VO radius before inflation, sigma (one pass over the list)
        rows = np.array([(o.position_m[0] - own_m[0], o.position_m[1] - own_m[1], *o.velocity_mps,
                          cfg.d_vo_m * (cfg.overtaking_factor if o.encounter == "overtaking" else 1.0), o.sigma_pos_m)
                         for o in obs], float).reshape(-1, 6)
        p_rel, v_t = rows[:, :2], rows[:, 2:4]
        # R = d_vo + k_sigma sigma_pos
        radius = rows[:, 4] + cfg.k_sigma * rows[:, 5]
        if own_vel_mps is not None:
            v_now = np.asarray(own_vel_mps, float)
            chi_now = math.atan2(v_now[0], v_now[1])
            u_now = max(float(np.hypot(*v_now)), 0.5)
            # delay = max(t0 + |dchi| / (2 r_max), T_u |U - U_now| / U_now)
            delay = candidate_delay(course, speed, chi_now, u_now, cfg.delay_base_s, 2.0 * cfg.turn_rate_rps,
                                    cfg.speed_time_constant_s)
        else:
            v_now, delay = None, None
        # when every candidate violates some VO (e.g. a threat already inside R), rank them by
        # the separation they give after the manoeuvre has taken effect (d_look)
        d_min, m, d_sep = vo_min_distance(p_rel, v_t, v_cand, horizon, v_now, delay, cfg.look_ahead_s)
        give_way = np.array([o.active and o.encounter in GIVE_WAY for o in obs])
        violation, free, risk, wrong_side = obstacle_terms(d_min, m, d_sep, radius, cfg.comfort_factor, give_way,
                                                          cfg.side_range_m)
        active = np.array([o.active for o in obs])
        if active.any() and route_point_m is not None:
            t_res = self._resolve_time(p_rel[active], v_t[active], radius[active], v_cand, own_m,
                                       route_point_m, route_speed_mps, horizon)
            cost *= 0.5 + t_res / cfg.resolve_time_ref_s
            cost += cfg.w_resolve * t_res / cfg.resolve_time_ref_s
        # risk: sum over the obstacles of clip(1 - (d_min - R) / ((k_comfort - 1) R), 0, 1)
        cost += cfg.w_risk * risk.sum(axis=1)
        stand_on_port = np.array([o.active and o.encounter == "crossing_stand_on" for o in obs])
        if give_way.any() or stand_on_port.any():
            cost += cfg.w_port * np.clip(-dchi, 0.0, None)
        if give_way.any():
            cost += cfg.w_side * wrong_side
        return violation, free

    def _rule_cost(self, obs: list[Obstacle], course: np.ndarray, own_m: tuple[float, float] | None = None,
                   v_cand: np.ndarray | None = None) -> np.ndarray:
        cfg = self.config
        out = np.zeros(len(course))
        if any(o.active and o.close_quarters for o in obs):
            return out  # close quarters exist: the action that best avoids collision (Rules 17(b), 2(b))
        margin = math.radians(cfg.forbid_margin_deg)
        for o in obs:
            if not (o.active and o.forbid_side):
                continue
            wrong = o.forbid_side * wrap_angle(course - o.ref_course_rad) > -margin
            if o.tcpa_now_s > 0.0:
                out += wrong
            elif own_m is not None and v_cand is not None:
                out += wrong & self._closing(o, own_m, v_cand)
        return out

    def _overtaking_cost(self, obs: list[Obstacle], own_m: tuple[float, float], v_cand: np.ndarray) -> np.ndarray:
        cfg = self.config
        out = np.zeros(len(v_cand))
        for o in obs if cfg.overtake_clear_m > 0.0 else ():
            if o.active and o.encounter == "overtaking":
                limit = min(cfg.overtake_clear_m, o.min_range_m + cfg.overtake_margin_m)
                out += closes_ahead((own_m[0] - o.position_m[0], own_m[1] - o.position_m[1]), o.velocity_mps,
                                    v_cand, limit)
        return out

    def _closing(self, o: Obstacle, own_m: tuple[float, float], v_cand: np.ndarray) -> np.ndarray:
        pe, pn = o.position_m[0] - own_m[0], o.position_m[1] - own_m[1]
        we, wn = o.velocity_mps[0] - v_cand[:, 0], o.velocity_mps[1] - v_cand[:, 1]
        w2 = np.maximum(we * we + wn * wn, 1e-12)
        # TCPA = -p.w/|w|^2, DCPA = |p + w TCPA| with the candidate's velocity
        tc = -(pe * we + pn * wn) / w2
        return (tc > 0.0) & (np.hypot(pe + we * tc, pn + wn * tc) < self.config.side_risk_m)

    def _select(self, cost: np.ndarray, violation: np.ndarray, free: np.ndarray, static_ok: np.ndarray,
                free_dist: np.ndarray, speed: np.ndarray, route_speed_mps: float,
                forbidden: np.ndarray | None = None) -> int:
        cfg = self.config
        slow = cfg.w_slow_unsafe * speed / max(route_speed_mps, 0.1)
        allowed = np.ones(len(cost), bool) if forbidden is None else ~forbidden
        mild = allowed & static_ok & (violation < cfg.mild_violation)
        if (free & static_ok & allowed).any():
            pool = free & static_ok & allowed
            score = cost
        elif mild.any():
            pool = mild
            score = cost + 100.0 * violation + slow
        elif (free & static_ok).any():
            pool = free & static_ok
            score = cost
        elif static_ok.any():
            pool = static_ok
            score = cost + 100.0 * violation + slow
        else:  # boxed in by shoals: where the water stays free longest, at the lowest speed
            pool = speed <= speed.min() + 1e-9
            score = -free_dist + 1e-3 * (cost + 100.0 * violation)
        return int(np.argmin(np.where(pool, score, np.inf)))



def _same(a: Decision, b: Decision) -> bool:
    return (a.course_rad.hex() == b.course_rad.hex() and a.speed_mps.hex() == b.speed_mps.hex()
            and (a.free, a.static_ok, a.follow_route) == (b.free, b.static_ok, b.follow_route)
            and all(type(x) is type(y) for x, y in zip((a.free, a.static_ok, a.follow_route),
                                                        (b.free, b.static_ok, b.follow_route), strict=True)))


def _both(new: VelocityObstacleCDCA, old: _Former, *args, **kwargs) -> tuple[Decision, Decision]:
    old.prev_course_rad, old.prev_speed_mps = new.prev_course_rad, new.prev_speed_mps
    got, want = new.decide(*args, **kwargs), old.decide(*args, **kwargs)
    assert (new.prev_course_rad, new.prev_speed_mps) == (old.prev_course_rad, old.prev_speed_mps)
    return got, want


@pytest.mark.parametrize(("case", "weather"), [
    ("scenarios/imazu/imazu_14.yaml", "moderate"),  # restricted visibility, close quarters, Rule 19(e) speed cap
    ("scenarios/imazu/imazu_22.yaml", "ideal"),  # an overtaking (Rule 13), with give-way crossers
    ("scenarios/ports/houston_meeting.yaml", None),  # a chart: swept paths, the feasible route
])
def test_every_decision_of_a_run_equals_the_former_form(case: str, weather: str | None,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    compiled = VelocityObstacleCDCA.decide
    seen: list[bool] = []

    def decide(self: VelocityObstacleCDCA, *args, **kwargs) -> Decision:
        old = _Former(self.config, self.grid)
        old.lateral_m = self.lateral_m
        old.prev_course_rad, old.prev_speed_mps = self.prev_course_rad, self.prev_speed_mps
        # the scan passes its obstacles as rows (session 8): the former form gets the Obstacle objects they are
        want = _Former.decide(old, *args[:3], _obstacles_of(args[3]), *args[4:], **kwargs)
        got = compiled(self, *args, **kwargs)
        seen.append(_same(got, want) and (self.prev_course_rad, self.prev_speed_mps)
                    == (old.prev_course_rad, old.prev_speed_mps))
        return got

    monkeypatch.setattr(VelocityObstacleCDCA, "decide", decide)
    pytest_mass.run(case, weather=weather)
    assert len(seen) > 100, len(seen)  # the CDCA decided on many scans
    assert all(seen), f"{seen.count(False)} of {len(seen)} decisions differ"


def _obstacles_of(rows: np.ndarray | list[Obstacle]) -> list[Obstacle]:
    """The obstacles (N, N_COLS) rows stand for (``VelocityObstacleCDCA._rows`` backwards; an encounter the rows code
    as 0 is "none", which the planner treats as "overtaken" and "restricted_visibility"; TCPA and range are not
    in the rows: the planner does not read them)."""
    if not isinstance(rows, np.ndarray):
        return rows
    names = {code: name for name, code in ENCOUNTER_CODE.items()}
    return [Obstacle((r[PE], r[PN]), (r[VE], r[VN]), r[SIGMA], names.get(r[ENC], "none"), bool(r[ACTIVE]),
                     math.nan, math.nan, int(r[FORBID]), r[REF], r[TCPA_NOW], bool(r[CQ]), r[MIN_RANGE])
            for r in rows.tolist()]


def _random_obstacles(rng: np.random.Generator, n: int) -> list[Obstacle]:
    encounters = ("none", "head_on", "crossing_give_way", "crossing_stand_on", "overtaking", "overtaken",
                  "restricted_visibility")
    obs = []
    for _ in range(n):
        r, b = rng.uniform(300.0, 14000.0), rng.uniform(-math.pi, math.pi)
        speed, heading = rng.uniform(0.0, 12.0), rng.uniform(-math.pi, math.pi)
        obs.append(Obstacle((r * math.sin(b), r * math.cos(b)), (speed * math.sin(heading), speed * math.cos(heading)),
                            rng.uniform(0.0, 300.0), str(rng.choice(encounters)), bool(rng.random() < 0.6),
                            float(rng.uniform(-100.0, 600.0)), r, int(rng.choice((-1, 0, 1))),
                            float(rng.uniform(-math.pi, math.pi)), float(rng.choice((-50.0, 80.0, math.inf))),
                            bool(rng.random() < 0.1), float(rng.uniform(200.0, 3000.0))))
    return obs


def _grid(rng: np.random.Generator) -> OccupancyGrid:
    blocked = rng.random((120, 120)) < 0.002
    blocked[:, int(rng.integers(70, 110)):] = True  # a coast to the east
    return OccupancyGrid(blocked, -3000.0, -3000.0, 50.0, 10.0)


@pytest.mark.parametrize("seed", range(40))
def test_random_situations_give_the_former_decisions(seed: int) -> None:
    rng = np.random.default_rng(seed)
    grid = _grid(rng) if seed % 4 == 3 else None
    cfg = CDCAConfig(overtake_clear_m=0.0) if seed % 10 == 9 else CDCAConfig()
    new, old = VelocityObstacleCDCA(cfg, grid, half_beam_m=16.0), _Former(cfg, grid, half_beam_m=16.0)
    n_obs = int(rng.choice((0, 1, 3, 8, 9, 30, 129, 150)))
    for k in range(8):
        obs = _random_obstacles(rng, n_obs)
        route = float(rng.uniform(0.0, 2.0 * math.pi))
        own_vel = None if k == 5 else tuple(rng.uniform(-10.0, 10.0, 2))
        kw = dict(horizon_s=None if k % 2 else float(rng.uniform(50.0, 1200.0)), own_vel_mps=own_vel,
                  route_point_m=None if k == 4 else tuple(rng.uniform(-5000.0, 5000.0, 2)),
                  route_feasible=bool(k % 3 == 0), goal_m=None if k == 2 else tuple(rng.uniform(-4000.0, 4000.0, 2)),
                  goal_radius_m=200.0, max_speed_mps=4.5 if k == 6 else math.inf, restricted=bool(k % 4 == 1))
        got, want = _both(new, old, (float(rng.uniform(-500, 500)), float(rng.uniform(-500, 500))), route,
                          float(rng.choice((0.05, 5.0, 10.0))), obs, **kw)
        assert _same(got, want), (seed, k, got, want)
        if k == 7:
            new.reset()


def test_far_pairs_and_boxed_in_and_a_threat_inside_the_radius() -> None:
    """The exits of the compiled pass: obstacles far beyond the comfort and side ranges (skipped pairs), every
    candidate inside a VO, and no static-safe candidate (boxed in by shoals)."""
    blocked = np.ones((80, 80), bool)
    blocked[38:42, 38:42] = False
    grid = OccupancyGrid(blocked, -2000.0, -2000.0, 50.0, 10.0)
    for g in (None, grid):
        new, old = VelocityObstacleCDCA(grid=g), _Former(grid=g)
        far = [Obstacle((11000.0, 3000.0), (-1.0, 0.0), 10.0, "crossing_give_way", True, 300.0, 11400.0, 1, 0.0, 50.0)]
        close = [Obstacle((0.0, 300.0), (0.0, -8.0), 50.0, "head_on", True, 20.0, 300.0, -1, 0.0, 20.0)]
        for obs in (far, close, far + close, far * 9):
            got, want = _both(new, old, (0.0, 0.0), 0.3, 10.0, obs, None, (0.0, 10.0), (500.0, 8000.0))
            assert _same(got, want), (got, want)


@pytest.mark.parametrize("n", [1, 7, 8, 9, 127, 128, 129, 255, 1000, 4099])
def test_pairwise_sum_is_numpys(n: int) -> None:
    rng = np.random.default_rng(n)
    a = rng.uniform(0.0, 1.0, (5, n)) * (rng.random((5, n)) < 0.5)
    assert [pairwise_sum(np.ascontiguousarray(row), n) for row in a] == a.sum(axis=1).tolist()


@pytest.mark.parametrize("seed", range(12))
def test_swept_free_distance_is_the_former_one(seed: int) -> None:
    """The swept-path check (``swept_chi``, NumPy's sin/cos, ``swept_free``) against the former NumPy form, on
    random charts, speeds (turn radius and rudder delay), current courses and half beams."""
    rng = np.random.default_rng(100 + seed)
    blocked = rng.random((150, 150)) < rng.choice((0.0005, 0.003, 0.02))
    blocked[:, int(rng.integers(60, 150)):] = bool(seed % 2)
    grid = OccupancyGrid(blocked, -3700.0, -3700.0, float(rng.choice((10.0, 25.0, 50.0))), 10.0)
    cfg = CDCAConfig(static_horizon_m=float(rng.choice((800.0, 2500.0))))
    half = float(rng.uniform(5.0, 30.0))
    new, old = VelocityObstacleCDCA(cfg, grid, half_beam_m=half), _Former(cfg, grid, half_beam_m=half)
    course = wrap_angle(float(rng.uniform(0.0, 2.0 * math.pi)) + np.repeat(np.radians(np.arange(-150.0, 151.0, 5.0)), 3), 0.0)
    for _ in range(5):
        own = (float(rng.uniform(-400.0, 400.0)), float(rng.uniform(-400.0, 400.0)))
        chi_now, speed = float(rng.uniform(-4.0, 8.0)), float(rng.choice((0.0, 2.0, 5.0, 11.0)))
        got = new.static_free_distance(own, course, chi_now, speed)
        want = old.static_free_distance(own, course, chi_now, speed)
        assert got.tobytes() == want.tobytes()
