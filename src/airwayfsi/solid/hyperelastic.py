r"""Hyperelastic plane-strain solid: large deformations, total Lagrangian, SI units.

Kinematics
----------
The reference configuration is the mesh (coordinates :math:`X` in m). The displacement
:math:`u(X)` (m) gives the deformation gradient :math:`F = I + \nabla_X u`, a 2×2 field; in
plane strain :math:`F_{33} = 1`, and every invariant is that of the 3D tensor
:math:`\mathrm{diag}(F, 1)`:

.. math::

    I_1 = F:F + 1, \qquad I_2 = \tfrac12\,(I_1^2 - C:C - 1), \qquad J = \det F ,

with :math:`C = F^T F` (2×2), and the isochoric invariants
:math:`\bar I_1 = J^{-2/3} I_1`, :math:`\bar I_2 = J^{-4/3} I_2`.

Materials
---------
Each law is an energy density split into a part :math:`W_d(F)` and a volumetric constraint
:math:`g(F)` (both dimensionless arguments; :math:`W` in Pa = J/m³):

``"neo-hookean"``
    :math:`W_d = \tfrac{\mu}{2}(\bar I_1 - 3) + \tfrac{\mu}{3}(J-1)^2`, :math:`g = J - 1`;
``"mooney-rivlin"``
    :math:`W_d = C_{10}(\bar I_1 - 3) + C_{01}(\bar I_2 - 3) + \tfrac{\mu}{3}(J-1)^2`,
    :math:`g = J - 1`, with :math:`C_{10} + C_{01} = \mu/2` and
    :math:`C_{01} = f\,\mu/2` (``mooney_rivlin_fraction`` :math:`f`, default
    :data:`DEFAULT_MOONEY_RIVLIN_FRACTION`; :math:`f = 0` is the neo-Hookean law);
``"svk"``
    St Venant–Kirchhoff, :math:`W_d = \mu\,E:E`, :math:`g = \mathrm{tr}\,E`, with the Green–
    Lagrange strain :math:`E = \tfrac12(C - I)` (so :math:`S = \lambda\,\mathrm{tr}(E)\,I +
    2\mu E`).

The material parameters come from Young's modulus and Poisson's ratio:
:math:`\mu = E/(2(1+\nu))`, :math:`\lambda = E\nu/((1+\nu)(1-2\nu))` and the bulk modulus
:math:`\kappa = E/(3(1-2\nu)) = \lambda + 2\mu/3`.

The total energy is :math:`W = W_d + \tfrac{\lambda}{2} g^2`. For neo-Hookean and
Mooney–Rivlin that is :math:`W_{iso}(\bar I_1, \bar I_2) + \tfrac{\kappa}{2}(J-1)^2`, the
standard nearly incompressible law: the :math:`\kappa/2\,(J-1)^2` volumetric energy is carried
as :math:`\tfrac{\mu}{3}(J-1)^2` (in :math:`W_d`) plus :math:`\tfrac{\lambda}{2}(J-1)^2` (the
mixed part below). The split is chosen so that, linearised about :math:`F = I`, the discrete
equations are *exactly* those of :class:`~airwayfsi.solid.linear.LinearElasticSolid` with the
same element: :math:`W_d \to \mu\,\varepsilon:\varepsilon` and :math:`g \to \nabla\cdot u`.

Mixed u–p formulation (``element="taylor-hood"``, P2/P1)
--------------------------------------------------------
The pressure :math:`p` (Pa, positive in compression, like the linear solid's
:math:`p = -\lambda\,\nabla\cdot u`) is an independent field; the perturbed Lagrangian is

.. math::

    \Pi(u, p) = \int_{\Omega_0} W_d(F) - p\,g(F) - \frac{p^2}{2\lambda}\,dX
                - \Pi_{ext}(u) ,

and its stationarity, the equations solved, is

.. math::

    \int (P_d - p\,G) : \nabla v\,dX &= \ell(v; u), \\
    -\int q\,\bigl(g + p/\lambda\bigr)\,dX &= 0 ,

with :math:`P_d = \partial W_d/\partial F` and :math:`G = \partial g/\partial F` (for
:math:`g = J-1`, :math:`G = J F^{-T}`). So :math:`p = -\lambda g` weakly: for neo-Hookean,
:math:`p = -\lambda(J-1)`, and the 3D mean Cauchy pressure :math:`-\mathrm{tr}\,\sigma/3 =
-\kappa(J-1)` is :math:`(\kappa/\lambda)\,p` (equal as :math:`\nu \to 1/2`). The system stays
accurate as :math:`\nu \to 1/2` (no volumetric locking).

Displacement-only formulation (``element="p2"``)
------------------------------------------------
:math:`\int P : \nabla v\,dX = \ell(v; u)` with :math:`P = P_d + \lambda g G`; it locks as
:math:`\nu \to 1/2` and is refused for :math:`\nu \ge 0.49` (:data:`P2_MAX_POISSON`).

Loads
-----
:math:`\ell(v; u)` is the virtual work of

* a dead nodal load vector (as :meth:`LinearElasticSolid.solve` takes, N/m);
* a body force :math:`b` per reference volume (N/m³; gravity: :math:`b = \rho_0 g`);
* pressures :math:`p_b` (Pa, positive into the solid) on named boundaries
  (:class:`PressureLoad`), either *follower* — the traction :math:`-p_b\,n\,da` on the deformed
  surface, :math:`\int_{\Gamma_0} -p_b\,J F^{-T} N\cdot v\,dA` — or *dead*,
  :math:`\int_{\Gamma_0} -p_b\,N\cdot v\,dA`. :math:`p_b` is a constant, a function of the
  reference coordinates, nodal values along the boundary or values at stations in ``x``; it
  is attached to material points (it does not depend on where they move).

Stability
---------
:meth:`HyperelasticSolid.tangent_spectrum` gives the eigenvalues nearest zero of the tangent
with the pressure eliminated (Schur complement), and their number below zero (the inertia of a
symmetric LDLᵀ); :mod:`airwayfsi.solid.buckling` follows them along a load path to the
critical load. Point supports (``point_rollers``) remove a free body's rigid-body modes.

Solution
--------
Newton's method with the consistent tangent — material and geometric stiffness, and for
follower pressures the load stiffness, minus the derivative of the load
:math:`\int -p_b\,\mathrm{cof}(\nabla\delta u)\,N\cdot v\,dA` — assembled with scikit-fem
forms on the current state; the linear systems are symmetrically equilibrated and
LU-factorised (SuperLU) as in :class:`LinearElasticSolid`. A backtracking line search on the
natural residual norm (:class:`NewtonSettings`) rejects steps that invert an element; the
load is applied in steps, a step that fails is halved (up to ``max_halvings`` times). A step
is accepted only when the relative residual *and* the Newton correction at the accepted state
are below their tolerances; otherwise :class:`~airwayfsi.errors.LoadStepError` or
:class:`~airwayfsi.errors.InvertedElementError` is raised, never an unconverged state. The
stress is evaluated from :math:`\nabla u` without cancellation, so the residual reaches
round-off at any strain. Pure: no files, no printing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Literal, get_args

import numpy as np
import scipy.sparse as sp
import skfem
from scipy.sparse.linalg import LinearOperator, SuperLU, eigsh, splu
from skfem.helpers import ddot, dot, grad

from ..errors import InputError, InvertedElementError, LoadStepError, SolveError
from ._cell_assembly import CellAssembly, FacetAssembly
from .base import PressureFunction, Solid, SolidState
from .linear import (
    FACET_INTORDER,
    ElasticMaterial,
    RoundoffIsoparametricMapping,
    accurate_solution,
    hat_weights,
    lame_parameters,
)

__all__ = [
    "DEFAULT_MOONEY_RIVLIN_FRACTION",
    "HyperelasticElement",
    "HyperelasticLoads",
    "HyperelasticMaterial",
    "HyperelasticModel",
    "HyperelasticResult",
    "HyperelasticSolid",
    "NewtonSettings",
    "P2_MAX_POISSON",
    "PressureLoad",
    "TangentSpectrum",
    "cauchy_stress",
    "first_piola_stress",
    "material_tangent",
    "plane_strain_invariants",
    "strain_energy",
]

HyperelasticModel = Literal["neo-hookean", "mooney-rivlin", "svk"]
HyperelasticElement = Literal["taylor-hood", "p2"]

#: Default ``C01 / (C10 + C01)`` of the Mooney–Rivlin law: ``C10 = 0.8 μ/2``, ``C01 = 0.2 μ/2``.
#: A modelling default (soft-tissue fits are dominated by ``C10``), not a measured value.
DEFAULT_MOONEY_RIVLIN_FRACTION = 0.2

#: Largest Poisson's ratio accepted by the displacement-only element (it locks beyond).
P2_MAX_POISSON = 0.49


# --------------------------------------------------------------------------- material


@dataclass(frozen=True)
class HyperelasticMaterial:
    """An isotropic hyperelastic material (see the module docstring for the laws).

    Parameters
    ----------
    model
        ``"neo-hookean"``, ``"mooney-rivlin"`` or ``"svk"``.
    youngs_modulus_Pa
        Small-strain Young's modulus ``E`` (Pa), ``E > 0``.
    poisson_ratio
        Small-strain Poisson's ratio ``nu`` (-), ``-1 < nu < 0.5``.
    mooney_rivlin_fraction
        ``C01 / (C10 + C01)`` (-), in ``[0, 1]``; used by ``"mooney-rivlin"`` only.

    Raises
    ------
    airwayfsi.errors.InputError
        If a field is outside its allowed range (the message names the field).
    """

    model: HyperelasticModel
    youngs_modulus_Pa: float
    poisson_ratio: float
    mooney_rivlin_fraction: float = DEFAULT_MOONEY_RIVLIN_FRACTION

    def __post_init__(self) -> None:
        if self.model not in get_args(HyperelasticModel):
            raise InputError(f"model must be one of {get_args(HyperelasticModel)}, "
                             f"got {self.model!r}")
        E, nu, f = self.youngs_modulus_Pa, self.poisson_ratio, self.mooney_rivlin_fraction
        if not (isinstance(E, int | float) and math.isfinite(E) and E > 0.0):
            raise InputError(f"youngs_modulus_Pa must be finite and > 0 (Pa), got {E!r}")
        if not (isinstance(nu, int | float) and math.isfinite(nu) and -1.0 < nu < 0.5):
            raise InputError(
                f"poisson_ratio must satisfy -1 < poisson_ratio < 0.5, got {nu!r}")
        if not (isinstance(f, int | float) and 0.0 <= f <= 1.0):
            raise InputError(
                f"mooney_rivlin_fraction must satisfy 0 <= mooney_rivlin_fraction <= 1, "
                f"got {f!r}")

    @classmethod
    def from_shear_modulus(cls, model: HyperelasticModel, shear_modulus_Pa: float,
                           poisson_ratio: float, **kwargs: float) -> HyperelasticMaterial:
        """The material of shear modulus ``mu`` (Pa): ``E = 2 mu (1 + nu)``."""
        if not (math.isfinite(shear_modulus_Pa) and shear_modulus_Pa > 0.0):
            raise InputError(
                f"shear_modulus_Pa must be finite and > 0 (Pa), got {shear_modulus_Pa!r}")
        E = 2.0 * shear_modulus_Pa * (1.0 + poisson_ratio)
        return cls(model, E, poisson_ratio, **kwargs)

    @property
    def shear_modulus_Pa(self) -> float:
        """Shear modulus ``mu = E / (2 (1 + nu))`` (Pa)."""
        return lame_parameters(self.youngs_modulus_Pa, self.poisson_ratio)[1]

    @property
    def lame_lambda_Pa(self) -> float:
        """First Lamé parameter ``lambda = E nu / ((1 + nu)(1 − 2 nu))`` (Pa)."""
        return lame_parameters(self.youngs_modulus_Pa, self.poisson_ratio)[0]

    @property
    def bulk_modulus_Pa(self) -> float:
        """Bulk modulus ``kappa = E / (3 (1 − 2 nu)) = lambda + 2 mu / 3`` (Pa)."""
        return self.youngs_modulus_Pa / (3.0 * (1.0 - 2.0 * self.poisson_ratio))

    @property
    def c10_Pa(self) -> float:
        """``C10`` (Pa) of the isochoric part (``mu/2`` for neo-Hookean, 0 for SVK)."""
        if self.model == "svk":
            return 0.0
        f = self.mooney_rivlin_fraction if self.model == "mooney-rivlin" else 0.0
        return 0.5 * self.shear_modulus_Pa * (1.0 - f)

    @property
    def c01_Pa(self) -> float:
        """``C01`` (Pa) of the isochoric part (0 unless Mooney–Rivlin)."""
        if self.model != "mooney-rivlin":
            return 0.0
        return 0.5 * self.shear_modulus_Pa * self.mooney_rivlin_fraction

    @property
    def elastic(self) -> ElasticMaterial:
        """The linear elastic material it reduces to at small strain."""
        return ElasticMaterial(self.youngs_modulus_Pa, self.poisson_ratio)


# --------------------------------------------------------------------------- kinematics

_EYE = np.eye(2)
_II = np.einsum("ik,jl->ijkl", _EYE, _EYE)  # d F_ij / d F_kl
_EPS = np.array([[0.0, 1.0], [-1.0, 0.0]])
_D2J = np.einsum("ik,jl->ijkl", _EPS, _EPS)  # d cof(F)_ij / d F_kl (2D: constant)


def _expand(t: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """A constant tensor ``t`` broadcast over trailing point dimensions ``shape``."""
    return t.reshape(t.shape + (1,) * len(shape))


def cofactor(F: np.ndarray) -> np.ndarray:
    """``cof F = J F^{-T}`` of 2×2 fields, shape ``(2, 2, ...)`` (linear in ``F`` in 2D)."""
    return np.array([[F[1, 1], -F[1, 0]], [-F[0, 1], F[0, 0]]])


def plane_strain_invariants(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(I1, I2, J)`` of ``diag(F, 1)`` for in-plane deformation gradients ``F (2, 2, ...)``."""
    C = np.einsum("ki...,kj...->ij...", F, F)
    I1 = np.einsum("ii...->...", C) + 1.0
    CC = np.einsum("ij...,ij...->...", C, C) + 1.0
    J = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
    return I1, 0.5 * (I1**2 - CC), J


