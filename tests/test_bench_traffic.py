"""The open-sea benchmark family (benchmarks/bench_traffic.py) is what its generator writes, and loads.

No timing is asserted (the benchmark prints its figures); this keeps the committed YAML files and the
generator in step and checks that every member is a valid scenario with all targets in radar range.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest
import yaml

from pytest_mass.api import load_scenario

REPO = Path(__file__).resolve().parents[1]


def _bench():
    spec = importlib.util.spec_from_file_location("bench_traffic", REPO / "benchmarks" / "bench_traffic.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("n", [1, 3, 10, 30, 100])
def test_family_file_is_the_generators_output_and_loads(n: int) -> None:
    bench = _bench()
    path = bench.FAMILY_DIR / f"open_sea_{n:03d}.yaml"
    assert yaml.safe_load(path.read_text()) == bench.scenario(n)
    sc = load_scenario(path)
    assert len(sc.targets) == n and sc.duration_s == bench.DURATION_S
    # every target starts well inside the nominal radar's 20 km and cannot leave it within the run
    for t in sc.targets:
        start_m = math.hypot(*t.position_m)
        assert start_m >= 800.0 and start_m + t.speed_mps * sc.duration_s + 6000.0 < 20_372.0
