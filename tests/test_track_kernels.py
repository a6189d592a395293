"""The tracker's kernels (``track_kernels``) and the stacked ``Tracker`` against the former Python tracker, bit for bit.

``_FormerTracker`` is ``fusion.Tracker`` before session 6 (issue 19): one ``KalmanCV`` per track, the stacks of
``kalman.predict_many``/``update_many`` gathered per scan, scores, deletion and merge in Python. It runs next
to the new tracker on the scans of real runs (captured from ``pytest_mass.run``, with the AIS fusion's writes
into the radar tracks replayed into both), and every track's id, state, covariance, status and score, the lost
tracks, the clutter map and the reports must be the same bits after every scan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from pytest_mass_baseline import small_linalg, track_kernels
from pytest_mass_baseline.fusion import Track, Tracker, _mahalanobis2, _Measurements, _separate, gate_screen
from pytest_mass_baseline.kalman import KalmanCV, cv_matrices, predict_many, update_many
from pytest_mass_baseline.scan_kernels import gate_pairs, hit_llr, merge_pairs, pair_mahalanobis
from scipy.optimize import linear_sum_assignment

import pytest_mass
from pytest_mass.interfaces import RadarDetections

REPO = Path(__file__).resolve().parents[1]

_BLAS_MISMATCHES = small_linalg.numpy_mismatches()
needs_modelled_blas = pytest.mark.skipif(
    _BLAS_MISMATCHES != 0, reason="the kernels' products and solves are small_linalg's, which equal NumPy's BLAS only "
    f"where it is the modelled OpenBLAS kernel ({_BLAS_MISMATCHES} of 300 probes differ on this machine)")
_H_POS = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
_H_FULL = np.eye(4)
_LN_2PI = math.log(2.0 * math.pi)


@dataclass(slots=True)
class _FormerTrack:
    track_id: int
    kf: KalmanCV
    t_s: float
    llr: float = 0.0
    llr_peak: float = 0.0
    hits: int = 2
    misses: int = 0
    confirmed: bool = False
    t_lost_s: float = math.inf
    history: list[bool] = field(default_factory=lambda: [True, True])

    @property
    def x(self) -> np.ndarray:
        return self.kf.x

    @property
    def P(self) -> np.ndarray:  # noqa: N802 - filter notation
        return self.kf.P



class _FormerTracker(Tracker):
    """``fusion.Tracker`` as it was (its ``_measurements`` and helpers are unchanged and inherited)."""

    def __init__(self) -> None:
        super().__init__()
        self.tracks = []
        self._stack = None

    def _update_track(self, trk: _FormerTrack, z: np.ndarray, R: np.ndarray, vel: np.ndarray, v_ok: bool,
                      sig_v: float) -> None:
        """Kalman update of one track (:meth:`KalmanCV.update`, the Joseph form), with the radar velocity if valid."""
        if v_ok:
            # z = [e, n, v_e, v_n], R = blockdiag(R_pos, sigma_v^2 I), H = I
            zz = np.array([z[0], z[1], vel[0], vel[1]])
            RR = np.zeros((4, 4))
            RR[:2, :2] = R
            RR[2, 2] = RR[3, 3] = sig_v**2
            trk.kf.update(zz, R=RR, H=_H_FULL)
        else:
            # z = [e, n], H = [I 0]
            trk.kf.update(z, R=R, H=_H_POS)

    def update(self, scan: RadarDetections, own_e_m: float, own_n_m: float, own_heading_rad: float,
               own_ve_mps: float = 0.0, own_vn_mps: float = 0.0, t_obs_s: float | None = None) -> None:
        """Process one radar scan. ``own_*`` is the own-ship estimate at ``t_obs_s`` (default scan time).

        Steps: predict the tracks to the scan time, convert the detections, GNN association and
        update, clutter map, scores / confirmation / deletion, merge, revival of lost tracks,
        two-point initiation.
        """
        t = float(scan.t_s)
        if t_obs_s is not None and t_obs_s != t:  # move the own position back to the scan time
            own_e_m -= own_ve_mps * (t_obs_s - t)
            own_n_m -= own_vn_mps * (t_obs_s - t)
        self._predict(t)
        meas = self._measurements(scan, own_e_m, own_n_m, own_heading_rad)
        hit, used_by_confirmed = self._associate(meas)
        self._update_clutter_map(meas.range_m, used_by_confirmed)
        self.tracks = self._merge(self._score_and_delete(hit, t))
        self._revive(meas, t)
        self._initiate(meas, t)

    def _predict(self, t: float) -> None:
        """Predict every track to the scan time ``t`` (:meth:`KalmanCV.predict`, all tracks as one stack)."""
        if self.t_s is not None and t > self.t_s and self.tracks:
            F, Q = self._cv(t - self.t_s)
            # x = F x, P = F P F' + Q
            x, P = predict_many(np.array([trk.kf.x for trk in self.tracks]),
                                np.array([trk.kf.P for trk in self.tracks]), F, Q)
            for k, trk in enumerate(self.tracks):
                trk.kf.x, trk.kf.P = x[k], P[k]
            self._stack = (x, P)  # the tracks' states as one stack, until the association updates them
        else:
            self._stack = None
        self.t_s = t

    def _associate(self, meas: _Measurements) -> tuple[np.ndarray, np.ndarray]:
        """GNN association of the detections to the tracks, and the Kalman update of each pair.

        Marks the used detections in ``meas.assigned``; returns which tracks were hit and which
        detections a confirmed track explains.
        """
        cfg = self.config
        n_det = len(meas.range_m)
        used_by_confirmed = np.zeros(n_det, bool)
        n_trk = len(self.tracks)
        hit = np.zeros(n_trk, bool)
        if not (n_trk and n_det):
            return hit, used_by_confirmed
        if self._stack is not None:
            X, Pp = self._stack[0][:, :2], self._stack[1][:, :2, :2]
        else:
            X = np.array([trk.kf.x[:2] for trk in self.tracks])
            Pp = np.array([trk.kf.P[:2, :2] for trk in self.tracks])
        # y = z - H x (every track i against every detection j), S = H P H' + R and d2 = y' S^-1 y (gate: d2 <=
        # gate_chi2) of the pairs that can gate: d2 >= |y|^2 / trace(S), so a pair with |y|^2 > 2 gate trace(S) is
        # outside the gate (and keeps d2 = inf: the same assignment); one kernel (gate_screen, _mahalanobis2)
        d2, det, i, j, d2c, detc = gate_pairs(meas.z, X, Pp, meas.R, 2.0 * cfg.gate_chi2)
        # cost = d2 + ln|S| inside the gate (GNN on the likelihood), 1e9 outside
        gated = d2c <= cfg.gate_chi2
        cc = np.where(gated, d2c + np.log(detc), 1e9)
        if _separate(d2c, cc, i, j, gated, n_trk, n_det):  # the assignment is the gated pairs themselves
            pairs = list(zip(i[gated].tolist(), j[gated].tolist(), strict=True))
        else:
            cost = np.full((n_trk, n_det), 1e9)
            cost[i, j] = cc
            # confirmed tracks pick first; tentative ones may only take what is left
            bias = np.array([0.0 if trk.confirmed else 1e3 for trk in self.tracks])[:, None]
            # GNN: linear_sum_assignment on the d2 cost
            rows, cols = linear_sum_assignment(cost + bias)
            pairs = [(i, j) for i, j in zip(rows.tolist(), cols.tolist(), strict=True) if not d2[i, j] > cfg.gate_chi2]
        pi, pj = np.array([p[0] for p in pairs], np.int64), np.array([p[1] for p in pairs], np.int64)
        # L = min(cap, L + _hit_llr(d2, |S|, beta_j, amp_j)) of each pair (the increments in one kernel)
        conf = []
        for i, add in zip(pi.tolist(), hit_llr(math.log(cfg.p_detect), _LN_2PI, d2, det, meas.beta, meas.amp, pi,
                                               pj).tolist(), strict=True):
            trk = self.tracks[i]
            trk.llr = min(cfg.llr_cap, trk.llr + add)
            conf.append(trk.confirmed)
        hit[pi] = True
        meas.assigned[pj] = True
        used_by_confirmed[pj] = conf
        self._update_tracks([self.tracks[i] for i, _ in pairs], [j for _, j in pairs], meas,
                            None if self._stack is None else [i for i, _ in pairs])
        self._stack = None
        return hit, used_by_confirmed

    def _update_tracks(self, tracks: list[_FormerTrack], js: list[int], meas: _Measurements,
                       rows: list[int] | None = None) -> None:
        """:meth:`_update_track` of ``tracks[k]`` with detection ``js[k]`` for all k, as two stacks (with and
        without the radar velocity): the same numbers as one update after the other. ``rows``: the tracks'
        rows in the predicted stack (their current states), else their states are gathered."""
        jv = np.asarray(js, np.int64)
        ok = meas.v_ok[jv] if len(jv) else np.zeros(0, bool)
        for with_v in (True, False):
            sel = np.flatnonzero(ok == with_v)
            if not len(sel):
                continue
            trks = [tracks[k] for k in sel.tolist()]
            j = jv[sel]
            if rows is None:
                x, P = np.array([trk.kf.x for trk in trks]), np.array([trk.kf.P for trk in trks])
            else:
                r = np.asarray(rows, np.int64)[sel]
                x, P = self._stack[0][r], self._stack[1][r]
            if with_v:
                # z = [e, n, v_e, v_n], R = blockdiag(R_pos, sigma_v^2 I), H = I
                z = np.concatenate((meas.z[j], meas.vel[j]), axis=1)
                R = np.zeros((len(j), 4, 4))
                R[:, :2, :2] = meas.R[j]
                R[:, 2, 2] = R[:, 3, 3] = [s**2 for s in meas.sig_v[j].tolist()]  # Python's power, as one by one
                x, P = update_many(x, P, z, R, _H_FULL)
            else:
                # z = [e, n], H = [I 0]
                x, P = update_many(x, P, meas.z[j], meas.R[j], _H_POS)
            for k, trk in enumerate(trks):
                trk.kf.x, trk.kf.P = x[k], P[k]

    def _update_clutter_map(self, rng_m: np.ndarray, used_by_confirmed: np.ndarray) -> None:
        """Clutter map from the detections no confirmed track explains (exponential forgetting)."""
        edges = self._bin_edges  # counts per ring as np.histogram(r, bins=edges) (last ring closed)
        r = rng_m[~used_by_confirmed]
        k = np.searchsorted(edges, r, side="right") - 1
        k[r == edges[-1]] = len(edges) - 2
        counts = np.bincount(k[(k >= 0) & (k < len(edges) - 1)], minlength=len(edges) - 1)
        a = self.config.clutter_forget
        # c = (1 - a) c + a n
        self._clutter_count = (1.0 - a) * self._clutter_count + a * counts

    def _score_and_delete(self, hit: np.ndarray, t: float) -> list[_FormerTrack]:
        """Track scores, M-of-N + SPRT confirmation, and deletion; returns the surviving tracks."""
        cfg = self.config
        ln_miss = math.log(1.0 - cfg.p_detect)
        survivors: list[_FormerTrack] = []
        for i, trk in enumerate(self.tracks):
            trk.t_s = t
            if hit[i]:
                trk.misses = 0
                trk.hits += 1
            else:
                trk.misses += 1
                # L = L + ln(1 - Pd)
                trk.llr += ln_miss
            trk.llr_peak = max(trk.llr_peak, trk.llr)
            if not trk.confirmed:
                trk.history.append(bool(hit[i]))
                if trk.llr >= cfg.llr_confirm and sum(trk.history[-cfg.confirm_n:]) >= cfg.confirm_m:
                    trk.confirmed = True
                elif trk.llr < trk.llr_peak - cfg.llr_drop_tentative or trk.misses > cfg.max_misses_tentative:
                    continue
            elif trk.misses >= cfg.max_misses_confirmed or trk.llr < trk.llr_peak - cfg.llr_drop_confirmed:
                trk.t_lost_s = t
                self._lost.append(trk)
                continue
            if math.sqrt(max(trk.kf.P[0, 0], trk.kf.P[1, 1])) > cfg.max_pos_sigma_m:
                continue
            survivors.append(trk)
        return survivors

    def _revive(self, meas: _Measurements, t: float) -> None:
        """A lost confirmed track (occlusion, a crossing that broke the association) that gates with
        an unassigned detection comes back under its old id."""
        cfg = self.config
        self._lost = [trk for trk in self._lost if t - trk.t_lost_s <= cfg.revive_window_s]
        if self._lost and len(meas.range_m):
            if self._lost_t is not None and t > self._lost_t:
                F, Q = self._cv(t - self._lost_t)
                old = [trk for trk in self._lost if trk.t_lost_s < t]
                if old:  # x = F x, P = F P F' + Q
                    x, P = predict_many(np.array([trk.kf.x for trk in old]), np.array([trk.kf.P for trk in old]), F, Q)
                    for k, trk in enumerate(old):
                        trk.kf.x, trk.kf.P = x[k], P[k]
            z, R, assigned = meas.z, meas.R, meas.assigned
            lost = list(self._lost)
            # the detections each lost track can gate with (the pre-test of _associate): the nearest free candidate
            # by d2 is among them whenever it gates
            Pl = np.array([trk.kf.P[:2, :2] for trk in lost])
            li, lj = gate_screen(z[None, :, :] - np.array([trk.kf.x[:2] for trk in lost])[:, None, :],
                             Pl[:, 0, 0] + Pl[:, 1, 1], R[:, 0, 0] + R[:, 1, 1], 2.0 * cfg.gate_chi2)
            near: list[list[int]] = [[] for _ in lost]
            for n, j in zip(li.tolist(), lj.tolist(), strict=True):
                near[n].append(j)
            free = (~assigned & (meas.amp >= 0.0)).tolist()
            n_free = sum(free)
            for n, trk in enumerate(lost):
                if not n_free:
                    break
                cand = np.array([j for j in near[n] if free[j]], np.int64)
                if not len(cand):
                    continue
                # S = H P H' + R
                S = trk.kf.P[None, :2, :2] + R[cand]
                # y = z - H x
                y = z[cand] - trk.kf.x[None, :2]
                # d2 = y' S^-1 y  (gate: d2 <= gate_chi2), nearest candidate
                d2, det = _mahalanobis2(y, S)
                k = int(np.argmin(d2))
                if d2[k] <= cfg.gate_chi2:
                    j = int(cand[k])
                    self._update_track(trk, z[j], R[j], meas.vel[j], bool(meas.v_ok[j]), float(meas.sig_v[j]))
                    trk.misses, trk.llr, trk.t_s = 0, trk.llr_peak, t
                    assigned[j] = True
                    free[j] = False
                    n_free -= 1
                    self._lost.remove(trk)
                    self.tracks.append(trk)
        self._lost_t = t

    def _initiate(self, meas: _Measurements, t: float) -> None:
        """Two-point initiation: a free detection that gates with a pending one of the previous scan
        starts a tentative track; the other free detections become the new pending ones."""
        cfg = self.config
        z, R = meas.z, meas.R
        free = np.flatnonzero(~meas.assigned & (meas.range_m >= cfg.init_min_range_m))
        used = np.zeros(len(free), bool)
        if self._pending is not None and len(free) and len(self._pending[0]):
            pz, pR, pv, pok, psig, pamp = self._pending
            dt = t - self._pending_t
            var_v = np.where(pok, psig**2, cfg.init_velocity_sigma_mps**2)
            # x_pred = z_prev + v dt  (v = the radar's velocity, else 0)
            pred = pz + np.where(pok[:, None], pv, 0.0) * dt
            # S = R_prev + R + sigma_v^2 dt^2 I, y = z - x_pred, d2 = y' S^-1 y  (gate: d2 <= gate_chi2): one kernel
            d2, det = pair_mahalanobis(pz, pR, pred, var_v * dt * dt, z[free], R[free])
            gated = d2 <= cfg.gate_chi2
            cost = np.where(gated, d2 + np.log(det), 1e9)
            gi, gj = np.nonzero(gated)
            if _separate(d2, cost, gi, gj, np.ones(len(gi), bool), *d2.shape):  # the GNN keeps the gated pairs
                rows, cols = gi, gj
            else:  # GNN: linear_sum_assignment on the d2 cost (NaN distances pass: not above the gate)
                rows, cols = linear_sum_assignment(cost)
                keep = ~(d2[rows, cols] > cfg.gate_chi2)
                rows, cols = rows[keep], cols[keep]
            if len(rows):
                self._start_tracks(meas, free[cols], rows, (pz, pR, pv, pok, var_v, pamp), d2[rows, cols],
                                   det[rows, cols], *self._cv(dt), t)
                used[cols] = True
        rest = free[~used]
        self._pending = (z[rest], R[rest], meas.vel[rest], meas.v_ok[rest], meas.sig_v[rest], meas.amp[rest])
        self._pending_t = t

    def _start_tracks(self, meas: _Measurements, js: np.ndarray, rows: np.ndarray, pending: tuple[np.ndarray, ...],
                      d2: np.ndarray, det: np.ndarray, F: np.ndarray, Q: np.ndarray, t: float) -> None:  # noqa: N803
        """Tentative tracks from the pending detections ``rows`` (of ``pending``: z, R, velocity, its validity, sigma_v^2,
        amplitude LLR) and the detections ``js``, in order; their filters predicted and updated as stacks (the
        numbers of one track after the other, ``kalman``)."""
        cfg = self.config
        pz, pR, pv, pok, var_v, pamp = (a[rows] for a in pending)
        n = len(rows)
        # x0 = [z_prev, v]  (v = the radar's velocity, else 0); P0 = blockdiag(R_prev, sigma_v^2 I)
        x0 = np.zeros((n, 4))
        x0[:, :2] = pz
        x0[pok, 2:] = pv[pok]
        P = np.zeros((n, 4, 4))
        P[:, :2, :2] = pR
        P[:, 2, 2] = P[:, 3, 3] = var_v
        # x = F x, P = F P F' + Q
        x0, P = predict_many(x0, P, F, Q)
        new = []
        for k, (j, d2k, detk, pa, r) in enumerate(zip(js.tolist(), d2.tolist(), det.tolist(), pamp.tolist(),
                                                      pR.tolist(), strict=True)):
            trk = _FormerTrack(self._next_id, KalmanCV(x0[k], P[k]), t)
            self._next_id += 1
            beta_j = float(meas.beta[j])
            llr0 = self._hit_llr(0.0, r[0][0] * r[1][1] - r[0][1] ** 2, beta_j, pa)
            trk.llr = llr0 + self._hit_llr(d2k, detk, beta_j, float(meas.amp[j]))
            trk.llr = min(trk.llr, cfg.llr_confirm - 1e-6)  # two hits never confirm on their own
            trk.llr_peak = trk.llr
            new.append(trk)
        self._update_tracks(new, js.tolist(), meas)
        self.tracks.extend(new)

    def _merge(self, tracks: list[_FormerTrack]) -> list[_FormerTrack]:
        """Drop the younger of two confirmed tracks that describe the same ship."""
        conf = [t for t in tracks if t.confirmed]
        if len(conf) < 2:
            return tracks
        drop: set[int] = set()
        # candidate pairs (a < b) by a test with a margin (one kernel), then the exact test in pair order (the drops
        # of the plain double loop)
        ia, ib = merge_pairs(np.array([t.kf.x for t in conf]), (1.001 * self.config.merge_distance_m) ** 2, 2.002**2)
        for a, b in zip(ia.tolist(), ib.tolist(), strict=True):
            ta, tb = conf[a], conf[b]
            if ta.track_id in drop or tb.track_id in drop:
                continue
            dp = math.hypot(ta.x[0] - tb.x[0], ta.x[1] - tb.x[1])
            dv = math.hypot(ta.x[2] - tb.x[2], ta.x[3] - tb.x[3])
            if dp < self.config.merge_distance_m and dv < 2.0:
                drop.add(max(ta.track_id, tb.track_id))
        return [t for t in tracks if t.track_id not in drop]

    def confirmed(self) -> list[_FormerTrack]:
        return [t for t in self.tracks if t.confirmed]

    def reports(self, assessments=None, tentative_only: bool = False):  # noqa: ANN001, ANN201
        nan = float("nan")
        return tuple(pytest_mass.interfaces.TrackReport(
            trk.track_id, trk.x[:2].copy(), trk.x[2:].copy(), trk.P.copy(), trk.confirmed,
            *(assessments or {}).get(trk.track_id, (nan, nan, nan, "none")))
            for trk in self.tracks if not (tentative_only and trk.confirmed))


# ------------------------------------------------------------------------------------------- the oracle
def _capture(case: str, weather: str | None) -> list[tuple]:
    """The scans (and arguments) the tracker gets in a closed-loop run, with each track's x and P just before the
    call (the AIS fusion writes fused states into radar tracks between scans)."""
    calls = []
    update = Tracker.update

    def spy(self, scan, *args, **kwargs):  # noqa: ANN001, ANN202
        calls.append((scan, args, kwargs, [(t.track_id, t.x.copy(), t.P.copy()) for t in self.tracks]))
        return update(self, scan, *args, **kwargs)

    Tracker.update = spy
    try:
        pytest_mass.run(pytest_mass.load_scenario(REPO / case), **({"weather": weather} if weather else {}))
    finally:
        Tracker.update = update
    return calls


def _state(tr: Tracker) -> tuple:
    def row(t):  # noqa: ANN001, ANN202
        return (t.track_id, t.x.tobytes(), t.P.tobytes(), bool(t.confirmed), t.hits, t.misses, t.llr, t.llr_peak,
                list(t.history)[-tr.config.confirm_n:], t.t_s, t.t_lost_s)
    reps = [(r.track_id, r.position_m.tobytes(), r.velocity_mps.tobytes(), r.covariance.tobytes(), r.confirmed)
            for r in tr.reports()]
    return ([row(t) for t in tr.tracks], [row(t) for t in tr._lost], tr._clutter_count.tobytes(), tr._next_id,
            [row(t) for t in tr.confirmed()], reps, tr._threshold_db)


def _same_float(a, b) -> bool:  # noqa: ANN001
    return a == b or (a != a and b != b)


@needs_modelled_blas
@pytest.mark.parametrize(("case", "weather"), [("scenarios/imazu/imazu_14.yaml", None),
                                               ("scenarios/imazu/imazu_14.yaml", "moderate"),
                                               ("scenarios/sensors/radar_blackout_crossing.yaml", None),
                                               ("benchmarks/open_sea/open_sea_030.yaml", None)])
def test_tracker_equals_the_former_tracker_on_captured_runs(case: str, weather: str | None) -> None:
    calls = _capture(case, weather)
    old, new = _FormerTracker(), Tracker()
    events = {"lost": 0, "revived": 0, "confirmed": 0, "ais_writes": 0}
    for scan, args, kwargs, pre in calls:
        for tr in (old, new):
            by = {t.track_id: t for t in tr.tracks}
            for tid, x, P in pre:  # noqa: N806
                t = by[tid]
                if not (np.array_equal(t.kf.x, x) and np.array_equal(t.kf.P, P)):
                    t.kf.x, t.kf.P = x.copy(), P.copy()
                    events["ais_writes"] += tr is new
        lost_before = {t.track_id for t in old._lost}
        for tr in (old, new):
            tr.update(scan, *args, **kwargs)
        a, b = _state(old), _state(new)
        assert a[:6] == b[:6] and _same_float(a[6] if a[6] is not None else math.nan,
                                              b[6] if b[6] is not None else math.nan), f"scan at {scan.t_s} s"
        events["lost"] += len({t.track_id for t in old._lost} - lost_before)
        events["revived"] += len(lost_before & {t.track_id for t in old.tracks})
        events["confirmed"] += len(old.confirmed())
    # the paths the comparison went through (it would prove little on scans of only tentative clutter tracks)
    assert events["lost"] and events["confirmed"], events
    if "open_sea" in case:
        assert events["revived"] and events["ais_writes"], events


# ------------------------------------------------------------------------------------------- the kernels
def _spd(rng: np.random.Generator, scale: np.ndarray) -> np.ndarray:
    a = rng.standard_normal((len(scale), len(scale))) * scale[:, None]
    return a @ a.T + np.eye(len(scale))


@needs_modelled_blas
def test_kalman_kernels_equal_kalmancv() -> None:
    """predict_all and update_detection (its selector shortcuts and, with a zero or non-finite-free zero entry, the
    plain BLAS form) against KalmanCV's NumPy predict/update and the stacked predict_many, bit for bit."""
    rng = np.random.default_rng(19)
    F, Q = cv_matrices(2.5, 0.05)  # noqa: N806
    h_pos = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    for it in range(3000):
        n = int(rng.integers(1, 5))
        X = rng.standard_normal((n, 4)) * [3000.0, 3000.0, 5.0, 5.0]  # noqa: N806
        P = np.array([_spd(rng, np.array([30.0, 30.0, 1.0, 1.0])) for _ in range(n)])  # noqa: N806
        if it % 5 == 0:  # exact zeros, as in a new track's covariance and a state at the origin
            P[:, 0, 3] = P[:, 3, 0] = 0.0
            X[:, int(rng.integers(0, 4))] = 0.0
        xp, Pp = track_kernels.predict_all(X, P, F, Q)  # noqa: N806
        xs, Ps = predict_many(X, P, F, Q)  # noqa: N806
        assert xp.tobytes() == xs.tobytes() and Pp.tobytes() == Ps.tobytes()
        kf = KalmanCV(X[0].copy(), P[0].copy())
        kf.predict(F, Q)
        assert xp[0].tobytes() == kf.x.tobytes() and Pp[0].tobytes() == kf.P.tobytes()
        R = _spd(rng, np.array([10.0, 10.0]))  # noqa: N806
        z, vel, sv = xp[0, :2] + rng.standard_normal(2) * 20.0, xp[0, 2:] + rng.standard_normal(2), rng.uniform(0.2, 3)
        for v_ok, x0, P0 in ((False, xp[0], Pp[0]), (True, xp[0], Pp[0]), (False, X[0], P[0]), (True, X[0], P[0])):
            kf = KalmanCV(x0.copy(), P0.copy())
            if v_ok:
                RR = np.zeros((4, 4))  # noqa: N806
                RR[:2, :2], RR[2, 2], RR[3, 3] = R, sv**2, sv**2
                kf.update(np.concatenate((z, vel)), RR, np.eye(4))
            else:
                kf.update(z, R, h_pos)
            x, P1 = track_kernels.update_detection(x0, P0, z, R, vel, v_ok, sv**2)  # noqa: N806
            assert x.tobytes() == kf.x.tobytes() and P1.tobytes() == kf.P.tobytes()
        xu, Pu = update_many(xp, Pp, xp[:, :2] + 5.0, np.repeat(R[None], n, 0), h_pos)  # noqa: N806
        for k in range(n):
            x, P1 = track_kernels.update_detection(xp[k], Pp[k], xp[k, :2] + 5.0, R, vel, False, 0.0)  # noqa: N806
            assert x.tobytes() == xu[k].tobytes() and P1.tobytes() == Pu[k].tobytes()


