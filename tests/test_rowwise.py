"""``judge.rowwise``: each column-wise form gives NumPy's axis reduction bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from pytest_mass.judge import rowwise


def _samples(k: int) -> list[np.ndarray]:
    rng = np.random.default_rng(19 + k)
    wide = rng.standard_normal((5000, k)) * 10.0 ** rng.uniform(-8, 8, (5000, k))
    special = np.array([[np.nan] * k, [np.inf] * k, [-np.inf] + [1.0] * (k - 1), [0.0] * k, [-0.0] * k,
                        [1e308] * k, [5e-324] * k])
    return [wide, special, np.concatenate([wide[:100], special])]


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_row_norm_is_numpys_norm(k: int) -> None:
    for v in _samples(k):
        np.testing.assert_array_equal(rowwise.row_norm(v), np.linalg.norm(v, axis=1), strict=True)
        assert rowwise.row_norm(v).tobytes() == np.linalg.norm(v, axis=1).tobytes()


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_masks_and_extrema_are_numpys(k: int) -> None:
    for v in _samples(k):
        m = v > 0.0
        np.testing.assert_array_equal(rowwise.rows_all(m), m.all(axis=1), strict=True)
        np.testing.assert_array_equal(rowwise.rows_any(m), m.any(axis=1), strict=True)
        np.testing.assert_array_equal(rowwise.rows_finite(v), np.isfinite(v).all(axis=1), strict=True)
        assert rowwise.column_min(v).tobytes() == v.min(axis=0).tobytes()
        assert rowwise.column_max(v).tobytes() == v.max(axis=0).tobytes()


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_rows_where_is_boolean_indexing(k: int) -> None:
    for v in [*_samples(k), np.zeros((0, k)), np.arange(24.0).reshape(-1, k, 1)[: 24 // k]]:
        for m in (np.isfinite(v).all(axis=tuple(range(1, v.ndim))), np.ones(len(v), bool), np.zeros(len(v), bool)):
            got, want = rowwise.rows_where(v, m), v[m]
            assert got.shape == want.shape and got.dtype == want.dtype and got.tobytes() == want.tobytes()
    with pytest.raises(ValueError, match="boolean mask of shape"):
        rowwise.rows_where(np.zeros((3, 2)), np.ones(2, bool))
    with pytest.raises(ValueError, match="boolean mask of shape"):
        rowwise.rows_where(np.zeros((3, 2)), np.array([0, 1, 2]))


def test_row_norm_over_the_last_axis_of_stacks() -> None:
    v = np.random.default_rng(7).standard_normal((5, 300, 2)) * 1e3
    assert rowwise.row_norm(v).tobytes() == np.linalg.norm(v, axis=2).tobytes()


def test_wrong_shapes_are_refused() -> None:
    with pytest.raises(ValueError, match=r"\(N, k\)"):
        rowwise.row_norm(np.zeros(3))
    with pytest.raises(ValueError, match=r"\(N, k\)"):
        rowwise.rows_all(np.zeros((3, 0), bool))
