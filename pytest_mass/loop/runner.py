"""The closed loop of one run, and nothing else.

Per step: truth -> sensors (own-ship navigation every step, radar at its scan rate) ->
``stack.step(observation)`` -> command -> the ship's step, which returns the next step's truth in the
same kernel call (``S175.kernel_calls``) and records the trace's own-ship columns in the ship's buffer
(copied into the trace at the end; the GNSS column comes from the fixes, :meth:`SensorSuite.record`).
Truth reaches only the sensors and the :class:`~pytest_mass.trace.Trace` (for the judge and the
recorder); the stack sees observations.
Target ships follow scripted motion, precomputed for the whole run in one vectorised call. The run
ends at ``duration_s`` or as soon as the own ship is within ``goal_radius_m`` of its goal.

Randomness: one ``numpy.random.SeedSequence(seed)`` spawns independent generators for the
environment, the radar and the own-ship sensors, then two more for the AIS receiver and the lookout
(:mod:`pytest_mass.loop.sensing`, the per-step sensor suite), so the same seed gives bit-identical runs.

The stack contract is checked at the seam every step (cheaply: ``isinstance`` and ``math.isfinite``
on two floats): a ``step`` that returns anything but a :class:`~pytest_mass.interfaces.Command` with
finite floats, or a ``telemetry()`` that is not a :class:`~pytest_mass.interfaces.Telemetry`, ends
the run with a :class:`StackContractError` naming the stack, the method, the simulated time and what
came back. A wall-clock limit (``timeout_s``) ends a hung run with :class:`RunTimeout`: on POSIX, in
the main thread (also in pytest-xdist workers), ``SIGALRM`` (``signal.setitimer``) raises it in the
middle of whatever runs, even a ``step`` that never returns (``time.sleep``, a Python loop); elsewhere
a timer thread sets a flag checked every step, which stops slow stacks but not one that never
returns. Code that never releases the GIL nor returns to the interpreter (a C extension or numba
kernel looping forever) cannot be interrupted by either. Both errors keep the steps that ran.
Time spent by numba compiling or loading its cache (under its global compiler lock, timed by its
``numba:compiler_lock`` event) does not count, and the alarm never interrupts it: an exception raised
inside numba's compiler leaves numba broken for the rest of the process (every later compilation
fails with ``KeyError: duplicate registration``), and on a clean clone the first run of a process
compiles the kernels for seconds.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from dataclasses import replace
from math import hypot, isfinite
from operator import attrgetter
from typing import Any, NamedTuple

import numpy as np

from pytest_mass.interfaces import (
    Command,
    Observation,
    OccupancyGrid,
    ScenarioContext,
    ShipParticulars,
    Stack,
    Telemetry,
)
from pytest_mass.loop.quiet import BAD_COMMAND, GOAL, SHIP_ERROR, QuietLoop
from pytest_mass.loop.sensing import SensorSuite
from pytest_mass.scenario.schema import Scenario
from pytest_mass.sensors.radar import RadarScan
from pytest_mass.sensors.radar_profile import RadarProfile
from pytest_mass.trace import Trace
from pytest_mass.world.chart import load_port
from pytest_mass.world.environment import Environment
from pytest_mass.world.s175 import S175, S175_PARTICULARS
from pytest_mass.world.s175_kernels import (
    REC_EAST,
    REC_HEADING,
    REC_NORTH,
    REC_R,
    REC_ROLL,
    REC_RPM,
    REC_RUDDER,
    REC_U,
)
from pytest_mass.world.targets import ScriptedTarget
from pytest_mass.world.weather import Weather


def stack_name(stack: Any) -> str:
    """``module:Class`` of a stack object, for messages."""
    cls = type(stack)
    return f"{cls.__module__}:{cls.__qualname__}"


def _shown(value: Any) -> str:
    text = repr(value)
    return f"{type(value).__name__} {text[:117] + '...' if len(text) > 120 else text}"


class StackContractError(Exception):
    """The stack under test broke the ``Stack`` protocol at run time (one line: stack, method, time, value)."""

    def __init__(self, stack: Any, method: str, t_s: float, value: Any, expected: str) -> None:
        super().__init__(f"stack {stack_name(stack)}: {method}() at t = {t_s:.1f} s (simulated) returned "
                         f"{_shown(value)}; expected {expected}")


class RunTimeout(Exception):
    """A run exceeded its wall-clock limit (``--mass-timeout``)."""

    def __init__(self, limit_s: float, stack: Any = None, where: str = "", t_s: float | None = None) -> None:
        self.limit_s = limit_s
        at = f" in {where}" if where else ""
        when = f" at t = {t_s:.1f} s (simulated)" if t_s is not None else ""
        who = f"stack {stack_name(stack)}: " if stack is not None else ""
        super().__init__(f"{who}the run exceeded the wall-clock limit of {limit_s:g} s (--mass-timeout){at}{when}")


_COMPILER_LOCK_TIMER: Any = None


def _numba_compile_s() -> float:
    """Seconds this process has spent in numba's compiler lock (compiling or loading cached kernels)."""
    global _COMPILER_LOCK_TIMER
    if _COMPILER_LOCK_TIMER is None:
        from numba.core import event

        _COMPILER_LOCK_TIMER = event.TimingListener()
        event.register("numba:compiler_lock", _COMPILER_LOCK_TIMER)
    return _COMPILER_LOCK_TIMER.duration if _COMPILER_LOCK_TIMER.done else 0.0


