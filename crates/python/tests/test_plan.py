"""Grid planning: `cpnav.plan` is `cpnav plan --json`, from a file or from arrays, and the
per-step confidence and the union bound recomputed in numpy from the scenario."""

import math
import os

import numpy as np
import pytest

import cpnav

PLANNERS = ["cp-sipp", "st-astar"]


@pytest.fixture(scope="module")
def room(datasets):
    return datasets / "scenarios" / "room-32-32-4.toml"


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("paper", [False, True])
def test_plan_is_the_cli_json(cli, untimed, room, planner, paper):
    extra = ["--paper-confidence"] if paper else []
    want = cli.json("plan", room, "--planner", planner, *extra)
    got = cpnav.plan(str(room), planner=planner, paper_confidence=paper)
    assert list(got) == list(want)  # the same keys in the same order
    assert untimed(got) == untimed(want)
    assert set(got["stats"]) == set(want["stats"])
    # a path-like and a loaded Scenario give the same
    assert untimed(cpnav.plan(room, planner, paper_confidence=paper)) == untimed(want)
    loaded = cpnav.Scenario.load(room, paper_confidence=paper)
    assert untimed(cpnav.plan(loaded, planner)) == untimed(want)


def test_default_planner_is_cp_sipp(room):
    assert cpnav.plan(str(room))["planner"] == "cp-sipp"


def recompute_confidence(s, scores, x, y, t):
    """c(s, t) by a direct scan of obstacles and scores (finite-sample form)."""
    d = math.inf
    for path, r in zip(s.obstacles, s.obstacle_radius):
        c = path[min(t, len(path) - 1)]
        d = min(d, math.hypot(x - c[0], y - c[1]) - r)
    column = scores[:, min(max(t, 1), scores.shape[1]) - 1]
    return np.count_nonzero(column <= d) / (len(column) + 1)


@pytest.mark.parametrize("planner", PLANNERS)
def test_plan_from_arrays_equals_plan_from_the_file(untimed, room, datasets, planner):
    loaded = cpnav.Scenario.load(room)
    scores = np.loadtxt(datasets / "scenarios" / "room-32-32-4-scores.csv", delimiter=",",
                        skiprows=1, ndmin=2)
    built = cpnav.Scenario(
        loaded.passable, loaded.start, loaded.goal, loaded.horizon, scores, loaded.obstacles,
        obstacle_radius=loaded.obstacle_radius, confidence_levels=[0.95, 0.9, 0.8],
        min_confidence="auto", connectivity=8,
    )
    from_file = cpnav.plan(loaded, planner)
    assert untimed(cpnav.plan(built, planner)) == untimed(from_file)
    arrays = cpnav.plan_arrays(built, planner)
    k = arrays["arrival_time"]
    assert arrays["path"].shape == (k + 1, 2) and arrays["path"].dtype == np.int64
    assert arrays["path"].tolist() == [[p["x"], p["y"]] for p in from_file["path"]]
    assert arrays["confidence"].tolist() == [p["confidence"] for p in from_file["path"]]
    assert np.isnan(arrays["level"][0]) and arrays["level"][1:].min() >= arrays["min_confidence"]
    # every step's confidence and the union bound, recomputed independently
    want = [1.0] + [recompute_confidence(built, scores, x, y, t)
                    for t, (x, y) in enumerate(arrays["path"]) if t >= 1]
    np.testing.assert_allclose(arrays["confidence"], want, rtol=0, atol=1e-15)
    assert arrays["violation_bound"] == pytest.approx(min(1.0, sum(1 - c for c in want[1:])))
    assert arrays["violation_bound"] == pytest.approx(cpnav.union_bound(arrays["confidence"][1:]))
    assert arrays["lowest_confidence"] == min(want[1:])
    # the scenario's own confidence field agrees
    t = 5
    x, y = arrays["path"][t]
    assert built.confidence(t)[y, x] == arrays["confidence"][t]
    assert built.clearance(t)[y, x] == pytest.approx(arrays["clearance"][t])


