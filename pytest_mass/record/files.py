"""Recording files: the path and id of an item's recording, atomic saving, merging, reading back.

Recording names are collision-free and short: the sanitised item id (at most 100 characters) plus
8 hex digits of BLAKE2b of the full item id. Files are written atomically: the content goes to a
hidden, short temporary name in the target folder and is renamed over the final path with
:func:`os.replace` only when complete; on an exception the temporary file is removed and the final
path still holds whatever complete file was there before; :func:`remove_stale_parts` cleans up
after processes that were killed outright.
Reading back uses :class:`rerun.chunk.RrdReader` (rerun 0.41 has no ``rerun.dataframe``).
"""

from __future__ import annotations

import atexit
import hashlib
import os
import re
import subprocess
import threading
import uuid
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from pytest_mass.record.viewer import rerun_cli

RECORDING_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "pytest-mass:recording")
"""Namespace of the deterministic recording ids (``uuid5(RECORDING_NAMESPACE, item_id)``)."""

_SAFE_CHARS = re.compile(r"[^A-Za-z0-9._-]+")
MAX_STEM_CHARS = 100
"""Longest sanitised part of a recording's file name (the whole name stays far below 255 bytes)."""
RECORDING_NAME_RE = re.compile(r"^.+-[0-9a-f]{8}\.rrd$")
"""The name pattern of item recordings (``<stem>-<8 hex>.rrd``)."""
PART_NAME_RE = re.compile(r"^\.(?P<stem>[^/]*)\.(?P<pid>[0-9]+)\.[0-9a-f]{8}\.part$")
"""Temporary files of :func:`atomic_file`: ``.<stem>.<pid>.<8 hex>.part``."""


def item_hash(item_id: str) -> str:
    """8 hex digits of BLAKE2b(item id): what keeps recording names distinct."""
    return hashlib.blake2b(item_id.encode("utf-8", "surrogatepass"), digest_size=4).hexdigest()


def recording_path(rrd_dir: Path, item_id: str) -> Path:
    """``<rrd_dir>/<sanitised item id>-<8 hex of BLAKE2b(item id)>.rrd``.

    Every run of characters outside ``[A-Za-z0-9._-]`` becomes one ``-``, leading/trailing ``-``/``.``
    are stripped and the result is cut to :data:`MAX_STEM_CHARS`; the hash of the full item id keeps
    ids apart that sanitise alike (non-ASCII names, leading dots, ``..``, long names):
    ``'imazu_12[severe-nominal]'`` -> ``'imazu_12-severe-nominal-<hash>.rrd'``. The file never
    leaves ``rrd_dir`` and its name is at most 113 characters of ASCII.
    """
    stem = _SAFE_CHARS.sub("-", item_id).strip("-.")[:MAX_STEM_CHARS].rstrip("-.") or "recording"
    return Path(rrd_dir) / f"{stem}-{item_hash(item_id)}.rrd"


def recording_id(item_id: str) -> str:
    """Deterministic recording id of an item (a UUIDv5 string)."""
    return str(uuid.uuid5(RECORDING_NAMESPACE, item_id))


