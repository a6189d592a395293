"""interfaces.wrap_angles is interfaces.wrap_angle of an array, bit for bit (NumPy's float remainder)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pytest_mass.interfaces import TWO_PI, wrap_angle, wrap_angles


def _values() -> np.ndarray:
    rng = np.random.default_rng(0)
    edge = np.array([0.0, -0.0, TWO_PI, -TWO_PI, 2 * TWO_PI, -2 * TWO_PI, 3 * TWO_PI, math.pi, -math.pi,
                     3 * math.pi, -3 * math.pi])
    edge = np.concatenate([edge, np.nextafter(edge, np.inf), np.nextafter(edge, -np.inf),
                           [1e-300, -1e-300, 5e-324, -5e-324, np.inf, -np.inf, np.nan, -np.nan, 1e308, -1e308]])
    with np.errstate(over="ignore"):
        wide = rng.standard_normal(200_000) * 10.0 ** rng.uniform(-320, 308, 200_000)
    x = np.concatenate([rng.uniform(-15.0, 15.0, 400_000), rng.uniform(-30.0, 30.0, 100_000), wide, edge])
    return np.concatenate([x, x + math.pi, x - math.pi, edge + 1.0])


@pytest.mark.parametrize("start", [-math.pi, 0.0, 1.0, math.pi, 0])
def test_wrap_angles_is_wrap_angle_bit_for_bit(start: float) -> None:
    x = _values()
    with np.errstate(invalid="ignore"):
        want = wrap_angle(x, start)
    got = wrap_angles(x, start)
    assert got.dtype == np.float64 and got.shape == x.shape
    assert np.count_nonzero(got.view(np.int64) != want.view(np.int64)) == 0


def test_wrap_angles_keeps_the_shape_and_takes_views() -> None:
    z = np.random.default_rng(3).uniform(-20.0, 20.0, (3, 50))
    for v in (z, z[:, ::2], z.T, z[0], np.float64(7.0) * np.ones(()), np.zeros((0, 2))):
        got = wrap_angles(v)
        assert got.shape == np.shape(v) and got.tobytes() == np.asarray(wrap_angle(v)).tobytes()
    assert not np.shares_memory(wrap_angles(z), z)
