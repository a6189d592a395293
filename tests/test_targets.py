"""Target hull size in the schema (``targets[i].length_m`` / ``beam_m``) and where the world uses it:
the trace (judge, recording), the radar (RCS, occlusion, echo extent), the lookout's default height."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from pytest_mass.api import content_digest, run
from pytest_mass.errors import ScenarioError
from pytest_mass.interfaces import Command, Observation, ScenarioContext, Telemetry
from pytest_mass.judge.pis import compute_pis
from pytest_mass.loop.bind import load_scenario
from pytest_mass.loop.runner import simulate
from pytest_mass.loop.sensing import target_heights_m
from pytest_mass.scenario.schema import S175_BEAM_M, S175_LENGTH_M, parse_scenario
from pytest_mass.sensors.radar import target_rcs_m2
from pytest_mass.sensors.radar_profile import RADAR
from pytest_mass.world.weather import WEATHER

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
BASE = {
    "name": "hull_probe", "duration_s": 240.0, "dt_s": 0.1, "seed": 5,
    "own_ship": {"position_m": [0.0, 0.0], "heading_deg": 0.0, "speed_mps": 8.0, "goal_m": [0.0, 20000.0]},
    "targets": [{"id": "A", "position_m": [300.0, 2500.0], "heading_deg": 180.0, "speed_mps": 4.0}],
}


class Straight:
    """Holds course (zero rudder, fixed shaft): the same own track whatever the targets are."""

    def reset(self, context: ScenarioContext) -> None:
        self.last: Observation | None = None

    def step(self, observation: Observation) -> Command:
        self.last = observation
        return Command(0.0, 60.0)

    def telemetry(self) -> Telemetry:
        o = self.last.own
        return Telemetry(0.0, 0.0, False, np.nan_to_num(o.position_m), o.heading_rad)


def _scenario(**hull) -> dict:
    d = copy.deepcopy(BASE)
    d["targets"][0].update(hull)
    return d


def test_default_hull_is_the_s175():
    t = parse_scenario(_scenario()).targets[0]
    assert (t.length_m, t.beam_m) == (None, None)
    assert t.hull_m == (S175_LENGTH_M, S175_BEAM_M) == (175.0, 25.4)


def test_hull_given_and_scaled():
    t = parse_scenario(_scenario(length_m=12.0, beam_m=4.0)).targets[0]
    assert t.hull_m == (12.0, 4.0)
    # one given alone: the other by the S175's length/beam ratio (175 / 25.4)
    assert parse_scenario(_scenario(length_m=35.0)).targets[0].hull_m == pytest.approx((35.0, 35.0 * 25.4 / 175.0))
    assert parse_scenario(_scenario(beam_m=50.8)).targets[0].hull_m == pytest.approx((350.0, 50.8))


@pytest.mark.parametrize(("hull", "field", "words"), [
    ({"length_m": 1.0}, "length_m", ">= 2 and <= 400, got 1"),
    ({"length_m": 500.0}, "length_m", "<= 400 and >= 2, got 500"),
    ({"beam_m": 0.1, "length_m": 10.0}, "beam_m", ">= 0.5 and <= 70, got 0.1"),
    ({"beam_m": "wide"}, "beam_m", "must be a number"),
    ({"length_m": 10.0, "beam_m": 12.0}, "beam_m", "must not exceed the length (10 m)"),
])
def test_hull_errors_name_file_line_field_and_range(tmp_path, hull, field, words):
    import yaml

    path = tmp_path / "bad_hull.yaml"
    path.write_text(yaml.safe_dump(_scenario(**hull), sort_keys=False))
    with pytest.raises(ScenarioError) as err:
        parse_scenario(path)
    text = str(err.value)
    assert "bad_hull.yaml" in text and f"targets[0].{field}" in text and words in text
    line = next(i for i, s in enumerate(path.read_text().splitlines(), 1) if s.strip().startswith(f"{field}:"))
    assert f":{line}" in text


def test_unknown_hull_field_suggests():
    with pytest.raises(ScenarioError, match="did you mean 'length_m'"):
        parse_scenario(_scenario(lenght_m=10.0))


def test_seed_digest_unchanged_at_the_default_and_changed_by_a_size():
    w, r = WEATHER.load("ideal"), RADAR.load("nominal")
    plain = load_scenario(_scenario())
    assert content_digest(plain, w, r) == content_digest(load_scenario(_scenario()), w, r)
    assert content_digest(plain, w, r) != content_digest(load_scenario(_scenario(length_m=12.0)), w, r)


def _run(**hull):
    return simulate(load_scenario(_scenario(**hull)), WEATHER.load("ideal"), RADAR.load("nominal"), 17, Straight())


def test_trace_carries_the_hull_to_the_judge():
    big, small = _run(), _run(length_m=12.0, beam_m=4.0)
    assert big.target_length_m.tolist() == [175.0] and big.target_beam_m.tolist() == [25.4]
    assert small.target_length_m.tolist() == [12.0] and small.target_beam_m.tolist() == [4.0]
    np.testing.assert_array_equal(big.target_position_m, small.target_position_m)
    pb, ps = (compute_pis(tr, goal_m=(0.0, 20000.0), goal_radius_m=200.0) for tr in (big, small))
    assert pb["mpd_m"] == pytest.approx(ps["mpd_m"])
    # hull to hull: the ships pass side by side (opposite courses ~300 m apart), so the narrower hull's
    # side lies (25.4 - 4) / 2 = 10.7 m further from the own ship's (the rest: the corners near the CPA)
    assert pb["mpd_hull_m"] < ps["mpd_hull_m"] <= ps["mpd_m"]
    assert ps["mpd_hull_m"] - pb["mpd_hull_m"] == pytest.approx(0.5 * (25.4 - 4.0), abs=5.0)


def test_radar_sees_a_small_hull_weaker():
    # the RCS model scales with the hull (sensors/radar.py): a 12 x 4 m boat returns far less than the S175
    aspect = np.radians([0.0, 45.0, 90.0])
    assert np.all(target_rcs_m2(12.0, 4.0, aspect, 9.41e9) < 0.05 * target_rcs_m2(175.0, 25.4, aspect, 9.41e9))
    big, small = _run(), _run(length_m=12.0, beam_m=4.0)
    snr_big = np.median(big.det_snr_db[big.det_truth_index == 0])
    snr_small = np.median(small.det_snr_db[small.det_truth_index == 0])
    assert snr_small < snr_big - 10.0


def test_lookout_default_height_scales_with_length():
    sc = load_scenario(_scenario(length_m=17.5))
    assert target_heights_m(sc).tolist() == pytest.approx([3.0])
    assert target_heights_m(load_scenario(_scenario())).tolist() == [30.0]
    assert target_heights_m(load_scenario(_scenario(length_m=17.5, height_m=5.0))).tolist() == [5.0]


def test_small_craft_scenario_uses_a_small_hull():
    sc = load_scenario(SCENARIOS / "sensors" / "small_craft_no_ais.yaml")
    length, beam = sc.targets[0].hull_m
    assert length <= 20.0 and beam <= 6.0
    res = run(sc)
    assert res.trace.target_length_m.tolist() == [length]
    assert res.passed, res.verdicts


def test_single_leg_trajectory_is_the_general_form_bit_for_bit() -> None:
    """``trajectory`` of a target without waypoints skips the leg lookup; the values are the general form's."""
    import math

    import numpy as np

    from pytest_mass.world.targets import ScriptedTarget

    rng = np.random.default_rng(3)
    t = np.arange(3000) * 0.1
    for _ in range(50):
        tg = ScriptedTarget("T", rng.uniform(-1e4, 1e4, 2), rng.uniform(0, 2 * math.pi), rng.uniform(0, 12),
                            waypoints_m=None, length_m=100.0, beam_m=20.0)
        s = tg.speed_mps * t
        idx = np.zeros(t.shape, np.int64)  # the general form, on its only leg
        want = (tg._pts[idx] + (s - tg._seg_start_s[idx])[:, None] * tg._seg_dir[idx], tg._seg_course[idx].copy(),
                np.full(t.shape, tg.speed_mps))
        for got, exp in zip(tg.trajectory(t), want, strict=True):
            assert got.dtype == exp.dtype and got.shape == exp.shape and got.tobytes() == exp.tobytes()
