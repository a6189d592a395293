"""Hostile input, crashes, signals and collisions lose nothing and hang nothing (issue 14, docs/RELIABILITY.md).

One regression test (or a few) per probe class: bounded YAML loading, un-encodable strings,
recording-name collisions, the per-item report under crashes and SIGTERM, output paths checked at
start-up, validation bounds of numbers, crash paths of the judge, and messages that name file, line
and field.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import pytest
import pytest_mass_baseline.baseline  # noqa: F401
import yaml
from _factories import short_scenario

# import the world before any in-process run: pytester drops modules first imported inside a run, and
# NumPy/SciPy extension modules cannot be imported twice in one process
import pytest_mass.loop.runner  # noqa: F401
import pytest_mass.record.compose  # noqa: F401
from pytest_mass import ScenarioError, load_scenario, run
from pytest_mass.campaign.spec import CampaignError, load_spec
from pytest_mass.errors import MassError, PortError, ProfileError
from pytest_mass.record.files import atomic_file, recording_path, remove_stale_parts
from pytest_mass.scenario import yaml_lines
from pytest_mass.scenario.schema import MAX_SEED, parse_scenario
from pytest_mass.sensors.radar_profile import RADAR
from pytest_mass.world.chart import parse_port_yaml
from pytest_mass.world.weather import WEATHER

REPO = Path(__file__).resolve().parents[1]



def scenario(name: str, *, duration: float = 30.0, mpd_min: float = 100.0, extra: str = "") -> str:
    return short_scenario(name, duration_s=duration, mpd_min=mpd_min, extra=extra)


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def alias_bomb(levels: int = 9, width: int = 9) -> str:
    """Nine levels of nine aliases each: 9**9 (387 million) nodes when expanded, about 1 KB of text."""
    lines = ["x0: &a0 [" + ", ".join(["lol"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"x{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ 1. bounded YAML

BOMB_TARGETS = [
    # (what, file name, text before the bomb, loader, error type)
    ("scenario (unknown keys)", "case.yaml", "", parse_scenario, ScenarioError),
    ("scenario (in description)", "case.yaml", None, parse_scenario, ScenarioError),
    ("weather profile", "w.yaml", "", WEATHER.load, ProfileError),
    ("radar profile", "r.yaml", "", RADAR.load, ProfileError),
    ("port.yaml", "harbour/port.yaml", "", parse_port_yaml, PortError),
    ("campaign spec", "spec.yaml", "", load_spec, CampaignError),
]


@pytest.mark.parametrize(("fname", "prefix", "loader", "error"), [b[1:] for b in BOMB_TARGETS],
                         ids=[b[0] for b in BOMB_TARGETS])
def test_alias_bomb_fails_cleanly_within_the_node_budget(tmp_path, fname, prefix, loader, error):
    bomb = alias_bomb()
    # prefix None: the bomb inside a field's value (description: {x0: ..., ...})
    text = "description:\n" + textwrap.indent(bomb, "  ") if prefix is None else prefix + bomb
    assert len(text.encode()) < 1100
    path = _write(tmp_path / fname, text)
    tracemalloc.start()
    try:
        with pytest.raises(error) as exc:
            loader(path)
        peak_b = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    err = exc.value
    assert err.file == str(path) and err.line is not None and "alias bomb" in err.message
    assert f"more than {yaml_lines.MAX_NODES} nodes" in err.message  # the node budget stopped it
    assert peak_b < 200e6


def test_bomb_error_names_the_line_of_the_outermost_alias(tmp_path):
    path = _write(tmp_path / "b.yaml", alias_bomb())
    with pytest.raises(MassError) as exc:
        yaml_lines.load_yaml_file(path)
    # x0..x4 expand to about 66,000 nodes, x5 alone to 590,000: the budget runs out in x5, at its line
    assert exc.value.line == 6 and exc.value.field.startswith("x5[")


def test_size_and_depth_limits(tmp_path):
    big = _write(tmp_path / "big.yaml", "a: [" + ",".join(["1"] * 200_000) + "]\n")
    with pytest.raises(ScenarioError, match="more than the limit"):
        parse_scenario(big)
    deep = _write(tmp_path / "deep.yaml", "a: " + "[" * 200 + "]" * 200 + "\n")
    with pytest.raises(ScenarioError, match="nested more than 64 levels") as exc:
        parse_scenario(deep)
    assert exc.value.line == 1


def test_a_bomb_among_scenarios_fails_alone(pytester):
    pytester.makeini("[pytest]\nmass_scenario_dirs = scenarios\n")
    _write(pytester.path / "scenarios" / "good.yaml", scenario("good"))
    _write(pytester.path / "scenarios" / "bomb.yaml", scenario("bomb") + alias_bomb())
    res = pytester.runpytest("--no-rrd", "-p", "no:cacheprovider")
    res.assert_outcomes(passed=1, errors=1)
    assert "alias bomb" in res.stdout.str() and "Traceback" not in res.stdout.str()


# ----------------------------------------------------------------------------- YAML 1.2 numbers

@pytest.mark.parametrize(("text", "value"), [
    ("1e3", 1000.0), ("-2.5E-1", -0.25), (".5", 0.5), ("1.", 1.0), ("0x1F", 31), ("0o17", 15), ("017", 17),
    (".inf", float("inf")), ("-.Inf", float("-inf")), ("true", True), ("False", False), ("~", None), ("null", None),
    ("1:30", "1:30"), ("1_000", "1_000"), ("yes", "yes"), ("off", "off"), ("2001-12-14", "2001-12-14"),
])
def test_yaml_1_2_core_schema(text, value):
    data, _ = yaml_lines.load_yaml_text(f"v: {text}\n")
    assert data["v"] == value and type(data["v"]) is type(value)


def test_base_60_seed_is_not_90(tmp_path):
    path = _write(tmp_path / "s.yaml", scenario("sixty").replace("seed: 3", "seed: 1:30"))
    with pytest.raises(ScenarioError, match="must be an integer, got str '1:30'") as exc:
        load_scenario(path)
    assert exc.value.line == 3 and exc.value.field == "seed"


def test_exponent_numbers_everywhere(tmp_path):
    sc = load_scenario(_write(tmp_path / "e.yaml", scenario("expo", duration="3e1").replace("seed: 3", "seed: 1e3")))
    assert sc.duration_s == 30.0 and sc.seed == 1000
    w = WEATHER.load(_write(tmp_path / "w.yaml", "rain_severity: 5e0\nvisibility_m: 1e4\n"))
    assert w.rain_severity == 5.0 and w.visibility_m == 1e4


# ------------------------------------------------------------------------ 2. un-encodable strings

@pytest.mark.parametrize("field", ["name", "description", "targets[0].id", "weather.name"])
def test_lone_surrogate_is_rejected_at_load(field):
    data = yaml_lines.load_yaml_text(scenario("uni"))[0]  # a mapping, as the Python API takes it
    bad = "x\ud800y"
    if field == "targets[0].id":
        data["targets"][0]["id"] = bad
    elif field == "weather.name":
        data["weather"] = {"name": bad, "rain_severity": 1}
    else:
        data[field] = bad
    with pytest.raises(ScenarioError, match="cannot be encoded as UTF-8") as exc:
        load_scenario(data)
    assert exc.value.field == field


class _PurePythonLoader(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser, yaml.composer.Composer,
                        yaml.constructor.SafeConstructor, yaml.resolver.BaseResolver):
    """PyYAML's own parser, which (unlike libyaml) lets a "\\ud800" escape through."""

    yaml_implicit_resolvers = yaml_lines.Yaml12Loader.yaml_implicit_resolvers

    def __init__(self, stream: str) -> None:
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        yaml.composer.Composer.__init__(self)
        yaml.constructor.SafeConstructor.__init__(self)
        yaml.resolver.BaseResolver.__init__(self)


