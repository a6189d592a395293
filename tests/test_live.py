"""Live viewing (--mass-connect / --mass-spawn): a run streamed to a local Rerun server started by the
test (``rerun --port P --save FILE``, the CLI's "listen and stream to disk" mode) arrives with the
same recording id, entities and row counts as the item's ``.rrd`` file; bad addresses are usage errors."""

from __future__ import annotations

import signal
import socket
import subprocess
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest
import pytest_mass_baseline.baseline  # noqa: F401
from _factories import short_scenario
from rerun.chunk import RrdReader

import pytest_mass.loop.runner  # noqa: F401

# import the world before any in-process run (pytester drops modules first imported inside a run)
import pytest_mass.record.compose  # noqa: F401
from pytest_mass.record.files import read_entity_rows
from pytest_mass.record.live import check_reachable, is_listening, normalise_url
from pytest_mass.record.viewer import rerun_cli

SCENARIO = short_scenario("live_demo", duration_s=60, mpd_min=100)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _default_sigint() -> None:
    """In the server's process before it starts: Ctrl-C (SIGINT, SIGQUIT) does what it does by default. A
    session started in the background of a non-interactive shell (``pytest ... &``) ignores both, the
    server would inherit that and never stop on the SIGINT that makes it save its file."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGQUIT, signal.SIG_DFL)


@pytest.fixture
def server(tmp_path: Path) -> Iterator[tuple[int, Path, subprocess.Popen]]:
    """A Rerun gRPC server on a free port that saves everything it receives to ``live.rrd``."""
    port, out = _free_port(), tmp_path / "live.rrd"
    proc = subprocess.Popen([rerun_cli(), "--port", str(port), "--save", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    deadline = time.monotonic() + 20.0
    while not is_listening("127.0.0.1", port) and time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else "rerun --save exited"
        time.sleep(0.1)
    yield port, out, proc
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)  # the CLI flushes the file on Ctrl-C
    proc.wait(timeout=20)


def _project(pytester: pytest.Pytester) -> pytest.Pytester:
    pytester.makeini("[pytest]\nmass_scenario_dirs = scenarios\n")
    (pytester.path / "scenarios").mkdir()
    (pytester.path / "scenarios" / "live_demo.yaml").write_text(SCENARIO, encoding="utf-8")
    return pytester


def _rows(path: Path) -> dict[str, int]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the server's file has no footer (it was never closed by an SDK)
        return read_entity_rows(path)


def _recording_ids(path: Path) -> set[str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {store.recording_id for store in RrdReader(path).recordings()}


def test_run_streamed_to_server_matches_file(pytester: pytest.Pytester, server) -> None:
    port, live, proc = server
    project = _project(pytester)
    rrd_dir = pytester.path / "rrd"
    res = project.runpytest_subprocess(f"--mass-connect={port}", f"--rrd-dir={rrd_dir}", "-q")
    res.assert_outcomes(passed=1)
    _stop(proc)
    (file,) = sorted(rrd_dir.glob("*.rrd"))
    from_file, streamed = _rows(file), _rows(live)
    assert "/world/own_ship" in streamed and "/scene/ships/own_ship" in streamed
    assert streamed == from_file  # the same entities with the same row counts
    assert _recording_ids(live) == _recording_ids(file)


def test_live_only_with_no_rrd(pytester: pytest.Pytester, server) -> None:
    port, live, proc = server
    res = _project(pytester).runpytest_subprocess(f"--mass-connect=rerun+http://127.0.0.1:{port}/proxy",
                                                  "--no-rrd", "-q")
    res.assert_outcomes(passed=1)
    _stop(proc)
    assert _rows(live)["/world/own_ship"] == 601  # t = 0 .. 60 s every 0.1 s
    assert not (pytester.path / "mass-rrd").exists() or not list((pytester.path / "mass-rrd").glob("*.rrd"))


@pytest.mark.parametrize(("value", "message"), [
    ("not a url", "is not a Rerun server address"),
    ("1", "no Rerun viewer or server listens at 127.0.0.1:1"),
])
def test_bad_connect_is_a_usage_error(pytester: pytest.Pytester, value: str, message: str) -> None:
    res = _project(pytester).runpytest_subprocess(f"--mass-connect={value}", "--no-rrd")
    assert res.ret == pytest.ExitCode.USAGE_ERROR
    res.stderr.fnmatch_lines([f"*--mass-connect*{message}*"])


def test_url_forms() -> None:
    assert normalise_url("9876") == "rerun+http://127.0.0.1:9876/proxy"
    assert normalise_url("example.org:9000") == "rerun+http://example.org:9000/proxy"
    assert normalise_url("rerun+https://hub.example/proxy") == "rerun+https://hub.example/proxy"
    with pytest.raises(ValueError, match="use a port"):
        normalise_url("http://127.0.0.1:9876")
    with pytest.raises(ConnectionError, match="--mass-spawn"):
        check_reachable(str(_free_port()))
