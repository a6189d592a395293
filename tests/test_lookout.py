"""Visual lookout: visibility relations, detection range, sightings in ideal and severe weather."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pytest_mass.sensors.lookout import Lookout, LookoutParams, detection_probability
from pytest_mass.sensors.visibility import (
    NM_M,
    acuity_range_m,
    contrast_range_m,
    eldridge_visibility_m,
    geometric_horizon_m,
    visual_detection_range_m,
)
from pytest_mass.world.weather import WEATHER, visibility_from_lwc_m


def _sightings(lookout, positions, duration_s=600.0, dt_s=0.5):
    out = []
    for t in np.arange(0.0, duration_s, dt_s):
        out += lookout.step(float(t), positions, np.zeros(2))
    return out


def test_horizon_from_25_m_bridge():
    # 2.08 (sqrt h_obs + sqrt h_tgt) NM (REFERENCES.md, Visibility and lookout)
    assert geometric_horizon_m(25.0, 0.0) / NM_M == pytest.approx(10.4)
    assert geometric_horizon_m(25.0, 30.0) / NM_M == pytest.approx(2.08 * (5.0 + math.sqrt(30.0)))


def test_visibility_relations_match_references():
    # REFERENCES.md: 0.05 g/m^3 gives "about 170-380 m", 0.5 g/m^3 "about 40-50 m" by the two relations
    # (Eldridge 1971: 168 m and 37.7 m; Kunkel 1984: 377 m and 49.8 m).
    for lwc, lo, hi in ((0.05, 165.0, 380.0), (0.5, 37.0, 50.0)):
        for v in (visibility_from_lwc_m(lwc), eldridge_visibility_m(lwc)):
            assert lo <= v <= hi, (lwc, v)
    # Koschmieder: a black object (|C0| = 1) is seen up to V; |C0| = eps not at all.
    assert contrast_range_m(1000.0, 1.0) == pytest.approx(1000.0)
    assert contrast_range_m(1000.0, 0.02) == pytest.approx(0.0, abs=1e-9)
    assert contrast_range_m(1000.0, 0.5) == pytest.approx(1000.0 * math.log(25.0) / math.log(50.0))
    assert acuity_range_m(2.0) == pytest.approx(2.0 / math.tan(math.radians(1 / 60)))


def test_detection_probability_decreases_near_limit():
    pd = detection_probability(np.array([0.0, 700.0, 750.0, 850.0, 1000.0, 1200.0]), np.full(6, 1000.0),
                               0.9, 0.3)
    assert pd[0] == pd[1] == 0.9 and 0.9 > pd[2] > pd[3] > pd[4] == 0.0 and pd[5] == 0.0


def test_ideal_weather_large_ship_sighted_at_8_km():
    ideal = WEATHER.load("ideal")
    assert ideal.visibility_m == 50_000.0
    lk = Lookout.from_weather(ideal, [30.0], np.random.default_rng(2))
    assert lk.detection_range_m[0] == pytest.approx(geometric_horizon_m(25.0, 30.0))  # horizon-limited
    assert lk.detection_range_m[0] > 20 * NM_M and not lk.restricted_visibility
    s = _sightings(lk, np.array([[0.0, 8000.0]]))
    looks = 600.0 / lk.params.look_period_s
    assert len(s) / looks == pytest.approx(0.9, abs=0.1)  # pd_max well inside the range
    b = np.array([x.bearing_rad for x in s])
    b = np.where(b > math.pi, b - 2 * math.pi, b)
    assert np.degrees(np.std(b)) == pytest.approx(1.0, rel=0.25)
    assert np.median([x.range_m for x in s]) == pytest.approx(8000.0, rel=0.1)


def test_severe_fog_nothing_beyond_a_few_hundred_metres():
    severe = WEATHER.load("severe")
    assert severe.fog_lwc_g_m3 == 0.5
    assert severe.visibility_m == pytest.approx(visibility_from_lwc_m(0.5))
    assert severe.visibility_m == pytest.approx(49.8, abs=0.5)  # Kunkel 1984 + Koschmieder
    lk = Lookout.from_weather(severe, [30.0, 30.0, 30.0, 5.0], np.random.default_rng(5))
    assert lk.restricted_visibility
    pos = np.array([[0.0, 300.0], [200.0, 0.0], [0.0, 30.0], [-20.0, 0.0]])
    s = _sightings(lk, pos)
    assert {x.target_index for x in s} == {2, 3}
    assert all(x.restricted_visibility for x in s)


def test_moderate_fog_and_small_boat_acuity():
    moderate = WEATHER.load("moderate")
    lk = Lookout.from_lwc(moderate.fog_lwc_g_m3, [30.0], np.random.default_rng(1))
    assert lk.visibility_m == pytest.approx(moderate.visibility_m)
    assert lk.detection_range_m[0] < 150.0
    # clear air: a 2 m high boat is limited by the eye's resolution (1 arcmin), not the horizon
    r = visual_detection_range_m(50_000.0, 25.0, 2.0)
    assert r == pytest.approx(acuity_range_m(2.0)) and r < geometric_horizon_m(25.0, 2.0)


def test_look_period_and_threshold_parameters():
    params = LookoutParams(look_period_s=2.0, pd_max=1.0, restricted_visibility_m=5000.0)
    lk = Lookout(4000.0, [30.0], np.random.default_rng(0), params)
    assert lk.restricted_visibility
    s = _sightings(lk, np.array([[100.0, 100.0]]), duration_s=100.0, dt_s=0.1)
    assert len(s) == 50
    assert np.allclose(np.diff([x.t_s for x in s]), 2.0)
    assert all(0.0 <= x.bearing_rad < 2 * math.pi for x in s)


# --- the lookout's kernels against the NumPy formulation they replaced (issue 19) ------------------------------


def _former_step(self, t_s, target_positions_m, own_position_m):
    """``Lookout.step`` before issue 19's session 5, verbatim (three draws, NumPy arithmetic)."""
    from pytest_mass.interfaces import wrap_angle
    from pytest_mass.sensors.lookout import Sighting

    t = float(t_s)
    if t < self._next_look_s:
        return []
    p, rng = self.params, self._rng
    nxt = self._next_look_s + p.look_period_s
    self._next_look_s = nxt if nxt > t else t + p.look_period_s
    rel = np.asarray(target_positions_m, dtype=float).reshape(-1, 2) - np.asarray(own_position_m, float)
    k = rel.shape[0]
    true_range = np.hypot(rel[:, 0], rel[:, 1])
    pd = detection_probability(true_range, self.detection_range_m, p.pd_max, p.pd_ramp_frac)
    seen = rng.random(k) < pd
    bearing = wrap_angle(np.arctan2(rel[:, 0], rel[:, 1])
                         + rng.normal(0.0, math.radians(p.bearing_sigma_deg), size=k), start_rad=0.0)
    est = true_range * np.exp(rng.normal(0.0, p.range_rel_sigma, size=k))
    est = np.maximum(np.rint(est / p.range_quantum_m), 1.0) * p.range_quantum_m
    return [Sighting(t_s=t, target_index=int(i), bearing_rad=float(bearing[i]), range_m=float(est[i]),
                     restricted_visibility=bool(self.restricted_visibility))
            for i in np.flatnonzero(seen)]


