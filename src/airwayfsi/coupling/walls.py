r"""Walls: what the coupling needs from a structure.

A wall has a **state** ``z`` (a vector the coupling iterates on), makes the fluid's
**channel** for a state (stations, gap), and gives its **response** ``z̃`` to the fluid's load
on that channel; a steady state is ``z̃(z) = z`` (:class:`Wall`). Two kinds:

* **first-order walls** (:class:`GapWall`: :class:`FEWall`, :class:`WinklerWall` and the curved
  wall): the state is the gap reduction ``d(x_i)`` (m) on fixed stations ``x_i``, the channel
  ``h = h_rest − d``, and the response "given the wall pressure ``p(x_i)``, how much does the gap
  close?" — the paper's small-deformation setting;
* **exact-geometry walls** (:mod:`.exact_wall`): the state is the displacement of the wetted
  nodes; the fluid sees the deformed surface and the pressure follows it.

:class:`FEWall` is a finite-element solid whose deforming surface lies under a rigid flat
opposite wall. A wetted point at rest ``(x_i, y_i)`` moves by ``u = (u_x, u_y)``; to first order
(small deformations) the surface height at the fixed station ``x_i`` changes by
``u_y − y'(x_i) u_x``, so

.. math::  d_i = u_y(x_i, y_i) - y'(x_i)\, u_x(x_i, y_i).

Because the solid is linear, ``d = C p`` with a dense compliance matrix ``C = S K^{-1} G`` that
is built once per mesh from the stored factorisation (one solve per grid node); a coupling
iteration then costs one small dense product. ``operator="direct"`` does a sparse solve per call
instead (the plain partitioned approach, kept for verification).

:class:`WinklerWall` is a bed of independent springs, ``d = −(p − p_ref)/k``: a manufactured
structure whose coupled steady state with Bernoulli flow is known independently.
"""

from __future__ import annotations

import hashlib
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray
from ..fluid.base import Channel, FluidModel, FluidSolution, exact_pressure_jacobian
from ..solid import LinearSolid, SolidState


class Wall(Protocol):
    """A deformable wall as the coupling loop sees it.

    Attributes
    ----------
    width_m, inlet_height_m : float
        Span width and inlet height of the channel (m).
    applies_shear : bool
        Whether :meth:`response` uses the fluid's wall shear.
    state_size : int
        Length of the state vector ``z``; ``z = 0`` is the wall at rest.
    """

    width_m: float
    inlet_height_m: float

    @property
    def applies_shear(self) -> bool:
        """Whether the wall is loaded by the fluid's wall shear too."""
        ...

    @property
    def state_size(self) -> int:
        """Length of the state vector."""
        ...

    def channel(self, state: FloatArray) -> Channel:
        """The fluid's channel for a state (its gap may be ≤ 0: closure, checked by the
        caller)."""
        ...

    def response(self, fluid: FluidSolution, state: FloatArray) -> FloatArray:
        """The wall's state ``z̃`` under the fluid's load on ``channel(state)``."""
        ...

    def gap_reduction(self, state: FloatArray) -> FloatArray:
        """``h_rest − h`` (m) at the stations of ``channel(state)``."""
        ...

    def rest_gap(self, state: FloatArray) -> FloatArray:
        """The gap at rest (m) at the material points of the stations of ``channel(state)``."""
        ...

    def constriction(self, state: FloatArray) -> tuple[float, float]:
        """Position (m, streamwise) and height (m) of the narrowest gap of a state."""
        ...

    def response_jacobian(self, fluid: FluidModel, state: FloatArray, pressure_drop_Pa: float,
                          outlet_pressure_Pa: float, exact: bool = False) -> FloatArray | None:
        """``∂z̃/∂z`` (state_size, state_size), or None when the wall cannot give it.

        ``exact`` asks for the true Jacobian (continuation); otherwise an approximate fluid
        Jacobian (``fluid.jacobian_kind == "approximate"``) may be used.
        """
        ...


