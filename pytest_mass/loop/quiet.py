"""Quiet steps in one compiled call: the closed loop between sensor events, for stacks that offer a kernel.

A quiet step is one with no radar scan, AIS report, lookout sighting or sensor fault: the observation
carries only the own-ship reading. For a stack with a compiled form of such steps
(:class:`pytest_mass.interfaces.QuietSteps`), :func:`quiet_run` does, for every step of a stretch of them,
what :func:`pytest_mass.loop.runner.simulate` and :class:`pytest_mass.loop.sensing.SensorSuite` do in
Python: the SOG (CPython's ``math.hypot``), the own-ship reading with its noise row and, when due, a new
GNSS fix (``sensors/own_ship.py``), the stack's kernel, the seam's finite-command check, the trace's row,
the goal test and the S175's step (``world/s175_kernels.advance_buffer``). The same IEEE operations in the
same order, so the run is bit for bit the Python loop's (``tests/test_quiet_steps.py`` runs both).
It stops, leaving the step to the Python loop, at the first event (a scan, an AIS delivery or a look due),
when the noise block is used up, when the stack's kernel declines a step, after ``max_steps``, and (with
the step's state kept, for the runner to raise) on a non-finite command or a failed ship step.
Only in open sea (the depth is infinite) and without sensor faults.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from pytest_mass.interfaces import QUIET_OUT, QuietSteps, cpython_hypot, wrap_angle
from pytest_mass.sensors.own_ship import (
    F_COG,
    F_DUE,
    F_E,
    F_K,
    F_N,
    F_NEXT,
    F_NFIX,
    F_READS0,
    F_SOG,
    N_FIX_STATE,
)
from pytest_mass.world import s175_kernels
from pytest_mass.world.numba_cache import drop_stale_kernel_cache
from pytest_mass.world.s175_kernels import advance_buffer

# the kernel compiles the S175's step and the seam's helpers into itself (see numba_cache)
drop_stale_kernel_cache(__file__, s175_kernels.__file__, cpython_hypot.__code__.co_filename)

_vec = types.float64[::1]
_ptr = types.CPointer(types.float64)
QUIET_SIGNATURE = types.int64(_ptr, types.int64, _ptr, _ptr)
"""The C signature of a stack's quiet-step kernel (:class:`pytest_mass.interfaces.QuietSteps`):
``int64 kernel(double *state, int64 n_state, double *reading, double *out)``."""


@intrinsic
def _call_kernel(typingctx, address, state, reading, out):  # noqa: ANN001, ANN202 - numba intrinsic
    """``kernel(state.data, len(state), reading.data, out.data)`` for the C function at ``address`` (an int):
    a stack's kernel is found at run time, and an address costs nothing to pass where a first-class
    function object costs ~25 us per kernel call to unbox."""
    sig = types.int64(address, state, reading, out)

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        addr, st, rd, ou = args
        dbl = ir.DoubleType().as_pointer()
        fnty = ir.FunctionType(ir.IntType(64), [dbl, ir.IntType(64), dbl, dbl])
        fn = builder.inttoptr(addr, fnty.as_pointer())
        arrays = [context.make_array(ty)(context, builder, v) for ty, v in zip(signature.args[1:], (st, rd, ou),
                                                                                  strict=True)]
        n = builder.extract_value(arrays[0].shape, 0)
        return builder.call(fn, [arrays[0].data, n, arrays[1].data, arrays[2].data])

    return sig, codegen

LIMIT, EVENT, REFILL, DECLINED, GOAL, BAD_COMMAND, SHIP_ERROR = range(7)
"""Why :func:`quiet_run` stopped: the end of the stretch (``max_steps`` or the run); an event is due; the noise
block is used up; the stack's kernel declined the step; the goal is reached; the command is not finite; the
ship's step failed."""

# the sensor constants (OwnSensorConfig: gnss_period_s, sog_sigma_mps; the COG sigma in rad)
C_PERIOD, C_SOG_SIGMA, C_COG_SIGMA = range(3)
# the run vector: dt, the event threshold, the goal, and 2.0 (the goal test's exponent, passed at run time so
# that LLVM does not fold pow(d, 2.0) into d * d: CPython's d ** 2 is the C library's pow)
R_DT, R_STOP_T, R_GOAL_E, R_GOAL_N, R_GOAL_R2, R_TWO = range(6)

