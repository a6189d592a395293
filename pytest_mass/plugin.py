"""The pytest plugin: YAML scenarios collected as items, run in closed loop, gated on PI thresholds.

Registered through the ``pytest11`` entry point (no conftest needed). A YAML file is a scenario
when it lies under a configured scenario folder (ini ``mass_scenario_dirs``, default
``scenarios``) or is named on the command line; each scenario becomes one item per (weather,
radar) pair, with the id ``<name>[<weather>-<radar>]``. Structure after Tavern's YAML items
(``tavern/_core/pytest/file.py``, ``item.py``).

Start-up (:mod:`pytest_mass.startup`): the rootdir is re-checked with every option known (so
``--rrd-dir DIR`` never picks the rootdir), the data folders are registered, ``--mass-suite`` adds
the built-in suites, ``--mass-stack`` is checked once. Conventions: pytest's collection-error
behaviour is unchanged for other tests, but a bad *scenario* file never stops the others (its
collection error is counted at the end of the session); scenario ``markers:`` obey
``--strict-markers``; ``markers: [skip|skipif|xfail]`` switch off a scenario's own gate and are
listed in the terminal summary, or refused under ``--mass-strict``.
"""

from __future__ import annotations

import gc
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

from pytest_mass import startup
from pytest_mass.errors import MassError, ScenarioError
from pytest_mass.report.session import MassSession
from pytest_mass.scenario import locations as _paths

if TYPE_CHECKING:
    from pytest_mass.result import RunResult
    from pytest_mass.scenario.schema import Scenario
    from pytest_mass.sensors.radar_profile import RadarProfile
    from pytest_mass.world.weather import Weather

RRD_DEFAULT = "mass-rrd"
_NAMES = pytest.StashKey[dict]()
_PROFILES = pytest.StashKey[dict]()
_COLLECT = pytest.StashKey[tuple]()  # (explicit scenario files, scenario folder prefixes): once per session
_OUTER_DIRS = pytest.StashKey[dict]()  # the data folders before this session (restored at unconfigure)
_OUTER_CACHE = pytest.StashKey[object]()  # the cache root before this session (restored at unconfigure)
GATE_MARKERS = ("skip", "skipif", "xfail")
DEPENDENCY_WARNINGS = (
    # rasterio >= 1.4 multiplies affine transforms with the `*` operator affine 3 deprecates
    "ignore:Use `@` matmul:PendingDeprecationWarning",
    # antlr4 (rtamt's STL parser) imports typing.io
    "ignore:typing.io is deprecated:DeprecationWarning",
)
"""Filters the plugin registers for warnings that its dependencies raise inside a run (not the user's code)."""