def test_no_path_is_not_an_error():
    walled = ["..@..", "..@..", "..@.."]
    s = cpnav.Scenario(walled, (0, 0), (4, 0), 20, [[0.1]], [], confidence_levels=[0.5],
                       min_confidence=0.5)
    out = cpnav.plan_arrays(s)
    assert out["status"] == "no_path" and out["path"] is None and out["arrival_time"] is None
    assert cpnav.plan(s)["path"] is None


def test_bad_scenario_files_have_the_cli_messages(cli, tmp_path, room):
    text = room.read_text()
    map_file = (room.parent / "../movingai/room-32-32-4.map").resolve()
    scores_file = (room.parent / "room-32-32-4-scores.csv").resolve()
    text = text.replace('"../movingai/room-32-32-4.map"', f'"{map_file}"')
    text = text.replace('"room-32-32-4-scores.csv"', f'"{scores_file}"')
    cases = {
        "horizon": text.replace("horizon = 150", "horizon = -1"),
        "start": text.replace("start = [1, 1]", "start = [40, 1]"),
        "levels": text.replace("confidence_levels = [0.95, 0.9, 0.8]", "confidence_levels = [1.5]"),
        "toml": text + "\n[[[",
        "key": text.replace("[time]", "[time]\nspeed = 3"),
    }
    for name, body in cases.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(body)
        code, message = cli.error("plan", path, "--planner", "cp-sipp")
        with pytest.raises(cpnav.InputError) as e:
            cpnav.plan(str(path))
        assert (code, str(e.value)) == (e.value.exit_code, message), name
    with pytest.raises(cpnav.InputError) as e:
        cpnav.plan(str(tmp_path / "missing.toml"))
    assert str(e.value) == cli.error("plan", tmp_path / "missing.toml", "--planner", "cp-sipp")[1]


def test_bad_arguments_name_the_argument():
    with pytest.raises(cpnav.InputError, match="unknown planner"):
        cpnav.plan("x.toml", planner="rrt")
    with pytest.raises(cpnav.InputError, match="robot.start"):
        cpnav.Scenario(np.ones((3, 3), bool), (5, 0), (1, 1), 5, [[0.1]], [])
    with pytest.raises(cpnav.InputError, match="collides"):
        cpnav.Scenario(np.ones((3, 3), bool), (0, 0), (2, 2), 5, [[0.1]], [[[0.0, 0.0]]])
    with pytest.raises(cpnav.InputError, match="connectivity 6"):
        cpnav.Scenario(np.ones((3, 3), bool), (0, 0), (2, 2), 5, [[0.1]], [], connectivity=6)
    with pytest.raises(cpnav.InputError, match="obstacle_radius"):
        cpnav.Scenario(np.ones((3, 3), bool), (0, 0), (2, 2), 5, [[0.1]], [[[2.0, 0.0]]],
                       obstacle_radius=[0.1, 0.2])
    with pytest.raises(cpnav.InputError, match="obstacles\\[0\\]"):
        cpnav.Scenario(np.ones((3, 3), bool), (0, 0), (2, 2), 5, [[0.1]], [[[2.0, 0.0, 1.0]]])
    with pytest.raises(TypeError):
        cpnav.plan(os.curdir, planner="cp-sipp", unknown=1)


def test_a_plan_past_the_calibrated_horizons_warns_as_the_cli_does(room):
    # `cpnav plan`'s stderr line: 30 calibrated horizons, arrival at 52
    with pytest.warns(UserWarning, match=r"relies on times 31\.\.=52, past horizon 30, the last"):
        cpnav.plan(room)
    # one horizon per time the plan relies on: no warning
    import warnings

    s = cpnav.Scenario(["...."], (0, 0), (3, 0), 5, scores=np.full((3, 3), 0.1),
                       obstacles=[], confidence_levels=[0.5], min_confidence=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cpnav.plan(s)["arrival_time"] == 3
