"""The public Python API: ``load_scenario`` and ``run``, for users' own tests, notebooks and campaigns.

Seeds: an item's seed is :func:`item_seed` = BLAKE2b(base seed, :func:`content_digest`), where the
digest is BLAKE2b over canonical JSON of what is simulated (the scenario without its name,
description, markers and thresholds; the weather and radar profiles' values without their names), so
two files that differ only in ``name:`` give identical PIs. Stacks: :func:`check_stack` resolves a
``module:attr`` once and checks the protocol (the plugin's start-up usage error); :func:`load_stack`
makes one instance per run.

>>> import pytest_mass
>>> sc = pytest_mass.load_scenario("scenarios/imazu/imazu_12.yaml")
>>> res = pytest_mass.run(sc, weather="severe")
>>> res.passed, res.pis["mpd_m"]
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import inspect
import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pytest_mass.errors import MassError, suggest
from pytest_mass.interfaces import Stack
from pytest_mass.loop.bind import bind_profiles, load_scenario
from pytest_mass.plain import plain
from pytest_mass.result import RunResult
from pytest_mass.scenario.schema import DEFAULT_MMSI_BASE, Scenario
from pytest_mass.sensors.radar_profile import RadarProfile
from pytest_mass.trace import Trace
from pytest_mass.world.chart import OPEN_SEA, is_port_path
from pytest_mass.world.weather import Weather

DEFAULT_STACK = "pytest_mass_baseline.baseline:BaselineStack"


def derive_seed(base_seed: int, item_id: str) -> int:
    """A stable 63-bit seed from a base seed and a key such as an item id or a content digest (BLAKE2b,
    not Python's salted ``hash``)."""
    digest = hashlib.blake2b(f"{int(base_seed)}:{item_id}".encode(), digest_size=8).digest()
    return int.from_bytes(digest, "little") & (2**63 - 1)


def item_id_for(scenario_name: str, weather_name: str, radar_name: str) -> str:
    """The pytest item id of a scenario under one weather and radar, e.g. ``imazu_05[severe-nominal]``."""
    return f"{scenario_name}[{weather_name}-{radar_name}]"


PROTOCOL = ("reset", "step", "telemetry")
PROTOCOL_TEXT = ("pytest_mass.interfaces.Stack: reset(context) -> None, step(observation) -> Command, "
                 "telemetry() -> Telemetry")


def _canonical(obj: Any) -> Any:
    """Plain JSON values with every number as a float (``8`` and ``8.0`` hash alike)."""
    if isinstance(obj, Mapping):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_canonical(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int | float):
        return float(obj)
    return _canonical(plain(obj))


def _fields(obj: Any, *, drop: tuple[str, ...] = (), late: tuple[tuple[str, Any], ...] = ()) -> dict[str, Any]:
    """A dataclass's fields for the digest, without the ``drop`` names and without the ``late`` (name, value)
    pairs: fields added after the first release hash, at their defaults, as before they existed (seeds stay)."""
    return {k: v for k, v in dataclasses.asdict(obj).items() if k not in drop and (k, v) not in late}


def content_digest(sc: Scenario, weather: Weather, radar: RadarProfile) -> str:
    """Hex BLAKE2b of what is simulated: the scenario's port (by name), origin, duration, step, own ship
    and targets, and the weather and radar profiles' values, never a name, description, marker or threshold."""
    port = sc.port
    if is_port_path(port) and port != OPEN_SEA:
        port = Path(port).name  # a package's folder is its name (port.yaml checks it)
    sim = {"port": port, "origin": sc.origin, "duration_s": sc.duration_s, "dt_s": sc.dt_s,
           "own_ship": dataclasses.asdict(sc.own_ship),
           "targets": [_fields(t, late=(("ais", "class_a"), ("mmsi", DEFAULT_MMSI_BASE + i + 1), ("height_m", None),
                                        ("length_m", None), ("beam_m", None)))
                       for i, t in enumerate(sc.targets)],
           "weather": _fields(weather, drop=("name", "description")),
           "radar": _fields(radar, drop=("name", "description"), late=(("antenna_roll_stabilised", False),))}
    text = json.dumps(_canonical(sim), sort_keys=True, separators=(",", ":"))
    return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()


def item_seed(base_seed: int, sc: Scenario, weather: Weather, radar: RadarProfile) -> int:
    """The seed of one item: :func:`derive_seed` of the base seed and :func:`content_digest`."""
    return derive_seed(base_seed, content_digest(sc, weather, radar))


def _import_stack_attr(spec: str) -> Any:
    mod_name, sep, attr = spec.partition(":")
    if not sep or not mod_name or not attr:
        raise MassError(f"--mass-stack must look like 'module:attr' (a class or zero-argument factory), got '{spec}'")
    try:
        module = importlib.import_module(mod_name)
    except ImportError as exc:
        raise MassError(f"cannot load stack '{spec}': cannot import module '{mod_name}': {exc}") from None
    except Exception as exc:  # a user's module that raises on import is one clear error too
        raise MassError(f"cannot load stack '{spec}': importing module '{mod_name}' raised "
                        f"{type(exc).__name__}: {exc}") from None
    if not hasattr(module, attr):
        names = [n for n in vars(module) if not n.startswith("_")]
        raise MassError(f"cannot load stack '{spec}': module '{mod_name}' ({getattr(module, '__file__', '?')}) "
                        f"has no attribute '{attr}'{suggest(attr, names)}") from None
    return getattr(module, attr)


def _missing_methods(obj: Any) -> list[str]:
    return [m for m in PROTOCOL if not callable(getattr(obj, m, None))]


def check_stack(spec: str | type | Stack | None = None) -> None:
    """Resolve a stack (``module:attr``, a class, a factory or an instance) and check the protocol
    once (the plugin's start-up check); a factory is called once. Raises :class:`MassError`."""
    spec = spec or DEFAULT_STACK
    obj: Any = _import_stack_attr(spec) if isinstance(spec, str) else spec
    if isinstance(obj, type):
        missing = _missing_methods(obj)
        if missing:
            raise MassError(f"stack '{spec}' ({obj.__module__}:{obj.__qualname__}) lacks {', '.join(missing)}; "
                            f"a stack implements {PROTOCOL_TEXT}")
        return obj
    if inspect.isfunction(obj):  # a factory: call it once now, so a broken one fails at start-up
        try:
            made = obj()
        except Exception as exc:
            raise MassError(f"stack factory '{spec}' raised {type(exc).__name__}: {exc}") from None
        missing = _missing_methods(made)
        if missing:
            raise MassError(f"stack factory '{spec}' returned {type(made).__name__}, which lacks "
                            f"{', '.join(missing)}; a stack implements {PROTOCOL_TEXT}")
        return
    missing = _missing_methods(obj)
    if missing:
        raise MassError(f"stack '{spec}' ({type(obj).__name__}) lacks {', '.join(missing)}; "
                        f"a stack implements {PROTOCOL_TEXT}")


def load_stack(spec: str | type | Stack | None = None) -> Stack:
    """A stack instance from ``module:attr`` (a class or zero-argument factory), a class, or an instance."""
    spec = spec or DEFAULT_STACK
    obj: Any = _import_stack_attr(spec) if isinstance(spec, str) else spec
    # a class or a factory function is called; an instance (even a callable one) is used as is
    stack = obj() if isinstance(obj, type) or inspect.isfunction(obj) else obj
    missing = _missing_methods(stack)
    if missing:
        raise MassError(f"stack '{spec}' does not implement the Stack protocol: it lacks {', '.join(missing)} "
                        f"({PROTOCOL_TEXT})")
    return stack


def run(scenario: Scenario | str | Path | Mapping[str, Any], *, weather: str | Weather | None = None,
        radar: str | RadarProfile | None = None, seed: int | None = None, rrd_path: str | Path | None = None,
        stack: str | type | Stack | None = None, item_id: str | None = None,
        base_seed: int | None = None, timeout_s: float | None = None, live_url: str | None = None) -> RunResult:
    """Run one scenario in closed loop and judge it.

    ``weather``/``radar``: a profile name, a path or a loaded profile (default: the scenario's).
    ``seed``: the run's seed; by default :func:`item_seed` of ``base_seed`` (default the scenario's
    ``seed``) and what is simulated, exactly as the pytest plugin does. ``rrd_path``: write a Rerun
    recording there. ``stack``: the stack under test (default the baseline). ``timeout_s``: a
    wall-clock limit of the closed loop (:class:`pytest_mass.loop.runner.RunTimeout`). ``live_url``:
    also stream the recording, when the run ends, to a running Rerun viewer or server
    (``rerun+http://HOST:PORT/proxy``; the same messages as the file, docs/RECORDINGS.md).
    """
    from pytest_mass.loop.runner import RunCrashed, simulate

    sc = load_scenario(scenario)
    w, rp = bind_profiles(sc, weather, radar)
    item_id = item_id or item_id_for(sc.name, w.name, rp.name)
    if seed is None:
        seed = item_seed(sc.seed if base_seed is None else base_seed, sc, w, rp)
    stack_obj = load_stack(stack)
    t0 = time.perf_counter()
    try:
        trace = simulate(sc, w, rp, seed, stack_obj, timeout_s=timeout_s)
    except RunCrashed as crash:
        # record what ran, then re-raise the original error with a note naming the recording
        cause = crash.__cause__ or crash
        if rrd_path is not None or live_url is not None:
            try:
                partial = _judge(sc, item_id, w, rp, seed, crash.trace, time.perf_counter() - t0)
                where = _record(partial, rrd_path, live_url) or live_url
                cause.add_note(f"pytest-mass: {crash}; the recording up to the crash: {where}")
            except Exception as exc:  # never mask the original error
                cause.add_note(f"pytest-mass: {crash}; no recording of the partial run "
                               f"({type(exc).__name__}: {exc})")
        raise cause from None
    wall_time_s = time.perf_counter() - t0
    if rrd_path is None and live_url is None:
        return _judge(sc, item_id, w, rp, seed, trace, wall_time_s)
    from pytest_mass.record.compose import record_judging

    # the judge runs once the trace is logged, while rerun's threads encode and write it
    result, result_path = record_judging(sc, trace, item_id, w.severity,
                                         lambda: _judge(sc, item_id, w, rp, seed, trace, wall_time_s),
                                         None if rrd_path is None else Path(rrd_path), live_url)
    result.rrd_path = result_path
    return result


def _judge(sc: Scenario, item_id: str, w: Weather, rp: RadarProfile, seed: int, trace: Trace,
           wall_time_s: float) -> RunResult:
    from pytest_mass.judge.colreg_pis import narrow_channel_mask
    from pytest_mass.judge.judgement import judge_run
    from pytest_mass.judge.stl import parse_requirements
    from pytest_mass.sensors.lookout import LookoutParams
    from pytest_mass.world.chart import load_port

    # Rule 19 applies below the lookout's restricted-visibility threshold (2 NM); Rule 9 in narrow channels
    restricted = w.visibility_m < LookoutParams().restricted_visibility_m
    occ = load_port(sc.port, relative_to=sc.base_dir).local(*(sc.origin or (0.0, 0.0))).occupancy(
        trace.own_draft_m, sc.own_ship.min_ukc_m)
    narrow = False if occ is None else narrow_channel_mask(trace.own_position_m, trace.own_heading_rad,
                                                           trace.t_s, occ.is_blocked)
    stl = parse_requirements((sc.raw.get("expect") or {}).get("stl") or [], target_ids=list(trace.target_ids))
    j = judge_run(trace, goal_m=sc.own_ship.goal_m, goal_radius_m=sc.own_ship.goal_radius_m,
                  thresholds=sc.thresholds, stl=stl, restricted_visibility=restricted, narrow_channel=narrow)
    return RunResult(scenario=sc, item_id=item_id, weather=w, radar=rp, seed=seed, trace=trace, pis=j.pis,
                     verdicts=j.verdicts, wall_time_s=wall_time_s, colreg_notes=j.colreg_notes,
                     robustness=j.robustness, colreg=j.colreg)


def _record(result: RunResult, rrd_path: str | Path | None, live_url: str | None = None) -> Path | None:
    from pytest_mass.record.compose import record_result

    return record_result(result, None if rrd_path is None else Path(rrd_path), live_url)
