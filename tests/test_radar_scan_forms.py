"""The realistic radar's fused scan (pytest_mass/sensors/radar_scan_kernels.py) against the NumPy formulation it
replaced (issue 19): the former ``Radar.scan`` is kept here, verbatim, as the oracle, with the kernels only it used.
Every output array, the echo histories, the error state and both generators' states must be bit-identical, scan
after scan, over random scenes (dense traffic, clutter, rain, roll, land, profiles' switches)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from pytest_mass.interfaces import RadarDetections, wrap_angle
from pytest_mass.sensors import radar as radar_mod
from pytest_mass.sensors.radar import (
    DKT_COEFF,
    SCALAR_DRAWS_MAX,
    Radar,
    RadarScan,
    _compass,
    deck_bearing_rad,
)
from pytest_mass.sensors.radar_equation import pd_albersheim, pd_swerling1
from pytest_mass.sensors.radar_kernels import (
    _maximum,
    gather,
    gauss_markov_step,
    mean_snr,
    visible_targets,
    window_fit,
)
from pytest_mass.sensors.radar_profile import RADAR
from pytest_mass.world.weather import WEATHER

# --- the former kernels of the realistic model's measurement (radar_kernels.py before issue 19's session 5) ---


@njit(cache=True)
def noncentrality(snr, two_n):
    """2 N max(S, 0): the non-centrality of the scan's integrated square-law sum."""
    out = np.empty(snr.size)
    for n in range(snr.size):
        out[n] = two_n * _maximum(snr[n], 0.0)
    return out


@njit(cache=True)
def measure_prep(det, idx, cand, snr, aspect, noise, glint, n_pulses, coherent, two_b, bw_rad, wl, two_dwell,
                 along, across):
    """The detected echoes (``det``) of the candidates, and what their measurement needs before the next
    NumPy calls: rows of (14, D): r, SNR, aspect, heading, length, beam, noise x3, range / bearing /
    Doppler sigma before the floors, the centroid offsets along and across the hull; plus the detected
    target indices."""
    d = 0
    for n in range(det.size):
        if det[n]:
            d += 1
    out = np.empty((14, d))
    ids = np.empty(d, np.int64)
    m = 0
    for n in range(det.size):
        if not det[n]:
            continue
        j = idx[n]
        ids[m] = j
        s = snr[n]
        out[0, m] = cand[0, n]
        out[1, m] = s
        out[2, m] = aspect[n]
        out[3, m] = cand[3, n]
        length = cand[4, n]
        beam = cand[5, n]
        out[4, m] = length
        out[5, m] = beam
        out[6, m] = noise[0, n]
        out[7, m] = noise[1, n]
        out[8, m] = noise[2, n]
        if coherent or n_pulses == 1:
            s_eq = n_pulses * s
        else:
            q = n_pulses * s * s / (1.0 + 2.0 * s)
            s_eq = q + np.sqrt(q * q + q)
        root = np.sqrt(2.0 * s_eq)
        out[9, m] = 299_792_458.0 / (two_b * root)
        out[10, m] = bw_rad / (1.6 * root)
        out[11, m] = wl / (two_dwell * root)
        sa = along * length
        sc = across * beam
        out[12, m] = sa * glint[j, 0]
        out[13, m] = sc * glint[j, 1]
        m += 1
    return out, ids


@njit(cache=True)
def centroids(ids, tp, own, prep, sin_h, cos_h, cos_a, sin_a, along, across):
    """(D, 2) echo centroid relative to the own ship, and the four legs of the glint sigmas' hypots
    (rows of (4, D): along-range pair, across-range pair)."""
    d = ids.size
    cen = np.empty((d, 2))
    legs = np.empty((4, d))
    for m in range(d):
        a = prep[12, m]
        c = prep[13, m]
        s = sin_h[m]
        co = cos_h[m]
        j = ids[m]
        cen[m, 0] = tp[j, 0] + (a * s + c * co) - own[0]
        cen[m, 1] = tp[j, 1] + (a * co - c * s) - own[1]
        sa = along * prep[4, m]
        sc = across * prep[5, m]
        legs[0, m] = sa * cos_a[m]
        legs[1, m] = sc * sin_a[m]
        legs[2, m] = sa * sin_a[m]
        legs[3, m] = sc * cos_a[m]
    return cen, legs


