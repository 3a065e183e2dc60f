"""The interface every fluid model implements.

A fluid model maps a channel (a gap ``h(x)`` along a streamwise coordinate ``x``, a span width
``w`` and an inlet area ``A0``) and a pressure drop ``Δp = p0 − ps`` to the wall pressure
``p(x)`` and the volume flow rate ``φ``. Models are small frozen dataclasses holding their
parameters; ``solve`` is pure (arrays in, a :class:`FluidSolution` out).

Everything the coupling may ask of a model is declared in :class:`FluidModel`: the solve at an
imposed Δp and at an imposed flow rate, and the pressure Jacobian ``∂p/∂h`` with its kind
(``jacobian_kind``: exact, an approximation that Newton corrects by Broyden updates, or central
differences). No capability is discovered by probing attributes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, Protocol, TypeAlias, runtime_checkable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .._types import FloatArray
from ..errors import GeometryError

#: What ``FluidModel.pressure_jacobian`` returns: ``"exact"`` (analytic, or central
#: differences to the step), ``"approximate"`` (a cheap stand-in: Newton corrects it by
#: Broyden updates, continuation replaces it by central differences) or
#: ``"finite-difference"`` (central differences, two solves per station).
JacobianKind: TypeAlias = Literal["exact", "approximate", "finite-difference"]

#: ``∂p/∂h`` (Pa/m), shape (n, n): dense, or sparse where the model's structure allows.
Jacobian: TypeAlias = FloatArray | sp.csr_matrix


@dataclass(frozen=True)
class Channel:
    """A rigid 2D channel seen by a reduced fluid model.

    Attributes
    ----------
    x_m : (n,) array
        Streamwise stations (m), strictly increasing; the first is the inlet.
    h_m : (n,) array
        Gap (channel height) at each station (m), > 0.
    width_m : float
        Span width w (m); the cross-section area is ``A = w·h``.
    inlet_height_m : float
        Height of the upstream reservoir channel H0 (m); the inlet area is ``A0 = w·H0``.
        Defaults to ``h_m[0]`` when built with :meth:`from_profile`.
    lower_wall_m : (n,) array or None
        Height of the lower wall (m) at the stations, for the models that depend on both
        walls (Navier–Stokes); the reduced models use only the gap. None: flat at 0.
    """

    x_m: FloatArray
    h_m: FloatArray
    width_m: float
    inlet_height_m: float
    lower_wall_m: FloatArray | None = None

    def __post_init__(self) -> None:
        x = np.asarray(self.x_m, dtype=float)
        h = np.asarray(self.h_m, dtype=float)
        if x.ndim != 1 or h.shape != x.shape:
            raise ValueError(
                f"x_m and h_m must be 1D arrays of one length, got {x.shape} and {h.shape}")
        if x.size < 3:
            raise ValueError(f"a channel needs at least 3 stations, got {x.size}")
        if not np.all(np.isfinite(x)) or not np.all(np.isfinite(h)):
            raise ValueError("x_m and h_m must be finite")
        if np.any(np.diff(x) <= 0):
            i = int(np.argmax(np.diff(x) <= 0))
            raise ValueError(f"x_m must be strictly increasing (station {i + 1}: {x[i + 1]!r} m)")
        if np.any(h <= 0):
            i = int(np.argmax(h <= 0))
            raise ValueError(
                f"h_m must be > 0 everywhere (station {i}: x = {x[i]!r} m, h = {h[i]!r} m)")
        if not self.width_m > 0:
            raise ValueError(f"width_m must be > 0, got {self.width_m!r}")
        if not self.inlet_height_m > 0:
            raise ValueError(f"inlet_height_m must be > 0, got {self.inlet_height_m!r}")
        object.__setattr__(self, "x_m", x)
        object.__setattr__(self, "h_m", h)
        if self.lower_wall_m is not None:
            lower = np.asarray(self.lower_wall_m, dtype=float)
            if lower.shape != x.shape or not np.all(np.isfinite(lower)):
                raise ValueError(f"lower_wall_m must be finite with the shape of x_m {x.shape}, "
                                 f"got {lower.shape}")
            object.__setattr__(self, "lower_wall_m", lower)

    @classmethod
    def from_profile(
        cls, x_m: FloatArray, h_m: FloatArray, width_m: float, inlet_height_m: float | None = None,
        lower_wall_m: FloatArray | None = None,
    ) -> Channel:
        """A channel whose inlet area is that of its first station unless given."""
        h = np.asarray(h_m, dtype=float)
        return cls(np.asarray(x_m, dtype=float), h, width_m,
                   float(h[0]) if inlet_height_m is None else inlet_height_m, lower_wall_m)

    @classmethod
    def unchecked(cls, x_m: FloatArray, h_m: FloatArray, width_m: float, inlet_height_m: float,
                  lower_wall_m: FloatArray | None = None) -> Channel:
        """A channel built without the checks, for a coupled state whose gap may have closed
        (h ≤ 0: the coupling checks that before any fluid model sees it)."""
        ch = object.__new__(cls)
        for name, value in (("x_m", np.asarray(x_m, dtype=float)),
                            ("h_m", np.asarray(h_m, dtype=float)), ("width_m", width_m),
                            ("inlet_height_m", inlet_height_m), ("lower_wall_m", lower_wall_m)):
            object.__setattr__(ch, name, value)
        return ch

    def with_gap(self, h_m: FloatArray) -> Channel:
        """The same channel with another gap (m), shape (n,); the lower wall stays."""
        return Channel(self.x_m, h_m, self.width_m, self.inlet_height_m, self.lower_wall_m)

    @property
    def walls_m(self) -> tuple[FloatArray, FloatArray]:
        """``(lower, upper)`` wall heights (m), shape (n,) each: ``upper = lower + h``."""
        lower = np.zeros_like(self.h_m) if self.lower_wall_m is None else self.lower_wall_m
        return lower, lower + self.h_m

    @property
    def area_m2(self) -> FloatArray:
        """Cross-section area ``A(x) = w·h(x)`` (m²), shape (n,)."""
        return self.width_m * self.h_m

    @property
    def inlet_area_m2(self) -> float:
        """Inlet area ``A0 = w·H0`` (m²)."""
        return self.width_m * self.inlet_height_m


@dataclass(frozen=True)
class FluidSolution:
    """Result of a fluid model on one channel.

    Attributes
    ----------
    x_m : (n,) array
        Stations (m), as in the channel.
    pressure_Pa : (n,) array
        Wall pressure (Pa, gauge) at the stations.
    flow_rate_m3_s : float
        Volume flow rate through the full width (m³/s).
    constriction_x_m, constriction_height_m : float
        Position (m) and gap (m) of the minimum area.
    separation_x_m : float or None
        Where the jet separates (m), interpolated between stations; None if it does not.
    pressure_drop_Pa : float
        The imposed ``p0 − ps`` (Pa).
    model : str
        Name of the model that produced the solution.
    extras : dict
        Model-specific scalars (documented by each model).
    wall_shear_lower_Pa, wall_shear_upper_Pa : (n,) arrays or None
        Wall shear stress exerted by the fluid on the deformable (lower) and the opposite
        (upper) wall (Pa), positive downstream; None for inviscid models.
    reattachment_x_m : float or None
        Where a separated flow reattaches (m); None if it does not (or the model cannot tell).
    flare_active : (n,) bool array or None
        Stations where a marching model met reversed flow (FLARE approximation active).
    """

    x_m: FloatArray
    pressure_Pa: FloatArray
    flow_rate_m3_s: float
    constriction_x_m: float
    constriction_height_m: float
    separation_x_m: float | None
    pressure_drop_Pa: float
    model: str
    extras: dict[str, float] = field(default_factory=dict)
    wall_shear_lower_Pa: FloatArray | None = None
    wall_shear_upper_Pa: FloatArray | None = None
    reattachment_x_m: float | None = None
    flare_active: NDArray[np.bool_] | None = None


@runtime_checkable
class FluidModel(Protocol):
    """What the coupling, continuation and the command line need from a fluid model.

    A model is a frozen dataclass of parameters; each method is pure (no state between calls).
    """

    @property
    def name(self) -> str:
        """Model name, recorded with results."""
        ...

    @property
    def jacobian_kind(self) -> JacobianKind:
        """How good :meth:`pressure_jacobian` is (see :data:`JacobianKind`)."""
        ...

    def solve(
        self, channel: Channel, pressure_drop_Pa: float, outlet_pressure_Pa: float = 0.0
    ) -> FluidSolution:
        """Wall pressure and flow rate for the imposed ``Δp = p0 − ps`` (Pa)."""
        ...

    def solve_flow_rate(
        self, channel: Channel, flow_rate_m3_s: float, outlet_pressure_Pa: float = 0.0
    ) -> FluidSolution:
        """Wall pressure and pressure drop for the imposed flow rate ``φ`` (m³/s)."""
        ...

    def pressure_jacobian(
        self, channel: Channel, pressure_drop_Pa: float, outlet_pressure_Pa: float = 0.0
    ) -> Jacobian:
        """``∂p_i/∂h_j`` (Pa/m), shape (n, n), at fixed Δp; its quality is ``jacobian_kind``."""
        ...


def check_constriction(channel: Channel, model: str) -> None:
    """Raise :class:`~airwayfsi.errors.GeometryError` if the channel's narrowest section is its
    first station and the inlet (reservoir) is no wider: with no constriction downstream of the
    inlet, a reduced model cannot impose a pressure drop through a jet (Bernoulli:
    ``c·Ac ≥ A0``; RNS/P: a diffuser recovers pressure, so ``Δp(Q)`` turns negative)."""
    i = int(np.argmin(channel.h_m))
    if i == 0 and channel.inlet_height_m <= channel.h_m[0]:
        raise GeometryError(
            f"the channel's narrowest section is its first station (x = {channel.x_m[0]:.6g} m, "
            f"h = {channel.h_m[0]:.6g} m): there is no constriction downstream of the inlet for "
            f"the {model} model's jet to leave from; start the profile upstream of the "
            "constriction")


def _central_differences(model: FluidModel, values: FloatArray, steps: FloatArray,
                         rebuild: Callable[[FloatArray], Channel],
                         pressure_drop_Pa: float, outlet_pressure_Pa: float) -> FloatArray:
    """``∂p_i/∂v_j`` (n, n) by central differences of the station values ``values`` (steps
    ``steps``), ``rebuild`` making the channel of perturbed values: one pair of solves per
    station."""
    n = values.size
    jac = np.empty((n, n))
    for j in range(n):
        vp, vm = values.copy(), values.copy()
        vp[j] += steps[j]
        vm[j] -= steps[j]
        pp = model.solve(rebuild(vp), pressure_drop_Pa, outlet_pressure_Pa).pressure_Pa
        pm = model.solve(rebuild(vm), pressure_drop_Pa, outlet_pressure_Pa).pressure_Pa
        jac[:, j] = (pp - pm) / (2 * steps[j])
    return jac


def finite_difference_jacobian(
    model: FluidModel, channel: Channel, pressure_drop_Pa: float,
    outlet_pressure_Pa: float = 0.0, relative_step: float = 1e-7,
) -> FloatArray:
    """``∂p_i/∂h_j`` (Pa/m) by central differences, one pair of fluid solves per station."""
    h = channel.h_m
    return _central_differences(model, h, relative_step * h, channel.with_gap,
                                pressure_drop_Pa, outlet_pressure_Pa)


def finite_difference_streamwise_jacobian(
    model: FluidModel, channel: Channel, pressure_drop_Pa: float,
    outlet_pressure_Pa: float = 0.0, relative_step: float = 1e-6,
) -> FloatArray:
    """``∂p_i/∂x_j`` (Pa/m) at fixed gaps, by central differences: the pressure's dependence on
    where the stations are, for walls whose stations move (one pair of solves per station;
    the step is ``relative_step`` of the shorter neighbouring interval, so the stations keep
    their order). The perturbed channels are built as the channel was, unchecked: the
    stations of an exact-geometry wall may fold back where the deformed surface overhangs
    (the soft in-vitro tube's rear flank at Δp ≈ 3 kPa), where their ``x`` decreases."""
    x = channel.x_m
    gaps = np.abs(np.diff(x))
    near = np.minimum(np.concatenate([[gaps[0]], gaps]), np.concatenate([gaps, [gaps[-1]]]))

    def moved(xs: FloatArray) -> Channel:
        return Channel.unchecked(xs, channel.h_m, channel.width_m, channel.inlet_height_m,
                                 channel.lower_wall_m)

    return _central_differences(model, x, relative_step * near, moved,
                                pressure_drop_Pa, outlet_pressure_Pa)


def exact_pressure_jacobian(fluid: FluidModel, channel: Channel, pressure_drop_Pa: float,
                            outlet_pressure_Pa: float = 0.0) -> Jacobian:
    """The model's Jacobian when it is exact, else central differences (for the callers that
    need the true Jacobian, e.g. the continuation corrector)."""
    if fluid.jacobian_kind == "approximate":
        return finite_difference_jacobian(fluid, channel, pressure_drop_Pa, outlet_pressure_Pa)
    return fluid.pressure_jacobian(channel, pressure_drop_Pa, outlet_pressure_Pa)
