"""The pytest plugin end to end: collection, ids, options, gating, reporting, errors, determinism."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import pytest_mass_baseline.baseline  # noqa: F401
from _factories import hold_course_stack, short_scenario

import pytest_mass.loop.runner  # noqa: F401

# import the world before any in-process run: pytester drops modules first imported inside a run, and
# NumPy/SciPy extension modules cannot be imported twice in one process
import pytest_mass.record.compose  # noqa: F401


def scenario(name: str, *, mpd_min: float = 100.0, duration: float = 60.0, extra: str = "") -> str:
    return short_scenario(name, duration_s=duration, expect=f"  mpd_m: {{min: {mpd_min}}}\n  grounded: false\n",
                          extra=extra)


@pytest.fixture
def project(pytester: pytest.Pytester) -> pytest.Pytester:
    pytester.makeini("[pytest]\nmass_scenario_dirs = scenarios\n")
    (pytester.path / "scenarios").mkdir()
    for name in ("alpha", "bravo"):
        (pytester.path / "scenarios" / f"{name}.yaml").write_text(scenario(name), encoding="utf-8")
    return pytester


def _ids(result: pytest.RunResult) -> list[str]:
    return [line.strip() for line in result.outlines if "::" in line]


def test_collects_scenarios_with_weather_radar_ids(project):
    res = project.runpytest("--collect-only", "-q")
    assert _ids(res) == ["scenarios/alpha.yaml::alpha[ideal-nominal]", "scenarios/bravo.yaml::bravo[ideal-nominal]"]


def test_all_parametrizes_over_every_profile(project):
    res = project.runpytest("--collect-only", "-q", "--weather", "all", "--radar", "all", "-k", "alpha")
    ids = _ids(res)
    for w in ("ideal", "moderate", "severe"):
        for r in ("high_power", "nominal", "low_power"):
            assert f"scenarios/alpha.yaml::alpha[{w}-{r}]" in ids
    assert all("bravo" not in i for i in ids)


def test_k_and_weather_select_exactly_one_item(project):
    res = project.runpytest("--collect-only", "-q", "-k", "bravo", "--weather", "severe")
    assert _ids(res) == ["scenarios/bravo.yaml::bravo[severe-nominal]"]
    res = project.runpytest("--collect-only", "-q", "--radar", "low_power", "-k", "alpha")
    assert _ids(res) == ["scenarios/alpha.yaml::alpha[ideal-low_power]"]


def test_profile_path_option(project):
    (project.path / "my_wx.yaml").write_text("name: my_wx\nrain_severity: 2\n", encoding="utf-8")
    res = project.runpytest("--collect-only", "-q", "--weather", "my_wx.yaml", "-k", "alpha")
    assert _ids(res) == ["scenarios/alpha.yaml::alpha[my_wx-nominal]"]


def test_unknown_weather_option_is_a_usage_error(project):
    res = project.runpytest("--collect-only", "-q", "--weather", "stormy")
    assert res.ret == pytest.ExitCode.USAGE_ERROR
    assert "stormy" in res.stderr.str() and "ideal" in res.stderr.str()


def test_other_yaml_is_never_collected_but_explicit_files_are(project):
    (project.path / "ci.yaml").write_text(scenario("cifile"), encoding="utf-8")
    (project.path / "other").mkdir()
    (project.path / "other" / "extra.yaml").write_text(scenario("extra"), encoding="utf-8")
    res = project.runpytest("--collect-only", "-q")
    assert not any("cifile" in i or "extra" in i for i in _ids(res))
    res = project.runpytest("--collect-only", "-q", "other/extra.yaml")
    assert _ids(res) == ["other/extra.yaml::extra[ideal-nominal]"]


def test_run_passes_and_reports(project, tmp_path):
    report = tmp_path / "report.jsonl"
    junit = tmp_path / "junit.xml"
    merged = tmp_path / "session.rrd"
    res = project.runpytest(f"--mass-report={report}", f"--junitxml={junit}", "--rrd-dir", str(tmp_path / "rrd"),
                            f"--mass-merge={merged}")
    res.assert_outcomes(passed=2)
    from pytest_mass.record.files import read_entity_rows

    assert merged.exists() and "/world/own_ship" in read_entity_rows(merged)
    assert "pytest-mass: key PIs" in res.stdout.str()
    rows = [json.loads(line) for line in report.read_text().splitlines()]
    assert [r["id"] for r in rows] == ["alpha[ideal-nominal]", "bravo[ideal-nominal]"] and rows[0]["passed"] is True
    assert {"mpd_m", "mpd_m.V1", "rmse_speed_mps", "grounded", "ca_chatter"} <= set(rows[0]["pis"])
    assert Path(rows[0]["rrd"]).exists() and Path(rows[0]["rrd"]).name.startswith("alpha-ideal-nominal-")
    case = next(c for c in ET.parse(junit).iter("testcase") if c.get("name") == "alpha[ideal-nominal]")
    props = {p.get("name"): p.get("value") for p in case.iter("property")}
    assert float(props["pi.mpd_m.V1"]) == pytest.approx(rows[0]["pis"]["mpd_m.V1"])
    assert props["pi.grounded"] == "false"  # typed spellings (docs/REPORTS.md)


def test_threshold_violation_fails_with_table_and_no_traceback(project, tmp_path):
    (project.path / "scenarios" / "charlie.yaml").write_text(scenario("charlie", mpd_min=1e6), encoding="utf-8")
    res = project.runpytest("-k", "charlie", "--rrd-dir", str(tmp_path / "rrd"))
    res.assert_outcomes(failed=1)
    out = res.stdout.str()
    assert "violated 1 threshold" in out
    assert "mpd_m" in out and ">= 1e+06" in out and "FAIL" in out and "verdict" in out
    assert "charlie-ideal-nominal-" in out and ".rrd" in out
    assert "Traceback" not in out and "runner.py" not in out


def test_bad_scenario_is_a_clean_collection_error_of_that_file_only(project):
    (project.path / "scenarios" / "broken.yaml").write_text(
        scenario("broken").replace("  speed_mps: 8.0\n  goal_m", "  sped_mps: 8.0\n  goal_m"), encoding="utf-8")
    res = project.runpytest("--no-rrd")
    res.assert_outcomes(passed=2, errors=1)
    out = res.stdout.str()
    assert "broken.yaml:7: scenario error: field 'own_ship.sped_mps'" in out
    assert "did you mean 'speed_mps'" in out
    assert "Traceback" not in out and "INTERNALERROR" not in out


def test_duplicate_scenario_names_are_an_error(project):
    (project.path / "scenarios" / "copy.yaml").write_text(scenario("alpha"), encoding="utf-8")
    res = project.runpytest("--collect-only", "-q")
    assert "scenario name 'alpha' is already used" in res.stdout.str()


def test_yaml_markers_obey_strict_markers(project):
    (project.path / "scenarios" / "delta.yaml").write_text(scenario("delta", extra="markers: [harbour]\n"),
                                                           encoding="utf-8")
    # an unregistered marker (a typo passes nothing): a collection error naming file:line:field
    res = project.runpytest("--collect-only", "-q", "--strict-markers")
    out = res.stdout.str()
    assert "delta.yaml:17: scenario error: field 'markers[0]': marker 'harbour' is not registered" in out, out
    assert "alpha.yaml::alpha" in out  # the other scenarios are still collected
    # registered in the ini like any marker: selectable with -m
    project.makeini("[pytest]\nmass_scenario_dirs = scenarios\nmarkers =\n    harbour: harbour cases\n")
    res = project.runpytest("--collect-only", "-q", "--strict-markers", "-m", "harbour")
    assert _ids(res) == ["scenarios/delta.yaml::delta[ideal-nominal]"]


def test_gate_markers_are_reported_and_refused_under_mass_strict(project):
    (project.path / "scenarios" / "gated.yaml").write_text(
        scenario("gated", mpd_min=1e6, extra="markers: [xfail]\n"), encoding="utf-8")
    res = project.runpytest("--no-rrd", "-k", "gated", "-p", "no:cacheprovider")
    assert res.ret == 0  # the violated threshold is an xfail: the gate is off ...
    out = res.stdout.str()
    assert "pytest-mass: scenarios that switch off their own gate" in out  # ... and the summary says so
    assert "scenarios/gated.yaml::gated[ideal-nominal]: markers [xfail] -> xfailed" in out
    for args in (["--mass-strict"], ["-o", "mass_strict=true"]):
        res = project.runpytest("--no-rrd", "-p", "no:cacheprovider", *args)
        out = res.stdout.str()
        assert res.ret == pytest.ExitCode.TESTS_FAILED
        assert ("gated.yaml:17: scenario error: field 'markers[0]': 'xfail' would switch off this scenario's "
                "own gate") in out, out
        res.assert_outcomes(passed=2, errors=1)


def test_unwritable_rrd_dir_is_a_usage_error(project):
    blocker = project.path / "file_not_dir"
    blocker.write_text("x")
    res = project.runpytest("--rrd-dir", str(blocker / "sub"), "-k", "alpha")
    assert res.ret == pytest.ExitCode.USAGE_ERROR
    assert "--rrd-dir" in res.stderr.str() and "--no-rrd" in res.stderr.str()


def test_custom_stack_option(project):
    (project.path / "my_stack.py").write_text(hold_course_stack("HoldCourse", shaft_rpm=0.0), encoding="utf-8")
    res = project.runpytest("-k", "alpha", "--no-rrd", "--mass-stack", "my_stack:HoldCourse", "-p", "no:cacheprovider")
    res.assert_outcomes(passed=1)
    bad = project.runpytest("-k", "alpha", "--no-rrd", "--mass-stack", "my_stack:Nope")
    assert bad.ret == pytest.ExitCode.USAGE_ERROR  # once, at start-up (tests/test_contracts.py has more)
    assert "cannot load stack 'my_stack:Nope'" in bad.stderr.str()


def _report_rows(pytester: pytest.Pytester, report: Path, *args: str) -> dict:
    res = pytester.runpytest_subprocess("--no-rrd", f"--mass-report={report}", *args)
    assert res.ret == 0, res.stdout.str()
    return {r["id"]: (r["seed"], r["pis"]) for r in map(json.loads, report.read_text().splitlines())}


def test_deterministic_serially_and_under_xdist(project, tmp_path):
    one = _report_rows(project, tmp_path / "a.jsonl", "--weather", "severe")
    two = _report_rows(project, tmp_path / "b.jsonl", "--weather", "severe")
    par = _report_rows(project, tmp_path / "c.jsonl", "--weather", "severe", "-n", "2")
    assert one == two == par
    assert set(one) == {"alpha[severe-nominal]", "bravo[severe-nominal]"}
    seeds = {s for s, _ in one.values()}
    assert len(seeds) == 1  # alpha and bravo differ only in name: one seed, identical PIs
    assert one["alpha[severe-nominal]"] == one["bravo[severe-nominal]"]
    other = _report_rows(project, tmp_path / "d.jsonl", "--weather", "severe", "--mass-seed", "99")
    assert {s for s, _ in other.values()}.isdisjoint(seeds)


def test_main_job_selects_exactly_one_item_in_this_repo():
    """README's main job: `pytest -k imazu_12 --weather severe` selects the one IMAZU item, nothing else."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-k", "imazu_12", "--weather",
                          "severe", "-p", "no:cacheprovider"], cwd=root, capture_output=True, text=True, timeout=300)
    ids = [ln for ln in out.stdout.splitlines() if "::" in ln]
    assert ids == ["scenarios/imazu/imazu_12.yaml::imazu_12[severe-nominal]"], out.stdout + out.stderr


