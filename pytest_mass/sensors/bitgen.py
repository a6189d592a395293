"""A NumPy Generator's bit generator inside numba kernels, without numba's per-call unboxing (issue 19).

numba takes a ``np.random.Generator`` argument by unboxing it at every call: three ``ctypes.cast`` calls and
a dozen attribute look-ups, about 7 us (measured), more than a scan's draws themselves. :func:`pointers` reads
the four addresses numba's unboxing reads (the bit generator's state and its ``next_uint64``, ``next_uint32``,
``next_double`` functions, from ``bit_generator.ctypes``) once per run into a ``uint64`` array, and the kernel
makes numba's bit-generator struct from them (:func:`bitgen`, an intrinsic filling the fields of numba's data
model, ``numba.np.random.generator_core``), which numba's ports of NumPy's distributions take
(``numba.np.random.distributions``). The draws advance the Generator's own state, as NumPy's methods do.

The caller keeps the Generator alive while kernels use its pointers (the radar holds it for the run).

:func:`poisson` is NumPy's ``random_poisson`` (numpy/random/src/distributions/distributions.c) for the array
form's per-element draw: numba's port of its PTRS branch (lam >= 10) truncates ``k`` with ``int`` where NumPy
takes ``floor``, which differs for a rejected candidate in (-1, 0); this one takes ``floor``. Bit for bit
against NumPy's methods: tests/test_radar_bitgen.py (standard_normal, exponential, noncentral_chisquare,
poisson, random on 10^5 - 10^6 draws each, and interleaved with NumPy's own calls on the same Generator).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.random.distributions import random_loggam
from numba.np.random.generator_core import next_double

_BITGEN = types.NumPyRandomBitGeneratorType("bit_generator")


def pointers(rng: np.random.Generator) -> np.ndarray:
    """The addresses of ``rng``'s bit-generator state and of its next_uint64, next_uint32 and next_double
    functions, as numba's unboxing of a Generator reads them (uint64 (4,))."""
    c = rng.bit_generator.ctypes

    def address(fn) -> int:
        return int(ctypes.cast(fn, ctypes.c_void_p).value)

    return np.array([c.state.value, address(c.next_uint64), address(c.next_uint32), address(c.next_double)],
                    np.uint64)


@intrinsic
def _make_bitgen(tyctx, state, next_u64, next_u32, next_dbl):
    """numba's bit-generator struct from the four addresses (its parent object and bookkeeping fields unset:
    the distributions read only the state and the three functions)."""
    sig = _BITGEN(state, next_u64, next_u32, next_dbl)

    def codegen(context, builder, signature, args):
        bg = cgutils.create_struct_proxy(_BITGEN)(context, builder)
        uintp = context.get_value_type(types.uintp)
        bg.state = builder.bitcast(args[0], uintp)
        bg.state_address = builder.bitcast(args[0], uintp)
        bg.fnptr_next_uint64 = builder.bitcast(args[1], uintp)
        bg.fnptr_next_uint32 = builder.bitcast(args[2], uintp)
        bg.fnptr_next_double = builder.bitcast(args[3], uintp)
        bg.bit_generator = context.get_constant(types.uintp, 0)
        bg.parent = cgutils.get_null_value(context.get_value_type(types.pyobject))
        return bg._getvalue()

    return sig, codegen


@njit(cache=True)
def bitgen(ptrs):
    """numba's bit generator of the Generator whose :func:`pointers` are ``ptrs``."""
    return _make_bitgen(ptrs[0], ptrs[1], ptrs[2], ptrs[3])


@njit(cache=True)
def _poisson_ptrs(bg, lam):
    """NumPy's ``random_poisson_ptrs`` (Hoermann's PTRS, lam >= 10), ``k`` by ``floor`` as NumPy's C does."""
    slam = np.sqrt(lam)
    loglam = np.log(lam)
    b = 0.931 + 2.53 * slam
    a = -0.059 + 0.02483 * b
    invalpha = 1.1239 + 1.1328 / (b - 3.4)
    vr = 0.9277 - 3.6224 / (b - 2)
    while True:
        u = next_double(bg) - 0.5
        v = next_double(bg)
        us = 0.5 - abs(u)
        k = np.int64(math.floor((2 * a / us + b) * u + lam + 0.43))
        if us >= 0.07 and v <= vr:
            return k
        if k < 0 or (us < 0.013 and v > us):
            continue
        if (np.log(v) + np.log(invalpha) - np.log(a / (us * us) + b)) <= (-lam + k * loglam
                                                                             - random_loggam(np.float64(k + 1))):
            return k


@njit(cache=True)
def poisson(bg, lam):
    """One draw of NumPy's ``Generator.poisson(lam)`` (lam >= 0, finite)."""
    if lam >= 10:
        return _poisson_ptrs(bg, lam)
    if lam == 0:
        return np.int64(0)
    enlam = np.exp(-lam)
    x = np.int64(0)
    prod = 1.0
    while True:
        prod *= next_double(bg)
        if prod > enlam:
            x += 1
        else:
            return x
