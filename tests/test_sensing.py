"""The sensor suite in the closed loop: AIS and lookout in the Observation, seeds, settings, fusion, Rule 19."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pytest_mass.api import run
from pytest_mass.errors import ScenarioError
from pytest_mass.interfaces import AisReport, Command, Observation, ScenarioContext, Sighting, Telemetry
from pytest_mass.loop.bind import load_scenario
from pytest_mass.loop.runner import simulate
from pytest_mass.scenario.schema import DEFAULT_MMSI_BASE
from pytest_mass.sensors.radar_profile import RADAR
from pytest_mass.world.weather import WEATHER

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "sensors"
BASE = {
    "name": "sensing_probe", "duration_s": 300.0, "dt_s": 0.1, "seed": 3,
    "own_ship": {"position_m": [0.0, 0.0], "heading_deg": 0.0, "speed_mps": 8.0, "goal_m": [0.0, 20000.0]},
    "targets": [{"id": "A", "position_m": [2000.0, 5000.0], "heading_deg": 200.0, "speed_mps": 6.0},
                {"id": "B", "position_m": [-3000.0, 4000.0], "heading_deg": 90.0, "speed_mps": 1.0, "ais": "class_b"},
                {"id": "C", "position_m": [1000.0, 1500.0], "heading_deg": 0.0, "speed_mps": 4.0, "ais": "none",
                 "mmsi": 123456789}],
}


class Recorder:
    """A stack that holds course (zero rudder, fixed shaft) and keeps what it was given."""

    def reset(self, context: ScenarioContext) -> None:
        self.context = context
        self.obs: list[Observation] = []

    def step(self, observation: Observation) -> Command:
        self.obs.append(observation)
        return Command(0.0, 60.0)

    def telemetry(self) -> Telemetry:
        o = self.obs[-1].own
        return Telemetry(0.0, 0.0, False, np.nan_to_num(o.position_m), o.heading_rad)


def _sim(data: dict, stack: Recorder | None = None):
    sc = load_scenario(data)
    stack = stack or Recorder()
    return simulate(sc, WEATHER.load("ideal"), RADAR.load("nominal"), 11, stack), stack


def _with_sensors(**sections) -> dict:
    d = copy.deepcopy(BASE)
    d["own_ship"]["sensors"] = sections
    return d


def test_observation_carries_ais_and_sightings():
    tr, st = _sim(BASE)
    ais = [r for o in st.obs for r in o.ais]
    seen = [s for o in st.obs for s in o.sightings]
    assert ais and seen and all(isinstance(r, AisReport) for r in ais) and all(isinstance(s, Sighting) for s in seen)
    # the seam types carry no truth labels
    assert "target_index" not in {f.name for f in dataclasses.fields(AisReport)}
    assert {f.name for f in dataclasses.fields(Sighting)} == {"t_s", "bearing_rad", "range_m"}
    # default MMSIs by index; C sends nothing; B is class B (30 s at > 2 kn... B at 1 kn: 3 min, ITU-R M.1371)
    assert {r.mmsi for r in ais} == {DEFAULT_MMSI_BASE + 1, DEFAULT_MMSI_BASE + 2}
    assert all(r.msg_type == 18 for r in ais if r.mmsi == DEFAULT_MMSI_BASE + 2)
    assert list(tr.target_mmsi) == [DEFAULT_MMSI_BASE + 1, DEFAULT_MMSI_BASE + 2, 123456789]
    # every report reaches the stack at the step of its reception time, and the trace holds the same ones
    assert len(ais) == len(tr.ais_t_rx_s) and all(o.t_s >= r.t_rx_s for o in st.obs for r in o.ais)
    assert len(seen) == len(tr.sight_t_s) and st.context.ais_receiver and st.context.lookout
    # clear air: all three are sighted (the 1 kn class B ship at 5 km too)
    assert set(tr.sight_target_index.tolist()) == {0, 1, 2}


def test_existing_streams_unchanged_by_ais_and_lookout():
    on, _ = _sim(BASE)
    off, st = _sim(_with_sensors(ais={"enabled": False}, lookout={"enabled": False}))
    assert len(off.ais_t_rx_s) == 0 and len(off.sight_t_s) == 0 and not st.context.ais_receiver
    assert np.array_equal(on.gnss_position_m, off.gnss_position_m)
    assert np.array_equal(on.own_position_m, off.own_position_m)
    assert np.array_equal(on.det_range_m, off.det_range_m) and np.array_equal(on.det_bearing_rad, off.det_bearing_rad)


def test_sensor_parameters_reach_the_sensors():
    tr, _ = _sim(_with_sensors(ais={"slot_loss_prob": 1.0}, lookout={"observer_height_m": 10.0, "look_period_s": 20.0}))
    assert len(tr.ais_t_rx_s) == 0
    assert np.all(np.diff(np.unique(tr.sight_t_s)) == pytest.approx(20.0))


@pytest.mark.parametrize(("sensors", "field", "needle"), [
    ({"ais": {"slot_los_prob": 0.1}}, "own_ship.sensors.ais.slot_los_prob", "did you mean 'slot_loss_prob'"),
    ({"lookot": {}}, "own_ship.sensors.lookot", "did you mean 'lookout'"),
    ({"lookout": {"enabled": "yes"}}, "own_ship.sensors.lookout.enabled", "true or false"),
    ({"ais": {"latency_min_s": 2.0, "latency_max_s": 1.0}}, "own_ship.sensors.ais", "latency_min_s"),
    ({"gnss_sigma_m": -1}, "own_ship.sensors.gnss_sigma_m", ">= 0"),
])
def test_sensor_settings_validated(sensors, field, needle):
    with pytest.raises(ScenarioError) as exc:
        load_scenario(_with_sensors(**sensors))
    assert exc.value.field == field and needle in str(exc.value)


def test_target_ais_field_validated():
    d = copy.deepcopy(BASE)
    d["targets"][0]["ais"] = "class_c"
    with pytest.raises(ScenarioError, match="allowed: one of class_a, class_b, none") as exc:
        load_scenario(d)
    assert exc.value.field == "targets[0].ais"


def test_radar_blackout_keeps_an_ais_only_track():
    r = run(SCENARIOS / "radar_blackout_crossing.yaml")
    tr = r.trace
    blackout = (tr.trk_t_s > 200) & (tr.trk_t_s < 440)
    assert blackout.any()
    # during the blackout the stack still reports a track on V1, from its AIS reports (10 s, class A)
    n = np.rint(tr.trk_t_s[blackout] / tr.t_s[1]).astype(int)
    err = np.hypot(*(tr.trk_position_m[blackout] - tr.target_position_m[0, n]).T)
    assert np.median(err) < 60.0
    assert r.pis["mpd_m"] > 400.0


def test_fog_restricted_visibility_estimated_and_rule19_judged():
    r = run(SCENARIOS / "fog_crossing.yaml")
    tr = r.trace
    assert tr.visibility_m == pytest.approx(49.8, abs=0.5) and len(tr.sight_t_s) == 0
    assert tr.stack_restricted_visibility.any() and tr.stack_restricted_visibility[-1]
    assert "colreg_score.rule19.V1" in r.pis and "restricted_visibility" in set(tr.trk_encounter.tolist())
    assert r.passed


def test_ideal_weather_is_not_restricted():
    r = run(SCENARIOS / "small_craft_no_ais.yaml")
    assert not r.trace.stack_restricted_visibility.any() and "colreg_score.rule19.craft" not in r.pis
    assert len(r.trace.ais_t_rx_s) == 0 and r.passed


def _trace_digest(tr) -> dict:
    return {name: np.ascontiguousarray(v).tobytes() for name, v in sorted(vars(tr).items())
            if isinstance(v, np.ndarray) and v.dtype != object}


@pytest.mark.parametrize("case", ["imazu/imazu_14.yaml", "sensors/fog_crossing.yaml"])
def test_ais_following_the_own_ship_gives_the_same_run(case, monkeypatch) -> None:
    """With the own ship's record attached (``SensorSuite.follow_own_ship``) an AIS transmission is no event of its
    own (its VHF range is tested at its reception's step, with the own position of its step): fewer steps leave
    the quiet-step kernel, and the whole trace and the PIs are the same as without it."""
    import pytest_mass.loop.runner as runner
    from pytest_mass.loop.sensing import SensorSuite

    sc = load_scenario(SCENARIOS.parent / case)
    observed: list[int] = []
    plain_observe = SensorSuite.observe

    def counting(self, *args):
        observed[-1] += 1
        return plain_observe(self, *args)

    monkeypatch.setattr(SensorSuite, "observe", counting)
    follow = SensorSuite.follow_own_ship
    with monkeypatch.context() as m:  # the runner follows the own ship: once without it
        m.setattr(SensorSuite, "follow_own_ship", lambda self, record: None)
        observed.append(0)
        plain = run(sc)
    assert SensorSuite.follow_own_ship is follow and runner.SensorSuite is SensorSuite
    observed.append(0)
    followed = run(sc)
    assert _trace_digest(followed.trace) == _trace_digest(plain.trace)
    assert repr(sorted(followed.pis.items())) == repr(sorted(plain.pis.items()))
    assert len(plain.trace.ais_t_rx_s) > 20 and observed[1] < observed[0]


def test_target_yaw_rates_are_the_gradient_of_the_unwrapped_headings() -> None:
    """``sensing.target_yaw_rates`` skips the unwrap of the targets that hold their heading; the former form
    ``np.gradient(np.unwrap(h, axis=1), dt, axis=1)`` (zeros for one step) is the oracle, bit for bit, on tracks
    that hold, turn through north, jump, and hold at +0.0, -0.0 or both."""
    from pytest_mass.loop.sensing import target_yaw_rates

    g = np.random.default_rng(0)
    for _ in range(300):
        k, n = int(g.integers(0, 12)), int(g.integers(1, 400))
        h = np.repeat(g.uniform(0, 2 * np.pi, (k, 1)), n, 1)
        for j in range(k):
            kind = int(g.integers(0, 5))
            if kind == 1:
                h[j] = (h[j, 0] + np.cumsum(g.normal(0, 0.3, n))) % (2 * np.pi)
            elif kind == 2:
                h[j] = -0.0 if g.random() < 0.5 else 0.0
            elif kind == 3:
                h[j, g.integers(0, n):] = g.uniform(0, 6.3)
            elif kind == 4:
                h[j] = np.where(g.random(n) < 0.5, -0.0, 0.0)
        dt = float(g.choice([0.1, 0.2, 0.25, 1 / 3]))
        former = np.gradient(np.unwrap(h, axis=1), dt, axis=1) if n > 1 else np.zeros((k, 1))
        got = target_yaw_rates(h, dt)
        assert got.shape == former.shape and got.tobytes() == former.tobytes()
