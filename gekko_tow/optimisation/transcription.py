"""The discretised problem both back ends solve: GEKKO's IMODE 6 semantics, as numbers.

GEKKO (APM) transcribes the problem by orthogonal collocation on each step between two time
points: ``NODES`` points at Gauss–Lobatto positions τ (both ends included), the derivatives
interpolated at the points after the first, so a state's values X at those points satisfy
X − x₀ = h·M·Ẋ, M integrating the Lagrange polynomials.  The equations hold at those points,
the objective sums every one of them (not weighted by Δt), an MV with MV_TYPE = 1 is linear
in τ between its two time-point values (MV_TYPE = 0: the step's end value at its end point, the
previous one inside), and a Param holds the previous time point's value inside a step.  The CV
dead-bands are L1 slacks on Σ WSPHI·max(0, y − tr_hi) + WSPLO·max(0, tr_lo − y) with the
reference trajectories TAU·ṫr + tr = SP (TR_INIT = 0: tr = SP from t = 0; 2: re-centred on
y(0) ± TR_OPEN·(SPHI − SPLO)/2 at every solve; we open them only for a CV outside its band at
t = 0, from y(0) itself, TR_OPEN = 0, see :func:`tr_init_at`), DCOST is Σ DCOST·|Δu| per time point and DMAX
a hard bound on |Δu|.  These were measured on the local APM (see the README's back-end notes).

GEKKO applies them itself; the CasADi back end builds its NLP from the functions here, so the
two solve one problem: the same grid, points, weights, bands and reference trajectories.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre

from .problem import MPCTuning, TrackingProblem

HEADING_RATE_EPS = 1e-2  # (m/s)²: keeps ψ̇'s denominator positive in vertical flight
AIRSPEED_FLOOR = 1.0  # m/s: V_a's hard lower bound, so γ_a and ψ̇ stay defined
GAMMA_BOUND = 1.4  # rad: |γ_a|'s hard bound (γ_a is solved from V_a sin γ_a = -v_d)
TR_OPEN = 0.0  # a re-centred reference trajectory starts at y(0) itself (APM's default 1: the band's width)


def lobatto(nodes: int) -> np.ndarray:
    """GEKKO's collocation positions τ ∈ [0, 1] for ``nodes`` points per step (ends included)."""
    if nodes == 2:
        return np.array([0.0, 1.0])
    inner = legendre.Legendre.basis(nodes - 1).deriv().roots()
    return np.concatenate([[0.0], (np.sort(inner.real) + 1) / 2, [1.0]])


def collocation_matrix(nodes: int) -> np.ndarray:
    """M, (n−1)×(n−1): X_i − x₀ = h Σ_j M_ij Ẋ_j over the points after the first (NODES = 2:
    implicit Euler, M = [[1]])."""
    tau = lobatto(nodes)[1:]
    matrix = np.empty((tau.size, tau.size))
    for j in range(tau.size):
        others = np.delete(tau, j)
        basis = np.poly1d(np.poly(others) / np.prod(tau[j] - others)) if others.size else np.poly1d([1.0])
        integral = basis.integ()
        matrix[:, j] = integral(tau) - integral(0.0)
    return matrix


def node_times(times: np.ndarray, nodes: int) -> np.ndarray:
    """Times of every step's points after the first, (K, n−1); the last column is the time points."""
    h = np.diff(times)
    return times[:-1, None] + h[:, None] * lobatto(nodes)[None, 1:]


def mv_weights(nodes: int, mv_type: int) -> np.ndarray:
    """(n−1, 2): an MV at a step's points from its values at the step's (start, end) time points."""
    tau = lobatto(nodes)[1:]
    if mv_type == 1:
        return np.column_stack([1 - tau, tau])
    end = np.zeros((tau.size, 2))
    end[:-1, 0] = 1.0  # MV_TYPE = 0: inside a step the previous move, at its end point its own
    end[-1, 1] = 1.0
    return end


def param_at_nodes(values: np.ndarray, nodes: int) -> np.ndarray:
    """A Param given at the time points (K+1,), at every step's points (K, n−1)."""
    values = np.asarray(values, dtype=float)
    out = np.repeat(values[:-1, None], nodes - 1, axis=1)
    out[:, -1] = values[1:]
    return out


