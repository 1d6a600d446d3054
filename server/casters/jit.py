"""numba, loaded when the first kernel runs: a world that casts no ray never imports it.

Importing numba takes about 0.3 s and loading the first kernel from its cache another 0.3-0.6 s
(its typing and lowering registries), so every kernel of the simulation is declared with
:func:`njit` here, which compiles it (or loads its machine code from numba's cache: the same
cache files as ``numba.njit(cache=True)``) on its first call. The caster's own kernels
(``kernels.py``, ``fastpaint.py``) call each other inside compiled code, so they are numba's
own functions, in modules that only the compiled caster's first cast imports.

:func:`numba` imports numba as if two optional packages were not installed, both for features
no kernel of zenstage uses: scipy's BLAS (numba's array functions import ``scipy.linalg``,
0.2-0.3 s, only to choose how a compiled ``np.correlate`` / ``np.convolve`` multiplies; a kernel
calling ``np.dot`` or ``np.linalg`` still gets BLAS, numba imports scipy.linalg when it compiles
that call) and cffi (numba's typing makes a ``cffi.FFI()``, 40 ms, to call cffi functions from
compiled code). Each stays as it is when something imported it before. Private numba (the
modules that probe: ``HIDDEN``), so kept here alone; ``tests/test_private_apis.py`` fails if a
numba probes elsewhere.
"""

from __future__ import annotations

import functools
import importlib
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

#: numba's modules that probe for an optional package at import -> the module they import.
HIDDEN = {
    "numba.np.arraymath": "scipy.linalg.cython_blas",  # numba.np.linalg.ensure_blas
    "numba.core.typing.cffi_utils": "cffi",
}


_numba: ModuleType | None = None


def numba() -> ModuleType:
    """numba, imported once, with the packages of ``HIDDEN`` hidden from its probes."""
    global _numba
    if _numba is not None:
        return _numba
    hide = [m for m in HIDDEN.values() if not {m, m.rpartition(".")[0]} & sys.modules.keys()]
    for m in hide:
        sys.modules[m] = None  # type: ignore[assignment]  # its "import" raises ImportError
    try:
        import numba as nb

        for probe in HIDDEN:  # run each probe now, while its package is hidden
            importlib.import_module(probe)
    finally:
        for m in hide:
            if m in sys.modules and sys.modules[m] is None:
                del sys.modules[m]
    _numba = nb
    return nb


def loaded() -> bool:
    """Whether :func:`numba` has run (a kernel runs or ran): compiled calls cost no start-up."""
    return _numba is not None


class Kernel:
    """A function compiled by ``numba.njit(**options)`` on its first call."""

    def __init__(self, func: Callable, options: dict[str, Any]) -> None:
        functools.update_wrapper(self, func)
        self.py_func = func
        self.options = options
        self._compiled: Callable | None = None

    @property
    def compiled(self) -> Callable:
        """numba's dispatcher of this kernel (compiled, or loaded from the cache, now)."""
        if self._compiled is None:
            self._compiled = numba().njit(**self.options)(self.py_func)
        return self._compiled

    def __call__(self, *args: Any) -> Any:
        f = self._compiled
        if f is None:
            f = self.compiled
        return f(*args)


def njit(**options: Any) -> Callable[[Callable], Kernel]:
    """``numba.njit(**options)``, deferred to the kernel's first call (see :class:`Kernel`)."""

    def wrap(func: Callable) -> Kernel:
        return Kernel(func, options)

    return wrap
