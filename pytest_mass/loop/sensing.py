"""The per-step sensor suite of one run: own-ship sensors, radar, AIS, lookout and faults -> Observation.

The runner calls :meth:`SensorSuite.observe` once per step with the true own-ship state; it returns
the :class:`~pytest_mass.interfaces.Observation` the stack sees and keeps what the trace records
(radar scans, AIS reports, sightings; :meth:`SensorSuite.record` adds them to the trace). Faults of
the scenario's ``faults:`` section act on the outputs (:mod:`pytest_mass.sensors.faults`).

Randomness: the radar and own-ship generators are the runner's existing children of the run's
``SeedSequence``; the AIS receiver and the lookout get two further children spawned after them, so
the existing streams are unchanged by adding them.

Settings: ``own_ship.sensors`` holds the own-ship sensor sigmas (:class:`OwnSensorConfig`) and the
sections ``ais:`` and ``lookout:`` (``enabled`` plus the fields of :class:`AisParams` /
:class:`LookoutParams`; both on by default), validated by :meth:`SuiteConfig.from_mapping`.
Most steps nothing but the own-ship sensors is due: AIS and lookout cost one float comparison each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from pytest_mass.errors import ScenarioError
from pytest_mass.interfaces import AisReport, Observation, Sighting
from pytest_mass.scenario.fields import FieldValidator
from pytest_mass.scenario.schema import S175_LENGTH_M, Scenario
from pytest_mass.scenario.yaml_lines import LineMap
from pytest_mass.sensors import ais as ais_mod
from pytest_mass.sensors.ais import AisParams, AisTransponder
from pytest_mass.sensors.ais_plan import AisPlan
from pytest_mass.sensors.faults import FaultSchedule
from pytest_mass.sensors.lookout import Lookout, LookoutParams
from pytest_mass.sensors.own_ship import OwnSensorConfig, OwnShipSensors
from pytest_mass.sensors.radar import Radar, RadarScan
from pytest_mass.sensors.radar_profile import RadarProfile
from pytest_mass.trace import Trace
from pytest_mass.world.geo import LocalFrame
from pytest_mass.world.s175_kernels import REC_EAST, REC_NORTH
from pytest_mass.world.weather import Weather

MODEL_HEIGHT_M = {"s175": 30.0}
"""Default height above the sea of a target model's highest visible part (lookout): the S175 container
ship (depth 15.4 m, draft 8 m) with bridge and mast about 30 m above the waterline (assumption)."""

_AIS_BOUNDS = {"vhf_range_class_a_m": (0.0, 200_000.0), "vhf_range_class_b_m": (0.0, 200_000.0),
               "slot_loss_prob": (0.0, 1.0), "gnss_bias_sigma_m": (0.0, 1000.0), "gnss_bias_tau_s": (1.0, 1e6),
               "gnss_noise_sigma_m": (0.0, 1000.0), "velocity_sigma_mps": (0.0, 10.0),
               "heading_sigma_deg": (0.0, 180.0), "turn_threshold_deg_min": (0.0, 720.0),
               "latency_min_s": (0.0, 60.0), "latency_max_s": (0.0, 60.0), "utc_offset_s": (0.0, 86400.0),
               "schedule_check_s": (0.01, 60.0)}
_LOOKOUT_BOUNDS = {"observer_height_m": (0.0, 200.0), "look_period_s": (0.1, 600.0), "pd_max": (0.0, 1.0),
                   "pd_ramp_frac": (0.01, 1.0), "bearing_sigma_deg": (0.0, 45.0), "range_rel_sigma": (0.0, 2.0),
                   "range_quantum_m": (1.0, 10_000.0), "contrast_threshold": (0.001, 0.5),
                   "acuity_rad": (1e-5, 0.01), "restricted_visibility_m": (0.0, 100_000.0)}


@dataclass(frozen=True)
class SuiteConfig:
    """The own ship's sensor fit: navigation sensor sigmas, AIS receiver, lookout."""

    own: OwnSensorConfig = field(default_factory=OwnSensorConfig)
    ais_enabled: bool = True
    ais: AisParams = field(default_factory=AisParams)
    lookout_enabled: bool = True
    lookout: LookoutParams = field(default_factory=LookoutParams)

    @classmethod
    def from_mapping(cls, data: dict | None, file: str | Path | None = None, lines: LineMap | None = None,
                     prefix: str = "own_ship.sensors") -> SuiteConfig:
        """Validate ``own_ship.sensors``; errors name file, line and field (ScenarioError)."""
        data = dict(data or {})
        v = FieldValidator(file, lines, ScenarioError)
        own_fields = tuple(f.name for f in fields(OwnSensorConfig))
        v.mapping(data, prefix, (*own_fields, "ais", "lookout"))
        sections = {key: data.pop(key) for key in ("ais", "lookout") if key in data}
        own = OwnSensorConfig.from_mapping(data, file=file, lines=lines, prefix=prefix)
        ais_on, ais_params = cls._section(v, sections.get("ais"), f"{prefix}.ais", AisParams, _AIS_BOUNDS)
        look_on, look_params = cls._section(v, sections.get("lookout"), f"{prefix}.lookout", LookoutParams,
                                            _LOOKOUT_BOUNDS)
        return cls(own, ais_on, ais_params, look_on, look_params)

    @staticmethod
    def _section(v: FieldValidator, data: Any, path: str, kind: type, bounds: dict[str, tuple[float, float]]
                 ) -> tuple[bool, Any]:
        if data is None:
            return True, kind()
        v.mapping(data, path, ("enabled", *bounds))
        enabled = v.boolean(data.get("enabled", True), f"{path}.enabled")
        values = {k: v.number(x, f"{path}.{k}", lo=bounds[k][0], hi=bounds[k][1]) for k, x in data.items()
                  if k != "enabled"}
        try:
            return enabled, kind(**values)
        except ValueError as exc:  # cross-field checks (e.g. latency_min_s <= latency_max_s)
            v.fail(path, str(exc))


