"""Paths from data and the shipped patterns: waypoint files, racetrack, figure-eight."""
import math
from pathlib import Path

import numpy as np
import pytest
from gekko_paths import gekko_miss

from gekko_tow.errors import ScenarioError
from gekko_tow.interface.scenario import load_scenario
from gekko_tow.model.fitted import WaypointPath
from gekko_tow.model.paths import ConstantGroundSpeedCircle, sample
from gekko_tow.model.patterns import FigureEight, Racetrack
from gekko_tow.model.system import load_system
from gekko_tow.optimisation.problem import TrackingProblem

SYSTEM = load_system("flight_test")
CIRCLE = ConstantGroundSpeedCircle(radius=100.0, ground_speed=12.0, altitude=100.0)


def _numeric_velocity(path, t, h=1e-4):
    return (sample(path, t + h) - sample(path, t - h)) / (2 * h)


def _write(tmp_path, rows, header="time_s,n_m,e_m,d_m", name="track.csv"):
    file = tmp_path / name
    file.write_text("\n".join([header, *(",".join(str(v) for v in row) for row in rows)]) + "\n")
    return file


def _circle_rows(count, closing=True):
    t = np.linspace(0.0, CIRCLE.period, count + 1)
    if not closing:
        t = t[:-1]
    return [(ti, *p) for ti, p in zip(t, sample(CIRCLE, t).T)]


def test_closed_waypoints_on_a_circle_give_the_circle(tmp_path):
    path = WaypointPath(str(_write(tmp_path, _circle_rows(12))), closed=True)
    assert path.harmonics == 1 and path.fit_error_m < 1e-9
    assert path.period == pytest.approx(CIRCLE.period, rel=1e-12)
    t = np.linspace(-CIRCLE.period, 2 * CIRCLE.period, 2001)
    assert np.abs(sample(path, t) - sample(CIRCLE, t)).max() < 1e-9
    assert np.abs(path.velocity(t) - CIRCLE.velocity(t)).max() < 1e-9
    assert np.abs(_numeric_velocity(path, t) - path.velocity(t)).max() < 1e-6


def test_closed_waypoints_timed_by_ground_speed(tmp_path):
    rows = [row[1:] for row in _circle_rows(36, closing=False)]
    path = WaypointPath(str(_write(tmp_path, rows, header="n_m,e_m,d_m")), closed=True, ground_speed=12.0)
    chord = 2 * 100.0 * math.sin(math.pi / 36)
    assert path.period == pytest.approx(36 * chord / 12.0, rel=1e-12)  # the chords, flown at 12 m/s
    assert path.harmonics == 1 and path.fit_error_m < 1e-9
    t = np.linspace(0.0, path.period, 1001)
    assert np.hypot(*sample(path, t)[:2]) == pytest.approx(100.0, abs=1e-9)
    # the circle is longer than the chords, so it is flown a little faster: 12 m/s × arc / chord
    speed = np.linalg.norm(path.velocity(t), axis=0)
    assert speed == pytest.approx(12.0 * (2 * math.pi * 100 / 36) / chord, rel=1e-9)


def test_open_waypoints_follow_an_arc_and_fly_straight_on(tmp_path):
    rows = [row for row in _circle_rows(24, closing=False) if row[0] <= CIRCLE.period / 4 + 1e-9]
    path = WaypointPath(str(_write(tmp_path, rows)))
    assert path.period is None and path.harmonics is None
    assert path.fit_error_m < 1e-6  # the spline interpolates (ε-smoothing aside)
    t_end = rows[-1][0]
    t = np.linspace(0.0, t_end, 2001)
    # Measured: a natural spline through 7 points of a quarter circle stays within 0.35 m of it,
    # worst near its straight ends, where the natural condition forces zero curvature.
    assert np.abs(np.hypot(*sample(path, t)[:2]) - 100.0).max() < 0.4
    assert np.abs(_numeric_velocity(path, t) - path.velocity(t)).max() < 1e-5
    outside = np.concatenate([np.linspace(-20.0, -0.5, 50), np.linspace(t_end + 0.5, t_end + 20.0, 50)])
    v = path.velocity(outside)
    assert np.abs(v[:, :50] - v[:, :1]).max() < 1e-6 and np.abs(v[:, 50:] - v[:, -1:]).max() < 1e-6


