r"""A hyperelastic solid enclosing an incompressible fluid: the deformed cavity's area is held.

The large-deformation counterpart of :class:`~airwayfsi.solid.cavity.FilledCavitySolid` (the
in-vitro tongue: a latex ring around its water core). The fluid's pressure :math:`\pi` (Pa)
is a follower pressure on the cavity boundary :math:`\Gamma_c` of the deformed solid, and the
area :math:`A(u)` enclosed by the deformed P2 boundary (:func:`~airwayfsi.solid.cavity.
polygon_area_p2`, exact for the quadratic curve) is the area the fluid was sealed with:

.. math::  R(u; \pi) = f_{int}(u) - f_{ext}(u) - \pi\, g(u) = 0 , \qquad
           A(u) = A_s ,

with ``g(u)`` the load of a unit follower pressure on :math:`\Gamma_c` (N/m per Pa). For each
trial :math:`\pi` the solid is solved by :meth:`HyperelasticSolid.solve` (warm-started from the
last state), and :math:`\pi` is found by Newton's method on the scalar equation
:math:`A(u(\pi)) = A_s` with the exact derivative

.. math::  \frac{dA}{d\pi} = \nabla_u A \cdot K^{-1} g , \qquad K = \partial R/\partial u ,

(the cavity's area compliance at the current state, m² per Pa; :math:`\nabla_u A` from
:func:`~airwayfsi.solid.cavity.polygon_area_p2_gradient`), kept as a chord slope across
iterations and solves while each iteration reduces the area error at least tenfold, and
replaced by the secant through the last two trials where that is reliable (their area
difference far above the inner solves' noise, within a factor 2 of the kept slope). Each
solve's first trial is the last pressure corrected to first order for the change of the other
loads (one back-substitution with the solid's last factorised tangent): on the thin ring's
nine-Δp sweep the solid solves per coupling iteration fall from 3.7 to 2.4 (asserted ≤ 2.5
in ``tests/test_invitro_shell_large.py``). The constraint then holds to ``area_rtol`` of
the sealed area, on the deformed geometry (the linear cavity holds the linearised area
change ``gᵀu``).

**Pre-pressure.** The fluid is sealed at ``pre_pressure_Pa`` (``p₀``): the solid is first
inflated freely by ``p₀`` on the cavity (:attr:`HyperelasticCavity.sealed`), and ``A_s`` is that
state's area. A result's :attr:`~airwayfsi.solid.SolidState.cavity_pressure_Pa` is
:math:`\pi - p_0`, as the linear cavity's multiplier.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy.sparse.linalg import splu

from ..errors import InputError, SolidSolveError
from .cavity import cavity_loop_dofs, polygon_area_p2, polygon_area_p2_gradient
from .hyperelastic import (
    HyperelasticLoads,
    HyperelasticResult,
    HyperelasticSolid,
    NewtonSettings,
    PressureLoad,
)

__all__ = ["CavityAreaError", "HyperelasticCavity"]


class CavityAreaError(SolidSolveError):
    """The cavity's pressure was not found: the area constraint was not met in the allowed
    iterations (the message gives the pressure and the area error)."""


class HyperelasticCavity:
    """A :class:`~airwayfsi.solid.hyperelastic.HyperelasticSolid` whose cavity holds an
    incompressible fluid (module docstring).

    Parameters
    ----------
    solid : HyperelasticSolid
        The solid (P2 displacement; its constraints must remove every rigid-body motion).
    cavity : str or sequence of str
        The boundaries enclosing the fluid (one closed curve).
    pre_pressure_Pa : float
        ``p₀`` (Pa, gauge), the pressure the fluid is sealed at.
    area_rtol : float
        The area constraint's tolerance, relative to the sealed area (the default 1e-10 is
        ten times the floor that the solid's Newton tolerance leaves, about 1e-11 measured on
        the in-vitro ring).
    max_iterations : int
        Newton iterations on the pressure per solve.
    load_steps : int
        Load steps of the free inflation by ``p₀``.

    Attributes
    ----------
    sealed : HyperelasticResult
        The solid inflated by ``p₀`` on the cavity (the reference state at rest when
        ``p₀ = 0``).
    area_rest_m2, area_sealed_m2 : float
        The cavity's area (m² per unit depth) at rest and as sealed.
    pressure_iterations : list of int
        Pressure iterations of each :meth:`solve`.

    Raises
    ------
    airwayfsi.errors.InputError
        Unknown cavity boundary, a cavity that is not one closed curve, or settings out of
        range.
    """

    def __init__(self, solid: HyperelasticSolid, cavity: str | Sequence[str],
                 pre_pressure_Pa: float = 0.0, area_rtol: float = 1e-10,
                 max_iterations: int = 20, load_steps: int = 1) -> None:
        if not 0.0 < area_rtol < 1e-3:
            raise InputError(f"area_rtol must be in (0, 1e-3), got {area_rtol!r}")
        if not (isinstance(max_iterations, int) and max_iterations >= 1):
            raise InputError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        self.solid = solid
        self.cavity = (cavity,) if isinstance(cavity, str) else tuple(cavity)
        try:
            facets = np.concatenate([solid._facets(n) for n in self.cavity])
            self._dx, self._dy = cavity_loop_dofs(solid.mesh, solid.basis_u, facets,
                                                  ", ".join(self.cavity))
        except (KeyError, ValueError) as err:
            raise InputError(f"cavity: {err}") from None
        self.pre_pressure_Pa = float(pre_pressure_Pa)
        self.area_rtol = float(area_rtol)
        self.max_iterations = int(max_iterations)
        self._free = np.setdiff1d(np.arange(solid.ndofs), solid.dirichlet_dofs)
        self._slope: float | None = None
        self.pressure_iterations: list[int] = []
        self.area_rest_m2 = self.area()
        self.sealed = (solid.solve(pressures=self._cavity_loads(self.pre_pressure_Pa),
                                   n_steps=load_steps)
                       if self.pre_pressure_Pa != 0.0
                       else HyperelasticResult(displacement=np.zeros(solid.ndofs_u),
                                               pressure=None if solid.ndofs == solid.ndofs_u
                                               else np.zeros(solid.ndofs - solid.ndofs_u)))
        self.area_sealed_m2 = self.area(self.sealed.displacement)

    # ------------------------------------------------------------------ geometry

    def _nodes(self, displacement: np.ndarray | None) -> np.ndarray:
        pts = np.asarray(self.solid.basis_u.doflocs[:, self._dx], dtype=float).copy()
        if displacement is not None:
            u = np.asarray(displacement)
            pts += np.vstack([u[self._dx], u[self._dy]])
        return pts

    def area(self, displacement: np.ndarray | None = None) -> float:
        """The area (m²) enclosed by the cavity's P2 boundary moved by ``displacement``
        (ndofs_u,) (at rest if None)."""
        return abs(polygon_area_p2(self._nodes(displacement)))

    def area_gradient(self, displacement: np.ndarray) -> np.ndarray:
        """``∂A/∂u`` (ndofs_u,) of :meth:`area` at ``displacement`` (m² per m)."""
        pts = self._nodes(displacement)
        g = np.sign(polygon_area_p2(pts)) * polygon_area_p2_gradient(pts)
        out = np.zeros(self.solid.ndofs_u)
        np.add.at(out, self._dx, g[0])
        np.add.at(out, self._dy, g[1])
        return out

    def _cavity_loads(self, pressure_Pa: float) -> tuple[PressureLoad, ...]:
        return tuple(PressureLoad(name, pressure_Pa, True) for name in self.cavity)

    def area_compliance(self, state: HyperelasticResult) -> float:
        """``dA/dπ = ∇A · K⁻¹ g`` (m² per Pa) at an equilibrium (module docstring)."""
        solid = self.solid
        K = solid.tangent(state, state.loads)
        unit = HyperelasticLoads(pressures=self._cavity_loads(1.0))
        g = solid.residual(state, HyperelasticLoads()) - solid.residual(state, unit)
        free = self._free
        du = np.zeros(solid.ndofs)
        du[free] = splu(K[free][:, free].tocsc()).solve(g[free])
        return float(self.area_gradient(state.displacement) @ du[: solid.ndofs_u])

    def _predict(self, state: HyperelasticResult, pressures: Sequence[PressureLoad],
                 pi: float, target: float) -> float:
        """The first trial pressure for new ``pressures``: ``π`` corrected to first order,
        ``π − (A(u) − A_s + ∇A·K⁻¹Δf)/(dA/dπ)`` with ``Δf`` the change of the load at the
        state (the new pressures against the state's own loads), ``K`` the solid's last
        factorised tangent and ``dA/dπ`` the kept area compliance (the pressure's Newton
        step in one back-substitution); ``π`` unchanged before both exist."""
        solid = self.solid
        chord = solid._chord_lu
        if self._slope is None or chord is None:
            return pi
        trial = HyperelasticLoads(pressures=(*pressures, *self._cavity_loads(pi)))
        df = solid.residual(state, state.loads) - solid.residual(state, trial)
        free = self._free
        du = np.zeros(solid.ndofs)
        du[free] = chord[0].solve(df[free])
        change = float(self.area_gradient(state.displacement) @ du[: solid.ndofs_u])
        return pi - (self.area(state.displacement) - target + change) / self._slope

    # ------------------------------------------------------------------ solving

    def solve(self, pressures: Sequence[PressureLoad] = (),
              initial: HyperelasticResult | None = None, n_steps: int = 1,
              newton: NewtonSettings | None = None) -> HyperelasticResult:
        """The equilibrium under ``pressures`` (besides the fluid's) with the cavity's area
        held: a :class:`HyperelasticResult` whose ``loads`` include the fluid's pressure on
        the cavity and whose ``cavity_pressure_Pa`` is ``π − p₀`` (Pa).

        ``initial`` (an equilibrium of this cavity) is the start, its pressure the first
        trial; default: :attr:`sealed`.

        Raises
        ------
        CavityAreaError
            The area constraint is not met in ``max_iterations`` pressure iterations.
        airwayfsi.errors.SolidSolveError
            A solid solve fails (:meth:`HyperelasticSolid.solve`).
        """
        state = self.sealed if initial is None else initial
        p0 = self.pre_pressure_Pa
        target = self.area_sealed_m2
        pi = self._predict(state, pressures, p0 + float(state.cavity_pressure_Pa or 0.0),
                           target)
        steps = n_steps
        last_error: float | None = None
        last_pi = pi
        tried, error = pi, float("nan")
        for k in range(1, self.max_iterations + 1):
            tried = pi
            res = self.solid.solve(pressures=(*pressures, *self._cavity_loads(pi)),
                                   initial=state, n_steps=steps, newton=newton)
            steps = 1
            error = self.area(res.displacement) - target
            if abs(error) <= self.area_rtol * target:
                self.pressure_iterations.append(k)
                return replace(res, cavity_pressure_Pa=pi - p0)
            secant = None
            if (self._slope is not None and last_error is not None and pi != last_pi
                    and abs(error - last_error) > 1e3 * self.area_rtol * target):
                # the secant through the last two trials, where their area difference is
                # well above the inner solves' noise and the slope is near the kept one: the
                # chord slope of an earlier state converges linearly (the thin ring: by 0.03
                # an iteration), the secant superlinearly
                secant = (error - last_error) / (pi - last_pi)
                if not 0.5 * self._slope < secant < 2.0 * self._slope:
                    secant = None
            if secant is not None:
                self._slope = secant
            elif self._slope is None or (last_error is not None
                                         and abs(error) > 0.1 * abs(last_error)):
                self._slope = self.area_compliance(res)
                if not self._slope > 0.0:
                    raise CavityAreaError(
                        f"the cavity's area compliance dA/dπ = {self._slope:.3e} m²/Pa at "
                        f"π = {pi:.6g} Pa is not positive: the ring is unstable (buckled)")
            last_error, last_pi = error, pi
            pi -= error / self._slope
            state = res
        raise CavityAreaError(
            f"the cavity's pressure was not found in {self.max_iterations} iterations: at "
            f"π = {tried:.6g} Pa the area is {error / target:+.3e} of the sealed area "
            f"{target:.6e} m² (tolerance {self.area_rtol:.1e})")