def test_merge_drop_equals_the_former_merge() -> None:
    """merge_drop against the former _merge (candidate pairs, then CPython's hypot in pair order, the younger id
    dropped unless one of the two already is), with pairs at the thresholds."""
    rng = np.random.default_rng(7)
    cfg = Tracker().config
    d = cfg.merge_distance_m
    for _ in range(400):
        n = int(rng.integers(2, 12))
        x = np.zeros((n, 4))
        for k in range(n):
            base = x[int(rng.integers(0, k))] if k and rng.random() < 0.7 else rng.normal(0.0, 200.0, 4)
            ang = rng.uniform(0.0, 2.0 * math.pi)
            r = d * float(rng.choice([0.5, 1.0, 1.0 - 1e-16, 1.0005, 2.0]))
            x[k, :2] = base[:2] + r * np.array([math.sin(ang), math.cos(ang)])
            x[k, 2:] = base[2:] + float(rng.choice([0.5, 2.0, 1.999999, 3.0])) * np.array([math.cos(ang), 0.0])
        ids = rng.permutation(np.arange(1, 100))[:n].astype(np.int64)
        tracks = [_FormerTrack(int(i), KalmanCV(x[k], np.eye(4)), 0.0, confirmed=True) for k, i in enumerate(ids)]
        want = {t.track_id for t in _FormerTracker()._merge(tracks)}
        drop = track_kernels.merge_drop(x, np.arange(n), ids, (1.001 * d) ** 2, 2.002**2, d, 2.0)
        assert {int(i) for i in ids[~drop]} == want


def test_a_track_is_a_view_of_the_stack_and_assigning_copies() -> None:
    """Track(...) holds its own state; assigning x or P (as the AIS fusion does) leaves views handed out before
    unchanged, as replacing the former filter's arrays did."""
    trk = Track(5, KalmanCV(np.arange(4.0), np.eye(4)), 1.0, hits=7, confirmed=True)
    assert trk.kf is trk and trk.hits == 7 and trk.confirmed and trk.history == [True, True]
    before = trk.x
    trk.kf.x = np.ones(4)
    trk.kf.P = 2.0 * np.eye(4)
    assert before.tolist() == [0.0, 1.0, 2.0, 3.0] and trk.x.tolist() == [1.0] * 4 and trk.P[0, 0] == 2.0
    trk.llr, trk.misses = 3.5, 2
    assert trk.llr == 3.5 and trk.misses == 2 and trk.t_lost_s == math.inf