class SolidWall(Wall, Protocol):
    """A wall backed by a finite-element solid: its compliance operator (kept in the cache)
    and the full solid state of a coupled state."""

    @property
    def supports_compliance(self) -> bool:
        """Whether the wall has a compliance operator (a linear solid); without one the other
        operator members are not used."""
        ...

    @property
    def compliance(self) -> FloatArray | None:
        """The compliance operator if built, else None."""
        ...

    @property
    def compliance_shape(self) -> tuple[int, int]:
        """Shape of :meth:`compliance_matrix`."""
        ...

    def operator_key(self) -> str:
        """SHA-256 of everything the compliance operator depends on."""
        ...

    def compliance_matrix(self) -> FloatArray:
        """Build the compliance operator (one factorised solve per column)."""
        ...

    def set_compliance(self, matrix: FloatArray) -> None:
        """Use a precomputed compliance operator."""
        ...

    def solid_state(self, fluid: FluidSolution, state: FloatArray) -> SolidState:
        """The full solid state (displacement and solid-pressure fields) of a coupled state."""
        ...


class GapWall:
    """The first-order wall: the state is the gap reduction ``d`` (m) on fixed stations.

    Subclasses set ``x_m`` and ``h_rest_m`` (n,), ``width_m``, ``inlet_height_m`` and implement
    :meth:`displacement` (``d`` for a wall pressure) and the ``compliance`` property
    (``∂d/∂p``, or None).
    """

    x_m: FloatArray
    h_rest_m: FloatArray
    width_m: float
    #: Pressure of the tissue behind the wetted surface (Pa, gauge): the wetted surface is
    #: loaded by ``p − tissue_pressure_Pa`` (the transmural pressure).
    tissue_pressure_Pa: float = 0.0
    inlet_height_m: float

    @property
    def applies_shear(self) -> bool:
        """Whether the wall is loaded by the fluid's wall shear too."""
        return False

    @property
    def compliance(self) -> FloatArray | None:
        """``∂d/∂p`` (m/Pa), shape (n, n), or None."""
        return None

    def displacement(self, pressure_Pa: FloatArray,
                     shear_Pa: FloatArray | None = None) -> FloatArray:
        """Gap reduction ``d`` (m), shape (n,), for the wall pressure (Pa), shape (n,), and the
        wall shear stress (Pa) where the wall applies it."""
        raise NotImplementedError

    @property
    def state_size(self) -> int:
        """``n``, the number of stations."""
        return int(self.x_m.size)

    def channel(self, state: FloatArray) -> Channel:
        """``h = h_rest − d`` on the fixed stations."""
        return Channel.unchecked(self.x_m, self.h_rest_m - state, self.width_m,
                                 self.inlet_height_m)

    def response(self, fluid: FluidSolution, state: FloatArray) -> FloatArray:
        """``d`` under the fluid's pressure (and shear when applied)."""
        shear = fluid.wall_shear_lower_Pa if self.applies_shear else None
        return np.asarray(self.displacement(fluid.pressure_Pa - self.tissue_pressure_Pa, shear))

    def gap_reduction(self, state: FloatArray) -> FloatArray:
        """The state itself."""
        return np.asarray(state)

    def rest_gap(self, state: FloatArray) -> FloatArray:
        """``h_rest`` on the fixed stations."""
        return self.h_rest_m

    def constriction(self, state: FloatArray) -> tuple[float, float]:
        """The station with the smallest gap (the first if several)."""
        h = self.h_rest_m - state
        i = int(np.argmin(h))
        return float(self.x_m[i]), float(h[i])

    def response_jacobian(self, fluid: FluidModel, state: FloatArray, pressure_drop_Pa: float,
                          outlet_pressure_Pa: float, exact: bool = False) -> FloatArray | None:
        """``∂d̃/∂d = −C ∂p/∂h`` with the compliance ``C``, or None without it."""
        compliance = self.compliance
        if compliance is None:
            return None
        ch = self.channel(state)
        p_h = (exact_pressure_jacobian(fluid, ch, pressure_drop_Pa, outlet_pressure_Pa) if exact
               else fluid.pressure_jacobian(ch, pressure_drop_Pa, outlet_pressure_Pa))
        cp = compliance @ p_h  # dense @ sparse (Bernoulli) or dense @ dense
        return np.asarray(-np.asarray(cp))


