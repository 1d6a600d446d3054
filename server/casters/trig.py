"""The trigonometry the simulation's state is made from: the C library's, never numpy's SIMD.

numpy picks a kernel for ``np.sin``, ``np.cos``, ``np.arctan2``, ``np.arctan``, ``np.exp`` ...
by the CPU it runs on (``numpy.lib.introspect.opt_func_info()``: float64 sin/cos/exp/log have
X86_V3 and X86_V4 kernels, arctan2/arctan/tan/power X86_V4 ones, the AVX-512 SVML), and those
give other last bits than the C library's scalar functions. A pose or a ray heading made from
them would then take another path on another CPU. Here every value is the C library's (glibc's
libm: what ``math.cos``, numpy's baseline loops, numba's compiled ``math.cos`` and Chipmunk's
rotations call), one element at a time, compiled: ``+ - * /`` and ``sqrt`` are IEEE-exact in
numpy's SIMD kernels too, so only these functions had to move. glibc itself picks its FMA
variants on CPUs with FMA and AVX2 (every x86-64 since Haswell and Zen, every AVX-512 one):
the README's "Reliability" says what that leaves out. ``tests/test_reference.py`` checks the
reference digests under numpy's default dispatch and with every dispatched extension off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _cos_sin(a):  # pragma: no cover - compiled
    n = a.shape[0]
    c, s = np.empty(n), np.empty(n)
    for i in range(n):
        c[i] = math.cos(a[i])
        s[i] = math.sin(a[i])
    return c, s


@njit(cache=True)
def _wrap(a):  # pragma: no cover - compiled
    n = a.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = math.atan2(math.sin(a[i]), math.cos(a[i]))
    return out


@njit(cache=True)
def _atan(a):  # pragma: no cover - compiled
    n = a.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = math.atan(a[i])
    return out


@njit(cache=True)
def advance(poses, d, out):  # pragma: no cover - compiled
    """Poses (N, 3) moved by ``d`` (N, 3, each in its pose's frame) into ``out``:
    x + dx c - dy s, y + dx s + dy c, wrap(a + da), in numpy's order of operations."""
    for i in range(poses.shape[0]):
        a = poses[i, 2]
        c, s = math.cos(a), math.sin(a)
        out[i, 0] = poses[i, 0] + d[i, 0] * c - d[i, 1] * s
        out[i, 1] = poses[i, 1] + d[i, 0] * s + d[i, 1] * c
        na = a + d[i, 2]
        out[i, 2] = math.atan2(math.sin(na), math.cos(na))


def _apply(kernel, a):
    """``kernel`` over the elements of ``a`` (any shape; a 1-D float array goes as it is)."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        return kernel(a)
    out = kernel(a.reshape(-1))
    if isinstance(out, tuple):
        return tuple(o.reshape(a.shape) for o in out)
    return out.reshape(a.shape)


def cos_sin(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos a, sin a) of a float array, element by element."""
    return _apply(_cos_sin, a)


def wrap(a: np.ndarray) -> np.ndarray:
    """``atan2(sin a, cos a)``: angles wrapped to (-pi, pi], Player's ``normalize``."""
    return _apply(_wrap, a)


def arctan(a: np.ndarray) -> np.ndarray:
    """``atan`` of a float array, element by element."""
    return _apply(_atan, a)
