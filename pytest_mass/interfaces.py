"""The seam between the harness (the simulated world) and the autonomy stack under test.

Data flows one way per step: the world produces an :class:`Observation` (only what real sensors
give: own-ship GNSS/gyro/log readings, radar detections, AIS reports and lookout sightings), the
stack answers with a
:class:`Command` (rudder angle and shaft speed), and after every step the harness reads the
stack's :class:`Telemetry` (tracks, collision-avoidance trigger, plan, desired heading and speed),
which it records and scores. The stack never sees ground truth.

Conventions: local east-north frame in metres around the scenario origin; arrays ``[east, north]``;
headings and bearings are compass angles in radians (0 = north, pi/2 = east, clockwise positive);
SI units, with units in names.

A stack is any object with ``reset``, ``step`` and ``telemetry`` (see :class:`Stack`); select one
with ``pytest --mass-stack module:attr`` (``attr`` is a class or a zero-argument factory). A stack
may also offer a compiled form of its quiet steps (:class:`QuietSteps`), which the harness then runs
in one kernel call for a whole stretch of steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, TypeVar, runtime_checkable

import numpy as np

TWO_PI = 2.0 * math.pi
_A = TypeVar("_A", float, np.ndarray)


def wrap_angle(angle_rad: _A, start_rad: float = -math.pi) -> _A:
    """``angle_rad`` wrapped into ``[start_rad, start_rad + 2 pi)``, for floats and NumPy arrays.

    The one angle-wrap helper of the project (harness and baseline stack): the default gives a
    signed difference in [-pi, pi); ``start_rad=0`` a compass heading in [0, 2 pi).
    """
    # w = ((a - start) mod 2 pi) + start
    w = (angle_rad - start_rad) % TWO_PI + start_rad
    if isinstance(w, float) and w >= start_rad + TWO_PI:  # (tiny negative) % 2 pi rounds up to 2 pi
        w = start_rad
    return w


def wrap_angles(angle_rad: np.ndarray, start_rad: float = -math.pi) -> np.ndarray:
    """:func:`wrap_angle` of a float64 array (a new array of its shape), compiled: the same bits.

    NumPy's float ``%`` is ``npy_divmod``'s remainder, ``m = fmod(x, 2 pi)``, then ``m + 2 pi`` where ``m``
    is negative and ``+0.0`` where it is zero (~25 ns an element); for ``|x| < 4 pi``, nearly every angle
    difference, ``fmod`` is ``x`` or ``x -+ 2 pi`` (both exact), so :func:`_wrap_rows` skips it there
    and gives the same floats at a few ns an element (10,000 angles: ~310 -> ~22 us;
    ``tests/test_interfaces_wrap.py``: bit for bit with the NumPy form on millions of values, the
    boundaries, zeros, infinities and NaN)."""
    a = np.asarray(angle_rad, dtype=np.float64, order="C")
    out = np.empty_like(a)
    _wrap_kernel()(a.reshape(-1), float(start_rad), out.reshape(-1))
    return out


def _wrap_rows(a: np.ndarray, start: float, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out[i] = (a[i] - start) % TWO_PI + start`` (NumPy's remainder, see :func:`wrap_angles`)."""
    for i in range(a.size):
        x = a[i] - start
        if -TWO_PI < x < TWO_PI:  # fmod(x, 2 pi) = x; + 2 pi where negative; -0.0 + 0.0 is the remainder's +0.0
            m = x + (TWO_PI if x < 0.0 else 0.0)
        elif TWO_PI <= x < 2.0 * TWO_PI:
            m = x - TWO_PI  # fmod = x - 2 pi, exact (Sterbenz), >= 0
        elif -2.0 * TWO_PI < x <= -TWO_PI:
            r = x + TWO_PI  # fmod, exact (Sterbenz), <= 0
            m = r + TWO_PI if r < 0.0 else 0.0
        else:
            m = x % TWO_PI  # numba's float remainder: fmod, then the sign of the divisor (npy_divmod's)
        out[i] = m + start


_WRAP_KERNEL: list = []


def _wrap_kernel():  # noqa: ANN202 - a numba dispatcher
    """The compiled :func:`_wrap_rows` (compiled on first use, cached on disk: numba is not imported
    with the seam)."""
    if not _WRAP_KERNEL:
        from numba import njit

        _WRAP_KERNEL.append(njit("void(float64[::1], float64, float64[::1])", cache=True)(_wrap_rows))
    return _WRAP_KERNEL[0]


