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

from .fusion import Tracker
from .kalman import cv_matrices
from .scan_kernels import ais_pairs, is_matching
from .situation_kernels import CV_EXPONENTS, ais_associate, ais_states, fuse_rest, fuse_scene, scene

KN_MPS = 1852.0 / 3600.0
_H_FULL = np.eye(4)
_NO_VIEW = np.zeros(10)  # fuse_scene's view when no scene is asked for (its scene is then not used)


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
    _row_of: AisReport | None = None  # the report whose row _row is
    _row: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def velocity(self) -> tuple[float, float]:
        """[ve, vn] of the latest report from its SOG and COG (kept until the next report)."""
        r = self.report
        if self._vel_of is not r:
            cog = math.radians(r.cog_deg)
            sog = r.sog_kn * KN_MPS
            self._vel, self._vel_of = (sog * math.sin(cog), sog * math.cos(cog)), r
        return self._vel

    def row(self) -> tuple[float, float, float, float, float]:
        """(east, north, t_tx, ve, vn) of the latest report: what the dead reckoning needs (kept until the next)."""
        r = self.report
        if self._row_of is not r:
            ve, vn = self.velocity()
            self._row, self._row_of = (r.east_m, r.north_m, r.t_tx_s, ve, vn), r
        return self._row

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
    """:meth:`AisTarget.state` of every target, stacked: ``x`` (A, 4) and ``P`` (A, 4, 4), bit for bit (one kernel,
    ``situation_kernels.ais_states``: the same float operations, ``F P F' + Q`` by the same BLAS products)."""
    rows = np.array([a.row() for a in targets], float).reshape(len(targets), 5)
    return ais_states(rows, float(t_s), _report_cov_rw(cfg.pos_sigma_m, cfg.vel_sigma_mps), cfg.accel_sigma_mps2**2,
                      CV_EXPONENTS)


