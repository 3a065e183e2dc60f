r"""A hyperelastic (large-deformation) wall: the exact-geometry wall on a nonlinear solid.

The fluid side is that of :class:`~airwayfsi.coupling.exact_wall.ExactFEWall` (the state is the
displacement ``z`` of the wetted boundary's nodes, the channel is measured from the moved
surface, the constriction is the minimum of the continuous deformed P2 surface). The response
solves the total-Lagrangian equilibrium of a
:class:`~airwayfsi.solid.hyperelastic.HyperelasticSolid`

.. math::  R(u) = f_{int}(u) - f_{ext}(u; p) = 0 ,

with the fluid's wall pressure as a follower load on the deformed wetted surface (the station
values at the chain's nodes, constant beyond the end stations, piecewise linear along each edge
as the exact linear wall's, attached to material points) and ``p_ref`` as a follower load on
the other faces; ``z̃`` is the chain's nodal displacement. Each response starts Newton from the
previous one (its loads to the new ones, in ``load_steps`` steps the first time), so a coupling
iteration near convergence costs one or two Newton iterations.

There is no compliance operator: the coupling uses a strategy that needs none (Aitken,
constant relaxation, IQN-ILS). Contact with the opposite wall (``coupling.contact``) is solved
inside the equilibrium (:meth:`HyperelasticWall.contact_equilibrium`): the stations' nodes may
not cross the opposite wall, ``h ≥ 0`` with the gap the fluid sees, and a station node in
contact carries a nodal force normal to the opposite wall (semi-smooth Newton,
:func:`~airwayfsi.solid.hyperelastic_contact.solve_with_obstacle`). A solid that does not
reach equilibrium raises
:class:`~airwayfsi.errors.SolidSolveError` (a load step that fails after its halvings, an
inverted element), which the coupling reports with where it happened.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from .._types import FloatArray
from ..errors import SolidSolveError
from ..fluid.base import FluidModel, FluidSolution
from ..geometry.polygon import closest_points
from ..solid import SolidState
from ..solid.hyperelastic import HyperelasticResult, HyperelasticSolid, NewtonSettings, PressureLoad
from ..solid.hyperelastic_cavity import HyperelasticCavity
from ..solid.hyperelastic_contact import ObstacleContact, solve_with_obstacle
from .exact_wall import _DPHI, _PHI, _Q_W, DeformedInterface, OppositeWall, PolylineWall

#: Contact: accepted penetration and gap of the station nodes in contact, relative to the
#: smallest rest gap of the stations.
CONTACT_GAP_TOLERANCE = 1e-10


class HyperelasticWall(DeformedInterface):
    """The wetted boundary of a hyperelastic solid under the fluid's follower pressure.

    Parameters
    ----------
    solid : HyperelasticSolid
        The nonlinear solid (P2 displacement).
    boundary, upstream_point_m, opposite, width_m, inlet_height_m, station_range_m
        As for :class:`~airwayfsi.coupling.exact_wall.ExactFEWall`.
    reference_pressure_Pa : float
        ``p_ref`` (Pa) on ``reference_boundaries``, a follower load as well.
    reference_boundaries : sequence of str
        Faces loaded by ``p_ref``.
    load_steps : int
        Load steps of the first solve (from rest); later solves start from the last state.
    cavity : HyperelasticCavity, optional
        An incompressible fluid in a cavity of the solid (the in-vitro tongue's water core):
        each equilibrium holds the deformed cavity's area, the fluid's pressure found with it
        (:class:`~airwayfsi.solid.hyperelastic_cavity.HyperelasticCavity`); the first solve
        starts from its sealed state. Not with contact.
    newton : NewtonSettings, optional
        The solid's Newton settings (default: the solid's, reusing the last factorised
        tangent across solves, :attr:`~airwayfsi.solid.hyperelastic.NewtonSettings.
        reuse_tangent`, while each chord correction is at most 0.7 times the last (0.3
        with a ``cavity``), up to 30 of them: on the palate at Table 1, 5 factorisations
        for its 12 responses instead of 27 with the tangent rebuilt at every solve,
        ``benchmarks/RESULTS.md`` §6).

    Attributes
    ----------
    solves : int
        Nonlinear solves done.
    newton_iterations : list of int
        Newton iterations of each solve (summed over its load steps).
    """

    def __init__(
        self,
        solid: HyperelasticSolid,
        boundary: str,
        upstream_point_m: Sequence[float] | FloatArray,
        opposite: OppositeWall,
        width_m: float,
        inlet_height_m: float | None = None,
        station_range_m: tuple[float, float] | None = None,
        reference_pressure_Pa: float = 0.0,
        reference_boundaries: Sequence[str] = (),
        load_steps: int = 1,
        newton: NewtonSettings | None = None,
        cavity: HyperelasticCavity | None = None,
    ) -> None:
        if load_steps < 1:
            raise ValueError(f"load_steps must be ≥ 1, got {load_steps}")
        self.solid = solid
        super().__init__(solid, boundary, upstream_point_m, opposite, width_m, inlet_height_m,
                         station_range_m)
        self.reference_pressure_Pa = float(reference_pressure_Pa)
        self.reference_boundaries = tuple(reference_boundaries)
        self.load_steps = int(load_steps)
        # a thin ring around its water core: its small tangent factorises in a few ms, less
        # than the chord steps its slow contraction would take (the nine-Δp sweep of the
        # 0.3 mm neo-Hookean shell 3.3 s with 0.7, 2.8 s with 0.3; benchmarks/RESULTS.md §12)
        contraction = 0.7 if cavity is None else 0.3
        self.newton = (replace(solid.newton, reuse_tangent=True,
                               chord_contraction=contraction, max_chord=30)
                       if newton is None else newton)
        if cavity is not None and cavity.solid is not solid:
            raise ValueError("the cavity must be of the wall's solid")
        self.cavity = cavity
        self.solves = 0
        self.newton_iterations: list[int] = []
        self._last: HyperelasticResult | None = None
        self._memo: tuple[bytes, HyperelasticResult] | None = None
        self._contact_memo: tuple[bytes, ObstacleContact] | None = None
        self._last_force: np.ndarray | None = None
        self._last_pressure: FloatArray | None = None
        # contact candidates: the stations' nodes that are not fully clamped
        dx = self.chain.dofs_x[self.stations]
        dy = self.chain.dofs_y[self.stations]
        held = np.isin(dx, solid.dirichlet_dofs) & np.isin(dy, solid.dirichlet_dofs)
        #: Indices (into the stations) of the nodes that may touch the opposite wall.
        self.contact_stations = np.flatnonzero(~held)
        self._contact_dofs = np.vstack([dx[~held], dy[~held]])

    @property
    def response_rtol(self) -> float:
        """Relative accuracy of a response (-): the solid's Newton increment tolerance
        (``newton.increment_rtol``). A coupled state's flow rate cannot be consistent to less
        than this (:func:`~airwayfsi.coupling.iteration.flow_rate_tolerance`)."""
        return float(self.newton.increment_rtol)

    # ------------------------------------------------------------------ no compliance operator

    @property
    def supports_compliance(self) -> bool:
        """A nonlinear wall has no compliance operator."""
        return False

    @property
    def compliance(self) -> FloatArray | None:
        """None: a nonlinear wall has no compliance operator."""
        return None

    @property
    def compliance_shape(self) -> tuple[int, int]:
        """``(0, 0)``: no operator."""
        return (0, 0)

    def operator_key(self) -> str:
        """No operator, no key."""
        return ""

    def compliance_matrix(self) -> FloatArray:
        """A nonlinear wall has no compliance operator."""
        raise TypeError("a hyperelastic wall has no compliance operator")

    def set_compliance(self, matrix: FloatArray) -> None:
        """A nonlinear wall has no compliance operator."""
        raise TypeError("a hyperelastic wall has no compliance operator")

    def response_jacobian(self, fluid: FluidModel, state: FloatArray, pressure_drop_Pa: float,
                          outlet_pressure_Pa: float, exact: bool = False) -> FloatArray | None:
        """None: the coupling uses a strategy without the wall's Jacobian."""
        return None

    # ------------------------------------------------------------------ response

    def _loads(self, pressure_Pa: FloatArray) -> tuple[PressureLoad, ...]:
        nodal = np.asarray(self.extension @ np.asarray(pressure_Pa, dtype=float))
        loads = [PressureLoad(self.boundary, nodal, True, self.chain.dofs_x, "linear")]
        if self.reference_pressure_Pa != 0.0:
            loads += [PressureLoad(name, self.reference_pressure_Pa, True)
                      for name in self.reference_boundaries]
        return tuple(loads)

    def equilibrium(self, pressure_Pa: FloatArray) -> HyperelasticResult:
        """The solid's equilibrium under the station pressures (Pa), from the last one."""
        key = np.asarray(pressure_Pa, dtype=float).tobytes()
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        steps = self.load_steps if self._last is None else 1
        if self.cavity is not None:
            result = self.cavity.solve(self._loads(pressure_Pa), initial=self._last,
                                       n_steps=steps, newton=self.newton)
        else:
            result = self.solid.solve(pressures=self._loads(pressure_Pa), initial=self._last,
                                      n_steps=steps, newton=self.newton)
        self.solves += 1
        self.newton_iterations.append(int(sum(result.iterations)))
        self._last = result
        self._last_pressure = np.asarray(pressure_Pa, dtype=float)
        self._memo = (key, result)
        return result

    def _sample(self, state: SolidState) -> FloatArray:
        u = np.asarray(state.displacement)
        return np.concatenate([u[self.chain.dofs_x], u[self.chain.dofs_y]])

    def response(self, fluid: FluidSolution, state: FloatArray) -> FloatArray:
        """``z̃``: the chain's displacement (m) at equilibrium under the fluid's pressure."""
        return self._sample(self.equilibrium(fluid.pressure_Pa - self.tissue_pressure_Pa))

    def solid_state(self, fluid: FluidSolution, state: FloatArray) -> SolidState:
        """The solid's equilibrium under a coupled state's pressure (a
        :class:`~airwayfsi.solid.hyperelastic.HyperelasticResult`)."""
        return self.equilibrium(fluid.pressure_Pa - self.tissue_pressure_Pa)

    def reset(self) -> None:
        """Forget the last equilibrium (the next solve starts from rest)."""
        self._last = None
        self._memo = None
        self._contact_memo = None
        self._last_force = None
        self._last_pressure = None

    # ------------------------------------------------------------------ contact

    def _obstacle(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The gap (m) of points (2, k) to the opposite wall and the unit directions towards
        it (2, k). On a polyline the direction is its segment's normal where the closest point
        slides along a segment (``(q − P)/h`` in exact arithmetic, but free of the round-off
        of a point on the wall), ``(q − P)/h`` where it is a vertex, and there, for a point
        on the wall, the bisector of the two segments' normals."""
        h, _, e, _ = self.opposite.gap(points)
        if not isinstance(self.opposite, PolylineWall):
            return np.asarray(h), np.asarray(e)
        poly = self.opposite.points_m
        _, _, seg, t = closest_points(points, poly)
        tan = np.diff(poly, axis=1)
        tan = tan / np.hypot(*tan)
        normal = self.opposite.side * np.vstack([tan[1], -tan[0]])  # (2, segments)
        out = np.array(e, dtype=float, copy=True)
        slides = (t > 0.0) & (t < 1.0)
        out[:, slides] = normal[:, seg[slides]]
        length = float(np.min(np.hypot(*np.diff(poly, axis=1))))
        on_vertex = ~slides & (np.abs(h) < 1e-6 * length)
        if np.any(on_vertex):
            k = seg[on_vertex] + np.where(t[on_vertex] >= 1.0, 1, 0)  # the vertex's index
            a = normal[:, np.clip(k - 1, 0, normal.shape[1] - 1)]
            b = normal[:, np.clip(k, 0, normal.shape[1] - 1)]
            out[:, on_vertex] = (a + b) / np.hypot(*(a + b))
        return np.asarray(h), out

    def contact_equilibrium(self, pressure_Pa: FloatArray) -> ObstacleContact:
        """The solid's equilibrium under the station pressures (Pa) with the stations' nodes
        kept off the opposite wall (frictionless contact, module docstring), from the last
        one and its contact forces; its gap tolerance is :data:`CONTACT_GAP_TOLERANCE` of the
        smallest rest gap."""
        if self.cavity is not None:
            raise SolidSolveError("contact of a hyperelastic wall with a fluid-filled cavity "
                                  "is not implemented")
        key = np.asarray(pressure_Pa, dtype=float).tobytes()
        if self._contact_memo is not None and self._contact_memo[0] == key:
            return self._contact_memo[1]
        target = np.asarray(pressure_Pa, dtype=float)
        tol = CONTACT_GAP_TOLERANCE * float(np.min(self.h_rest_stations))

        def solve(p: FloatArray) -> ObstacleContact:
            return solve_with_obstacle(
                self.solid, self._contact_dofs, self._obstacle, tol, pressures=self._loads(p),
                initial=self._last, force_N_m=self._last_force,
                n_steps=self.load_steps if self._last is None else 1, newton=self.newton)

        try:
            out = solve(target)
        except SolidSolveError:
            if self._last_pressure is None:
                raise
            # continuation in the station pressures from the last equilibrium's, the step
            # halved on failure (at most 6 times) and doubled after a success
            start, s, ds = self._last_pressure, 0.0, 0.5
            while s < 1.0:
                s1 = min(1.0, s + ds)
                try:
                    out = solve(start + s1 * (target - start))
                except SolidSolveError:
                    if ds < 1.0 / 64:
                        raise
                    ds /= 2
                    continue
                self._last, self._last_force, s = out.state, out.force_N_m, s1
                ds = min(2 * ds, 1.0)
        self._last_pressure = target
        self.solves += out.iterations
        self.newton_iterations.append(out.newton_iterations)
        self._last = out.state
        self._last_force = out.force_N_m
        self._memo = None
        self._contact_memo = (key, out)
        return out

    def tributary_lengths(self, state: FloatArray) -> FloatArray:
        """``L_c = ∫ φ_c |P′(t)| dt`` (m) of each chain node on the deformed surface of
        ``state``: the nodal force of a unit uniform traction, so that ``f_c / L_c`` is a
        pressure (Pa) that is exact for a uniform one."""
        pts = self._points(state)
        nf = self.chain.facets.size
        k = np.arange(nf)
        nodes = np.vstack([2 * k, 2 * k + 1, 2 * k + 2])  # (3, nf)
        tan = np.einsum("anf,nq->afq", pts[:, nodes], _DPHI)  # (2, nf, 6)
        w = np.einsum("q,cq,fq->fc", _Q_W, _PHI, np.hypot(tan[0], tan[1]))  # (nf, 3)
        out = np.zeros(self.n_nodes)
        np.add.at(out, nodes.T, w)
        return out

    def contact_solid_state(self, fluid: FluidSolution) -> HyperelasticResult:
        """The solid's equilibrium under a coupled state's pressure with contact: its loads
        (``loads.nodal``) carry the contact forces (the state of the last contact solve under
        that pressure, else solved from the last one)."""
        return self.contact_equilibrium(fluid.pressure_Pa - self.tissue_pressure_Pa).state
