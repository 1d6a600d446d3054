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

Until numba is loaded (by a world that casts rays: ``jit.py``), a few elements go through
Python's ``math`` instead, the same C library calls: a world of a few robots without sensors
never imports numba, and ``tests/test_reference.py`` checks that both give the same bits.
"""

from __future__ import annotations

import math

import numpy as np

from . import jit
from .jit import njit

#: Chosen: arrays up to this many elements go through Python's ``math`` while numba is not
#: loaded (2 robots' poses: 2.5 us against 0.5 us compiled, and no 0.7 s to load numba).
PYTHON_MAX_ELEMENTS = 64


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
def _advance(poses, d, out):  # pragma: no cover - compiled
    """:func:`advance`, compiled."""
    for i in range(poses.shape[0]):
        a = poses[i, 2]
        c, s = math.cos(a), math.sin(a)
        out[i, 0] = poses[i, 0] + d[i, 0] * c - d[i, 1] * s
        out[i, 1] = poses[i, 1] + d[i, 0] * s + d[i, 1] * c
        na = a + d[i, 2]
        out[i, 2] = math.atan2(math.sin(na), math.cos(na))


def _py_cos_sin(v: list[float]) -> tuple[np.ndarray, np.ndarray]:
    return np.array([math.cos(x) for x in v]), np.array([math.sin(x) for x in v])


def _py_wrap(v: list[float]) -> np.ndarray:
    return np.array([math.atan2(math.sin(x), math.cos(x)) for x in v])


def _py_atan(v: list[float]) -> np.ndarray:
    return np.array([math.atan(x) for x in v])


def _small(n: int) -> bool:
    """Whether ``n`` elements go through Python's ``math`` (few, and numba not loaded)."""
    return n <= PYTHON_MAX_ELEMENTS and not jit.loaded()


def _apply(kernel, python, a):
    """``kernel`` over the elements of ``a`` (any shape; a 1-D float array goes as it is), or
    ``python`` over them as a list when they are few and numba is not loaded."""
    a = np.asarray(a, dtype=float)
    if _small(a.size):
        out = python(a.reshape(-1).tolist())
    elif a.ndim == 1:
        return kernel(a)
    else:
        out = kernel(a.reshape(-1))
    if isinstance(out, tuple):
        return tuple(o.reshape(a.shape) for o in out)
    return out.reshape(a.shape)


def cos_sin(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos a, sin a) of a float array, element by element."""
    return _apply(_cos_sin, _py_cos_sin, a)


def wrap(a: np.ndarray) -> np.ndarray:
    """``atan2(sin a, cos a)``: angles wrapped to (-pi, pi], Player's ``normalize``."""
    return _apply(_wrap, _py_wrap, a)


def arctan(a: np.ndarray) -> np.ndarray:
    """``atan`` of a float array, element by element."""
    return _apply(_atan, _py_atan, a)


def advance(poses: np.ndarray, d: np.ndarray, out: np.ndarray) -> None:
    """Poses (N, 3) moved by ``d`` (N, 3, each in its pose's frame) into ``out``:
    x + dx c - dy s, y + dx s + dy c, wrap(a + da), in numpy's order of operations."""
    if not _small(len(poses)):
        _advance(poses, d, out)
        return
    rows = []
    for (px, py, pa), (dx, dy, da) in zip(poses.tolist(), d.tolist(), strict=True):
        c, s = math.cos(pa), math.sin(pa)
        na = pa + da
        heading = math.atan2(math.sin(na), math.cos(na))
        rows.append((px + dx * c - dy * s, py + dx * s + dy * c, heading))
    out[:] = rows
