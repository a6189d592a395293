"""Glue from a finished run (:class:`~pytest_mass.result.RunResult`) to the Rerun recorder.

Gathers what the recorder needs beyond the trace: the PI rows with thresholds and verdicts, the
scenario, weather and radar as plain properties, and the port's bathymetry and occupancy grid.
"""

from __future__ import annotations

import json
import weakref
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pytest_mass.plain import plain
from pytest_mass.record.colreg import colreg_properties
from pytest_mass.record.writer import Verdict, write_recording
from pytest_mass.world.chart import load_port

if TYPE_CHECKING:
    from pytest_mass.result import RunResult
    from pytest_mass.scenario.schema import Scenario
    from pytest_mass.trace import Trace
    from pytest_mass.world.chart import LocalChart


def record_result(result: RunResult, path: Path | None, live_url: str | None = None) -> Path | None:
    """Write the recording of ``result`` to ``path`` (atomically; None: no file) and stream the same
    messages to ``live_url`` (a running viewer or server; None: no live view); return ``path``."""
    return _write(result.scenario, result.trace, result.item_id, result.weather.severity, path, live_url,
                  lambda: verdict_of(result))


def record_judging(scenario: Scenario, trace: Trace, item_id: str, severity: float, judge: Callable[[], RunResult],
                   path: Path | None, live_url: str | None = None) -> tuple[RunResult, Path | None]:
    """Record a run while it is judged: the trace goes to the stream first, then ``judge()`` runs (while
    rerun's threads encode and write what was logged), then its verdict is logged and the file closed.
    The same recording as :func:`record_result` of the judged result; returns (result, path)."""
    judged: list[RunResult] = []

    def verdict() -> Verdict:
        judged.append(judge())
        return verdict_of(judged[0])

    written = _write(scenario, trace, item_id, severity, path, live_url, verdict)
    return judged[0], written


def verdict_of(result: RunResult) -> Verdict:
    """The PI rows (thresholds and verdicts first, then the other PIs as 'info') and the properties."""
    sc = result.scenario
    checked = {v.key for v in result.verdicts}
    rows: list[tuple[str, object, str, str]] = [
        (v.key, v.value, v.threshold, "pass" if v.passed else "FAIL") for v in result.verdicts]
    rows += [(k, v, "-", "info") for k, v in result.pis.items() if k not in checked]
    properties = {
        "scenario": {"name": sc.name, "description": sc.description, "file": str(sc.source or ""),
                     "seed": result.seed, "item_id": result.item_id,
                     "yaml": json.dumps(plain(dict(sc.raw)), sort_keys=True)},
        "weather": plain(result.weather.as_dict()),
        "radar": plain(result.radar.as_dict()),
        "colreg": colreg_properties(result.colreg, result.trace.target_ids),
    }
    return Verdict(rows, result.pis, properties)


def _write(sc: Scenario, trace: Trace, item_id: str, severity: float, path: Path | None, live_url: str | None,
           verdict: Callable[[], Verdict]) -> Path | None:
    bathymetry = occupancy = None
    port = load_port(sc.port)
    if not port.is_open_sea and sc.origin is not None:
        chart = port.local(*sc.origin)
        bathymetry = _frozen_depth_grid(chart)
        occupancy = chart.occupancy(trace.own_draft_m, sc.own_ship.min_ukc_m)
    return write_recording(path, item_id=item_id, trace=trace, verdict=verdict, severity=severity,
                           origin_lat_lon=sc.origin, bathymetry=bathymetry, occupancy=occupancy, live_url=live_url)


_FROZEN: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _frozen_depth_grid(chart: LocalChart) -> tuple[np.ndarray, float, float, float]:
    """The chart's depth grid as one read-only view per chart, so that the recorder may keep what it
    draws from it for the next item in the same port (``record.maps.ArrayCache``)."""
    hit = _FROZEN.get(chart)
    if hit is None:
        depth, e0, n0, cell = chart.depth_grid()
        view = np.asarray(depth).view()
        view.setflags(write=False)
        hit = _FROZEN[chart] = (view, e0, n0, cell)
    return hit
