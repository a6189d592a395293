"""AIS receiver on own ship: scheduled position reports of the targets, their errors, NMEA coding.

Model (parameters, values and sources in docs/SENSORS.md):

* Reporting intervals of the dynamic position report exactly per ITU-R M.1371-5, Annex 1, Table 1
  (class A: 3 min at anchor/moored and <= 3 kn; 10 s for 0-14 kn, 3 1/3 s when also changing course;
  6 s for 14-23 kn, 2 s when also changing course; 2 s above 23 kn. Class B "CS": 3 min below 2 kn,
  otherwise 30 s). "Changing course" is a rate of turn above 5 deg in 30 s (10 deg/min), the
  threshold for the direction-of-turn indication in the IALA Guidelines on the Universal AIS
  (Vol. 1, part II, "ROT sensor input"). Reports follow a regular schedule (SOTDMA keeps its slots for
  several frames), with a random phase per target; the schedule is re-checked every
  ``schedule_check_s`` and a shortened interval brings the next report forward.
* Errors of the reporting ship's own GNSS: a per-target first-order Gauss-Markov bias (a bounded
  random walk, exact discretisation between reports) plus white noise per axis, sized to the GPS SPS
  Performance Standard (4th ed., 2008, sec. 3.8: <= 9 m 95 % horizontal, global average); white noise
  on the GNSS velocity (SOG/COG) and on the gyro heading. The report position is the GNSS antenna's
  (an optional per-target antenna offset from the reference point).
* Reception: a hard VHF range limit per transponder class, an independent slot-loss probability per
  report, AIS off per target (class ``"none"``), and a latency from the fix to our receiver output.
* Values quantised as AIS sends them (lat/lon 1/10000 min, SOG 0.1 kn, COG 0.1 deg, heading 1 deg,
  ROT as 4.733 sqrt(deg/min)); :func:`to_nmea` / :func:`from_nmea` code real ``!AIVDM`` sentences
  with ``pyais`` (message 1 for class A, 18 for class B).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pyais import decode as _pyais_decode
from pyais import encode_dict as _pyais_encode

from pytest_mass.interfaces import AisReport
from pytest_mass.sensors.ais_kernels import fixes, receive, schedule
from pytest_mass.world.geo import LocalFrame

KN_MPS = 1852.0 / 3600.0  # one knot in m/s
NM_M = 1852.0
AIS_CLASSES = ("class_a", "class_b", "none")
NAV_UNDER_WAY, NAV_AT_ANCHOR, NAV_MOORED = 0, 1, 5
LATLON_UNITS_PER_DEG = 600_000.0  # 1/10000 min
HEADING_NOT_AVAILABLE = 511
# ITU-R M.1371-5 Annex 1 Table 1, seconds.
CLASS_A_ANCHORED_S = 180.0
CLASS_A_SLOW_S = 10.0
CLASS_A_SLOW_TURNING_S = 10.0 / 3.0
CLASS_A_MEDIUM_S = 6.0
CLASS_A_MEDIUM_TURNING_S = 2.0
CLASS_A_FAST_S = 2.0
CLASS_B_CS_SLOW_S = 180.0
CLASS_B_CS_S = 30.0

LonLatFn = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class AisTransponder:
    """AIS fit of one target. ``ais_class`` is ``"class_a"``, ``"class_b"`` (class B "CS") or ``"none"``.

    ``heading_sensor`` None means: class A sends the gyro heading, class B sends 511 (not available),
    as most class B fits have no heading input. ``antenna_offset_m`` is the GNSS antenna position
    (forward, starboard) from the reference point the world moves.
    """

    mmsi: int
    ais_class: str = "class_a"
    nav_status: int = NAV_UNDER_WAY
    heading_sensor: bool | None = None
    antenna_offset_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.ais_class not in AIS_CLASSES:
            raise ValueError(f"ais_class must be one of {AIS_CLASSES}, got {self.ais_class!r}")
        if not 0 < int(self.mmsi) < 1_000_000_000:
            raise ValueError(f"mmsi must have at most 9 digits, got {self.mmsi!r}")
        if not 0 <= int(self.nav_status) <= 15:
            raise ValueError(f"nav_status must be 0..15, got {self.nav_status!r}")

    @property
    def sends_heading(self) -> bool:
        return self.ais_class == "class_a" if self.heading_sensor is None else bool(self.heading_sensor)


@dataclass(frozen=True)
class AisParams:
    """Receiver and error parameters (values and sources in docs/SENSORS.md)."""

    vhf_range_class_a_m: float = 20.0 * NM_M
    vhf_range_class_b_m: float = 15.0 * NM_M
    slot_loss_prob: float = 0.05
    gnss_bias_sigma_m: float = 3.0  # per axis, stationary sigma of the Gauss-Markov bias
    gnss_bias_tau_s: float = 600.0
    gnss_noise_sigma_m: float = 1.5  # per axis, white
    velocity_sigma_mps: float = 0.05  # per axis, white (GNSS Doppler velocity -> SOG/COG)
    heading_sigma_deg: float = 0.5  # gyro heading, white
    turn_threshold_deg_min: float = 10.0  # "changing course": more than 5 deg in 30 s
    latency_min_s: float = 0.2
    latency_max_s: float = 1.0
    utc_offset_s: float = 0.0  # UTC second of simulation time 0 (for the time stamp field)
    schedule_check_s: float = 1.0  # how often a shortened interval (speeding up, turning) is noticed

    def __post_init__(self) -> None:
        if not 0.0 <= self.slot_loss_prob <= 1.0:
            raise ValueError(f"slot_loss_prob must be in [0, 1], got {self.slot_loss_prob}")
        if not 0.0 <= self.latency_min_s <= self.latency_max_s:
            raise ValueError("need 0 <= latency_min_s <= latency_max_s")
        if self.gnss_bias_tau_s <= 0:
            raise ValueError("gnss_bias_tau_s must be > 0")
        if self.schedule_check_s <= 0:
            raise ValueError("schedule_check_s must be > 0")


@dataclass(frozen=True, slots=True)
class AisReception:
    """One received position report: the seam's :class:`~pytest_mass.interfaces.AisReport` (what the
    stack gets, values as AIS quantises them) plus what only the harness knows or the radio carries.

    ``target_index`` is ground-truth bookkeeping (which scenario target sent it; -1 when decoded from
    NMEA); ``utc_second`` is the AIS time stamp field (0-59) of the message.
    """

    report: AisReport
    target_index: int
    utc_second: int


# --------------------------------------------------------------------------------------------
# reporting intervals and AIS quantisation

def class_a_interval_s(sog_kn: np.ndarray, changing_course: np.ndarray,
                       anchored: np.ndarray) -> np.ndarray:
    """Class A reporting interval (s), ITU-R M.1371-5 Annex 1 Table 1 (vectorised).

    Band edges: 14 kn belongs to 0-14 kn, 23 kn to 14-23 kn; at anchor/moored only up to 3 kn.
    """
    sog = np.asarray(sog_kn, dtype=float)
    turning = np.asarray(changing_course, dtype=bool)
    slow = np.where(turning, CLASS_A_SLOW_TURNING_S, CLASS_A_SLOW_S)
    medium = np.where(turning, CLASS_A_MEDIUM_TURNING_S, CLASS_A_MEDIUM_S)
    out = np.where(sog <= 14.0, slow, np.where(sog <= 23.0, medium, CLASS_A_FAST_S))
    return np.where(np.asarray(anchored, dtype=bool) & (sog <= 3.0), CLASS_A_ANCHORED_S, out)


def class_b_cs_interval_s(sog_kn: np.ndarray) -> np.ndarray:
    """Class B "CS" reporting interval (s): 3 min below 2 kn, otherwise 30 s (ITU-R M.1371-5)."""
    return np.where(np.asarray(sog_kn, dtype=float) < 2.0, CLASS_B_CS_SLOW_S, CLASS_B_CS_S)


def quantise_latlon_deg(deg: np.ndarray | float) -> np.ndarray:
    """Latitude or longitude on the AIS grid of 1/10000 minute."""
    return np.rint(np.asarray(deg, dtype=float) * LATLON_UNITS_PER_DEG) / LATLON_UNITS_PER_DEG


def quantise_rot_deg_min(rot_deg_min: np.ndarray | float) -> np.ndarray:
    """Rate of turn as a message 1 carries it: ROT_AIS = round(4.733 sqrt(|ROT|)) (<= 126, i.e.
    708 deg/min), read back as round((ROT_AIS / 4.733)^2) deg/min (ITU-R M.1371-5, message 1)."""
    r = np.asarray(rot_deg_min, dtype=float)
    code = np.minimum(np.rint(4.733 * np.sqrt(np.abs(r))), 126.0)
    return np.copysign(np.rint((code / 4.733) ** 2), r) * (code > 0)


def _lonlat_point_fn(geo: LocalFrame | LonLatFn) -> Callable[[float, float], tuple[float, float]]:
    """One point's (lon_deg, lat_deg): the frame's scalar path, or the user's array callable on one point."""
    if isinstance(geo, LocalFrame):  # the frame's compiled point conversion (geo.lonlat_point)
        return geo.to_lonlat_point

    def point(east_m: float, north_m: float) -> tuple[float, float]:
        lon, lat = geo(np.array([east_m]), np.array([north_m]))
        return float(np.ravel(lon)[0]), float(np.ravel(lat)[0])

    return point


