"""Update strategies for the partitioned fixed-point iteration.

A strategy sees the current iterate ``d_k`` and residual ``r_k = S(F(d_k)) − d_k`` (structure
response to the fluid load minus the iterate) and returns the next iterate. Strategies are
small stateful objects; ``reset()`` is called before each coupled solve. All strategies are
judged on the same residual by the caller, so their iteration counts are comparable.

* :class:`ConstantRelaxation` ``d ← d + ω r``;
* :class:`AitkenRelaxation` the same with Aitken's dynamic ω;
* :class:`IQNILS` interface quasi-Newton with a least-squares inverse-Jacobian model built from
  the differences of past residuals (Degroote et al. 2009), QR-filtered, optionally reusing the
  columns of the previous solves (e.g. the previous points of a sweep), as in preCICE;
* :class:`NewtonStrategy` Newton on the reduced system ``r(d) = 0`` with the Jacobian
  ``∂r/∂d = −C ∂p/∂h − I`` supplied by the caller (compliance matrix ``C`` and the fluid
  model's pressure Jacobian), dense, or as a matrix-free operator (Newton–Krylov: each
  product one solve of the solid, the step from GMRES) where the compliance matrix would
  cost more than the solves.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.sparse.linalg import LinearOperator, gmres

from .._types import FloatArray

#: What a strategy may call for the Jacobian ``∂r/∂d``: a dense matrix, or a matrix-free
#: operator (Newton–Krylov).
JacobianFn = Callable[[], "FloatArray | LinearOperator"]


class Relaxation(Protocol):
    """A fixed-point update rule."""

    name: str

    def reset(self) -> None:
        """Forget the history (start of a new coupled solve)."""
        ...

    def update(self, d: FloatArray, r: FloatArray,
               jacobian: JacobianFn | None = None) -> FloatArray:
        """Next iterate from the iterate ``d`` and its residual ``r``; returns a new array.

        ``jacobian()``, when given, returns ``∂r/∂d`` (n, n) at ``d``; only Newton uses it.
        """
        ...

    def step_taken(self, fraction: float) -> None:
        """The caller took ``fraction`` (0 ≤ · < 1) of the last step (to keep the gap open)."""
        ...


@dataclass
class ConstantRelaxation:
    """``d_{k+1} = d_k + ω r_k`` with a fixed ``0 < ω ≤ 1``."""

    omega: float = 0.5
    name: str = "constant"

    def __post_init__(self) -> None:
        if not 0 < self.omega <= 1:
            raise ValueError(f"relaxation must be in (0, 1], got {self.omega!r}")

    def reset(self) -> None:
        """Nothing to forget."""

    def step_taken(self, fraction: float) -> None:
        """Nothing to adjust: the next step is ω r again."""

    def update(self, d: FloatArray, r: FloatArray,
               jacobian: JacobianFn | None = None) -> FloatArray:
        """Under-relaxed step."""
        return d + self.omega * r


@dataclass
class AitkenRelaxation:
    """Aitken's dynamic relaxation (Irons–Tuck / Küttler–Wall form).

    ``ω_k = −ω_{k−1} · r_{k−1}·(r_k − r_{k−1}) / |r_k − r_{k−1}|²``, started from ``omega0`` and
    clipped to ``[−omega_max, omega_max]`` (a negative factor is legitimate for an oscillating
    fixed point map), then ``d_{k+1} = d_k + ω_k r_k``.
    """

    omega0: float = 0.5
    omega_max: float = 2.0
    name: str = "aitken"
    _omega: float = field(default=0.0, init=False, repr=False)
    _r_prev: FloatArray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not 0 < self.omega0 <= 1:
            raise ValueError(f"relaxation must be in (0, 1], got {self.omega0!r}")
        self.reset()

    def reset(self) -> None:
        """Start again from ``omega0``."""
        self._omega = self.omega0
        self._r_prev = None

    def update(self, d: FloatArray, r: FloatArray,
               jacobian: JacobianFn | None = None) -> FloatArray:
        """Aitken-relaxed step."""
        if self._r_prev is not None:
            dr = r - self._r_prev
            denom = float(dr @ dr)
            if denom > 0:
                omega = -self._omega * float(self._r_prev @ dr) / denom
                self._omega = float(np.clip(omega, -self.omega_max, self.omega_max))
        self._r_prev = r.copy()
        return d + self._omega * r

    def step_taken(self, fraction: float) -> None:
        """The step taken was ``fraction·ω r``: Aitken's next factor builds on that."""
        self._omega *= fraction


