"""``/sensors/ais``, ``/sensors/lookout``, ``/sensors/faults`` and ``/stack/visibility``: AIS reports,
lookout sightings, the fault windows and the stack's restricted-visibility estimate (docs/SENSORS.md)."""

from __future__ import annotations

import numpy as np
import rerun as rr

from pytest_mass.record.arrow import columns
from pytest_mass.record.columns import entity_part, log_grouped_points, log_style, send
from pytest_mass.trace import Trace

AIS_COLOR = (0, 170, 255, 255)
SIGHTING_COLOR = (255, 200, 0, 255)
FAULT_STATES = {"ok": (90, 160, 90, 255), "fault": (220, 60, 40, 255)}
VISIBILITY_STATES = {"good": (120, 180, 255, 255), "restricted": (150, 150, 150, 255)}


def _label(ids: list[str], index: np.ndarray, suffix: list[str]) -> np.ndarray:
    return np.array([f"{ids[k] if 0 <= k < len(ids) else '?'}{s}" for k, s in zip(index.tolist(), suffix, strict=True)])


def log_ais(rec: rr.RecordingStream, trace: Trace, t: np.ndarray) -> None:
    """AIS reports (one row per reception time, labelled id/MMSI), sightings, fault windows, estimate."""
    ids = list(trace.target_ids)
    if len(trace.ais_t_rx_s):
        labels = _label(ids, trace.ais_target_index, [f" {m}" for m in trace.ais_mmsi.tolist()])
        log_grouped_points(rec, "/sensors/ais/reports", np.asarray(trace.ais_t_rx_s, np.float64),
                           np.asarray(trace.ais_position_m, np.float64), labels=labels)
        log_style(rec, "/sensors/ais/reports", rr.Points2D.from_fields, colors=[AIS_COLOR], radii=[-3.0])
    if len(trace.sight_t_s):
        labels = _label(ids, trace.sight_target_index, [f" seen ~{r:.0f} m" for r in trace.sight_range_m.tolist()])
        log_grouped_points(rec, "/sensors/lookout/sightings", np.asarray(trace.sight_t_s, np.float64),
                           np.asarray(trace.sight_position_m, np.float64), labels=labels)
        log_style(rec, "/sensors/lookout/sightings", rr.Points2D.from_fields, colors=[SIGHTING_COLOR],
                  radii=[-3.0])
    t0 = float(t[0]) if len(t) else 0.0
    for i, (kind, start, end, target) in enumerate(zip(trace.fault_kind.tolist(), trace.fault_start_s.tolist(),
                                                       trace.fault_end_s.tolist(), trace.fault_target.tolist(),
                                                       strict=True)):
        entity = f"/sensors/faults/{i}_{entity_part(kind + ('_' + target if target else ''))}"
        log_style(rec, entity, rr.StateConfiguration, values=list(FAULT_STATES), labels=["ok", f"{kind} {target}".strip()],
                  colors=list(FAULT_STATES.values()))
        times, states = ([t0, start, end], ["ok", "fault", "ok"]) if start > t0 else ([start, end], ["fault", "ok"])
        send(rec, entity, np.array(times, np.float64), columns(rr.StateChange, state=states))
    restricted = np.asarray(trace.stack_restricted_visibility, bool)
    if len(restricted) == len(t) and len(t):
        change = np.flatnonzero(np.r_[True, restricted[1:] != restricted[:-1]])
        log_style(rec, "/stack/visibility/restricted", rr.StateConfiguration, values=list(VISIBILITY_STATES),
                  labels=["stack: good visibility", "stack: restricted visibility"],
                  colors=list(VISIBILITY_STATES.values()))
        send(rec, "/stack/visibility/restricted", t[change],
             columns(rr.StateChange, state=np.where(restricted[change], "restricted", "good").tolist()))
