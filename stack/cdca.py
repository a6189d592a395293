"""Collision detection and collision avoidance (CDCA): COLREG-aware velocity obstacles.

Velocity obstacles (Fiorini & Shiller 1998, *Motion planning in dynamic environments using
velocity obstacles*, IJRR 17(7)) evaluated by sampling, as in Kuwata et al. 2014 (*Safe maritime
autonomous navigation with COLREGS, using velocity obstacles*, IEEE JOE 39(1)): a candidate own
velocity ``v`` lies in the (time-truncated) VO of a target with position ``p`` and velocity ``v_t``
when the relative motion brings the target within the combined radius ``R`` before the horizon:
``min_{0<=t<=T} |p + (v_t - v) t| < R``. ``R`` is the safe distance inflated by ``k`` times the
track's position standard deviation (the uncertainty-aware VO).

Candidate (course, speed) pairs around the route course are scored with

    J = (w_course dchi^2 + w_speed ((u_d - u)/u_d)^2 + w_hyst (chi - chi_prev)^2 + w_hyst_u ((u - u_prev)/u_d)^2)
        (0.5 + T_res/T_ref)
        + w_port max(0, -dchi) + w_side [wrong passing side] + w_risk sum (1 - margin/R_comfort)+

(``T_res``: how long the candidate must be held before resuming the route is safe, found by
checking the route velocity on a time grid, in a compiled (numba) kernel that stops at the first
safe time per candidate; it stops the planner from running parallel to a threat for ever, a
classic failure of plain VO cost functions)

where the COLREG terms apply to tracks whose encounter requires action (head-on, Rule 14, and
give-way crossing, Rule 15: starboard alteration, pass the target on the own port side / astern of
it; a stand-on vessel that must act, Rule 17(c): no port turn for a vessel on the port side).

Static obstacles (hard constraint, never traded against the VO cost): each candidate's *swept
path* is checked against the occupancy grid over the static horizon: the ship holds its current
course for the rudder delay, turns towards the candidate course on a circle of radius
``max(u / turn_rate, turn_radius_min)`` (the S175 steady turning radius at 10 deg rudder is
650-750 m, its tactical diameter 1.36-1.57 km; the autopilot's speed-scheduled reference rate
turns it on ~750 m, so the 0.4 deg/s default here, 1.43 km at 10 m/s, is conservative), then runs straight; the centre line and both lines at half-beam + margin
to either side are sampled every half cell. On a chart the baseline may declare *following the
route* feasible (the route, a starboard lane in channels, is checked with the hull margin when
planned); the route-course candidates then stand for "follow the route at this speed" and are
static-safe by construction. A candidate outside every VO is chosen over one inside any VO; when
every static-safe candidate violates a VO (a meeting in a narrow channel), the least violation is
chosen with a preference for lower speed (Rule 6, Rule 8(e)); when no candidate is static-safe
(boxed in), the one whose swept path stays free longest at the lowest speed is returned flagged
``static_ok=False`` so the caller can replan. Never a grounding candidate while another exists.

Stand-on vessels keep course and speed (Rule 17(a)(i)) until the threat's TCPA is below
``standon_action_tcpa_s`` or it is closer than ``standon_action_range_m`` (3 km, where Rule 17(a)(ii)
permits the stand-on vessel to act; the stage-3 range of the COLREG judge's source) or
``close_quarters_m``: with a target that starts 600 m abeam on a converging course the
close-quarters situation exists from the start and waiting for the give-way vessel only loses
distance (Rule 17(a)(ii), 17(b)).

Rule costs (:meth:`VelocityObstacleCDCA._rule_cost`): a course to the forbidden side of an active
threat before its CPA (Rule 19(d); :func:`pytest_mass_baseline.awareness.forbidden_side`) costs
``w_forbid``, more than any route deviation, so the ship neither turns to port for a vessel forward
of the beam nor returns to its route across the threat's bow before the CPA.

Rule 13 (:meth:`VelocityObstacleCDCA._overtaking_cost`): from forward of an overtaken vessel's beam no candidate
may close her inside ``overtake_clear_m`` or inside her closest range so far (plus a margin): stack/README.md.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from pytest_mass.interfaces import OccupancyGrid, wrap_angle

from .awareness import closes_ahead
from .cdca_kernels import ENCOUNTER_CODE, N_COLS, decide_core, prepare
from .velocity_obstacles import candidate_costs, candidate_grid, resolve_kernel, swept_chi, swept_free
from .visibility import rule19_encounter

GIVE_WAY = ("head_on", "crossing_give_way")
_NO_DIST, _NO_OK = np.empty(0), np.empty(0, bool)  # no chart: decide_core fills the free distance and static_ok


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
    course_offsets_deg: tuple[float, ...] = tuple(float(x) for x in range(-150, 151, 5))
    speed_factors: tuple[float, ...] = (1.0, 0.75, 0.5)
    overtake_speed_factor: float = 1.15  # also this x the route speed while overtaking (Rule 13; stack/README.md)
    static_horizon_m: float = 2500.0
    static_lateral_m: float = 40.0  # half beam plus a margin, checked either side of the path (see half_beam_m)
    static_margin_m: float = 15.0  # with a known half beam the lateral check is half_beam + this
    turn_radius_min_m: float = 750.0  # S175 steady turning radius at 10 deg rudder, low speed (650-750 m)
    w_slow_unsafe: float = 0.5  # inside some VO with no free candidate: prefer lower speed (Rule 8(e))
    resolve_time_ref_s: float = 300.0  # deviation cost x (0.5 + time to resolve the encounter / this)
    resolve_step_s: float = 20.0
    resolve_max_s: float = 800.0
    release_factor: float = 1.25  # resuming the route is safe when its DCPA exceeds this x R
    w_resolve: float = 0.5
    w_course: float = 1.0
    w_speed: float = 6.0
    w_hyst: float = 4.0
    w_hyst_speed: float = 4.0  # x ((u - u_prev) / u_route)^2: no speed flicker from scan to scan
    w_port: float = 3.0
    w_side: float = 2.0
    w_risk: float = 1.0
    standon_action_tcpa_s: float = 240.0  # a stand-on vessel acts when the threat is this close in time
    close_quarters_m: float = 1200.0  # ... or this close in range (1.5 x the VO radius)
    standon_action_range_m: float = 3000.0  # ... or inside this range, where Rule 17(a)(ii) permits action
    # (Minne's stage 3, the AutoVerification r_colregs_3_max the harness's COLREG judge uses)
    w_forbid: float = 30.0  # a course to the forbidden side of an active threat before its CPA (Rule 19(d))
    mild_violation: float = 0.4  # an allowed course with a VO violation below this beats a forbidden free one
    forbid_margin_deg: float = 5.0  # an allowed course lies at least this far to the allowed side of the
    # reference: clearly not towards the forbidden side, with room for the path follower's corrections
    side_risk_m: float = 1852.0  # Rule 19(d) holds for a candidate that would close a threat to within 1 NM
    side_range_m: float = 2500.0  # crossing ahead of a give-way threat counts as the wrong side within this
    max_range_m: float = 12000.0
    overtake_clear_m: float = 1000.0  # Rule 13: no closing an overtaken vessel from forward of her beam inside
    # this (the awareness' d_safe_m; 0 = off), nor inside her closest range so far + overtake_margin_m (stack/README.md)
    overtake_margin_m: float = 50.0


@dataclass(slots=True)
class Obstacle:
    """A confirmed track seen by the CDCA: state, position sigma, encounter and activity."""

    position_m: tuple[float, float]
    velocity_mps: tuple[float, float]
    sigma_pos_m: float
    encounter: str = "none"
    active: bool = False
    tcpa_s: float = math.inf
    range_m: float = math.inf
    forbid_side: int = 0  # -1: no alteration to port of ref_course_rad, +1: none to starboard (Rule 19(d))
    ref_course_rad: float = 0.0
    tcpa_now_s: float = math.inf  # TCPA with the actual own velocity: the side rule holds until the CPA
    close_quarters: bool = False  # armed in close quarters: while active, no side is forbidden (Rule 2(b))
    min_range_m: float = math.inf  # the closest range to this vessel so far (awareness)


def obstacle_rows(seen: list, X: np.ndarray, sigma: np.ndarray, restricted: bool) -> np.ndarray:
    """:meth:`VelocityObstacleCDCA._rows` of the :class:`Obstacle` each confirmed track makes (the baseline's scan),
    without the objects: its state ``X`` (N, 4), position sigma ``sqrt(max(P00, P11))``, assessment ``seen``
    (``awareness.TrackAssessment``) with the encounter of Rule 19 (``visibility.rule19_encounter``)."""
    code = ENCOUNTER_CODE.get
    flat: list = []
    ext = flat.extend
    for a, x, sig in zip(seen, X.tolist(), sigma.tolist(), strict=True):
        ext(x)  # position, velocity
        ext((sig, code(rule19_encounter(a.encounter, restricted), 0.0), a.active, a.forbid_side, a.ref_course_rad,
             a.tcpa_now_s, a.close_quarters, a.min_range_m))
    return np.array(flat, float).reshape(-1, N_COLS)


@dataclass(slots=True)
class Decision:
    course_rad: float
    speed_mps: float
    free: bool  # outside every VO
    static_ok: bool
    follow_route: bool = False  # the choice is "follow the (feasible) route at speed_mps"


class VelocityObstacleCDCA:
    """Sampling-based COLREG velocity-obstacle planner with static-obstacle checks."""

    def __init__(self, config: CDCAConfig | None = None, grid: OccupancyGrid | None = None,
                 half_beam_m: float | None = None) -> None:
        self.config = config or CDCAConfig()
        self.grid = grid
        self.prev_course_rad: float | None = None
        self.prev_speed_mps: float | None = None
        cfg = self.config
        self.lateral_m = cfg.static_lateral_m if half_beam_m is None else half_beam_m + cfg.static_margin_m
        self._offsets_rad = np.radians(np.asarray(cfg.course_offsets_deg, float))  # the candidate grid, per run
        self._speed_factors = np.asarray(cfg.speed_factors, float)
        self._resolve_ts = np.arange(0.0, cfg.resolve_max_s + 1e-9, cfg.resolve_step_s)
        self._par = self._params()  # the configuration is read at construction, as the grid above

    def reset(self) -> None:
        self.prev_course_rad = None
        self.prev_speed_mps = None

    def static_free_distance(self, own_m: tuple[float, float], courses_rad: np.ndarray,
                             course_now_rad: float | None = None, speed_mps: float = 0.0) -> np.ndarray:
        """Free distance (m) along each candidate's swept path before it meets a blocked cell.

        With ``course_now_rad`` the path includes the turn from the current course
        (:func:`pytest_mass_baseline.velocity_obstacles.swept_path`, radius ``max(speed / turn_rate, turn_radius_min)``, after the rudder
        delay); without it, straight lines from the own position. The centre line and the lines
        at +-``lateral_m`` (half-beam plus margin) are sampled every half cell.
        """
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
        else:  # swept_path's points and the three lines' check in two kernels around NumPy's sin and cos of chi
            R = max(speed_mps / cfg.turn_rate_rps, cfg.turn_radius_min_m)
            s = np.arange(0.0, L + step / 2.0, step)
            chi0, delay_m = float(course_now_rad), cfg.delay_base_s * speed_mps
            chi = swept_chi(uniq, chi0, s, delay_m, float(R))
            g = self.grid
            first = swept_free(uniq, np.sin(chi), np.cos(chi), s, np.arange(len(s)) * step, float(own_m[0]),
                               float(own_m[1]), chi0, math.sin(chi0), math.cos(chi0), math.cos(chi0), -math.sin(chi0),
                               delay_m, float(R), float(self.lateral_m), g.blocked, float(g.east0_m),
                               float(g.north0_m), float(g.cell_m), float(L))
            return first[inv]
        lat = self.lateral_m
        ne, nn = np.cos(chi) * lat, -np.sin(chi) * lat
        blocked = self.grid.is_blocked(e, n) | self.grid.is_blocked(e + ne, n + nn) | self.grid.is_blocked(e - ne, n - nn)
        first = np.where(blocked.any(axis=1), s_row[np.argmax(blocked, axis=1)], L)
        return first[inv]

    def decide(self, own_m: tuple[float, float], route_course_rad: float, route_speed_mps: float,
               obstacles: list[Obstacle] | np.ndarray, horizon_s: float | None = None,
               own_vel_mps: tuple[float, float] | None = None,
               route_point_m: tuple[float, float] | None = None, route_feasible: bool = False,
               goal_m: tuple[float, float] | None = None, goal_radius_m: float = 200.0,
               max_speed_mps: float = math.inf, restricted: bool = False) -> Decision:
        """Best (course, speed) for the current situation. ``obstacles``: :class:`Obstacle` objects, or their
        (N, ``cdca_kernels.N_COLS``) float rows as :meth:`_rows` makes them.

        ``horizon_s`` caps the VO horizon (time to the goal); with the current own velocity
        ``own_vel_mps`` each candidate is delayed by the time the ship needs to come round to it
        (``delay_base + |dchi| / (2 turn_rate)``: half the turn is flown on the old course), and
        its swept path on the chart starts with that turn. ``route_feasible``: following the
        route from here is known to be free of shoals (the route-course candidates then mean
        "follow the route at this speed", ``Decision.follow_route``). ``goal_m``: the voyage ends
        at the goal, so a candidate whose straight line passes within ``goal_radius_m`` of it is
        judged only up to its arrival (along-track distance / speed); every other candidate over
        the full horizon (a threat near the goal must not look harmless to a candidate that runs
        past the goal). ``max_speed_mps`` caps every candidate's speed (Rule 19(e): the minimum at
        which she can be kept on her course); the VOs are then evaluated at the capped speeds.
        ``restricted``: restricted visibility (Rule 19): a forbidden side also holds for candidates
        that would close a threat again (:meth:`_rule_cost`).

        Steps: the obstacles in range and the candidates (:meth:`_candidates`), the swept path on the chart
        (:meth:`_static_check`), then in one compiled pass (:mod:`pytest_mass_baseline.cdca_kernels`) the horizon per
        candidate (:meth:`_goal_horizon`), route and hysteresis cost (:meth:`_route_cost`), VO violation, resolve
        time, risk and COLREG side costs of the obstacles, the forbidden sides (:meth:`_rule_cost`,
        :meth:`_overtaking_cost`) and the choice: free of VOs and shoals and on an allowed side; else allowed and
        free of shoals with a mild VO violation (below ``mild_violation``: Rule 19(d) is kept unless keeping it
        means a close pass, scored with ``100 violation + w_slow_unsafe U / U_route``); else free of VOs and
        shoals; else of shoals; else (boxed in) where the water stays free longest, at the lowest speed.
        """
        cfg = self.config
        horizon = cfg.horizon_s if horizon_s is None else min(cfg.horizon_s, horizon_s)
        rows = obstacles if isinstance(obstacles, np.ndarray) else self._rows(obstacles)
        own_e, own_n = float(own_m[0]), float(own_m[1])
        keep, dchi, speed, course = prepare(rows, own_e, own_n, cfg.max_range_m, self._offsets_rad,
                                            self._speed_factors, cfg.overtake_speed_factor,
                                            float(route_speed_mps), float(max_speed_mps), float(route_course_rad))
        sn, cs = np.sin(course), np.cos(course)
        if self.grid is not None:
            route_cand = np.abs(dchi) < 1e-9
            free_dist, static_ok = self._static_check(own_m, course, own_vel_mps, route_cand, route_feasible)
        else:
            free_dist, static_ok = _NO_DIST, _NO_OK
        idx, free, ok = decide_core(rows, keep, dchi, speed, course, sn, cs, free_dist, static_ok,
                                    self._call_scalars(own_m, route_speed_mps, horizon, own_vel_mps, route_point_m,
                                                       goal_m, goal_radius_m, restricted),
                                    self._par, self._resolve_ts)
        self.prev_course_rad = chosen_course = course.item(idx)
        self.prev_speed_mps = chosen_speed = speed.item(idx)
        follow = bool(route_feasible and self.grid is not None and abs(dchi.item(idx)) < 1e-9)
        return Decision(chosen_course, chosen_speed, bool(free), bool(ok), follow)

    @staticmethod
    def _rows(obstacles: list[Obstacle]) -> np.ndarray:
        """(N, 12) float rows of the obstacles, the columns of :mod:`pytest_mass_baseline.cdca_kernels` (one pass)."""
        code = ENCOUNTER_CODE.get
        flat: list = []
        ext = flat.extend
        for o in obstacles:  # one flat list: NumPy converts it faster than a list of tuples
            ext(o.position_m)
            ext(o.velocity_mps)
            ext((o.sigma_pos_m, code(o.encounter, 0.0), o.active, o.forbid_side, o.ref_course_rad, o.tcpa_now_s,
                 o.close_quarters, o.min_range_m))
        return np.array(flat, float).reshape(-1, N_COLS)

    def _call_scalars(self, own_m: tuple[float, float], route_speed_mps: float, horizon: float,
                      own_vel_mps: tuple[float, float] | None, route_point_m: tuple[float, float] | None,
                      goal_m: tuple[float, float] | None, goal_radius_m: float, restricted: bool) -> np.ndarray:
        """The per-call scalars of :func:`~pytest_mass_baseline.cdca_kernels.decide_core` (its ``Q_*`` slots)."""
        ge, gn = (0.0, 0.0) if goal_m is None else (goal_m[0] - own_m[0], goal_m[1] - own_m[1])
        pc, ps = self.prev_course_rad, self.prev_speed_mps
        if own_vel_mps is not None:
            v_now = np.asarray(own_vel_mps, float)
            # delay = max(t0 + |dchi| / (2 r_max), T_u |U - U_now| / U_now), with chi_now, U_now from the own velocity
            vne, vnn = float(v_now[0]), float(v_now[1])
            chi_now, u_now = math.atan2(v_now[0], v_now[1]), max(float(np.hypot(*v_now)), 0.5)
        else:
            vne = vnn = chi_now = u_now = 0.0
        rp_e, rp_n = ((0.0, 0.0) if route_point_m is None else
                      (float(route_point_m[0]) - float(own_m[0]), float(route_point_m[1]) - float(own_m[1])))
        return np.array((goal_m is not None, ge, gn, goal_radius_m, horizon, route_speed_mps,
                         max(route_speed_mps, 0.1), pc is not None, 0.0 if pc is None else pc, ps is not None,
                         0.0 if ps is None else ps, own_m[0], own_m[1], own_vel_mps is not None, vne, vnn, chi_now,
                         u_now, route_point_m is not None, rp_e, rp_n, restricted, self.grid is not None), float)

    def _params(self) -> np.ndarray:
        """The configuration's scalars of :func:`~pytest_mass_baseline.cdca_kernels.decide_core` (its ``C_*`` slots)."""
        c = self.config
        return np.array((c.d_vo_m, c.overtaking_factor, c.k_sigma, c.comfort_factor, c.side_range_m, c.delay_base_s,
                         2.0 * c.turn_rate_rps, c.speed_time_constant_s, c.look_ahead_s, c.release_factor,
                         c.resolve_max_s, c.resolve_time_ref_s, c.w_resolve, c.w_risk, c.w_port, c.w_side, c.w_forbid,
                         math.radians(c.forbid_margin_deg), c.side_risk_m, c.overtake_clear_m, c.overtake_margin_m,
                         c.static_horizon_m, c.mild_violation, c.w_slow_unsafe, c.w_course, c.w_speed, c.w_hyst,
                         c.w_hyst_speed), float)

    def _grid(self, own_m: tuple[float, float], route_course_rad: float, route_speed_mps: float, max_speed_mps: float,
              overtaking: bool, goal_m: tuple[float, float] | None, goal_radius_m: float, horizon: float
              ) -> tuple[np.ndarray, ...]:
        """:meth:`_candidates`, :meth:`_goal_horizon` (with ``goal_m``) and :meth:`_route_cost` in two kernels around
        NumPy's sin and cos (the same numbers): dchi, speed, course, v_cand, the horizon, the route cost."""
        cfg = self.config
        factors = (cfg.overtake_speed_factor, *cfg.speed_factors) if overtaking else cfg.speed_factors
        dchi, speed, course = candidate_grid(self._offsets_rad, np.asarray(factors, float), float(route_speed_mps),
                                             float(max_speed_mps), float(route_course_rad))
        ge, gn = (0.0, 0.0) if goal_m is None else (goal_m[0] - own_m[0], goal_m[1] - own_m[1])
        pc, ps = self.prev_course_rad, self.prev_speed_mps
        v_cand, h, cost = candidate_costs(dchi, speed, course, np.sin(course), np.cos(course), goal_m is not None,
                                          float(ge), float(gn), float(goal_radius_m), float(horizon),
                                          float(route_speed_mps), float(max(route_speed_mps, 0.1)), cfg.w_course,
                                          cfg.w_speed, pc is not None, 0.0 if pc is None else float(pc), cfg.w_hyst,
                                          ps is not None, 0.0 if ps is None else float(ps), cfg.w_hyst_speed)
        return dchi, speed, course, v_cand, (horizon if goal_m is None else h), cost

    def _candidates(self, route_course_rad: float, route_speed_mps: float, max_speed_mps: float = math.inf,
                    overtaking: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(dchi, speed, course, v_cand) of every (course offset, speed factor) candidate; while overtaking,
        also ``overtake_speed_factor`` x the route speed (the overtaking ends sooner)."""
        cfg = self.config
        offs = self._offsets_rad
        factors = (cfg.overtake_speed_factor, *cfg.speed_factors) if overtaking else cfg.speed_factors
        spd = np.minimum(route_speed_mps * np.asarray(factors, float), max_speed_mps)
        dchi = np.repeat(offs, len(spd))
        speed = np.tile(spd, len(offs))
        # chi = (chi_route + dchi) mod 2 pi
        course = wrap_angle(route_course_rad + dchi, 0.0)
        # v = U [sin chi, cos chi]
        v_cand = np.column_stack((speed * np.sin(course), speed * np.cos(course)))
        return dchi, speed, course, v_cand

    @staticmethod
    def _goal_horizon(own_m: tuple[float, float], goal_m: tuple[float, float], goal_radius_m: float,
                      course: np.ndarray, speed: np.ndarray, horizon: float) -> np.ndarray:
        """Per-candidate horizon: a candidate whose line passes the goal is judged up to its arrival."""
        ge, gn = goal_m[0] - own_m[0], goal_m[1] - own_m[1]
        he, hn = np.sin(course), np.cos(course)
        along = ge * he + gn * hn
        cross = np.abs(ge * hn - gn * he)
        reaches = (along > 0.0) & (cross <= goal_radius_m)
        # T = min(T_h, along / U) where the line reaches the goal
        return np.where(reaches, np.minimum(horizon, along / np.maximum(speed, 0.1)), horizon)

    def _route_cost(self, dchi: np.ndarray, speed: np.ndarray, course: np.ndarray,
                    route_speed_mps: float) -> np.ndarray:
        """Deviation from the route course and speed, plus hysteresis to the previous decision."""
        cfg = self.config
        # J = w_c dchi^2 + w_u ((U_route - U) / U_route)^2
        cost = cfg.w_course * dchi**2 + cfg.w_speed * ((route_speed_mps - speed) / max(route_speed_mps, 0.1)) ** 2
        if self.prev_course_rad is not None:
            cost += cfg.w_hyst * wrap_angle(course - self.prev_course_rad) ** 2
        if self.prev_speed_mps is not None:
            cost += cfg.w_hyst_speed * ((speed - self.prev_speed_mps) / max(route_speed_mps, 0.1)) ** 2
        return cost

    def _rule_cost(self, obs: list[Obstacle], course: np.ndarray, own_m: tuple[float, float] | None = None,
                   v_cand: np.ndarray | None = None) -> np.ndarray:
        """Rule 19(d) (and 14, 15, 17(c)): the number of active threats to whose forbidden side (of the
        locked reference course) each candidate course lies while the threat is not yet past; 0 where
        allowed.

        "Not yet past" holds for a candidate while the threat is still closing with the actual own
        velocity (``tcpa_now_s > 0``) or, in restricted visibility (``v_cand`` given), would be closing
        with the candidate's velocity to within ``side_risk_m`` (TCPA > 0, DCPA below it). In good
        visibility Rules 13-17 govern once the CPA is passed (applying the second test there too kept
        imazu_22's own ship off its route until it crossed ahead of the overtaken vessel, a Rule 13
        breach). The second test is what makes an alteration one
        *towards* a vessel abeam or abaft (19(d)(ii)): in a near-parallel passing ``tcpa_now_s`` flips
        sign with every small heading change, and a turn back to the route there brings the vessel on
        the quarter closer again."""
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
        """Rule 13(a), (d): per candidate, the number of vessels being overtaken that it would close from
        forward of their beam (:func:`pytest_mass_baseline.awareness.closes_ahead`) inside
        ``overtake_clear_m`` or inside their closest range so far plus ``overtake_margin_m``, whichever is less."""
        cfg = self.config
        out = np.zeros(len(v_cand))
        for o in obs if cfg.overtake_clear_m > 0.0 else ():
            if o.active and o.encounter == "overtaking":
                limit = min(cfg.overtake_clear_m, o.min_range_m + cfg.overtake_margin_m)
                out += closes_ahead((own_m[0] - o.position_m[0], own_m[1] - o.position_m[1]), o.velocity_mps,
                                    v_cand, limit)
        return out

    def _closing(self, o: Obstacle, own_m: tuple[float, float], v_cand: np.ndarray) -> np.ndarray:
        """(C,) whether each candidate velocity closes the obstacle to within ``side_risk_m``."""
        pe, pn = o.position_m[0] - own_m[0], o.position_m[1] - own_m[1]
        we, wn = o.velocity_mps[0] - v_cand[:, 0], o.velocity_mps[1] - v_cand[:, 1]
        w2 = np.maximum(we * we + wn * wn, 1e-12)
        # TCPA = -p.w/|w|^2, DCPA = |p + w TCPA| with the candidate's velocity
        tc = -(pe * we + pn * wn) / w2
        return (tc > 0.0) & (np.hypot(pe + we * tc, pn + wn * tc) < self.config.side_risk_m)

    def _static_check(self, own_m: tuple[float, float], course: np.ndarray,
                      own_vel_mps: tuple[float, float] | None, route_cand: np.ndarray,
                      route_feasible: bool) -> tuple[np.ndarray, np.ndarray]:
        """Free distance on the chart of each candidate's swept path, and whether it is clear."""
        cfg = self.config
        if self.grid is None:
            free_dist = np.full(len(course), cfg.static_horizon_m)
        elif own_vel_mps is not None:
            v0 = np.asarray(own_vel_mps, float)
            free_dist = self.static_free_distance(own_m, course, math.atan2(v0[0], v0[1]), float(np.hypot(*v0)))
        else:
            free_dist = self.static_free_distance(own_m, course)
        static_ok = free_dist >= cfg.static_horizon_m - 1e-9
        if route_feasible and self.grid is not None:
            static_ok = static_ok | route_cand
        return free_dist, static_ok

    def _resolve_time(self, p_rel: np.ndarray, v_t: np.ndarray, radius: np.ndarray, v_cand: np.ndarray,
                      own_m: tuple[float, float], route_point_m: tuple[float, float], speed_mps: float,
                      horizon_s: float | np.ndarray) -> np.ndarray:
        """(C,) earliest time at which, having held the candidate, resuming the route is safe.

        At each time ``t`` of a grid the own ship (at ``own + v t``) would turn towards
        ``route_point_m`` at ``speed_mps``; that is safe when every active threat is then past
        (TCPA <= 0) or its DCPA (within the remaining horizon) exceeds ``release_factor * R``.
        """
        cfg = self.config
        C = len(v_cand)
        h = np.ascontiguousarray(np.broadcast_to(np.asarray(horizon_s, float).reshape(-1), (C,)))
        r_rel = cfg.release_factor * np.asarray(radius, float)
        return resolve_kernel(np.ascontiguousarray(p_rel, float), np.ascontiguousarray(v_t, float), r_rel * r_rel,
                               np.ascontiguousarray(v_cand, float),
                               float(route_point_m[0]) - float(own_m[0]), float(route_point_m[1]) - float(own_m[1]),
                               float(speed_mps), h, self._resolve_ts, cfg.resolve_max_s * 1.5)

    def needs_action(self, obstacles: list[Obstacle]) -> bool:
        """Stand-on (Rule 17): keep course and speed unless some active threat requires action now.

        Action is required by any active give-way encounter, and by a stand-on one whose TCPA is
        below ``standon_action_tcpa_s`` or whose range is below ``close_quarters_m``.
        """
        return self.needs_action_of((o.active, o.encounter, o.tcpa_s, o.range_m) for o in obstacles)

    def needs_action_of(self, items: Iterable[tuple[bool, str, float, float]]) -> bool:
        """:meth:`needs_action` of the obstacles' (active, encounter, tcpa_s, range_m)."""
        for active, encounter, tcpa_s, range_m in items:
            if not active:
                continue
            if encounter in ("crossing_stand_on", "overtaken"):
                cfg = self.config
                if (tcpa_s < cfg.standon_action_tcpa_s or range_m < cfg.close_quarters_m
                        or range_m < cfg.standon_action_range_m):
                    return True
            else:
                return True
        return False