@dataclass(frozen=True)
class WinklerWall(GapWall):
    """Spring-bed wall: ``d(x) = −(p(x) − p_ref) / k``; suction (p < p_ref) narrows the gap.

    Attributes
    ----------
    x_m, h_rest_m : (n,) arrays
        Grid (m) and gap at rest (m).
    stiffness_Pa_m : float
        Spring stiffness k (Pa/m).
    width_m, inlet_height_m : float
        Span width and inlet height (m) of the channel.
    reference_pressure_Pa : float
        Pressure at which the springs are unloaded (Pa).
    """

    x_m: FloatArray
    h_rest_m: FloatArray
    stiffness_Pa_m: float
    width_m: float
    inlet_height_m: float
    reference_pressure_Pa: float = 0.0

    def displacement(self, pressure_Pa: FloatArray,
                     shear_Pa: FloatArray | None = None) -> FloatArray:
        """``−(p − p_ref)/k`` (m); springs carry no shear."""
        return -(np.asarray(pressure_Pa) - self.reference_pressure_Pa) / self.stiffness_Pa_m

    @property
    def compliance(self) -> FloatArray:
        """``∂d/∂p = −I/k`` (m/Pa), shape (n, n)."""
        return -np.eye(self.x_m.size) / self.stiffness_Pa_m


OPERATORS = ("auto", "compliance", "direct")


def check_operator(operator: str) -> None:
    """``ValueError`` naming ``coupling.operator`` unless it is one of :data:`OPERATORS`."""
    if operator not in OPERATORS:
        raise ValueError(
            f"coupling.operator must be 'auto', 'compliance' or 'direct', got {operator!r}")


def unit_pressure_load(solid: LinearSolid, boundaries: Sequence[str]) -> FloatArray:
    """The load vector (ndofs,) of a unit pressure on each of ``boundaries`` (the faces that
    carry the reference pressure)."""
    load = np.zeros(solid.ndofs)
    for name in boundaries:
        load += solid.pressure_load(name, lambda x, y: np.ones_like(x))
    return load


def interface_compliance(solid: LinearSolid, sampling: sp.spmatrix,
                         load: sp.spmatrix) -> FloatArray:
    """``S K⁻¹ G`` (dense) for a sampling ``S`` (k, ndofs_u) and a load ``G`` (ndofs, n) that
    touch only displacement dofs, through the flexibility on the dofs they touch."""
    s = sp.csc_matrix(sampling)
    g = sp.csr_matrix(load)
    for m in (s, g):  # facet assembly stores the zeros of the element's interior nodes
        m.data[np.abs(m.data) <= 1e-14 * np.max(np.abs(m.data), initial=0.0)] = 0.0
        m.eliminate_zeros()
    cols = np.flatnonzero(np.diff(s.indptr))
    rows = np.flatnonzero(np.diff(g.indptr))
    if np.any(rows >= solid.ndofs_u):
        raise ValueError("the load must act on displacement dofs only")
    gamma = np.union1d(cols, rows)
    flex = solid.flexibility(gamma)
    return np.asarray(s[:, gamma] @ (flex @ g[gamma].toarray()))


