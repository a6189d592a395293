"""Tests of stack.cdca: COLREG-preferred manoeuvres, static obstacles, VO safety (Hypothesis)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pytest_mass.interfaces import OccupancyGrid
from stack.cdca import CDCAConfig, Obstacle, VelocityObstacleCDCA, in_velocity_obstacle, wrap_pi_array

OWN = (0.0, 0.0)


def _dchi(course_rad: float, ref_rad: float = 0.0) -> float:
    return float(wrap_pi_array(np.array(course_rad - ref_rad)))


def test_head_on_picks_a_starboard_manoeuvre():
    cdca = VelocityObstacleCDCA()
    obs = [Obstacle((0.0, 6000.0), (0.0, -10.0), 20.0, "head_on", True, 300.0)]
    dec = cdca.decide(OWN, 0.0, 10.0, obs, own_vel_mps=(0.0, 10.0), route_point_m=(0.0, 8000.0))
    assert dec.free
    assert _dchi(dec.course_rad) > math.radians(4.0)  # starboard


def test_give_way_crossing_turns_to_starboard_and_passes_astern():
    cdca = VelocityObstacleCDCA()
    obs = [Obstacle((3500.0, 3500.0), (-10.0, 0.0), 20.0, "crossing_give_way", True, 350.0)]
    dec = cdca.decide(OWN, 0.0, 10.0, obs, own_vel_mps=(0.0, 10.0), route_point_m=(0.0, 8000.0))
    assert dec.free
    assert _dchi(dec.course_rad) >= 0.0 or dec.speed_mps < 10.0
    # the target crosses ahead (signed miss distance > 0 = it passes on our port side / we pass astern)
    v = np.array([dec.speed_mps * math.sin(dec.course_rad), dec.speed_mps * math.cos(dec.course_rad)])
    w = np.array([-10.0, 0.0]) - v
    m = (3500.0 * w[1] - 3500.0 * w[0]) / np.hypot(*w)
    assert m > 0.0


def test_mirror_without_colreg_is_symmetric_but_colreg_breaks_the_tie():
    """With the encounter inactive (no COLREG terms) a head-on threat is avoided either way; active, to starboard."""
    cdca = VelocityObstacleCDCA()
    obs_inactive = [Obstacle((0.0, 6000.0), (0.0, -10.0), 20.0, "none", False)]
    dec = cdca.decide(OWN, 0.0, 10.0, obs_inactive)
    assert dec.free
    obs_port = [Obstacle((0.0, 6000.0), (0.0, -10.0), 20.0, "head_on", True, 300.0)]
    cdca.reset()
    assert _dchi(cdca.decide(OWN, 0.0, 10.0, obs_port).course_rad) > 0.0


def test_never_steers_into_shallow_water():
    """A shoal to starboard: the planner must not pick a starboard course that crosses it."""
    blocked = np.zeros((200, 200), bool)
    # grid 20 m cells from (-2000, -2000): block everything east of east = 300 m
    blocked[:, 115:] = True
    grid = OccupancyGrid(blocked, -2000.0, -2000.0, 20.0, 10.5)
    cfg = CDCAConfig(static_horizon_m=1500.0)
    cdca = VelocityObstacleCDCA(cfg, grid)
    obs = [Obstacle((0.0, 5000.0), (0.0, -10.0), 20.0, "head_on", True, 250.0)]
    dec = cdca.decide(OWN, 0.0, 10.0, obs, own_vel_mps=(0.0, 10.0))
    assert dec.static_ok
    s = np.linspace(0.0, cfg.static_horizon_m, 300)
    e, n = s * math.sin(dec.course_rad), s * math.cos(dec.course_rad)
    assert not grid.is_blocked(e, n).any()
    assert _dchi(dec.course_rad) <= math.radians(15.0)  # a starboard turn big enough to matter would ground


def _brute_min_distance(p, vt, v, v_now, tau, horizon, dt=0.5):
    t = np.arange(0.0, horizon + dt, dt)
    own = np.where(t[:, None] <= tau, v_now[None, :] * t[:, None], v_now * tau + v[None, :] * (t[:, None] - tau))
    tgt = p[None, :] + vt[None, :] * t[:, None]
    return float(np.hypot(*(tgt - own).T).min())


@given(st.lists(st.tuples(st.floats(-6000, 6000), st.floats(-6000, 6000), st.floats(0, 2 * math.pi),
                          st.floats(2.0, 12.0)), min_size=1, max_size=3),
       st.floats(-math.pi, math.pi))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_vo_safety_chosen_velocity_is_outside_every_vo_when_a_free_one_exists(targets, route):
    """Property (Fiorini & Shiller 1998): if some candidate is collision-free, the chosen one is.

    Membership is checked independently by brute-force time sampling of the delayed-manoeuvre
    trajectories (own keeps its current velocity during the turn delay, then the candidate).
    """
    cfg = CDCAConfig()
    obs = []
    for e, n, c, s in targets:
        assume(math.hypot(e, n) > cfg.d_vo_m * 1.3)
        obs.append(Obstacle((e, n), (s * math.sin(c), s * math.cos(c)), 10.0, "crossing_give_way", True, 100.0))
    cdca = VelocityObstacleCDCA(cfg)
    v_now = np.array([0.0, 10.0])
    horizon = 600.0
    dec = cdca.decide(OWN, route % (2 * math.pi), 10.0, obs, horizon_s=horizon, own_vel_mps=tuple(v_now))
    p = np.array([o.position_m for o in obs])
    vt = np.array([o.velocity_mps for o in obs])
    radius = cfg.d_vo_m + cfg.k_sigma * 10.0

    def delay(course, speed):
        return max(cfg.delay_base_s + abs(_dchi(course, 0.0)) / (2 * cfg.turn_rate_rps),
                   cfg.speed_time_constant_s * abs(speed - 10.0) / 10.0)

    def brute_free(course, speed, margin):
        v = np.array([speed * math.sin(course), speed * math.cos(course)])
        tau = min(delay(course, speed), horizon)
        return all(_brute_min_distance(p[j], vt[j], v, v_now, tau, horizon) >= radius + margin for j in range(len(p)))

    offs = np.radians(cfg.course_offsets_deg)
    any_free = any(brute_free(route + o, 10.0 * f, 5.0) for o in offs for f in cfg.speed_factors)
    if any_free:
        assert dec.free
        assert brute_free(dec.course_rad, dec.speed_mps, -1.0)
    # the module's own VO test agrees with the decision flag
    v = np.array([[dec.speed_mps * math.sin(dec.course_rad), dec.speed_mps * math.cos(dec.course_rad)]])
    tau = np.array([min(delay(dec.course_rad, dec.speed_mps), horizon)])
    inside = in_velocity_obstacle(p, vt, np.full(len(p), radius), v, horizon, v_now, tau)[0]
    assert inside == (not dec.free)