def _invariant_gradients(F: np.ndarray, I1: np.ndarray) -> np.ndarray:
    """``d(I1, I2, J)/dF``, shape ``(3, 2, 2, ...)``."""
    FC = np.einsum("ik...,kj...->ij...", F, np.einsum("ki...,kj...->ij...", F, F))
    return np.array([2.0 * F, 2.0 * (I1 * F - FC), cofactor(F)])


def _invariant_hessians(F: np.ndarray, I1: np.ndarray) -> np.ndarray:
    """``d²(I1, I2, J)/dF dF``, shape ``(3, 2, 2, 2, 2, ...)``."""
    pts = F.shape[2:]
    II = _expand(_II, pts)
    C = np.einsum("ki...,kj...->ij...", F, F)
    B = np.einsum("ik...,jk...->ij...", F, F)
    d2I2 = (4.0 * np.einsum("ij...,kl...->ijkl...", F, F) + 2.0 * I1 * II
            - 2.0 * np.einsum("ik,lj...->ijkl...", _EYE, C)
            - 2.0 * np.einsum("il...,kj...->ijkl...", F, F)
            - 2.0 * np.einsum("ik...,jl->ijkl...", B, _EYE))
    return np.array([2.0 * np.broadcast_to(II, d2I2.shape), d2I2,
                     np.broadcast_to(_expand(_D2J, pts), d2I2.shape)])


# --------------------------------------------------------------------------- laws
#
# The stress and the energy are written in terms of the displacement gradient H = F − I
# (strain-like quantities b = B − I, J − 1 = tr H + det H, expm1/log1p for J^{-2/3} − 1), so
# that no O(1) terms cancel: an SI-unit problem at strains of 1e-6 keeps its residual at
# round-off. The tangent, which only steers Newton, is the chain rule through (I1, I2, J).


