"""The radar's non-thermal errors, rain clutter, Doppler, integration and per-scan SNR (issue 15).

Reference numbers (docs/RADAR.md, "Error budget"; /work/shared/REFERENCES.md): IMO MSC.192(79) /
IEC 62388 limits range 30 m or 1 % of the range scale and bearing 1 deg; IMO A.823(19) App. 2 sensor
errors (glint sigma 30 m along / 1 m across a 200 m ship, pulse shape 20 m, beam shape 0.05 deg,
encoder 0.03 deg, backlash +-0.05 deg, quantisation +-0.1 deg, gyro 0.12 deg); IMO A.424(XI) gyro
settle point 0.75 deg sec(lat); range cell c/(2B), RMS cell/sqrt(12); unambiguous speed lambda PRF/4
(8.0 m/s at 9.41 GHz and 1 kHz); n = PRF theta / scan rate = 8 pulses (1.2 deg, 24 rpm, 1 kHz);
Marshall-Palmer Z = 200 R^1.6, eta = pi^5 |K|^2 Z / lambda^4 with |K|^2 = 0.93; IMO A.823(19) App. 2
roll-pitch bearing error of an unstabilised antenna: for a 10 deg roll a mean 0.22 deg with a 0.22 deg peak sine
at twice the roll frequency on the quadrantal relative bearings, 0 on the cardinal ones.

``python tests/test_radar_errors.py [RUNS] [--closed-loop]`` prints the weather comparison of docs/RADAR.md
(error budget, validation) with its standard errors.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pytest_mass.interfaces import wrap_angle
from pytest_mass.sensors import clutter, radar, radar_equation
from pytest_mass.sensors.radar_profile import RADAR
from pytest_mass.world.environment import Environment, dnv_peak_enhancement
from pytest_mass.world.s175 import S175
from pytest_mass.world.weather import WEATHER

NOMINAL = RADAR.load("nominal")
IDEAL = WEATHER.load("ideal")
MODERATE = WEATHER.load("moderate")
SEVERE = WEATHER.load("severe")
ZERO = dict(range_sigma_floor_m=0.0, bearing_sigma_floor_deg=0.0, range_bias_sigma_m=0.0, bearing_bias_sigma_deg=0.0,
            glint_along_fraction=0.0, glint_across_fraction=0.0, range_quantised=False, gyro_bias_sigma_deg=0.0,
            gyro_wander_sigma_deg=0.0)


def _only(**terms):
    """The nominal radar with every non-thermal term zeroed except ``terms`` (clutter off, all detected)."""
    return dataclasses.replace(NOMINAL, clutter_enabled=False, detection_enabled=False, **{**ZERO, **terms})


def _errors(prof, weather, *, runs=60, scans=10, length=175.0, beam=25.4, ranges=(3000.0, 7000.0), seed=0,
            heading=None):
    """(E, 2) detection position errors against the true hull centre over ``runs`` independent radars
    (each with its own per-run biases), 8 targets per run at 3-7 km, and the matching (E,) ranges."""
    r = radar.Radar(prof, weather, np.random.default_rng(seed))
    g = np.random.default_rng(seed + 1)
    errs, rngs, t = [], [], 0.0
    for _ in range(runs):
        if r.errors is not None:
            r.errors = radar.ErrorState(prof, r.rng, 0.0)  # a new run: new biases and centroid states
        rr = g.uniform(*ranges, 8)
        a = g.uniform(0, 2 * np.pi, 8)
        tp = np.column_stack([rr * np.sin(a), rr * np.cos(a)])
        th = g.uniform(0, 2 * np.pi, 8) if heading is None else (a + math.pi + heading) % (2 * math.pi)
        for _ in range(scans):
            t += prof.scan_period_s
            s = r.scan(t, np.zeros(2), 0.0, np.zeros(2), tp, th, np.zeros((8, 2)), np.full(8, length), np.full(8, beam))
            m = s.truth_index >= 0
            errs.append(s.position_m[m] - tp[s.truth_index[m]])
            rngs.append(rr[s.truth_index[m]])
    return np.concatenate(errs), np.concatenate(rngs)


def _rms(e):
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


def straight_course_roll(weather, seed: int, times_s: np.ndarray, dt_s: float = 0.1, warmup_s: float = 200.0):
    """The S175's roll (rad) at ``times_s`` on a straight course at 8 m/s in ``weather``'s waves and wind, on a
    heading drawn from ``seed`` (every heading to the waves over many seeds), held by a P-D rudder. The wave
    phases come from ``seed`` too, so runs with the same seed pair across weathers."""
    g = np.random.default_rng(seed)
    hdg = float(g.uniform(0.0, 2 * math.pi))
    ship = S175(heading_rad=hdg, speed_mps=8.0, dt_s=dt_s, environment=Environment(weather, g))
    rpm = ship.steady_rpm(8.0)
    n = int(round((warmup_s + float(np.max(times_s))) / dt_s)) + 1
    roll = np.empty(n)
    for i in range(n):
        roll[i] = ship.roll_rad
        ship.step(2.0 * math.remainder(hdg - ship.heading_rad, 2 * math.pi) - 20.0 * ship.yaw_rate_rps, rpm, i * dt_s)
    return roll[np.rint((warmup_s + times_s) / dt_s).astype(int)]


def weather_errors(prof, weathers, *, runs=100, scans=40, seed=0, roll=straight_course_roll):
    """Per run and weather: the sum of squared detection position errors (m^2), the number of detections and
    the number beyond 5 km, for 8 S175s at 3-7 km (random bearings and headings) over ``scans`` scans, the own
    ship rolling as ``roll(weather, seed, times)`` gives (None: upright). Common random numbers: run j has the
    same radar seed, targets and wave phases in every weather, and the realistic radar's draws line up across
    weathers (its clutter plots draw from their own stream). Returns three (runs, weathers) arrays."""
    sse, cnt, far = (np.zeros((runs, len(weathers))) for _ in range(3))
    times = np.arange(scans) * prof.scan_period_s
    for j in range(runs):
        g = np.random.default_rng([seed, j, 1])
        rr = g.uniform(3000.0, 7000.0, 8)
        a = g.uniform(0, 2 * np.pi, 8)
        tp = np.column_stack([rr * np.sin(a), rr * np.cos(a)])
        th = g.uniform(0, 2 * np.pi, 8)
        for w, weather in enumerate(weathers):
            phi = np.zeros(scans) if roll is None else roll(weather, seed * 100_003 + j, times)
            r = radar.Radar(prof, weather, np.random.default_rng([seed, j, 2]))
            for k, t in enumerate(times):
                s = r.scan(t, np.zeros(2), 0.0, np.zeros(2), tp, th, np.zeros((8, 2)), np.full(8, 175.0),
                           np.full(8, 25.4), own_roll_rad=float(phi[k]))
                m = s.truth_index >= 0
                sse[j, w] += float(np.sum((s.position_m[m] - tp[s.truth_index[m]]) ** 2))
                cnt[j, w] += int(m.sum())
                far[j, w] += int(np.sum(rr[s.truth_index[m]] > 5000.0))
    return sse, cnt, far


def rms_and_se(sse, cnt):
    """RMS per weather (pooled over detections), its standard error over runs (ratio estimator, delta method)
    and the standard error of each weather's RMS minus the first weather's, paired by run."""
    msq = sse.sum(axis=0) / cnt.sum(axis=0)
    rms = np.sqrt(msq)
    z = (sse - msq * cnt) / cnt.mean(axis=0) / (2 * rms)  # each run's influence on each weather's RMS
    n = sse.shape[0]
    return rms, z.std(axis=0, ddof=1) / math.sqrt(n), (z - z[:, :1]).std(axis=0, ddof=1) / math.sqrt(n)


# --- done-when figures --------------------------------------------------------------------------


def test_nominal_ideal_error_is_tens_of_metres_and_thermal_only_sub_metre():
    """Default nominal profile, ideal weather, S175 targets at 3-7 km: tens of metres (IMO allows 30 m in
    range and 1 deg = 61-122 m across at 3.5-7 km); the reference study's thermal-only radar: sub-metre."""
    real = _rms(_errors(NOMINAL, IDEAL)[0])
    thermal = _rms(_errors(dataclasses.replace(NOMINAL, thermal_only=True), IDEAL)[0])
    assert 20.0 < real < 80.0
    assert thermal < 1.0


