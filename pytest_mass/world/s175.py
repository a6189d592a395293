"""The own ship: the S175 container ship (Son & Nomoto 1982 via MSS ``container.m``), RK4.

The nonlinear 4-DOF (surge, sway, roll, yaw) model of the Son & Nomoto (1982) high-speed container
ship ("On the coupled motion of steering and rolling of a high speed container ship", Naval
Architect of Ocean Engineering 20:73-83; from J.S.N.A. Japan vol. 150, 1981), as published in
Fossen's Marine Systems Simulator, ``cybergalactic/MSS``, ``CRAFT/SHIP/models/container.m``
(T. Lauvdal 1994, revised 2001, 2022 and 2024; the 2001 ``my = 0.007049`` and 2022 ``uP``
corrections are used). Written here from that file's equations and coefficients: states
``x = [u v r x y psi p phi delta n]`` (m/s, m/s, rad/s, m north, m east, rad, rad/s, rad, rad, rpm),
inputs commanded rudder (rad, starboard positive turns the bow to starboard) and commanded shaft
speed (rpm). Rudder: ``delta_dot = sat(delta_c - delta)`` with the angle limited to +-10 deg and
the rate to 5 deg/s (the source's values, parameters here). Shaft: ``n_dot = 60 (n_c - n) / Tm``
(n in rps), ``Tm = 5.65 / n`` for ``n > 0.3`` rps, else 18.83 s; command limited to 0..160 rpm.

Deviations from the source (documented, all inactive in the source's own operating range):

* **Low speed.** The source nondimensionalises with ``U = sqrt(u^2 + v^2)`` and errors for
  ``U <= 0`` or ``n <= 0``. Here the nondimensionalising speed is ``U_e = max(U, U_floor)``
  (``U_floor`` = 0.5 m/s by default): above the floor the equations are the source's exactly;
  below it the nonlinear hydrodynamic terms stay bounded and the linear damping scales with
  ``U_floor`` instead of vanishing. The propeller terms are written in their dimensional
  equivalent (``KT n^2 D^2 = 0.527 n^2 D^2 - 0.455 uP n D``, ``uR^2 = eps^2 (uP^2 + 8 kk/pi
  KT n^2 D^2)``), identical to the source for n > 0 and finite at n = 0, and the rudder inflow
  angle uses ``atan2`` (equal to the source's ``atan`` for ``uR > 0``). Surge resistance is
  ``Xuu u|u|`` (the source's ``Xuu u^2`` for u > 0) so that it opposes motion when going astern.
  Astern shaft speed is not modelled: the shaft command saturates to ``[0, max_shaft_rpm]``.
* **Environment.** Wind, wave and current loads (see :mod:`pytest_mass.world.environment`) enter as
  dimensional body-frame X, Y, K, N, divided by ``rho/2 L^2 U_e^2`` (forces) and
  ``rho/2 L^3 U_e^2`` (moments) and added to the source's nondimensional X, Y, K, N. The
  hydrodynamics use velocities relative to the water; a uniform current is added to the
  kinematics, so ``u, v`` (the state) are through the water and SOG/COG are over ground.

Integration: classic RK4, fixed step ``dt_s``; the environment loads are evaluated at the start,
middle and end of the step (wind frozen over the step). The derivative and RK4 step are one numba
kernel (``cache=True``, no fastmath; :mod:`pytest_mass.world.s175_kernels`, with the source's
constants and coefficients) working in place on one preallocated float64 buffer per ship. The closed
loop calls one kernel per step that steps and returns the new nav state (:meth:`S175.advance`,
:meth:`S175.kernel_calls`), and the buffer can hold a record of the nav reads (``record_steps``).

Frames: the source's x is north and y east (NED), psi is the compass heading. The public API uses
``position_m = [east, north]``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np

from pytest_mass.errors import SimulationError
from pytest_mass.interfaces import ShipParticulars, wrap_angle
from pytest_mass.world.environment import (
    ES_SIZE,
    ES_VC_E,
    ES_VC_N,
    H_AF,
    H_AL,
    H_B,
    H_CB,
    H_CBOW,
    H_KSCALE,
    H_L,
    H_SH,
    H_SL,
    H_T,
    H_ZG_DOWN,
    HULL_SIZE,
    WV_ROWS,
    Environment,
)
from pytest_mass.world.s175_kernels import (
    B_DT,
    B_ES,
    B_HULL,
    B_KREC,
    B_LOADS,
    B_M,
    B_NG,
    B_NREC,
    B_NW,
    B_PRM,
    B_WORK,
    B_WV,
    B_X,
    DRAFT_M,
    GM_M,
    IDELTA,
    IN,
    IPHI,
    IPSI,
    IR,
    IU,
    IV,
    IXN,
    IYE,
    KM_M,
    L_M,
    NABLA_M3,
    P_DELTA_MAX,
    P_N_MAX_RPM,
    REC_COLS,
    RPS_PER_MPS,
    RUDDER_MAX_DEG,
    RUDDER_RATE_MAX_DEGPS,
    SHAFT_MAX_RPM,
    U_FLOOR_MPS,
    advance_buffer,
    nav_buffer,
    run_kernel,
    step_buffer,
)


def steady_rpm_for_speed(speed_mps: float) -> float:
    """Shaft speed (rpm) giving this steady straight-line speed in calm water (0 for speed <= 0)."""
    return 60.0 * RPS_PER_MPS * max(float(speed_mps), 0.0)


def steady_speed_for_rpm(shaft_rpm: float) -> float:
    """Steady straight-line calm-water speed (m/s) at this shaft speed."""
    return max(float(shaft_rpm), 0.0) / (60.0 * RPS_PER_MPS)


S175_PARTICULARS = ShipParticulars(
    length_m=L_M,
    beam_m=B_M,
    draft_m=DRAFT_M,
    max_rudder_rad=math.radians(RUDDER_MAX_DEG),
    max_rudder_rate_rps=math.radians(RUDDER_RATE_MAX_DEGPS),
    max_shaft_rpm=SHAFT_MAX_RPM,
    max_speed_mps=steady_speed_for_rpm(SHAFT_MAX_RPM),
)
"""S175 particulars from container.m; ``max_speed_mps`` is the steady calm-water speed at 160 rpm."""


def s175_hull_array(draft_m: float = DRAFT_M) -> np.ndarray:
    """Hull/windage parameters for :func:`pytest_mass.world.environment.env_loads` (equivalent box)."""
    hull = np.zeros(HULL_SIZE)
    hull[H_L] = L_M
    hull[H_B] = B_M
    hull[H_T] = draft_m
    vol_box = L_M * B_M * draft_m
    hull[H_CB] = NABLA_M3 / vol_box
    kg = KM_M - GM_M
    gm_box = draft_m / 2.0 + B_M**2 / (12.0 * draft_m) - kg
    hull[H_KSCALE] = NABLA_M3 * GM_M / (vol_box * gm_box) if gm_box > 0.05 else 0.0
    hull[H_ZG_DOWN] = -(kg - draft_m)
    hull[H_AF] = 400.0
    hull[H_AL] = 2600.0
    hull[H_SH] = 8.0
    hull[H_SL] = -5.0
    hull[H_CBOW] = math.sin(math.radians(22.0)) ** 2
    return hull


_EMPTY_ES = np.zeros(ES_SIZE)
_EMPTY_WV = np.zeros((WV_ROWS, 0))
_EMPTY_GU = np.zeros((3, 0))


class S175:
    """The S175 container ship (Son & Nomoto 1982 via MSS ``container.m``), RK4 at fixed ``dt_s``.

    ``position_m`` is [east, north] (m); ``heading_rad`` compass. Starts in calm-water steady
    state: u = ``speed_mps``, n = :meth:`steady_rpm` of it, everything else zero. ``draft_m`` is
    the loading draft used for under-keel clearance and the wave-load box (the hydrodynamic
    coefficients are the source's, at its 8.5 m mean draft). The rudder and shaft limits default
    to the source's and can be changed with ``max_rudder_rad``, ``max_rudder_rate_rps`` and
    ``max_shaft_rpm``; ``particulars`` reflects them. With ``record_steps`` > 0 the ship keeps a
    record of its first ``record_steps`` nav reads (:meth:`nav_state`, :meth:`advance`, the calls of
    :meth:`kernel_calls`) in its kernel buffer, the trace's own-ship columns (:attr:`record`).
    """

    def __init__(
        self,
        *,
        name: str = "own_ship",
        position_m: Sequence[float] | np.ndarray = (0.0, 0.0),
        heading_rad: float = 0.0,
        speed_mps: float = 7.0,
        draft_m: float | None = None,
        dt_s: float = 0.1,
        environment: Environment | None = None,
        max_rudder_rad: float = math.radians(RUDDER_MAX_DEG),
        max_rudder_rate_rps: float = math.radians(RUDDER_RATE_MAX_DEGPS),
        max_shaft_rpm: float = SHAFT_MAX_RPM,
        u_floor_mps: float = U_FLOOR_MPS,
        record_steps: int = 0,
    ) -> None:
        pos = np.asarray(position_m, dtype=np.float64).reshape(-1)
        vals = [heading_rad, speed_mps, dt_s, max_rudder_rad, max_rudder_rate_rps, max_shaft_rpm, u_floor_mps]
        if pos.shape != (2,) or not np.all(np.isfinite(pos)) or not all(math.isfinite(float(v)) for v in vals):
            raise SimulationError(f"vessel '{name}': non-finite or malformed initial state")
        if dt_s <= 0.0 or max_rudder_rad <= 0.0 or max_rudder_rate_rps <= 0.0 or max_shaft_rpm <= 0.0:
            raise SimulationError(f"vessel '{name}': dt_s and actuator limits must be positive")
        if u_floor_mps <= 0.0:
            raise SimulationError(f"vessel '{name}': u_floor_mps must be positive")
        self.name = name
        self.dt_s = float(dt_s)
        self._draft_m = float(DRAFT_M if draft_m is None else draft_m)
        if not (math.isfinite(self._draft_m) and self._draft_m > 0.0):
            raise SimulationError(f"vessel '{name}': draft_m must be positive and finite")
        prm = np.array([max_rudder_rad, max_rudder_rate_rps, max_shaft_rpm, u_floor_mps], dtype=np.float64)
        self.particulars = ShipParticulars(
            length_m=L_M, beam_m=B_M, draft_m=self._draft_m, max_rudder_rad=float(max_rudder_rad),
            max_rudder_rate_rps=float(max_rudder_rate_rps), max_shaft_rpm=float(max_shaft_rpm),
            max_speed_mps=steady_speed_for_rpm(max_shaft_rpm),
        )
        self.environment = environment
        if environment is None:
            es, wv, gu = _EMPTY_ES.copy(), _EMPTY_WV, _EMPTY_GU
        else:
            es, wv, gu = environment.kernel_arrays()
        nw, ng = wv.shape[1], gu.shape[1]
        n_rec = max(int(record_steps), 0)
        og = B_WV + WV_ROWS * nw
        o_rec = og + 3 * ng
        buf = np.zeros(o_rec + n_rec * REC_COLS)
        buf[B_PRM:B_PRM + 4] = prm
        buf[B_DT] = self.dt_s
        buf[B_NW] = nw
        buf[B_NG] = ng
        buf[B_NREC] = n_rec
        buf[B_ES:B_ES + ES_SIZE] = es
        buf[B_HULL:B_HULL + HULL_SIZE] = s175_hull_array(self._draft_m)
        buf[B_WV:og] = wv.ravel()
        buf[og:o_rec] = gu.ravel()
        self._buf = buf
        # views into the buffer (shared memory with the kernel)
        self._rec = buf[o_rec:].reshape(n_rec, REC_COLS)
        self._x = buf[B_X:B_X + 10]
        self._work = buf[B_WORK:B_WORK + 60].reshape(6, 10)
        self._loads = buf[B_LOADS:B_LOADS + 12].reshape(3, 4)
        self._prm = buf[B_PRM:B_PRM + 4]
        self._es = buf[B_ES:B_ES + ES_SIZE]
        self._hull = buf[B_HULL:B_HULL + HULL_SIZE]
        self._wv = buf[B_WV:og].reshape(WV_ROWS, nw)
        self._gu = buf[og:o_rec].reshape(3, ng)
        speed = float(speed_mps)
        self._x[IU] = speed
        self._x[IXN] = pos[1]
        self._x[IYE] = pos[0]
        self._x[IPSI] = wrap_angle(float(heading_rad), 0.0)
        self._x[IN] = min(self.steady_rpm(speed), float(max_shaft_rpm))

    # -- dynamics -----------------------------------------------------------------------------

    @staticmethod
    def steady_rpm(speed_mps: float) -> float:
        """Shaft speed (rpm) giving this steady straight-line speed in calm water."""
        return steady_rpm_for_speed(speed_mps)

    def _saturate(self, rudder_cmd_rad: float, shaft_cmd_rpm: float) -> tuple[float, float]:
        dmax = self._prm[P_DELTA_MAX]
        dc = min(max(rudder_cmd_rad, -dmax), dmax)
        nc = min(max(shaft_cmd_rpm, 0.0), self._prm[P_N_MAX_RPM])
        return float(dc), float(nc)

    def _check_inputs(self, rudder_cmd_rad: float, shaft_cmd_rpm: float, t_s: float, depth_m: float) -> None:
        if not (math.isfinite(rudder_cmd_rad) and math.isfinite(shaft_cmd_rpm) and math.isfinite(t_s)) or (
            depth_m != depth_m
        ):
            raise SimulationError(
                f"vessel '{self.name}' at t = {t_s} s: non-finite input (rudder_cmd_rad={rudder_cmd_rad!r}, "
                f"shaft_cmd_rpm={shaft_cmd_rpm!r}, depth_m={depth_m!r})"
            )

    def step(self, rudder_cmd_rad: float, shaft_cmd_rpm: float, t_s: float, depth_m: float = math.inf) -> None:
        """Advance one ``dt_s`` from time ``t_s`` with saturated commands at local water depth."""
        # saturation (rudder to +-max, shaft to [0, max]) and the finiteness checks are in the kernel
        if step_buffer(self._buf, rudder_cmd_rad, shaft_cmd_rpm, t_s, depth_m):
            self._raise(rudder_cmd_rad, shaft_cmd_rpm, t_s, depth_m)

    def _raise(self, rudder_cmd_rad: Any, shaft_cmd_rpm: Any, t_s: Any, depth_m: Any) -> None:
        self._check_inputs(float(rudder_cmd_rad), float(shaft_cmd_rpm), float(t_s), float(depth_m))
        raise SimulationError(
            f"vessel '{self.name}' at t = {t_s} s: state became non-finite (state before the step: "
            f"{self._x.tolist()})"
        )

    def run(self, rudder_cmd_rad: float, shaft_cmd_rpm: float, t0_s: float, n_steps: int,
            depth_m: float = math.inf) -> np.ndarray:
        """``n_steps`` steps at constant commands in one kernel call; returns the (n_steps, 10) states."""
        rudder_cmd_rad = float(rudder_cmd_rad)
        shaft_cmd_rpm = float(shaft_cmd_rpm)
        self._check_inputs(rudder_cmd_rad, shaft_cmd_rpm, float(t0_s), float(depth_m))
        dc, nc = self._saturate(rudder_cmd_rad, shaft_cmd_rpm)
        out = np.empty((int(n_steps), 10))
        bad = run_kernel(self._x, self._work, self._loads, self._prm, dc, nc, float(t0_s), self.dt_s,
                          int(n_steps), float(depth_m), self._es, self._wv, self._gu, self._hull, out)
        if bad:
            raise SimulationError(
                f"vessel '{self.name}' at t = {float(t0_s) + (bad - 1) * self.dt_s} s: state became non-finite"
            )
        return out

    # -- read-only state ----------------------------------------------------------------------

    @property
    def state(self) -> np.ndarray:
        """Copy of the raw state [u, v, r, x_north, y_east, psi, p, phi, delta, n_rpm]."""
        return self._x.copy()

    @property
    def position_m(self) -> np.ndarray:
        return np.array([self._x[IYE], self._x[IXN]])

    @property
    def heading_rad(self) -> float:
        return wrap_angle(float(self._x[IPSI]), 0.0)

    def _ground_velocity(self) -> tuple[float, float]:
        u, v, _, _, _, psi, _, phi, _, _ = self._x.tolist()
        return self._velocity_over_ground(u, v, psi, phi)

    def _velocity_over_ground(self, u: float, v: float, psi: float, phi: float) -> tuple[float, float]:
        """(north, east) velocity over ground (m/s): the body velocity through the water turned by the
        heading (sway by the roll's cosine, as in the kinematics of the kernel) plus the current."""
        es = self._es
        c, s, cphi = math.cos(psi), math.sin(psi), math.cos(phi)
        vn = c * u - s * cphi * v + es.item(ES_VC_N)
        ve = s * u + c * cphi * v + es.item(ES_VC_E)
        return vn, ve

    def nav_state(self) -> tuple[float, float, float, float, float, float, float, float, float, float]:
        """The true state the loop reads every step, in one call (floats): ``(east_m, north_m, heading_rad,
        sog_mps, cog_rad, u_mps, yaw_rate_rps, roll_rad, rudder_rad, shaft_rpm)``, each equal to its property
        (one kernel call, ``s175_kernels.nav_buffer``; SOG by Python's ``math.hypot``, which numba's is not)."""
        _, ye, xn, heading, vn, ve, cog, u, r, phi, delta, n = nav_buffer(self._buf)
        return ye, xn, heading, math.hypot(vn, ve), cog, u, r, phi, delta, n

    def advance(self, rudder_cmd_rad: float, shaft_cmd_rpm: float, t_s: float, depth_m: float = math.inf
                ) -> tuple[float, float, float, float, float, float, float, float, float, float]:
        """:meth:`step`, then :meth:`nav_state` of the new state, in one kernel call."""
        nav = advance_buffer(self._buf, rudder_cmd_rad, shaft_cmd_rpm, t_s, depth_m)
        if nav[0]:
            self._raise(rudder_cmd_rad, shaft_cmd_rpm, t_s, depth_m)
        _, ye, xn, heading, vn, ve, cog, u, r, phi, delta, n = nav
        return ye, xn, heading, math.hypot(vn, ve), cog, u, r, phi, delta, n

    def kernel_calls(self) -> tuple[Callable[[], tuple], Callable[[float, float, float, float], tuple]]:
        """``(nav, advance)``: the kernels of :meth:`nav_state` and :meth:`advance` bound to this ship's
        buffer, for a hot loop. Each returns ``(status, east_m, north_m, heading_rad, v_north_mps,
        v_east_mps, cog_rad, u_mps, yaw_rate_rps, roll_rad, rudder_rad, shaft_rpm)``: SOG is
        ``math.hypot(v_north_mps, v_east_mps)``; a non-zero status (advance only) means the step failed
        (the state is unchanged): call :meth:`raise_step_error` with the same arguments."""
        return partial(nav_buffer, self._buf), partial(advance_buffer, self._buf)

    def raise_step_error(self, rudder_cmd_rad: Any, shaft_cmd_rpm: Any, t_s: Any, depth_m: Any) -> None:
        """Raise the :class:`SimulationError` of a failed step (see :meth:`kernel_calls`)."""
        self._raise(rudder_cmd_rad, shaft_cmd_rpm, t_s, depth_m)

    @property
    def record(self) -> np.ndarray:
        """The recorded nav reads, ``(rows, REC_COLS)`` (columns ``s175_kernels.REC_*``; a view)."""
        return self._rec[:int(self._buf[B_KREC])]

    @property
    def record_rows(self) -> np.ndarray:
        """The whole record, ``(record_steps, REC_COLS)`` (a view; row ``s`` is step ``s``'s nav read, filled as
        the steps are made: :attr:`record` is its filled part)."""
        return self._rec

    @property
    def kernel_buffer(self) -> np.ndarray:
        """The ship's kernel state buffer (``s175_kernels``' layout), for a kernel that advances the ship
        itself (``loop/quiet.py``); :meth:`kernel_calls` are its Python-side calls."""
        return self._buf

    @property
    def sog_mps(self) -> float:
        vn, ve = self._ground_velocity()
        return math.hypot(vn, ve)

    @property
    def cog_rad(self) -> float:
        vn, ve = self._ground_velocity()
        if vn == 0.0 and ve == 0.0:
            return self.heading_rad
        return wrap_angle(math.atan2(ve, vn), 0.0)

    @property
    def u_mps(self) -> float:
        return float(self._x[IU])

    @property
    def v_mps(self) -> float:
        return float(self._x[IV])

    @property
    def yaw_rate_rps(self) -> float:
        return float(self._x[IR])

    @property
    def roll_rad(self) -> float:
        return float(self._x[IPHI])

    @property
    def rudder_rad(self) -> float:
        return float(self._x[IDELTA])

    @property
    def shaft_rpm(self) -> float:
        return float(self._x[IN])

    @property
    def draft_m(self) -> float:
        return self._draft_m


def warm_up() -> float:
    """Compile (or load from cache) the kernels; returns the wall time taken (s)."""
    import time

    t0 = time.perf_counter()
    ship = S175(name="warm_up", dt_s=0.1)
    ship.step(0.0, 70.0, 0.0)
    ship.run(0.0, 70.0, 0.1, 2)
    return time.perf_counter() - t0
