"""Restricted visibility: the stack's estimate from its lookout, and the Rule 19 conduct it selects.

Estimate (COLREG Rule 3(l) defines restricted visibility by its cause, not a figure; the harness's
lookout and judge use 2 NM, docs/SENSORS.md): a large ship at range r is sighted with high
probability while the meteorological visibility exceeds r (Koschmieder's law, docs/SENSORS.md). So

* a tracked ship (radar or AIS, position sigma below ``max_track_sigma_m``) that stays within
  ``check_range_m`` for ``miss_time_s`` without a matching sighting (bearing within
  ``bearing_gate_deg``, range within a factor ``range_ratio``) means visibility below about that
  range: restricted;
* a sighting matching a tracked ship beyond ``clear_range_m`` means visibility of at least that
  range: not restricted;
* a tracked ship sighted at range r within the last ``miss_time_s`` shows that visibility reaches r,
  so an unsighted track nearer than that is no evidence of fog (a false or split radar track, e.g.
  from sea clutter or the weak, wandering echo of a small craft, is never sighted).

With ``check_range_m`` = 0.7 x 2 NM (inside it a lookout with a 2 NM visibility sees a large ship
with its full per-look probability) and a look every few seconds, 30 s without a sighting is a miss
of several looks in a row. Without a lookout (``ScenarioContext.lookout`` False) nothing is known and
the estimate stays "not restricted".

Conduct (Rule 19): in restricted visibility there is no stand-on or give-way vessel (Rules 11-18
apply to vessels in sight only). A vessel the own ship would stand on for becomes
"restricted_visibility" for the collision avoidance, which then acts on it without waiting; every
active threat keeps the Rule 19(d) sides (no alteration to port for a vessel forward of the beam
except one being overtaken; none towards a vessel abeam or abaft), which
:func:`pytest_mass_baseline.awareness.forbidden_side` gives. The give-way, head-on and overtaking
classes keep their costs: they favour starboard alterations, which 19(d) asks for as well (relabelling
them too lost the port-side costs and failed imazu_07 and imazu_17 in fog: a late port turn, the goal
missed).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from pytest_mass.interfaces import Sighting

from .scan_kernels import track_polar
from .situation_kernels import sighted

NM_M = 1852.0


@dataclass(slots=True)
class VisibilityConfig:
    """Parameters of the restricted-visibility estimate (docs/SENSORS.md, "The baseline's use of them")."""

    check_range_m: float = 0.7 * 2.0 * NM_M
    clear_range_m: float = 2.0 * NM_M
    miss_time_s: float = 30.0
    bearing_gate_deg: float = 5.0
    range_ratio: float = 2.5
    max_track_sigma_m: float = 150.0


STAND_ON = ("crossing_stand_on", "overtaken")


def rule19_encounter(encounter: str, restricted: bool) -> str:
    """The encounter the collision avoidance acts on. In restricted visibility there is no stand-on
    vessel (Rule 19): a vessel the own ship would stand on for becomes ``restricted_visibility``, so the
    avoidance acts on it in ample time (Rule 8) within the Rule 19(d) sides; the give-way, head-on and
    overtaking classes keep their costs, which favour starboard alterations and so agree with 19(d)."""
    return "restricted_visibility" if restricted and encounter in STAND_ON else encounter


@dataclass
class VisibilityEstimator:
    """Restricted visibility from lookout sightings against the tracked ships (see the module docstring)."""

    config: VisibilityConfig = field(default_factory=VisibilityConfig)
    lookout: bool = True
    restricted: bool = False
    _sightings: list[Sighting] = field(default_factory=list)
    _inside_since: dict[int, float] = field(default_factory=dict)
    _last_seen: dict[int, float] = field(default_factory=dict)
    _seen_at: list[tuple[float, float]] = field(default_factory=list)  # (time, farthest range) of matched sightings per call

    def ingest(self, sightings: Iterable[Sighting]) -> None:
        self._sightings.extend(sightings)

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
        max_sigma = cfg.max_track_sigma_m
        keep = [k for k, s in enumerate(sig.tolist()) if not s > max_sigma]
        ids = [tracks[k].track_id for k in keep]
        rng_all = rng_m.tolist()
        rngs = [rng_all[k] for k in keep]
        hits = self._match(np.array(rngs, float), brg[keep]).tolist() if ids and self._sightings else [False] * len(ids)
        inside: set[int] = set()
        seen_now: list[tuple[int, float]] = []
        misses: list[tuple[int, float]] = []
        for tid, rng, hit in zip(ids, rngs, hits, strict=True):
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

    def _match(self, rng_m: np.ndarray, brg_rad: np.ndarray) -> np.ndarray:
        """Per track (range, bearing): whether a sighting since the last call matches it, bearing within the gate
        and range within the ratio (``situation_kernels.sighted``: the scalar test of each pair)."""
        cfg = self.config
        sb = np.array([s.bearing_rad for s in self._sightings], float)
        sr = np.array([s.range_m for s in self._sightings], float)
        return sighted(np.ascontiguousarray(rng_m, float), np.ascontiguousarray(brg_rad, float), sb, sr,
                       math.radians(cfg.bearing_gate_deg), 1.0 / cfg.range_ratio, cfg.range_ratio)

    def _sighted(self, rows: list[tuple[int, float, float]]) -> set[int]:
        """Indices of the ``rows`` (track id, range, bearing) that a sighting since the last call matches
        (:meth:`_match`)."""
        if not rows or not self._sightings:
            return set()
        hit = self._match(np.array([r[1] for r in rows], float), np.array([r[2] for r in rows], float))
        return set(np.flatnonzero(hit).tolist())
