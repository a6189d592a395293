"""The recorder frees its streams: a process that writes many recordings does not keep them.

rerun-sdk 0.41 keeps every recording stream (with two batcher threads and its buffers) until its
orphan cleanup runs, and a default blueprint's own stream forever (its memory sink and the stream
hold each other); ``pytest_mass.record.stream.write_stream`` frees both. A kept stream keeps its
threads, so the process's thread count is the witness: it must not grow with the number of
recordings written. Each file must still be complete (footer, the blueprint, the data).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb
import rerun_bindings
from rerun.chunk import RrdReader

from pytest_mass.record.files import read_entity_rows
from pytest_mass.record.stream import write_stream
from pytest_mass.record.writer import write_recording
from pytest_mass.testing import synthetic_trace

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="counts threads in /proc/self/status")


def _threads() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("Threads:"):
            return int(line.split()[1])
    raise AssertionError("no Threads line in /proc/self/status")


def _write(path: Path, item: str) -> None:
    write_recording(path, item_id=item, trace=synthetic_trace(600, 2), pi_rows=[("mpd_m", 812.0, ">= 500 m", "pass")],
                    pis={"mpd_m": 812.0}, properties={"scenario": {"name": item}}, severity=0.3)


def test_many_recordings_keep_no_streams(tmp_path: Path) -> None:
    _write(tmp_path / "warm.rrd", "warm")  # rerun's own worker threads start with the first stream
    before = _threads()
    for k in range(6):
        _write(tmp_path / f"{k}.rrd", f"item{k}")
    # each stream kept would keep 2 threads (4 with its blueprint's stream): 12-24 more after 6 files
    assert _threads() <= before + 1
    for k in range(6):
        path = tmp_path / f"{k}.rrd"
        assert rerun_bindings.check_for_rrd_footer(str(path))
        reader = RrdReader(path)
        assert len(reader.blueprints()) == 1 and len(reader.recordings()) == 1
        rows = read_entity_rows(path)
        assert rows["/world/own_ship"] == 600 and rows["/world/targets/T2"] == 600


def test_write_stream_frees_on_error_and_keeps_the_blueprint(tmp_path: Path) -> None:
    blueprint = rrb.Blueprint(rrb.TimeSeriesView(name="only view", origin="/s"))
    t = np.arange(50) * 0.5

    def log(rec: rr.RecordingStream) -> None:
        rec.send_columns("/s", indexes=[rr.TimeColumn("sim_time", duration=t)],
                         columns=rr.Scalars.columns(scalars=np.sin(t)))

    write_stream([rr.FileSink(tmp_path / "warm.rrd")], log, application_id="t", recording_id="warm",
                 blueprint=blueprint)
    before = _threads()

    def fail(rec: rr.RecordingStream) -> None:
        log(rec)
        raise ValueError("a logger failed")

    for k in range(4):
        write_stream([rr.FileSink(tmp_path / f"{k}.rrd")], log, application_id="t", recording_id=f"r{k}",
                     blueprint=blueprint)
        with pytest.raises(ValueError, match="a logger failed"):
            write_stream([rr.FileSink(tmp_path / f"bad{k}.rrd")], fail, application_id="t", recording_id=f"b{k}",
                         blueprint=blueprint)
    write_stream([rr.FileSink(tmp_path / "last.rrd")], log, application_id="t", recording_id="last",
                 blueprint=blueprint)  # frees the failed runs' streams once their tracebacks are gone
    assert _threads() <= before + 1
    for name in ("0.rrd", "bad0.rrd", "last.rrd"):  # a failed run's file is still closed, with what was logged
        path = tmp_path / name
        assert rerun_bindings.check_for_rrd_footer(str(path))
        reader = RrdReader(path)
        views = [c for c in reader.stream(store=reader.blueprints()[0]).to_chunks()
                 if "ViewBlueprint:display_name" in c.to_record_batch().schema.names]
        assert [c.to_record_batch().column("ViewBlueprint:display_name").to_pylist() for c in views] == [[["only view"]]]
        assert read_entity_rows(path)["/s"] == 50


def test_a_late_verdict_records_the_same_and_a_failing_one_leaves_no_file(tmp_path: Path) -> None:
    from pytest_mass.record.writer import Verdict

    trace = synthetic_trace(300, 1)
    given = dict(pi_rows=[("mpd_m", 812.0, ">= 500 m", "pass")], pis={"mpd_m": 812.0},
                 properties={"scenario": {"name": "late"}})
    order: list[str] = []
    write_recording(tmp_path / "now.rrd", item_id="late", trace=trace, severity=0.3, **given)

    def verdict() -> Verdict:
        order.append("judged")
        return Verdict(**given)

    write_recording(tmp_path / "late.rrd", item_id="late", trace=trace, severity=0.3, verdict=verdict)
    assert order == ["judged"]
    assert read_entity_rows(tmp_path / "now.rrd") == read_entity_rows(tmp_path / "late.rrd")

    def broken() -> Verdict:
        raise RuntimeError("judge failed")

    with pytest.raises(RuntimeError, match="judge failed"):
        write_recording(tmp_path / "broken.rrd", item_id="late", trace=trace, severity=0.3, verdict=broken)
    assert not (tmp_path / "broken.rrd").exists() and not list(tmp_path.glob(".*.part"))
    with pytest.raises(ValueError, match="or verdict"):
        write_recording(tmp_path / "both.rrd", item_id="late", trace=trace, severity=0.3, verdict=verdict,
                        **given)
    with pytest.raises(ValueError, match="or verdict"):
        write_recording(tmp_path / "none.rrd", item_id="late", trace=trace, severity=0.3)
