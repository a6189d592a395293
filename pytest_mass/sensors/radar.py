"""The scanning marine radar on the own ship: target RCS, occlusion, and one scan of detections.

Per scan (equations and sources in docs/RADAR.md):

* Geometry: candidates within [min_range, max_range], rays to each candidate rejected when they
  cross another vessel's hull (oriented rectangle) or land (``line_of_sight`` callable).
* Target RCS from Skolnik's empirical ship formula with an aspect factor (:func:`target_rcs_m2`).
* SNR from the radar equation with the two-way weather loss (:mod:`pytest_mass.sensors.radar_equation`),
  taken against noise plus the mean sea clutter in its cell (cell-averaging CFAR); detection by
  Swerling I or Albersheim with N = PRF * dwell pulses at the profile's effective Pfa.
* Measurement noise from the SNR (range, bearing, Doppler sigmas); false detections drawn per scan
  from the clutter table (K-distributed sea clutter, rain; :mod:`pytest_mass.sensors.clutter`).
* Unless ``thermal_only`` (the reference study's radar): the scan's own Swerling I SNR (exponential
  about the mean) integrated over the n = PRF theta / scan-rate pulses of the beam dwell, and the
  non-thermal errors of a type-approved radar (:class:`ErrorState`): per-run range and bearing
  biases, the echo centroid of the extended hull (glint), range-cell quantisation, the gyro's
  stabilisation error, the roll error of an antenna turning in the tilted deck plane
  (:func:`deck_bearing_rad`, IMO A.823(19) App. 2), and the Doppler range rate aliased at +- lambda PRF / 4.
* Velocity of each echo from a least-squares line over its positions in the last
  ``tracking_window_s`` (NaN until the window is filled): a magnetron marine radar has no usable
  Doppler, so the velocity a stack gets comes from tracking.

The per-scan arithmetic runs in numba kernels (:mod:`pytest_mass.sensors.radar_kernels`), between NumPy calls
for every transcendental function, bit-identical to the vectorised NumPy formulation; the realistic model's
random draws are made in its kernels from the generators' own streams, in the NumPy formulation's order
(:mod:`pytest_mass.sensors.bitgen`: numba's ports of NumPy's distributions, the same bits).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.special import gammainccinv

from pytest_mass.interfaces import RadarDetections, wrap_angle
from pytest_mass.sensors.bitgen import pointers
from pytest_mass.sensors.clutter import clutter_table
from pytest_mass.sensors.radar_equation import (
    bearing_sigma_rad,
    gamma_db_per_km,
    integrated_snr,
    pd_albersheim,
    pd_swerling1,
    radar_constant,
    range_sigma_m,
    velocity_sigma_mps,
)
from pytest_mass.sensors.radar_kernels import (
    clutter_plots,
    gather,
    mean_snr,
    occluded,
    visible_targets,
    window_fit,
    with_clutter,
)
from pytest_mass.sensors.radar_profile import RadarProfile
from pytest_mass.sensors.radar_scan_kernels import (
    candidates,
    detect_measure,
    error_step,
    finish_drawn,
    measure_end,
    measure_front,
    scan_snr,
    scan_start,
    snr_inputs,
)
from pytest_mass.world.s175_kernels import B_M, L_M, NABLA_M3
from pytest_mass.world.weather import Weather

LineOfSight = Callable[[np.ndarray, np.ndarray], np.ndarray]
RHO_SEA_T_M3 = 1.025
HULL_VOLUME_COEFF = NABLA_M3 / (L_M * B_M * B_M)
"""nabla / (L B^2) of the S175 model (container.m): 0.188."""
DKT_COEFF = RHO_SEA_T_M3 * HULL_VOLUME_COEFF
SCALAR_DRAWS_MAX = 16
"""Up to this many echoes, the scan's non-central chi-square draws are taken one by one (identical values
and generator state; NumPy's array form has a fixed cost of about 15 us for its argument checks)."""
_EMPTY = np.zeros(0)
_EMPTY.flags.writeable = False


