"""Collision detection and collision avoidance (CDCA): COLREG-aware velocity obstacles.

Velocity obstacles (Fiorini & Shiller 1998, *Motion planning in dynamic environments using
velocity obstacles*, IJRR 17(7)) evaluated by sampling, as in Kuwata et al. 2014 (*Safe maritime
autonomous navigation with COLREGS, using velocity obstacles*, IEEE JOE 39(1)): a candidate own
velocity ``v`` lies in the (time-truncated) VO of a target with position ``p`` and velocity ``v_t``
when the relative motion brings the target within the combined radius ``R`` before the horizon:
``min_{0<=t<=T} |p + (v_t - v) t| < R``. ``R`` is the safe distance inflated by ``k`` times the
track's position standard deviation (the uncertainty-aware VO).

Candidate (course, speed) pairs around the route course are scored with

    J = (w_course dchi^2 + w_speed ((u_d - u)/u_d)^2 + w_hyst (chi - chi_prev)^2) (0.5 + T_res/T_ref)
        + w_port max(0, -dchi) + w_side [wrong passing side] + w_risk sum (1 - margin/R_comfort)+

(``T_res``: how long the candidate must be held before resuming the route is safe, found by
checking the route velocity on a time grid; it stops the planner from running parallel to a
threat for ever, a classic failure of plain VO cost functions)

where the COLREG terms apply to tracks whose encounter requires action (head-on, Rule 14, and
give-way crossing, Rule 15: starboard alteration, pass the target on the own port side / astern of
it; a stand-on vessel that must act, Rule 17(c): no port turn for a vessel on the port side). Hard
constraints: a candidate whose straight path over the static horizon meets a blocked grid cell
(land or water shallower than the safe depth, with a beam margin) is never chosen while another
exists, and a candidate outside every VO is always chosen over one inside any VO.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pytest_mass.interfaces import OccupancyGrid

GIVE_WAY = ("head_on", "crossing_give_way")
TWO_PI = 2.0 * math.pi


def wrap_pi_array(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % TWO_PI - np.pi


@dataclass(slots=True)
class CDCAConfig:
    d_vo_m: float = 800.0  # VO radius before uncertainty inflation (centre to centre)
    overtaking_factor: float = 0.75  # smaller radius when overtaking (low relative speed, Rule 13)
    turn_rate_rps: float = math.radians(0.4)  # own turn rate assumed for the manoeuvre delay
    delay_base_s: float = 10.0  # rudder and yaw build-up before any turn
    speed_time_constant_s: float = 200.0  # speed changes take effect after this x |du|/u
    look_ahead_s: float = 120.0  # separation after the manoeuvre, used when no candidate is free
    k_sigma: float = 2.0  # inflation: R = d_vo + k * position sigma of the track
    comfort_factor: float = 1.4  # soft margin up to comfort_factor * R
    horizon_s: float = 900.0
    course_offsets_deg: tuple[float, ...] = tuple(float(x) for x in range(-90, 91, 5))
    speed_factors: tuple[float, ...] = (1.0, 0.75, 0.5)
    static_horizon_m: float = 2500.0
    static_lateral_m: float = 40.0  # half beam plus a margin, checked either side of the path
    resolve_time_ref_s: float = 300.0  # deviation cost x (0.5 + time to resolve the encounter / this)
    resolve_step_s: float = 20.0
    resolve_max_s: float = 800.0
    release_factor: float = 1.25  # resuming the route is safe when its DCPA exceeds this x R
    w_resolve: float = 0.5
    w_course: float = 1.0
    w_speed: float = 6.0
    w_hyst: float = 4.0
    w_port: float = 3.0
    w_side: float = 2.0
    w_risk: float = 1.0
    standon_action_tcpa_s: float = 240.0  # a stand-on vessel acts when the threat is this close in time
    max_range_m: float = 12000.0


@dataclass(slots=True)
class Obstacle:
    """A confirmed track seen by the CDCA: state, position sigma, encounter and activity."""

    position_m: tuple[float, float]
    velocity_mps: tuple[float, float]
    sigma_pos_m: float
    encounter: str = "none"
    active: bool = False
    tcpa_s: float = math.inf


def _segment_min(p0: np.ndarray, w: np.ndarray, t_max: np.ndarray) -> np.ndarray:
    """min over 0 <= t <= t_max of |p0 + w t| (broadcast; t_max < 0 gives +inf)."""
    w2 = np.maximum((w * w).sum(-1), 1e-12)
    t = np.clip(-(p0 * w).sum(-1) / w2, 0.0, np.maximum(t_max, 0.0))
    d = p0 + w * t[..., None]
    return np.where(t_max >= 0.0, np.hypot(d[..., 0], d[..., 1]), np.inf)


def vo_min_distance(p_rel: np.ndarray, v_target: np.ndarray, v_cand: np.ndarray, horizon_s: float,
                    v_now: np.ndarray | None = None, delay_s: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Minimum distance within the horizon and the signed miss distance, candidates x obstacles.

    ``p_rel`` (M, 2) target positions relative to the own ship, ``v_target`` (M, 2), ``v_cand``
    (C, 2). With ``v_now`` and ``delay_s`` (C,) the own ship keeps ``v_now`` for the candidate's
    delay (the time a sluggish ship needs to come round) before it takes ``v_cand``; without them
    this is the plain truncated VO of Fiorini & Shiller 1998. Returns (C, M) arrays ``d_min`` and
    ``m = (p x w)/|w|`` with ``w = v_t - v`` (m > 0: the target passes on the own port side, i.e.
    port-to-port, or crosses ahead from starboard to port, the own ship passing astern of it).
    """
    C = len(v_cand)
    w = v_target[None, :, :] - v_cand[:, None, :]  # (C, M, 2)
    if v_now is None or delay_s is None:
        p2 = np.broadcast_to(p_rel[None, :, :], w.shape)
        d_min = _segment_min(p2, w, np.full((C, 1), float(horizon_s)))
    else:
        tau = np.minimum(np.asarray(delay_s, float), horizon_s)[:, None]  # (C, 1)
        w0 = (v_target - np.asarray(v_now, float)[None, :])[None, :, :]  # (1, M, 2)
        d1 = _segment_min(np.broadcast_to(p_rel[None], w.shape), np.broadcast_to(w0, w.shape), tau)
        p2 = p_rel[None, :, :] + w0 * tau[..., None]
        d2 = _segment_min(p2, w, horizon_s - tau)
        d_min = np.minimum(d1, d2)
    w2s = np.maximum((w * w).sum(-1), 1e-12)
    m = (p2[..., 0] * w[..., 1] - p2[..., 1] * w[..., 0]) / np.sqrt(w2s)
    return d_min, m


