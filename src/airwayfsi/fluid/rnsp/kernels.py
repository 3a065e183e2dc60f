"""The RNS/P numba kernels compiled ahead of their first use, into numba's on-disk cache.

The march kernel (:mod:`._numba`) and its tangent (:mod:`._numba_tangent`) are compiled for one
explicit signature each when their module is first imported, and the machine code is cached on
disk (``cache=True``: in ``__pycache__`` next to the source, else in numba's user-wide cache
directory or ``NUMBA_CACHE_DIR``). Compiling both takes about 3 s; loading them from the cache
about 0.3 s. :func:`compile_kernels` does the compilation once, at installation (``make
install`` calls ``airwayfsi compile``), so that the first RNS/P solve of a fresh clone loads the
kernels instead of compiling them. Where no cache location is writable each process compiles
its kernels again on first use (nothing else changes).
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

__all__ = ["KERNELS", "KernelStatus", "compile_kernels"]

#: The compiled kernels: (module of this package, dispatcher's name in it).
KERNELS = (("_numba", "march"), ("_numba_tangent", "tangent"))


@dataclass(frozen=True)
class KernelStatus:
    """One kernel after :func:`compile_kernels`.

    Attributes
    ----------
    name : str
        ``module.function`` within :mod:`airwayfsi.fluid.rnsp`.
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
        mod = importlib.import_module(f"{__package__}.{module}")
        seconds = time.perf_counter() - t0
        stats = getattr(mod, attr).stats
        out.append(KernelStatus(f"{module}.{attr}", seconds, str(stats.cache_path or ""),
                                bool(sum(stats.cache_hits.values()))))
    return out