_hypot = njit(cache=True)(cpython_hypot)
_wrap = njit(cache=True)(wrap_angle)


_mat = types.float64[:, ::1]
_flags = types.boolean[::1]


@njit(types.Tuple((types.int64, types.int64))(
    types.int64, _vec, _vec, _vec, types.int64, types.int64,  # kernel address, state, ship, nav, i0, i_end
    _vec, _mat, _vec, _vec, _mat,  # run, noise, fix, const, fixes
    _vec, _vec, _vec, _vec, _vec, _vec, _mat, _flags, _flags, _vec), cache=True)  # the trace's columns, out
def quiet_run(fn, state, ship_buf, nav, i0, i_end, run, noise, fix, const, fixes,  # noqa: ANN001, ANN201
              sog, depth, rud_cmd, rpm_cmd, des_hdg, des_spd, stack_pos, ca, restricted, out):  # pragma: no cover
    """Steps ``i0 .. i_end - 1`` while they are quiet; ``(first step not done, why)``. ``nav`` holds the ship's
    nav tuple (``s175_kernels._nav``) at step ``i0`` on entry and at the returned step on exit; ``fix`` the
    sensors' fix state; ``fixes`` receives the new fixes (read index, east, north) from row ``fix[F_NFIX]``;
    ``out`` the stack's output of the last step (the command of a ``BAD_COMMAND`` or ``SHIP_ERROR`` step).
    ``ca`` and ``restricted`` of each step repeat the step before ``i0`` (the stack changes them only in
    ``step``)."""
    dt, stop_t = run[R_DT], run[R_STOP_T]
    goal_e, goal_n, goal_r2, two = run[R_GOAL_E], run[R_GOAL_N], run[R_GOAL_R2], run[R_TWO]
    ca_prev, restricted_prev = ca[i0 - 1], restricted[i0 - 1]
    reading = np.empty(11)
    for i in range(i0, i_end):
        t = i * dt
        if t >= stop_t:
            return i, EVENT
        k = int(fix[F_K])
        if k >= noise.shape[0]:
            return i, REFILL
        e, n, h, vn, ve, cog, u, r, rud, rpm = (nav[1], nav[2], nav[3], nav[4], nav[5], nav[6], nav[7], nav[8],
                                                nav[10], nav[11])
        s = _hypot(vn, ve)
        # OwnShipSensors.read: the noise row, and a new fix when one is due (committed only if the step is done)
        new_fix = t >= fix[F_DUE]
        if new_fix:
            nxt = (t if fix[F_NEXT] == -math.inf else fix[F_NEXT]) + const[C_PERIOD]
            if nxt <= t:  # a long gap between calls
                nxt = t + const[C_PERIOD]
            fe, fn_ = e + noise[k, 0], n + noise[k, 1]
            fsog = abs(s + noise[k, 2])
            s_cog = _hypot(const[C_COG_SIGMA], const[C_SOG_SIGMA] / max(abs(s), 1e-3))
            fcog = _wrap(cog + min(s_cog, math.pi) * noise[k, 3], 0.0)
        else:
            nxt, fe, fn_, fsog, fcog = fix[F_NEXT], fix[F_E], fix[F_N], fix[F_SOG], fix[F_COG]
        reading[0] = t
        reading[1], reading[2], reading[3], reading[4] = fe, fn_, fsog, fcog
        reading[5] = _wrap(h + noise[k, 4], 0.0)
        reading[6] = r + noise[k, 5]
        reading[7] = u + noise[k, 6]
        reading[8] = rud + noise[k, 7]
        reading[9] = rpm + noise[k, 8]
        reading[10] = 1.0
        if _call_kernel(fn, state, reading, out) != 0:
            return i, DECLINED
        # the step is the stack's now: commit the read
        fix[F_K] = k + 1
        if new_fix:
            fix[F_NEXT], fix[F_DUE] = nxt, nxt - 1e-9
            fix[F_E], fix[F_N], fix[F_SOG], fix[F_COG] = fe, fn_, fsog, fcog
            j = int(fix[F_NFIX])
            fixes[j, 0], fixes[j, 1], fixes[j, 2] = fix[F_READS0] + k, fe, fn_
            fix[F_NFIX] = j + 1
        sog[i] = s
        depth[i] = math.inf
        rud_c, rpm_c = out[0], out[1]
        if not (math.isfinite(rud_c) and math.isfinite(rpm_c)):
            return i, BAD_COMMAND
        rud_cmd[i] = rud_c
        rpm_cmd[i] = rpm_c
        des_hdg[i] = out[2]
        des_spd[i] = out[3]
        ca[i] = ca_prev
        stack_pos[i, 0], stack_pos[i, 1] = out[4], out[5]
        restricted[i] = restricted_prev
        if math.pow(e - goal_e, two) + math.pow(n - goal_n, two) <= goal_r2:
            return i + 1, GOAL
        got = advance_buffer(ship_buf, rud_c, rpm_c, t, math.inf)
        if got[0] != 0.0:
            return i, SHIP_ERROR
        for c in range(12):
            nav[c] = got[c]
    return i_end, LIMIT


