"""The baseline autonomy stack: fusion -> awareness -> planning/CDCA -> guidance -> control.

Rates: own-ship filter, guidance and control every step (plain float math, a few microseconds);
tracking, situational awareness and CDCA only when a radar scan arrives (``observation.radar``);
the global route once at the first step and again when an avoidance manoeuvre ends. See
``stack/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from pytest_mass.interfaces import Command, Observation, ScenarioContext, Telemetry, TrackReport

from .awareness import Awareness, AwarenessConfig
from .cdca import CDCAConfig, Obstacle, VelocityObstacleCDCA
from .control import HeadingAutopilot, HeadingAutopilotConfig, SpeedController, SpeedControllerConfig
from .fusion import OwnShipFilter, Tracker, TrackerConfig
from .guidance import ILOSGuidance
from .planning import GlobalPlanner, segment_free

TWO_PI = 2.0 * math.pi
_EMPTY = np.zeros((0, 2))


@dataclass(slots=True)
class BaselineConfig:
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    awareness: AwarenessConfig = field(default_factory=AwarenessConfig)
    cdca: CDCAConfig = field(default_factory=CDCAConfig)
    autopilot: HeadingAutopilotConfig = field(default_factory=HeadingAutopilotConfig)
    speed: SpeedControllerConfig = field(default_factory=SpeedControllerConfig)
    lookahead_m: float = 700.0  # ILOS lookahead (4 ship lengths)
    ilos_kappa: float = 2.0
    acceptance_radius_m: float = 400.0
    rejoin_lookahead_m: float = 1500.0  # route course = pure pursuit this far along the global path
    reroute_length_m: float = 20000.0
    reroute_replace_deg: float = 1.0  # a new reroute only if the course changes by more than this
    lost_track_hold_s: float = 60.0
    cdca_period_s: float = 0.0  # CDCA re-plans at most this often while a manoeuvre is under way (0: every scan)
    goal_horizon_margin_s: float = 0.0  # threats are judged up to the time to the goal plus this  # keep CA on this long after an active track is lost


def _project(path: np.ndarray, point: tuple[float, float], ahead_m: float) -> tuple[np.ndarray, int]:
    """Point ``ahead_m`` along ``path`` beyond the projection of ``point``; and its segment index."""
    best = (math.inf, 0, 0.0)
    for k in range(len(path) - 1):
        a, b = path[k], path[k + 1]
        d = b - a
        L2 = float(d @ d)
        s = 0.0 if L2 == 0 else min(1.0, max(0.0, float((np.asarray(point) - a) @ d) / L2))
        q = a + s * d
        dist = math.hypot(point[0] - q[0], point[1] - q[1])
        if dist < best[0]:
            best = (dist, k, s * math.sqrt(L2))
    _, k, s = best
    remaining = ahead_m
    while k < len(path) - 1:
        seg = float(np.hypot(*(path[k + 1] - path[k])))
        if s + remaining <= seg or k == len(path) - 2:
            f = min(1.0, (s + remaining) / seg) if seg > 0 else 1.0
            return path[k] + f * (path[k + 1] - path[k]), k
        remaining -= seg - s
        s = 0.0
        k += 1
    return path[-1].copy(), len(path) - 2


class BaselineStack:
    """Baseline stack implementing :class:`pytest_mass.interfaces.Stack`."""

    def __init__(self, config: BaselineConfig | None = None) -> None:
        self.config = config or BaselineConfig()
        self.context: ScenarioContext | None = None
        self.cpu_s = 0.0

    # --------------------------------------------------------------------------------- protocol
    def reset(self, context: ScenarioContext) -> None:
        cfg = self.config
        self.context = context
        p = context.own_ship
        self.dt_s = float(context.dt_s)
        self.goal = np.asarray(context.goal_m, float)
        self.cruise_mps = float(context.cruise_speed_mps)
        self.own = OwnShipFilter()
        self.tracker = Tracker(cfg.tracker)
        self.awareness = Awareness(cfg.awareness)
        self.cdca = VelocityObstacleCDCA(cfg.cdca, context.occupancy)
        self.autopilot = HeadingAutopilot(replace(cfg.autopilot, max_rudder_rad=min(
            cfg.autopilot.max_rudder_rad, float(p.max_rudder_rad))))
        self.speed_ctl = SpeedController(replace(cfg.speed, max_rpm=min(cfg.speed.max_rpm, float(p.max_shaft_rpm))))
        self.planner = GlobalPlanner(context.occupancy)
        self.route_guidance = ILOSGuidance(cfg.lookahead_m, cfg.ilos_kappa, cfg.acceptance_radius_m)
        self.reroute_guidance = ILOSGuidance(cfg.lookahead_m, cfg.ilos_kappa, cfg.acceptance_radius_m)
        self.global_path: np.ndarray = _EMPTY
        self.reroute: np.ndarray = _EMPTY
        self.reroute_speed_mps = self.cruise_mps
        self.reroute_course_rad: float | None = None
        self.ca_active = False
        self.hold_until_s = -math.inf
        self.desired_heading_rad = 0.0
        self.guidance_heading_rad = 0.0
        self.desired_speed_mps = self.cruise_mps
        self.tracks: tuple[TrackReport, ...] = ()
        self.tracks_updated = False
        self.started = False
        self.t_s = 0.0
        self.ca_log: list[tuple[float, bool]] = []
        self._active_ids: set[int] = set()
        self._last_cdca_s = -math.inf
        self._last_tcpa: dict[int, float] = {}

    def step(self, observation: Observation) -> Command:
        own = self.own
        own.update(observation.own)
        t = float(observation.t_s)
        self.t_s = t
        if not self.started:
            self._start()
        self.tracks_updated = False
        if observation.radar is not None:
            self._scan(observation)
        # guidance (every step)
        guid = self.reroute_guidance if len(self.reroute) else self.route_guidance
        psi_d = guid.update(own.east_m, own.north_m, self.dt_s)
        u_d = self.reroute_speed_mps if len(self.reroute) else self.cruise_mps
        self.guidance_heading_rad = psi_d
        self.desired_speed_mps = u_d
        # control (every step)
        rudder = self.autopilot.update(psi_d, own.heading_rad, own.yaw_rate_rps, own.speed_mps, self.dt_s)
        # the reported desired heading is the autopilot's (rate-limited, feasible) heading setpoint
        self.desired_heading_rad = self.autopilot.psi_ref
        rpm = self.speed_ctl.update(u_d, own.speed_mps, self.dt_s)
        return Command(rudder, rpm)

    def telemetry(self) -> Telemetry:
        own = self.own
        return Telemetry(self.desired_heading_rad, self.desired_speed_mps, self.ca_active,
                         np.array((own.east_m, own.north_m)), own.heading_rad, self.tracks, self.tracks_updated,
                         self.global_path, self.reroute)

    # --------------------------------------------------------------------------------- internals
    def _start(self) -> None:
        own = self.own
        start = np.array((own.east_m, own.north_m))
        self.global_path = self.planner.plan(start, self.goal)
        self.route_guidance.set_path([tuple(p) for p in self.global_path])
        self.autopilot.reset(own.heading_rad)
        self.started = True

    def _route_course(self, pos: tuple[float, float]) -> float:
        """Course the ship would steer to resume its route from ``pos`` (pure pursuit on the path)."""
        target = self._route_point(pos)
        return math.atan2(target[0] - pos[0], target[1] - pos[1]) % TWO_PI

    def _route_point(self, pos: tuple[float, float]) -> tuple[float, float]:
        """The point the ship would head for on resuming its route (goal, or pure pursuit on a chart)."""
        if self.context is None or self.context.occupancy is None:
            return float(self.goal[0]), float(self.goal[1])
        target, _ = _project(self.global_path, pos, self.config.rejoin_lookahead_m)
        return float(target[0]), float(target[1])

    def _scan(self, obs: Observation) -> None:
        own = self.own
        scan = obs.radar
        assert scan is not None
        ve, vn = own.v_east_mps, own.v_north_mps
        self.tracker.update(scan, own.east_m, own.north_m, own.heading_rad, ve, vn, obs.t_s)
        pos = (own.east_m, own.north_m)
        chi_r = self._route_course(pos)
        route_vel = (self.cruise_mps * math.sin(chi_r), self.cruise_mps * math.cos(chi_r))
        confirmed = self.tracker.confirmed()
        horizon = math.hypot(self.goal[0] - pos[0], self.goal[1] - pos[1]) / max(self.cruise_mps, 0.5) \
            + self.config.goal_horizon_margin_s
        state = self.awareness.update(confirmed, pos, route_vel, own.heading_rad, horizon)
        # an active track lost (not passed) keeps CA on for a while
        active_now = {tid for tid, a in state.items() if a.active}
        for tid in self._active_ids - set(state):
            if self._last_tcpa.get(tid, -1.0) > 0.0:
                self.hold_until_s = obs.t_s + self.config.lost_track_hold_s
        self._active_ids = active_now
        self._last_tcpa = {tid: a.tcpa_s for tid, a in state.items()}
        was_active = self.ca_active
        self.ca_active = self.awareness.ca_active or obs.t_s < self.hold_until_s
        # reports
        ass = {tid: (a.tcpa_s, a.dcpa_m, a.dcpa_sigma_m, a.encounter) for tid, a in state.items()}
        self.tracks = self.tracker.reports(ass)
        self.tracks_updated = True
        # CDCA at the scan rate
        if self.ca_active:
            obstacles = []
            for trk in confirmed:
                a = state[trk.track_id]
                sig = math.sqrt(max(float(trk.P[0, 0]), float(trk.P[1, 1])))
                obstacles.append(Obstacle((float(trk.x[0]), float(trk.x[1])), (float(trk.x[2]), float(trk.x[3])),
                                          sig, a.encounter, a.active, a.tcpa_s))
            due = not len(self.reroute) or obs.t_s - self._last_cdca_s >= self.config.cdca_period_s - 1e-6
            if due and (len(self.reroute) or self.cdca.needs_action(obstacles)):
                self._last_cdca_s = obs.t_s
                dec = self.cdca.decide(pos, chi_r, self.cruise_mps, obstacles, horizon, (ve, vn), self._route_point(pos))
                self._set_reroute(pos, dec.course_rad, dec.speed_mps)
        elif was_active:
            self._end_avoidance(pos)
        self.ca_log.append((obs.t_s, self.ca_active))

    def _set_reroute(self, pos: tuple[float, float], course_rad: float, speed_mps: float) -> None:
        prev = self.reroute_course_rad
        if prev is not None and len(self.reroute) and speed_mps == self.reroute_speed_mps and \
                abs((course_rad - prev + math.pi) % TWO_PI - math.pi) < math.radians(self.config.reroute_replace_deg):
            return
        L = self.config.reroute_length_m
        self.reroute = np.array([pos, (pos[0] + L * math.sin(course_rad), pos[1] + L * math.cos(course_rad))])
        self.reroute_guidance.set_path([tuple(p) for p in self.reroute])
        self.reroute_course_rad = course_rad
        self.reroute_speed_mps = speed_mps

    def _end_avoidance(self, pos: tuple[float, float]) -> None:
        """Return to the route: open sea straight to the goal; on a chart rejoin or replan."""
        self.reroute = _EMPTY
        self.reroute_course_rad = None
        self.reroute_speed_mps = self.cruise_mps
        self.cdca.reset()
        start = np.array(pos)
        if self.context is None or self.context.occupancy is None:
            path = np.array([start, self.goal])
        else:
            target, k = _project(self.global_path, pos, self.config.rejoin_lookahead_m)
            grid = self.context.occupancy
            if segment_free(grid, start, target):
                path = np.vstack((start, target, self.global_path[k + 1:]))
            else:
                try:
                    path = self.planner.plan(start, self.goal)
                except ValueError:
                    path = np.vstack((start, self.global_path[k + 1:]))
        self.global_path = path
        self.route_guidance.set_path([tuple(p) for p in path])