@pytest.mark.parametrize("seed", range(6))
def test_lookout_kernels_are_the_numpy_formulation(seed):
    """Looks at random traffic (some targets on the own ship, some at and beyond the visual range, heights of
    zero, fog to clear air): the sightings and the generator state are those of the former step, bit for bit."""
    g = np.random.default_rng(seed)
    k = int(g.integers(0, 40))
    heights = g.choice([0.0, 2.0, 12.0, 30.0, 60.0], k)
    vis = float(g.choice([80.0, 900.0, 4000.0, 30000.0]))
    params = LookoutParams(range_quantum_m=float(g.choice([1.0, 50.0, 500.0])))
    new = Lookout(vis, heights, np.random.default_rng(seed), params)
    old = Lookout(vis, heights, np.random.default_rng(seed), params)
    own = g.normal(0.0, 50.0, 2)
    tp = own + g.normal(0.0, 1.0, (k, 2)) * g.choice([0.0, 30.0, 1000.0, 20000.0], (k, 1))
    for n in range(30):
        t = n * 2.5
        moved = tp + n * 10.0
        a, b = new.step(t, moved, own), _former_step(old, t, moved, own)
        assert [(x.t_s, x.target_index, x.bearing_rad.hex(), x.range_m.hex(), x.restricted_visibility) for x in a] \
            == [(x.t_s, x.target_index, x.bearing_rad.hex(), x.range_m.hex(), x.restricted_visibility) for x in b]
        assert new._rng.bit_generator.state == old._rng.bit_generator.state
