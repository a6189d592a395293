"""Quiet steps in one kernel call (pytest_mass/loop/quiet.py) give the Python loop's run bit for bit.

Every case runs twice, with the quiet-step kernel and with it switched off (``QuietLoop.for_run`` returning
None, the Python loop alone, the oracle), and every field of the trace and every PI must be equal. A small
stack of this file offers its own kernel (a cfunc), to check the seam's protocol itself: its steps, a
kernel that declines, and a non-finite command (the same StackContractError at the same step).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from numba import carray, cfunc, njit, types
from pytest_mass_baseline.perstep import quiet_step

import pytest_mass
from pytest_mass.interfaces import QUIET_OUT, QUIET_READING, Command, QuietSteps, Telemetry, cpython_hypot
from pytest_mass.loop import quiet
from pytest_mass.loop.runner import StackContractError

ROOT = Path(__file__).resolve().parents[1]


def _same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b or (a != a and b != b)


def _run(case: str | dict, monkeypatch: pytest.MonkeyPatch, on: bool, **kw: object) -> pytest_mass.RunResult:
    with monkeypatch.context() as m:
        if not on:
            m.setattr(quiet.QuietLoop, "for_run", classmethod(lambda cls, *a, **k: None))
        return pytest_mass.run(case, **kw)


def _assert_same_run(a: pytest_mass.RunResult, b: pytest_mass.RunResult) -> None:
    bad = [f.name for f in dataclasses.fields(a.trace) if not _same(getattr(a.trace, f.name), getattr(b.trace, f.name))]
    assert not bad, f"trace fields differ: {bad}"
    assert a.pis.keys() == b.pis.keys() and all(_same(a.pis[k], b.pis[k]) for k in a.pis)


@pytest.mark.parametrize("case, weather", [("scenarios/imazu/imazu_14.yaml", None),
                                           ("scenarios/imazu/imazu_14.yaml", "severe"),
                                           ("scenarios/imazu/imazu_05.yaml", "moderate"),
                                           ("scenarios/sensors/fog_crossing.yaml", None)])
def test_baseline_runs_are_the_python_loop_s(case: str, weather: str | None, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    run = quiet.QuietLoop.run

    def counted(self, i, nav, n_max):  # noqa: ANN001, ANN202
        got = run(self, i, nav, n_max)
        calls.append(got[0] - i)
        return got

    monkeypatch.setattr(quiet.QuietLoop, "run", counted)
    a = _run(ROOT / case, monkeypatch, on=False, weather=weather)
    assert not calls
    b = _run(ROOT / case, monkeypatch, on=True, weather=weather)
    assert sum(calls) > len(b.trace.t_s) // 2  # most steps of an open-sea encounter are quiet
    _assert_same_run(a, b)


# --------------------------------------------------------------------------------- a stack with its own kernel
_K_RUDDER = 0.5  # rudder per rad of heading error
_NAN_AFTER = 3


@njit(cache=True)
def _hold_step(state, reading, out):  # noqa: ANN001, ANN202 - both forms of the small stack's step
    """Steer north at 60 rpm; after ``state[1]`` s a NaN rudder (``state[1]`` < 0: never)."""
    t, hdg = reading[0], reading[5]
    err = -hdg if hdg < math.pi else 2.0 * math.pi - hdg
    out[0] = math.nan if 0.0 <= state[1] <= t else _K_RUDDER * err
    out[1] = 60.0
    out[2], out[3], out[4], out[5] = 0.0, 8.0, reading[1], reading[2]
    state[0] += 1.0  # steps done by the stack


_dbl = types.CPointer(types.float64)
_NO_PLAN = np.zeros((0, 2))


@cfunc(types.int64(_dbl, types.int64, _dbl, _dbl), cache=True)
def _hold_kernel(state_p, n, reading_p, out_p):  # noqa: ANN001, ANN202
    state = carray(state_p, (n,))
    if state[2] != 0.0:  # declines every step
        return 1
    _hold_step(state, carray(reading_p, (11,)), carray(out_p, (6,)))
    return 0


class HoldNorth:
    """Steers north; offers its quiet steps as :func:`_hold_kernel` (``quiet=False``: it does not)."""

    def __init__(self, quiet: bool = True, nan_after_s: float = -1.0, decline: bool = False) -> None:
        self.quiet, self.state = quiet, np.array([0.0, nan_after_s, float(decline)])
        self.tel: Telemetry | None = None

    def reset(self, context: object) -> None:
        self.state[0] = 0.0

    def step(self, obs):  # noqa: ANN001, ANN201
        r = obs.own
        reading = np.array([r.t_s, *r.position_m, r.sog_mps, r.cog_rad, r.heading_rad, r.yaw_rate_rps, r.speed_mps,
                            r.rudder_rad, r.shaft_rpm, float(r.gnss_valid)])
        out = np.zeros(len(QUIET_OUT))
        _hold_step(self.state, reading, out)
        # one plan object for the whole run: a stack with quiet steps changes its plans only in step (the harness
        # logs a plan change whenever the object changes)
        self.tel = Telemetry(out[2], out[3], False, out[4:6].copy(), r.heading_rad, global_path_m=_NO_PLAN,
                             reroute_m=_NO_PLAN)
        return Command(float(out[0]), float(out[1]))

    def telemetry(self) -> Telemetry:
        return self.tel

    def quiet_kernel(self) -> tuple[int, np.ndarray] | None:
        return (_hold_kernel.address, self.state) if self.quiet else None

    def quiet_done(self, t_s: float) -> None:
        self.tel = None  # the harness calls step before telemetry again


def _hold_case() -> dict:
    return {"name": "quiet_hold", "duration_s": 300.0, "seed": 4,
            "own_ship": {"position_m": [0.0, 0.0], "heading_deg": 20.0, "speed_mps": 8.0, "goal_m": [0.0, 50000.0]},
            "targets": [{"id": "T1", "position_m": [3000.0, 4000.0], "heading_deg": 270.0, "speed_mps": 5.0}]}


def test_the_seam_s_protocol_names_the_reading_and_the_output() -> None:
    assert len(QUIET_READING) == 11 and QUIET_READING[0] == "t_s" and QUIET_READING[-1] == "gnss_valid"
    assert QUIET_OUT[:2] == ("rudder_rad", "shaft_rpm") and len(QUIET_OUT) == 6
    assert isinstance(HoldNorth(), QuietSteps)
    # the harness calls a kernel through its address with this C signature: the baseline's and this file's match it
    assert quiet_step._sig == quiet.QUIET_SIGNATURE and _hold_kernel._sig == quiet.QUIET_SIGNATURE


@pytest.mark.parametrize("decline", [False, True])
def test_a_stack_s_own_kernel_gives_its_python_steps(decline: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    a = _run(_hold_case(), monkeypatch, on=True, stack=lambda: HoldNorth(quiet=False))
    stack = HoldNorth(decline=decline)
    b = _run(_hold_case(), monkeypatch, on=True, stack=lambda: stack)
    _assert_same_run(a, b)
    assert stack.state[0] == len(b.trace.t_s)  # one step of the stack per step, in either form


def test_a_non_finite_command_of_a_kernel_is_the_same_contract_error(monkeypatch: pytest.MonkeyPatch) -> None:
    errors = []
    for q in (False, True):
        with pytest.raises(StackContractError) as info:
            _run(_hold_case(), monkeypatch, on=True, stack=lambda q=q: HoldNorth(quiet=q, nan_after_s=101.35))
        errors.append(str(info.value))
    assert errors[0] == errors[1] and "step() at t = 101.4 s" in errors[0]


def test_cpython_hypot_is_math_hypot() -> None:
    rng = np.random.default_rng(21)
    n = 50_000
    a = rng.normal(size=n) * 10.0 ** rng.integers(-320, 300, n).astype(float)
    b = rng.normal(size=n) * 10.0 ** rng.integers(-320, 300, n).astype(float)
    a[:8] = [0.0, -0.0, np.inf, np.nan, 1e-310, 5e-324, 1e308, 3.0]
    b[:8] = [0.0, 0.0, 1.0, 1.0, 1e-311, 0.0, 1e308, -4.0]
    compiled = njit(cpython_hypot)
    for x, y in zip(a.tolist(), b.tolist(), strict=True):
        want = math.hypot(x, y)
        assert _same(cpython_hypot(x, y), want) and _same(compiled(x, y), want)