def _invariant_derivatives(material: HyperelasticMaterial, I1: np.ndarray, I2: np.ndarray,
                           J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First (3, ...) and second (3, 3, ...) derivatives of ``W_d`` in ``(I1, I2, J)``.

    Mooney–Rivlin (neo-Hookean for ``C01 = 0``):
    ``W_d = C10 (J^{-2/3} I1 − 3) + C01 (J^{-4/3} I2 − 3) + mu/3 (J − 1)²``; SVK:
    ``W_d = mu E:E = mu/4 (I1² − 2 I2 − 2 I1 + 3)``.
    """
    mu = material.shear_modulus_Pa
    zero = np.zeros_like(J)
    if material.model == "svk":
        dW = np.array([0.5 * mu * (I1 - 1.0), zero - 0.5 * mu, zero])
        d2W = np.array([[zero + 0.5 * mu, zero, zero], [zero, zero, zero], [zero, zero, zero]])
        return dW, d2W
    c10, c01 = material.c10_Pa, material.c01_Pa
    j23, j43 = J ** (-2.0 / 3.0), J ** (-4.0 / 3.0)
    dW = np.array([c10 * j23 + zero, c01 * j43 + zero,
                   -2.0 / 3.0 * c10 * j23 / J * I1 - 4.0 / 3.0 * c01 * j43 / J * I2
                   + 2.0 * mu / 3.0 * (J - 1.0)])
    w1j = -2.0 / 3.0 * c10 * j23 / J
    w2j = -4.0 / 3.0 * c01 * j43 / J
    wjj = (10.0 / 9.0 * c10 * j23 * I1 + 28.0 / 9.0 * c01 * j43 * I2) / J**2 + 2.0 * mu / 3.0
    d2W = np.array([[zero, zero, w1j], [zero, zero, w2j], [w1j, w2j, wjj]])
    return dW, d2W


def _constraint_derivatives(model: str, J: np.ndarray) -> np.ndarray:
    """First derivatives (3, ...) of ``g`` in ``(I1, I2, J)`` (the second ones vanish):
    ``g = J − 1``, or ``g = tr E = (I1 − 3)/2`` for SVK."""
    zero = np.zeros_like(J)
    if model == "svk":
        return np.array([zero + 0.5, zero, zero])
    return np.array([zero, zero, zero + 1.0])


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ik...,kj...->ij...", a, b)


def _det_minus_one(H: np.ndarray) -> np.ndarray:
    """``det(I + H) − 1 = tr H + det H`` without cancellation."""
    return np.asarray(H[0, 0] + H[1, 1] + H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0])


def _transpose(a: np.ndarray) -> np.ndarray:
    return np.swapaxes(a, 0, 1)


def _stored(material: HyperelasticMaterial, H: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(W_d, P_d, g, G)`` at displacement gradients ``H (2, 2, ...)`` (``det F > 0``)."""
    mu = material.shear_modulus_Pa
    eye = _expand(_EYE, H.shape[2:])
    F = eye + H
    Jm1 = _det_minus_one(H)
    if material.model == "svk":
        E = 0.5 * (H + _transpose(H) + _matmul(_transpose(H), H))
        trE = E[0, 0] + E[1, 1]
        return (mu * np.einsum("ij...,ij...->...", E, E), 2.0 * mu * _matmul(F, E), trE, F)
    c10, c01 = material.c10_Pa, material.c01_Pa
    cof = cofactor(F)
    log_J = np.log1p(Jm1)
    j23m1, j43m1 = np.expm1(-2.0 / 3.0 * log_J), np.expm1(-4.0 / 3.0 * log_J)
    j23, j43 = 1.0 + j23m1, 1.0 + j43m1
    b = H + _transpose(H) + _matmul(H, _transpose(H))  # B − I (in-plane; B33 − 1 = 0)
    beta = b[0, 0] + b[1, 1]  # I1 − 3
    bb = _matmul(b, b)
    tr_bb = bb[0, 0] + bb[1, 1]
    i2m3 = 2.0 * beta + 0.5 * (beta**2 - tr_bb)  # I2 − 3
    W = (c10 * (3.0 * j23m1 + j23 * beta) + c01 * (3.0 * j43m1 + j43 * i2m3)
         + mu / 3.0 * Jm1**2)
    F_inv_T = cof / (1.0 + Jm1)
    dev_b = b - beta / 3.0 * eye  # dev(B), in-plane block
    dev_2 = (1.0 + beta) * b - bb - (beta + beta**2 - tr_bb) / 3.0 * eye  # dev(I1 B − B²)
    P = (2.0 * c10 * j23 * _matmul(dev_b, F_inv_T) + 2.0 * c01 * j43 * _matmul(dev_2, F_inv_T)
         + 2.0 * mu / 3.0 * Jm1 * cof)
    return W, P, Jm1, cof


@dataclass(frozen=True)
class _Constitutive:
    """Stress and tangent at points: ``P`` (2, 2, ...), ``A`` (2, 2, 2, 2, ...) or ``None``,
    the constraint ``g`` (...) and its gradient ``G`` (2, 2, ...), energy ``W`` (...)."""

    W: np.ndarray
    P: np.ndarray
    A: np.ndarray | None
    g: np.ndarray
    G: np.ndarray


def _constitutive(material: HyperelasticMaterial, H: np.ndarray, p: np.ndarray | None,
                  tangent: bool) -> _Constitutive:
    """Energy, first Piola stress and (if ``tangent``) ``dP/dF`` at displacement gradients
    ``H = F − I (2, 2, ...)`` with ``det F > 0``: mixed with the pressure ``p`` (Pa, positive
    in compression) or, for ``p=None``, displacement-only (``p = −λ g`` eliminated)."""
    W, P, g, G = _stored(material, H)
    lam = material.lame_lambda_Pa
    s = (lam * g) if p is None else -np.asarray(p)  # the multiplier of G: P = P_d + s G
    A = None
    if tangent:
        F = _expand(_EYE, H.shape[2:]) + H
        I1, I2, J = plane_strain_invariants(F)
        dW, d2W = _invariant_derivatives(material, I1, I2, J)
        dg = _constraint_derivatives(material.model, J)
        dI = _invariant_gradients(F, I1)
        d2I = _invariant_hessians(F, I1)
        A = (np.einsum("a...,aijkl...->ijkl...", dW + s * dg, d2I)
             + np.einsum("ab...,aij...,bkl...->ijkl...", d2W, dI, dI))
        if p is None:
            A = A + lam * np.einsum("ij...,kl...->ijkl...", G, G)
    if p is None:
        W = W + 0.5 * lam * g**2
    else:
        W = W - np.asarray(p) * g - np.asarray(p) ** 2 / (2.0 * lam)
    return _Constitutive(W=W, P=P + s * G, A=A, g=g, G=G)


def _as_gradient(F: np.ndarray) -> np.ndarray:
    """``H = F − I`` of deformation gradients ``F (2, 2, ...)`` with ``det F > 0``."""
    F = np.asarray(F, dtype=float)
    if F.ndim < 2 or F.shape[:2] != (2, 2):
        raise ValueError(f"F must have shape (2, 2, ...), got {F.shape}")
    J = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
    if np.any(J <= 0.0):
        raise ValueError("det F must be > 0 at every point")
    return F - _expand(_EYE, F.shape[2:])


def strain_energy(material: HyperelasticMaterial, F: np.ndarray,
                  p: np.ndarray | None = None) -> np.ndarray:
    r"""Energy density (Pa = J/m³) at deformation gradients ``F`` (2, 2, ...), ``det F > 0``.

    ``p=None``: the stored energy :math:`W = W_d + \lambda g^2/2`; with a pressure ``p`` (Pa,
    shape ``F.shape[2:]``): the mixed density :math:`W_d - p g - p^2/(2\lambda)`, whose
    maximum over ``p`` (at ``p = −λ g``) is ``W``.
    """
    return _constitutive(material, _as_gradient(F), p, tangent=False).W


def first_piola_stress(material: HyperelasticMaterial, F: np.ndarray,
                       p: np.ndarray | None = None) -> np.ndarray:
    r"""First Piola–Kirchhoff stress :math:`P = \partial W/\partial F` (Pa), shape of ``F``.

    In-plane components; ``p`` as in :func:`strain_energy` (mixed: :math:`P_d - p G`).
    """
    return _constitutive(material, _as_gradient(F), p, tangent=False).P


def material_tangent(material: HyperelasticMaterial, F: np.ndarray,
                     p: np.ndarray | None = None) -> np.ndarray:
    r"""Consistent tangent :math:`\mathbb{A}_{iJkL} = \partial P_{iJ}/\partial F_{kL}` (Pa),
    shape ``(2, 2, 2, 2) + F.shape[2:]`` (at fixed ``p`` in the mixed form)."""
    out = _constitutive(material, _as_gradient(F), p, tangent=True).A
    assert out is not None
    return out


def cauchy_stress(material: HyperelasticMaterial, F: np.ndarray,
                  p: np.ndarray | None = None) -> np.ndarray:
    r"""In-plane Cauchy stress :math:`\sigma = J^{-1} P F^T` (Pa), shape of ``F``."""
    F = np.asarray(F, dtype=float)
    P = first_piola_stress(material, F, p)
    J = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
    return np.einsum("ik...,jk...->ij...", P, F) / J


# --------------------------------------------------------------------------- loads


def _interp_stations(x: np.ndarray, y: np.ndarray, x_stations: np.ndarray,
                     values: np.ndarray) -> np.ndarray:
    return np.interp(x, x_stations, values)


@dataclass(frozen=True, eq=False)
class PressureLoad:
    """A pressure on a named boundary (Pa, positive pushing into the solid).

    Parameters
    ----------
    boundary
        Name of the loaded boundary.
    pressure
        A constant (Pa); a function ``p(x, y)`` (Pa) of the *reference* coordinates (m),
        evaluated at facet quadrature points; or nodal values (Pa), shape ``(m,)``, at the
        displacement nodes of the boundary (vertices and P2 mid-edge nodes), interpolated by
        the P2 trace. See :meth:`at_stations` for values at stations in ``x``.
    follower
        ``True``: the traction ``−p n da`` acts on the deformed surface (normal and length
        follow the deformation); ``False``: the dead load ``−p N dA`` on the reference one.
    node_dofs
        For nodal values: the ``u_x`` dof of each node (e.g. ``BoundaryChain.dofs_x``); by
        default the order of :meth:`HyperelasticSolid.boundary_nodes`.
    interpolation
        For nodal values: ``"p2"`` (the P2 trace) or ``"linear"`` (piecewise linear along each
        edge between its vertex, mid-edge and vertex nodes, i.e. hats at the edge parameter
        0, ½, 1: monotone, as the exact linear wall's load).
    """

    boundary: str
    pressure: float | PressureFunction | np.ndarray
    follower: bool = True
    node_dofs: np.ndarray | None = None
    interpolation: Literal["p2", "linear"] = "p2"

    @classmethod
    def at_stations(cls, boundary: str, x_stations_m: np.ndarray, values_Pa: np.ndarray,
                    follower: bool = True) -> PressureLoad:
        """Pressure interpolated piecewise linearly in the reference ``x`` between stations
        (constant beyond the end stations), as
        :meth:`LinearElasticSolid.boundary_pressure_operator` does."""
        xs = np.asarray(x_stations_m, dtype=float)
        ps = np.asarray(values_Pa, dtype=float)
        if xs.ndim != 1 or xs.size == 0 or np.any(np.diff(xs) <= 0.0):
            raise InputError("x_stations_m must be a non-empty, strictly increasing 1D array")
        if ps.shape != xs.shape:
            raise InputError(f"values_Pa must have the shape of x_stations_m {xs.shape}, "
                             f"got {ps.shape}")
        return cls(boundary, partial(_interp_stations, x_stations=xs, values=ps), follower)


@dataclass(frozen=True, eq=False)
class HyperelasticLoads:
    """The loads of one equilibrium (all scaled together by the load fraction).

    Attributes
    ----------
    nodal
        Dead nodal load (N/m), shape ``(ndofs,)`` or ``(ndofs_u,)``, or ``None``; entries
        at constrained dofs are ignored.
    pressures
        Boundary pressures.
    body_force_N_m3
        Force per reference volume ``(b_x, b_y)`` (N/m³), e.g. ``(0, −ρ g)``, or ``None``.
    """

    nodal: np.ndarray | None = None
    pressures: tuple[PressureLoad, ...] = ()
    body_force_N_m3: tuple[float, float] | None = None


#: Newton iterates in a row whose residuals, all below the tolerance, stay within a factor of
#: two of each other: the residual is at its rounding floor and the state is accepted
#: (:attr:`NewtonSettings.increment_rtol`).
STAGNANT_ITERATIONS = 3


@dataclass(frozen=True)
class NewtonSettings:
    """Tolerances and limits of the Newton solver and the load stepping.

    Attributes
    ----------
    residual_rtol
        Accept when the relative residual is at most this: the force rows' 2-norm relative
        to that of the load (the larger of the start and end loads of the solve), the
        constraint rows' relative to that of their terms ``∫ q |g|`` and ``∫ q p/λ``. Where
        rounding the state alone leaves a larger residual (:attr:`HyperelasticResult.
        residual_floors`), the tolerance is that floor.
    increment_rtol
        ... and the Newton correction at that state, relative to the solution (displacement
        and pressure separately), is at most this — or the residual has reached its floor:
        :data:`STAGNANT_ITERATIONS` iterates in a row below the tolerance and within a factor
        of two of each other (near a singular tangent, a buckling load or a weakly held
        rigid-body mode, the correction of a residual at its rounding floor is that rounding
        amplified along the soft mode, 1e-8 to 1e-6 of the solution on a thin ring at
        ``7e-12``, and does not fall as Newton goes on).
    max_iterations
        Newton iterations per load step.
    line_search
        Backtracking (halving) line search, which also rejects steps that invert an element:
        ``"natural"`` (default) on the natural residual norm ``|D^{-1} K^{-1} R|`` (the
        residual seen through the current tangent, in equilibrated variables), accepting a
        step ``α`` that lowers it by the factor ``1 − α/4`` (Deuflhard's restricted
        monotonicity test); ``"residual"`` on the equilibrated residual ``|D R|`` (Armijo,
        ``c = 1e-4``); ``"none"``: full steps, an inverting step fails. The plain residual
        norm stalls on slender structures, where a correct Newton step raises the membrane
        residual by orders of magnitude (×2000 on the first step of Turek–Hron CSM2).
    max_backtracks
        Halvings of the Newton step in the line search.
    max_halvings
        Halvings of the load step after failures, below the initial ``1/n_steps``.
    reuse_tangent
        Before Newton, iterate with the last factorised tangent (chord iterations, a
        back-substitution each) while each correction ``K₀⁻¹R`` is at most
        ``chord_contraction`` times the last one (in the equilibrated variables of the
        factorisation: the contraction of the simplified-Newton map), at most ``max_chord``
        of them; the first that is not (or a step that inverts an element) hands over to
        Newton from the state of smallest relative residual. For a sequence of nearby
        solves (a coupling iteration changes the load a little) most of them then need no
        factorisation. The acceptance criteria are Newton's.
    """

    residual_rtol: float = 1e-10
    increment_rtol: float = 1e-9
    max_iterations: int = 25
    line_search: Literal["natural", "residual", "none"] = "natural"
    max_backtracks: int = 10
    max_halvings: int = 6
    reuse_tangent: bool = False
    max_chord: int = 12
    chord_contraction: float = 0.3

    def __post_init__(self) -> None:
        for name in ("residual_rtol", "increment_rtol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 < v <= 1e-8):
                raise InputError(f"{name} must satisfy 0 < {name} <= 1e-8, got {v!r}")
        if self.line_search not in ("natural", "residual", "none"):
            raise InputError(f"line_search must be 'natural', 'residual' or 'none', "
                             f"got {self.line_search!r}")
        if not (0.0 < self.chord_contraction < 1.0):
            raise InputError(f"chord_contraction must lie in (0, 1), got "
                             f"{self.chord_contraction!r}")
        for name, low in (("max_iterations", 1), ("max_backtracks", 0), ("max_halvings", 0),
                          ("max_chord", 0)):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= low):
                raise InputError(f"{name} must be an integer >= {low}, got {v!r}")


@dataclass(frozen=True, eq=False)
class HyperelasticResult(SolidState):
    """An equilibrium of :class:`HyperelasticSolid` (a :class:`SolidState`) and how it was
    reached.

    Attributes
    ----------
    displacement
        Displacement dofs (m), shape ``(ndofs_u,)``.
    pressure
        P1 pressure dofs ``p ≈ −λ g`` (Pa, positive in compression), Taylor–Hood only.
    loads
        The loads it is in equilibrium with (the start of the next warm-started solve).
    load_fractions
        The load fraction reached by each accepted step (last 1.0).
    iterations
        Newton iterations of each accepted step.
    residuals
        Relative residual at each Newton iterate of each accepted step (last <= tolerance).
    increments
        Relative Newton correction at each iterate of each accepted step.
    residual_floors
        The relative residual that rounding the accepted state alone causes, per step; the
        residual tolerance is raised to it where it exceeds ``residual_rtol`` (fine meshes
        of slender structures in SI units).
    failed_steps
        Load steps that failed and were halved.
    min_det_F
        Smallest ``det F`` over the quadrature points of the final state.
    """

    loads: HyperelasticLoads = field(default_factory=HyperelasticLoads)
    load_fractions: tuple[float, ...] = ()
    iterations: tuple[int, ...] = ()
    residuals: tuple[tuple[float, ...], ...] = ()
    increments: tuple[tuple[float, ...], ...] = ()
    residual_floors: tuple[float, ...] = ()
    failed_steps: int = 0
    min_det_F: float = 1.0


@dataclass(frozen=True, eq=False)
class TangentSpectrum:
    r"""The eigenvalues of the tangent stiffness nearest zero, on the free displacement dofs.

    For the mixed element the tangent on the free dofs is
    :math:`\begin{pmatrix} K & B^T \\ B & C \end{pmatrix}` with the negative definite
    pressure block :math:`C = -M_p/\lambda`; the pressure is eliminated (Schur complement)
    and the spectrum is that of

    .. math::  S = K - B^T C^{-1} B , \qquad S\,\phi = \mu\,\phi ,

    (for ``element="p2"``, :math:`S = K`), in the Euclidean metric of the displacement dofs,
    so :math:`\mu` is in N/m per m (Pa) and only its sign and zeros are metric independent.
    A stable equilibrium has every :math:`\mu > 0`; one crosses zero at a bifurcation.

    Attributes
    ----------
    eigenvalues
        The ``k`` eigenvalues of ``S`` nearest zero (Pa), ascending, shape ``(k,)``.
    modes
        Their eigenvectors as displacements (ndofs_u, k), unit 2-norm, zero at constrained
        dofs.
    negative
        Number of negative eigenvalues of ``S`` (the inertia, from the signs of the pivots of
        a symmetric LDLᵀ factorisation of the full tangent, by Sylvester's law of inertia and
        Haynsworth's: ``In(full) = In(C) + In(S)``), or ``None`` if the factorisation had to
        pivot off the diagonal.
    asymmetry
        ``‖L − Lᵀ‖_F / ‖L‖_F`` of the load stiffness ``L`` of the follower pressures on the
        free dofs (the material and geometric parts are symmetric by construction): round-off
        for conservative loads (a follower pressure on a closed boundary), O(1) on an open
        one; 0 without follower pressures.
    """

    eigenvalues: np.ndarray
    modes: np.ndarray
    negative: int | None
    asymmetry: float


#: Largest relative asymmetry of the load stiffness that
#: :meth:`HyperelasticSolid.tangent_spectrum` accepts (a follower pressure on an open boundary
#: with a free end is not conservative: its load stiffness is not symmetric, and the symmetric
#: eigenproblem does not describe its stability).
MAX_TANGENT_ASYMMETRY = 1e-8


# --------------------------------------------------------------------------- weak forms


@skfem.LinearForm
def _stress_form(v: Any, w: Any) -> Any:
    """Internal virtual work ``∫ P : ∇v dX`` (needs ``P``)."""
    return ddot(w.P, grad(v))


@skfem.BilinearForm
def _tangent_form(u: Any, v: Any, w: Any) -> Any:
    """``∫ ∇v : A : ∇u dX`` (needs the tangent ``A``)."""
    return np.einsum("ijkl...,ij...,kl...->...", w.A, grad(v), grad(u))


@skfem.BilinearForm
def _coupling_form(u: Any, q: Any, w: Any) -> Any:
    """``−∫ q G : ∇u dX`` (trial ``u``, test ``q``; needs ``G = dg/dF``)."""
    return -q * ddot(w.G, grad(u))


@skfem.LinearForm
def _constraint_form(q: Any, w: Any) -> Any:
    """``−∫ q g dX`` (needs ``g``)."""
    return -q * w.g


@skfem.LinearForm
def _abs_form(q: Any, w: Any) -> Any:
    return q * abs(w.f)


@skfem.BilinearForm
def _mass_form(u: Any, v: Any, w: Any) -> Any:
    return u * v


@skfem.LinearForm
def _body_force_form(v: Any, w: Any) -> Any:
    """``∫ b · v dX`` for a constant ``b = (bx, by)``."""
    return w.bx * v[0] + w.by * v[1]


@skfem.LinearForm
def _pressure_form(v: Any, w: Any) -> Any:
    """``∫ −p t · v dA``: ``t = N`` (dead) or ``t = cof(F) N`` (follower)."""
    return -w.p * dot(w.t, v)


@skfem.BilinearForm
def _follower_derivative_form(u: Any, v: Any, w: Any) -> Any:
    """Derivative of the follower load, ``∫ −p cof(∇u) N · v dA``."""
    c = cofactor(grad(u))
    n = w.n
    return -w.p * ((c[0, 0] * n[0] + c[0, 1] * n[1]) * v[0]
                   + (c[1, 0] * n[0] + c[1, 1] * n[1]) * v[1])


@skfem.LinearForm
def _p1_projection_rhs(q: Any, w: Any) -> Any:
    return w.f * q


# --------------------------------------------------------------------------- linear algebra


class _EquilibratedLU:
    """LU of ``D K D`` with ``d_i = 1/sqrt(max_j |K_ij|)``, solving ``K dx = r`` with one step
    of iterative refinement.

    The idea of :meth:`LinearElasticSolid._factorise`: in SI units the blocks of the mixed
    system differ by many orders of magnitude. A symmetric ordering with diagonal pivots is
    tried first (the tangent is symmetric up to the load stiffness), checked on a random
    right-hand side (relative residual ≤ 1e-10, or for an ill-conditioned tangent such as the
    thin latex ring's, whose relative residual sits at the round-off floor, ≤ 1e-8 with a
    componentwise backward error ≤ 1e-12), then partial pivoting. The equilibrated variables
    ``y = D^{-1} dx`` (every row and column of ``D K D`` has largest entry 1) are where the
    line search measures corrections, whatever the units of the unknowns.
    """

    def __init__(self, K: sp.spmatrix) -> None:
        K = sp.csr_matrix(K)
        row_max = np.asarray(abs(K).max(axis=1).todense()).ravel()
        self.d = 1.0 / np.sqrt(np.where(row_max > 0.0, row_max, 1.0))
        self.scaled = sp.csc_matrix(sp.diags(self.d) @ K @ sp.diags(self.d))
        self.lu = self._factorise(self.scaled)

    @staticmethod
    def _factorise(scaled: sp.csc_matrix) -> SuperLU:
        try:
            lu = splu(scaled, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
            b = np.random.default_rng(0).standard_normal(scaled.shape[0])
            # an ill-conditioned tangent (the thin latex ring) passes on its backward error
            if accurate_solution(scaled, lu.solve(b), b):
                return lu
        except RuntimeError:
            pass
        try:
            return splu(scaled)
        except RuntimeError as err:
            raise SolveError(
                f"the solid's tangent matrix is singular ({err}): the clamped and roller "
                "boundaries must remove every rigid-body motion") from None

    def negative_pivots(self) -> int | None:
        """Negative eigenvalues of ``K`` (symmetric), from a symmetric LDLᵀ factorisation.

        ``D K D`` is factorised with diagonal pivots only (SuperLU's symmetric mode, the same
        row and column permutation ``P``): ``P D K D Pᵀ = L U`` with ``L`` unit lower
        triangular, and for a symmetric matrix ``U = Δ Lᵀ``, so the negative entries of
        ``diag U`` count the negative eigenvalues of ``D K D`` (Sylvester), which are those of
        ``K`` (a congruence). ``None`` if that factorisation fails, pivots off the diagonal or
        solves a random system with a normwise backward error ``‖A x − b‖ / (‖A‖ ‖x‖ + ‖b‖)``
        (∞-norms) above 1e-10: then its pivots are not trusted (near a singular ``K`` the
        residual itself is large, ``‖x‖`` being so).
        """
        try:
            lu = splu(self.scaled, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
        except RuntimeError:
            return None
        if not np.array_equal(lu.perm_r, lu.perm_c):
            return None
        b = np.random.default_rng(0).standard_normal(self.scaled.shape[0])
        x = lu.solve(b)
        backward = float(np.linalg.norm(self.scaled @ x - b, np.inf)) / (
            float(sp.linalg.norm(self.scaled, np.inf)) * float(np.linalg.norm(x, np.inf))
            + float(np.linalg.norm(b, np.inf)))
        if not backward <= 1e-10:
            return None
        return int(np.count_nonzero(lu.U.diagonal() < 0.0))

    def scaled_solve(self, r: np.ndarray, refine: bool = True) -> np.ndarray:
        """``y = (D K D)^{-1} D r`` (so that ``K (D y) = r``), with one step of iterative
        refinement unless ``refine`` is false (where the matrix is itself an approximation:
        a chord step with an earlier tangent, the line search's natural residual)."""
        b = self.d * r
        y = self.lu.solve(b)
        return y + self.lu.solve(b - self.scaled @ y) if refine else y

    def solve(self, r: np.ndarray) -> np.ndarray:
        """``dx = K^{-1} r``."""
        return self.d * self.scaled_solve(r)


def _ratio(num: float, den: float) -> float:
    if den > 0.0:
        return num / den
    return 0.0 if num == 0.0 else math.inf


def _relative_increment(x: np.ndarray, dx: np.ndarray) -> float:
    """``|dx| / max(|x|, |x + dx|)`` (0 when both vanish)."""
    return _ratio(float(np.linalg.norm(dx)),
                  max(float(np.linalg.norm(x)), float(np.linalg.norm(x + dx))))


# --------------------------------------------------------------------------- internals


@dataclass(frozen=True, eq=False)
class _Follower:
    """A pressure on facets: its facet basis, values at the quadrature points (Pa)."""

    basis: skfem.FacetBasis
    p: np.ndarray
    cells: FacetAssembly


@dataclass(eq=False)
class _LoadGroup:
    """Loads scaled by one coefficient: a constant vector (ndofs,) plus follower pressures."""

    constant: np.ndarray
    followers: list[_Follower]
    derivative: sp.csr_matrix | None = None


@dataclass(eq=False)
class _Evaluation:
    """The residual at a state ``x`` and what the tangent reuses."""

    x: np.ndarray
    residual: np.ndarray  # full length (ndofs,), zero at constrained dofs
    relative: float  # max of the relative force and constraint residuals
    H: np.ndarray  # displacement gradient at the quadrature points (2, 2, nel, nqp)
    p_q: np.ndarray | None  # pressure at quadrature points (mixed)
    min_det_F: float
    ref_u: float  # the force scale of the relative residual (N/m)
    ref_p: float  # the scale of the constraint rows (m²)


@dataclass(frozen=True)
class _Inversion:
    element: int
    centroid: tuple[float, float]
    det_F: float


@dataclass(eq=False)
class _Outcome:
    """One Newton solve of a load step."""

    converged: bool
    x: np.ndarray
    iterations: int
    residuals: list[float]
    increments: list[float]
    reason: str = ""
    inversion: _Inversion | None = None
    min_det_F: float = 1.0
    floor: float = 0.0


# --------------------------------------------------------------------------- the solid


class HyperelasticSolid:
    """Plane-strain hyperelastic solid under large deformations (see the module docstring).

    Parameters
    ----------
    mesh
        Triangular mesh (:class:`skfem.MeshTri1`, or :class:`skfem.MeshTri2` for curved
        isoparametric geometry), reference coordinates in m, with named boundaries.
    material
        The hyperelastic material.
    clamped
        Names of boundaries on which ``u = 0``.
    element
        ``"taylor-hood"`` (default, mixed P2/P1 u–p) or ``"p2"`` (displacement only;
        ``poisson_ratio < 0.49``).
    roller
        Optional mapping boundary name → displacement component (0: ``u_x``, 1: ``u_y``)
        fixed to zero there (symmetry planes).
    point_rollers
        Optional ``(x_m, y_m, component)`` triples, as :class:`LinearElasticSolid` takes: the
        displacement component (0: ``u_x``, 1: ``u_y``) of the mesh vertex at the reference
        point ``(x_m, y_m)`` (m) is fixed to zero. Three of them that remove exactly the
        rigid-body motions (two ``u_y`` on a horizontal diameter of a free ring and one
        ``u_x`` at its top) exert no reaction under a self-equilibrated load, and the motion
        they fix is a rigid one added to any deformation: a free ring's buckling modes are
        kept.
    newton
        Default solver settings (each solve may override them).
    intorder
        Quadrature order of the cell integrals; default that of scikit-fem for P2 (4), the
        one :class:`LinearElasticSolid` uses, so that the small-strain limit is the same
        discrete problem.

    Attributes
    ----------
    mesh, material, newton
        The constructor arguments.
    basis_u : skfem.CellBasis
        Vector P2 displacement basis.
    basis_p : skfem.CellBasis or None
        P1 pressure basis (Taylor–Hood).
    ndofs, ndofs_u : int
        Unknowns in total (displacement first, then pressure) and displacement dofs.
    dirichlet_dofs : numpy.ndarray
        Constrained dof indices.

    Raises
    ------
    airwayfsi.errors.InputError
        Unknown element or boundary, bad roller component or point roller (no vertex
        there), ``element="p2"`` with
        ``poisson_ratio >= 0.49`` or Taylor–Hood with ``poisson_ratio == 0``.
    TypeError
        If ``mesh`` is not a triangular mesh.
    """

    def __init__(
        self,
        mesh: skfem.Mesh,
        material: HyperelasticMaterial,
        clamped: Sequence[str] | str,
        element: HyperelasticElement = "taylor-hood",
        roller: Mapping[str, int] | None = None,
        newton: NewtonSettings | None = None,
        intorder: int | None = None,
        point_rollers: Sequence[tuple[float, float, int]] = (),
    ) -> None:
        if not isinstance(mesh, skfem.MeshTri1):
            raise TypeError(f"mesh must be a skfem.MeshTri1 or MeshTri2, got {type(mesh).__name__}")
        if not isinstance(material, HyperelasticMaterial):
            raise TypeError("material must be a HyperelasticMaterial")
        if element not in get_args(HyperelasticElement):
            raise InputError(f"element must be one of {get_args(HyperelasticElement)}, "
                             f"got {element!r}")
        if element == "p2" and material.poisson_ratio >= P2_MAX_POISSON:
            raise InputError(
                f"element='p2' needs poisson_ratio < {P2_MAX_POISSON} (it locks), got "
                f"{material.poisson_ratio!r}: use element='taylor-hood'")
        if element == "taylor-hood" and material.lame_lambda_Pa == 0.0:
            raise InputError("poisson_ratio must be != 0 for element='taylor-hood' (1/lambda)")
        self.mesh = mesh
        self.material = material
        self._element: HyperelasticElement = element
        self.newton = NewtonSettings() if newton is None else newton
        clamped = [clamped] if isinstance(clamped, str) else list(clamped)
        roller = {} if roller is None else dict(roller)
        for name in [*clamped, *roller]:
            self._facets(name)
        for name, comp in roller.items():
            if comp not in (0, 1):
                raise InputError(f"roller[{name!r}] must be 0 (u_x) or 1 (u_y), got {comp!r}")

        self._elem_u = skfem.ElementVector(skfem.ElementTriP2())
        self.basis_u = skfem.CellBasis(mesh, self._elem_u, intorder=intorder)
        self.ndofs_u: int = int(self.basis_u.N)
        self.basis_p: skfem.CellBasis | None = None
        self._compliance: sp.csr_matrix | None = None
        npress = 0
        if element == "taylor-hood":
            self.basis_p = self.basis_u.with_element(skfem.ElementTriP1())
            npress = int(self.basis_p.N)
            lam = material.lame_lambda_Pa
            self._compliance = sp.csr_matrix(_mass_form.assemble(self.basis_p) * (-1.0 / lam))
        self.ndofs: int = self.ndofs_u + npress

        fixed = [self.basis_u.get_dofs(self._facets(n)).flatten() for n in clamped]
        fixed += [self.basis_u.get_dofs(self._facets(n)).keep([f"u^{c + 1}"]).flatten()
                  for n, c in roller.items()]
        fixed += [np.array([self._vertex_dof(float(x), float(y), c)])
                  for x, y, c in point_rollers]
        self.dirichlet_dofs = np.unique(np.concatenate([np.zeros(0, dtype=np.int64), *fixed]))
        self._free = np.setdiff1d(np.arange(self.ndofs), self.dirichlet_dofs)
        self._free_u = self._free[self._free < self.ndofs_u]
        self._free_p = self._free[self._free >= self.ndofs_u]
        self._facet_bases: dict[str, skfem.FacetBasis] = {}
        self._facet_assemblies: dict[int, tuple[skfem.FacetBasis, FacetAssembly]] = {}
        self._projection: tuple[skfem.CellBasis, SuperLU] | None = None
        self._scalar_of_xdof = np.full(self.ndofs_u, -1, dtype=np.int64)
        scalar = self.basis_u.with_element(skfem.ElementTriP2())
        self._scalar_of_xdof[self.basis_u.nodal_dofs[0]] = scalar.nodal_dofs[0]
        self._scalar_of_xdof[self.basis_u.facet_dofs[0]] = scalar.facet_dofs[0]
        self._nscalar = int(scalar.N)
        self._centroids = mesh.p[:, mesh.t].mean(axis=1)  # vertices of each cell (m)
        #: Tangent factorisations done (each Newton iteration does one).
        self.factorizations = 0
        # the cell integrals of the forms below, all basis-function pairs at once
        self._cells = CellAssembly(self.basis_u, self.basis_p)
        self._chord_lu: tuple[_EquilibratedLU, float] | None = None

    # ------------------------------------------------------------------ Solid protocol

    @property
    def element(self) -> str:
        """The finite element: ``"taylor-hood"`` or ``"p2"``."""
        return self._element

    def _facets(self, name: str) -> np.ndarray:
        boundaries = self.mesh.boundaries or {}
        if name not in boundaries:
            available = ", ".join(sorted(boundaries)) or "none"
            raise InputError(f"unknown boundary {name!r}; available boundaries: {available}")
        return np.asarray(boundaries[name])

    def _vertex_dof(self, x_m: float, y_m: float, component: int) -> int:
        """The dof of displacement ``component`` at the mesh vertex at ``(x_m, y_m)`` (m)."""
        if component not in (0, 1):
            raise InputError(f"point_rollers: component must be 0 (u_x) or 1 (u_y), got "
                             f"{component!r}")
        p = self.mesh.p
        d = np.hypot(p[0] - x_m, p[1] - y_m)
        k = int(np.argmin(d))
        if d[k] > 1e-9 * float(np.max(np.ptp(p, axis=1))):
            raise InputError(f"point_rollers: no mesh vertex at ({x_m:g}, {y_m:g}) m (nearest "
                             f"{d[k]:.3g} m away)")
        return int(self.basis_u.nodal_dofs[component, k])

    def facet_basis(self, facets: np.ndarray) -> skfem.FacetBasis:
        """Displacement basis on boundary facets (quadrature order ``FACET_INTORDER``, the
        round-off tolerant inverse mapping of :class:`RoundoffIsoparametricMapping`)."""
        mapping = (RoundoffIsoparametricMapping(self.mesh, self.mesh.elem(), self.mesh.bndelem)
                   if not self.mesh.affine else None)
        return skfem.FacetBasis(self.mesh, self._elem_u, facets=facets, intorder=FACET_INTORDER,
                                mapping=mapping)

    def _facet_basis(self, boundary: str) -> skfem.FacetBasis:
        if boundary not in self._facet_bases:
            self._facet_bases[boundary] = self.facet_basis(self._facets(boundary))
        return self._facet_bases[boundary]

    def _split_facet_basis(self, boundary: str) -> skfem.FacetBasis:
        """As :meth:`_facet_basis`, with the Gauss rule on each half of every edge: exact for
        a pressure piecewise linear between the edge's nodes (kinked at t = ½)."""
        key = boundary + "\0split"
        if key not in self._facet_bases:
            x, w = skfem.quadrature.get_quadrature(self.mesh.brefdom, FACET_INTORDER)
            xs = np.hstack([0.5 * x, 0.5 + 0.5 * x])
            ws = np.concatenate([0.5 * w, 0.5 * w])
            mapping = (RoundoffIsoparametricMapping(self.mesh, self.mesh.elem(),
                                                    self.mesh.bndelem)
                       if not self.mesh.affine else None)
            self._facet_bases[key] = skfem.FacetBasis(
                self.mesh, self._elem_u, facets=self._facets(boundary), quadrature=(xs, ws),
                mapping=mapping)
        return self._facet_bases[key]

    def boundary_nodes(self, boundary: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement nodes on a boundary (vertices and mid-edge nodes), sorted by ``x``
        then ``y``: reference points (2, m) in m and the dofs of ``u_x`` and ``u_y`` (m,)."""
        facets = self._facets(boundary)
        b = self.basis_u
        verts = np.unique(self.mesh.facets[:, facets])
        dofs = np.hstack((b.nodal_dofs[:, verts], b.facet_dofs[:, facets]))
        points = b.doflocs[:, dofs[0]]
        order = np.lexsort((points[1], points[0]))
        return points[:, order], dofs[0, order], dofs[1, order]

    def pressure_load(self, boundary: str, pressure: PressureFunction) -> np.ndarray:
        """Dead (reference-configuration) load (ndofs,) of ``−p(x, y) N`` on a boundary, as
        :meth:`LinearElasticSolid.pressure_load`; N/m."""
        fb = self._facet_basis(boundary)
        p = self._pressure_at(PressureLoad(boundary, pressure, follower=False), fb)
        return self._full(_pressure_form.assemble(fb, p=p, t=fb.normals))

    def boundary_pressure_operator(self, boundary: str, x_nodes: np.ndarray) -> sp.csr_matrix:
        """``G`` (ndofs, m): dead load of ``−p N`` for ``p`` piecewise linear in the reference
        ``x`` between nodal values at ``x_nodes`` (as the linear solid's; N/m per Pa)."""
        fb = self._facet_basis(boundary)
        return self._station_operator(fb, x_nodes, -np.asarray(fb.normals))

    def boundary_shear_operator(self, boundary: str, x_nodes: np.ndarray) -> sp.csr_matrix:
        """Dead load (ndofs, m) of the tangential traction ``τ t`` (``t_x >= 0``) for ``τ``
        piecewise linear between stations ``x_nodes`` (reference configuration)."""
        fb = self._facet_basis(boundary)
        n = np.asarray(fb.normals)
        tangent = np.stack([n[1], -n[0]])
        return self._station_operator(fb, x_nodes, tangent * np.where(tangent[0] < 0, -1.0, 1.0))

    def _station_operator(self, fb: skfem.FacetBasis, x_nodes: np.ndarray,
                          direction: np.ndarray) -> sp.csr_matrix:
        x_nodes = np.asarray(x_nodes, dtype=float)
        if x_nodes.ndim != 1 or x_nodes.size == 0 or np.any(np.diff(x_nodes) <= 0.0):
            raise InputError("x_nodes must be a non-empty, strictly increasing 1D array")
        x = np.asarray(fb.global_coordinates())[0]
        H = hat_weights(x.ravel(), x_nodes).tocsc()
        cols = []
        for j in range(x_nodes.size):
            hat = H[:, j].toarray().reshape(x.shape)
            cols.append(sp.csc_matrix(_pressure_form.assemble(fb, p=-hat, t=direction)[:, None]))
        return sp.csr_matrix(sp.vstack([sp.hstack(cols),
                                        sp.csr_matrix((self.ndofs - self.ndofs_u, x_nodes.size))]))

    def vertex_fields(self, state: SolidState) -> tuple[np.ndarray, np.ndarray]:
        """Displacement (2, nverts) in m and pressure ``p`` (nverts,) in Pa at the vertices:
        the P1 pressure (Taylor–Hood) or the L2 projection of ``−λ g`` onto P1 (``"p2"``)."""
        u = np.asarray(state.displacement)
        disp = u[self.basis_u.nodal_dofs]
        if self.basis_p is not None and state.pressure is not None:
            return disp, np.asarray(state.pressure)[self.basis_p.nodal_dofs[0]]
        if self._projection is None:
            bq = self.basis_u.with_element(skfem.ElementTriP1())
            self._projection = (bq, splu(sp.csc_matrix(_mass_form.assemble(bq))))
        bq, lu = self._projection
        g = _constitutive(self.material, self._gradient(u), None, tangent=False).g
        rhs = _p1_projection_rhs.assemble(bq, f=-self.material.lame_lambda_Pa * g)
        return disp, lu.solve(rhs)[bq.nodal_dofs[0]]

    # ------------------------------------------------------------------ diagnostics

    def _gradient(self, u: np.ndarray) -> np.ndarray:
        """The displacement gradient ``H = F − I`` at the cell quadrature points,
        shape ``(2, 2, nelements, nqp)``."""
        return self._cells.gradient(u)  # = basis_u.interpolate(u).grad

    def _inversion(self, H: np.ndarray) -> _Inversion | None:
        J = 1.0 + _det_minus_one(H)
        if np.all(J > 0.0):
            return None
        per_element = J.min(axis=1)
        e = int(np.argmin(per_element))
        return _Inversion(e, (float(self._centroids[0, e]), float(self._centroids[1, e])),
                          float(per_element[e]))

    def det_F(self, state: SolidState) -> np.ndarray:
        """``det F`` (-) at the cell quadrature points, shape ``(nelements, nqp)``."""
        return 1.0 + _det_minus_one(self._gradient(np.asarray(state.displacement)))

    def volume_change(self, state: SolidState) -> float:
        """``∫ (det F − 1) dX``: deformed minus reference area (m² per unit depth)."""
        H = self._gradient(np.asarray(state.displacement))
        return float(np.sum(_det_minus_one(H) * self.basis_u.dx))

    @property
    def reference_area(self) -> float:
        """Area of the reference configuration (m² per unit depth)."""
        return float(np.sum(self.basis_u.dx))

    def check_inversion(self, state: SolidState) -> float:
        """The smallest ``det F`` of a state; raises :class:`InvertedElementError` if it is
        ``<= 0`` at a quadrature point (naming the element and its centroid)."""
        H = self._gradient(np.asarray(state.displacement))
        inv = self._inversion(H)
        if inv is not None:
            raise InvertedElementError(self._inversion_message(inv), inv.element, inv.centroid,
                                       inv.det_F)
        return float(np.min(1.0 + _det_minus_one(H)))

    @staticmethod
    def _inversion_message(inv: _Inversion) -> str:
        return (f"element {inv.element} is inverted: det F = {inv.det_F:.3g} <= 0 at a "
                f"quadrature point (centroid x = {inv.centroid[0]:.6g} m, "
                f"y = {inv.centroid[1]:.6g} m)")

    # ------------------------------------------------------------------ loads

    def _full(self, load_u: np.ndarray) -> np.ndarray:
        out = np.zeros(self.ndofs)
        out[: self.ndofs_u] = load_u
        return out

    def _pressure_at(self, load: PressureLoad, fb: skfem.FacetBasis) -> np.ndarray:
        """The pressure (Pa) at the facet quadrature points, shape ``(nfacets, nqp)``."""
        shape = fb.dx.shape
        value = load.pressure
        if isinstance(value, int | float):
            if not math.isfinite(value):
                raise InputError(f"pressure on {load.boundary!r} must be finite, got {value!r}")
            return np.full(shape, float(value))
        if callable(value):
            x = np.asarray(fb.global_coordinates())
            out = np.broadcast_to(np.asarray(value(x[0], x[1]), dtype=float), shape).copy()
        else:
            values = np.asarray(value, dtype=float)
            dofs = (self.boundary_nodes(load.boundary)[1] if load.node_dofs is None
                    else np.asarray(load.node_dofs, dtype=np.int64))
            want = np.sort(self.boundary_nodes(load.boundary)[1])
            if values.shape != dofs.shape or not np.array_equal(np.sort(dofs), want):
                raise InputError(
                    f"nodal pressure on {load.boundary!r} must give one value per displacement "
                    f"node of the boundary ({want.size}), with node_dofs naming each node's "
                    f"u_x dof; got {values.shape} values for {dofs.shape} dofs")
            if load.interpolation == "linear":
                # fb.X is the edge parameter t in [0, 1], from mesh.facets[0] to facets[1]
                t = np.asarray(fb.X)[0]
                by_dof = np.zeros(self.ndofs_u)
                by_dof[dofs] = values
                f = np.asarray(fb.find)
                ends = self.mesh.facets[:, f]
                p0 = by_dof[self.basis_u.nodal_dofs[0, ends[0]]][:, None]
                p1 = by_dof[self.basis_u.nodal_dofs[0, ends[1]]][:, None]
                pm = by_dof[self.basis_u.facet_dofs[0, f]][:, None]
                out = (p0 * np.clip(1 - 2 * t, 0, 1)[None] + pm * (1 - np.abs(2 * t - 1))[None]
                       + p1 * np.clip(2 * t - 1, 0, 1)[None])
            else:
                field_ = np.zeros(self._nscalar)
                field_[self._scalar_of_xdof[dofs]] = values
                out = np.asarray(fb.with_element(skfem.ElementTriP2()).interpolate(field_))
        if not np.all(np.isfinite(out)):
            raise InputError(f"pressure on {load.boundary!r} must be finite")
        return out

    def _group(self, loads: HyperelasticLoads) -> _LoadGroup:
        constant = np.zeros(self.ndofs)
        if loads.nodal is not None:
            f = np.asarray(loads.nodal, dtype=float)
            if f.shape not in ((self.ndofs,), (self.ndofs_u,)) or not np.all(np.isfinite(f)):
                raise InputError(f"the nodal load must be finite with shape ({self.ndofs},) or "
                                 f"({self.ndofs_u},), got {f.shape}")
            constant[: f.size] += f
        if loads.body_force_N_m3 is not None:
            bx, by = (float(c) for c in loads.body_force_N_m3)
            if not (math.isfinite(bx) and math.isfinite(by)):
                raise InputError("body_force_N_m3 must be finite")
            constant[: self.ndofs_u] += _body_force_form.assemble(self.basis_u, bx=bx, by=by)
        followers = []
        for load in loads.pressures:
            if not isinstance(load, PressureLoad):
                raise InputError(f"pressures must be PressureLoad objects, got {load!r}")
            fb = (self._split_facet_basis(load.boundary) if load.interpolation == "linear"
                  and not isinstance(load.pressure, int | float) and not callable(load.pressure)
                  else self._facet_basis(load.boundary))
            p = self._pressure_at(load, fb)
            if load.follower:
                followers.append(_Follower(fb, p, self._facet_cells(fb)))
            else:
                constant[: self.ndofs_u] += _pressure_form.assemble(fb, p=p, t=fb.normals)
        constant[self.dirichlet_dofs] = 0.0
        return _LoadGroup(constant, followers)

    def _facet_cells(self, fb: skfem.FacetBasis) -> FacetAssembly:
        """The vectorised follower integrals of a facet basis (built once per basis)."""
        key = id(fb)
        if key not in self._facet_assemblies:
            self._facet_assemblies[key] = (fb, FacetAssembly(fb))
        return self._facet_assemblies[key][1]

    def _follower_loads(self, group: _LoadGroup, u: np.ndarray) -> np.ndarray:
        """The group's loads at ``u``: its constant part plus its follower pressures'
        ``∫ −p cof(F) N · v dA`` (``_pressure_form``, vectorised)."""
        out = group.constant.copy()
        for fol in group.followers:
            out[: self.ndofs_u] += fol.cells.load(fol.p, u[: self.ndofs_u])
        return out

    def _follower_derivative(self, group: _LoadGroup) -> sp.csr_matrix | None:
        """``d f / d u`` of the group's follower pressures (``_follower_derivative_form``,
        vectorised; it depends on the pressures only, and is kept on the group)."""
        if group.derivative is None and group.followers:
            mats = [fol.cells.derivative(fol.p) for fol in group.followers]
            group.derivative = sp.csr_matrix(sum(mats[1:], mats[0]))
        return group.derivative

    # ------------------------------------------------------------------ residual and tangent

    def _split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        if self.basis_p is None:
            return x, None
        return x[: self.ndofs_u], x[self.ndofs_u:]

    def _evaluate(self, x: np.ndarray, t: float, new: _LoadGroup, old: _LoadGroup,
                  floor: float) -> _Evaluation | _Inversion:
        """Residual ``R = f_int(x) − t f_new(x) − (1 − t) f_old(x)`` at a state."""
        u, p = self._split(x)
        H = self._gradient(u)
        inv = self._inversion(H)
        if inv is not None:
            return inv
        p_q = None if p is None or self.basis_p is None else self._cells.interpolate_p(p)
        c = _constitutive(self.material, H, p_q, tangent=False)
        R = np.zeros(self.ndofs)
        R[: self.ndofs_u] = self._cells.stress_vector(c.P)  # _stress_form
        f_new = self._follower_loads(new, u)
        f_old = self._follower_loads(old, u)
        R -= t * f_new + (1.0 - t) * f_old
        R[self.dirichlet_dofs] = 0.0
        ref = max(float(np.linalg.norm(f_new[self._free_u])),
                  float(np.linalg.norm(f_old[self._free_u])))
        ref = ref if ref > 0.0 else floor
        rel = _ratio(float(np.linalg.norm(R[self._free_u])), ref)
        scale = 0.0
        if self.basis_p is not None and p is not None and self._compliance is not None:
            g_part = -self._cells.p_vector(c.g)  # _constraint_form
            p_part = self._compliance @ p
            R[self.ndofs_u:] = g_part + p_part
            R[self.dirichlet_dofs] = 0.0
            fp = self._free_p - self.ndofs_u
            scale = max(float(np.linalg.norm(self._cells.p_vector(np.abs(c.g))[fp])),
                        float(np.linalg.norm(p_part[fp])))
            rel = max(rel, _ratio(float(np.linalg.norm(R[self._free_p])), scale))
        return _Evaluation(x=x, residual=R, relative=rel, H=H, p_q=p_q,
                           min_det_F=1.0 + float(_det_minus_one(H).min()), ref_u=ref,
                           ref_p=scale)

    def _tangent(self, ev: _Evaluation, t: float, new: _LoadGroup,
                 old: _LoadGroup) -> sp.csr_matrix:
        """``dR/dx`` at an evaluated state (material + geometric + load stiffness)."""
        c = _constitutive(self.material, ev.H, ev.p_q, tangent=True)
        assert c.A is not None
        K_uu = self._cells.tangent_matrix(c.A)  # _tangent_form
        for coef, group in ((t, new), (1.0 - t, old)):
            D = self._follower_derivative(group) if coef != 0.0 else None
            if D is not None:
                K_uu = K_uu - coef * D
        if self.basis_p is None:
            return K_uu
        B = self._cells.coupling_matrix(c.G)  # _coupling_form
        return sp.csr_matrix(sp.bmat([[K_uu, B.T], [B, self._compliance]]))

    def _loads(self, load: np.ndarray | None, pressures: Sequence[PressureLoad] | PressureLoad,
               body_force_N_m3: tuple[float, float] | None) -> HyperelasticLoads:
        if isinstance(pressures, PressureLoad):
            pressures = (pressures,)
        return HyperelasticLoads(
            nodal=None if load is None else np.asarray(load, dtype=float),
            pressures=tuple(pressures),
            body_force_N_m3=None if body_force_N_m3 is None else (
                float(body_force_N_m3[0]), float(body_force_N_m3[1])))

    def _state_vector(self, state: SolidState) -> np.ndarray:
        u = np.asarray(state.displacement, dtype=float)
        if u.shape != (self.ndofs_u,):
            raise InputError(f"initial displacement must have shape ({self.ndofs_u},), "
                             f"got {u.shape}")
        x = np.zeros(self.ndofs)
        x[: self.ndofs_u] = u
        if self.basis_p is not None and state.pressure is not None:
            p = np.asarray(state.pressure, dtype=float)
            if p.shape != (self.ndofs - self.ndofs_u,):
                raise InputError(f"initial pressure must have shape "
                                 f"({self.ndofs - self.ndofs_u},), got {p.shape}")
            x[self.ndofs_u:] = p
        x[self.dirichlet_dofs] = 0.0
        return x

    def residual(self, state: SolidState, loads: HyperelasticLoads,
                 load_fraction: float = 1.0) -> np.ndarray:
        """Residual (ndofs,) of the discrete equations under ``load_fraction × loads``: force
        rows ``f_int − f_ext`` (N/m), constraint rows ``−∫ q (g + p/λ)`` (m²); zero at
        constrained dofs."""
        ev = self._evaluate(self._state_vector(state), load_fraction, self._group(loads),
                            self._group(HyperelasticLoads()), 1.0)
        if isinstance(ev, _Inversion):
            raise InvertedElementError(self._inversion_message(ev), ev.element, ev.centroid,
                                       ev.det_F, load_fraction)
        return ev.residual

    def tangent(self, state: SolidState, loads: HyperelasticLoads,
                load_fraction: float = 1.0) -> sp.csr_matrix:
        """Consistent tangent ``dR/dx`` (ndofs, ndofs) of :meth:`residual` (unconstrained rows
        and columns; the load stiffness of follower pressures included)."""
        new, old = self._group(loads), self._group(HyperelasticLoads())
        ev = self._evaluate(self._state_vector(state), load_fraction, new, old, 1.0)
        if isinstance(ev, _Inversion):
            raise InvertedElementError(self._inversion_message(ev), ev.element, ev.centroid,
                                       ev.det_F, load_fraction)
        return self._tangent(ev, load_fraction, new, old)

    def residual_and_tangent(self, state: SolidState, loads: HyperelasticLoads,
                             load_fraction: float = 1.0) -> tuple[np.ndarray, sp.csr_matrix]:
        """:meth:`residual` and :meth:`tangent` from one evaluation of the state."""
        new, old = self._group(loads), self._group(HyperelasticLoads())
        ev = self._evaluate(self._state_vector(state), load_fraction, new, old, 1.0)
        if isinstance(ev, _Inversion):
            raise InvertedElementError(self._inversion_message(ev), ev.element, ev.centroid,
                                       ev.det_F, load_fraction)
        return ev.residual, self._tangent(ev, load_fraction, new, old)

    def tangent_spectrum(self, state: SolidState, loads: HyperelasticLoads,
                         load_fraction: float = 1.0, n_modes: int = 2) -> TangentSpectrum:
        """The ``n_modes`` eigenvalues nearest zero of the pressure-eliminated tangent ``S``
        on the free displacement dofs, and their modes (:class:`TangentSpectrum`).

        ``S⁻¹`` is applied through one LU factorisation of the full tangent (a solve with a
        zero pressure right-hand side gives ``S⁻¹ v`` as its displacement part) and its
        largest-magnitude eigenvalues are found by ARPACK (``eigsh``, Lanczos, fixed start
        vector): shift-invert about 0.

        Raises
        ------
        airwayfsi.errors.SolveError
            If the tangent is not symmetric (the load stiffness's relative asymmetry above
            :data:`MAX_TANGENT_ASYMMETRY`: non-conservative loads), singular, or ARPACK does
            not converge.
        airwayfsi.errors.InputError
            ``n_modes`` not in ``[1, free displacement dofs − 1]``.
        """
        nfu = int(self._free_u.size)
        if not (isinstance(n_modes, int) and 1 <= n_modes < nfu):
            raise InputError(f"n_modes must be an integer in [1, {nfu - 1}], got {n_modes!r}")
        free = self._free
        K = sp.csr_matrix(self.tangent(state, loads, load_fraction)[free][:, free])
        L = self._follower_derivative(self._group(loads))
        asym = 0.0
        if L is not None:
            fu = self._free_u
            L = sp.csr_matrix(L[fu][:, fu])
            norm = float(sp.linalg.norm(L))
            asym = float(sp.linalg.norm(L - L.T)) / norm if norm > 0.0 else 0.0
        if asym > MAX_TANGENT_ASYMMETRY:
            raise SolveError(f"the tangent is not symmetric (its load stiffness has relative "
                             f"asymmetry {asym:.2e} > "
                             f"{MAX_TANGENT_ASYMMETRY:.0e}): the loads are not conservative "
                             "(a follower pressure on an open boundary?), and the symmetric "
                             "eigenproblem does not describe their stability")
        lu = _EquilibratedLU(0.5 * (K + K.T))

        def apply(v: np.ndarray) -> np.ndarray:
            rhs = np.zeros(free.size)
            rhs[:nfu] = np.ravel(v)
            return lu.solve(rhs)[:nfu]

        op = LinearOperator((nfu, nfu), matvec=apply, dtype=float)
        v0 = np.random.default_rng(0).standard_normal(nfu)
        try:
            theta, vecs = eigsh(op, k=n_modes, which="LM", v0=v0)
        except Exception as err:  # ArpackNoConvergence, ArpackError
            raise SolveError(f"the eigenvalues of the tangent were not found: {err}") from err
        mu = 1.0 / theta
        order = np.argsort(mu)
        modes = np.zeros((self.ndofs_u, n_modes))
        modes[self._free_u] = vecs[:, order]
        negative = lu.negative_pivots()
        if negative is not None:
            negative -= int(self._free_p.size)
        return TangentSpectrum(eigenvalues=mu[order], modes=modes, negative=negative,
                               asymmetry=asym)

    # ------------------------------------------------------------------ Newton

    def _round_off(self, K: sp.csr_matrix, ev: _Evaluation) -> float:
        """The relative residual that the rounding of the state alone causes, measured as
        :attr:`_Evaluation.relative` is: ``4 |K (ε x ∘ ξ)|`` with ``ξ`` uniform in
        ``[−1/2, 1/2]`` (fixed seed), four times the residual of a randomly rounded state.

        A state is representable only to ``ε |x|/2``; in a slender structure in SI units (the
        Turek–Hron flag, CSM2: 17 mm tip deflection under 14 N/m of weight, E = 5.6 MPa) that
        leaves a relative residual of about 4e-10 (Newton stalls there), above a tolerance of
        1e-10. The tolerance is raised to this floor; the increment criterion still holds.
        """
        x = ev.x[self._free]
        xi = np.random.default_rng(1).uniform(-0.5, 0.5, x.size)
        floor = 4.0 * np.abs(K @ (np.finfo(float).eps * x * xi))
        is_u = self._free < self.ndofs_u
        rel = _ratio(float(np.linalg.norm(floor[is_u])), ev.ref_u)
        if not np.all(is_u):
            rel = max(rel, _ratio(float(np.linalg.norm(floor[~is_u])), ev.ref_p))
        return rel

    def _chord(self, ev: _Evaluation, t: float, new: _LoadGroup, old: _LoadGroup,
               floor: float, settings: NewtonSettings, residuals: list[float],
               increments: list[float]) -> tuple[_Evaluation, bool]:
        """Chord iterations with the last factorised tangent (:attr:`NewtonSettings.
        reuse_tangent`): ``(state, converged)``, the state the best one reached."""
        if self._chord_lu is None:
            return ev, False
        lu, tol = self._chord_lu
        free = self._free
        nu = self.ndofs_u
        best = ev
        last: float | None = None
        for _ in range(settings.max_chord):
            y = lu.scaled_solve(-ev.residual[free], refine=False)
            # the contraction of the simplified-Newton map, measured on its corrections in
            # the equilibrated variables (Deuflhard), not on the relative residual: in the
            # mixed u–p solid the first correction after a load change settles the forces
            # but leaves the volumetric constraint's second-order error, whose relative
            # residual stays near 1 (the palate: 0.5 → 0.96 → 0.02) while the corrections
            # shrink 300-fold
            size = float(np.linalg.norm(y))
            if last is not None and size > settings.chord_contraction * last:
                return best, False
            last = size
            dx = np.zeros(self.ndofs)
            dx[free] = lu.d * y
            inc = _relative_increment(ev.x[:nu], dx[:nu])
            if self.basis_p is not None:
                inc = max(inc, _relative_increment(ev.x[nu:], dx[nu:]))
            residuals.append(ev.relative)
            increments.append(inc)
            if ev.relative <= tol and inc <= settings.increment_rtol:
                return ev, True
            trial = self._evaluate(ev.x + dx, t, new, old, floor)
            if isinstance(trial, _Inversion):
                return best, False
            ev = trial
            if ev.relative < best.relative:
                best = ev
        return best, False

    def _newton(self, x0: np.ndarray, t: float, new: _LoadGroup, old: _LoadGroup,
                floor: float, settings: NewtonSettings) -> _Outcome:
        ev = self._evaluate(x0, t, new, old, floor)
        if isinstance(ev, _Inversion):
            return _Outcome(False, x0, 0, [], [], "the initial guess has an inverted element",
                            ev)
        residuals: list[float] = []
        increments: list[float] = []
        free = self._free
        nu = self.ndofs_u
        if settings.reuse_tangent:
            ev, done = self._chord(ev, t, new, old, floor, settings, residuals, increments)
            if done:
                return _Outcome(True, ev.x, 0, residuals, increments, min_det_F=ev.min_det_F,
                                floor=self._chord_lu[1] if self._chord_lu else 0.0)
        for it in range(settings.max_iterations + 1):
            K = self._tangent(ev, t, new, old)[free][:, free]
            lu = _EquilibratedLU(K)
            floor = self._round_off(K, ev)
            self.factorizations += 1
            if settings.reuse_tangent:
                self._chord_lu = (lu, max(settings.residual_rtol, floor))
            tol = max(settings.residual_rtol, floor)
            dx = np.zeros(self.ndofs)
            y = lu.scaled_solve(-ev.residual[free])
            dx[free] = lu.d * y
            x = ev.x
            inc = _relative_increment(x[:nu], dx[:nu])
            if self.basis_p is not None:
                inc = max(inc, _relative_increment(x[nu:], dx[nu:]))
            residuals.append(ev.relative)
            increments.append(inc)
            if ev.relative <= tol and inc <= settings.increment_rtol:
                return _Outcome(True, x, it, residuals, increments, min_det_F=ev.min_det_F,
                                floor=floor)
            last = residuals[-STAGNANT_ITERATIONS:]
            if (len(last) == STAGNANT_ITERATIONS and max(last) <= tol
                    and min(last) > 0.5 * max(last)):  # at its floor (increment_rtol)
                return _Outcome(True, x, it, residuals, increments, min_det_F=ev.min_det_F,
                                floor=floor)
            if it == settings.max_iterations:
                return _Outcome(False, x, it, residuals, increments,
                                f"no convergence in {settings.max_iterations} iterations")
            natural = settings.line_search == "natural"
            merit0 = float(np.linalg.norm(y if natural else lu.d * ev.residual[free]))
            alpha = 1.0
            trial: _Evaluation | _Inversion | None = None
            for _ in range(settings.max_backtracks + 1):
                trial = self._evaluate(x + alpha * dx, t, new, old, floor)
                if isinstance(trial, _Evaluation):
                    if settings.line_search == "none" or trial.relative <= tol:
                        break
                    if natural:  # Deuflhard's restricted natural monotonicity test
                        merit = float(np.linalg.norm(lu.scaled_solve(trial.residual[free],
                                                                     refine=False)))
                        if merit <= (1.0 - 0.25 * alpha) * merit0:
                            break
                    elif (float(np.linalg.norm(lu.d * trial.residual[free]))
                          <= (1.0 - 1e-4 * alpha) * merit0):  # Armijo on the residual
                        break
                elif settings.line_search == "none":
                    break
                alpha *= 0.5
            else:
                inversion = trial if isinstance(trial, _Inversion) else None
                return _Outcome(False, x, it + 1, residuals, increments,
                                "the line search found no step that reduces the residual"
                                + (" without inverting an element" if inversion else ""),
                                inversion)
            if isinstance(trial, _Inversion):
                return _Outcome(False, x, it + 1, residuals, increments,
                                "the Newton step inverts an element", trial)
            assert isinstance(trial, _Evaluation)
            ev = trial
        raise AssertionError("unreachable")  # pragma: no cover

    # ------------------------------------------------------------------ solving

    def solve(
        self,
        load: np.ndarray | None = None,
        *,
        pressures: Sequence[PressureLoad] | PressureLoad = (),
        body_force_N_m3: tuple[float, float] | None = None,
        initial: SolidState | None = None,
        n_steps: int = 1,
        newton: NewtonSettings | None = None,
    ) -> HyperelasticResult:
        """Equilibrium under the loads, reached by Newton's method with load stepping.

        Parameters
        ----------
        load
            Dead nodal load (N/m), shape ``(ndofs,)`` or ``(ndofs_u,)``, as
            :meth:`LinearElasticSolid.solve` takes (e.g. from :meth:`pressure_load` or
            :meth:`boundary_pressure_operator`); entries at constrained dofs are ignored.
        pressures
            Boundary pressures (:class:`PressureLoad`), follower or dead.
        body_force_N_m3
            Force per reference volume ``(b_x, b_y)`` (N/m³); gravity is ``(0, −ρ g)``.
        initial
            Start from this state. A :class:`HyperelasticResult` is the equilibrium of its
            ``loads``; the steps then go linearly from those loads to the new ones (a warm
            start, for sweeps). Any other :class:`SolidState` is only a first guess, the
            loads growing from zero. Default: the reference configuration, unloaded.
        n_steps
            Number of equal load steps (each halved on failure, down to
            ``1/(n_steps 2^max_halvings)``, and doubled again after a success). Newton starts
            each step from the secant extrapolation of the last two equilibria (from the last
            one if that inverts an element or fails).
        newton
            Solver settings for this solve (default: the solid's).

        Returns
        -------
        HyperelasticResult
            The converged state (a :class:`SolidState`) with its loads, Newton iterations and
            residual histories per load step and the smallest ``det F``.

        Raises
        ------
        airwayfsi.errors.LoadStepError
            A load step did not converge after the allowed halvings (the message gives the
            load fraction, the step, the iterations and the residual).
        airwayfsi.errors.InvertedElementError
            Every attempt of the failing step inverted an element (or the initial state has
            one); the message names the element and its centroid.
        airwayfsi.errors.InputError
            Loads of the wrong shape, unknown boundaries, ``n_steps < 1``.
        """
        settings = self.newton if newton is None else newton
        if not (isinstance(n_steps, int) and n_steps >= 1):
            raise InputError(f"n_steps must be an integer >= 1, got {n_steps!r}")
        loads = self._loads(load, pressures, body_force_N_m3)
        new = self._group(loads)
        old = self._group(initial.loads if isinstance(initial, HyperelasticResult)
                          else HyperelasticLoads())
        x = np.zeros(self.ndofs) if initial is None else self._state_vector(initial)
        start = self._evaluate(x, 0.0, new, old, 1.0)
        if isinstance(start, _Inversion):
            raise InvertedElementError("the initial state is inverted: "
                                       + self._inversion_message(start), start.element,
                                       start.centroid, start.det_F, 0.0)
        u0 = x[: self.ndofs_u]
        floor = float(np.linalg.norm(self._cells.stress_vector(
            _constitutive(self.material, start.H, start.p_q, False).P
        )[self._free_u])) if np.any(u0) else 0.0
        floor = floor if floor > 0.0 else 1.0

        dt0 = 1.0 / n_steps
        level = 0
        t = 0.0
        x_prev: np.ndarray | None = None
        t_prev = 0.0
        fractions: list[float] = []
        iterations: list[int] = []
        residuals: list[tuple[float, ...]] = []
        increments: list[tuple[float, ...]] = []
        floors: list[float] = []
        failed = 0
        min_det = start.min_det_F
        while t < 1.0:
            dt = dt0 / 2**level
            t1 = 1.0 if 1.0 - (t + dt) < 1e-12 else t + dt
            guess = x
            if x_prev is not None and t > t_prev:  # secant predictor
                extrapolated = x + (x - x_prev) * (t1 - t) / (t - t_prev)
                if self._inversion(self._gradient(extrapolated[: self.ndofs_u])) is None:
                    guess = extrapolated
            out = self._newton(guess, t1, new, old, floor, settings)
            if not out.converged and guess is not x:  # retry from the last equilibrium
                out = self._newton(x, t1, new, old, floor, settings)
            if out.converged:
                x_prev, t_prev, x, t = x, t, out.x, t1
                fractions.append(t1)
                iterations.append(out.iterations)
                residuals.append(tuple(out.residuals))
                increments.append(tuple(out.increments))
                floors.append(out.floor)
                min_det = out.min_det_F
                level = max(level - 1, 0)
                continue
            failed += 1
            if level < settings.max_halvings:
                level += 1
                continue
            step = len(fractions) + 1
            last = out.residuals[-1] if out.residuals else math.nan
            message = (f"load step {step} failed: load fraction {t:.6g} -> {t1:.6g} "
                       f"(step Δ = {t1 - t:.3g} after {level} halvings of 1/{n_steps}); "
                       f"Newton stopped after {out.iterations} iterations at relative "
                       f"residual {last:.3e} (tolerance {settings.residual_rtol:.1e}): "
                       f"{out.reason}")
            if out.inversion is not None:
                raise InvertedElementError(message + "; " + self._inversion_message(out.inversion),
                                           out.inversion.element, out.inversion.centroid,
                                           out.inversion.det_F, t1)
            raise LoadStepError(message, t, t1 - t, step, out.iterations, last)

        u, p = self._split(x)
        return HyperelasticResult(
            displacement=u.copy(), pressure=None if p is None else p.copy(), loads=loads,
            load_fractions=tuple(fractions), iterations=tuple(iterations),
            residuals=tuple(residuals), increments=tuple(increments),
            residual_floors=tuple(floors), failed_steps=failed,
            min_det_F=min_det)

    def solve_pressure(self, boundary: str, pressure: float | PressureFunction | np.ndarray,
                       *, follower: bool = True, **kwargs: Any) -> HyperelasticResult:
        """:meth:`solve` under one pressure (Pa) on a boundary (other loads in ``kwargs``)."""
        return self.solve(pressures=(PressureLoad(boundary, pressure, follower),), **kwargs)


def _conforms(solid: HyperelasticSolid) -> Solid:
    """Static check (mypy) that :class:`HyperelasticSolid` implements :class:`Solid`."""
    return solid

