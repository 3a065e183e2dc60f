r"""Quasi-1D Bernoulli flow with jet separation (Chouly et al., eqs. 1–2).

Upstream of the separation point ``x_s`` the flow is inviscid and quasi-steady:

.. math::

    p(x) = p_0 + \tfrac12 \rho \varphi^2 \left(\frac{1}{A_0^2} - \frac{1}{A(x)^2}\right)
           - \frac{12 \mu \varphi}{w} \int_{x_0}^{x} \frac{dx'}{h(x')^3}

where the last (Poiseuille) term is the optional viscous loss of a plane channel,
``dp/dx = −12 μ q / h³`` with ``q = φ / w`` (off by default). The jet separates past the
minimum area ``A_c`` at the first station where ``A(x) = c·A_c`` (interpolated linearly between
stations); from there on ``p = p_s``. The flow rate follows from imposing ``p(x_s) = p_s``:

.. math::

    \tfrac12 \rho \left(\frac{1}{A_s^2} - \frac{1}{A_0^2}\right) \varphi^2
    + \frac{12 \mu I_s}{w} \varphi = p_0 - p_s, \qquad A_s = c A_c,\;
    I_s = \int_{x_0}^{x_s} h^{-3} dx

so without the viscous term ``φ = A_s sqrt(2Δp / (ρ(1 − A_s²/A0²)))``, the paper's eq. (2) when
``A_s ≪ A0``. If the area never reaches ``c·A_c`` downstream of the minimum, the jet is taken
to leave at the outlet: ``A_s`` is the outlet area and ``x_s`` the last station.

The integral ``I`` is computed with the trapezoidal rule on the stations (second order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray
from ..constants import AIR_DENSITY_KG_M3, AIR_VISCOSITY_PA_S
from .base import (
    Channel,
    FluidSolution,
    JacobianKind,
    check_constriction,
    finite_difference_jacobian,
)


@dataclass(frozen=True)
class Separation:
    """Where the jet separates on a channel.

    Attributes
    ----------
    index_min : int
        Station of the minimum area (the first one if several share it).
    area_min_m2 : float
        Minimum area ``A_c`` (m²).
    x_m : float
        Separation position (m), interpolated.
    area_m2 : float
        Area at separation ``A_s`` (m²): ``c·A_c``, or the outlet area if the jet does not
        separate inside the channel.
    index_last_attached : int
        Last station upstream of (or at) ``x_m``; stations after it carry ``p = p_s``.
    inside : bool
        True if ``A = c·A_c`` is reached inside the channel.
    """

    index_min: int
    area_min_m2: float
    x_m: float
    area_m2: float
    index_last_attached: int
    inside: bool


def find_separation(x_m: FloatArray, area_m2: FloatArray, c: float) -> Separation:
    """Locate the separation point ``A(x_s) = c·A_c`` downstream of the minimum area.

    Parameters
    ----------
    x_m : (n,) array
        Stations (m), increasing.
    area_m2 : (n,) array
        Areas (m²) at the stations.
    c : float
        Separation coefficient, ``c ≥ 1``.
    """
    i_min = int(np.argmin(area_m2))
    a_c = float(area_m2[i_min])
    a_s = c * a_c
    down = np.nonzero(area_m2[i_min:] >= a_s)[0]
    if c == 1.0:
        return Separation(i_min, a_c, float(x_m[i_min]), a_c, i_min, True)
    if down.size == 0:
        n = x_m.size - 1
        return Separation(i_min, a_c, float(x_m[n]), float(area_m2[n]), n, False)
    j = i_min + int(down[0])  # first station with A >= c·Ac; j > i_min since c > 1
    a0, a1 = float(area_m2[j - 1]), float(area_m2[j])
    t = (a_s - a0) / (a1 - a0)
    x_s = float(x_m[j - 1] + t * (x_m[j] - x_m[j - 1]))
    return Separation(i_min, a_c, x_s, a_s, j - 1, True)


@dataclass(frozen=True)
class _Terms:
    """``Δp = aφ² + bφ`` on one channel: the separation, ``a`` (Pa s²/m⁶), ``b`` (Pa s/m³)
    and the cumulative ``∫ h⁻³ dx`` (m⁻², shape (n,); None without the viscous loss)."""

    separation: Separation
    a: float
    b: float
    cumulative: FloatArray | None


@dataclass(frozen=True)
class Bernoulli:
    """Bernoulli flow with separation at ``A = c·A_c``; see the module docstring.

    Attributes
    ----------
    separation_coefficient : float
        ``c ≥ 1`` (paper: 1.05 in vitro, 1.2 for the soft palate).
    density_kg_m3 : float
        Air density ρ (kg/m³).
    viscosity_Pa_s : float
        Dynamic viscosity μ (Pa·s); used only by the viscous loss.
    viscous_loss : bool
        Add the Poiseuille loss ``−12 μ φ / w ∫ h⁻³ dx`` upstream of separation.
    """

    separation_coefficient: float = 1.05
    density_kg_m3: float = AIR_DENSITY_KG_M3
    viscosity_Pa_s: float = AIR_VISCOSITY_PA_S
    viscous_loss: bool = False
    name: str = "bernoulli"

    def __post_init__(self) -> None:
        if not self.separation_coefficient >= 1.0:
            raise ValueError(
                f"separation_coefficient must be >= 1, got {self.separation_coefficient!r}"
            )
        if not self.density_kg_m3 > 0:
            raise ValueError(f"density_kg_m3 must be > 0, got {self.density_kg_m3!r}")
        if not self.viscosity_Pa_s > 0:
            raise ValueError(f"viscosity_Pa_s must be > 0, got {self.viscosity_Pa_s!r}")

    @property
    def jacobian_kind(self) -> JacobianKind:
        """``"exact"``: analytic (inviscid), or central differences (with the viscous loss)."""
        return "exact"

    def solve(
        self, channel: Channel, pressure_drop_Pa: float, outlet_pressure_Pa: float = 0.0
    ) -> FluidSolution:
        """Wall pressure ``p(x)`` (Pa) and flow rate ``φ`` (m³/s) for ``Δp = p0 − ps`` ≥ 0."""
        if not pressure_drop_Pa >= 0:
            raise ValueError(f"pressure_drop_Pa must be >= 0, got {pressure_drop_Pa!r}")
        t = self._terms(channel)
        if self.viscous_loss:
            phi = (
                2.0
                * pressure_drop_Pa
                / (t.b + np.sqrt(t.b**2 + 4 * t.a * pressure_drop_Pa))
            )
        else:
            phi = float(np.sqrt(pressure_drop_Pa / t.a))
        return self._solution(channel, t, float(phi), float(pressure_drop_Pa), outlet_pressure_Pa)

    def solve_flow_rate(
        self, channel: Channel, flow_rate_m3_s: float, outlet_pressure_Pa: float = 0.0
    ) -> FluidSolution:
        """The solution at an imposed flow rate ``φ`` ≥ 0 (m³/s): ``Δp = aφ² + bφ`` exactly
        (the separation point depends on the geometry only)."""
        phi = float(flow_rate_m3_s)
        if not (np.isfinite(phi) and phi >= 0):
            raise ValueError(f"flow_rate_m3_s must be a finite number >= 0, got {flow_rate_m3_s!r}")
        t = self._terms(channel)
        return self._solution(channel, t, phi, t.a * phi**2 + t.b * phi, outlet_pressure_Pa)

    def _terms(self, channel: Channel) -> _Terms:
        """Separation and the coefficients of ``Δp = aφ² + bφ`` on a channel."""
        x, h, w = channel.x_m, channel.h_m, channel.width_m
        a0 = channel.inlet_area_m2
        check_constriction(channel, "Bernoulli")
        sep = find_separation(x, channel.area_m2, self.separation_coefficient)
        if not sep.area_m2 < a0:
            raise ValueError(
                f"the separation area c·Ac = {sep.area_m2:.6g} m² must be smaller than the inlet "
                f"area A0 = {a0:.6g} m² (reduce c or check the channel)"
            )
        a_coef = 0.5 * self.density_kg_m3 * (1.0 / sep.area_m2**2 - 1.0 / a0**2)
        if not self.viscous_loss:
            return _Terms(sep, a_coef, 0.0, None)
        inv_h3 = h**-3
        cumulative = np.concatenate(
            ([0.0], np.cumsum(0.5 * (inv_h3[1:] + inv_h3[:-1]) * np.diff(x)))
        )
        k = sep.index_last_attached
        h_s = sep.area_m2 / w
        i_s = cumulative[k] + 0.5 * (inv_h3[k] + h_s**-3) * (sep.x_m - x[k])
        return _Terms(sep, a_coef, 12.0 * self.viscosity_Pa_s * i_s / w, cumulative)

    def _solution(self, channel: Channel, t: _Terms, phi: float, pressure_drop_Pa: float,
                  outlet_pressure_Pa: float) -> FluidSolution:
        x, w = channel.x_m, channel.width_m
        area = channel.area_m2
        a0 = channel.inlet_area_m2
        sep = t.separation
        rho = self.density_kg_m3
        p0 = outlet_pressure_Pa + pressure_drop_Pa
        loss = (np.zeros_like(x) if t.cumulative is None
                else 12.0 * self.viscosity_Pa_s * phi / w * t.cumulative)
        p = p0 + 0.5 * rho * phi**2 * (1.0 / a0**2 - 1.0 / area**2) - loss
        p[sep.index_last_attached + 1 :] = outlet_pressure_Pa
        return FluidSolution(
            x_m=x,
            pressure_Pa=p,
            flow_rate_m3_s=float(phi),
            constriction_x_m=float(x[sep.index_min]),
            constriction_height_m=float(sep.area_min_m2 / w),
            separation_x_m=sep.x_m if sep.inside else None,
            pressure_drop_Pa=float(pressure_drop_Pa),
            model=self.name,
            extras={
                "separation_area_m2": sep.area_m2,
                "jet_velocity_m_s": float(phi / sep.area_m2) if phi > 0 else 0.0,
            },
        )

    def pressure_jacobian(
        self, channel: Channel, pressure_drop_Pa: float, outlet_pressure_Pa: float = 0.0
    ) -> FloatArray | sp.csr_matrix:
        """``∂p_i/∂h_j`` (Pa/m), shape (n, n), with the separation station held fixed.

        Returned as a sparse matrix (a diagonal plus one column) for the inviscid model.

        Analytic for the inviscid model: with ``a = ½ρ(1/A_s² − 1/A0²)``, ``φ² = Δp/a`` and
        ``A_s = c·w·h_m`` (m the minimum station; the outlet station if the jet does not
        separate inside),

        ``∂p_i/∂h_j = ½ρ(1/A0² − 1/A_i²) ∂φ²/∂h_j + ρφ² w/A_i³ δ_ij`` for attached stations,
        ``∂φ²/∂A_s = ρΔp/(a² A_s³)``, and 0 past separation. With the viscous loss the
        Jacobian is taken by central differences.
        """
        if self.viscous_loss:
            return finite_difference_jacobian(self, channel, pressure_drop_Pa, outlet_pressure_Pa)
        x, w = channel.x_m, channel.width_m
        area = channel.area_m2
        a0 = channel.inlet_area_m2
        sep = find_separation(x, area, self.separation_coefficient)
        rho = self.density_kg_m3
        a_coef = 0.5 * rho * (1.0 / sep.area_m2**2 - 1.0 / a0**2)
        phi2 = pressure_drop_Pa / a_coef
        dphi2_das = rho * pressure_drop_Pa / (a_coef**2 * sep.area_m2**3)
        j_s = sep.index_min if sep.inside else x.size - 1
        das_dh = self.separation_coefficient * w if sep.inside else w
        n = x.size
        k = sep.index_last_attached
        att = np.arange(k + 1)
        col = 0.5 * rho * (1.0 / a0**2 - 1.0 / area[att] ** 2) * dphi2_das * das_dh
        diag = rho * phi2 * w / area[att] ** 3
        # sparse: a diagonal and the column of the station that sets A_s (duplicates add up)
        return sp.csr_matrix((np.concatenate([col, diag]),
                              (np.concatenate([att, att]), np.concatenate([np.full(k + 1, j_s),
                                                                           att]))),
                             shape=(n, n))

