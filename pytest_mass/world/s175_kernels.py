"""Equations and RK4 kernels of the S175 container ship (Son & Nomoto 1982 via MSS ``container.m``).

The constants and nondimensional coefficients of Fossen's Marine Systems Simulator
``CRAFT/SHIP/models/container.m`` (cybergalactic/MSS), the state derivative with the documented
low-speed form, and the numba kernels (``cache=True``, no fastmath) that integrate it with the
environment loads of :func:`pytest_mass.world.environment.env_loads`. The model, its deviations
from the source and the frames are described in :mod:`pytest_mass.world.s175`, the Python object
that owns a ship's buffer.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pytest_mass.interfaces import wrap_angle
from pytest_mass.world import environment as _environment_module
from pytest_mass.world.environment import (
    ES_SIZE,
    ES_VC_E,
    ES_VC_N,
    G_MPS2,
    HULL_SIZE,
    RHO_WATER_KGM3,
    WV_ROWS,
    env_loads,
)
from pytest_mass.world.numba_cache import drop_stale_kernel_cache

# the kernels below compile environment.env_loads and interfaces.wrap_angle into themselves (see numba_cache)
drop_stale_kernel_cache(__file__, _environment_module.__file__, wrap_angle.__code__.co_filename)
_wrap = njit(wrap_angle)  # the project's one angle-wrap helper, compiled (bit-identical: tests/test_perstep_forms.py)

# ---------------------------------------------------------------------------------------------
# Son & Nomoto (1982) / MSS container.m constants (nondimensional unless stated)
# ---------------------------------------------------------------------------------------------
L_M = 175.0
B_M = 25.40
D_FWD_M = 8.00
D_AFT_M = 9.00
DRAFT_M = 8.50
NABLA_M3 = 21222.0
KM_M = 10.39
GM_M = 0.3
D_PROP_M = 6.533
G = G_MPS2  # container.m: g = 9.81
RHO = RHO_WATER_KGM3
RUDDER_MAX_DEG = 10.0
RUDDER_RATE_MAX_DEGPS = 5.0
SHAFT_MAX_RPM = 160.0

_m = 0.00792
_mx = 0.000238
_my = 0.007049
_Ix = 0.0000176
_alphay = 0.05
_lx = 0.0313
_ly = 0.0313
_Iz = 0.000456
_Jx = 0.0000034
_Jz = 0.000419
_AR = 33.0376
_Delta = 1.8219
_GMn = GM_M / L_M
_t = 0.175

_Xuu = -0.0004226
_Xvr = -0.00311
_Xrr = 0.00020
_Xphiphi = -0.00020
_Xvv = -0.00386

_Kv = 0.0003026
_Kr = -0.000063
_Kp = -0.0000075
_Kphi = -0.000021
_Kvvv = 0.002843
_Krrr = -0.0000462
_Kvvr = -0.000588
_Kvrr = 0.0010565
_Kvvphi = -0.0012012
_Kvphiphi = -0.0000793
_Krrphi = -0.000243
_Krphiphi = 0.00003569

_Yv = -0.0116
_Yr = 0.00242
_Yp = 0.0
_Yphi = -0.000063
_Yvvv = -0.109
_Yrrr = 0.00177
_Yvvr = 0.0214
_Yvrr = -0.0405
_Yvvphi = 0.04605
_Yvphiphi = 0.00304
_Yrrphi = 0.009325
_Yrphiphi = -0.001368

_Nv = -0.0038545
_Nr = -0.00222
_Np = 0.000213
_Nphi = -0.0001424
_Nvvv = 0.001492
_Nrrr = -0.00229
_Nvvr = -0.0424
_Nvrr = 0.00156
_Nvvphi = -0.019058
_Nvphiphi = -0.0053766
_Nrrphi = -0.0038592
_Nrphiphi = 0.0024195

_kk = 0.631
_epsilon = 0.921
_xR = -0.5
_wp = 0.184
_tau = 1.09
_xp = -0.526
_cpv = 0.0
_cpr = 0.0
_ga = 0.088
_cRr = -0.156
_cRrrr = -0.275
_cRrrv = 1.96
_cRX = 0.71
_aH = 0.237
_zR = 0.033
_xH = -0.48

_m11 = _m + _mx
_m22 = _m + _my
_m32 = -_my * _ly
_m42 = _my * _alphay
_m33 = _Ix + _Jx
_m44 = _Iz + _Jz
_detM = _m22 * _m33 * _m44 - _m32**2 * _m44 - _m42**2 * _m33
_FN_C = (6.13 * _Delta) / (_Delta + 2.25) * _AR / L_M**2
_UR_C = 8.0 * _kk / math.pi

# parameter vector layout
P_DELTA_MAX, P_DDELTA_MAX, P_N_MAX_RPM, P_U_FLOOR = range(4)
U_FLOOR_MPS = 0.5

# state vector layout
IU, IV, IR, IXN, IYE, IPSI, IP, IPHI, IDELTA, IN = range(10)


@njit(cache=True)
def _deriv(x: np.ndarray, dc: float, nc_rpm: float, prm: np.ndarray, fx: float, fy: float, fk: float,
           fn: float, vcn: float, vce: float, out: np.ndarray) -> None:
    """State derivative of container.m (with the documented low-speed form) into ``out``."""
    ud = x[0]
    vd = x[1]
    U = math.sqrt(ud * ud + vd * vd)
    Ue = max(U, prm[P_U_FLOOR])
    u = ud / Ue
    v = vd / Ue
    r = x[2] * L_M / Ue
    p = x[6] * L_M / Ue
    psi = x[5]
    phi = x[7]
    delta = x[8]
    n = x[9] / 60.0
    if n < 0.0:
        n = 0.0
    W = 2.0 * G * NABLA_M3 / (L_M * L_M * Ue * Ue)

    # rudder saturation and dynamics
    dmax = prm[P_DELTA_MAX]
    if dc > dmax:
        dc = dmax
    elif dc < -dmax:
        dc = -dmax
    ddot = dc - delta
    rmax = prm[P_DDELTA_MAX]
    if ddot > rmax:
        ddot = rmax
    elif ddot < -rmax:
        ddot = -rmax

    # shaft saturation and dynamics (rps inside, rpm/s out)
    nc = nc_rpm / 60.0
    nmax = prm[P_N_MAX_RPM] / 60.0
    if nc > nmax:
        nc = nmax
    elif nc < 0.0:
        nc = 0.0
    Tm = 5.65 / n if n > 0.3 else 18.83
    ndot = (nc - n) / Tm * 60.0

    # propeller and rudder
    vR = _ga * v + _cRr * r + _cRrrr * r**3 + _cRrrv * r * r * v
    uP = u * ((1.0 - _wp) + _tau * ((v + _xp * r) ** 2 + _cpv * v + _cpr * r))
    nD = n * D_PROP_M
    ktn2d2 = 0.527 * nD * nD - 0.455 * uP * Ue * nD  # KT n^2 D^2 (m^2/s^2)
    q = uP * uP + _UR_C * ktn2d2 / (Ue * Ue)
    uR = _epsilon * math.sqrt(q) if q > 0.0 else 0.0
    alphaR = delta + math.atan2(vR, uR)
    FN = -_FN_C * (uR * uR + vR * vR) * math.sin(alphaR)
    T = 2.0 * D_PROP_M * D_PROP_M / (Ue * Ue * L_M * L_M) * ktn2d2

    sd = math.sin(delta)
    cd = math.cos(delta)
    qf = 0.5 * RHO * L_M * L_M * Ue * Ue
    qm = qf * L_M
    v2 = v * v
    r2 = r * r
    phi2 = phi * phi
    X = (_Xuu * u * abs(u) + (1.0 - _t) * T + _Xvr * v * r + _Xvv * v2 + _Xrr * r2 + _Xphiphi * phi2
         + _cRX * FN * sd + (_m + _my) * v * r + fx / qf)
    Y = (_Yv * v + _Yr * r + _Yp * p + _Yphi * phi + _Yvvv * v2 * v + _Yrrr * r2 * r + _Yvvr * v2 * r
         + _Yvrr * v * r2 + _Yvvphi * v2 * phi + _Yvphiphi * v * phi2 + _Yrrphi * r2 * phi
         + _Yrphiphi * r * phi2 + (1.0 + _aH) * FN * cd - (_m + _mx) * u * r + fy / qf)
    K = (_Kv * v + _Kr * r + _Kp * p + _Kphi * phi + _Kvvv * v2 * v + _Krrr * r2 * r + _Kvvr * v2 * r
         + _Kvrr * v * r2 + _Kvvphi * v2 * phi + _Kvphiphi * v * phi2 + _Krrphi * r2 * phi
         + _Krphiphi * r * phi2 - (1.0 + _aH) * _zR * FN * cd + _mx * _lx * u * r - W * _GMn * phi
         + fk / qm)
    N = (_Nv * v + _Nr * r + _Np * p + _Nphi * phi + _Nvvv * v2 * v + _Nrrr * r2 * r + _Nvvr * v2 * r
         + _Nvrr * v * r2 + _Nvvphi * v2 * phi + _Nvphiphi * v * phi2 + _Nrrphi * r2 * phi
         + _Nrphiphi * r * phi2 + (_xR + _aH * _xH) * FN * cd + fn / qm)

    a_lin = Ue * Ue / L_M
    a_ang = Ue * Ue / (L_M * L_M)
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    cphi = math.cos(phi)
    out[0] = X * a_lin / _m11
    out[1] = -((-_m33 * _m44 * Y + _m32 * _m44 * K + _m42 * _m33 * N) / _detM) * a_lin
    out[2] = ((-_m42 * _m33 * Y + _m32 * _m42 * K + N * _m22 * _m33 - N * _m32**2) / _detM) * a_ang
    out[3] = (cpsi * u - spsi * cphi * v) * Ue + vcn
    out[4] = (spsi * u + cpsi * cphi * v) * Ue + vce
    out[5] = cphi * r * (Ue / L_M)
    out[6] = ((-_m32 * _m44 * Y + K * _m22 * _m44 - K * _m42**2 + _m32 * _m42 * N) / _detM) * a_ang
    out[7] = p * (Ue / L_M)
    out[8] = ddot
    out[9] = ndot


@njit(cache=True)
def _step_kernel(x: np.ndarray, work: np.ndarray, loads: np.ndarray, prm: np.ndarray, dc: float,
                 nc: float, t_s: float, dt_s: float, depth_m: float, es: np.ndarray, wv: np.ndarray,
                 gu: np.ndarray, hull: np.ndarray) -> int:
    """One RK4 step in place. Returns 0, or 1 if the new state is not finite (x is then restored)."""
    env_loads(loads, t_s, dt_s, depth_m, x[5], x[0], x[1], es, wv, gu, hull)
    vcn = es[ES_VC_N]
    vce = es[ES_VC_E]
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xs = work[4]
    x0 = work[5]
    for i in range(10):
        x0[i] = x[i]
    _deriv(x, dc, nc, prm, loads[0, 0], loads[0, 1], loads[0, 2], loads[0, 3], vcn, vce, k1)
    h2 = 0.5 * dt_s
    for i in range(10):
        xs[i] = x[i] + h2 * k1[i]
    _deriv(xs, dc, nc, prm, loads[1, 0], loads[1, 1], loads[1, 2], loads[1, 3], vcn, vce, k2)
    for i in range(10):
        xs[i] = x[i] + h2 * k2[i]
    _deriv(xs, dc, nc, prm, loads[1, 0], loads[1, 1], loads[1, 2], loads[1, 3], vcn, vce, k3)
    for i in range(10):
        xs[i] = x[i] + dt_s * k3[i]
    _deriv(xs, dc, nc, prm, loads[2, 0], loads[2, 1], loads[2, 2], loads[2, 3], vcn, vce, k4)
    h6 = dt_s / 6.0
    ok = True
    for i in range(10):
        xi = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if not math.isfinite(xi):
            ok = False
        x[i] = xi
    if not ok:
        for i in range(10):
            x[i] = x0[i]
        return 1
    dmax = prm[P_DELTA_MAX]
    if x[8] > dmax:
        x[8] = dmax
    elif x[8] < -dmax:
        x[8] = -dmax
    if x[9] < 0.0:
        x[9] = 0.0
    return 0


# flat per-ship buffer: one array argument keeps the numba dispatch from Python cheap
B_X = 0  # state (10)
B_WORK = 10  # RK4 scratch (6 x 10)
B_LOADS = 70  # environment loads (3 x 4)
B_PRM = 82  # parameters (4)
B_DT = 86  # dt_s
B_NW = 87  # number of wave components
B_NG = 88  # number of gust components
B_NREC = 89  # rows of the own-ship record (0: no record)
B_KREC = 90  # rows recorded so far
B_ES = 91  # environment scalars (ES_SIZE)
B_HULL = B_ES + ES_SIZE  # hull parameters (HULL_SIZE)
B_WV = B_HULL + HULL_SIZE  # wave components (WV_ROWS x n_waves), gusts (3 x n_gusts), record (B_NREC x REC_COLS)

# the record: one row per nav read, the trace's own-ship columns
REC_EAST, REC_NORTH, REC_HEADING, REC_U, REC_R, REC_ROLL, REC_RUDDER, REC_RPM = range(8)
REC_COLS = 8


@njit("int64(float64[::1], float64, float64, float64, float64)", cache=True)
def step_buffer(buf: np.ndarray, dc: float, nc: float, t_s: float, depth_m: float) -> int:
    """One step on a flat ship buffer. 0: ok; 1: state became non-finite; 2: non-finite input."""
    if not (math.isfinite(dc) and math.isfinite(nc) and math.isfinite(t_s)) or depth_m != depth_m:
        return 2
    nw = int(buf[B_NW])
    ng = int(buf[B_NG])
    og = B_WV + WV_ROWS * nw
    return _step_kernel(
        buf[B_X:B_X + 10], buf[B_WORK:B_WORK + 60].reshape((6, 10)), buf[B_LOADS:B_LOADS + 12].reshape((3, 4)),
        buf[B_PRM:B_PRM + 4], dc, nc, t_s, buf[B_DT], depth_m, buf[B_ES:B_ES + ES_SIZE],
        buf[B_WV:og].reshape((WV_ROWS, nw)), buf[og:og + 3 * ng].reshape((3, ng)),
        buf[B_HULL:B_HULL + HULL_SIZE],
    )


NAV_TUPLE = "UniTuple(float64, 12)"


@njit(cache=True)
def _nav(buf: np.ndarray, status: float) -> tuple:
    """``(status, east, north, heading, v_north, v_east, cog, u, r, roll, rudder, rpm)`` of the state in
    ``buf``, the operations and their order those of ``S175.nav_state`` (``heading`` and ``cog`` wrapped by
    the compiled ``interfaces.wrap_angle``); with ``status`` 0 the state is also recorded as the next
    row of the record (while rows are left)."""
    u = buf[B_X + IU]
    v = buf[B_X + IV]
    r = buf[B_X + IR]
    xn = buf[B_X + IXN]
    ye = buf[B_X + IYE]
    psi = buf[B_X + IPSI]
    phi = buf[B_X + IPHI]
    delta = buf[B_X + IDELTA]
    n = buf[B_X + IN]
    c = math.cos(psi)
    s = math.sin(psi)
    cphi = math.cos(phi)
    vn = c * u - s * cphi * v + buf[B_ES + ES_VC_N]
    ve = s * u + c * cphi * v + buf[B_ES + ES_VC_E]
    heading = _wrap(psi, 0.0)
    cog = heading if vn == 0.0 and ve == 0.0 else _wrap(math.atan2(ve, vn), 0.0)
    k = int(buf[B_KREC])
    if status == 0.0 and k < int(buf[B_NREC]):
        o = B_WV + WV_ROWS * int(buf[B_NW]) + 3 * int(buf[B_NG]) + k * REC_COLS
        buf[o + REC_EAST] = ye
        buf[o + REC_NORTH] = xn
        buf[o + REC_HEADING] = heading
        buf[o + REC_U] = u
        buf[o + REC_R] = r
        buf[o + REC_ROLL] = phi
        buf[o + REC_RUDDER] = delta
        buf[o + REC_RPM] = n
        buf[B_KREC] = k + 1
    return status, ye, xn, heading, vn, ve, cog, u, r, phi, delta, n


@njit(NAV_TUPLE + "(float64[::1])", cache=True)
def nav_buffer(buf: np.ndarray) -> tuple:
    """The nav state of a flat ship buffer (status 0), recorded (see ``_nav``)."""
    return _nav(buf, 0.0)


@njit(NAV_TUPLE + "(float64[::1], float64, float64, float64, float64)", cache=True)
def advance_buffer(buf: np.ndarray, dc: float, nc: float, t_s: float, depth_m: float) -> tuple:
    """:func:`step_buffer`, then the nav state of the new state in the same call (``_nav``): status 0 and
    the new state (recorded), or the step's error status (1, 2) and the unchanged state (not recorded)."""
    return _nav(buf, float(step_buffer(buf, dc, nc, t_s, depth_m)))