@dataclass
class IQNILS:
    """Interface quasi-Newton, inverse Jacobian by least squares (IQN-ILS).

    With ``d̃_k = d_k + r_k`` the structure's output, the columns ``V = [Δr]`` and ``W = [Δd̃]``
    (differences of successive iterations, newest first) give the update
    ``d_{k+1} = d̃_k + W α`` with ``α = argmin ‖V α + r_k‖``. Columns whose ``|R_ii|`` in the QR
    factorisation of ``V`` falls below ``filter_eps · |R_00|`` are dropped (near-dependent
    information, QR1 filter). With no columns yet, ``d_{k+1} = d_k + omega0 r_k``. The columns
    of the last ``reuse`` solves are kept across :meth:`reset` (sweep points).

    Attributes
    ----------
    omega0 : float
        Relaxation of the first step, 0 < ω ≤ 1.
    reuse : int
        Number of previous solves whose columns are kept (0: start each solve afresh).
    filter_eps : float
        QR filter threshold (dimensionless).
    max_columns : int
        Cap on the number of columns (the oldest go first).
    """

    omega0: float = 0.5
    reuse: int = 0
    filter_eps: float = 1e-10
    max_columns: int = 100
    name: str = "iqn-ils"
    _v: list[FloatArray] = field(default_factory=list, init=False, repr=False)
    _w: list[FloatArray] = field(default_factory=list, init=False, repr=False)
    _old: list[tuple[list[FloatArray], list[FloatArray]]] = field(
        default_factory=list, init=False, repr=False)
    _prev: tuple[FloatArray, FloatArray] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not 0 < self.omega0 <= 1:
            raise ValueError(f"relaxation must be in (0, 1], got {self.omega0!r}")
        if self.reuse < 0:
            raise ValueError(f"iqn_reuse must be >= 0, got {self.reuse!r}")

    def reset(self) -> None:
        """Close the current solve: keep its columns for reuse, forget the last iterate."""
        if self._v:
            self._old.insert(0, (self._v, self._w))
        self._old = self._old[: self.reuse]
        self._v, self._w = [], []
        self._prev = None

    def _columns(self) -> tuple[list[FloatArray], list[FloatArray]]:
        v, w = list(self._v), list(self._w)
        for ov, ow in self._old:
            v += ov
            w += ow
        return v[: self.max_columns], w[: self.max_columns]

    def update(self, d: FloatArray, r: FloatArray,
               jacobian: JacobianFn | None = None) -> FloatArray:
        """Quasi-Newton step (relaxed step while there is no information yet)."""
        d_tilde = d + r
        if self._prev is not None:
            r_prev, dt_prev = self._prev
            self._v.insert(0, r - r_prev)
            self._w.insert(0, d_tilde - dt_prev)
        self._prev = (r.copy(), d_tilde.copy())
        v_cols, w_cols = self._columns()
        if not v_cols:
            return d + self.omega0 * r
        v = np.column_stack(v_cols)
        w = np.column_stack(w_cols)
        keep = np.arange(min(v.shape[1], v.shape[0]))  # at most as many columns as unknowns
        while True:
            q, rr = np.linalg.qr(v[:, keep])
            diag = np.abs(np.diag(rr))
            bad = np.nonzero(diag < self.filter_eps * max(diag.max(), 1e-300))[0]
            if bad.size == 0:
                break
            keep = np.delete(keep, bad[0])
            if keep.size == 0:
                return d + self.omega0 * r
        alpha = np.linalg.solve(rr, -(q.T @ r))
        return d_tilde + w[:, keep] @ alpha

    def step_taken(self, fraction: float) -> None:
        """Nothing to adjust: the columns are differences of what was really computed."""


