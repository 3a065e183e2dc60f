"""The numba kernels compiled ahead of their first use, into numba's on-disk cache.

The RNS/P march (:mod:`airwayfsi.fluid.rnsp._numba`), its tangent
(:mod:`airwayfsi.fluid.rnsp._numba_tangent`) and the nearest-segment search of the
exact-geometry walls (:mod:`airwayfsi.geometry._numba_polygon`) are compiled for one explicit
signature each when their module is first imported, and the machine code is cached on disk
(``cache=True``: in ``__pycache__`` next to the source, else in numba's user-wide cache
directory or ``NUMBA_CACHE_DIR``). Compiling them takes seconds; loading them from the cache a
fraction of a second. :func:`compile_kernels` does the compilation once, at installation
(``make install`` calls ``airwayfsi compile``), so that the first use in a fresh clone loads
the kernels instead of compiling them. Where no cache location is writable each process
compiles its kernels again on first use (nothing else changes).
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

__all__ = ["KERNELS", "KernelStatus", "compile_kernels"]

#: The compiled kernels: (module, dispatcher's name in it).
KERNELS = (("airwayfsi.fluid.rnsp._numba", "march"),
           ("airwayfsi.fluid.rnsp._numba_tangent", "tangent"),
           ("airwayfsi.geometry._numba_polygon", "nearest"))


@dataclass(frozen=True)
class KernelStatus:
    """One kernel after :func:`compile_kernels`.

    Attributes
    ----------
    name : str
        ``module.function``.
    seconds : float
        Time (s) to import its module in this call: the compilation or the cache load (0 when
        the module was already imported).
    cache_path : str
        Where numba caches it ("" where no location is writable: compiled in every process).
    from_cache : bool
        The machine code was loaded from the cache, not compiled.
    """

    name: str
    seconds: float
    cache_path: str
    from_cache: bool


def compile_kernels() -> list[KernelStatus]:
    """Import (so compile, or load from the cache) every kernel of :data:`KERNELS`; one
    :class:`KernelStatus` each."""
    out = []
    for module, attr in KERNELS:
        t0 = time.perf_counter()
        mod = importlib.import_module(module)
        seconds = time.perf_counter() - t0
        stats = getattr(mod, attr).stats
        out.append(KernelStatus(f"{module}.{attr}", seconds, str(stats.cache_path or ""),
                                bool(sum(stats.cache_hits.values()))))
    return out
