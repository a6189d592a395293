"""The AIS receiver's schedule kernel and merged draws (pytest_mass/sensors/ais_kernels.py, sensors/ais.py) equal the
NumPy formulation they replaced, bit for bit (issue 19).

The reference below is the former ``AisSimulator._schedule`` (ITU-R M.1371-5 Annex 1 Table 1 intervals,
a shorter interval bringing the next report forward, the restart when more than one interval late), run
side by side with the kernel on random targets whose speeds sit on and around the table's band edges
(2, 3, 14, 23 kn) and whose rates of turn sit around the 10 deg/min threshold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pytest_mass.sensors.ais import KN_MPS, class_a_interval_s, class_b_cs_interval_s
from pytest_mass.sensors.ais_kernels import schedule


def _reference_intervals(speeds, yaw, class_a, enabled, anchored, thr):
    sog_kn = speeds / KN_MPS
    turning = np.abs(np.degrees(yaw) * 60.0) > thr
    out = np.where(class_a, class_a_interval_s(sog_kn, turning, anchored), class_b_cs_interval_s(sog_kn))
    return np.where(enabled, out, math.inf)


def _reference_schedule(t, speeds, yaw, class_a, enabled, anchored, thr, last, nxt, check_s):
    interval = _reference_intervals(speeds, yaw, class_a, enabled, anchored, thr)
    nxt = np.where(enabled, np.minimum(nxt, last + interval), math.inf)
    due = np.flatnonzero(enabled & (t >= nxt))
    if due.size:
        last[due] = nxt[due]
        step = nxt[due] + interval[due]
        behind = step <= t
        last[due[behind]] = t
        nxt[due] = np.where(behind, t + interval[due], step)
    return due, nxt, min(float(np.min(nxt)), t + check_s), interval


def _speeds(rng: np.random.Generator, k: int) -> np.ndarray:
    edges_kn = np.array([0.0, 2.0, 3.0, 14.0, 23.0, 30.0])
    kn = rng.choice(edges_kn, k) * (1.0 + rng.choice([-1e-16, 0.0, 1e-16, -0.05, 0.05], k))
    return np.where(rng.random(k) < 0.3, rng.uniform(0.0, 15.0, k), kn * KN_MPS)


@pytest.mark.parametrize("seed", range(8))
def test_schedule_kernel_equals_the_numpy_schedule(seed: int) -> None:
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 80))
    class_a = rng.random(k) < 0.6
    enabled = rng.random(k) < 0.9
    anchored = rng.random(k) < 0.2
    thr = 10.0
    last = np.where(enabled, -rng.uniform(0.0, 30.0, k), math.nan)
    nxt = np.where(enabled, last + 10.0, math.inf)
    last_k, next_k, interval_k = last.copy(), nxt.copy(), np.zeros(k)
    speeds = _speeds(rng, k)
    yaw = np.zeros(k)
    t = 0.0
    for _ in range(400):
        t += float(rng.choice([0.1, 0.1, 1.0, 45.0]))
        if rng.random() < 0.2:
            j = int(rng.integers(0, k))
            speeds[j] = _speeds(rng, 1)[0]
            yaw[j] = math.radians(float(rng.choice([0.0, 10.0, -10.0, 12.0, 9.0]))) / 60.0 * float(
                rng.choice([1.0, 1.0 + 1e-15, 1.0 - 1e-15]))
        due, nxt, earliest, interval = _reference_schedule(t, speeds, yaw, class_a, enabled, anchored, thr, last, nxt, 1.0)
        bias_t = np.where(np.random.default_rng(int(t * 10)).random(k) < 0.5, np.nan, t - 5.0)
        sent = np.zeros(k, np.int64)
        due_k, earliest_k, decay_k = schedule(t, speeds, yaw, class_a, enabled, anchored, thr, last_k, next_k,
                                              interval_k, 1.0, bias_t, 600.0, sent)
        assert decay_k.tolist() == [-(0.0 if b != b else t - b) / 600.0 for b in bias_t[due_k].tolist()]
        assert sent.tolist() == [int(j in set(due_k.tolist())) for j in range(k)]
        assert due_k.tolist() == due.tolist() and earliest_k == earliest
        assert np.array_equal(last_k, last, equal_nan=True) and np.array_equal(next_k, nxt)
        assert np.array_equal(interval_k, interval)


def test_merged_draws_equal_the_separate_draws() -> None:
    """``AisSimulator._transmit`` draws its noise in two generator calls; these give the numbers of the former
    six calls (normal x 4, random, uniform) from the same stream."""
    for n in (1, 2, 7):
        a, b = np.random.default_rng(n), np.random.default_rng(n)
        sep = [a.normal(0.0, 3.0, (n, 2)), a.normal(0.0, 1.5, (n, 2)), a.normal(0.0, 0.05, (n, 2)), a.normal(0.0, 0.5, n),
               a.random(n) < 0.05, a.uniform(0.2, 1.0, n)]
        z, u = b.standard_normal(7 * n).tolist(), b.random(2 * n).tolist()
        assert sep[0].ravel().tolist() == [0.0 + 3.0 * v for v in z[: 2 * n]]
        assert sep[1].ravel().tolist() == [0.0 + 1.5 * v for v in z[2 * n: 4 * n]]
        assert sep[2].ravel().tolist() == [0.0 + 0.05 * v for v in z[4 * n: 6 * n]]
        assert sep[3].tolist() == [0.0 + 0.5 * v for v in z[6 * n:]]
        assert sep[4].tolist() == [v < 0.05 for v in u[:n]]
        assert sep[5].tolist() == [0.2 + (1.0 - 0.2) * v for v in u[n:]]
        assert a.random() == b.random()


# --- the transmissions' kernel against the per-target float loop it replaced (issue 19) ----------------------

from pytest_mass.interfaces import AisReport, wrap_angle  # noqa: E402
from pytest_mass.sensors.ais import (  # noqa: E402
    AisParams,
    AisReception,
    AisSimulator,
    AisTransponder,
    _quantised_deg,
    _quantised_rot,
)
from pytest_mass.world.geo import LocalFrame  # noqa: E402


def _former_transmit(self, t: float, due: np.ndarray, positions_m, headings_rad, speeds_mps, yaw_rates_rad_s,
              own_position_m, courses_rad) -> None:
    """``AisSimulator._transmit`` before issue 19's session 5, verbatim. The due targets' fixes and transmissions; the heard ones join the pending reports.

    Per target: the GNSS bias ``b = a b + sqrt(1 - a^2) w`` with ``a = exp(-dt / tau)``, the antenna
    position ``p + f_fwd [sin h, cos h] + f_stbd [cos h, -sin h] + b + noise``, the GNSS velocity
    ``sog [sin cog, cos cog] + noise`` and the gyro heading with noise. The random draws are one
    vector per kind for all due targets, in that order, then the slot losses and latencies; the
    arithmetic is in floats per target, with NumPy's own exp/hypot/arctan2 (whose last bits can
    differ from ``math``'s), so it matches the former array code bit for bit at a fraction of its
    per-call cost (issue 19: one or two targets are due per call). The draws come from two generator
    calls (the same numbers from the same stream).
    """
    p, rng, n = self.params, self._rng, due.size
    self.transmitted[due] += 1
    # the draws of normal(0, sigma, (n, 2)) x 3, normal(0, sigma, n), random(n), uniform(lo, hi, n) in that
    # order, in two calls: Generator.normal is 0.0 + sigma * standard_normal and uniform lo + (hi - lo) * random,
    # element by element from the same stream
    z = rng.standard_normal(7 * n).tolist()
    u = rng.random(2 * n).tolist()
    s_b, s_p, s_v, s_h = p.gnss_bias_sigma_m, p.gnss_noise_sigma_m, p.velocity_sigma_mps, p.heading_sigma_deg
    w_bias = [(0.0 + s_b * z[2 * j], 0.0 + s_b * z[2 * j + 1]) for j in range(n)]
    w_pos = [(0.0 + s_p * z[2 * n + 2 * j], 0.0 + s_p * z[2 * n + 2 * j + 1]) for j in range(n)]
    w_vel = [(0.0 + s_v * z[4 * n + 2 * j], 0.0 + s_v * z[4 * n + 2 * j + 1]) for j in range(n)]
    w_hdg = [0.0 + s_h * z[6 * n + j] for j in range(n)]
    lost = [u[j] < p.slot_loss_prob for j in range(n)]
    lat_lo, lat_range = p.latency_min_s, p.latency_max_s - p.latency_min_s
    latency = [lat_lo + lat_range * u[n + j] for j in range(n)]
    own_e, own_n = float(own_position_m[0]), float(own_position_m[1])
    tau, bias, bias_t = p.gnss_bias_tau_s, self._bias_m, self._bias_t_s
    utc_second = int(math.floor(t + p.utc_offset_s)) % 60
    for j, i in enumerate(due.tolist()):
        # GNSS bias: first-order Gauss-Markov, exact discretisation over the time since the last fix
        t_last = float(bias_t[i])
        a = float(np.exp(-(0.0 if t_last != t_last else t - t_last) / tau))
        s = math.sqrt(1.0 - a * a)
        be = a * float(bias[i, 0]) + s * w_bias[j][0]
        bn = a * float(bias[i, 1]) + s * w_bias[j][1]
        bias[i, 0], bias[i, 1], bias_t[i] = be, bn, t
        hdg = float(headings_rad[i])
        sh, ch = math.sin(hdg), math.cos(hdg)
        off_f, off_s = float(self._offset_m[i, 0]), float(self._offset_m[i, 1])
        pe, pn = float(positions_m[i][0]), float(positions_m[i][1])
        east = pe + off_f * sh + off_s * ch + be + w_pos[j][0]
        north = pn + off_f * ch + off_s * -sh + bn + w_pos[j][1]
        cog = hdg if courses_rad is None else float(courses_rad[i])
        spd = float(speeds_mps[i])
        ve = spd * math.sin(cog) + w_vel[j][0]
        vn = spd * math.cos(cog) + w_vel[j][1]
        if lost[j] or float(np.hypot(pe - own_e, pn - own_n)) > self._range_m[i]:
            continue
        sog_kn = float(np.hypot(ve, vn)) / KN_MPS
        # (a float's wrap_angle maps a rounded-up 2 pi to 0 where an array's keeps it: equal once quantised)
        cog_deg = math.degrees(wrap_angle(float(np.arctan2(ve, vn)), 0.0))
        hdg_deg = math.degrees(wrap_angle(hdg + math.radians(w_hdg[j]), 0.0))
        tr = self.transponders[i]
        class_a = tr.ais_class == "class_a"
        lon, lat = self._to_lonlat_point(east, north)  # only for the reports we hear
        self._pending.append(AisReception(AisReport(
            t_tx_s=t, t_rx_s=t + latency[j], mmsi=int(tr.mmsi), ais_class=tr.ais_class,
            msg_type=1 if class_a else 18, nav_status=int(tr.nav_status) if class_a else 15,
            lat_deg=_quantised_deg(lat), lon_deg=_quantised_deg(lon), east_m=east, north_m=north,
            sog_kn=min(float(round(sog_kn * 10.0)), 1022.0) / 10.0,
            cog_deg=float(round(cog_deg * 10.0)) % 3600.0 / 10.0,
            heading_deg=float(round(hdg_deg)) % 360.0 if tr.sends_heading else math.nan,
            rot_deg_min=_quantised_rot(math.degrees(float(yaw_rates_rad_s[i])) * 60.0) if class_a else math.nan),
            i, utc_second))
    self._pending.sort(key=lambda r: r.report.t_rx_s)


class _FormerAis(AisSimulator):
    _transmit = _former_transmit

    def __init__(self, transponders, geo, rng, params=None):
        super().__init__(transponders, geo, rng, params)
        # the frame's own point conversion (a user's callable: the receiver's one-point wrapper of it)
        self._to_lonlat_point = geo.to_lonlat_point if isinstance(geo, LocalFrame) else self._to_lonlat_point

    def _schedule(self, t, positions_m, headings_rad, speeds_mps, yaw_rates_rad_s, own_position_m, courses_rad):
        """The schedule (its kernel, tested above; a scratch count and decay) and then the former transmission."""
        speeds, yaw_rates = np.asarray(speeds_mps, dtype=float), np.asarray(yaw_rates_rad_s, dtype=float)
        if not self._phased:
            self._phased = True
            interval = self.intervals_s(speeds, yaw_rates)
            first = self._enabled & np.isnan(self._last_s)
            if first.any():
                self._last_s[first] = t - self._rng.uniform(0.0, 1.0, size=int(first.sum())) * interval[first]
                self._next_s[first] = self._last_s[first] + interval[first]
        due, self._earliest_s, _ = schedule(t, speeds, yaw_rates, self._class_a, self._enabled, self._anchored,
                                            self.params.turn_threshold_deg_min, self._last_s, self._next_s,
                                            self._interval_s, self.params.schedule_check_s, self._bias_t_s.copy(),
                                            self.params.gnss_bias_tau_s, np.zeros_like(self.transmitted))
        if due.size:
            self._transmit(t, due, positions_m, headings_rad, speeds_mps, yaw_rates_rad_s, own_position_m,
                           courses_rad)


@pytest.mark.parametrize(("seed", "origin", "user_geo"), [*((s, (29.3, -94.8), False) for s in range(5)),
                                                        (5, (0.0, 0.0), False), (6, (0.0, 0.0), True),
                                                        (7, (-33.9, 151.2), True)])
def test_transmission_kernel_is_the_former_float_loop(seed: int, origin: tuple[float, float], user_geo: bool) -> None:
    """Random traffic (class A and B and off, anchored, antenna offsets, turning and accelerating, some beyond VHF
    range, latencies overlapping): every received report and the generators, biases and counts equal the former
    loop's, bit for bit; also about the origin (0, 0), where latitudes and longitudes round to zero from both
    sides (a rounded -0.0 must be 0.0 as Python's ``float(round(x))`` gives), and with a user's lon/lat callable
    (converted per report in Python, not in the reports' kernel)."""
    g = np.random.default_rng(seed)
    k = int(g.integers(1, 25))
    tx = [AisTransponder(211_000_000 + j, str(g.choice(["class_a", "class_a", "class_b", "none"])),
                         int(g.choice([0, 0, 1, 5])), None if g.random() < 0.7 else bool(g.random() < 0.5),
                         (float(g.normal(0, 20)), float(g.normal(0, 5)))) for j in range(k)]
    params = AisParams(slot_loss_prob=0.2, latency_max_s=3.0)
    frame = LocalFrame(*origin)
    geo = frame.to_lonlat if user_geo else frame
    new = AisSimulator(tx, geo, np.random.default_rng(seed), params)
    old = _FormerAis(tx, geo, np.random.default_rng(seed), params)
    pos0 = g.normal(0.0, 1.0, (k, 2)) * g.choice([0.05, 100.0, 5000.0, 40000.0], (k, 1))
    hdg0, yaw = g.uniform(0, 2 * np.pi, k), g.normal(0.0, 0.01, k)
    spd0 = g.uniform(0.0, 14.0, k)
    own = g.normal(0.0, 100.0, 2)
    for n in range(1500):
        t = n * 0.1
        hdg = hdg0 + yaw * t
        spd = spd0 + 0.02 * t * (np.arange(k) % 3 == 0)
        pos = pos0 + t * np.column_stack([spd * np.sin(hdg), spd * np.cos(hdg)])
        courses = None if n % 2 else hdg + 0.01
        a = new.step(t, pos, hdg, spd, yaw, own, courses)
        b = old.step(t, pos, hdg, spd, yaw, own, courses)
        assert [repr(x) for x in a] == [repr(x) for x in b]
    assert new._rng.bit_generator.state == old._rng.bit_generator.state
    assert np.array_equal(new._bias_m, old._bias_m) and np.array_equal(new._bias_t_s, old._bias_t_s, equal_nan=True)
    assert np.array_equal(new.transmitted, old.transmitted) and new.transmitted.sum() > 0


def _tm_inverse_math(x_m: float, y_m: float) -> tuple[float, float]:
    """The former ``geo._tm_inverse(x, y, math)``: one point in CPython's ``math`` (the oracle of the
    compiled ``geo.lonlat_point``)."""
    from pytest_mass.world.geo import _A_M, _BETA, _E

    xi, eta = y_m / _A_M, x_m / _A_M
    xi_p, eta_p = xi, eta
    for j, b in enumerate(_BETA, start=1):
        xi_p = xi_p - b * math.sin(2 * j * xi) * math.cosh(2 * j * eta)
        eta_p = eta_p - b * math.cos(2 * j * xi) * math.sinh(2 * j * eta)
    sinh_eta, cos_xi = math.sinh(eta_p), math.cos(xi_p)
    tau_p = math.sin(xi_p) / math.sqrt(sinh_eta**2 + cos_xi**2)
    dlon = math.atan2(sinh_eta, cos_xi)
    tau, e2 = tau_p, _E * _E
    for _ in range(4):
        s = math.sqrt(1.0 + tau * tau)
        sig = math.sinh(_E * math.atanh(_E * tau / s))
        tau_i = tau * math.sqrt(1.0 + sig * sig) - sig * s
        dtau = (tau_p - tau_i) / math.sqrt(1.0 + tau_i * tau_i) * (1.0 + (1.0 - e2) * tau * tau) / ((1.0 - e2) * s)
        tau = tau + dtau
    return math.atan(tau), dlon


@pytest.mark.parametrize("origin", [(35.0, 139.0), (29.3, -94.8), (33.7, -118.2), (-33.9, 18.4), (62.0, 5.0), (0.0, 0.0)])
def test_compiled_point_conversion_is_the_math_form(origin) -> None:
    """The frame's compiled one-point lon/lat (geo.lonlat_point, which the AIS reports use) equals the former
    ``math`` form bit for bit, near the origin and 40 km out (libm's functions and pow in both)."""
    from pytest_mass.sensors.ais import _lonlat_point_fn

    frame = LocalFrame(*origin)
    point = _lonlat_point_fn(frame)
    g = np.random.default_rng(int(abs(origin[0]) * 10 + abs(origin[1])))
    pts = g.normal(0.0, 1.0, (20000, 2)) * g.choice([1.0, 100.0, 5000.0, 40000.0], (20000, 1))
    got = [point(e, n) for e, n in pts.tolist()]
    ref = []
    for e, n in pts.tolist():
        lat, dlon = _tm_inverse_math(e, n + frame._y0_m)
        ref.append((math.degrees(dlon + frame._lon0_rad), math.degrees(lat)))
    assert [(a.hex(), b.hex()) for a, b in got] == [(a.hex(), b.hex()) for a, b in ref]


def _former_report_values(t, i, east, north, sog_kn, cog, hdg, latency, yaw_rates, class_a, sends_heading, point):
    """The former per-report float expressions of ``AisSimulator._transmit`` (session 5), verbatim."""
    cog_deg = math.degrees(wrap_angle(cog, 0.0))
    hdg_deg = math.degrees(wrap_angle(hdg, 0.0))
    lon, lat = point(east, north)
    return (t + latency, _quantised_deg(lat), _quantised_deg(lon), east, north,
            min(float(round(sog_kn * 10.0)), 1022.0) / 10.0, float(round(cog_deg * 10.0)) % 3600.0 / 10.0,
            float(round(hdg_deg)) % 360.0 if sends_heading[i] else math.nan,
            _quantised_rot(math.degrees(float(yaw_rates[i])) * 60.0) if class_a[i] else math.nan)


@pytest.mark.parametrize("seed", range(4))
def test_reports_kernel_is_the_former_per_report_floats(seed: int) -> None:
    """``ais_kernels.receive`` against the former per-report expressions on 20,000 random reports, with the edge
    cases: positions within centimetres of the origin (0, 0) (latitudes and longitudes rounding to zero from
    below: -0.0 must come out 0.0), courses and headings a hair below 0 or 2 pi (the wrap rounding up),
    SOG above 102.2 kn and at rounding ties, yaw rates of zero, tiny, large and negative."""
    from pytest_mass.sensors.ais_kernels import receive

    g = np.random.default_rng(seed)
    n, k = 20_000, 7
    frame = LocalFrame(0.0, 0.0) if seed % 2 == 0 else LocalFrame(59.9, 10.7)
    scale = g.choice([1e-3, 0.05, 10.0, 3e4], n)
    fx = np.empty((7, n))
    fx[0], fx[1] = g.normal(0.0, 1.0, (2, n)) * scale
    fx[4] = np.where(g.random(n) < 0.1, g.integers(0, 2000, n) / 20.0 + 0.05, g.uniform(0.0, 120.0, n))
    fx[5] = np.where(g.random(n) < 0.2, g.choice([-1e-17, 2 * np.pi - 1e-16, 0.0, -0.0], n), g.uniform(-7, 14, n))
    fx[6] = g.uniform(0.2, 1.0, n)
    cogs = np.where(g.random(n) < 0.2, g.choice([-1e-17, -0.0, 0.0, np.pi, -np.pi], n), g.uniform(-np.pi, np.pi, n))
    ids = g.integers(0, k, n)
    yaw = np.array([0.0, 1e-9, -1e-4, 0.003, -0.05, 2.0, -0.0])
    class_a = np.array([True, True, False, True, True, False, True])
    heading = np.array([True, False, True, True, False, True, True])
    t = float(g.uniform(0, 1e4))
    got = receive(t, ids, fx, cogs, yaw, class_a, heading, True, frame._lon0_rad, frame._y0_m, 2.0).T.tolist()
    want = [_former_report_values(t, int(ids[m]), *fx[:2, m].tolist(), float(fx[4, m]), float(cogs[m]),
                                  float(fx[5, m]), float(fx[6, m]), yaw, class_a, heading, frame.to_lonlat_point)
            for m in range(n)]
    differ = [(m, got[m], want[m]) for m in range(n) if repr(tuple(got[m])) != repr(want[m])]
    assert differ == []
