"""Own-ship sensors: noise statistics, GNSS sample-and-hold, config validation, cost per read."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pytest_mass.errors import ScenarioError
from pytest_mass.scenario.yaml_lines import load_yaml_text
from pytest_mass.sensors.own_ship import OwnSensorConfig, OwnShipSensors


def _read(s, t, pos=(100.0, 200.0), hdg=1.0, sog=5.0, cog=1.1):
    return s.read(t, np.array(pos), hdg, sog, cog, 0.01, 4.8, 0.05, 80.0)


def test_noise_statistics():
    cfg = OwnSensorConfig(gnss_period_s=0.1)
    s = OwnShipSensors(cfg, np.random.default_rng(42))
    rows = [_read(s, 0.1 * i) for i in range(20000)]
    pos = np.array([r.position_m for r in rows]) - [100.0, 200.0]
    hdg = np.array([r.heading_rad for r in rows]) - 1.0
    log = np.array([r.speed_mps for r in rows]) - 4.8
    rate = np.array([r.yaw_rate_rps for r in rows]) - 0.01
    for x, sig in ((pos[:, 0], cfg.gnss_sigma_m), (pos[:, 1], cfg.gnss_sigma_m), (hdg, math.radians(cfg.gyro_sigma_deg)),
                   (log, cfg.log_sigma_mps), (rate, math.radians(cfg.gyro_rate_sigma_dps))):
        assert abs(x.mean()) < 4 * sig / math.sqrt(x.size)
        assert x.std() == pytest.approx(sig, rel=0.03)
    assert abs(np.corrcoef(pos[:, 0], pos[:, 1])[0, 1]) < 0.03


def test_gnss_sample_and_hold():
    s = OwnShipSensors(OwnSensorConfig(gnss_period_s=1.0), np.random.default_rng(0))
    a = _read(s, 0.0).position_m
    b = _read(s, 0.5, pos=(500.0, 500.0)).position_m
    c = _read(s, 1.0, pos=(500.0, 500.0)).position_m
    assert np.array_equal(a, b) and np.hypot(*(c - 500.0)) < 20.0
    # heading is fresh every call
    assert _read(s, 1.1).heading_rad != _read(s, 1.2).heading_rad


def test_deterministic_with_seed():
    r1 = _read(OwnShipSensors(OwnSensorConfig(), np.random.default_rng(7)), 0.0)
    r2 = _read(OwnShipSensors(OwnSensorConfig(), np.random.default_rng(7)), 0.0)
    assert np.array_equal(r1.position_m, r2.position_m) and r1.heading_rad == r2.heading_rad


def test_zero_noise_is_truth():
    cfg = OwnSensorConfig(**{f: 0.0 for f in OwnSensorConfig.__dataclass_fields__ if f != "gnss_period_s"})
    r = _read(OwnShipSensors(cfg, np.random.default_rng(0)), 0.0)
    assert np.array_equal(r.position_m, [100.0, 200.0]) and r.heading_rad == 1.0 and r.sog_mps == 5.0


class _CountingRng:
    """A generator that counts how often it is asked for normal draws."""

    def __init__(self, seed: int) -> None:
        self.rng, self.calls = np.random.default_rng(seed), 0

    def standard_normal(self, *args, **kwargs):
        self.calls += 1
        return self.rng.standard_normal(*args, **kwargs)


def test_noise_is_drawn_in_blocks_not_per_call():
    """What keeps a reading cheap (no test asserts on time): the noise comes from one block draw per few
    thousand steps, and the readings equal those of a plain generator of the same seed."""
    counting = _CountingRng(0)
    s, plain_s = OwnShipSensors(OwnSensorConfig(), counting), OwnShipSensors(OwnSensorConfig(), np.random.default_rng(0))
    pos = np.array([0.0, 0.0])
    n = 20000
    for i in range(n):
        a = s.read(i * 0.1, pos, 0.0, 5.0, 0.0, 0.0, 5.0, 0.0, 80.0)
        b = plain_s.read(i * 0.1, pos, 0.0, 5.0, 0.0, 0.0, 5.0, 0.0, 80.0)
    assert counting.calls <= n // OwnShipSensors._BLOCK + 1
    assert np.array_equal(a.position_m, b.position_m) and a.heading_rad == b.heading_rad


def test_from_mapping_and_errors():
    text = "own_ship:\n  sensors:\n    gnss_sigma_m: 3\n    gyro_sigmadeg: 0.1\n"
    data, lines = load_yaml_text(text)
    with pytest.raises(ScenarioError) as e:
        OwnSensorConfig.from_mapping(data["own_ship"]["sensors"], file="s.yaml", lines=lines)
    err = e.value
    assert err.line == 4 and err.field == "own_ship.sensors.gyro_sigmadeg" and "did you mean 'gyro_sigma_deg'" in str(err)
    data, lines = load_yaml_text("own_ship:\n  sensors:\n    gnss_sigma_m: -3\n")
    with pytest.raises(ScenarioError, match=">= 0") as e:
        OwnSensorConfig.from_mapping(data["own_ship"]["sensors"], file="s.yaml", lines=lines)
    assert e.value.line == 3
    with pytest.raises(ScenarioError, match="must be a number"):
        OwnSensorConfig.from_mapping({"log_sigma_mps": "x"})
    with pytest.raises(ScenarioError, match="> 0"):
        OwnSensorConfig.from_mapping({"gnss_period_s": 0})
    assert OwnSensorConfig.from_mapping({"gnss_sigma_m": 3}).gnss_sigma_m == 3.0
    assert OwnSensorConfig.from_mapping(None) == OwnSensorConfig()


class _FormerOwnShipSensors(OwnShipSensors):
    """The own-ship sensors before issue 19's session 7: each block of noise rows also kept as tuples of floats."""

    def _refill(self) -> None:
        self._reads0 += len(self._noise)
        block = self.rng.standard_normal((self._BLOCK, 9)) * self._scale
        self._noise_array = block
        self._noise = list(zip(*block.T.tolist(), strict=True))
        self._k = 0

    def read_floats(self, t_s, east_m, north_m, heading_rad, sog_mps, cog_rad, yaw_rate_rps, speed_mps, rudder_rad,
                    shaft_rpm):
        from pytest_mass.interfaces import OwnShipReading, wrap_angle

        k = self._k
        try:
            z = self._noise[k]
        except IndexError:
            self._refill()
            k = 0
            z = self._noise[0]
        self._k = k + 1
        if t_s >= self._fix_due_s:
            self._fix(t_s, east_m, north_m, sog_mps, cog_rad, z)
        _, _, _, _, z_gyro, z_rate, z_log, z_rudder, z_rpm = z
        return OwnShipReading(t_s, self._fix_pos.copy(), self._fix_sog, self._fix_cog,
                              wrap_angle(heading_rad + z_gyro, 0.0), yaw_rate_rps + z_rate, speed_mps + z_log,
                              rudder_rad + z_rudder, shaft_rpm + z_rpm)


def test_reads_are_the_former_tuple_blocks_reads() -> None:
    """The reads take their noise row from the block array (a list per read, no block of tuples): the same readings
    and fixes as the former form, over three blocks (the refills at 4096 and 8192 reads)."""
    cfg = OwnSensorConfig()
    new, old = OwnShipSensors(cfg, np.random.default_rng(5)), _FormerOwnShipSensors(cfg, np.random.default_rng(5))
    old._noise = []
    g = np.random.default_rng(1)
    for i in range(9000):
        x = (i * 0.1, *g.normal(0.0, 100.0, 2).tolist(), *g.uniform(0.0, 6.3, 1).tolist(),
             *g.uniform(0.0, 10.0, 2).tolist(), *g.normal(0.0, 0.01, 1).tolist(), 8.0, 0.01, 60.0)
        a, b = new.read_floats(*x), old.read_floats(*x)
        assert repr(a) == repr(b) and a.position_m.tobytes() == b.position_m.tobytes()
    assert new.fixes == old.fixes and len(new.fixes) > 100
    assert np.array_equal(new.noise_block, old.noise_block)
