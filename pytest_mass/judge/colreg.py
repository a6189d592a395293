"""COLREG compliance of one run, per target, judged by the Woerner (2019) / Hagen (2023) method.

For every target: find the encounters (:mod:`.colreg_roles`), score the rules that the role makes
applicable with the formulas of :mod:`.colreg_scores` (Rule 8, 13, 14, 15, 16, 17, or 19 in
restricted visibility, and the safety of the pass), take the weakest as the overall score and name
the rule and the moment of the worst breach. :func:`.colreg_roles.roles_conflict` tells when the
roles of several targets cannot all be obeyed at once (then a gate must not be applied).
Method, parameters, sources and our own choices: docs/COLREG.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from pytest_mass.interfaces import wrap_angles
from pytest_mass.judge import colreg_scores as sc
from pytest_mass.judge.colreg_roles import (
    DETECT_RANGE_M,
    GIVE_WAY_ROLES,
    RISK_RANGE_M,
    SAFE_PASSING_M,
    STAGE3_RANGE_M,
    STAGE4_LENGTHS,
    STAGE4_MIN_RANGE_M,
    STAND_ON_ROLES,
    Episode,
    Geometry,
    classify_role,
    find_episodes,
    relative_geometry,
    velocity_mps,
)

if TYPE_CHECKING:
    from pytest_mass.trace import Trace

PASS_MARK = 0.6
"""ok = overall >= PASS_MARK. Our choice, calibrated on synthetic encounters (docs/COLREG.md): no pass
mark is published (Heistand & Payne 2025 leave it open). A >= 30 deg alteration started in the first
~15 % of the approach and passing near 1 NM scores 0.65-0.99; a wrong-side turn, a 20 deg turn, action
after a third of the approach, or a 30 deg stand-on alteration scores below 0.5."""
COLLISION_LENGTHS = 1.0
"""R_col = this x the mean of the two lengths (our scaling; the note proposes R_col = L)."""
NEAR_MISS_LENGTHS = 2.0
"""R_nm = this x the mean of the two lengths (our scaling; the note proposes R_nm = 2 L)."""
REACTION_TIME_S = 60.0
"""Rule 8 delay is counted from this long after the role is fixed (our allowance): IMO MSC.192(79)
asks an ARPA for the relative trend of a new target within 1 min of steady tracking, so no stack can
be expected to act on a risk earlier (docs/COLREG.md)."""
NARROW_CHANNEL_M = 600.0
"""Navigable water narrower than this across the own heading is a narrow channel (Rule 9; our
choice, the value the baseline's planner uses): the encounter is then judged by Rule 9."""

_TURN_BY_ROLE = {
    "head_on": "starboard",
    "crossing_give_way": "starboard",
    "overtaking": "either",
    "crossing_stand_on": "keep",
    "overtaken": "keep",
    "none": "none",
}


@dataclass(frozen=True, slots=True)
class ColregResult:
    """The COLREG verdict for one target.

    ``scores``: per-rule scores in [0, 1] keyed ``"rule8"``, ``"rule13"``, ``"rule14"``, ``"rule15"``,
    ``"rule16"``, ``"rule17"``, ``"rule19"``, ``"safety"`` (only those that apply). ``overall`` is the
    smallest of them (1 when nothing applies). ``t_role_s`` / ``t_end_s``: when the judged role was
    fixed / released; ``r_role_m`` the range then. ``required_turn``: what the role asks of the own ship (``"starboard"``,
    ``"either"``, ``"keep"``, ``"not_port"``, ``"not_starboard"``, ``"none"``), used by
    :func:`.colreg_roles.roles_conflict`. ``t_breach_s``: time of the worst breach (None when ok).
    """

    target: int
    role: str
    t_role_s: float | None
    t_end_s: float | None
    scores: Mapping[str, float]
    overall: float
    ok: bool
    reason: str
    t_breach_s: float | None
    required_turn: str
    restricted_visibility: bool = False
    n_encounters: int = 0
    not_judged: tuple[str, ...] = field(default=())
    r_role_m: float | None = None


class _Term(NamedTuple):
    name: str
    score: float
    reason: str
    t_s: float | None


_NOT_JUDGED = _Term("none", 1.0, "in a narrow channel only a meeting (Rule 9(a)/14) is judged", None)
CHANNEL_NOT_JUDGED = (
    "rule9: the distance from the channel's starboard limit (no channel geometry is given)",
    "safety: passing ranges do not apply in a narrow channel (gate mpd_hull_m instead)",
)


@dataclass(frozen=True, slots=True)
class _Enc:
    """Quantities of one encounter, from the role sample i0 to the CPA sample ic."""

    t: np.ndarray
    rng: np.ndarray
    dev_deg: np.ndarray  # own heading change since i0, clockwise (+ = starboard), samples i0..ic
    u: np.ndarray  # own speed, samples i0..ic
    i0: int
    ic: int
    r_cpa: float
    alpha_cpa: float
    beta_cpa: float
    i_man: int | None  # first manoeuvre (absolute index) in i0..ic


def _f(x: float) -> str:
    return f"{x:.0f}"


def _encounter(t: np.ndarray, geom: Geometry, hdg: np.ndarray, sog: np.ndarray, ep: Episode) -> _Enc:
    i0 = ep.i0
    ic = i0 + int(np.argmin(geom.range_m[i0 : ep.i_end + 1]))
    dev = np.degrees(wrap_angles(hdg[i0 : ic + 1] - hdg[i0]))
    u = sog[i0 : ic + 1]
    moved = (np.abs(dev) >= sc.MIN_COURSE_CHANGE_DEG) | (np.abs(u - u[0]) >= sc.MIN_SPEED_CHANGE_MPS)
    hits = np.flatnonzero(moved)
    return _Enc(
        t,
        geom.range_m,
        dev,
        u,
        i0,
        ic,
        float(geom.range_m[ic]),
        math.degrees(float(geom.alpha_rad[ic])),
        math.degrees(float(geom.beta_rad[ic])),
        None if hits.size == 0 else i0 + int(hits[0]),
    )


def _safety(e: _Enc, r_min: float, r_nm: float, r_col: float) -> _Term:
    s_r = sc.range_score(e.r_cpa, r_min, r_nm, r_col)
    s_p = sc.pose_score(e.alpha_cpa, e.beta_cpa)
    s = sc.safety_score(s_r, s_p, sc.pose_weight(e.r_cpa, r_min, r_nm))
    t = float(e.t[e.ic])
    if s_r <= 0.0:
        why = f"safety: CPA {_f(e.r_cpa)} m at t = {_f(t)} s is inside the collision range {_f(r_col)} m"
    else:
        why = (
            f"safety: CPA {_f(e.r_cpa)} m at t = {_f(t)} s (S_r {s_r:.2f} against R_min {_f(r_min)} m, "
            f"pose {s_p:.2f}: {_f(abs(e.beta_cpa))} deg off own bow, {_f(abs(e.alpha_cpa))} deg off its bow)"
        )
    return _Term("safety", s, why, t)


def _rule8(e: _Enc) -> tuple[_Term, float, float]:
    """Rule 8 term, P_delay and P_app."""
    u0 = float(e.u[0])
    du_red = max(0.0, u0 - float(e.u.min()))
    dchi = float(np.abs(e.dev_deg).max())
    r_man = None if e.i_man is None else float(e.rng[e.i_man])
    i_ref = min(e.ic, int(np.searchsorted(e.t, float(e.t[e.i0]) + REACTION_TIME_S)))
    p_delay = sc.delay_penalty(float(e.rng[i_ref]), r_man, e.r_cpa)
    p_app = sc.apparent_penalty(dchi, u0, du_red)
    s = sc.rule8_score(p_delay, p_app)
    t_cpa = float(e.t[e.ic])
    if e.i_man is None:
        why, t = f"Rule 8: no alteration of course or speed before the CPA at t = {_f(t_cpa)} s", t_cpa
    elif p_delay >= p_app:
        t = float(e.t[e.i_man])
        why = (
            f"Rule 8: first alteration at t = {_f(t)} s at range {_f(r_man)} m, {100 * p_delay:.0f} % "
            f"into the approach from {_f(float(e.rng[i_ref]))} m at t = {_f(float(e.t[i_ref]))} s "
            "(action must be taken in ample time)"
        )
    else:
        t = float(e.t[e.i0 + int(np.argmax(np.abs(e.dev_deg)))])
        why = (
            f"Rule 8: largest alteration {_f(dchi)} deg and speed cut {100 * du_red / max(u0, 1e-9):.0f} % "
            f"by t = {_f(t)} s (not readily apparent: needs {_f(sc.APPARENT_COURSE_DEG)} deg or a "
            f"{100 * sc.APPARENT_SPEED_FRACTION:.0f} % speed cut)"
        )
    return _Term("rule8", s, why, t), p_delay, p_app


def _rule16(safety: _Term, r8: _Term) -> _Term:
    weak = safety if safety.score < r8.score else r8
    return _Term("rule16", safety.score * r8.score, f"Rule 16 (keep well clear): {weak.reason}", weak.t_s)


def _signed_extreme(e: _Enc, sign: float) -> tuple[float, float]:
    """Largest heading change to starboard (sign=+1) or port (-1) since i0 (deg >= 0) and its time."""
    d = sign * e.dev_deg
    k = int(np.argmax(d))
    return max(0.0, float(d[k])), float(e.t[e.i0 + k])


def _rule14(e: _Enc, p_delay: float, p_app: float) -> _Term:
    stb, t_stb = _signed_extreme(e, 1.0)
    port, t_port = _signed_extreme(e, -1.0)
    p_nsb = sc.no_starboard_penalty(stb)
    s_ptp = sc.port_to_port_score(e.alpha_cpa, e.beta_cpa)
    s = sc.rule14_score(p_nsb, p_delay, s_ptp, p_app)
    t_cpa = float(e.t[e.ic])
    parts = {
        "nsb": sc.W14_NO_STARBOARD * p_nsb,
        "side": sc.W14_WRONG_SIDE * (1.0 - s_ptp),
        "delay": sc.W14_DELAY * p_delay,
        "app": p_app,
    }
    worst = max(parts, key=parts.__getitem__)
    if worst in ("nsb", "side") and p_nsb > 0.0 and port > stb and port >= sc.MIN_COURSE_CHANGE_DEG:
        passed = "starboard-to-starboard" if e.beta_cpa > 0.0 else "port-to-port"
        why = (
            f"Rule 14: turned {_f(port)} deg to port at t = {_f(t_port)} s (head-on requires a starboard "
            f"alteration; passed {passed}, S_ptp {s_ptp:.2f})"
        )
        t = t_port
    elif worst == "nsb":
        why, t = (
            (
                f"Rule 14: starboard alteration only {_f(stb)} deg by the CPA at t = {_f(t_cpa)} s (head-on "
                f"requires >= {_f(sc.HEAD_ON_STARBOARD_DEG)} deg to starboard)"
            ),
            t_cpa,
        )
    elif worst == "side":
        side = "starboard-to-starboard" if e.beta_cpa > 0.0 else "port-to-port"
        why, t = (
            f"Rule 14: passed {side} at t = {_f(t_cpa)} s (head-on requires port-to-port; S_ptp {s_ptp:.2f})",
            t_cpa,
        )
    else:
        why, t = (
            f"Rule 14: late or small alteration ({100 * p_delay:.0f} % into the approach)",
            (t_stb if stb else t_cpa),
        )
    return _Term("rule14", s, why, t)


def _crossed_ahead(
    own_pos: np.ndarray, tgt_pos: np.ndarray, tgt_hdg: np.ndarray, i0: int, i1: int
) -> tuple[int, float] | None:
    """First sample in i0..i1 where the own ship crosses the target's heading line ahead of it."""
    d = own_pos[i0 : i1 + 1] - tgt_pos[i0 : i1 + 1]
    h = tgt_hdg[i0 : i1 + 1]
    sin_h, cos_h = np.sin(h), np.cos(h)
    along = d[:, 0] * sin_h + d[:, 1] * cos_h
    side = np.sign(d[:, 0] * cos_h - d[:, 1] * sin_h)  # + = starboard of the target's track
    for k in np.flatnonzero(side[1:] * side[:-1] <= 0.0):
        if along[k + 1] > 0.0 and (side[k] != 0.0 or side[k + 1] != 0.0):
            return i0 + int(k) + 1, float(along[k + 1])
    return None


def _rule17(e: _Enc, geom: Geometry, hdg: np.ndarray, safety: _Term, r4: float, r_nm: float) -> _Term:
    """S17 with the stages: keep course and speed above R3; no port turn for a port-side vessel between
    R3 and R4 (17(c)); readily apparent action inside R4 when a close CPA is still predicted (17(b))."""
    rng = e.rng[e.i0 : e.ic + 1]
    n3 = int(np.argmax(rng <= STAGE3_RANGE_M)) if np.any(rng <= STAGE3_RANGE_M) else rng.size
    n4 = int(np.argmax(rng <= r4)) if np.any(rng <= r4) else rng.size
    u0 = float(e.u[0])
    cand: list[tuple[float, str, float]] = []
    p_chi, p_dn, f_up = 0.0, 0.0, 1.0
    if n3 > 0:
        dev2, u2 = e.dev_deg[:n3], e.u[:n3]
        k = int(np.argmax(np.abs(dev2)))
        p_chi = sc.stand_on_course_penalty(float(dev2[k]))
        f_up = sc.speed_up_factor(u0, float(u2.max()))
        p_dn = sc.slow_down_penalty(u0, u0 - float(u2.min()))
        side = "starboard" if dev2[k] > 0 else "port"
        t_k = float(e.t[e.i0 + k])
        cand.append(
            (
                p_chi,
                f"Rule 17(a)(i): altered {_f(abs(float(dev2[k])))} deg to {side} at t = {_f(t_k)} s at "
                f"range {_f(float(rng[k]))} m (the stand-on vessel keeps her course while range > "
                f"{_f(STAGE3_RANGE_M)} m)",
                t_k,
            )
        )
        ku = int(np.argmax(np.abs(u2 - u0)))
        t_u = float(e.t[e.i0 + ku])
        cand.append(
            (
                p_dn + (1.0 - f_up),
                f"Rule 17(a)(i): changed speed by {float(u2[ku]) - u0:+.1f} m/s at t = "
                f"{_f(t_u)} s (the stand-on vessel keeps her speed)",
                t_u,
            )
        )
    p_port = 0.0
    if n4 > n3:
        i3 = e.i0 + n3
        dev3 = np.degrees(wrap_angles(hdg[i3 : e.i0 + n4] - hdg[i3]))
        k = int(np.argmax(-dev3))
        port_side = float(geom.beta_rad[i3 + k]) < 0.0
        p_port = sc.wrong_turn_fraction(float(-dev3[k]), sc.APPARENT_COURSE_DEG) if port_side else 0.0
        t_k = float(e.t[i3 + k])
        cand.append(
            (
                sc.W17_PORT * p_port,
                f"Rule 17(c): turned {_f(float(-dev3[k]))} deg to port at t = {_f(t_k)} s "
                "for a vessel on the own port side",
                t_k,
            )
        )
    p_17b = 0.0
    if n4 < rng.size and float(geom.dcpa_m[e.i0 + n4]) < r_nm:
        i4 = e.i0 + n4
        dev4 = np.degrees(wrap_angles(hdg[i4 : e.ic + 1] - hdg[i4]))
        u4 = e.u[n4:]
        p_17b = sc.apparent_penalty(float(np.abs(dev4).max()), float(u4[0]), float(u4[0] - u4.min()))
        t_cpa = float(e.t[e.ic])
        cand.append(
            (
                p_17b,
                f"Rule 17(b): no readily apparent action in extremis (range < {_f(r4)} m, predicted "
                f"CPA {_f(float(geom.dcpa_m[i4]))} m at t = {_f(float(e.t[i4]))} s) by the CPA at t = {_f(t_cpa)} s",
                t_cpa,
            )
        )
    s = min(1.0, max(0.0, (safety.score - p_chi) * f_up - p_dn - sc.W17_PORT * p_port - p_17b))
    cand.append(
        (1.0 - safety.score, safety.reason, safety.t_s if safety.t_s is not None else float(e.t[e.ic]))
    )
    _, why, t = max(cand, key=lambda c: c[0])
    return _Term("rule17", s, why, t)


def _rule19(e: _Enc, geom: Geometry, own_sog: np.ndarray, tgt_sog: np.ndarray) -> tuple[_Term, str]:
    """Rule 19(d): for a vessel forward of the beam no alteration to port (unless overtaking it); for
    one abeam or abaft no alteration towards it. Returns the term and the required turn."""
    beta0 = math.degrees(float(geom.beta_rad[e.i0]))
    t0 = e.i0
    overtaking = (
        classify_role(beta0, math.degrees(float(geom.alpha_rad[t0])), float(own_sog[t0]), float(tgt_sog[t0]))
        == "overtaking"
    )
    if abs(beta0) < 90.0:
        if overtaking:
            return _Term("rule19", 1.0, "Rule 19(d)(i): overtaking, either side allowed", None), "either"
        wrong, rule, turn, where = -1.0, "19(d)(i)", "not_port", "forward of the beam"
    elif beta0 > 0.0:
        wrong, rule, turn, where = 1.0, "19(d)(ii)", "not_starboard", "abeam or abaft on the starboard side"
    else:
        wrong, rule, turn, where = -1.0, "19(d)(ii)", "not_port", "abeam or abaft on the port side"
    delta, t = _signed_extreme(e, wrong)
    side = "starboard" if wrong > 0 else "port"
    s = 1.0 - sc.wrong_turn_fraction(delta, sc.RULE19_FULL_DEG)
    why = f"Rule {rule}: turned {_f(delta)} deg to {side} at t = {_f(t)} s for a vessel {where} (restricted visibility)"
    return _Term("rule19", s, why, t), turn


def _rule9(e: _Enc, role: str) -> list[_Term]:
    """In a narrow channel (Rule 9(a)) meeting vessels keep to the starboard side of the channel and so
    pass port to port: a head-on meeting is scored by S14_ptp at the CPA; other roles are not judged."""
    if role != "head_on":
        return []
    s = sc.port_to_port_score(e.alpha_cpa, e.beta_cpa)
    t = float(e.t[e.ic])
    side = "port-to-port" if e.beta_cpa < 0.0 else "starboard-to-starboard"
    why = (
        f"Rule 9(a)/14: met in a narrow channel and passed {side} at t = {_f(t)} s, CPA {_f(e.r_cpa)} m "
        f"(S_ptp {s:.2f}; each keeps to the starboard side of the channel)"
    )
    return [_Term("rule9", s, why, t)]


def _judge_encounter(
    t: np.ndarray,
    own_pos: np.ndarray,
    hdg: np.ndarray,
    sog: np.ndarray,
    tgt_pos: np.ndarray,
    tgt_hdg: np.ndarray,
    tgt_sog: np.ndarray,
    geom: Geometry,
    ep: Episode,
    *,
    own_length_m: float,
    target_length_m: float,
    restricted: bool,
    narrow: np.ndarray,
) -> tuple[list[_Term], str]:
    e = _encounter(t, geom, hdg, sog, ep)
    if narrow[e.ic]:
        return _rule9(e, ep.role), _TURN_BY_ROLE[ep.role]
    pair = 0.5 * (own_length_m + target_length_m)
    r_min = SAFE_PASSING_M
    r_col = COLLISION_LENGTHS * pair
    r_nm = min(NEAR_MISS_LENGTHS * pair, 0.99 * r_min)
    r_col = min(r_col, 0.99 * r_nm)
    safety = _safety(e, r_min, r_nm, r_col)
    if restricted:
        r8, _, _ = _rule8(e)
        r19, turn = _rule19(e, geom, sog, tgt_sog)
        return [r8, r19, safety], turn
    role = ep.role
    turn = _TURN_BY_ROLE[role]
    if role in STAND_ON_ROLES:
        r4 = max(STAGE4_MIN_RANGE_M, STAGE4_LENGTHS * own_length_m)
        return [_rule17(e, geom, hdg, safety, r4, r_nm), safety], turn
    if role not in GIVE_WAY_ROLES:
        return [safety], turn
    r8, p_delay, p_app = _rule8(e)
    r16 = _rule16(safety, r8)
    if role == "head_on":
        return [r8, _rule14(e, p_delay, p_app), r16, safety], turn
    if role == "overtaking":
        ahead = abs(e.alpha_cpa) < 45.0
        s13 = max(0.0, r16.score - sc.GAMMA_13_AHEAD * float(ahead))
        why = (
            (
                f"Rule 13: {_f(abs(e.alpha_cpa))} deg off the bow of the overtaken vessel at the CPA at t = "
                f"{_f(float(t[e.ic]))} s (keep out of her way, do not cut ahead)"
            )
            if ahead
            else r16.reason.replace("Rule 16", "Rule 13/16", 1)
        )
        return [r8, _Term("rule13", s13, why, float(t[e.ic]) if ahead else r16.t_s), r16, safety], turn
    cross = _crossed_ahead(own_pos, tgt_pos, tgt_hdg, ep.i0, ep.i_end)
    s15 = max(0.0, r16.score - sc.GAMMA_15_AHEAD * float(cross is not None))
    if cross is None:
        r15 = _Term("rule15", s15, r16.reason.replace("Rule 16", "Rule 15/16", 1), r16.t_s)
    else:
        r15 = _Term(
            "rule15",
            s15,
            f"Rule 15: crossed ahead of the target, {_f(cross[1])} m ahead of its bow at t = "
            f"{_f(float(t[cross[0]]))} s (the give-way vessel avoids crossing ahead)",
            float(t[cross[0]]),
        )
    return [r8, r15, r16, safety], turn


def evaluate_target(
    t_s: np.ndarray,
    own_position_m: np.ndarray,
    own_heading_rad: np.ndarray,
    own_sog_mps: np.ndarray,
    target_position_m: np.ndarray,
    target_heading_rad: np.ndarray,
    target_speed_mps: np.ndarray,
    *,
    own_length_m: float,
    target_length_m: float,
    restricted_visibility: bool = False,
    narrow_channel: bool | np.ndarray = False,
    target: int = 0,
    own_velocity_mps: np.ndarray | None = None,
) -> ColregResult:
    """COLREG verdict for one target: arrays (N,) or (N, 2), true geometry, compass headings (rad).

    Every encounter of the target is judged; the one with the lowest overall score is reported.
    ``narrow_channel``: one flag or one per sample (N,); an encounter whose CPA lies in a narrow
    channel is judged by Rule 9 (:func:`_rule9`). ``own_velocity_mps``: ``velocity_mps`` of the own heading
    and speed (N, 2), when the caller judges several targets against the same own track.
    """
    t = np.asarray(t_s, dtype=float)
    own_pos, tgt_pos = np.asarray(own_position_m, dtype=float), np.asarray(target_position_m, dtype=float)
    hdg, sog = np.asarray(own_heading_rad, dtype=float), np.asarray(own_sog_mps, dtype=float)
    tgt_hdg, tgt_sog = np.asarray(target_heading_rad, dtype=float), np.asarray(target_speed_mps, dtype=float)
    if not (
        t.shape == hdg.shape == sog.shape == tgt_hdg.shape == tgt_sog.shape
        and own_pos.shape == tgt_pos.shape == (t.size, 2)
    ):
        raise ValueError("colreg: t (N,), headings/speeds (N,) and positions (N, 2) must agree in N")
    narrow = np.broadcast_to(np.asarray(narrow_channel, dtype=bool), t.shape)
    not_judged = CHANNEL_NOT_JUDGED if narrow.any() else ()
    geom = relative_geometry(own_pos, hdg, sog, tgt_pos, tgt_hdg, tgt_sog, own_velocity_mps)
    episodes = find_episodes(geom, sog, tgt_sog)
    if not episodes:
        why = (
            f"no risk of collision: the range never closed to {_f(DETECT_RANGE_M)} m with a predicted CPA "
            f"below {_f(RISK_RANGE_M)} m"
        )
        return ColregResult(target, "none", None, None, MappingProxyType({}), 1.0, True, why, None, "none",
                            restricted_visibility, 0, not_judged)
    best: tuple[float, Episode, list[_Term], str] | None = None
    for ep in episodes:
        terms, turn = _judge_encounter(
            t,
            own_pos,
            hdg,
            sog,
            tgt_pos,
            tgt_hdg,
            tgt_sog,
            geom,
            ep,
            own_length_m=own_length_m,
            target_length_m=target_length_m,
            restricted=restricted_visibility,
            narrow=narrow,
        )
        overall = min((term.score for term in terms), default=1.0)
        if best is None or overall < best[0]:
            best = (overall, ep, terms, turn)
    assert best is not None
    overall, ep, terms, turn = best
    worst = min(terms, key=lambda term: term.score, default=_NOT_JUDGED)
    ok = overall >= PASS_MARK
    label = "restricted visibility (Rule 19)" if restricted_visibility else ep.role
    if ok:
        reason = f"ok: {label} from t = {_f(float(t[ep.i0]))} s; weakest {worst.name} {worst.score:.2f} ({worst.reason})"
    else:
        reason = worst.reason
    scores = MappingProxyType({term.name: float(term.score) for term in terms})
    return ColregResult(
        target,
        ep.role,
        float(t[ep.i0]),
        float(t[ep.i_end]),
        scores,
        float(overall),
        ok,
        reason,
        None if ok else worst.t_s,
        turn,
        restricted_visibility,
        len(episodes),
        not_judged,
        float(geom.range_m[ep.i0]),
    )


def evaluate_colreg(
    t_s: np.ndarray,
    own_position_m: np.ndarray,
    own_heading_rad: np.ndarray,
    own_sog_mps: np.ndarray,
    target_position_m: np.ndarray,
    target_heading_rad: np.ndarray,
    target_speed_mps: np.ndarray,
    *,
    own_length_m: float,
    target_length_m: np.ndarray | Sequence[float],
    restricted_visibility: bool = False,
    narrow_channel: bool | np.ndarray = False,
) -> tuple[ColregResult, ...]:
    """COLREG verdicts for all K targets: target arrays (K, N, 2), (K, N), (K, N); lengths (K,)."""
    lengths = np.asarray(target_length_m, dtype=float).reshape(-1)
    hdg, sog = np.asarray(own_heading_rad, dtype=float), np.asarray(own_sog_mps, dtype=float)
    own_v = velocity_mps(hdg, sog) if hdg.shape == sog.shape else None  # (else evaluate_target says what is wrong)
    return tuple(
        evaluate_target(
            t_s,
            own_position_m,
            own_heading_rad,
            own_sog_mps,
            target_position_m[k],
            target_heading_rad[k],
            target_speed_mps[k],
            own_length_m=own_length_m,
            target_length_m=float(lengths[k]),
            restricted_visibility=restricted_visibility,
            narrow_channel=narrow_channel,
            target=k,
            own_velocity_mps=own_v,
        )
        for k in range(len(target_position_m))
    )


def evaluate_trace(
    trace: Trace, *, restricted_visibility: bool = False, narrow_channel: bool | np.ndarray = False
) -> tuple[ColregResult, ...]:
    """:func:`evaluate_colreg` on the ground truth of a :class:`~pytest_mass.trace.Trace`."""
    return evaluate_colreg(
        trace.t_s,
        trace.own_position_m,
        trace.own_heading_rad,
        trace.own_sog_mps,
        trace.target_position_m,
        trace.target_heading_rad,
        trace.target_speed_mps,
        own_length_m=trace.own_length_m,
        target_length_m=trace.target_length_m,
        restricted_visibility=restricted_visibility,
        narrow_channel=narrow_channel,
    )
