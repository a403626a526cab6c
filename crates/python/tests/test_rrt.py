"""ACP-RRT: `cpnav.rrt` is `cpnav rrt --json`, and `cpnav.rrt_replan` is one of its steps."""

import numpy as np
import pytest

import cpnav


@pytest.fixture(scope="module")
def paper(datasets):
    return datasets / "scenarios" / "acp-rrt-paper.toml"


@pytest.mark.parametrize("planner,seed", [("acp-rrt", 0), ("rrt", 3)])
def test_rrt_is_the_cli_json(cli, paper, planner, seed):
    want = cli.json("rrt", paper, "--planner", planner, "--seed", seed, "--no-timings")
    got = cpnav.rrt(paper, planner, seed=seed, timings=False)
    assert got == want
    no_log = cpnav.rrt(str(paper), planner, seed=seed, timings=False, log=False)
    assert no_log["log"] == [] and no_log["steps"] == want["steps"]


def test_timings_are_reported_by_default(paper):
    out = cpnav.rrt(paper, log=False)
    assert out["replan_time"]["max_ms"] >= out["replan_time"]["median_ms"] >= 0


def test_replan_is_a_step_of_the_run(paper):
    run = cpnav.rrt(paper, seed=1, timings=False)
    for t in [0, 10]:
        r = cpnav.rrt_replan(paper, seed=1, t=t)
        assert r["step"] == run["log"][t]
        n = len(r["nodes"])
        assert r["nodes"].shape == (n, 2) and n == r["step"]["tree_nodes"]
        assert r["parent"][0] == -1 and (r["parent"][1:] < np.arange(1, n)).all()
        path = r["path"]
        assert path[0] == 0 and len(path) == r["step"]["path_nodes"]
        assert (r["parent"][path[1:]] == path[:-1]).all()
        horizon = len(r["radii"])
        assert r["predicted"].shape == (len(r["obstacle_radius"]), horizon + 1, 2)
        np.testing.assert_array_equal(r["robot"], r["step"]["position"])
        np.testing.assert_array_equal(r["nodes"][0], r["robot"])
        assert (r["node_t"][path] == np.sort(r["node_t"][path])).all()
    baseline = cpnav.rrt_replan(paper, "rrt")
    assert (baseline["radii"] == 0).all()


def test_errors(paper, tmp_path, cli):
    with pytest.raises(cpnav.InputError, match="unknown planner"):
        cpnav.rrt(paper, "prm")
    with pytest.raises(cpnav.InputError, match="ended after"):
        cpnav.rrt_replan(paper, t=10_000)
    bad = tmp_path / "bad.toml"
    bad.write_text(paper.read_text().replace("[robot]", "[robot]\nwheels = 3", 1))
    code, message = cli.error("rrt", bad)
    with pytest.raises(cpnav.InputError) as e:
        cpnav.rrt(bad)
    assert str(e.value) == message and code == 2