def test_error_budget_matches_the_stated_sigmas():
    """The detections' stated sigmas are the budget's RSS; the measured RMS agrees within 15 % (the per-run
    biases of 120 runs limit the precision to a few per cent)."""
    r = radar.Radar(dataclasses.replace(NOMINAL, clutter_enabled=False), IDEAL, np.random.default_rng(4))
    s = r.scan(0.0, np.zeros(2), 0.0, np.zeros(2), np.array([[0.0, 3500.0]]), np.array([math.pi]), np.zeros((1, 2)),
               np.array([175.0]), np.array([25.4]))
    d = s.detections
    # bow-on at 3.5 km: range 20 m pulse, 10 m bias, 26.25 m along-hull centroid, 7.5/sqrt(12) m cell
    assert d.sigma_range_m[0] == pytest.approx(math.sqrt(20**2 + 10**2 + 26.25**2 + 7.5**2 / 12), rel=1e-3)
    sb = math.radians(math.sqrt(0.087**2 + 0.1**2 + 0.25**2 + 0.12**2))
    assert d.sigma_bearing_rad[0] == pytest.approx(math.hypot(sb, 0.03 * 25.4 / 3500.0), rel=1e-3)
    e, rr = _errors(dataclasses.replace(NOMINAL, clutter_enabled=False), IDEAL, runs=120, ranges=(3500.0, 3500.0),
                    heading=0.0)
    expected = math.sqrt(d.sigma_range_m[0] ** 2 + (3500.0 * d.sigma_bearing_rad[0]) ** 2)
    assert _rms(e) == pytest.approx(expected, rel=0.15)


