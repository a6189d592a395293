"""The recorder's bulk paths give what rerun's own conversions and the per-track loop gave."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader
from rerun.components import LineStrip2DBatch

from pytest_mass.record import columns
from pytest_mass.record.columns import held_rows, log_style, strips2d
from pytest_mass.record.metrics import log_metrics, log_track_series, signed_deg
from pytest_mass.record.sensors import log_sensors
from pytest_mass.record.stream import write_stream
from pytest_mass.testing import synthetic_trace


@pytest.mark.parametrize("shape", [(1034, 6, 2), (7, 33, 2), (3, 1, 2), (2, 0, 2), (0, 4, 2)])
def test_strips2d_is_rerun_s_own_line_strip_array(shape: tuple[int, int, int]) -> None:
    strips = np.random.default_rng(3).normal(size=shape) * 1e4
    assert strips2d(strips).equals(LineStrip2DBatch(strips).as_arrow_array())


@pytest.mark.parametrize("lengths", [[5, 1, 17], [2], [], [3, 0, 4]])
def test_strips2d_of_a_sequence_is_rerun_s_own_line_strip_array(lengths: list[int]) -> None:
    rng = np.random.default_rng(len(lengths))
    strips = [rng.normal(size=(n, 2)) * 1e4 for n in lengths]
    assert strips2d(strips).equals(LineStrip2DBatch(strips).as_arrow_array())


def test_strips2d_refuses_other_shapes() -> None:
    with pytest.raises(ValueError, match=r"\(N, P, 2\)"):
        strips2d(np.zeros((4, 3)))


def _series(path: Path) -> dict[str, list[tuple[int, float]]]:
    out: dict[str, list[tuple[int, float]]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        rb = chunk.to_record_batch()
        if chunk.is_static or "Scalars:scalars" not in rb.schema.names:
            continue
        times = rb.column("sim_time").cast("int64").to_pylist()
        values = [v[0] for v in rb.column("Scalars:scalars").to_pylist()]
        out.setdefault(str(chunk.entity_path), []).extend(zip(times, values, strict=True))
    return out


def test_track_series_as_the_per_track_loop(tmp_path: Path) -> None:
    trace = synthetic_trace(1500, 3)
    rng = np.random.default_rng(5)
    perm = rng.permutation(len(trace.trk_t_s))  # samples out of order, as several trackers append them
    for name in ("trk_id", "trk_t_s", "trk_tcpa_s", "trk_dcpa_m"):
        setattr(trace, name, np.asarray(getattr(trace, name))[perm])
    tcpa = np.array(trace.trk_tcpa_s, np.float64)
    tcpa[trace.trk_id == trace.trk_id[0]] = np.nan  # a track with no finite TCPA logs DCPA only
    trace.trk_tcpa_s = tcpa
    write_stream([rr.FileSink(tmp_path / "a.rrd")], lambda rec: log_track_series(rec, trace), application_id="t",
                 recording_id="a")
    got = _series(tmp_path / "a.rrd")
    want: dict[str, list[tuple[int, float]]] = {}
    for tid in np.unique(trace.trk_id):  # the loop this replaced
        sel = np.flatnonzero(trace.trk_id == tid)
        sel = sel[np.argsort(trace.trk_t_s[sel], kind="stable")]
        for key, name in (("trk_tcpa_s", "tcpa_s"), ("trk_dcpa_m", "dcpa_m")):
            v = np.asarray(getattr(trace, key), np.float64)[sel]
            keep = np.isfinite(v)
            if keep.any():
                want[f"/metrics/{name}/{int(tid)}"] = list(zip(np.round(trace.trk_t_s[sel][keep] * 1e9).astype(int).tolist(),
                                                               v[keep].tolist(), strict=True))
    assert len(want) >= 5 and f"/metrics/tcpa_s/{int(trace.trk_id[0])}" not in want
    assert got == want


def _rows(path: Path, entity: str, component: str) -> tuple[np.ndarray, list]:
    """(times in ns, values) of every temporal row of ``entity``'s ``component``."""
    times: list[int] = []
    values: list = []
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.is_static or str(chunk.entity_path) != entity:
            continue
        rb = chunk.to_record_batch()
        times += rb.column("sim_time").cast("int64").to_pylist()
        values += rb.column(component).to_pylist()
    return np.array(times, np.int64), values


def test_metrics_plots_hold_each_series_as_the_trace(tmp_path: Path) -> None:
    """One entity per plot, one scalar per series in each row: every row is the trace's values at that step
    (a non-finite sample of one series stays NaN in its row; a row with none finite is left out)."""
    trace = synthetic_trace(600, 3)
    des = np.array(trace.desired_heading_rad, np.float64)
    des[100:120] = np.nan  # a stack that reports no desired heading for a while
    trace.desired_heading_rad = des
    sog = np.array(trace.own_sog_mps, np.float64)
    spd = np.array(trace.desired_speed_mps, np.float64)
    sog[200:210] = spd[200:210] = np.nan
    trace.own_sog_mps, trace.desired_speed_mps = sog, spd
    t = np.asarray(trace.t_s, np.float64)
    write_stream([rr.FileSink(tmp_path / "m.rrd")], lambda rec: log_metrics(rec, trace, t), application_id="t",
                 recording_id="m")
    ns = np.round(t * 1e9).astype(np.int64)
    times, rows = _rows(tmp_path / "m.rrd", "/metrics/heading", "Scalars:scalars")
    assert np.array_equal(times, ns)
    got = np.array(rows, np.float64)
    assert np.isnan(got[100:120, 1]).all() and np.isfinite(np.delete(got[:, 1], np.s_[100:120])).all()
    assert np.array_equal(got[:, 0], signed_deg(trace.own_heading_rad))
    times, rows = _rows(tmp_path / "m.rrd", "/metrics/speed", "Scalars:scalars")
    assert np.array_equal(times, np.delete(ns, np.s_[200:210]))
    assert np.array_equal(np.array(rows), np.column_stack([np.delete(sog, np.s_[200:210]), np.delete(spd, np.s_[200:210])]))
    times, rows = _rows(tmp_path / "m.rrd", "/metrics/distance_m", "Scalars:scalars")
    want = np.linalg.norm(np.asarray(trace.target_position_m, np.float64) - np.asarray(trace.own_position_m), axis=2).T
    assert np.array_equal(times, ns) and np.array(rows).shape == (len(t), 3) and np.array_equal(np.array(rows), want)


