"""Sensor fusion: multi-target radar tracking (the own-ship filter is in ``navigation``).

Target tracking (Bar-Shalom, Li & Kirubarajan 2001, *Estimation with Applications to Tracking and
Navigation*, ch. 6-7; Blackman & Popoli 1999, *Design and Analysis of Modern Tracking Systems*):

* one Kalman filter per track (:class:`KalmanCV` in ``kalman``: filterpy's ``KalmanFilter.predict``/
  ``update`` equations, operation for operation, without its per-call bookkeeping), constant-velocity
  model with discrete white-noise acceleration, state ``[east, north, v_east, v_north]``; all tracks
  of a scan are predicted, and all associated ones updated, as one stack (bit-identical);
* detections (range and bow-relative bearing from the antenna) converted to east/north with the
  gyro heading and the own GNSS position; the measurement covariance is the first-order
  propagation ``J diag(sigma_r^2, sigma_b^2 + sigma_psi^2) J^T + sigma_gnss^2 I``;
* optionally the radar's own velocity estimate as a second measurement block (when finite; its
  stated sigma is inflated because it is a sliding-window difference of the same positions and
  therefore correlated with them);
* global-nearest-neighbour association (``scipy.optimize.linear_sum_assignment``) on the
  Mahalanobis distance with chi-square gating (2 degrees of freedom);
* revival of a recently lost confirmed track under its old id (crossing ships occlude each other);
* confirmation by M-of-N hits *and* a sequential log-likelihood-ratio track score (SPRT) against
  a range-dependent clutter map; deletion by score drop, after consecutive misses, or when the
  position covariance grows too large; no initiation inside the sea-clutter ring of the own ship.

"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from pytest_mass.interfaces import RadarDetections, TrackReport

from .kalman import KalmanCV, cv_matrices
from .scan_kernels import amplitude_clip, is_matching
from .track_kernels import (
    F_LLR,
    F_PEAK,
    F_T,
    F_TLOST,
    I_CONF,
    I_HIST,
    I_HITS,
    I_ID,
    I_MISSES,
    I_NHIST,
    update_detection,
)
from .tracker_scan import (
    C_R,
    apply_scan,
    columns,
    detections,
    initiate_scan,
    revive,
    scan_tracks,
    start_scan,
)

__all__ = ["KalmanCV", "Track", "Tracker", "TrackerConfig", "cv_matrices", "polar_to_enu"]


# --------------------------------------------------------------------------------------------- tracker
@dataclass(slots=True)
class TrackerConfig:
    """Tracker parameters (defaults tuned for merchant ships observed by an X-band radar)."""

    accel_sigma_mps2: float = 0.05  # white-noise acceleration; a 10 m/s ship turning at 0.5 deg/s: 0.09
    gate_chi2: float = 11.83  # chi-square(2) at P_G = 0.997
    p_detect: float = 0.85  # assumed for the track score
    confirm_m: int = 4  # at least M hits ...
    confirm_n: int = 6  # ... in the last N scans, and the score above llr_confirm
    llr_confirm: float = 24.0  # confirm when the track score exceeds this (SPRT, Blackman 1999 6.2)
    llr_drop_tentative: float = 5.0  # delete a tentative track this far below its peak score
    max_misses_tentative: int = 2
    use_amplitude: bool = True  # amplitude (SNR) likelihood ratio in the track score
    amplitude_prior_snr_db: float = 10.0  # assumed mean target SNR
    amplitude_llr_cap: float = 4.0
    llr_drop_confirmed: float = 15.0  # delete a confirmed track when its score falls this far below its peak (~8 misses)
    llr_cap: float = 40.0
    max_misses_confirmed: int = 12  # consecutive missed scans (30 s: occlusion by another hull) before dropping
    max_pos_sigma_m: float = 400.0
    init_velocity_sigma_mps: float = 8.0  # prior on target speed when the radar gives none
    init_min_range_m: float = 150.0  # no initiation inside the sea-clutter ring
    use_radar_velocity: bool = True
    radar_velocity_inflation: float = 2.0
    gnss_sigma_m: float = 2.0  # own-ship accuracy assumed (not in the interface)
    heading_sigma_rad: float = math.radians(0.15)  # of the filtered gyro heading
    merge_distance_m: float = 60.0
    revive_window_s: float = 90.0  # a lost confirmed track may be revived under its id this long
    clutter_bins_m: tuple[float, ...] = (0.0, 500.0, 1000.0, 1500.0, 2500.0, 4000.0, 6000.0, 9000.0, 15000.0, 50000.0)
    clutter_forget: float = 0.05  # exponential forgetting of the clutter map per scan
    clutter_density_floor_per_m2: float = 1e-9
    clutter_density_prior_per_m2: float = 1e-7


class _Stack:
    """The states of a group of tracks as stacks (one row per track): ``x`` (N, 4), ``P`` (N, 4, 4), the scores and
    times (N, 4) floats and the counters (N, 6) integers (columns ``track_kernels.F_*`` and ``I_*``). The tracker
    never writes into the ``x``/``P`` arrays of a stack it has handed out (each scan makes new ones)."""

    __slots__ = ("X", "P", "F", "I")

    def __init__(self, X: np.ndarray, P: np.ndarray, F: np.ndarray, I: np.ndarray) -> None:  # noqa: N803, E741
        self.X, self.P, self.F, self.I = X, P, F, I  # noqa: E741


def _one_stack(track_id: int, x: np.ndarray, P: np.ndarray, t_s: float, llr: float = 0.0,  # noqa: N803
               llr_peak: float = 0.0, hits: int = 2, misses: int = 0, confirmed: bool = False,
               t_lost_s: float = math.inf) -> _Stack:
    return _Stack(np.array(x, float).reshape(1, 4), np.array(P, float).reshape(1, 4, 4),
                  np.array([[llr, llr_peak, t_s, t_lost_s]], float),
                  np.array([[track_id, hits, misses, int(confirmed), 3, 2]], np.int64))


def _field(block: str, col: int, kind: type) -> property:
    """A track attribute held in column ``col`` of its stack's float (``F``) or integer (``I``) block."""
    def get(self: Track):  # noqa: ANN202
        return kind(getattr(self._st, block)[self._row, col])

    def put(self: Track, value) -> None:  # noqa: ANN001
        getattr(self._st, block)[self._row, col] = value
    return property(get, put)