@pytest.mark.parametrize("rows, header, kwargs, expected", [
    ([(0, 0, 0, -100), (2, 10, 0, -100), (1, 20, 0, -100)], None, {}, r"line 4: time_s = 1.0 s is before line 3"),
    ([(0, 0, 0, -100), (2, 10, 0, -100), (2, 20, 0, -100)], None, {}, r"line 4: time_s = 2.0 s repeats line 3"),
    ([(0, 0, 0, -100), (2, "nan", 0, -100)], None, {}, r"line 3: n_m = 'nan' m is out of range: must be finite"),
    ([(0, 0, 0, -100), (2, "ten", 0, -100)], None, {}, r"line 3: n_m = 'ten' is not a number"),
    ([(0, 0, 0, -100)], None, {}, r"1 waypoints are too few for an open path; at least 2"),
    ([(0, 0, 0, -100), (2, 10, 0, -100), (4, 0, 0, -100)], None, {"closed": True}, r"at least 4"),
    ([(0, 0, -100), (10, 0, -100)], "n_m,e_m,height", {}, r"unknown column 'height'"),
    ([(0, 0), (10, 0)], "n_m,e_m", {"ground_speed": 12.0}, r"missing column 'd_m'"),
    ([(0, 0, 0, -100), (2, 10, 0, -100)], None, {"ground_speed": 12.0}, r"12.0 m/s is not wanted: .* has a time_s"),
    ([(0, 0, -100), (10, 0, -100)], "n_m,e_m,d_m", {}, r"ground_speed = None is missing: .* has no time_s column"),
    ([(0, 0, -100), (10, 0, -100)], "n_m,e_m,d_m", {"ground_speed": 0.0}, r"ground_speed = 0.0 m/s is out of range"),
    ([(0, 0, -100), (0, 0, -100), (5, 5, -100)], "n_m,e_m,d_m", {"ground_speed": 12.0}, r"line 3: waypoint repeats"),
    ([(0, 0, 0, -100), (9, 100, 0, -100), (18, 100, 100, -100), (27, 0, 100, -100)], None, {"closed": True},
     r"line 5: a closed path's last row must return to the first row's position"),
])
def test_bad_waypoint_files_fail_in_one_line(tmp_path, rows, header, kwargs, expected):
    file = _write(tmp_path, rows, **({"header": header} if header else {}))
    with pytest.raises(ScenarioError, match=expected) as caught:
        WaypointPath(str(file), **kwargs)
    message = str(caught.value)
    assert (str(file) in message or message.startswith("WaypointPath.")) and "\n" not in message


def test_a_speed_the_drogue_cannot_fly_is_rejected_with_its_rows(tmp_path):
    # 300 m in 10 s: 30 m/s, beyond the 20 m/s airspeed limit and its margin; the rest at 12 m/s.
    rows = [(0, 0, 0, -100), (10, 120, 0, -100), (20, 420, 0, -100), (30, 540, 0, -100)]
    path = WaypointPath(str(_write(tmp_path, rows)))
    with pytest.raises(ScenarioError, match=r"path.file = '.* asks too much of the mothership: .* at least "
                                            r"3\d(\.\d+)? m/s through the air at t = 1\d(\.\d+)? s, between lines "
                                            r"3-4 of .*track.csv, beyond system.limits.airspeed = \[10, 20\] m/s"):
        TrackingProblem(SYSTEM, path, (0.0, 0.0, 0.0), 20.0)
    slow = [(0, 0, 0, -100), (10, 120, 0, -100), (20, 240, 0, -100)]
    calm = WaypointPath(str(_write(tmp_path, slow, name="slow.csv")))
    TrackingProblem(SYSTEM, calm, (0.0, 0.0, 0.0), 20.0)  # 12 m/s: flyable
    TrackingProblem(SYSTEM, calm, (-11.0, 0.0, 0.0), 20.0)  # 23 m/s into the wind: within the 20 % margin
    with pytest.raises(ScenarioError, match=r"TrackingProblem.wind = \[-13.0, 0.0, 0.0\] m/s .* 25 m/s"):
        TrackingProblem(SYSTEM, calm, (-13.0, 0.0, 0.0), 20.0)  # 25 m/s: beyond 24