def cpython_hypot(a: float, b: float) -> float:
    """CPython 3.11's ``math.hypot(a, b)`` in plain float arithmetic, bit for bit, to be compiled with numba
    (``numba.njit(cpython_hypot)``) by the harness's and the stack's kernels: numba's own ``math.hypot`` is
    the C library's, which differs from CPython's in the last bit on ~0.1 % of inputs. The algorithm of
    ``Modules/mathmodule.c`` ``vector_norm`` for two values: Veltkamp-Dekker exact squares, a compensated
    sum, one differential correction of the square root; subnormal inputs scaled by ``DBL_MIN`` first."""
    x0, x1 = abs(a), abs(b)
    mx = 0.0
    nan = False
    if x0 != x0:
        nan = True
    elif x0 > mx:
        mx = x0
    if x1 != x1:
        nan = True
    elif x1 > mx:
        mx = x1
    if math.isinf(mx):
        return mx
    if nan:
        return math.nan
    if mx == 0.0:
        return mx
    factor = 1.0
    _, e = math.frexp(mx)
    if e < -1023:  # subnormal: CPython recurses once on the values divided by DBL_MIN
        factor, x0, x1 = _DBL_MIN, x0 / _DBL_MIN, x1 / _DBL_MIN
        _, e = math.frexp(mx / _DBL_MIN)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for k in range(2):
        x = (x0 if k == 0 else x1) * scale
        t = x * _VELTKAMP  # (hi, lo) = x * x exactly (dl_mul of dl_split halves)
        xh = t - (t - x)
        xl = x - xh
        p = xh * xh
        q = xh * xl + xl * xh
        hi = p + q
        lo = p - hi + q + xl * xl
        s_ = csum + hi
        frac2 += hi - (s_ - csum)
        csum = s_
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    t = -h * _VELTKAMP  # (hi, lo) = (-h) * h exactly
    xh = t - (t + h)
    xl = -h - xh
    t = h * _VELTKAMP
    yh = t - (t - h)
    yl = h - yh
    p = xh * yh
    q = xh * yl + xl * yh
    hi = p + q
    lo = p - hi + q + xl * yl
    s_ = csum + hi
    frac2 += hi - (s_ - csum)
    csum = s_
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return factor * (h / scale)


_DBL_MIN = 2.2250738585072014e-308
_VELTKAMP = 134217729.0  # 2**27 + 1


ENCOUNTERS = ("none", "head_on", "crossing_give_way", "crossing_stand_on", "overtaking", "overtaken",
              "restricted_visibility")
"""COLREG encounter classes a stack may report per track (Rules 13-17; Rule 19 in restricted visibility,
where there is no stand-on or give-way vessel)."""


