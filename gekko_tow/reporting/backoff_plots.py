"""The figure of the gust back-off's trade-off: how well the drogue tracks against how long the
plant spends outside a limit, one point per back-off k, the open loop marked."""
from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure


def plot_backoff_tradeoff(table: pd.DataFrame, *, title: str = "") -> Figure:
    """Closed-loop RMS tracking error against time outside any limit, a line per turbulence
    through one point per back-off k (labelled), and the open loop in the same gusts as a star.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per turbulence and k: ``turbulence``, ``backoff``, ``closed_rms_m``,
        ``closed_time_outside_pct``, ``open_rms_m``, ``open_time_outside_pct`` (means over seeds).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(7, 5), layout="constrained")
    ax = fig.subplots()
    for n, (intensity, rows) in enumerate(table.groupby("turbulence", sort=False)):
        rows = rows.sort_values("backoff")
        color = f"C{n}"
        ax.plot(rows["closed_time_outside_pct"], rows["closed_rms_m"], "o-", color=color,
                label=f"closed loop, {intensity}")
        for row in rows.itertuples():
            ax.annotate(f"k={row.backoff:g}", (row.closed_time_outside_pct, row.closed_rms_m),
                        textcoords="offset points", xytext=(5, 4), fontsize="small", color=color)
        ax.plot(rows["open_time_outside_pct"].mean(), rows["open_rms_m"].mean(), "*", ms=14, color=color,
                markeredgecolor="k", label=f"open loop, {intensity}")
    ax.set(xlabel="time outside any limit (%)", ylabel="drogue RMS tracking error (m)",
           title=title or "margins for gusts: tracking against time outside a limit")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return fig
