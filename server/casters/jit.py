"""The simulation's kernels: compiled ahead of time when built, else by numba on first call.

Every kernel of the simulation is declared with :func:`njit` here. Its first call looks for the
kernels compiled ahead of time (``aot.py``: ``zenstage compile``, which ``tools/setup.sh``
runs, builds them with ``numba.pycc`` into one extension module that loads in about a
millisecond and needs no numba); a kernel that module lacks (or a module built from other
sources) is compiled by ``numba.njit(**options)`` instead, or loaded from numba's cache (the
same files as ``numba.njit(cache=True)``). Importing numba takes about 0.3 s and loading the
first kernel from its cache another 0.3-0.6 s (its typing and lowering registries), which is
what the ahead-of-time module saves a world's start-up.

Kernels call each other inside compiled code, where numba needs its own dispatchers: when
numba first compiles one, :func:`_bind` puts each :class:`Kernel` of zenstage's modules' globals
back as its numba dispatcher (and :func:`prange` as numba's), so a module calling
``helper(x)`` in a kernel compiles the call. Python callers keep the :class:`Kernel` they
imported, which delegates.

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

from . import aot

#: numba's modules that probe for an optional package at import -> the module they import.
HIDDEN = {
    "numba.np.arraymath": "scipy.linalg.cython_blas",  # numba.np.linalg.ensure_blas
    "numba.core.typing.cffi_utils": "cffi",
}
#: the packages whose modules' globals :func:`_bind` rebinds (zenstage's own)
PACKAGE = __name__.rpartition(".casters")[0].rpartition(".")[0] or "zenstage"

_numba: ModuleType | None = None
#: every kernel declared, in declaration order (``aot.py`` builds them)
KERNELS: list[Kernel] = []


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
    """Whether compiled calls cost no start-up any more: numba is loaded, or the kernels
    compiled ahead of time are."""
    return _numba is not None or aot.module_loaded()


def prange(*args: int) -> range:
    """``range`` in Python; numba's ``prange`` (a parallel loop) once :func:`_bind` ran."""
    return range(*args)


class Kernel:
    """A function compiled ahead of time or by ``numba.njit(**options)`` on its first call."""

    def __init__(self, func: Callable, options: dict[str, Any]) -> None:
        functools.update_wrapper(self, func)
        self.py_func = func
        self.options = options
        #: the key of this kernel in the ahead-of-time module
        self.qualname = f"{func.__module__}.{func.__qualname__}"
        self._compiled: Callable | None = None
        self._dispatcher: Callable | None = None
        KERNELS.append(self)

    @property
    def targetoptions(self) -> dict[str, Any]:
        """numba's options for this kernel (as a dispatcher's ``targetoptions``)."""
        return self.options

    @property
    def dispatcher(self) -> Callable:
        """numba's dispatcher of this kernel (made now; compiled on its first call)."""
        if self._dispatcher is None:
            self._make()
            _bind()
        return self._dispatcher

    def _make(self) -> Callable:
        """numba's dispatcher, made once (not yet bound into the modules: :func:`_bind`)."""
        if self._dispatcher is None:
            self._dispatcher = numba().njit(**self.options)(self.py_func)
        return self._dispatcher

    @property
    def compiled(self) -> Callable:
        """What a call runs: the ahead-of-time function, else numba's dispatcher."""
        if self._compiled is None:
            self._compiled = aot.function(self) or self.dispatcher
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


def _bind() -> None:
    """Put numba's objects in place of zenstage's in every loaded zenstage module's globals:
    each :class:`Kernel` its dispatcher, :func:`prange` numba's, so compiled code calls them."""
    nb = numba()
    for name, mod in list(sys.modules.items()):
        if mod is None or not (name == PACKAGE or name.startswith(PACKAGE + ".")):
            continue
        glob = vars(mod)
        for key, value in list(glob.items()):
            if isinstance(value, Kernel):
                glob[key] = value._make()
            elif value is prange and mod.__name__ != __name__:
                glob[key] = nb.prange