def test_held_rows_keep_each_change_and_show_every_step(tmp_path: Path) -> None:
    """GNSS fixes held between fixes (and NaN during an outage) are logged once per change; the latest row
    at or before each step (the viewer's latest-at) is that step's value, for every step."""
    trace = synthetic_trace(900, 1)
    fixes = np.asarray(trace.own_position_m, np.float64)[::10]
    gnss = np.repeat(fixes, 10, axis=0)[: trace.n_steps]
    gnss[300:420] = np.nan  # an outage
    gnss[500:503] = gnss[499]  # a fix equal to the one before: nothing changes, nothing logged
    trace.gnss_position_m = gnss
    keep = held_rows(gnss)
    assert keep[0] == 0 and len(keep) < trace.n_steps // 5 and 300 in keep and 420 in keep
    t = np.asarray(trace.t_s, np.float64)
    write_stream([rr.FileSink(tmp_path / "g.rrd")], lambda rec: log_sensors(rec, trace, t, 0.5), application_id="t",
                 recording_id="g")
    times, rows = _rows(tmp_path / "g.rrd", "/sensors/gnss", "Points2D:positions")
    assert np.array_equal(times, np.round(t[keep] * 1e9).astype(np.int64))
    logged = np.array([r[0] if r else [np.nan, np.nan] for r in rows], np.float64)
    latest = np.searchsorted(times, np.round(t * 1e9).astype(np.int64), side="right") - 1
    assert np.array_equal(logged[latest], gnss.astype(np.float32), equal_nan=True)  # rerun stores float32 points
    assert len(held_rows(np.zeros((0, 2)))) == 0


def _static(path: Path) -> list[tuple[str, str, str]]:
    out = []
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.is_static and not str(chunk.entity_path).startswith("/__"):
            rb = chunk.to_record_batch()
            out += [(str(chunk.entity_path), n, str(row)) for n, c in zip(rb.schema.names, rb.columns, strict=True)
                    if not n.startswith("rerun.controls") for row in c.to_pylist()]
    return sorted(out)


STYLES = [
    ("/a", rr.Points2D.from_fields, dict(colors=[(1, 2, 3, 255)], radii=[-3.0], labels=["own ship"],
                                          show_labels=False)),
    ("/b", rr.LineStrips2D.from_fields, dict(colors=[(9, 8, 7, 255)], radii=[-1.5])),
    ("/c", rr.SeriesLines, dict(names=["SOG actual [m/s]", "desired [m/s]"], colors=[(1, 1, 1, 255), (2, 2, 2, 255)])),
    ("/d", rr.StateConfiguration, dict(values=["a", "b"], labels=["A", "B"], colors=[(5, 5, 5, 255), (6, 6, 6, 255)])),
    ("/e", rr.Transform3D, dict(scale=[1.0, -1.0, 1.0])),
    ("/f", rr.Points2D.from_fields, dict(radii=np.array([2.0], np.float32))),
]


def test_log_style_records_what_rec_log_records_and_converts_each_style_once(tmp_path: Path) -> None:
    def by_log(rec: rr.RecordingStream) -> None:
        for ent, build, fields in STYLES:
            rec.log(ent, build(**fields), static=True)

    def by_style(rec: rr.RecordingStream) -> None:
        for ent, build, fields in STYLES + STYLES:  # the second round comes from the cache
            log_style(rec, ent, build, **fields)

    columns._STYLES.clear()
    write_stream([rr.FileSink(tmp_path / "log.rrd")], by_log, application_id="t", recording_id="a")
    write_stream([rr.FileSink(tmp_path / "style.rrd")], by_style, application_id="t", recording_id="a")
    assert len(columns._STYLES) == len(STYLES)
    want = _static(tmp_path / "log.rrd")
    assert want and sorted(set(_static(tmp_path / "style.rrd"))) == sorted(set(want))


def test_style_keys_tell_types_and_values_apart() -> None:
    key = columns._style_key
    build = rr.Points2D.from_fields
    assert key(build, {"radii": [1]}) != key(build, {"radii": [1.0]})
    assert key(build, {"radii": [1.0]}) != key(build, {"radii": (1.0,)})
    assert key(build, {"radii": [1.0]}) != key(rr.LineStrips2D.from_fields, {"radii": [1.0]})
    assert key(build, {"radii": np.array([1.0])}) != key(build, {"radii": np.array([1.0], np.float32)})
    assert key(build, {"radii": object()}) is None  # unknown values are converted every time, not cached