def pytest_addoption(parser: pytest.Parser) -> None:
    g = parser.getgroup("mass", "pytest-mass: maritime autonomy scenarios")
    g.addoption("--weather", metavar="NAME|PATH|all", default=None,
                help="weather profile for every scenario: a name under weather_profiles/, a path to a "
                     "profile file, or 'all' to run each scenario under every profile found "
                     "(default: each scenario's own 'weather').")
    g.addoption("--radar", metavar="NAME|PATH|all", default=None,
                help="radar profile for every scenario: a name under radar_profiles/, a path, or 'all' "
                     "(default: each scenario's own 'radar').")
    g.addoption("--mass-seed", metavar="N", type=int, default=None,
                help="base seed for every item (default: the scenario's 'seed'); each item's seed is "
                     "BLAKE2b of it and of what is simulated (never of names).")
    g.addoption("--rrd-dir", metavar="DIR", default=RRD_DEFAULT,
                help=f"folder for the Rerun recordings, one .rrd per item (default: {RRD_DEFAULT}/).")
    g.addoption("--no-rrd", action="store_true", default=False, help="do not write Rerun recordings.")
    g.addoption("--mass-stack", metavar="MODULE:ATTR", default=None,
                help="the autonomy stack under test: a class or zero-argument factory implementing "
                     "pytest_mass.interfaces.Stack (default: pytest_mass_baseline.baseline:BaselineStack).")
    g.addoption("--mass-report", metavar="PATH", default=None,
                help="write a JSON-lines report, one line per item: id, weather, radar, seed, every PI, "
                     "pass/fail, wall time and .rrd path.")
    g.addoption("--mass-merge", metavar="PATH", default=None,
                help="also write one merged .rrd holding every item of the session.")
    g.addoption("--mass-spawn", action="store_true", default=False,
                help="start a Rerun viewer (port 9876, unless one listens there) and stream every run to "
                     "it when the run ends, with the same entities as its .rrd file.")
    g.addoption("--mass-connect", metavar="URL", default=None,
                help="stream every run, when it ends, to a running Rerun viewer or server: a port (9876), "
                     "host:port or rerun+http://HOST:PORT/proxy (start one with `rerun` or "
                     "`rerun --serve-grpc`).")
    g.addoption("--mass-suite", metavar="NAME", action="append", default=[],
                help="also collect a suite of scenarios: imazu (the 22 IMAZU cases), ports (the port "
                     "cases) or all; a project's scenarios/NAME/ overrides the built-in one. Repeatable. "
                     "Without path arguments only the suites are collected.")
    g.addoption("--mass-list", action="store_true", default=False,
                help="list every weather profile, radar profile, port and suite and where it comes from "
                     "(search order: the project's folders next to the ini file, then the built-ins), "
                     "then exit.")
    g.addoption("--mass-timeout", metavar="SECONDS", type=float, default=None,
                help="wall-clock limit of one item's run (default: ini mass_timeout_s, 600); a hung stack "
                     "fails its item with the partial recording and the session goes on. 0: no limit.")
    g.addoption("--mass-strict", action="store_true", default=None,
                help="CI switch (ini mass_strict): a scenario may not switch off its own gate with "
                     "markers: [skip|skipif|xfail] (a collection error naming file:line:field).")
    parser.addini("mass_scenario_dirs", type="paths", default=[],
                  help="folders whose YAML files are scenarios (default: scenarios/ next to the ini file); "
                       "their sub-folders are suites for --mass-suite.")
    for kind, what in (("weather_profiles", "weather profile"), ("radar_profiles", "radar profile"),
                       ("ports", "port package")):
        parser.addini(startup.DIR_OPTIONS[kind], type="paths", default=[],
                      help=f"the project's {what} folders, searched before the built-ins "
                           f"(default: {kind}/ next to the ini file).")
    parser.addini("mass_timeout_s", default="600", help="wall-clock limit of one item's run in seconds "
                  "(default 600; 0: no limit); --mass-timeout overrides it.")
    parser.addini("mass_strict", type="bool", default=False,
                  help="refuse scenarios that switch off their own gate (see --mass-strict).")


@pytest.hookimpl(tryfirst=True)
def pytest_load_initial_conftests(early_config: pytest.Config, parser: pytest.Parser, args: list[str]) -> None:
    # pytest chose the rootdir before these options were known: `--rrd-dir DIR` must not decide it
    startup.fix_rootdir(early_config, args)


def pytest_cmdline_main(config: pytest.Config) -> int | None:
    if config.getoption("mass_list"):
        print(startup.mass_list(config))
        return 0
    return None


def _profile_refs(config: pytest.Config, kind: str) -> list[Any] | None:
    """Resolve --weather/--radar into loaded profiles (None: use each scenario's own)."""
    value = config.getoption(kind)
    if value is None:
        return None
    from pytest_mass.loop.bind import PROFILE_KINDS

    profile_kind = PROFILE_KINDS[kind]
    names = profile_kind.available() if value == "all" else [value]
    try:
        return [profile_kind.load(n) for n in names]
    except MassError as exc:
        raise pytest.UsageError(f"--{kind} {value}: {exc}") from None  # names the profile's file, line and field


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "mass: a pytest-mass scenario item")
    for line in DEPENDENCY_WARNINGS:
        config.addinivalue_line("filterwarnings", line)
    config.stash[_OUTER_DIRS] = _paths.configure(startup.project_dirs(config))
    config.stash[_OUTER_CACHE] = _paths.set_cache_root(_cache_root(config))
    config.stash[_NAMES] = {}
    config.pluginmanager.register(_ScenarioCollectErrors(), "mass-scenario-collect-errors")
    config.pluginmanager.register(_FrozenHeap(), "mass-frozen-heap")
    suites = startup.suite_dirs(config.getoption("mass_suite"))
    if suites:  # like naming the folders on the command line: alone, or after the paths given
        named = config.args if config.args_source == pytest.Config.ArgsSource.ARGS else []
        config.args = [*named, *(str(d) for d in suites if str(d) not in named)]
    config.stash[_COLLECT] = (_explicit_args(config), _folder_prefixes([*_scenario_dirs(config), *suites]))
    # --weather/--radar are resolved once, so a bad value is one usage error, not one per file
    config.stash[_PROFILES] = {kind: _profile_refs(config, kind) for kind in ("weather", "radar")}
    if config.getoption("mass_stack"):
        for root in (config.invocation_params.dir, config.rootpath):  # `--mass-stack mymodule:MyStack`
            if str(root) not in sys.path:
                sys.path.insert(0, str(root))
        if not hasattr(config, "workerinput"):
            startup.check_stack_option(config)  # one usage error (exit 4) before any item runs
    if not hasattr(config, "workerinput"):
        config.pluginmanager.register(MassSession(config), "mass-session")
        _check_live(config)  # --mass-spawn / --mass-connect: one usage error before any item runs
    if config.pluginmanager.hasplugin("html") and config.getoption("htmlpath", None):
        from pytest_mass.report.html import MassHtml  # each item's PI table and recording in its extras

        config.pluginmanager.register(MassHtml(), "mass-html")
    if not config.getoption("no_rrd") and not hasattr(config, "workerinput"):
        rrd_dir = Path(config.getoption("rrd_dir"))
        try:
            rrd_dir.mkdir(parents=True, exist_ok=True)
            probe = rrd_dir / f".write-test-{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise pytest.UsageError(f"--rrd-dir {rrd_dir}: not writable ({exc.strerror or exc}); "
                                    "pass a writable folder or --no-rrd") from None


