"""Tests of the recorder (pytest_mass.record): entity paths and row counts read back with rerun.chunk.RrdReader,
``rerun rrd verify``, atomic writes, isolation between recordings, merging, and a native-viewer
screenshot (skipped without Vulkan)."""

from __future__ import annotations

import ctypes.util
import glob
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from pytest_mass.interfaces import OccupancyGrid
from pytest_mass.record import writer
from pytest_mass.record.columns import held_rows
from pytest_mass.record.files import (
    merge_recordings,
    read_entity_rows,
    read_properties,
    recording_id,
    recording_path,
)
from pytest_mass.record.geo import GEO_PERIOD_S, to_lat_lon
from pytest_mass.record.maps import chart_index, contour_levels, depth_bands
from pytest_mass.record.report import pi_markdown
from pytest_mass.record.scene3d import hull_mesh, vertical_exaggeration
from pytest_mass.record.stack import COV_ELLIPSE_CHI2_95, covariance_ellipses
from pytest_mass.record.viewer import first_render_screenshot, rerun_cli
from pytest_mass.record.world import heading_marker, hull_outline, hull_rows
from pytest_mass.record.writer import APPLICATION_ID, write_recording
from pytest_mass.testing import synthetic_bathymetry, synthetic_trace
from pytest_mass.trace import Trace
from pytest_mass.world.geo import LocalFrame

N_STEPS = 600  # 60 s at 0.1 s
PI_ROWS = [("min_cpa_m", 412.3, ">= 300 m", "pass"), ("colreg_ok", False, "True", "FAIL"),
           ("path_length_m", 5400.0, "", "info")]
PIS = {"min_cpa_m": 412.3, "colreg_ok": False, "path_length_m": 5400.0}
PROPS = {"scenario": {"name": "imazu_99", "goal_m": [0.0, 4000.0], "own": {"length_m": 60.0}},
         "weather": {"profile": "severe", "hs_m": 3.5}, "radar": {"max_range_m": 11000.0, "scan_period_s": 2.5}}


def make_trace(n_steps: int = N_STEPS, n_targets: int = 2, seed: int = 0) -> Trace:
    """Straight-line own ship + targets + detections + tracks + plans (see pytest_mass.testing.synthetic_trace)."""
    return synthetic_trace(n_steps, n_targets, severity=0.7, seed=seed)


def write(path: Path, item_id: str, trace: Trace, **kw) -> Path:
    bathy = synthetic_bathymetry(cell_m=100.0)
    occ = OccupancyGrid(blocked=bathy[0] < 6.5, east0_m=bathy[1], north0_m=bathy[2], cell_m=bathy[3],
                        safe_depth_m=6.5)
    args = dict(item_id=item_id, trace=trace, pi_rows=PI_ROWS, pis=PIS, properties=PROPS, severity=0.7,
                origin_lat_lon=(59.9, 10.7), bathymetry=bathy, occupancy=occ)
    args.update(kw)
    return write_recording(path, **args)


@pytest.fixture(scope="module")
def trace() -> Trace:
    return make_trace()


@pytest.fixture(scope="module")
def rrd(tmp_path_factory: pytest.TempPathFactory, trace: Trace) -> Path:
    out = tmp_path_factory.mktemp("rrd")
    return write(recording_path(out, "imazu_99[severe-nominal]"), "imazu_99[severe-nominal]", trace)


def _scan_rows(t: np.ndarray) -> int:
    return len(np.unique(t))


# ------------------------------------------------------------------------------------------ paths


@pytest.mark.parametrize(("item_id", "stem"), [
    ("imazu_99[severe-nominal]", "imazu_99-severe-nominal"),
    ("tests/test_x.py::test_y[a b]", "tests-test_x.py-test_y-a-b"),
    ("weird/../../id", "weird-..-..-id"),
    ("[]", "recording"),
    ("plain", "plain"),
])
def test_recording_path_sanitises(tmp_path: Path, item_id: str, stem: str) -> None:
    from pytest_mass.record.files import item_hash

    p = recording_path(tmp_path, item_id)
    assert p == tmp_path / f"{stem}-{item_hash(item_id)}.rrd"  # the hash keeps ids apart that sanitise alike
    assert p.parent == tmp_path  # never escapes rrd_dir


def test_recording_id_is_deterministic() -> None:
    assert recording_id("a[b]") == recording_id("a[b]") != recording_id("a[c]")


# ------------------------------------------------------------------------------------------ content


