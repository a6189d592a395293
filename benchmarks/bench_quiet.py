"""The quiet-step kernel's saving: one case with and without it, interleaved (prints; never asserts).

    python benchmarks/bench_quiet.py scenarios/imazu/imazu_14.yaml
    python benchmarks/bench_quiet.py benchmarks/open_sea/open_sea_030.yaml --rounds 4

The same tree twice in one process: once as it is, once with ``QuietLoop.for_run`` returning None (every
step through ``Stack.step``, the Python loop alone). After a warm-up, ``--rounds`` rounds of one run each
way; the best process CPU time (``time.process_time``) of each is printed with the difference. The two
forms give the same trace bit for bit (``tests/test_quiet_steps.py``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pytest_mass
from pytest_mass.loop import quiet


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("case", type=Path)
    ap.add_argument("--rounds", type=int, default=8)
    args = ap.parse_args(argv)
    sc = pytest_mass.load_scenario(args.case)
    on, off = quiet.QuietLoop.for_run, classmethod(lambda cls, *a, **k: None)
    pytest_mass.run(sc)
    best = {"python loop": float("inf"), "quiet steps": float("inf")}
    try:
        for _ in range(args.rounds):
            for name, for_run in (("python loop", off), ("quiet steps", on)):
                quiet.QuietLoop.for_run = for_run
                c0 = time.process_time()
                pytest_mass.run(sc)
                best[name] = min(best[name], time.process_time() - c0)
    finally:
        quiet.QuietLoop.for_run = on
    a, b = best["python loop"], best["quiet steps"]
    print(f"{args.case}: best of {args.rounds}, process CPU: python loop {a:.3f} s, quiet steps {b:.3f} s "
          f"({b / a:.2f}x, {a - b:+.3f} s saved)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
