"""The Generator draws inside numba kernels (pytest_mass/sensors/bitgen.py) against NumPy's own methods on the same
streams, bit for bit: numba's ports of NumPy's distributions (standard_normal, exponential, noncentral_chisquare,
uniform) and bitgen's Poisson, made from a Generator's pointers, must give the values and leave the state that
NumPy's calls give (issue 19: the radar scan draws in its kernels; a changed draw would change every result)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from numba.np.random.distributions import (
    random_exponential,
    random_noncentral_chisquare,
    random_standard_normal,
)
from numba.np.random.generator_core import next_double

from pytest_mass.sensors.bitgen import bitgen, pointers, poisson


@njit(cache=True)
def _normals(p, n):
    bg = bitgen(p)
    out = np.empty(n)
    for i in range(n):
        out[i] = random_standard_normal(bg)
    return out


@njit(cache=True)
def _exponentials(p, n):
    bg = bitgen(p)
    out = np.empty(n)
    for i in range(n):
        out[i] = random_exponential(bg, 1.0)
    return out


@njit(cache=True)
def _uniforms(p, n):
    bg = bitgen(p)
    out = np.empty(n)
    for i in range(n):
        out[i] = next_double(bg)
    return out


@njit(cache=True)
def _ncx2(p, df, nonc):
    bg = bitgen(p)
    out = np.empty(nonc.size)
    for i in range(nonc.size):
        out[i] = random_noncentral_chisquare(bg, df, nonc[i])
    return out


@njit(cache=True)
def _poisson(p, lam):
    bg = bitgen(p)
    out = np.empty(lam.size, np.int64)
    for i in range(lam.size):
        out[i] = poisson(bg, lam[i])
    return out


@njit(cache=True)
def _exp(x):
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = math.exp(x[i])
    return out


def _pair(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    return np.random.default_rng(seed), np.random.default_rng(seed)


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


N = 300_000


@pytest.mark.parametrize("kind", ["normal", "exponential", "uniform"])
def test_simple_draws_are_numpys(kind):
    a, b = _pair(11)
    got = {"normal": _normals, "exponential": _exponentials, "uniform": _uniforms}[kind](pointers(a), N)
    want = {"normal": lambda: b.standard_normal(N), "exponential": lambda: b.exponential(size=N),
            "uniform": lambda: b.random(N)}[kind]()
    assert _same(got, want)
    assert a.bit_generator.state == b.bit_generator.state


@pytest.mark.parametrize("df", [16.0, 26.0, 2.0, 1.5, 1.0, 0.5])
def test_noncentral_chisquare_is_numpys(df):
    """df 16 and 26 are the shipped profiles' 2 N; df <= 1 takes NumPy's Poisson mixture; zeros the central draw."""
    a, b = _pair(int(df * 10))
    g = np.random.default_rng(3)
    nonc = np.concatenate([np.zeros(500), g.exponential(size=N // 3) * 10.0 ** g.uniform(-3.0, 6.0, N // 3)])
    g.shuffle(nonc)
    assert _same(_ncx2(pointers(a), df, nonc), b.noncentral_chisquare(df, nonc))
    assert a.bit_generator.state == b.bit_generator.state


@pytest.mark.parametrize("lo, hi", [(0.0, 10.0), (10.0, 400.0), (9.0, 11.0), (0.0, 1e4)])
def test_poisson_is_numpys(lo, hi):
    """Both of NumPy's branches (multiplication below 10, PTRS from 10 on) and lam = 0."""
    a, b = _pair(int(hi))
    lam = np.random.default_rng(4).uniform(lo, hi, N)
    lam[:50] = 0.0
    assert _same(_poisson(pointers(a), lam), b.poisson(lam))
    assert a.bit_generator.state == b.bit_generator.state


def test_kernel_and_numpy_draws_share_the_stream():
    """Draws in kernels and NumPy's own calls interleaved on one Generator are those of NumPy's calls alone."""
    a, b = _pair(7)
    p = pointers(a)
    for _ in range(500):
        assert _same(_normals(p, 3), b.standard_normal(3))
        assert _same(a.standard_normal(2), b.standard_normal(2))
        assert _same(_ncx2(p, 16.0, np.array([3.0, 0.0, 1e4])),
                     np.array([b.noncentral_chisquare(16, v) for v in (3.0, 0.0, 1e4)]))
        assert _same(a.exponential(size=2), b.exponential(size=2))
    assert a.bit_generator.state == b.bit_generator.state


def test_kernel_exp_is_pythons():
    """The error state's decay factors exp(-dt / tau), now taken in the scan's kernel: libm's exp, as math.exp."""
    x = -np.random.default_rng(5).uniform(0.0, 5.0, 100_000) ** 2
    assert _same(_exp(x), np.array([math.exp(v) for v in x.tolist()]))
