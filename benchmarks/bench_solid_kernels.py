"""The large-deformation solid's kernels: the displacement gradient and stress vector as
batched matrix products against the einsum contractions they replaced, and the LU solves of
chord steps and of the line search's natural residual without iterative refinement; what
that does to the neo-Hookean palate's clinical Pcrit.

Run:  .venv/bin/python benchmarks/bench_solid_kernels.py [--repeats 50] [--pcrit 2]

On the default palate mesh (neo-Hookean, Taylor–Hood P2/P1): medians of ``--repeats`` calls of
``CellAssembly.gradient`` and ``CellAssembly.stress_vector`` each way, their largest relative
difference; then, with ``--pcrit N``, ``Case.pcrit()`` N times for each variant, alternating,
each on a case built anew (medians, the ratio to "before", the results): "before" (einsum,
every solve refined), "matmul" (refined), "now".
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.solid._cell_assembly import CellAssembly
from airwayfsi.solid.hyperelastic import _EquilibratedLU


def gradient_einsum(self: CellAssembly, u: np.ndarray) -> np.ndarray:
    ue = np.asarray(u)[self.dofs_u].T
    h = np.einsum("eqak,ea->keq", self.grad, ue)
    return np.ascontiguousarray(h).reshape(2, 2, self.nel, self.nqp)


def stress_vector_einsum(self: CellAssembly, P: np.ndarray) -> np.ndarray:
    Pw = (P.reshape(4, self.nel, self.nqp) * self.dx).transpose(1, 2, 0)
    local = np.einsum("eqak,eqk->ae", self.grad, Pw)
    return np.bincount(self.dofs_u.ravel(), local.ravel(), minlength=self.n_u)


@contextlib.contextmanager
def einsum() -> Iterator[None]:
    saved = CellAssembly.gradient, CellAssembly.stress_vector
    CellAssembly.gradient = gradient_einsum  # type: ignore[method-assign]
    CellAssembly.stress_vector = stress_vector_einsum  # type: ignore[method-assign]
    try:
        yield
    finally:
        CellAssembly.gradient, CellAssembly.stress_vector = saved  # type: ignore[method-assign]


@contextlib.contextmanager
def refined() -> Iterator[None]:
    saved = _EquilibratedLU.scaled_solve

    def always(self: _EquilibratedLU, r: np.ndarray, refine: bool = True) -> np.ndarray:
        return saved(self, r, True)

    _EquilibratedLU.scaled_solve = always  # type: ignore[method-assign]
    try:
        yield
    finally:
        _EquilibratedLU.scaled_solve = saved  # type: ignore[method-assign]


@contextlib.contextmanager
def before() -> Iterator[None]:
    with einsum(), refined():
        yield


def case() -> Any:
    return af.build_case(config_from_dict({"case": "palate",
                                           "material": {"model": "neo-hookean"}}))


def median_ms(f: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--pcrit", type=int, default=0)
    a = ap.parse_args()
    cells = case().wall.solid._cells
    rng = np.random.default_rng(0)
    u = 1e-4 * rng.standard_normal(cells.n_u)
    P = rng.standard_normal((2, 2, cells.nel, cells.nqp))
    print(f"mesh: {cells.nel} elements, {cells.nqp} points, {cells.nb} basis functions")
    pairs = (("gradient", lambda: cells.gradient(u), lambda: gradient_einsum(cells, u)),
             ("stress_vector", lambda: cells.stress_vector(P),
              lambda: stress_vector_einsum(cells, P)))
    for name, now, old in pairs:
        t_new, t_old = median_ms(now, a.repeats), median_ms(old, a.repeats)
        diff = float(np.max(np.abs(now() - old())) / np.max(np.abs(old())))
        print(f"{name}: einsum {t_old:.3f} ms, matmul {t_new:.3f} ms ({t_old / t_new:.1f}×), "
              f"relative difference {diff:.1e}")
    if a.pcrit:
        variants = (("before", before), ("matmul", refined), ("now", contextlib.nullcontext))
        times: dict[str, list[float]] = {name: [] for name, _ in variants}
        rows: dict[str, str] = {}
        for _ in range(a.pcrit):
            for name, ctx in variants:
                c = case()
                with ctx():
                    t0 = time.perf_counter()
                    res = c.pcrit()
                    times[name].append(time.perf_counter() - t0)
                fit = "no fit" if res.starling is None else f"{res.starling.pcrit_Pa:.4f}"
                rows[name] = f"Pcrit {res.pressure_Pa:.4f} Pa, Starling {fit} Pa"
        base = statistics.median(times["before"])
        for name in times:
            t = statistics.median(times[name])
            print(f"Pcrit search, {name}: {t:.1f} s (× {base / t:.2f}), {rows[name]}, "
                  f"runs {', '.join(f'{x:.1f}' for x in times[name])}")


if __name__ == "__main__":
    main()