class Track:
    """One track: a row of the tracker's stacks (``_Stack``), read and written through these attributes.

    ``x``/``P`` are views of the row (read-only by convention, as filter states are); assigning one (the AIS
    fusion does, ``trk.kf.x = ...``) copies the stack first, so views handed out before keep their values, as a
    replaced array did. ``kf`` is the track itself (the former ``KalmanCV`` holder). ``history`` is the hit
    history while tentative (its last 62 entries). ``Track(track_id, kf, t_s, ...)`` makes a track of its own
    (a one-row stack) from a filter with ``x`` and ``P``."""

    __slots__ = ("track_id", "_st", "_row")

    def __init__(self, track_id: int, kf: KalmanCV, t_s: float, llr: float = 0.0, llr_peak: float = 0.0,
                 hits: int = 2, misses: int = 0, confirmed: bool = False, t_lost_s: float = math.inf) -> None:
        self.track_id = track_id
        self._st = _one_stack(track_id, kf.x, kf.P, t_s, llr, llr_peak, hits, misses, confirmed, t_lost_s)
        self._row = 0

    @classmethod
    def _of(cls, track_id: int, st: _Stack, row: int) -> Track:
        trk = cls.__new__(cls)
        trk.track_id, trk._st, trk._row = track_id, st, row
        return trk

    @property
    def kf(self) -> Track:
        return self

    @property
    def x(self) -> np.ndarray:
        return self._st.X[self._row]

    @x.setter
    def x(self, value: np.ndarray) -> None:
        self._st.X = self._st.X.copy()
        self._st.X[self._row] = value

    @property
    def P(self) -> np.ndarray:  # noqa: N802 - filter notation
        return self._st.P[self._row]

    @P.setter
    def P(self, value: np.ndarray) -> None:  # noqa: N802
        self._st.P = self._st.P.copy()
        self._st.P[self._row] = value

    @property
    def history(self) -> list[bool]:
        h, n = (int(v) for v in self._st.I[self._row, [I_HIST, I_NHIST]])
        return [bool((h >> k) & 1) for k in reversed(range(min(n, 62)))]

    llr = _field("F", F_LLR, float)
    llr_peak = _field("F", F_PEAK, float)
    t_s = _field("F", F_T, float)
    t_lost_s = _field("F", F_TLOST, float)
    hits = _field("I", I_HITS, int)
    misses = _field("I", I_MISSES, int)
    confirmed = _field("I", I_CONF, bool)


