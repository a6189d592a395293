"""Situational awareness: CPA/TCPA with uncertainty, COLREG classification, the CA trigger.

* CPA of two constant-velocity ships: relative position ``p = p_t - p_o``, relative velocity
  ``w = v_t - v_o``; ``TCPA = -p.w / |w|^2``, ``DCPA = |p + w TCPA|`` (e.g. Lenart 1983; Fossen
  2021, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., ch. 11).
  The uncertainty is linearised through the *signed* miss distance ``(p x w) / |w|`` (smooth, unlike
  ``|.|``) with an analytic Jacobian and the 4x4 track covariance.
* COLREG classification (Rules 13-17) by the target's relative bearing from the own bow and its
  aspect (the own ship's bearing from the target's bow), sectors as in Kuwata et al. 2014,
  *Safe maritime autonomous navigation with COLREGS, using velocity obstacles*, IEEE JOE 39(1),
  and Tam & Bucknall 2010: overtaking when approaching from more than 22.5 deg abaft the beam.
* CA trigger per track with hysteresis and uncertainty awareness. DCPA/TCPA for the trigger are
  evaluated with the own velocity *the ship would have on its route* (not the manoeuvring one), so
  the avoidance manoeuvre itself cannot release the trigger and cause an on/off loop:

  - arm when ``|DCPA| + k sigma < d_safe`` and ``0 < TCPA < t_max`` (confident threat), or, inside
    ``t_urgent``, when ``|DCPA| - k sigma < d_safe`` (possible threat close in), for ``k_on`` scans;
  - release only when passed (``TCPA < 0`` and the range opening) or ``|DCPA| - k sigma > d_release``
    (``d_release > d_safe``), for ``k_off`` consecutive scans.

  The encounter class is locked at activation and kept until release.
* Forbidden side (COLREG Rule 19(d), which also agrees with Rules 14, 15 and 17(c)): locked at
  activation from the target's relative bearing ``beta`` then, with the own course at that moment as
  the reference: a target forward of the beam forbids alterations to port of the reference (19(d)(i),
  except a vessel the own ship is overtaking); one abeam or abaft forbids alterations towards it
  (19(d)(ii)). The sides are kept in every visibility: in good visibility they are the turns
  Rules 14, 15 and 17(c) rule out as well, and the visibility estimate (``visibility.py``) can lag.
  A target that arms the trigger inside ``close_quarters_m`` has no forbidden side, and while it is
  active no side is forbidden for any target: close quarters exist already, and the action that
  best avoids collision governs (Rules 17(b) and 2(b)).
  While a target forward of the beam is still before its CPA (``tcpa_now_s``, with the actual own
  velocity), neither a clear DCPA nor a passing judged on the route velocity releases the trigger
  (the return to the route would be the forbidden port alteration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pytest_mass.interfaces import wrap_angle

from .situation_kernels import N_SCENE, S_CLS, S_GEO, S_SIGMA, scene


def cpa(p_rel_m: tuple[float, float], w_rel_mps: tuple[float, float]) -> tuple[float, float]:
    """(TCPA s, DCPA m) of a target at relative position ``p`` moving with relative velocity ``w``.

    For ``|w| ~ 0`` the range never changes: TCPA = 0 and DCPA = current range.
    """
    pe, pn = p_rel_m
    we, wn = w_rel_mps
    w2 = we * we + wn * wn
    if w2 < 1e-12:
        return 0.0, math.hypot(pe, pn)
    tcpa = -(pe * we + pn * wn) / w2
    return tcpa, math.hypot(pe + we * tcpa, pn + wn * tcpa)


def cpa_with_sigma(own_pos_m: tuple[float, float], own_vel_mps: tuple[float, float],
                   x_target: np.ndarray, P_target: np.ndarray) -> tuple[float, float, float, float]:
    """(TCPA, DCPA, sigma_DCPA, sigma_TCPA) with first-order propagation of the track covariance.

    Signed miss distance ``m = (pe wn - pn we)/|w|`` with gradient w.r.t. ``[pe, pn, we, wn]``:
    ``dm/dp = [wn, -we]/|w|`` and ``dm/dw = [-pn, pe]/|w| - m w/|w|^2``;
    ``TCPA = -(p.w)/|w|^2`` with ``dT/dp = -w/|w|^2`` and ``dT/dw = -p/|w|^2 - 2 T w/|w|^2``.
    """
    pe = float(x_target[0]) - own_pos_m[0]
    pn = float(x_target[1]) - own_pos_m[1]
    we = float(x_target[2]) - own_vel_mps[0]
    wn = float(x_target[3]) - own_vel_mps[1]
    w2 = we * we + wn * wn
    if w2 < 1e-8:
        rng = math.hypot(pe, pn)
        sig = math.sqrt(max(0.0, float(P_target[0, 0] + P_target[1, 1]) / 2.0))
        return 0.0, rng, sig, math.inf
    w = math.sqrt(w2)
    m = (pe * wn - pn * we) / w
    tcpa = -(pe * we + pn * wn) / w2
    g_m = np.array([wn / w, -we / w, -pn / w - m * we / w2, pe / w - m * wn / w2])
    g_t = np.array([-we / w2, -wn / w2, -pe / w2 - 2.0 * tcpa * we / w2, -pn / w2 - 2.0 * tcpa * wn / w2])
    P = np.asarray(P_target, float)
    var_m = float(g_m @ P @ g_m)
    var_t = float(g_t @ P @ g_t)
    return tcpa, abs(m), math.sqrt(max(var_m, 0.0)), math.sqrt(max(var_t, 0.0))


def classify_encounter(own_pos_m: tuple[float, float], own_course_rad: float,
                       tgt_pos_m: tuple[float, float], tgt_vel_mps: tuple[float, float],
                       head_on_sector_rad: float = math.radians(15.0),
                       overtaking_aspect_rad: float = math.radians(112.5)) -> str:
    """COLREG class of the situation, from the own ship's point of view (Rules 13-17).

    ``beta`` = relative bearing of the target from the own bow, ``alpha`` = relative bearing of the
    own ship from the target's bow (its aspect), both in (-pi, pi]:

    * ``overtaking`` (Rule 13, own is give-way): own ship more than 22.5 deg abaft the target's
      beam (``|alpha| > 112.5 deg``) and the target ahead of the own beam (``|beta| < 90 deg``);
    * ``overtaken`` (Rule 13, own stands on): the target more than 22.5 deg abaft the own beam
      (``|beta| > 112.5 deg``) and the own ship ahead of the target's beam;
    * ``head_on`` (Rule 14): nearly reciprocal, ``|beta| < 15 deg`` and ``|alpha| < 15 deg``;
    * ``crossing_give_way`` (Rule 15): the target on the own starboard side (``0 <= beta < 112.5``);
    * ``crossing_stand_on`` (Rule 17): the target on the own port side.

    A target with (almost) no speed has no aspect; it is classified by ``beta`` only.
    """
    de = tgt_pos_m[0] - own_pos_m[0]
    dn = tgt_pos_m[1] - own_pos_m[1]
    bearing_to_tgt = math.atan2(de, dn)
    beta = wrap_angle(bearing_to_tgt - own_course_rad)
    tgt_speed = math.hypot(tgt_vel_mps[0], tgt_vel_mps[1])
    if tgt_speed < 0.3:
        if abs(beta) < head_on_sector_rad:
            return "head_on"
        return "crossing_give_way" if beta >= 0 else "crossing_stand_on"
    tgt_course = math.atan2(tgt_vel_mps[0], tgt_vel_mps[1])
    alpha = wrap_angle(bearing_to_tgt + math.pi - tgt_course)
    if abs(alpha) > overtaking_aspect_rad and abs(beta) < math.pi / 2:
        return "overtaking"
    if abs(beta) > overtaking_aspect_rad and abs(alpha) < math.pi / 2:
        return "overtaken"
    if abs(beta) < head_on_sector_rad and abs(alpha) < head_on_sector_rad:
        return "head_on"
    return "crossing_give_way" if beta >= 0 else "crossing_stand_on"


GEOMETRIES = ("head_on", "crossing_give_way", "crossing_stand_on", "overtaking", "overtaken")  # cpa_geometry's classes
_HEAD_ON_RAD = math.radians(15.0)  # classify_encounter's defaults
_OVERTAKING_RAD = math.radians(112.5)


def closes_ahead(q0_m: tuple[float, float], v_target_mps: tuple[float, float], v_cand: np.ndarray,
                 limit_m: float) -> np.ndarray:
    """(C,) whether each own velocity ``v_cand`` (C, 2) closes a vessel being overtaken from forward of her beam.

    ``q0_m`` is the own position relative to her, her heading from ``v_target_mps``. Only while the own
    ship is forward of her beam (``q0 . v_t > 0``) and nearer than ``limit_m``: there a candidate closes
    when the range rate ``q0 . (v - v_t) / |q0|`` is negative. Holding this, the range never falls inside
    her bow sector below what it was when the own ship drew ahead of her beam, so the closest approach of
    the overtaking lies abeam or abaft (Rule 13(a), (d): keep out of the way until finally past and clear).
    """
    vt = np.asarray(v_target_mps, float)
    q0 = np.asarray(q0_m, float)
    if math.hypot(vt[0], vt[1]) < 0.3 or math.hypot(q0[0], q0[1]) >= limit_m or q0 @ vt <= 0.0:
        return np.zeros(len(v_cand), bool)  # no heading, abaft her beam, or out of range
    # dr/dt = q0 . (v - v_t) / |q0|
    return ((np.asarray(v_cand, float) - vt[None, :]) @ q0) < 0.0


@dataclass(slots=True)
class AwarenessConfig:
    """CA trigger thresholds (documented in stack/README.md)."""

    d_safe_m: float = 1000.0  # arm when the route DCPA is surely below this
    d_release_m: float = 1300.0  # release when the route DCPA is surely above this
    t_max_s: float = 480.0  # look-ahead for arming
    t_urgent_s: float = 240.0  # inside this, arm on a *possible* threat (lower bound)
    k_sigma: float = 2.0  # bounds are DCPA +- k sigma
    k_on: int = 2  # scans the arm condition must persist
    k_off: int = 3  # scans the release condition must persist
    max_range_m: float = 12000.0  # tracks beyond this are ignored
    min_hits: int = 6  # a track must have this many hits before it can arm the trigger
    keep_missing_scans: int = 40  # an active track's state survives its track's absence (revival)
    close_quarters_m: float = 1000.0  # armed inside this range: no forbidden side (Rules 17(b), 2(b))


@dataclass(slots=True)
class TrackAssessment:
    track_id: int
    tcpa_s: float
    dcpa_m: float
    dcpa_sigma_m: float
    range_m: float
    range_rate_mps: float
    encounter: str  # locked while active
    active: bool
    on_count: int = 0
    off_count: int = 0
    missing_scans: int = 0
    tcpa_now_s: float = math.inf  # TCPA with the own ship's actual velocity (the CPA it is heading for)
    dcpa_now_m: float = math.inf  # DCPA with the own ship's actual velocity
    forbid_side: int = 0  # locked while active: -1 no port alteration, +1 no starboard alteration, 0 either
    close_quarters: bool = False  # armed inside close_quarters_m (locked while active)
    ref_course_rad: float = 0.0  # own course when the trigger armed; the forbidden side is measured from it
    beta_rad: float = 0.0  # relative bearing of the target from the own bow (latest scan)
    min_range_m: float = math.inf  # the closest range to this vessel so far (Rule 13: where the pass was)


def stack_states(tracks: list) -> tuple[np.ndarray, np.ndarray]:
    """The tracks' states (N, 4) and covariances (N, 4, 4) as two stacks (copies)."""
    return (np.array([trk.x for trk in tracks], float).reshape(-1, 4),
            np.array([trk.P for trk in tracks], float).reshape(-1, 4, 4))


