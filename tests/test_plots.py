"""The figures, judged as a user would: each plot function returns a Figure and draws into the
caller's axes (``ax=``) or figure (``fig=``); paths come from the dense replay; labels do not
overlap; the 3-D view is to scale; limits are bands; the legend names what is drawn.

The data are made up (a circle flown with a known error): what a figure shows is tested against
what it was given, without a solve, so the whole file takes a few seconds.
"""
import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import gekko_tow as gt
from gekko_tow.errors import ScenarioValueError
from gekko_tow.model.fitted import waypoints_of
from gekko_tow.model.table import position_columns, tension_column, vector_columns
from gekko_tow.optimisation.closed_loop import FlightResult
from gekko_tow.optimisation.report import SolveReport
from gekko_tow.reporting import flight_plots, plots
from gekko_tow.simulation.replay import ReplayReport

SYSTEM = gt.load_system("flight_test")  # 2 links
OMEGA, ERROR = 0.12, 3.0  # rad/s round the circle; the drogue flies 3 m north of its path


def _columns(t: np.ndarray, links: int) -> dict:
    """A circle flown with the drogue ERROR m north of the desired one, the mothership above."""
    phase = OMEGA * t
    desired = np.array([100 * np.cos(phase), 100 * np.sin(phase), -100 + 0 * t])
    drogue = desired + np.array([[ERROR], [0.0], [0.0]])
    mothership = np.array([130 * np.cos(phase + 0.4), 130 * np.sin(phase + 0.4), -150 + 5 * np.sin(t / 5)])
    data = {gt.TIME: t}
    for body, p in (("mothership", mothership), ("drogue", drogue), ("desired", desired)):
        data.update(zip(position_columns(body), p))
    for j in range(1, links + 1):
        data.update(zip(position_columns(f"joint{j}"), mothership + (drogue - mothership) * j / links))
        data[tension_column(j)] = 4.0 + 0.5 * np.sin(t / 3 + j)
    for column, value in (("airspeed_m_s", 14 + 2 * np.sin(t / 4)), ("flight_path_angle_rad", 0.1 * np.sin(t / 3)),
                          ("heading_rate_rad_s", OMEGA + 0.05 * np.sin(t / 2))):
        data[column] = value
    data.update(zip(vector_columns("mothership_acc", "m_s2"), (np.sin(t / 2), np.cos(t / 2), 0.1 * np.sin(t))))
    return data


def _trajectory(t0: float = -10.0, t1: float = 20.0, links: int = 2):
    """(nodes every 2 s, replay every 0.1 s) over [t0, t1]."""
    nodes = pd.DataFrame(_columns(np.arange(t0, t1 + 1e-9, 2.0), links))
    dense = pd.DataFrame(_columns(np.round(np.arange(t0, t1 + 1e-9, 0.1), 10), links))
    return nodes, dense


NODES, DENSE = _trajectory()
WAYPOINTS = np.array([[100.0, 0.0, -100.0], [0.0, 100.0, -100.0], [-100.0, 0.0, -100.0]])


@pytest.fixture(scope="module")
def result():
    """A TrajectoryResult of NODES and DENSE on a spline path through WAYPOINTS (tension limited)."""
    path = gt.SplinePath((0.0, 13.0, 26.0), WAYPOINTS)
    problem = gt.TrackingProblem(SYSTEM, path, (0.0, 5.0, 0.0), 20.0, tension_limits=True)
    state = gt.InitialState(np.array([0.0, 0.0, -150.0]), np.array([12.0, 0.0, 0.0]),
                            gt.CableState(np.zeros((2, 3)), np.zeros((2, 3))))
    report = SolveReport(iterations=7, wall_time_s=0.01, solver_time_s=0.01, objective=1.5, status="ok",
                         run_folder=None)
    replay = ReplayReport(DENSE, 0.01, 0.01, 0.0, {}, 1.0)
    return gt.TrajectoryResult(problem, gt.MPCTuning(), NODES, state, state, 1.5, {"tracking": 1.0}, report, report,
                               1.0, replay)