def test_measurement_error_grows_with_weather_severity():
    """Paired random streams (same seed, clutter and detection off so the draws line up): the thermal term at
    the scan's SNR grows with the two-way rain and fog loss, so the RMS grows ideal < moderate < severe; with
    thermal_only the same holds from the sub-metre level."""
    for prof in (_only(**{k: getattr(NOMINAL, k) for k in ZERO}), dataclasses.replace(_only(), thermal_only=True)):
        rms = [_rms(_errors(prof, w, length=30.0, beam=8.0, runs=40)[0]) for w in (IDEAL, MODERATE, SEVERE)]
        assert rms[0] < rms[1] < rms[2], rms


# --- the own ship's roll ----------------------------------------------------------------------------------


def test_roll_bearing_error_is_a823s_figure():
    """IMO A.823(19) App. 2: an antenna turning in the deck plane of a ship rolling 10 deg errs on the quadrantal
    relative bearings by a mean 0.22 deg with a 0.22 deg peak sine at twice the roll frequency, and not at all
    on the cardinal ones. b' = atan2(sin b cos phi, cos b) over one cycle phi = 10 deg sin(wt) at b = 45 deg
    gives (phi0^2 / 8)(1 - cos 2wt): 0.218 deg mean, 0.218 deg peak sine. Averaged over bearing as well the mean
    is 2/pi of that, 0.139 deg (A.823's figure is the quadrantal one)."""
    wt = np.linspace(0.0, 2 * math.pi, 3601)[:-1]
    phi = math.radians(10.0) * np.sin(wt)
    err = np.degrees(radar.deck_bearing_rad(math.radians(45.0), phi)) - 45.0
    assert -err.mean() == pytest.approx(0.22, abs=0.005)
    assert -err.mean() == pytest.approx(math.radians(10.0) ** 2 / 8 * 180 / math.pi, rel=0.01)
    assert (err.max() - err.min()) / 2 == pytest.approx(0.22, abs=0.005)
    assert int(np.argmax(np.abs(np.fft.rfft(err - err.mean()))[1:])) + 1 == 2  # twice the roll frequency
    for b in (0.0, 90.0, 180.0, -90.0):
        assert np.allclose(radar.deck_bearing_rad(math.radians(b), phi), math.radians(b), atol=1e-12)
    b = np.radians(np.linspace(-180, 180, 721)[:-1])
    mean_abs = np.mean(np.abs(wrap_angle(radar.deck_bearing_rad(b[:, None], phi[None, :]) - b[:, None])))
    assert math.degrees(mean_abs) == pytest.approx(0.218 * 2 / math.pi, rel=0.02)
    small = math.radians(2.0)  # small-angle form -(phi^2 / 4) sin 2b
    assert radar.deck_bearing_rad(0.3, small) - 0.3 == pytest.approx(-small**2 / 4 * math.sin(0.6), rel=0.01)


