"""Rerun messages straight from NumPy and Arrow data: component columns, chunks and static messages.

rerun-sdk 0.41's column API builds an archetype object for every call (``rr.Points2D.columns(...)``:
an attrs instance, each field through its component batch's converter, a described batch, a
``ComponentColumn`` per field), and ``RecordingStream.send_columns`` / ``log`` check the result again
before they hand the arrays to the native layer: ~40-170 us of Python a call, next to the native
call's own ~10-150 us. A run logs ~50 chunks and ~130 static messages.

:func:`columns` gives the very (descriptor, Arrow array) pairs of ``cls.columns(**fields)`` (and of its
``.partition(lengths)``), from the same converters and descriptors and by the same partition rule
(the generated ``columns`` of ``rerun/archetypes/*.py``, the same code in every archetype), without the
objects; :func:`send_chunk` and :func:`log_message` pass such pairs to ``rerun_bindings``'
``send_arrow_chunk`` / ``log_arrow_msg``, as ``send_columns`` and ``log`` do at their end. Errors are
raised, not logged as warnings (rerun's non-strict mode). Pinned to rerun 0.41.*, as
``record/stream.py`` is; ``tests/test_record_arrow.py`` compares every form with rerun's own.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import attrs
import numpy as np
import pyarrow as pa
import rerun as rr
import rerun_bindings

Column = tuple[rr.ComponentDescriptor, pa.Array]
"""One component column: its descriptor and its Arrow array (a list array, one list per row)."""

_FIELDS: dict[type, dict[str, tuple[Callable[[Any], Any], rr.ComponentDescriptor]]] = {}


def component_fields(cls: type) -> dict[str, tuple[Callable[[Any], Any], rr.ComponentDescriptor]]:
    """``{field: (converter, descriptor)}`` of an archetype class, in its field order (what
    ``Archetype.as_component_batches`` uses: ``<short name>:<field>``, the batch's component type,
    the archetype's full name)."""
    got = _FIELDS.get(cls)
    if got is None:
        got = {}
        for fld in attrs.fields(cls):
            if "component" in fld.metadata:
                batch_cls = fld.converter.__self__
                got[fld.name] = (fld.converter, rr.ComponentDescriptor(
                    f"{cls.archetype_short_name()}:{fld.name}", component_type=batch_cls._COMPONENT_TYPE,
                    archetype=cls.archetype()))
        _FIELDS[cls] = got
    return got


def columns(cls: type, *, lengths: Any = None, **fields: Any) -> list[Column]:
    """``cls.columns(**fields)`` as (descriptor, Arrow array) pairs; with ``lengths``, of
    ``cls.columns(**fields).partition(lengths=lengths)``. Fields that are None are left out."""
    known = component_fields(cls)
    unknown = set(fields) - set(known)
    if unknown:
        raise TypeError(f"{cls.__name__}.columns: no field {sorted(unknown)}")
    out: list[Column] = []
    for name, (convert, descriptor) in known.items():
        value = fields.get(name)
        if value is None:
            continue
        array = convert(value).as_arrow_array()
        sizes = _unit_sizes(value, array) if lengths is None else lengths
        # ComponentColumn(..., lengths=sizes): offsets [0, cumsum(sizes)] as int32
        sizes = np.array(sizes).flatten().astype(np.int32)
        offsets = np.concatenate((np.array([0], dtype=np.int32), np.cumsum(sizes, dtype=np.int32)))
        out.append((descriptor, pa.ListArray.from_arrays(offsets, array)))
    return out


def _unit_sizes(value: Any, array: pa.Array) -> np.ndarray:
    """The row sizes ``columns()`` partitions a field into by default: for primitive and fixed-size
    list arrays from the input's shape (one element per row, or a row per leading index), else one
    array element per row."""
    if pa.types.is_primitive(array.type) or pa.types.is_fixed_size_list(array.type):
        shape = np.shape(value)
        num_rows = shape[0] if len(shape) >= 1 else 1
        if pa.types.is_fixed_size_list(array.type):
            elem_flat_len = int(np.prod(shape[1:])) if len(shape) > 1 else 1
            batch_length = 1 if array.type.list_size == elem_flat_len else (shape[1] if len(shape) > 1 else 1)
        else:
            batch_length = len(array) // num_rows if num_rows > 0 else 1
        return batch_length * np.ones(num_rows)
    return np.ones(len(array))


def time_array(times_s: np.ndarray) -> pa.Array:
    """Seconds as rerun's duration index (``rr.TimeColumn(..., duration=times_s)``: nanoseconds)."""
    return pa.array((np.asarray(times_s, np.float64) * 1e9).astype("timedelta64[ns]"), pa.duration("ns"))


def send_chunk(rec: rr.RecordingStream, entity: str, timeline: str, times_s: np.ndarray,
               cols: Iterable[Column]) -> None:
    """``rec.send_columns(entity, indexes=[rr.TimeColumn(timeline, duration=times_s)], columns=...)``:
    one chunk of ``len(times_s)`` rows."""
    components = dict(cols)
    n = len(times_s)
    for descriptor, array in components.items():
        if len(array) != n:
            raise ValueError(f"send_chunk {entity}: {len(array)} rows of {descriptor.component}, {n} times")
    rerun_bindings.send_arrow_chunk(entity, timelines={timeline: time_array(times_s)}, components=components,
                                    recording=rec.to_native())


def message_arrays(message: Any) -> dict[rr.ComponentDescriptor, pa.Array]:
    """The components of an archetype (or other ``AsComponents``, or an iterable of described component
    batches) as rerun's ``log`` sends them (a batch without data left out, the first of a repeated
    descriptor kept)."""
    out: dict[rr.ComponentDescriptor, pa.Array] = {}
    batches = message.as_component_batches() if hasattr(message, "as_component_batches") else message
    for batch in batches:
        array = batch.as_arrow_array()
        if array is not None:
            out.setdefault(batch.component_descriptor(), array)
    return out


def log_message(rec: rr.RecordingStream, entity: str, components: dict[rr.ComponentDescriptor, pa.Array]) -> None:
    """``rec.log(entity, ..., static=True)`` of ``components`` (e.g. :func:`message_arrays`)."""
    rerun_bindings.log_arrow_msg(entity, components=components, static_=True, recording=rec.to_native())


def log_static(rec: rr.RecordingStream, entity: str, message: Any) -> None:
    """``rec.log(entity, message, static=True)`` for an archetype."""
    log_message(rec, entity, message_arrays(message))


class MessageLog:
    """A stream as blueprints log themselves into it (``Blueprint._log_to_stream`` calls only ``log``):
    ``rec.log(entity, message, static=...)`` through :func:`message_arrays` and the native call, at the
    stream's current time (``set_time`` on the stream itself)."""

    def __init__(self, rec: rr.RecordingStream) -> None:
        self._native = rec.to_native()

    def log(self, entity: str, message: Any, static: bool = False) -> None:
        """``rec.log(entity, message, static=static)``."""
        rerun_bindings.log_arrow_msg(entity, components=message_arrays(message), static_=static, recording=self._native)


def send_property(rec: rr.RecordingStream, name: str, values: dict[str, pa.Array]) -> None:
    """``rec.send_property(name, rr.AnyValues(**values))`` for values that are Arrow arrays already."""
    log_message(rec, rerun_bindings.new_property_entity_path([name]),
                {rr.ComponentDescriptor(k): v for k, v in values.items()})