def _flight(label: str, links: int = 5) -> FlightResult:
    frame = pd.DataFrame(_columns(np.round(np.arange(0.0, 12.0 + 1e-9, 0.1), 10), links))
    for body, phase in (("", 0.0), ("drogue_", 1.0)):
        t = frame[gt.TIME]
        wind = (np.sin(t + phase), 5 + np.cos(t), 0 * t)
        frame = frame.assign(**dict(zip(vector_columns(f"{body}wind", "m_s"), wind)))
    frame["tracking_error_m"] = ERROR
    steps = pd.DataFrame({"time_s": np.arange(0.0, 12.0, 2.0), "solve_time_s": 0.5, "solver_time_s": 0.4,
                          "iterations": 12, "status": "ok", "fallback": [False] * 5 + [True],
                          **dict(zip(vector_columns("model_wind", "m_s"), (0.0, 5.0, 0.0)))})
    bands = {**{n: getattr(SYSTEM.limits, n) for n in ("airspeed", "flight_path_angle", "heading_rate")},
             **{f"tension{j}": SYSTEM.limits.tension for j in range(1, links + 1)}}
    return FlightResult(label, frame, steps, bands, 2.0)


FLIGHTS = {"closed loop": _flight("closed loop"), "open loop": _flight("open loop")}
SWEEP = pd.DataFrame({"wind_speed_m_s": [0.0, 0.0, 5.0, 5.0], "path.radius_m": [80.0, 120.0, 80.0, 120.0],
                      "status": ["ok", "ok", "ok", "solve_failed"], "tracking_rms_m": [0.02, 0.01, 8.4, np.nan]})

ONE_AXES = {  # name → draw(ax=…)
    "tracking_error": lambda **k: plots.plot_tracking_error(NODES, replay=DENSE, **k),
    "tensions": lambda **k: plots.plot_tensions(NODES, replay=DENSE, bands={"tension1": SYSTEM.limits.tension}, **k),
    "acceleration": lambda **k: plots.plot_acceleration(NODES, **k),
    "sweep_map": lambda **k: plots.plot_sweep_map(SWEEP, "wind_speed_m_s", "path.radius_m", threshold=1.0, **k),
    "flight_errors": lambda **k: flight_plots.plot_tracking_errors(FLIGHTS, **k),
    "solve_times": lambda **k: flight_plots.plot_solve_times(FLIGHTS["closed loop"], **k),
}
SEVERAL_AXES = {  # name → draw(fig=…)
    "trajectory": lambda **k: plots.plot_trajectory(NODES, replay=DENSE, waypoints=WAYPOINTS, title="a title", **k),
    "limits": lambda **k: plots.plot_limits(NODES, {"airspeed": SYSTEM.limits.airspeed}, replay=DENSE, **k),
    "time_histories": lambda **k: plots.plot_time_histories({"run": DENSE}, ("mothership", "drogue"), **k),
    "orbits": lambda **k: plots.plot_orbits({"run": DENSE}, **k),
    "flight_paths": lambda **k: flight_plots.plot_flight_paths(FLIGHTS, title="a title", **k),
    "flight_limits": lambda **k: flight_plots.plot_flight_limits(FLIGHTS, **k),
    "flight_wind": lambda **k: flight_plots.plot_flight_wind(FLIGHTS["closed loop"], **k),
}


@pytest.mark.parametrize("name", ONE_AXES)
def test_a_one_axes_figure_is_drawn_into_the_axes_given(name):
    assert isinstance(ONE_AXES[name](), Figure)
    fig = Figure()
    mine, theirs = fig.subplots(1, 2)
    assert ONE_AXES[name](ax=theirs) is fig
    assert not mine.has_data() and theirs.has_data()


