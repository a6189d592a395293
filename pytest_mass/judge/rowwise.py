"""Row-wise reductions of (N, k) arrays with a few columns (k = 2..4), computed column by column.

NumPy reduces ``axis=1`` of an (N, 2) array with one inner loop of length 2 per row, which is 10-20x
slower than the same operation on the k strided columns (measured on 41,300 x 2 east-north points:
``min(axis=0)`` 978 us against 61 us by columns, ``isfinite(p).all(axis=1)`` 584 us against 29 us).
Each function here performs the same floating-point operations in the same order as the NumPy call
it replaces, so the results are the same bits (``tests/test_rowwise.py``): ``min``/``max``/``and``/
``or`` are exact; :func:`row_norm` is ``np.linalg.norm(v, axis=1)``, i.e. ``sqrt((v0*v0 + v1*v1) + ...)``
with one rounding per product and per addition, left to right (NumPy's ``add.reduce`` over a length-k
axis with k < 8 adds in order). The same holds for selecting rows: ``v[mask]`` with a boolean row mask
copies an (N, 2) array row by row, 1.1 ms for 41,300 rows where ``np.compress`` takes 60 us
(:func:`rows_where`, the same values).
"""

from __future__ import annotations

import numpy as np


def _columns(v: np.ndarray, stacked: bool = False) -> np.ndarray:
    """``v`` as an (N, k) array with k >= 1 (``stacked``: (..., N, k) too)."""
    a = np.asarray(v)
    if a.ndim < 2 or (a.ndim > 2 and not stacked) or a.shape[-1] == 0:
        more = " (or more axes before k)" if stacked else ""
        raise ValueError(f"expected an (N, k) array with k >= 1{more}, got shape {a.shape}")
    return a


def row_norm(v: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(v, axis=-1)`` of an (..., k) float array (e.g. (N, 2) or (K, N, 2)), bit for bit."""
    a = _columns(np.asarray(v, dtype=np.float64), stacked=True)
    # ||v_i|| = sqrt(sum_j v_ij^2), summed left to right as NumPy's reduce over a short axis does
    s = a[..., 0] * a[..., 0]
    for j in range(1, a.shape[-1]):
        s = s + a[..., j] * a[..., j]
    return np.sqrt(s)


def rows_all(mask: np.ndarray) -> np.ndarray:
    """``mask.all(axis=1)`` of an (N, k) boolean array."""
    m = _columns(mask)
    out = m[:, 0].astype(bool, copy=True)
    for j in range(1, m.shape[1]):
        out &= m[:, j]
    return out


def rows_any(mask: np.ndarray) -> np.ndarray:
    """``mask.any(axis=1)`` of an (N, k) boolean array."""
    m = _columns(mask)
    out = m[:, 0].astype(bool, copy=True)
    for j in range(1, m.shape[1]):
        out |= m[:, j]
    return out


def rows_finite(v: np.ndarray) -> np.ndarray:
    """``np.isfinite(v).all(axis=1)``: the rows of an (N, k) float array with every entry finite."""
    a = _columns(v)
    out = np.isfinite(a[:, 0])
    for j in range(1, a.shape[1]):
        out &= np.isfinite(a[:, j])
    return out


def rows_where(v: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``v[mask]`` for a boolean mask over the first axis of ``v`` (a new array: ``np.compress``, the same
    rows in the same order)."""
    a = np.asarray(v)
    m = np.asarray(mask)
    if m.dtype != np.bool_ or m.shape != a.shape[:1]:
        raise ValueError(f"rows_where: expected a boolean mask of shape {a.shape[:1]}, got {m.dtype} {m.shape}")
    return np.compress(m, a, axis=0)


def column_min(v: np.ndarray) -> np.ndarray:
    """``v.min(axis=0)`` of an (N, k) array with N >= 1 (NaN propagates as in NumPy)."""
    a = _columns(v)
    return np.array([a[:, j].min() for j in range(a.shape[1])], dtype=a.dtype)


def column_max(v: np.ndarray) -> np.ndarray:
    """``v.max(axis=0)`` of an (N, k) array with N >= 1 (NaN propagates as in NumPy)."""
    a = _columns(v)
    return np.array([a[:, j].max() for j in range(a.shape[1])], dtype=a.dtype)
