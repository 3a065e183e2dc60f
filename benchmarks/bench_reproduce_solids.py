"""The reproduction's large-deformation comparison, stage by stage, before and now, in one
process.

Run:  OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_reproduce_solids.py [--repeats 1]

Builds the two Bernoulli runs the comparison needs (in vitro and soft palate at Table 1, their
13-point sweeps; not timed) and runs
:func:`airwayfsi.reproduce.runs.solid_model_comparison` with the default settings, as

* ``before``: the hyperelastic solid's cell integrals through scikit-fem's forms (one pair of
  basis functions at a time) and the Young's-modulus scan as one case per modulus solved from
  rest;
* ``now``: the vectorised cell integrals (``solid/_cell_assembly.py``) and the scan as one case
  swept over Δp·E_min/E (``reproduce/runs.py``'s ``moduli_scan``);

alternating, ``--repeats`` times each. Prints each stage's median wall and CPU time, the
tangent factorisations and residual evaluations of the large-deformation solid, the ratios
before/now, and the largest relative difference of the narrowings between the two.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import defaultdict
from typing import Any

import numpy as np
import scipy.sparse as sp

import airwayfsi.solid.hyperelastic as he
from airwayfsi.config import config_from_dict
from airwayfsi.reproduce import runs as R


class Forms:
    """The solid's cell integrals through scikit-fem's forms (the code before)."""

    def __init__(self, solid: he.HyperelasticSolid) -> None:
        self.solid = solid

    def gradient(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.solid.basis_u.interpolate(u).grad)

    def interpolate_p(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(self.solid.basis_p.interpolate(p))  # type: ignore[union-attr]

    def stress_vector(self, P: np.ndarray) -> np.ndarray:
        return np.asarray(he._stress_form.assemble(self.solid.basis_u, P=P))

    def tangent_matrix(self, A: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix(he._tangent_form.assemble(self.solid.basis_u, A=A))

    def coupling_matrix(self, G: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix(he._coupling_form.assemble(self.solid.basis_u, self.solid.basis_p,
                                                        G=G))

    def p_vector(self, f: np.ndarray) -> np.ndarray:
        return -np.asarray(he._constraint_form.assemble(self.solid.basis_p, g=f))


COUNTS = {"factorisations": 0, "evaluations": 0}
_init, _lu, _evaluate = (he.HyperelasticSolid.__init__, he._EquilibratedLU.__init__,
                         he.HyperelasticSolid._evaluate)
_scales = R.scales_with_modulus
MODE = {"before": False}


def init(self: he.HyperelasticSolid, *args: Any, **kwargs: Any) -> None:
    _init(self, *args, **kwargs)
    if MODE["before"]:
        self._cells = Forms(self)  # type: ignore[assignment]


def lu(self: Any, K: Any) -> None:
    COUNTS["factorisations"] += 1
    _lu(self, K)


def evaluate(self: Any, *args: Any) -> Any:
    COUNTS["evaluations"] += 1
    return _evaluate(self, *args)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    he.HyperelasticSolid.__init__ = init  # type: ignore[method-assign]
    he._EquilibratedLU.__init__ = lu  # type: ignore[method-assign]
    he.HyperelasticSolid._evaluate = evaluate  # type: ignore[method-assign]
    settings = R.ReproduceSettings()
    quiet = lambda _m: None  # noqa: E731
    runs = {"in-vitro, Bernoulli": R.run_case("in-vitro, Bernoulli", config_from_dict({}),
                                              settings, quiet),
            "soft palate, Bernoulli": R.run_case("soft palate, Bernoulli",
                                                 config_from_dict({"case": "palate"}),
                                                 settings, quiet)}
    stats: dict[tuple[str, str], list[tuple[float, float, int, int]]] = defaultdict(list)
    results: dict[str, list[R.SolidModelComparison]] = {}
    for _ in range(args.repeats):
        for variant in ("before", "now"):
            MODE["before"] = variant == "before"
            R.scales_with_modulus = (lambda _c: False) if variant == "before" else _scales
            marks: list[tuple[str, float, float, int, int]] = []

            def mark(msg: str, marks: list[tuple[str, float, float, int, int]] = marks) -> None:
                marks.append((msg, time.perf_counter(), time.process_time(),
                              COUNTS["factorisations"], COUNTS["evaluations"]))

            results[variant] = R.solid_model_comparison(runs, settings, mark)
            mark("end")
            for (msg, t0, c0, f0, e0), (_, t1, c1, f1, e1) in zip(marks, marks[1:],
                                                                   strict=False):
                stats[(msg, variant)].append((t1 - t0, c1 - c0, f1 - f0, e1 - e0))
    R.scales_with_modulus = _scales
    print("| stage | variant | wall (s) | CPU (s) | factorisations | evaluations | × (wall) |")
    print("|---|---|---|---|---|---|---|")
    stages = list(dict.fromkeys(msg for msg, _ in stats))
    total = {"before": [0.0, 0.0], "now": [0.0, 0.0]}
    for msg in stages:
        wall_before = statistics.median(s[0] for s in stats[(msg, "before")])
        for variant in ("before", "now"):
            s = stats[(msg, variant)]
            wall, cpu = statistics.median(x[0] for x in s), statistics.median(x[1] for x in s)
            total[variant][0] += wall
            total[variant][1] += cpu
            print(f"| {msg} | {variant} | {wall:.2f} | {cpu:.2f} | {s[-1][2]} | {s[-1][3]} "
                  f"| {wall_before / wall:.2f} |")
    for variant in ("before", "now"):
        print(f"| all | {variant} | {total[variant][0]:.2f} | {total[variant][1]:.2f} | | "
              f"| {total['before'][0] / total[variant][0]:.2f} |")
    worst = 0.0
    for a, b in zip(results["before"], results["now"], strict=True):
        for x, y in ((a.narrowing_linear, b.narrowing_linear),
                     (a.narrowing_large, b.narrowing_large)):
            ok = x > 0
            worst = max(worst, float(np.max(np.abs(y[ok] / x[ok] - 1.0))))
        assert a.parting == b.parting or abs((a.parting or 0) - (b.parting or 0)) < 1e-6
    print(f"\nlargest relative difference of the narrowings, now against before: {worst:.1e}")


if __name__ == "__main__":
    main()