@pytest.mark.parametrize("name", SEVERAL_AXES)
def test_a_figure_of_several_axes_is_drawn_into_the_subfigure_given(name):
    assert isinstance(SEVERAL_AXES[name](), Figure)
    fig = Figure(figsize=(20, 8), layout="constrained")
    mine, theirs = fig.subfigures(1, 2)
    assert SEVERAL_AXES[name](fig=theirs) is fig
    assert not mine.axes and theirs.axes and all(a.has_data() for a in theirs.axes)


def _longest_line(ax) -> int:
    return max(len(line.get_xdata()) for line in ax.get_lines())


def test_the_views_are_drawn_from_the_replay_not_through_the_nodes():
    top = plots.plot_trajectory(NODES, replay=DENSE).axes[0]
    scored = int((DENSE[gt.TIME] >= 0).sum())
    assert _longest_line(top) == scored > 10 * int((NODES[gt.TIME] >= 0).sum())
    drogue = [line for line in top.get_lines() if len(line.get_xdata()) == scored and line.get_color() == "C3"]
    assert len(drogue) == 1 and np.array_equal(drogue[0].get_xdata(), DENSE.loc[DENSE[gt.TIME] >= 0, "drogue_e_m"])
    assert _longest_line(plots.plot_trajectory(NODES).axes[0]) == int((NODES[gt.TIME] >= 0).sum())
    tracking = plots.plot_tracking_error(NODES, replay=DENSE).axes[0]
    assert _longest_line(tracking) == len(DENSE)
    # a replay longer than what was solved (a periodic lap replayed several times) is drawn over the solve's span
    lap = NODES[NODES[gt.TIME] <= 10.0]
    within = int(((DENSE[gt.TIME] >= 0) & (DENSE[gt.TIME] <= 10.0 + 1e-9)).sum())
    assert _longest_line(plots.plot_trajectory(lap, replay=DENSE).axes[0]) == within


def _texts(fig):
    """(name, window extent) of every axis label, title and legend of ``fig``, drawn."""
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    texts = []
    for k, ax in enumerate(fig.axes):
        labels = [ax.xaxis.label, ax.yaxis.label, ax.title] + ([ax.zaxis.label] if hasattr(ax, "zaxis") else [])
        texts += [(f"axes {k} {t.get_text()!r}", t.get_window_extent(renderer)) for t in labels if t.get_text()]
        if ax.get_legend() is not None:
            texts.append((f"axes {k} legend", ax.get_legend().get_window_extent(renderer)))
    texts += [(f"figure legend {k}", legend.get_window_extent(renderer)) for k, legend in enumerate(fig.legends)]
    if fig._suptitle is not None:
        texts.append(("suptitle", fig._suptitle.get_window_extent(renderer)))
    return texts, renderer


@pytest.mark.parametrize("name", [*ONE_AXES, *SEVERAL_AXES])
def test_labels_titles_and_legends_do_not_overlap_and_stay_in_the_figure(name):
    fig = {**ONE_AXES, **SEVERAL_AXES}[name]()
    texts, renderer = _texts(fig)
    assert len(texts) >= 3
    for k, (a, box) in enumerate(texts):
        assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1, a
        for b, other in texts[k + 1:]:
            assert not box.overlaps(other), f"{a} overlaps {b}"
    # nor does any axes' label lie on another 2-D axes' plotting area
    areas = [(j, ax.get_window_extent(renderer)) for j, ax in enumerate(fig.axes)
             if not hasattr(ax, "zaxis") and ax.get_label() != "<colorbar>"]
    for a, box in texts:
        for j, area in areas:
            if not a.startswith(f"axes {j} ") and "legend" not in a and a != "suptitle":
                assert not box.overlaps(area), f"{a} lies on axes {j}"