def _scenario(tmp_path, path_section: str):
    file = tmp_path / "custom.toml"
    file.write_text(f"""wind = [0.0, 0.0, 0.0]
[system]
model = "flight_test"
[horizon]
duration = 20.0
[path]
{path_section}
[initial]
mode = "given"
""")
    return file


def test_scenarios_name_the_new_path_types(tmp_path):
    _write(tmp_path, _circle_rows(12))
    scenario = load_scenario(_scenario(tmp_path, 'type = "waypoints"\nfile = "track.csv"\nclosed = true'))
    assert isinstance(scenario.problem.path, WaypointPath) and scenario.problem.path.harmonics == 1
    assert scenario.problem.lead_in == pytest.approx(2.0 * math.ceil(CIRCLE.period / 2.0))
    race = load_scenario(_scenario(tmp_path, 'type = "racetrack"\nradius = 80.0\nstraight_length = 150.0\n'
                                             'ground_speed = 12.0\naltitude = 100.0'))
    assert isinstance(race.problem.path, Racetrack)
    eight = load_scenario(_scenario(tmp_path, 'type = "figure_eight"\nlength = 400.0\nwidth = 200.0\n'
                                              'ground_speed = 12.0\naltitude = 100.0'))
    assert isinstance(eight.problem.path, FigureEight)
    with pytest.raises(ScenarioError, match=r"custom.toml: .*missing.csv: no such waypoint file"):
        load_scenario(_scenario(tmp_path, 'type = "waypoints"\nfile = "missing.csv"'))
    with pytest.raises(ScenarioError, match=r"custom.toml: path.transition_length = 500.0 m is out of range: "
                                            r"must be at most π × path.radius = 251.327 m \(path.radius = 80 m\)"):
        load_scenario(_scenario(tmp_path, 'type = "racetrack"\nradius = 80.0\nstraight_length = 150.0\n'
                                          'ground_speed = 12.0\naltitude = 100.0\ntransition_length = 500.0'))


def _curvature(path, t):
    """Signed curvature of the horizontal path, positive turning clockwise seen from above."""
    h = 1e-3
    v = path.velocity(t)[:2]
    a = (path.velocity(t + h)[:2] - path.velocity(t - h)[:2]) / (2 * h)
    return (v[0] * a[1] - v[1] * a[0]) / np.linalg.norm(v, axis=0) ** 3


def test_racetrack_eases_its_curvature_in():
    track = Racetrack(radius=100.0, straight_length=200.0, ground_speed=12.0, altitude=100.0)
    plain = Racetrack(radius=100.0, straight_length=200.0, ground_speed=12.0, altitude=100.0,
                      transition_length=0.0)
    for path in (track, plain):
        t = np.linspace(0.0, path.period, 5001)
        assert path.fit_error_m < 1e-3
        assert np.linalg.norm(path.velocity(t), axis=0) == pytest.approx(12.0, abs=2e-3)
        assert sample(path, [0.0])[:, 0] == pytest.approx([0.0, -path.width / 2, -100.0], abs=1e-3)
        assert path.velocity(0.0)[:2] == pytest.approx([12.0, 0.0], abs=1e-3)  # heading north, west side
        assert _curvature(path, t).max() == pytest.approx(0.01, rel=0.1)  # clockwise, radius 100 m
    # Measured: the eased track's curvature changes by at most 5.7e-5 /m per 20 ms sample; the plain
    # track's series rounds its jump of 0.01 /m over a few samples (7.4e-4 /m per sample) — and
    # needs 183 harmonics, not 31.
    step = lambda p: np.abs(np.diff(_curvature(p, np.linspace(0.0, p.period, 5001)))).max()
    assert step(track) < 1e-4 < 4e-4 < step(plain)
    # ... and rings: the plain series turns the wrong way by up to 9e-4 /m on its straights.
    eased = _curvature(track, np.linspace(0.0, track.period, 5001))
    assert eased.min() > -5e-5 and eased.max() == pytest.approx(0.01, rel=0.005)
    assert track.harmonics < plain.harmonics / 3
    assert plain.width == pytest.approx(200.0, abs=1e-6) and track.width > 200.0
    assert plain.period == pytest.approx((400.0 + 2 * math.pi * 100.0) / 12.0, rel=1e-9)


