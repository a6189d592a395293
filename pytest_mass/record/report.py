"""The ``/report/pis`` entity: the PI table (PI, value, threshold, verdict) as a markdown document."""

from __future__ import annotations

import rerun as rr

from pytest_mass.record.arrow import log_static


def pi_markdown(item_id: str, pi_rows: list[tuple[str, object, str, str]]) -> str:
    """The PI table as markdown (verdict ``FAIL`` in bold)."""
    lines = [f"### {item_id}", "", "| PI | value | threshold | verdict |", "| --- | ---: | --- | --- |"]
    for name, value, threshold, verdict in pi_rows:
        v = f"{value:.4g}" if isinstance(value, float) else str(value)
        verdict_text = f"**{verdict}**" if str(verdict).upper() == "FAIL" else str(verdict)
        lines.append(f"| {_md(name)} | {_md(v)} | {_md(threshold)} | {verdict_text} |")
    if not pi_rows:
        lines.append("| (no PIs) | | | |")
    n_fail = sum(1 for r in pi_rows if str(r[3]).upper() == "FAIL")
    lines += ["", f"**{n_fail} FAIL**" if n_fail else "all PIs pass"]
    return "\n".join(lines)


def _md(x: object) -> str:
    return str(x).replace("|", "\\|").replace("\n", " ")


def log_report(rec: rr.RecordingStream, item_id: str, pi_rows: list[tuple[str, object, str, str]]) -> None:
    """The static PI table document."""
    log_static(rec, "/report/pis", rr.TextDocument(pi_markdown(item_id, pi_rows), media_type=rr.MediaType.MARKDOWN))
