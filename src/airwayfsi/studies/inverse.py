r"""Inverse problem: the tissue's Young's modulus from an observed deformed contour.

Given points ``y_j`` (2, m) observed on the deformed wetted surface (an in-vitro photograph,
an asleep segmentation against the awake one), the modulus minimises the misfit

.. math::  S(E) = \sum_j d_j(E)^2 , \qquad d_j(E) = \operatorname{dist}(y_j, \Gamma(E)) ,

the signed distance (positive on the airway's side) of each point to the model's deformed
wetted surface ``Γ(E)`` at the configured Δp (the polyline through the moved fluid stations
of an exact-geometry wall). The unknown is ``θ = ln E``; Gauss–Newton steps
``θ ← θ − (Jᵀd)/(JᵀJ)``, with ``J = ∂d/∂θ`` by a central difference (two coupled solves), are
halved until ``S`` decreases, and stop when the step is below ``tolerance``.

A linear solid is built and factorised once: its displacement is ∝ 1/E at fixed ν, so each E
rescales the wall's response (exact); a large-deformation solid is rebuilt for each E.

The uncertainty is the linearised one: ``σ² = S/(m − 1)`` (the noise variance estimated from
the misfit), ``var θ = σ² / (JᵀJ)``, and the interval ``E·exp(±z σ_θ)`` (``z = 1.96``: 95 %).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from .._types import FloatArray
from ..cases import build_case
from ..cases.base import coupling_settings
from ..config import Config, with_overrides
from ..coupling import DeformedInterface, Wall, solve_coupled
from ..errors import ConfigError, InverseError
from ..fluid.base import FluidSolution
from ..geometry.polygon import signed_distances


@dataclass(frozen=True)
class ModulusEstimate:
    """A Young's modulus estimated from an observed contour.

    Attributes
    ----------
    youngs_modulus_Pa : float
        The estimate (Pa).
    interval_Pa : (float, float)
        Its confidence interval (Pa), at ``confidence``.
    confidence : float
        Of the interval (0.95).
    residual_rms_m : float
        Root mean square of the signed distances at the estimate (m).
    points : int
        Observed points used.
    iterations : int
        Gauss–Newton iterations.
    solves : int
        Coupled steady states computed.
    history_Pa : list of float
        The iterates of E (Pa).
    """

    youngs_modulus_Pa: float
    interval_Pa: tuple[float, float]
    confidence: float
    residual_rms_m: float
    points: int
    iterations: int
    solves: int
    history_Pa: list[float] = field(default_factory=list)


def contour_distances(surface_m: FloatArray, points_m: FloatArray, side: float) -> FloatArray:
    """Signed distances (m) of ``points_m`` (2, m) to the polyline ``surface_m`` (2, n):
    positive on the ``side`` (+1 left, −1 right of the polyline's direction)."""
    return signed_distances(points_m, surface_m, side)[0]


def deformed_surface(config: Config, youngs_modulus_Pa: float
                     ) -> tuple[FloatArray, FloatArray, float]:
    """The deformed wetted surface (2, n) (m) of ``config`` with the modulus replaced (the
    moved fluid stations at the configured Δp), the same at rest, and the side (+1/−1) of its
    direction on which the airway lies."""
    case = build_case(with_overrides(config, {"material.youngs_modulus_Pa": youngs_modulus_Pa}))
    wall = case.wall
    if not isinstance(wall, DeformedInterface):
        raise ConfigError("the modulus estimate needs wall.geometry = 'exact' (the deformed "
                          "surface itself)")
    sol = case.solve()
    moved, side = _airway_side(wall, sol.state_m)
    rest = wall.interface(np.zeros(wall.state_size))[0]
    return moved, np.asarray(rest), side


def _airway_side(wall: DeformedInterface, state: FloatArray) -> tuple[FloatArray, float]:
    """The moved stations (2, n) of ``state`` and the side (+1 left, −1 right) of their
    direction on which the airway lies."""
    moved, across = wall.interface(state)
    tangent = moved[:, 1] - moved[:, 0]
    to_gap = across[:, 0] - moved[:, 0]
    side = 1.0 if tangent[0] * to_gap[1] - tangent[1] * to_gap[0] > 0 else -1.0
    return np.asarray(moved), side


class _ScaledWall:
    """A linear-solid wall whose modulus is multiplied by ``1/factor``: its response (and
    response Jacobian) times ``factor``, everything else the wall's own. Exact for a linear
    solid at fixed ν, whose displacement is ∝ 1/E."""

    def __init__(self, wall: Wall, factor: float) -> None:
        self._wall = wall
        self._factor = factor

    def __getattr__(self, name: str) -> Any:
        return getattr(self._wall, name)

    def response(self, fluid: FluidSolution, state: FloatArray) -> FloatArray:
        return self._factor * np.asarray(self._wall.response(fluid, state))

    def response_jacobian(self, *args: Any, **kwargs: Any) -> FloatArray | None:
        jac = self._wall.response_jacobian(*args, **kwargs)
        return None if jac is None else self._factor * np.asarray(jac)


def _surface_model(config: Config) -> Callable[[float], tuple[FloatArray, float]]:
    """``E ↦ (deformed surface (2, n), airway side)``. A linear solid is built, meshed and
    factorised once and its response rescaled by ``E_config/E``; a large-deformation solid is
    rebuilt for every E (its response is not ∝ 1/E)."""
    if config.material.model != "linear":
        def rebuilt(e: float) -> tuple[FloatArray, float]:
            surface, _, side = deformed_surface(config, e)
            return surface, side
        return rebuilt
    case = build_case(config)
    wall = case.wall
    if not isinstance(wall, DeformedInterface):
        raise ConfigError("the modulus estimate needs wall.geometry = 'exact' (the deformed "
                          "surface itself)")
    if config.coupling.strategy == "newton":
        case.ensure_compliance()
    e_ref = config.material.youngs_modulus_Pa
    settings = coupling_settings(config.coupling)

    def scaled(e: float) -> tuple[FloatArray, float]:
        sol = solve_coupled(cast(Wall, _ScaledWall(wall, e_ref / e)), case.fluid,
                            config.fluid.pressure_drop_Pa, config.fluid.outlet_pressure_Pa,
                            settings, case.relaxation())
        return _airway_side(wall, sol.state_m)
    return scaled


def estimate_modulus(config: Config, observed_m: FloatArray, initial_Pa: float | None = None,
                     tolerance: float = 1e-6, max_iterations: int = 30,
                     confidence: float = 0.95, relative_step: float = 1e-3,
                     progress: Callable[[float, float], None] | None = None
                     ) -> ModulusEstimate:
    """The Young's modulus (Pa) that makes the model's deformed wetted surface pass through the
    observed points ``observed_m`` (2, m), at the configured Δp (module docstring).

    ``initial_Pa`` defaults to the configured modulus; ``progress(E, rms)`` is called after each
    iteration.

    Raises
    ------
    InverseError
        The misfit could not be reduced, or ``max_iterations`` was reached.
    ConfigError
        A wall that is not an exact-geometry wall.
    ValueError
        Points that are not (2, m) with m ≥ 2, or settings out of range.
    """
    from scipy.stats import norm

    pts = np.asarray(observed_m, dtype=float)
    if pts.ndim != 2 or pts.shape[0] != 2 or pts.shape[1] < 2:
        raise ValueError(f"observed points must be (2, m) with m >= 2, got {pts.shape}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    theta = float(np.log(initial_Pa if initial_Pa is not None
                         else config.material.youngs_modulus_Pa))
    solves = 0
    model = _surface_model(config)

    def residual(t: float) -> FloatArray:
        nonlocal solves
        solves += 1
        surface, side = model(float(np.exp(t)))
        return contour_distances(surface, pts, side)

    def jacobian(t: float) -> FloatArray:
        h = relative_step
        return (residual(t + h) - residual(t - h)) / (2 * h)

    r = residual(theta)
    s = float(r @ r)
    history = [float(np.exp(theta))]
    j = jacobian(theta)
    for it in range(1, max_iterations + 1):
        jj = float(j @ j)
        if jj == 0.0:
            raise InverseError("the observed points do not depend on the modulus (the wall "
                               "does not move near them)")
        step = -float(j @ r) / jj
        for _ in range(30):
            r_new = residual(theta + step)
            s_new = float(r_new @ r_new)
            if s_new <= s:
                break
            step *= 0.5
        else:
            raise InverseError(f"the misfit does not decrease from E = {np.exp(theta):.6g} Pa "
                               f"(rms {np.sqrt(s / r.size):.3g} m)")
        theta, r, s = theta + step, r_new, s_new
        history.append(float(np.exp(theta)))
        if progress:
            progress(float(np.exp(theta)), float(np.sqrt(s / r.size)))
        if abs(step) < tolerance:
            j = jacobian(theta)
            sigma2 = s / max(r.size - 1, 1)
            sd = float(np.sqrt(sigma2 / float(j @ j)))
            z = float(norm.ppf(0.5 + 0.5 * confidence))
            e = float(np.exp(theta))
            return ModulusEstimate(e, (e * float(np.exp(-z * sd)), e * float(np.exp(z * sd))),
                                   confidence, float(np.sqrt(s / r.size)), int(r.size), it,
                                   solves, history)
        j = jacobian(theta)
    raise InverseError(f"the modulus estimate did not converge in {max_iterations} iterations "
                       f"(last E = {np.exp(theta):.6g} Pa, step {abs(step):.3g} in ln E)")
