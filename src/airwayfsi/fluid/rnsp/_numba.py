r"""Numba kernel of the RNS/P march (see :mod:`airwayfsi.fluid.rnsp.march` for the equations).

Per station the kernel runs the damped Newton iteration of ``march._march_numpy`` on the
interior velocities ``u_1..u_{N-1}`` and the pressure gradient ``G``, with the cross-stream
velocity ``W`` carried as an auxiliary unknown. The Newton system is, for ``j = 1..N−1``
(``δu_0 = δu_N = 0``, ``δW_0 = 0``),

.. math::

    A_j\,δu_{j-1} + B_j\,δu_j + C_j\,δu_{j+1} + e_j\,δW_j + δG = -R_j, \qquad
    δW_j - δW_{j-1} + c_j\,(δu_{j-1} + δu_j) = 0,

    H \textstyle\sum_j w_j\,δu_j = 1 - H \sum_j w_j u_j ,

with ``A, B, C`` the three-point convection–diffusion coefficients, ``e_j = ∂_η u|_j`` (the
``W u_η`` term), ``c_j = a_0 (η_j − η_{j−1})/2`` (BDF2 weight ``a_0`` of the trapezoidal
continuity integral) and ``w_j`` the trapezoid weights. The momentum and continuity rows form a
block-tridiagonal system with 2×2 blocks in ``(δu_j, δW_j)`` whose upper blocks have rank one,
so it is solved by a Thomas-type sweep: the forward sweep, from the lower wall up, carries

    δu_j = α_j δu_{j+1} + β_j,     δW_j = γ_j δu_{j+1} + κ_j,

for two right-hand sides, ``J x_1 = −R`` and ``J x_2 = 1`` (the ``G`` column), so that
``δu = x_1 − δG·x_2``; the flux row then gives
``δG = (H Σ w u − 1 + H Σ w x_1)/(H Σ w x_2)``: the pressure-gradient unknown is eliminated
through the flux constraint (a bordered tridiagonal solve). One Newton iteration
costs O(N) with one division per node and no pivoting (the NumPy path solves the same system
with LAPACK's pivoted band LU; both agree to round-off).

This module is private; call :func:`airwayfsi.fluid.rnsp.solve_rnsp` with ``backend="numba"``.
The kernel is compiled once for one explicit signature (C-contiguous float64/int64 arrays) and
cached on disk (``cache=True``: next to this file in ``__pycache__``, else in numba's user-wide
cache directory or ``NUMBA_CACHE_DIR``); where no cache location is writable it is compiled in
every process instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit, types

STATUS_OK = 0
STATUS_NOT_CONVERGED = 1
STATUS_NOT_FINITE = 2
STATUS_SINGULAR = 3

_F1 = types.float64[::1]
_F2 = types.float64[:, ::1]
_I1 = types.int64[::1]
#: The only signature compiled: (xi, gap, h, d1, d2, wq, u_inlet, g_inlet, flare_mode,
#: flare_eps, tol, max_iter, max_du, down_mode, down_c, down_u, down_b, down_w, u_out, g_out,
#: it_out) -> status tuple.
SIGNATURE = types.Tuple((types.int64, types.int64, types.float64, types.float64, types.int64))(
    _F1, _F1, _F1, _F2, _F2, _F1, _F1, types.float64, types.int64, types.float64,
    types.float64, types.int64, types.float64, _I1, _F1, _F2, _F2, _F2, _F2, _F1, _I1)


def _compile(fn: Callable[..., Any]) -> Any:
    """``njit`` for :data:`SIGNATURE`, cached on disk when numba finds a writable location."""
    try:
        return njit(SIGNATURE, cache=True)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return njit(SIGNATURE)(fn)


def _march(
    xi: np.ndarray,
    gap: np.ndarray,
    h: np.ndarray,
    d1: np.ndarray,
    d2: np.ndarray,
    wq: np.ndarray,
    u_inlet: np.ndarray,
    g_inlet: float,
    flare_mode: int,
    flare_eps: float,
    tol: float,
    max_iter: int,
    max_du: float,
    down_mode: np.ndarray,
    down_c: np.ndarray,
    down_u: np.ndarray,
    down_b: np.ndarray,
    down_w: np.ndarray,
    u_out: np.ndarray,
    g_out: np.ndarray,
    it_out: np.ndarray,
) -> tuple[int, int, float, float, int]:
    """March the scaled RNS/P equations over all stations.

    Parameters
    ----------
    xi, gap : (n,) float arrays
        Scaled stations ξ and scaled gap H(ξ).
    h : (N,) float array
        η-grid spacings ``η_{j+1} − η_j``.
    d1, d2 : (N-1, 3) float arrays
        Three-point weights of ∂η and ∂²η at the interior nodes (for u_{j-1}, u_j, u_{j+1}).
    wq : (N+1,) float array
        Trapezoid weights on the η nodes.
    u_inlet : (N+1,) float array
        Inlet profile (zero at both walls, unit discrete flux).
    g_inlet : float
        Pressure gradient assigned to the inlet station.
    flare_mode : int
        0: no FLARE; 1: ``max(u, 0)``; 2: smoothed ``(u + sqrt(u² + ε²))/2``.
    flare_eps, tol, max_iter, max_du
        FLARE smoothing ε, Newton tolerance, iteration limit and step limit on max|δu|.
    down_mode : (n,) int array, down_c : (n,) float array, down_u, down_b, down_w : (n, N+1)
        Reversed-flow convection per station: mode 0 none (FLARE); mode 1
        ``w (c (u_down − u) + b_down)``, the downstream difference of ``∂ξu`` with ``u_down``,
        ``b_down`` and the weight ``w = u⁻ = u − u⁺ ≤ 0`` from the previous sweep; mode 2
        ``u⁻ (−∂ξu)`` with the upstream BDF2 difference (``|u| ∂ξu``).
    u_out : (n, N+1) float array, g_out : (n,) float array, it_out : (n,) int array
        Outputs, written in place.

    Returns
    -------
    status, station, residual, last_du, iterations
        ``status`` is 0 on success; otherwise the failing station, its last max-norm residual,
        its last Newton update max|δu| and the number of iterations done.
    """
    n = xi.shape[0]
    nn = h.shape[0]  # N intervals
    m = nn - 1  # interior nodes
    u = np.zeros(nn + 1)
    p1 = np.zeros(nn + 1)  # u at the previous station
    b = np.zeros(nn + 1)
    hb = np.zeros(nn + 1)
    alpha = np.zeros(m)
    beta1 = np.zeros(m)
    beta2 = np.zeros(m)
    x1 = np.zeros(m)
    x2 = np.zeros(m)
    eps2 = flare_eps * flare_eps

    for j in range(nn + 1):
        u_out[0, j] = u_inlet[j]
    g_out[0] = g_inlet
    it_out[0] = 0
    g = g_inlet

    for i in range(1, n):
        dx1 = xi[i] - xi[i - 1]
        om = 0.0
        if i == 1:
            a0 = 1.0 / dx1
            a2 = 0.0
        else:
            om = dx1 / (xi[i - 1] - xi[i - 2])
            a0 = (1.0 + 2.0 * om) / (dx1 * (1.0 + om))
            a2 = om * om / (dx1 * (1.0 + om))
        hi = gap[i]
        inv_h2 = 1.0 / (hi * hi)
        inv_hi = 1.0 / hi
        # BDF2 in difference form (a1 = −a0 − a2), so that the round-off of ∂ξu and ∂ξ(Hu)
        # is relative to the derivatives, not to a0·u:
        #   ∂ξu    = a0 (u − u¹) + a2 (u² − u¹)                         = a0 (u − u¹) + b
        #   ∂ξ(Hu) = a0 [H (u − u¹) + (H − H¹) u¹] + a2 [H² (u² − u¹) + (H² − H¹) u¹]
        #          = a0 H (u − u¹) + hb
        h1 = gap[i - 1]
        for j in range(nn + 1):
            u1 = u_out[i - 1, j]
            p1[j] = u1
            if i == 1:
                b[j] = 0.0
                hb[j] = a0 * (hi - h1) * u1
                # initial guess: the inlet's H u (unit flux), over H_i
                u[j] = u1 * h1 / hi
            else:
                u2 = u_out[i - 2, j]
                h2 = gap[i - 2]
                # initial guess: H u extrapolated linearly in ξ (keeps the unit flux), over H_i
                b[j] = a2 * (u2 - u1)
                hb[j] = a0 * (hi - h1) * u1 + a2 * (h2 * (u2 - u1) + (h2 - h1) * u1)
                u[j] = ((1.0 + om) * h1 * u1 - om * h2 * u2) / hi
        u[0] = 0.0
        u[nn] = 0.0
        if i >= 2:
            g = (1.0 + om) * g_out[i - 1] - om * g_out[i - 2]
        a0h = a0 * hi
        mode_i = down_mode[i]
        c_i = down_c[i]

        converged = False
        it = 0
        resid = 0.0
        du_max = 0.0
        while it < max_iter:
            it += 1
            # One sweep up from the lower wall: W from the continuity equation (cumulative
            # trapezoid), the flux, the momentum residual and Newton coefficients at node j,
            # and the forward elimination δu_j = α_j δu_{j+1} + β_j, δW_j = γ_j δu_{j+1} + κ_j
            # for the right-hand sides −R (β1, κ1) and 1 (β2, κ2: J x2 = 1, the G column).
            wj = 0.0
            qprev = 0.0  # u_0 = 0 and hb_0 = 0 (no slip)
            flux = 0.0
            resid = 0.0
            al = 0.0
            b1 = 0.0
            b2 = 0.0
            ga = 0.0
            k1 = 0.0
            k2 = 0.0
            singular = False
            um = 0.0
            uj = u[1]
            for k in range(m):
                j = k + 1
                up = u[j + 1]
                hk = 0.5 * h[k]
                dj = uj - p1[j]
                qj = a0h * dj + hb[j]
                wj -= hk * (qj + qprev) * inv_hi
                qprev = qj
                flux += wq[j] * uj
                ut = a0 * dj + b[j]
                if flare_mode == 0:
                    fv = uj
                    fp = 1.0
                elif flare_mode == 1:
                    if uj > 0.0:
                        fv = uj
                        fp = 1.0
                    else:
                        fv = 0.0
                        fp = 0.0
                else:
                    sq = math.sqrt(uj * uj + eps2)
                    fv = 0.5 * (uj + sq)
                    fp = 0.5 * (1.0 + uj / sq)
                e0 = d1[k, 0]
                e1 = d1[k, 1]
                e2 = d1[k, 2]
                f0 = d2[k, 0] * inv_h2
                f1 = d2[k, 1] * inv_h2
                f2 = d2[k, 2] * inv_h2
                du = e0 * um + e1 * uj + e2 * up
                rj = fv * ut + wj * du - (f0 * um + f1 * uj + f2 * up) + g
                dn_diag = 0.0
                if mode_i != 0:
                    if mode_i == 1:
                        wd = down_w[i, j]
                        rj += wd * (c_i * (down_u[i, j] - uj) + down_b[i, j])
                        dn_diag = -wd * c_i
                    else:
                        fm = uj - fv
                        rj -= fm * ut
                        dn_diag = -(1.0 - fp) * ut - fm * a0
                resid = max(resid, abs(rj))
                ak = wj * e0 - f0
                # elimination of δu_{j-1}, δW_{j-1}; δW_j = gp δu_j + kp
                cj = hk * a0
                gp = ga - cj * (al + 1.0)
                kp1 = k1 - cj * b1
                kp2 = k2 - cj * b2
                piv = fp * ut + fv * a0 + wj * e1 - f1 + dn_diag + ak * al + du * gp
                if piv == 0.0:
                    singular = True
                inv = 1.0 / piv
                al = -(wj * e2 - f2) * inv
                b1 = (-rj - ak * b1 - du * kp1) * inv
                b2 = (1.0 - ak * b2 - du * kp2) * inv
                ga = gp * al
                k1 = gp * b1 + kp1
                k2 = gp * b2 + kp2
                alpha[k] = al
                beta1[k] = b1
                beta2[k] = b2
                um = uj
                uj = up
            resid = max(resid, abs(hi * flux - 1.0))
            if not math.isfinite(resid):
                return STATUS_NOT_FINITE, i, resid, du_max, it
            if singular:
                return STATUS_SINGULAR, i, resid, du_max, it
            # back substitution (δu_N = 0) and the flux of both solutions
            s1 = 0.0
            s2 = 0.0
            c1 = 0.0
            c2 = 0.0
            x2_max = 0.0
            for k in range(m - 1, -1, -1):
                s1 = alpha[k] * s1 + beta1[k]
                s2 = alpha[k] * s2 + beta2[k]
                x1[k] = s1
                x2[k] = s2
                c1 += wq[k + 1] * s1
                c2 += wq[k + 1] * s2
                x2_max = max(x2_max, abs(s2))
            # flux row: H Σ w (x1 − δG x2) = 1 − H Σ w u
            dg = (hi * flux - 1.0 + hi * c1) / (hi * c2)
            du_max = 0.0
            u_max = 0.0
            for k in range(m):
                d = x1[k] - dg * x2[k]
                x1[k] = d
                du_max = max(du_max, abs(d))
                u_max = max(u_max, abs(u[k + 1]))
            if not (math.isfinite(du_max) and math.isfinite(dg)):
                return STATUS_NOT_FINITE, i, resid, du_max, it
            scale = 1.0
            if du_max > max_du:
                scale = max_du / du_max
            for k in range(m):
                u[k + 1] += scale * x1[k]
            g += scale * dg
            # converged when the undamped update, and the velocity change that the update of G
            # alone would cause, are both below tol (G is measured by its effect on u)
            u_tol = tol * max(1.0, u_max)
            if scale == 1.0 and du_max <= u_tol and abs(dg) * x2_max <= u_tol:
                converged = True
                break
        if not converged:
            return STATUS_NOT_CONVERGED, i, resid, du_max, it
        for j in range(nn + 1):
            u_out[i, j] = u[j]
        g_out[i] = g
        it_out[i] = it
    return STATUS_OK, -1, 0.0, 0.0, 0


march = _compile(_march)