def test_the_3d_view_is_to_scale_and_holds_every_path():
    ax3 = next(ax for ax in plots.plot_trajectory(NODES, replay=DENSE, waypoints=WAYPOINTS).axes
               if hasattr(ax, "zaxis"))
    spans = np.array([np.ptp(ax3.get_xlim()), np.ptp(ax3.get_ylim()), np.ptp(ax3.get_zlim())])
    assert np.allclose(np.asarray(ax3.get_box_aspect()) / spans, ax3.get_box_aspect()[0] / spans[0])
    # x east, y north, z altitude: the mothership (150 m ± 5 m) and the drogue (100 m) are inside
    assert ax3.get_zlim()[0] < 100 and ax3.get_zlim()[1] > 155
    assert ax3.get_xlim()[0] < DENSE["mothership_e_m"].min() and ax3.get_xlim()[1] > DENSE["mothership_e_m"].max()


def _legend_texts(fig) -> list[str]:
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return [t.get_text() for legend in legends for t in legend.get_texts()]


def test_the_views_legend_names_every_body_the_lead_in_the_cable_and_the_waypoints():
    texts = _legend_texts(plots.plot_trajectory(NODES, replay=DENSE, waypoints=WAYPOINTS))
    assert texts[:3] == ["mothership", "drogue", "desired drogue path"]
    assert "lead-in (-10 to 0 s, not scored)" in texts and "waypoints" in texts
    assert "cable at t = 0, 7, 13, 20 s" in texts
    without = _legend_texts(plots.plot_trajectory(NODES[NODES[gt.TIME] >= 0], snapshots=0))
    assert not any(t.startswith(("lead-in", "cable", "waypoints")) for t in without)


def test_waypoints_are_marked_in_every_view():
    fig = plots.plot_trajectory(NODES, replay=DENSE, waypoints=WAYPOINTS)
    top, ax3, side = fig.axes
    marked = [line for line in top.get_lines() if line.get_marker() == "D"]
    assert len(marked) == 1 and np.array_equal(marked[0].get_ydata(), WAYPOINTS[:, 0])  # north up
    assert [line.get_marker() for line in side.get_lines()].count("D") == 1
    assert [line.get_marker() for line in ax3.get_lines()].count("D") == 1


def test_limits_are_drawn_as_bands_around_the_data():
    band = SYSTEM.limits.airspeed
    (ax,) = plots.plot_limits(NODES, {"airspeed": band}, replay=DENSE).axes
    spans = [p.get_extents() for p in ax.patches]
    low, high = ax.get_ylim()
    assert low < band.low and high > band.high  # both limits in view with the data between
    assert len(spans) == 2 and "outside the limits" in _legend_texts(ax.figure)
    t = ax.transData.inverted()
    edges = sorted(t.transform((0, y))[1] for box in spans for y in (box.y0, box.y1))
    assert edges[1] == pytest.approx(band.low, abs=0.05) and edges[2] == pytest.approx(band.high, abs=0.05)


def test_the_acceleration_bound_is_a_band_when_given(result):
    (ax,) = result.plot("accel").axes
    assert ax.get_ylim()[0] < -8.0 and ax.get_ylim()[1] > 8.0  # MPCTuning's ±8 m/s²
    assert len(ax.patches) == 3 and "outside the bound on each component" in _legend_texts(ax.figure)  # + lead-in
    assert len(plots.plot_acceleration(NODES).axes[0].patches) == 1  # the lead-in only


def test_the_tracking_error_figure_states_the_rms_of_the_scored_part():
    texts = _legend_texts(plots.plot_tracking_error(NODES, replay=DENSE))
    assert f"‖p_dr − p_dr^d‖ (RMS {ERROR:.3g} m over t ≥ 0)" in texts and "lead-in (not scored)" in texts


def test_the_tension_figure_shows_each_link_and_says_when_nothing_limits_it():
    limited = _legend_texts(plots.plot_tensions(NODES, replay=DENSE, bands={"tension1": SYSTEM.limits.tension}))
    assert {"T_1 (at the mothership)", "T_2 (at the drogue)", "outside the tension limits"} <= set(limited)
    assert "(no tension limit in this problem)" in _legend_texts(plots.plot_tensions(NODES, replay=DENSE))


