"""record/arrow.py gives rerun's own Arrow data and messages: the same descriptors, arrays and recordings
as ``Archetype.columns`` / ``send_columns`` / ``log(static=True)`` / ``send_property`` of rerun-sdk 0.41."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from pytest_mass.record.arrow import columns, log_static, send_chunk, send_property
from pytest_mass.record.columns import strips2d
from pytest_mass.record.stream import write_stream

RNG = np.random.default_rng(11)
N = 37

CASES: list[tuple[type, dict[str, Any], Any]] = [
    (rr.Points2D, {"positions": RNG.normal(size=(N, 2)) * 1e3}, None),
    (rr.Points2D, {"positions": RNG.normal(size=(N, 2)), "colors": RNG.integers(0, 255, (N, 4), dtype=np.uint8)}, None),
    (rr.Points2D, {"positions": RNG.normal(size=(9, 2)), "labels": np.array([f"p{i}" for i in range(9)])}, [4, 0, 5]),
    (rr.Points2D, {"positions": np.zeros((0, 2))}, None),
    (rr.Scalars, {"scalars": RNG.normal(size=N)}, None),
    (rr.Scalars, {"scalars": RNG.normal(size=(N, 3))}, None),
    (rr.LineStrips2D, {"strips": strips2d(RNG.normal(size=(N, 6, 2))),
                       "colors": RNG.integers(0, 255, (N, 4), dtype=np.uint8)}, None),
    (rr.LineStrips2D, {"strips": [RNG.normal(size=(k, 2)) for k in (3, 1, 8)]}, [1, 0, 1, 1]),
    (rr.Transform3D, {"translation": RNG.normal(size=(N, 3)), "quaternion": RNG.normal(size=(N, 4))}, None),
    (rr.Arrows2D, {"origins": RNG.normal(size=(N, 2)), "vectors": RNG.normal(size=(N, 2))}, None),
    (rr.StateChange, {"state": ["ok", "fault", "ok"]}, None),
    (rr.TextLog, {"text": ["Rule 15: give way"], "level": ["WARN"]}, None),
    (rr.GeoPoints, {"positions": RNG.normal(size=(8, 2))}, [3, 5]),
    (rr.GeoLineStrings, {"line_strings": [RNG.normal(size=(4, 2)), RNG.normal(size=(2, 2))]}, [1, 0, 1]),
]


def _rerun_columns(cls: type, fields: dict[str, Any], lengths: Any) -> list[tuple[Any, pa.Array]]:
    cols = cls.columns(**fields)
    if lengths is not None:
        cols = cols.partition(lengths=lengths)
    return [(c.component_descriptor(), c.as_arrow_array()) for c in cols]


@pytest.mark.parametrize(("cls", "fields", "lengths"), CASES, ids=[f"{c[0].__name__}-{i}" for i, c in enumerate(CASES)])
def test_columns_are_rerun_s_own(cls: type, fields: dict[str, Any], lengths: Any) -> None:
    ours, theirs = columns(cls, lengths=lengths, **fields), _rerun_columns(cls, fields, lengths)
    assert [d for d, _ in ours] == [d for d, _ in theirs]
    for (d, a), (e, b) in zip(ours, theirs, strict=True):
        assert (d.component, d.archetype, d.component_type) == (e.component, e.archetype, e.component_type)
        assert a.type == b.type and a.equals(b), d.component


def test_columns_refuse_an_unknown_field() -> None:
    with pytest.raises(TypeError, match="no field"):
        columns(rr.Points2D, postions=np.zeros((2, 2)))


def test_send_chunk_refuses_rows_that_do_not_match_the_times(tmp_path: Path) -> None:
    def log(rec: rr.RecordingStream) -> None:
        send_chunk(rec, "/x", "sim_time", np.arange(3.0), columns(rr.Scalars, scalars=np.zeros(4)))

    with pytest.raises(ValueError, match="4 rows of Scalars:scalars, 3 times"):
        write_stream([rr.FileSink(str(tmp_path / "x.rrd"))], log, application_id="t", recording_id="r")


def _content(path: Path) -> list[tuple]:
    """Every value of every chunk (entity, static, column, time, value) and each chunk's schema, sorted;
    row ids and wall-clock times left out."""
    rows = []
    for chunk in RrdReader(path).stream().to_chunks():
        rb = chunk.to_record_batch()
        ent = str(chunk.entity_path)
        rows.append((ent, chunk.is_static, "schema", None, repr(sorted(
            (f.name, str(f.type), sorted((f.metadata or {}).items())) for f in rb.schema
            if f.name != "RecordingInfo:start_time"))))
        names = rb.schema.names
        times = rb.column(names.index("sim_time")).cast(pa.int64()).to_pylist() if "sim_time" in names \
            else [None] * rb.num_rows
        for name, col in zip(names, rb.columns, strict=True):
            if name.startswith("rerun.controls") or name == "RecordingInfo:start_time" or pa.types.is_timestamp(col.type):
                continue
            rows += [(ent, chunk.is_static, name, t, repr(v)) for t, v in zip(times, col.to_pylist(), strict=True)]
    return sorted(rows, key=repr)


def test_messages_write_rerun_s_own_recording(tmp_path: Path) -> None:
    times = np.arange(N) * 0.1
    props = {"mpd_m": pa.array([512.5]), "passed": pa.array([True]), "name": pa.array(["imazu_14"])}

    def ours(rec: rr.RecordingStream) -> None:
        for cls, fields, lengths in CASES[:2] + CASES[4:7] + CASES[8:10]:
            send_chunk(rec, f"/{cls.__name__}", "sim_time", times, columns(cls, lengths=lengths, **fields))
        log_static(rec, "/doc", rr.TextDocument("# PIs", media_type=rr.MediaType.MARKDOWN))
        log_static(rec, "/world/trajectory", rr.LineStrips2D([RNG.normal(size=(5, 2))], colors=[(1, 2, 3, 4)]))
        send_property(rec, "pis", props)

    def theirs(rec: rr.RecordingStream) -> None:
        for cls, fields, lengths in CASES[:2] + CASES[4:7] + CASES[8:10]:
            cols = cls.columns(**fields)
            rec.send_columns(f"/{cls.__name__}", indexes=[rr.TimeColumn("sim_time", duration=times)],
                             columns=list(cols if lengths is None else cols.partition(lengths=lengths)))
        rec.log("/doc", rr.TextDocument("# PIs", media_type=rr.MediaType.MARKDOWN), static=True)
        rec.log("/world/trajectory", rr.LineStrips2D([RNG.normal(size=(5, 2))], colors=[(1, 2, 3, 4)]), static=True)
        rec.send_property("pis", rr.AnyValues(**props))

    paths = []
    for name, log in (("ours", ours), ("theirs", theirs)):
        RNG.bit_generator.state = np.random.default_rng(5).bit_generator.state  # the same trajectory in both
        paths.append(tmp_path / f"{name}.rrd")
        write_stream([rr.FileSink(str(paths[-1]))], log, application_id="t", recording_id="r")
    a, b = _content(paths[0]), _content(paths[1])
    assert len(a) > 3 * N and a == b
