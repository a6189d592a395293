"""Own-ship navigation filter.

A complementary filter in plain float arithmetic (it runs every
step, so no numpy): heading from gyro compass integrated with the rate gyro, position from GNSS
blended with the predicted position, velocity from GNSS SOG/COG. It is the steady-state form of a
per-axis constant-velocity Kalman filter (an alpha-beta filter; Bar-Shalom et al. 2001, 6.5). The baseline
stack runs its compiled twin (``perstep.py``, one call per step with guidance and control) on the steps
without a radar scan and this form on the others; this form is also the twin's oracle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pytest_mass.interfaces import OwnShipReading, wrap_angle


@dataclass(slots=True)
class OwnShipFilter:
    """Complementary (alpha-beta) own-ship filter, plain floats, O(1) per step.

    ``k_pos`` and ``k_vel`` are per-step blending gains at the nominal 0.1 s step (time constants
    of about dt/k); ``k_psi`` blends the gyro compass into the rate-gyro-integrated heading.
    """

    k_pos: float = 0.02
    k_vel: float = 0.05
    k_psi: float = 0.2
    k_rate: float = 0.05  # rate-gyro low-pass (time constant ~2 s at 0.1 s steps)
    east_m: float = 0.0
    north_m: float = 0.0
    v_east_mps: float = 0.0
    v_north_mps: float = 0.0
    heading_rad: float = 0.0
    yaw_rate_rps: float = 0.0
    speed_mps: float = 0.0
    t_s: float = -1.0
    initialised: bool = False

    def update(self, own: OwnShipReading) -> None:
        # every step: each input read once, the state in locals (the same operations in the same order)
        pos = own.position_m
        pe = float(pos[0])
        initialised = self.initialised
        if initialised and (not getattr(own, "gnss_valid", True) or not math.isfinite(pe)):
            self._dead_reckon(own)  # GNSS outage
            return
        pn = float(pos[1])
        sog = float(own.sog_mps)
        cog = float(own.cog_rad)
        ve_m = sog * math.sin(cog)
        vn_m = sog * math.cos(cog)
        t_s = float(own.t_s)
        if not initialised:
            self.east_m, self.north_m = pe, pn
            self.v_east_mps, self.v_north_mps = ve_m, vn_m
            self.heading_rad = wrap_angle(float(own.heading_rad), 0.0)
            self.yaw_rate_rps = float(own.yaw_rate_rps)
            self.speed_mps = float(own.speed_mps)
            self.t_s = t_s
            self.initialised = True
            return
        dt = t_s - self.t_s
        if dt <= 0.0:
            dt = 0.0
        self.t_s = t_s
        kv = self.k_vel
        ve = self.v_east_mps
        vn = self.v_north_mps
        ve += kv * (ve_m - ve)
        vn += kv * (vn_m - vn)
        self.v_east_mps = ve
        self.v_north_mps = vn
        e_pred = self.east_m + ve * dt
        n_pred = self.north_m + vn * dt
        kp = self.k_pos
        self.east_m = e_pred + kp * (pe - e_pred)
        self.north_m = n_pred + kp * (pn - n_pred)
        r = float(own.yaw_rate_rps)
        self.yaw_rate_rps += self.k_rate * (r - self.yaw_rate_rps)
        psi_pred = self.heading_rad + r * dt
        self.heading_rad = wrap_angle(psi_pred + self.k_psi * wrap_angle(float(own.heading_rad) - psi_pred), 0.0)
        self.speed_mps += 0.2 * (float(own.speed_mps) - self.speed_mps)

    def _dead_reckon(self, own: OwnShipReading) -> None:
        """No GNSS fix: heading from gyro and rate gyro as usual; the velocity keeps its magnitude and its
        angle to the heading (the last crab angle) and turns with the heading; position integrated."""
        dt = max(float(own.t_s) - self.t_s, 0.0)
        self.t_s = float(own.t_s)
        spd = math.hypot(self.v_east_mps, self.v_north_mps)
        crab = wrap_angle(math.atan2(self.v_east_mps, self.v_north_mps) - self.heading_rad) if spd > 0.1 else 0.0
        r = float(own.yaw_rate_rps)
        self.yaw_rate_rps += self.k_rate * (r - self.yaw_rate_rps)
        psi_pred = self.heading_rad + r * dt
        self.heading_rad = wrap_angle(psi_pred + self.k_psi * wrap_angle(float(own.heading_rad) - psi_pred), 0.0)
        self.speed_mps += 0.2 * (float(own.speed_mps) - self.speed_mps)
        self.v_east_mps = spd * math.sin(self.heading_rad + crab)
        self.v_north_mps = spd * math.cos(self.heading_rad + crab)
        self.east_m += self.v_east_mps * dt
        self.north_m += self.v_north_mps * dt