class LinearFEWall(ABC):
    """What linear finite-element walls share: the compliance matrix, its cache key, and the
    full solid state behind the last load. A :class:`Wall`.

    Subclasses set ``solid``, ``load_operator`` (ndofs, n), ``sampling`` (n, ndofs_u), ``x_m``,
    ``h_rest_m``, ``width_m``, ``inlet_height_m``, ``operator``, ``solves`` and ``_compliance``
    in their constructor, and implement :meth:`displacement` and :meth:`state`.
    """

    _key_tag = b"airwayfsi-compliance-v1"
    solid: LinearSolid
    load_operator: sp.csc_matrix
    sampling: sp.csr_matrix
    x_m: FloatArray
    h_rest_m: FloatArray
    width_m: float
    inlet_height_m: float
    operator: str
    solves: int
    _compliance: FloatArray | None
    _operator_key: str | None = None
    _applies_shear: bool = False

    @property
    def applies_shear(self) -> bool:
        """Whether the wall is loaded by the fluid's wall shear too."""
        return self._applies_shear

    @property
    def supports_compliance(self) -> bool:
        """A linear wall has a compliance operator."""
        return True

    @abstractmethod
    def solid_state(self, fluid: FluidSolution, state: FloatArray) -> SolidState:
        """The full solid state (displacement and solid-pressure fields) of a coupled state."""

    @property
    def compliance_shape(self) -> tuple[int, int]:
        """Shape of :meth:`compliance_matrix`."""
        return (int(self.x_m.size), int(self.x_m.size))

    @property
    def compliance(self) -> FloatArray | None:
        """The dense compliance matrix ``∂d/∂p`` (m/Pa) if built, else None."""
        return self._compliance

    def set_compliance(self, matrix: FloatArray) -> None:
        """Use a precomputed compliance matrix (e.g. from the on-disk cache)."""
        if matrix.shape != self.compliance_shape:
            raise ValueError(f"compliance matrix must have shape {self.compliance_shape}, got "
                             f"{matrix.shape}")
        self._compliance = np.array(matrix, dtype=float)

    def scale_reference(self, factor: float) -> None:
        """For a copy of this wall whose solid's modulus is divided by ``factor`` (its
        compliance scaled by ``factor``, :meth:`~airwayfsi.Case.reconfigured`): scale what
        the wall keeps of the solid's response to its reference loads as well. None here."""
        return None  # a hook: the walls that keep a reference response override it

    def operator_key(self) -> str:
        """SHA-256 of everything the compliance matrix depends on.

        The stiffness matrix (so mesh, material and element), the constrained dofs, the load
        operator (wetted boundary, fluid grid) and the displacement sampling (grid, slopes).
        Computed once per wall (those operators do not change after construction).
        """
        if self._operator_key is not None:
            return self._operator_key
        h = hashlib.sha256(self._key_tag)
        k = self.solid.stiffness.tocsr()
        arrays = [k.data, k.indices, k.indptr, self.solid.dirichlet_dofs]
        for m in (self.load_operator.tocsr(), self.sampling.tocsr()):
            arrays += [m.data, m.indices, m.indptr, np.asarray(m.shape)]
        for a in arrays:
            h.update(np.ascontiguousarray(a).tobytes())
            h.update(str(np.asarray(a).dtype).encode())
        self._operator_key = h.hexdigest()
        return self._operator_key

    def compliance_matrix(self) -> FloatArray:
        """Dense ``C`` (m/Pa), shape (n, n): ``d = C p``.

        ``C = S K⁻¹ G`` with the sampling ``S`` and the load ``G`` both supported on the wetted
        boundary's dofs ``Γ``, so ``C = S_Γ (K⁻¹)_ΓΓ G_Γ`` from the solid's
        :meth:`~airwayfsi.solid.LinearSolid.flexibility` (one factorisation, no solve per
        column)."""
        return interface_compliance(self.solid, self.sampling, self.load_operator)


