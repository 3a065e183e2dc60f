r"""RNS/P as a fluid model of the coupling: a Bernoulli inlet region, an RNS/P march, a jet.

:func:`~airwayfsi.fluid.rnsp.solve_rnsp` marches the Reduced Navier–Stokes / Prandtl equations
through a slender channel at a given flow rate. A real channel is not slender everywhere: the
in-vitro channel converges from H0 = 26.1 mm to hc = 1.1 mm over the blunt front face of the
cylinder, and diverges again behind it into a region of massive separation. :class:`RNSP`
splits a :class:`~airwayfsi.fluid.base.Channel` into three regions and imposes
``Δp = p0 − ps``:

1. **Inlet region** (inviscid). Upstream of the *RNS/P domain start* ``x_start``, the first point
   upstream of the throat where the gap is ``h = k·h_c`` (``k = start_ratio``, ``h_c`` the
   smallest gap of the channel), the pressure is Bernoulli's from the reservoir,
   ``p(x) = p0 + ½ρ(Q/w)²(1/H0² − 1/h(x)²)`` with ``H0`` the channel's inlet height. If the gap
   never reaches ``k·h_c`` upstream of the throat, the domain starts at the first station.
2. **RNS/P domain** (viscous). From ``x_start`` the RNS/P equations are marched with the
   pressure continuous at ``x_start``; the inlet profile is uniform by default (``inlet="flat"``:
   the flow accelerated by the converging front has an inviscid core and thin fresh boundary
   layers; a Poiseuille profile at ``x_start`` carries 1.54× the kinetic-energy flux of the bulk
   velocity and makes the result depend on ``k`` by a few percent). Only the gap matters
   (Prandtl transposition), so the march runs on ``h(x)`` alone.
3. **Downstream of separation** (``downstream``):

   * ``"jet"`` (default, as the paper's Bernoulli model): the flow separates where the RNS/P
     wall shear first vanishes, ``x_s``; a free jet leaves there and the pressure is
     ``p = ps`` from ``x_s`` on, so ``Δp = p0 − p(x_s)``. The march is stopped shortly after
     ``x_s`` (the march is parabolic: what lies downstream cannot change anything upstream);
     the dead-water region carries no shear. If the flow does not separate inside the channel,
     the jet leaves at the last station, ``Δp = p0 − p(x_end)``.
   * ``"recovery"``: the RNS/P march continues to the last station and
     ``Δp = p0 − p(x_end)``: the pressure recovers behind the throat as RNS/P predicts. This
     needs the march to get through the separated region. A single FLARE march
     (``reversed_flow="flare"``) cannot in large bubbles with strong backflow: in the rigid
     in-vitro channel it fails 4.7–8.8 mm behind the throat for Δp = 600–10 Pa (h = 1.8–4.3 hc,
     reversed flow 21–26 % of the start's bulk velocity). With ``reversed_flow="sweeps"`` the
     march is repeated with the reversed-flow convection restored
     (:func:`~airwayfsi.fluid.rnsp.solve_rnsp`) and reaches the outlet; on the default
     tanh-clustered cross-channel grid at Δp = 10 and 50 Pa but not 200 Pa (the sweeps fail
     at the last stations, where the jet is thin in a wide gap), on a uniform grid
     (``eta_clustering=0``) up to 600 Pa (measured: 1200 Pa fails at the outlet). Successive
     marches of the flow-rate root find start their sweeps from the previous march's
     profiles. A failure
     raises :class:`~airwayfsi.fluid.rnsp.RNSPConvergenceError`.

Grids
-----
The channel's stations (for the in-vitro case the wetted P2 nodes, non-uniform and dense near
the throat) are not used for the march. The gap is interpolated by a monotone cubic
(:class:`scipy.interpolate.PchipInterpolator`, which keeps ``h > 0`` and adds no extrema) onto
``n_x + 1`` marching stations from ``x_start`` to the last channel station, spaced in
proportion to the local gap (``Δx ∝ h(x)``: ≈ h_c/40 at the throat of the in-vitro case with the
defaults). The number of stations is fixed and the stations move continuously with the gap, so
the computed pressure is a continuous function of the wall shape — which the coupling's
fixed-point iteration needs (a station count that jumps would make it stall). Pressure, wall
shear and the FLARE flag are interpolated linearly back onto the channel stations.

Pressure drop
-------------
The flow rate is found by a safeguarded secant iteration on ``ln Δp(Q)`` against ``ln Q``
(started from the Bernoulli-plus-Poiseuille estimate and its exponent, with bisection once a
bracket is known) until ``|Δp(Q) − Δp| ≤ pressure_drop_rtol·Δp``; every evaluation is one
march.

Outputs
-------
``FluidSolution.pressure_Pa`` is the gauge pressure at every channel station;
``wall_shear_lower_Pa`` / ``wall_shear_upper_Pa`` the RNS/P wall shear inside the RNS/P domain
(up to ``x_s`` in jet mode) and 0 elsewhere (inviscid inlet region, dead water); with the
default uniform inlet profile the shear is singular at ``x_start`` (fresh boundary layers), so
``extras["wall_shear_max_Pa"]`` is the peak over the constriction, where ``h ≤ 2·h_c`` downstream
of the midpoint between the domain start and the throat (the start's singular shear excluded),
and ``extras["wall_shear_max_x_m"]`` where it is.
``separation_x_m`` is ``x_s``; ``reattachment_x_m`` is reported in recovery mode only.
``extras``: ``reynolds_number`` (``Q/(wν)``), ``rnsp_start_x_m``, ``rnsp_start_height_m``,
``wall_shear_max_Pa``, ``wall_shear_max_x_m``, ``separation_height_m`` (when it separates),
``march_stations`` (of the last march), ``root_evaluations``, ``marches`` and
``pressure_drop_error_Pa``.

Round-off near separation
-------------------------
With a symmetric inlet profile the RNS/P solution on a gap is symmetric across the channel and
both walls carry the same shear. At the station where the shear vanishes, the Newton matrix of
the march is nearly singular for the antisymmetric mode; round-off then shows up in
``τ_lower − τ_upper`` (≈ 1e-10 relative) and can stall Newton's update at ≈ 1e-9. The model
therefore uses the mean of the two walls' shear (smooth to ≈ 1e-13; the separation point and
hence ``Δp(Q)`` would otherwise be noisy at 2e-11, above the coupling's 1e-12 on the flow rate),
reports it for both walls, and repeats a march that fails with a 100× looser Newton tolerance
(the symmetric part converges quadratically, so the result moves by ≈ 1e-13).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from ..._types import FloatArray
from ...constants import AIR_DENSITY_KG_M3, AIR_VISCOSITY_PA_S
from .._checks import int_in, zero_crossings
from .._flow_rate import (
    bernoulli_poiseuille_exponent,
    bernoulli_poiseuille_flow_rate,
    flow_rate_for_pressure_drop,
)
from ..base import (
    Channel,
    FluidSolution,
    JacobianKind,
    check_constriction,
    finite_difference_jacobian,
)
from .march import (
    Backend,
    InletKind,
    ReversedFlow,
    RNSPBracketError,
    RNSPConvergenceError,
    RNSPResult,
    solve_rnsp,
)
from .tangent import march_tangent

Downstream = Literal["jet", "recovery"]

__all__ = ["RNSP", "Downstream", "MarchGrid", "separation_points", "wall_shear"]

#: Oversampling of the gap when the marching stations are placed (per marching interval).
_OVERSAMPLE = 8
#: Gap ratio h/h_c bounding the constriction over which the peak wall shear is reported.
_PEAK_REGION_RATIO = 2.0


@dataclass(frozen=True)
class MarchGrid:
    """Where and on what the RNS/P march runs for one channel.

    Attributes
    ----------
    x_m, h_m : (n_x + 1,) arrays
        Marching stations (m), from ``x_start`` to the channel's last station, and the
        interpolated gap there (m); ``h_m[0] = k·h_c`` unless the domain starts at the inlet.
    start_x_m : float
        RNS/P domain start ``x_start`` (m).
    start_height_m : float
        Gap at ``x_start`` (m), the RNS/P reference gap.
    throat_index : int
        Channel station of the smallest gap.
    """

    x_m: FloatArray
    h_m: FloatArray
    start_x_m: float
    start_height_m: float
    throat_index: int


@dataclass(frozen=True)
class RNSP:
    """RNS/P flow with a Bernoulli inlet region and jet separation; see the module docstring.

    Attributes
    ----------
    density_kg_m3, viscosity_Pa_s : float
        Air density ρ (kg/m³) and dynamic viscosity μ (Pa·s), > 0.
    n_eta : int
        Cross-channel intervals of the RNS/P grid, in [4, 20000].
    eta_clustering : float
        tanh clustering of the cross-channel grid towards the walls, ≥ 0 (0: uniform).
    inlet : {"flat", "poiseuille"}
        Velocity profile at the RNS/P domain start.
    start_ratio : float
        ``k > 1``: the RNS/P domain starts where ``h = k·h_c`` upstream of the throat.
    downstream : {"jet", "recovery"}
        What happens downstream of separation (free jet at ``ps``, or the RNS/P march to the
        outlet).
    n_x : int
        Marching intervals from ``x_start`` to the last channel station, in [20, 100000].
    backend : {"numba", "numpy"}
        Kernel of the march.
    pressure_drop_rtol : float
        Relative tolerance on Δp of the flow-rate root find, in [1e-14, 1e-3].
    newton_tol : float
        Newton tolerance of each marching station on the scaled update, in (0, 1e-3].
    max_newton_iter : int
        Newton iterations per station, ≥ 1.
    flare_epsilon : float
        Smoothing of the FLARE switch (scaled velocity), ≥ 0.
    max_root_iterations : int
        Evaluations of ``Δp(Q)`` (one march each) allowed in the flow-rate root find, ≥ 4.
    reversed_flow : {"flare", "sweeps"}
        Reversed-flow convection of the march (:func:`~airwayfsi.fluid.rnsp.solve_rnsp`):
        dropped (FLARE, one march) or restored by repeated sweeps (needed for recovery mode
        through the in-vitro bubble; the Jacobian is then taken by central differences).
    sweep_tol : float
        Convergence of the sweeps on the scaled velocity, in [1e-14, 1e-3]. ``Δp(Q)`` is
        then smooth to about this level, so keep ``pressure_drop_rtol`` ≥ 10·sweep_tol.
    max_sweeps : int
        Sweeps allowed per march, in [2, 100000].
    """

    density_kg_m3: float = AIR_DENSITY_KG_M3
    viscosity_Pa_s: float = AIR_VISCOSITY_PA_S
    n_eta: int = 100
    eta_clustering: float = 1.5
    inlet: InletKind = "flat"
    start_ratio: float = 5.0
    downstream: Downstream = "jet"
    n_x: int = 400
    backend: Backend = "numba"
    pressure_drop_rtol: float = 1e-12
    newton_tol: float = 1e-8
    max_newton_iter: int = 50
    flare_epsilon: float = 1e-3
    max_root_iterations: int = 60
    reversed_flow: ReversedFlow = "flare"
    sweep_tol: float = 1e-11
    max_sweeps: int = 5000
    name: str = "rnsp"

    def __post_init__(self) -> None:
        for attr in ("density_kg_m3", "viscosity_Pa_s"):
            v = getattr(self, attr)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{attr} must be a finite number > 0, got {v!r}")
        int_in("n_eta", self.n_eta, 4, 20000)
        int_in("n_x", self.n_x, 20, 100000)
        int_in("max_newton_iter", self.max_newton_iter, 1, 10000)
        int_in("max_root_iterations", self.max_root_iterations, 4, 10000)
        if not (math.isfinite(self.eta_clustering) and 0.0 <= self.eta_clustering <= 10.0):
            raise ValueError(f"eta_clustering must lie in [0, 10], got {self.eta_clustering!r}")
        if self.inlet not in ("flat", "poiseuille"):
            raise ValueError(f"inlet must be 'flat' or 'poiseuille', got {self.inlet!r}")
        if not (math.isfinite(self.start_ratio) and 1.0 < self.start_ratio <= 1000.0):
            raise ValueError(f"start_ratio must lie in (1, 1000], got {self.start_ratio!r}")
        if self.downstream not in ("jet", "recovery"):
            raise ValueError(f"downstream must be 'jet' or 'recovery', got {self.downstream!r}")
        if self.backend not in ("numba", "numpy"):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {self.backend!r}")
        if not (1e-14 <= self.pressure_drop_rtol <= 1e-3):
            raise ValueError(
                f"pressure_drop_rtol must lie in [1e-14, 1e-3], got {self.pressure_drop_rtol!r}")
        if not (0.0 < self.newton_tol <= 1e-3):
            raise ValueError(f"newton_tol must lie in (0, 1e-3], got {self.newton_tol!r}")
        if not (math.isfinite(self.flare_epsilon) and self.flare_epsilon >= 0.0):
            raise ValueError(f"flare_epsilon must be finite and >= 0, got {self.flare_epsilon!r}")
        if self.reversed_flow not in ("flare", "sweeps"):
            raise ValueError(
                f"reversed_flow must be 'flare' or 'sweeps', got {self.reversed_flow!r}")
        if not (1e-14 <= self.sweep_tol <= 1e-3):
            raise ValueError(f"sweep_tol must lie in [1e-14, 1e-3], got {self.sweep_tol!r}")
        int_in("max_sweeps", self.max_sweeps, 2, 100000)

    # ------------------------------------------------------------------------------------
    # Grid
    # ------------------------------------------------------------------------------------
    def march_grid(self, channel: Channel) -> MarchGrid:
        """The RNS/P domain start and the marching stations for ``channel``."""
        x, h = channel.x_m, channel.h_m
        gap = PchipInterpolator(x, h)
        i_min = int(np.argmin(h))
        h_start = self.start_ratio * float(h[i_min])
        x_start = float(x[0])
        upstream = np.nonzero(h[: i_min + 1] >= h_start)[0]
        if upstream.size:
            j = int(upstream[-1])  # h[j] >= k·hc > h[j+1]: PCHIP is monotone on [x_j, x_j+1]
            roots = [r for r in np.atleast_1d(gap.solve(h_start, extrapolate=False))
                     if x[j] <= r <= x[j + 1]]
            x_start = float(roots[-1]) if roots else float(x[j])
        else:
            h_start = float(h[0])
        x_end = float(x[-1])
        xx = np.linspace(x_start, x_end, _OVERSAMPLE * self.n_x + 1)
        density = 1.0 / gap(xx)
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(xx))))
        xm = np.interp(np.linspace(0.0, cum[-1], self.n_x + 1), cum, xx)
        xm[0], xm[-1] = x_start, x_end
        hm = gap(xm)
        if upstream.size:
            hm[0] = h_start
        return MarchGrid(xm, hm, x_start, float(hm[0]), i_min)

    # ------------------------------------------------------------------------------------
    # Public solves
    # ------------------------------------------------------------------------------------
    @property
    def jacobian_kind(self) -> JacobianKind:
        """``"exact"``: :meth:`pressure_jacobian` is the tangent-linear march (see there);
        ``"finite-difference"`` with ``reversed_flow="sweeps"`` (the tangent march is that of
        the single FLARE march)."""
        return "finite-difference" if self.reversed_flow == "sweeps" else "exact"

    def pressure_jacobian(
        self, channel: Channel, pressure_drop_Pa: float, outlet_pressure_Pa: float = 0.0
    ) -> FloatArray | sp.csr_matrix:
        r"""``∂p_i/∂h_j`` (Pa/m), shape (n, n), at fixed ``Δp``: the derivative of
        :meth:`solve`'s wall pressure, without finite differences.

        The wall pressure is ``p(h, Q(h))`` with ``Q`` the root of ``Δp(Q, h) = Δp``, so

        .. math::  \frac{dp}{dh} = \frac{∂p}{∂h}\Big|_Q
                   - \frac{∂p}{∂\ln Q}\,\frac{∂Δp/∂h}{∂Δp/∂\ln Q}.

        Each partial derivative is the chain of what :meth:`solve` does: the marching grid
        (the PCHIP gap, the domain start where ``h = k·h_c`` and the stations placed in
        proportion to the gap, :meth:`march_grid`) differentiated analytically, the
        tangent-linear march (:func:`~airwayfsi.fluid.rnsp.tangent.march_tangent`: one linear
        solve per station and direction with the converged station matrix; ``ln Q`` enters
        through the scaling ``ξ = (x − x_start)/(h_start Re)`` and ``ρU0²``), the separation
        point (the zero of the interpolated wall shear), the Bernoulli inlet region and the
        interpolation back to the channel stations. The tangent march costs about one march
        per ten directions; the whole matrix about 3.6 solves on the in-vitro channel (129
        stations), where central differences take two solves per station. Where the solution
        is not differentiable (the throat station or the separation interval changing, a
        station crossing the domain start or the separation point) it is the one-sided
        derivative of the current configuration.
        """
        dp = float(pressure_drop_Pa)
        if not (math.isfinite(dp) and dp >= 0):
            raise ValueError(f"pressure_drop_Pa must be >= 0, got {pressure_drop_Pa!r}")
        n = channel.x_m.size
        if dp == 0.0:
            return np.zeros((n, n))  # p = ps whatever the gap
        if self.reversed_flow == "sweeps":
            return finite_difference_jacobian(self, channel, dp, outlet_pressure_Pa)
        grid = self.march_grid(channel)
        check_constriction(channel, "RNS/P")
        ev = _Evaluator(self, channel, grid)
        q, march, _ = self._root(ev, dp)
        return self._jacobian(channel, grid, ev, march, q)

    def _grid_tangent(self, channel: Channel, grid: MarchGrid) -> tuple[FloatArray, FloatArray]:
        """``(∂x_m/∂h, ∂h_m/∂h)`` (m/m), shapes (n_x + 1, n): how the marching stations and
        the gap on them move with the channel's gap (:meth:`march_grid` differentiated)."""
        x, h = channel.x_m, channel.h_m
        n = x.size
        gap = PchipInterpolator(x, h)
        slope = gap.derivative()
        gap_h = CubicHermiteSpline(x, np.eye(n), _pchip_slope_jacobian(x, h))
        i_min = grid.throat_index
        upstream = np.nonzero(h[: i_min + 1] >= self.start_ratio * float(h[i_min]))[0]
        dh_start = np.zeros(n)
        dx_start = np.zeros(n)
        x_start = grid.start_x_m
        if upstream.size:
            dh_start[i_min] = self.start_ratio
            if not np.any(x == x_start):  # a root of gap(x) = k·h_c: it moves with h
                dx_start = (dh_start - gap_h(x_start)) / float(slope(x_start))
        else:
            dh_start[0] = 1.0
        n_over = _OVERSAMPLE * self.n_x + 1
        xx = np.linspace(x_start, float(x[-1]), n_over)
        # xx moves with x_start: δxx = (1 − t) δx_start, t = m/(n_over − 1). The density
        # 1/g(xx) then moves by −(∂g/∂h δh + g' δxx)/g²: a dense part and a rank-one part in
        # δx_start, kept apart so that only one (n_over, n) array is formed.
        lever = 1.0 - np.arange(n_over) / (n_over - 1)
        g = gap(xx)
        dens = 1.0 / g
        step = np.diff(xx)
        dstep = np.diff(lever)  # δ(xx_{m+1} − xx_m) = dstep_m δx_start
        r1 = -slope(xx) * lever * dens * dens  # rank-one part of δdens: r1 ⊗ δx_start
        a = gap_h(xx)
        a *= -(dens * dens)[:, None]  # dense part of δdens
        half_step = 0.5 * step[:, None]
        inc = a[1:]
        inc += a[:-1]
        inc *= half_step
        cum_dense = np.cumsum(inc, axis=0, out=inc)
        cum_r1 = np.concatenate(([0.0], np.cumsum(0.5 * ((r1[1:] + r1[:-1]) * step
                                                         + (dens[1:] + dens[:-1]) * dstep))))
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * step)))

        def dcum(rows: NDArray[np.intp]) -> FloatArray:
            """``∂cum/∂h`` at the rows ``rows`` of the oversampled grid, (rows, n)."""
            out = np.outer(cum_r1[rows], dx_start)
            inner = rows > 0
            out[inner] += cum_dense[rows[inner] - 1]
            return out

        frac = np.linspace(0.0, 1.0, self.n_x + 1)
        s_k = np.linspace(0.0, cum[-1], self.n_x + 1)
        ds = np.outer(frac, dcum(np.array([n_over - 1]))[0])
        seg = np.clip(np.searchsorted(cum, s_k, side="right") - 1, 0, n_over - 2)
        dc = cum[seg + 1] - cum[seg]
        f = (s_k - cum[seg]) / dc
        dcum_lo, dcum_hi = dcum(seg), dcum(seg + 1)
        df = (ds - dcum_lo - f[:, None] * (dcum_hi - dcum_lo)) / dc[:, None]
        # xm = xx_m + f (xx_{m+1} − xx_m) on the segment m = seg
        dxm = (np.outer(lever[seg] + f * dstep[seg], dx_start) + df * step[seg][:, None])
        dxm[0], dxm[-1] = dx_start, 0.0
        dhm = gap_h(grid.x_m) + slope(grid.x_m)[:, None] * dxm
        if upstream.size:
            dhm[0] = dh_start
        return dxm, dhm

    def _jacobian(self, channel: Channel, grid: MarchGrid, ev: _Evaluator, march: RNSPResult,
                  q: float) -> FloatArray:
        """``dp/dh`` (Pa/m), (n, n), of the converged solution ``(q, march)``; the directions
        are the n channel gaps and ``ln Q`` (column n)."""
        x, h = channel.x_m, channel.h_m
        n = x.size
        w, rho = channel.width_m, self.density_kg_m3
        ns = march.x_m.size
        gx, gh = self._grid_tangent(channel, grid)
        gx, gh = gx[:ns], gh[:ns]
        h0 = grid.start_height_m
        dlnh0 = np.append(gh[0] / h0, 0.0)  # δh_start/h_start per direction
        xi, gap = march.xi, march.gap_scaled
        dxm = np.concatenate([gx, np.zeros((ns, 1))], axis=1)
        # ξ = (x − x_start)/(h_start Q/(w ν)), H = h/h_start
        dxi = (dxm - dxm[0]) / march.x_scale_m - xi[:, None] * (dlnh0 + np.eye(n + 1)[n])
        dgap = np.concatenate([gh / h0, np.zeros((ns, 1))], axis=1) - gap[:, None] * dlnh0
        dxi[0], dgap[0] = 0.0, 0.0  # zero up to round-off: the inlet is the reference
        tg = march_tangent(march, dxi, dgap, flare=True, flare_epsilon=self.flare_epsilon,
                           backend=self.backend)
        pm = np.asarray(march.pressure_Pa)
        # p = ρU0² p̄ with U0 = Q/(w h_start)
        dpm = march.pressure_scale_Pa * (march.pressure_scaled[:, None]
                                         * 2.0 * (np.eye(n + 1)[n] - dlnh0) + tg.pressure)
        xm = np.asarray(march.x_m)
        # Δp = −(inlet drop + p(x_cut)); x_cut the separation point in jet mode
        tau = wall_shear(march)
        neg = tau <= 0.0
        down = np.flatnonzero(~neg[:-1] & neg[1:])
        if self.downstream == "jet" and down.size:
            k = int(down[0])
            tb = 0.5 * (march.tau_lower_scaled + march.tau_upper_scaled)
            dtb = 0.5 * (tg.tau_lower + tg.tau_upper)
            a, b = float(tb[k]), float(tb[k + 1])
            t = a / (a - b)
            dt = (a * dtb[k + 1] - b * dtb[k]) / (a - b) ** 2
            dp_cut = dpm[k] + dt * (pm[k + 1] - pm[k]) + t * (dpm[k + 1] - dpm[k])
        else:
            dp_cut = dpm[-1]
        x_cut = ev.cut(march)
        dyn = 0.5 * rho * (q / w) ** 2
        d_inlet = np.append(2.0 * dyn * gh[0] / h0**3, 2.0 * ev.inlet_drop(q))
        d_drop = -(d_inlet + dp_cut)
        dlnq_dh = -d_drop[:n] / d_drop[n]
        # wall pressure at the channel stations, per direction
        dpw = np.zeros((n, n + 1))
        inside = (x >= grid.start_x_m) & (x <= x_cut)
        up = x < grid.start_x_m
        a0 = channel.inlet_height_m
        iu = np.flatnonzero(up)
        dpw[iu, iu] = 2.0 * dyn / h[iu] ** 3
        dpw[iu, n] = 2.0 * dyn * (1.0 / a0**2 - 1.0 / h[iu] ** 2)
        ii = np.flatnonzero(inside)
        seg = np.clip(np.searchsorted(xm, x[ii], side="right") - 1, 0, ns - 2)
        dx = xm[seg + 1] - xm[seg]
        s = (x[ii] - xm[seg]) / dx
        ds = (-(1.0 - s)[:, None] * dxm[seg] - s[:, None] * dxm[seg + 1]) / dx[:, None]
        dpw[ii] = (d_inlet + dpm[seg] + s[:, None] * (dpm[seg + 1] - dpm[seg])
                   + ds * (pm[seg + 1] - pm[seg])[:, None])
        return np.asarray(dpw[:, :n] + np.outer(dpw[:, n], dlnq_dh))

    def solve(
        self, channel: Channel, pressure_drop_Pa: float, outlet_pressure_Pa: float = 0.0
    ) -> FluidSolution:
        """Wall pressure ``p(x)`` (Pa) and flow rate (m³/s) for ``Δp = p0 − ps`` ≥ 0."""
        return self.solve_detailed(channel, pressure_drop_Pa, outlet_pressure_Pa)[0]

    def solve_detailed(
        self, channel: Channel, pressure_drop_Pa: float, outlet_pressure_Pa: float = 0.0
    ) -> tuple[FluidSolution, RNSPResult | None]:
        """As :meth:`solve`, also returning the RNS/P march (None when Δp = 0).

        In jet mode the march ends a little downstream of separation.
        """
        dp = float(pressure_drop_Pa)
        if not (math.isfinite(dp) and dp >= 0):
            raise ValueError(f"pressure_drop_Pa must be >= 0, got {pressure_drop_Pa!r}")
        grid = self.march_grid(channel)
        if dp == 0.0:
            return self._at_rest(channel, grid, outlet_pressure_Pa), None
        check_constriction(channel, "RNS/P")
        ev = _Evaluator(self, channel, grid)
        q, march, iterations = self._root(ev, dp)
        return self._assemble(channel, grid, ev, march, q, dp, outlet_pressure_Pa,
                              iterations), march

    def solve_flow_rate(
        self, channel: Channel, flow_rate_m3_s: float, outlet_pressure_Pa: float = 0.0
    ) -> FluidSolution:
        """The solution at an imposed flow rate ``Q`` (m³/s); Δp is an output."""
        return self.solve_flow_rate_detailed(channel, flow_rate_m3_s, outlet_pressure_Pa)[0]

    def solve_flow_rate_detailed(
        self, channel: Channel, flow_rate_m3_s: float, outlet_pressure_Pa: float = 0.0
    ) -> tuple[FluidSolution, RNSPResult]:
        """As :meth:`solve_flow_rate`, also returning the RNS/P march."""
        q = float(flow_rate_m3_s)
        if not (math.isfinite(q) and q > 0):
            raise ValueError(f"flow_rate_m3_s must be a finite number > 0, got {flow_rate_m3_s!r}")
        grid = self.march_grid(channel)
        ev = _Evaluator(self, channel, grid)
        dp, march = ev(q)
        return self._assemble(channel, grid, ev, march, q, dp, outlet_pressure_Pa, 1), march

    # ------------------------------------------------------------------------------------
    # Internals
    # ------------------------------------------------------------------------------------
    def _root(self, ev: _Evaluator, dp: float) -> tuple[float, RNSPResult, int]:
        """Flow rate with ``|Δp(Q) − Δp| ≤ rtol·Δp``: secant on ln Δp vs ln Q, bracketed
        (:func:`~airwayfsi.fluid._flow_rate.flow_rate_for_pressure_drop`)."""
        grid = ev.grid
        marches: dict[float, RNSPResult] = {}

        def pressure_drop_of(q: float) -> float:
            value, marches[q] = ev(q)
            return value

        args = (grid.x_m, grid.h_m, ev.channel.width_m, self.density_kg_m3,
                self.viscosity_Pa_s)
        q_est = bernoulli_poiseuille_flow_rate(*args, dp)
        q, evaluations = flow_rate_for_pressure_drop(
            pressure_drop_of, dp, q_est, self.pressure_drop_rtol, self.max_root_iterations,
            RNSPBracketError, "RNS/P", bernoulli_poiseuille_exponent(*args, q_est))
        return q, marches[q], evaluations

    def _at_rest(self, channel: Channel, grid: MarchGrid, ps: float) -> FluidSolution:
        n = channel.x_m.size
        i = grid.throat_index
        return FluidSolution(
            x_m=channel.x_m, pressure_Pa=np.full(n, float(ps)), flow_rate_m3_s=0.0,
            constriction_x_m=float(channel.x_m[i]), constriction_height_m=float(channel.h_m[i]),
            separation_x_m=None, pressure_drop_Pa=0.0, model=self.name,
            extras={"reynolds_number": 0.0, "rnsp_start_x_m": grid.start_x_m,
                    "rnsp_start_height_m": grid.start_height_m, "wall_shear_max_Pa": 0.0,
                    "wall_shear_max_x_m": float(channel.x_m[i])},
            wall_shear_lower_Pa=np.zeros(n), wall_shear_upper_Pa=np.zeros(n),
            reattachment_x_m=None, flare_active=np.zeros(n, dtype=bool))

    def _assemble(self, channel: Channel, grid: MarchGrid, ev: _Evaluator, march: RNSPResult,
                  q: float, dp: float, ps: float, iterations: int) -> FluidSolution:
        x, h = channel.x_m, channel.h_m
        w, rho = channel.width_m, self.density_kg_m3
        p0 = ps + dp
        a0 = channel.inlet_height_m
        bern = p0 + 0.5 * rho * (q / w) ** 2 * (1.0 / a0**2 - 1.0 / h**2)
        p_start = p0 + ev.inlet_drop(q)
        sep, reattachment = separation_points(march)
        x_cut = ev.cut(march)
        inside = (x >= grid.start_x_m) & (x <= x_cut)
        p = bern.copy()
        p[inside] = p_start + np.interp(x[inside], march.x_m, march.pressure_Pa)
        tau_march = wall_shear(march)
        tau = np.zeros_like(x)
        tau[inside] = np.interp(x[inside], march.x_m, tau_march)
        flare = np.zeros(x.size, dtype=bool)
        flare[inside] = np.interp(x[inside], march.x_m, march.flare_active.astype(float)) > 0
        if self.downstream == "jet":
            p[x > x_cut] = ps
            reattachment = None
        # peak wall shear over the constriction, from the marching stations: where h <= 2 hc,
        # downstream of the midpoint between the domain start and the throat (the uniform
        # start profile's shear is singular at the start, a fresh boundary layer)
        i_stop = int(np.searchsorted(march.x_m, x_cut, side="right"))
        xm = march.x_m[:i_stop]
        gap = march.y_upper_m[:i_stop] - march.y_lower_m[:i_stop]
        x_mid = 0.5 * (grid.start_x_m + float(x[grid.throat_index]))
        region = (gap <= _PEAK_REGION_RATIO * float(h[grid.throat_index])) & (xm >= x_mid)
        tau_used = tau_march[:i_stop]
        k_max = (int(np.flatnonzero(region)[np.argmax(tau_used[region])]) if np.any(region)
                 else int(np.argmax(tau_used)))
        tau_max = float(tau_used[k_max])
        i = grid.throat_index
        extras: dict[str, float] = {
            "reynolds_number": march.reynolds_number,
            "rnsp_start_x_m": grid.start_x_m,
            "rnsp_start_height_m": grid.start_height_m,
            "wall_shear_max_Pa": tau_max,
            "wall_shear_max_x_m": float(xm[k_max]),
            "march_stations": float(march.x_m.size),
            "root_evaluations": float(iterations),
            "marches": float(ev.marches),
            "pressure_drop_error_Pa": float(ev.pressure_drop(march) - dp),
        }
        if sep is not None:
            extras["separation_height_m"] = float(np.interp(sep, grid.x_m, grid.h_m))
        return FluidSolution(
            x_m=x, pressure_Pa=p, flow_rate_m3_s=float(q), constriction_x_m=float(x[i]),
            constriction_height_m=float(h[i]), separation_x_m=sep,
            pressure_drop_Pa=float(dp), model=self.name, extras=extras,
            wall_shear_lower_Pa=tau, wall_shear_upper_Pa=tau.copy(),
            reattachment_x_m=reattachment, flare_active=flare)