class _Watchdog:
    """The wall-clock limit of one run (see the module docstring): SIGALRM when possible, else a flag."""

    def __init__(self, limit_s: float | None) -> None:
        self.limit_s = limit_s
        self.expired = False
        self._mode = ""
        if limit_s is None or not limit_s > 0:
            return
        if hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread():
            self._compile0_s = _numba_compile_s()
            self._old_handler = signal.signal(signal.SIGALRM, self._on_alarm)
            self._old_timer = signal.setitimer(signal.ITIMER_REAL, limit_s)
            self._t0 = time.monotonic()
            self._mode = "signal"
        else:
            self._timer = threading.Timer(limit_s, self._expire)
            self._timer.daemon = True
            self._timer.start()
            self._mode = "flag"

    def _expire(self) -> None:
        self.expired = True

    def _on_alarm(self, signum: int, frame: Any) -> None:
        if not self._mode:
            return
        from numba.core.compiler_lock import global_compiler_lock

        # the run's own time: wall time less numba's compiling; never raise inside the compiler
        left = (self.limit_s or 0.0) - (time.monotonic() - self._t0 - (_numba_compile_s() - self._compile0_s))
        if global_compiler_lock.is_locked() or left > 0.0:
            signal.setitimer(signal.ITIMER_REAL, max(left, 0.05))
            return
        self.expired = True
        raise RunTimeout(self.limit_s or 0.0)

    def cancel(self) -> None:
        mode, self._mode = self._mode, ""
        if mode == "signal":
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self._old_handler if self._old_handler is not None else signal.SIG_DFL)
            remaining = self._old_timer[0] - (time.monotonic() - self._t0)
            if self._old_timer[0] > 0:  # someone else's alarm (e.g. pytest-timeout) keeps running
                signal.setitimer(signal.ITIMER_REAL, max(remaining, 1e-3), self._old_timer[1])
        elif mode == "flag":
            self._timer.cancel()


class RunCrashed(Exception):
    """The closed loop raised at ``t_s``; ``trace`` holds every step up to the crash."""

    def __init__(self, trace: Trace, t_s: float) -> None:
        super().__init__(f"the run crashed at t = {t_s:.1f} s")
        self.trace = trace
        self.t_s = t_s