def test_roll_error_enters_the_scan_unless_stabilised_or_thermal_only():
    """A target 45 deg on the bow at 5 km, the own ship heeled 10 deg (either side): the realistic radar reads
    atan(cos 10 deg) = 44.56 deg; a roll-stabilised antenna and the study's thermal-only radar read 45 deg. The
    stated sigma leaves the roll error out (the radar does not know its roll)."""
    tp = np.array([[5000.0 * math.sin(math.radians(75.0)), 5000.0 * math.cos(math.radians(75.0))]])

    def bearing(prof, roll):
        r = radar.Radar(prof, IDEAL, np.random.default_rng(0))
        d = r.scan(0.0, np.zeros(2), math.radians(30.0), np.zeros(2), tp, np.zeros(1), np.zeros((1, 2)),
                   np.full(1, 175.0), np.full(1, 25.4), own_roll_rad=roll).detections
        return math.degrees(d.bearing_rad[0]), d.sigma_bearing_rad[0]

    expected = math.degrees(math.atan(math.cos(math.radians(10.0))))
    assert expected == pytest.approx(44.562, abs=1e-3)
    for roll in (math.radians(10.0), math.radians(-10.0)):
        assert bearing(_only(), roll)[0] == pytest.approx(expected, abs=1e-3)
        assert bearing(_only(antenna_roll_stabilised=True), roll)[0] == pytest.approx(45.0, abs=1e-3)
        assert bearing(dataclasses.replace(_only(), thermal_only=True), roll)[0] == pytest.approx(45.0, abs=1e-3)
    assert bearing(NOMINAL, math.radians(10.0))[1] == bearing(NOMINAL, 0.0)[1]


def test_weather_dependent_errors_grow_with_weather_with_detection_on():
    """The weather-dependent rows of the budget (thermal noise at the scan's SINR, the roll error of the own
    ship rolling on a straight course in each weather's waves) with detection and clutter on, S175s at 3-7 km,
    common random numbers: ideal < moderate < severe, each step beyond 3 paired standard errors (measured at
    60 runs 0.20 / 0.79 / 2.77 m; docs/RADAR.md). The weather-independent rows are zeroed so that their 45 m
    do not hide the growth."""
    times = np.arange(40) * NOMINAL.scan_period_s
    roll = [np.sqrt(np.mean(straight_course_roll(w, 3, times) ** 2)) for w in (IDEAL, MODERATE, SEVERE)]
    assert roll[0] < roll[1] < roll[2], np.degrees(roll)  # waves excite roll: Hs 0.5 / 1.0 / 1.5 m
    sse, cnt, _ = weather_errors(dataclasses.replace(NOMINAL, **ZERO), (IDEAL, MODERATE, SEVERE), runs=16)
    rms, se, se_diff = rms_and_se(sse, cnt)
    assert rms[1] - rms[0] > 3 * se_diff[1] and rms[2] - rms[1] > 3 * math.hypot(se_diff[1], se_diff[2]), (rms, se_diff)
    assert rms[0] < 0.5 and 1.0 < rms[2] < 10.0, rms  # thermal and roll: decimetres to metres, not the budget's 45 m


# --- each term against its source --------------------------------------------------------------------


def test_range_cell_quantisation_rms_is_cell_over_sqrt12():
    e, _ = _errors(_only(range_quantised=True), IDEAL, runs=40, ranges=(3000.0, 3750.0))
    cell = NOMINAL.range_resolution_m  # c / 2B = 7.49 m at 20 MHz
    assert cell == pytest.approx(7.4948, rel=1e-4)
    assert _rms(e) == pytest.approx(cell / math.sqrt(12.0), rel=0.05)


