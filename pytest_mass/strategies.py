"""Hypothesis strategies for generated encounters (filled in by issue 9)."""

from __future__ import annotations


def _hypothesis_setup_hook() -> None:
    """Entry point of the ``hypothesis`` group: register ``st.from_type(Scenario)``."""
    from hypothesis import strategies as st

    from .scenario import Scenario

    st.register_type_strategy(Scenario, st.deferred(lambda: encounters()))


def encounters(*args, **kwargs):  # pragma: no cover - replaced in issue 9
    raise NotImplementedError("pytest_mass.strategies.encounters is not implemented yet")
