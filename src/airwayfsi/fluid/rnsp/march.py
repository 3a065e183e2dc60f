r"""Steady Reduced Navier–Stokes / Prandtl (RNS/P) flow in a 2D channel of given flow rate.

The channel has walls ``y = F1(x)`` (lower) and ``y = F2(x)`` (upper) and gap
``H(x) = F2 − F1 > 0``. A volume flow ``Q`` (m³/s) crosses a span of width ``w`` (m), so the
flow per unit span is ``q = Q/w`` (m²/s); side walls are neglected (``w ≫ H``).

Equations
---------
RNS/P is the steady Navier–Stokes system with the streamwise diffusion ``ν ∂²u/∂x²`` and the
cross-stream pressure variation dropped (Chouly et al., eq. 3). In scaled variables (overbars
dropped)

.. math::

    u u_x + v u_y = -p'(x) + u_{yy}, \qquad p_y = 0, \qquad u_x + v_y = 0,

    u = v = 0 \text{ on } y = F_1(x), F_2(x), \qquad \int_{F_1}^{F_2} u\,dy = 1 .

Scaling
-------
With the inlet gap ``h0 = H(x0)``, the bulk velocity ``U0 = q/h0`` and the Reynolds number
``Re = U0 h0/ν = q/ν`` (ν = μ/ρ):

==========================  ===============================
quantity                    scale
==========================  ===============================
y, F1, F2, H                h0
x − x0                      h0·Re
u                           U0
v                           U0/Re
p − p(x0)                   ρ U0²
wall shear τ                μ U0/h0   (τ̄ = ∂ū/∂ȳ at the wall)
==========================  ===============================

The scaled equations contain no Re: a constriction of physical length λ has the scaled length
``ℓ = λ/(h0 Re)`` and every scaled result depends on the scaled gap ``H̄(ξ)`` only. The
fully developed solution is ``ū = 6ȳ(1−ȳ)``, ``p̄' = −12``, ``τ̄ = 6``, i.e.
``dp/dx = −12 μ q/h0³``.

Discretisation
--------------
Prandtl transposition and normalisation ``ξ = x̄``, ``η = (ȳ − F̄1)/H̄ ∈ [0, 1]`` give

.. math::

    u u_\xi + W u_\eta = -G(\xi) + u_{\eta\eta}/H^2, \qquad
    \partial_\xi(H u) + \partial_\eta(H W) = 0, \qquad W(0) = 0, \qquad H\int_0^1 u\,d\eta = 1,

with ``G = dp̄/dξ`` and ``W = [v̄ − ū(F̄1' + ηH̄')]/H̄``. Only ``H`` enters, so the solution
(pressure, wall shear on both walls, ``u(η)``) is invariant under any split of the gap between
the walls (transposition invariance).

* ξ: the user's stations; variable-step BDF2 (backward Euler on the first step) for ``∂ξ u``
  and ``∂ξ(Hu)``; fully implicit, second order.
* η: ``n_eta`` intervals, uniform or tanh-clustered to both walls (``eta_clustering``);
  three-point central differences (second order on smooth grids, exact for quadratics);
  the trapezoid rule for the flux and for the cumulative integral giving ``W``.
* Per station, Newton's method on ``(u_1..u_{N−1}, G)`` with ``W`` carried as an auxiliary
  unknown, started from ``H u`` and ``G`` extrapolated linearly from the two previous stations:
  the Jacobian is block-tridiagonal in ``(u_j, W_j)`` (2×2 blocks; banded, bandwidths 3/2, in
  the interleaved ordering) and bordered by the ``G`` column and the flux row. The compiled
  kernel solves it by a Thomas-type sweep for two right-hand sides with ``G`` eliminated
  through the flux row (O(N), see :mod:`._numba`); the NumPy path by LAPACK's band LU
  (``dgbsv``). The BDF2 derivatives are evaluated in difference form,
  ``a0 (u − u¹) + a2 (u² − u¹)``, so their round-off is relative to the derivative rather than
  to ``a0·u``. Steps are damped so that
  ``max|δu| ≤ 0.2``. A station is accepted when the undamped update satisfies
  ``max|δu| ≤ tol·max(1, max|u|)`` and ``|δG|·max|∂u/∂G| ≤ tol·max(1, max|u|)`` (the change
  of G is measured by the velocity change it causes); otherwise
  :class:`RNSPConvergenceError` is raised (no unconverged result is ever returned).
* Reversed flow: FLARE (Reyhner & Flügge-Lotz) replaces the convection speed ``u`` in
  ``u u_ξ`` by ``u⁺ = (u + sqrt(u² + ε²))/2`` (default ε = 1e-3), or by ``max(u, 0)`` with
  ``flare_epsilon=0``. Inside a bubble the streamwise convection is thus dropped, and the
  single march has no upstream influence: separation is computed before any u < 0 appears,
  while reattachment and bubble length are those of the FLARE-modified equations. Here they
  are insensitive to ε ≤ 1e-2, Δξ and N, but Navier–Stokes bubbles are longer.
* Reversed flow, swept (``reversed_flow="sweeps"``): the FLARE march is repeated with the
  dropped term restored, ``u ∂ξu = u⁺ ∂ξ⁻u + u⁻ ∂ξ⁺u`` (``u⁻ = u − u⁺ ≤ 0``), ``∂ξ⁺`` the
  mirrored BDF2 difference on the next two stations of the previous sweep (the weight ``u⁻``
  lagged too, so the added term is linear and adds ``|u⁻| a0 ≥ 0`` to the diagonal); at the
  last station, where nothing lies downstream, the reversed convection is ``|u| ∂ξ⁻u``. The
  sweeps start from ``|u| ∂ξu`` in reversed flow when the FLARE march fails, and their fixed
  point is found by Anderson acceleration (the plain iteration diverges near the outlet of the
  in-vitro channel). Without reversed flow the result is FLARE's, bit for bit; upstream of
  the first reversed-flow station likewise (so the separation point is FLARE's).
* Pressure: ``p̄`` is the trapezoid integral of ``G`` over ξ, ``p̄(ξ0) = 0``.
* Wall shear: ``τ̄_lower = u_η(0)/H``, ``τ̄_upper = −u_η(1)/H`` from three-point one-sided
  differences.

With the trapezoid flux, the discrete fully developed state of a straight channel is exactly
``u = 6η(1−η)/(1−Δη²)`` and ``G = −12/(1−Δη²)`` on a uniform grid.

Conventions of the outputs (SI)
-------------------------------
* Pressure gauge: ``pressure_Pa`` is ``p(x) − p(x0)``, so ``pressure_Pa[0] == 0``; the
  pressure drop over the channel is ``−pressure_Pa[-1]``.
* Wall shear: the streamwise shear stress exerted *by the fluid on each wall*, positive
  downstream (+x) for attached forward flow on both walls: ``τ_lower = μ ∂u/∂y|_{F1}``,
  ``τ_upper = −μ ∂u/∂y|_{F2}``. A sign change marks separation / reattachment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dgbsv as _dgbsv

from ..._types import FloatArray
from ...constants import AIR_DENSITY_KG_M3, AIR_VISCOSITY_PA_S
from ...errors import FluidSolveError
from .._checks import channel_walls as _geometry
from .._checks import int_in as _int_in
from .._checks import positive_float as _positive_float
from .._checks import readonly as _readonly
from .._checks import zero_crossings as _zero_crossings
from .._flow_rate import (
    bernoulli_poiseuille_exponent,
    bernoulli_poiseuille_flow_rate,
    flow_rate_for_pressure_drop,
)
from .._scales import ChannelFlowScales

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

InletKind = Literal["poiseuille", "flat"]
Backend = Literal["numba", "numpy"]
ReversedFlow = Literal["flare", "sweeps"]

_KL = 3  # sub-diagonals of the (u_j, W_j) band matrix
_KU = 2  # super-diagonals
_MAX_N_ETA = 20000
_ANDERSON_DEPTH = 8  # profiles kept by the Anderson acceleration of the sweeps

__all__ = [
    "Backend",
    "InletKind",
    "RNSPBracketError",
    "RNSPConvergenceError",
    "RNSPResult",
    "ReversedFlow",
    "solve_rnsp",
    "solve_rnsp_pressure_drop",
]


class RNSPConvergenceError(FluidSolveError):
    """Newton's method did not converge at one marching station.

    Attributes
    ----------
    x_m : float
        Position of the failing station (m).
    station : int
        Index of the failing station.
    residual : float
        Max-norm of the scaled residual (momentum rows and flux) at the last iterate.
    last_update : float
        Max-norm of the last Newton update of the scaled velocity.
    iterations : int
        Newton iterations done at that station.
    """

    def __init__(
        self,
        x_m: float,
        station: int,
        residual: float,
        last_update: float,
        iterations: int,
        reason: str = "Newton iteration did not converge",
    ) -> None:
        self.x_m = float(x_m)
        self.station = int(station)
        self.residual = float(residual)
        self.last_update = float(last_update)
        self.iterations = int(iterations)
        super().__init__(
            f"RNSP march failed at station {station} (x = {x_m:.9g} m): {reason}; "
            f"scaled residual {residual:.3e}, last update max|du| {last_update:.3e}, "
            f"after {iterations} iterations"
        )


class RNSPBracketError(FluidSolveError):
    """The flow-rate root find did not reach the requested pressure drop."""


@dataclass(frozen=True)
class RNSPResult(ChannelFlowScales):
    """Steady RNS/P solution on a channel (SI units; scaled fields as properties).

    Attributes
    ----------
    x_m : (n,) array
        Marching stations (m), as given.
    y_lower_m, y_upper_m : (n,) arrays
        Wall positions F1, F2 (m) at the stations.
    pressure_Pa : (n,) array
        Pressure relative to the inlet, ``p(x) − p(x0)`` (Pa); ``pressure_Pa[0] == 0``.
    pressure_gradient_Pa_m : (n,) array
        ``dp/dx`` (Pa/m). For a flat inlet the gradient is singular at ``x0``; the value of the
        first computed station is repeated there.
    tau_lower_Pa, tau_upper_Pa : (n,) arrays
        Wall shear stress exerted by the fluid on the lower / upper wall (Pa), positive
        downstream (+x) for attached forward flow on *both* walls. For a flat inlet the value
        at ``x0`` is the discrete one of the uniform profile (the continuum value is infinite).
    separation_x_m : float or None
        First downstream zero crossing of ``min(τ_lower, τ_upper)`` (from > 0 to ≤ 0),
        interpolated linearly between stations (m); None if the shear never changes sign.
    reattachment_x_m : float or None
        First zero crossing back to ``min(τ_lower, τ_upper) > 0`` after separation (m),
        interpolated; None if the flow does not reattach inside the domain.
    flare_active : (n,) bool array
        True at stations where some interior velocity is negative (reversed flow, where
        FLARE modifies the equations).
    eta : (n_eta + 1,) array
        Normalised cross-channel coordinate of the grid nodes, ``η = (y − F1)/H``, walls
        included.
    velocity_m_s : (n, n_eta + 1) array
        Streamwise velocity u (m/s) at the nodes ``y = F1 + η H`` of every station.
    reynolds_number : float
        ``Re = q/ν = Q/(w ν)``, built on the inlet gap and the bulk velocity.
    flow_rate_m3_s, width_m, density_kg_m3, viscosity_Pa_s : float
        The physical parameters of the solve.
    inlet : str
        ``"poiseuille"`` or ``"flat"``.
    newton_iterations : (n,) int array
        Newton iterations at each station (0 at the inlet).
    backend : str
        ``"numba"`` or ``"numpy"``.
    xi : (n,) array
        Scaled stations ``ξ = (x − x0)/(h0 Re)``.
    sweeps : int
        Marches done: 1 for FLARE (or a swept solve without reversed flow), more when the
        reversed-flow convection was iterated (``reversed_flow="sweeps"``).
    """

    x_m: FloatArray
    y_lower_m: FloatArray
    y_upper_m: FloatArray
    pressure_Pa: FloatArray
    pressure_gradient_Pa_m: FloatArray
    tau_lower_Pa: FloatArray
    tau_upper_Pa: FloatArray
    separation_x_m: float | None
    reattachment_x_m: float | None
    flare_active: BoolArray
    eta: FloatArray
    velocity_m_s: FloatArray
    reynolds_number: float
    flow_rate_m3_s: float
    width_m: float
    density_kg_m3: float
    viscosity_Pa_s: float
    inlet: str
    newton_iterations: IntArray
    backend: str
    xi: FloatArray = field(repr=False)
    sweeps: int = 1

    # --- scales -------------------------------------------------------------------------
    @property
    def x_scale_m(self) -> float:
        """Streamwise length scale ``h0 Re`` (m)."""
        return self.reference_gap_m * self.reynolds_number

    # --- scaled fields ------------------------------------------------------------------
    @property
    def gap_scaled(self) -> FloatArray:
        """Scaled gap ``H̄ = H/h0``, shape (n,)."""
        return (self.y_upper_m - self.y_lower_m) / self.reference_gap_m

    @property
    def pressure_scaled(self) -> FloatArray:
        """Scaled pressure ``p̄ = (p − p(x0))/(ρU0²)``, shape (n,)."""
        return self.pressure_Pa / self.pressure_scale_Pa

    @property
    def pressure_gradient_scaled(self) -> FloatArray:
        """Scaled pressure gradient ``G = dp̄/dξ``, shape (n,)."""
        return self.pressure_gradient_Pa_m * self.x_scale_m / self.pressure_scale_Pa

    @property
    def tau_lower_scaled(self) -> FloatArray:
        """Scaled lower-wall shear ``τ̄ = τ/(μU0/h0)``, shape (n,)."""
        return self.tau_lower_Pa / self.shear_scale_Pa

    @property
    def tau_upper_scaled(self) -> FloatArray:
        """Scaled upper-wall shear ``τ̄ = τ/(μU0/h0)``, shape (n,)."""
        return self.tau_upper_Pa / self.shear_scale_Pa

    @property
    def velocity_scaled(self) -> FloatArray:
        """Scaled velocity ``ū = u/U0`` on the (ξ, η) grid, shape (n, n_eta + 1)."""
        return self.velocity_m_s / self.bulk_velocity_m_s

    @property
    def y_m(self) -> FloatArray:
        """Physical y (m) of every grid node, ``F1 + η H``, shape (n, n_eta + 1)."""
        gap = self.y_upper_m - self.y_lower_m
        return self.y_lower_m[:, None] + self.eta[None, :] * gap[:, None]

    @property
    def pressure_drop_Pa(self) -> float:
        """``p(x0) − p(x_end)`` (Pa)."""
        return float(-self.pressure_Pa[-1])

    # --- profiles -----------------------------------------------------------------------
    def profile_at(self, x_m: float) -> tuple[FloatArray, FloatArray]:
        """Velocity profile across the channel at one streamwise position.

        Between stations, ``y`` and ``u`` are interpolated linearly in x at fixed η (exact at
        the stations).

        Parameters
        ----------
        x_m : float
            Position (m), within ``[x_m[0], x_m[-1]]``.

        Returns
        -------
        y_m, u_m_s : (n_eta + 1,) arrays
            Node positions (m), from the lower to the upper wall, and the velocity (m/s).
        """
        x = float(x_m)
        if not (self.x_m[0] <= x <= self.x_m[-1]):
            raise ValueError(f"x_m must lie in [{self.x_m[0]!r}, {self.x_m[-1]!r}] m, got {x!r}")
        i = int(np.searchsorted(self.x_m, x, side="right")) - 1
        i = min(max(i, 0), self.x_m.size - 2)
        t = (x - self.x_m[i]) / (self.x_m[i + 1] - self.x_m[i])
        gap = self.y_upper_m[i : i + 2] - self.y_lower_m[i : i + 2]
        y0, y1 = self.y_lower_m[i : i + 2, None] + self.eta[None, :] * gap[:, None]
        yy = (1.0 - t) * y0 + t * y1
        uu = (1.0 - t) * self.velocity_m_s[i] + t * self.velocity_m_s[i + 1]
        return yy, uu


# ----------------------------------------------------------------------------------------
# η grid
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _EtaGrid:
    """Nodes and finite-difference weights of the cross-channel grid (private)."""

    eta: FloatArray  # (N+1,)
    h: FloatArray  # (N,)
    d1: FloatArray  # (N-1, 3) first-derivative weights at interior nodes
    d2: FloatArray  # (N-1, 3) second-derivative weights
    wq: FloatArray  # (N+1,) trapezoid weights
    wall0: FloatArray  # (3,) one-sided u_η(0) weights on u_0, u_1, u_2
    wall1: FloatArray  # (3,) one-sided u_η(1) weights on u_N, u_{N-1}, u_{N-2}


def _eta_grid(n_eta: int, clustering: float) -> _EtaGrid:
    z = np.linspace(0.0, 1.0, n_eta + 1)
    if clustering > 0.0:
        eta = 0.5 * (1.0 + np.tanh(clustering * (2.0 * z - 1.0)) / np.tanh(clustering))
        eta[0], eta[-1] = 0.0, 1.0
    else:
        eta = z
    return _eta_grid_from_nodes(eta)


def _eta_grid_from_nodes(eta: FloatArray) -> _EtaGrid:
    """The finite-difference weights of the cross-channel grid with nodes ``eta`` (N+1,)."""
    eta = np.asarray(eta, dtype=float)
    n_eta = eta.size - 1
    h = np.diff(eta)
    hm, hp = h[:-1], h[1:]
    d1 = np.column_stack([-hp / (hm * (hm + hp)), (hp - hm) / (hm * hp), hm / (hp * (hm + hp))])
    d2 = np.column_stack([2.0 / (hm * (hm + hp)), -2.0 / (hm * hp), 2.0 / (hp * (hm + hp))])
    wq = np.zeros(n_eta + 1)
    wq[:-1] += 0.5 * h
    wq[1:] += 0.5 * h
    a, b = h[0], h[1]
    wall0 = np.array([-(2 * a + b) / (a * (a + b)), (a + b) / (a * b), -a / (b * (a + b))])
    a, b = h[-1], h[-2]
    wall1 = np.array([(2 * a + b) / (a * (a + b)), -(a + b) / (a * b), a / (b * (a + b))])
    return _EtaGrid(eta, h, np.ascontiguousarray(d1), np.ascontiguousarray(d2), wq, wall0, wall1)


def _inlet_profile(grid: _EtaGrid, inlet: str) -> tuple[FloatArray, float]:
    """Inlet profile with unit discrete flux (scaled gap 1) and a pressure gradient for it."""
    eta = grid.eta
    if inlet == "poiseuille":
        shape = eta * (1.0 - eta)
    else:
        shape = np.ones_like(eta)
        shape[0] = shape[-1] = 0.0
    u0 = shape / float(grid.wq @ shape)
    # Discrete fully developed gradient G = u_ηη of the unit-flux parabola (the three-point
    # formula is exact for a quadratic). For a flat inlet it only seeds Newton at station 1;
    # the singular inlet value is replaced by that of station 1 after the march.
    par = eta * (1.0 - eta)
    g0 = float(grid.d2[0] @ par[:3]) / float(grid.wq @ par)
    return u0, g0


@dataclass(frozen=True)
class _Downstream:
    """The reversed-flow convection of one sweep, per station (private; see ``_sweep_terms``).

    ``mode[i]``: 0 FLARE (no reversed convection); 1 ``w (c_i (u_down − u) + b_down)``, the
    downstream difference with the weight ``w = u⁻`` of the previous sweep (lagged, so the
    term is linear in u and adds ``−w c_i ≥ 0`` to the diagonal); 2 ``−u⁻ ∂ξu`` with the
    upstream BDF2 difference (``|u| ∂ξu`` where u < 0).
    """

    mode: IntArray  # (n,)
    c: FloatArray  # (n,)
    u: FloatArray  # (n, N+1)
    b: FloatArray  # (n, N+1)
    w: FloatArray  # (n, N+1)


# ----------------------------------------------------------------------------------------
# NumPy march (same algorithm as _numba.march)
# ----------------------------------------------------------------------------------------
def _march_numpy(
    xi: FloatArray,
    gap: FloatArray,
    grid: _EtaGrid,
    u_inlet: FloatArray,
    g_inlet: float,
    flare_mode: int,
    flare_eps: float,
    tol: float,
    max_iter: int,
    max_du: float,
    down: _Downstream | None = None,
) -> tuple[FloatArray, FloatArray, IntArray, tuple[int, int, float, float, int]]:
    """March with NumPy/LAPACK; returns ``(u, G, iterations, status)`` like the kernel.

    The same Newton iteration as :func:`._numba.march`, with the bordered block-tridiagonal
    system solved by LAPACK's pivoted band LU (``dgbsv``, two right-hand sides) on the
    interleaved ``(u_j, W_j)`` ordering: an independent check of the kernel's elimination.
    """
    n = xi.size
    nn = grid.h.size
    m = nn - 1
    nb = 2 * m
    kv = _KL + _KU
    h, wq = grid.h, grid.wq
    d1m, d1c, d1p = grid.d1[:, 0], grid.d1[:, 1], grid.d1[:, 2]
    d2m, d2c, d2p = grid.d2[:, 0], grid.d2[:, 1], grid.d2[:, 2]
    wq_int = wq[1:-1]
    half_h = 0.5 * h
    u_out = np.zeros((n, nn + 1))
    g_out = np.zeros(n)
    it_out = np.zeros(n, dtype=np.int64)
    u_out[0] = u_inlet
    g_out[0] = g_inlet
    g = g_inlet
    rhs = np.zeros((nb, 2))
    rhs[0::2, 1] = 1.0
    ab_station = np.zeros((2 * _KL + _KU + 1, nb))
    # continuity rows 2k+1: W_j - W_{j-1} + h_j a0 (u_j + u_{j-1})/2 = 0 (a0 set per station)
    ab_station[kv, 1::2] = 1.0
    ab_station[kv + 2, 1 : nb - 2 : 2] = -1.0
    w = np.zeros(nn + 1)
    for i in range(1, n):
        dx1 = xi[i] - xi[i - 1]
        om = 0.0
        if i == 1:
            a0, a2 = 1.0 / dx1, 0.0
        else:
            om = dx1 / (xi[i - 1] - xi[i - 2])
            a0 = (1.0 + 2.0 * om) / (dx1 * (1.0 + om))
            a2 = om * om / (dx1 * (1.0 + om))
        hi = gap[i]
        inv_h2 = 1.0 / (hi * hi)
        # BDF2 in difference form (a0 + a1 + a2 = 0): ∂ξu = a0 (u − u¹) + b and
        # ∂ξ(Hu) = a0 H (u − u¹) + hb, so the round-off is relative to the derivatives
        u1, h1 = u_out[i - 1], gap[i - 1]
        if i == 1:
            b = np.zeros(nn + 1)
            hb = a0 * (hi - h1) * u1
        else:
            u2, h2 = u_out[i - 2], gap[i - 2]
            b = a2 * (u2 - u1)
            hb = a0 * (hi - h1) * u1 + a2 * (h2 * (u2 - u1) + (h2 - h1) * u1)
        ab_station[kv + 1, 0::2] = half_h[:m] * a0
        ab_station[kv + 3, 0 : nb - 2 : 2] = half_h[1:m] * a0
        # initial guess: (H u) and G extrapolated linearly in ξ (keeps the unit flux)
        if i == 1:
            u = u_out[0] * (gap[0] / hi)
        else:
            u = ((1.0 + om) * gap[i - 1] * u_out[i - 1] - om * gap[i - 2] * u_out[i - 2]) / hi
            g = (1.0 + om) * g_out[i - 1] - om * g_out[i - 2]
        u[0] = u[-1] = 0.0
        bi = b[1:-1]
        mode_i = 0 if down is None else int(down.mode[i])
        if mode_i == 1:
            assert down is not None
            c_i, u_dn, b_dn, w_dn = float(down.c[i]), down.u[i], down.b[i], down.w[i]
        converged = False
        it = 0
        resid = 0.0
        du_max = 0.0
        while it < max_iter:
            it += 1
            du1 = u - u1
            q = (a0 * hi) * du1 + hb
            np.cumsum(half_h * (q[1:] + q[:-1]), out=w[1:])
            wi = w[1:-1] * (-1.0 / hi)
            um, ui, up = u[:-2], u[1:-1], u[2:]
            ut = a0 * du1[1:-1] + bi
            if flare_mode == 0:
                fv, fp = ui, 1.0
            elif flare_mode == 1:
                pos = ui > 0.0
                fv, fp = np.where(pos, ui, 0.0), pos.astype(float)
            else:
                s = np.sqrt(ui * ui + flare_eps * flare_eps)
                fv, fp = 0.5 * (ui + s), 0.5 * (1.0 + ui / s)
            du = d1m * um + d1c * ui + d1p * up
            res = fv * ut + wi * du - (d2m * um + d2c * ui + d2p * up) * inv_h2 + g
            dn_diag: FloatArray | float = 0.0
            if mode_i != 0:
                # reversed-flow convection u⁻ ∂ξu (u⁻ = u − u⁺ ≤ 0, zero for u ≥ 0 if ε = 0):
                # mode 1 the downstream difference c (u_down − u) + b_down (u_down and b_down
                # from the previous sweep), mode 2 minus the upstream one (|u| ∂ξu)
                if mode_i == 1:
                    res = res + w_dn[1:-1] * (c_i * (u_dn[1:-1] - ui) + b_dn[1:-1])
                    dn_diag = -w_dn[1:-1] * c_i
                else:
                    fm = ui - fv
                    res = res - fm * ut
                    dn_diag = -(1.0 - fp) * ut - fm * a0
            flux = float(wq @ u)
            resid = max(abs(hi * flux - 1.0), float(np.max(np.abs(res))))
            if not math.isfinite(resid):
                return u_out, g_out, it_out, (2, i, resid, du_max, it)
            ab = ab_station.copy()
            ab[kv, 0::2] = fp * ut + fv * a0 + wi * d1c - d2c * inv_h2 + dn_diag
            ab[kv - 1, 1::2] = du
            ab[kv + 2, 0 : nb - 2 : 2] = (wi * d1m - d2m * inv_h2)[1:]
            ab[kv - 2, 2::2] = (wi * d1p - d2p * inv_h2)[:-1]
            rhs[0::2, 0] = -res
            _, _, sol, info = _dgbsv(_KL, _KU, ab, rhs)
            if info != 0:
                return u_out, g_out, it_out, (3, i, resid, du_max, it)
            x1, x2 = sol[0::2, 0], sol[0::2, 1]
            dg = (hi * flux - 1.0 + hi * float(wq_int @ x1)) / (hi * float(wq_int @ x2))
            dlt = x1 - dg * x2
            du_max = float(np.max(np.abs(dlt)))
            u_max = float(np.max(np.abs(ui)))
            if not (math.isfinite(du_max) and math.isfinite(dg)):
                return u_out, g_out, it_out, (2, i, resid, du_max, it)
            scale = max_du / du_max if du_max > max_du else 1.0
            u[1:-1] += scale * dlt
            g += scale * dg
            u_tol = tol * max(1.0, u_max)
            if scale == 1.0 and du_max <= u_tol and abs(dg) * float(np.max(np.abs(x2))) <= u_tol:
                converged = True
                break
        if not converged:
            return u_out, g_out, it_out, (1, i, resid, du_max, it)
        u_out[i] = u
        g_out[i] = g
        it_out[i] = it
    return u_out, g_out, it_out, (0, -1, 0.0, 0.0, 0)


def _march(
    backend: str,
    xi: FloatArray,
    gap: FloatArray,
    grid: _EtaGrid,
    u_inlet: FloatArray,
    g_inlet: float,
    flare_mode: int,
    flare_eps: float,
    tol: float,
    max_iter: int,
    max_du: float,
    down: _Downstream | None = None,
) -> tuple[FloatArray, FloatArray, IntArray, tuple[int, int, float, float, int]]:
    """One march (sweep) with the chosen backend; ``(u, G, iterations, status)``."""
    if backend == "numpy":
        return _march_numpy(xi, gap, grid, u_inlet, g_inlet, flare_mode, flare_eps, tol,
                            max_iter, max_du, down)
    from . import _numba

    n = xi.size
    u_bar = np.zeros((n, grid.eta.size))
    g_bar = np.zeros(n)
    its = np.zeros(n, dtype=np.int64)
    if down is None:
        mode, c = np.zeros(n, dtype=np.int64), np.zeros(n)
        ud = bd = wd = np.zeros((1, 1))
    else:
        mode, c, ud, bd, wd = down.mode, down.c, down.u, down.b, down.w
    status = _numba.march(xi, gap, grid.h, grid.d1, grid.d2, grid.wq, u_inlet, g_inlet,
                          flare_mode, flare_eps, tol, max_iter, max_du, mode, c, ud, bd, wd,
                          u_bar, g_bar, its)
    return u_bar, g_bar, its, status


def _sweep_terms(xi: FloatArray, u: FloatArray, active: BoolArray, flare_mode: int,
                 flare_eps: float) -> _Downstream:
    """The reversed-flow convection of the next sweep from the profiles ``u`` (n, N+1) of the
    previous one, at the ``active`` stations.

    ``∂ξu`` at station i is the mirrored variable-step BDF2 difference on stations i, i+1,
    i+2, ``∂ξu ≈ a0 (u_{i+1} − u_i) − a2 (u_{i+2} − u_{i+1})`` (first order at the
    second-last station), with ``u_{i+1}, u_{i+2}`` of the previous sweep. At the last station
    nothing lies downstream; there the reversed convection is taken from upstream
    (``|u| ∂ξu``, mode 2): the outlet condition of the reversed flow.
    """
    n = xi.size
    mode = np.where(active, 1, 0).astype(np.int64)
    c = np.zeros(n)
    ud = np.zeros_like(u)
    bd = np.zeros_like(u)
    if active[-1]:
        mode[-1] = 2
    idx = np.flatnonzero(active[:-1])
    dx1 = xi[idx + 1] - xi[idx]
    ud[idx] = u[idx + 1]
    two = idx[idx <= n - 3]
    om = (xi[two + 1] - xi[two]) / (xi[two + 2] - xi[two + 1])
    d1 = xi[two + 1] - xi[two]
    c[idx] = 1.0 / dx1
    c[two] = (1.0 + 2.0 * om) / (d1 * (1.0 + om))
    a2 = om * om / (d1 * (1.0 + om))
    bd[two] = -a2[:, None] * (u[two + 2] - u[two + 1])
    if flare_mode == 1:
        wgt = np.minimum(u, 0.0)
    else:
        wgt = 0.5 * (u - np.sqrt(u * u + flare_eps * flare_eps))
    wgt[~active] = 0.0
    return _Downstream(mode, c, ud, bd, wgt)


@dataclass(frozen=True)
class _SweepOutcome:
    """Profiles and diagnostics of the swept march (private)."""

    u: FloatArray
    g: FloatArray
    its: IntArray
    status: tuple[int, int, float, float, int]
    sweeps: int
    sweep_change: float


def _march_sweeps(
    backend: str,
    xi: FloatArray,
    gap: FloatArray,
    grid: _EtaGrid,
    u_inlet: FloatArray,
    g_inlet: float,
    flare_mode: int,
    flare_eps: float,
    tol: float,
    max_iter: int,
    max_du: float,
    sweep_tol: float,
    max_sweeps: int,
    start: FloatArray | None = None,
    depth: int = _ANDERSON_DEPTH,
) -> _SweepOutcome:
    r"""Repeated marches that restore the reversed-flow convection ``u⁻ ∂ξu`` dropped by FLARE.

    Sweep 1 is the FLARE march. If it meets no reversed flow, it is the result (attached flow
    is untouched). Otherwise, from the first station ``i0`` with reversed flow (or where the
    FLARE march failed), sweep 2 marches with ``|u| ∂ξu`` in reversed flow (well posed and
    robust), and the following sweeps take ``u⁻ ∂ξu`` with ``∂ξu`` the downstream difference
    on the previous sweep's profiles (:func:`_sweep_terms`) at every station where some sweep
    had reversed flow. The sweep map ``S``: profiles ``u[i0:]`` in, profiles out, is iterated to
    its fixed point with Anderson acceleration (depth ``depth``; the plain iteration
    ``u ← S(u)`` diverges near the outlet in the in-vitro channel); a sweep that fails is
    replaced by a half step towards it from the last good iterate. Converged when
    ``max|S(u) − u| ≤ sweep_tol·max(1, max|u|)``; the fixed point solves the RNS/P equations
    with ``u ∂ξu = u⁺ ∂ξ⁻u + u⁻ ∂ξ⁺u`` (upwind in both directions), i.e. the reversed flow
    convected upstream. ``start`` (n, N+1), if given, replaces the ``|u| ∂ξu`` sweep as the
    first iterate (a warm start from a neighbouring solution).
    """
    u, g, its, st = _march(backend, xi, gap, grid, u_inlet, g_inlet, flare_mode, flare_eps,
                           tol, max_iter, max_du)
    n = xi.size
    reversed_ = np.any(u[:, 1:-1] < 0.0, axis=1)
    if st[0] == 0 and not reversed_.any():
        return _SweepOutcome(u, g, its, st, 1, 0.0)
    if st[0] != 0 and st[1] < 2:
        return _SweepOutcome(u, g, its, st, 1, math.inf)
    i0 = int(np.argmax(reversed_)) if reversed_.any() else int(st[1])
    sweeps = 1
    if start is not None:
        u = u.copy()
        u[i0:] = start[i0:]
        st = (0, -1, 0.0, 0.0, 0)
    if st[0] != 0:
        # the FLARE march failed (inside the bubble): start from |u| ∂ξu in reversed flow
        mode = np.zeros(n, dtype=np.int64)
        mode[i0:] = 2
        zeros = np.zeros((n, grid.eta.size))
        u, g, its, st = _march(backend, xi, gap, grid, u_inlet, g_inlet, flare_mode,
                               flare_eps, tol, max_iter, max_du,
                               _Downstream(mode, np.zeros(n), zeros, zeros, zeros))
        sweeps = 2
        if st[0] != 0:
            return _SweepOutcome(u, g, its, st, 2, math.inf)
    active = np.zeros(n, dtype=bool)
    active[i0:] = np.any(u[i0:, 1:-1] < 0.0, axis=1)
    base = u.copy()

    def sweep(x: FloatArray) -> tuple[FloatArray, FloatArray, IntArray,
                                      tuple[int, int, float, float, int]]:
        prof = base.copy()
        prof[i0:] = x.reshape(n - i0, -1)
        return _march(backend, xi, gap, grid, u_inlet, g_inlet, flare_mode, flare_eps, tol,
                      max_iter, max_du, _sweep_terms(xi, prof, active, flare_mode, flare_eps))

    x = u[i0:].ravel()
    hist_x: list[FloatArray] = []
    hist_f: list[FloatArray] = []
    last_good: tuple[FloatArray, FloatArray] | None = None
    change = math.inf
    step = 1.0
    while sweeps < max_sweeps:
        sweeps += 1
        u_new, g_new, its_new, st = sweep(x)
        if st[0] != 0:
            if last_good is None or step < 1.0 / 64.0:
                return _SweepOutcome(u_new, g_new, its_new, st, sweeps, change)
            step *= 0.5  # back off: a damped plain step from the last good iterate
            hist_x.clear()
            hist_f.clear()
            x = last_good[0] + step * last_good[1]
            continue
        u, g, its = u_new, g_new, its_new
        grown = active[i0:] | np.any(u[i0:, 1:-1] < 0.0, axis=1)
        f = u[i0:].ravel() - x
        change = float(np.max(np.abs(f)))
        if change <= sweep_tol * max(1.0, float(np.max(np.abs(u)))) and not (
                grown != active[i0:]).any():
            return _SweepOutcome(u, g, its, st, sweeps, change)
        last_good = (x.copy(), f.copy())
        step = min(1.0, 2.0 * step)
        if (grown != active[i0:]).any():  # the bubble grew: a new map, a new history
            active[i0:] = grown
            hist_x.clear()
            hist_f.clear()
        hist_x.append(x.copy())
        hist_f.append(f)
        if len(hist_x) > depth + 1:
            hist_x.pop(0)
            hist_f.pop(0)
        x = x + f
        if len(hist_x) >= 2:
            d_f = np.diff(np.array(hist_f), axis=0).T
            d_x = np.diff(np.array(hist_x), axis=0).T
            gamma = np.linalg.lstsq(d_f, f, rcond=None)[0]
            x = x - (d_x + d_f) @ gamma
    return _SweepOutcome(u, g, its, (4, n - 1, change, change, sweeps), sweeps, change)


# ----------------------------------------------------------------------------------------
# Public solvers
# ----------------------------------------------------------------------------------------
def solve_rnsp(
    x_m: ArrayLike,
    y_lower_m: ArrayLike,
    y_upper_m: ArrayLike,
    flow_rate_m3_s: float,
    *,
    width_m: float,
    density_kg_m3: float = AIR_DENSITY_KG_M3,
    viscosity_Pa_s: float = AIR_VISCOSITY_PA_S,
    inlet: InletKind = "poiseuille",
    n_eta: int = 100,
    eta_clustering: float = 0.0,
    flare: bool = True,
    flare_epsilon: float = 1e-3,
    newton_tol: float = 1e-10,
    max_newton_iter: int = 50,
    backend: Backend = "numba",
    reversed_flow: ReversedFlow = "flare",
    sweep_tol: float = 1e-10,
    max_sweeps: int = 2000,
    sweep_start: ArrayLike | None = None,
) -> RNSPResult:
    r"""Solve the steady RNS/P equations in a 2D channel for a given flow rate.

    The march runs over the given stations (no re-meshing in x): resolve constrictions with
    ``Δx ≲ λ/100`` (λ the physical length of the constriction; scaled ``Δξ ≲ ℓ/100``), and
    for a flat inlet start with geometrically growing steps (first scaled step
    ``ξ1 ≈ 1e-8``, growth ≤ 1.02). Start a constriction ≥ 3–4 λ downstream of ``x0``: the
    inlet gap is the reference gap and the inlet profile is imposed there. See the module
    docstring for equations, scaling and conventions.

    Parameters
    ----------
    x_m : (n,) array_like
        Streamwise stations (m), strictly increasing, n ≥ 2; the first is the inlet.
    y_lower_m, y_upper_m : (n,) array_like or float
        Lower wall ``F1(x)`` and upper wall ``F2(x)`` (m); ``F2 − F1 > 0`` everywhere.
        The inlet gap ``h0 = F2(x0) − F1(x0)`` is the reference length.
    flow_rate_m3_s : float
        Volume flow rate Q through the span (m³/s), > 0.
    width_m : float
        Span width w (m), > 0; the flow per unit span is ``q = Q/w``.
    density_kg_m3, viscosity_Pa_s : float
        ρ (kg/m³) and μ (Pa·s), > 0; air by default.
    inlet : {"poiseuille", "flat"}
        Inlet profile: fully developed ``6η(1−η)`` (long upstream duct) or uniform
        (entrance problem, singular at x0). Both are normalised to a discrete flux of 1.
    n_eta : int
        Number of cross-channel intervals N, 4 ≤ N ≤ 20000 (100–200 is typical).
    eta_clustering : float
        tanh clustering of the η grid towards both walls, ``η = (1 + tanh(s(2ζ−1))/tanh s)/2``
        with ``s = eta_clustering ≥ 0``; 0 gives a uniform grid.
    flare : bool
        Apply FLARE in reversed flow (recommended; without it the march is ill-posed where
        u < 0).
    flare_epsilon : float
        Smoothing ε ≥ 0 of the FLARE switch ``u⁺ = (u + sqrt(u² + ε²))/2`` (scaled velocity);
        0 gives the sharp ``max(u, 0)``, whose kink can make Newton cycle (and raise) near
        reattachment on fine grids. Results move by O(ε²/|u|) where the flow is forward.
    newton_tol : float
        Newton tolerance on the scaled update, in (0, 1e-3].
    max_newton_iter : int
        Newton iterations allowed per station, ≥ 1.
    backend : {"numba", "numpy"}
        Compiled kernel (fast; O(N) elimination per Newton iteration) or the plain
        NumPy/SciPy path (LAPACK band LU); they implement one Newton iteration and agree to
        round-off.
    reversed_flow : {"flare", "sweeps"}
        ``"flare"``: one march, the reversed-flow convection dropped (FLARE). ``"sweeps"``:
        the march is repeated with the reversed-flow convection ``u⁻ ∂ξu`` taken upwind from
        the previous sweep's downstream stations until the profiles stop changing (see
        ``_march_sweeps``); a channel without reversed flow takes one sweep and gets the FLARE
        result exactly. Needs ``flare=True``.
    sweep_tol : float
        Convergence of the sweeps, in [1e-14, 1e-3]: ``max|u_k − u_{k−1}| ≤ sweep_tol·max(1,
        max|u|)`` (scaled velocity) between the profiles fed to a sweep and those it returns.
    max_sweeps : int
        Sweeps allowed, in [2, 100000].
    sweep_start : (n, n_eta + 1) array_like or None
        Scaled velocity profiles (``RNSPResult.velocity_scaled`` of a neighbouring solve on
        the same stations and grid) to start the sweeps from; only the converged result
        matters, not the start, up to ``sweep_tol``.

    Returns
    -------
    RNSPResult
        Pressure relative to the inlet, wall shear on both walls, velocity profiles,
        separation/reattachment and the scales used.

    Raises
    ------
    ValueError
        On invalid input (the message names the argument and the allowed range).
    RNSPConvergenceError
        If Newton's method fails at a station (the message gives x, residual and iterations).

    Notes
    -----
    Limits of the single FLARE march: small and moderate bubbles (e.g. gap 0.7 at ℓ = 1e-3,
    gap 0.5 at ℓ = 0.005; reversed velocities of a few % of U0) march robustly. In large
    bubbles with strong backflow (e.g. gap 0.3 at ℓ ≤ 0.003, gap 0.5 at ℓ = 0.001, u_min ≈
    −0.1…−0.2 U0) the FLARE-modified equations approach a singularity (where ``u_η = 0``
    inside the reversed layer the ξ-derivative drops out): Newton needs many iterations or
    fails, and refining Δξ makes it worse. Raising ``max_newton_iter`` sometimes gets through;
    otherwise use ``reversed_flow="sweeps"``, which marches through the in-vitro bubble.
    The sweeps' own limit: with small steps (Δξ ≲ ℓ/50 in the bubble of a = 0.6, λ = 2.5 h0 at
    Re = 1000) the first swept march fails (the reversed layer locked to the previous
    sweep's downstream profile by ``|u⁻|/Δξ`` conflicts with continuity); at ℓ/10 and ℓ/25 it
    converges in 16–43 sweeps, second order in Δξ (reattachment 17.41, 17.02, 16.95 h0 at
    ℓ/5, ℓ/10, ℓ/20, N = 40). There the restored convection is small (0.3 % of the viscous
    term where the backflow is strongest) and FLARE gives nearly the same bubble at the same
    steps (N = 100: FLARE 17.09 h0, sweeps 17.07 h0 at ℓ/25), but FLARE jumps to a shorter
    one from ℓ/50 on (12.8, 13.3 h0 at ℓ/50, ℓ/100; Navier–Stokes 8.9 h0): two discrete
    branches, of which the sweeps follow the first.
    """
    x, yl, yu = _geometry(x_m, y_lower_m, y_upper_m)
    q_v = _positive_float("flow_rate_m3_s", flow_rate_m3_s)
    w = _positive_float("width_m", width_m)
    rho = _positive_float("density_kg_m3", density_kg_m3)
    mu = _positive_float("viscosity_Pa_s", viscosity_Pa_s)
    if inlet not in ("poiseuille", "flat"):
        raise ValueError(f"inlet must be 'poiseuille' or 'flat', got {inlet!r}")
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
    if (
        isinstance(n_eta, bool)
        or not isinstance(n_eta, int | np.integer)
        or not (4 <= n_eta <= _MAX_N_ETA)
    ):
        raise ValueError(f"n_eta must be an integer in [4, {_MAX_N_ETA}], got {n_eta!r}")
    if not (math.isfinite(eta_clustering) and eta_clustering >= 0.0):
        raise ValueError(f"eta_clustering must be finite and >= 0, got {eta_clustering!r}")
    if not (math.isfinite(flare_epsilon) and flare_epsilon >= 0.0):
        raise ValueError(f"flare_epsilon must be finite and >= 0, got {flare_epsilon!r}")
    if not (0.0 < newton_tol <= 1e-3):
        raise ValueError(f"newton_tol must lie in (0, 1e-3], got {newton_tol!r}")
    if reversed_flow not in ("flare", "sweeps"):
        raise ValueError(f"reversed_flow must be 'flare' or 'sweeps', got {reversed_flow!r}")
    if reversed_flow == "sweeps" and not flare:
        raise ValueError("reversed_flow='sweeps' needs flare=True (the first sweep is FLARE)")
    if not (1e-14 <= sweep_tol <= 1e-3):
        raise ValueError(f"sweep_tol must lie in [1e-14, 1e-3], got {sweep_tol!r}")
    n_sweeps_max = _int_in("max_sweeps", max_sweeps, 2, 100000)
    start = None
    if sweep_start is not None:
        start = np.array(sweep_start, dtype=float)
        if start.shape != (x.size, int(n_eta) + 1) or not np.all(np.isfinite(start)):
            raise ValueError(f"sweep_start must be a finite array of shape "
                             f"{(x.size, int(n_eta) + 1)}, got shape {start.shape}")
    if (
        isinstance(max_newton_iter, bool)
        or not isinstance(max_newton_iter, int | np.integer)
        or (max_newton_iter < 1)
    ):
        raise ValueError(f"max_newton_iter must be an integer >= 1, got {max_newton_iter!r}")

    nu = mu / rho
    q = q_v / w
    re = q / nu
    h0 = float(yu[0] - yl[0])
    u0 = q / h0
    x_scale = h0 * re
    xi = (x - x[0]) / x_scale
    gap = (yu - yl) / h0
    if np.any(np.diff(xi) <= 0.0):
        raise ValueError("x_m steps are too small to be resolved after scaling by h0*Re")

    grid = _eta_grid(int(n_eta), float(eta_clustering))
    u_in, g_in = _inlet_profile(grid, inlet)
    flare_mode = 0 if not flare else (1 if flare_epsilon == 0.0 else 2)
    max_du = 0.2

    if reversed_flow == "sweeps":
        out = _march_sweeps(backend, xi, gap, grid, u_in, g_in, flare_mode, float(flare_epsilon),
                            float(newton_tol), int(max_newton_iter), max_du, float(sweep_tol),
                            n_sweeps_max, start)
        u_bar, g_bar, its, status = out.u, out.g, out.its, out.status
        n_sweeps = out.sweeps
    else:
        u_bar, g_bar, its, status = _march(backend, xi, gap, grid, u_in, g_in, flare_mode,
                                           float(flare_epsilon), float(newton_tol),
                                           int(max_newton_iter), max_du)
        n_sweeps = 1
    code, station, resid, last_du, n_it = (
        int(status[0]),
        int(status[1]),
        float(status[2]),
        float(status[3]),
        int(status[4]),
    )
    if code != 0:
        reason = {
            1: "Newton iteration did not converge",
            2: "non-finite values in the Newton iteration",
            3: "singular Newton matrix",
            4: f"the sweeps did not converge in {n_sweeps} (last change {last_du:.3e})",
        }.get(code, "unknown failure")
        if reversed_flow == "sweeps" and code != 4:
            reason += f" (in sweep {n_sweeps})"
        raise RNSPConvergenceError(float(x[station]), station, resid, last_du, n_it, reason)

    if inlet == "flat":
        g_bar[0] = g_bar[1]
    p_bar = np.concatenate(([0.0], np.cumsum(0.5 * np.diff(xi) * (g_bar[1:] + g_bar[:-1]))))
    tau_l = (u_bar[:, :3] @ grid.wall0) / gap
    tau_u = -(u_bar[:, ::-1][:, :3] @ grid.wall1) / gap
    x_sep, x_re = _zero_crossings(x, np.minimum(tau_l, tau_u))
    flare_active = np.any(u_bar[:, 1:-1] < 0.0, axis=1)

    p_scale = rho * u0 * u0
    tau_scale = mu * u0 / h0
    return RNSPResult(
        x_m=_readonly(x),
        y_lower_m=_readonly(yl),
        y_upper_m=_readonly(yu),
        pressure_Pa=_readonly(p_scale * p_bar),
        pressure_gradient_Pa_m=_readonly(p_scale / x_scale * g_bar),
        tau_lower_Pa=_readonly(tau_scale * tau_l),
        tau_upper_Pa=_readonly(tau_scale * tau_u),
        separation_x_m=x_sep,
        reattachment_x_m=x_re,
        flare_active=_readonly(flare_active),
        eta=_readonly(grid.eta.copy()),
        velocity_m_s=_readonly(u0 * u_bar),
        reynolds_number=float(re),
        flow_rate_m3_s=q_v,
        width_m=w,
        density_kg_m3=rho,
        viscosity_Pa_s=mu,
        inlet=str(inlet),
        newton_iterations=_readonly(its),
        backend=str(backend),
        xi=_readonly(xi),
        sweeps=int(n_sweeps),
    )


def solve_rnsp_pressure_drop(
    x_m: ArrayLike,
    y_lower_m: ArrayLike,
    y_upper_m: ArrayLike,
    pressure_drop_Pa: float,
    *,
    width_m: float,
    density_kg_m3: float = AIR_DENSITY_KG_M3,
    viscosity_Pa_s: float = AIR_VISCOSITY_PA_S,
    inlet: InletKind = "poiseuille",
    n_eta: int = 100,
    eta_clustering: float = 0.0,
    flare: bool = True,
    flare_epsilon: float = 1e-3,
    newton_tol: float = 1e-10,
    max_newton_iter: int = 50,
    backend: Backend = "numba",
    reversed_flow: ReversedFlow = "flare",
    sweep_tol: float = 1e-10,
    max_sweeps: int = 2000,
    rtol: float = 1e-10,
    max_evaluations: int = 60,
) -> RNSPResult:
    r"""Solve the RNS/P channel flow for the flow rate that gives a prescribed pressure drop.

    Finds Q such that ``Δp(Q) = p(x0) − p(x_end) = pressure_drop_Pa`` from the
    Bernoulli-plus-Poiseuille estimate by a safeguarded secant iteration on ``ln Δp`` against
    ``ln Q`` (:mod:`airwayfsi.fluid._flow_rate`, shared with the coupled RNS/P model and the
    Navier–Stokes reference). Each evaluation is a full :func:`solve_rnsp`.

    Parameters
    ----------
    x_m, y_lower_m, y_upper_m, width_m, density_kg_m3, viscosity_Pa_s, inlet, n_eta,
    eta_clustering, flare, flare_epsilon, newton_tol, max_newton_iter, backend,
    reversed_flow, sweep_tol, max_sweeps
        As in :func:`solve_rnsp`.
    pressure_drop_Pa : float
        Imposed ``p(x0) − p(x_end)`` (Pa), > 0.
    rtol : float
        Relative tolerance on the pressure drop, in [1e-14, 1e-2]:
        ``|Δp(Q) − Δp| ≤ rtol·Δp`` on return.
    max_evaluations : int
        Marches allowed, in [2, 10000].

    Returns
    -------
    RNSPResult
        The solution at the flow rate found (``result.flow_rate_m3_s``).

    Raises
    ------
    ValueError
        On invalid input.
    RNSPBracketError
        If the root find does not reach the tolerance in ``max_evaluations`` marches, or
        ``Δp(Q)`` jumps across the imposed value.
    RNSPConvergenceError
        If a march fails at one of the flow rates tried.
    """
    dp = _positive_float("pressure_drop_Pa", pressure_drop_Pa)
    if not (1e-14 <= rtol <= 1e-2):
        raise ValueError(f"rtol must lie in [1e-14, 1e-2], got {rtol!r}")
    n_eval = _int_in("max_evaluations", max_evaluations, 2, 10000)
    x, yl, yu = _geometry(x_m, y_lower_m, y_upper_m)
    w = _positive_float("width_m", width_m)
    rho = _positive_float("density_kg_m3", density_kg_m3)
    mu = _positive_float("viscosity_Pa_s", viscosity_Pa_s)
    marches: dict[float, RNSPResult] = {}

    def pressure_drop_of(q: float) -> float:
        marches[q] = solve_rnsp(
            x, yl, yu, q, width_m=w, density_kg_m3=rho, viscosity_Pa_s=mu, inlet=inlet,
            n_eta=n_eta, eta_clustering=eta_clustering, flare=flare,
            flare_epsilon=flare_epsilon, newton_tol=newton_tol,
            max_newton_iter=max_newton_iter, backend=backend, reversed_flow=reversed_flow,
            sweep_tol=sweep_tol, max_sweeps=max_sweeps)
        return marches[q].pressure_drop_Pa

    q_est = bernoulli_poiseuille_flow_rate(x, yu - yl, w, rho, mu, dp)
    slope = bernoulli_poiseuille_exponent(x, yu - yl, w, rho, mu, q_est)
    q, _ = flow_rate_for_pressure_drop(pressure_drop_of, dp, q_est, math.log1p(rtol), n_eval,
                                       RNSPBracketError, "RNS/P", slope)
    return marches[q]