def simulate(scenario: Scenario, weather: Weather, radar_profile: RadarProfile, seed: int, stack: Stack,
             timeout_s: float | None = None) -> Trace:
    """Run one scenario in closed loop with ``stack`` and return its trace (``timeout_s``: wall-clock limit)."""
    dt = scenario.dt_s
    n_max = int(math.floor(scenario.duration_s / dt + 1e-9)) + 1
    own = scenario.own_ship
    draft = own.draft_m if own.draft_m is not None else S175_PARTICULARS.draft_m
    chart, ship, tr, suite, context = _build(scenario, weather, radar_profile, seed, n_max, draft)

    # local aliases of the per-step buffers (filled in place; the hot loop avoids attribute lookups); the
    # harness's own floats and bools through memoryviews (cheaper stores), the stack's values through NumPy
    stack_pos, des_hdg, des_spd, ca = tr.stack_position_m, tr.desired_heading_rad, tr.desired_speed_mps, tr.ca_active
    sog, depth, rud_cmd, rpm_cmd, restricted = (memoryview(x) for x in (
        tr.own_sog_mps, tr.depth_m, tr.rudder_cmd_rad, tr.shaft_cmd_rpm, tr.stack_restricted_visibility))
    scans: list[RadarScan] = suite.scans
    trk_cols = TrackColumns()
    last_global = last_reroute = None
    # plan changes as times and waypoints, zipped into the trace at the end (no tuple per change: a stack that
    # makes a new array every step would otherwise fill the collector's young generation with them)
    plans: tuple[list[float], list[np.ndarray], list[float], list[np.ndarray]] = ([], [], [], [])
    global_t, global_wp, reroute_t, reroute_wp = (x.append for x in plans)
    goal = own.goal_m
    goal_r2 = own.goal_radius_m**2

    n, i, t, resume = n_max, -1, 0.0, 0  # resume: the quiet-step kernel has done the steps before this one
    where = "reset"
    obs: Observation | None = None
    # one kernel call per step advances the ship and reads (and records) its new state
    nav_now, advance = ship.kernel_calls()
    observe, depth_at, open_sea, inf = suite.observe, chart.depth_at, chart.is_open_sea, math.inf
    goal_e, goal_n = goal[0], goal[1]
    dog = _Watchdog(timeout_s)
    try:
        nav = nav_now()
        stack.reset(context)
        quiet = QuietLoop.for_run(stack, suite, ship, tr, open_sea, dt, goal, goal_r2)
        for i in range(n_max):
            if i < resume:
                continue
            t = i * dt
            if quiet is not None and i:  # quiet steps in one kernel call, up to the next event (loop/quiet.py)
                resume, why, nav = quiet.run(i, nav, n_max)
                if why == GOAL:
                    n = resume
                    break
                if why in (BAD_COMMAND, SHIP_ERROR):  # step resume was done: raise as the Python step would
                    i, t, obs = resume, resume * dt, _Observed(resume * dt)
                    _raise_quiet_stop(why, quiet.command, stack, ship, t)
                if resume > i:
                    continue
            _, e, nn, h, vn, ve, cog, u_i, r_i, roll_i, rud_i, rpm_i = nav
            sog[i] = s = hypot(vn, ve)
            depth[i] = d = inf if open_sea else depth_at(e, nn)
            obs = observe(i, t, e, nn, h, s, cog, r_i, u_i, rud_i, rpm_i, roll_i)
            where = "step"
            cmd = stack.step(obs)
            where = "telemetry"
            tel = stack.telemetry()
            where = "the world"
            if dog.expired:
                raise RunTimeout(dog.limit_s or 0.0)
            # the seam's contract check (_checked) with its common case first: a Command of two finite floats
            if type(cmd) is Command and type(tel) is Telemetry:
                rud_c, rpm_c = cmd.rudder_rad, cmd.shaft_rpm
                if not (type(rud_c) is float and type(rpm_c) is float and isfinite(rud_c) and isfinite(rpm_c)):
                    rud_c, rpm_c = _checked(stack, t, cmd, tel)
            else:
                rud_c, rpm_c = _checked(stack, t, cmd, tel)
            rud_cmd[i] = rud_c
            rpm_cmd[i] = rpm_c
            des_hdg[i] = tel.desired_heading_rad
            des_spd[i] = tel.desired_speed_mps
            ca[i] = tel.ca_active
            stack_pos[i] = tel.own_position_m
            restricted[i] = getattr(tel, "restricted_visibility", False) is True
            if tel.tracks_updated:
                trk_cols.add(t, tel.tracks)
            if tel.global_path_m is not last_global:
                last_global = _plan_change(tel.global_path_m, t, global_t, global_wp)
            if tel.reroute_m is not last_reroute:
                last_reroute = _plan_change(tel.reroute_m, t, reroute_t, reroute_wp)
            if (e - goal_e) ** 2 + (nn - goal_n) ** 2 <= goal_r2:
                n = i + 1
                break
            nav = advance(rud_c, rpm_c, t, d)
            if nav[0]:
                ship.raise_step_error(rud_c, rpm_c, t, d)
    except Exception as exc:  # a crash (in the stack under test or the world) keeps what ran
        dog.cancel()
        _reraise_interrupt(exc)
        if isinstance(exc, RunTimeout):
            exc = RunTimeout(exc.limit_s, stack, where, t)
        observed = i + 1 if obs is not None and obs.t_s == t else i  # the steps whose observation was made
        raise RunCrashed(suite.record(_finish(tr, i + 1, draft, scans, trk_cols, ship.record, plans), observed), t) from exc
    finally:
        dog.cancel()
    return suite.record(_finish(tr, n, draft, scans, trk_cols, ship.record, plans))