class FEWall(LinearFEWall, GapWall):
    """A linear elastic solid whose wetted surface faces a rigid flat wall.

    Parameters
    ----------
    solid : LinearSolid
        Assembled and factorised solid (e.g. :class:`~airwayfsi.solid.LinearElasticSolid`).
    boundary : str
        Name of the wetted boundary of the mesh.
    opposite_wall_y_m : float
        Height of the rigid opposite wall (m); ``h_rest = opposite_wall_y_m − y``.
    slope : callable
        ``y'(x)`` of the wetted surface at rest, for the first-order gap change.
    x_range_m : (float, float)
        Stations of the wetted surface used as the fluid grid (the surface's displacement-basis
        nodes with ``x_range_m[0] ≤ x ≤ x_range_m[1]``). Outside it the pressure is extended as a
        constant.
    width_m, inlet_height_m : float
        Span width and inlet height of the channel (m).
    shear : bool
        Also load the wetted surface with the fluid's wall shear stress as a tangential
        traction (viscous fluid models only; its compliance is built on first use).
    operator : "auto", "compliance" or "direct"
        ``"compliance"`` builds the dense compliance matrix at once; ``"direct"`` solves the sparse
        system at every call; ``"auto"`` solves directly until the compliance matrix is built
        or set (a case's sweep does, when it expects more solves than there are grid nodes).
    """

    def __init__(
        self,
        solid: LinearSolid,
        boundary: str,
        opposite_wall_y_m: float,
        slope: Callable[[FloatArray], FloatArray],
        x_range_m: tuple[float, float],
        width_m: float,
        inlet_height_m: float,
        operator: Literal["auto", "compliance", "direct"] = "auto",
        shear: bool = False,
    ) -> None:
        points, dofs_x, dofs_y = solid.boundary_nodes(boundary)
        keep = (points[0] >= x_range_m[0]) & (points[0] <= x_range_m[1])
        order = np.argsort(points[0, keep])
        pts = points[:, keep][:, order]
        if pts.shape[1] < 3 or np.any(np.diff(pts[0]) <= 0):
            raise ValueError("the wetted surface must be a graph y(x) with ≥ 3 nodes in x_range_m")
        self.solid = solid
        self.boundary = boundary
        self.x_m: FloatArray = pts[0].copy()
        self.y_rest_m: FloatArray = pts[1].copy()
        self.h_rest_m: FloatArray = opposite_wall_y_m - self.y_rest_m
        self.width_m = width_m
        self.inlet_height_m = inlet_height_m
        self.opposite_wall_y_m = opposite_wall_y_m
        n = self.x_m.size
        slopes = np.asarray(slope(self.x_m), dtype=float)
        rows = np.concatenate([np.arange(n), np.arange(n)])
        cols = np.concatenate([dofs_y[keep][order], dofs_x[keep][order]])
        vals = np.concatenate([np.ones(n), -slopes])
        self.sampling = sp.csr_matrix((vals, (rows, cols)), shape=(n, solid.ndofs_u))
        self.load_operator = solid.boundary_pressure_operator(boundary, self.x_m).tocsc()
        self._applies_shear = shear
        self.shear_operator = (solid.boundary_shear_operator(boundary, self.x_m).tocsc()
                               if shear else None)
        self._shear_compliance: FloatArray | None = None
        check_operator(operator)
        self.operator = operator
        self.solves = 0
        self._compliance: FloatArray | None = None
        if operator == "compliance":
            self._compliance = self.compliance_matrix()

    def displacement(self, pressure_Pa: FloatArray,
                     shear_Pa: FloatArray | None = None) -> FloatArray:
        """Gap reduction ``d`` (m) for the wall pressure (Pa) and, when the wall applies it, the
        wall shear stress (Pa, positive downstream) on the grid."""
        if self._compliance is not None:
            d = self._compliance @ pressure_Pa
            if shear_Pa is not None and self.shear_operator is not None:
                if self._shear_compliance is None:
                    assert self.shear_operator is not None
                    self._shear_compliance = interface_compliance(self.solid, self.sampling,
                                                                  self.shear_operator)
                d = d + self._shear_compliance @ shear_Pa
            return np.asarray(d)
        return np.asarray(self.sampling @ self.state(pressure_Pa, shear_Pa).displacement)

    def state(self, pressure_Pa: FloatArray, shear_Pa: FloatArray | None = None) -> SolidState:
        """The full solid state (displacement and solid pressure fields) for a wall pressure
        (and wall shear, when applied)."""
        self.solves += 1
        load = self.load_operator @ pressure_Pa
        if shear_Pa is not None and self.shear_operator is not None:
            load = load + self.shear_operator @ shear_Pa
        return self.solid.solve(load)

    def station_points_m(self) -> FloatArray:
        """The stations' points on the wetted surface at rest (2, n) (m)."""
        return np.vstack([self.x_m, self.y_rest_m])

    def solid_state(self, fluid: FluidSolution, state: FloatArray) -> SolidState:
        """The solid state under the fluid's pressure (and shear when applied)."""
        return self.state(fluid.pressure_Pa - self.tissue_pressure_Pa,
                          fluid.wall_shear_lower_Pa if self.applies_shear else None)
