"""The baseline autonomy stack: fusion -> awareness -> planning/CDCA -> guidance -> control.

Rates: own-ship filter, guidance and control every step (one compiled call, ``perstep.py``, on the steps
without a scan; the Python forms, bit-identical, on the others);
tracking, situational awareness and CDCA only when a radar scan arrives (``observation.radar``);
the global route once at the first step and again when an avoidance manoeuvre ends. See
``stack/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from pytest_mass.interfaces import (
    Command,
    Observation,
    OwnShipReading,
    ScenarioContext,
    Telemetry,
    TrackReport,
    wrap_angle,
)

from .ais_fusion import AisFusion, AisFusionConfig, empty_scan
from .awareness import Awareness, AwarenessConfig, view
from .cdca import CDCAConfig, VelocityObstacleCDCA, obstacle_rows
from .control import HeadingAutopilot, HeadingAutopilotConfig, SpeedController, SpeedControllerConfig
from .fusion import Tracker, TrackerConfig
from .guidance import ILOSGuidance
from .navigation import OwnShipFilter
from .perstep import (
    HDG,
    N_STATE,
    Q_GUIDANCE,
    Q_HEADER,
    Q_TARGETS,
    pack,
    params,
    quiet_step,
    unpack,
)
from .perstep import control as kernel_control
from .perstep import filter_update as kernel_filter
from .perstep import steer as kernel_steer
from .perstep import step as kernel_step
from .planning import GlobalPlanner, segment_free
from .situation_kernels import S_BRG, S_RNG, S_SIG
from .visibility import STAND_ON, VisibilityConfig, VisibilityEstimator, rule19_encounter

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
    goal_horizon_margin_s: float = 0.0  # threats are judged up to the time to the goal plus this
    lane_margin_m: float = 15.0  # starboard lane in narrow channels keeps half beam + this from the edge
    narrow_width_m: float = 600.0  # water narrower than this across the route is a narrow channel (Rule 9)
    route_near_m: float = 40.0  # within this of the route, following it is known to be shoal-free
    approach_distance_m: float = 1500.0  # final approach: steer for the goal itself inside this range
    approach_speed_factor: float = 1.0  # x cruise when the goal is inside the turning circle (1: no slowing; the
    # S175 turns on 660-750 m at full rudder at any speed, so slowing only lengthens the loop)
    turn_radius_min_m: float = 750.0  # S175 steady turning radius at 10 deg rudder, low speed
    reach_margin: float = 1.1  # the goal is reachable when it lies this x R outside the turning circle
    lane_lookahead_m: float = 400.0  # ILOS lookahead on a route with a channel lane (tighter tracking)
    crab_compensation: bool = True  # on a chart: desired heading = LOS course - estimated crab angle
    crab_time_constant_s: float = 30.0  # low-pass of the crab angle (COG - heading)
    crab_limit_rad: float = math.radians(20.0)
    min_steerage_speed_mps: float = 4.5  # never slow below this to avoid (loss of steerage in wind)
    ais: AisFusionConfig = field(default_factory=AisFusionConfig)  # AIS-radar fusion (ais_fusion.py)
    visibility: VisibilityConfig = field(default_factory=VisibilityConfig)  # Rule 19 estimate (visibility.py)
    fog_signal_range_m: float = 0.0  # Rule 19(e) "hears the fog signal": 0 = off; 2778 = 1.5 NM, COLREG Annex III 1(c)


def _project(path: np.ndarray, point: tuple[float, float], ahead_m: float) -> tuple[np.ndarray, int]:
    """Point ``ahead_m`` along ``path`` beyond the projection of ``point``; and its segment index."""
    target, k, _ = _project_dist(path, point, ahead_m)
    return target, k


def _project_dist(path: np.ndarray, point: tuple[float, float], ahead_m: float) -> tuple[np.ndarray, int, float]:
    """As :func:`_project`, plus the distance from ``point`` to the path."""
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
    dist, k, s = best
    remaining = ahead_m
    while k < len(path) - 1:
        seg = float(np.hypot(*(path[k + 1] - path[k])))
        if s + remaining <= seg or k == len(path) - 2:
            f = min(1.0, (s + remaining) / seg) if seg > 0 else 1.0
            return path[k] + f * (path[k + 1] - path[k]), k, dist
        remaining -= seg - s
        s = 0.0
        k += 1
    return path[-1].copy(), len(path) - 2, dist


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
        self.fusion = AisFusion(cfg.ais)
        self.visibility = VisibilityEstimator(cfg.visibility, lookout=bool(getattr(context, "lookout", True)))
        self.scan_period_s = float(context.radar_scan_period_s)
        self._last_scan_s = -math.inf
        self.awareness = Awareness(cfg.awareness)
        self.half_beam_m = 0.5 * float(p.beam_m)
        self.cdca = VelocityObstacleCDCA(cfg.cdca, context.occupancy, half_beam_m=self.half_beam_m)
        self.autopilot = HeadingAutopilot(replace(cfg.autopilot, max_rudder_rad=min(
            cfg.autopilot.max_rudder_rad, float(p.max_rudder_rad))))
        self.speed_ctl = SpeedController(replace(cfg.speed, max_rpm=min(cfg.speed.max_rpm, float(p.max_shaft_rpm))))
        self.planner = GlobalPlanner(context.occupancy, half_beam_m=self.half_beam_m, lane_margin_m=cfg.lane_margin_m,
                                     narrow_width_m=cfg.narrow_width_m)
        self.goal_radius_m = float(getattr(context, "goal_radius_m", 200.0))
        self.route_guidance = ILOSGuidance(cfg.lookahead_m, cfg.ilos_kappa, cfg.acceptance_radius_m)
        self.crab_rad = 0.0
        self._crab_n = 0
        self.on_chart = context.occupancy is not None
        self.reroute_guidance = ILOSGuidance(cfg.lookahead_m, cfg.ilos_kappa, cfg.acceptance_radius_m)
        self.global_path: np.ndarray = _EMPTY
        self.reroute: np.ndarray = _EMPTY
        self.reroute_speed_mps = self.cruise_mps
        self.reroute_course_rad: float | None = None
        self.follow_route = False  # avoidance by following the route (lane) at reroute_speed_mps
        self.replanned = False  # boxed in: the route was replanned from here during this avoidance
        self.approach_hold = False  # final approach: holding course until the goal leaves the turning circle
        self.approach_slow = False
        self.approach_active = False
        self.ca_active = False
        self.fog_slow = False  # Rule 19(e) speed reduction in force (at the last CDCA decision)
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
        # the per-step kernel's state (perstep.py); the objects above hold it on the Python steps
        # the quiet-step state (quiet_kernel): a header, then _x (a view of it), P and the segment tables it was
        # built for
        self._quiet = np.zeros(Q_HEADER + N_STATE)
        self._x = self._quiet[Q_HEADER:Q_HEADER + N_STATE]
        self._quiet_of: tuple[object, ...] = (None, None, None)
        cls = type(self)
        self._quiet_ok = (cls.step is BaselineStack.step and cls.telemetry is BaselineStack.telemetry
                          and cls._kernel_step is BaselineStack._kernel_step)
        self._p = params(self)  # again at the first step, after a subclass' reset
        self._seg: dict[str, np.ndarray] = {}
        self._seg_of: dict[str, list] = {}
        self._fast = False  # the state is in _x and the next ordinary step may run the kernel

    def _pack(self) -> None:
        """After a Python step: its state into the kernel's, and whether the kernel can run the next step (the
        stock filter, guidance, control and goal approach: what the kernel compiles)."""
        pack(self)
        guid = self.reroute_guidance if len(self.reroute) and not self.follow_route else self.route_guidance
        cls = type(self)
        self._fast = (self.started and len(guid.waypoints) >= 2 and type(self.own) is OwnShipFilter
                      and type(self.autopilot) is HeadingAutopilot and type(self.speed_ctl) is SpeedController
                      and type(self.route_guidance) is ILOSGuidance and type(self.reroute_guidance) is ILOSGuidance
                      and cls._goal_approach is BaselineStack._goal_approach and cls._crab is BaselineStack._crab
                      and cls.turning_radius_m is BaselineStack.turning_radius_m)

    def _kernel_step(self, reading: OwnShipReading) -> Command:
        """An ordinary step (no scan) in one compiled call: the Python steps' filter, guidance and control."""
        return self._kernel_finish(reading, *kernel_step(
            self._x, self._p, self._seg_route, self._seg_reroute, reading.position_m, reading.sog_mps,
            reading.cog_rad, reading.heading_rad, reading.yaw_rate_rps, reading.speed_mps, reading.t_s,
            getattr(reading, "gnss_valid", True), reading.shaft_rpm))

    def _kernel_finish(self, reading: OwnShipReading, code: int, a: float, b: float, c: float, d: float,
                       e: float) -> Command:
        """The command from ``perstep.step``'s (or ``steer``'s) results."""
        x = self._x
        if code:  # pursuing the goal on a chart: only if the line to it is free with the hull margin
            free = segment_free(self.context.occupancy, x[0:2].copy(), self.goal, lateral_m=self.half_beam_m)
            e = b
            a, b, c, d = kernel_control(x, self._p, c if free else a, e, False, reading.shaft_rpm)
        self.guidance_heading_rad = c
        self.desired_heading_rad = d
        self.desired_speed_mps = e
        return Command(a, b)

    def step(self, observation: Observation) -> Command:
        reading = observation.own
        t = float(observation.t_s)
        self.t_s = t
        self.tracks_updated = False
        if observation.ais:  # AIS and sightings are queued (independent of the own-ship state)
            self.fusion.ingest(observation.ais)
        if observation.sightings:
            self.visibility.ingest(observation.sightings)
        scan = observation.radar is not None or self.fusion.tick_due(t, self._last_scan_s, self.scan_period_s)
        own = self.own
        if self._fast:
            if not scan:
                return self._kernel_step(reading)
            pe, pn = reading.position_m  # the filter compiled (perstep.filter_update), then the objects from the state
            kernel_filter(self._x, self._p, pe, pn, reading.sog_mps, reading.cog_rad, reading.heading_rad,
                          reading.yaw_rate_rps, reading.speed_mps, reading.t_s, getattr(reading, "gnss_valid", True))
            unpack(self)
        else:
            own.update(reading)
        if not self.started:
            self._start()
        if scan:
            self._scan(observation)
            self._pack()
            if self._fast:  # guidance and control compiled (perstep.steer), as the next ordinary step
                return self._kernel_finish(reading, *kernel_steer(self._x, self._p, self._seg_route, self._seg_reroute,
                                                                  reading.shaft_rpm))
        # guidance (every step)
        dt = self.dt_s
        rerouted = len(self.reroute) > 0
        on_reroute = rerouted and not self.follow_route
        guid = self.reroute_guidance if on_reroute else self.route_guidance
        psi_d = guid.update(own.east_m, own.north_m, dt)
        u_d = self.reroute_speed_mps if rerouted else self.cruise_mps
        is_heading = False
        if not on_reroute:
            psi_d, u_d, is_heading = self._goal_approach(psi_d, u_d)
        if self.on_chart and self.config.crab_compensation:
            crab = self._crab()
            if not is_heading:
                psi_d = wrap_angle(psi_d - crab, 0.0)
        self.guidance_heading_rad = psi_d
        self.desired_speed_mps = u_d
        # control (every step)
        speed = own.speed_mps
        autopilot = self.autopilot
        rudder = autopilot.update(psi_d, own.heading_rad, own.yaw_rate_rps, speed, dt, float(reading.shaft_rpm))
        # the reported desired heading is the autopilot's reference (second-order model, feasible) heading
        self.desired_heading_rad = autopilot.psi_ref
        rpm = self.speed_ctl.update(u_d, speed, dt)
        self._pack()
        return Command(rudder, rpm)

    def quiet_kernel(self) -> tuple[int, np.ndarray] | None:
        """The compiled form of the quiet steps (``pytest_mass.interfaces.QuietSteps``): the address of
        ``perstep.quiet_step`` and its state, when the next ordinary step would run the per-step kernel anyway and
        no subclass changes ``step``, ``telemetry`` or ``_kernel_step``; else None. The state holds the kernel's
        arrays (``_x`` is a view of it; ``_p`` and the segment tables are copied in when they change)."""
        if not (self._fast and self._quiet_ok):
            return None
        q, of = self._quiet, self._quiet_of
        if of[0] is not self._p or of[1] is not self._seg_route or of[2] is not self._seg_reroute:
            head = np.array((N_STATE, len(self._p), len(self._seg_route), len(self._seg_reroute)), float)
            q = self._quiet = np.concatenate((head, np.zeros(Q_HEADER - len(head)), self._x, self._p,
                                              self._seg_route.ravel(), self._seg_reroute.ravel()))
            self._x = q[Q_HEADER:Q_HEADER + N_STATE]
            self._quiet_of = (self._p, self._seg_route, self._seg_reroute)
        f = self.fusion
        q[Q_TARGETS:Q_HEADER] = (bool(f.targets), self._last_scan_s, self.scan_period_s, f._last_tick_s,
                                 self.guidance_heading_rad, self.desired_heading_rad, self.desired_speed_mps)
        return quiet_step.address, q

    def quiet_done(self, t_s: float) -> None:
        """After quiet steps: what :meth:`_kernel_step` leaves besides ``_x`` (which the kernel changed in place)."""
        q = self._quiet
        self.guidance_heading_rad, self.desired_heading_rad, self.desired_speed_mps = q[Q_GUIDANCE:Q_HEADER].tolist()
        self.t_s = float(t_s)
        self.tracks_updated = False

    def telemetry(self) -> Telemetry:
        x = self._x  # the own-ship estimate after either kind of step
        return Telemetry(self.desired_heading_rad, self.desired_speed_mps, self.ca_active, x[0:2].copy(), x.item(HDG),
                         self.tracks, self.tracks_updated, self.global_path, self.reroute, self.visibility.restricted)

    # --------------------------------------------------------------------------------- internals
    def _start(self) -> None:
        own = self.own
        start = np.array((own.east_m, own.north_m))
        self.global_path = self.planner.plan(start, self.goal)
        if self.planner.lane_offset_m > 0.0:
            self.route_guidance.lookahead_m = self.config.lane_lookahead_m
        self.route_guidance.set_path([tuple(p) for p in self.global_path])
        self.autopilot.reset(own.heading_rad)
        self.started = True
        self._p = params(self)

    def _crab(self) -> float:
        """Low-passed crab angle ``beta = COG - heading`` (drift by current and wind).

        Subtracting it from the LOS course turns the path-following course into a heading
        (course control with crab-angle compensation; Fossen 2021, 12.4.3), so a cross current
        in a channel is compensated at once instead of by the slow ILOS integral.
        """
        own = self.own
        cfg = self.config
        if own.speed_mps < 1.0 or math.hypot(own.v_east_mps, own.v_north_mps) < 1.0:
            return self.crab_rad
        cog = math.atan2(own.v_east_mps, own.v_north_mps)
        beta = wrap_angle(cog - own.heading_rad)
        self._crab_n += 1
        a = max(self.dt_s / cfg.crab_time_constant_s, 1.0 / self._crab_n)  # running mean at first
        self.crab_rad += a * (beta - self.crab_rad)
        lim = cfg.crab_limit_rad
        self.crab_rad = max(-lim, min(lim, self.crab_rad))
        return self.crab_rad

    def turning_radius_m(self, speed_mps: float) -> float:
        """Radius the ship turns on under the autopilot: its speed-scheduled reference-rate limit or the rudder limit."""
        u = max(speed_mps, 0.0)
        return max(u / self.autopilot.turn_rate_limit(u), self.config.turn_radius_min_m)

    def _goal_approach(self, psi_d: float, u_d: float) -> tuple[float, float, bool]:
        """Final approach to the goal without orbiting it; returns (angle, speed, angle is a heading).

        Method: inside ``approach_distance_m``, a ship that is off its route by more than half
        the goal radius (it comes back beside the goal after an avoidance) steers for the goal
        itself (pure pursuit; on a chart only if the straight line to the goal is free with the
        hull margin) instead of following the route line past the goal. Reachability is a
        turning-circle test (the geometry of Dubins paths, Dubins 1957): with radius
        ``R = max(u / r_ref, R_min)`` the circle on the goal's side has its centre ``R`` abeam;
        a goal inside that circle cannot be reached by turning (the ship would orbit it). Then
        the ship goes at ``approach_speed_factor`` x cruise (1.0: the full-rudder radius, ~750 m
        for the S175, hardly changes with speed) and holds its heading until the
        goal lies ``reach_margin`` x R outside the circle, then turns in. Hysteresis: once turning
        in, the hold resumes only if the goal falls inside 0.8 R.
        """
        own = self.own
        ge, gn = float(self.goal[0]) - own.east_m, float(self.goal[1]) - own.north_m
        dist = math.hypot(ge, gn)
        cfg = self.config
        g = self.route_guidance
        # pursuit: past the end of the route, or off the route near the goal; sticky out to twice
        # the approach distance once started (a hold may carry the ship out of the approach zone)
        off_route = abs(g.cross_track_m) > 0.5 * self.goal_radius_m or g.finished
        if self.approach_active:
            self.approach_active = dist <= 2.0 * cfg.approach_distance_m or g.finished
        else:
            self.approach_active = (dist <= cfg.approach_distance_m and off_route) or g.finished
        if not self.approach_active or dist <= self.goal_radius_m * 0.5:
            self.approach_hold = self.approach_slow = False
            return psi_d, u_d, False
        bearing = math.atan2(ge, gn)
        psi = own.heading_rad
        rel = wrap_angle(bearing - psi)
        sig = 1.0 if rel >= 0.0 else -1.0
        u = max(own.speed_mps, 0.5)
        R = self.turning_radius_m(u)
        ce = own.east_m + sig * R * math.cos(psi)
        cn = own.north_m - sig * R * math.sin(psi)
        d_c = math.hypot(float(self.goal[0]) - ce, float(self.goal[1]) - cn)
        if self.approach_hold:
            self.approach_hold = d_c < cfg.reach_margin * R
        else:
            self.approach_hold = d_c < 0.8 * R
        if self.approach_hold:
            self.approach_slow = True
        u_slow = max(cfg.approach_speed_factor * self.cruise_mps, min(self.cruise_mps, cfg.min_steerage_speed_mps))
        u_out = min(u_d, u_slow) if self.approach_slow else u_d
        if self.approach_hold:
            return self.autopilot.psi_ref, u_out, True
        grid = self.context.occupancy if self.context is not None else None
        if grid is not None and not segment_free(grid, np.array((own.east_m, own.north_m)), self.goal,
                                                 lateral_m=self.half_beam_m):
            return psi_d, u_out, False
        return wrap_angle(bearing, 0.0), u_out, False

    def _route_course(self, pos: tuple[float, float]) -> float:
        """Course the ship would steer to resume its route from ``pos`` (pure pursuit on the path)."""
        target = self._route_point(pos)
        return wrap_angle(math.atan2(target[0] - pos[0], target[1] - pos[1]), 0.0)

    def _route_point(self, pos: tuple[float, float]) -> tuple[float, float]:
        """The point the ship would head for on resuming its route (goal, or pure pursuit on a chart)."""
        if self.context is None or self.context.occupancy is None:
            return float(self.goal[0]), float(self.goal[1])
        target, _ = _project(self.global_path, pos, self.config.rejoin_lookahead_m)
        return float(target[0]), float(target[1])

    def _scan(self, obs: Observation) -> None:
        own = self.own
        scan = obs.radar if obs.radar is not None else empty_scan(obs.t_s)  # no scan: coast on AIS
        if obs.radar is not None:
            self._last_scan_s = obs.t_s
        ve, vn = own.v_east_mps, own.v_north_mps
        self.tracker.update(scan, own.east_m, own.north_m, own.heading_rad, ve, vn, obs.t_s)
        pos = (own.east_m, own.north_m)
        chi_r = self._route_course(pos)
        route_vel = (self.cruise_mps * math.sin(chi_r), self.cruise_mps * math.cos(chi_r))
        horizon = math.hypot(self.goal[0] - pos[0], self.goal[1] - pos[1]) / max(self.cruise_mps, 0.5) \
            + self.config.goal_horizon_margin_s
        # radar tracks fused with AIS, AIS-only tracks; their x and P as stacks (copies) and, for the visibility,
        # awareness and CDCA, their scene from here (position sigma, range, bearing, CPA geometry) in the same call
        confirmed = self.fusion.fuse(self.tracker, obs.t_s, view(pos, route_vel, own.heading_rad, horizon, (ve, vn)))
        states, scene = self.fusion.states, self.fusion.scene
        polar = (scene[S_SIG], scene[S_RNG], scene[S_BRG])
        restricted = self.visibility.update(obs.t_s, confirmed, pos, polar)
        state = self.awareness.update(confirmed, pos, route_vel, own.heading_rad, horizon, (ve, vn), states, scene)
        # an active track lost (not passed) keeps CA on for a while; the reports' assessments
        active_now: set[int] = set()
        last_tcpa: dict[int, float] = {}
        ass: dict[int, tuple[float, float, float, str]] = {}
        for tid, a in state.items():
            if a.active:
                active_now.add(tid)
            last_tcpa[tid] = a.tcpa_s
            enc = a.encounter  # rule19_encounter(a.encounter, restricted)
            ass[tid] = (a.tcpa_s, a.dcpa_m, a.dcpa_sigma_m,
                        "restricted_visibility" if restricted and enc in STAND_ON else enc)
        for tid in self._active_ids - last_tcpa.keys():
            if self._last_tcpa.get(tid, -1.0) > 0.0:
                self.hold_until_s = obs.t_s + self.config.lost_track_hold_s
        self._active_ids = active_now
        self._last_tcpa = last_tcpa
        was_active = self.ca_active
        self.ca_active = self.awareness.ca_active or obs.t_s < self.hold_until_s
        self.tracks = self.fusion.reports(self.tracker, ass)
        self.tracks_updated = True
        # CDCA at the scan rate
        if self.ca_active:
            seen = [state[trk.track_id] for trk in confirmed]  # the obstacles' assessments, in the tracks' order
            due = not len(self.reroute) or obs.t_s - self._last_cdca_s >= self.config.cdca_period_s - 1e-6
            if due and (len(self.reroute) or self.cdca.needs_action_of(
                    (a.active, rule19_encounter(a.encounter, restricted), a.tcpa_s, a.range_m) for a in seen)):
                obstacles = obstacle_rows(seen, states[0], polar[0], restricted)  # cdca.Obstacle's rows
                self._last_cdca_s = obs.t_s
                route_point = self._route_point(pos)
                steerage = min(self.cruise_mps, self.config.min_steerage_speed_mps)
                kw = dict(route_feasible=self._route_feasible(pos, route_point),
                          goal_m=(float(self.goal[0]), float(self.goal[1])), goal_radius_m=self.goal_radius_m)
                self.fog_slow = restricted and self._rule19e(state.values())
                prev = (self.cdca.prev_course_rad, self.cdca.prev_speed_mps)
                dec = self.cdca.decide(pos, chi_r, self.cruise_mps, obstacles, None, (ve, vn), route_point,
                                       max_speed_mps=steerage if self.fog_slow else math.inf, restricted=restricted, **kw)
                if restricted and not dec.free and not self.fog_slow and self._forward_threat(state.values()):
                    # Rule 19(e): no course at full speed avoids the close-quarters situation with a vessel
                    # forward of the beam: the minimum speed at which she can be kept on her course, where
                    # some course at that speed is free of the VOs (else the full-speed choice stands:
                    # the S175 needs minutes to slow down, and a slower ship that is still inside a VO
                    # only meets the threat later and closer, Rule 2(b))
                    after = (self.cdca.prev_course_rad, self.cdca.prev_speed_mps)
                    self.cdca.prev_course_rad, self.cdca.prev_speed_mps = prev
                    slow = self.cdca.decide(pos, chi_r, self.cruise_mps, obstacles, None, (ve, vn), route_point,
                                            max_speed_mps=steerage, restricted=True, **kw)
                    if slow.free:
                        self.fog_slow, dec = True, slow
                    else:
                        self.cdca.prev_course_rad, self.cdca.prev_speed_mps = after
                if not dec.static_ok and self.context is not None and self.context.occupancy is not None:
                    # boxed in by shoals: replan from here (once per avoidance) and follow it slowly
                    if not self.replanned:
                        self._replan(pos)
                        self.replanned = True
                    dec.follow_route = True
                speed = max(dec.speed_mps, steerage)
                self._set_reroute(pos, dec.course_rad, speed, dec.follow_route)
        elif was_active:
            self._end_avoidance(pos)
        self.ca_log.append((obs.t_s, self.ca_active))

    @staticmethod
    def _forward_threat(assessments) -> bool:
        """An active threat forward of the beam (relative bearing below 90 deg) before her CPA."""
        return any(a.active and abs(a.beta_rad) < math.pi / 2 and a.tcpa_now_s > 0.0 for a in assessments)

    def _rule19e(self, assessments) -> bool:
        """Rule 19(e), the fog-signal clause: an active threat forward of the beam, before her CPA, inside
        ``fog_signal_range_m``, while a risk of collision has not been ruled out (the CPA with the actual
        own velocity, less ``k_sigma`` sigma, is inside ``d_safe_m``). The clause "cannot avoid a
        close-quarters situation" is applied in :meth:`_scan` (no VO-free course at full speed).

        The harness has no sound signals; "hears apparently forward of her beam the fog signal" is
        read as "a vessel forward of the beam inside the audibility range of a whistle" (COLREG
        Annex III 1(c): 1.5 NM for a vessel of 75-200 m). That reading is off by default
        (``fog_signal_range_m`` = 0): with the IMAZU geometry (targets 1.3-2.7 NM off at the start) it
        slowed the own ship to steerage way in almost every fog encounter (docs/SENSORS.md)."""
        cfg = self.config
        if cfg.fog_signal_range_m <= 0.0:
            return False
        k, d_safe = cfg.awareness.k_sigma, cfg.awareness.d_safe_m
        return any(a.active and abs(a.beta_rad) < math.pi / 2 and a.tcpa_now_s > 0.0
                   and a.range_m < cfg.fog_signal_range_m and a.dcpa_now_m - k * a.dcpa_sigma_m < d_safe
                   for a in assessments)

    def _route_feasible(self, pos: tuple[float, float], route_point: tuple[float, float]) -> bool:
        """On a chart: following the route from ``pos`` is known to be shoal-free.

        The route itself was checked with the hull margin when planned; the ship is on it (within
        ``route_near_m``) or the straight line to the pure-pursuit point is free with the margin.
        """
        grid = self.context.occupancy if self.context is not None else None
        if grid is None or len(self.global_path) < 2:
            return False
        _, _, dist = _project_dist(self.global_path, pos, 0.0)
        return dist <= self.config.route_near_m or segment_free(grid, np.array(pos), np.array(route_point),
                                                                lateral_m=self.half_beam_m)

    def _replan(self, pos: tuple[float, float]) -> None:
        try:
            path = self.planner.plan(np.array(pos), self.goal)
        except ValueError:
            return
        self.global_path = path
        self.route_guidance.set_path([tuple(p) for p in path])

    def _set_reroute(self, pos: tuple[float, float], course_rad: float, speed_mps: float,
                     follow_route: bool = False) -> None:
        if follow_route:
            # avoidance by speed on the route (a lane in a channel): the route guidance keeps
            # steering; reroute_m shows the route ahead for the record
            if not (self.follow_route and len(self.reroute) and speed_mps == self.reroute_speed_mps):
                self.reroute = np.array([pos, self._route_point(pos)])
            self.follow_route = True
            self.reroute_course_rad = course_rad
            self.reroute_speed_mps = speed_mps
            return
        prev = self.reroute_course_rad
        if prev is not None and len(self.reroute) and not self.follow_route and speed_mps == self.reroute_speed_mps \
                and abs(wrap_angle(course_rad - prev)) < math.radians(self.config.reroute_replace_deg):
            return
        self.follow_route = False
        L = self.config.reroute_length_m
        self.reroute = np.array([pos, (pos[0] + L * math.sin(course_rad), pos[1] + L * math.cos(course_rad))])
        self.reroute_guidance.set_path([tuple(p) for p in self.reroute])
        self.reroute_course_rad = course_rad
        self.reroute_speed_mps = speed_mps

    def _end_avoidance(self, pos: tuple[float, float]) -> None:
        """Return to the route: open sea straight to the goal; on a chart keep, rejoin or replan."""
        was_following = self.follow_route
        self.reroute = _EMPTY
        self.reroute_course_rad = None
        self.reroute_speed_mps = self.cruise_mps
        self.follow_route = False
        self.replanned = False
        self.cdca.reset()
        start = np.array(pos)
        if self.context is None or self.context.occupancy is None:
            path = np.array([start, self.goal])
        else:
            target, k, dist = _project_dist(self.global_path, pos, self.config.rejoin_lookahead_m)
            grid = self.context.occupancy
            if was_following and dist <= self.config.route_near_m:
                return  # still on the route (the lane): nothing to rejoin
            if segment_free(grid, start, target, lateral_m=self.half_beam_m):
                path = np.vstack((start, target, self.global_path[k + 1:]))
            else:
                try:
                    path = self.planner.plan(start, self.goal)
                except ValueError:
                    path = np.vstack((start, self.global_path[k + 1:]))
        self.global_path = path
        self.route_guidance.set_path([tuple(p) for p in path])