def _reraise_interrupt(exc: BaseException) -> None:
    """Raise the KeyboardInterrupt (Ctrl-C, or SIGTERM through report/session.py) behind ``exc``, if any: one
    that lands while a numba kernel's result is being boxed (its dtype is unpickled in Python) comes out as
    a ``SystemError`` ("returned a result with an exception set") whose cause it is; it is an interrupt of
    the session, not a crash of the run."""
    seen = exc
    for _ in range(8):
        seen = seen.__cause__ or seen.__context__
        if seen is None:
            return
        if isinstance(seen, KeyboardInterrupt):
            raise seen


class _Observed(NamedTuple):
    """What the crash bookkeeping reads of the last observation (``t_s``) after a quiet step."""

    t_s: float


def _raise_quiet_stop(why: int, command: tuple[float, float], stack: Stack, ship: S175, t: float) -> None:
    """Raise what the Python step would have raised at ``t`` for a quiet-step stop ``why`` (``BAD_COMMAND``:
    the seam's contract error; ``SHIP_ERROR``: the ship's step error, in open sea)."""
    if why == SHIP_ERROR:
        ship.raise_step_error(command[0], command[1], t, math.inf)
    raise StackContractError(stack, "step", t, Command(*command), _COMMAND)


def _plan_change(path: Any, t: float, append_t: Any, append_wp: Any) -> Any:
    """Record a plan change at ``t`` (the time and the waypoints, ``_waypoints``; an empty array as
    ``_NO_WAYPOINTS``) and return ``path`` (the runner compares the next step's plan with it by identity)."""
    append_t(t)
    append_wp(_NO_WAYPOINTS if type(path) is np.ndarray and not path.size else _waypoints(path))
    return path

_NO_WAYPOINTS = np.zeros((0, 2))
"""The recorded form of every empty plan (shared: an empty array has nothing to change)."""


def _waypoints(path: Any) -> np.ndarray:
    """A plan as the trace records it: a (P, 2) float copy (the runner records an empty array as
    ``_NO_WAYPOINTS`` without calling this)."""
    return np.array(path, float).reshape(-1, 2)