@functools.lru_cache(maxsize=8)
def _report_cov_rw(pos_sigma_m: float, vel_sigma_mps: float) -> np.ndarray:
    """:func:`_report_cov` as a writeable array (one numba signature for the kernels; never written)."""
    return np.array(_report_cov(pos_sigma_m, vel_sigma_mps))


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
    states: tuple[np.ndarray, np.ndarray] = field(default_factory=lambda: (np.zeros((0, 4)), np.zeros((0, 4, 4))))
    _states_of: list[FusedTrack] | None = None  # the track list ``states`` belongs to
    scene: np.ndarray | None = None  # situation_kernels.scene of the picture (fuse with a view), else None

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

    def fuse(self, tracker: Tracker, t_s: float, view: np.ndarray | None = None) -> list[FusedTrack]:
        """Associate, fuse new AIS reports into their radar tracks, and return the fused confirmed tracks; their
        states and covariances as two stacks (copies) in :attr:`states`; with the own-ship ``view`` (10,) =
        (east, north, route ve, route vn, ve, vn, course, horizon, head-on sector, overtaking aspect), also their
        ``situation_kernels.scene`` in :attr:`scene` (else None).

        The numbers are those of the NumPy form of session 5 (``tests/test_situation_kernels.py``): the AIS
        targets' states dead-reckoned (:meth:`AisTarget.state`) and GNN-associated to the confirmed radar tracks
        on the gated 4-D Mahalanobis distance, sticky ids, a fresh report fused into its radar track
        (``kalman.update_many`` with ``H = I``), the AIS-only targets an unassociated radar track stands for
        suppressed (``suppress_m``, ``suppress_v_mps``): one kernel (``situation_kernels.fuse_scene``) unless the
        assignment needs ``linear_sum_assignment``."""
        cfg = self.config
        max_age = cfg.max_age_s
        if not all(t_s - a.report.t_tx_s <= max_age for a in self.targets.values()):
            self.targets = {m: a for m, a in self.targets.items() if t_s - a.report.t_tx_s <= max_age}
        radar = tracker.confirmed()
        targets = list(self.targets.values())
        A = len(targets)
        xr = np.array([trk.x for trk in radar], float).reshape(-1, 4)  # (R, 4), (R, 4, 4): copies
        Pr = np.array([trk.P for trk in radar], float).reshape(-1, 4, 4)
        rows = np.array([a.row() for a in targets], float).reshape(A, 5)
        ids = np.array([(a.track_id, a.used) for a in targets], np.int64).reshape(A, 2)
        tid_r = np.array([trk.track_id for trk in radar], np.int64)
        # y = x_a - x_r; d2 >= |y|^2 / lambda_max(S) >= |y|^2 / trace(S), S = P_a + P_r: a pair with |y|^2 > 2 gate
        # trace(S) is outside the gate whatever its d2, so only the others are solved (dense traffic: most pairs are
        # far apart)
        gate = cfg.gate_chi2
        rest = (ids, tid_r, self._next_id, cfg.ais_id_base, cfg.suppress_m, cfg.suppress_v_mps)
        try:
            ints, X, P, sc = fuse_scene(
                rows, float(t_s), _report_cov_rw(cfg.pos_sigma_m, cfg.vel_sigma_mps), cfg.accel_sigma_mps2**2,
                CV_EXPONENTS, xr, Pr, 2.0 * gate, gate, _H_FULL, *rest, _NO_VIEW if view is None else view)
            status = int(ints[0])
        except np.linalg.LinAlgError:  # a singular S: no association (as NumPy's solve of the former form)
            status = 3
        if status:
            pair, xs, Ps = self._assign(rows, t_s, xr, Pr, status)
            got, X, P, lone, next_id = fuse_rest(xr, Pr, xs, Ps, _H_FULL, np.array(pair, np.int64).reshape(A), *rest)
            got, lone = got.tolist(), lone.tolist()
            sc = None if view is None else scene(X, P, *view.tolist())
        else:
            head = ints.tolist()  # status, next_id, the number of radar-only tracks, the (A, 4) rows, those tracks
            next_id = head[1]
            got = [head[i:i + 4] for i in range(3, 3 + 4 * A, 4)]
            lone = head[3 + 4 * A:]
            sc = None if view is None else sc
        self._next_id = next_id
        self.tracks = out = self._picture(targets, radar, got, lone, xr, Pr, X, P)
        self.states = (X, P)
        self.scene = sc
        self._states_of = out
        return out

    @staticmethod
    def _picture(targets: list[AisTarget], radar: list, got: list, lone: list, xr: np.ndarray,  # noqa: N803
                 Pr: np.ndarray, X: np.ndarray, P: np.ndarray) -> list[FusedTrack]:
        """The fused track list from the kernel's rows ``got`` (radar index, track id, radar id, flags) and the
        radar-only indices ``lone``: the targets with a radar track, the shown AIS-only targets, the radar-only
        tracks (rows of ``X``, ``P`` in that order); a fresh report's radar track takes its update."""
        out: list[FusedTrack] = []
        alone: list[AisTarget] = []
        n = 0
        for a, (j, tid, rid, flag) in zip(targets, got, strict=True):
            a.track_id, a.radar_id = tid, rid
            if j >= 0:
                trk = radar[j]
                if flag & 1:  # the fresh report is fused: the radar track's filter takes the update
                    a.used = True
                    trk.kf.x, trk.kf.P = xr[j], Pr[j]
                out.append(FusedTrack(tid, X[n], P[n], max(trk.hits, a.n_reports), "radar+ais", a.mmsi))
                n += 1
            elif flag & 4:
                alone.append(a)
        for a in alone:
            out.append(FusedTrack(a.track_id, X[n], P[n], a.n_reports, "ais", a.mmsi))
            n += 1
        for j in lone:
            trk = radar[j]
            out.append(FusedTrack(trk.track_id, X[n], P[n], trk.hits, "radar"))
            n += 1
        return out

    def _new_id(self) -> int:
        self._next_id += 1
        return self.config.ais_id_base + self._next_id

    def _assign(self, rows: np.ndarray, t_s: float, xr: np.ndarray, Pr: np.ndarray,  # noqa: N803
                status: int) -> tuple[list[int], np.ndarray, np.ndarray]:
        """The association where :func:`situation_kernels.fuse_picture` stopped: ``status`` 1 gated pairs share a
        target or a track (``linear_sum_assignment``), 2 a candidate is not finite (the NumPy form: numba's solve
        rejects what NumPy's solves), 3 a singular S (no association). Returns per target the radar index or -1, and
        the targets' states ``xs`` (A, 4), ``Ps`` (A, 4, 4)."""
        cfg = self.config
        big = 1e9
        gate = cfg.gate_chi2
        P0 = _report_cov_rw(cfg.pos_sigma_m, cfg.vel_sigma_mps)
        xs, Ps = ais_states(rows, float(t_s), P0, cfg.accel_sigma_mps2**2, CV_EXPONENTS)
        out = [-1] * len(rows)
        if status == 3:
            return out, xs, Ps
        if status == 2:
            got = self._costs_numpy(xs, Ps, xr, Pr)
            if got is None:
                return out, xs, Ps
            ia, ir, d2 = got
            ok = d2[ia, ir] <= gate
            if bool(np.isfinite(d2[ia, ir][ok]).all()) and is_matching(ia, ir, ok, *d2.shape):
                for i, j in zip(ia[ok].tolist(), ir[ok].tolist(), strict=True):
                    out[i] = j
                return out, xs, Ps
        else:
            d2 = ais_associate(rows, float(t_s), P0, cfg.accel_sigma_mps2**2, CV_EXPONENTS, xr, Pr, 2.0 * gate, gate)[3]
        cost = np.where(d2 <= gate, d2, big)
        rows_, cols = linear_sum_assignment(cost)
        for i, j in zip(rows_.tolist(), cols.tolist(), strict=True):
            if cost[i, j] < big:
                out[i] = j
        return out, xs, Ps

    def _costs_numpy(self, xa: np.ndarray, Pa: np.ndarray, xr: np.ndarray, Pr: np.ndarray  # noqa: N803
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The candidate pairs and the (A, R) ``d2`` of :func:`situation_kernels.ais_costs` in NumPy (for
        non-finite candidates); None where the solve fails."""
        ia, ir, ys, Ss = ais_pairs(np.ascontiguousarray(xa, float), np.ascontiguousarray(Pa, float), xr, Pr,
                                   2.0 * self.config.gate_chi2)
        d2 = np.full((len(xa), len(xr)), np.inf)
        if len(ia):
            ys, Ss = ys[None], Ss[None]  # (1, M, 4) and (1, M, 4, 4)
            try:
                d2[ia, ir] = np.einsum("arj,arj->ar", ys, np.linalg.solve(Ss, ys[..., None])[..., 0])[0]
            except np.linalg.LinAlgError:
                return None
        return ia, ir, d2

    def reports(self, tracker: Tracker, assessments: dict[int, tuple[float, float, float, str]]
                ) -> tuple[TrackReport, ...]:
        """TrackReports of the fused tracks and of the tracker's tentative tracks."""
        nan = float("nan")
        none = (nan, nan, nan, "none")
        if self._states_of is self.tracks:
            x, P = self.states  # copies, as one stack each
        else:
            x = np.array([f.x for f in self.tracks], float).reshape(-1, 4)
            P = np.array([f.P for f in self.tracks], float).reshape(-1, 4, 4)
        get = assessments.get
        pos, vel = x[:, :2], x[:, 2:]  # the reports' position and velocity: views of their rows
        out = [TrackReport(f.track_id, pos[k], vel[k], P[k], True, *get(f.track_id, none))
               for k, f in enumerate(self.tracks)]
        out += tracker.reports(tentative_only=True)
        return tuple(out)
