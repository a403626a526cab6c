"""Split conformal: `cpnav.quantiles` & co. against an independent numpy computation and
against `cpnav quantiles` / `cpnav coverage` on the bundled scores."""

import math
from fractions import Fraction

import numpy as np
import pytest

import cpnav


def reference_quantiles(scores, miscoverage):
    """The r-th smallest score per column, r = ceil((n + 1)(1 - a)) in exact rationals."""
    scores = np.asarray(scores, dtype=float)
    n = scores.shape[0]
    a = Fraction(repr(miscoverage))
    r = math.ceil((n + 1) * (1 - a))
    if r > n:
        return np.full(scores.shape[1], np.inf)
    return np.sort(scores, axis=0)[r - 1]


def test_quantiles_match_numpy_on_random_tables():
    rng = np.random.default_rng(7)
    for n in [1, 2, 9, 19, 20, 99, 100, 999]:
        scores = rng.exponential(size=(n, 4))
        for a in [0.01, 0.05, 0.059, 0.1, 0.2, 0.3, 0.5, 0.9]:
            got = cpnav.quantiles(scores, a)
            assert got.shape == (4,) and got.dtype == np.float64
            np.testing.assert_array_equal(got, reference_quantiles(scores, a))


def test_rank_is_exact_where_the_float_formula_is_off_by_one():
    # (999 + 1) * (1 - 0.059) is 941.0000000000001 in doubles: the float ceiling says 942
    assert math.ceil((999 + 1) * (1 - 0.059)) == 942
    assert cpnav.rank(999, 0.059) == 941
    scores = np.arange(1, 1000, dtype=float).reshape(999, 1)
    assert cpnav.quantiles(scores, 0.059)[0] == 941.0
    # a string is read exactly too, and so is a ratio
    assert cpnav.quantiles(scores, "0.059")[0] == 941.0
    assert cpnav.rank(2, "1/3") == 2


def test_infinite_quantile_is_inf():
    q = cpnav.quantiles([[0.5, 1.0]] * 5, 0.1)  # rank ceil(6 * 0.9) = 6 > 5
    assert np.isposinf(q).all()


def test_quantiles_match_the_cli_on_the_bundled_scores(cli, datasets):
    path = datasets / "scenarios" / "room-32-32-4-scores.csv"
    scores = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    for a in ["0.05", "0.1", "0.059", "0.3", "0.001"]:
        out = cli.json("quantiles", "--scores", path, "--miscoverage", a)
        want = np.array([np.inf if q is None else q for q in out["quantiles"]])
        np.testing.assert_array_equal(cpnav.quantiles(scores, float(a)), want)
        assert cpnav.rank(out["n"], float(a)) == out["rank"]


def test_quantile_table_rows_are_quantiles():
    scores = np.random.default_rng(1).uniform(size=(50, 3))
    levels = [0.05, 0.1, 0.2]
    table = cpnav.quantile_table(scores, levels)
    assert table.shape == (3, 3)
    for row, a in zip(table, levels):
        np.testing.assert_array_equal(row, reference_quantiles(scores, a))


def test_confidence_matches_numpy_counts():
    rng = np.random.default_rng(3)
    scores = rng.uniform(size=(40, 3))
    d = rng.uniform(-0.1, 1.1, size=(5, 7))
    for t in [0, 1, 2, 3, 10]:
        column = scores[:, min(max(t, 1), 3) - 1]
        counts = (column[None, None, :] <= d[..., None]).sum(axis=-1)
        np.testing.assert_array_equal(cpnav.confidence(scores, d, t), counts / 41)
        np.testing.assert_array_equal(
            cpnav.confidence(scores, d, t, paper_confidence=True), counts / 40
        )
    assert cpnav.confidence(scores, 2.0, 1) == 40 / 41


def test_union_bound():
    assert cpnav.union_bound([]) == 0.0
    assert cpnav.union_bound([0.5, 0.4]) == 1.0
    assert cpnav.union_bound([0.99, 0.98, 0.97]) == pytest.approx(0.06)
    assert cpnav.union_bound([float("nan")]) == 1.0


def test_coverage_matches_numpy_and_the_cli(cli, datasets, tmp_path):
    # real ETH/UCY scores: constant velocity on HOTEL, calibrated on the first half
    out = cpnav.calibrate(datasets / "eth-ucy" / "biwi_hotel.txt", "cv")
    scores = out["scores"]
    half = len(scores) // 2
    cal, test = scores[:half], scores[half:]
    got = cpnav.coverage(cal, test, 0.1)
    q = reference_quantiles(cal, 0.1)
    np.testing.assert_array_equal(got["quantiles"], q)
    np.testing.assert_array_equal(got["coverage"], (test <= q).mean(axis=0))
    assert (got["n_calibration"], got["n_test"]) == (half, len(scores) - half)
    header = ",".join(f"h{h}" for h in range(1, 13))
    np.savetxt(tmp_path / "cal.csv", cal, delimiter=",", header=header, comments="", fmt="%.17g")
    np.savetxt(tmp_path / "test.csv", test, delimiter=",", header=header, comments="", fmt="%.17g")
    want = cli.json(
        "coverage", "--calibration", tmp_path / "cal.csv", "--test", tmp_path / "test.csv",
        "--miscoverage", "0.1",
    )
    assert want["coverage"] == got["coverage"].tolist()
    assert want["quantiles"] == got["quantiles"].tolist()


@pytest.mark.parametrize("a", ["0", "1.5", "-0.1"])
def test_bad_miscoverage_has_the_cli_message(cli, datasets, a):
    path = datasets / "scenarios" / "room-32-32-4-scores.csv"
    code, message = cli.error("quantiles", "--scores", path, "--miscoverage", a)
    with pytest.raises(cpnav.InputError) as e:
        cpnav.quantiles([[1.0]], a)
    assert code == e.value.exit_code == 2
    assert str(e.value) == message.replace("--miscoverage", "miscoverage")
    assert isinstance(e.value, (cpnav.CpnavError, ValueError))


def test_bad_scores_are_input_errors():
    with pytest.raises(cpnav.InputError, match="sample 1, horizon 2 is -1"):
        cpnav.quantiles([[0.1, 0.2], [0.3, -1.0]], 0.1)
    with pytest.raises(cpnav.InputError, match="got shape"):
        cpnav.quantiles([0.1, 0.2], 0.1)
    with pytest.raises(cpnav.InputError, match="is NaN"):
        cpnav.quantiles([[float("nan")]], 0.1)
    with pytest.raises(ValueError):
        cpnav.quantiles(np.zeros((0, 3)), 0.1)
