"""The planned AIS reception (pytest_mass/sensors/ais_plan.py) equals the step-by-step simulator it replaces in the
closed loop (``AisSimulator.step`` at every step), bit for bit (issue 19).

``AisPlan`` computes a whole run's schedule, draws, fixes and report values at the start and leaves only the VHF
range to the steps. Its draws come from numba's ``np.random.Generator`` methods inside a kernel: the first test
checks them against NumPy's on 100k+ draws in the plan's pattern (``standard_normal(7 n)`` then ``random(2 n)``).
The others run the simulator (the oracle: its own kernels are checked against their former NumPy and float forms
in tests/test_ais_schedule.py) and the plan side by side on random traffic: class A, B and off, anchored, antenna
offsets, turning and accelerating targets (schedule checks every second) or steady ones (none), a moving own ship
taking targets in and out of VHF range (some exactly on its edge), slot losses and overlapping latencies.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from pytest_mass.sensors.ais import AisParams, AisSimulator, AisTransponder
from pytest_mass.sensors.ais_kernels import hypot
from pytest_mass.sensors.ais_plan import AisPlan
from pytest_mass.world.geo import LocalFrame

FRAME = LocalFrame(29.3, -94.8)


@njit
def _numba_draws(rng, counts):
    total = 0
    for n in counts:
        total += n
    z = np.empty(7 * total)
    u = np.empty(2 * total)
    m = 0
    for n in counts:
        zz = rng.standard_normal(7 * n)
        uu = rng.random(2 * n)
        z[7 * m:7 * (m + n)] = zz
        u[2 * m:2 * (m + n)] = uu
        m += n
    return z, u


def test_numba_generator_draws_are_numpys() -> None:
    """numba's ``Generator.standard_normal(n)`` and ``random(n)`` in a kernel give NumPy's numbers from the same
    stream, call after call (120k normals and 34k uniforms), and leave the generator in the same state."""
    for seed in range(3):
        counts = np.random.default_rng(seed).integers(1, 6, 6000)
        a, b = np.random.default_rng(seed + 10), np.random.default_rng(seed + 10)
        z, u = _numba_draws(a, counts)
        ref_z, ref_u = [], []
        for n in counts.tolist():
            ref_z.append(b.standard_normal(7 * n))
            ref_u.append(b.random(2 * n))
        assert np.array_equal(z, np.concatenate(ref_z)) and np.array_equal(u, np.concatenate(ref_u))
        assert a.bit_generator.state == b.bit_generator.state
        assert z.size > 100_000


def test_hypot_kernel_is_numpys_hypot() -> None:
    """The plan's range test takes libm's hypot through a kernel, as the simulator's ``fixes`` kernel does."""
    g = np.random.default_rng(0)
    x, y = g.normal(0, 1, (2, 2000)) * np.exp(g.uniform(-5, 12, (2, 2000)))
    assert [hypot(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True)] == np.hypot(x, y).tolist()


def _traffic(seed: int, n_steps: int, dt: float, steady: bool):
    g = np.random.default_rng(seed)
    k = int(g.integers(1, 40))
    tx = [AisTransponder(211_000_000 + j, str(g.choice(["class_a", "class_a", "class_b", "none"])),
                         int(g.choice([0, 0, 1, 5])), None if g.random() < 0.7 else bool(g.random() < 0.5),
                         (float(g.normal(0, 20)), float(g.normal(0, 5)))) for j in range(k)]
    t = np.arange(n_steps) * dt
    pos0 = g.normal(0.0, 1.0, (k, 2)) * g.choice([0.05, 100.0, 5000.0, 20000.0], (k, 1))
    yaw = np.zeros(k) if steady else g.normal(0.0, 0.005, k) * (g.random(k) < 0.5)
    hdg = g.uniform(0, 2 * np.pi, k)[:, None] + yaw[:, None] * t
    spd = g.uniform(0.0, 14.0, k)[:, None] + (0.0 if steady else 0.002) * t * (np.arange(k) % 3 == 0)[:, None]
    pos = pos0[:, None, :] + t[None, :, None] * np.stack([spd * np.sin(hdg), spd * np.cos(hdg)], -1)
    return g, tx, pos, hdg, spd, np.repeat(yaw[:, None], n_steps, 1)


