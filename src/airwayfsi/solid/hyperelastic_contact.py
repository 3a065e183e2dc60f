r"""Frictionless unilateral contact of a hyperelastic solid with a rigid obstacle.

Candidate nodes ``i`` (displacement nodes that may touch; dofs ``(2, m)``) at the deformed
positions ``x_i = X_i + u_i`` have the gap ``h_i = h(x_i) ≥ 0`` to the obstacle, measured along
the unit direction ``e_i = e(x_i)`` from the node towards it (``∂h/∂x = −e`` where the closest
point slides along the obstacle or is a vertex of it). A node in contact carries the nodal force
``−λ_i e_i`` (N/m per unit depth, ``λ_i ≥ 0``): normal to the obstacle, pushing the body away
from it, a dead load of the equilibrium ``R(u) = f_int(u) − f_ext(u) + Σ λ_i e_i = 0``. The
Signorini conditions hold node by node:

.. math::  h_i \ge 0, \quad λ_i \ge 0, \quad λ_i h_i = 0 .

**Method** (a semi-smooth Newton method on the forces, with the equilibrium solved exactly at
each iterate): from the forces ``λ^k`` solve the equilibrium ``u^k`` (Newton, warm-started from
the last one) and its gaps ``h^k``; linearise ``h(λ) ≈ h^k + W (λ − λ^k)`` with the normal
flexibility of the candidates at ``u^k``

.. math::  W_{ji} = e_j^T \big(K(u^k)^{-1}\big)_{ji}\, e_i

(``K`` the consistent tangent with its follower-load stiffness; one factorisation, one
back-substitution per candidate), and take ``λ^{k+1}`` from the linear complementarity problem
``h^k + W (λ − λ^k) ≥ 0, λ ≥ 0`` by the primal–dual active set method
(:func:`~airwayfsi.solid.contact.solve_lcp`, exact). For a straight obstacle (``e`` constant)
this is Newton's method on the semi-smooth system ``min(λ, c h(λ)) = 0``; it stops once the
equilibrium of ``λ^k`` itself meets the conditions: ``λ ≥ 0`` exactly, the penetration
``max(−h)`` and the gap of the nodes in contact ``max |h_A|`` at most ``gap_tolerance_m``, and
(for a curved obstacle) the force directions those of the obstacle at the solution to
``direction_tolerance``. Nothing is penalised.

**Where an equilibrium under trial forces fails** (there may be none: when a load step presses
new nodes onto the obstacle, the forces of the nodes already in contact cannot hold the body
off it, and a soft structure pushed past its limit point has no equilibrium without that
support), the step goes to a monolithic Newton method on the displacement, the pressure and
the forces together, each step's contact conditions solved exactly on its linearisation (an
LCP with ``W = Bᵀ K⁻¹ B``, :func:`_monolithic`): the nodes in contact are held on the obstacle
inside every step. Once its nodes in contact repeat and its correction is below 1e-6 it hands
its state and forces to the semi-smooth iteration, whose conditions above are the result's.
On the Hertz case it converges quadratically (measured: 3 iterations to the semi-smooth
contact's forces within 2e-15; the test asserts ≤ 5 and 1e-10); on the neo-Hookean velum
closed by 600 Pa (the slow test) and 900 Pa (``benchmarks/RESULTS.md`` §7d) of tissue
pressure, only linearly, the residual about halving per iteration (measured; a nearly
singular constrained tangent at the solution), which is why it is a fallback and not the
method. Its success there is fragile: computing the semi-smooth iteration's ``W`` as the
product ``Bᵀ (K⁻¹ B)`` instead of from its two nonzero rows per column, equal to round-off,
made the 600 Pa case fail.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..errors import ContactError, InvertedElementError, SolidSolveError
from .contact import solve_lcp
from .hyperelastic import (
    HyperelasticLoads,
    HyperelasticResult,
    HyperelasticSolid,
    NewtonSettings,
    PressureLoad,
)

#: ``points (2, m) → (h (m,) in m, e (2, m) unit directions from the points to the obstacle)``.
ObstacleGap = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True, eq=False)
class ObstacleContact:
    """A hyperelastic solid in equilibrium against a rigid obstacle.

    Attributes
    ----------
    state : HyperelasticResult
        The equilibrium with the contact forces among its loads (``state.loads.nodal``).
    force_N_m : (m,) array
        ``λ`` at each candidate node (N/m per unit depth), ≥ 0.
    direction : (2, m) array
        The unit directions ``e`` from the nodes to the obstacle the forces act along (the
        force on node ``i`` is ``−λ_i e_i``).
    gap_m : (m,) array
        The gaps of the equilibrium (m).
    active : (m,) bool array
        Nodes in contact (``λ_i > 0``).
    iterations : int
        Semi-smooth Newton iterations (equilibria solved).
    newton_iterations : int
        The solid's Newton iterations, summed over them.
    """

    state: HyperelasticResult
    force_N_m: np.ndarray
    direction: np.ndarray
    gap_m: np.ndarray
    active: np.ndarray
    iterations: int
    newton_iterations: int

    @property
    def nodal_force_N_m(self) -> np.ndarray:
        """The contact force on each candidate node, ``−λ e`` (2, m) (N/m)."""
        return -self.force_N_m * self.direction


def _free_map(solid: HyperelasticSolid) -> tuple[np.ndarray, np.ndarray]:
    """The unconstrained dofs and, for every dof, its index among them (−1 if constrained)."""
    free = np.setdiff1d(np.arange(solid.ndofs), solid.dirichlet_dofs)
    where = np.full(solid.ndofs, -1, dtype=np.int64)
    where[free] = np.arange(free.size)
    return free, where


def _direction_matrix(where: np.ndarray, dofs: np.ndarray, direction: np.ndarray,
                      n_free: int) -> np.ndarray:
    """``B`` (n_free, m): column ``i`` the unit direction ``e_i`` at node ``i``'s free dofs
    (``where`` maps a dof to its free index, −1 where constrained)."""
    B = np.zeros((n_free, dofs.shape[1]))
    for a in range(2):
        ok = where[dofs[a]] >= 0
        B[where[dofs[a][ok]], np.flatnonzero(ok)] += direction[a, ok]
    return B


def normal_flexibility(solid: HyperelasticSolid, state: HyperelasticResult, node_dofs: np.ndarray,
                       direction: np.ndarray) -> np.ndarray:
    """``W`` (m, m) in m per N/m: the gap change of node ``j`` per unit force ``−e_i`` on node
    ``i`` at the equilibrium ``state`` (module docstring); constrained dofs do not move."""
    dofs = np.asarray(node_dofs, dtype=np.int64)
    free, where = _free_map(solid)
    K = sp.csc_matrix(solid.tangent(state, state.loads)[free][:, free])
    sol = splu(K).solve(_direction_matrix(where, dofs, direction, free.size))  # K⁻¹ B
    W = np.zeros((dofs.shape[1],) * 2)
    for a in range(2):  # Bᵀ K⁻¹ B from its two nonzero rows per column
        ok = where[dofs[a]] >= 0
        W[ok] += direction[a, ok][:, None] * sol[where[dofs[a][ok]]]
    return W


def _scaled(load: PressureLoad, t: float) -> PressureLoad:
    """``t`` times a pressure load."""
    p = load.pressure
    if callable(p):
        def scaled(x: np.ndarray, y: np.ndarray, p: Callable[..., np.ndarray] = p
                   ) -> np.ndarray:
            return t * np.asarray(p(x, y))
        return replace(load, pressure=scaled)
    return replace(load, pressure=t * np.asarray(p) if isinstance(p, np.ndarray) else t * p)


def solve_with_obstacle(
    solid: HyperelasticSolid,
    node_dofs: np.ndarray,
    gap: ObstacleGap,
    gap_tolerance_m: float,
    *,
    load: np.ndarray | None = None,
    pressures: Sequence[PressureLoad] = (),
    initial: HyperelasticResult | None = None,
    force_N_m: np.ndarray | None = None,
    n_steps: int = 1,
    newton: NewtonSettings | None = None,
    direction_tolerance: float = 1e-8,
    max_iterations: int = 40,
    max_halvings: int = 6,
) -> ObstacleContact:
    """The equilibrium of ``solid`` under the loads with frictionless contact of the candidate
    nodes against the obstacle ``gap`` (module docstring).

    From rest (no ``initial``) the loads grow in ``n_steps`` equal steps, each solved with
    contact from the last (the forces scaled with the load as the predictor), so that no
    equilibrium is ever sought far across the obstacle (where there may be none); a step that
    fails is halved, at most ``max_halvings`` times. A warm start (``initial``) goes to the new
    loads in one step.

    Parameters
    ----------
    solid : HyperelasticSolid
        The nonlinear solid.
    node_dofs : (2, m) int array
        The ``u_x`` and ``u_y`` dofs of each candidate node (leave fully clamped nodes out).
    gap : callable
        ``points (2, m) → (h (m,), e (2, m))``: the gap (m) and the unit direction from each
        point to the obstacle.
    gap_tolerance_m : float
        Accepted penetration and gap of the nodes in contact (m), > 0.
    load, pressures, newton
        As for :meth:`HyperelasticSolid.solve` (the dead nodal load without contact).
    initial : HyperelasticResult, optional
        Warm start: the equilibrium to continue from (its loads to the new ones).
    force_N_m : (m,) array, optional
        The starting forces ``λ⁰`` (default 0), e.g. the last solve's.
    n_steps : int
        Load steps from rest.
    direction_tolerance : float
        Accepted change of the force directions ``|e(x) − e|`` at the nodes in contact.
    max_iterations : int
        Semi-smooth Newton iterations per step.

    Raises
    ------
    ContactError
        The conditions are not met after ``max_iterations`` (the message gives the penetration,
        the gap in contact and the nodes in contact), or the active-set method failed.
    airwayfsi.errors.SolidSolveError
        An equilibrium that failed after ``max_halvings`` halvings of the load step.
    ValueError
        Shapes that do not match, a non-positive tolerance.
    """
    dofs = np.asarray(node_dofs, dtype=np.int64)
    if dofs.ndim != 2 or dofs.shape[0] != 2:
        raise ValueError(f"node_dofs must have shape (2, m), got {dofs.shape}")
    if not gap_tolerance_m > 0:
        raise ValueError(f"gap_tolerance_m must be > 0, got {gap_tolerance_m!r}")
    if not (isinstance(n_steps, int) and n_steps >= 1):
        raise ValueError(f"n_steps must be an integer ≥ 1, got {n_steps!r}")
    m = dofs.shape[1]
    base = np.zeros(solid.ndofs)
    if load is not None:
        f = np.asarray(load, dtype=float)
        base[: f.size] += f
    lam = np.zeros(m) if force_N_m is None else np.array(force_N_m, dtype=float, copy=True)
    if lam.shape != (m,) or np.any(lam < 0):
        raise ValueError(f"force_N_m must be (m,) = ({m},) and ≥ 0")
    args: _Args = (solid, dofs, gap, gap_tolerance_m, newton, direction_tolerance,
                   max_iterations)
    if initial is not None:
        return _robust(args, base, tuple(pressures), initial, lam)[0]
    t, dt0, level = 0.0, 1.0 / n_steps, 0
    state: HyperelasticResult | None = None
    out: ObstacleContact | None = None
    steps = newton_its = 0
    quick = False  # after a step that needed the monolithic Newton (:func:`_robust`)
    while t < 1.0:
        t1 = 1.0 if 1.0 - (t + dt0 / 2**level) < 1e-12 else t + dt0 / 2**level
        guess = lam * (t1 / t) if t > 0 else lam
        try:
            out, used = _robust(args, t1 * base, tuple(_scaled(p, t1) for p in pressures),
                                state, guess, quick)
            quick = quick or used
        except SolidSolveError:
            quick = True
            if level >= max_halvings:
                raise
            level += 1
            continue
        steps += out.iterations
        newton_its += out.newton_iterations
        state, lam, t = out.state, out.force_N_m, t1
        level = max(level - 1, 0)
    assert out is not None
    return replace(out, iterations=steps, newton_iterations=newton_its)


#: ``_semismooth``'s settings: solid, node dofs, gap, gap tolerance, Newton settings,
#: direction tolerance, iterations.
_Args = tuple[HyperelasticSolid, np.ndarray, ObstacleGap, float, "NewtonSettings | None",
              float, int]


def _robust(args: _Args, base: np.ndarray, pressures: tuple[PressureLoad, ...],
            initial: HyperelasticResult | None, lam: np.ndarray, quick: bool = False
            ) -> tuple[ObstacleContact, bool]:
    """:func:`_semismooth`; where its equilibrium under the trial forces fails (there may be
    none: the forces of too few nodes cannot hold the body off the obstacle), the monolithic
    Newton (:func:`_monolithic`) from the same start, whose steps hold the nodes in contact
    on the obstacle, and :func:`_semismooth` again from its state and forces, to the same
    conditions. With ``quick`` (a solve whose earlier load step needed it) the first try
    halves the solid's load step at most twice, so that it fails sooner. Returns the contact
    and whether the monolithic Newton was used."""
    solid, dofs, gap, tol, newton, turn, its_max = args
    first = args
    if quick:
        settings = solid.newton if newton is None else newton
        first = (solid, dofs, gap, tol,
                 replace(settings, max_halvings=min(2, settings.max_halvings)), turn, its_max)
    try:
        return _semismooth(*first, base, pressures, initial, lam), False
    except ContactError:  # the iteration itself did not converge: reported as it is
        raise
    except SolidSolveError as err:  # an equilibrium under trial forces failed
        failure = err
    try:
        state, lam1, its = _monolithic(solid, dofs, gap, tol, newton, base, pressures,
                                       initial, lam)
    except SolidSolveError as second:  # the first failure, the fallback's in its notes
        failure.add_note(f"the monolithic contact Newton from the same start: {second}")
        raise failure from failure.__cause__
    out = _semismooth(*args, base, pressures, state, lam1)
    return replace(out, iterations=out.iterations + its), True


def _monolithic(solid: HyperelasticSolid, dofs: np.ndarray, gap: ObstacleGap,
                gap_tolerance_m: float, newton: NewtonSettings | None, base: np.ndarray,
                pressures: tuple[PressureLoad, ...], initial: HyperelasticResult | None,
                lam: np.ndarray, max_iterations: int | None = None,
                increment_rtol: float = 1e-6
                ) -> tuple[HyperelasticResult, np.ndarray, int]:
    r"""Newton's method on the displacement, the pressure and the contact forces together, the
    contact conditions of each step solved exactly on its linearisation (a sequential LCP):
    with ``R(x, λ) = f_int − f_ext + B λ`` (``B`` the directions ``e_i`` at the nodes' dofs,
    ``∂h/∂x = −Bᵀ``) and the tangent ``K`` at the iterate, the step without contact forces
    ``δx₀ = −K⁻¹ (R − B λ)`` and the new forces ``λ'`` from

    .. math::  h − Bᵀ δx₀ + W λ' \ge 0, \quad λ' \ge 0, \quad λ'ᵀ(h − Bᵀ δx₀ + W λ') = 0,
               \qquad W = Bᵀ K⁻¹ B,

    then ``δx = δx₀ − K⁻¹ B λ'``. Unlike :func:`_semismooth` no iterate is the equilibrium of
    trial forces alone, which may not exist (too few nodes in contact to hold the body off
    the obstacle); the nodes in contact are held on it inside every step. A step that
    inverts an element is halved. Stops once the nodes in contact repeat and the correction
    is at most ``increment_rtol`` of the displacement (at most ``max_iterations``, default
    twice the solid's Newton iterations per load step): it hands over to :func:`_semismooth`,
    whose conditions are the result's; returns the state (its loads carry the forces), the
    forces and the iterations."""
    settings = solid.newton if newton is None else newton
    if max_iterations is None:
        max_iterations = 2 * settings.max_iterations
    nu = solid.ndofs_u
    x_ref = np.asarray(solid.basis_u.doflocs)[:, dofs[0]]
    free, where = _free_map(solid)
    x = np.zeros(solid.ndofs)
    if initial is not None:
        x[:nu] = np.asarray(initial.displacement)
        if initial.pressure is not None:
            x[nu:] = np.asarray(initial.pressure)
    lam = np.array(lam, dtype=float, copy=True)

    def loads_of(lam_: np.ndarray, e_: np.ndarray) -> HyperelasticLoads:
        f = base.copy()
        np.add.at(f, dofs[0], -lam_ * e_[0])
        np.add.at(f, dofs[1], -lam_ * e_[1])
        return HyperelasticLoads(nodal=f, pressures=pressures)

    def state_of(x_: np.ndarray, loads: HyperelasticLoads) -> HyperelasticResult:
        return HyperelasticResult(displacement=x_[:nu].copy(),
                                  pressure=None if solid.ndofs == nu else x_[nu:].copy(),
                                  loads=loads)

    active_prev: np.ndarray | None = None
    inc = np.inf
    for it in range(1, max_iterations + 1):
        h, e = gap(x_ref + x[:nu][dofs])
        loads = loads_of(lam, e)
        state = state_of(x, loads)
        R_all, K_all = solid.residual_and_tangent(state, loads)
        R, K = R_all[free], sp.csc_matrix(K_all[free][:, free])
        Bm = _direction_matrix(where, dofs, e, free.size)
        try:
            sol = splu(K).solve(np.column_stack([-(R - Bm @ lam), Bm]))
        except RuntimeError as exc:
            raise SolidSolveError(f"contact (monolithic Newton): singular tangent in "
                                  f"iteration {it}: {exc}") from exc
        dx0, KB = sol[:, 0], sol[:, 1:]
        W = Bm.T @ KB
        diag = np.diag(W)
        cand = np.flatnonzero(diag > 1e-9 * float(np.max(diag)))
        lcp = solve_lcp(W[np.ix_(cand, cand)], h[cand] - Bm[:, cand].T @ dx0)
        lam_new = np.zeros_like(lam)
        lam_new[cand] = lcp.force
        dx = np.zeros(solid.ndofs)
        dx[free] = dx0 - KB @ lam_new
        inc = float(np.linalg.norm(dx[:nu])) / max(float(np.linalg.norm(x[:nu])), 1e-300)
        alpha = 1.0  # a step that inverts an element is halved
        for _ in range(settings.max_backtracks + 1):
            try:
                solid.check_inversion(state_of(x + alpha * dx, loads))
                break
            except InvertedElementError:
                alpha *= 0.5
        else:
            raise SolidSolveError(f"contact (monolithic Newton): every step inverts an element "
                                  f"in iteration {it}")
        x = x + alpha * dx
        lam = lam + alpha * (lam_new - lam)
        active = lam > 0
        if (active_prev is not None and np.array_equal(active, active_prev)
                and inc <= increment_rtol):
            _, e = gap(x_ref + x[:nu][dofs])
            return state_of(x, loads_of(lam, e)), lam, it
        active_prev = active
    raise SolidSolveError(f"contact (monolithic Newton): not converged after {max_iterations} "
                          f"iterations (last correction {inc:.3g} relative)")


def _semismooth(solid: HyperelasticSolid, dofs: np.ndarray, gap: ObstacleGap,
                gap_tolerance_m: float, newton: NewtonSettings | None,
                direction_tolerance: float, max_iterations: int, base: np.ndarray,
                pressures: tuple[PressureLoad, ...], initial: HyperelasticResult | None,
                lam: np.ndarray) -> ObstacleContact:
    """The semi-smooth Newton iterations at one load (module docstring)."""
    m = dofs.shape[1]
    x_ref = np.asarray(solid.basis_u.doflocs)[:, dofs[0]]
    state = initial
    u0 = np.zeros(solid.ndofs_u) if initial is None else np.asarray(initial.displacement)
    h, e = gap(x_ref + u0[dofs])
    newton_its = 0
    pen = act = turn = np.inf
    for it in range(1, max_iterations + 1):
        f = base.copy()
        np.add.at(f, dofs[0], -lam * e[0])
        np.add.at(f, dofs[1], -lam * e[1])
        state = solid.solve(f, pressures=pressures, initial=state, newton=newton)
        newton_its += int(sum(state.iterations))
        h, e_new = gap(x_ref + np.asarray(state.displacement)[dofs])
        on = lam > 0
        pen = max(0.0, float(-np.min(h))) if m else 0.0
        act = float(np.max(np.abs(h[on]))) if np.any(on) else 0.0
        turn = float(np.max(np.abs(e_new[:, on] - e[:, on]))) if np.any(on) else 0.0
        if pen <= gap_tolerance_m and act <= gap_tolerance_m and turn <= direction_tolerance:
            return ObstacleContact(state, lam, e, h, on, it, newton_its)
        e = e_new
        # the LCP on the nodes in contact and those within the deepest penetration of the
        # obstacle (a node beyond that reach that penetrates next joins at the next iteration)
        near = np.flatnonzero(on | (h < max(pen, gap_tolerance_m)))
        W = normal_flexibility(solid, state, dofs[:, near], e[:, near])
        # nodes their own force does not move (held by a constraint) carry none
        diag = np.diag(W)
        keep = diag > 1e-9 * float(np.max(diag))
        cand, W = near[keep], W[np.ix_(keep, keep)]
        lcp = solve_lcp(W, h[cand] - W @ lam[cand])
        lam = np.zeros(m)
        lam[cand] = lcp.force
    raise ContactError(
        f"contact with the obstacle: not converged after {max_iterations} semi-smooth Newton "
        f"iterations: penetration {pen:.3g} m, gap in contact {act:.3g} m (tolerance "
        f"{gap_tolerance_m:.3g} m), direction change {turn:.3g} (tolerance "
        f"{direction_tolerance:.3g}); {int(np.sum(lam > 0))} of {m} nodes in contact")