@dataclass(slots=True)
class _Measurements:
    """One scan's detections in the tracker's frame (D detections)."""

    range_m: np.ndarray  # (D,)
    z: np.ndarray  # (D, 2) east/north
    R: np.ndarray  # (D, 2, 2) position covariance
    vel: np.ndarray  # (D, 2) radar velocity estimate (NaN when none)
    sig_v: np.ndarray  # (D,) its inflated sigma
    v_ok: np.ndarray  # (D,) the velocity is usable
    beta: np.ndarray  # (D,) clutter density at the detection's range (1/m^2)
    amp: np.ndarray  # (D,) amplitude log-likelihood ratio
    assigned: np.ndarray  # (D,) bool, used by a track this scan
    sv2: np.ndarray  # (D,) sig_v ** 2 (Python's power) where the velocity is usable, else 0


_H_POS = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
_H_FULL = np.eye(4)
_LN_2PI = math.log(2.0 * math.pi)
_EMPTY = np.zeros(0)
_NO_AMPLITUDE = (_EMPTY, 0.0, np.zeros(4))  # tracker_scan.scan_tracks' amplitude inputs when it is off
_NO_TRACKS = (np.zeros((0, 4)), np.zeros((0, 4, 4)), np.zeros((0, 4)), np.zeros((0, 6), np.int64))