# ------------------------------------------------------------------------------- target RCS


def target_rcs_m2(length_m, beam_m, aspect_rad, frequency_hz):
    """Ship RCS (m^2): Skolnik's empirical median sigma = 52 f_MHz^0.5 D_kt^1.5, times an aspect factor.

    Skolnik, "An empirical formula for the radar cross section of ships at grazing incidence",
    IEEE Trans. AES-10(2), 1974, p. 292 (f in MHz, D full-load displacement in kilotons). D scales the
    ship model's own hull form with length and beam: D = rho (nabla_S175 / (L_S175 B_S175^2)) L B^2,
    nabla_S175 = 21,222 m^3 (MSS container.m, L 175 m, B 25.4 m), rho = 1.025 t/m^3, so the S175 gets
    its own 21.75 kt (an earlier estimate, C_B 0.65 and T = B / 2.9, gave 25.9 kt, +1.1 dB).
    Aspect (0 = bow-on to the radar): the median is scaled by the silhouette length normalised to its
    mean over aspect, g = pi (L |sin a| + B |cos a|) / (2 (L + B)) (our assumption; broadside ~ +1.4 dB
    for L/B = 7, bow-on ~ -7 dB).
    """
    length = np.asarray(length_m, float)
    beam = np.asarray(beam_m, float)
    a = np.asarray(aspect_rad, float)
    d_kt = RHO_SEA_T_M3 * HULL_VOLUME_COEFF * length * beam * beam / 1000.0
    median = 52.0 * np.sqrt(np.asarray(frequency_hz, float) / 1e6) * d_kt**1.5
    g = math.pi * (length * np.abs(np.sin(a)) + beam * np.abs(np.cos(a))) / (2.0 * (length + beam))
    return median * g


# ---------------------------------------------------------------------------------- geometry


def _compass(east, north):
    return np.arctan2(east, north)