# ---------------------------------------------------------------------------------------------
# issue 13: path-valued options, the data search order, --mass-list, --mass-suite


def _scenario_part(ids: list[str]) -> list[str]:
    return [i.split("[")[0] for i in ids]


@pytest.mark.parametrize("option", ["--rrd-dir", "--mass-report", "--mass-merge", "--weather", "--radar"])
def test_path_options_never_change_what_is_collected(project, option):
    """`--opt PATH` (space-separated) with a new and then an existing PATH outside the project collects
    what the project collects without it (pytest decides its rootdir before plugin options are known)."""
    base = _ids(project.runpytest("--collect-only", "-q", "-p", "no:cacheprovider"))
    assert len(base) == 2
    out = project.path.parent / f"outside-{project.path.name}"
    path = {"--rrd-dir": out / "rrd", "--mass-report": out / "r.jsonl", "--mass-merge": out / "all.rrd",
            "--weather": out / "wx.yaml", "--radar": out / "rx.yaml"}[option]
    out.mkdir(exist_ok=True)
    if option == "--weather":
        path.write_text("name: wx\nrain_severity: 3\n", encoding="utf-8")
    if option == "--radar":
        path.write_text((Path(__file__).resolve().parents[1] / "radar_profiles" / "nominal.yaml")
                        .read_text(encoding="utf-8").replace("name: nominal", "name: rx"), encoding="utf-8")
    runs = []
    for _ in range(2):  # the first run may create the path; the second finds it existing
        runs.append(_ids(project.runpytest("--collect-only", "-q", "-p", "no:cacheprovider", option, str(path))))
        if option == "--rrd-dir":
            assert path.is_dir()
        elif not path.exists():
            path.write_bytes(b"")  # as a finished run leaves its report or merged recording
    assert runs[0] == runs[1]
    assert _scenario_part(runs[1]) == _scenario_part(base)
    if option in ("--weather", "--radar"):
        assert all(("[wx-" if option == "--weather" else "-rx]") in i for i in runs[1])


