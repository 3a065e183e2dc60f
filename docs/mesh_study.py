"""Mesh study of the coupled narrowing at Table 1 (in vitro and soft palate), every size varied.

    python docs/mesh_study.py            # both cases, the refinement family to 1/8 (minutes)
    python docs/mesh_study.py --levels 3 # to 1/4 (about a minute)

Two parts per case: each mesh size varied alone around the default (``size_min_m``,
``size_max_m`` and ``corner_size_m`` halved, ``refine_distance_m`` doubled, ``corner_grading``
halved, and the grading switched off), and a refinement family that scales every size and the
grading rate by 1/2 per level (``refine_distance_m`` fixed). It prints one Markdown table per
case: the triangles, the narrowing ``hc_rest − hc`` and its change relative to the finest
member of the family. ``docs/assumptions.md`` quotes the tables; ``tests/test_mesh_study.py``
asserts the same criteria on the levels to 1/4.
"""

from __future__ import annotations

import argparse
from typing import Any

import airwayfsi as af
from airwayfsi.config import PALATE_DEFAULTS, config_from_dict


def defaults(case: str) -> dict[str, Any]:
    """The case's default ``[mesh]`` sizes."""
    mesh = af.Config().mesh.model_dump()
    if case == "palate":
        mesh.update(PALATE_DEFAULTS["mesh"])
    return {k: mesh[k] for k in ("size_min_m", "size_max_m", "refine_distance_m",
                                 "corner_size_m", "corner_grading")}


def variations(case: str) -> list[tuple[str, dict[str, float]]]:
    """(label, [mesh] overrides): the default, then each size varied alone."""
    d = defaults(case)
    return [("default", {}),
            ("size_min_m / 2", {"size_min_m": d["size_min_m"] / 2}),
            ("size_max_m / 2", {"size_max_m": d["size_max_m"] / 2}),
            ("refine_distance_m × 2", {"refine_distance_m": d["refine_distance_m"] * 2}),
            ("corner_size_m / 2", {"corner_size_m": d["corner_size_m"] / 2}),
            ("corner_grading / 2", {"corner_grading": d["corner_grading"] / 2}),
            ("no corner grading", {"corner_size_m": 0.0})]


def family(case: str, levels: int) -> list[tuple[str, dict[str, float]]]:
    """(label, [mesh] overrides): every size and the grading rate scaled by 2^-k."""
    d = defaults(case)
    out = []
    for k in range(1, levels):
        f = 0.5**k
        out.append((f"all sizes × 1/{2**k}",
                    {"size_min_m": d["size_min_m"] * f, "size_max_m": d["size_max_m"] * f,
                     "corner_size_m": d["corner_size_m"] * f,
                     "corner_grading": d["corner_grading"] * f}))
    return out


def narrowing(case: str, mesh: dict[str, float]) -> tuple[int, float]:
    """Triangles and the coupled narrowing hc_rest − hc (m) at the case's Table 1 Δp."""
    data: dict[str, Any] = {"case": case, "mesh": {**mesh, "max_elements": 1_000_000}}
    c = af.build_case(config_from_dict(data))
    sol = c.solve()
    return int(c.mesh.t.shape[1]), sol.constriction_height_rest_m - sol.constriction_height_m


def study(case: str, levels: int) -> list[tuple[str, int, float]]:
    """(label, triangles, narrowing) of the variations and the family."""
    return [(label, *narrowing(case, over))
            for label, over in variations(case) + family(case, levels)]


def table(rows: list[tuple[str, int, float]]) -> str:
    """Markdown, changes relative to the last (finest) row."""
    ref = rows[-1][2]
    lines = ["| mesh | triangles | narrowing (µm) | change vs finest |", "|---|---|---|---|"]
    lines += [f"| {label} | {n} | {v * 1e6:.5f} | {100 * (v / ref - 1):+.3f} % |"
              for label, n, v in rows]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", type=int, default=4, help="family members, 1/2 … 1/2^(n-1)")
    parser.add_argument("--case", choices=["invitro", "palate", "both"], default="both")
    args = parser.parse_args()
    for case in ("invitro", "palate") if args.case == "both" else (args.case,):
        print(f"\n{case} (python docs/mesh_study.py --levels {args.levels})\n")
        print(table(study(case, args.levels)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