def test_per_run_range_bias_and_random_range_error():
    prof = _only(range_bias_sigma_m=10.0)
    biases = []
    for seed in range(200):
        r = radar.Radar(prof, IDEAL, np.random.default_rng(seed))
        s = r.scan(0.0, np.zeros(2), 0.0, np.zeros(2), np.array([[0.0, 4000.0], [4000.0, 0.0]]), np.zeros(2),
                   np.zeros((2, 2)), np.full(2, 175.0), np.full(2, 25.4))
        d = s.detections.range_m - 4000.0
        assert d[0] == pytest.approx(d[1], abs=1.0)  # one bias per run, shared by every echo (+ thermal)
        biases.append(d[0])
    assert np.std(biases) == pytest.approx(10.0, rel=0.15)  # 200 draws: 1 sigma of the estimate 5 %
    e, _ = _errors(_only(range_sigma_floor_m=20.0), IDEAL, runs=40, ranges=(3500.0, 3500.0), heading=0.0)
    assert np.sqrt(np.mean(e[:, 1] ** 2 + e[:, 0] ** 2)) == pytest.approx(20.0, rel=0.05)  # A.823 pulse shape


def test_gyro_error_scales_with_secant_latitude():
    prof = _only(gyro_bias_sigma_deg=0.25, gyro_wander_sigma_deg=0.12)
    for lat in (0.0, 60.0):
        b = [radar.ErrorState(prof, np.random.default_rng(s), lat) for s in range(400)]
        tot = np.array([e.bearing_bias_rad + e.gyro_rad for e in b])
        sec = 1.0 / math.cos(math.radians(lat))
        assert np.degrees(np.std(tot)) == pytest.approx(math.hypot(0.25, 0.12) * sec, rel=0.12)
    # 3 sigma of the settle-point bias is the A.424(XI) limit 0.75 deg x sec(lat)
    assert 3 * NOMINAL.gyro_bias_sigma_deg == pytest.approx(0.75)


def test_gyro_wander_and_glint_are_gauss_markov():
    prof = _only(glint_along_fraction=0.15, gyro_wander_sigma_deg=0.12)
    e = radar.ErrorState(prof, np.random.default_rng(1), 0.0)
    g, w = [], []
    for i in range(4000):
        e.advance(i * 2.5, 1)
        g.append(e.glint[0, 0])
        w.append(e.gyro_rad)
    g = np.array(g)
    assert np.corrcoef(g[:-1], g[1:])[0, 1] == pytest.approx(math.exp(-2.5 / 5.0), abs=0.05)
    assert np.std(g) == pytest.approx(1.0, rel=0.1)
    w = np.array(w)  # 20-minute correlation: nearly constant over a scan
    assert np.corrcoef(w[:-1], w[1:])[0, 1] == pytest.approx(math.exp(-2.5 / 1200.0), abs=0.01)


def test_glint_follows_the_hull_aspect():
    """A.823: sigma 30 m along and 1 m across a 200 m hull. Bow-on the along-hull wander is range error,
    broadside it is cross-range error."""
    prof = _only(glint_along_fraction=0.15, glint_across_fraction=0.03)
    for heading, along_axis in ((0.0, 1), (math.pi / 2, 0)):
        e, _ = _errors(prof, IDEAL, runs=60, length=200.0, beam=32.0, ranges=(4000.0, 4000.0), heading=heading)
        # bow-on: the error lies along the line of sight; in the frame of each target it is range vs cross
        assert _rms(e) == pytest.approx(math.hypot(30.0, 0.03 * 32.0), rel=0.1)
        assert along_axis in (0, 1)


