"""Scripted target ships: straight runs or waypoint tracks at constant speed, in closed form.

A target is not simulated: its position, course and speed at any time come from the scripted
track (:meth:`ScriptedTarget.trajectory`, vectorised over time). It carries its hull's length and
beam (the scenario's ``targets[i].length_m`` / ``beam_m``; default the S175's,
:mod:`pytest_mass.world.s175_kernels`) for radar returns, occlusion, the judge and the recording.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from pytest_mass.errors import SimulationError
from pytest_mass.interfaces import wrap_angle
from pytest_mass.world.s175_kernels import B_M, L_M


class ScriptedTarget:
    """A target ship on a scripted track at constant speed (hull ``length_m`` x ``beam_m``, default the S175's).

    Without ``waypoints_m`` it runs straight from ``position_m`` on ``heading_rad``. With
    waypoints ([east, north] rows) it heads from ``position_m`` to each waypoint in turn, turning
    instantly at each, and continues straight on the last leg's course after the last one (the
    initial ``heading_rad`` is then only used if every waypoint coincides with the start).
    Times before 0 extrapolate back along the first leg.
    """

    def __init__(
        self,
        target_id: str,
        position_m: Sequence[float] | np.ndarray,
        heading_rad: float,
        speed_mps: float,
        waypoints_m: Any = None,
        length_m: float = L_M,
        beam_m: float = B_M,
    ) -> None:
        self.target_id = str(target_id)
        self.position_m = np.asarray(position_m, dtype=np.float64).reshape(2)
        self.heading_rad = wrap_angle(float(heading_rad), 0.0)
        self.speed_mps = float(speed_mps)
        self.length_m = float(length_m)
        self.beam_m = float(beam_m)
        if not (np.all(np.isfinite(self.position_m)) and math.isfinite(self.speed_mps) and self.speed_mps >= 0):
            raise SimulationError(f"target '{target_id}': position must be finite and speed finite, >= 0")
        if not (math.isfinite(self.length_m) and math.isfinite(self.beam_m) and 0 < self.beam_m <= self.length_m):
            raise SimulationError(f"target '{target_id}': hull must be finite with 0 < beam_m <= length_m, "
                                  f"got {self.length_m:g} x {self.beam_m:g} m")
        pts = [self.position_m]
        if waypoints_m is not None:
            wp = np.asarray(waypoints_m, dtype=np.float64).reshape(-1, 2)
            if not np.all(np.isfinite(wp)):
                raise SimulationError(f"target '{target_id}': non-finite waypoint")
            for w in wp:
                if np.hypot(*(w - pts[-1])) > 1e-9:
                    pts.append(w)
        self._pts = np.array(pts)
        if len(pts) > 1:
            seg = np.diff(self._pts, axis=0)
            self._seg_len = np.hypot(seg[:, 0], seg[:, 1])
            self._seg_dir = seg / self._seg_len[:, None]
        else:
            self._seg_len = np.array([math.inf])
            self._seg_dir = np.array([[math.sin(self.heading_rad), math.cos(self.heading_rad)]])
        self._seg_start_s = np.concatenate([[0.0], np.cumsum(self._seg_len)[:-1]])
        self._seg_course = wrap_angle(np.arctan2(self._seg_dir[:, 0], self._seg_dir[:, 1]), 0.0)

    @property
    def waypoints_m(self) -> np.ndarray:
        return self._pts[1:].copy()

    def trajectory(self, t_s: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised: position (N, 2) [east, north], heading_rad (N,), speed_mps (N,) at times t."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        s = self.speed_mps * t
        if len(self._seg_start_s) == 1:  # one leg (no waypoints): the same arithmetic without the gathers
            along = s - self._seg_start_s[0]
            pos = self._pts[0] + along[:, None] * self._seg_dir[0]
            return pos, np.full(t.shape, self._seg_course[0]), np.full(t.shape, self.speed_mps)
        idx = np.searchsorted(self._seg_start_s, s, side="right") - 1
        idx = np.clip(idx, 0, len(self._seg_start_s) - 1)
        along = s - self._seg_start_s[idx]
        pos = self._pts[idx] + along[:, None] * self._seg_dir[idx]
        return pos, self._seg_course[idx].copy(), np.full(t.shape, self.speed_mps)