def _build(scenario: Scenario, weather: Weather, radar_profile: RadarProfile, seed: int, n_max: int, draft: float
           ) -> tuple[Any, S175, Trace, SensorSuite, ScenarioContext]:
    """The world of one run: the local chart, the own ship, the trace, the sensor suite and the stack's context."""
    root_ss = np.random.SeedSequence(seed)
    env_ss, radar_ss, sens_ss = root_ss.spawn(3)
    own = scenario.own_ship
    chart = load_port(scenario.port).local(*(scenario.origin or (0.0, 0.0)))
    occupancy = chart.occupancy(draft, own.min_ukc_m)
    # the ship records its own-ship columns of the trace in its kernel buffer (copied in by _finish)
    ship = S175(name="own_ship", position_m=own.position_m, heading_rad=math.radians(own.heading_deg),
                speed_mps=own.speed_mps, draft_m=draft, dt_s=scenario.dt_s,
                environment=Environment(weather, np.random.default_rng(env_ss)), record_steps=n_max)
    tr = _trace_with_targets(scenario, n_max, draft)
    # radar, own-ship sensors, AIS and lookout (their generators spawned after the existing ones), faults
    suite = SensorSuite(scenario, weather, radar_profile, tr, chart.line_of_sight, (radar_ss, sens_ss, *root_ss.spawn(2)))
    suite.follow_own_ship(ship.record_rows)  # an AIS transmission is then no step of its own (the same reports)
    context = replace(_context(scenario, draft, occupancy, radar_profile, seed),
                      ais_receiver=suite.ais is not None, lookout=suite.lookout is not None)
    return chart, ship, tr, suite, context


_REAL = (float, int, np.floating, np.integer)
_COMMAND = "a pytest_mass.interfaces.Command with finite float rudder_rad and shaft_rpm"


def _checked(stack: Stack, t: float, cmd: Any, tel: Any) -> tuple[float, float]:
    """The command's rudder and shaft demand as floats, after the per-step contract check of the seam."""
    if not isinstance(cmd, Command):
        raise StackContractError(stack, "step", t, cmd, _COMMAND)
    rud, rpm = cmd.rudder_rad, cmd.shaft_rpm
    if not (isinstance(rud, _REAL) and isinstance(rpm, _REAL) and math.isfinite(rud) and math.isfinite(rpm)):
        raise StackContractError(stack, "step", t, cmd, _COMMAND)
    if not isinstance(tel, Telemetry):
        raise StackContractError(stack, "telemetry", t, tel, "a pytest_mass.interfaces.Telemetry")
    return float(rud), float(rpm)


def _trace_with_targets(scenario: Scenario, n_max: int, draft: float) -> Trace:
    """A preallocated trace of ``n_max`` steps with the scripted targets' whole run filled in."""
    p = S175_PARTICULARS
    k = len(scenario.targets)
    tr = Trace.preallocate(np.arange(n_max) * scenario.dt_s, [t.id for t in scenario.targets],
                           target_length_m=np.array([t.hull_m[0] for t in scenario.targets], float).reshape(k),
                           target_beam_m=np.array([t.hull_m[1] for t in scenario.targets], float).reshape(k),
                           own_length_m=float(p.length_m), own_beam_m=float(p.beam_m), own_draft_m=float(draft))
    for j, ts in enumerate(scenario.targets):
        tgt = ScriptedTarget(ts.id, ts.position_m, math.radians(ts.heading_deg), ts.speed_mps,
                             waypoints_m=list(ts.waypoints_m) or None, length_m=ts.hull_m[0], beam_m=ts.hull_m[1])
        tr.target_position_m[j], tr.target_heading_rad[j], tr.target_speed_mps[j] = tgt.trajectory(tr.t_s)
    return tr


def _context(scenario: Scenario, draft: float, occupancy: OccupancyGrid, radar_profile: RadarProfile, seed: int) -> ScenarioContext:
    """What the stack is told once, at reset: the mission, its own ship, the chart and the radar's rate."""
    p, own = S175_PARTICULARS, scenario.own_ship
    particulars = ShipParticulars(length_m=p.length_m, beam_m=p.beam_m, draft_m=draft,
                                  max_rudder_rad=p.max_rudder_rad, max_rudder_rate_rps=p.max_rudder_rate_rps,
                                  max_shaft_rpm=p.max_shaft_rpm, max_speed_mps=p.max_speed_mps)
    return ScenarioContext(
        name=scenario.name, dt_s=scenario.dt_s, duration_s=scenario.duration_s, goal_m=np.array(own.goal_m, float),
        goal_radius_m=own.goal_radius_m, cruise_speed_mps=own.speed_mps, own_ship=particulars,
        min_ukc_m=own.min_ukc_m, occupancy=occupancy, radar_scan_period_s=radar_profile.scan_period_s,
        radar_max_range_m=radar_profile.max_range_m, seed=seed)


