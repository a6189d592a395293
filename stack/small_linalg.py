"""Small dense linear algebra in numba that rounds as OpenBLAS does: products, inverses and solves of 2 x 2 and 4 x 4.

Issue 19, session 7. Inside numba, ``a @ b`` and ``np.linalg.solve`` call BLAS/LAPACK (scipy's OpenBLAS), which
costs ~0.5-1 us per call whatever the size; the tracker and the AIS fusion make dozens of such calls per scan on
4 x 4 matrices. This module computes the same results with plain loops, in the order and with the fused
multiply-adds of the OpenBLAS kernels (0.3.30/0.3.31, DYNAMIC_ARCH, SkylakeX core; kernel sources:
github.com/OpenMathLib/OpenBLAS ``kernel/x86_64``, ``lapack/getf2``, ``lapack/getrs``, ``driver/level2``,
``kernel/generic/trsm_kernel_*``), so the bits are BLAS's (measured on this machine: 0 mismatches in 200,000
random cases per operation and shape, with zeros, signed zeros, 6 decades of scale, integer matrices with pivot
ties; ``tests/test_small_linalg.py`` re-checks against NumPy where the running machine's BLAS is this one):

* :func:`matmul` / :func:`matmul_bt` (``A @ B`` / ``A @ B.T``, dgemm's small-matrix kernel; ``*_to`` in place,
  :func:`joseph` the Joseph form of four of them): each entry is a fused multiply-add chain over k from +0.0,
  ``acc = fma(a_ip, b_pj, acc)``;
* :func:`matvec` / :func:`matvec_to` (``A @ x``, dgemv_t): 4 columns: ``(0 + a0 x0 + a2 x2) + (0 + a1 x1 + a3 x3)`` with rounded
  products (two SIMD lanes, then a horizontal add); 2 columns: ``0 + fma(a0, x0, a1 x1)``;
* :func:`vecmat` (``x @ A``, dgemv_n, 2 or 4 rows, 4 columns): ``0 + fma(a3, x3, fma(a2, x2, fma(a0, x0,
  a1 x1)))``;
* :func:`dot` (``x @ y``, ddot): a fused multiply-add chain from +0.0;
* :func:`inv` (``np.linalg.solve(S, I)`` = NumPy's ``inv``) and :func:`solve` (``np.linalg.solve(S, y)``),
  dgesv: OpenBLAS's left-looking ``getf2`` (pivots applied to the column, ``b_i -= dot`` above the diagonal,
  ``b_i = fma(-1, dot, b_i)`` below it, first largest ``|b_i|`` as pivot, the column below scaled by
  ``1 / pivot``), then for a matrix right-hand side ``trsm`` (forward with the unit lower factor, backward with
  the reciprocal of the diagonal, ``c_k = fma(-b_i, a_ki, c_k)``) and for a vector ``trsv`` (the same with a
  division by the diagonal); :func:`inv_to` and :func:`solve_to` into given arrays.

Anything outside what was measured (other shapes, a non-finite operand of a solve, a zero or subnormal pivot)
goes to numba's BLAS/LAPACK call itself, so the results and the errors (``LinAlgError`` of a singular or
non-finite matrix) stay the former ones. Products of non-finite operands give inf and NaN where BLAS does; the
sign and payload of such a NaN are not modelled. No fastmath: the order above is the order of the code.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

_DBL_MIN = 2.2250738585072014e-308


@intrinsic
def fma(typingctx, a, b, c):  # noqa: ARG001 - numba's intrinsic signature
    """``a * b + c`` rounded once (``llvm.fma.f64``, the FMA instruction), for float64 arguments."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):  # noqa: ARG001
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, inline="always")
def _chains(A, B, C, n, k, m):  # pragma: no cover - jit
    """``C[:n, :m] = A[:n, :k] @ B[:k, :m]``, each entry a fused multiply-add chain over k from +0.0 (inlined, so
    constant sizes unroll: the independent chains interleave, each in its own order)."""
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for p in range(k):
                acc = fma(A[i, p], B[p, j], acc)
            C[i, j] = acc


