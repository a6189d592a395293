"""The baseline's per-step kernel (stack/perstep.py) against the Python forms it compiles, bit for bit.

Each piece on random inputs against its Python form (CPython's hypot, the angle wrap, the own-ship filter
with GNSS outages, ILOS with zero-length segments and a new path halfway, the autopilot in both reference
orders with and without feed-forward, the speed controller's map beyond its ends, the crab angle and the
goal approach on a chart and in open sea), then whole closed-loop runs with the kernel against the same
runs on the Python forms alone (every trace array identical): open sea, a port with current, crab
compensation and the final approach's line-of-sight test, and GNSS outages (dead reckoning).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from pytest_mass_baseline import perstep
from pytest_mass_baseline.baseline import BaselineStack
from pytest_mass_baseline.control import HeadingAutopilot, HeadingAutopilotConfig, SpeedController
from pytest_mass_baseline.guidance import ILOSGuidance
from pytest_mass_baseline.navigation import OwnShipFilter
from pytest_mass_baseline.planning import segment_free

import pytest_mass
from pytest_mass.interfaces import OwnShipReading, wrap_angle

REPO = Path(__file__).resolve().parents[1]
IMAZU_14 = str(REPO / "scenarios" / "imazu" / "imazu_14.yaml")
HOUSTON = str(REPO / "scenarios" / "sensors" / "houston_gnss_drift.yaml")


def _same(a: float, b: float) -> bool:
    """Equal bit for bit (NaN equal to NaN, 0.0 not equal to -0.0)."""
    return np.float64(a).tobytes() == np.float64(b).tobytes()


def test_hypot_is_cpythons_bit_for_bit():
    rng = np.random.default_rng(1)
    n = 200_000
    x = rng.normal(0.0, 1.0, n) * 10.0 ** rng.integers(-300, 300, n)
    y = rng.normal(0.0, 1.0, n) * 10.0 ** rng.integers(-300, 300, n)
    near = rng.normal(0.0, 1000.0, (n, 2))  # the scale the stack uses
    special = [(0.0, 0.0), (-0.0, 0.0), (3.0, 4.0), (5e-324, 0.0), (1e-310, 3e-310), (2.2250738585072014e-308, 1e-320),
               (1e308, 1e308), (math.inf, math.nan), (math.nan, -math.inf), (math.nan, 1.0), (1.0, 1e-20)]
    pairs = list(zip(x.tolist(), y.tolist(), strict=True)) + [tuple(p) for p in near.tolist()] + special
    bad = [(a, b) for a, b in pairs if not _same(perstep.hypot(a, b), math.hypot(a, b))]
    assert bad == []  # (numba's own math.hypot is the C library's: 537 of 100,000 such pairs differ on glibc)


def test_the_compiled_wrap_is_interfaces_wrap_angle():
    rng = np.random.default_rng(2)
    xs = np.concatenate([rng.normal(0.0, 20.0, 20_000), rng.uniform(-1e-15, 1e-15, 2000),
                         [0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -2 * math.pi, np.nextafter(2 * math.pi, 0.0)]])
    for start in (-math.pi, 0.0):
        assert all(_same(perstep._wrap(a, start), wrap_angle(a, start)) for a in xs.tolist())


def _reading(rng: np.random.Generator, t: float, outage: bool) -> OwnShipReading:
    pos = np.array([math.nan, math.nan]) if outage else rng.normal(0.0, 3000.0, 2)
    sog, cog = (math.nan, math.nan) if outage else (float(rng.uniform(0.0, 12.0)), float(rng.uniform(-7.0, 7.0)))
    return OwnShipReading(t, pos, sog, cog, float(rng.uniform(-7.0, 7.0)), float(rng.normal(0.0, 0.02)),
                          float(rng.uniform(-1.0, 12.0)), 0.0, float(rng.uniform(0.0, 120.0)), not outage)


_OWN = ("east_m", "north_m", "v_east_mps", "v_north_mps", "heading_rad", "yaw_rate_rps", "speed_mps", "t_s")


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_filter_equals_own_ship_filter_update(seed):
    rng = np.random.default_rng(seed)
    ref, X, P = OwnShipFilter(), np.zeros(perstep.N_STATE), np.zeros(perstep.MAP)
    P[perstep.K_POS:perstep.K_RATE + 1] = ref.k_pos, ref.k_vel, ref.k_psi, ref.k_rate
    X[perstep.T_S] = ref.t_s
    t = 0.0
    for _ in range(300):
        t += float(rng.choice([0.1, 0.1, 0.0, -0.1, 0.25]))  # repeated and backward stamps too
        r = _reading(rng, t, outage=bool(rng.random() < 0.3))
        if not r.gnss_valid and rng.random() < 0.3:  # a NaN fix flagged valid: dead reckoning all the same
            r.gnss_valid = True
        ref.update(r)
        perstep._filter(X, P, r.position_m[0], r.position_m[1], r.sog_mps, r.cog_rad, r.heading_rad, r.yaw_rate_rps,
                        r.speed_mps, r.t_s, r.gnss_valid)
        assert all(_same(X[i], getattr(ref, name)) for i, name in enumerate(_OWN))
        assert (X[perstep.NAV_INIT] != 0.0) == ref.initialised


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_wp=st.integers(2, 6), repeat=st.booleans())
def test_ilos_equals_ilos_guidance_update(seed, n_wp, repeat):
    rng = np.random.default_rng(seed)
    wps = [tuple(p) for p in rng.uniform(-3000.0, 3000.0, (n_wp, 2)).tolist()]
    if repeat:  # a zero-length segment somewhere
        j = int(rng.integers(1, n_wp))
        wps[j] = wps[j - 1]
    ref = ILOSGuidance(lookahead_m=float(rng.uniform(300.0, 900.0)), acceptance_radius_m=300.0)
    ref.set_path(wps)
    X, G = np.zeros(perstep.N_STATE), perstep.G_REROUTE
    X[G:G + 8] = [getattr(ref, name) for name in perstep._GUIDANCE]
    S = perstep.segments(ref)
    pos = np.array(wps[0], float) + rng.normal(0.0, 50.0, 2)
    for step in range(400):
        if step == 200:  # a new path halfway (the stack resets the state and rebuilds the table)
            ref.set_path([tuple(p) for p in rng.uniform(-3000.0, 3000.0, (n_wp, 2)).tolist()])
            X[G:G + 4] = ref.index, ref.y_int_m, ref.cross_track_m, ref.finished
            S = perstep.segments(ref)
        a = ref.update(float(pos[0]), float(pos[1]), 0.1)
        b = perstep._ilos(X, G, S, float(pos[0]), float(pos[1]), 0.1, 2.0)
        assert _same(a, b)
        assert (int(X[G]), X[G + 3] != 0.0) == (ref.index, ref.finished)
        assert _same(X[G + 1], ref.y_int_m) and _same(X[G + 2], ref.cross_track_m)
        pos += 60.0 * np.array([math.sin(a), math.cos(a)]) + rng.normal(0.0, 5.0, 2)


def _params(ap: HeadingAutopilot, sp: SpeedController, *, crab: bool = False) -> np.ndarray:
    """The kernel's parameters of an autopilot and a speed controller (the stack's part of no concern)."""

    class Own:
        k_pos = k_vel = k_psi = k_rate = 0.0

    class Stack:
        own, autopilot, speed_ctl, config = Own, ap, sp, BaselineStack().config
        goal, goal_radius_m, cruise_mps, dt_s, on_chart = (0.0, 0.0), 200.0, 10.0, 0.1, crab

    return perstep.params(Stack)


_AP = ("psi_ref", "r_ref", "a_ref", "ff_rad", "z", "rudder_rad")


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), order=st.sampled_from([1, 2]), rudder_deg=st.sampled_from([5.0, 10.0, 20.0]),
       feedforward=st.booleans())
def test_control_equals_autopilot_and_speed_controller(seed, order, rudder_deg, feedforward):
    cfg = HeadingAutopilotConfig(ref_order=order, max_rudder_rad=math.radians(rudder_deg), feedforward=feedforward)
    ap, sp = HeadingAutopilot(cfg), SpeedController()
    P, X = _params(ap, sp), np.zeros(perstep.N_STATE)
    rng = np.random.default_rng(seed)
    for _ in range(300):  # random walks through saturation, both signs, low and negative speeds
        psi_d, psi = (float(v) for v in rng.uniform(-7.0, 7.0, 2))
        r_rps, u_d = float(rng.normal(0.0, 0.02)), float(rng.choice([-1.0, 0.0, 5.0, 16.0, 17.5, rng.uniform(0, 18)]))
        speed = float(rng.choice([-1.0, 0.0, 1.5, 2.0, 6.0, rng.uniform(0.0, 20.0)]))
        rpm = float(rng.uniform(-10.0, 200.0))
        X[perstep.HDG], X[perstep.YAWR], X[perstep.SPD] = psi, r_rps, speed
        rudder = ap.update(psi_d, psi, r_rps, speed, 0.1, rpm)
        cmd = sp.update(u_d, speed, 0.1)
        got = perstep.control(X, P, psi_d, u_d, False, rpm)
        assert all(_same(a, b) for a, b in zip(got, (rudder, cmd, psi_d, ap.psi_ref), strict=True))
        state = X[perstep.PSI_REF:perstep.RUDDER + 1]
        assert all(_same(state[i], getattr(ap, name)) for i, name in
                   zip((0, 1, 2, 3, 4, 6), _AP, strict=True)) and (state[5] != 0.0) == ap.initialised
        assert _same(X[perstep.SP_Z], sp.z)


def test_feedforward_map_beyond_its_ends():
    sp = SpeedController()
    P = _params(HeadingAutopilot(), sp)
    for u in np.concatenate([np.linspace(-2.0, 20.0, 2201), [0.0, 2.0, 16.0, -0.0]]).tolist():
        assert _same(perstep.feedforward_rpm(P, u), sp.feedforward_rpm(u))


def _started_stack(case: str) -> BaselineStack:
    """A baseline stack reset and started on ``case`` (a short run of it)."""
    data = yaml.safe_load(Path(case).read_text(encoding="utf-8"))
    data["duration_s"], data["faults"] = 1.0, []
    stack = BaselineStack()
    pytest_mass.run(pytest_mass.load_scenario(data), stack=stack)
    return stack


@pytest.mark.parametrize("case", [IMAZU_14, HOUSTON])
def test_goal_approach_and_crab_equal_the_stacks_methods(case):
    stack = _started_stack(case)
    P, goal = stack._p, stack.goal
    rng = np.random.default_rng(7)
    own, g = stack.own, stack.route_guidance
    seen = {"line": 0, "hold": 0, "active": 0, "crab": 0}
    for k in range(2000 if stack.context.occupancy is None else 400):  # in and out of the approach zone and circle
        own.east_m, own.north_m = (goal + rng.normal(0.0, 1500.0, 2)).tolist()
        own.heading_rad, own.speed_mps = float(rng.uniform(0.0, 2 * math.pi)), float(rng.uniform(-1.0, 12.0))
        own.v_east_mps, own.v_north_mps = (float(v) for v in rng.normal(0.0, 4.0, 2))
        g.cross_track_m, g.finished = float(rng.normal(0.0, 200.0)), bool(rng.random() < 0.1)
        if k % 7 == 0:
            stack.approach_active, stack.approach_hold, stack.approach_slow = (bool(v) for v in rng.random(3) < 0.5)
        stack.autopilot.psi_ref = float(rng.uniform(0.0, 2 * math.pi))
        perstep.pack(stack)
        X = stack._x
        psi_d, u_d = float(rng.uniform(0.0, 2 * math.pi)), float(rng.uniform(3.0, 11.0))
        a, b, heading, test_line, psi_goal = perstep._goal_approach(X, P, psi_d, u_d)
        seen["line"] += test_line
        seen["hold"] += heading
        seen["active"] += X[perstep.APP_ACTIVE] != 0.0
        if test_line:
            free = segment_free(stack.context.occupancy, X[0:2].copy(), goal, lateral_m=stack.half_beam_m)
            a = psi_goal if free else a
        want = stack._goal_approach(psi_d, u_d)
        assert _same(a, want[0]) and _same(b, want[1]) and heading == want[2]
        assert [X[i] != 0.0 for i in (perstep.APP_ACTIVE, perstep.APP_HOLD, perstep.APP_SLOW)] == [
            stack.approach_active, stack.approach_hold, stack.approach_slow]
        assert _same(perstep._crab(X, P), stack._crab())
        assert _same(X[perstep.CRAB], stack.crab_rad) and X[perstep.CRAB_N] == stack._crab_n
        seen["crab"] += stack.crab_rad != 0.0
    assert seen["hold"] and seen["active"] and seen["crab"]  # every branch taken
    assert bool(seen["line"]) == (stack.context.occupancy is not None)


class PythonOnly(BaselineStack):
    """The baseline on its Python forms alone: the kernel never runs."""

    def _pack(self) -> None:
        super()._pack()
        self._fast = False


def _outages(case: str, weather: str | None = None) -> dict:
    data = yaml.safe_load(Path(case).read_text(encoding="utf-8"))
    data["faults"] = list(data.get("faults") or []) + [
        {"kind": "gnss_outage", "start_s": 200, "end_s": 320}, {"kind": "gnss_outage", "start_s": 600, "end_s": 610}]
    if weather:
        data["weather"] = weather
    return data


@pytest.mark.parametrize("case", [IMAZU_14, "outages", "houston_outages"])
def test_whole_runs_with_the_kernel_equal_the_python_forms(case):
    """Every trace array of a run with the kernel equals the run on the Python forms alone."""
    if case == "outages":
        case = pytest_mass.load_scenario(_outages(IMAZU_14, "moderate"))
    elif case == "houston_outages":  # a port: current, crab compensation, the approach's line-of-sight test
        case = pytest_mass.load_scenario(_outages(HOUSTON))
    fast, slow = pytest_mass.run(case), pytest_mass.run(case, stack=PythonOnly)
    assert len(fast.trace.t_s) == len(slow.trace.t_s)
    for name in ("own_position_m", "rudder_cmd_rad", "shaft_cmd_rpm", "desired_heading_rad", "desired_speed_mps",
                 "stack_position_m", "ca_active"):
        assert getattr(fast.trace, name).tobytes() == getattr(slow.trace, name).tobytes(), name
    assert repr(sorted(fast.pis.items())) == repr(sorted(slow.pis.items()))


def test_a_subclass_with_its_own_goal_approach_runs_on_the_python_forms():
    """The kernel compiles the stock methods: a stack that overrides one of them never runs it."""
    calls = []

    class OwnApproach(BaselineStack):
        def _goal_approach(self, psi_d, u_d):  # noqa: ANN001, ANN202
            calls.append(self.t_s)
            return super()._goal_approach(psi_d, u_d)

    data = yaml.safe_load(Path(IMAZU_14).read_text(encoding="utf-8"))
    data["duration_s"] = 12.0  # before the avoidance (on a reroute there is no goal approach)
    stack, stock = OwnApproach(), BaselineStack()
    sc = pytest_mass.load_scenario(data)
    mine, ref = pytest_mass.run(sc, stack=stack), pytest_mass.run(sc, stack=stock)
    assert len(calls) == len(mine.trace.t_s) and not stack._fast and stock._fast
    assert mine.trace.rudder_cmd_rad.tobytes() == ref.trace.rudder_cmd_rad.tobytes()
