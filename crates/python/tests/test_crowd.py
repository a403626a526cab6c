"""Crowd navigation: `cpnav.crowd` is `cpnav crowd --json`."""

import pytest

import cpnav


@pytest.mark.parametrize(
    "planner,predictor,start,seed",
    [("acp-mpc", "cv", 300, 0), ("acp-rrt", "lstm", 200, 3), ("cp-sipp", "cv", 100, 0)],
)
def test_crowd_is_the_cli_json(cli, planner, predictor, start, seed):
    args = ["--planner", planner, "--predictor", predictor, "--start-index", start]
    want = cli.json("crowd", "--scene", "eth", *args, "--seed", seed, "--max-steps", 40)
    got = cpnav.crowd(
        "eth", planner, predictor=predictor, start_index=start, seed=seed, max_steps=40
    )
    assert got == want
    no_log = cpnav.crowd(
        "eth", planner, predictor=predictor, start_index=start, seed=seed, max_steps=40, log=False
    )
    assert "log" not in no_log and no_log["steps"] == want["steps"]  # as --no-log
    assert len(got["log"]) == got["steps"]


def test_trajectron_predictions(datasets):
    out = cpnav.crowd(
        "eth",
        "acp-mpc",
        predictor=None,
        predictions=datasets / "trajectron" / "biwi_eth.csv",
        start_index=300,
        log=False,
    )
    assert out["predictor"].startswith("predictions:")
    assert out["forecasts"]["external"] > 0 and out["reached"]


def test_the_oracle_forecasts_the_truth():
    out = cpnav.crowd("hotel", "acp-mpc", predictor="oracle", start_index=200, log=False)
    assert out["predictor"] == "oracle"
    assert out["forecasts"]["constant_velocity"] == 0
    assert out["miscoverage"]["issued"]["misses"] == [0] * 12
    assert out["reached"]


def test_errors(tmp_path):
    with pytest.raises(cpnav.InputError, match="planner"):
        cpnav.crowd("eth", "prm")
    with pytest.raises(cpnav.InputError, match="scene"):
        cpnav.crowd("mars")
    with pytest.raises(cpnav.InputError, match="start_index"):
        cpnav.crowd("eth", start_index=100_000)
    with pytest.raises(cpnav.InputError, match="start_index"):
        cpnav.crowd("eth", start_index=-1)
    with pytest.raises(cpnav.InputError, match="start index"):
        cpnav.crowd("eth", start_index=2**62)
    with pytest.raises(cpnav.InputError):
        cpnav.crowd("eth", miscoverage=1.5)
    elsewhere = tmp_path / "elsewhere.csv"
    elsewhere.write_text("frame,ped,horizon,x,y\n99999990,1,1,0.0,0.0\n")
    with pytest.raises(cpnav.InputError, match="another scene"):
        cpnav.crowd("eth", predictor=None, predictions=elsewhere)
    with pytest.raises(cpnav.InputError, match="lstm:nowhere"):
        cpnav.crowd("eth", predictor="lstm:nowhere.safetensors")
    with pytest.raises(cpnav.InputError, match="not both"):
        cpnav.crowd("eth", predictor="cv", predictions="datasets/trajectron/biwi_eth.csv")


def test_no_predictor_is_constant_velocity_and_a_miscoverage_may_be_text():
    plain = cpnav.crowd("hotel", "acp-mpc", start_index=200, max_steps=20, log=False)
    assert plain["predictor"] == "cv"
    text = cpnav.crowd(
        "hotel", "acp-mpc", predictor=None, start_index=200, max_steps=20, log=False,
        miscoverage="1/10",
    )
    assert text == plain


def test_the_egocentric_score_is_the_cli_json(cli):
    args = ["--planner", "acp-mpc", "--predictor", "cv", "--start-index", 200]
    extra = ["--score", "egocentric", "--score-window", 30, "--max-steps", 40]
    want = cli.json("crowd", "--scene", "hotel", *args, *extra)
    got = cpnav.crowd(
        "hotel", "acp-mpc", predictor="cv", start_index=200, max_steps=40,
        score="egocentric", score_window=30,
    )
    assert got == want
    assert got["score"] == "egocentric" and got["score_window"] == 30
    plain = cpnav.crowd("hotel", "acp-mpc", predictor="cv", start_index=200, max_steps=40)
    assert plain["score"] == "max" and "score_window" not in plain


