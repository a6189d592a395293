"""The trackers' constant-velocity Kalman filter, for one track or a stack of tracks at once.

Equations: filterpy 1.4's ``KalmanFilter.predict``/``update`` (Labbe; Bar-Shalom, Li & Kirubarajan
2001, ch. 5), constant-velocity model with discrete white-noise acceleration, state
``[east, north, v_east, v_north]``, Joseph-form covariance update.

:class:`KalmanCV` filters one track with NumPy's ``dot`` and ``linalg.inv`` (bit-identical to
filterpy, tests/test_perf_kf.py). :func:`predict_many` and :func:`update_many` apply the same
equations to N tracks in one call (issue 19: the tracker updates up to a hundred tracks per scan):
``np.matmul`` of a stack runs the same BLAS routine (gemm, gemv) on each matrix as ``np.dot`` of
the single matrices, and ``np.linalg.inv`` of a stack the same LAPACK call per matrix, so the
results are the single-track results bit for bit (tests/test_kalman_batch.py; an operand order
that BLAS evaluates differently, e.g. ``x @ F.T`` for ``F x``, is not).
"""

from __future__ import annotations

import numpy as np

from .scan_kernels import cv_stack

_I4 = np.eye(4)


def cv_matrices(dt_s: float, accel_sigma_mps2: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition and process noise of the CV model with discrete white-noise acceleration."""
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt_s
    q = accel_sigma_mps2**2
    a, b, c = dt_s**4 / 4.0, dt_s**3 / 2.0, dt_s**2
    Q = q * np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]])
    return F, Q


def cv_matrices_many(dt_s: list[float], accel_sigma_mps2: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`cv_matrices` of every interval in ``dt_s``, stacked (N, 4, 4); the same numbers bit for bit
    (the powers are Python's, as in :func:`cv_matrices`; NumPy's array power may round otherwise)."""
    n = len(dt_s)
    coef = np.array([(d**4 / 4.0, d**3 / 2.0, d**2) for d in dt_s], float).reshape(n, 3)
    # F = I + dt [e, n <- ve, vn], Q = q M (one kernel, the numbers of the former array assignments)
    return cv_stack(np.asarray(dt_s, float).reshape(n), coef, accel_sigma_mps2**2)


class KalmanCV:
    """One track's Kalman filter: filterpy 1.4's ``predict``/``update``, the same NumPy calls in the same
    order (bit-identical, tests/test_perf_kf.py), without its per-call copies and likelihood caches."""

    __slots__ = ("x", "P")
    _I = _I4

    def __init__(self, x: np.ndarray, P: np.ndarray) -> None:  # noqa: N803 - filter notation
        self.x = x
        self.P = P

    def predict(self, F: np.ndarray, Q: np.ndarray) -> None:  # noqa: N803
        """``x = F x``, ``P = F P F' + Q`` (filterpy's fading factor 1.0 left out: exact)."""
        self.x = np.dot(F, self.x)
        self.P = np.dot(np.dot(F, self.P), F.T) + Q

    def update(self, z: np.ndarray, R: np.ndarray, H: np.ndarray) -> None:  # noqa: N803
        """``y = z - H x``, ``S = H P H' + R``, ``K = P H' S^-1``, ``x = x + K y``, Joseph-form ``P``."""
        x, P = self.x, self.P
        y = z - np.dot(H, x)
        PHT = np.dot(P, H.T)
        S = np.dot(H, PHT) + R
        K = np.dot(PHT, np.linalg.inv(S))
        self.x = x + np.dot(K, y)
        I_KH = self._I - np.dot(K, H)
        self.P = np.dot(np.dot(I_KH, P), I_KH.T) + np.dot(np.dot(K, R), K.T)


def predict_many(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: N803
    """:meth:`KalmanCV.predict` of N tracks: ``x`` (N, 4), ``P`` (N, 4, 4); ``F``, ``Q`` one (4, 4) for all
    or a stack (N, 4, 4). Returns the new ``x`` (N, 4) and ``P`` (N, 4, 4)."""
    if len(x) == 1 and F.ndim == 2 and np.ndim(Q) == 2:  # one track: the single-track calls are cheaper
        kf = KalmanCV(x[0], P[0])
        kf.predict(F, Q)
        return kf.x[None], kf.P[None]
    FT = F.T if F.ndim == 2 else F.swapaxes(-1, -2)
    # x = F x, P = F P F' + Q
    return np.matmul(F, x[..., None])[..., 0], np.matmul(np.matmul(F, P), FT) + Q


def update_many(x: np.ndarray, P: np.ndarray, z: np.ndarray, R: np.ndarray,  # noqa: N803
                H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`KalmanCV.update` of N tracks: ``x`` (N, 4), ``P`` (N, 4, 4), ``z`` (N, m), ``R`` (N, m, m), one
    ``H`` (m, 4) for all. Returns the new ``x`` (N, 4) and ``P`` (N, 4, 4)."""
    if len(x) == 1:  # one track: the single-track calls are cheaper than the stacked ones (~11 against ~15 us)
        kf = KalmanCV(x[0], P[0])
        kf.update(z[0], R[0], H)
        return kf.x[None], kf.P[None]
    # y = z - H x, S = H P H' + R, K = P H' S^-1
    y = z - np.matmul(H, x[..., None])[..., 0]
    PHT = np.matmul(P, H.T)
    S = np.matmul(H, PHT) + R
    K = np.matmul(PHT, np.linalg.inv(S))
    # x = x + K y, P = (I - K H) P (I - K H)' + K R K'
    I_KH = _I4 - np.matmul(K, H)
    P_new = np.matmul(np.matmul(I_KH, P), I_KH.swapaxes(-1, -2)) + np.matmul(np.matmul(K, R), K.swapaxes(-1, -2))
    return x + np.matmul(K, y[..., None])[..., 0], P_new
