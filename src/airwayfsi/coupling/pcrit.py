r"""The passive critical closing pressure: the uniform intraluminal pressure that closes the lumen.

With no flow the pressure in the airway is uniform, ``p(x) = p_l`` (gauge), and the tissue's
other faces carry their reference (tissue) pressure. The *passive* Pcrit is the ``p_l`` at which
the smallest gap of the deformed wall reaches zero,

.. math::  \min_x h(x; p_l) = 0 ,

found by bracketing downwards from ``p_l = 0`` (from a first-order estimate: the gap's slope
in ``p_l``) and Brent's method on the bracket. For a Winkler wall ``h = h_rest + (p_l − p_t)/k``
it is ``p_t − k·h_c``; for a first-order wall on a linear solid ``h`` is affine in ``p_l`` and
the first estimate is the answer; an exact-geometry wall (its stations on the moved surface,
the pressure a follower load) needs the root find, each evaluation a fixed point
``z = response(p_l, z)`` by safe steps. Beyond closure such a wall has no open state (the safe
iteration drives its gap to zero): the root is where the open states cease; when their gap was
closing there (below 1 % of the unloaded gap) a secant through two open states near the end
refines it, otherwise (a snap-through) ``gap_before_m`` says how open the last one was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .._types import FloatArray
from ..errors import ConvergenceError, PcritError, SolveError
from ..fluid.base import FluidSolution
from .iteration import safe_step
from .relaxation import AitkenRelaxation
from .walls import Wall


@dataclass(frozen=True)
class PassivePcrit:
    """The passive closing pressure of a wall.

    Attributes
    ----------
    pressure_Pa : float
        The uniform intraluminal pressure (Pa, gauge) at which the lumen closes.
    closure_x_m : float
        Where it closes (m, streamwise).
    gap_unloaded_m : float
        The smallest gap at ``p_l = 0`` (m): at rest when the tissue pressure is 0.
    gap_before_m : float
        The smallest gap of the last open state found (m): near 0 when the lumen closes
        continuously, finite at a snap-through.
    evaluations : int
        Wall states computed.
    """

    pressure_Pa: float
    closure_x_m: float
    gap_unloaded_m: float
    gap_before_m: float
    evaluations: int


def uniform_pressure_state(wall: Wall, pressure_Pa: float, tolerance: float = 1e-10,
                           max_iterations: int = 200, gap_keep_fraction: float = 0.5,
                           closure_gap_fraction: float = 1e-3
                           ) -> tuple[FloatArray, bool]:
    """The wall's state under the uniform pressure ``pressure_Pa`` on its wetted surface: the
    fixed point ``z = response(p, z)`` by Aitken-relaxed safe steps (one response for a
    first-order wall; :func:`~airwayfsi.coupling.iteration.safe_step`).

    Returns ``(z, closed)``: ``closed`` when the iterations drive the smallest gap below
    ``closure_gap_fraction`` of the unloaded one (no open state at this pressure).

    Raises
    ------
    ConvergenceError
        When the iteration has not settled after ``max_iterations``.
    """
    z = np.zeros(wall.state_size)
    h_ref = float(np.min(wall.channel(z).h_m))

    def respond(state: FloatArray) -> FloatArray:
        ch = wall.channel(state)
        i = int(np.argmin(ch.h_m))
        load = FluidSolution(ch.x_m, np.full(ch.x_m.size, float(pressure_Pa)), 0.0,
                             float(ch.x_m[i]), float(ch.h_m[i]), None, 0.0, "uniform")
        return np.asarray(wall.response(load, state))

    # a wall whose response does not depend on its state (first order): one response, kept
    # even where its gap is negative (the affine continuation beyond closure, a root function)
    z1 = respond(z)
    if np.array_equal(respond(z1), z1):
        return z1, False
    relax = AitkenRelaxation(omega0=1.0)
    change = np.inf
    for _ in range(max_iterations):
        z_new = respond(z)
        change = float(np.linalg.norm(z_new - z)) / max(float(np.linalg.norm(z_new)), 1e-300)
        if change < tolerance and float(np.min(wall.channel(z_new).h_m)) > 0:
            return z_new, False
        z, alpha = safe_step(wall, z, relax.update(z, z_new - z), gap_keep_fraction, 40)
        if alpha < 1.0:
            relax.step_taken(alpha)
        if alpha == 0.0 or float(np.min(wall.channel(z).h_m)) < closure_gap_fraction * h_ref:
            return z, True
    raise ConvergenceError(
        f"the wall under a uniform pressure of {pressure_Pa:.6g} Pa did not settle in "
        f"{max_iterations} iterations (relative change {change:.3g}, tolerance "
        f"{tolerance:g})", float(pressure_Pa), max_iterations, [])


def passive_pcrit(wall: Wall, lowest_Pa: float = -1e5, xtol_Pa: float = 1e-6,
                  growth: float = 1.25) -> PassivePcrit:
    """The passive Pcrit of ``wall`` (module docstring), searched over
    ``lowest_Pa ≤ p_l ≤ 0``.

    The bracket: from a quarter of the first-order estimate ``−h(0)/(dh/dp_l)``, the suction
    grows by ``growth`` per step until the lumen closes; then Brent's method. A first-order
    wall whose gap is affine in ``p_l`` stops at the estimate.

    Raises
    ------
    PcritError
        The lumen does not close in that range (the message names it), or a state on the way
        did not converge (the message names its pressure).
    ValueError
        ``lowest_Pa`` not negative, ``growth`` not above 1.
    """
    if not lowest_Pa < 0:
        raise ValueError(f"lowest_Pa must be < 0, got {lowest_Pa!r}")
    if not growth > 1:
        raise ValueError(f"growth must be > 1, got {growth!r}")
    count = 0

    def gap(p: float) -> tuple[float, float]:
        """Smallest gap and where; −1 m where no open state exists (driven closed)."""
        nonlocal count
        count += 1
        try:
            z, closed = uniform_pressure_state(wall, p)
        except (ConvergenceError, SolveError) as err:
            raise PcritError(f"passive Pcrit: the wall state at p_l = {p:.6g} Pa failed: "
                             f"{err}") from err
        ch = wall.channel(z)
        i = int(np.argmin(ch.h_m))
        return (-1.0 if closed else float(ch.h_m[i])), float(ch.x_m[i])

    h0, _ = gap(0.0)
    if h0 <= 0:
        raise PcritError(f"passive Pcrit: the lumen is closed at p_l = 0 (smallest gap "
                         f"{h0:.3g} m)")
    probe = max(1e-4 * abs(lowest_Pa), 1e-3)
    slope = (h0 - gap(-probe)[0]) / probe  # m per Pa of suction
    guess = -h0 / slope if slope > 0 else lowest_Pa
    if lowest_Pa < guess:
        h_guess, x_guess = gap(guess)
        if abs(h_guess) <= 1e-12 * h0:
            return PassivePcrit(float(guess), x_guess, h0, 0.0, count)
    hi, lo = 0.0, max(0.25 * guess, lowest_Pa) if guess < 0 else lowest_Pa
    h_lo, x_lo = gap(lo)
    while h_lo > 0 and lo > lowest_Pa:
        hi, lo = lo, max(growth * lo, lowest_Pa)
        h_lo, x_lo = gap(lo)
    if h_lo > 0:
        raise PcritError(
            f"passive Pcrit: the lumen does not close for uniform intraluminal pressures from "
            f"0 down to {lowest_Pa:.6g} Pa (smallest gap there {h_lo:.3g} m, {h0:.3g} m at "
            "p_l = 0)")
    if h_lo == 0:
        return PassivePcrit(float(lo), x_lo, h0, 0.0, count)
    p = float(brentq(lambda q: gap(q)[0], lo, hi, xtol=xtol_Pa, rtol=1e-14))
    h_p, x_p = gap(p)
    p_open, h_open = p, h_p
    if h_p < 0:  # the open states cease at p: the last open one
        p_open = p + xtol_Pa
        h_open, x_p = gap(p_open)
    if h_open <= 1e-9 * h0:  # a continuous root (an affine or smooth gap)
        return PassivePcrit(p, x_p, h0, max(h_open, 0.0), count)
    if h_open < 0.01 * h0:
        # closing continuously: the secant through two open states near the end
        p_b = p_open + 0.01 * abs(p_open)
        h_b = gap(p_b)[0]
        if h_b > h_open:
            p = p_open - h_open * (p_b - p_open) / (h_b - h_open)
    return PassivePcrit(p, x_p, h0, h_open, count)


def passive_closing_curve(wall: Wall, pressures_Pa: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """The smallest gap (m) of the wall under each uniform intraluminal pressure (Pa), and
    whether the lumen is closed there (then the gap is NaN): the curve behind a passive Pcrit.
    """
    gaps = np.full(len(pressures_Pa), np.nan)
    closed = np.zeros(len(pressures_Pa), dtype=bool)
    for i, p in enumerate(pressures_Pa):
        z, shut = uniform_pressure_state(wall, float(p))
        h = float(np.min(wall.channel(z).h_m))
        closed[i] = shut or h <= 0
        if not closed[i]:
            gaps[i] = h
    return gaps, closed
