"""AIS-radar track fusion: association of AIS targets to radar tracks, AIS-only tracks when the radar loses one.

Method (track-to-track association, Bar-Shalom, Willett & Tian 2011, *Tracking and Data Fusion*,
ch. 9; for AIS/radar e.g. Habtemariam et al. 2015, *Measurement level AIS/radar fusion*, Signal
Processing 106):

* each AIS target (by MMSI) is dead-reckoned from its latest report with a constant-velocity model:
  ``x(t) = [p + v (t - t_tx), v]`` with ``p`` the reported position (the receiver's lat/lon converted
  to the local frame), ``v`` from SOG/COG, and covariance ``R0 + Q(t - t_tx)`` (``R0`` = the stated
  AIS accuracy, ``Q`` the discrete white-noise acceleration of :func:`pytest_mass_baseline.fusion.cv_matrices`);
* association to confirmed radar tracks by the 4-D Mahalanobis distance of position *and* velocity
  (``d^2 = (x_a - x_r)' (P_a + P_r)^-1 (x_a - x_r)``), chi-square gated (4 dof) and solved as a
  global-nearest-neighbour assignment (``scipy.optimize.linear_sum_assignment``);
* a new report of an associated AIS target updates the radar track's Kalman filter (position and
  velocity, ``H = I``, covariance ``P_a``): the fused track;
* an AIS target without a radar track is reported as an AIS-only track (e.g. the radar lost it or is
  out), unless it lies close to an unassociated confirmed radar track (the same ship seen through
  inconsistent own-ship/AIS positions, e.g. GNSS drift): then the radar track stands for it;
* ids are sticky per MMSI (the first radar track it was associated with, else a new AIS id), so the
  situational awareness keeps its per-track state when the radar track behind a ship changes.

Only what the stack may see is used: the AIS reports and the radar tracker's output.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from pytest_mass.interfaces import AisReport, RadarDetections, TrackReport

from .fusion import Track, Tracker
from .kalman import cv_matrices, cv_matrices_many, update_many
from .scan_kernels import ais_pairs, dead_reckon, is_matching

KN_MPS = 1852.0 / 3600.0
_H_FULL = np.eye(4)


@dataclass(slots=True)
class AisFusionConfig:
    """AIS fusion parameters (docs/SENSORS.md, "The baseline's use of them")."""

    pos_sigma_m: float = 10.0  # per axis: GPS SPS 95 % <= 9 m horizontal, plus antenna offset and latency
    vel_sigma_mps: float = 0.3  # per axis: SOG 0.1 kn and COG 0.1 deg resolution, GNSS velocity noise
    accel_sigma_mps2: float = 0.05  # CV process noise of the dead reckoning (as the radar tracker's)
    gate_chi2: float = 18.47  # chi-square(4) at P_G = 0.999
    max_age_s: float = 120.0  # an AIS target whose last report is older is dropped (4 class B intervals)
    suppress_m: float = 300.0  # an unassociated AIS target this close to an unassociated radar track ...
    suppress_v_mps: float = 2.0  # ... with this similar a velocity is the same ship
    ais_id_base: int = 1_000_000  # ids of tracks that began as AIS-only


@functools.lru_cache(maxsize=8)
def _report_cov(pos_sigma_m: float, vel_sigma_mps: float) -> np.ndarray:
    """The stated covariance of one report, diag(pos^2, pos^2, vel^2, vel^2) (shared: read only)."""
    P = np.diag([pos_sigma_m**2, pos_sigma_m**2, vel_sigma_mps**2, vel_sigma_mps**2])
    P.flags.writeable = False
    return P


@dataclass(slots=True)
class AisTarget:
    mmsi: int
    report: AisReport
    n_reports: int = 1
    used: bool = False  # the latest report has been fused into a radar track
    track_id: int = 0  # sticky output id
    radar_id: int = 0  # associated radar track (0: none)
    _vel_of: AisReport | None = None  # the report whose velocity _vel is
    _vel: tuple[float, float] = (0.0, 0.0)

    def velocity(self) -> tuple[float, float]:
        """[ve, vn] of the latest report from its SOG and COG (kept until the next report)."""
        r = self.report
        if self._vel_of is not r:
            cog = math.radians(r.cog_deg)
            sog = r.sog_kn * KN_MPS
            self._vel, self._vel_of = (sog * math.sin(cog), sog * math.cos(cog)), r
        return self._vel

    def state(self, t_s: float, cfg: AisFusionConfig) -> tuple[np.ndarray, np.ndarray]:
        """Dead-reckoned state [e, n, ve, vn] and covariance at ``t_s``."""
        r = self.report
        ve, vn = self.velocity()
        dt = max(t_s - r.t_tx_s, 0.0)
        x = np.array([r.east_m + ve * dt, r.north_m + vn * dt, ve, vn])
        P = _report_cov(cfg.pos_sigma_m, cfg.vel_sigma_mps)
        if dt > 0.0:
            F, Q = cv_matrices(dt, cfg.accel_sigma_mps2)
            return x, F @ P @ F.T + Q
        return x, P.copy()


def states_many(targets: list[AisTarget], t_s: float, cfg: AisFusionConfig) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`AisTarget.state` of every target, stacked: ``x`` (A, 4) and ``P`` (A, 4, 4), bit for bit (the
    scalars in Python floats as there, ``F P F' + Q`` as one stack of the same matrix products)."""
    # x = [p + v dt, v], dt = max(t - t_tx, 0): the same float operations element by element
    rows = np.array([(a.report.east_m, a.report.north_m, a.report.t_tx_s, *a.velocity()) for a in targets],
                    float).reshape(len(targets), 5)
    x, dt = dead_reckon(rows, float(t_s))
    dts = dt.tolist()
    P0 = _report_cov(cfg.pos_sigma_m, cfg.vel_sigma_mps)
    P = np.empty((len(targets), 4, 4))
    P[:] = P0
    moved = [k for k, dt in enumerate(dts) if dt > 0.0]
    if moved:
        F, Q = cv_matrices_many([dts[k] for k in moved], cfg.accel_sigma_mps2)
        # P = F P0 F' + Q
        P[moved] = np.matmul(np.matmul(F, P0), F.swapaxes(-1, -2)) + Q
    return x, P


