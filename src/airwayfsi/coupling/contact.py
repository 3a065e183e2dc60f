r"""Contact of the deformable wall with the opposite wall, and the flow of a closed channel.

With ``coupling.contact`` a gap that closes is a state, not an error. The wall's response to
the fluid load is the frictionless unilateral contact problem

.. math::  h = q + M λ \ge 0, \quad λ \ge 0, \quad λ·h = 0 ,

solved exactly by the primal–dual active set method
(:func:`airwayfsi.solid.contact.solve_lcp`) on the wall's compliance operator. On an
exact-geometry wall the contact pressure is a follower load on the moved surface and the gap
is linearised about each iterate (exact at the converged state; :func:`contact_response`).
On a first-order wall (state ``d``, gap ``h = h_rest − d``, ``d = C p``) the contact
pressure ``λ`` (Pa) acts at the stations as the fluid pressure does, ``d = C (p + λ)``:
``q = h_rest − C p``, ``M = −C``, restricted to the stations that their own pressure moves
away from the opposite wall (not those held by a clamp). The hyperelastic wall has no
compliance operator: its contact is solved inside the nonlinear equilibrium
(:meth:`~airwayfsi.coupling.hyperelastic_wall.HyperelasticWall.contact_equilibrium`, a
semi-smooth Newton method on nodal forces normal to the opposite wall, the gap tolerance
``1e-10`` of the smallest rest gap), and its station contact pressure is the nodal force
divided by the node's tributary length on the deformed surface.

A channel whose gap falls below the closure floor (``coupling.closure_gap_fraction`` of the rest
constriction height) carries no flow: its stations upstream of the first closed station see
``p0``, those downstream of the last one ``ps``, and the contact zone between them is dry: no
fluid load (gauge 0), the contact pressure alone. (Were the zone given ``ps``, the closed
segment could start anywhere along a band that the tissue pressure alone cannot close, and the
closed state would not be unique.) Iterates are kept open by projection onto ``h ≥ 0``
(:func:`project_open`).

A closed steady state exists only where the closed load holds the wall shut — a tissue
(reference) pressure on the other faces above the passive closing pressure, say. Where neither
an open nor a closed state exists the iterations alternate between the two and the solve
reports that it did not converge, with its smallest gap.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .._types import FloatArray
from ..errors import ContactError
from ..fluid.base import Channel, FluidSolution
from ..solid import SolidState
from ..solid.contact import solve_lcp
from .exact_wall import DeformedInterface, ExactFEWall
from .hyperelastic_wall import HyperelasticWall
from .walls import GapWall, SolidWall, Wall


@dataclass(frozen=True)
class WallContact:
    """Contact of the wall with the opposite wall at the fluid's stations.

    Attributes
    ----------
    x_m : (n,) array
        Stations (m, streamwise).
    load : (n,) array
        Contact pressure at each station (Pa), ≥ 0.
    active : (n,) bool array
        Stations in contact.
    iterations : int
        Active-set iterations of the last solve.
    """

    x_m: FloatArray
    load: FloatArray
    active: np.ndarray
    iterations: int

    @property
    def closed(self) -> bool:
        """Whether the wall touches the opposite wall anywhere."""
        return bool(np.any(self.active))

    @property
    def contact_length_m(self) -> float:
        """Streamwise extent of the contact (m): from the first to the last station in contact
        (0 for one station, or none)."""
        if not self.closed:
            return 0.0
        x = self.x_m[self.active]
        return float(x.max() - x.min())


def supports_contact(wall: Wall) -> str | None:
    """None when ``wall`` can carry contact, else why not."""
    if isinstance(wall, HyperelasticWall):
        return None
    if isinstance(wall, GapWall | ExactFEWall):
        return None if wall.compliance is not None else "the wall has no compliance operator"
    return (f"contact is implemented for the linear solid's walls (first-order or exact "
            f"geometry) and the hyperelastic wall, not for a {type(wall).__name__}")


def _hyperelastic_contact_response(wall: HyperelasticWall, fluid: FluidSolution
                                   ) -> tuple[FloatArray, WallContact]:
    """Contact on the hyperelastic wall, solved in its equilibrium; the station contact
    pressure (Pa) is the normal nodal force ``λ`` (N/m) over the node's tributary length on
    the deformed surface (exact for a uniform pressure)."""
    c = wall.contact_equilibrium(fluid.pressure_Pa - wall.tissue_pressure_Pa)
    z = wall._sample(c.state)
    force = np.zeros(wall.stations.size)
    force[wall.contact_stations] = c.force_N_m
    load = force / wall.tributary_lengths(z)[wall.stations]
    return z, WallContact(wall._geometry(z).s, load, load > 0, c.iterations)


def _exact_contact_response(wall: ExactFEWall, fluid: FluidSolution, state: FloatArray
                            ) -> tuple[FloatArray, WallContact]:
    """Contact on the exact-geometry wall: the contact pressure ``λ`` at the stations is a
    follower load like the fluid's, so the state is affine in it, ``z = z_free + M_z λ`` with
    ``M_z = C G(z_k) E``; the gap, linearised about the iterate ``z_k`` (``∂h/∂z = −e`` at
    the station nodes), gives the LCP ``h(z_k) + H (z_free − z_k) + H M_z λ ≥ 0``. At the
    coupling's fixed point ``z = z_k`` the linearisation is exact, and so are the contact
    conditions."""
    free = np.asarray(wall.response(fluid, state))
    geo_free = wall._geometry(free)
    ns = geo_free.h.size
    none = np.zeros(ns)
    if np.min(geo_free.h) > 0:
        return free, WallContact(geo_free.s, none, none > 0, 0)
    geo = wall._geometry(state)
    n = wall.n_nodes
    h_z = np.zeros((ns, 2 * n))
    h_z[np.arange(ns), wall.stations] = -geo.e[0]
    h_z[np.arange(ns), n + wall.stations] = -geo.e[1]
    q = geo.h + h_z @ (free - state)  # the gap of z_free, linearised about the iterate
    c = np.asarray(wall.compliance)
    m_z = c @ (wall._load_matrix(state) @ wall.extension).toarray()  # (2 n_c, n_s)
    mat = h_z @ m_z  # ∂h/∂λ (m/Pa)
    opens = np.diag(mat)
    cand = np.flatnonzero(opens > 1e-9 * np.max(opens))
    lcp = solve_lcp(mat[np.ix_(cand, cand)], q[cand])
    lam = none.copy()
    lam[cand] = lcp.force
    z = free + m_z @ lam
    return z, WallContact(geo_free.s, lam, lam > 0, lcp.iterations)


def contact_response(wall: Wall, fluid: FluidSolution, state: FloatArray
                     ) -> tuple[FloatArray, WallContact]:
    """The wall's state under the fluid's load with contact (module docstring)."""
    why = supports_contact(wall)
    if why is not None:
        raise ValueError(f"coupling.contact: {why}")
    if isinstance(wall, HyperelasticWall):
        return _hyperelastic_contact_response(wall, fluid)
    if isinstance(wall, ExactFEWall):
        return _exact_contact_response(wall, fluid, state)
    assert isinstance(wall, GapWall)
    free = np.asarray(wall.response(fluid, state))
    c = np.asarray(wall.compliance)
    q = wall.h_rest_m - free
    none = np.zeros(q.size)
    if np.min(q) > 0:
        return free, WallContact(wall.x_m, none, none > 0, 0)
    # the stations their own pressure moves away from the opposite wall carry contact; the
    # others (held by a clamp) do not move
    opens = -np.diag(c)
    cand = np.flatnonzero(opens > 1e-9 * np.max(opens))
    lcp = solve_lcp(-c[np.ix_(cand, cand)], q[cand])
    lam = none.copy()
    lam[cand] = lcp.force
    d = free + c @ lam
    h = wall.h_rest_m - d
    if np.min(h) < -1e-9 * float(np.max(wall.h_rest_m)):
        i = int(np.argmin(h))
        raise ContactError(f"contact: station x = {wall.x_m[i]:.6g} m cannot be kept open "
                           f"(gap {h[i]:.3g} m; it does not move under its own pressure)")
    return d, WallContact(wall.x_m, lam, lam > 0, lcp.iterations)


def project_open(wall: Wall, state: FloatArray) -> FloatArray:
    """The nearest state with ``h ≥ 0`` at every station: componentwise on a first-order
    wall; on an exact-geometry wall each station node with a negative gap moved back along
    its gap direction by the gap (twice, for the curvature of the opposite wall)."""
    if isinstance(wall, DeformedInterface):
        z = np.array(state, dtype=float, copy=True)
        n = wall.n_nodes
        for _ in range(2):
            geo = wall._geometry(z)
            neg = np.flatnonzero(geo.h < 0)
            if neg.size == 0:
                break
            z[wall.stations[neg]] += geo.h[neg] * geo.e[0, neg]
            z[n + wall.stations[neg]] += geo.h[neg] * geo.e[1, neg]
        return z
    if not isinstance(wall, GapWall):
        raise ValueError(f"coupling.contact: {supports_contact(wall)}")
    return np.asarray(np.minimum(state, wall.h_rest_m))


def contact_solid_state(wall: SolidWall, fluid: FluidSolution, state: FloatArray,
                        contact: WallContact | None) -> SolidState:
    """The solid state of a coupled state with its contact loads: on the hyperelastic wall the
    equilibrium with contact under the fluid's pressure (its contact forces among the loads);
    on a linear wall the response to the fluid and contact pressures together."""
    if contact is None or not contact.closed:
        return wall.solid_state(fluid, state)
    if isinstance(wall, HyperelasticWall):
        return wall.contact_solid_state(fluid)
    return wall.solid_state(replace(fluid, pressure_Pa=fluid.pressure_Pa + contact.load), state)


def is_closed(channel: Channel, floor_m: float) -> bool:
    """Whether the gap is below the closure floor somewhere."""
    return bool(np.min(channel.h_m) <= floor_m)


def closed_channel_flow(channel: Channel, pressure_drop_Pa: float, outlet_pressure_Pa: float,
                        model: str, floor_m: float) -> FluidSolution:
    """The fluid solution of a closed channel: no flow, ``p0`` upstream of the first station
    below the floor ``floor_m``, ``ps`` downstream of the last, 0 between (module docstring)."""
    shut = np.flatnonzero(channel.h_m <= floor_m)
    first, last = int(shut[0]), int(shut[-1])
    k = np.arange(channel.x_m.size)
    p0 = outlet_pressure_Pa + pressure_drop_Pa
    p = np.where(k < first, p0, np.where(k > last, outlet_pressure_Pa, 0.0))
    return FluidSolution(channel.x_m, p, 0.0, float(channel.x_m[first]), 0.0, None,
                         float(pressure_drop_Pa), f"{model} (closed)")
