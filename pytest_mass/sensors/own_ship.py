"""Own-ship navigation sensors (GNSS, gyro compass, rate gyro, speed log, feedback) with noise.

The stack never sees ground truth: :class:`OwnShipSensors` turns the true own-ship state into an
:class:`~pytest_mass.interfaces.OwnShipReading` with zero-mean Gaussian errors. GNSS position, SOG
and COG are sampled every ``gnss_period_s`` and held in between (first fix at the first call).

Default accuracies (1 sigma) are typical of current equipment and inside the IMO performance
standards: GNSS MSC.112(73) (GPS 13 m, DGPS 10 m horizontal at 95 %; a modern SBAS/DGNSS receiver
gives about 2 m per axis), gyro compass A.424(XI) (settle-point error <= 0.75 deg sec(lat), random
error <= 0.25 deg RMS), rate-of-turn indicator A.526(13), speed log MSC.96(72) (error <= 2 % of
speed or 0.2 kn). COG noise grows at low speed: sigma_COG = hypot(cog_sigma, sog_sigma / SOG).
Noise is pre-drawn in blocks so that a read costs a few microseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from pytest_mass.errors import ScenarioError
from pytest_mass.interfaces import OwnShipReading, wrap_angle
from pytest_mass.scenario.fields import FieldValidator
from pytest_mass.scenario.yaml_lines import LineMap

SENSOR_MAX = {"gnss_sigma_m": 1000.0, "gnss_period_s": 60.0, "sog_sigma_mps": 10.0, "cog_sigma_deg": 180.0,
              "gyro_sigma_deg": 180.0, "gyro_rate_sigma_dps": 10.0, "log_sigma_mps": 10.0, "rudder_sigma_deg": 35.0,
              "shaft_rpm_sigma": 100.0}
"""Upper bounds of the sensor settings (an error sigma above these is no longer a navigation sensor)."""


@dataclass(frozen=True)
class OwnSensorConfig:
    """1-sigma errors of the own-ship sensors (SI units except the *_deg / *_dps fields)."""

    gnss_sigma_m: float = 2.0  # per axis (east, north)
    gnss_period_s: float = 1.0  # fix interval, sample-and-hold in between
    sog_sigma_mps: float = 0.05
    cog_sigma_deg: float = 0.5
    gyro_sigma_deg: float = 0.25
    gyro_rate_sigma_dps: float = 0.05
    log_sigma_mps: float = 0.05
    rudder_sigma_deg: float = 0.1
    shaft_rpm_sigma: float = 0.5

    @classmethod
    def from_mapping(cls, data: dict | None, file: str | Path | None = None, lines: LineMap | None = None,
                     prefix: str = "own_ship.sensors") -> OwnSensorConfig:
        """Validate a mapping; unknown fields (with a close match), wrong types and negatives -> ScenarioError."""
        if data is None:
            return cls()
        v = FieldValidator(file, lines, ScenarioError)
        if not isinstance(data, dict):
            v.fail(prefix, f"must be a mapping of sensor fields, got {type(data).__name__}")
        v.mapping(data, prefix, tuple(f.name for f in fields(cls)))
        values = {key: v.number(x, f"{prefix}.{key}", lo=0.0, lo_open=key == "gnss_period_s", hi=SENSOR_MAX[key])
                  for key, x in data.items()}
        return cls(**values)


F_NEXT, F_DUE, F_E, F_N, F_SOG, F_COG, F_K, F_READS0, F_NFIX = range(9)
"""The sensors' read and fix state as a vector (:meth:`OwnShipSensors.state_vector`, for the runner's quiet-step
kernel, ``loop/quiet.py``): next and due fix time, the fix (east, north, SOG, COG), the read index in the block,
the reads before the block, and the number of new fixes the kernel wrote."""
N_FIX_STATE = 9


class OwnShipSensors:
    """Noisy own-ship readings from the true state (see module docstring).

    The noise is drawn in blocks of ``_BLOCK`` rows of nine standard normals (GNSS east and north, SOG,
    COG, gyro, rate gyro, log, rudder, shaft), each column but COG's already multiplied by its sigma
    (COG's sigma depends on the speed); ``fixes`` lists every GNSS fix as ``(read index, east_m,
    north_m)`` (the read index counts the calls of :meth:`read` from 0).
    """

    _BLOCK = 4096

    def __init__(self, config: OwnSensorConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        c = config
        self._gyro = math.radians(c.gyro_sigma_deg)
        self._rate = math.radians(c.gyro_rate_sigma_dps)
        self._cog = math.radians(c.cog_sigma_deg)
        self._rudder = math.radians(c.rudder_sigma_deg)
        self._scale = np.array([c.gnss_sigma_m, c.gnss_sigma_m, c.sog_sigma_mps, 1.0, self._gyro, self._rate,
                                c.log_sigma_mps, self._rudder, c.shaft_rpm_sigma])
        self._noise_array = np.zeros((0, 9))  # a block of scaled normal rows
        self._k = 0
        self._reads0 = 0  # reads before the current block
        self._next_fix_s = -math.inf
        self._fix_due_s = -math.inf  # _next_fix_s less the 1e-9 s tolerance
        self._fix_pos = np.zeros(2)
        self._fix_sog = 0.0
        self._fix_cog = 0.0
        self.fixes: list[tuple[int, float, float]] = []

    @property
    def noise_block(self) -> np.ndarray:
        """The current block of scaled noise rows (the rows :meth:`read` uses), empty before the first read."""
        return self._noise_array

    @property
    def cog_sigma_rad(self) -> float:
        return self._cog

    def state_vector(self, out: np.ndarray) -> None:
        """The read and fix state into ``out`` (layout ``F_*``; ``F_NFIX`` = 0)."""
        pos = self._fix_pos
        out[:] = (self._next_fix_s, self._fix_due_s, pos[0], pos[1], self._fix_sog, self._fix_cog, self._k,
                  self._reads0, 0.0)

    def take_state_vector(self, state: np.ndarray, fixes: np.ndarray) -> None:
        """A state vector back (after the kernel's reads), and its new fixes, rows ``0 .. state[F_NFIX] - 1`` of
        ``fixes`` (read index, east, north), appended to :attr:`fixes`."""
        nxt, due, e, n, sog, cog, k, _, n_new = state.tolist()
        self._k = int(k)
        if n_new:
            self._next_fix_s, self._fix_due_s = nxt, due
            self._fix_pos = np.array((e, n))
            self._fix_sog, self._fix_cog = sog, cog
            self.fixes.extend((int(a), b, c) for a, b, c in fixes[:int(n_new)].tolist())

    def _refill(self) -> None:
        # sigma * z, as the per-read products were (a product of two floats is the same either way round)
        self._reads0 += len(self._noise_array)
        # an array (the runner's quiet-step kernel reads most rows, loop/quiet.py); a read takes its row as a list of
        # floats (a short-lived list: no block of long-lived objects for the collector)
        self._noise_array = self.rng.standard_normal((self._BLOCK, 9)) * self._scale
        self._k = 0

    def read(self, t_s: float, position_m, heading_rad: float, sog_mps: float, cog_rad: float,
             yaw_rate_rps: float, speed_mps: float, rudder_rad: float, shaft_rpm: float) -> OwnShipReading:
        """One reading at ``t_s`` (``position_m``: [east, north]). GNSS values are refreshed every ``gnss_period_s``."""
        return self.read_floats(float(t_s), float(position_m[0]), float(position_m[1]), float(heading_rad),
                                float(sog_mps), float(cog_rad), float(yaw_rate_rps), float(speed_mps),
                                float(rudder_rad), float(shaft_rpm))

    def read_floats(self, t_s: float, east_m: float, north_m: float, heading_rad: float, sog_mps: float,
                    cog_rad: float, yaw_rate_rps: float, speed_mps: float, rudder_rad: float,
                    shaft_rpm: float) -> OwnShipReading:
        """:meth:`read` of Python floats (the sensor suite's per-step call: no conversions)."""
        k = self._k
        block = self._noise_array
        if k >= len(block):  # the block is used up (or none drawn yet)
            self._refill()
            k = 0
            block = self._noise_array
        z = block[k].tolist()
        self._k = k + 1
        if t_s >= self._fix_due_s:
            self._fix(t_s, east_m, north_m, sog_mps, cog_rad, z)
        _, _, _, _, z_gyro, z_rate, z_log, z_rudder, z_rpm = z
        return OwnShipReading(t_s, self._fix_pos.copy(), self._fix_sog, self._fix_cog,
                              wrap_angle(heading_rad + z_gyro, 0.0), yaw_rate_rps + z_rate, speed_mps + z_log,
                              rudder_rad + z_rudder, shaft_rpm + z_rpm)

    def _fix(self, t_s: float, east_m: float, north_m: float, sog_mps: float, cog_rad: float,
             z: list[float]) -> None:
        """A new GNSS fix (position, SOG, COG) from the true values and this read's noise row ``z``."""
        c = self.config
        self._next_fix_s = (t_s if self._next_fix_s == -math.inf else self._next_fix_s) + c.gnss_period_s
        if self._next_fix_s <= t_s:  # a long gap between calls
            self._next_fix_s = t_s + c.gnss_period_s
        self._fix_due_s = self._next_fix_s - 1e-9
        self._fix_pos = np.array([east_m + z[0], north_m + z[1]])
        self._fix_sog = float(abs(sog_mps + z[2]))
        s_cog = math.hypot(self._cog, c.sog_sigma_mps / max(abs(sog_mps), 1e-3))
        self._fix_cog = float(wrap_angle(cog_rad + min(s_cog, math.pi) * z[3], 0.0))
        self.fixes.append((self._reads0 + self._k - 1, *self._fix_pos.tolist()))