@njit(cache=True)
def measure_final(ids, prep, cen, r_c, b_true, sr, sb, g_r, g_x, tv, vown, range_bias, quantised, cell,
                  bearing_bias, gyro, vu, cell_var, range_bias_var, bias_var_b):
    """Measured range (biased, quantised), bearing (before wrapping), aliased range rate, the stated sigmas
    and the random position sigma of each detection: rows of (6, D)."""
    d = ids.size
    out = np.empty((6, d))
    for m in range(d):
        j = ids[m]
        r_m = r_c[m] + sr[m] * prep[6, m] + range_bias
        if quantised:
            r_m = (np.floor(r_m / cell) + 0.5) * cell
        r_m = _maximum(r_m, 0.0)
        b_m = b_true[m] + sb[m] * prep[7, m] + bearing_bias + gyro  # wrapped by the caller (wrap_angle)
        inv = _maximum(r_c[m], 1e-9)
        dot = 0.0
        dot += cen[m, 0] / inv * (tv[j, 0] - vown[0])
        dot += cen[m, 1] / inv * (tv[j, 1] - vown[1])
        rr = (dot + prep[11, m] * prep[8, m] + vu) % (2.0 * vu) - vu
        r = prep[0, m]
        srm, sbm, grm, gxm = sr[m], sb[m], g_r[m], g_x[m]
        out[0, m] = r_m
        out[1, m] = b_m
        out[2, m] = rr
        out[3, m] = np.sqrt(srm * srm + grm * grm + cell_var + range_bias_var)
        q = gxm / _maximum(r, 1.0)
        out[4, m] = np.sqrt(sbm * sbm + q * q + bias_var_b)
        rs = r * sbm
        out[5, m] = np.sqrt((srm * srm + grm * grm + cell_var + rs * rs + gxm * gxm) / 2.0)
    return out


def _old_advance(self, t_s: float, k: int) -> None:
    """Step the gyro wander and the k targets' centroid offsets to scan time ``t_s``."""
    p, rng = self.p, self.rng
    n = self.glint.shape[0]
    if k > n:
        self.glint = np.vstack([self.glint, rng.standard_normal((k - n, 2))])
    dt = 0.0 if self.last_t_s is None else max(t_s - self.last_t_s, 0.0)
    self.last_t_s = t_s
    if dt > 0.0:
        rho = math.exp(-dt / p.glint_correlation_s)
        gauss_markov_step(self.glint, k, rho, math.sqrt(1.0 - rho * rho), rng.standard_normal((k, 2)))
        rho = math.exp(-dt / p.gyro_wander_time_s)
        self.gyro_rad = rho * self.gyro_rad + math.sqrt(1.0 - rho * rho) * self.gyro_wander_rad * rng.standard_normal()