def _cache_root(config: pytest.Config) -> Path | None:
    """pytest's cache folder for derived data (merged port rasters); None under -p no:cacheprovider
    or when it cannot be created (nothing is cached then)."""
    cache = getattr(config, "cache", None)
    if cache is None:
        return None
    try:
        return Path(cache.mkdir("pytest-mass"))
    except OSError:
        return None


def _live_url(config: pytest.Config) -> str | None:
    """The live sink of --mass-connect / --mass-spawn (None: none)."""
    from pytest_mass.record.live import DEFAULT_PORT, normalise_url

    url = config.getoption("mass_connect")
    if url is not None:
        return normalise_url(url)
    return f"rerun+http://127.0.0.1:{DEFAULT_PORT}/proxy" if config.getoption("mass_spawn") else None


def _check_live(config: pytest.Config) -> None:
    from pytest_mass.record.live import check_reachable, spawn_viewer

    try:
        if config.getoption("mass_connect") is not None:
            check_reachable(config.getoption("mass_connect"))
        elif config.getoption("mass_spawn"):
            spawn_viewer()
    except (ValueError, ConnectionError) as exc:
        opt = "--mass-connect" if config.getoption("mass_connect") is not None else "--mass-spawn"
        raise pytest.UsageError(f"{opt}: {exc}") from None


def pytest_unconfigure(config: pytest.Config) -> None:
    _paths.reset(config.stash.get(_OUTER_DIRS, None))
    if _OUTER_CACHE in config.stash:
        _paths.set_cache_root(config.stash[_OUTER_CACHE])  # type: ignore[arg-type]


def _scenario_dirs(config: pytest.Config) -> list[Path]:
    return startup.project_dirs(config)["scenarios"]


def _explicit_args(config: pytest.Config) -> set[str]:
    """The YAML files named on the command line, as absolute and as resolved path strings."""
    out = set()
    for arg in config.args:
        p = Path(arg.split("::")[0])
        if p.suffix in (".yaml", ".yml"):
            full = config.invocation_params.dir / p
            out.update((os.path.abspath(full), str(full.resolve())))
    return out


def _folder_prefixes(folders: list[Path]) -> tuple[str, ...]:
    return tuple({f"{form}{os.sep}" for d in folders for form in (os.path.abspath(d), d.resolve())})


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> pytest.Collector | None:
    # called once per file *per command-line argument* (pytest walks the folder again for each one),
    # so the test is two string lookups against sets made once per session (issue 14 #7)
    if file_path.suffix not in (".yaml", ".yml"):
        return None
    explicit, prefixes = parent.config.stash[_COLLECT]
    text = str(file_path)
    if text not in explicit and not text.startswith(prefixes):
        text = str(file_path.resolve())  # a symlinked file or folder
        if text not in explicit and not text.startswith(prefixes):
            return None
    if file_path.name.startswith(("_", ".")) or file_path.name.lower() in ("readme.yaml",):
        return None
    return ScenarioFile.from_parent(parent, path=file_path)


