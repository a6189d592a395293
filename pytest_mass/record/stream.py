"""The life of one recording stream: opened on its sinks with a default blueprint, closed, freed.

rerun-sdk 0.41 keeps every :class:`rerun.RecordingStream` of a process alive after its last Python
reference is gone, with its batcher threads and whatever its chunks still hold, until
``flush_and_cleanup_orphaned_recordings`` runs (``rr.init`` calls it, explicit streams never do);
and a default blueprint (``set_sinks(..., default_blueprint=...)``, ``send_blueprint``, ``save``)
is built on a blueprint stream whose memory sink and stream hold each other, so that stream is
never freed at all. A pytest worker writes one recording per item: both leaks together grew a
worker by about the size of each ``.rrd`` it wrote (6 MB per ``imazu_14`` recording, 1 GB over the
132 items of a matrix worker).

:func:`write_stream` opens a stream like ``set_sinks(..., default_blueprint=...)`` does (the
same messages in the same order: the blueprint store first, then the data), but builds the
blueprint on a stream of its own that it disconnects once the sinks have taken the blueprint, and
on leaving it flushes and disconnects the stream (which writes the ``.rrd`` footer), drops it and
frees the orphaned streams. Source: ``rerun/sinks.py`` (``set_sinks``) and
``rerun/blueprint/api.py`` (``create_in_memory_blueprint``) of rerun-sdk 0.41, which this copies
with the one change.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import rerun as rr
import rerun_bindings
from rerun.recording_stream import RecordingStream

from pytest_mass.record.arrow import MessageLog


def _blueprint_stream(application_id: str, blueprint: Any) -> tuple[RecordingStream, Any]:
    """(the blueprint's own stream, its memory storage) of ``blueprint`` (a BlueprintLike)."""
    stream = RecordingStream._from_native(rerun_bindings.new_blueprint(
        application_id=application_id, make_default=False, make_thread_default=False, default_enabled=True))
    stream.set_time("blueprint", sequence=0)
    blueprint.to_blueprint()._log_to_stream(MessageLog(stream))  # the same messages as into the stream
    return stream, stream.memory_recording().storage


def write_stream(sinks: Sequence[Any], log: Callable[[rr.RecordingStream], None], *, application_id: str,
                 recording_id: str, blueprint: Any | None = None) -> None:
    """Open a new stream on ``sinks`` (``rr.FileSink``, ``rr.GrpcSink``) with ``blueprint`` (a
    BlueprintLike) as its default blueprint, call ``log(stream)``, then (also on an exception) flush,
    disconnect and free it. ``log`` must not keep the stream."""
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    if not rec.is_enabled():  # a disabled stream has no sinks or threads to free
        raise RuntimeError("Rerun logging is disabled (RERUN=off in the environment); unset it or run "
                           "with --no-rrd")
    try:
        storage = bp_stream = None
        if blueprint is not None:
            bp_stream, storage = _blueprint_stream(application_id, blueprint)
        try:
            rerun_bindings.set_sinks(list(sinks), default_blueprint=storage, recording=rec.to_native())
        finally:
            if bp_stream is not None:  # the sinks hold the blueprint now: break the storage <-> stream cycle
                bp_stream.disconnect()
            del storage, bp_stream
        log(rec)
    finally:
        try:
            rec.flush()
        finally:
            rec.disconnect()  # closes the sinks; the file sink writes the footer
            del rec
            free_streams()


def free_streams() -> None:
    """Flush and free every stream of this process that nothing references any more (rerun keeps
    them otherwise; a stream still referenced, e.g. by a traceback, is freed by a later call)."""
    rerun_bindings.flush_and_cleanup_orphaned_recordings()