@njit(cache=True)
def matmul_to(A, B, C):  # pragma: no cover - jit
    """``C[:] = A @ B`` of 2-D float64 arrays (any layout; ``C`` overlaps neither): each entry a fused
    multiply-add chain over k from +0.0 (:func:`_chains`, with constant sizes where they are 2 or 4: twice as
    fast, the same operations). Writing into ``C`` saves the allocation (~0.3 us in numba)."""
    n, k = A.shape
    m = B.shape[1]
    if n == 4 and k == 4 and m == 4:
        _chains(A, B, C, 4, 4, 4)
    elif n == 4 and k == 4 and m == 2:
        _chains(A, B, C, 4, 4, 2)
    elif n == 4 and k == 2 and m == 2:
        _chains(A, B, C, 4, 2, 2)
    elif n == 4 and k == 2 and m == 4:
        _chains(A, B, C, 4, 2, 4)
    elif n == 2 and k == 4 and m == 2:
        _chains(A, B, C, 2, 4, 2)
    elif n == 2 and k == 4 and m == 4:
        _chains(A, B, C, 2, 4, 4)
    elif n == 2 and k == 2 and m == 2:
        _chains(A, B, C, 2, 2, 2)
    else:
        _chains(A, B, C, n, k, m)


@njit(cache=True)
def matmul_bt_to(A, B, C):  # pragma: no cover - jit
    """``C[:] = A @ B.T`` (any layouts; ``C`` overlaps neither): :func:`matmul_to` of the transposed view
    (BLAS' chain does not depend on the operands' layout)."""
    matmul_to(A, B.T, C)


@njit(cache=True)
def matmul(A, B):  # pragma: no cover - jit
    """``A @ B`` of 2-D float64 arrays (any layout), a new array (:func:`matmul_to`)."""
    C = np.empty((A.shape[0], B.shape[1]))
    matmul_to(A, B, C)
    return C


@njit(cache=True)
def matmul_bt(A, B):  # pragma: no cover - jit
    """``A @ B.T`` of 2-D float64 arrays (any layout), a new array (:func:`matmul_bt_to`)."""
    C = np.empty((A.shape[0], B.shape[0]))
    matmul_bt_to(A, B, C)
    return C


@njit(cache=True)
def matvec_to(A, x, y):  # pragma: no cover - jit
    """``y[:] = A @ x`` (dgemv_t) for A with 4 or 2 columns (see the module docstring); other widths call BLAS.
    ``y`` overlaps neither operand."""
    n, k = A.shape
    if k == 4:
        for i in range(n):
            y[i] = ((0.0 + A[i, 0] * x[0]) + A[i, 2] * x[2]) + ((0.0 + A[i, 1] * x[1]) + A[i, 3] * x[3])
    elif k == 2:
        for i in range(n):
            y[i] = 0.0 + fma(A[i, 0], x[0], A[i, 1] * x[1])
    else:
        y[:] = np.ascontiguousarray(A) @ np.ascontiguousarray(x)


@njit(cache=True)
def matvec(A, x):  # pragma: no cover - jit
    """``A @ x`` (:func:`matvec_to`), a new array."""
    y = np.empty(A.shape[0])
    matvec_to(A, x, y)
    return y


@njit(cache=True)
def joseph(I_KH, P, K, R, out, T):  # pragma: no cover - jit
    """``out[:] = (I_KH @ P) @ I_KH.T + (K @ R) @ K.T`` (the Joseph-form covariance of a Kalman update, n x n with
    K n x m), product by product as :func:`matmul_to` / :func:`matmul_bt_to` and the sum entry by entry, with the
    scratch ``T`` (n x (n + m)) instead of five temporaries. ``out`` and ``T`` overlap no operand."""
    n, m = K.shape
    matmul_to(I_KH, P, T[:, :n])  # I_KH @ P
    matmul_to(K, R, T[:, n:n + m])  # K @ R
    if n == 4 and m == 2:
        _joseph_sum(I_KH, K, out, T, 4, 2)
    elif n == 4 and m == 4:
        _joseph_sum(I_KH, K, out, T, 4, 4)
    else:
        _joseph_sum(I_KH, K, out, T, n, m)


@njit(cache=True, inline="always")
def _joseph_sum(I_KH, K, out, T, n, m):  # pragma: no cover - jit
    """:func:`joseph`'s ``out = T[:, :n] @ I_KH.T + T[:, n:] @ K.T``, entry by entry (inlined: constant sizes)."""
    for i in range(n):
        for j in range(n):
            a = 0.0
            for p in range(n):
                a = fma(T[i, p], I_KH[j, p], a)
            b = 0.0
            for p in range(m):
                b = fma(T[i, n + p], K[j, p], b)
            out[i, j] = a + b


