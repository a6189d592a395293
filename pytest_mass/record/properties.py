"""Recording properties: the run summary, scenario, weather, radar and PIs as ``send_property`` groups.

Nested plain values are flattened to ``a.b`` keys (:func:`flatten_properties`) and given to
:class:`rerun.AnyValues` as explicit Arrow arrays (rerun caches the inferred type of a component
name process-wide; a key that is an int in one recording and a string in the next would be dropped).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

from pytest_mass.plain import plain
from pytest_mass.record.arrow import send_property
from pytest_mass.record.columns import entity_part
from pytest_mass.trace import Trace

_SCALARS = (bool, np.bool_, int, np.integer, float, np.floating, str)


def flatten_properties(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested plain values -> flat ``{"a.b": value}`` that :class:`rerun.AnyValues` accepts.

    Booleans, numbers and strings stay as they are (as Python scalars); flat numeric sequences
    become float arrays; anything else (nested lists, None, objects) becomes the JSON text of its
    :func:`~pytest_mass.plain.plain` value.
    """
    out: dict[str, Any] = {}
    for key, val in values.items():
        name = f"{prefix}{key}"
        if isinstance(val, Mapping):
            out.update(flatten_properties(val, prefix=f"{name}."))
        elif isinstance(val, _SCALARS):
            out[name] = plain(val)
        elif isinstance(val, list | tuple | np.ndarray) and _is_flat_numeric(val):
            out[name] = np.asarray(val, np.float64)
        else:
            out[name] = json.dumps(plain(val))
    return out


def _is_flat_numeric(val: Any) -> bool:
    arr = np.asarray(val, dtype=object)
    return arr.ndim == 1 and arr.size > 0 and all(
        isinstance(x, int | float | np.integer | np.floating) and not isinstance(x, bool | np.bool_) for x in arr)


def _arrow(value: Any) -> pa.Array:
    """An explicit Arrow array, so that rerun's process-wide AnyValues type cache is bypassed (a
    property that is an int in one recording and a string in the next must not be dropped)."""
    if isinstance(value, bool):
        return pa.array([value], pa.bool_())
    if isinstance(value, int):
        return pa.array([value], pa.int64())
    if isinstance(value, float):
        return pa.array([value], pa.float64())
    if isinstance(value, np.ndarray):
        return pa.array(value.astype(np.float64), pa.float64())
    return pa.array([str(value)], pa.string())


def log_properties(rec: rr.RecordingStream, *, item_id: str, trace: Trace, pis: Mapping[str, Any],
                   pi_rows: list[tuple[str, object, str, str]], properties: Mapping[str, Mapping],
                   severity: float, origin_lat_lon: tuple[float, float] | None) -> None:
    """The groups ``run``, the caller's ``properties`` (scenario, weather, radar), ``pis``,
    ``pi_verdicts`` and ``pi_thresholds``."""
    run: dict[str, Any] = {
        "item_id": item_id,
        "severity": float(severity),
        "n_steps": trace.n_steps,
        "duration_s": float(trace.t_s[-1] - trace.t_s[0]) if trace.n_steps else 0.0,
        "targets": ",".join(map(str, trace.target_ids)),
        "n_detections": int(len(trace.det_t_s)),
        "n_track_samples": int(len(trace.trk_t_s)),
    }
    if origin_lat_lon is not None:
        run["origin_lat_deg"], run["origin_lon_deg"] = float(origin_lat_lon[0]), float(origin_lat_lon[1])
    groups: dict[str, Mapping[str, Any]] = {"run": run, **{str(k): v for k, v in properties.items()}}
    if pis:
        groups["pis"] = dict(pis)
    if pi_rows:
        groups["pi_verdicts"] = {str(r[0]): str(r[3]) for r in pi_rows}
        groups["pi_thresholds"] = {str(r[0]): str(r[2]) for r in pi_rows}
    for name, group in groups.items():
        flat = flatten_properties(group)
        if flat:
            send_property(rec, entity_part(name), {k: _arrow(v) for k, v in flat.items()})