def test_surrogate_escape_in_a_file_is_a_clean_error(tmp_path):
    path = _write(tmp_path / "u.yaml", scenario("uni").replace("seed: 3", 'seed: 3\ndescription: "a\\ud800b"'))
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(path)
    assert exc.value.line == 4  # libyaml refuses the escape itself
    text = 'x: 1\ndescription: "a\\ud800b"\n'
    node = _PurePythonLoader(text).get_single_node()
    with pytest.raises(yaml_lines._Problem, match="cannot be encoded as UTF-8") as problem:
        yaml_lines._Converter(yaml_lines.Yaml12Loader(text)).convert(node)
    assert problem.value.line == 2 and problem.value.path == "description"


def test_unencodable_file_fails_alone_under_xdist(pytester):
    pytester.makeini("[pytest]\nmass_scenario_dirs = scenarios\n")
    for name in ("alpha", "bravo"):
        _write(pytester.path / "scenarios" / f"{name}.yaml", scenario(name))
    _write(pytester.path / "scenarios" / "broken.yaml",
           scenario("broken", extra="weather:\n  name: \"bad\\ud800\"\n  rain_severity: 1\n"))
    res = pytester.runpytest_subprocess("-n", "2", "--no-rrd", "-p", "no:cacheprovider")
    out = res.stdout.str()
    assert "INTERNALERROR" not in out and "Traceback" not in out
    res.assert_outcomes(passed=2, errors=1)
    assert "broken.yaml:" in out