def polar_to_enu(range_m: np.ndarray, bearing_abs_rad: np.ndarray, sigma_range_m: np.ndarray,
                 sigma_bearing_rad: np.ndarray, own_e_m: float, own_n_m: float,
                 extra_sigma_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Convert range/absolute-bearing detections to east/north with first-order covariance.

    ``z = own + r [sin b, cos b]``, ``J = [[sin b, r cos b], [cos b, -r sin b]]``,
    ``R = J diag(sigma_r^2, sigma_b^2) J^T + extra_sigma^2 I`` (Bar-Shalom et al. 2001, 10.4).
    Returns ``z`` (D, 2) and ``R`` (D, 2, 2).
    """
    s, c = np.sin(bearing_abs_rad), np.cos(bearing_abs_rad)
    z = np.column_stack((own_e_m + range_m * s, own_n_m + range_m * c))
    vr, vb = sigma_range_m**2, (range_m * sigma_bearing_rad) ** 2
    R = np.empty((len(range_m), 2, 2))
    R[:, 0, 0] = s * s * vr + c * c * vb + extra_sigma_m**2
    R[:, 1, 1] = c * c * vr + s * s * vb + extra_sigma_m**2
    R[:, 0, 1] = R[:, 1, 0] = s * c * (vr - vb)
    return z, R


def gate_screen(y: np.ndarray, tr_a: np.ndarray, tr_b: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (a, b) of the innovations ``y`` (A, B, k) with ``|y|^2 <= bound (tr_a[a] + tr_b[b])`` (or NaN):
    a pre-test of the Mahalanobis gate, as ``y' S^-1 y >= |y|^2 / trace(S)`` for a covariance ``S`` of trace
    ``tr_a + tr_b``. Used by the tracker's revival (2-D positions); the association's and the AIS fusion's (4-D
    states) compiled forms are ``scan_kernels.gate_pairs`` and ``ais_pairs``."""
    yy = y[..., 0] * y[..., 0]
    for k in range(1, y.shape[-1]):
        yy = yy + y[..., k] * y[..., k]
    return np.nonzero(~(yy > bound * (tr_a[:, None] + tr_b[None, :])))


def _separate(d2: np.ndarray, cost: np.ndarray, i: np.ndarray, j: np.ndarray, gated: np.ndarray, n_rows: int,
              n_cols: int) -> bool:
    """Whether ``linear_sum_assignment`` of the candidates' costs (1e9 elsewhere, plus a bias below 1e3 per row)
    keeps exactly the gated pairs, so it need not run: no NaN distance (NaN pairs pass the caller's filter), finite
    costs, and no two gated pairs share a row or a column (then each gated pair, at most ~1e2 against 1e9, is in
    every optimal assignment, and every other pair it makes is outside the gate)."""
    return not np.isnan(d2).any() and bool(np.isfinite(cost).all()) and is_matching(i, j, gated, n_rows, n_cols)


def _mahalanobis2(y: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Squared Mahalanobis distance and determinant of 2x2 covariances, broadcast over leading axes."""
    det = S[..., 0, 0] * S[..., 1, 1] - S[..., 0, 1] * S[..., 1, 0]
    d2 = (S[..., 1, 1] * y[..., 0] ** 2 - 2.0 * S[..., 0, 1] * y[..., 0] * y[..., 1]
          + S[..., 0, 0] * y[..., 1] ** 2) / det
    return d2, det


class Tracker:
    """GNN multi-target tracker with a sequential track score (Bar-Shalom et al. 2001; Blackman 1999).

    Track score (log-likelihood ratio, Blackman & Popoli 1999, 6.2): a hit adds
    ``ln Pd - ln beta_c(r) - ln 2 pi - ln|S|/2 - d^2/2``, a miss adds ``ln(1 - Pd)``; the clutter
    density ``beta_c`` per range ring comes from a clutter map (exponentially forgotten counts of
    detections not used by confirmed tracks, over the ring's area), so dense sea clutter near the
    own ship makes every hit there weaker evidence and false tracks do not confirm. Initiation is
    two-point: an unassigned detection waits one scan; a detection of the next scan that gates with
    it (velocity prior ``N(0, sigma_v0^2)`` or the radar's velocity) starts a tentative track. Each
    hit also carries the amplitude likelihood ratio of its SNR (:meth:`amplitude_llr`): ships
    echo far above the detection threshold, clutter crossings sit at it.
    """

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.tracks: list[Track] = []
        self._next_id = 1
        self.t_s: float | None = None
        cfg = self.config
        edges = np.asarray(cfg.clutter_bins_m, float)
        self._bin_edges = edges
        self._bin_area = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
        self._clutter_count = self._bin_area * cfg.clutter_density_prior_per_m2
        # pending single detections of the previous scan: their packed rows (tracker_scan.C_*) and Python's R01 ** 2
        self._pending: tuple[np.ndarray, ...] | None = None
        self._pending_t = 0.0
        self._threshold_db: float | None = None
        self._lost: list[Track] = []
        self._lost_t: float | None = None
        self._cv_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        # the tracks' states (self.tracks[k] is row k)
        self._st = _Stack(np.empty((0, 4)), np.empty((0, 4, 4)), np.empty((0, 4)), np.empty((0, 6), np.int64))
        self._prm = np.array([math.log(cfg.p_detect), _LN_2PI, cfg.llr_cap, math.log(1.0 - cfg.p_detect),
                              cfg.llr_confirm, cfg.llr_drop_tentative, cfg.llr_drop_confirmed, cfg.max_pos_sigma_m,
                              cfg.clutter_forget, (1.001 * cfg.merge_distance_m) ** 2, 2.002**2, cfg.merge_distance_m, 2.0,
                              cfg.gate_chi2, 2.0 * cfg.gate_chi2])
        self._iprm = np.array([cfg.confirm_n, cfg.confirm_m, cfg.max_misses_tentative, cfg.max_misses_confirmed],
                              np.int64)
        self._init_prm = np.array([cfg.init_min_range_m, cfg.init_velocity_sigma_mps**2, cfg.gate_chi2,
                                   math.log(cfg.p_detect), _LN_2PI, cfg.llr_confirm - 1e-6])
        s0 = 10.0 ** (cfg.amplitude_prior_snr_db / 10.0)  # the amplitude LLR's prior SNR (amplitude_llr)
        self._amp_prm = np.array([s0, -math.log1p(s0), cfg.amplitude_llr_cap, 1.0])
        self._si, self._sf = np.empty(0, np.int64), np.empty(0)  # scratch of the assignments' candidates (_room)

    # ---------------------------------------------------------------- helpers
    def _cv(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """:func:`cv_matrices` of ``dt_s``, kept per interval (scans come at one period; read-only)."""
        if dt_s not in self._cv_cache:
            self._cv_cache = self._cv_cache if len(self._cv_cache) < 64 else {}
            self._cv_cache[dt_s] = cv_matrices(dt_s, self.config.accel_sigma_mps2)
        return self._cv_cache[dt_s]

    def clutter_density(self, range_m: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(self._bin_edges, range_m, side="right") - 1, 0, len(self._bin_area) - 1)
        return np.maximum(self._clutter_count[k] / self._bin_area[k], self.config.clutter_density_floor_per_m2)

    def _hit_llr(self, d2: float, det_s: float, beta: float, amp: float = 0.0) -> float:
        return math.log(self.config.p_detect) - math.log(beta) - _LN_2PI - 0.5 * math.log(det_s) - 0.5 * d2 + amp

    def amplitude_llr(self, snr_db: np.ndarray) -> np.ndarray:
        """Amplitude log-likelihood ratio target/clutter of each detection (Lerro & Bar-Shalom 1993).

        Above the detection threshold ``T`` (estimated as the lowest SNR ever reported: clutter and
        noise crossings sit at the threshold), clutter power is exponential, ``p_c = exp(-(X - T))``,
        and a Swerling-I target of mean SNR ``S`` gives ``p_t = exp(-(X - T)/(1 + S))/(1 + S)``:
        ``ln LR = -ln(1 + S) + (X - T) S / (1 + S)``, clipped to +-cap.
        """
        cfg = self.config
        if not cfg.use_amplitude or len(snr_db) == 0:
            return np.zeros(len(snr_db))
        x = np.asarray(snr_db, float)
        ok = np.isfinite(x)
        if ok.any():
            lo = float(x[ok].min())
            self._threshold_db = lo if self._threshold_db is None else min(self._threshold_db, lo)
        if self._threshold_db is None:
            return np.zeros(len(x))
        s0 = 10.0 ** (cfg.amplitude_prior_snr_db / 10.0)
        X = 10.0 ** (np.minimum(np.where(ok, x, self._threshold_db), 60.0) / 10.0)
        T = 10.0 ** (self._threshold_db / 10.0)
        llr = -math.log1p(s0) + (X - T) * s0 / (1.0 + s0)
        return np.clip(llr, -cfg.amplitude_llr_cap, cfg.amplitude_llr_cap)

    def _update_track(self, trk: Track, z: np.ndarray, R: np.ndarray, vel: np.ndarray, v_ok: bool,
                      sig_v: float) -> None:
        """Kalman update of one track (:meth:`KalmanCV.update`, the Joseph form), with the radar velocity if valid:
        z = [e, n, v_e, v_n], R = blockdiag(R_pos, sigma_v^2 I), H = I; else z = [e, n], H = [I 0] (one kernel)."""
        trk.kf.x, trk.kf.P = update_detection(trk.kf.x, trk.kf.P, z, R, vel, v_ok, sig_v**2 if v_ok else 0.0)

    # ---------------------------------------------------------------- main entry
    def update(self, scan: RadarDetections, own_e_m: float, own_n_m: float, own_heading_rad: float,
               own_ve_mps: float = 0.0, own_vn_mps: float = 0.0, t_obs_s: float | None = None) -> None:
        """Process one radar scan. ``own_*`` is the own-ship estimate at ``t_obs_s`` (default scan time).

        Steps: predict the tracks to the scan time, convert the detections, GNN association and
        update, clutter map, scores / confirmation / deletion, merge, revival of lost tracks,
        two-point initiation (three kernels of ``tracker_scan`` over the scan's packed detections).
        """
        t = float(scan.t_s)
        if t_obs_s is not None and t_obs_s != t:  # move the own position back to the scan time
            own_e_m -= own_ve_mps * (t_obs_s - t)
            own_n_m -= own_vn_mps * (t_obs_s - t)
        M, amp, sq = self._detections(scan, own_e_m, own_n_m, own_heading_rad)
        st = self._scan_tracks(M, amp, sq, t)
        self._initiate(M, st, self._revive(M, t), t)

    def _detections(self, scan: RadarDetections, own_e_m: float, own_n_m: float,
                    own_heading_rad: float) -> tuple[np.ndarray, tuple, np.ndarray]:
        """The packed detections (``tracker_scan.detections``: :meth:`_measurements` in one array), the amplitude
        LLR's inputs (NumPy's 10 ** exponent of each, 10 ** (threshold / 10), [s0, -ln(1 + s0), cap, on]) and
        Python's ``sig_v ** 2`` of the usable radar velocities (the C library's ``pow``: not always ``v * v``)."""
        cfg = self.config
        n_det = len(scan)
        # z = own + r [sin b, cos b],  R = J diag(sigma_r^2, sigma_b^2 + sigma_psi^2) J' + sigma_gnss^2 I (polar_to_enu),
        # the radar velocity, the clutter density and the amplitude LLR's threshold: one kernel after NumPy's sin, cos
        b = np.asarray(scan.bearing_rad, float).reshape(n_det) + own_heading_rad
        M, expo, sv, thr = detections(
            np.asarray(scan.range_m, float).reshape(n_det), np.sin(b), np.cos(b),
            np.asarray(scan.sigma_range_m, float).reshape(n_det),
            np.asarray(scan.sigma_bearing_rad, float).reshape(n_det), cfg.heading_sigma_rad, own_e_m, own_n_m,
            cfg.gnss_sigma_m**2, np.asarray(scan.velocity_mps, float).reshape(n_det, 2),
            np.asarray(scan.sigma_velocity_mps, float).reshape(n_det), cfg.radar_velocity_inflation,
            cfg.use_radar_velocity, self._bin_edges, self._clutter_count, self._bin_area,
            cfg.clutter_density_floor_per_m2, np.asarray(scan.snr_db, float).reshape(n_det),
            math.nan if self._threshold_db is None else self._threshold_db)
        amp = _NO_AMPLITUDE  # amplitude_llr
        if cfg.use_amplitude and n_det:
            self._threshold_db = None if thr != thr else thr
            if self._threshold_db is not None:
                amp = (10.0 ** expo, 10.0 ** (thr / 10.0), self._amp_prm)
        return M, amp, np.array([v**2 for v in sv.tolist()]) if len(sv) else _EMPTY

    def _room(self, n: int) -> None:
        """Scratch arrays for at least ``n`` candidates of an assignment (``tracker_scan``'s fallback outputs)."""
        if len(self._sf) < n:
            self._si, self._sf = np.empty(2 * n, np.int64), np.empty(2 * n)

    def _scan_tracks(self, M: np.ndarray, amp: tuple, sq: np.ndarray, t: float) -> _Stack:  # noqa: N803
        """Predict every track to the scan time ``t`` (:meth:`KalmanCV.predict`), associate the detections (GNN) and
        apply the pairs: score increments and Kalman updates (the radar velocity when valid), the clutter map (from
        the detections no confirmed track explains), M-of-N + SPRT confirmation, deletion (a lost confirmed track
        goes to ``_lost``), the merge (of two confirmed tracks of one ship the younger goes). One kernel
        (``tracker_scan.scan_tracks``; ``linear_sum_assignment`` and ``apply_scan`` when the gated pairs compete).
        Marks the used detections in ``M``; returns the stack of the surviving tracks (the others keep their last
        state in the rows after them)."""
        cfg, st = self.config, self._st
        predict = self.t_s is not None and t > self.t_s and bool(self.tracks)
        F, Q = self._cv(t - self.t_s) if predict else self._cv(0.0)
        self.t_s = t
        n_trk, n_det = len(st.X), len(M)
        self._room(2 * n_trk * n_det)
        # x = F x, P = F P F' + Q; y = z - H x (every track i against every detection j), S = H P H' + R and
        # d2 = y' S^-1 y (gate: d2 <= gate_chi2) of the pairs that can gate: d2 >= |y|^2 / trace(S), so a pair with
        # |y|^2 > 2 gate trace(S) is outside the gate (d2 = inf: the same assignment) (gate_screen, _mahalanobis2);
        # if the GNN keeps exactly the gated pairs (_separate): L = min(cap, L + _hit_llr(d2, |S|, beta_j, amp_j)),
        # x, P updated (_update_track), c = (1 - a) c + a n, L += ln(1 - Pd) on a miss, confirmation, deletion, merge
        X, P, Fo, Io, gone, n_keep, nc = scan_tracks(
            st.X, st.P, st.F, st.I, F, Q, predict, M, *amp, sq, self._bin_edges, self._clutter_count, t, self._prm,
            self._iprm, self._si, self._sf)
        if n_keep < 0:  # GNN: linear_sum_assignment on the cost d2 + ln|S| inside the gate, 1e9 outside
            ci, cj, d2c, detc = self._si[:nc], self._si[nc:2 * nc], self._sf[:nc].copy(), self._sf[nc:2 * nc].copy()
            d2, det, cost = np.full((n_trk, n_det), np.inf), np.ones((n_trk, n_det)), np.full((n_trk, n_det), 1e9)
            d2[ci, cj], det[ci, cj] = d2c, detc
            cost[ci, cj] = np.where(d2c <= cfg.gate_chi2, d2c + np.log(detc), 1e9)
            # confirmed tracks pick first; tentative ones may only take what is left
            rows, cols = linear_sum_assignment(cost + np.where(st.I[:, I_CONF] != 0, 0.0, 1e3)[:, None])
            keep = ~(d2[rows, cols] > cfg.gate_chi2)
            pi, pj = rows[keep].astype(np.int64), cols[keep].astype(np.int64)
            X, P, Fo, Io, gone, n_keep = apply_scan(X, P, st.F, st.I, pi, pj, d2[pi, pj], det[pi, pj], M,
                                                    self._bin_edges, self._clutter_count, t, self._prm, self._iprm)
        out = _Stack(X, P, Fo, Io)
        if not len(gone):
            return out
        # the deleted (fate 1), lost (2, to _lost) and merged (3) keep their last state, in the rows after the kept
        tracks, lost = self.tracks, set()
        for row, g in enumerate(gone.tolist(), n_keep):
            trk = tracks[g >> 2]
            trk._st, trk._row = out, row
            lost.add(g >> 2)
            if g & 3 == 2:
                self._lost.append(trk)
        self.tracks = [trk for k, trk in enumerate(tracks) if k not in lost]
        return _Stack(X[:n_keep], P[:n_keep], Fo[:n_keep], Io[:n_keep])

    def _revive(self, M: np.ndarray, t: float) -> list[Track]:  # noqa: N803
        """A lost confirmed track (occlusion, a crossing that broke the association) that gates with
        an unassigned detection comes back under its old id; returns those, in order."""
        cfg = self.config
        back: list[Track] = []
        self._lost = lost = [trk for trk in self._lost if t - trk.t_lost_s <= cfg.revive_window_s]
        if lost and len(M):
            pred = self._lost_t is not None and t > self._lost_t
            F, Q = self._cv(t - self._lost_t) if pred else self._cv(0.0)
            old = [pred and trk.t_lost_s < t for trk in lost]
            # x = F x, P = F P F' + Q of the old ones; the detections each lost track can gate with (gate_screen, the
            # pre-test of the association), in order the nearest free candidate by d2 (_mahalanobis2, S = H P H' + R,
            # y = z - H x) if d2 <= gate_chi2: _update_track with it (one kernel)
            X, P, js = revive(np.array([trk.x for trk in lost]), np.array([trk.P for trk in lost]), np.array(old), F,
                              Q, M, 2.0 * cfg.gate_chi2, cfg.gate_chi2)
            for k, (trk, j) in enumerate(zip(lost, js.tolist(), strict=True)):
                if j >= 0 or old[k]:
                    trk.kf.x, trk.kf.P = X[k], P[k]
                if j >= 0:
                    trk.misses, trk.llr, trk.t_s = 0, trk.llr_peak, t
                    back.append(trk)
            if back:
                self._lost = [trk for trk in lost if trk not in back]
        self._lost_t = t
        return back

    def _initiate(self, M: np.ndarray, st: _Stack, revived: list[Track], t: float) -> None:  # noqa: N803
        """Two-point initiation: a free detection that gates with a pending one of the previous scan starts a
        tentative track (ids from ``_next_id``); the other free detections become the new pending ones. Then the
        scan's stack: the survivors ``st`` (rows of ``self.tracks``), the ``revived`` tracks, the new ones."""
        cfg = self.config
        Mp, pr01 = self._pending if self._pending is not None else (M[:0], _EMPTY)
        dt = t - self._pending_t
        F, Q = self._cv(dt) if self._pending is not None else self._cv(0.0)
        rv = _NO_TRACKS if not revived else (np.array([trk.x for trk in revived]), np.array([trk.P for trk in revived]),
                                             np.array([trk._st.F[trk._row] for trk in revived]),
                                             np.array([trk._st.I[trk._row] for trk in revived]))
        self._room(2 * len(Mp) * len(M) + len(Mp))
        # sigma_v^2 = the radar's velocity variance, else init_velocity_sigma^2; x_pred = z_prev + v dt (v = the
        # radar's velocity, else 0); S = R_prev + R + sigma_v^2 dt^2 I, y = z - x_pred, d2 = y' S^-1 y (gate:
        # d2 <= gate_chi2); if the GNN keeps exactly the gated pairs (_separate), the new tracks: x0 = [z_prev, v],
        # P0 = blockdiag(R_prev, sigma_v^2 I), x = F x, P = F P F' + Q, L = _hit_llr(0, |R_prev|, beta_j,
        # amp_prev) + _hit_llr(d2, |S|, beta_j, amp_j) below the confirmation, the update with detection j
        X, P, Fo, Io, Mp_next, n_new = initiate_scan(st.X, st.P, st.F, st.I, *rv, Mp, pr01, self._pending is not None,
                                                     M, dt, F, Q, self._init_prm, self._next_id, t, self._si, self._sf)
        if n_new < 0:  # GNN: linear_sum_assignment on the d2 cost (NaN distances pass: not above the gate)
            n, nf = len(Mp), -1 - n_new
            d2, det = self._sf[:n * nf].reshape(n, nf), self._sf[n * nf:2 * n * nf].reshape(n, nf)
            var_v, free = self._sf[2 * n * nf:2 * n * nf + n].copy(), self._si[:nf].copy()
            rows, cols = linear_sum_assignment(np.where(d2 <= cfg.gate_chi2, d2 + np.log(det), 1e9))
            keep = ~(d2[rows, cols] > cfg.gate_chi2)
            rows, cols = rows[keep].astype(np.int64), cols[keep].astype(np.int64)
            X, P, Fo, Io, Mp_next, n_new = start_scan(st.X, st.P, st.F, st.I, *rv, Mp, pr01, M, rows, cols,
                                                      d2[rows, cols], det[rows, cols], var_v, free, F, Q,
                                                      self._init_prm, self._next_id, t)
        st = _Stack(X, P, Fo, Io)
        tracks = self.tracks + revived
        if n_new:
            tracks.extend(Track._of(i, st, 0) for i in range(self._next_id, self._next_id + n_new))
            self._next_id += n_new
        for k, trk in enumerate(tracks):
            trk._st, trk._row = st, k
        self.tracks, self._st = tracks, st
        self._pending = (Mp_next, np.array([r**2 for r in Mp_next[:, C_R + 1].tolist()]))  # Python's power
        self._pending_t = t

    def _measurements(self, scan: RadarDetections, own_e_m: float, own_n_m: float,
                      own_heading_rad: float) -> _Measurements:
        """East/north detections with their covariance, radar velocities, clutter density, amplitude LLR: the
        packed detections of :meth:`_detections` as arrays (for the tests)."""
        M, (p10, T, prm), sq = self._detections(scan, own_e_m, own_n_m, own_heading_rad)  # noqa: N806
        amp = amplitude_clip(p10, T, prm[0], prm[1], prm[2]) if prm[3] else np.zeros(len(M))
        z, R, vel, v_ok, sig_v, sv2, beta, _, rng_m, assigned = columns(M)  # noqa: N806
        sv2[v_ok] = sq
        return _Measurements(rng_m, z, R, vel, sig_v, v_ok, beta, amp, assigned, sv2)

    def _update_clutter_map(self, rng_m: np.ndarray, used_by_confirmed: np.ndarray) -> None:
        """Clutter map from the detections no confirmed track explains (exponential forgetting): the NumPy form of
        the map's update in ``track_kernels.apply_scan`` (for the measurement tests)."""
        edges = self._bin_edges  # counts per ring as np.histogram(r, bins=edges) (last ring closed)
        r = rng_m[~used_by_confirmed]
        k = np.searchsorted(edges, r, side="right") - 1
        k[r == edges[-1]] = len(edges) - 2
        counts = np.bincount(k[(k >= 0) & (k < len(edges) - 1)], minlength=len(edges) - 1)
        a = self.config.clutter_forget
        # c = (1 - a) c + a n
        self._clutter_count = (1.0 - a) * self._clutter_count + a * counts

    def confirmed(self) -> list[Track]:
        tracks = self.tracks
        return [tracks[k] for k in np.flatnonzero(self._st.I[:, I_CONF]).tolist()]

    def reports(self, assessments: dict[int, tuple[float, float, float, str]] | None = None,
                tentative_only: bool = False) -> tuple[TrackReport, ...]:
        """TrackReports of all tracks (tentative ones flagged ``confirmed=False``), or of the tentative ones."""
        nan = float("nan")
        st = self._st
        X, P = st.X.copy(), st.P.copy()  # copies, as one stack each
        ass = assessments or {}
        out = []
        for k, (tid, conf) in enumerate(st.I[:, [I_ID, I_CONF]].tolist()):
            if tentative_only and conf:
                continue
            tc, dc, ds, enc = ass.get(tid, (nan, nan, nan, "none"))
            out.append(TrackReport(tid, X[k, :2], X[k, 2:], P[k], bool(conf), tc, dc, ds, enc))
        return tuple(out)

