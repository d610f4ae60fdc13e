"""Margins for gusts: the bands a controller plans against, backed off by k·σ of the spread that
gusts give each limited variable.

A receding-horizon plan rides the edge of a band whenever tracking pulls that way; a gust then
puts the plant outside the band about half the time it rides there.  Planning against the band
tightened by k·σ on each side, σ the gust-induced spread of the variable about the plan, keeps
a Gaussian deviation inside the true band with probability Φ(k) on the riding side (k = 1:
84 %, 2: 98 %).  The plant is still judged against the true bands.

σ from the Dryden intensities (:class:`~gekko_tow.simulation.turbulence.DrydenScales`), to first
order in the gust g: the mothership flies its commanded inertial path (a_m), so a gust changes
its air-relative velocity v_a = v_m − W − g at once:

* airspeed: δV_a = −g · v̂_a, a horizontal gust component: σ_Va = σ_u (= σ_v);
* flight-path angle: V_a sin γ_a = −v_a,d, so δγ_a = g_d / (V_a cos γ_a): σ_γ = σ_w / V_a;
* heading rate: ψ̇ = (a_m × v_a)_z / |v_a,h|²; a gust along the track changes it by
  −ψ̇ δV_a / V_a: σ_ψ̇ = |ψ̇| σ_u / V_a;
* link tension: the drag that loads the cable grows as V²: σ_T = 2 T σ_u / V_a.

V_a is the airspeed band's centre, |ψ̇| the heading-rate band's largest bound and T the
tension band's centre (values the controller flies near; the last two err on the large side).
``benchmarks/backoff.py`` checks these against the spread measured in the plant, open loop.
"""
from __future__ import annotations

import dataclasses

from ..checks import MIN_BAND_FRACTION
from ..errors import ScenarioValueError
from ..model.table import cv_limit
from ..simulation.plant import Plant
from ..simulation.turbulence import DrydenScales, DrydenTurbulence
from .control import ClosedLoopSettings
from .problem import TrackingProblem


def gust_spread(problem: TrackingProblem, scales: DrydenScales | None) -> dict[str, float]:
    """σ of every limited variable of ``problem`` in the turbulence of ``scales`` (the module's rule).

    Parameters
    ----------
    problem : TrackingProblem
        Its CV bands (``limits_on="air"``).
    scales : DrydenScales or None
        None: calm air (every σ is 0).

    Returns
    -------
    dict
        CV name → σ in the CV's unit (m/s, rad, rad/s, N).
    """
    bands = problem.cv_bands
    if scales is None:
        return {name: 0.0 for name in bands}
    limits = problem.system.limits
    speed = (limits.airspeed.low + limits.airspeed.high) / 2
    turn = max(abs(limits.heading_rate.low), abs(limits.heading_rate.high))
    tension = (limits.tension.low + limits.tension.high) / 2
    rule = {"airspeed": scales.sigma_u, "flight_path_angle": scales.sigma_w / speed,
            "heading_rate": turn * scales.sigma_u / speed, "tension": 2 * tension * scales.sigma_u / speed}
    return {name: rule["tension" if name.startswith("tension") else cv_limit(name)] for name in bands}


def backoff_margins(problem: TrackingProblem, backoff: float, scales: DrydenScales | None) -> dict[str, float]:
    """k·σ of every limited variable: how far each end of its band moves in.

    Parameters
    ----------
    problem : TrackingProblem
    backoff : float
        k, already in its range (:data:`~gekko_tow.checks.BACKOFF`).
    scales : DrydenScales or None
        The turbulence the margins are sized for (None: calm, no margin).

    Returns
    -------
    dict
        CV name → margin in the CV's unit.

    Raises
    ------
    ScenarioValueError
        If a backed-off band would keep less than :data:`~gekko_tow.checks.MIN_BAND_FRACTION`
        of its true width.
    """
    margins = {name: backoff * sigma for name, sigma in gust_spread(problem, scales).items()}
    for name, band in problem.cv_bands.items():
        width = band.high - band.low
        sigma = margins[name] / backoff if backoff else 0.0
        if width - 2 * margins[name] < MIN_BAND_FRACTION * width:
            largest = (1 - MIN_BAND_FRACTION) * width / (2 * sigma)
            raise ScenarioValueError("ClosedLoopSettings.backoff", backoff,
                                     f"is too large: it leaves the {name} band [{band.low:g}, {band.high:g}] "
                                     f"less than {100 * MIN_BAND_FRACTION:g} % of its width (σ = {sigma:.3g}): "
                                     f"must be <= {largest:.3g} in this turbulence")
    return margins


def sized_for(settings: ClosedLoopSettings, problem: TrackingProblem, plant: Plant) -> ClosedLoopSettings:
    """``settings`` with the back-off sized for the plant's Dryden turbulence unless its ``gusts``
    already say what, checked against ``problem``'s bands (before any work).

    Parameters
    ----------
    settings : ClosedLoopSettings
    problem : TrackingProblem
    plant : Plant

    Returns
    -------
    ClosedLoopSettings

    Raises
    ------
    ScenarioValueError
        See :func:`backoff_margins`.
    """
    if settings.gusts is None and isinstance(plant.turbulence, DrydenTurbulence):
        settings = dataclasses.replace(settings, gusts=plant.turbulence.scales)
    backoff_margins(problem, settings.backoff, settings.gusts)
    return settings