# --------------------------------------------------------------------------- 3. recording names

def test_recording_names_never_collide_and_stay_short(tmp_path):
    ids = ["caf\u00e9[ideal-nominal]", "caf\u00e8[ideal-nominal]", "\u00e9", "\u00e8", ".a", "a", "..a", "..", "...",
           "a" * 300, "a" * 301, "b" * 300 + "[x-y]", "weird/../../id", "weird-..-..-id", "[]", "()"]
    paths = [recording_path(tmp_path, i) for i in ids]
    assert len({p.name for p in paths}) == len(ids)
    for p in paths:
        assert p.parent == tmp_path and len(p.name.encode()) <= 120 and not p.name.startswith(".")
        assert p.name.isascii()
    long = paths[ids.index("a" * 300)]
    with atomic_file(long) as tmp:  # the temporary name is short too (the 255-byte limit)
        assert len(tmp.name.encode()) < 80
        tmp.write_bytes(b"x")
    assert long.read_bytes() == b"x"


def test_atomic_file_replaces_an_existing_file_and_removes_the_old_one(tmp_path):
    """The old file gets a second name before the new one is renamed over it (so the rename frees nothing);
    a background thread removes that name: afterwards only the new file is there, and a reader holding the
    old file open still reads it whole."""
    from pytest_mass.record.files import wait_for_removals

    target = tmp_path / "run.rrd"
    target.write_bytes(b"old" * 1000)
    with target.open("rb") as reader:
        for k in range(3):
            with atomic_file(target) as tmp:
                tmp.write_bytes(b"new%d" % k)
            assert target.read_bytes() == b"new%d" % k  # in place as soon as atomic_file returns
        wait_for_removals()
        assert reader.read() == b"old" * 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]
    with pytest.raises(RuntimeError), atomic_file(target) as tmp:
        tmp.write_bytes(b"broken")
        raise RuntimeError("no")
    wait_for_removals()
    assert target.read_bytes() == b"new2" and sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]


def test_long_scenario_name_records(pytester, tmp_path):
    pytester.makeini("[pytest]\nmass_scenario_dirs = scenarios\n")
    name = "n" * 200
    _write(pytester.path / "scenarios" / "long.yaml", scenario(name, duration=10.0))
    report = tmp_path / "r.jsonl"
    res = pytester.runpytest("--rrd-dir", str(tmp_path / "rrd"), f"--mass-report={report}", "-p", "no:cacheprovider")
    res.assert_outcomes(passed=1)
    row = json.loads(report.read_text())
    assert Path(row["rrd"]).is_file() and len(Path(row["rrd"]).name) <= 113
    assert not list((tmp_path / "rrd").glob(".*.part"))


# -------------------------------------------------------------------- 4. every item in the report

