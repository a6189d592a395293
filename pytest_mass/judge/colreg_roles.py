"""COLREG encounter geometry and roles: when a risk arises, which role it gives, when it ends, conflicts.

Source: the entry criteria and role thresholds of the NTNU "AutoVerification" evaluator that implements
Woerner et al. (2019, Auton. Robots 43) as adapted by Hagen et al. (2023, Ocean Eng. 288:115991), read
from ``petterhangerhagen/AIS_processing`` (``AutoVerification.py``), converted from its counter-clockwise
ENU angles to the project's compass convention (clockwise from north; a positive relative bearing is to
starboard). The risk test (``RISK_RANGE_M``) and the end-of-encounter rule are our own choices; see
docs/COLREG.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pytest_mass.interfaces import wrap_angles

if TYPE_CHECKING:
    from pytest_mass.judge.colreg import ColregResult

DETECT_RANGE_M = 7000.0
"""COLREGs start to apply (AutoVerification ``r_colregs_2_max``; Minne's stage 2)."""
STAGE3_RANGE_M = 3000.0
"""The stand-on vessel may act on her own (Rule 17(a)(ii); AutoVerification ``r_colregs_3_max``)."""
STAGE4_MIN_RANGE_M = 400.0
"""In extremis (Rule 17(b)); AutoVerification ``r_colregs_4_max``. We use max(this, 4 own lengths)."""
STAGE4_LENGTHS = 4.0
"""The comment "usually four ship lengths" in AutoVerification, applied to the own ship (our scaling)."""
SAFE_PASSING_M = 1000.0
"""R_min: passing at or beyond this distance scores S_r = 1 (AutoVerification's 1000 m; we had 1 NM as
our own choice and returned to the implemented value, docs/COLREG.md)."""
RISK_RANGE_M = SAFE_PASSING_M
"""A risk of collision exists while the straight-line predicted CPA is below this (our choice: R_min;
AutoVerification drops encounters with CPA > 5000 m)."""
RISK_TCPA_S = 1800.0
"""...and while the straight-line CPA is at most this far ahead (our choice, 30 min). Rule 7(d)(i) deems a
risk to exist for an *approaching* vessel whose bearing does not appreciably change; a ship keeping
station ahead on a parallel course at nearly the same speed has an almost zero relative velocity, so its
straight-line DCPA is small but its CPA lies hours away (AutoVerification, which tests the true CPA over
the recorded encounter instead, drops such a pair)."""
OVERTAKE_SECTOR_DEG = 112.5
"""Rule 13(b): more than 22.5 deg abaft the beam."""
OVERTAKE_AHEAD_DEG = 45.0
"""The overtaken vessel is within this of the overtaking vessel's bow (AutoVerification)."""
OVERTAKE_SPEED_MARGIN_MPS = 0.2
"""The overtaking vessel is faster by more than this (AutoVerification)."""
HEAD_ON_DEG = 30.0
"""Rule 14: |beta| and |alpha| both below this (AutoVerification ``alpha_critical_14``)."""
CROSSING_SECTOR_DEG = 112.5
"""Rule 15: the crossing vessel is forward of 22.5 deg abaft the beam."""
PASSED_DEG = 112.5
"""Passed: each vessel has the other more than this off her bow (AutoVerification)."""

ROLES = ("none", "head_on", "crossing_give_way", "crossing_stand_on", "overtaking", "overtaken")
GIVE_WAY_ROLES = ("head_on", "crossing_give_way", "overtaking")
STAND_ON_ROLES = ("crossing_stand_on", "overtaken")


@dataclass(frozen=True, slots=True)
class Geometry:
    """Relative geometry of one target against the own ship, per sample (N,).

    ``beta_rad``: bearing of the target from the own bow; ``alpha_rad``: bearing of the own ship from
    the target's bow; both clockwise in [-pi, pi) (positive = starboard). ``t_cpa_s`` and ``dcpa_m``:
    straight-line prediction with the present headings and speeds (``dcpa_m`` uses t_cpa >= 0).
    """

    range_m: np.ndarray
    beta_rad: np.ndarray
    alpha_rad: np.ndarray
    t_cpa_s: np.ndarray
    dcpa_m: np.ndarray


@dataclass(frozen=True, slots=True)
class Episode:
    """One encounter: the role fixed at sample ``i0``, held until sample ``i_end`` (inclusive)."""

    i0: int
    i_end: int
    role: str


def velocity_mps(heading_rad: np.ndarray, speed_mps: np.ndarray) -> np.ndarray:
    """[east, north] velocity (..., 2) from a compass heading and a speed (drift ignored)."""
    return np.stack([speed_mps * np.sin(heading_rad), speed_mps * np.cos(heading_rad)], axis=-1)


def relative_geometry(
    own_pos_m: np.ndarray,
    own_hdg_rad: np.ndarray,
    own_sog_mps: np.ndarray,
    tgt_pos_m: np.ndarray,
    tgt_hdg_rad: np.ndarray,
    tgt_sog_mps: np.ndarray,
    own_velocity_mps: np.ndarray | None = None,
) -> Geometry:
    """Range, both relative bearings and the straight-line CPA prediction at every sample
    (``own_velocity_mps``: :func:`velocity_mps` of the own heading and speed, if the caller has it)."""
    d = tgt_pos_m - own_pos_m
    range_m = np.hypot(d[:, 0], d[:, 1])
    bearing = np.arctan2(d[:, 0], d[:, 1])
    beta = wrap_angles(bearing - own_hdg_rad)
    alpha = wrap_angles(bearing + math.pi - tgt_hdg_rad)
    if own_velocity_mps is None:
        own_velocity_mps = velocity_mps(own_hdg_rad, own_sog_mps)
    dv = velocity_mps(tgt_hdg_rad, tgt_sog_mps) - own_velocity_mps
    dv2 = np.einsum("ij,ij->i", dv, dv)
    moving = dv2 > 1e-12
    t_cpa = np.where(moving, -np.einsum("ij,ij->i", d, dv) / np.where(moving, dv2, 1.0), 0.0)
    closest = d + dv * np.maximum(t_cpa, 0.0)[:, None]
    return Geometry(range_m, beta, alpha, t_cpa, np.hypot(closest[:, 0], closest[:, 1]))


def classify_role(beta_deg: float, alpha_deg: float, own_speed_mps: float, tgt_speed_mps: float) -> str:
    """Role of the own ship from the relative bearings (deg, clockwise) and speeds; first match wins.

    AutoVerification ``determine_applicable_rules``: overtaken, overtaking, head-on, crossing give-way,
    crossing stand-on, else ``"none"`` (no applicable rule).
    """
    ab, aa = abs(beta_deg), abs(alpha_deg)
    if (
        ab > OVERTAKE_SECTOR_DEG
        and aa < OVERTAKE_AHEAD_DEG
        and own_speed_mps < tgt_speed_mps + OVERTAKE_SPEED_MARGIN_MPS
    ):
        return "overtaken"
    if (
        aa > OVERTAKE_SECTOR_DEG
        and ab < OVERTAKE_AHEAD_DEG
        and own_speed_mps > tgt_speed_mps + OVERTAKE_SPEED_MARGIN_MPS
    ):
        return "overtaking"
    if ab < HEAD_ON_DEG and aa < HEAD_ON_DEG:
        return "head_on"
    if 0.0 < beta_deg < CROSSING_SECTOR_DEG and -CROSSING_SECTOR_DEG < alpha_deg <= 0.0:
        return "crossing_give_way"  # target on own starboard side, own ship on the target's port side
    if -CROSSING_SECTOR_DEG < beta_deg <= 0.0 and 0.0 < alpha_deg < CROSSING_SECTOR_DEG:
        return "crossing_stand_on"
    return "none"


def risk_mask(
    geom: Geometry, detect_range_m: float = DETECT_RANGE_M, risk_range_m: float = RISK_RANGE_M
) -> np.ndarray:
    """Samples with a risk of collision: in range, closing (CPA ahead within ``RISK_TCPA_S``), and a
    predicted CPA below ``risk_range_m``."""
    return ((geom.range_m <= detect_range_m) & (geom.t_cpa_s > 0.0) & (geom.t_cpa_s <= RISK_TCPA_S)
            & (geom.dcpa_m < risk_range_m))


def find_episodes(geom: Geometry, own_sog_mps: np.ndarray, tgt_sog_mps: np.ndarray) -> list[Episode]:
    """Encounters of one target, in time order.

    An encounter starts at the first sample with a risk of collision (:func:`risk_mask`); its role is
    classified from the true geometry at that sample and then held (Rule 13(d): a later change of
    bearing does not change the role). It ends at the first later sample where the range is opening
    and either both vessels have passed (each has the other more than ``PASSED_DEG`` off her bow), or
    the range is back beyond ``DETECT_RANGE_M``, or (overtaking / overtaken) the overtaking vessel has
    drawn ahead of the other's beam at a range of at least ``RISK_RANGE_M`` ("finally past and
    clear", Rule 13(a)). A new risk after that starts a new encounter, classified afresh.
    """
    risk = risk_mask(geom)
    beta_deg = np.degrees(geom.beta_rad)
    alpha_deg = np.degrees(geom.alpha_rad)
    opening = geom.t_cpa_s <= 0.0
    passed = (np.abs(beta_deg) > PASSED_DEG) & (np.abs(alpha_deg) > PASSED_DEG)
    far = geom.range_m >= DETECT_RANGE_M
    clear = opening & (passed | far)
    wide = opening & (geom.range_m >= RISK_RANGE_M)
    past = {"overtaking": wide & (np.abs(alpha_deg) < 90.0), "overtaken": wide & (np.abs(beta_deg) < 90.0)}
    n = geom.range_m.size
    episodes: list[Episode] = []
    start = 0
    while start < n:
        hits = np.flatnonzero(risk[start:])
        if hits.size == 0:
            break
        i0 = start + int(hits[0])
        role = classify_role(
            float(beta_deg[i0]), float(alpha_deg[i0]), float(own_sog_mps[i0]), float(tgt_sog_mps[i0])
        )
        ends = np.flatnonzero((clear | past[role]) if role in past else clear)
        ends = ends[ends > i0]
        i_end = n - 1 if ends.size == 0 else int(ends[0])
        episodes.append(Episode(i0, i_end, role))
        start = i_end + 1
    return episodes


_FORBIDS = {
    "starboard": {"port"},
    "not_port": {"port"},
    "not_starboard": {"starboard"},
    "port": {"starboard"},
}


def roles_conflict(results: Sequence[ColregResult], names: Sequence[str] | None = None) -> tuple[bool, str]:
    """Whether the roles of targets whose encounters overlap in time cannot all be obeyed.

    A conflict is a stand-on duty ("keep") against any give-way duty, or required turns that together
    forbid both port and starboard. Returns ``(True, why)`` (then a COLREG gate must not be applied)
    or ``(False, "")``; ``why`` names the targets by ``names[target]`` when given, else by index.
    """
    def name(r: ColregResult) -> str:
        return str(r.target) if names is None else str(names[r.target])

    active = [
        r for r in results if r.required_turn != "none" and r.t_role_s is not None and r.t_end_s is not None
    ]
    for i, a in enumerate(active):
        for b in active[i + 1 :]:
            if a.t_role_s > b.t_end_s or b.t_role_s > a.t_end_s:  # type: ignore[operator]
                continue
            when = f"t = {max(a.t_role_s, b.t_role_s):.0f} s"  # type: ignore[type-var]
            turns = {a.required_turn, b.required_turn}
            if "keep" in turns and turns != {"keep"}:
                keep, give = (a, b) if a.required_turn == "keep" else (b, a)
                return True, (
                    f"target {name(keep)} requires stand-on ({keep.role}) while target {name(give)} "
                    f"requires giving way ({give.role}) from {when}"
                )
            forbidden = _FORBIDS.get(a.required_turn, set()) | _FORBIDS.get(b.required_turn, set())
            if forbidden == {"port", "starboard"}:
                return True, (
                    f"target {name(a)} ({a.required_turn}) and target {name(b)} ({b.required_turn}) "
                    f"require turns to opposite sides from {when}"
                )
    return False, ""