def hull_occlusion(p0: np.ndarray, p1: np.ndarray, centers: np.ndarray, headings: np.ndarray,
                   lengths: np.ndarray, beams: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """True where the segment p0 -> p1[j] crosses any hull i != targets[j] (oriented rectangles).

    Slab test in each hull's frame (x along the bow, y to starboard), :func:`radar_kernels.occluded`.
    """
    h = np.asarray(headings, float)
    return occluded(np.asarray(p0, float).reshape(2), np.asarray(p1, float).reshape(-1, 2),
                    np.asarray(centers, float).reshape(-1, 2), np.sin(h), np.cos(h), np.asarray(lengths, float),
                    np.asarray(beams, float), np.asarray(targets, np.int64))


def deck_bearing_rad(relative_bearing_rad, roll_rad, cos_roll=None):
    """Bearing (from the bow) that an antenna turning in the deck plane reads for a target on the horizon at
    true relative bearing b when the ship is heeled by ``roll_rad`` phi about its fore-and-aft axis:
    b' = atan2(sin b cos phi, cos b) (the horizontal direction projected into the tilted plane). The error is
    about -(phi^2 / 4) sin 2b: zero on the cardinal relative bearings, largest on the quadrantal ones, even in
    phi, so it varies at twice the roll frequency (IMO A.823(19) App. 2: for a 10 deg roll the mean error is
    0.22 deg with a 0.22 deg peak sine superimposed). Pitch is not in the 4-DOF plant and not applied.
    ``cos_roll``: NumPy's cosine of ``roll_rad`` when the caller has it already."""
    b = np.asarray(relative_bearing_rad, float)
    return np.arctan2(np.sin(b) * (np.cos(roll_rad) if cos_roll is None else cos_roll), np.cos(b))


# ------------------------------------------------------------------------------------- radar


@dataclass
class RadarScan:
    """One scan: what the stack sees, plus truth labels (-1 = clutter) and true-pose world positions."""

    detections: RadarDetections
    truth_index: np.ndarray
    position_m: np.ndarray


class ErrorState:
    """The non-thermal errors of one radar for one run (docs/RADAR.md, error budget).

    Drawn from the radar's generator: the per-run range and bearing (antenna alignment) biases and the
    gyro's settle-point bias once; the gyro's slow wander (Gauss-Markov, ``gyro_wander_time_s``) and each
    target's echo-centroid offset (Gauss-Markov along and across the hull, ``glint_correlation_s``) per scan.
    Gyro terms scale with sec(latitude) (IMO A.424(XI)).
    """

    def __init__(self, profile: RadarProfile, rng: np.random.Generator, latitude_deg: float) -> None:
        p = profile
        self.p = p
        self.rng = rng
        sec = 1.0 / max(math.cos(math.radians(latitude_deg)), 0.1)
        self.gyro_bias_rad = math.radians(p.gyro_bias_sigma_deg) * sec
        self.gyro_wander_rad = math.radians(p.gyro_wander_sigma_deg) * sec
        b = rng.standard_normal(3)
        self.range_bias_m = p.range_bias_sigma_m * b[0]
        self.bearing_bias_rad = math.radians(p.bearing_bias_sigma_deg) * b[1] + self.gyro_bias_rad * b[2]
        self.gyro = np.array([self.gyro_wander_rad * rng.standard_normal()])  # (1,): the scan's kernel steps it
        self.rng_ptrs = pointers(rng)  # the kernels' draws from the radar's stream (bitgen.py)
        self.glint = np.zeros((0, 2))
        self.last_t_s: float | None = None
        self.cell_rms_m = p.range_resolution_m / math.sqrt(12.0) if p.range_quantised else 0.0
        self.bias_var_b = math.radians(p.bearing_bias_sigma_deg) ** 2 + self.gyro_bias_rad**2 + self.gyro_wander_rad**2
        self.cell_var_m2 = self.cell_rms_m**2

    @property
    def gyro_rad(self) -> float:
        """The gyro's current stabilisation error (rad): its settle-point bias is in ``bearing_bias_rad``."""
        return float(self.gyro[0])

    @gyro_rad.setter
    def gyro_rad(self, value: float) -> None:
        self.gyro[0] = value

    def since_last(self, t_s: float, k: int) -> float:
        """The time since the last scan (0 at the first), the scan time ``t_s`` kept; the centroid offsets grown
        to k targets (the new ones' first draws, (k - n, 2) normals). The scan's kernel then steps the state
        (``radar_scan_kernels.scan_start``)."""
        n = self.glint.shape[0]
        if k > n:
            self.glint = np.vstack([self.glint, self.rng.standard_normal((k - n, 2))])
        dt = 0.0 if self.last_t_s is None else max(t_s - self.last_t_s, 0.0)
        self.last_t_s = t_s
        return dt

    def advance(self, t_s: float, k: int) -> None:
        """Step the gyro wander and the k targets' centroid offsets to scan time ``t_s`` (what a scan does first:
        :meth:`since_last`, then ``radar_scan_kernels.error_step``, the draws from the radar's stream)."""
        p = self.p
        error_step(self.rng_ptrs, k, self.glint, self.gyro, self.since_last(t_s, k), p.glint_correlation_s,
                   p.gyro_wander_time_s, self.gyro_wander_rad)


class Radar:
    """A scanning marine radar on the own ship (see module docstring and docs/RADAR.md).

    ``latitude_deg`` (the scenario's origin) scales the gyro-stabilisation error by sec(latitude).
    """

    def __init__(self, profile: RadarProfile, weather: Weather, rng: np.random.Generator,
                 line_of_sight: LineOfSight | None = None, latitude_deg: float = 0.0) -> None:
        self.profile = profile
        self.weather = weather
        self.rng = rng
        self.line_of_sight = line_of_sight
        # a chart at open sea has no land: its line of sight is always clear, so the scan skips the call
        self._los = None if getattr(getattr(line_of_sight, "__self__", None), "is_open_sea", False) is True \
            else line_of_sight
        self._const = radar_constant(profile)
        self._gamma = gamma_db_per_km(profile, weather)
        self._n = profile.n_pulses
        self._next_scan_s = 0.0
        self._scan_count = 0
        self.clutter = clutter_table(profile, weather) if profile.clutter_enabled else None
        if self.clutter is not None:
            w = self.clutter.p_false
            self._clutter_lambda = self.clutter.expected_per_scan
            self._clutter_cdf = np.cumsum(w) / w.sum()
        else:
            self._clutter_lambda = 0.0
            self._clutter_cdf = np.zeros(0)
        depth = int(math.ceil(profile.tracking_window_s / profile.scan_period_s)) + 3
        self._depth = depth
        self._hist_t = np.full((0, depth), -np.inf)
        self._hist_p = np.zeros((0, depth, 2))
        self._hist_i = np.zeros(0, dtype=np.int64)
        self.errors = None if profile.thermal_only else ErrorState(profile, rng, latitude_deg)
        # realistic model: the clutter plots draw from their own child stream, so the targets' draws pair
        # across weathers (common random numbers) although the clutter count differs; thermal-only keeps
        # the one stream of the reference study
        self._clutter_rng = rng if profile.thermal_only else rng.spawn(1)[0]
        # the realistic scan's kernels draw from both streams through their bit generators' addresses (the
        # Generators stay referenced here for the run)
        self._rng_ptrs = pointers(rng)
        self._clutter_ptrs = pointers(self._clutter_rng)
        self._threshold2 = 2.0 * float(gammainccinv(self._n, profile.pfa_effective))
        # per-run constants of the scan (the same expressions as the per-scan NumPy code they replace)
        p = profile
        self._min_r, self._max_r = float(p.min_range_m), float(p.max_range_m)
        self._rcs_k = 52.0 * np.sqrt(np.asarray(p.frequency_hz, float) / 1e6)
        self._interference = self.clutter.interference if self.clutter is not None else np.zeros(0)
        self._clutter_range = self.clutter.range_m if self.clutter is not None else np.zeros(0)
        self._floor_b_rad = math.radians(p.bearing_sigma_floor_deg)
        self._coherent = p.integration == "coherent"
        self._beamwidth_rad = p.beamwidth_rad
        self._wavelength_m = p.wavelength_m
        self._vu = p.unambiguous_speed_mps
        self._range_bias_var = p.range_bias_sigma_m**2
        self._snr_clutter = -math.log(p.pfa_effective)  # clutter plots: signal-to-interference at the threshold
        self._clutter_sigmas_of: object = False  # the ErrorState the clutter plots' constant sigmas are for
        self._clutter_sigmas = (0.0, 0.0, 0.0)

    # -- scheduling
    @property
    def next_scan_s(self) -> float:
        """Time of the next scan (:meth:`scan_due` is ``t_s >= next_scan_s - 1e-9``)."""
        return self._next_scan_s

    def scan_due(self, t_s: float) -> bool:
        """True when a scan is due at ``t_s`` (every scan_period_s, first at t = 0)."""
        return t_s >= self._next_scan_s - 1e-9

    # -- noise model
    def sigmas(self, snr_lin: np.ndarray, range_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Random (per-detection) range, bearing and Doppler sigmas at ``snr_lin``.

        ``thermal_only``: the single-pulse SNR sigmas of the reference study, nothing else; otherwise
        the SNR is the one integrated over the dwell, root-sum-squared with the accuracy floors.
        """
        p = self.profile
        sr = range_sigma_m(snr_lin, p.bandwidth_hz) if p.thermal_only else None
        if not p.thermal_only:
            snr_lin = integrated_snr(snr_lin, self._n, p.integration)
            sr = np.hypot(range_sigma_m(snr_lin, p.bandwidth_hz), p.range_sigma_floor_m)
        sb = bearing_sigma_rad(snr_lin, p.beamwidth_rad)
        if not p.thermal_only:
            sb = np.hypot(sb, math.radians(p.bearing_sigma_floor_deg))
        sv = velocity_sigma_mps(snr_lin, p.wavelength_m, p.dwell_s)
        return sr, sb, sv

    def _detect(self, snr_lin: np.ndarray, nonc: np.ndarray | None) -> np.ndarray:
        """Which echoes cross the threshold. Thermal-only: uniform draw against the mean-SNR Pd (Swerling I
        or Albersheim). Otherwise a Swerling I echo at this scan's SNR S is a steady one: its integrated
        square-law sum, 2 sum ~ chi'^2(2N, 2 N S), is drawn and compared with 2 Q^-1(N, Pfa) (the same law
        as :func:`~pytest_mass.sensors.radar_equation.pd_steady`, drawn instead of evaluated: ncx2.sf
        costs about 1 ms per 50 echoes); ``nonc`` is its non-centrality 2 N max(S, 0), from the scan's kernel."""
        p, rng = self.profile, self.rng
        if p.detection_model == "albersheim":
            return rng.random(snr_lin.size) < pd_albersheim(snr_lin, p.pfa_effective, self._n)
        if self.errors is None:
            return rng.random(snr_lin.size) < pd_swerling1(snr_lin, p.pfa_effective, self._n)
        if nonc.size <= SCALAR_DRAWS_MAX:  # the same draws in the same order: the array call's checks cost ~15 us
            draw, df = rng.noncentral_chisquare, 2 * self._n
            stat = np.array([draw(df, x) for x in nonc.tolist()], float)
        else:
            stat = rng.noncentral_chisquare(2 * self._n, nonc)
        return stat > self._threshold2

    def _history(self, k: int) -> None:
        if self._hist_t.shape[0] != k:
            n = self._hist_t.shape[0]
            if k > n:
                self._hist_t = np.vstack([self._hist_t, np.full((k - n, self._depth), -np.inf)])
                self._hist_p = np.concatenate([self._hist_p, np.zeros((k - n, self._depth, 2))])
                self._hist_i = np.concatenate([self._hist_i, np.zeros(k - n, dtype=np.int64)])
            else:
                self._hist_t, self._hist_p, self._hist_i = self._hist_t[:k], self._hist_p[:k], self._hist_i[:k]

    def _draw_clutter(self) -> tuple[int, np.ndarray | None, np.ndarray | None]:
        """Number, ranges and bow-relative bearings of this scan's clutter plots (Poisson per scan)."""
        if self.clutter is None:
            return 0, None, None
        rng = self._clutter_rng
        n_c = int(rng.poisson(self._clutter_lambda))
        if not n_c:
            return 0, None, None
        # one call for the three draws of n_c uniforms (cell, offset in the cell, bearing): the same stream
        clutter_r, clutter_b = clutter_plots(rng.random(3 * n_c), n_c, self._clutter_cdf, self.clutter.range_m,
                                             self.profile.range_resolution_m)
        return n_c, clutter_r, clutter_b

    def scan(self, t_s: float, own_position_m, own_heading_rad: float, own_velocity_mps,
             target_position_m, target_heading_rad, target_velocity_mps, target_length_m,
             target_beam_m, own_roll_rad: float = 0.0) -> RadarScan:
        """Run one scan at ``t_s`` and return detections (targets that pass, then clutter). ``own_roll_rad``
        (the own ship's heel) turns the bearings of an antenna that is not roll-stabilised
        (:func:`deck_bearing_rad`; realistic model only)."""
        p = self.profile
        self._scan_count += 1
        self._next_scan_s = t_s + p.scan_period_s
        # contiguous copies of the targets' columns (a strided view of the trace costs each kernel call ~1 us more)
        own = np.asarray(own_position_m, float).reshape(2)
        vown = np.asarray(own_velocity_mps, float).reshape(2)
        tp = np.ascontiguousarray(target_position_m, float).reshape(-1, 2)
        k = tp.shape[0]
        th = np.ascontiguousarray(target_heading_rad, float).reshape(k)
        tv = np.ascontiguousarray(target_velocity_mps, float).reshape(k, 2)
        tl = np.asarray(target_length_m, float).reshape(k)
        tb = np.asarray(target_beam_m, float).reshape(k)
        self._history(k)
        if self.errors is None:
            return self._scan_thermal(t_s, own, own_heading_rad, vown, tp, th, tv, tl, tb)
        return self._scan_real(t_s, own, own_heading_rad, vown, tp, th, tv, tl, tb, own_roll_rad)

    def _scan_real(self, t_s, own, heading, vown, tp, th, tv, tl, tb, roll) -> RadarScan:
        """The realistic model's scan in the fused stages of :mod:`pytest_mass.sensors.radar_scan_kernels`
        (the draws in the order of the NumPy formulation, in the kernels: ``bitgen.pointers``)."""
        p, e = self.profile, self.errors
        k = th.size
        dt = e.since_last(t_s, k)
        # 1. the error state's step, the clutter plots (their own stream) and the angles of one sin / cos: the
        # headings, the plots' compass bearings and the roll
        clutter = self.clutter is not None
        out, n_c = scan_start(self._rng_ptrs, self._clutter_ptrs, self._clutter_lambda, self._clutter_cdf,
                              self._clutter_range, p.range_resolution_m, th, float(heading), float(roll), e.glint,
                              e.gyro, dt, p.glint_correlation_s, p.gyro_wander_time_s, e.gyro_wander_rad, clutter)
        na = k + n_c + 1
        ang = out[:na]
        clutter_r, clutter_b = (out[na:na + n_c], out[na + n_c:]) if n_c else (_EMPTY, _EMPTY)
        s_a, c_a = np.sin(ang), np.cos(ang)
        # 2. candidates within range whose ray crosses no other hull, then land (clutter spikes are not
        # ray-marched: they lie near the own ship)
        los = self._los
        idx, aux = candidates(own, tp, th, s_a, c_a, n_c, tl, tb, self._min_r, self._max_r, k > 1, self._gamma,
                              DKT_COEFF, los is None)  # aux: rel (k, 2), rng_true (k,), uc (n, 2), cand (8, J)
        off = 3 * k + 2 * n_c
        if los is None:
            cand = aux[off:].reshape(8, -1)
        else:
            if idx.size:
                idx = idx[np.asarray(los(own, tp[idx]), bool).reshape(-1)]
            cand = gather(idx, aux[2 * k:3 * k], aux[:2 * k].reshape(k, 2), th, tl, tb, self._gamma, DKT_COEFF)
        # 3. SNR (against noise plus mean clutter in the cell when clutter is modelled)
        j = idx.size
        si = snr_inputs(np.arctan2(cand[1], cand[2]), cand, self._clutter_range, self._interference, clutter)
        aspect, ip = si[0, :j], si[1, :j]
        sin_asp, cos_asp, pw = np.sin(aspect), np.cos(aspect), np.power(si[0, j:], si[1, j:])
        # 4. detection, 5. measurement
        if p.detection_model == "swerling1":  # the draws, the SNR and the detection in the kernel
            prep = detect_measure(
                self._rng_ptrs, self._rcs_k, pw, cand, sin_asp, cos_asp, ip, self._const, clutter, 2.0 * self._n,
                float(2 * self._n), self._threshold2, p.detection_enabled, idx, aspect, s_a, c_a, e.glint, tp, own,
                self._n, self._coherent, 2.0 * p.bandwidth_hz, self._beamwidth_rad, self._wavelength_m,
                2.0 * p.dwell_s, p.glint_along_fraction, p.glint_across_fraction, p.range_sigma_floor_m,
                self._floor_b_rad)
        else:
            prep = self._albersheim_front(idx, cand, pw, sin_asp, cos_asp, ip, aspect, s_a, c_a, tp, own)
        b_true = np.arctan2(prep[19], prep[20]) - heading
        if roll and not p.antenna_roll_stabilised:  # the roll's cosine is the last lane of the first np.cos
            b_true = deck_bearing_rad(b_true, roll, cos_roll=c_a[na - 1])
        meas = measure_end(prep, b_true, tv, vown, e.range_bias_m, p.range_quantised, p.range_resolution_m,
                           e.bearing_bias_rad, e.gyro_rad, self._vu, e.cell_var_m2, self._range_bias_var, e.bias_var_b,
                           clutter_b, float(heading))
        cb = meas[6, :prep.shape[1]]  # heading + the detections' wrapped bearings
        s_r, s_b, s_v = self._clutter_plot_sigmas() if n_c else (0.0, 0.0, 0.0)
        uc = aux[3 * k:off].reshape(n_c, 2)
        cols, vp, idx_o, positive = finish_drawn(
            self._rng_ptrs, float(t_s), prep, meas, np.sin(cb), np.cos(cb), own, self._hist_t, self._hist_p,
            self._hist_i, self._depth, p.tracking_window_s, p.scan_period_s, clutter_r, uc,
            uc @ vown if n_c else _EMPTY, s_r, s_b, s_v, self._snr_clutter, self._vu)
        if positive:
            snr_out = 10.0 * np.log10(cols[6])
        else:
            with np.errstate(divide="ignore"):
                snr_out = 10.0 * np.log10(cols[6])
        n_out = idx_o.size
        dets = RadarDetections(t_s=float(t_s), range_m=cols[0], bearing_rad=cols[1], range_rate_mps=cols[2],
                               velocity_mps=vp[:n_out], sigma_range_m=cols[3], sigma_bearing_rad=cols[4],
                               sigma_velocity_mps=cols[5], snr_db=snr_out)
        return RadarScan(detections=dets, truth_index=idx_o, position_m=vp[n_out:])

    def _albersheim_front(self, idx, cand, pw, sin_asp, cos_asp, ip, aspect, s_a, c_a, tp, own):
        """The realistic scan's SNR, detection and measurement front with Albersheim's detection (a uniform
        draw against the mean-SNR Pd, :meth:`_detect`): no fluctuation draws; the measurement noise, then the
        detection draws, of the main stream. ``radar_scan_kernels.measure_front``'s rows."""
        p, e = self.profile, self.errors
        noise = self.rng.standard_normal((3, idx.size))  # drawn for every candidate: streams pair across weathers
        snr, nonc = scan_snr(self._rcs_k, pw, cand, sin_asp, cos_asp, ip, self._const, self.clutter is not None,
                             _EMPTY, False, 2.0 * self._n)
        det = self._detect(snr, nonc) if p.detection_enabled and idx.size else np.ones(idx.size, np.bool_)
        return measure_front(det, idx, cand, snr, aspect, sin_asp, cos_asp, s_a, c_a, noise, e.glint, tp, own,
                             self._n, self._coherent, 2.0 * p.bandwidth_hz, self._beamwidth_rad, self._wavelength_m,
                             2.0 * p.dwell_s, p.glint_along_fraction, p.glint_across_fraction,
                             p.range_sigma_floor_m, self._floor_b_rad)

    def _scan_thermal(self, t_s, own, heading, vown, tp, th, tv, tl, tb) -> RadarScan:
        """The reference study's radar (``thermal_only``): no error state, one generator for everything."""
        p = self.profile
        k = th.size
        # 1.-2. candidates within range whose ray crosses no other hull (kernel), then land
        rel = tp - own
        rng_true = np.hypot(rel[:, 0], rel[:, 1])
        occlude = k > 1
        s_h, c_h = (np.sin(th), np.cos(th)) if occlude else (th, th)
        idx = visible_targets(own, tp, rel, rng_true, s_h, c_h, tl, tb, self._min_r, self._max_r, occlude)
        n_c, clutter_r, clutter_b = self._draw_clutter()
        if self._los is not None and idx.size:
            idx = idx[np.asarray(self._los(own, tp[idx]), bool).reshape(-1)]
        # 3. SNR (against noise plus mean clutter in the cell when clutter is modelled)
        cand = gather(idx, rng_true, rel, th, tl, tb, self._gamma, DKT_COEFF)
        r = cand[0]
        brg = _compass(cand[1], cand[2])
        aspect = wrap_angle(brg + np.pi - cand[3])
        clutter = self.clutter is not None
        ip = np.interp(r, self.clutter.range_m, self._interference) if clutter else r
        snr = mean_snr(self._rcs_k, cand[6] ** 1.5, cand[4], cand[5], np.sin(aspect), np.cos(aspect), r**4,
                       10.0 ** cand[7], ip, self._const, clutter)
        # 4. detection, 5. measurement
        det = self._detect(snr, None) if p.detection_enabled and idx.size else None
        if det is not None:
            idx, r, brg, snr = idx[det], r[det], brg[det], snr[det]
        r_m, b_m, rr, sr, sb, sv, sp = self._measure_thermal(idx, r, brg, snr, rel, tv, vown, heading)
        cb = heading + b_m
        pos, vel, svel = window_fit(float(t_s), idx, r_m, np.sin(cb), np.cos(cb), own, sp, self._hist_t,
                                    self._hist_p, self._hist_i, self._depth, p.tracking_window_s, p.scan_period_s)
        if n_c:
            r_m, b_m, rr, vel, sr, sb, svel, snr, pos, idx = self._append_clutter(
                [r_m, b_m, rr, vel, sr, sb, svel, snr, pos, idx], n_c, clutter_r, clutter_b, own, vown, heading)
        with np.errstate(divide="ignore"):
            snr_out = 10.0 * np.log10(snr)
        dets = RadarDetections(t_s=float(t_s), range_m=r_m, bearing_rad=b_m, range_rate_mps=rr, velocity_mps=vel,
                               sigma_range_m=sr, sigma_bearing_rad=sb, sigma_velocity_mps=svel, snr_db=snr_out)
        return RadarScan(detections=dets, truth_index=idx.astype(np.int64), position_m=pos)

    def _measure_thermal(self, idx, r, brg, snr, rel, tv, vown, heading):
        """The reference study's measurement: Gaussian thermal noise about the true range and bearing."""
        sr, sb, sv = self.sigmas(snr, r)
        d = idx.size
        noise = self.rng.standard_normal((3, d))
        r_m = np.maximum(r + sr * noise[0], 0.0)
        b_m = wrap_angle(brg - heading + sb * noise[1])
        u = rel[idx] / r[:, None] if d else np.zeros((0, 2))
        rr = np.einsum("ij,ij->i", u, tv[idx] - vown) + sv * noise[2]
        return r_m, b_m, rr, sr, sb, sv, np.sqrt((sr**2 + (r * sb) ** 2) / 2.0)

    def _clutter_plot_sigmas(self) -> tuple[float, float, float]:
        """Range, bearing and Doppler sigmas of a clutter plot (constant: its SNR is the threshold's), for
        the current error state."""
        if self._clutter_sigmas_of is not self.errors:
            p = self.profile
            src, sbc, svc = self.sigmas(np.full(1, self._snr_clutter), np.zeros(1))
            if self.errors is not None:
                src = np.sqrt(src**2 + self.errors.cell_rms_m**2 + p.range_bias_sigma_m**2)
                sbc = np.sqrt(sbc**2 + self.errors.bias_var_b)
            self._clutter_sigmas = (float(src[0]), float(sbc[0]), float(svc[0]))
            self._clutter_sigmas_of = self.errors
        return self._clutter_sigmas

    def _append_clutter(self, cols, n_c, clutter_r, clutter_b, own, vown, heading):
        """Clutter plots after the targets: at the CFAR threshold, truth index -1, no velocity."""
        s_r, s_b, s_v = self._clutter_plot_sigmas()
        cb = heading + clutter_b
        uc = np.column_stack([np.sin(cb), np.cos(cb)])
        c, vel, pos, idx = with_clutter(*cols, clutter_r, wrap_angle(clutter_b), uc, uc @ vown,
                                        self.rng.standard_normal(n_c), own, s_r, s_b, s_v, self._snr_clutter,
                                        self._vu, self.errors is not None)
        return [c[0], c[1], c[2], vel, c[3], c[4], c[5], c[6], pos, idx]
