"""End-to-end benchmarks against issue 9's targets (prints the figures; never asserts on time).

    python benchmarks/bench_run.py single            # (a) one IMAZU 3-target case, recording off and on
    python benchmarks/bench_run.py matrix            # (b) pytest scenarios/imazu --weather all --radar all -n 2
    python benchmarks/bench_run.py modules           # (c) per-module costs inside a real closed-loop run
    python benchmarks/bench_run.py all               # a, c, then b

Targets (2-core, 24 GB machine; issue 19): one IMAZU case (~900 simulated s) >= 3000x real time
with recording on; the matrix with -n 2 in at most 100 s recorded (75 s with ``--no-rrd``); peak
memory per worker below 600 MB. ``--profile`` adds a cProfile top-20 (cumulative) of the single
run; ``matrix --no-rrd`` runs the matrix without recordings.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import io
import os
import platform
import pstats
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _method_timer import MethodTimer  # noqa: E402

CASE = "imazu_14"  # three targets: crossing from starboard x2 and a near head-on
TARGET_SPEEDUP = 3000.0
TARGET_MATRIX_S = 100.0
TARGET_MATRIX_NO_RRD_S = 75.0
TARGET_RSS_MB = 600.0


def _maxrss_mb(who: int = resource.RUSAGE_SELF) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # Linux: KiB


def machine() -> str:
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def bench_single(repeats: int = 3, profile: bool = False) -> dict[str, float]:
    """(a) one IMAZU three-target case end to end; best of ``repeats`` after a warm-up run."""
    import pytest_mass

    sc = pytest_mass.load_scenario(REPO / "scenarios" / "imazu" / f"{CASE}.yaml")
    t0 = time.perf_counter()
    pytest_mass.run(sc)  # warm-up: JIT kernels, profile and port caches
    gc.freeze()  # what lives for the session stays out of full collections, as the plugin does (plugin._FrozenHeap)
    warm_s = time.perf_counter() - t0
    out: dict[str, float] = {"warmup_s": warm_s}
    with tempfile.TemporaryDirectory() as tmp:
        for label, rrd in (("off", None), ("on", Path(tmp) / "run.rrd")):
            best = float("inf")
            for _ in range(repeats):
                t0 = time.perf_counter()
                res = pytest_mass.run(sc, rrd_path=rrd)
                best = min(best, time.perf_counter() - t0)
            sim_s = float(res.trace.t_s[-1])
            out[f"wall_{label}_s"], out["sim_s"] = best, sim_s
            out[f"speedup_{label}"] = sim_s / best
            if rrd is not None:
                out["rrd_mb"] = rrd.stat().st_size / 2**20
    out["peak_rss_mb"] = _maxrss_mb()
    print(f"(a) {CASE} end to end ({machine()}); best of {repeats} after a {warm_s:.2f} s warm-up run")
    print(f"    simulated {out['sim_s']:.1f} s (run stops at the goal)")
    for label in ("off", "on"):
        flag = "meets" if out[f"speedup_{label}"] >= TARGET_SPEEDUP else "MISSES"
        print(f"    recording {label:3s}: wall {out[f'wall_{label}_s']:.3f} s -> {out[f'speedup_{label}']:.0f}x real time "
              f"({flag} the {TARGET_SPEEDUP:.0f}x target{' with recording on' if label == 'on' else ''})")
    print(f"    .rrd size {out['rrd_mb']:.1f} MiB; peak RSS of this process {out['peak_rss_mb']:.0f} MiB")
    if profile:
        pr = cProfile.Profile()
        pr.enable()
        pytest_mass.run(sc)
        pr.disable()
        buf = io.StringIO()
        pstats.Stats(pr, stream=buf).sort_stats("cumulative").print_stats(20)
        print("    cProfile (recording off), top 20 by cumulative time:")
        print("\n".join("      " + line for line in buf.getvalue().splitlines() if line.strip()))
    return out


def bench_matrix(workers: int = 2, no_rrd: bool = False) -> dict[str, float]:
    """(b) the full IMAZU matrix through pytest with -n ``workers``, recording on (the default) or off."""
    target_s = TARGET_MATRIX_NO_RRD_S if no_rrd else TARGET_MATRIX_S
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "pytest", "scenarios/imazu", "--weather", "all", "--radar", "all",
               "-n", str(workers), "-q", "-p", "no:cacheprovider",
               *(["--no-rrd"] if no_rrd else ["--rrd-dir", str(Path(tmp) / "rrd")])]
        before = _maxrss_mb(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        child_rss = _maxrss_mb(resource.RUSAGE_CHILDREN)
    tail = [line for line in proc.stdout.splitlines() if line.strip()][-1:] or ["(no output)"]
    n_items = sum(1 for line in proc.stdout.splitlines() if "::" in line) or None
    print(f"(b) {' '.join(cmd[2:])}")
    print(f"    wall {wall:.1f} s ({'meets' if wall <= target_s else 'MISSES'} the {target_s:.0f} s target); "
          f"exit code {proc.returncode}; {tail[0]}; load average {os.getloadavg()[0]:.1f} at the end")
    print(f"    peak RSS of the largest process (pytest controller or xdist worker): {child_rss:.0f} MiB "
          f"({'meets' if child_rss < TARGET_RSS_MB else 'MISSES'} the {TARGET_RSS_MB:.0f} MB per-worker target)"
          + (f" [previous children peaked at {before:.0f} MiB]" if before > child_rss else ""))
    return {"wall_s": wall, "peak_rss_mb": child_rss, "returncode": proc.returncode, "items": n_items or 0}


def _cold_port_load(port: str) -> float:
    """Wall time of load_port + local chart + occupancy grid in a fresh interpreter (no caches)."""
    code = ("import time; t0 = time.perf_counter(); from pytest_mass.world.chart import load_port; "
            f"c = load_port({port!r}).local(*{_origin(port)!r}); c.occupancy(8.5, 1.0); "
            "print(time.perf_counter() - t0)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def _origin(port: str) -> tuple[float, float]:
    from pytest_mass.generate.encounters import PORT_AREAS

    return PORT_AREAS[port].origin_latlon


def bench_modules() -> dict[str, tuple[int, float]]:
    """(c) per-call cost of each module inside a real run of the IMAZU case (moderate weather)."""
    from pytest_mass_baseline.cdca import VelocityObstacleCDCA
    from pytest_mass_baseline.fusion import Tracker

    import pytest_mass
    from pytest_mass.sensors.radar import Radar
    from pytest_mass.world.s175 import S175

    sc = pytest_mass.load_scenario(REPO / "scenarios" / "imazu" / f"{CASE}.yaml")
    pytest_mass.run(sc, weather="moderate")  # warm-up
    timer = MethodTimer()
    timer.wrap(S175, "step", "dynamics step (S175.step)")
    timer.wrap(Radar, "scan", "radar scan (Radar.scan)")
    timer.wrap(Tracker, "update", "fusion update (Tracker.update)")
    timer.wrap(VelocityObstacleCDCA, "decide", "CDCA decision (VelocityObstacleCDCA.decide)")
    t0 = time.perf_counter()
    try:
        res = pytest_mass.run(sc, weather="moderate")
    finally:
        timer.restore()
    wall = time.perf_counter() - t0
    steps = len(res.trace.t_s)
    print(f"(c) per-module cost inside one {CASE} run (moderate weather, nominal radar, recording off): "
          f"{steps} steps, {wall:.3f} s wall ({1e6 * wall / steps:.0f} us per step)")
    print(f"    {'module':46s} {'calls':>7s} {'per call':>12s} {'total':>9s} {'share':>6s}")
    out: dict[str, tuple[int, float]] = {}
    for label in timer.calls:
        n, tot = timer.calls[label], timer.total_s[label]
        out[label] = (n, tot)
        print(f"    {label:46s} {n:7d} {1e6 * tot / n:9.1f} us {tot:8.3f}s {100 * tot / wall:5.1f}%")
    rest = wall - sum(timer.total_s.values())
    print(f"    {'everything else (sensors, stack glue, PIs, runner)':46s} {'':7s} {'':12s} {rest:8.3f}s "
          f"{100 * rest / wall:5.1f}%")
    for port in ("los_angeles", "houston"):
        s = _cold_port_load(port)
        out[f"port load {port}"] = (1, s)
        print(f"    port load, cold process ({port}: load_port + local + occupancy)   {s:8.3f} s")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("which", choices=("single", "matrix", "modules", "all"), nargs="?", default="all")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2, help="xdist workers for the matrix (default 2)")
    ap.add_argument("--profile", action="store_true", help="cProfile the single run")
    ap.add_argument("--no-rrd", action="store_true", help="the matrix without recordings")
    args = ap.parse_args(argv)
    if args.which in ("single", "all"):
        bench_single(args.repeats, args.profile)
    if args.which in ("modules", "all"):
        bench_modules()
    if args.which in ("matrix", "all"):
        bench_matrix(args.workers, args.no_rrd)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
