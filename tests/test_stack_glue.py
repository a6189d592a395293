"""The scan glue's Python forms of session 7 (issue 19) against the forms they replaced, bit for bit.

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
