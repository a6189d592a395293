"""``stack/small_linalg.py`` against NumPy's BLAS/LAPACK, bit for bit, and its fallbacks.

The module writes out the rounding of OpenBLAS's small dgemm/dgemv/ddot kernels and of its dgesv (measured on
the project's machine: OpenBLAS 0.3.30/0.3.31, SkylakeX kernels). That identity is a property of the BLAS the
machine runs, so the bit-for-bit comparisons first ask ``small_linalg.numpy_mismatches`` whether NumPy's BLAS
here is the modelled one and skip with that reason where it is not (the kernels are then still deterministic:
their results depend on nothing but their inputs). Each operation is compared on 20,000 seeded random cases:
entries over six decades of scale with exact zeros and signed zeros, covariance-like SPD matrices as the tracker
and the AIS fusion solve, and small-integer matrices whose pivots tie. The former forms are the NumPy
expressions the kernels replaced (``A @ B``, ``A @ x``, ``x @ A``, ``x @ y``, ``np.linalg.inv``,
``np.linalg.solve``).
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from pytest_mass_baseline import small_linalg as sl

CASES = 20_000
_MISMATCHES = sl.numpy_mismatches()
needs_modelled_blas = pytest.mark.skipif(
    _MISMATCHES != 0, reason=f"NumPy's BLAS on this machine is not the modelled OpenBLAS kernel "
    f"({_MISMATCHES} of 300 probes differ): bit identity with it does not apply here")


@njit
def _numba_inv(S):  # pragma: no cover - jit
    """The former form inside the kernels: numba's LAPACK ``solve(S, I)``."""
    return np.linalg.solve(S, np.eye(S.shape[0]))


