"""``/report/colreg``: the COLREG judge's verdicts as text logs on the ``sim_time`` timeline.

One :class:`rerun.TextLog` per target at the moment that matters: a breach (``WARN``) at the time of
the breach the judge names (the rule and the moment, judge/colreg.py), otherwise the verdict
(``INFO``) at the moment the role was fixed. Scrubbing the timeline to the entry shows the ships
where the rule was broken. Input: the ``colreg`` group of the recording properties, one plain
mapping per target id (``role``, ``ok``, ``reason``, ``t_role_s``, ``t_breach_s``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import rerun as rr

from pytest_mass.record.arrow import columns
from pytest_mass.record.columns import entity_part, send

ENTITY = "/report/colreg"


def colreg_properties(verdicts: Sequence[Any], target_ids: Sequence[str]) -> dict[str, dict[str, Any]]:
    """The recording-property group ``colreg`` from the judge's verdicts
    (:class:`~pytest_mass.judge.colreg.ColregResult`), keyed by target id, plain values only."""
    return {str(target_ids[v.target]): {"role": v.role, "ok": bool(v.ok), "score": float(v.overall),
                                        "reason": v.reason, "t_role_s": v.t_role_s, "t_breach_s": v.t_breach_s}
            for v in verdicts}


def colreg_entries(verdicts: Mapping[str, Mapping[str, Any]]) -> list[tuple[float, str, str, str]]:
    """(time s, target id, level, text) of every target's entry, in time order."""
    out = []
    for tid, v in verdicts.items():
        ok = bool(v.get("ok", True))
        t = v.get("t_role_s") if ok else v.get("t_breach_s")
        if t is None:
            t = v.get("t_role_s")
        if t is None:
            continue  # no risk of collision with this target: nothing on the timeline
        level = rr.TextLogLevel.INFO if ok else rr.TextLogLevel.WARN
        verdict = "ok" if ok else "BREACH"
        out.append((float(t), str(tid), level, f"{tid} {v.get('role', '?')} {verdict}: {v.get('reason', '')}"))
    return sorted(out, key=lambda e: e[0])


def log_colreg(rec: rr.RecordingStream, verdicts: Mapping[str, Mapping[str, Any]] | None) -> None:
    """One text-log row per target under ``/report/colreg/<id>`` at its breach (or role) time."""
    for t, tid, level, text in colreg_entries(verdicts or {}):
        send(rec, f"{ENTITY}/{entity_part(tid)}", np.array([t]),
             columns(rr.TextLog, text=[text], level=[level]))