@njit(cache=True)
def run_kernel(x: np.ndarray, work: np.ndarray, loads: np.ndarray, prm: np.ndarray, dc: float,
                nc: float, t0_s: float, dt_s: float, n_steps: int, depth_m: float, es: np.ndarray,
                wv: np.ndarray, gu: np.ndarray, hull: np.ndarray, out: np.ndarray) -> int:
    """``n_steps`` steps at constant commands, recording the state after each into ``out[k]``."""
    for k in range(n_steps):
        if _step_kernel(x, work, loads, prm, dc, nc, t0_s + k * dt_s, dt_s, depth_m, es, wv, gu, hull):
            return k + 1
        for i in range(10):
            out[k, i] = x[i]
    return 0


# ---------------------------------------------------------------------------------------------
# steady straight-line speed <-> shaft speed (calm water, delta = v = r = phi = 0)
# (1 - t) rho D^4 (0.527 n^2 - 0.455 (1 - wp) U n / D) + Xuu rho/2 L^2 U^2 = 0  =>  n = c U
# ---------------------------------------------------------------------------------------------
_qa = 0.527 * (1.0 - _t) * D_PROP_M**4
_qb = -0.455 * (1.0 - _t) * (1.0 - _wp) * D_PROP_M**3
_qc = _Xuu * L_M**2 / 2.0
RPS_PER_MPS = (-_qb + math.sqrt(_qb**2 - 4.0 * _qa * _qc)) / (2.0 * _qa)
"""Steady shaft speed (rps) per m/s of calm-water straight-line speed (exact for this model)."""