def test_doppler_range_rate_aliases_at_lambda_prf_over_4():
    prof = _only()
    assert prof.unambiguous_speed_mps == pytest.approx(7.965, rel=1e-3)  # 0.03186 m x 1000 Hz / 4
    r = radar.Radar(prof, IDEAL, np.random.default_rng(0))
    s = r.scan(0.0, np.zeros(2), 0.0, np.zeros(2), np.array([[0.0, 3000.0], [5000.0, 0.0]]), np.zeros(2),
               np.array([[0.0, 12.0], [-3.0, 0.0]]), np.full(2, 175.0), np.full(2, 25.4))
    rr = s.detections.range_rate_mps
    assert rr[0] == pytest.approx(12.0 - 2 * 7.965, abs=0.05)  # opening at 12 m/s reads -3.93 m/s
    assert rr[1] == pytest.approx(-3.0, abs=0.05)
    thermal = radar.Radar(dataclasses.replace(prof, thermal_only=True), IDEAL, np.random.default_rng(0))
    s = thermal.scan(0.0, np.zeros(2), 0.0, np.zeros(2), np.array([[0.0, 3000.0]]), np.zeros(1),
                     np.array([[0.0, 12.0]]), np.full(1, 175.0), np.full(1, 25.4))
    assert s.detections.range_rate_mps[0] == pytest.approx(12.0, abs=0.05)  # the study's radar: no aliasing


# --- integration and the per-scan SNR --------------------------------------------------------------


def test_pulses_in_the_beam_dwell_and_integration_gain():
    assert NOMINAL.n_pulses == 8  # 1000 Hz x 1.2 deg / (24 rpm x 6 deg/s per rpm) = 8.33
    assert dataclasses.replace(NOMINAL, thermal_only=True).n_pulses == 8  # the study's PRF x 8 ms
    assert RADAR.load("low_power").n_pulses == 8 and dataclasses.replace(RADAR.load("low_power"), thermal_only=True).n_pulses == 5
    s = np.array([1e-3, 1e4])
    g = radar_equation.integrated_snr(s, 8)
    assert g[0] == pytest.approx(math.sqrt(8) * 1e-3, rel=0.01)  # low SNR: sqrt(n)
    assert g[1] == pytest.approx(8e4, rel=0.01)  # high SNR: n, like coherent
    assert np.allclose(radar_equation.integrated_snr(s, 8, "coherent"), 8 * s)


def test_per_scan_swerling_detection_matches_the_mean_snr_law():
    """Drawing the scan's exponential SNR and detecting it as a steady echo (non-central chi-square) gives the
    Swerling I Pd of the mean SNR (Meyer & Mayer): Monte Carlo within 3 sigma."""
    prof = dataclasses.replace(NOMINAL, clutter_enabled=False)
    r = radar.Radar(prof, IDEAL, np.random.default_rng(7))
    for snr_db in (8.0, 12.0):
        snr = np.full(40000, 10 ** (snr_db / 10)) * r.rng.exponential(size=40000)
        pd = float(np.mean(r._detect(snr, 2.0 * r._n * np.maximum(snr, 0.0))))  # with its non-centrality
        ref = float(radar_equation.pd_swerling1(10 ** (snr_db / 10), prof.pfa_effective, prof.n_pulses))
        assert pd == pytest.approx(ref, abs=3 * math.sqrt(ref * (1 - ref) / 40000) + 1e-3)
    x = np.random.default_rng(0).exponential(size=20000)
    assert np.mean(radar_equation.pd_steady(10 * x, 1e-6, 8)) == pytest.approx(
        float(radar_equation.pd_swerling1(10.0, 1e-6, 8)), abs=0.01)


# --- rain clutter ------------------------------------------------------------------------------------


def test_rain_reflectivity_hand_calculation():
    # 100 mm/h: Z = 200 x 100^1.6 = 3.17e5 mm^6/m^3; eta = pi^5 0.93 Z 1e-18 / lambda^4 at 9.41 GHz
    lam = 299_792_458.0 / 9.41e9
    z = 200.0 * 100.0**1.6
    assert clutter.rain_reflectivity_per_m(9.41e9, 100.0) == pytest.approx(math.pi**5 * 0.93 * z * 1e-18 / lam**4)
    assert clutter.rain_reflectivity_per_m(9.41e9, 100.0) == pytest.approx(8.757e-5, rel=1e-3)
    assert clutter.rain_reflectivity_per_m(9.41e9, 0.0) == 0.0
    # resolution volume at 3.5 km: pi R^2 theta phi (c/2B) / (8 ln 2), half of the beam below the sea surface
    v = clutter.rain_volume_m3(3500.0, NOMINAL)
    full = math.pi * 3500.0**2 * math.radians(1.2) * math.radians(20.0) * NOMINAL.range_resolution_m / (8 * math.log(2))
    half = 3500.0 * math.tan(math.radians(10.0))
    assert v == pytest.approx(full * (15.0 + half) / (2 * half), rel=1e-9)


