"""Predictors and the ETH/UCY calibration pipeline: closed forms in numpy, scores recomputed
from the tracks with `cpnav.Predictor`, and `cpnav calibrate` on the bundled data."""

import warnings

import numpy as np
import pytest

import cpnav


def test_constant_velocity_is_the_last_displacement_repeated():
    rng = np.random.default_rng(2)
    observed = rng.normal(size=(6, 8, 2))
    got = cpnav.predict(observed, "cv", horizon=5)
    v = observed[:, -1] - observed[:, -2]
    want = observed[:, -1][:, None, :] + np.arange(1, 6)[None, :, None] * v[:, None, :]
    assert got.shape == (6, 5, 2)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_linear_is_least_squares_through_the_observations():
    rng = np.random.default_rng(4)
    observed = rng.normal(size=(5, 8, 2))
    got = cpnav.Predictor("linear").predict(observed, horizon=12)
    t = np.arange(8)
    future = np.arange(8, 20)
    for i in range(5):
        for d in range(2):
            b, a = np.polyfit(t, observed[i, :, d], 1)
            np.testing.assert_allclose(got[i, :, d], a + b * future, atol=1e-9)


def test_lstm_models_differ_by_held_out_scene():
    walk = np.array([[[0.4 * t, 0.1 * t] for t in range(8)]])
    eth = cpnav.Predictor("lstm", scene="eth").predict(walk)
    hotel = cpnav.predict(walk, "lstm", scene="hotel")
    assert eth.shape == hotel.shape == (1, 12, 2)
    assert np.isfinite(eth).all() and not np.array_equal(eth, hotel)
    # close to walking on
    assert np.abs(eth[0, 0] - [3.2, 0.8]).max() < 0.3


def test_predictor_errors():
    with pytest.raises(cpnav.InputError, match="needs scene"):
        cpnav.Predictor("lstm")
    with pytest.raises(cpnav.InputError, match="unknown predictor"):
        cpnav.Predictor("kalman")
    with pytest.raises(cpnav.InputError, match="scene \"mars\""):
        cpnav.Predictor("lstm", scene="mars")
    with pytest.raises(cpnav.InputError, match="need at least 2"):
        cpnav.predict(np.zeros((1, 1, 2)), "cv")
    with pytest.raises(cpnav.InputError, match="got shape"):
        cpnav.predict(np.zeros((1, 8, 3)), "cv")
    with pytest.raises(cpnav.InputError, match="nonexistent.safetensors"):
        cpnav.Predictor("lstm:/nonexistent.safetensors")


def read_tracks(path):
    rows = np.loadtxt(path)
    return {(int(p), int(f)): (x, y) for f, p, x, y in rows}, sorted({int(f) for f in rows[:, 0]})


def recompute_scores(tracks_file, predictor, frames, observe=8, horizon=12, step=10):
    """R_f(h) = max over the pedestrians at f with a full history and future."""
    pos, _ = read_tracks(tracks_file)
    peds_at = {}
    for p, f in pos:
        peds_at.setdefault(f, []).append(p)
    rows = []
    for f in frames:
        history, future = [], []
        for p in sorted(peds_at.get(f, [])):
            obs = [pos.get((p, f - step * k)) for k in range(observe - 1, -1, -1)]
            fut = [pos.get((p, f + step * h)) for h in range(1, horizon + 1)]
            if None not in obs and None not in fut:
                history.append(obs)
                future.append(fut)
        predicted = predictor.predict(np.array(history), horizon)
        rows.append(np.linalg.norm(predicted - np.array(future), axis=-1).max(axis=0))
    return np.array(rows)


@pytest.mark.parametrize("name", ["cv", "lstm"])
def test_calibration_scores_are_the_max_error_over_pedestrians(datasets, name):
    tracks = datasets / "eth-ucy" / "biwi_eth.txt"
    out = cpnav.calibrate(tracks, name, frame_end=3000)
    assert out["scores"].shape == (len(out["frames"]), 12)
    predictor = cpnav.Predictor(name, scene="eth")  # plain lstm on ETH is the ETH-held-out model
    want = recompute_scores(tracks, predictor, out["frames"])
    np.testing.assert_allclose(out["scores"], want, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "name,file,extra",
    [
        ("lstm", "biwi_eth.txt", []),
        ("cv", "crowds_zara01.txt", ["--frame-start", "1000", "--frame-end", "6000",
                                     "--frame-stride", "3"]),
        ("linear", "biwi_hotel.txt", ["--observe", "4", "--horizon", "6"]),
    ],
)
def test_calibrate_matches_cpnav_calibrate(cli, datasets, tmp_path, name, file, extra):
    tracks = datasets / "eth-ucy" / file
    out_file = tmp_path / "scores.csv"
    summary = cli.json("calibrate", "--tracks", tracks, "--predictor", name, "--out", out_file,
                       *extra)
    want = np.loadtxt(out_file, delimiter=",", skiprows=1, ndmin=2)
    options = dict(zip(extra[::2], extra[1::2]))
    got = cpnav.calibrate(
        tracks, name,
        observe=int(options.get("--observe", 8)),
        horizon=int(options.get("--horizon", 12)),
        frame_start=int(options["--frame-start"]) if "--frame-start" in options else None,
        frame_end=int(options["--frame-end"]) if "--frame-end" in options else None,
        frame_stride=int(options.get("--frame-stride", 1)),
    )
    np.testing.assert_array_equal(got["scores"], want)
    assert summary["samples"] == len(got["frames"])
    assert summary["frames"] == [got["frames"][0], got["frames"][-1]]
    assert summary["pedestrians"] == got["pedestrians"].sum()


def test_calibrate_errors_have_the_cli_messages(cli, datasets):
    tracks = datasets / "eth-ucy" / "biwi_eth.txt"
    code, message = cli.error("calibrate", "--tracks", tracks, "--predictor", "cv",
                              "--frame-start", "999999", "--out", "/dev/null")
    with pytest.raises(cpnav.InputError) as e:
        cpnav.calibrate(tracks, "cv", frame_start=999999)
    assert str(e.value) == message.replace("--observe", "observe").replace("--horizon", "horizon")
    code, message = cli.error("calibrate", "--tracks", tracks.with_name("missing.txt"),
                              "--predictor", "cv", "--out", "/dev/null")
    with pytest.raises(cpnav.InputError) as e:
        cpnav.calibrate(tracks.with_name("missing.txt"), "cv")
    assert str(e.value) == message and code == 2
    with pytest.raises(cpnav.InputError, match="give predictor or predictions"):
        cpnav.calibrate(tracks)


def test_an_observe_the_lstm_was_not_trained_on_warns(datasets):
    tracks = datasets / "eth-ucy" / "biwi_hotel.txt"
    with pytest.warns(UserWarning, match="observe 3: the model lstm was trained on 8 observed"):
        out = cpnav.calibrate(tracks, "lstm", observe=3, frame_end=3000)
    assert out["scores"].shape[1] == 12
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cpnav.calibrate(tracks, "lstm", frame_end=3000)
        cpnav.calibrate(tracks, "cv", observe=3, frame_end=3000)