def _finish(tr: Trace, n: int, draft: float, scans: list[RadarScan], tracks: TrackColumns, own: np.ndarray,
            plans: tuple[list, list, list, list]) -> Trace:
    """Cut the trace to the ``n`` steps that ran, fill in the own ship's recorded columns (``own``: the
    S175's record, at least ``n`` rows) and add the plans (times and waypoints of the global paths, then
    of the reroutes), detections and track samples."""
    tr.global_paths.extend(zip(plans[0], plans[1], strict=True))
    tr.reroutes.extend(zip(plans[2], plans[3], strict=True))
    rec = own[:n]
    tr.own_position_m[:n, 0] = rec[:, REC_EAST]
    tr.own_position_m[:n, 1] = rec[:, REC_NORTH]
    for col, name in ((REC_HEADING, "own_heading_rad"), (REC_U, "own_u_mps"), (REC_R, "own_yaw_rate_rps"),
                      (REC_ROLL, "own_roll_rad"), (REC_RUDDER, "rudder_rad"), (REC_RPM, "shaft_rpm")):
        getattr(tr, name)[:n] = rec[:, col]
    tr.ukc_m[:] = tr.depth_m - draft
    tr = tr.cut(n)
    _add_detections(tr, scans)
    tracks.add_to(tr)
    return tr


def _add_detections(tr: Trace, scans: list[RadarScan]) -> None:
    """Concatenate the scans' detections into the trace's flat detection arrays."""
    if not scans:
        return
    dets = [s.detections for s in scans]
    tr.scan_t_s = np.array([d.t_s for d in dets], float)
    tr.det_t_s = np.concatenate([np.full(len(d), d.t_s) for d in dets])
    tr.det_position_m = np.concatenate([s.position_m for s in scans]).astype(float).reshape(-1, 2)
    tr.det_range_m = np.concatenate([d.range_m for d in dets])
    tr.det_bearing_rad = np.concatenate([d.bearing_rad for d in dets])
    tr.det_snr_db = np.concatenate([d.snr_db for d in dets])
    tr.det_truth_index = np.concatenate([s.truth_index for s in scans]).astype(np.int64)


_TRACK_FIELDS = attrgetter("track_id", "position_m", "velocity_mps", "covariance", "confirmed", "tcpa_s", "dcpa_m",
                           "encounter")


class TrackColumns:
    """The stack's track samples of a run (t, id, position, velocity, covariance, confirmed, TCPA, DCPA,
    encounter), one list per field: floats, ints, bools, strings and arrays are not tracked by the cycle
    collector, a tuple per sample is (25,000 of them in a 100-target run made a full collection there
    cost ~0.1 s)."""

    def __init__(self) -> None:
        self.cols: tuple[list, ...] = tuple([] for _ in range(9))

    def add(self, t_s: float, tracks: Any) -> None:
        """The samples of one telemetry's tracks at ``t_s`` (the fields read in C: one attrgetter per track,
        the rows transposed by zip; only the lists keep anything)."""
        rows = list(map(_TRACK_FIELDS, tracks))
        if rows:
            self.cols[0].extend([t_s] * len(rows))
            for col, values in zip(self.cols[1:], zip(*rows, strict=True), strict=True):
                col.extend(values)

    def add_to(self, tr: Trace) -> None:
        """The samples as the trace's track arrays (nothing when there are none)."""
        t, tid, pos, vel, cov, conf, tcpa, dcpa, enc = self.cols
        if not t:
            return
        tr.trk_t_s = np.array(t, float)
        tr.trk_id = np.array(tid, np.int64)
        tr.trk_position_m = np.array(pos, float).reshape(-1, 2)
        tr.trk_velocity_mps = np.array(vel, float).reshape(-1, 2)
        tr.trk_covariance = np.array(cov, float).reshape(-1, 4, 4)
        tr.trk_confirmed = np.array(conf, bool)
        tr.trk_tcpa_s = np.array(tcpa, float)
        tr.trk_dcpa_m = np.array(dcpa, float)
        tr.trk_encounter = np.array(enc, dtype=str)