@dataclass
class NewtonStrategy:
    """Newton's method on ``r(d) = 0``: ``d_{k+1} = d_k − J⁻¹ r_k``, ``J = ∂r/∂d``.

    The Jacobian comes from the caller (``jacobian()``): for a linear wall with compliance
    matrix ``C`` and a fluid model with pressure Jacobian ``P = ∂p/∂h``, ``J = −C P − I``.
    With ``broyden=True`` (a fluid model whose Jacobian is only approximate, or one whose
    exact Jacobian costs several solves), ``J`` is taken once per solve and then corrected by
    Broyden's rank-one updates ``J += (Δr − J Δd) Δdᵀ / (Δd·Δd)``. Without a Jacobian the step
    falls back to ``d + omega0 r``.
    """

    omega0: float = 0.5
    broyden: bool = False
    name: str = "newton"
    #: GMRES's relative tolerance for a matrix-free Jacobian (a
    #: :class:`scipy.sparse.linalg.LinearOperator`); its products are counted in
    #: ``krylov_products``.
    krylov_rtol: float = 1e-8
    krylov_products: int = field(default=0, init=False)
    krylov_unconverged: int = field(default=0, init=False)
    _jac: FloatArray | None = field(default=None, init=False, repr=False)
    _prev: tuple[FloatArray, FloatArray] | None = field(default=None, init=False, repr=False)

    def reset(self) -> None:
        """Forget the Broyden Jacobian and the last iterate."""
        self._jac = None
        self._prev = None

    def update(self, d: FloatArray, r: FloatArray,
               jacobian: JacobianFn | None = None) -> FloatArray:
        """Newton (or Broyden) step."""
        if jacobian is None:
            return d + self.omega0 * r
        if not self.broyden:
            jac = jacobian()
            if isinstance(jac, LinearOperator):
                return d - self._krylov(jac, r)
            return d - np.linalg.solve(jac, r)
        if self._jac is None:
            first = jacobian()
            if isinstance(first, LinearOperator):  # matrix-free: Newton–Krylov, no Broyden
                return d - self._krylov(first, r)
            self._jac = np.array(first, dtype=float)
        elif self._prev is not None:
            d_prev, r_prev = self._prev
            dd, dr = d - d_prev, r - r_prev
            denom = float(dd @ dd)
            if denom > 0:
                self._jac += np.outer(dr - self._jac @ dd, dd) / denom
        self._prev = (d.copy(), r.copy())
        return d - np.linalg.solve(self._jac, r)

    def step_taken(self, fraction: float) -> None:
        """Nothing to adjust: Broyden's update uses the iterates really taken (a damped
        Newton step)."""

    def _krylov(self, jac: LinearOperator, r: FloatArray) -> FloatArray:
        """``J⁻¹ r`` by restarted GMRES (4 cycles of 50; an inexact Newton step: a step that
        does not reach ``krylov_rtol`` is counted in ``krylov_unconverged`` and taken, the
        caller's convergence test judging it like any other)."""
        count = [0]

        def product(v: FloatArray) -> FloatArray:
            count[0] += 1
            return np.asarray(jac.matvec(v))

        op = LinearOperator(jac.shape, matvec=product, dtype=float)
        step, info = gmres(op, r, rtol=self.krylov_rtol, atol=0.0, restart=50, maxiter=4)
        self.krylov_products += count[0]
        self.krylov_unconverged += int(info != 0)
        return np.asarray(step)


STRATEGIES = ("aitken", "constant", "iqn-ils", "newton")


def make_relaxation(strategy: str, relaxation: float, reuse: int = 0,
                    broyden: bool = False) -> Relaxation:
    """Build a strategy by name: ``"aitken"``, ``"constant"``, ``"iqn-ils"`` or ``"newton"``."""
    if strategy == "aitken":
        return AitkenRelaxation(omega0=relaxation)
    if strategy == "constant":
        return ConstantRelaxation(omega=relaxation)
    if strategy == "iqn-ils":
        return IQNILS(omega0=relaxation, reuse=reuse)
    if strategy == "newton":
        return NewtonStrategy(omega0=relaxation, broyden=broyden)
    raise ValueError(f"coupling.strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