def test_the_rootdir_fix_is_what_makes_path_options_safe(project, monkeypatch):
    """Control for the test above: without startup.fix_rootdir an existing --rrd-dir outside the project
    becomes a rootdir candidate and the project's ini (and its scenarios) are lost."""
    from pytest_mass import startup

    out = project.path.parent / f"outside-{project.path.name}" / "rrd"
    out.mkdir(parents=True)
    monkeypatch.setattr(startup, "fix_rootdir", lambda config, args: False)
    assert _ids(project.runpytest("--collect-only", "-q", "-p", "no:cacheprovider", "--rrd-dir", str(out))) == []


def test_a_pytest_whose_start_up_differs_gets_a_warning_not_silence(project, monkeypatch):
    """If pytest's internals change (the fix follows pytest 9), the user is told how to write path options."""
    import _pytest.config.findpaths as findpaths

    def changed(**kwargs):
        raise TypeError("determine_setup() got an unexpected keyword argument 'invocation_dir'")

    monkeypatch.setattr(findpaths, "determine_setup", changed)
    res = project.runpytest("--collect-only", "-q", "-p", "no:cacheprovider", "--rrd-dir=out")
    assert "could not re-check the rootdir" in res.stdout.str() and "--rrd-dir=out" in res.stdout.str()