class OldRadar(Radar):
    """The radar with the former scan (its NumPy formulation between the original kernels)."""

    def scan(self, t_s: float, own_position_m, own_heading_rad: float, own_velocity_mps,
             target_position_m, target_heading_rad, target_velocity_mps, target_length_m,
             target_beam_m, own_roll_rad: float = 0.0) -> RadarScan:
        """Run one scan at ``t_s`` and return detections (targets that pass, then clutter). ``own_roll_rad``
        (the own ship's heel) turns the bearings of an antenna that is not roll-stabilised
        (:func:`deck_bearing_rad`; realistic model only)."""
        p = self.profile
        rng = self.rng
        self._scan_count += 1
        self._next_scan_s = t_s + p.scan_period_s
        own = np.asarray(own_position_m, float).reshape(2)
        vown = np.asarray(own_velocity_mps, float).reshape(2)
        tp = np.asarray(target_position_m, float).reshape(-1, 2)
        k = tp.shape[0]
        th = np.asarray(target_heading_rad, float).reshape(k)
        tv = np.asarray(target_velocity_mps, float).reshape(k, 2)
        tl = np.asarray(target_length_m, float).reshape(k)
        tb = np.asarray(target_beam_m, float).reshape(k)
        self._history(k)
        e = self.errors
        if e is not None:
            _old_advance(e, t_s, k)

        # 1.-2. candidates within range whose ray crosses no other hull (kernel), then land
        rel = tp - own
        rng_true = np.hypot(rel[:, 0], rel[:, 1])
        occlude = k > 1
        s_h, c_h = (np.sin(th), np.cos(th)) if occlude else (th, th)
        idx = visible_targets(own, tp, rel, rng_true, s_h, c_h, tl, tb, self._min_r, self._max_r, occlude)
        n_c, clutter_r, clutter_b = self._draw_clutter()
        if self.line_of_sight is not None and idx.size:
            # land shadowing of targets (clutter spikes are not ray-marched: they lie near the own ship)
            idx = idx[np.asarray(self.line_of_sight(own, tp[idx]), bool).reshape(-1)]

        # 3. SNR (against noise plus mean clutter in the cell when clutter is modelled)
        cand = gather(idx, rng_true, rel, th, tl, tb, self._gamma, DKT_COEFF)
        r = cand[0]
        brg = _compass(cand[1], cand[2])
        aspect = wrap_angle(brg + np.pi - cand[3])
        clutter = self.clutter is not None
        ip = np.interp(r, self.clutter.range_m, self._interference) if clutter else r
        snr = mean_snr(self._rcs_k, cand[6] ** 1.5, cand[4], cand[5], np.sin(aspect), np.cos(aspect), r**4,
                       10.0 ** cand[7], ip, self._const, clutter)
        noise = None
        if e is not None:
            if p.detection_model == "swerling1":
                snr = snr * rng.exponential(size=idx.size)  # Swerling I: this scan's own SNR
            noise = rng.standard_normal((3, idx.size))  # drawn for every candidate: streams pair across weathers
        # 4. detection, 5. measurement
        det = self._old_detect(snr) if p.detection_enabled and idx.size else None
        if e is None:
            if det is not None:
                idx, r, brg, snr = idx[det], r[det], brg[det], snr[det]
            r_m, b_m, rr, sr, sb, sv, sp = self._measure_thermal(idx, r, brg, snr, rel, tv, vown, own_heading_rad)
        else:
            prep, idx = measure_prep(np.ones(idx.size, np.bool_) if det is None else det, idx, cand, snr, aspect,
                                     noise, e.glint, self._n, self._coherent, 2.0 * p.bandwidth_hz,
                                     self._beamwidth_rad, self._wavelength_m, 2.0 * p.dwell_s,
                                     p.glint_along_fraction, p.glint_across_fraction)
            snr = prep[1]
            r_m, b_m, rr, sr, sb, sv, sp = self._measure_real(idx, prep, tp, tv, own, vown, own_heading_rad,
                                                              own_roll_rad)
        cb = own_heading_rad + b_m
        pos, vel, svel = window_fit(float(t_s), idx, r_m, np.sin(cb), np.cos(cb), own, sp, self._hist_t,
                                    self._hist_p, self._hist_i, self._depth, p.tracking_window_s, p.scan_period_s)
        if n_c:
            r_m, b_m, rr, vel, sr, sb, svel, snr, pos, idx = self._append_clutter(
                [r_m, b_m, rr, vel, sr, sb, svel, snr, pos, idx], n_c, clutter_r, clutter_b, own, vown,
                own_heading_rad)
        with np.errstate(divide="ignore"):
            snr_out = 10.0 * np.log10(snr)
        dets = RadarDetections(t_s=float(t_s), range_m=r_m, bearing_rad=b_m, range_rate_mps=rr, velocity_mps=vel,
                               sigma_range_m=sr, sigma_bearing_rad=sb, sigma_velocity_mps=svel, snr_db=snr_out)
        return RadarScan(detections=dets, truth_index=idx.astype(np.int64), position_m=pos)

    def _old_detect(self, snr_lin: np.ndarray) -> np.ndarray:
        """Which echoes cross the threshold. Thermal-only: uniform draw against the mean-SNR Pd (Swerling I
        or Albersheim). Otherwise a Swerling I echo at this scan's SNR S is a steady one: its integrated
        square-law sum, 2 sum ~ chi'^2(2N, 2 N S), is drawn and compared with 2 Q^-1(N, Pfa) (the same law
        as :func:`~pytest_mass.sensors.radar_equation.pd_steady`, drawn instead of evaluated: ncx2.sf
        costs about 1 ms per 50 echoes)."""
        p, rng = self.profile, self.rng
        if p.detection_model == "albersheim":
            return rng.random(snr_lin.size) < pd_albersheim(snr_lin, p.pfa_effective, self._n)
        if self.errors is None:
            return rng.random(snr_lin.size) < pd_swerling1(snr_lin, p.pfa_effective, self._n)
        nonc = noncentrality(snr_lin, 2.0 * self._n)
        if nonc.size <= SCALAR_DRAWS_MAX:  # the same draws in the same order: the array call's checks cost ~15 us
            draw, df = rng.noncentral_chisquare, 2 * self._n
            stat = np.array([draw(df, x) for x in nonc.tolist()], float)
        else:
            stat = rng.noncentral_chisquare(2 * self._n, nonc)
        return stat > self._threshold2

    def _measure_real(self, idx, prep, tp, tv, own, vown, heading, roll):
        """Range and bearing of the echo centroid with random errors, biases, gyro error, the roll error of
        an unstabilised antenna and range cells; the range rate aliased at +- lambda PRF / 4. Returns the
        stated (total) sigmas, which leave out the roll error: the radar does not know its roll
        (docs/RADAR.md, error budget); then the random position sigma.
        ``prep``: rows of :func:`radar_kernels.measure_prep` (the transcendental steps stay NumPy calls)."""
        p, e = self.profile, self.errors
        sr = np.hypot(prep[9], p.range_sigma_floor_m)
        sb = np.hypot(prep[10], math.radians(p.bearing_sigma_floor_deg))
        aspect = prep[2]
        cos_a, sin_a = np.cos(aspect), np.sin(aspect)
        cen, legs = centroids(idx, tp, own, prep, np.sin(prep[3]), np.cos(prep[3]), cos_a, sin_a,
                              p.glint_along_fraction, p.glint_across_fraction)
        r_c = np.hypot(cen[:, 0], cen[:, 1])
        b_true = _compass(cen[:, 0], cen[:, 1]) - heading
        if roll and not p.antenna_roll_stabilised:
            b_true = deck_bearing_rad(b_true, roll)
        g_r, g_x = np.hypot(legs[0], legs[1]), np.hypot(legs[2], legs[3])
        out = measure_final(idx, prep, cen, r_c, b_true, sr, sb, g_r, g_x, tv, vown, e.range_bias_m,
                            p.range_quantised, p.range_resolution_m, e.bearing_bias_rad, e.gyro_rad, self._vu,
                            e.cell_var_m2, self._range_bias_var, e.bias_var_b)
        return out[0], wrap_angle(out[1]), out[2], out[3], out[4], prep[11], out[5]