def in_velocity_obstacle(p_rel: np.ndarray, v_target: np.ndarray, radius_m: np.ndarray, v_cand: np.ndarray,
                         horizon_s: float, v_now: np.ndarray | None = None,
                         delay_s: np.ndarray | None = None) -> np.ndarray:
    """(C,) True where a candidate velocity lies in the truncated VO of any obstacle."""
    if len(p_rel) == 0:
        return np.zeros(len(v_cand), bool)
    d_min, _ = vo_min_distance(p_rel, v_target, v_cand, horizon_s, v_now, delay_s)
    return (d_min < np.asarray(radius_m)[None, :]).any(axis=1)


@dataclass(slots=True)
class Decision:
    course_rad: float
    speed_mps: float
    free: bool  # outside every VO
    static_ok: bool


class VelocityObstacleCDCA:
    """Sampling-based COLREG velocity-obstacle planner with static-obstacle checks."""

    def __init__(self, config: CDCAConfig | None = None, grid: OccupancyGrid | None = None) -> None:
        self.config = config or CDCAConfig()
        self.grid = grid
        self.prev_course_rad: float | None = None

    def reset(self) -> None:
        self.prev_course_rad = None

    def static_free_distance(self, own_m: tuple[float, float], courses_rad: np.ndarray) -> np.ndarray:
        """Free distance (m) along each course before the swept path meets a blocked cell."""
        cfg = self.config
        L = cfg.static_horizon_m
        if self.grid is None:
            return np.full(len(courses_rad), L)
        step = max(self.grid.cell_m / 2.0, 10.0)
        s = np.arange(0.0, L + step, step)
        ce, cn = np.sin(courses_rad)[:, None], np.cos(courses_rad)[:, None]
        free_dist = np.full(len(courses_rad), L)
        for lat in (0.0, -cfg.static_lateral_m, cfg.static_lateral_m):
            e = own_m[0] + ce * s[None, :] + cn * lat
            n = own_m[1] + cn * s[None, :] - ce * lat
            blocked = self.grid.is_blocked(e, n)
            first = np.where(blocked.any(axis=1), s[np.argmax(blocked, axis=1)], L)
            free_dist = np.minimum(free_dist, first)
        return free_dist

    def decide(self, own_m: tuple[float, float], route_course_rad: float, route_speed_mps: float,
               obstacles: list[Obstacle], horizon_s: float | None = None,
               own_vel_mps: tuple[float, float] | None = None,
               route_point_m: tuple[float, float] | None = None) -> Decision:
        """Best (course, speed) for the current situation.

        ``horizon_s`` caps the VO horizon (time to the goal); with the current own velocity
        ``own_vel_mps`` each candidate is delayed by the time the ship needs to come round to it
        (``delay_base + |dchi| / (2 turn_rate)``: half the turn is flown on the old course).
        """
        cfg = self.config
        horizon = cfg.horizon_s if horizon_s is None else min(cfg.horizon_s, horizon_s)
        offs = np.radians(np.asarray(cfg.course_offsets_deg, float))
        spd = route_speed_mps * np.asarray(cfg.speed_factors, float)
        dchi = np.repeat(offs, len(spd))
        speed = np.tile(spd, len(offs))
        course = (route_course_rad + dchi) % TWO_PI
        v_cand = np.column_stack((speed * np.sin(course), speed * np.cos(course)))
        cost = cfg.w_course * dchi**2 + cfg.w_speed * ((route_speed_mps - speed) / max(route_speed_mps, 0.1)) ** 2
        if self.prev_course_rad is not None:
            cost += cfg.w_hyst * wrap_pi_array(course - self.prev_course_rad) ** 2
        obs = [o for o in obstacles
               if math.hypot(o.position_m[0] - own_m[0], o.position_m[1] - own_m[1]) < cfg.max_range_m]
        if obs:
            p_rel = np.array([(o.position_m[0] - own_m[0], o.position_m[1] - own_m[1]) for o in obs])
            v_t = np.array([o.velocity_mps for o in obs])
            base = np.array([cfg.d_vo_m * (cfg.overtaking_factor if o.encounter == "overtaking" else 1.0)
                             for o in obs])
            radius = base + cfg.k_sigma * np.array([o.sigma_pos_m for o in obs])
            if own_vel_mps is not None:
                v_now = np.asarray(own_vel_mps, float)
                chi_now = math.atan2(v_now[0], v_now[1])
                u_now = max(float(np.hypot(*v_now)), 0.5)
                delay = np.maximum(cfg.delay_base_s + np.abs(wrap_pi_array(course - chi_now)) / (2.0 * cfg.turn_rate_rps),
                                   cfg.speed_time_constant_s * np.abs(speed - u_now) / u_now)
            else:
                v_now, delay = None, None
            d_min, m = vo_min_distance(p_rel, v_t, v_cand, horizon, v_now, delay)
            in_vo = d_min < radius[None, :]
            violation = np.clip((radius[None, :] - d_min) / radius[None, :], 0.0, None).max(axis=1)
            # when every candidate violates some VO (e.g. a threat already inside R), rank them by
            # the separation they give after the manoeuvre has taken effect
            t_look = np.minimum((delay if delay is not None else 0.0) + cfg.look_ahead_s, horizon)
            if v_now is not None:
                tau = np.minimum(delay, t_look)[:, None, None]
                rel = p_rel[None] + (v_t[None] - v_now[None, None, :]) * tau \
                    + (v_t[None] - v_cand[:, None, :]) * (t_look[:, None, None] - tau)
            else:
                rel = p_rel[None] + (v_t[None] - v_cand[:, None, :]) * np.asarray(t_look)[..., None, None]
            d_look = np.minimum(np.hypot(rel[..., 0], rel[..., 1]), d_min + 1e9 * (d_min >= radius[None, :]))
            violation = violation + np.clip((radius[None, :] - d_look) / radius[None, :], 0.0, None).max(axis=1)
            active = np.array([o.active for o in obs])
            if active.any() and route_point_m is not None:
                t_res = self._resolve_time(p_rel[active], v_t[active], radius[active], v_cand, own_m,
                                           route_point_m, route_speed_mps, horizon)
                cost *= 0.5 + t_res / cfg.resolve_time_ref_s
                cost += cfg.w_resolve * t_res / cfg.resolve_time_ref_s
            margin = (d_min - radius[None, :]) / ((cfg.comfort_factor - 1.0) * radius[None, :])
            cost += cfg.w_risk * np.clip(1.0 - margin, 0.0, 1.0).sum(axis=1)
            give_way = np.array([o.active and o.encounter in GIVE_WAY for o in obs])
            stand_on_port = np.array([o.active and o.encounter == "crossing_stand_on" for o in obs])
            if give_way.any() or stand_on_port.any():
                cost += cfg.w_port * np.clip(-dchi, 0.0, None)
            if give_way.any():
                cost += cfg.w_side * ((m[:, give_way] <= 0.0) & (d_min[:, give_way] < cfg.comfort_factor
                                                                 * radius[None, give_way])).any(axis=1)
            free = ~in_vo.any(axis=1)
        else:
            violation = np.zeros(len(course))
            free = np.ones(len(course), bool)
        free_dist = self.static_free_distance(own_m, course)
        static_ok = free_dist >= cfg.static_horizon_m - 1e-9
        if (free & static_ok).any():
            pool = free & static_ok
            score = cost
        elif static_ok.any():
            pool = static_ok
            score = cost + 100.0 * violation
        else:  # boxed in by shoals: go where the water is free longest, slowly
            pool = np.ones(len(course), bool)
            score = cost + 100.0 * violation - 1e3 * free_dist / cfg.static_horizon_m
        idx = int(np.argmin(np.where(pool, score, np.inf)))
        self.prev_course_rad = float(course[idx])
        return Decision(float(course[idx]), float(speed[idx]), bool(free[idx]), bool(static_ok[idx]))

    def _resolve_time(self, p_rel: np.ndarray, v_t: np.ndarray, radius: np.ndarray, v_cand: np.ndarray,
                      own_m: tuple[float, float], route_point_m: tuple[float, float], speed_mps: float,
                      horizon_s: float) -> np.ndarray:
        """(C,) earliest time at which, having held the candidate, resuming the route is safe.

        At each time ``t`` of a grid the own ship (at ``own + v t``) would turn towards
        ``route_point_m`` at ``speed_mps``; that is safe when every active threat is then past
        (TCPA <= 0) or its DCPA (within the remaining horizon) exceeds ``release_factor * R``.
        """
        cfg = self.config
        ts = np.arange(0.0, cfg.resolve_max_s + 1e-9, cfg.resolve_step_s)  # (K,)
        own = v_cand[:, None, :] * ts[None, :, None]  # (C, K, 2) relative to the current position
        to_rp = np.asarray(route_point_m, float)[None, None, :] - np.asarray(own_m, float) - own
        dist = np.hypot(to_rp[..., 0], to_rp[..., 1])
        v_r = to_rp * (speed_mps / np.maximum(dist, 1e-6))[..., None]  # (C, K, 2)
        pp = p_rel[None, None, :, :] + (v_t[None, None, :, :] - v_cand[:, None, None, :]) * ts[None, :, None, None]
        w = v_t[None, None, :, :] - v_r[:, :, None, :]  # (C, K, M, 2)
        w2 = np.maximum((w * w).sum(-1), 1e-12)
        tc = -(pp * w).sum(-1) / w2
        rem = np.maximum(horizon_s - ts, 0.0)[None, :, None]
        tcl = np.clip(tc, 0.0, rem)
        d = pp + w * tcl[..., None]
        safe = ((tc <= 0.0) | (np.hypot(d[..., 0], d[..., 1]) > cfg.release_factor * radius[None, None, :])).all(-1)
        first = np.argmax(safe, axis=1)
        return np.where(safe.any(axis=1), ts[first], cfg.resolve_max_s * 1.5)

    def needs_action(self, obstacles: list[Obstacle]) -> bool:
        """Stand-on (Rule 17): keep course and speed unless some active threat requires action now."""
        for o in obstacles:
            if not o.active:
                continue
            if o.encounter in ("crossing_stand_on", "overtaken"):
                if o.tcpa_s < self.config.standon_action_tcpa_s:
                    return True
            else:
                return True
        return False
