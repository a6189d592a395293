"""Bad scenario input gives a clear ScenarioError naming the file, the line and the field."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from pytest_mass import ScenarioError, load_scenario
from pytest_mass.loop.bind import bind_profiles

GOOD = """\
name: good_case
duration_s: 600
port: open_sea
own_ship:
  position_m: [0.0, 0.0]
  heading_deg: 0.0
  speed_mps: 8.0
  goal_m: [0.0, 5000.0]
targets:
  - id: V1
    position_m: [0.0, 6000.0]
    heading_deg: 180.0
    speed_mps: 8.0
expect:
  mpd_m: {min: 500}
  grounded: false
"""


def _write(tmp_path: Path, text: str, name: str = "case.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def _replace(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


def test_good_scenario_loads(tmp_path):
    sc = load_scenario(_write(tmp_path, GOOD))
    assert sc.name == "good_case" and sc.targets[0].id == "V1" and sc.own_ship.speed_mps == 8.0
    assert [t.key for t in sc.thresholds] == ["mpd_m", "grounded"]


CASES = [
    # (id, yaml text, line, field, words in the message)
    ("yaml-syntax", _replace("  speed_mps: 8.0\n  goal_m", "  speed_mps: [8.0\n  goal_m"), 8, None, ["YAML syntax"]),
    ("unknown-top", _replace("port: open_sea", "prot: open_sea"), 3, "prot", ["unknown field", "did you mean 'port'"]),
    ("misspelt-own", _replace("  heading_deg: 0.0\n", "  heading: 0.0\n"), 6, "own_ship.heading",
     ["unknown field", "heading_deg"]),
    ("wrong-type", _replace("  speed_mps: 8.0\n  goal", "  speed_mps: fast\n  goal"), 7, "own_ship.speed_mps",
     ["must be a number"]),
    ("missing-required", _replace("duration_s: 600\n", ""), 1, "duration_s", ["missing required field"]),
    ("missing-nested", _replace("  goal_m: [0.0, 5000.0]\n", ""), 4, "own_ship.goal_m", ["missing required"]),
    ("negative-duration", _replace("duration_s: 600", "duration_s: -5"), 2, "duration_s", ["must be > 0"]),
    ("non-finite", _replace("  heading_deg: 0.0\n", "  heading_deg: .nan\n"), 6, "own_ship.heading_deg",
     ["must be a finite number"]),
    ("speed-above-max", _replace("  speed_mps: 8.0\n  goal", "  speed_mps: 40.0\n  goal"), 7,
     "own_ship.speed_mps", ["must be <="]),
    ("duplicate-target", _replace("expect:", "  - id: V1\n    position_m: [1, 1]\n    heading_deg: 0\n"
                                  "    speed_mps: 1\nexpect:"), 14, "targets[1].id", ["duplicate target id 'V1'"]),
    ("unknown-pi", _replace("  grounded: false", "  grounding: false"), 16, "expect.grounding",
     ["unknown field", "did you mean 'grounded'"]),
    ("bad-threshold-form", _replace("mpd_m: {min: 500}", "mpd_m: {minimum: 500}"), 15, "expect.mpd_m.minimum",
     ["unknown target 'minimum'", "did you mean 'min'", "{min: x}"]),
    ("bad-threshold-key", _replace("grounded: false", "rmse_speed_mps: {maximum: 1}"), 16,
     "expect.rmse_speed_mps.maximum", ["unknown field 'maximum'", "did you mean 'max'"]),
    ("bool-threshold-type", _replace("grounded: false", "grounded: {max: 1}"), 16, "expect.grounded",
     ["true or false"]),
    ("unknown-target-in-expect", _replace("mpd_m: {min: 500}", "mpd_m: {V9: {min: 500}}"), 15, "expect.mpd_m.V9",
     ["unknown target 'V9'"]),
    ("point-shape", _replace("  position_m: [0.0, 0.0]", "  position_m: [0.0]"), 5, "own_ship.position_m",
     ["[east_m, north_m]"]),
    ("unknown-model", _replace("own_ship:\n", "own_ship:\n  model: s176\n"), 5, "own_ship.model",
     ["unknown value 's176'", "s175"]),
    ("python-tag", _replace("name: good_case", "name: !!python/object/apply:os.system ['echo hi']"), 1, None,
     ["tags like !!python/object are rejected"]),
    ("not-a-mapping", "- just\n- a list\n", 1, None, ["must be a mapping"]),
    ("empty", "", None, None, ["empty"]),
    ("origin-required", _replace("port: open_sea", "port: los_angeles"), 1, "origin", ["missing required field 'origin'"]),
]


@pytest.mark.parametrize(("text", "line", "field", "words"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_names_file_line_field(tmp_path, text, line, field, words):
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    err = exc.value
    msg = str(err)
    assert err.file == str(path) and str(path) in msg
    assert err.line == line
    if line is not None:
        assert f"{path}:{line}:" in msg
    assert err.field == field
    if field:
        assert f"'{field}'" in msg
    for w in words:
        assert w in msg, msg


def _with_targets(n: int) -> str:
    rows = "".join(f"  - id: V{k}\n    position_m: [{100.0 * k}, 6000.0]\n    heading_deg: 180.0\n    speed_mps: 8.0\n"
                   for k in range(n))
    head, _, tail = GOOD.partition("targets:\n")
    return head + "targets:\n" + rows + tail[tail.index("expect:"):]


def test_target_count_is_bounded_with_a_clear_error(tmp_path):
    from pytest_mass.scenario.schema import MAX_TARGETS

    assert len(load_scenario(_write(tmp_path, _with_targets(MAX_TARGETS), "full.yaml")).targets) == MAX_TARGETS
    path = _write(tmp_path, _with_targets(MAX_TARGETS + 1))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert exc.value.field == "targets" and exc.value.line == 9 and exc.value.file == str(path)
    assert f"at most {MAX_TARGETS} target ships, got {MAX_TARGETS + 1}" in str(exc.value)


def test_unknown_weather_profile_lists_available(tmp_path):
    path = _write(tmp_path, _replace("port: open_sea", "port: open_sea\nweather: stormy"))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert exc.value.field == "weather" and exc.value.line == 4
    assert "unknown weather profile 'stormy'" in msg and "ideal" in msg and "severe" in msg


def test_unknown_radar_profile_suggests(tmp_path):
    path = _write(tmp_path, _replace("port: open_sea", "port: open_sea\nradar: nominl"))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert exc.value.field == "radar" and "did you mean 'nominal'" in str(exc.value)


def test_unknown_port_lists_available(tmp_path):
    path = _write(tmp_path, _replace("port: open_sea", "port: atlantis\norigin: {lat: 33.6, lon: -118.2}"))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert exc.value.field == "port" and "unknown port 'atlantis'" in str(exc.value) and "open_sea" in str(exc.value)


def test_profile_path_resolves_relative_to_scenario(tmp_path):
    (tmp_path / "profiles").mkdir()
    (tmp_path / "profiles" / "mine.yaml").write_text("name: mine\nrain_severity: 3\n", encoding="utf-8")
    path = _write(tmp_path, _replace("port: open_sea", "port: open_sea\nweather: profiles/mine.yaml"))
    sc = load_scenario(path)
    assert bind_profiles(sc)[0].name == "mine"


def test_mapping_input_and_error_without_file():
    import yaml

    sc = load_scenario(yaml.safe_load(GOOD))
    assert sc.name == "good_case"
    bad = yaml.safe_load(_replace("duration_s: 600", "duration_s: 0"))
    with pytest.raises(ScenarioError, match="<mapping>.*duration_s"):
        load_scenario(bad)


PORT_CASE = """\
name: port_case
duration_s: 600
port: {port}
origin: {{lat: {lat}, lon: {lon}}}
own_ship:
  position_m: [{e}, {n}]
  heading_deg: 0.0
  speed_mps: 5.0
  goal_m: [{ge}, {gn}]
"""


@pytest.mark.parametrize(("port", "lat", "lon", "pos", "words"), [
    # 60 km east of the Los Angeles origin: outside the port's bounds
    ("los_angeles", 33.62, -118.20, (60000.0, 0.0), ["outside port 'los_angeles'", "bounds lat"]),
    # 17 km north of the origin: the Long Beach shore, on land
    ("los_angeles", 33.62, -118.20, (0.0, 17000.0), ["on land"]),
    # Galveston Bay 400 m beside the Houston Ship Channel: 2.6-3.8 m deep, less than the 8.5 m draft
    ("houston", 29.4225, -94.824167, (360.0, 170.0), ["shallower than the draft"]),
], ids=["outside-bounds", "on-land", "too-shallow"])
def test_ship_positions_must_be_navigable(tmp_path, port, lat, lon, pos, words):
    text = PORT_CASE.format(port=port, lat=lat, lon=lon, e=pos[0], n=pos[1], ge=pos[0], gn=pos[1] + 10)
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert exc.value.field == "own_ship.position_m" and exc.value.line == 6
    for w in words:
        assert w in str(exc.value), str(exc.value)
