"""Time-domain requirements in signal temporal logic (STL), scored by their robustness.

A requirement is a name and a discrete-time STL formula over signals derived from a
:class:`~pytest_mass.trace.Trace`; its robustness (quantitative semantics of Donze & Maler 2010,
evaluated offline by `rtamt <https://github.com/nickovic/rtamt>`_, Nickovic & Yamaguchi 2020) at
the first sample is reported as the PI ``stl.<name>`` and gated like any threshold with
``{min: 0}`` (> 0 satisfied, < 0 violated, 0 on the boundary counts as passing, as in
:mod:`pytest_mass.judge.thresholds`).

Signals (one value per trace step; see :func:`signals_from_arrays`):
``t`` (s), ``dist_<target_id>`` / ``dist_min`` (true centre distance to each / the nearest target,
m), ``ukc`` (m), ``speed`` (m/s, speed over ground), ``heading_change`` (deg, ``|wrap(heading -
heading at the latest CA onset)|``, 0 before the first onset), ``ca_active`` and ``ca_rise``
(0/1; ``ca_rise`` is 1 on the first sample of each CA activation).

Formula language (a whitelisted subset of rtamt's STL): numbers, signal names, ``( )``,
``< <= > >=``, ``+ - * /``, ``abs``, ``not and or -> <->`` (also ``implies iff xor``), and the
temporal operators ``always eventually historically once until since``, optionally bounded in
**seconds** (``eventually[0:60] (...)``). Anything else is rejected before rtamt sees the text,
which is never evaluated as Python. ``ca_active`` / ``ca_rise`` written as a bare proposition
(``always (ca_rise -> ...)``) have the robustness +-:data:`LARGE` (true/false), so an implication
guarded by them is scored only by its consequent; compared explicitly (``ca_active > 0.5``) they
are the 0/1 signals.

Infinite values (``ukc`` in open sea, ``dist_min`` without targets) are replaced by +-:data:`LARGE`
so the arithmetic stays finite; a robustness of about 1e6 therefore means "unbounded".

Why rtamt: a maintained STL library (discrete and dense time, quantitative semantics, offline
and online evaluation) with its own parser, so no formula is ever evaluated as Python here.

Cost (rtamt 0.4.10, pure Python, one core): an 18,000-sample signal (1800 s at dt 0.1 s) takes
about 0.17 s for ``always (dist_min > 250)`` and 0.67 s for the Rule 8 requirement
``always (ca_rise -> eventually[0:60] (heading_change >= 15))``; bounded operators cost
O(samples x window) (3.9 s for a 600 s window); parsing takes about 2 ms. Evaluation is
therefore decimated automatically by the smallest integer factor k with
``(n / k) * (1 + window / k) <= WORK_BUDGET`` (window = the sum of the bounded operators' widths
in samples): the Rule 8 requirement runs at k = 2 (dt 0.2 s, about 0.21 s, robustness within
0.05 deg of the full-rate value on a random 1800 s trace); unbounded formulas run at full rate.
Decimation keeps every k-th sample, except that ``ca_rise`` keeps a rise anywhere in its block
(moved up to k - 1 samples earlier, which only shortens the window that follows); the error of
the other signals is bounded by their change over k - 1 samples (e.g. 0.1 s x closing speed).
Time bounds are rounded to the nearest evaluation sample.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import rtamt

from pytest_mass.interfaces import wrap_angles
from pytest_mass.judge.rowwise import row_norm
from pytest_mass.judge.thresholds import Threshold
from pytest_mass.trace import Trace

LARGE = 1.0e6
"""Finite stand-in for +-inf signal values and the robustness of a bare boolean proposition."""
MAX_FORMULA_CHARS = 500
MAX_TOKENS = 200
MAX_NESTING = 32
MAX_BOUND_S = 1.0e5
MAX_NAME_CHARS = 64
WORK_BUDGET = 3.0e6
"""Samples x window samples above which evaluation is decimated (about 0.2 s of rtamt time)."""
BASE_SIGNALS = ("t", "dist_min", "ukc", "speed", "heading_change", "ca_active", "ca_rise")
BOOL_SIGNALS = ("ca_active", "ca_rise")
KEYWORDS = ("always", "eventually", "historically", "once", "until", "since",
            "not", "and", "or", "implies", "iff", "xor", "abs")
TEMPORAL = ("always", "eventually", "historically", "once", "until", "since")
OPERATORS = ("<->", "->", ">=", "<=", ">", "<", "+", "-", "*", "/", "(", ")", "[", "]", ":")
_COMPARE_OR_ARITH = {">=", "<=", ">", "<", "+", "-", "*", "/"}
_BINARY = _COMPARE_OR_ARITH | {"and", "or", "implies", "iff", "xor", "->", "<->", "until", "since"}
MAX_LITERAL = 1.0e12
_TOKEN_RE = re.compile(r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<id>[A-Za-z_][A-Za-z0-9_]*)"
                       r"|(?P<op><->|->|>=|<=|[<>+\-*/()\[\]:]))")
_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_PROP = "__prop"  # suffix of the internal +-LARGE twin of a boolean signal
_OUT = "stl_robustness__"
_PREFIX = f"{_OUT} = "


@dataclass(frozen=True, slots=True)
class StlRequirement:
    """One STL requirement: a name (PI key ``stl.<name>``) and its formula text."""

    name: str
    formula: str

    @property
    def key(self) -> str:
        return f"stl.{self.name}"


def _allowed_text(names: list[str]) -> str:
    return f"allowed signals: {', '.join(names)}; operators: {' '.join(KEYWORDS)} {' '.join(OPERATORS)}"


def _tokens(formula: str, where: str, names: list[str]) -> list[tuple[str, str]]:
    """(kind, text) tokens of a formula, or ValueError naming ``where`` and what is allowed."""
    if not isinstance(formula, str) or not formula.strip():
        raise ValueError(f"{where}: must be a non-empty STL formula string, got {formula!r}")
    if len(formula) > MAX_FORMULA_CHARS:
        raise ValueError(f"{where}: formula longer than {MAX_FORMULA_CHARS} characters")
    out: list[tuple[str, str]] = []
    pos, end = 0, len(formula.rstrip())
    while pos < end:
        m = _TOKEN_RE.match(formula, pos)
        if m is None or m.end() == pos:
            bad = formula[pos:].lstrip()[:10]
            raise ValueError(f"{where}: unexpected text {bad!r} at column {pos + 1} in {formula!r}; "
                             + _allowed_text(names))
        kind = m.lastgroup or "op"
        out.append((kind, m.group(kind)))
        pos = m.end()
    if len(out) > MAX_TOKENS:
        raise ValueError(f"{where}: formula has more than {MAX_TOKENS} tokens")
    return out


def _check(tokens: list[tuple[str, str]], formula: str, where: str, names: list[str],
           signal_ok: Any) -> list[tuple[str, str]]:
    """Identifiers, nesting and time bounds checked; bare boolean signals -> their +-LARGE twin."""
    depth = 0
    out: list[tuple[str, str]] = []
    for i, (kind, text) in enumerate(tokens):
        if kind == "id" and text not in KEYWORDS and not signal_ok(text):
            raise ValueError(f"{where}: unknown signal {text!r} in {formula!r}; " + _allowed_text(names))
        if kind == "num" and not float(text) <= MAX_LITERAL:
            raise ValueError(f"{where}: number {text} out of range (at most {MAX_LITERAL:g}) in {formula!r}")
        nxt = tokens[i + 1][1] if i + 1 < len(tokens) else ""
        if (kind in ("num", "id") and text not in KEYWORDS or text == ")") and nxt and nxt not in _BINARY | {")", "]", ":"}:
            raise ValueError(f"{where}: {nxt!r} cannot follow {text!r} (an operator is missing) in {formula!r}")
        if text in ("(", "["):
            depth += 1
            if depth > MAX_NESTING:
                raise ValueError(f"{where}: nesting deeper than {MAX_NESTING} in {formula!r}")
        elif text in (")", "]"):
            depth -= 1
            if depth < 0:
                raise ValueError(f"{where}: unbalanced '{text}' in {formula!r}")
        if text == "[":
            _check_bound(tokens, i, formula, where)
        prev = tokens[i - 1][1] if i else ""
        if (kind == "id" and text in BOOL_SIGNALS and prev not in _COMPARE_OR_ARITH
                and nxt not in _COMPARE_OR_ARITH):
            text = text + _PROP
        out.append((kind, text))
    if depth != 0:
        raise ValueError(f"{where}: unbalanced parentheses in {formula!r}")
    return out


def _check_bound(tokens: list[tuple[str, str]], i: int, formula: str, where: str) -> None:
    """``[`` must follow a temporal operator and read ``[a:b]`` with 0 <= a <= b <= MAX_BOUND_S."""
    seq = [t for _, t in tokens[i - 1:i + 5]] if i else []
    kinds = [k for k, _ in tokens[i + 1:i + 4]]
    ok = (len(seq) == 6 and seq[0] in TEMPORAL and seq[3] == ":" and seq[5] == "]"
          and kinds[0] == "num" and kinds[2] == "num")
    if ok:
        a, b = float(seq[2]), float(seq[4])
        ok = 0.0 <= a <= b <= MAX_BOUND_S
    if not ok:
        raise ValueError(f"{where}: a time bound must read [a:b] in seconds (0 <= a <= b <= {MAX_BOUND_S:g}) "
                         f"right after a temporal operator, in {formula!r}")


def _window_s(tokens: list[tuple[str, str]]) -> float:
    """Sum of the widths of the bounded temporal operators (s)."""
    return sum(float(tokens[i + 4][1]) - float(tokens[i + 2][1])
               for i in range(len(tokens) - 1) if tokens[i + 1][1] == "[")


def _spec(text: str, names: list[str], where: str, formula: str) -> Any:
    spec = rtamt.StlDiscreteTimeSpecification()
    for n in names:
        spec.declare_var(n, "float")
    spec.declare_var(_OUT, "float")
    spec.set_sampling_period(1, "s", 0.1)
    spec.spec = _PREFIX + text
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            spec.parse()
    except Exception as e:  # rtamt raises RTAMTException (and ANTLR errors) on bad syntax
        msg = re.sub(r"expecting \{.*?\}", "", str(e).replace("RTAMT Exception: ", "")).strip()
        msg = re.sub(r"^\d+:\d+:\s*", "", msg)  # rtamt's column refers to our rewritten text: dropped
        raise ValueError(f"{where}: STL syntax error in {formula!r}: {msg}") from None
    return spec


def _prepare(req: StlRequirement, names: list[str], where: str,
             strict: bool) -> tuple[list[tuple[str, str]], list[str], float]:
    """The checked (rewritten) tokens, the signal names they use and the bounded window (s)."""
    def signal_ok(n: str) -> bool:
        return n in names or (not strict and n.startswith("dist_"))

    toks = _check(_tokens(req.formula, where, names), req.formula, where, names, signal_ok)
    used = sorted({t for k, t in toks if k == "id" and t not in KEYWORDS})
    return toks, used, _window_s(toks)


def _render(tokens: list[tuple[str, str]], period_s: float) -> str:
    """rtamt text with time bounds turned into whole samples of ``period_s`` (rounded to nearest);
    rtamt then runs on the sample index as its time axis (period 1), which avoids its exact
    multiple-of-the-period check on float periods."""
    out = []
    for i, (_, text) in enumerate(tokens):
        if (i >= 1 and tokens[i - 1][1] == "[") or (i >= 3 and tokens[i - 3][1] == "[" and tokens[i - 1][1] == ":"):
            text = str(round(float(text) / period_s))
        out.append(text)
    return " ".join(out)


class StlError(ValueError):
    """A bad requirement: ``args[0]`` is ``"<field>: <message>"``; ``field`` is the field path alone
    (``expect.stl[0].stl``) and ``message`` the rest, for errors that name file and line."""

    def __init__(self, text: str, field: str, message: str) -> None:
        super().__init__(text)
        self.field = field
        self.message = message


def parse_requirements(data: Any, path: str = "expect.stl", target_ids: list[str] | None = None) -> list[StlRequirement]:
    """Requirements from YAML data: a list of ``{name: ..., stl: ...}`` mappings, or a mapping
    ``{name: formula}``. Names are identifiers, unique; formulas are checked (tokens, signal names,
    syntax via rtamt). ``dist_<id>`` is checked against ``target_ids`` when given, else deferred to
    evaluation. Raises :class:`StlError` (a ValueError) naming the field."""
    try:
        return _parse_requirements(data, path, target_ids)
    except StlError:
        raise
    except ValueError as e:
        text = str(e)
        field, _, rest = text.partition(": ")
        base, _, name = field.partition(" (")
        raise StlError(text, base, f"requirement '{name.rstrip(')')}': {rest}" if name else rest) from None


def _parse_requirements(data: Any, path: str, target_ids: list[str] | None) -> list[StlRequirement]:
    if isinstance(data, Mapping):
        items = [(f"{path}.{k}", {"name": k, "stl": v}) for k, v in data.items()]
    elif isinstance(data, list):
        items = [(f"{path}[{i}]", d) for i, d in enumerate(data)]
    else:
        raise ValueError(f"{path}: must be a list of {{name, stl}} mappings or a mapping name -> formula, "
                         f"got {type(data).__name__}")
    names = list(BASE_SIGNALS) + [f"dist_{_safe_id(t)}" for t in target_ids or []]
    out: list[StlRequirement] = []
    for where, d in items:
        if not isinstance(d, Mapping) or set(d) != {"name", "stl"}:
            raise ValueError(f"{where}: must be a mapping with exactly the keys 'name' and 'stl', got {d!r}")
        name = d["name"]
        if not isinstance(name, str) or not _NAME_RE.fullmatch(name) or len(name) > MAX_NAME_CHARS:
            raise ValueError(f"{where}.name: must be an identifier (letters, digits, _; at most "
                             f"{MAX_NAME_CHARS} characters), got {name!r}")
        if any(r.name == name for r in out):
            raise ValueError(f"{where}.name: duplicate requirement name {name!r}")
        req = StlRequirement(name, d["stl"])
        toks, used, _ = _prepare(req, names, f"{where}.stl ({name})", strict=target_ids is not None)
        _spec(_render(toks, 1.0), used, f"{where}.stl ({name})", req.formula)
        out.append(req)
    return out


def _safe_id(target_id: str) -> str:
    return re.sub(r"\W", "_", str(target_id))


def _finite(x: np.ndarray) -> np.ndarray:
    return np.nan_to_num(np.asarray(x, float), nan=np.nan, posinf=LARGE, neginf=-LARGE)


def signals_from_arrays(t_s: np.ndarray, *, heading_rad: np.ndarray | None = None,
                        ca_active: np.ndarray | None = None, ukc_m: np.ndarray | None = None,
                        speed_mps: np.ndarray | None = None,
                        dist_m: Mapping[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """The STL signals from plain per-step arrays (only those that can be derived from what is given).

    ``heading_change`` needs ``heading_rad`` and ``ca_active``; ``dist_min`` is the minimum over
    ``dist_m`` (+inf, i.e. +LARGE, without targets when ``dist_m`` is given empty)."""
    t = np.asarray(t_s, float)
    sig: dict[str, np.ndarray] = {"t": t}
    if ca_active is not None:
        act = np.asarray(ca_active, bool)
        rise = act & ~np.concatenate([[False], act[:-1]])
        sig["ca_active"], sig["ca_rise"] = act.astype(float), rise.astype(float)
        if heading_rad is not None:
            h = np.asarray(heading_rad, float)
            onset = np.maximum.accumulate(np.where(rise, np.arange(t.size), -1))
            ref = h[np.maximum(onset, 0)]
            sig["heading_change"] = np.where(onset >= 0, np.degrees(np.abs(wrap_angles(h - ref))), 0.0)
    if ukc_m is not None:
        sig["ukc"] = np.asarray(ukc_m, float)
    if speed_mps is not None:
        sig["speed"] = np.asarray(speed_mps, float)
    if dist_m is not None:
        for tid, d in dist_m.items():
            sig[f"dist_{_safe_id(tid)}"] = np.asarray(d, float)
        sig["dist_min"] = np.min(np.stack(list(dist_m.values())), axis=0) if dist_m else np.full(t.size, np.inf)
    return sig


def signals_from_trace(trace: Trace) -> dict[str, np.ndarray]:
    """All STL signals of a run (true trajectories), keyed by signal name, including ``t``."""
    dist = {tid: row_norm(trace.target_position_m[k] - trace.own_position_m)
            for k, tid in enumerate(trace.target_ids)}
    return signals_from_arrays(trace.t_s, heading_rad=trace.own_heading_rad, ca_active=trace.ca_active,
                               ukc_m=trace.ukc_m, speed_mps=trace.own_sog_mps, dist_m=dist)


def decimation(n: int, window_samples: float, budget: float = WORK_BUDGET) -> int:
    """Smallest k >= 1 with ``(n / k) * (1 + window_samples / k) <= budget``."""
    k = 1
    while (n / k) * (1.0 + window_samples / k) > budget and k < n:
        k += 1
    return k


def evaluate_stl(req: StlRequirement, trace_or_signals: Trace | Mapping[str, np.ndarray], *,
                 decimate: int | None = None) -> float:
    """Robustness of ``req`` at the first sample (> 0 satisfied, < 0 violated).

    ``trace_or_signals`` is a Trace or a mapping of signal name -> per-step array that includes
    ``t`` (uniformly sampled, s). ``decimate`` forces a decimation factor (default: automatic,
    see the module docstring). Raises ValueError naming the requirement for unknown signals,
    syntax errors, NaN signal values or an unusable time axis."""
    sig = signals_from_trace(trace_or_signals) if isinstance(trace_or_signals, Trace) else dict(trace_or_signals)
    where = f"stl.{req.name}"
    if "t" not in sig:
        raise ValueError(f"{where}: the signals must include the time array 't'")
    t = np.asarray(sig["t"], float)
    if t.ndim != 1 or t.size < 1:
        raise ValueError(f"{where}: 't' must be a non-empty 1-D array")
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    if not dt > 0 or not math.isfinite(dt):
        raise ValueError(f"{where}: 't' must increase uniformly, got median step {dt!r}")
    names = sorted(k for k in sig if _NAME_RE.fullmatch(k) and not k.endswith(_PROP))
    toks, used, window_s = _prepare(req, names, where, strict=True)
    k = decimate or decimation(t.size, window_s / dt)
    m = t[::k].size
    pad = 1 if m == 1 else 0  # rtamt needs two samples: repeat a lone one (min/max unchanged)
    data: dict[str, list[float]] = {"time": np.arange(m + pad, dtype=float).tolist()}
    for n in used:
        base = n.removesuffix(_PROP)
        x = np.asarray(sig[base], float)
        if x.shape != t.shape:
            raise ValueError(f"{where}: signal {base!r} has shape {x.shape}, 't' has {t.shape}")
        if np.isnan(x).any():
            raise ValueError(f"{where}: signal {base!r} contains NaN")
        if base in BOOL_SIGNALS:
            x = _block_max(x, k) if base == "ca_rise" else x[::k]
            x = np.where(x > 0.5, LARGE, -LARGE) if n.endswith(_PROP) else x
        else:
            x = _finite(x)[::k]
        data[n] = np.concatenate([x, x[-1:]]).tolist() if pad else x.tolist()
    spec = _spec(_render(toks, dt * k), used, where, req.formula)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        out = spec.evaluate(data)
    return float(out[0][1])


def _block_max(x: np.ndarray, k: int) -> np.ndarray:
    if k == 1:
        return x
    pad = (-x.size) % k
    return np.concatenate([x, np.full(pad, -np.inf)]).reshape(-1, k).max(axis=1)


def stl_pis(reqs: list[StlRequirement], trace_or_signals: Trace | Mapping[str, np.ndarray]) -> dict[str, float]:
    """The PI ``stl.<name>`` of every requirement (signals derived once)."""
    sig = signals_from_trace(trace_or_signals) if isinstance(trace_or_signals, Trace) else trace_or_signals
    return {r.key: evaluate_stl(r, sig) for r in reqs}


def stl_thresholds(reqs: list[StlRequirement]) -> list[Threshold]:
    """The gate of every requirement: ``stl.<name>`` with ``{min: 0}``."""
    return [Threshold(r.key, min=0.0) for r in reqs]
