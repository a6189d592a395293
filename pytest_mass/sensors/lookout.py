"""Visual lookout on own ship (COLREG Rule 5): periodic sightings with bearing and a coarse range.

Model (parameters, values and sources in docs/SENSORS.md): a look every ``look_period_s``; a target
within its visual detection range (:func:`pytest_mass.sensors.visibility.visual_detection_range_m`:
contrast-limited range from the meteorological visibility, geometric horizon, eye resolution) is
sighted with a probability that is ``pd_max`` well inside the range and falls linearly to 0 over the
last ``pd_ramp_frac`` of it. A sighting gives the true (compass) bearing with Gaussian error and a
range estimate with a log-normal relative error, rounded to ``range_quantum_m``. Each sighting says
whether visibility is restricted (V below ``restricted_visibility_m``, 2 NM; COLREG Rule 3(l) gives
no figure) so the stack can apply Rule 19.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from numba.np.random.distributions import random_standard_normal
from numba.np.random.generator_core import next_double

from pytest_mass.interfaces import wrap_angle
from pytest_mass.sensors import bitgen as _bitgen_module
from pytest_mass.sensors.bitgen import bitgen, pointers
from pytest_mass.sensors.visibility import (
    CONTRAST_THRESHOLD,
    EYE_ACUITY_RAD,
    NM_M,
    visual_detection_range_m,
)
from pytest_mass.world.numba_cache import drop_stale_kernel_cache
from pytest_mass.world.weather import Weather, visibility_from_lwc_m

# _look_out compiles interfaces.wrap_angle, _look_prep bitgen's functions into itself (see numba_cache)
drop_stale_kernel_cache(__file__, wrap_angle.__code__.co_filename, _bitgen_module.__file__)
_wrap = njit(wrap_angle)  # the project's one angle-wrap helper, compiled: on an array, the array form


@dataclass(frozen=True)
class LookoutParams:
    """Lookout parameters (values and sources in docs/SENSORS.md)."""

    observer_height_m: float = 25.0  # eye height on the bridge wing
    look_period_s: float = 5.0
    pd_max: float = 0.9
    pd_ramp_frac: float = 0.3
    bearing_sigma_deg: float = 1.0
    range_rel_sigma: float = 0.25
    range_quantum_m: float = 50.0
    contrast_threshold: float = CONTRAST_THRESHOLD
    acuity_rad: float = EYE_ACUITY_RAD
    restricted_visibility_m: float = 2.0 * NM_M

    def __post_init__(self) -> None:
        if self.look_period_s <= 0:
            raise ValueError("look_period_s must be > 0")
        if not 0.0 <= self.pd_max <= 1.0:
            raise ValueError("pd_max must be in [0, 1]")
        if not 0.0 < self.pd_ramp_frac <= 1.0:
            raise ValueError("pd_ramp_frac must be in (0, 1]")


@dataclass(frozen=True)
class Sighting:
    """One visual sighting. ``bearing_rad`` is the true (compass) bearing from own ship in [0, 2 pi);
    ``range_m`` the lookout's coarse estimate; ``target_index`` is ground-truth bookkeeping only."""

    t_s: float
    target_index: int
    bearing_rad: float
    range_m: float
    restricted_visibility: bool