def _both(seed: int, params: AisParams, steady: bool, n_steps: int = 3000, dt: float = 0.2, own_edge: bool = False):
    g, tx, pos, hdg, spd, yaw = _traffic(seed, n_steps, dt, steady)
    sim = AisSimulator(tx, FRAME, np.random.default_rng(seed), params)
    plan = AisPlan(tx, FRAME, np.random.default_rng(seed), params, dt, pos, hdg, spd, yaw)
    own0, v_own = g.normal(0.0, 100.0, 2), 4.0 * g.normal(size=2)
    a, b = [], []
    for i in range(n_steps):
        t = i * dt
        own = own0 + v_own * t
        if own_edge:  # the own ship the VHF range from target 0, give or take an ulp or two (rounding both ways)
            edge = params.vhf_range_class_a_m if tx[0].ais_class == "class_a" else params.vhf_range_class_b_m
            own = pos[0, i] - np.array([edge * (1.0 + ((i * 7919) % 5 - 2) * 1.2e-16), 0.0])
        a += sim.step(t, pos[:, i], hdg[:, i], spd[:, i], yaw[:, i], own)
        if t >= plan.next_due_s:
            b += plan.step(i, t, float(own[0]), float(own[1]))
        else:
            assert not sim._pending or sim._pending[0].report.t_rx_s > t
    assert [repr(x) for x in a] == [repr(x) for x in b]
    assert np.array_equal(sim.transmitted, plan.transmitted)
    return a


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("steady", [False, True])
def test_plan_is_the_simulator_at_every_step(seed: int, steady: bool) -> None:
    params = AisParams(slot_loss_prob=0.2, latency_max_s=3.0, vhf_range_class_a_m=20_000.0,
                       vhf_range_class_b_m=15_000.0, schedule_check_s=math.inf if steady else 1.0)
    got = _both(seed, params, steady)
    assert len(got) > 50 and len({x.target_index for x in got}) > 1


def test_plan_on_the_vhf_range_edge() -> None:
    """A target held at its VHF range from the own ship (give or take an ulp or two): heard and lost alike."""
    params = AisParams(slot_loss_prob=0.0, vhf_range_class_a_m=20_000.0)
    heard = lost = 0
    for seed in (0, 1, 2, 3):
        got = sum(x.target_index == 0 for x in _both(seed, params, False, n_steps=1500, own_edge=True))
        _, tx, pos, hdg, spd, yaw = _traffic(seed, 1500, 0.2, False)
        sent = int(AisPlan(tx, FRAME, np.random.default_rng(seed), params, 0.2, pos, hdg, spd, yaw).transmitted[0])
        heard, lost = heard + got, lost + sent - got
    assert heard > 10 and lost > 10


def test_plan_with_ais_off_or_no_steps() -> None:
    tx = [AisTransponder(211_000_001, "none")]
    z = np.zeros((1, 50))
    plan = AisPlan(tx, FRAME, np.random.default_rng(0), None, 0.5, np.zeros((1, 50, 2)), z, z, z)
    assert plan.next_due_s == math.inf and plan.step(49, 24.5, 0.0, 0.0) == []


@pytest.mark.parametrize("seed", range(4))
def test_plan_following_the_own_ship_is_the_simulator(seed: int) -> None:
    """``AisPlan.follow``: called only at the steps of receptions (``next_due_s``), with the own ship's positions of
    the earlier steps looked up in its track, the plan hands out the simulator's reports at the same steps."""
    n_steps, dt = 3000, 0.2
    params = AisParams(slot_loss_prob=0.2, latency_max_s=3.0, vhf_range_class_a_m=20_000.0,
                       vhf_range_class_b_m=15_000.0)
    g, tx, pos, hdg, spd, yaw = _traffic(seed, n_steps, dt, False)
    own = g.normal(0.0, 100.0, 2) + 4.0 * g.normal(size=2) * (np.arange(n_steps) * dt)[:, None]
    sim = AisSimulator(tx, FRAME, np.random.default_rng(seed), params)
    plan = AisPlan(tx, FRAME, np.random.default_rng(seed), params, dt, pos, hdg, spd, yaw)
    track = np.full((n_steps, 2), np.nan)  # filled step by step, as the ship's record is
    plan.follow(track[:, 0], track[:, 1])
    calls = 0
    for i in range(n_steps):
        t = i * dt
        track[i] = own[i]
        a = sim.step(t, pos[:, i], hdg[:, i], spd[:, i], yaw[:, i], own[i])
        b = []
        if t >= plan.next_due_s:
            calls += 1
            b = plan.step(i, t, float(own[i, 0]), float(own[i, 1]))
        assert [repr(x) for x in a] == [repr(x) for x in b]
    assert 0 < calls < len(plan._calls)