CRASH_STACK = """\
from pytest_mass_baseline.baseline import BaselineStack


class Crashy(BaselineStack):
    def reset(self, context):
        self.crash = context.name == "crash"
        return super().reset(context)

    def step(self, observation):
        if self.crash:
            raise RuntimeError("stack exploded at t = %.1f s" % observation.t_s)
        return super().step(observation)
"""


def test_every_item_has_one_line_with_status_and_reason(pytester, tmp_path):
    pytester.makeini("[pytest]\nmass_scenario_dirs = scenarios\n")
    d = pytester.path / "scenarios"
    _write(d / "a_pass.yaml", scenario("a_pass"))
    _write(d / "b_fail.yaml", scenario("b_fail", mpd_min=1e6))
    _write(d / "c_crash.yaml", scenario("crash"))
    _write(d / "d_broken.yaml", scenario("d_broken").replace("speed_mps: 8.0\n  goal", "sped_mps: 8.0\n  goal"))
    _write(pytester.path / "crashy.py", CRASH_STACK)
    report = tmp_path / "r.jsonl"
    report.write_text("stale line of an earlier run\n")
    res = pytester.runpytest("--mass-stack", "crashy:Crashy", f"--mass-report={report}", "--rrd-dir",
                             str(tmp_path / "rrd"), "-p", "no:cacheprovider")
    res.assert_outcomes(passed=1, failed=2, errors=1)
    rows = {r["id"]: r for r in map(json.loads, report.read_text().splitlines())}
    assert set(rows) == {"a_pass[ideal-nominal]", "b_fail[ideal-nominal]", "crash[ideal-nominal]",
                         "scenarios/d_broken.yaml"}
    assert rows["a_pass[ideal-nominal]"]["status"] == "passed" and rows["a_pass[ideal-nominal]"]["reason"] is None
    assert rows["b_fail[ideal-nominal]"]["status"] == "failed" and "mpd_m" in rows["b_fail[ideal-nominal]"]["reason"]
    crash = rows["crash[ideal-nominal]"]
    assert crash["status"] == "error" and "stack exploded at t = 0.0 s" in crash["reason"]
    assert crash["weather"] == "ideal" and crash["passed"] is False
    broken = rows["scenarios/d_broken.yaml"]
    assert broken["status"] == "error" and "sped_mps" in broken["reason"] and "d_broken.yaml:" in broken["reason"]
    out = res.stdout.str()
    assert "stack exploded" in out and "zero-size" not in out  # the judge never masks the original error


def test_crash_at_t0_keeps_the_original_error(tmp_path):
    sys.path.insert(0, str(tmp_path))
    try:
        _write(tmp_path / "crashy_api.py", CRASH_STACK)
        data = yaml_lines.load_yaml_text(scenario("crash"))[0]
        with pytest.raises(RuntimeError, match="stack exploded at t = 0.0 s") as exc:
            run(data, stack="crashy_api:Crashy", rrd_path=tmp_path / "crash.rrd")
    finally:
        sys.path.remove(str(tmp_path))
    notes = " ".join(getattr(exc.value, "__notes__", []))
    assert "crashed at t = 0.0 s" in notes
    assert not list(tmp_path.glob(".*.part"))


def _wait_for(predicate, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.2)
    return False