def _entries(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Normal entries times exp(U(-3, 3)), 10 % exact +0.0 and 2 % -0.0."""
    a = rng.standard_normal(shape) * np.exp(rng.uniform(-3.0, 3.0, shape))
    a[rng.random(shape) < 0.1] = 0.0
    a[rng.random(shape) < 0.02] = -0.0
    return a


def _spd(rng: np.random.Generator, n: int, count: int) -> np.ndarray:
    """Covariance-like matrices: A A' + s I with A's rows and s over ten decades."""
    a = rng.standard_normal((count, n, n)) * np.exp(rng.uniform(-3.0, 3.0, (count, n, 1)))
    return a @ np.swapaxes(a, 1, 2) + np.exp(rng.uniform(-5.0, 5.0, (count, 1, 1))) * np.eye(n)


def _square(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    if kind == "spd":
        return _spd(rng, n, CASES)
    if kind == "ints":
        return rng.integers(-3, 4, (CASES, n, n)).astype(float) + 0.0
    return _entries(rng, (CASES, n, n))


def _count_bad(pairs) -> int:
    return sum(np.asarray(a).tobytes() != np.asarray(b).tobytes() for a, b in pairs)


@needs_modelled_blas
@pytest.mark.parametrize(("n", "k", "m"), [(4, 4, 4), (4, 2, 2), (4, 2, 4), (2, 4, 4), (4, 4, 2), (2, 2, 2)])
def test_matmul_is_numpy(n: int, k: int, m: int) -> None:
    rng = np.random.default_rng(100 * n + 10 * k + m)
    A, B = _entries(rng, (CASES, n, k)), _entries(rng, (CASES, k, m))
    assert _count_bad((sl.matmul(a, b), a @ b) for a, b in zip(A, B, strict=True)) == 0
    # A @ B.T with B.T a transposed view, as (F @ P) @ F.T and the Joseph form write it
    Bt = np.ascontiguousarray(np.swapaxes(B, 1, 2))
    assert _count_bad((sl.matmul_bt(a, b), a @ b.T) for a, b in zip(A, Bt, strict=True)) == 0


@needs_modelled_blas
@pytest.mark.parametrize("m", [2, 4])
def test_joseph_is_numpy(m: int) -> None:
    """The Joseph form ``(I_KH @ P) @ I_KH.T + (K @ R) @ K.T`` as the kernels wrote it with NumPy's products."""
    rng = np.random.default_rng(40 + m)
    I_KH, P = _entries(rng, (CASES, 4, 4)), _spd(rng, 4, CASES)
    K, R = _entries(rng, (CASES, 4, m)), _spd(rng, m, CASES)
    out, scratch = np.empty((4, 4)), np.empty((4, 4 + m))
    bad = 0
    for a, p, k, r in zip(I_KH, P, K, R, strict=True):
        sl.joseph(a, p, k, r, out, scratch)
        bad += out.tobytes() != ((a @ p) @ a.T + (k @ r) @ k.T).tobytes()
    assert bad == 0


@needs_modelled_blas
@pytest.mark.parametrize(("n", "k"), [(4, 4), (2, 4), (4, 2), (2, 2)])
def test_matvec_is_numpy(n: int, k: int) -> None:
    rng = np.random.default_rng(10 * n + k)
    A, x = _entries(rng, (CASES, n, k)), _entries(rng, (CASES, k))
    assert _count_bad((sl.matvec(a, v), a @ v) for a, v in zip(A, x, strict=True)) == 0


@needs_modelled_blas
@pytest.mark.parametrize("k", [4, 2])
def test_vecmat_and_dot_are_numpy(k: int) -> None:
    rng = np.random.default_rng(7 + k)
    A, x, y = _entries(rng, (CASES, k, 4)), _entries(rng, (CASES, k)), _entries(rng, (CASES, k))
    assert _count_bad((sl.vecmat(v, a), v @ a) for a, v in zip(A, x, strict=True)) == 0
    assert _count_bad((sl.dot(v, w), v @ w) for v, w in zip(x, y, strict=True)) == 0


@needs_modelled_blas
@pytest.mark.parametrize("n", [2, 4])
@pytest.mark.parametrize("kind", ["spd", "entries", "ints"])
def test_inv_and_solve_are_numpy(n: int, kind: str) -> None:
    rng = np.random.default_rng(n + len(kind))
    Ss, ys = _square(rng, n, kind), _entries(rng, (CASES, n))
    bad = singular = 0
    for S, y in zip(Ss, ys, strict=True):
        try:
            ref_inv, ref_x = np.linalg.inv(S), np.linalg.solve(S, y)
        except np.linalg.LinAlgError:
            singular += 1
            with pytest.raises(np.linalg.LinAlgError):
                sl.inv(S)
            with pytest.raises(np.linalg.LinAlgError):
                sl.solve(S, y)
            continue
        bad += _count_bad([(sl.inv(S), ref_inv), (sl.solve(S, y), ref_x)])
    assert bad == 0
    assert singular < CASES // 5  # the cases are mostly regular (ints: ~12 % singular at n = 2)


def test_outside_the_model_is_lapack() -> None:
    """Sizes, non-finite matrices and singular ones go to numba's LAPACK call: its results and its errors."""
    rng = np.random.default_rng(3)
    S3 = _spd(rng, 3, 1)[0]
    assert np.allclose(sl.inv(S3) @ S3, np.eye(3))
    assert np.allclose(S3 @ sl.solve(S3, np.ones(3)), np.ones(3))
    bad = np.eye(4)
    bad[1, 2] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        sl.inv(bad)
    with pytest.raises(np.linalg.LinAlgError):
        sl.solve(np.eye(4), np.array([1.0, np.inf, 0.0, 0.0]))
    with pytest.raises(np.linalg.LinAlgError):
        sl.inv(np.ones((2, 2)))
    tiny = np.eye(2) * 1e-310  # subnormal pivots: not modelled, numba's LAPACK call (here inf and NaNs) itself
    assert sl.inv(tiny).tobytes() == _numba_inv(tiny).tobytes()


def test_results_depend_only_on_inputs() -> None:
    """Whatever the machine's BLAS: the same inputs give the same bits, and products with the identity are exact."""
    rng = np.random.default_rng(11)
    A, S = _entries(rng, (4, 4)), _spd(rng, 4, 1)[0]
    first = (sl.matmul(A, S), sl.inv(S), sl.solve(S, A[0]), sl.matvec(A, A[1]), sl.vecmat(A[2], S))
    again = (sl.matmul(A.copy(), S.copy()), sl.inv(S.copy()), sl.solve(S.copy(), A[0].copy()),
             sl.matvec(A.copy(), A[1].copy()), sl.vecmat(A[2].copy(), S.copy()))
    assert _count_bad(zip(first, again, strict=True)) == 0
    B = rng.standard_normal((4, 4))
    assert np.array_equal(sl.matmul(B, np.eye(4)), B) and np.array_equal(sl.matmul(np.eye(4), B), B)
    assert np.array_equal(sl.inv(np.diag([2.0, 4.0, 0.5, 8.0])), np.diag([0.5, 0.25, 2.0, 0.125]))
