"""The AIS reception of a whole run, planned at its start from the targets' scripted states (issue 19).

:class:`~pytest_mass.sensors.ais.AisSimulator` decides per step which targets report, draws their noise and
computes their reports. Of all that only the VHF range depends on the closed loop (the own ship's position):
the schedule, the draws, the GNSS fixes and the values as AIS sends them depend on the targets alone, whose
states the runner knows for every step before the run (scripted tracks). :class:`AisPlan` computes them for
all steps in three kernels and two NumPy calls at the start (:mod:`pytest_mass.sensors.ais_kernels`:
``plan_schedule`` with the draws from the same generator, NumPy's exp of the bias decays, ``plan_fixes``,
NumPy's arctan2 of the velocities, ``plan_values``); per step it is the range test of the due transmissions
and the pending reports' hand-out, as the simulator's. The model, its sources and its parameters are
:mod:`pytest_mass.sensors.ais`'s.

Bit for bit the simulator's reports when it is called at every step ``i`` at ``t = i * dt`` with the same
generator (tests/test_ais_plan.py runs both side by side): the same draws in the same order (numba's
``Generator.standard_normal`` and ``random`` are NumPy's, tested on 100k draws), the same float operations
(the simulator's kernels, called from the plan's), NumPy's SIMD exp and arctan2 over all transmissions at
once (each element computed alone), and the VHF range as libm's hypot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pytest_mass.interfaces import AisReport
from pytest_mass.sensors.ais import AisParams, AisReception, AisSimulator, AisTransponder
from pytest_mass.sensors.ais_kernels import hypot, plan_fixes, plan_schedule, plan_values
from pytest_mass.world.geo import LocalFrame

_TIGHT = 1e-9
"""Relative margin of the VHF range's squared test: only distances within it of the range take libm's hypot."""


def _t_rx(received: AisReception) -> float:
    return received.report.t_rx_s


class AisPlan:
    """The AIS reports of one run's targets (``positions_m`` (K, N, 2), ``headings_rad``, ``speeds_mps``,
    ``yaw_rates_rad_s`` (K, N) at the steps ``i * dt_s``), planned at construction; create one per run.

    Call :meth:`step` at every step ``i`` at which ``t >= next_due_s`` (earlier calls return nothing): it
    returns the reports our receiver puts out in that step, as ``AisSimulator.step`` would.
    """

    def __init__(self, transponders: Sequence[AisTransponder], frame: LocalFrame, rng: np.random.Generator,
                 params: AisParams | None, dt_s: float, positions_m: np.ndarray, headings_rad: np.ndarray,
                 speeds_mps: np.ndarray, yaw_rates_rad_s: np.ndarray) -> None:
        sim = AisSimulator(transponders, frame, rng, params)  # its per-run state (the bias draw) and tables
        p = sim.params
        self.params = p
        self.dt_s = float(dt_s)
        pos = np.ascontiguousarray(positions_m, dtype=float)
        k = len(sim.transponders)
        n_steps = pos.shape[1] if k else 0
        hdg = np.ascontiguousarray(headings_rad, dtype=float).reshape(k, n_steps)
        spd = np.ascontiguousarray(speeds_mps, dtype=float).reshape(k, n_steps)
        yaw = np.ascontiguousarray(yaw_rates_rad_s, dtype=float).reshape(k, n_steps)
        self._pending: list[AisReception] = []
        self._call = 0
        self._track_e: np.ndarray | None = None  # the own ship's true positions by step (follow)
        self._track_n: np.ndarray | None = None
        self.transmitted = sim.transmitted
        if not (n_steps and sim._enabled.any()):  # nothing is ever scheduled (the simulator's earliest is inf)
            self._calls: list[int] = []
            self._first_rx = [math.inf]
            self.next_due_s = math.inf
            return
        # the simulator's first schedule check (step 0): the random phase of every target's first report
        interval = sim.intervals_s(spd[:, 0].copy(), yaw[:, 0].copy())
        first = sim._enabled & np.isnan(sim._last_s)
        sim._last_s[first] = 0.0 - rng.uniform(0.0, 1.0, size=int(first.sum())) * interval[first]
        sim._next_s[first] = sim._last_s[first] + interval[first]
        call_step, call_lo, target, arg, z, u = plan_schedule(
            rng, self.dt_s, n_steps, spd, yaw, sim._class_a, sim._enabled, sim._anchored, p.turn_threshold_deg_min,
            sim._last_s, sim._next_s, sim._interval_s, p.schedule_check_s, sim._bias_t_s.copy(), p.gnss_bias_tau_s,
            sim.transmitted)
        fx = plan_fixes(self.dt_s, call_step, call_lo, target, np.exp(arg), z, u, sim._bias_m, sim._bias_t_s, hdg,
                        spd, pos, sim._offset_m, p.gnss_bias_sigma_m, p.gnss_noise_sigma_m, p.velocity_sigma_mps,
                        p.heading_sigma_deg, p.slot_loss_prob, p.latency_min_s, p.latency_max_s - p.latency_min_s)
        values = plan_values(self.dt_s, call_step, call_lo, target, fx, np.arctan2(fx[2], fx[3]), yaw, sim._class_a,
                             sim._sends_heading, *sim._lonlat_args)
        self._calls = call_step.tolist()
        self._lo = call_lo.tolist()
        self._target = target.tolist()
        self._heard_slot, self._true_e, self._true_n = (fx[7] != 0.0).tolist(), fx[8].tolist(), fx[9].tolist()
        # per transmission: t_rx, lat, lon, east, north, sog, cog, heading, rot (rows taken as floats when heard: a
        # long run's lists of them would hold some 300 bytes per transmission for the whole run)
        self._values = np.ascontiguousarray(values.T)
        r = sim._range_m
        self._range = r.tolist()
        self._r2_in, self._r2_out = (r * r * (1.0 - _TIGHT)).tolist(), (r * r * (1.0 + _TIGHT)).tolist()
        self._static = sim._report_static
        # per call: the earliest reception of its transmissions whose slot is not lost, and of all later calls
        rx = np.where(fx[7] != 0.0, values[0], math.inf)
        first = np.minimum.reduceat(rx, call_lo[:-1]) if rx.size else rx
        self._first_rx = [*np.minimum.accumulate(first[::-1])[::-1].tolist(), math.inf]
        self._utc_offset_s = p.utc_offset_s
        self.next_due_s = self._calls[0] * self.dt_s if self._calls else math.inf

    def follow(self, east_m: np.ndarray, north_m: np.ndarray) -> None:
        """Take the own ship's true position at step ``s`` from ``east_m[s]``, ``north_m[s]`` (filled by the time of
        any later step, e.g. views of the ship's record of its nav reads) instead of waiting for the steps of the
        transmissions: then only receptions are due (:attr:`next_due_s`), and a transmission's VHF range is tested
        at the first step at or after it at which :meth:`step` is called, with the own position of its own step."""
        self._track_e, self._track_n = east_m, north_m
        self.next_due_s = self._next_due()

    def _next_due(self) -> float:
        """The earliest time at which :meth:`step` can hand out a report or must test a transmission."""
        pending, c = self._pending, self._call
        if self._track_e is not None:  # the transmissions' ranges can wait for their receptions
            nxt = self._first_rx[c]
        else:
            nxt = self._calls[c] * self.dt_s if c < len(self._calls) else math.inf
        return min(nxt, pending[0].report.t_rx_s) if pending else nxt

    def step(self, i: int, t_s: float, own_east_m: float, own_north_m: float) -> list[AisReception]:
        """The reports received by step ``i`` (time ``t_s``, the own ship at ``own_east_m``, ``own_north_m``): the
        transmissions of the steps up to ``i`` within VHF range of the own ship of their step join the pending
        reports, and those received by ``t_s`` are handed out, in order of reception time."""
        calls, pending, track_e, track_n = self._calls, self._pending, self._track_e, self._track_n
        c = self._call
        while c < len(calls) and calls[c] <= i:
            s = calls[c]
            if s == i or track_e is None or track_n is None:
                self._transmit(c, own_east_m, own_north_m)
            else:
                self._transmit(c, float(track_e[s]), float(track_n[s]))
            c += 1
        self._call = c
        k = 0
        while k < len(pending) and pending[k].report.t_rx_s <= t_s:
            k += 1
        out = pending[:k]
        del pending[:k]
        self.next_due_s = self._next_due()
        return out

    def _transmit(self, c: int, own_e: float, own_n: float) -> None:
        """Call ``c``'s transmissions that are heard (slot not lost, within VHF range: ``AisSimulator``'s test
        ``hypot(p - own) > range``, through the squares except within 1e-9 of the range) join the pending reports."""
        t = self._calls[c] * self.dt_s
        utc_second = int(math.floor(t + self._utc_offset_s)) % 60
        pending, static, values, target = self._pending, self._static, self._values, self._target
        for m in range(self._lo[c], self._lo[c + 1]):
            if not self._heard_slot[m]:
                continue
            i = target[m]
            dx, dy = self._true_e[m] - own_e, self._true_n[m] - own_n
            d2 = dx * dx + dy * dy
            if not d2 < self._r2_in[i] and (d2 > self._r2_out[i] or hypot(dx, dy) > self._range[i]):
                continue
            t_rx, lat, lon, east, north, sog, cog, hdg, rot = values[m].tolist()
            mmsi, ais_class, msg_type, nav_status = static[i]
            pending.append(AisReception(AisReport(t, t_rx, mmsi, ais_class, msg_type, nav_status, lat, lon, east,
                                                  north, sog, cog, hdg, rot), i, utc_second))
        if len(pending) > 1:
            pending.sort(key=_t_rx)