def test_sigterm_keeps_finished_items_and_leaves_no_part_file(tmp_path):
    proj = tmp_path / "proj"
    _write(proj / "pytest.ini", "[pytest]\nmass_scenario_dirs = scenarios\n")
    _write(proj / "scenarios" / "a_quick.yaml", scenario("a_quick", duration=10.0))
    slow = scenario("b_slow", duration=21600.0).replace("goal_m: [0.0, 9000.0]", "goal_m: [0.0, 900000.0]")
    _write(proj / "scenarios" / "b_slow.yaml", slow)
    report, rrd = tmp_path / "r.jsonl", tmp_path / "rrd"
    cmd = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "--mass-report", str(report),
           "--rrd-dir", str(rrd), "-q"]
    proc = subprocess.Popen(cmd, cwd=proj, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert _wait_for(lambda: report.exists() and report.read_text().count("\n") >= 1, 300), "no first line"
        time.sleep(1.0)  # inside the slow item's run
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == pytest.ExitCode.INTERRUPTED, out
    rows = [json.loads(line) for line in report.read_text().splitlines()]
    assert rows[0]["id"] == "a_quick[ideal-nominal]" and rows[0]["status"] == "passed"
    assert all(r["status"] in ("passed", "error") for r in rows)
    assert not list(rrd.glob(".*.part")) and (rrd / Path(rows[0]["rrd"]).name).is_file()

    # a killed run's leftover (a dead writer process) is removed by the next session; a live one stays
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = rrd / f".b_slow-ideal-nominal-0123abcd.{int(dead.stdout)}.deadbeef.part"
    live = rrd / f".other.{os.getpid()}.cafebabe.part"
    stale.write_bytes(b"half a recording")
    live.write_bytes(b"being written")
    res = subprocess.run([*cmd, "--collect-only"], cwd=proj, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert not stale.exists() and live.exists()


def test_remove_stale_parts_only_touches_part_files(tmp_path):
    keep = [tmp_path / "a-01234567.rrd", tmp_path / ".hidden", tmp_path / ".x.notapid.deadbeef.part"]
    for p in keep:
        p.write_bytes(b"")
    assert remove_stale_parts(tmp_path) == [] and all(p.exists() for p in keep)


# ------------------------------------------------------------------------- 5. output paths early

def _usage(pytester, *args):
    pytester.makeini("[pytest]\nmass_scenario_dirs = scenarios\n")
    _write(pytester.path / "scenarios" / "alpha.yaml", scenario("alpha"))
    res = pytester.runpytest(*args, "-p", "no:cacheprovider")
    assert res.ret == pytest.ExitCode.USAGE_ERROR, res.stdout.str()
    return res.stderr.str()


def test_unwritable_report_path_is_a_usage_error(pytester, tmp_path):
    blocker = _write(tmp_path / "file.txt", "")
    assert "--mass-report" in _usage(pytester, f"--mass-report={blocker}/r.jsonl", "--no-rrd")
    assert "is a folder" in _usage(pytester, f"--mass-report={tmp_path}", "--no-rrd")


def test_unwritable_merge_path_is_a_usage_error(pytester, tmp_path):
    blocker = _write(tmp_path / "file.txt", "")
    assert "--mass-merge" in _usage(pytester, f"--mass-merge={blocker}/m.rrd")


def test_empty_rrd_dir_is_a_usage_error(pytester):
    assert "--no-rrd" in _usage(pytester, "--rrd-dir", "")


def test_merge_onto_an_item_recording_is_a_usage_error(pytester, tmp_path):
    rrd = tmp_path / "rrd"
    own = recording_path(rrd, "alpha[ideal-nominal]")
    err = _usage(pytester, "--rrd-dir", str(rrd), f"--mass-merge={own}")
    assert "could replace one" in err
    assert "same file" in _usage(pytester, f"--mass-report={tmp_path}/x", f"--mass-merge={tmp_path}/x")


# ---------------------------------------------------------------------------- 6. validation bounds

@pytest.mark.parametrize(("old", "new", "field", "words"), [
    ("position_m: [0.0, 0.0]", "position_m: [1e300, 0.0]", "own_ship.position_m", "within 1000 km"),
    ("goal_m: [0.0, 9000.0]", "goal_m: [0.0, 1000001.0]", "own_ship.goal_m", "within 1000 km"),
    ("position_m: [1500.0, 4000.0]", "position_m: [1500.0, -1e7]", "targets[0].position_m", "within 1000 km"),
    ("seed: 3", "seed: " + "9" * 5000, "seed", "too long"),
    ("seed: 3", f"seed: {MAX_SEED + 1}", "seed", "<= 18446744073709551615"),
    ("seed: 3", "seed: -1", "seed", ">= 0"),
    ("seed: 3", "seed: 3\nown_ship_x: 1", "own_ship_x", "unknown field"),
    ("  goal_m: [0.0, 9000.0]", "  goal_m: [0.0, 9000.0]\n  sensors: {gnss_sigma_m: 1e300}",
     "own_ship.sensors.gnss_sigma_m", "<= 1000"),
    ("seed: 3", "seed: 3\nradar: {name: r, frequency_hz: 9.41e9, peak_power_w: 25000, antenna_gain_db: 30,"
     " bandwidth_hz: 2e7, dwell_s: 0.01, max_range_m: 1e300, scan_rate_rpm: 24}", "radar.max_range_m", "<= 200000"),
    ("seed: 3", "seed: 3\nweather: {visibility_m: 1e300}", "weather.visibility_m", "<= 1e+06"),
    ("seed: 3", "seed: 3\nweather: {mapping: {hs_m: [0, 1e300]}}", "weather.mapping.hs_m[1]", "<= 30"),
])
def test_absurd_numbers_are_clean_errors(tmp_path, old, new, field, words):
    text = scenario("bounds")
    assert old in text
    path = _write(tmp_path / "b.yaml", text.replace(old, new, 1))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    err = exc.value
    assert err.field == field and words in str(err) and err.line is not None and err.file == str(path)


def test_largest_seed_is_accepted(tmp_path):
    sc = load_scenario(_write(tmp_path / "s.yaml", scenario("big_seed").replace("seed: 3", f"seed: {MAX_SEED}")))
    assert sc.seed == MAX_SEED


def test_port_and_campaign_bounds(tmp_path):
    port = (REPO / "ports" / "houston" / "port.yaml").read_text()
    d = tmp_path / "houston"
    for tile in (REPO / "ports" / "houston").iterdir():
        if tile.name != "port.yaml":
            (d / tile.name).parent.mkdir(parents=True, exist_ok=True)
            os.symlink(tile, d / tile.name)
    p = _write(d / "port.yaml", port.replace("local_cell_m: 10.0", "local_cell_m: 1e-300"))
    with pytest.raises(PortError, match="local_cell_m") as exc:
        parse_port_yaml(p)
    assert exc.value.line == 17
    spec = _write(tmp_path / "spec.yaml", "seed: " + "1" * 30 + "\ngrid:\n  scenarios: [x.yaml]\n")
    with pytest.raises(CampaignError, match="<= 18446744073709551615") as exc:
        load_spec(spec)
    assert exc.value.field == "seed" and exc.value.line == 1


# ----------------------------------------------------------------------- 8. messages keep locations

def test_bad_profile_under_weather_all_names_file_line_field(pytester):
    _write(pytester.path / "weather_profiles" / "zzz_bad.yaml", "name: zzz_bad\nrain_severity: 11\n")
    err = _usage(pytester, "--weather", "all", "--collect-only")
    assert "zzz_bad.yaml:2" in err and "rain_severity" in err


def test_bad_profile_path_names_the_scenario_line(tmp_path):
    path = _write(tmp_path / "s.yaml", scenario("p").replace("seed: 3", "seed: 3\nweather: ./missing.yaml"))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert exc.value.file == str(path) and exc.value.line == 4 and exc.value.field == "weather"
    assert "missing.yaml" in exc.value.message and "not found" in exc.value.message


def test_profile_error_never_escapes_load_scenario(tmp_path):
    _write(tmp_path / "bad_w.yaml", "name: bad_w\nfog_severity: lots\n")
    path = _write(tmp_path / "s.yaml", scenario("p").replace("seed: 3", "seed: 3\nweather: bad_w.yaml"))
    with pytest.raises(ScenarioError) as exc:  # both locations: the scenario's line and the profile's
        load_scenario(path)
    msg = str(exc.value)
    assert f"{path}:4:" in msg and f"{tmp_path / 'bad_w.yaml'}:2" in msg and "fog_severity" in msg
    inline = _write(tmp_path / "i.yaml", scenario("i").replace("seed: 3", "seed: 3\nweather:\n  rain_severity: x"))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(inline)
    assert exc.value.field == "weather.rain_severity" and exc.value.line == 5
    assert not isinstance(exc.value, ProfileError)