def _scenario_marks(config: pytest.Config, sc: Scenario) -> tuple[list[pytest.MarkDecorator], list[str]]:
    """The scenario's markers (registered ones only under --strict-markers) and those that switch
    off its own gate (refused under --mass-strict); errors name file:line:field."""
    strict = config.getoption("mass_strict")
    strict = config.getini("mass_strict") if strict is None else strict
    marks, gate_off = [], []
    for j, m in enumerate(sc.markers):
        where = {"file": sc.source, "line": sc.line_of(f"markers[{j}]"), "field": f"markers[{j}]"}
        if m in GATE_MARKERS:
            if strict:
                raise ScenarioError(f"'{m}' would switch off this scenario's own gate (its thresholds); refused "
                                "under --mass-strict (ini mass_strict): remove the marker, or deselect the "
                                "scenario on the command line (-k, -m, --deselect)", **where)
            gate_off.append(m)
        try:
            marks.append(getattr(pytest.mark, m))
        except pytest.fail.Exception as exc:
            raise ScenarioError(f"marker '{m}' is not registered ({exc.msg}); register it under `markers` in "
                            "the ini file, or remove it (strict markers are on)", **where) from None
    return marks, gate_off


class ScenarioFile(pytest.File):
    """One scenario YAML file: yields one item per (weather, radar) pair."""

    def collect(self):
        from pytest_mass.loop.bind import bind_profiles, load_scenario

        sc = load_scenario(self.path)
        names = self.config.stash[_NAMES]
        if sc.name in names and names[sc.name] != self.path:
            raise MassError(f"scenario name '{sc.name}' is already used by {names[sc.name]}; names must be "
                            "unique across the session", file=self.path, line=sc.line_of("name"), field="name")
        names[sc.name] = self.path
        marks, gate_off = _scenario_marks(self.config, sc)
        profiles = self.config.stash[_PROFILES]
        weathers = profiles["weather"] or [None]
        radars = profiles["radar"] or [None]
        for w in weathers:
            for r in radars:
                wp, rp = bind_profiles(sc, w, r)
                item = ScenarioItem.from_parent(self, name=f"{sc.name}[{wp.name}-{rp.name}]",
                                                scenario=sc, weather=wp, radar=rp)
                item.add_marker("mass")
                for m in marks:
                    item.add_marker(m)
                if gate_off:  # listed in the terminal summary (and the JUnit properties)
                    item.user_properties.append(("mass.gate_off", ",".join(gate_off)))
                yield item

    def repr_failure(self, excinfo):  # type: ignore[override]
        if isinstance(excinfo.value, MassError):
            return str(excinfo.value)
        return super().repr_failure(excinfo)


class ScenarioFailure(Exception):
    """An item violated one or more PI thresholds."""

    def __init__(self, result: RunResult) -> None:
        self.result = result
        super().__init__("; ".join(result.violations))


class ScenarioItem(pytest.Item):
    """One scenario under one weather and one radar profile."""

    def __init__(self, *, scenario: Scenario, weather: Weather, radar: RadarProfile, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.scenario = scenario
        self.weather = weather
        self.radar = radar
        self.result: RunResult | None = None

    def runtest(self) -> None:
        from pytest_mass.api import run

        cfg = self.config
        rrd_path = None
        if not cfg.getoption("no_rrd"):
            from pytest_mass.record.files import recording_path

            rrd_path = recording_path(Path(cfg.getoption("rrd_dir")), self.name)
        self.result = run(self.scenario, weather=self.weather, radar=self.radar, rrd_path=rrd_path,
                          stack=cfg.getoption("mass_stack"), item_id=self.name,
                          base_seed=cfg.getoption("mass_seed"), timeout_s=_timeout_s(cfg),
                          live_url=_live_url(cfg))
        self.user_properties.extend(self.result.junit_properties())  # typed spellings, docs/REPORTS.md
        if not self.result.passed:
            raise ScenarioFailure(self.result)

    def repr_failure(self, excinfo, style=None):  # type: ignore[override]
        exc = excinfo.value
        if isinstance(exc, ScenarioFailure):
            res = exc.result
            # first line = the -rf short summary: the violated PIs first (mpd_m 995.3 < 3000; ...)
            text = [str(exc), f"scenario {self.name} violated {len(res.violations)} threshold(s) "
                    f"(seed {res.seed}, {res.wall_time_s:.2f} s wall):", "", res.table(), ""]
            text.append(f"recording: {res.rrd_path}" if res.rrd_path else "recording: (disabled by --no-rrd)")
            return "\n".join(text)
        from pytest_mass.loop.runner import RunTimeout, StackContractError

        if isinstance(exc, MassError):
            return str(exc)
        if isinstance(exc, StackContractError | RunTimeout):  # one line, plus where the partial recording is
            return "\n".join([str(exc), *getattr(exc, "__notes__", [])])
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self):
        return self.path, 0, f"scenario {self.name}"


