"""Writing flights through the plant: tables (CSV), a Markdown summary and the figures."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from .markdown import markdown_table

FLIGHT_HEADERS = {
    "controller": "controller", "flown_s": "flown (s)", "rms_error_m": "RMS err (m)",
    "rms_error_settled_m": "RMS err from 20 s (m)",
    "max_error_m": "max err (m)", "worst_excursion_pct": "worst limit excursion (% band)",
    "worst_limit": "worst limit", "solve_time_median_s": "solve median (s)",
    "solve_time_max_s": "solve max (s)", "iterations_median": "IPOPT it. median",
    "real_time_factor_median": "real-time factor median", "real_time_factor_max": "real-time factor max",
    "fallbacks": "fallbacks", "stopped": "stopped",
}


def flight_table(flights: dict) -> pd.DataFrame:
    """One summary row per flight, the label in ``flight``.

    Parameters
    ----------
    flights : dict
        Label → FlightResult.

    Returns
    -------
    pandas.DataFrame
    """
    return pd.DataFrame([{"flight": label, **result.summary()} for label, result in flights.items()])


def write_flights(flights: dict, folder: Path, name: str, title: str, intro: str = "") -> list[str]:
    """Every flight saved in its own subfolder (``folder/<name>_<label>/``: ``flight.csv`` on the 0.1 s grid,
    ``steps.csv`` and ``flight.json``, which :meth:`FlightResult.load` reads), the summary table
    (CSV, Markdown) and the figures (paths, error, limits, wind; solve_times of a closed loop), into
    ``folder``; returns the figure file names.

    Parameters
    ----------
    flights : dict
        Label (a file-name-safe word, e.g. ``closed_loop``) → FlightResult.
    folder : Path
    name : str
        Prefix of every file.
    title : str
    intro : str
        Markdown put under the title.

    Returns
    -------
    list of str
    """
    from . import flight_plots

    for label, result in flights.items():
        result.save(folder / f"{name}_{label}")  # a saved flight: flight.csv, steps.csv, flight.json
    table = flight_table(flights)
    table.to_csv(folder / f"{name}_summary.csv", index=False)
    shown = {label.replace("_", " "): result for label, result in flights.items()}
    figures = {"paths": flight_plots.plot_flight_paths(shown, title=title),
               "error": flight_plots.plot_tracking_errors(shown, title=title),
               "limits": flight_plots.plot_flight_limits(shown, title=title)}
    closed = [r for r in flights.values() if r.label == "closed loop"]
    # The gusts the first flight met (the closed loop's, with the wind its model used).
    windy = closed[0] if closed else next(iter(flights.values()))
    figures["wind"] = flight_plots.plot_flight_wind(windy, title=f"{title}: wind, {windy.label}")
    if closed:
        figures["solve_times"] = flight_plots.plot_solve_times(closed[0], title=title)
    names = []
    for kind, figure in figures.items():
        names.append(f"{name}_{kind}.png")
        figure.savefig(folder / names[-1], dpi=110)
    headers = {"flight": "flight", **{k: v for k, v in FLIGHT_HEADERS.items() if k in table.columns}}
    text = [f"# {title}", "", intro, "", markdown_table(table[list(headers)], headers), "",
            *(f"![{n}]({n})\n" for n in names)]
    (folder / f"{name}_summary.md").write_text("\n".join(text), encoding="utf-8")
    return names
