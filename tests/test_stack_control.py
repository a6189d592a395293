"""Tests of stack.control and stack.guidance on the S175 (pytest_mass.vessels)."""

from __future__ import annotations

import math

import pytest

from pytest_mass.vessels import S175
from stack.control import HeadingAutopilot, HeadingAutopilotConfig, SpeedController
from stack.guidance import ILOSGuidance

DT = 0.1
SETTLE_BAND_DEG = 2.0
SETTLE_LIMIT_S = 120.0  # documented in stack/README.md (measured about 70 s)
OVERSHOOT_LIMIT_DEG = 3.0  # measured about 1.3 deg


def _wrap_deg(a: float) -> float:
    return (math.degrees(a) + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize("step_deg", [30.0, -30.0])
def test_autopilot_settles_a_30_deg_step_on_the_s175(step_deg):
    ship = S175(position_m=(0.0, 0.0), heading_rad=0.0, speed_mps=10.0, dt_s=DT)
    ap, sc = HeadingAutopilot(), SpeedController()
    ap.reset(0.0)
    psi_d = math.radians(step_deg) % (2 * math.pi)
    errs, rudders = [], []
    for i in range(int(400 / DT)):
        d = ap.update(psi_d, ship.heading_rad, ship.yaw_rate_rps, ship.u_mps, DT)
        ship.step(d, sc.update(10.0, ship.u_mps, DT), i * DT)
        errs.append(_wrap_deg(ship.heading_rad - psi_d) * math.copysign(1.0, step_deg))
        rudders.append(abs(d))
    overshoot = max(0.0, max(errs))
    settle_idx = next(k for k in range(len(errs)) if all(abs(e) < SETTLE_BAND_DEG for e in errs[k:]))
    assert overshoot < OVERSHOOT_LIMIT_DEG
    assert settle_idx * DT < SETTLE_LIMIT_S
    assert max(rudders) <= math.radians(10.0) + 1e-12
    assert abs(errs[-1]) < 0.3


def test_speed_controller_reaches_a_new_speed():
    ship = S175(position_m=(0.0, 0.0), heading_rad=0.0, speed_mps=10.0, dt_s=DT)
    ap, sc = HeadingAutopilot(), SpeedController()
    ap.reset(0.0)
    for i in range(int(900 / DT)):
        ship.step(ap.update(0.0, ship.heading_rad, ship.yaw_rate_rps, ship.u_mps, DT),
                  sc.update(7.0, ship.u_mps, DT), i * DT)
    assert ship.u_mps == pytest.approx(7.0, abs=0.15)


def test_ilos_converges_to_the_path_and_switches_waypoints():
    """Kinematic ship (heading follows the command with a 20 s lag, with a 0.5 m/s cross current)."""
    g = ILOSGuidance(lookahead_m=700.0, kappa=2.0, acceptance_radius_m=300.0)
    g.set_path([(0.0, 0.0), (0.0, 4000.0), (3000.0, 7000.0)])
    e, n, psi = 300.0, 0.0, 0.0
    cross = []
    for _ in range(int(1000 / DT)):
        psi_d = g.update(e, n, DT)
        psi += DT * _wrap_deg(psi_d - psi) * math.pi / 180.0 / 20.0
        e += DT * (10.0 * math.sin(psi) - 0.5)  # current setting west: needs the integral term
        n += DT * 10.0 * math.cos(psi)
        cross.append(g.cross_track_m)
    assert g.index == 2  # switched to the second leg
    assert abs(cross[-1]) < 10.0  # converged on the second leg despite the current
    assert max(abs(c) for c in cross[1500:3500]) < 100.0  # bounded overshoot after the 300 m offset


def test_reference_turn_rate_limit_is_scheduled_by_speed():
    """r_max = u / R_ref (the S175's full-rudder turning radius), floored at low speed, capped high."""
    ap = HeadingAutopilot()
    c = ap.config
    assert ap.turn_rate_limit(10.0) == pytest.approx(10.0 / c.ref_turn_radius_m)
    assert ap.turn_rate_limit(8.0) == pytest.approx(8.0 / c.ref_turn_radius_m)
    assert ap.turn_rate_limit(2.0) == pytest.approx(c.min_ref_rate_rps)  # the rudder limit governs
    assert ap.turn_rate_limit(50.0) == pytest.approx(c.max_ref_rate_rps)
    rates = [ap.turn_rate_limit(u) for u in (2.0, 5.0, 7.5, 10.0, 12.0, 16.0)]
    assert rates == sorted(rates)
    # a smaller rudder limit turns the ship on a wider circle: the reference turns slower
    small = HeadingAutopilot(HeadingAutopilotConfig(max_rudder_rad=math.radians(5.0)))
    assert small.turn_rate_limit(12.0) == pytest.approx(0.5 * ap.turn_rate_limit(12.0))


def test_reversal_turn_on_the_s175_is_tight_and_settles():
    """A 180 deg course change at 10 m/s: tactical diameter near the full-rudder one (1.36-1.57 km),
    not the 2.5 km of a fixed 0.45 deg/s reference rate; bounded overshoot."""
    ship = S175(position_m=(0.0, 0.0), heading_rad=0.0, speed_mps=10.0, dt_s=DT)
    ap, sc = HeadingAutopilot(), SpeedController()
    ap.reset(0.0)
    psi_d = math.radians(179.9)
    east, errs = [], []
    for i in range(int(450 / DT)):
        d = ap.update(psi_d, ship.heading_rad, ship.yaw_rate_rps, ship.u_mps, DT)
        ship.step(d, sc.update(10.0, ship.u_mps, DT), i * DT)
        east.append(float(ship.position_m[0]))
        errs.append(_wrap_deg(ship.heading_rad - psi_d))
    assert max(east) < 1600.0  # tactical diameter (measured 1365 m)
    assert max(errs) < OVERSHOOT_LIMIT_DEG  # measured about 2 deg
    assert abs(errs[-1]) < 0.5