def test_user_profiles_override_builtins_and_mass_list_says_where(project):
    wx = project.path / "weather_profiles"
    wx.mkdir()
    (wx / "moderate.yaml").write_text("name: moderate\nrain_severity: 1\n", encoding="utf-8")
    (wx / "squall.yaml").write_text("name: squall\nrain_severity: 9\n", encoding="utf-8")
    res = project.runpytest("--mass-list", "-p", "no:cacheprovider")
    assert res.ret == 0
    out = res.stdout.str()
    lines = [ln.split() for ln in out.splitlines() if ln.startswith("  ")]
    rows = [(r[0], r[1], Path(r[2]).parent.name) for r in lines if len(r) >= 3 and r[2].endswith(".yaml")]
    assert ("squall", "project", "weather_profiles") in rows
    assert rows.index(("moderate", "project", "weather_profiles")) < [r[:2] for r in rows].index(
        ("moderate", "built-in"))
    assert "shadowed by the project one" in out
    assert any(r[:2] == ["imazu", "built-in"] for r in lines) and "(22 scenarios)" in out
    assert "los_angeles" in out and "houston" in out and "nominal" in out
    assert "passed" not in out and "collected" not in out  # nothing ran
    # --weather all: the project's moderate replaces the built-in one, squall is added
    ids = _ids(project.runpytest("--collect-only", "-q", "--weather", "all", "-k", "alpha", "-p", "no:cacheprovider"))
    assert sorted(ids) == [f"scenarios/alpha.yaml::alpha[{w}-nominal]" for w in ("ideal", "moderate", "severe",
                                                                                   "squall")]
    from pytest_mass.scenario import locations
    from pytest_mass.world.weather import WEATHER

    locations.configure({"weather_profiles": [wx]})
    try:
        assert WEATHER.load("moderate").rain_mm_h == pytest.approx(10.0)  # the user's, not the built-in 50
    finally:
        locations.reset()