def detection_probability(range_m: np.ndarray, max_range_m: np.ndarray, pd_max: float,
                          ramp_frac: float) -> np.ndarray:
    """Per-look probability: ``pd_max`` up to (1 - ramp_frac) of the range, linear to 0 at it."""
    r = np.asarray(range_m, dtype=float)
    rmax = np.asarray(max_range_m, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.clip((rmax - r) / (ramp_frac * rmax), 0.0, 1.0)
    return np.where(rmax > 0, pd_max * frac, 0.0)


class Lookout:
    """Stateful visual lookout for K targets; create one per run with its own Generator.

    ``target_heights_m`` (K,) height of each target's highest visible part above the sea;
    ``inherent_contrasts`` (K,) against the horizon sky (default 1: dark against bright sky).
    """

    def __init__(self, visibility_m: float, target_heights_m: Sequence[float] | np.ndarray,
                 rng: np.random.Generator, params: LookoutParams | None = None,
                 inherent_contrasts: Sequence[float] | np.ndarray | None = None) -> None:
        if not visibility_m > 0:
            raise ValueError(f"visibility_m must be > 0, got {visibility_m}")
        self.params = params or LookoutParams()
        self.visibility_m = float(visibility_m)
        self._rng = rng
        self._rng_ptrs = pointers(rng)  # the kernel draws from the generator's stream (bitgen.py)
        heights = np.asarray(target_heights_m, dtype=float).reshape(-1)
        contrasts = np.ones_like(heights) if inherent_contrasts is None else \
            np.asarray(inherent_contrasts, dtype=float).reshape(-1)
        p = self.params
        self.detection_range_m = visual_detection_range_m(self.visibility_m, p.observer_height_m, heights,
                                                          contrasts, p.contrast_threshold, p.acuity_rad)
        self.restricted_visibility = self.visibility_m < p.restricted_visibility_m
        self._next_look_s = -math.inf

    @classmethod
    def from_weather(cls, weather: Weather, target_heights_m: Sequence[float] | np.ndarray,
                     rng: np.random.Generator, params: LookoutParams | None = None,
                     inherent_contrasts: Sequence[float] | np.ndarray | None = None) -> Lookout:
        """A lookout in the profile's visibility (``Weather.visibility_m``, Kunkel 1984 + Koschmieder)."""
        return cls(weather.visibility_m, target_heights_m, rng, params, inherent_contrasts)

    @classmethod
    def from_lwc(cls, lwc_g_m3: float, target_heights_m: Sequence[float] | np.ndarray,
                 rng: np.random.Generator, params: LookoutParams | None = None,
                 inherent_contrasts: Sequence[float] | np.ndarray | None = None,
                 clear_visibility_m: float = 50_000.0) -> Lookout:
        """A lookout in fog of this liquid water content (g/m^3), visibility by Kunkel (1984)."""
        return cls(visibility_from_lwc_m(lwc_g_m3, clear_visibility_m), target_heights_m, rng, params,
                   inherent_contrasts)

    @property
    def next_look_s(self) -> float:
        """Time of the next look; :meth:`step` returns nothing before it."""
        return self._next_look_s

    def step(self, t_s: float, target_positions_m: np.ndarray, own_position_m: np.ndarray) -> list[Sighting]:
        """Sightings of this step (empty between looks). ``target_positions_m`` (K, 2) [east, north]."""
        got = self.look(t_s, target_positions_m, own_position_m)
        if got is None:
            return []
        t, r = float(t_s), bool(self.restricted_visibility)
        return [Sighting(t_s=t, target_index=i, bearing_rad=b, range_m=e, restricted_visibility=r)
                for i, b, e in zip(*got, strict=True)]

    def look(self, t_s: float, target_positions_m: np.ndarray, own_position_m: np.ndarray
             ) -> tuple[list[int], list[float], list[float]] | None:
        """This step's sightings as lists (target indices, bearings, ranges), None between looks: what
        :meth:`step` returns, without the objects. The draws: one uniform per target (seen or not), then
        the bearing errors and the range errors, one normal per target each (``Generator.normal(0, s)`` is
        ``0 + s z``, so they come from one stream of normals), drawn in :func:`_look_prep`; the arithmetic there and in
        :func:`_look_out` (with the one angle-wrap helper compiled) around NumPy's arctan2 and exp."""
        t = float(t_s)
        if t < self._next_look_s:
            return None
        p = self.params
        nxt = self._next_look_s + p.look_period_s
        self._next_look_s = nxt if nxt > t else t + p.look_period_s
        tp = np.ascontiguousarray(target_positions_m, dtype=float).reshape(-1, 2)  # a kernel argument
        prep = _look_prep(tp, np.asarray(own_position_m, float).reshape(2), self.detection_range_m, p.pd_max,
                               p.pd_ramp_frac, self._rng_ptrs, math.radians(p.bearing_sigma_deg), p.range_rel_sigma)
        idx, out = _look_out(np.arctan2(prep[4], prep[5]), prep, np.exp(prep[3]), p.range_quantum_m)
        return idx.tolist(), out[0].tolist(), out[1].tolist()


@njit(cache=True, error_model="numpy")
def _look_prep(tp, own, max_range_m, pd_max, ramp_frac, rng_ptrs, sigma_b, sigma_r):
    """Rows (6, k): the targets' range, whether they are seen (1.0 or 0.0: u < Pd, :func:`detection_probability`
    element by element, the clip and the where with NaN as NumPy has them), the bearing and range errors
    0 + sigma z (the first k normals, then the next k), and the targets east and north of the own ship (one array
    out: each kernel output costs its own boxing). The draws, from the
    generator of ``rng_ptrs`` (:func:`bitgen.pointers`): k uniforms u, then 2 k normals z (NumPy's ``random(k)``
    and ``standard_normal(2 k)``, the same bits)."""
    k = tp.shape[0]
    bg = bitgen(rng_ptrs)
    u = np.empty(k)
    for j in range(k):
        u[j] = next_double(bg)
    z = np.empty(2 * k)
    for j in range(2 * k):
        z[j] = random_standard_normal(bg)
    prep = np.empty((6, k))
    r = prep[0]
    nb = prep[2]
    nr = prep[3]
    for j in range(k):
        prep[4, j] = tp[j, 0] - own[0]
        prep[5, j] = tp[j, 1] - own[1]
        r[j] = math.hypot(prep[4, j], prep[5, j])
        rmax = max_range_m[j]
        frac = (rmax - r[j]) / (ramp_frac * rmax)
        frac = frac if (frac != frac or frac > 0.0) else 0.0  # np.clip(x, 0, 1): NaN stays NaN
        frac = frac if (frac != frac or frac < 1.0) else 1.0
        pd = pd_max * frac if rmax > 0 else 0.0
        prep[1, j] = 1.0 if u[j] < pd else 0.0
        nb[j] = 0.0 + sigma_b * z[j]
        nr[j] = 0.0 + sigma_r * z[k + j]
    return prep


@njit(cache=True, error_model="numpy")
def _look_out(atan, prep, factor, quantum_m):
    """The seen targets' indices and rows (2, s): the bearing ``wrap_angle(atan + error, 0)`` (the array form, as
    the former NumPy call) and the range estimate max(rint(R f / q), 1) q (round half to even, as ``np.rint``) from the range and ``factor`` (NumPy's exp of the range
    error); ``prep`` is :func:`_look_prep`'s rows, ``atan`` NumPy's arctan2 of the relative positions."""
    k = atan.size
    b = np.empty(k)
    for j in range(k):
        b[j] = atan[j] + prep[2, j]
    b = _wrap(b, 0.0)
    n = 0
    for j in range(k):
        if prep[1, j] != 0.0:
            n += 1
    idx = np.empty(n, np.int64)
    out = np.empty((2, n))
    m = 0
    for j in range(k):
        if prep[1, j] != 0.0:
            idx[m] = j
            out[0, m] = b[j]
            e = np.rint(prep[0, j] * factor[j] / quantum_m)
            out[1, m] = (e if (e > 1.0 or e != e) else 1.0) * quantum_m
            m += 1
    return idx, out