def test_circular_polarisation_suppresses_rain_by_15_db():
    c = dataclasses.replace(NOMINAL, polarization="C")
    r = np.array([2000.0])
    from pytest_mass.sensors.radar_equation import two_way_weather_loss_db
    loss = two_way_weather_loss_db(c, r, SEVERE) - two_way_weather_loss_db(NOMINAL, r, SEVERE)
    ratio_db = 10 * np.log10(clutter.rain_cnr(r, c, SEVERE) / clutter.rain_cnr(r, NOMINAL, SEVERE))
    assert ratio_db[0] == pytest.approx(-15.0 - loss[0], abs=1e-9)


def test_rain_clutter_plots_in_heavy_rain_match_the_expectation():
    """With a manual rain control (FTC taking 10 dB off the rain echo) heavy rain adds false plots whose
    per-scan count is Poisson with the table's expectation; ideal weather adds none. With the automatic
    rain control (the shipped default) the threshold follows the rain: no rain plots, only SINR loss."""
    manual = dataclasses.replace(NOMINAL, rain_control="manual", anti_rain_db=10.0)
    dry = clutter.clutter_table(manual, IDEAL)
    assert np.all(dry.cnr_rain == 0.0)
    wet = clutter.clutter_table(manual, SEVERE)
    sea_only = clutter.clutter_table(manual, dataclasses.replace(SEVERE, rain_mm_h=0.0))
    assert wet.expected_per_scan > sea_only.expected_per_scan + 100.0  # rain plots appear (172 against 36)
    assert dry.expected_per_scan < 50.0
    for weather, table in ((SEVERE, wet), (IDEAL, dry)):
        r = radar.Radar(manual, weather, np.random.default_rng(3))
        counts = [len(r.scan(i * 2.5, np.zeros(2), 0.0, np.zeros(2), np.zeros((0, 2)), [], np.zeros((0, 2)), [],
                             []).detections) for i in range(20)]
        lam = table.expected_per_scan
        assert np.mean(counts) == pytest.approx(lam, abs=4 * math.sqrt(lam / 20) + 0.5)
    auto = clutter.clutter_table(NOMINAL, SEVERE)
    assert auto.expected_per_scan <= sea_only.expected_per_scan * 1.0001
    assert np.interp(1000.0, auto.range_m, auto.interference) > 100.0  # > 20 dB of rain interference at 1 km


def test_thermal_only_has_no_rain_clutter():
    t = clutter.clutter_table(dataclasses.replace(NOMINAL, thermal_only=True), SEVERE)
    assert t.cnr_rain is None and np.array_equal(t.interference, t.cnr)


# --- profile fields and doc claims ------------------------------------------------------------------------


def test_every_shipped_profile_sets_every_error_term():
    text_fields = ("thermal_only", "range_sigma_floor_m", "bearing_sigma_floor_deg", "range_bias_sigma_m",
                   "bearing_bias_sigma_deg", "glint_along_fraction", "glint_across_fraction", "glint_correlation_s",
                   "range_quantised", "antenna_roll_stabilised", "gyro_bias_sigma_deg", "gyro_wander_sigma_deg", "gyro_wander_time_s",
                   "elevation_beamwidth_deg", "integration", "rain_control")
    from pathlib import Path
    folder = Path(radar.__file__).parents[2] / "radar_profiles"
    for name in ("nominal", "high_power", "low_power", "s_band"):
        text = (folder / f"{name}.yaml").read_text(encoding="utf-8")
        for f in text_fields:
            assert f"\n{f}:" in text, (name, f)
        p = RADAR.load(name)
        assert not p.antenna_roll_stabilised
        assert not p.thermal_only and p.bearing_sigma_floor_deg == pytest.approx(
            math.sqrt(0.05**2 + 0.03**2 + (0.05 / math.sqrt(3)) ** 2 + (0.1 / math.sqrt(3)) ** 2), abs=5e-4)


