"""Pickling: methods and predictors go through ``pickle`` and ``copy`` (and so to
``multiprocessing`` workers) and come back equal; methods key a dict by their settings."""

import copy
import pickle

import numpy as np
import pytest

import cpnav

METHODS = [
    cpnav.Method.split(),
    cpnav.Method.aci(step=0.03),
    cpnav.Method.acp(),
    cpnav.Method.acp(step=0.07, lambda0=2.0, lambda_min=0.5, lambda_max=9.0, base="running"),
    cpnav.Method.acp(base="window", window=40),
    cpnav.Method.acp(base="external"),
    cpnav.Method.pid(lr=0.2, k_i=0.0, c_sat=2.0),
    cpnav.Method.gate(window=30, block=3, permutations=199, seed=7, horizon=2),
    cpnav.Method.gate(),
]


@pytest.mark.parametrize("method", METHODS, ids=repr)
def test_a_method_survives_pickle_and_copy(method):
    for back in (pickle.loads(pickle.dumps(method)), copy.copy(method), copy.deepcopy(method)):
        assert back == method and repr(back) == repr(method)
        assert back.settings() == method.settings()
        assert hash(back) == hash(method)


def test_methods_key_a_dict_by_their_settings():
    results = {m: i for i, m in enumerate(METHODS)}
    assert len(results) == len(METHODS)
    assert results[cpnav.Method.aci(step=0.03)] == 1
    assert cpnav.Method.aci(step=0.03) not in {cpnav.Method.aci(step=0.05)}
    # equal methods hash alike, -0 and 0 too
    assert cpnav.Method.pid(k_i=-0.0) == cpnav.Method.pid(k_i=0.0)
    assert hash(cpnav.Method.pid(k_i=-0.0)) == hash(cpnav.Method.pid(k_i=0.0))


def test_every_float_comes_back_to_the_bit():
    # decimal text read back by serde_json's default parser is one ulp off for about a tenth
    # of the doubles: 0.09999999999999999 came back as 0.1, a gate level of 0.9999999999999999
    # as 1 (the workspace builds it with float_roundtrip)
    for method in (
        cpnav.Method.aci(step=0.09999999999999999),
        cpnav.Method.gate(level=0.9999999999999999),
        cpnav.Method.acp(lambda0=1.0000000000000002, lambda_min=1.0, lambda_max=1.0000000000000004),
    ):
        back = pickle.loads(pickle.dumps(method))
        assert back == method and back.settings() == method.settings()
        assert copy.deepcopy(method) == method


def test_settings_that_fail_the_checks_are_refused_on_unpickling():
    restore, (settings,) = cpnav.Method.acp(step=0.5).__reduce__()
    assert restore(settings) == cpnav.Method.acp(step=0.5)
    bad = settings.replace('"step":0.5', '"step":-0.5')
    assert bad != settings
    with pytest.raises(cpnav.InputError, match="step"):
        restore(bad)


def test_a_predictor_survives_pickle_and_predicts_the_same(datasets):
    walk = np.array([[[0.4 * k, 0.0] for k in range(8)]])
    model = datasets.parent / "crates" / "predict" / "models" / "lstm-eth.safetensors"
    for p in (
        cpnav.Predictor("cv"),
        cpnav.Predictor("linear"),
        cpnav.Predictor("lstm", scene="hotel"),
        cpnav.Predictor(f"lstm:{model}"),
    ):
        back = pickle.loads(pickle.dumps(p))
        assert repr(back) == repr(p) and back.name == p.name
        np.testing.assert_array_equal(back.predict(walk, 12), p.predict(walk, 12))
        assert repr(copy.deepcopy(p)) == repr(p)


def test_a_scenario_survives_pickle_and_plans_the_same(datasets):
    room = cpnav.Scenario.load(datasets / "scenarios" / "room-32-32-4.toml")
    small = cpnav.Scenario(["....", ".@@.", "...."], (0, 0), (3, 2), 12,
                           scores=[[0.3, 0.1], [0.1, 0.4], [0.2, 0.2]],
                           obstacles=[[[2.0, 0.0], [2.0, 1.0]]], obstacle_radius=0.3,
                           confidence_levels=[0.7, 0.5], min_confidence=0.5,
                           connectivity=4, robot_radius=0.1, gamma=0.25, goal_mode="stay",
                           paper_confidence=True)
    for s in (room, small):
        back = pickle.loads(pickle.dumps(s))
        assert repr(back) == repr(s)
        np.testing.assert_array_equal(back.passable, s.passable)
        np.testing.assert_array_equal(back.confidence(5), s.confidence(5))
        strip = lambda p: {k: v for k, v in p.items() if k != "stats"}
        assert strip(cpnav.plan(back, "st-astar")) == strip(cpnav.plan(s, "st-astar"))
        assert repr(copy.deepcopy(s)) == repr(s)


def test_a_relative_model_path_is_found_by_a_worker_in_another_folder(datasets, tmp_path, monkeypatch):
    models = datasets.parent / "crates" / "predict" / "models"
    monkeypatch.chdir(models)
    p = cpnav.Predictor("lstm:lstm-eth.safetensors")
    text = pickle.dumps(p)
    monkeypatch.chdir(tmp_path)
    back = pickle.loads(text)
    walk = np.array([[[0.4 * k, 0.0] for k in range(8)]])
    np.testing.assert_array_equal(back.predict(walk, 12), p.predict(walk, 12))
    assert back.name == f"lstm:{models / 'lstm-eth.safetensors'}"