def _quantised_rot(rot_deg_min: float) -> float:
    """:func:`quantise_rot_deg_min` of one float (the same operations: ``x ** 2`` of an array is ``x * x``)."""
    code = min(float(round(4.733 * math.sqrt(abs(rot_deg_min)))), 126.0)
    q = code / 4.733
    return math.copysign(float(round(q * q)), rot_deg_min) * (code > 0)


def _t_rx(received: AisReception) -> float:
    return received.report.t_rx_s


def _quantised_deg(deg: float) -> float:
    """:func:`quantise_latlon_deg` of one float (``round`` is round-half-even like ``np.rint``)."""
    return round(deg * LATLON_UNITS_PER_DEG) / LATLON_UNITS_PER_DEG


# --------------------------------------------------------------------------------------------
# the receiver

class AisSimulator:
    """Stateful AIS reception of K targets on own ship; create one per run.

    ``geo`` converts local east/north metres to (lon_deg, lat_deg): a
    :class:`~pytest_mass.world.geo.LocalFrame` or a callable ``f(east_m, north_m) -> (lon, lat)``.
    Call :meth:`step` every simulation step; it returns the reports our receiver puts out in that step.
    """

    def __init__(self, transponders: Sequence[AisTransponder], geo: LocalFrame | LonLatFn,
                 rng: np.random.Generator, params: AisParams | None = None) -> None:
        self.transponders = tuple(transponders)
        self.params = params or AisParams()
        self._to_lonlat_point = _lonlat_point_fn(geo)
        self._rng = rng
        p = self.params
        k = len(self.transponders)
        cls = [t.ais_class for t in self.transponders]
        self._class_a = np.array([c == "class_a" for c in cls], dtype=bool)
        self._enabled = np.array([c != "none" for c in cls], dtype=bool)
        self._anchored = np.array([t.nav_status in (NAV_AT_ANCHOR, NAV_MOORED) for t in self.transponders],
                                  dtype=bool)
        self._range_m = np.where(self._class_a, p.vhf_range_class_a_m, p.vhf_range_class_b_m)
        self._offset_m = np.array([t.antenna_offset_m for t in self.transponders], dtype=float).reshape(k, 2)
        self._bias_m = rng.normal(0.0, p.gnss_bias_sigma_m, size=(k, 2))
        self._bias_t_s = np.full(k, math.nan)
        self._last_s = np.full(k, math.nan)  # last scheduled report time
        self._next_s = np.full(k, math.inf)  # next scheduled report time
        self._earliest_s = -math.inf if self._enabled.any() else math.inf  # skip steps before this
        self._interval_s = np.zeros(k)  # the intervals of the latest schedule check
        self._phased = False  # the random phase of the first report is drawn
        self._pending: list[AisReception] = []
        self.transmitted = np.zeros(k, dtype=np.int64)  # reports sent per target (before losses)
        # per target: what every report of it carries (message 1 for class A, 18 with status 15 for class B)
        self._report_static = tuple((int(t.mmsi), t.ais_class, 1 if t.ais_class == "class_a" else 18,
                                     int(t.nav_status) if t.ais_class == "class_a" else 15) for t in self.transponders)
        self._sends_heading = np.array([t.sends_heading for t in self.transponders], dtype=bool)
        # a LocalFrame's point conversion runs inside the reports' kernel (its projection constants); another
        # callable is called per heard report
        self._lonlat = None if isinstance(geo, LocalFrame) else self._to_lonlat_point
        self._lonlat_args = (geo._lon0_rad, geo._y0_m, 2.0) if isinstance(geo, LocalFrame) else (0.0, 0.0, 2.0)

    def next_due_s(self) -> float:
        """Earliest time at which :meth:`step` can do anything (a schedule check or a pending report);
        the caller may skip the call before it (one float comparison per step)."""
        return min(self._earliest_s, self._pending[0].report.t_rx_s) if self._pending else self._earliest_s

    def intervals_s(self, speeds_mps: np.ndarray, yaw_rates_rad_s: np.ndarray) -> np.ndarray:
        """Current nominal reporting interval of every target (inf for AIS off)."""
        sog_kn = np.asarray(speeds_mps, dtype=float) / KN_MPS
        turning = np.abs(np.degrees(np.asarray(yaw_rates_rad_s, dtype=float)) * 60.0) > \
            self.params.turn_threshold_deg_min
        out = np.where(self._class_a, class_a_interval_s(sog_kn, turning, self._anchored),
                       class_b_cs_interval_s(sog_kn))
        return np.where(self._enabled, out, math.inf)

    def step(self, t_s: float, positions_m: np.ndarray, headings_rad: np.ndarray, speeds_mps: np.ndarray,
             yaw_rates_rad_s: np.ndarray, own_position_m: np.ndarray,
             courses_rad: np.ndarray | None = None) -> list[AisReception]:
        """Reports received in this step, in order of reception time.

        ``positions_m`` (K, 2) true [east, north] of the targets' reference points; ``headings_rad``,
        ``speeds_mps`` (over ground), ``yaw_rates_rad_s`` (K,); ``courses_rad`` (K,) the true course
        over ground (default: the heading). Cheap when no report is due.
        """
        t = float(t_s)
        pending = self._pending
        if t < self._earliest_s and (not pending or t < pending[0].report.t_rx_s):
            return []
        if t >= self._earliest_s:
            self._schedule(t, positions_m, headings_rad, speeds_mps, yaw_rates_rad_s, own_position_m,
                           courses_rad)
        return self.deliver(t)

    def deliver(self, t_s: float) -> list[AisReception]:
        """The pending reports received by ``t_s``, in order of reception time (no schedule check)."""
        t = float(t_s)
        pending = self._pending
        k = 0
        while k < len(pending) and pending[k].report.t_rx_s <= t:
            k += 1
        out = pending[:k]
        del pending[:k]
        return out

    def _schedule(self, t: float, positions_m, headings_rad, speeds_mps, yaw_rates_rad_s,
                  own_position_m, courses_rad) -> None:
        """The schedule check at ``t`` (:func:`pytest_mass.sensors.ais_kernels.schedule`: the intervals, a
        shorter interval bringing the next report forward, the due targets) and the due targets' reports."""
        # contiguous (a strided view of the trace's columns costs each kernel call ~1 us more per argument)
        speeds = np.ascontiguousarray(speeds_mps, dtype=float)
        yaw_rates = np.ascontiguousarray(yaw_rates_rad_s, dtype=float)
        if not self._phased:  # random phase: the last report was up to one interval ago
            self._phased = True
            interval = self.intervals_s(speeds, yaw_rates)
            first = self._enabled & np.isnan(self._last_s)
            if first.any():
                self._last_s[first] = t - self._rng.uniform(0.0, 1.0, size=int(first.sum())) * interval[first]
                self._next_s[first] = self._last_s[first] + interval[first]
        due, self._earliest_s, decay = schedule(t, speeds, yaw_rates, self._class_a, self._enabled, self._anchored,
                                                self.params.turn_threshold_deg_min, self._last_s, self._next_s,
                                                self._interval_s, self.params.schedule_check_s, self._bias_t_s,
                                                self.params.gnss_bias_tau_s, self.transmitted)
        if due.size:
            self._transmit(t, due, decay, positions_m, headings_rad, speeds, yaw_rates, own_position_m, courses_rad)

    def _transmit(self, t: float, due: np.ndarray, decay_args: np.ndarray, positions_m, headings_rad, speeds_mps,
                  yaw_rates_rad_s, own_position_m, courses_rad) -> None:
        """The due targets' fixes and transmissions (``decay_args``: their exponents -dt / tau of the GNSS-bias
        decay, from the schedule kernel, which counted the transmissions); the heard ones join the pending reports.

        Per target: the GNSS bias ``b = a b + sqrt(1 - a^2) w`` with ``a = exp(-dt / tau)``, the antenna
        position ``p + f_fwd [sin h, cos h] + f_stbd [cos h, -sin h] + b + noise``, the GNSS velocity
        ``sog [sin cog, cos cog] + noise`` and the gyro heading with noise. The random draws are one
        vector per kind for all due targets, in that order, then the slot losses and latencies, from two
        generator calls (``Generator.normal`` is ``0 + sigma z`` and ``uniform`` ``lo + (hi - lo) u``, element
        by element from the same stream). The arithmetic of all due targets is one kernel
        (:func:`pytest_mass.sensors.ais_kernels.fixes`) between NumPy's exp and arctan2 (whose last bits can
        differ from libm's), and the heard reports' lon/lat and quantisation another
        (:func:`~pytest_mass.sensors.ais_kernels.receive`); only their objects are Python (issue 19).
        """
        p, rng, n = self.params, self._rng, due.size
        z = rng.standard_normal(7 * n)
        u = rng.random(2 * n)
        decay = np.exp(decay_args)
        hdgs = np.ascontiguousarray(headings_rad, dtype=float)
        fx, heard = fixes(due, decay, z, u, self._bias_m, self._bias_t_s, t, hdgs,
                          hdgs if courses_rad is None else np.ascontiguousarray(courses_rad, dtype=float), speeds_mps,
                          np.ascontiguousarray(positions_m, dtype=float).reshape(-1, 2),
                          self._offset_m, np.asarray(own_position_m, dtype=float).reshape(2), self._range_m,
                          p.gnss_bias_sigma_m, p.gnss_noise_sigma_m, p.velocity_sigma_mps, p.heading_sigma_deg,
                          p.slot_loss_prob, p.latency_min_s, p.latency_max_s - p.latency_min_s)
        if not heard.size:
            return
        rows = receive(t, heard, fx, np.arctan2(fx[2], fx[3]), yaw_rates_rad_s,
                       self._class_a, self._sends_heading, self._lonlat is None, *self._lonlat_args).tolist()
        utc_second = int(math.floor(t + p.utc_offset_s)) % 60
        pending, static, point = self._pending, self._report_static, self._lonlat
        for i, t_rx, lat, lon, east, north, sog, cog, hdg, rot in zip(heard.tolist(), *rows, strict=True):
            mmsi, ais_class, msg_type, nav_status = static[i]
            if point is not None:  # a user's lon/lat callable: one point per heard report
                lon, lat = point(east, north)
                lat, lon = _quantised_deg(lat), _quantised_deg(lon)
            pending.append(AisReception(AisReport(t, t_rx, mmsi, ais_class, msg_type, nav_status, lat, lon, east,
                                                  north, sog, cog, hdg, rot), i, utc_second))
        if len(pending) > 1:
            pending.sort(key=_t_rx)


