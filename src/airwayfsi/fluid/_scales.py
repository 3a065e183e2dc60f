"""Flow scales shared by the channel-flow results (RNS/P, Navier–Stokes).

A plain mixin (not a dataclass): its annotations document what the result must carry and are
not fields of the dataclasses that inherit it.
"""

from __future__ import annotations

from .._types import FloatArray


class ChannelFlowScales:
    """``h0``, ``U0 = q/h0``, ``ρU0²`` and ``μU0/h0`` from a result's first station."""

    y_lower_m: FloatArray
    y_upper_m: FloatArray
    flow_rate_m3_s: float
    width_m: float
    density_kg_m3: float
    viscosity_Pa_s: float

    @property
    def reference_gap_m(self) -> float:
        """First-station gap ``h0 = F2(x0) − F1(x0)`` (m), the length scale of y."""
        return float(self.y_upper_m[0] - self.y_lower_m[0])

    @property
    def bulk_velocity_m_s(self) -> float:
        """Inlet bulk velocity ``U0 = q/h0`` (m/s), the velocity scale."""
        return self.flow_rate_m3_s / self.width_m / self.reference_gap_m

    @property
    def pressure_scale_Pa(self) -> float:
        """Pressure scale ``ρ U0²`` (Pa)."""
        return self.density_kg_m3 * self.bulk_velocity_m_s**2

    @property
    def shear_scale_Pa(self) -> float:
        """Wall-shear scale ``μ U0/h0`` (Pa)."""
        return self.viscosity_Pa_s * self.bulk_velocity_m_s / self.reference_gap_m