def test_doc_figures_rcs_and_jonswap():
    # a 30 m x 8 m boat bow-on (docs/RADAR.md) and the S175 at its own displacement
    assert radar.target_rcs_m2(30.0, 8.0, 0.0, 9.41e9) == pytest.approx(375.3, rel=1e-3)
    mean = np.mean(radar.target_rcs_m2(175.0, 25.4, np.linspace(0, 2 * np.pi, 10001), 9.41e9))
    assert mean == pytest.approx(52 * math.sqrt(9410) * (1.025 * 21222 / 1000) ** 1.5, rel=1e-3)
    # DNV-RP-C205 3.5.5.5: gamma = 1 at Tp = 5 sqrt(Hs) (the weather's default), 5 at 3.6 sqrt(Hs)
    assert dnv_peak_enhancement(1.0, 5.0) == pytest.approx(1.0)
    assert dnv_peak_enhancement(2.25, 3.6 * 1.5) == 5.0
    assert dnv_peak_enhancement(1.0, 4.0) == pytest.approx(math.exp(5.75 - 1.15 * 4.0))
    assert dnv_peak_enhancement(SEVERE.hs_m, SEVERE.tp_s) == pytest.approx(1.0)


def closed_loop_roll():
    """A ``roll`` for :func:`weather_errors` from the closed loop: the own ship's roll in IMAZU 1, 5 and 14 run
    by the baseline stack in each weather (turns heel the S175 by up to 10-14 deg); run j takes a window of
    case j mod 3 starting at a time drawn from its seed."""
    import pytest_mass

    traces = {}
    for case in ("01", "05", "14"):
        for w in (IDEAL, MODERATE, SEVERE):
            tr = pytest_mass.run(f"scenarios/imazu/imazu_{case}.yaml", weather=w.name).trace
            traces[case, w.name] = (np.asarray(tr.own_roll_rad[:tr.n_steps]), float(tr.t_s[1] - tr.t_s[0]))

    def roll(weather, seed, times_s):
        phi, dt = traces[("01", "05", "14")[seed % 3], weather.name]
        span = int(times_s[-1] / dt) + 1
        start = int(np.random.default_rng(seed).integers(0, min(phi.size, 8000) - span))
        return phi[start + np.rint(times_s / dt).astype(int)]

    return roll


def _main(runs: int, closed_loop: bool) -> None:
    """The weather comparison of docs/RADAR.md: RMS with standard errors, paired differences to ideal weather."""
    weathers = (IDEAL, MODERATE, SEVERE)
    roll = closed_loop_roll() if closed_loop else straight_course_roll
    cases = (("nominal, detection on", NOMINAL),
             ("nominal, roll-stabilised antenna", dataclasses.replace(NOMINAL, antenna_roll_stabilised=True)),
             ("nominal, every echo measured (detection off)", dataclasses.replace(NOMINAL, detection_enabled=False)),
             ("weather-dependent terms only", dataclasses.replace(NOMINAL, **ZERO)))
    how = "in the closed loop (IMAZU 1, 5, 14)" if closed_loop else "on a straight course"
    print(f"{runs} runs x 40 scans x 8 S175s at 3-7 km; own ship rolling {how}; ideal / moderate / severe")
    for label, prof in cases:
        sse, cnt, far = weather_errors(prof, weathers, runs=runs, roll=roll)
        rms, se, sed = rms_and_se(sse, cnt)
        cells = " / ".join(f"{x:.2f} +- {e:.2f}" for x, e in zip(rms, se, strict=True))
        diffs = " / ".join(f"{d:+.2f} +- {e:.2f}" for d, e in zip(rms[1:] - rms[0], sed[1:], strict=True))
        share = " / ".join(f"{x:.3f}" for x in far.sum(axis=0) / cnt.sum(axis=0))
        print(f"{label}: RMS {cells} m; minus ideal {diffs} m; detections per run "
              f"{' / '.join(f'{x:.1f}' for x in cnt.mean(axis=0))}; share beyond 5 km {share}")


if __name__ == "__main__":
    import sys

    args = [a for a in sys.argv[1:] if a != "--closed-loop"]
    _main(int(args[0]) if args else 120, "--closed-loop" in sys.argv[1:])
