"""Control: heading autopilot (rudder) and speed control (shaft speed), plain float math.

Heading: PID on the heading error with yaw-rate damping, designed by pole placement on the
first-order Nomoto model ``T r' + r = K delta`` (Fossen 2021, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2nd ed., 15.2: ``Kp = T wn^2 / K``, ``Kd = (2 zeta wn T - 1)/K``,
``Ki = wn Kp / 10``), with the Nomoto parameters scheduled with speed (``K ~ U/L``, ``T ~ L/U``),
a saturated second-order heading reference model (Fossen 2021, 12.1.1) whose turn rate is limited
by speed, ``u / R`` with ``R`` the S175's full-rudder turning radius (~750 m; 0.76 deg/s at 10 m/s),
and whose yaw acceleration is limited to what the rudder can give at the current speed and shaft
speed (the inverse-Nomoto feed-forward ``(T r_d' + r_d) / K`` stays within 80 % of the rudder limit;
a raw step would only saturate the rudder, and a reference that jumps to full turn rate leads the
ship by 10-15 deg), inverse-Nomoto feed-forward of the reference's yaw rate and acceleration,
rudder saturation and conditional-integration anti-windup.

Speed: shaft-speed feed-forward from a speed -> rpm map of the ship plus a PI on the speed-log
error with clamping anti-windup.

The baseline stack's steps without a radar scan run the compiled twins of both (``perstep.py``, checked
against these forms bit for bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pytest_mass.interfaces import wrap_angle


@dataclass(slots=True)
class HeadingAutopilotConfig:
    """Autopilot tuning for the S175 (see stack/README.md for the identification)."""

    nomoto_k_per_s: float = 0.11  # K at the reference speed (r / delta, 1/s), S175 5-deg step fit
    nomoto_t_s: float = 33.0  # T at the reference speed
    ref_speed_mps: float = 10.0
    wn_rps: float = 0.10  # closed-loop natural frequency
    zeta: float = 1.0
    max_rudder_rad: float = math.radians(10.0)
    # reference-model turn-rate limit, scheduled by speed: r_max = u / ref_turn_radius_m, i.e. the
    # reference turns on the S175's steady turning radius at full (10 deg) rudder (660-750 m at
    # 4-10 m/s entry speed, measured on pytest_mass.world.s175.S175; the speed falls ~20 % in the
    # turn and the limit follows it), clamped to [min_ref_rate_rps, max_ref_rate_rps]; at low
    # speed the floor exceeds what the rudder gives and the ship turns at full rudder
    ref_turn_radius_m: float = 750.0
    full_rudder_rad: float = math.radians(10.0)  # rudder angle the radius above is for
    max_ref_rate_rps: float = math.radians(1.0)
    min_ref_rate_rps: float = math.radians(0.45)  # below ~6 m/s: the rudder limit governs
    ref_time_constant_s: float = 12.0  # first-order reference (``ref_order=1``, the old model)
    # second-order reference model (Fossen 2021, 12.1.1): psi_d'' = wn^2 (psi_c - psi_d) - 2 zeta wn r_d,
    # written as r_c = sat(wn / (2 zeta) e), a_d = 2 zeta wn (r_c - r_d), with the rate saturated at the
    # speed-scheduled limit above and at the braking rate sqrt(2 a_brake |e|), and the acceleration
    # saturated so that the Nomoto feed-forward (T a_d + r_d) / K stays within ref_rudder_fraction of
    # the rudder limit: the reference is a trajectory the ship can fly with rudder to spare
    ref_order: int = 2
    ref_wn_rps: float = 0.10
    ref_zeta: float = 1.0
    ref_rudder_fraction: float = 0.8
    # rudder authority for the reference (not the PID): the S175's full-rudder turn rate grows as
    # ~u^1.5 (0.49 deg/s at 6 m/s, 1.05 at 10 m/s, speed held), faster than the Nomoto K ~ u, and
    # falls when the shaft turns slower than its steady speed (less propeller race over the rudder:
    # at 8 m/s, 0.6 x the steady rpm gives 0.68 x the yaw rate, idling 0.6 x)
    ref_speed_exponent: float = 0.5  # extra (u / ref_speed)^this on K below the reference speed
    rpm_per_mps: float = 9.55  # steady shaft speed per m/s (the speed controller's map)
    race_floor: float = 0.58  # rudder authority with the shaft idling, relative to the steady rpm
    integral_zone_rad: float = math.radians(8.0)  # integrate only near the reference
    feedforward: bool = True


class HeadingAutopilot:
    """Heading PID with reference model, yaw-rate damping, anti-windup (Fossen 2021, 15.2)."""

    def __init__(self, config: HeadingAutopilotConfig | None = None) -> None:
        self.config = config or HeadingAutopilotConfig()
        self.psi_ref = 0.0
        self.r_ref = 0.0
        self.a_ref = 0.0
        self.ff_rad = 0.0  # feed-forward rudder of the last step
        self.z = 0.0
        self.initialised = False
        self.rudder_rad = 0.0

    def reset(self, heading_rad: float) -> None:
        self.psi_ref = heading_rad
        self.r_ref = 0.0
        self.a_ref = 0.0
        self.z = 0.0
        self.initialised = True

    def turn_rate_limit(self, speed_mps: float) -> float:
        """Reference turn-rate limit (rad/s) at ``speed_mps``: ``u / R_ref``, clamped.

        ``R_ref`` grows as ``full_rudder / max_rudder`` when the rudder limit is below the angle
        the radius was measured for (a smaller rudder turns the ship on a wider circle).
        """
        c = self.config
        R = c.ref_turn_radius_m * max(1.0, c.full_rudder_rad / c.max_rudder_rad)
        r = max(speed_mps, 0.0) / R
        return c.min_ref_rate_rps if r < c.min_ref_rate_rps else (c.max_ref_rate_rps if r > c.max_ref_rate_rps else r)

    def rudder_authority(self, speed_mps: float, shaft_rpm: float | None) -> float:
        """Factor (0..1] on the Nomoto K for what the rudder can do now (speed, propeller race)."""
        c = self.config
        u = speed_mps if speed_mps > 2.0 else 2.0
        g = min(1.0, u / c.ref_speed_mps) ** c.ref_speed_exponent
        if shaft_rpm is not None:
            rho = shaft_rpm / (c.rpm_per_mps * u)
            rho = 0.0 if rho < 0.0 else (1.0 if rho > 1.0 else rho)
            g *= c.race_floor + (1.0 - c.race_floor) * rho * rho
        return g

    def accel_limits(self, r_ref: float, k: float, t: float) -> tuple[float, float]:
        """Reference yaw-acceleration bounds (rad/s^2) at reference rate ``r_ref`` for Nomoto ``k``, ``t``.

        ``T r' + r = K delta`` with ``|delta| <= f delta_max``: ``r'`` in ``[(-K f dmax - r) / T,
        (K f dmax - r) / T]``; at rest that is the yaw acceleration the rudder gives, and it falls
        to zero at the steady turn rate of ``f delta_max``.
        """
        c = self.config
        kd = k * c.ref_rudder_fraction * c.max_rudder_rad
        return (-kd - r_ref) / t, (kd - r_ref) / t

    def _reference_step(self, e: float, r_lim: float, k: float, t: float, dt_s: float) -> tuple[float, float]:
        """One step of the saturated second-order reference model; returns (r_ref, a_ref) to integrate.

        ``e`` is the wrapped commanded heading minus the reference heading.
        """
        c = self.config
        wn, zeta = c.ref_wn_rps, c.ref_zeta
        # braking: the rate from which the ship can stop turning within |e| at the acceleration the
        # rudder fraction gives at rest (K f dmax / T, i.e. symmetric and conservative)
        a_brake = k * c.ref_rudder_fraction * c.max_rudder_rad / t
        ae = abs(e)
        rc = wn / (2.0 * zeta) * ae
        rb = math.sqrt(2.0 * a_brake * ae)
        rc = min(rc, rb, r_lim)
        if e < 0.0:
            rc = -rc
        r = self.r_ref
        a = 2.0 * zeta * wn * (rc - r)
        lo, hi = self.accel_limits(r, k, t + dt_s)  # + dt: the feed-forward uses the updated rate
        a = hi if a > hi else (lo if a < lo else a)
        # no hard clip at r_lim: r_c is saturated there and r_d converges to it in 1 / (2 zeta wn) = 5 s;
        # clipping would turn every change of the (speed-scheduled, noisy) limit into an acceleration
        # spike / dt in the feed-forward
        return r + a * dt_s, a

    def update(self, psi_d_rad: float, psi_rad: float, r_rps: float, speed_mps: float, dt_s: float,
               shaft_rpm: float | None = None) -> float:
        """Rudder command (rad, starboard positive) to bring the heading to ``psi_d_rad``.

        ``shaft_rpm`` (feedback), if given, scales the reference's rudder authority (propeller race).
        It runs every step, so :meth:`turn_rate_limit`, :meth:`rudder_authority`, :meth:`accel_limits`
        and :meth:`_reference_step` are written out here with the same operations in the same order
        (``min``/``max`` as their conditional expressions; ``tests/test_perstep_forms.py`` checks the two
        forms bit for bit).
        """
        c = self.config
        if not self.initialised:
            self.reset(psi_rad)
        # speed-scheduled Nomoto parameters
        u = speed_mps if speed_mps > 2.0 else 2.0
        u_ref = c.ref_speed_mps
        k = c.nomoto_k_per_s * u / u_ref
        t = c.nomoto_t_s * u_ref / u
        dmax = c.max_rudder_rad
        # turn_rate_limit(speed_mps)
        q = c.full_rudder_rad / dmax
        R = c.ref_turn_radius_m * (q if q > 1.0 else 1.0)
        lim = (0.0 if speed_mps < 0.0 else speed_mps) / R
        lo_r, hi_r = c.min_ref_rate_rps, c.max_ref_rate_rps
        lim = lo_r if lim < lo_r else (hi_r if lim > hi_r else lim)
        e_ref = wrap_angle(psi_d_rad - self.psi_ref)
        if c.ref_order == 1:
            # first order, turn-rate limited
            rr = e_ref / c.ref_time_constant_s
            rr = lim if rr > lim else (-lim if rr < -lim else rr)
            a_ref = 0.0
            k_ff = k
        else:
            # rudder_authority(speed_mps, shaft_rpm)
            g = u / u_ref
            g = (g if g < 1.0 else 1.0) ** c.ref_speed_exponent
            if shaft_rpm is not None:
                rho = shaft_rpm / (c.rpm_per_mps * u)
                rho = 0.0 if rho < 0.0 else (1.0 if rho > 1.0 else rho)
                floor = c.race_floor
                g *= floor + (1.0 - floor) * rho * rho
            k_ref = k * g
            # _reference_step(e_ref, lim, k_ref, t, dt_s)
            wn, zeta = c.ref_wn_rps, c.ref_zeta
            kd = k_ref * c.ref_rudder_fraction * dmax
            a_brake = kd / t
            ae = abs(e_ref)
            rc = wn / (2.0 * zeta) * ae
            rb = math.sqrt(2.0 * a_brake * ae)
            if rb < rc:
                rc = rb
            if lim < rc:
                rc = lim
            if e_ref < 0.0:
                rc = -rc
            r = self.r_ref
            a_ref = 2.0 * zeta * wn * (rc - r)
            t1 = t + dt_s  # + dt: the feed-forward uses the updated rate
            lo, hi = (-kd - r) / t1, (kd - r) / t1
            a_ref = hi if a_ref > hi else (lo if a_ref < lo else a_ref)
            rr = r + a_ref * dt_s
            k_ff = k_ref  # the feed-forward inverts the same (effective) model
        self.r_ref = rr
        self.a_ref = a_ref
        psi_ref = wrap_angle(self.psi_ref + rr * dt_s, 0.0)
        self.psi_ref = psi_ref
        wn = c.wn_rps
        kp = t * wn * wn / k
        kd = (2.0 * c.zeta * wn * t - 1.0) / k
        if kd < 0.0:
            kd = 0.0
        ki = wn * kp / 10.0
        e = wrap_angle(psi_rad - psi_ref)
        ff = (t * a_ref + rr) / k_ff if c.feedforward else 0.0  # inverse Nomoto of the reference
        self.ff_rad = ff
        unsat = ff - (kp * e + kd * (r_rps - rr) + ki * self.z)
        delta = dmax if unsat > dmax else (-dmax if unsat < -dmax else unsat)
        # conditional integration: only near the reference and when it does not deepen saturation
        if abs(e) < c.integral_zone_rad and (delta == unsat or (unsat > dmax) == (e < 0.0)):
            self.z += e * dt_s
        self.rudder_rad = delta
        return delta


@dataclass(slots=True)
class SpeedControllerConfig:
    # steady shaft speed vs speed through water of the S175 in calm water (rpm at m/s), linearly
    # interpolated: the ship's speed trial (tabulated from pytest_mass.world.s175.steady_rpm_for_speed,
    # 9.55 rpm per m/s)
    map_speed_mps: tuple[float, ...] = (0.0, 2.0, 5.0, 7.0, 10.0, 13.0, 16.0)
    map_rpm: tuple[float, ...] = (0.0, 19.1, 47.8, 66.9, 95.5, 124.2, 152.8)
    kp_rpm_per_mps: float = 10.0
    ki_rpm_per_m: float = 0.3
    min_rpm: float = 5.0  # keep the shaft turning (the model needs n > 0)
    max_rpm: float = 160.0


class SpeedController:
    """Shaft-speed feed-forward + PI speed controller with clamping anti-windup."""

    def __init__(self, config: SpeedControllerConfig | None = None) -> None:
        self.config = config or SpeedControllerConfig()
        self.z = 0.0
        self._ff_key: tuple | None = None
        self._ff_rpm = 0.0

    def feedforward_rpm(self, speed_mps: float) -> float:
        xs, ys = self.config.map_speed_mps, self.config.map_rpm
        if speed_mps <= xs[0]:
            return ys[0]
        for i in range(1, len(xs)):
            if speed_mps <= xs[i]:
                f = (speed_mps - xs[i - 1]) / (xs[i] - xs[i - 1])
                return ys[i - 1] + f * (ys[i] - ys[i - 1])
        return ys[-1] + (speed_mps - xs[-1]) * (ys[-1] - ys[-2]) / (xs[-1] - xs[-2])

    def update(self, u_d_mps: float, u_mps: float, dt_s: float) -> float:
        c = self.config
        err = u_d_mps - u_mps
        # the feed-forward of the last desired speed is kept (it changes only with a new plan)
        ff_key = (u_d_mps, c.map_speed_mps, c.map_rpm)
        if ff_key != self._ff_key:
            self._ff_key, self._ff_rpm = ff_key, self.feedforward_rpm(u_d_mps)
        unsat = self._ff_rpm + c.kp_rpm_per_mps * err + c.ki_rpm_per_m * self.z
        cmd = c.max_rpm if unsat > c.max_rpm else (c.min_rpm if unsat < c.min_rpm else unsat)
        if cmd == unsat or (unsat > c.max_rpm) == (err < 0.0):
            self.z += err * dt_s
        return cmd
