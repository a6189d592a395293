"""Compare two ``--mass-report`` JSON-lines files item for item: did a change alter any result?

    pytest scenarios --weather all --radar all -n 2 --no-rrd --mass-report before.jsonl   # on the old tree
    pytest scenarios --weather all --radar all -n 2 --no-rrd --mass-report after.jsonl    # on the new tree
    python tools/compare_reports.py before.jsonl after.jsonl

Items are matched by their id (``imazu_14[ideal-nominal]``). An item differs when its status or any of
its PIs differs; PIs are compared exactly, as the JSON text of their values (a refactoring meant to be
bit-identical must give the same floats to the last digit). Prints how many items match, then each
differing item with its changed PIs, and the items only one file has; exits 1 if anything differs or is
missing, 0 otherwise, so a CI job can gate on it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def load_report(path: Path) -> dict[str, dict[str, Any]]:
    """The report's lines by item id (a line that is not a JSON object with an ``id`` is an error)."""
    items: dict[str, dict[str, Any]] = {}
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise SystemExit(f"{path}:{n}: not a JSON line ({exc.msg})") from None
        if not isinstance(row, dict) or not isinstance(row.get("id"), str):
            raise SystemExit(f"{path}:{n}: not a --mass-report item line (no 'id')")
        items[row["id"]] = row
    return items


def changed_pis(a: dict[str, Any], b: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """``(pi, value in a, value in b)`` of every PI whose JSON value differs (absent: None)."""
    pa, pb = a.get("pis") or {}, b.get("pis") or {}
    return [(k, pa.get(k), pb.get(k)) for k in sorted(pa.keys() | pb.keys())
            if json.dumps(pa.get(k)) != json.dumps(pb.get(k))]


def compare(a: dict[str, dict[str, Any]], b: dict[str, dict[str, Any]], out: Any = sys.stdout) -> int:
    """Print the comparison of two loaded reports; return the number of differing or unmatched items."""
    common = sorted(a.keys() & b.keys())
    bad = same = 0
    for item in common:
        pis = changed_pis(a[item], b[item])
        status = (a[item].get("status"), b[item].get("status"))
        if pis or status[0] != status[1]:
            bad += 1
            print(f"DIFFERS {item}: status {status[0]} -> {status[1]}", file=out)
            for k, va, vb in pis:
                print(f"    {k}: {va!r} -> {vb!r}", file=out)
        else:
            same += 1
    for name, only in (("first", a.keys() - b.keys()), ("second", b.keys() - a.keys())):
        for item in sorted(only):
            bad += 1
            print(f"ONLY IN {name}: {item}", file=out)
    print(f"{same} of {len(common)} common items identical; {bad} differ or are unmatched", file=out)
    return bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first", type=Path, help="a --mass-report file (e.g. of the old tree)")
    ap.add_argument("second", type=Path, help="another --mass-report file (e.g. of the new tree)")
    args = ap.parse_args(argv)
    return 1 if compare(load_report(args.first), load_report(args.second)) else 0


if __name__ == "__main__":
    sys.exit(main())