def target_heights_m(scenario: Scenario) -> np.ndarray:
    """Height of every target's highest visible part: its ``height_m``, else its model's default, scaled
    by the hull's length over the S175's (geometric similarity, assumption; 1 for the default hull)."""
    return np.array([t.height_m if t.height_m is not None else MODEL_HEIGHT_M.get(t.model, 30.0)
                     * (t.hull_m[0] / S175_LENGTH_M) for t in scenario.targets], float)


def target_yaw_rates(headings_rad: np.ndarray, dt_s: float) -> np.ndarray:
    """The targets' rates of turn (K, N): ``np.gradient(np.unwrap(h, axis=1), dt_s, axis=1)`` (zeros for one step).
    A target that holds its heading gets its zeros without the two calls (its unwrapped headings are h + 0.0, their
    differences +0.0: the same zeros), so that a hundred straight runs cost no unwrap of their whole tracks."""
    k, n = headings_rad.shape
    yaw = np.zeros((k, n if n > 1 else 1))
    turning = np.flatnonzero(np.ptp(headings_rad, axis=1) != 0.0) if n > 1 else np.zeros(0, np.int64)
    if turning.size:
        yaw[turning] = np.gradient(np.unwrap(headings_rad[turning], axis=1), dt_s, axis=1)
    return yaw


