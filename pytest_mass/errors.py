"""Error types of pytest-mass.

Every user-facing input error (a scenario, a weather or radar profile, a port package) is a
:class:`MassError`: it names the file, the line (when known), the field path and what is allowed,
and the pytest plugin reports it as a clean collection error of that file only, never a traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from pathlib import Path


class MassError(ValueError):
    """A clear, user-facing input error.

    ``file``: the offending file (or ``None`` for an in-memory mapping); ``line``: 1-based line;
    ``field``: a dotted field path such as ``targets[1].speed_mps``; ``message``: what is wrong and
    what is allowed.
    """

    kind = "input error"

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.file = str(file) if file is not None else None
        self.line = line
        self.field = field
        super().__init__(self.format())

    def format(self) -> str:
        where = self.file or "<mapping>"
        if self.line is not None:
            where += f":{self.line}"
        field = f" field '{self.field}':" if self.field else ""
        return f"{where}: {self.kind}:{field} {self.message}"

    def __str__(self) -> str:  # keep str() in sync after attributes are filled in late
        return self.format()


class ScenarioError(MassError):
    """A scenario file is invalid."""

    kind = "scenario error"


class ProfileError(MassError):
    """A weather or radar profile is invalid."""

    kind = "profile error"


class PortError(MassError):
    """A port package, tile or query is invalid."""

    kind = "port error"


class SimulationError(RuntimeError):
    """The simulation reached a non-finite or impossible state (names the vessel and the time)."""


def suggest(name: str, allowed: Iterable[str]) -> str:
    """Return ' (did you mean X?)' for the closest allowed name, or ''."""
    match = difflib.get_close_matches(name, list(allowed), n=1, cutoff=0.6)
    return f" (did you mean '{match[0]}'?)" if match else ""
