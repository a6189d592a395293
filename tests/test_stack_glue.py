"""The scan glue's Python forms of session 7 (issue 19) against the forms they replaced, bit for bit.

``_FormerAwareness.update`` is ``Awareness.update`` as of commit 9984ea4 (the new one reads the configuration
once per call, updates the closest range by a comparison, and builds its result in the pass that ages the
unseen tracks): on every call of real runs both must return and keep assessments equal field by field.

``_FormerVisibility.update`` is ``VisibilityEstimator.update`` as of commit 9984ea4 (its loop ran over every
precise track; the new one only over the tracks sighted or inside the check range, the only ones that change
anything). On every call of real runs (fog, where the estimate flips, and 30 targets) both get the same state
and inputs and must leave the same estimate and the same state.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence

import numpy as np
import pytest
from pytest_mass_baseline.awareness import GEOMETRIES, Awareness, TrackAssessment, forbidden_side
from pytest_mass_baseline.scan_kernels import track_polar
from pytest_mass_baseline.visibility import VisibilityEstimator

import pytest_mass


class _FormerVisibility(VisibilityEstimator):
    """The estimate before session 7 (the oracle)."""

    def update(self, t_s: float, tracks: Sequence, own_m: tuple[float, float],
               polar: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> bool:
        """Match the sightings since the last call to ``tracks`` (``.track_id``, ``.x``, ``.P``); the estimate.
        ``polar``: the tracks' position sigma, range and bearing (``scan_kernels.track_polar``), if known."""
        if not self.lookout:
            self._sightings.clear()
            return self.restricted
        cfg = self.config
        if polar is None:
            polar = track_polar(np.array([trk.x for trk in tracks], float).reshape(-1, 4),
                                np.array([trk.P for trk in tracks], float).reshape(-1, 4, 4), own_m[0], own_m[1])
        # (track id, range, bearing) of the tracks precise enough: sqrt(max(P00, P11)) <= max_track_sigma_m
        sig, rng_m, brg = polar
        keep = np.flatnonzero(~(sig > cfg.max_track_sigma_m))
        ids = [tracks[k].track_id for k in keep.tolist()]
        rngs = rng_m[keep]
        hits = self._match(rngs, brg[keep]).tolist() if ids and self._sightings else [False] * len(ids)
        inside: set[int] = set()
        seen_now: list[tuple[int, float]] = []
        misses: list[tuple[int, float]] = []
        for tid, rng, hit in zip(ids, rngs.tolist(), hits, strict=True):
            if hit:
                self._last_seen[tid] = t_s
                seen_now.append((tid, rng))
                if rng > cfg.clear_range_m:
                    self.restricted = False
            if rng < cfg.check_range_m:
                inside.add(tid)
                since = self._inside_since.setdefault(tid, t_s)
                if t_s - max(since, self._last_seen.get(tid, -math.inf)) >= cfg.miss_time_s:
                    misses.append((tid, rng))
        self._seen_at = [(t, r) for t, r in self._seen_at if t_s - t < cfg.miss_time_s]
        if seen_now:  # the farthest matched sighting of this call (the maximum over all of them is the same)
            self._seen_at.append((t_s, max(r for _, r in seen_now)))
        seen_range = max((r for _, r in self._seen_at), default=0.0)  # visibility reaches at least this
        if any(rng > seen_range for _, rng in misses):
            self.restricted = True
        self._inside_since = {k: v for k, v in self._inside_since.items() if k in inside}
        self._sightings.clear()
        return self.restricted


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
        want = _FormerAwareness.update(old, *args, **kwargs)
        got = new_update(self, *args, **kwargs)
        assert _fields(got) == _fields(want)
        assert _fields(self.state) == _fields(old.state)
        armed.append(self.ca_active)
        return got

    monkeypatch.setattr(Awareness, "update", update)
    pytest_mass.run(case, weather=weather)
    assert len(armed) > 100 and any(armed) and not all(armed)


def _state(v: VisibilityEstimator) -> tuple:
    return v.restricted, dict(v._inside_since), dict(v._last_seen), list(v._seen_at), list(v._sightings)


@pytest.mark.parametrize(("case", "weather", "fog"), [
    ("scenarios/sensors/fog_crossing.yaml", None, True),  # the estimate turns restricted
    ("scenarios/imazu/imazu_14.yaml", "moderate", True),
    ("benchmarks/open_sea/open_sea_030.yaml", None, False),  # 30 targets, most outside the check range
])
def test_every_visibility_update_of_a_run_equals_the_former_one(case: str, weather: str | None, fog: bool,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    new_update = VisibilityEstimator.update
    results: list[bool] = []

    def update(self: VisibilityEstimator, t_s: float, tracks: Sequence, own_m: tuple[float, float],
               polar: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> bool:
        old = _FormerVisibility(self.config, self.lookout, self.restricted, list(self._sightings),
                                dict(self._inside_since), dict(self._last_seen), list(self._seen_at))
        want = _FormerVisibility.update(old, t_s, tracks, own_m, copy.deepcopy(polar))
        got = new_update(self, t_s, tracks, own_m, polar)
        assert got is want
        assert _state(self) == _state(old)
        results.append(got)
        return got

    monkeypatch.setattr(VisibilityEstimator, "update", update)
    pytest_mass.run(case, weather=weather)
    assert len(results) > 100
    assert any(results) is fog and (not fog or not all(results))  # in fog the estimate flips


def test_visibility_without_polar_and_without_tracks() -> None:
    """The estimate computes the polar picture itself when not given it, and copes with no tracks."""
    est, old = VisibilityEstimator(), _FormerVisibility()

    class T:
        def __init__(self, tid: int, x: tuple, s: float) -> None:
            self.track_id, self.x, self.P = tid, np.array(x, float), np.eye(4) * s

    tracks = [T(1, (0.0, 1500.0, 0.0, -5.0), 100.0), T(2, (9000.0, 0.0, 0.0, 0.0), 30.0), T(3, (100.0, 800.0, 0, 0), 1e6)]
    for t in np.arange(0.0, 120.0, 3.0):
        assert est.update(float(t), tracks, (0.0, 0.0)) is old.update(float(t), tracks, (0.0, 0.0))
        assert _state(est) == _state(old)
    assert est.update(200.0, [], (0.0, 0.0), track_polar(np.zeros((0, 4)), np.zeros((0, 4, 4)), 0.0, 0.0)) \
        is old.update(200.0, [], (0.0, 0.0))
