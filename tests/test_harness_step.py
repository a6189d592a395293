"""The harness's per-step forms (issue 19) against the forms they replace, bit for bit.

The runner advances the own ship and reads its new state in one kernel call (``S175.kernel_calls``,
``S175.advance``), the ship records the trace's own-ship columns in its kernel buffer, the own-ship
sensors draw their noise pre-multiplied by the sigmas, and the trace's GNSS column is filled in from
the fixes at the end. Each is checked against the former form (written out here as the oracle) on
random inputs, and whole runs against a replay of the ship with the public ``step`` and properties.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from _factories import env_weather, short_scenario
from hypothesis import given, settings
from hypothesis import strategies as st

import pytest_mass
from pytest_mass.errors import SimulationError
from pytest_mass.interfaces import Command, OwnShipReading, Telemetry, wrap_angle
from pytest_mass.loop import runner
from pytest_mass.sensors.own_ship import OwnSensorConfig, OwnShipSensors
from pytest_mass.sensors.radar_profile import RADAR
from pytest_mass.world.environment import ES_VC_E, ES_VC_N, Environment
from pytest_mass.world.s175 import S175
from pytest_mass.world.weather import WEATHER

_WAVES = env_weather(hs_m=3.0, tp_s=8.0, wind_speed_mps=15.0, wind_from_deg=30.0, current_speed_mps=0.8,
                     current_to_deg=250.0)


def _python_nav(ship: S175) -> tuple:
    """``S175.nav_state`` as it was in Python before the kernel (the oracle)."""
    u, v, r, xn, ye, psi, _, phi, delta, n = ship.state.tolist()
    es = ship._es
    c, s, cphi = math.cos(psi), math.sin(psi), math.cos(phi)
    vn = c * u - s * cphi * v + es.item(ES_VC_N)
    ve = s * u + c * cphi * v + es.item(ES_VC_E)
    heading = wrap_angle(psi, 0.0)
    cog = heading if vn == 0.0 and ve == 0.0 else wrap_angle(math.atan2(ve, vn), 0.0)
    return ye, xn, heading, math.hypot(vn, ve), cog, u, r, phi, delta, n


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_nav_kernel_equals_the_python_form_on_random_states(seed):
    rng = np.random.default_rng(seed)
    ship = S175()
    for k in range(500):  # magnitudes from subnormal to huge, headings far outside [0, 2 pi), standstill
        x = rng.normal(0.0, 1.0, 10) * rng.choice([1e-300, 1e-9, 1.0, 30.0, 1e5, 1e9], 10)
        if k % 5 == 0:
            x[0] = x[1] = 0.0
        ship._x[:] = x
        ship._es[ES_VC_N], ship._es[ES_VC_E] = rng.choice([0.0, -0.0, float(rng.normal())], 2)
        got, want = ship.nav_state(), _python_nav(ship)
        assert got == want and all(type(v) is float for v in got)


@pytest.mark.parametrize("weather", [None, _WAVES])
def test_advance_equals_step_then_nav_state_and_records_every_read(weather):
    ships = [S175(position_m=(120.0, -40.0), heading_rad=3.0, speed_mps=6.0, record_steps=200,
                  environment=None if weather is None else Environment(weather, np.random.default_rng(1)))
             for _ in range(3)]
    fused, plain, raw = ships
    nav_now, advance = raw.kernel_calls()
    rng = np.random.default_rng(2)
    reads = [fused.nav_state()]
    assert plain.nav_state() == reads[0] and nav_now()[1:4] == reads[0][:3]
    for k in range(250):  # more steps than recorded rows: the record stops at its size
        rud, rpm, depth = float(rng.uniform(-0.3, 0.3)), float(rng.uniform(0.0, 170.0)), float(rng.uniform(9.0, 60.0))
        nav = fused.advance(rud, rpm, 0.1 * k, depth)
        plain.step(rud, rpm, 0.1 * k, depth)
        want = _python_nav(plain)
        assert nav == want == plain.nav_state()
        st_, e, n, h, vn, ve, cog, u, r, roll, d, shaft = advance(rud, rpm, 0.1 * k, depth)
        assert st_ == 0.0 and (e, n, h, math.hypot(vn, ve), cog, u, r, roll, d, shaft) == want
        reads.append(nav)
    rec = fused.record
    assert rec.shape == (200, 8) and raw.record.shape == (200, 8)
    expected = np.array([(e, n, h, u, r, roll, d, shaft) for e, n, h, _, _, u, r, roll, d, shaft in reads[:200]])
    assert rec.tobytes() == expected.tobytes()
    assert fused.state.tobytes() == plain.state.tobytes() == raw.state.tobytes()


def test_advance_raises_as_step_does_and_leaves_the_state():
    a, b = S175(record_steps=4), S175(record_steps=4)
    a.advance(0.0, 60.0, 0.0)
    before = a.state
    for bad in ((math.nan, 60.0, 0.1, 50.0), (0.0, math.inf, 0.1, 50.0), (0.0, 60.0, 0.1, math.nan)):
        with pytest.raises(SimulationError) as fused_err:
            a.advance(*bad)
        with pytest.raises(SimulationError) as step_err:
            b.step(*bad)
        assert str(fused_err.value) == str(step_err.value)
        assert a.state.tobytes() == before.tobytes()
    status = a.kernel_calls()[1](0.0, math.nan, 0.1, 50.0)[0]
    assert status == 2.0 and a.record.shape == (1, 8) and a.state.tobytes() == before.tobytes()


class _OldOwnShipSensors(OwnShipSensors):
    """The reading as it was before the pre-scaled noise (the oracle): sigma times a raw normal per read."""

    def __init__(self, config: OwnSensorConfig, rng: np.random.Generator) -> None:
        super().__init__(config, rng)
        self._raw: list[list[float]] = []
        self._j = 0
        self._next = -math.inf
        self._pos = np.zeros(2)
        self._sog = self._cog_fix = 0.0

    def read(self, t_s, position_m, heading_rad, sog_mps, cog_rad, yaw_rate_rps, speed_mps, rudder_rad, shaft_rpm):
        if self._j >= len(self._raw):
            self._raw = self.rng.standard_normal((self._BLOCK, 9)).tolist()
            self._j = 0
        z = self._raw[self._j]
        self._j += 1
        c = self.config
        if t_s >= self._next - 1e-9:
            self._next = (t_s if self._next == -math.inf else self._next) + c.gnss_period_s
            if self._next <= t_s:
                self._next = t_s + c.gnss_period_s
            self._pos = np.array([position_m[0] + c.gnss_sigma_m * z[0], position_m[1] + c.gnss_sigma_m * z[1]])
            self._sog = float(abs(sog_mps + c.sog_sigma_mps * z[2]))
            s_cog = math.hypot(self._cog, c.sog_sigma_mps / max(abs(sog_mps), 1e-3))
            self._cog_fix = float(wrap_angle(cog_rad + min(s_cog, math.pi) * z[3], 0.0))
        return OwnShipReading(float(t_s), self._pos.copy(), self._sog, self._cog_fix,
                              float(wrap_angle(heading_rad + self._gyro * z[4], 0.0)),
                              float(yaw_rate_rps + self._rate * z[5]), float(speed_mps + c.log_sigma_mps * z[6]),
                              float(rudder_rad + self._rudder * z[7]), float(shaft_rpm + c.shaft_rpm_sigma * z[8]))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), period=st.sampled_from([0.1, 0.25, 1.0, 7.0]),
       sigma=st.sampled_from([0.0, 0.3, 2.0, 50.0]), as_array=st.booleans())
def test_own_ship_read_equals_the_former_form(seed, period, sigma, as_array):
    cfg = OwnSensorConfig(gnss_sigma_m=sigma, gnss_period_s=period, sog_sigma_mps=sigma / 10, cog_sigma_deg=sigma,
                          rudder_sigma_deg=sigma / 5)
    new, old = OwnShipSensors(cfg, np.random.default_rng(seed)), _OldOwnShipSensors(cfg, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    t = 0.0
    fixes, due = [], old._next
    for k in range(5000):  # over a block boundary (4096 reads), with gaps longer than the fix period
        t += 0.1 if k % 997 else 9.3
        args = (t, np.array(rng.normal(0.0, 3e3, 2)) if as_array else tuple(rng.normal(0.0, 3e3, 2).tolist()),
                *rng.normal(0.0, 3.0, 7).tolist())
        args = (*args[:3], float(rng.choice([0.0, -0.5, 1e-4, args[3]])), *args[4:])  # SOG: standstill, astern
        a, b = new.read(*args), old.read(*args)
        assert repr(a) == repr(b) and a.position_m.tobytes() == b.position_m.tobytes()
        if old._next != due:  # the oracle took a fix at this read
            due = old._next
            fixes.append((k, *a.position_m.tolist()))
    assert new.fixes == fixes


class _Hold:
    """Rudder a little to starboard, the telemetry the GNSS fix; keeps what the stack saw."""

    def reset(self, ctx):
        self.seen, self.tel = [], None

    def step(self, obs):
        self.seen.append(obs.own.position_m.copy())
        self.tel = Telemetry(0.0, 8.0, False, obs.own.position_m, obs.own.heading_rad)
        return Command(0.05, 70.0)

    def telemetry(self):
        return self.tel


def _scenario(duration_s: float = 60.0, faults: str = ""):
    return pytest_mass.load_scenario(yaml.safe_load(short_scenario("harness", duration_s=duration_s, mpd_min=100)
                                                    + faults))


def _replay(trace) -> np.ndarray:
    """The own-ship columns of a run replayed with the public step() and the Python nav form."""
    ship = S175(position_m=(0.0, 0.0), heading_rad=0.0, speed_mps=8.0, dt_s=0.1,
                environment=Environment(WEATHER.load("ideal"), np.random.default_rng(
                    np.random.SeedSequence(11).spawn(3)[0])), draft_m=trace.own_draft_m)
    rows = []
    for i in range(trace.n_steps):
        e, n, h, s, _, u, r, roll, d, rpm = _python_nav(ship)
        rows.append((e, n, h, s, u, r, roll, d, rpm))
        if i + 1 < trace.n_steps:
            ship.step(float(trace.rudder_cmd_rad[i]), float(trace.shaft_cmd_rpm[i]), float(trace.t_s[i]),
                      float(trace.depth_m[i]))
    return np.array(rows)


def test_the_runs_own_ship_columns_and_gnss_are_those_of_the_public_forms():
    stack = _Hold()
    sc = _scenario()
    tr = runner.simulate(sc, WEATHER.load("ideal"), RADAR.load("nominal"), 11, stack)
    got = np.column_stack([tr.own_position_m, tr.own_heading_rad, tr.own_sog_mps, tr.own_u_mps, tr.own_yaw_rate_rps,
                           tr.own_roll_rad, tr.rudder_rad, tr.shaft_rpm])
    assert got.tobytes() == _replay(tr).tobytes()
    assert tr.gnss_position_m.tobytes() == np.array(stack.seen).tobytes()
    # an empty plan is recorded at every new array object, as a (0, 2) float array
    assert len(tr.global_paths) == tr.n_steps and all(p.shape == (0, 2) and p.dtype == float for _, p in tr.global_paths)


def test_gnss_with_faults_is_what_the_stack_saw():
    faults = ("faults:\n  - kind: gnss_drift\n    start_s: 10\n    end_s: 30\n    rate_mps: [1.0, -2.0]\n"
              "  - kind: gnss_outage\n    start_s: 40\n    end_s: 45\n")
    stack = _Hold()
    tr = runner.simulate(_scenario(faults=faults), WEATHER.load("ideal"), RADAR.load("nominal"), 11, stack)
    seen = np.array(stack.seen)
    assert np.isnan(seen).any() and tr.gnss_position_m.tobytes() == seen.tobytes()


@pytest.mark.parametrize("faults", ["", "faults:\n  - kind: gyro_bias\n    start_s: 1\n    end_s: 2\n    bias_deg: 3\n"])
def test_a_crash_inside_observe_keeps_the_rows_observed_before(monkeypatch, faults):
    """A crash in the sensor suite at step k (after the own-ship reading) leaves row k's GNSS empty, as
    when the runner stored it after observe returned; the rows before are what the stack saw."""
    observe = runner.SensorSuite.observe

    def failing(self, i, *args):
        obs = observe(self, i, *args)
        if i == 123:
            raise RuntimeError("sensor bug")
        return obs

    monkeypatch.setattr(runner.SensorSuite, "observe", failing)
    stack = _Hold()
    with pytest.raises(runner.RunCrashed) as err:
        runner.simulate(_scenario(faults=faults), WEATHER.load("ideal"), RADAR.load("nominal"), 11, stack)
    tr = err.value.trace
    assert tr.n_steps == 124 and len(stack.seen) == 123
    assert tr.gnss_position_m[:123].tobytes() == np.array(stack.seen).tobytes()
    assert not tr.gnss_position_m[123].any() and tr.own_position_m[123].any()


def test_an_interrupt_inside_a_kernel_result_is_an_interrupt_not_a_crash(monkeypatch):
    """Ctrl-C (or SIGTERM, which the session turns into KeyboardInterrupt) that lands while a numba kernel's
    result is boxed comes out as a SystemError caused by it; the runner raises the interrupt itself, so the
    session stops as interrupted instead of reporting the run as crashed."""
    observe = runner.SensorSuite.observe

    def interrupted(self, i, *args):
        obs = observe(self, i, *args)
        if i == 50:
            try:
                raise KeyboardInterrupt("SIGTERM")
            except KeyboardInterrupt as ki:
                raise SystemError("CPUDispatcher(<function f>) returned a result with an exception set") from ki
        return obs

    monkeypatch.setattr(runner.SensorSuite, "observe", interrupted)
    with pytest.raises(KeyboardInterrupt, match="SIGTERM"):
        runner.simulate(_scenario(), WEATHER.load("ideal"), RADAR.load("nominal"), 11, _Hold())


def test_a_failed_ship_step_keeps_every_step_before(monkeypatch):
    """A world error in the fused step (here the kernel is given a NaN depth at t = 20 s) ends the run with
    the rows that ran, the failed step's command included."""
    kernel_calls = S175.kernel_calls

    def with_bad_depth(self):
        nav, advance = kernel_calls(self)
        return nav, lambda rud, rpm, t, d: advance(rud, rpm, t, math.nan if t >= 20.0 else d)

    monkeypatch.setattr(S175, "kernel_calls", with_bad_depth)
    with pytest.raises(runner.RunCrashed) as err:
        runner.simulate(_scenario(), WEATHER.load("ideal"), RADAR.load("nominal"), 11, _Hold())
    assert isinstance(err.value.__cause__, SimulationError) and "at t = 20.0 s" in str(err.value.__cause__)
    tr = err.value.trace
    assert tr.n_steps == 201 and err.value.t_s == 20.0 and tr.rudder_cmd_rad[200] == 0.05
    assert np.column_stack([tr.own_position_m, tr.own_heading_rad]).tobytes() == _replay(tr)[:, :3].tobytes()


def test_telemetry_default_plans_are_new_empty_float_arrays():
    a, b = (Telemetry(0.0, 8.0, False, np.zeros(2), 0.0) for _ in range(2))
    for p in (a.global_path_m, a.reroute_m, b.global_path_m):
        assert p.shape == (0, 2) and p.dtype == np.float64 and p.flags.writeable
    assert a.global_path_m is not b.global_path_m and a.global_path_m is not a.reroute_m