def test_egocentric_errors():
    with pytest.raises(cpnav.InputError, match="acp-mpc"):
        cpnav.crowd("eth", "acp-rrt", score="egocentric")
    with pytest.raises(cpnav.InputError, match="score"):
        cpnav.crowd("eth", "acp-mpc", score="ego")
    with pytest.raises(cpnav.InputError, match="score_window"):
        cpnav.crowd("eth", "acp-mpc", score_window=20)
    with pytest.raises(cpnav.InputError, match="^score_window 0: "):
        cpnav.crowd("eth", "acp-mpc", score="egocentric", score_window=0)
    with pytest.raises(cpnav.InputError, match="score_window -1"):
        cpnav.crowd("eth", "acp-mpc", score="egocentric", score_window=-1)


def test_the_normalized_score_and_the_clear_depth_are_the_cli_json(cli):
    args = ["--planner", "acp-mpc", "--predictor", "cv", "--start-index", 200, "--max-steps", 40]
    extra = ["--score", "normalized", "--clear-depth", 12]
    want = cli.json("crowd", "--scene", "hotel", *args, *extra)
    got = cpnav.crowd(
        "hotel", "acp-mpc", predictor="cv", start_index=200, max_steps=40,
        score="normalized", clear_depth=12,
    )
    assert got == want
    assert got["score"] == "normalized" and len(got["first_seen_scale"]) == 12
    assert got["method"] and "score_window" not in got
    with pytest.raises(cpnav.InputError, match="^score normalized: needs the planner acp-mpc"):
        cpnav.crowd("eth", "cp-sipp", score="normalized")
    with pytest.raises(cpnav.InputError, match="score_window"):
        cpnav.crowd("eth", "acp-mpc", score="normalized", score_window=20)
    with pytest.raises(cpnav.InputError, match="^clear_depth 3: needs planner"):
        cpnav.crowd("eth", "rrt", clear_depth=3)
    with pytest.raises(cpnav.InputError, match="^clear_depth 0: needs planner"):
        cpnav.crowd("eth", "acp-rrt", clear_depth=0)
    with pytest.raises(cpnav.InputError, match="^clear_depth 13: must be in 0..=12"):
        cpnav.crowd("eth", "acp-mpc", clear_depth=13)
    with pytest.raises(cpnav.InputError, match="clear_depth -1"):
        cpnav.crowd("eth", "acp-mpc", clear_depth=-1)


def test_ecp_mpc_is_the_cli_json_with_its_own_score(cli):
    args = ["--planner", "ecp-mpc", "--predictor", "cv", "--start-index", 100, "--max-steps", 40]
    want = cli.json("crowd", "--scene", "hotel", *args)
    got = cpnav.crowd("hotel", "ecp-mpc", predictor="cv", start_index=100, max_steps=40)
    assert got == want
    assert got["score"] == "egocentric" and got["score_window"] == 15
    assert got["ecp"] == {"step": 0.02, "window": 15, "segment": 4}
    assert 0.0 <= got["candidate_miscoverage"] <= 1.0
    with pytest.raises(cpnav.InputError, match="ecp-mpc"):
        cpnav.crowd("hotel", "ecp-mpc", score="max")
    with pytest.raises(cpnav.InputError, match="^holonomic=True: .*unicycle"):
        cpnav.crowd("hotel", "ecp-mpc", holonomic=True)
    with pytest.raises(cpnav.InputError, match="^max_steps 1000: "):
        cpnav.crowd("hotel", "acp-mpc", max_steps=1000)


def test_predictions_for_another_scene_are_warned_about(datasets):
    with pytest.warns(UserWarning, match="another scene"):
        out = cpnav.crowd(
            "hotel", "acp-mpc", predictor=None,
            predictions=datasets / "trajectron" / "biwi_eth.csv", max_steps=20, log=False,
        )
    assert out["forecasts"]["external"] == 0
    with pytest.warns(UserWarning, match="another scene"):
        cpnav.calibrate(
            datasets / "eth-ucy" / "biwi_hotel.txt",
            predictions=datasets / "trajectron" / "biwi_eth.csv",
        )


def test_the_signature_shows_the_defaults():
    import inspect

    params = inspect.signature(cpnav.crowd).parameters
    assert params["predictor"].default is None
    assert params["miscoverage"].default == 0.1
    assert params["planner"].default == "acp-rrt"
    assert params["score"].default is None
    assert params["clear_depth"].default is None