# --- the scenes --------------------------------------------------------------------------------------------------

NOMINAL = RADAR.load("nominal")


def _land(cell_m: float = 40.0, n: int = 400):
    """A line of sight over a synthetic island north-east of the own ship (ray-marched raster)."""
    yy, xx = np.mgrid[0:n, 0:n]
    land = np.hypot((xx - n / 2) * cell_m - 3000.0, (yy - n / 2) * cell_m - 2500.0) < 900.0

    def los(p0, p1):
        d = p1 - p0
        s = np.linspace(0.0, 1.0, 200)[None, :]
        col = np.clip(np.rint((p0[0] + d[:, :1] * s) / cell_m + n / 2).astype(np.int64), 0, n - 1)
        row = np.clip(np.rint((p0[1] + d[:, 1:] * s) / cell_m + n / 2).astype(np.int64), 0, n - 1)
        return ~land[row, col].any(axis=1)

    return los


def _pair(profile, weather, seed, land, lat):
    los = _land() if land else None
    new = Radar(profile, weather, np.random.default_rng(seed), line_of_sight=los, latitude_deg=lat)
    old = OldRadar(profile, weather, np.random.default_rng(seed), line_of_sight=los, latitude_deg=lat)
    return new, old


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _assert_same_scan(x: RadarScan, y: RadarScan) -> None:
    for f in ("range_m", "bearing_rad", "range_rate_mps", "velocity_mps", "sigma_range_m", "sigma_bearing_rad",
              "sigma_velocity_mps", "snr_db"):
        assert _same(getattr(x.detections, f), getattr(y.detections, f)), f
    assert x.detections.t_s == y.detections.t_s
    assert _same(x.truth_index, y.truth_index) and _same(x.position_m, y.position_m)


def _assert_same_state(a: Radar, b: Radar) -> None:
    assert a.rng.bit_generator.state == b.rng.bit_generator.state
    assert a._clutter_rng.bit_generator.state == b._clutter_rng.bit_generator.state
    for f in ("_hist_t", "_hist_p", "_hist_i"):
        assert _same(getattr(a, f), getattr(b, f)), f
    if a.errors is not None:
        assert _same(a.errors.glint, b.errors.glint) and a.errors.gyro_rad == b.errors.gyro_rad


PROFILE_SWITCHES = {
    "nominal": {},
    "no clutter": {"clutter_enabled": False},
    "no detection": {"detection_enabled": False},
    "albersheim": {"detection_model": "albersheim"},
    "coherent, stabilised, unquantised": {"integration": "coherent", "antenna_roll_stabilised": True,
                                          "range_quantised": False},
    "thermal only": {"thermal_only": True},
}


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.sampled_from([0, 1, 2, 3, 7, 20, 60]),
       switches=st.sampled_from(sorted(PROFILE_SWITCHES)), weather=st.sampled_from(["ideal", "moderate", "severe"]),
       land=st.booleans(), roll=st.sampled_from([0.0, 0.05, -0.2]))