def test_the_flight_figures_show_mothership_cable_limits_and_gusts():
    paths = _legend_texts(flight_plots.plot_flight_paths(FLIGHTS))
    assert {"closed loop", "open loop", "drogue", "mothership", "desired drogue path"} <= set(paths)
    assert "closed loop: cable (5 links) at t = 0, 4, 8, 12 s" in paths
    fig = flight_plots.plot_flight_limits(FLIGHTS)
    assert [ax.get_ylabel() for ax in fig.axes] == ["V_a (m/s)", "γ_a (rad)", "dψ/dt (rad/s)", "link tension (N)"]
    assert all(len(ax.patches) == 2 for ax in fig.axes)  # every limit a band
    assert _legend_texts(fig) == ["closed loop", "open loop", "outside the limits", "largest tension over the links",
                                  "smallest tension over the links"]
    wind = flight_plots.plot_flight_wind(FLIGHTS["closed loop"])
    assert set(_legend_texts(wind)) == {"at the mothership", "at the drogue", "controller's model, at the mothership"}
    assert [ax.get_ylabel() for ax in wind.axes] == ["w_n (m/s)", "w_e (m/s)", "w_d (m/s), down +"]


def test_the_sweep_map_is_labelled_in_words_with_units():
    fig = plots.plot_sweep_map(SWEEP, "wind_speed_m_s", "path.radius_m", threshold=1.0)
    ax, bar = fig.axes
    assert (ax.get_xlabel(), ax.get_ylabel(), bar.get_ylabel()) == \
        ("wind speed (m/s)", "path radius (m)", "RMS tracking error (m)")
    assert list(ax.get_xticks()) == [0.0, 5.0] and list(ax.get_yticks()) == [80.0, 120.0]
    assert "RMS tracking error > 1 m" in ax.get_title()


@pytest.mark.parametrize("column, label", [
    ("wind_speed_m_s", "wind speed (m/s)"), ("path.radius_m", "path radius (m)"), ("horizon.duration_s",
                                                                                    "horizon duration (s)"),
    ("limits.heading_rate_rad_s", "limits heading rate (rad/s)"), ("limits.tension_N", "limits tension (N)"),
    ("tracking_m2s", "tracking integral Φ (m²s)"), ("system.links", "system links"),
])
def test_column_labels(column, label):
    assert plots.column_label(column) == label


def test_results_plot_themselves(result):
    for kind in plots.SOLUTION_FIGURES:
        assert isinstance(result.plot(kind), Figure)
    fig = Figure()
    ax = fig.subplots()
    assert result.plot("tracking", ax=ax) is fig and ax.has_data()
    top = result.plot().axes[0]
    assert _longest_line(top) == int((DENSE[gt.TIME] >= 0).sum())  # from the replay
    assert [line.get_marker() for line in top.get_lines()].count("D") == 1  # the path's waypoints
    for kind in flight_plots.FLIGHT_FIGURES:
        assert isinstance(FLIGHTS["closed loop"].plot(kind), Figure)
    for target in (result, FLIGHTS["closed loop"]):
        with pytest.raises(ScenarioValueError, match=r"^plot\.kind = 'map' is not one of '") as caught:
            target.plot("map")
        assert "\n" not in str(caught.value)


def test_the_waypoints_of_a_path(tmp_path):
    (tmp_path / "track.csv").write_text("time_s,n_m,e_m,d_m\n0,0,0,-100\n20,200,0,-100\n40,200,200,-110\n")
    path = gt.WaypointPath(str(tmp_path / "track.csv"))
    assert np.array_equal(waypoints_of(path), [[0, 0, -100], [200, 0, -100], [200, 200, -110]])
    assert np.array_equal(waypoints_of(gt.SplinePath((0.0, 13.0, 26.0), WAYPOINTS)), WAYPOINTS)
    assert waypoints_of(gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)) is None
