"""Checks of a solution against the assumptions of the solid model (pure: arrays in, numbers out).

The linear solid assumes small deformations. :func:`small_deformation_check` measures how far
a solution is from that: the largest displacement relative to the local thickness of the body
and the largest principal strain ``ε = ½(∇u + ∇uᵀ)`` at the quadrature points, each against a
threshold, with a message for every threshold exceeded.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._types import FloatArray
from .base import Solid


def max_displacement(solid: Solid, displacement: FloatArray) -> float:
    """Largest displacement magnitude ``|u|`` (m, every component: 2 in 2D, 3 in 3D) over the
    displacement nodes (vertices and, for P2, mid-edge nodes: facet dofs in 2D, edge dofs in
    3D)."""
    b = solid.basis_u
    u = np.asarray(displacement)
    mags = [np.linalg.norm(u[dofs], axis=0)
            for dofs in (b.nodal_dofs, b.facet_dofs, b.edge_dofs) if dofs.size]
    return float(np.max(np.concatenate(mags)))


def max_principal_strain(solid: Solid, displacement: FloatArray) -> float:
    """Largest absolute principal strain at the quadrature points (-)."""
    g = np.asarray(solid.basis_u.interpolate(displacement).grad)  # (2, 2, nel, nq)
    exx, eyy = g[0, 0], g[1, 1]
    exy = 0.5 * (g[0, 1] + g[1, 0])
    c = 0.5 * (exx + eyy)
    r = np.sqrt((0.5 * (exx - eyy)) ** 2 + exy**2)
    return float(np.max(np.maximum(np.abs(c + r), np.abs(c - r))))


def small_deformation_check(solid: Solid, displacement: FloatArray, thickness_points_m: FloatArray,
                            thickness_m: FloatArray, gap_m: float, max_ratio: float,
                            max_gap_ratio: float, max_strain: float,
                            advice: str = "", first_order_gap: bool = True) -> dict[str, Any]:
    """How far a solution is from small deformations, with a warning per threshold exceeded.

    Parameters
    ----------
    solid : Solid
        The solid (its boundary nodes are checked).
    displacement : (ndofs_u,) array
        Displacement dofs (m).
    thickness_points_m : (2, k) array
        Points of the contour (m) where the local thickness is known, e.g. its vertices.
    thickness_m : (k,) array
        The local thickness there (m), e.g.
        :func:`airwayfsi.geometry.polygon.local_thickness`; each boundary node takes that of the
        nearest point.
    gap_m : float
        The gap at rest hc (m): ``|u| / hc`` measures how far the first-order gap is from the
        deformed wall's.
    max_ratio, max_gap_ratio, max_strain : float
        Thresholds of ``|u| / thickness``, ``|u| / hc`` and of the largest principal strain
        (-): ``validity.max_displacement_over_thickness``, ``..._over_gap``, ``max_strain``.
    advice : str
        Appended to each warning (what to use instead).
    first_order_gap : bool
        Whether the coupling uses the first-order gap ``d = u_y − y'u_x`` (a linearised wall):
        only then is ``|u| / hc`` above ``max_gap_ratio`` a warning. An exact-geometry wall
        reads the gap off the displaced surface, so the ratio is reported but not warned on.

    Returns
    -------
    dict
        ``max_displacement_m``, ``max_displacement_over_thickness``, ``thickness_there_m``,
        ``location_m``, ``max_displacement_over_gap``, ``max_principal_strain``, the
        thresholds, and ``warnings`` (messages).
    """
    u = np.asarray(displacement)
    pts_t = np.asarray(thickness_points_m)
    thick = np.asarray(thickness_m)
    ratio_best, where = 0.0, np.zeros(2)
    thickness_there = float("nan")
    for name in (solid.mesh.boundaries or {}):
        pts, dx, dy = solid.boundary_nodes(name)
        um = np.hypot(u[dx], u[dy])
        k = np.argmin((pts[0][:, None] - pts_t[0][None, :]) ** 2
                      + (pts[1][:, None] - pts_t[1][None, :]) ** 2, axis=1)
        ratio = um / thick[k]
        i = int(np.argmax(ratio))
        if ratio[i] > ratio_best:
            ratio_best, where, thickness_there = float(ratio[i]), pts[:, i], float(thick[k[i]])
    strain = max_principal_strain(solid, u)
    umax = max_displacement(solid, u)
    gap_ratio = umax / gap_m
    tail = f"; {advice}" if advice else ""
    warnings = []
    if ratio_best > max_ratio:
        warnings.append(
            f"small-deformation assumption: the wall moves by {ratio_best:.3g} of its local "
            f"thickness ({thickness_there * 1e3:.3g} mm) at ({where[0] * 1e3:.4g}, "
            f"{where[1] * 1e3:.4g}) mm, above the threshold {max_ratio:g} "
            f"(validity.max_displacement_over_thickness){tail}")
    if first_order_gap and gap_ratio > max_gap_ratio:
        warnings.append(
            f"small-deformation assumption: the wall moves by {umax * 1e3:.3g} mm, "
            f"{gap_ratio:.3g} of the gap at rest ({gap_m * 1e3:.3g} mm), above the threshold "
            f"{max_gap_ratio:g} (validity.max_displacement_over_gap): the first-order gap "
            f"d = u_y − y'u_x no longer describes the deformed wall{tail}")
    if strain > max_strain:
        warnings.append(f"small-deformation assumption: the largest principal strain is "
                        f"{strain:.3g}, above the threshold {max_strain:g} "
                        f"(validity.max_strain){tail}")
    return {
        "max_displacement_m": umax,
        "max_displacement_over_thickness": ratio_best,
        "thickness_there_m": thickness_there,
        "location_m": [float(where[0]), float(where[1])],
        "max_displacement_over_gap": gap_ratio,
        "max_principal_strain": strain,
        "threshold_displacement_over_thickness": max_ratio,
        "threshold_displacement_over_gap": max_gap_ratio,
        "threshold_strain": max_strain,
        "gap_check_applies": first_order_gap,
        "warnings": warnings,
    }
