"""Scenario format v1: the schema and its validation, nothing of the world.

A scenario is a YAML mapping (see ``scenarios/README.md`` for the full format). Validation never
raises anything but :class:`~pytest_mass.errors.ScenarioError`, which names the file, the line and
the field path and says what is allowed; YAML is parsed with a safe loader only. Checks that need
the world (profiles, port water, model speed limits, sensor settings) are in :mod:`pytest_mass.loop.bind`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pytest_mass.errors import ScenarioError, suggest
from pytest_mass.judge.catalog import PI_DEFS
from pytest_mass.judge.thresholds import Threshold
from pytest_mass.scenario.faults import FaultSpec, parse_faults
from pytest_mass.scenario.fields import FieldValidator
from pytest_mass.scenario.yaml_lines import LineMap, load_yaml_file

SCHEMA_VERSION = 1
MODELS = ("s175",)
DEFAULT_DT_S = 0.1
MAX_DURATION_S = 6 * 3600.0
DEFAULT_GOAL_RADIUS_M = 200.0
MAX_DISTANCE_M = 1_000_000.0
"""Positions, goals and waypoints lie within 1,000 km of the origin (the local frame's useful extent)."""
MAX_SPEED_MPS = 100.0
"""Schema bound of speeds; the model's own maximum is checked against the world (loop/bind.py)."""
MAX_SEED = 2**64 - 1
MAX_NAME_CHARS = 200
MAX_TARGETS = 128
"""Target ships per scenario: a port approach has dozens in radar range; 128 bounds hostile input (the open-sea
benchmark family goes to 100, ``benchmarks/open_sea``)."""
MAX_WAYPOINTS = 1000

TOP_FIELDS = ("version", "name", "description", "port", "origin", "duration_s", "dt_s", "seed", "weather",
              "radar", "own_ship", "targets", "expect", "markers", "faults")
OWN_FIELDS = ("model", "position_m", "heading_deg", "speed_mps", "goal_m", "goal_radius_m", "draft_m",
              "min_ukc_m", "sensors")
TARGET_FIELDS = ("id", "model", "position_m", "heading_deg", "speed_mps", "waypoints_m", "ais", "mmsi", "height_m",
                 "length_m", "beam_m")
S175_LENGTH_M, S175_BEAM_M = 175.0, 25.4
"""A target's default hull: the S175's length and beam (``world/s175_kernels.py``, MSS ``container.m``)."""
TARGET_LENGTH_RANGE_M = (2.0, 400.0)
"""A target's length overall: a small boat to the largest ships afloat (about 400 m)."""
TARGET_BEAM_RANGE_M = (0.5, 70.0)
"""A target's beam: a small boat to the widest ships afloat (about 60-70 m)."""
AIS_CLASSES = ("class_a", "class_b", "none")
DEFAULT_MMSI_BASE = 257_000_000
"""A target's default MMSI: 2570000XX with XX = its index + 1 (Norwegian MID 257, never a real ship's)."""
REQUIRED_TOP = ("duration_s", "own_ship")


@dataclass(frozen=True)
class OwnShipSpec:
    model: str
    position_m: tuple[float, float]
    heading_deg: float
    speed_mps: float
    goal_m: tuple[float, float]
    goal_radius_m: float
    draft_m: float | None
    min_ukc_m: float
    sensors: Mapping[str, Any]


@dataclass(frozen=True)
class TargetSpec:
    id: str
    model: str
    position_m: tuple[float, float]
    heading_deg: float
    speed_mps: float
    waypoints_m: tuple[tuple[float, float], ...] = ()
    ais: str = "class_a"  # AIS fit: class_a, class_b or none (sensors/ais.py)
    mmsi: int = 0  # from the schema always set (default DEFAULT_MMSI_BASE + index + 1)
    height_m: float | None = None  # highest visible part above the sea (lookout); None: the model's
    length_m: float | None = None  # hull length (radar, occlusion, judge); None: the S175's 175 m
    beam_m: float | None = None  # hull beam; None: the S175's 25.4 m (or scaled from length_m)

    @property
    def hull_m(self) -> tuple[float, float]:
        """(length, beam) of the target's hull: as given, else the S175's."""
        return (S175_LENGTH_M if self.length_m is None else self.length_m,
                S175_BEAM_M if self.beam_m is None else self.beam_m)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``source`` is the file it came from (None for a mapping)."""

    name: str
    description: str
    port: str
    origin: tuple[float, float] | None  # (lat_deg, lon_deg)
    duration_s: float
    dt_s: float
    seed: int
    weather: str | Mapping[str, Any]  # a profile name or path, or an inline profile mapping
    radar: str | Mapping[str, Any]
    own_ship: OwnShipSpec
    targets: tuple[TargetSpec, ...]
    thresholds: tuple[Threshold, ...]
    markers: tuple[str, ...]
    faults: tuple[FaultSpec, ...] = ()
    source: Path | None = None
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    lines: LineMap = field(default_factory=LineMap, repr=False, compare=False)

    @property
    def base_dir(self) -> Path | None:
        """Folder that relative profile paths in this scenario resolve against."""
        return self.source.parent if self.source is not None else None

    def line_of(self, field_path: str) -> int | None:
        return self.lines.line_of(field_path)


def _threshold(v: FieldValidator, value: Any, path: str, key: str, kind: str) -> Threshold:
    if kind == "bool":
        return Threshold(key, equals=v.boolean(value, path))
    if not isinstance(value, dict) or not value:
        v.fail(path, f"must be {{min: x}}, {{max: x}} or {{min: x, max: y}}, got {value!r}")
    v.mapping(value, path, ("min", "max"))
    lo = v.number(value["min"], f"{path}.min") if "min" in value else None
    hi = v.number(value["max"], f"{path}.max") if "max" in value else None
    if lo is not None and hi is not None and lo > hi:
        v.fail(path, f"min ({lo:g}) is greater than max ({hi:g})")
    return Threshold(key, min=lo, max=hi)


def _expect(v: FieldValidator, data: Any, target_ids: list[str]) -> tuple[Threshold, ...]:
    if data is None:
        return ()
    v.mapping(data, "expect", (*PI_DEFS, "stl"))
    out: list[Threshold] = []
    for name, value in data.items():
        if name == "stl":  # time-domain requirements, gated as stl.<name> >= 0 (judge/stl.py)
            from pytest_mass.judge.stl import StlError, parse_requirements, stl_thresholds

            try:
                out.extend(stl_thresholds(parse_requirements(value, "expect.stl", target_ids)))
            except StlError as e:
                v.fail(e.field, e.message)
            continue
        d = PI_DEFS[name]
        path = f"expect.{name}"
        per_target = d.per_target and isinstance(value, dict) and value and not set(value) <= {"min", "max"}
        if per_target:
            for tid, sub in value.items():
                if tid not in target_ids:
                    v.fail(f"{path}.{tid}", f"unknown target '{tid}'{suggest(str(tid), [*target_ids, 'min', 'max'])}; "
                           f"targets: {', '.join(target_ids) or '(none)'}; or one threshold for all targets: "
                           "{min: x}, {max: x}, {min: x, max: y}")
                out.append(_threshold(v, sub, f"{path}.{tid}", f"{name}.{tid}", d.kind))
        else:
            out.append(_threshold(v, value, path, name, d.kind))
    return tuple(out)


def _top(v: FieldValidator, data: Any, file: Path | None) -> dict[str, Any]:
    """The top-level fields except own_ship, targets, expect and markers."""
    if data is None:
        v.fail("", "the scenario file is empty; it must be a mapping with at least duration_s and own_ship")
    top = v.mapping(data, "", TOP_FIELDS)
    v.require(top, "", REQUIRED_TOP)
    if "version" in top and top["version"] != SCHEMA_VERSION:
        v.fail("version", f"unsupported scenario version {top['version']!r}; this harness reads version {SCHEMA_VERSION}")
    name = v.string(top.get("name", file.stem if file is not None else "scenario"), "name")
    if len(name) > MAX_NAME_CHARS:
        v.fail("name", f"must have at most {MAX_NAME_CHARS} characters, got {len(name)}")
    if not all(c.isalnum() or c in "_-." for c in name):
        v.fail("name", f"'{name}' may only contain letters, digits, '_', '-' and '.'")
    port = v.string(top.get("port", "open_sea"), "port")
    origin = None
    if "origin" in top:
        o = v.mapping(top["origin"], "origin", ("lat", "lon"))
        v.require(o, "origin", ("lat", "lon"))
        origin = (v.number(o["lat"], "origin.lat", lo=-90, hi=90), v.number(o["lon"], "origin.lon", lo=-180, hi=180))
    elif port != "open_sea":
        v.fail("origin", f"missing required field 'origin' (port '{port}' needs the geodetic origin of the local frame)")
    duration = v.number(top["duration_s"], "duration_s", lo=0, hi=MAX_DURATION_S, lo_open=True)
    dt = v.number(top.get("dt_s", DEFAULT_DT_S), "dt_s", lo=0, hi=1.0, lo_open=True)
    if duration / dt > 2_000_000:
        v.fail("dt_s", f"duration_s / dt_s = {duration / dt:.0f} steps is too many (at most 2,000,000)")
    description = v.text(top["description"], "description") if top.get("description") is not None else ""
    out = {"name": name, "description": description, "port": port, "origin": origin,
           "duration_s": duration, "dt_s": dt, "seed": v.integer(top.get("seed", 0), "seed", lo=0, hi=MAX_SEED),
           "weather": top.get("weather", "ideal"), "radar": top.get("radar", "nominal")}
    for key in ("weather", "radar"):
        if not isinstance(out[key], dict):
            v.string(out[key], key)
    return out


def _own_ship(v: FieldValidator, data: Any) -> OwnShipSpec:
    """The own ship (speeds are bounded by the model in :mod:`pytest_mass.loop.bind`)."""
    os_ = v.mapping(data, "own_ship", OWN_FIELDS)
    v.require(os_, "own_ship", ("position_m", "heading_deg", "speed_mps", "goal_m"))
    sensors = os_.get("sensors") or {}
    if not isinstance(sensors, dict):
        v.fail("own_ship.sensors", f"must be a mapping of sensor fields, got {type(sensors).__name__}")
    return OwnShipSpec(
        model=v.string(os_.get("model", "s175"), "own_ship.model", MODELS),
        position_m=v.point(os_["position_m"], "own_ship.position_m", MAX_DISTANCE_M),
        heading_deg=v.number(os_["heading_deg"], "own_ship.heading_deg", lo=-360, hi=360) % 360.0,
        speed_mps=v.number(os_["speed_mps"], "own_ship.speed_mps", lo=0, hi=MAX_SPEED_MPS),
        goal_m=v.point(os_["goal_m"], "own_ship.goal_m", MAX_DISTANCE_M),
        goal_radius_m=v.number(os_.get("goal_radius_m", DEFAULT_GOAL_RADIUS_M), "own_ship.goal_radius_m",
                               lo=0, hi=5000, lo_open=True),
        draft_m=v.number(os_["draft_m"], "own_ship.draft_m", lo=0, hi=25, lo_open=True) if "draft_m" in os_ else None,
        min_ukc_m=v.number(os_.get("min_ukc_m", 1.0), "own_ship.min_ukc_m", lo=0, hi=50),
        sensors=sensors,
    )


def _targets(v: FieldValidator, raw_targets: Any) -> tuple[TargetSpec, ...]:
    if not isinstance(raw_targets, list):
        v.fail("targets", f"must be a list of target ships, got {type(raw_targets).__name__}")
    if len(raw_targets) > MAX_TARGETS:
        v.fail("targets", f"at most {MAX_TARGETS} target ships, got {len(raw_targets)}")
    targets: list[TargetSpec] = []
    seen: dict[str, int] = {}
    for i, tr in enumerate(raw_targets):
        p = f"targets[{i}]"
        t = v.mapping(tr, p, TARGET_FIELDS)
        v.require(t, p, ("id", "position_m", "heading_deg", "speed_mps"))
        tid = v.string(str(t["id"]) if isinstance(t["id"], int) and not isinstance(t["id"], bool) else t["id"],
                       f"{p}.id")
        if len(tid) > MAX_NAME_CHARS:
            v.fail(f"{p}.id", f"must have at most {MAX_NAME_CHARS} characters, got {len(tid)}")
        if tid in seen:
            v.fail(f"{p}.id", f"duplicate target id '{tid}' (also targets[{seen[tid]}])")
        seen[tid] = i
        wps = t.get("waypoints_m", []) or []
        if not isinstance(wps, list):
            v.fail(f"{p}.waypoints_m", "must be a list of [east_m, north_m] points")
        if len(wps) > MAX_WAYPOINTS:
            v.fail(f"{p}.waypoints_m", f"at most {MAX_WAYPOINTS} waypoints, got {len(wps)}")
        targets.append(TargetSpec(
            id=tid, model=v.string(t.get("model", "s175"), f"{p}.model", MODELS),
            position_m=v.point(t["position_m"], f"{p}.position_m", MAX_DISTANCE_M),
            heading_deg=v.number(t["heading_deg"], f"{p}.heading_deg", lo=-360, hi=360) % 360.0,
            speed_mps=v.number(t["speed_mps"], f"{p}.speed_mps", lo=0, hi=MAX_SPEED_MPS),
            waypoints_m=tuple(v.point(w, f"{p}.waypoints_m[{j}]", MAX_DISTANCE_M) for j, w in enumerate(wps)),
            ais=v.string(t.get("ais", "class_a"), f"{p}.ais", AIS_CLASSES),
            mmsi=v.integer(t.get("mmsi", DEFAULT_MMSI_BASE + i + 1), f"{p}.mmsi", lo=1, hi=999_999_999),
            height_m=v.number(t["height_m"], f"{p}.height_m", lo=0, hi=100, lo_open=True) if "height_m" in t else None,
            **_hull(v, t, p),
        ))
    return tuple(targets)


def _hull(v: FieldValidator, t: dict[str, Any], p: str) -> dict[str, float | None]:
    """``length_m`` and ``beam_m`` of a target: each within its range, the beam at most the length; one
    given alone sets the other by the S175's length/beam ratio (175 / 25.4); neither: None (the S175)."""
    lo_l, hi_l = TARGET_LENGTH_RANGE_M
    lo_b, hi_b = TARGET_BEAM_RANGE_M
    length = v.number(t["length_m"], f"{p}.length_m", lo=lo_l, hi=hi_l) if t.get("length_m") is not None else None
    beam = v.number(t["beam_m"], f"{p}.beam_m", lo=lo_b, hi=hi_b) if t.get("beam_m") is not None else None
    if length is None and beam is None:
        return {"length_m": None, "beam_m": None}
    if beam is None:
        beam = max(lo_b, length * S175_BEAM_M / S175_LENGTH_M)
    if length is None:
        length = min(hi_l, max(lo_l, beam * S175_LENGTH_M / S175_BEAM_M))
    if beam > length:
        v.fail(f"{p}.beam_m" if "beam_m" in t else f"{p}.length_m",
               f"the beam ({beam:g} m) must not exceed the length ({length:g} m)")
    return {"length_m": length, "beam_m": beam}


def _markers(v: FieldValidator, markers: Any) -> tuple[str, ...]:
    if not isinstance(markers, list):
        v.fail("markers", "must be a list of marker names")
    for j, m in enumerate(markers):
        v.string(m, f"markers[{j}]")
        if not m.isidentifier():
            v.fail(f"markers[{j}]", f"'{m}' is not a valid marker name (a Python identifier)")
    return tuple(markers)


def validate(data: Any, *, file: Path | None = None, lines: LineMap | None = None) -> Scenario:
    """Validate a parsed scenario mapping against the schema (the world checks are in loop/bind.py)."""
    lines = lines or LineMap()
    v = FieldValidator(file, lines, ScenarioError)
    top = _top(v, data, file)
    own = _own_ship(v, data["own_ship"])
    targets = _targets(v, data.get("targets", []) or [])
    thresholds = _expect(v, data.get("expect"), [t.id for t in targets])
    markers = _markers(v, data.get("markers", []) or [])
    faults = parse_faults(v, data.get("faults"), [t.id for t in targets], top["duration_s"])
    return Scenario(**top, own_ship=own, targets=targets, thresholds=thresholds, markers=markers, faults=faults,
                    source=file, raw=data, lines=lines)


def parse_scenario(source: str | Path | Mapping[str, Any] | Scenario) -> Scenario:
    """Read a scenario from a YAML path or a mapping and validate it against the schema only
    (``pytest_mass.load_scenario`` also binds it to the world)."""
    if isinstance(source, Scenario):
        return source
    if isinstance(source, Mapping):
        return validate(dict(source))
    path = Path(source)
    data, lines = load_yaml_file(path, error=ScenarioError)
    return validate(data, file=path, lines=lines)