def _timeout_s(config: pytest.Config) -> float | None:
    value = config.getoption("mass_timeout")
    if value is None:
        try:
            value = float(config.getini("mass_timeout_s"))
        except ValueError:
            raise pytest.UsageError(f"ini mass_timeout_s: not a number of seconds: "
                                    f"{config.getini('mass_timeout_s')!r}") from None
    return value if value > 0 else None


class _ScenarioCollectErrors:
    """A bad scenario file fails its own collection but does not stop the session: its error is taken
    out of pytest's collection-error count (which aborts the run) and put back after the run, so the
    exit code still says it failed. Other files keep pytest's behaviour (no --continue-on-collection-errors)."""

    def __init__(self) -> None:
        self.session: pytest.Session | None = None
        self.deferred = 0

    def pytest_sessionstart(self, session: pytest.Session) -> None:
        self.session = session

    @pytest.hookimpl(trylast=True)
    def pytest_collectreport(self, report: pytest.CollectReport) -> None:
        if report.failed and getattr(report, "mass_scenario_error", False) and self.session is not None:
            self.session.testsfailed -= 1
            self.deferred += 1

    @pytest.hookimpl(wrapper=True)
    def pytest_runtestloop(self, session: pytest.Session):
        try:
            return (yield)
        finally:
            session.testsfailed += self.deferred
            self.deferred = 0


class _FrozenHeap:
    """The cycle collector's policy of a process that runs scenario items: the objects that live for the
    whole session (imported modules, collected items, then what the first item loads: numba's kernels,
    rerun, the profiles) are frozen (``gc.freeze``), so that the collector's full collections no longer
    traverse them. A full collection of such a process visits ~180,000 objects and took ~0.13 s; it ran
    every few items, and within a 100-target run once (the track samples). Objects made after a freeze
    are collected as always; cyclic garbage that existed at a freeze is kept until the session ends."""

    def __init__(self) -> None:
        self.frozen = 0

    def pytest_collection_finish(self, session: pytest.Session) -> None:
        if any(isinstance(item, ScenarioItem) for item in session.items):
            gc.freeze()
            self.frozen = 1

    def pytest_runtest_logfinish(self, nodeid: str, location: tuple) -> None:
        if self.frozen == 1:  # after the first item: what running one loads lives for the session too
            gc.freeze()
            self.frozen = 2

    def pytest_unconfigure(self, config: pytest.Config) -> None:
        if self.frozen:
            gc.unfreeze()


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):
    report = yield
    if isinstance(collector, ScenarioFile) and report.failed:
        report.mass_scenario_error = True
    return report


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    """List the scenarios that switched off their own gate with markers: [skip|skipif|xfail]."""
    seen: dict[str, str] = {}
    for reports in terminalreporter.stats.values():
        for rep in reports:
            if not isinstance(rep, pytest.TestReport) or rep.nodeid in seen and rep.when != "call":
                continue
            props = dict(rep.user_properties or ())
            if "mass.gate_off" in props and (rep.when == "call" or rep.skipped or rep.nodeid not in seen):
                outcome = rep.outcome
                if hasattr(rep, "wasxfail"):
                    outcome = "xfailed" if rep.skipped else "xpassed"
                seen[rep.nodeid] = f"markers [{props['mass.gate_off']}] -> {outcome}"
    if seen:
        terminalreporter.write_sep("-", "pytest-mass: scenarios that switch off their own gate")
        for nodeid, text in sorted(seen.items()):
            terminalreporter.write_line(f"{nodeid}: {text}")
        terminalreporter.write_line("(refused under --mass-strict / ini mass_strict; see README 'Gate markers')")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    report = yield
    if isinstance(item, ScenarioItem):  # every phase: --mass-report has a line for crashed items too
        report.mass_item = {"id": item.name, "scenario": item.scenario.name, "weather": item.weather.name,
                            "radar": item.radar.name}
    if isinstance(item, ScenarioItem) and report.when == "call" and item.result is not None:
        report.mass_summary = item.result.summary()
        item.result = None  # the report is built: free the time series (a worker runs many items)
    return report