@contextmanager
def atomic_file(path: Path) -> Iterator[Path]:
    """Yield a hidden temporary path next to ``path`` (``.<stem>.<pid>.<random>.part``, the stem cut to
    40 characters so the name stays short); on normal exit it replaces ``path``, on an exception (a
    KeyboardInterrupt too: SIGTERM is one, see report/session.py) it is removed and the exception
    propagates. Leftovers of killed processes are removed by :func:`remove_stale_parts`.

    Replacing an existing file frees its blocks in the ``rename`` (~5 ms for a 5 MB recording), so the
    old file first gets a second name (a hard link, another ``.part`` name), the new one is renamed over
    the path (atomic as before, and now without freeing anything), and the second name is removed by a
    background thread (:func:`wait_for_removals` waits for them; the process's exit does too)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stem = _SAFE_CHARS.sub("-", path.stem)[:40] or "file"
    tmp, old = (path.with_name(f".{stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}.part") for _ in range(2))
    try:
        yield tmp
        try:
            os.link(path, old)
        except OSError:  # no file yet, or a file system without hard links: a plain replace
            old = None
        os.replace(tmp, path)
        if old is not None:
            _remove_later(old)
    finally:
        tmp.unlink(missing_ok=True)


_REMOVALS: list[threading.Thread] = []


def _remove_later(path: Path) -> None:
    _REMOVALS[:] = [t for t in _REMOVALS if t.is_alive()]
    thread = threading.Thread(target=path.unlink, kwargs={"missing_ok": True}, name="pytest-mass-unlink", daemon=True)
    thread.start()
    _REMOVALS.append(thread)


@atexit.register
def wait_for_removals() -> None:
    """Wait until the old files that :func:`atomic_file` replaced are removed."""
    for thread in list(_REMOVALS):
        thread.join()
    _REMOVALS.clear()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return pid <= 2**22  # another user's process (or an impossible pid)
    return True


def remove_stale_parts(folder: Path) -> list[Path]:
    """Remove the temporary ``.part`` files in ``folder`` whose writing process no longer exists (a
    run killed by SIGKILL or a crashed worker); files of live processes (another session writing to
    the same folder) stay. Returns the removed paths."""
    removed = []
    try:
        entries = list(Path(folder).iterdir())
    except OSError:
        return removed
    for p in entries:
        m = PART_NAME_RE.match(p.name)
        if m is None or _alive(int(m.group("pid"))) or not p.is_file():
            continue
        try:
            p.unlink()
            removed.append(p)
        except OSError:
            pass
    return removed


def merge_recordings(paths: list[Path], out_path: Path) -> Path:
    """Merge several ``.rrd`` files (each its own recording) into one file, atomically.

    Uses ``rerun rrd merge`` from the installed wheel; recordings keep their ids, so the viewer
    lists one recording per item. Missing inputs are skipped; with no inputs nothing is written
    and a :class:`ValueError` is raised.
    """
    out_path = Path(out_path)
    inputs = [str(p) for p in paths if Path(p).is_file()]
    if not inputs:
        raise ValueError("merge_recordings: none of the given recordings exists")
    with atomic_file(out_path) as tmp:
        proc = subprocess.run([rerun_cli(), "rrd", "merge", *inputs, "-o", str(tmp)],
                              capture_output=True, text=True, check=False)
        if proc.returncode != 0 or not tmp.is_file():
            raise RuntimeError(f"rerun rrd merge failed (exit {proc.returncode}): {proc.stderr.strip()}")
    return out_path


def read_entity_rows(path: Path) -> dict[str, int]:
    """Entity path -> number of rows in the first recording of an ``.rrd`` file.

    Counts the rows of temporal chunks (one row per time sample); an entity with only static data
    (styles, trajectories, maps, the PI table, properties) counts its static rows instead.
    """
    temporal: dict[str, int] = defaultdict(int)
    static: dict[str, int] = defaultdict(int)
    from rerun.chunk import RrdReader  # rerun costs ~1 s to import: not at plugin start-up

    for chunk in RrdReader(Path(path)).stream().to_chunks():
        (static if chunk.is_static else temporal)[str(chunk.entity_path)] += int(chunk.num_rows)
    return {e: temporal.get(e) or static[e] for e in sorted(set(temporal) | set(static))}


def read_properties(path: Path) -> dict[str, dict[str, object]]:
    """Recording properties of the first recording: ``{"scenario": {"name": ...}, "pis": {...}}``.

    Single values come back as Python scalars, arrays as lists; the built-in ``RecordingInfo``
    (name, start time) is under ``""``.
    """
    out: dict[str, dict[str, object]] = defaultdict(dict)
    from rerun.chunk import RrdReader

    for chunk in RrdReader(Path(path)).stream().filter(content="/__properties/**").to_chunks():
        group = str(chunk.entity_path).removeprefix("/__properties").strip("/")
        rb = chunk.to_record_batch()
        for name, col in zip(rb.schema.names, rb.columns, strict=True):
            if name.startswith("rerun.controls"):
                continue
            val = col.to_pylist()[-1]
            out[group][name] = val[0] if isinstance(val, list) and len(val) == 1 else val
    return dict(out)