def test_two_profiles_with_one_name_in_one_folder_are_a_usage_error(project):
    wx = project.path / "weather_profiles"
    wx.mkdir()
    for stem in ("storm_a", "storm_b"):
        (wx / f"{stem}.yaml").write_text("name: storm\nrain_severity: 8\n", encoding="utf-8")
    for args in (["--weather", "all"], ["--weather", "storm"]):
        res = project.runpytest("--collect-only", "-q", *args, "-p", "no:cacheprovider")
        assert res.ret == pytest.ExitCode.USAGE_ERROR
        err = res.stderr.str()
        assert "2 weather profiles are named 'storm'" in err and "storm_a.yaml" in err and "storm_b.yaml" in err


def test_mass_suite_collects_the_builtin_suites(project):
    imazu = _ids(project.runpytest("--mass-suite", "imazu", "--collect-only", "-q", "-p", "no:cacheprovider"))
    assert len(imazu) == 22 and all("imazu_" in i and i.endswith("[ideal-nominal]") for i in imazu)
    assert not any("alpha" in i for i in imazu)  # without path arguments only the suites
    both = _ids(project.runpytest("--mass-suite", "imazu", "--mass-suite", "ports", "--collect-only", "-q",
                                  "-p", "no:cacheprovider"))
    assert len(both) == 25 and any("la_study" in i for i in both)
    builtin = Path(__file__).resolve().parents[1] / "scenarios"  # every sub-folder with scenarios is a suite
    n_all = sum(len(list(d.glob("*.yaml"))) for d in builtin.iterdir() if d.is_dir())
    assert len(_ids(project.runpytest("--mass-suite", "all", "--collect-only", "-q", "-p", "no:cacheprovider"))) == n_all
    plus = _ids(project.runpytest("scenarios", "--mass-suite", "ports", "--collect-only", "-q", "-p", "no:cacheprovider"))
    assert len(plus) == 5  # after the paths named
    bad = project.runpytest("--mass-suite", "imazoo", "--collect-only", "-p", "no:cacheprovider")
    assert bad.ret == pytest.ExitCode.USAGE_ERROR and "did you mean 'imazu'" in bad.stderr.str()


def test_many_files_named_on_the_command_line(project):
    """Issue 14 #7: the explicit arguments are resolved once per session (not once per file offered)."""
    for i in range(40):
        (project.path / "scenarios" / f"many_{i:02d}.yaml").write_text(scenario(f"many_{i:02d}"), encoding="utf-8")
    files = [f"scenarios/many_{i:02d}.yaml" for i in range(40)]
    ids = _ids(project.runpytest("--collect-only", "-q", "-p", "no:cacheprovider", *files))
    assert ids == [f"{f}::many_{i:02d}[ideal-nominal]" for i, f in enumerate(files)]


def test_session_objects_are_frozen_for_the_cycle_collector(project):
    """A session that runs scenario items freezes its long-lived heap (plugin._FrozenHeap): after collection,
    and again after the first item, so full collections skip the modules, items and loaded kernels."""
    project.makeconftest(
        "import gc\nseen = []\n"
        "def pytest_runtest_call(item):\n    seen.append(gc.get_freeze_count())\n"
        "def pytest_sessionfinish(session):\n"
        "    open('freeze_counts.txt', 'w').write(' '.join(map(str, seen)))\n")
    project.runpytest("--no-rrd").assert_outcomes(passed=2)
    first, second = map(int, (project.path / "freeze_counts.txt").read_text().split())
    assert 0 < first < second