def wall_shear(march: RNSPResult) -> FloatArray:
    """Wall shear (Pa) of a march on a gap: the mean of the two walls' values.

    With a symmetric inlet profile the RNS/P solution on a gap is symmetric across the channel
    and both walls carry the same shear. Near separation the march's Newton matrix is nearly
    singular for the antisymmetric mode, which amplifies round-off into ``τ_lower − τ_upper``
    (≈ 1e-10 relative, against ≈ 1e-13 for the mean); the mean removes it.
    """
    return 0.5 * (march.tau_lower_Pa + march.tau_upper_Pa)


def separation_points(march: RNSPResult) -> tuple[float | None, float | None]:
    """First downward zero crossing of the (mean) wall shear, and the next upward one (m).

    Interpolated linearly between marching stations; None where there is no crossing.
    """
    return zero_crossings(march.x_m, wall_shear(march))


class _Evaluator:
    """``Q ↦ Δp(Q)`` on one channel, with the jet-mode truncation of the march (private).

    In jet mode only the march up to the separation point matters. A march that fails
    downstream of separation is repeated on the stations before the failing one (the march is
    parabolic, so those are unchanged); after a march that separates, the next ones stop a
    margin past the separation station.
    """

    def __init__(self, model: RNSP, channel: Channel, grid: MarchGrid) -> None:
        self.model = model
        self.channel = channel
        self.grid = grid
        self.n_full = grid.x_m.size
        self.n_stop = self.n_full
        if model.downstream == "jet":
            # first guess of where to stop: where the gap is back to 1.5 h_c behind the throat
            # (RNS/P separates at h ≈ 1.2 h_c in the in-vitro case); marched further if needed
            i_min = int(np.argmin(grid.h_m))
            wide = np.nonzero(grid.h_m[i_min:] >= 1.5 * grid.h_m[i_min])[0]
            if wide.size:
                self.n_stop = min(self.n_full, i_min + int(wide[0]) + 1)
        self.marches = 0
        #: scaled profiles of the last swept march: the warm start of the next one
        self.sweep_start: FloatArray | None = None

    def inlet_drop(self, q: float) -> float:
        """``p(x_start) − p0`` (Pa): Bernoulli from the inlet area to the domain start."""
        w = self.channel.width_m
        return 0.5 * self.model.density_kg_m3 * (q / w) ** 2 * (
            1.0 / self.channel.inlet_height_m**2 - 1.0 / self.grid.start_height_m**2)

    def cut(self, march: RNSPResult) -> float:
        """Last position (m) whose RNS/P pressure is used: ``x_s`` in jet mode, else the end."""
        if self.model.downstream == "jet":
            sep, _ = separation_points(march)
            if sep is not None:
                return sep
        return float(march.x_m[-1])

    def pressure_drop(self, march: RNSPResult) -> float:
        """``p0 − p(x_cut)`` (Pa) of a march."""
        p_cut = float(np.interp(self.cut(march), march.x_m, march.pressure_Pa))
        return -(self.inlet_drop(march.flow_rate_m3_s) + p_cut)

    def _march(self, q: float, n: int, tol_factor: float = 1.0) -> RNSPResult:
        self.marches += 1
        start = self.sweep_start if self.sweep_start is not None and (
            self.sweep_start.shape[0] == n) else None
        march = self._solve(q, n, tol_factor, start)
        if march.sweeps > 1:
            self.sweep_start = np.asarray(march.velocity_scaled)
        return march

    def _solve(self, q: float, n: int, tol_factor: float,
               start: FloatArray | None) -> RNSPResult:
        """A march; with sweeps warm-started from ``start``, and repeated cold if that fails."""
        try:
            return self._solve_once(q, n, tol_factor, start)
        except RNSPConvergenceError:
            if start is None:
                raise
            return self._solve_once(q, n, tol_factor, None)  # a cold start of the sweeps

    def _solve_once(self, q: float, n: int, tol_factor: float,
                    start: FloatArray | None) -> RNSPResult:
        m = self.model
        return solve_rnsp(
            self.grid.x_m[:n], 0.0, self.grid.h_m[:n], q, width_m=self.channel.width_m,
            density_kg_m3=m.density_kg_m3, viscosity_Pa_s=m.viscosity_Pa_s, inlet=m.inlet,
            n_eta=m.n_eta, eta_clustering=m.eta_clustering, flare=True,
            flare_epsilon=m.flare_epsilon, newton_tol=min(1e-3, m.newton_tol * tol_factor),
            max_newton_iter=m.max_newton_iter, backend=m.backend,
            reversed_flow=m.reversed_flow, sweep_tol=m.sweep_tol, max_sweeps=m.max_sweeps,
            sweep_start=start)

    def _march_retry(self, q: float, n: int) -> RNSPResult:
        """A march; one that fails is repeated with a 100× looser Newton tolerance.

        At the station where the wall shear vanishes, the Newton matrix is nearly singular for
        the antisymmetric mode (the flow could break the symmetry there), so round-off can
        stall the update at ~1e-9 (seen in the coupled in-vitro case at Δp ≈ 300 Pa). The
        symmetric part, which carries the pressure and the mean shear, still converges
        quadratically: loosening the tolerance changes the result by ≈ 1e-13 (measured).
        """
        try:
            return self._march(q, n)
        except RNSPConvergenceError:
            return self._march(q, n, tol_factor=100.0)

    def __call__(self, q: float) -> tuple[float, RNSPResult]:
        """``(Δp(Q), march)``."""
        if self.model.downstream == "recovery":
            march = self._march_retry(q, self.n_full)
            return self.pressure_drop(march), march
        n = self.n_stop
        while True:
            try:
                march = self._march(q, n)
            except RNSPConvergenceError as err:
                if err.station < 3:
                    raise
                probe = self._march(q, err.station)
                if separation_points(probe)[0] is None:  # not a failure inside the bubble
                    try:
                        march = self._march(q, n, tol_factor=100.0)
                    except RNSPConvergenceError as err2:
                        probe = self._march(q, err2.station, tol_factor=100.0)
                        if separation_points(probe)[0] is None:
                            raise RNSPConvergenceError(
                                err2.x_m, err2.station, err2.residual, err2.last_update,
                                err2.iterations, "the march failed upstream of separation"
                            ) from err2
                        march = probe
                else:
                    march = probe
            sep, _ = separation_points(march)
            if sep is None and march.x_m.size < self.n_full:
                n = self.n_full  # separation moved past the shortened march: march it all
                continue
            break
        if sep is not None:
            i_sep = int(np.searchsorted(march.x_m, sep))
            margin = max(8, self.n_full // 20)
            self.n_stop = min(self.n_full, max(i_sep + margin, 3))
        return self.pressure_drop(march), march



def _pchip_slope_jacobian(x: FloatArray, h: FloatArray) -> FloatArray:
    """``∂d_k/∂h_l`` (n, n): how the slopes ``d`` of SciPy's PCHIP of ``(x, h)`` move with the
    data (the weighted harmonic mean of the neighbouring secants, zero where they differ in
    sign or vanish; the three-point end formula with its shape-preserving limits). Each
    branch is differentiated as it is taken."""
    n = x.size
    hk = np.diff(x)
    mk = np.diff(h) / hk
    dm = np.zeros((n - 1, n))  # ∂m_k/∂h
    k = np.arange(n - 1)
    dm[k, k], dm[k, k + 1] = -1.0 / hk, 1.0 / hk
    jac = np.zeros((n, n))
    if n == 2:
        jac[0] = jac[1] = dm[0]
        return jac
    sm = np.sign(mk)
    w1 = 2.0 * hk[1:] + hk[:-1]
    w2 = hk[1:] + 2.0 * hk[:-1]
    for j in range(1, n - 1):
        if sm[j] != sm[j - 1] or mk[j] == 0.0 or mk[j - 1] == 0.0:
            continue
        a, b, m0, m1 = w1[j - 1], w2[j - 1], mk[j - 1], mk[j]
        d = (a + b) / (a / m0 + b / m1)
        jac[j] = d * d / (a + b) * (a / m0**2 * dm[j - 1] + b / m1**2 * dm[j])
    for row, (i0, i1) in ((0, (0, 1)), (n - 1, (n - 2, n - 3))):
        h0, h1, m0, m1 = hk[i0], hk[i1], mk[i0], mk[i1]
        d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        if np.sign(d) != np.sign(m0):
            continue
        if np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
            jac[row] = 3.0 * dm[i0]
        else:
            jac[row] = ((2.0 * h0 + h1) * dm[i0] - h0 * dm[i1]) / (h0 + h1)
    return jac