# --------------------------------------------------------------------------------------------
# NMEA 0183 !AIVDM coding (pyais)

def to_nmea(received: AisReception, radio_channel: str = "A") -> list[str]:
    """``!AIVDM`` sentence(s) of a report: message 1 (class A) or 18 (class B "CS")."""
    report = received.report
    heading = HEADING_NOT_AVAILABLE if math.isnan(report.heading_deg) else int(round(report.heading_deg)) % 360
    common = {"mmsi": int(report.mmsi), "lat": report.lat_deg, "lon": report.lon_deg,
              "speed": report.sog_kn, "course": report.cog_deg, "heading": heading,
              "second": int(received.utc_second), "accuracy": False, "raim": False}
    if report.msg_type == 1:
        data = {"type": 1, "status": int(report.nav_status),
                "turn": -128 if math.isnan(report.rot_deg_min) else float(report.rot_deg_min), **common}
    elif report.msg_type == 18:
        data = {"type": 18, "cs": True, **common}
    else:
        raise ValueError(f"only message types 1 and 18 are supported, got {report.msg_type}")
    return _pyais_encode(data, talker_id="AI", sentence_type="VDM", radio_channel=radio_channel)


def _tx_time_from_second(second: int, t_rx_s: float, utc_offset_s: float) -> float:
    """Latest whole UTC second at or before reception whose second-of-minute is ``second``."""
    if not (0 <= second <= 59 and math.isfinite(t_rx_s)):
        return math.nan
    whole = math.floor(t_rx_s + utc_offset_s)
    return whole - (whole - second) % 60 - utc_offset_s