@dataclass(frozen=True, slots=True)
class OccupancyGrid:
    """Static obstacles for one ship: cells of land or water shallower than its safe depth.

    ``blocked[i, j]`` is True for the cell centred at east ``east0_m + j * cell_m``, north
    ``north0_m + i * cell_m`` (row 0 is the southern edge). Points outside the grid are blocked.
    ``safe_depth_m`` is the draft plus the required under-keel clearance used to build it.
    """

    blocked: np.ndarray
    east0_m: float
    north0_m: float
    cell_m: float
    safe_depth_m: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.blocked.shape  # type: ignore[return-value]

    def cell_index(self, east_m: np.ndarray, north_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest cell (row, col) of each point and whether it lies inside the grid."""
        col = np.rint((np.asarray(east_m, float) - self.east0_m) / self.cell_m).astype(np.int64)
        row = np.rint((np.asarray(north_m, float) - self.north0_m) / self.cell_m).astype(np.int64)
        ny, nx = self.blocked.shape
        inside = (row >= 0) & (row < ny) & (col >= 0) & (col < nx)
        return np.clip(row, 0, ny - 1), np.clip(col, 0, nx - 1), inside

    def is_blocked(self, east_m: np.ndarray, north_m: np.ndarray) -> np.ndarray:
        """Vectorised: True where the point is land, too shallow, or outside the grid."""
        row, col, inside = self.cell_index(east_m, north_m)
        return ~inside | self.blocked[row, col]

    def extent_m(self) -> tuple[float, float, float, float]:
        """(east_min, east_max, north_min, north_max) of the cell edges."""
        ny, nx = self.blocked.shape
        h = self.cell_m / 2
        return (self.east0_m - h, self.east0_m + (nx - 1) * self.cell_m + h,
                self.north0_m - h, self.north0_m + (ny - 1) * self.cell_m + h)


@dataclass(frozen=True, slots=True)
class ShipParticulars:
    """What the stack may know of its own ship (from the ship's documentation, not the simulator)."""

    length_m: float
    beam_m: float
    draft_m: float
    max_rudder_rad: float
    max_rudder_rate_rps: float
    max_shaft_rpm: float
    max_speed_mps: float


@dataclass(frozen=True, slots=True)
class ScenarioContext:
    """Given to ``Stack.reset`` once per run: the static chart, the goal and the ship's limits."""

    name: str
    dt_s: float
    duration_s: float
    goal_m: np.ndarray
    goal_radius_m: float  # the run ends when the own ship is this close to the goal
    cruise_speed_mps: float
    own_ship: ShipParticulars
    min_ukc_m: float
    occupancy: OccupancyGrid | None  # None: open sea, no static obstacles
    radar_scan_period_s: float
    radar_max_range_m: float
    seed: int
    ais_receiver: bool = True  # the own ship's sensor fit: an AIS receiver is connected
    lookout: bool = True  # a visual lookout reports sightings


@dataclass(slots=True)
class OwnShipReading:
    """Own-ship navigation sensors at one step (noisy): GNSS, gyro compass, speed log, feedback."""

    t_s: float
    position_m: np.ndarray  # GNSS [east, north]
    sog_mps: float  # GNSS speed over ground
    cog_rad: float  # GNSS course over ground (compass)
    heading_rad: float  # gyro compass
    yaw_rate_rps: float  # rate gyro (clockwise positive)
    speed_mps: float  # speed log, through water, along the bow
    rudder_rad: float  # rudder angle feedback (starboard positive)
    shaft_rpm: float  # shaft speed feedback
    gnss_valid: bool = True  # False: no GNSS fix (outage); position_m, sog_mps and cog_rad are NaN


@dataclass(slots=True)
class RadarDetections:
    """One radar scan as the stack sees it (no truth labels; clutter is indistinguishable).

    All arrays have one entry per detection. ``bearing_rad`` is relative to the own bow
    (clockwise positive), measured from the antenna. ``velocity_mps`` is the radar's own
    estimate from a sliding window over recent positions of that echo ([east, north]; NaN until
    the window is filled). The sigmas are the radar's stated accuracy for each detection.
    """

    t_s: float
    range_m: np.ndarray
    bearing_rad: np.ndarray
    range_rate_mps: np.ndarray
    velocity_mps: np.ndarray  # (D, 2)
    sigma_range_m: np.ndarray
    sigma_bearing_rad: np.ndarray
    sigma_velocity_mps: np.ndarray
    snr_db: np.ndarray

    def __len__(self) -> int:
        return int(self.range_m.shape[0])


@dataclass(frozen=True, slots=True)
class AisReport:
    """One AIS position report (message 1 or 18) as our receiver hands it over, values as AIS
    quantises them (ITU-R M.1371-5; docs/SENSORS.md).

    ``t_tx_s`` is when the reporting ship took its fix (rebuilt from the time stamp by a real
    receiver), ``t_rx_s`` when our receiver put the report out. ``east_m``/``north_m`` is the reported
    position converted to the local frame (what an ECDIS does with lat/lon). ``heading_deg`` and
    ``rot_deg_min`` are NaN when not sent; ``ais_class`` is ``"class_a"`` or ``"class_b"``.
    """

    t_tx_s: float
    t_rx_s: float
    mmsi: int
    ais_class: str
    msg_type: int
    nav_status: int
    lat_deg: float
    lon_deg: float
    east_m: float
    north_m: float
    sog_kn: float
    cog_deg: float
    heading_deg: float
    rot_deg_min: float


@dataclass(frozen=True, slots=True)
class Sighting:
    """One visual sighting by the lookout: true (compass) bearing from the own ship in [0, 2 pi) and a
    coarse range estimate (docs/SENSORS.md). Nothing says which ship it is."""

    t_s: float
    bearing_rad: float
    range_m: float


@dataclass(slots=True)
class Observation:
    """Everything the stack receives at one step."""

    t_s: float
    own: OwnShipReading
    radar: RadarDetections | None  # a new scan completed this step, else None
    ais: tuple[AisReport, ...] = ()  # AIS reports received this step (usually none)
    sightings: tuple[Sighting, ...] = ()  # lookout sightings of this step (one batch per look)


@dataclass(slots=True)
class Command:
    """Actuator demands. The world saturates them to the ship's limits."""

    rudder_rad: float  # starboard positive
    shaft_rpm: float


@dataclass(slots=True)
class TrackReport:
    """One fused track: state [east, north, v_east, v_north] with its 4x4 covariance."""

    track_id: int
    position_m: np.ndarray
    velocity_mps: np.ndarray
    covariance: np.ndarray
    confirmed: bool
    tcpa_s: float
    dcpa_m: float
    dcpa_sigma_m: float
    encounter: str = "none"  # one of ENCOUNTERS


_NO_PATH = np.zeros((0, 2))
"""The base of the default plans: a view of it is a new empty (0, 2) float array at a third of the cost."""


@dataclass(slots=True)
class Telemetry:
    """What the stack reports after each step; the harness records it and scores desired vs actual.

    ``tracks_updated`` is True on steps where ``tracks`` changed (the harness samples tracks only
    then). ``global_path_m`` and ``reroute_m`` are (P, 2) waypoint arrays; replace the array object
    when the plan changes (the harness compares identity to log changes). ``reroute_m`` is empty
    when no avoidance manoeuvre is active.
    """

    desired_heading_rad: float
    desired_speed_mps: float
    ca_active: bool
    own_position_m: np.ndarray
    own_heading_rad: float
    tracks: tuple[TrackReport, ...] = ()
    tracks_updated: bool = False
    global_path_m: np.ndarray = field(default_factory=_NO_PATH.view)  # a new empty (0, 2) array each time
    reroute_m: np.ndarray = field(default_factory=_NO_PATH.view)
    restricted_visibility: bool = False  # the stack's estimate: visibility restricted (COLREG Rule 19)


@runtime_checkable
class Stack(Protocol):
    """An autonomy stack under test.

    ``reset`` is called once before the first step with the static scenario context; ``step``
    once per ``dt_s`` with the observation and must return a command; ``telemetry`` right after
    each ``step``.
    """

    def reset(self, context: ScenarioContext) -> None: ...

    def step(self, observation: Observation) -> Command: ...

    def telemetry(self) -> Telemetry: ...


QUIET_READING = ("t_s", "east_m", "north_m", "sog_mps", "cog_rad", "heading_rad", "yaw_rate_rps", "speed_mps",
                 "rudder_rad", "shaft_rpm", "gnss_valid")
"""The reading vector a :class:`QuietSteps` kernel gets each quiet step: the :class:`OwnShipReading` fields in
this order (``position_m`` as east, north; ``gnss_valid`` as 1.0 or 0.0)."""
QUIET_OUT = ("rudder_rad", "shaft_rpm", "desired_heading_rad", "desired_speed_mps", "own_east_m", "own_north_m")
"""What a :class:`QuietSteps` kernel writes to its output vector: the :class:`Command` and the per-step part of
the :class:`Telemetry` (``own_position_m`` as east, north)."""


@runtime_checkable
class QuietSteps(Protocol):
    """Optional, for speed: a stack whose quiet steps (no radar scan, AIS report, sighting or sensor fault:
    the observation carries only the own-ship reading) are also a compiled function.

    Before a stretch of quiet steps the harness calls ``quiet_kernel()``; ``None`` means "not now" (every
    step then goes through :meth:`Stack.step`). Otherwise it returns ``(address, state)``: ``address`` the
    address of a C function ``int64 kernel(double *state, int64 n_state, double *reading, double *out)``
    (a numba ``cfunc``'s ``.address``, or any compiled C function) and ``state`` the stack's own float64
    array (contiguous), which the kernel may change. The harness calls it once per quiet step with
    ``reading`` laid out as :data:`QUIET_READING` (11 values); the kernel returns 0 with ``out`` filled as
    :data:`QUIET_OUT` (6 values; the step is done), or non-zero with ``state`` unchanged: then the harness
    hands that step to :meth:`Stack.step` as usual. After the stretch
    it calls ``quiet_done(t_s)`` with the time of the last step the kernel did, so the stack can take its
    state back; ``step`` and ``telemetry`` are called next as usual. On quiet steps the harness records
    ``ca_active``, ``restricted_visibility``, the tracks and the plans as the stack last reported them: a
    stack must change them only in :meth:`Stack.step`. The two forms must give the same results (the
    baseline's tests check it bit for bit); the stack never sees more than the reading.
    """

    def quiet_kernel(self) -> tuple[int, np.ndarray] | None: ...

    def quiet_done(self, t_s: float) -> None: ...