def test_entity_paths_and_row_counts(rrd: Path, trace: Trace) -> None:
    rows = read_entity_rows(rrd)
    n = trace.n_steps
    t = trace.t_s
    real = trace.det_truth_index >= 0
    expected = {
        "/world/own_ship": n,
        "/world/own_ship/hull": len(hull_rows(t)),
        "/world/own_ship/trajectory": 1,
        "/world/own_ship/marker": len(hull_rows(t)),
        "/world/own_ship/label": len(hull_rows(t)),
        "/scene/ships/own_ship": len(hull_rows(t)),
        "/scene/seabed": 1,
        "/scene/water": 1,
        "/legend": 2,
        "/sensors/gnss": len(held_rows(trace.gnss_position_m)),
        "/sensors/radar/detections": _scan_rows(trace.det_t_s[real]),
        "/sensors/radar/clutter": _scan_rows(trace.det_t_s[~real]),
        "/stack/own_ship": n,
        "/stack/desired": n,
        "/stack/plan/global": len(trace.global_paths),
        "/stack/plan/reroute": len(trace.reroutes),
        "/stack/ca/trigger": 1 + int(np.count_nonzero(np.diff(trace.ca_active.astype(int)))),
        "/metrics/speed": n,
        "/metrics/heading": n,
        "/metrics/rudder": n,
        "/metrics/shaft": n,
        "/metrics/distance_m": n,
        "/metrics/ukc_m": n,
        "/report/pis": 1,
        "/geo/own_ship": len(hull_rows(t, GEO_PERIOD_S)),
        "/geo/own_ship/trajectory": 1,
        "/geo/radar/detections": _scan_rows(trace.det_t_s[real]),
        "/geo/plan/global": len(trace.global_paths),
    }
    for tid in trace.target_ids:
        expected[f"/world/targets/{tid}"] = n
        expected[f"/world/targets/{tid}/trajectory"] = 1
        expected[f"/geo/targets/{tid}"] = len(hull_rows(t, GEO_PERIOD_S))
    for tid in np.unique(trace.trk_id):
        m = int(np.count_nonzero(trace.trk_id == tid))
        expected[f"/stack/tracks/{tid}"] = m
        expected[f"/metrics/tcpa_s/{tid}"] = m
        expected[f"/metrics/dcpa_m/{tid}"] = m
    assert len(trace.reroutes) == 2 and len(np.unique(trace.trk_id)) == 2  # the fixture exercises them
    missing = sorted(set(expected) - set(rows))
    assert not missing, f"missing entities: {missing}"
    wrong = {e: (rows[e], k) for e, k in expected.items() if rows[e] != k}
    assert not wrong, f"(got, expected) rows: {wrong}"
    for static in ("/map/bathymetry", "/map/occupancy", "/map/contours/safety", "/world", "/sensors", "/stack",
                   "/map"):
        assert rows.get(static, 0) >= 1, static


def test_store_ids_blueprint_and_properties(rrd: Path) -> None:
    reader = RrdReader(rrd)
    (store,) = reader.recordings()
    assert store.application_id == APPLICATION_ID
    assert store.recording_id == recording_id("imazu_99[severe-nominal]")
    assert len(reader.blueprints()) == 1  # the default blueprint is embedded
    props = read_properties(rrd)
    assert props[""]["RecordingInfo:name"] == "imazu_99[severe-nominal]"
    assert props["scenario"]["name"] == "imazu_99"
    assert props["scenario"]["goal_m"] == [0.0, 4000.0]
    assert props["scenario"]["own.length_m"] == 60.0
    assert props["weather"] == {"profile": "severe", "hs_m": 3.5}
    assert props["radar"]["max_range_m"] == 11000.0
    assert props["pis"] == PIS
    assert props["pi_verdicts"] == {"min_cpa_m": "pass", "colreg_ok": "FAIL", "path_length_m": "info"}
    assert props["pi_thresholds"]["min_cpa_m"] == ">= 300 m"
    assert props["run"]["severity"] == pytest.approx(0.7)


def test_pi_markdown_table() -> None:
    md = pi_markdown("x", PI_ROWS)
    assert "| PI | value | threshold | verdict |" in md
    assert "| min_cpa_m | 412.3 | >= 300 m | pass |" in md
    assert "**FAIL**" in md and "1 FAIL" in md