def from_nmea(sentences: Sequence[str] | str, frame: LocalFrame | None = None, t_rx_s: float = math.nan,
              utc_offset_s: float = 0.0) -> AisReception:
    """Decode message 1/2/3 or 18 sentences into an :class:`AisReception` (``target_index`` -1).

    ``frame`` gives ``east_m``/``north_m`` (else NaN). With the reception time ``t_rx_s`` the
    transmit time is rebuilt from the time stamp (the whole second; NaN without it).
    """
    msg = _pyais_decode(*([sentences] if isinstance(sentences, str) else list(sentences)))
    d = msg.asdict()
    kind = int(d["msg_type"])
    if kind not in (1, 2, 3, 18):
        raise ValueError(f"not a position report of message 1, 2, 3 or 18: type {kind}")
    lat = float(quantise_latlon_deg(float(d["lat"])))  # pyais rounds to 1e-6 deg; snap back to the grid
    lon = float(quantise_latlon_deg(float(d["lon"])))
    east = north = math.nan
    if frame is not None:
        e, n = frame.to_local(lon, lat)
        east, north = float(e), float(n)
    heading = int(d["heading"])
    turn = float(d.get("turn", -128.0)) if kind != 18 else -128.0
    second = int(d["second"])
    return AisReception(AisReport(
        t_tx_s=_tx_time_from_second(second, t_rx_s, utc_offset_s), t_rx_s=float(t_rx_s),
        mmsi=int(d["mmsi"]), ais_class="class_b" if kind == 18 else "class_a", msg_type=kind,
        nav_status=int(d.get("status", 15)), lat_deg=lat, lon_deg=lon, east_m=east, north_m=north,
        sog_kn=float(d["speed"]), cog_deg=float(d["course"]),
        heading_deg=math.nan if heading == HEADING_NOT_AVAILABLE else float(heading),
        rot_deg_min=math.nan if abs(turn) >= 127 else turn), -1, second)