def test_figure_eight_crosses_itself_at_its_centre():
    eight = FigureEight(length=400.0, width=200.0, ground_speed=12.0, altitude=100.0, center_ne=(50.0, -20.0),
                        heading=math.pi / 2)
    t = np.linspace(0.0, eight.period, 8001)
    p = sample(eight, t)
    assert eight.fit_error_m < 1e-3
    assert np.linalg.norm(eight.velocity(t), axis=0) == pytest.approx(12.0, abs=3e-3)
    assert sample(eight, [0.0, eight.period / 2])[:2].T == pytest.approx(np.array([[50.0, -20.0]] * 2), abs=1e-3)
    assert p[1].max() == pytest.approx(-20.0 + 200.0, abs=1e-3) and p[0].max() == pytest.approx(150.0, abs=1e-3)
    k = _curvature(eight, t)
    assert k[t < eight.period / 2].max() > 0 > k[t > eight.period / 2].min()  # one lobe each way
    assert 1 / np.abs(k).max() == pytest.approx(eight.min_turn_radius, rel=1e-3)
    assert eight.min_turn_radius == pytest.approx(41.75, abs=0.01)
    tip = np.argmin(np.abs(t - eight.period / 4))  # the far tip of the first lobe: 2 width² / length
    assert 1 / abs(k[tip]) == pytest.approx(2 * 200.0 ** 2 / 400.0, rel=1e-3)


@pytest.mark.slow
def test_gekko_evaluates_the_fitted_paths(tmp_path):
    rows = [(0, 0, 0, -100), (10, 120, 10, -100), (20, 230, 60, -95), (30, 300, 150, -100)]
    for path in (Racetrack(radius=100.0, straight_length=200.0, ground_speed=12.0, altitude=100.0),
                 WaypointPath(str(_write(tmp_path, rows)))):
        assert gekko_miss(path, np.linspace(-10.0, 40.0, 26), "fitted_check") < 1e-6


def _manual_block(page: str, heading: str) -> str:
    """The first Python example after ``heading`` on a page of the manual (``docs/``)."""
    text = (Path(__file__).resolve().parent.parent / "docs" / page).read_text(encoding="utf-8")
    after = text[text.index(heading):]
    start = after.index("```python\n") + len("```python\n")
    return after[start:after.index("```", start)]


@pytest.mark.slow
def test_the_manuals_own_path_example_solves(capsys):
    """The manual's own-path example (tutorials/path.md), run as written: a short solve, replayed honestly."""
    namespace = {}
    exec(compile(_manual_block("tutorials/path.md", "## Your own path in Python"), "docs/tutorials/path.md", "exec"),
         namespace)
    result = namespace["result"]
    rms, drift = (float(x) for x in capsys.readouterr().out.split())
    assert rms < 1.0 and drift < 0.5 and result.replay.drift_m == drift
    assert isinstance(result.problem.path, namespace["Ellipse"])


@pytest.mark.slow
@pytest.mark.parametrize("kind, max_error", [("racetrack", 16.0), ("open", 8.0)])
def test_fly_along_guesses_the_new_paths(tmp_path, kind, max_error):
    """The guess for every non-circular path: a physical flight that keeps the drogue near it.
    Measured: 14.2 m at worst on the racetrack (cable lag in its turns), 6.4 m on the open path."""
    from gekko_tow.model.table import position_columns
    from gekko_tow.optimisation.guess import fly_along

    rows = [(0, 0, 0, -100), (10, 120, 10, -100), (20, 230, 60, -95), (30, 300, 150, -100)]
    path = (Racetrack(radius=100.0, straight_length=200.0, ground_speed=12.0, altitude=100.0) if kind == "racetrack"
            else WaypointPath(str(_write(tmp_path, rows))))
    problem = TrackingProblem(SYSTEM, path, (0.0, 0.0, 0.0), 30.0)
    guess = fly_along(problem)
    drogue = guess.frame[position_columns("drogue")].to_numpy()
    assert np.linalg.norm(drogue - sample(path, problem.solve_times).T, axis=1).max() < max_error
    assert np.abs(guess.accelerations).max() < 3.0