def test_rrd_verify_accepts_file(rrd: Path) -> None:
    proc = subprocess.run([rerun_cli(), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


def test_without_optional_inputs(tmp_path: Path) -> None:
    tr = make_trace(200, 1)
    p = write_recording(tmp_path / "plain.rrd", item_id="plain", trace=tr, pi_rows=[], pis={}, properties={},
                        severity=0.0)
    rows = read_entity_rows(p)
    assert rows["/world/own_ship"] == 200
    assert not any(e.startswith(("/geo", "/map/")) for e in rows)


# ------------------------------------------------------------------------------------------ geometry


def test_hull_points_along_heading() -> None:
    hull = hull_outline(np.array([[100.0, 200.0]]), np.array([np.pi / 2]), 60.0, 10.0)
    assert hull.shape == (1, 6, 2)
    np.testing.assert_allclose(hull[0, 0], [130.0, 200.0], atol=1e-9)  # bow 30 m east when heading east
    np.testing.assert_allclose(hull[0, 0], hull[0, -1])  # closed


def test_heading_marker_points_along_heading() -> None:
    tri = heading_marker(np.array([[0.0, 0.0]]), np.array([0.0]), 200.0)  # heading north
    assert tri.shape == (1, 4, 2)
    np.testing.assert_allclose(tri[0, 0], [0.0, 100.0], atol=1e-9)  # apex 100 m north
    np.testing.assert_allclose(tri[0, 1:3, 1], [-100.0, -100.0], atol=1e-9)  # base 100 m south
    assert abs(tri[0, 1, 0] - tri[0, 2, 0]) == pytest.approx(100.0)  # base half the length


def test_depth_bands_follow_draft_and_ukc() -> None:
    bands = depth_bands(9.5, 10.5)
    assert [b.lower_m for b in bands] == [0.0, 9.5, 10.5, 21.0, 42.0]
    depth = np.array([[-5.0, 5.0, 10.0, 15.0], [30.0, 50.0, np.nan, 9.5]])
    np.testing.assert_array_equal(chart_index(depth, bands), [[5, 0, 1, 2], [3, 4, 6, 1]])  # 5 land, 6 no data
    names = [n for n, _ in contour_levels(9.5, 10.5, 60.0)]
    assert names[:3] == ["coastline", "draft", "safety"] and "depth_10m" not in names  # 10 m is within 1 m of both


def test_hull_mesh_is_closed_and_exaggeration_is_round() -> None:
    verts, tris = hull_mesh(175.0, 25.4, 9.5, 5.7)
    assert verts[:, 2].min() == -9.5 and verts[:, 2].max() == 5.7
    edges: dict[tuple[int, int], int] = {}
    for tri in tris:
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            key = (min(a, b), max(a, b))
            edges[key] = edges.get(key, 0) + 1
    assert set(edges.values()) == {2}  # every edge shared by two triangles: a closed surface
    assert vertical_exaggeration(100.0, 12_000.0) == 5.0  # 0.06 * 12 km / 100 m = 7.2 -> 5
    assert vertical_exaggeration(0.0, 12_000.0) == 1.0


def test_covariance_ellipse_axes() -> None:
    cov = np.array([[[400.0, 0.0], [0.0, 25.0]]])
    ell = covariance_ellipses(np.zeros((1, 2)), cov)
    k = np.sqrt(COV_ELLIPSE_CHI2_95)
    assert np.abs(ell[0, :, 0]).max() == pytest.approx(20.0 * k, rel=1e-3)
    assert np.abs(ell[0, :, 1]).max() == pytest.approx(5.0 * k, rel=1e-2)


def test_to_lat_lon_uses_local_frame() -> None:
    east, north = np.array([0.0, 1000.0, 5000.0]), np.array([1000.0, 0.0, -5000.0])
    ll = to_lat_lon((60.0, 10.0), east, north)
    lon, lat = LocalFrame(60.0, 10.0).to_lonlat(east, north)
    np.testing.assert_array_equal(ll, np.stack([lat, lon], axis=-1))
    assert ll[0, 0] - 60.0 == pytest.approx(1000.0 / 111_412.0, rel=2e-3)  # ~111.4 km per degree of lat at 60N
    assert ll[1, 1] - 10.0 == pytest.approx(1000.0 / 55_800.0, rel=2e-3)


# ------------------------------------------------------------------------------------------ files


def test_interrupted_write_leaves_previous_file_and_no_temp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                            trace: Trace) -> None:
    path = recording_path(tmp_path, "item[x]")
    write(path, "item[x]", trace)
    before = path.read_bytes()

    def boom(*a: object, **k: object) -> None:
        raise RuntimeError("interrupted mid-way")

    monkeypatch.setattr(writer, "log_metrics", boom)
    with pytest.raises(RuntimeError, match="interrupted"):
        write(path, "item[x]", make_trace(300, 1))
    assert path.read_bytes() == before  # the complete earlier file, untouched
    assert subprocess.run([rerun_cli(), "rrd", "verify", str(path)], capture_output=True).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no temporary left over
    fresh = tmp_path / "fresh.rrd"
    with pytest.raises(RuntimeError):
        write(fresh, "fresh", trace)
    assert list(tmp_path.iterdir()) == [path]  # no partial file at the final path


def test_two_recordings_in_one_process_do_not_mix(tmp_path: Path) -> None:
    a = write(tmp_path / "a.rrd", "a", make_trace(300, 2, seed=1),
              properties={"scenario": {"x": 1, "name": "A"}})
    b = write(tmp_path / "b.rrd", "b", make_trace(200, 1, seed=2),
              properties={"scenario": {"x": "text", "name": "B"}})  # same key, other type
    ra, rb = read_entity_rows(a), read_entity_rows(b)
    assert ra["/world/own_ship"] == 300 and rb["/world/own_ship"] == 200
    assert "/world/targets/T2" in ra and "/world/targets/T2" not in rb
    assert read_properties(a)["scenario"] == {"x": 1, "name": "A"}
    assert read_properties(b)["scenario"] == {"x": "text", "name": "B"}
    assert RrdReader(a).recordings()[0].recording_id != RrdReader(b).recordings()[0].recording_id


def test_concurrent_writers_in_threads(tmp_path: Path) -> None:
    errors: list[BaseException] = []

    def job(i: int) -> None:
        try:
            write(tmp_path / f"t{i}.rrd", f"t{i}", make_trace(150 + 50 * i, 1, seed=i))
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=job, args=(i,)) for i in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    for i in range(3):
        assert read_entity_rows(tmp_path / f"t{i}.rrd")["/world/own_ship"] == 150 + 50 * i