@dataclass(slots=True)
class FusedTrack:
    """A track as the awareness sees it (``track_id``, ``x``, ``P``, ``hits``), and where it came from."""

    track_id: int
    x: np.ndarray
    P: np.ndarray
    hits: int
    source: str  # "radar", "radar+ais" or "ais"
    mmsi: int = 0
    confirmed: bool = True


def empty_scan(t_s: float) -> RadarDetections:
    """A scan with no detections (the radar delivered nothing): the tracker coasts and ages its tracks."""
    z = np.zeros(0)
    return RadarDetections(t_s, z, z, z, np.zeros((0, 2)), z, z, z, z)


@dataclass
class AisFusion:
    """AIS targets by MMSI, their association to radar tracks, and the fused track list."""

    config: AisFusionConfig = field(default_factory=AisFusionConfig)
    targets: dict[int, AisTarget] = field(default_factory=dict)
    tracks: list[FusedTrack] = field(default_factory=list)
    _next_id: int = 0
    _last_tick_s: float = -math.inf

    def ingest(self, reports: Iterable[AisReport]) -> None:
        """Take the AIS reports of a step (the newest per MMSI wins)."""
        for r in reports:
            if not (math.isfinite(r.east_m) and math.isfinite(r.north_m)):
                continue
            a = self.targets.get(r.mmsi)
            if a is None:
                self.targets[r.mmsi] = AisTarget(r.mmsi, r)
            elif r.t_tx_s >= a.report.t_tx_s:
                a.report, a.used = r, False
                a.n_reports += 1

    def tick_due(self, t_s: float, last_scan_s: float, scan_period_s: float) -> bool:
        """Without radar scans for 1.5 periods, run the tracking cycle on AIS at the scan period."""
        if not self.targets or t_s - last_scan_s < 1.5 * scan_period_s or t_s - self._last_tick_s < scan_period_s:
            return False
        self._last_tick_s = t_s
        return True

    def fuse(self, tracker: Tracker, t_s: float) -> list[FusedTrack]:
        """Associate, fuse new AIS reports into their radar tracks, and return the fused confirmed tracks."""
        cfg = self.config
        self.targets = {m: a for m, a in self.targets.items() if t_s - a.report.t_tx_s <= cfg.max_age_s}
        radar = tracker.confirmed()
        targets = list(self.targets.values())
        xs, Ps = states_many(targets, t_s, cfg)  # (A, 4), (A, 4, 4): AisTarget.state of each, bit for bit
        pairs = self._associate(targets, radar, xs, Ps)
        live = {trk.track_id for trk in radar}
        fused: list[tuple[AisTarget, Track]] = []
        fresh: list[tuple[int, Track]] = []  # (target index, radar track) of the new reports to fuse
        taken: set[int] = set()
        for k, a in enumerate(targets):
            trk = pairs.get(a.mmsi)
            a.radar_id = trk.track_id if trk is not None else 0
            if a.track_id == 0 or (a.track_id in live and a.track_id != a.radar_id):
                a.track_id = a.radar_id if trk is not None and a.radar_id not in taken else self._new_id()
            if trk is not None:
                taken.add(trk.track_id)
                fused.append((a, trk))
                if not a.used:
                    fresh.append((k, trk))
                    a.used = True
        if fresh:  # x = x + K (z - x), z = the dead-reckoned AIS state, R = its covariance (one stack)
            ks = [k for k, _ in fresh]
            x, P = update_many(np.array([trk.kf.x for _, trk in fresh]), np.array([trk.kf.P for _, trk in fresh]),
                               xs[ks], Ps[ks], _H_FULL)
            for n, (_, trk) in enumerate(fresh):
                trk.kf.x, trk.kf.P = x[n], P[n]
        out = [FusedTrack(a.track_id, trk.x, trk.P, max(trk.hits, a.n_reports), "radar+ais", a.mmsi)
               for a, trk in fused]
        lone = [trk for trk in radar if trk.track_id not in taken]
        alone = [k for k, a in enumerate(targets) if not a.radar_id]
        hidden = self._suppressed(xs, alone, lone)
        out.extend(FusedTrack(targets[k].track_id, xs[k], Ps[k], targets[k].n_reports, "ais", targets[k].mmsi)
                   for k in alone if k not in hidden)
        out.extend(FusedTrack(t.track_id, t.x, t.P, t.hits, "radar") for t in lone)
        self.tracks = out
        return out

    def _new_id(self) -> int:
        self._next_id += 1
        return self.config.ais_id_base + self._next_id

    def _suppressed(self, xs: np.ndarray, alone: list[int], lone: list[Track]) -> set[int]:
        """The AIS targets ``alone`` (indices into ``xs``) that an unassociated radar track stands for: closer than
        ``suppress_m`` with a velocity within ``suppress_v_mps`` (candidates by a vectorised test with a margin,
        then the exact test of each pair)."""
        if not alone or not lone:
            return set()
        cfg = self.config
        xr = np.array([t.x for t in lone]).reshape(-1, 4)
        d = xs[alone][:, None, :] - xr[None, :, :]
        near = (np.hypot(d[..., 0], d[..., 1]) < 1.001 * cfg.suppress_m) & \
            (np.hypot(d[..., 2], d[..., 3]) < 1.001 * cfg.suppress_v_mps)
        out = set()
        for i in np.flatnonzero(near.any(axis=1)).tolist():
            x = xs[alone[i]]
            if any(math.hypot(x[0] - t.x[0], x[1] - t.x[1]) < cfg.suppress_m
                   and math.hypot(x[2] - t.x[2], x[3] - t.x[3]) < cfg.suppress_v_mps for t in lone):
                out.add(alone[i])
        return out

    def _associate(self, targets: list[AisTarget], radar: list[Track], xa: np.ndarray,
                   Pa: np.ndarray) -> dict[int, Track]:  # noqa: N803
        """GNN assignment of AIS targets (states ``xa`` (A, 4), ``Pa`` (A, 4, 4)) to confirmed radar tracks on the
        gated 4-D Mahalanobis distance."""
        if not targets or not radar:
            return {}
        big = 1e9
        xr = np.array([trk.x for trk in radar], float).reshape(-1, 4)  # (R, 4)
        Pr = np.array([trk.P for trk in radar], float).reshape(-1, 4, 4)
        # y = x_a - x_r; d2 >= |y|^2 / lambda_max(S) >= |y|^2 / trace(S), S = P_a + P_r: a pair with |y|^2 > 2 gate
        # trace(S) is outside the gate whatever its d2, so only the others are solved (dense traffic: most pairs are
        # far apart); the screen (gate_screen) and the candidates' y and S in one kernel
        gate = self.config.gate_chi2
        ia, ir, ys, Ss = ais_pairs(np.ascontiguousarray(xa, float), np.ascontiguousarray(Pa, float), xr, Pr, 2.0 * gate)
        d2 = np.full((len(xa), len(xr)), np.inf)
        if len(ia):
            ys, Ss = ys[None], Ss[None]  # (1, M, 4) and (1, M, 4, 4): the former layout per pair
            try:
                # d2 = y' S^-1 y for every candidate pair
                d2[ia, ir] = np.einsum("arj,arj->ar", ys, np.linalg.solve(Ss, ys[..., None])[..., 0])[0]
            except np.linalg.LinAlgError:
                return {}
        cost = np.where(d2 <= gate, d2, big)
        ok = d2[ia, ir] <= gate
        if bool(np.isfinite(d2[ia, ir][ok]).all()) and is_matching(ia, ir, ok, *d2.shape):
            rows, cols = ia[ok], ir[ok]  # no two gated pairs share a target or a track: the assignment keeps them all
        else:
            rows, cols = linear_sum_assignment(cost)
        return {targets[i].mmsi: radar[j] for i, j in zip(rows.tolist(), cols.tolist(), strict=True)
                if cost[i, j] < big}

    def reports(self, tracker: Tracker, assessments: dict[int, tuple[float, float, float, str]]
                ) -> tuple[TrackReport, ...]:
        """TrackReports of the fused tracks and of the tracker's tentative tracks."""
        nan = float("nan")
        none = (nan, nan, nan, "none")
        x = np.array([f.x for f in self.tracks], float).reshape(-1, 4)  # copies, as one stack each
        P = np.array([f.P for f in self.tracks], float).reshape(-1, 4, 4)
        out = [TrackReport(f.track_id, x[k, :2], x[k, 2:], P[k], True, *assessments.get(f.track_id, none))
               for k, f in enumerate(self.tracks)]
        out += tracker.reports(tentative_only=True)
        return tuple(out)
