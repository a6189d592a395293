"""The scan glue's Python forms of session 7 (issue 19) against the forms they replaced, bit for bit.

``_FormerAwareness.update`` is ``Awareness.update`` as of commit 9984ea4 (the new one reads the configuration
once per call, updates the closest range by a comparison, and builds its result in the pass that ages the
unseen tracks): on every call of real runs both must return and keep assessments equal field by field.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from pytest_mass_baseline.awareness import GEOMETRIES, Awareness, TrackAssessment, forbidden_side

import pytest_mass


class _FormerAwareness(Awareness):
    """The assessment before session 7 (the oracle)."""

    def update(self, tracks: list, own_pos_m: tuple[float, float], route_vel_mps: tuple[float, float],
               own_course_rad: float, horizon_s: float = math.inf,
               own_vel_mps: tuple[float, float] | None = None,
               states: tuple[np.ndarray, np.ndarray] | None = None) -> dict[int, TrackAssessment]:
        """Assess every confirmed track against the route velocity; returns the assessments by id.

        ``tracks`` are :class:`pytest_mass_baseline.fusion.Track` objects (``.track_id``, ``.x``, ``.P``).
        ``horizon_s`` is the time left to the goal: a CPA after it is judged by the distance at the
        horizon (the voyage ends at the goal). ``own_vel_mps``: the actual own velocity, for
        ``tcpa_now_s`` (default: the route velocity). ``states``: the tracks' :func:`stack_states`, if known.
        """
        cfg = self.config
        seen: set[int] = set()
        tracks = list(tracks)
        geo, sigma = self._geometry(tracks, own_pos_m, route_vel_mps, own_course_rad, horizon_s, own_vel_mps,
                                    states)
        for trk, (tcpa, dcpa, rng, rdot, beta, tcpa_now, dcpa_now, d_eff, _), c, sig in zip(tracks, *geo, sigma,
                                                                                        strict=True):
            tid = trk.track_id
            seen.add(tid)
            a = self.state.get(tid)
            if a is None:
                a = TrackAssessment(tid, tcpa, dcpa, sig, rng, rdot, "none", False)
                self.state[tid] = a
            a.tcpa_s, a.dcpa_m, a.dcpa_sigma_m, a.range_m, a.range_rate_mps = tcpa, dcpa, sig, rng, rdot
            a.min_range_m = min(a.min_range_m, rng)
            a.beta_rad = beta
            a.tcpa_now_s, a.dcpa_now_m = tcpa_now, dcpa_now
            geometry = GEOMETRIES[c]
            upper = d_eff + cfg.k_sigma * sig
            lower = d_eff - cfg.k_sigma * sig
            if not a.active:
                mature = getattr(trk, "hits", cfg.min_hits) >= cfg.min_hits
                arm = mature and rng < cfg.max_range_m and 0.0 < tcpa < cfg.t_max_s and (
                    upper < cfg.d_safe_m or (tcpa < cfg.t_urgent_s and lower < cfg.d_safe_m))
                a.on_count = a.on_count + 1 if arm else 0
                a.encounter = geometry if (tcpa > 0.0 and lower < cfg.d_release_m) else "none"
                if a.on_count >= cfg.k_on:
                    a.active = True
                    a.encounter = geometry
                    a.off_count = 0
                    a.close_quarters = rng < cfg.close_quarters_m
                    a.forbid_side = 0 if a.close_quarters else forbidden_side(geometry, a.beta_rad)
                    a.ref_course_rad = own_course_rad
            else:
                pending = a.forbid_side != 0 and abs(a.beta_rad) < math.pi / 2 and a.tcpa_now_s > 0.0
                passed = tcpa < 0.0 and rdot > 0.0 and not pending
                clear = lower > cfg.d_release_m and not pending
                a.off_count = a.off_count + 1 if (passed or clear) else 0
                if a.off_count >= cfg.k_off:
                    a.active = False
                    a.on_count = 0
                    a.encounter = "none"
        for tid in list(self.state):
            if tid not in seen:
                a = self.state[tid]
                a.missing_scans += 1
                if a.missing_scans > cfg.keep_missing_scans or not a.active:
                    del self.state[tid]
            else:
                self.state[tid].missing_scans = 0
        return {tid: a for tid, a in self.state.items() if tid in seen}


def _fields(states: dict[int, TrackAssessment]) -> list:
    return [(tid, *(repr(getattr(a, f)) for f in TrackAssessment.__slots__)) for tid, a in states.items()]


@pytest.mark.parametrize(("case", "weather"), [
    ("scenarios/imazu/imazu_14.yaml", "moderate"),  # arming, release, close quarters
    ("scenarios/imazu/imazu_22.yaml", None),  # an overtaking
    ("benchmarks/open_sea/open_sea_030.yaml", None),  # 30 targets, tracks lost and revived
])
def test_every_awareness_update_of_a_run_equals_the_former_one(case: str, weather: str | None,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    new_update = Awareness.update
    armed: list[bool] = []

    def update(self: Awareness, *args, **kwargs) -> dict[int, TrackAssessment]:
        old = _FormerAwareness(self.config)
        old.state = copy.deepcopy(self.state)
        want = _FormerAwareness.update(old, *args[:7], **kwargs)  # without the scene (it computes its own)
        got = new_update(self, *args, **kwargs)
        assert _fields(got) == _fields(want)
        assert _fields(self.state) == _fields(old.state)
        armed.append(self.ca_active)
        return got

    monkeypatch.setattr(Awareness, "update", update)
    pytest_mass.run(case, weather=weather)
    assert len(armed) > 100 and any(armed) and not all(armed)


@pytest.mark.parametrize(("case", "weather"), [
    ("scenarios/imazu/imazu_14.yaml", "moderate"),
    ("scenarios/sensors/fog_crossing.yaml", None),  # restricted visibility: the Rule 19 encounters
    ("benchmarks/open_sea/open_sea_030.yaml", None),
])
def test_obstacle_rows_equal_the_rows_of_the_former_obstacles(case: str, weather: str | None,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """``cdca.obstacle_rows`` (the scan's CDCA input without objects, session 8) = ``VelocityObstacleCDCA._rows``
    of the ``Obstacle`` objects the scan built before, on every decision of real runs, bit for bit."""
    from pytest_mass_baseline import baseline
    from pytest_mass_baseline.cdca import Obstacle, VelocityObstacleCDCA
    from pytest_mass_baseline.visibility import rule19_encounter

    new_rows = baseline.obstacle_rows
    calls: list[bool] = []

    def rows(seen, X, sigma, restricted):  # noqa: ANN001, ANN202
        got = new_rows(seen, X, sigma, restricted)
        former = [Obstacle((x[0], x[1]), (x[2], x[3]), sig, rule19_encounter(a.encounter, restricted), a.active,
                           a.tcpa_s, a.range_m, a.forbid_side, a.ref_course_rad, a.tcpa_now_s, a.close_quarters,
                           a.min_range_m) for a, x, sig in zip(seen, X.tolist(), sigma.tolist(), strict=True)]
        want = VelocityObstacleCDCA._rows(former)
        assert got.dtype == want.dtype and got.shape == want.shape and got.tobytes() == want.tobytes()
        calls.append(restricted)
        return got

    monkeypatch.setattr(baseline, "obstacle_rows", rows)
    pytest_mass.run(case, weather=weather)
    assert len(calls) > 10
    assert any(calls) or "fog" not in case  # the fog case decides in restricted visibility