MAX_STEPS = 1024
"""Steps per kernel call at most, so that the runner's wall-clock watchdog is looked at every few ms."""


class QuietLoop:
    """The quiet steps of one run (see the module docstring): :meth:`run` from the runner's loop."""

    def __init__(self, stack: QuietSteps, suite: Any, ship: Any, tr: Any, dt_s: float, goal_m: Any,
                 goal_r2: float) -> None:
        self.stack, self.suite, self.own = stack, suite, suite.own
        self.ship_buf = ship.kernel_buffer
        self.nav = np.empty(12)
        self.out = np.zeros(len(QUIET_OUT))
        self.fixes = np.empty((MAX_STEPS, 3))
        self.fix = np.empty(N_FIX_STATE)
        self.run_vec = np.array([dt_s, 0.0, float(goal_m[0]), float(goal_m[1]), float(goal_r2), 2.0])
        c = self.own.config
        self.const = np.array([c.gnss_period_s, c.sog_sigma_mps, self.own.cog_sigma_rad])
        self.cols = (tr.own_sog_mps, tr.depth_m, tr.rudder_cmd_rad, tr.shaft_cmd_rpm, tr.desired_heading_rad,
                     tr.desired_speed_mps, tr.stack_position_m, tr.ca_active, tr.stack_restricted_visibility)

    @classmethod
    def for_run(cls, stack: Any, suite: Any, ship: Any, tr: Any, open_sea: bool, dt_s: float, goal_m: Any,
                goal_r2: float) -> QuietLoop | None:
        """The quiet loop of a run, or None: the stack offers no kernel, the sea is not open, or faults act."""
        if not (isinstance(stack, QuietSteps) and open_sea and not suite.faults.any):
            return None
        return cls(stack, suite, ship, tr, dt_s, goal_m, goal_r2)

    def run(self, i: int, nav: tuple, n_max: int) -> tuple[int, int, tuple]:
        """From step ``i`` (> 0) with the ship's ``nav`` tuple: ``(first step not done, why, nav at it)``."""
        until = self.suite.quiet_until_s()
        own = self.own
        if i * self.run_vec[R_DT] >= until or not len(own.noise_block):  # an event is due (or no block drawn yet)
            return i, EVENT, nav
        got = self.stack.quiet_kernel()
        if got is None:
            return i, DECLINED, nav
        address, state = got
        self.run_vec[R_STOP_T] = until
        fix = self.fix
        own.state_vector(fix)
        self.nav[:] = nav
        j, why = quiet_run(int(address), state, self.ship_buf, self.nav, i, min(n_max, i + MAX_STEPS), self.run_vec,
                           own.noise_block, fix, self.const, self.fixes, *self.cols, self.out)
        done = j + (why in (BAD_COMMAND, SHIP_ERROR))  # those steps are the stack's already
        if done > i:
            own.take_state_vector(fix, self.fixes)
            self.stack.quiet_done((done - 1) * self.run_vec[R_DT])
        return j, why, tuple(self.nav.tolist())

    @property
    def command(self) -> tuple[float, float]:
        """The command of the last step the kernel did (of a ``BAD_COMMAND`` or ``SHIP_ERROR`` stop)."""
        return float(self.out[0]), float(self.out[1])