def test_merge_contains_both_recordings(tmp_path: Path) -> None:
    a = write(tmp_path / "a.rrd", "item_a", make_trace(200, 1, seed=3))
    b = write(tmp_path / "b.rrd", "item_b", make_trace(250, 2, seed=4))
    out = merge_recordings([a, b, tmp_path / "missing.rrd"], tmp_path / "session" / "merged.rrd")
    ids = {s.recording_id for s in RrdReader(out).recordings()}
    assert ids == {recording_id("item_a"), recording_id("item_b")}
    assert subprocess.run([rerun_cli(), "rrd", "verify", str(out)], capture_output=True).returncode == 0
    assert not [p for p in out.parent.iterdir() if p.name != "merged.rrd"]
    with pytest.raises(ValueError):
        merge_recordings([tmp_path / "missing.rrd"], tmp_path / "x.rrd")


# ------------------------------------------------------------------------------------------ viewer


def _vulkan_missing() -> str | None:
    if ctypes.util.find_library("vulkan") is None:
        return "no libvulkan (install Debian's mesa-vulkan-drivers: apt-get install -y mesa-vulkan-drivers)"
    if not glob.glob("/usr/share/vulkan/icd.d/*.json") and not glob.glob("/etc/vulkan/icd.d/*.json"):
        return "no Vulkan ICD (install Debian's mesa-vulkan-drivers: apt-get install -y mesa-vulkan-drivers)"
    return None


def test_native_viewer_screenshot_not_blank(tmp_path: Path) -> None:
    reason = _vulkan_missing()
    if reason:
        pytest.skip(reason)
    image = pytest.importorskip("PIL.Image")
    rrd = write(tmp_path / "shot.rrd", "shot", make_trace(300, 2))
    png = tmp_path / "shot.png"
    proc = first_render_screenshot(rrd, png, window_size="1280x720")
    if proc.returncode != 0 and "adapter" in proc.stderr.lower():
        pytest.skip(f"no usable Vulkan adapter: {proc.stderr.strip()[-300:]}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    pixels = np.asarray(image.open(png).convert("L"), dtype=np.float64)
    assert pixels.shape[0] >= 720 and pixels.shape[1] >= 1280
    assert pixels.std() > 10.0, f"screenshot looks blank (std {pixels.std():.1f})"


def test_never_confirmed_tracks_share_one_entity(tmp_path: Path) -> None:
    """Clutter makes hundreds of short tentative tracks; they must not become one entity each."""
    import dataclasses

    base = make_trace()
    m = 40
    t = np.repeat(np.arange(m // 4) * 2.5, 4)
    extra = dict(trk_t_s=t, trk_id=np.arange(1000, 1000 + m), trk_position_m=np.zeros((m, 2)),
                 trk_velocity_mps=np.zeros((m, 2)), trk_covariance=np.tile(np.eye(4), (m, 1, 1)),
                 trk_confirmed=np.zeros(m, bool), trk_tcpa_s=np.zeros(m), trk_dcpa_m=np.zeros(m),
                 trk_encounter=np.array(["none"] * m))
    merged = {k: np.concatenate([getattr(base, k), v]) for k, v in extra.items()}
    tr = dataclasses.replace(base, **merged)
    rows = read_entity_rows(write(tmp_path / "x.rrd", "x", tr))
    assert rows["/stack/tracks/tentative"] == m // 4  # one row per scan time
    assert not any(e.startswith("/stack/tracks/10") for e in rows)
    confirmed_ids = np.unique(base.trk_id[base.trk_confirmed])
    assert all(f"/stack/tracks/{i}" in rows for i in confirmed_ids)