class SensorSuite:
    """Every sensor of one run and the faults acting on them (see the module docstring)."""

    def __init__(self, scenario: Scenario, weather: Weather, radar_profile: RadarProfile, tr: Trace,
                 line_of_sight: Any, seeds: tuple[np.random.SeedSequence, ...]) -> None:
        radar_ss, sens_ss, ais_ss, look_ss = seeds
        origin = scenario.origin or (0.0, 0.0)
        cfg = SuiteConfig.from_mapping(dict(scenario.own_ship.sensors), file=scenario.source, lines=scenario.lines)
        self.config = cfg
        self.radar = Radar(radar_profile, weather, np.random.default_rng(radar_ss), line_of_sight=line_of_sight,
                           latitude_deg=scenario.origin[0] if scenario.origin else 0.0)
        self.own = OwnShipSensors(cfg.own, np.random.default_rng(sens_ss))
        self.frame = LocalFrame(*origin)
        k = len(scenario.targets)
        self._mmsi = np.array([t.mmsi for t in scenario.targets], np.int64)
        self._ais_class = np.array([t.ais for t in scenario.targets], dtype=str) if k else np.zeros(0, str)
        self._visibility_m = float(weather.visibility_m)
        self.faults = FaultSchedule(scenario.faults, {t.id: j for j, t in enumerate(scenario.targets)})
        self._tr = tr
        self._pos, self._hdg, self._spd = tr.target_position_m, tr.target_heading_rad, tr.target_speed_mps
        self._vel = np.stack([self._spd * np.sin(self._hdg), self._spd * np.cos(self._hdg)], axis=-1)
        dt = scenario.dt_s
        self._yaw = target_yaw_rates(self._hdg, dt)
        self.ais: AisPlan | None = None
        self.lookout: Lookout | None = None
        if cfg.ais_enabled and k:
            # targets at constant speed that never turn keep their reporting interval: no schedule checks
            steady = bool(np.all(np.ptp(self._spd, axis=1) == 0.0) and not np.any(self._yaw))
            params = replace(cfg.ais, schedule_check_s=math.inf) if steady else cfg.ais
            # the whole run's reception planned now: only the VHF range is left for the steps (sensors/ais_plan.py)
            self.ais = AisPlan([AisTransponder(t.mmsi, t.ais) for t in scenario.targets], self.frame,
                               np.random.default_rng(ais_ss), params, dt, self._pos, self._hdg, self._spd, self._yaw)
        if cfg.lookout_enabled and k:
            self.lookout = Lookout.from_weather(weather, target_heights_m(scenario), np.random.default_rng(look_ss),
                                                cfg.lookout)
        self._ais_due = self.ais.next_due_s if self.ais is not None else math.inf
        self._read = self.own.read_floats  # the per-step reading, bound once
        self._faults_any = self.faults.any
        self._scan_due_s = self.radar.next_scan_s - 1e-9  # Radar.scan_due(t) is t >= this
        self._look_due = self.lookout.next_look_s if self.lookout is not None else math.inf
        self.scans: list[RadarScan] = []
        self.ais_rows: list[ais_mod.AisReception] = []
        self.sight_rows: list[tuple[float, int, float, float, float, float]] = []

    def observe(self, i: int, t: float, east_m: float, north_m: float, h: float, s: float, cog: float, r: float,
                u: float, rud: float, rpm: float, roll: float) -> Observation:
        """The observation of step ``i`` at time ``t`` from the true own-ship state (Python floats). Called
        once per step from step 0 on: the GNSS column of the trace is filled in by :meth:`record`. Most steps
        this is the own-ship reading and three float comparisons (radar, AIS, lookout not due)."""
        reading = self._read(t, east_m, north_m, h, s, cog, r, u, rud, rpm)
        faults = self.faults
        if self._faults_any:
            reading = faults.own(t, reading)
        detections = None
        pos = None  # the position as an array, only on the steps that need one
        if t >= self._scan_due_s:  # Radar.scan_due(t)
            radar = self.radar
            pos = np.array((east_m, north_m))
            scan = radar.scan(t, pos, h, np.array([s * math.sin(cog), s * math.cos(cog)]), self._pos[:, i],
                              self._hdg[:, i], self._vel[:, i], self._tr.target_length_m, self._tr.target_beam_m,
                              own_roll_rad=roll)
            self._scan_due_s = radar.next_scan_s - 1e-9
            if not (self._faults_any and faults.radar_out(t)):
                detections = scan.detections
                self.scans.append(scan)
        ais: tuple[AisReport, ...] = ()
        if t >= self._ais_due:
            ais = self._ais(i, t, east_m, north_m)
        sightings: tuple[Sighting, ...] = ()
        if t >= self._look_due:
            sightings = self._look(i, t, np.array((east_m, north_m)) if pos is None else pos)
        if self._faults_any:  # the position after the faults (without faults, the GNSS fixes are the column)
            self._tr.gnss_position_m[i] = reading.position_m
        return Observation(t, reading, detections, ais, sightings)

    def follow_own_ship(self, record: np.ndarray) -> None:
        """Let the AIS receiver take the own ship's true position of past steps from ``record`` ((N, REC_COLS), the
        own ship's record of its nav reads, row ``s`` = step ``s``, filled as the steps are made: ``S175`` with
        ``record_steps``): an AIS transmission then is no event of its own; its VHF range is tested at its
        reception's step, with the own position of its own step (``AisPlan.follow``), and the same reports result."""
        if self.ais is not None:
            self.ais.follow(record[:, REC_EAST], record[:, REC_NORTH])
            self._ais_due = self.ais.next_due_s

    def quiet_until_s(self) -> float:
        """The first time at which a step is not quiet for the sensors (a radar scan, an AIS delivery or a look
        due: :meth:`observe`'s tests are ``t >= quiet_until_s()``); faults are the caller's test."""
        return min(self._scan_due_s, self._ais_due, self._look_due)

    def _ais(self, i: int, t: float, east_m: float, north_m: float) -> tuple[AisReport, ...]:
        """The AIS reports of this step (the plan's transmissions of this step within VHF range of the own ship at
        ``east_m``, ``north_m``, and the pending reports received by ``t``)."""
        sim = self.ais
        assert sim is not None
        got = sim.step(i, t, east_m, north_m)
        self._ais_due = sim.next_due_s
        if self._faults_any:
            got = self.faults.ais(got, self.frame.to_lonlat)
        self.ais_rows.extend(got)
        return tuple([x.report for x in got])

    def _look(self, i: int, t: float, pos: np.ndarray) -> tuple[Sighting, ...]:
        lk = self.lookout
        assert lk is not None
        got = lk.look(t, self._pos[:, i], pos)  # lists (target, bearing, range): no objects of the lookout's own
        self._look_due = lk.next_look_s
        if got is None:
            return ()
        e, n, t = float(pos[0]), float(pos[1]), float(t)
        rows = [(t, k, b, r, e + r * math.sin(b), n + r * math.cos(b)) for k, b, r in zip(*got, strict=True)]
        self.sight_rows.extend(rows)
        return tuple(Sighting(t, row[2], row[3]) for row in rows)

    def record(self, tr: Trace, gnss_rows: int | None = None) -> Trace:
        """Add the GNSS positions delivered in the first ``gnss_rows`` steps (default: all), the AIS reports,
        sightings, fault windows and the lookout's ranges to ``tr`` (returned)."""
        rows = tr.n_steps if gnss_rows is None else min(gnss_rows, tr.n_steps)
        gnss = tr.gnss_position_m
        if not self.faults.any and self.own.fixes:  # each step holds the latest fix (read index = step)
            at = np.array([f[0] for f in self.own.fixes], np.int64)
            fix = np.array([f[1:] for f in self.own.fixes], float).reshape(-1, 2)
            gnss[:rows] = fix[np.maximum(np.searchsorted(at, np.arange(rows), side="right") - 1, 0)]
        gnss[rows:] = 0.0
        n_end = float(tr.t_s[-1]) if tr.n_steps else 0.0
        end = n_end + 1e-9
        rows = [(x.report, x.target_index) for x in self.ais_rows if x.report.t_rx_s <= end]
        if rows:  # one pass over the reports: their floats as rows, their integers as rows
            f = np.array([(x.t_tx_s, x.t_rx_s, x.east_m, x.north_m, x.sog_kn, x.cog_deg) for x, _ in rows], float).T
            ints = np.array([(j, x.mmsi) for x, j in rows], np.int64).T
            tr.ais_t_tx_s, tr.ais_t_rx_s = f[0].copy(), f[1].copy()
            tr.ais_target_index, tr.ais_mmsi = ints[0].copy(), ints[1].copy()
            tr.ais_position_m = f[2:4].T.copy()
            tr.ais_sog_kn, tr.ais_cog_deg = f[4].copy(), f[5].copy()
        srows = [x for x in self.sight_rows if x[0] <= n_end + 1e-9]
        if srows:
            t, k, b, rng, e, n = (np.array(c) for c in zip(*srows, strict=True))
            tr.sight_t_s, tr.sight_target_index = t.astype(float), k.astype(np.int64)
            tr.sight_bearing_rad, tr.sight_range_m = b.astype(float), rng.astype(float)
            tr.sight_position_m = np.column_stack([e, n]).astype(float)
        f = self.faults.faults
        if f:
            tr.fault_kind = np.array([x.kind for x in f], dtype=str)
            tr.fault_start_s = np.array([x.start_s for x in f], float)
            tr.fault_end_s = np.array([x.end_s for x in f], float)
            tr.fault_target = np.array([x.target or "" for x in f], dtype=str)
        tr.target_mmsi = self._mmsi.copy()
        tr.target_ais_class = self._ais_class.copy()
        tr.visibility_m = self._visibility_m
        if self.lookout is not None:
            tr.lookout_range_m = np.asarray(self.lookout.detection_range_m, float)
        return tr