def test_fused_scan_is_the_numpy_formulation(seed, k, switches, weather, land, roll):
    """Scan after scan on a moving scene (targets crossing each other's rays, some beyond range, the own ship
    rolling): the fused scan and the former one give the same bits and leave the same state."""
    import dataclasses

    profile = dataclasses.replace(NOMINAL, **PROFILE_SWITCHES[switches])
    new, old = _pair(profile, WEATHER.load(weather), seed, land, 35.0)
    g = np.random.default_rng(seed)
    tp = g.uniform(-9000.0, 9000.0, (k, 2))
    for i in range(0, k - 1, 2):  # every other ship on or beside another's ray
        tp[i] = tp[i + 1] * g.uniform(0.2, 0.95) + g.normal(0.0, 15.0, 2)
    th = g.uniform(0, 2 * np.pi, k)
    tv = g.uniform(-8.0, 8.0, (k, 2))
    tl = g.uniform(20.0, 300.0, k)
    tb = tl / g.uniform(4.0, 8.0, k)
    own, vown, heading = g.normal(0.0, 100.0, 2), np.array([0.5, 7.0]), float(g.uniform(0, 2 * np.pi))
    for n in range(12):
        t = n * profile.scan_period_s
        args = (t, own + vown * t, heading + 0.01 * n, vown, tp + tv * t, th, tv, tl, tb)
        x = new.scan(*args, own_roll_rad=roll * math.sin(0.7 * n))
        y = old.scan(*args, own_roll_rad=roll * math.sin(0.7 * n))
        _assert_same_scan(x, y)
        _assert_same_state(new, old)


def test_fused_scan_in_a_closed_loop_run_is_the_former_one(monkeypatch):
    """The imazu_14 closed loop (hold-course stack) with the former scan gives the same trace of detections."""
    from pytest_mass.api import bind_profiles, item_seed, load_scenario
    from pytest_mass.interfaces import Command, Telemetry
    from pytest_mass.loop import runner

    class Hold:  # rudder amidships: the loop's own cost, every sensor on
        def reset(self, ctx):
            self.tel = None

        def step(self, obs):
            self.tel = Telemetry(desired_heading_rad=0.0, desired_speed_mps=8.0, ca_active=False,
                                 own_position_m=obs.own.position_m, own_heading_rad=obs.own.heading_rad)
            return Command(rudder_rad=0.0, shaft_rpm=60.0)

        def telemetry(self):
            return self.tel

    sc = load_scenario("scenarios/imazu/imazu_14.yaml")
    weather, profile = bind_profiles(sc, "severe", None)
    seed = item_seed(sc.seed, sc, weather, profile)
    a = runner.simulate(sc, weather, profile, seed, Hold())
    monkeypatch.setattr(radar_mod.Radar, "scan", OldRadar.scan)
    monkeypatch.setattr(radar_mod.Radar, "_old_detect", OldRadar._old_detect, raising=False)
    monkeypatch.setattr(radar_mod.Radar, "_measure_real", OldRadar._measure_real, raising=False)
    b = runner.simulate(sc, weather, profile, seed, Hold())
    for f in ("det_t_s", "det_position_m", "det_range_m", "det_bearing_rad", "det_snr_db", "det_truth_index",
              "own_position_m"):
        assert _same(getattr(a, f), getattr(b, f)), f


def test_compiled_wrap_of_an_array_is_numpys() -> None:
    """The scan's kernels wrap the aspects and bearings with ``interfaces.wrap_angle`` compiled (``_wrap``) on
    arrays: bit for bit NumPy's array form on 1M angles, with tiny negatives, +-pi, multiples of 2 pi, infinities."""
    from pytest_mass.sensors.radar_scan_kernels import _wrap

    g = np.random.default_rng(0)
    x = np.concatenate([g.normal(0, 5, 400_000), g.uniform(-1e-15, 1e-15, 100_000),
                        np.pi + g.uniform(-1e-14, 1e-14, 100_000), -np.pi + g.uniform(-1e-14, 1e-14, 100_000),
                        g.integers(-20, 20, 300_000) * 2 * np.pi + g.uniform(-1e-13, 1e-13, 300_000),
                        np.array([0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, 1e300, -1e300, np.inf, np.nan])])
    with np.errstate(invalid="ignore"):
        for start in (-math.pi, 0.0):
            assert _wrap(x, start).tobytes() == wrap_angle(x, start).tobytes()