def forbidden_side(encounter: str, beta_rad: float) -> int:
    """The side the own ship must not alter to (Rule 19(d)): -1 port, +1 starboard, 0 none.

    Forward of the beam (``|beta| < 90 deg``): no alteration to port, except when the own ship is
    overtaking (19(d)(i)); abeam or abaft: no alteration towards the target (19(d)(ii)).
    """
    if abs(beta_rad) < math.pi / 2:
        return 0 if encounter == "overtaking" else -1
    return 1 if beta_rad > 0.0 else -1


class Awareness:
    """Per-track CPA assessment and the hysteretic, uncertainty-aware CA trigger."""

    def __init__(self, config: AwarenessConfig | None = None) -> None:
        self.config = config or AwarenessConfig()
        self.state: dict[int, TrackAssessment] = {}

    @property
    def ca_active(self) -> bool:
        """Any active assessment, including one whose track is briefly lost (it may be revived)."""
        return any(a.active for a in self.state.values())

    def active_tracks(self) -> list[TrackAssessment]:
        return [a for a in self.state.values() if a.active]

    def update(self, tracks: list, own_pos_m: tuple[float, float], route_vel_mps: tuple[float, float],
               own_course_rad: float, horizon_s: float = math.inf,
               own_vel_mps: tuple[float, float] | None = None,
               states: tuple[np.ndarray, np.ndarray] | None = None,
               scene_rows: np.ndarray | None = None) -> dict[int, TrackAssessment]:
        """Assess every confirmed track against the route velocity; returns the assessments by id.

        ``tracks`` are :class:`pytest_mass_baseline.fusion.Track` objects (``.track_id``, ``.x``, ``.P``).
        ``horizon_s`` is the time left to the goal: a CPA after it is judged by the distance at the
        horizon (the voyage ends at the goal). ``own_vel_mps``: the actual own velocity, for
        ``tcpa_now_s`` (default: the route velocity). ``states``: the tracks' :func:`stack_states`, if known;
        ``scene_rows``: their ``situation_kernels.scene`` for this view (:func:`view`), if known.
        """
        cfg = self.config
        tracks = list(tracks)
        if scene_rows is None:
            scene_rows = self._scene(tracks, own_pos_m, route_vel_mps, own_course_rad, horizon_s, own_vel_mps,
                                     states)
        cols = scene_rows.tolist()
        seen = {trk.track_id for trk in tracks}
        state, get = self.state, self.state.get
        k_sigma, min_hits, max_range, t_max, d_safe = cfg.k_sigma, cfg.min_hits, cfg.max_range_m, cfg.t_max_s, \
            cfg.d_safe_m
        t_urgent, d_release = cfg.t_urgent_s, cfg.d_release_m
        for trk, tcpa, dcpa, rng, rdot, beta, tcpa_now, dcpa_now, d_eff, c, sig in zip(
                tracks, *cols[S_GEO:S_GEO + 8], cols[S_CLS], cols[S_SIGMA], strict=True):
            tid = trk.track_id
            a = get(tid)
            if a is None:
                a = TrackAssessment(tid, tcpa, dcpa, sig, rng, rdot, "none", False)
                state[tid] = a
            a.tcpa_s, a.dcpa_m, a.dcpa_sigma_m, a.range_m, a.range_rate_mps = tcpa, dcpa, sig, rng, rdot
            if rng < a.min_range_m:  # min(a.min_range_m, rng)
                a.min_range_m = rng
            a.beta_rad = beta
            a.tcpa_now_s, a.dcpa_now_m = tcpa_now, dcpa_now
            upper = d_eff + k_sigma * sig
            lower = d_eff - k_sigma * sig
            if not a.active:
                # mature (hits >= min_hits) tested last: the same truth value, the track's hits read less often
                arm = rng < max_range and 0.0 < tcpa < t_max and (
                    upper < d_safe or (tcpa < t_urgent and lower < d_safe)) and getattr(trk, "hits", min_hits) >= min_hits
                a.on_count = a.on_count + 1 if arm else 0
                geometry = GEOMETRIES[int(c)]
                a.encounter = geometry if (tcpa > 0.0 and lower < d_release) else "none"
                if a.on_count >= cfg.k_on:
                    a.active = True
                    a.encounter = geometry
                    a.off_count = 0
                    a.close_quarters = rng < cfg.close_quarters_m
                    a.forbid_side = 0 if a.close_quarters else forbidden_side(geometry, a.beta_rad)
                    a.ref_course_rad = own_course_rad
            else:
                pending = a.forbid_side != 0 and abs(a.beta_rad) < math.pi / 2 and a.tcpa_now_s > 0.0
                passed = tcpa < 0.0 and rdot > 0.0 and not pending
                clear = lower > d_release and not pending
                a.off_count = a.off_count + 1 if (passed or clear) else 0
                if a.off_count >= cfg.k_off:
                    a.active = False
                    a.on_count = 0
                    a.encounter = "none"
        out: dict[int, TrackAssessment] = {}  # the seen ones, in the state's order
        for tid, a in list(state.items()):
            if tid in seen:
                a.missing_scans = 0
                out[tid] = a
            else:
                a.missing_scans += 1
                if a.missing_scans > cfg.keep_missing_scans or not a.active:
                    del state[tid]
        return out

    @staticmethod
    def _scene(tracks: list, own_pos_m: tuple[float, float], route_vel_mps: tuple[float, float],
               own_course_rad: float, horizon_s: float, own_vel_mps: tuple[float, float] | None,
               states: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """The tracks' ``situation_kernels.scene`` (N_SCENE, N): :meth:`_geometry`'s numbers as rows."""
        if not tracks:
            return np.empty((N_SCENE, 0))
        X, P = stack_states(tracks) if states is None else states
        return scene(np.ascontiguousarray(X, float), np.ascontiguousarray(P, float),
                     *view(own_pos_m, route_vel_mps, own_course_rad, horizon_s, own_vel_mps).tolist())

    @staticmethod
    def _geometry(tracks: list, own_pos_m: tuple[float, float], route_vel_mps: tuple[float, float],
                  own_course_rad: float, horizon_s: float, own_vel_mps: tuple[float, float] | None,
                  states: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[tuple[list, list], list[float]]:
        """Per track: (tcpa, dcpa, range, range rate, beta, tcpa_now, dcpa_now, d_eff, -) and the class index, and
        sigma_DCPA: :func:`cpa_with_sigma` with the route velocity, :func:`cpa` with the actual one (default: the
        route velocity), the horizon distance and :func:`classify_encounter`, the same numbers as those calls
        (``situation_kernels.cpa_picture``: ``scan_kernels.cpa_geometry``, the variance ``g' P g`` by the same BLAS
        calls, ``scan_kernels.cpa_sigma``; :meth:`_scene` as lists)."""
        cols = Awareness._scene(tracks, own_pos_m, route_vel_mps, own_course_rad, horizon_s, own_vel_mps,
                                states).tolist()
        rows = [list(r) for r in zip(*cols[S_GEO:S_GEO + 9], strict=True)]
        return (rows, [int(c) for c in cols[S_CLS]]), cols[S_SIGMA]


def view(own_pos_m: tuple[float, float], route_vel_mps: tuple[float, float], own_course_rad: float,
         horizon_s: float = math.inf, own_vel_mps: tuple[float, float] | None = None) -> np.ndarray:
    """The own-ship view of ``situation_kernels.scene`` (the scalars after ``X``, ``P``), as ``AisFusion.fuse``
    takes it: (east, north, route ve, route vn, ve, vn, course, horizon, head-on sector, overtaking aspect)."""
    ve, vn = own_vel_mps if own_vel_mps is not None else route_vel_mps
    return np.array((own_pos_m[0], own_pos_m[1], route_vel_mps[0], route_vel_mps[1], ve, vn, own_course_rad,
                     horizon_s, _HEAD_ON_RAD, _OVERTAKING_RAD), float)
