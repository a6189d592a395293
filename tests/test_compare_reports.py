"""tools/compare_reports.py: two --mass-report files compared item for item (status and exact PIs)."""

from __future__ import annotations

import importlib.util
import io
import json
from pathlib import Path

import pytest

TOOL = Path(__file__).resolve().parents[1] / "tools" / "compare_reports.py"


def _tool():
    spec = importlib.util.spec_from_file_location("compare_reports", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _write(path: Path, rows: list[dict]) -> Path:
    path.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in rows), encoding="utf-8")
    return path


ROWS = [{"id": "a[ideal-nominal]", "status": "passed", "pis": {"mpd_m": 1148.505955658614, "grounded": False}},
        {"id": "b[ideal-nominal]", "status": "failed", "pis": {"mpd_m": 312.5, "min_ukc_m": None}}]


def test_identical_reports_exit_0(tmp_path: Path) -> None:
    a = _write(tmp_path / "a.jsonl", ROWS)
    b = _write(tmp_path / "b.jsonl", list(reversed(ROWS)))  # the order of the lines does not matter
    assert _tool().main([str(a), str(b)]) == 0


def test_a_last_digit_a_status_and_a_missing_item_are_each_reported(tmp_path: Path) -> None:
    tool = _tool()
    changed = [dict(ROWS[0], pis={**ROWS[0]["pis"], "mpd_m": 1148.505955658615}), dict(ROWS[1], status="passed"),
               {"id": "c[severe-nominal]", "status": "passed", "pis": {}}]
    a, b = tool.load_report(_write(tmp_path / "a.jsonl", ROWS)), tool.load_report(_write(tmp_path / "b.jsonl", changed))
    out = io.StringIO()
    assert tool.compare(a, b, out) == 3
    text = out.getvalue()
    assert "DIFFERS a[ideal-nominal]" in text and "mpd_m: 1148.505955658614 -> 1148.505955658615" in text
    assert "DIFFERS b[ideal-nominal]: status failed -> passed" in text
    assert "ONLY IN second: c[severe-nominal]" in text and "0 of 2 common items identical" in text
    assert tool.main([str(tmp_path / "a.jsonl"), str(tmp_path / "b.jsonl")]) == 1


def test_a_line_that_is_not_an_item_names_file_and_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(ROWS[0]) + "\n{not json\n", encoding="utf-8")
    with pytest.raises(SystemExit, match=r"bad\.jsonl:2: not a JSON line"):
        _tool().load_report(bad)