def point_weight(problem: TrackingProblem, tuning: MPCTuning) -> float:
    """Weight of ‖p_dr − p_dr^d‖² at each collocation point: step/(n−1), so the sum approximates
    the integral (17a)."""
    return tuning.tracking_weight * problem.solve_step / (tuning.nodes - 1)


def counted(problem: TrackingProblem, tuning: MPCTuning) -> np.ndarray:
    """The tracking weight's factor at the time points: a free start's lead-in by
    ``lead_in_weight``; as a Param, full weight from t = 0's point on covers exactly (0, t1]."""
    times = problem.solve_times
    if problem.initial != "free":
        return np.ones_like(times)
    return np.where(times >= -1e-9, 1.0, tuning.lead_in_weight)


@dataclass(frozen=True)
class DeadBand:
    """A CV's optimiser band (the true band narrowed by ``band_margin``, and by a controller's
    gust back-off) and its L1 weights."""

    low: float
    high: float
    weight: float  # WSPHI = WSPLO, per unit of excess

    @property
    def width(self) -> float:
        return self.high - self.low


def dead_bands(problem: TrackingProblem, tuning: MPCTuning, backoff: dict | None = None) -> dict[str, DeadBand]:
    """Every CV's SPLO, SPHI and WSPHI = WSPLO, by name; ``backoff`` (name → amount in the CV's
    unit, :func:`~gekko_tow.optimisation.margins.backoff_margins`) moves both ends further in.
    The weight stays that of the true width, so a back-off changes the bands only."""
    out = {}
    backoff = backoff or {}
    for name, band in problem.cv_bands.items():
        width = band.high - band.low
        inward = tuning.band_margin * width + backoff.get(name, 0.0)
        out[name] = DeadBand(band.low + inward, band.high - inward, tuning.cv_weight / width)
    return out


def first_order(start: float, target: float, tau: float, times: np.ndarray, nodes: int) -> np.ndarray:
    """τ·ẏ + y = target from y(t₀) = start, collocated like any state: y at every step's points,
    (K, n−1) (a reference trajectory, or GEKKO's decay of a forecast gust)."""
    inverse = np.linalg.inv(collocation_matrix(nodes))
    points = nodes - 1
    out = np.empty((times.size - 1, points))
    value = float(start)
    for k, h in enumerate(np.diff(times)):
        # τ/h · M⁻¹ (Y − y₀) + Y = target, solved for Y at the step's points
        out[k] = np.linalg.solve(tau / h * inverse + np.eye(points), target + tau / h * inverse.sum(axis=1) * value)
        value = out[k, -1]
    return out


def tr_init_at(band: DeadBand, y0: float, tuning: MPCTuning) -> int:
    """The TR_INIT a CV gets in a solve where it starts at ``y0``: ``tuning.tr_init`` if ``y0`` is
    outside its dead-band, else 0.

    Opened around a value inside the band (APM's TR_OPEN = 1: y(0) ± half the band's width), the
    reference trajectory lets a plan that starts on the band's edge leave it by up to half its
    width for the first TAU, which a receding horizon re-opens at every solve: in calm air the
    controller's plans left the airspeed band by 8.9 % of its width (issue 22).  A CV inside its
    band keeps the band; one outside (a gust, the plant's mismatch) is led back from where it is.
    """
    return tuning.tr_init if tuning.tr_init and not band.low <= y0 <= band.high else 0


def reference_trajectories(band: DeadBand, y0: float, times: np.ndarray, tuning: MPCTuning) -> np.ndarray:
    """(tr_lo, tr_hi) at every step's points, (2, K, n−1): the band itself for TR_INIT = 0 (or a CV
    inside its band, :func:`tr_init_at`), else TAU·ṫr + tr = SP from y(0) ∓ TR_OPEN·(SPHI − SPLO)/2
    (TR_INIT = 1 and 2 alike in one solve)."""
    if tr_init_at(band, y0, tuning) == 0:
        return np.broadcast_to(np.array([band.low, band.high])[:, None, None],
                               (2, times.size - 1, tuning.nodes - 1)).copy()
    half = TR_OPEN * band.width / 2
    return np.array([first_order(y0 - half, band.low, tuning.tau, times, tuning.nodes),
                     first_order(y0 + half, band.high, tuning.tau, times, tuning.nodes)])