@njit(cache=True)
def vecmat(x, A):  # pragma: no cover - jit
    """``x @ A`` (dgemv_n) for A with 4 or 2 rows and 4 columns (see the module docstring); other shapes call
    BLAS."""
    k, m = A.shape
    if m != 4 or not (k == 4 or k == 2):
        return np.ascontiguousarray(x) @ np.ascontiguousarray(A)
    y = np.empty(m)
    for j in range(m):
        s = fma(A[0, j], x[0], A[1, j] * x[1])
        if k == 4:
            s = fma(A[2, j], x[2], s)
            s = fma(A[3, j], x[3], s)
        y[j] = 0.0 + s
    return y


@njit(cache=True)
def dot(x, y):  # pragma: no cover - jit
    """``x @ y`` of 1-D float64 arrays shorter than 16 (ddot's tail loop: a fused multiply-add chain from +0.0);
    longer ones call BLAS."""
    n = x.shape[0]
    if n >= 16:
        return np.ascontiguousarray(x) @ np.ascontiguousarray(y)
    acc = 0.0
    for i in range(n):
        acc = fma(y[i], x[i], acc)
    return acc


@njit(cache=True)
def _finite(a):  # pragma: no cover - jit
    """Whether every entry of the 2-D array ``a`` (any layout) is finite."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not np.isfinite(a[i, j]):
                return False
    return True


@njit(cache=True)
def _finite_vec(a):  # pragma: no cover - jit
    """Whether every entry of the 1-D array ``a`` is finite."""
    for v in a:  # noqa: SIM110 - numba has no all() of a generator
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True)
def _lu_to(S, a, piv):  # pragma: no cover - jit
    """OpenBLAS ``dgetf2`` of the n x n matrix ``S`` (n <= 4: its GEMV and DOT calls take their tail loops) into
    ``a`` (the L\\U factors) and ``piv`` (the pivot rows); True where the factorisation is the modelled one (no
    zero or subnormal pivot)."""
    n = S.shape[0]
    for i in range(n):
        for j in range(n):
            a[i, j] = S[i, j]
    for j in range(n):
        for i in range(j):  # the earlier row interchanges, applied to column j
            ip = piv[i]
            if ip != i:
                t = a[i, j]
                a[i, j] = a[ip, j]
                a[ip, j] = t
        for i in range(1, j):  # b_i -= DOTU(L[i, :i], b[:i]) (strided ddot: chain, then + 0.0)
            t = 0.0
            for p in range(i):
                t = fma(a[i, p], a[p, j], t)
            a[i, j] = a[i, j] - (t + 0.0)
        if j > 0:  # b[j:] += -1 * L[j:, :j] b[:j] (dgemv_n's tail rows)
            for i in range(j, n):
                t = 0.0
                for p in range(j):
                    t = fma(a[i, p], a[p, j], t)
                a[i, j] = fma(-1.0, t, a[i, j])
        jp = j  # idamax: the first largest |b_i|
        mx = abs(a[j, j])
        for i in range(j + 1, n):
            if abs(a[i, j]) > mx:
                mx = abs(a[i, j])
                jp = i
        piv[j] = jp
        p = a[jp, j]
        if not abs(p) >= _DBL_MIN:
            return False
        r = 1.0 / p
        if jp != j:
            for c in range(j + 1):
                t = a[j, c]
                a[j, c] = a[jp, c]
                a[jp, c] = t
        for i in range(j + 1, n):
            a[i, j] = r * a[i, j]
    return True


@njit(cache=True)
def inv_to(S, B, a, piv):  # pragma: no cover - jit
    """``B[:] = np.linalg.solve(S, np.eye(n))`` (the bits of NumPy's ``np.linalg.inv(S)``) for n = 2 or 4, with
    the scratch ``a`` (n x n) and ``piv`` (n integers): dgetf2, the row interchanges of I, then dtrsm forward
    (unit L) and backward (U, by the reciprocal of its diagonal). Other sizes, a non-finite S or a zero or
    subnormal pivot: LAPACK itself (and its ``LinAlgError``). ``B`` and ``a`` overlap nothing."""
    n = S.shape[0]
    if not ((n == 2 or n == 4) and S.shape[1] == n and _finite(S) and _lu_to(S, a, piv)):
        B[:, :] = np.linalg.solve(np.ascontiguousarray(S), np.eye(n))
    elif n == 4:
        _inv_lu(B, a, piv, 4)
    else:
        _inv_lu(B, a, piv, 2)


@njit(cache=True, inline="always")
def _inv_lu(B, a, piv, n):  # pragma: no cover - jit
    """:func:`inv_to` after the factorisation: the row interchanges of I, then dtrsm forward and backward (inlined:
    constant sizes)."""
    for i in range(n):
        for c in range(n):
            B[i, c] = 1.0 if i == c else 0.0
    for i in range(n):
        ip = piv[i]
        if ip != i:
            for c in range(n):
                t = B[i, c]
                B[i, c] = B[ip, c]
                B[ip, c] = t
    for c in range(n):
        for i in range(n):
            bb = B[i, c]
            for k in range(i + 1, n):
                B[k, c] = fma(-bb, a[k, i], B[k, c])
        for i in range(n - 1, -1, -1):
            bb = B[i, c] * (1.0 / a[i, i])
            B[i, c] = bb
            for k in range(i):
                B[k, c] = fma(-bb, a[k, i], B[k, c])


@njit(cache=True)
def inv(S):  # pragma: no cover - jit
    """``np.linalg.solve(S, np.eye(n))`` (:func:`inv_to`), a new array."""
    n = S.shape[0]
    B = np.empty((n, n))
    inv_to(S, B, np.empty((n, n)), np.empty(n, np.int64))
    return B


@njit(cache=True)
def solve_to(S, y, b, a, piv):  # pragma: no cover - jit
    """``b[:] = np.linalg.solve(S, y)`` of a vector ``y`` for n = 2 or 4, with the scratch ``a`` (n x n) and
    ``piv`` (n integers): dgetf2, the row interchanges of y, then dtrsv forward (unit L) and backward (U, dividing
    by its diagonal). Other sizes, a non-finite S or y or a zero or subnormal pivot: LAPACK itself (and its
    ``LinAlgError``). ``b`` and ``a`` overlap nothing."""
    n = S.shape[0]
    if not ((n == 2 or n == 4) and S.shape[1] == n and _finite(S) and _finite_vec(y) and _lu_to(S, a, piv)):
        b[:] = np.linalg.solve(np.ascontiguousarray(S), np.ascontiguousarray(y))
        return
    for i in range(n):
        b[i] = y[i]
    for i in range(n):
        ip = piv[i]
        if ip != i:
            t = b[i]
            b[i] = b[ip]
            b[ip] = t
    for i in range(n):
        for k in range(i + 1, n):
            b[k] = fma(-b[i], a[k, i], b[k])
    for i in range(n - 1, -1, -1):
        b[i] = b[i] / a[i, i]
        for k in range(i):
            b[k] = fma(-b[i], a[k, i], b[k])


@njit(cache=True)
def solve(S, y):  # pragma: no cover - jit
    """``np.linalg.solve(S, y)`` of a vector ``y`` (:func:`solve_to`), a new array."""
    n = S.shape[0]
    b = np.empty(n)
    solve_to(S, y, b, np.empty((n, n)), np.empty(n, np.int64))
    return b


def numpy_mismatches(cases: int = 300, seed: int = 0) -> int:
    """How many of ``cases`` random products, inverses and solves of 4 x 4 (and 2 x 2) matrices differ in any bit
    between this module and NumPy on the running machine (0 where its BLAS is the one modelled). For tests that
    compare bits with NumPy: they apply only where this is 0."""
    rng = np.random.default_rng(seed)
    bad = 0
    for _ in range(cases):
        A, B = rng.standard_normal((4, 4)), rng.standard_normal((4, 4))
        S = A @ A.T + np.eye(4)
        x = rng.standard_normal(4)
        S2 = np.ascontiguousarray(S[:2, :2])
        pairs = ((matmul(A, B), A @ B), (matvec(A, x), A @ x), (matvec(A[:, :2], x[:2]), A[:, :2] @ x[:2]),
                 (vecmat(x, A), x @ A), (inv(S), np.linalg.inv(S)), (inv(S2), np.linalg.inv(S2)),
                 (solve(S, x), np.linalg.solve(S, x)))
        bad += any(a.tobytes() != b.tobytes() for a, b in pairs)
    return bad
