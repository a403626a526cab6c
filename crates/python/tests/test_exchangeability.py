"""The exchangeability gate: `cpnav.ks_distance` against numpy, `cpnav.gate` against
`cpnav gate`, and the warm-up gate object."""

import numpy as np
import pytest

import cpnav


def reference_ks(a, b):
    a, b = np.sort(a), np.sort(b)
    x = np.concatenate([a, b])
    fa = np.searchsorted(a, x, side="right") / len(a)
    fb = np.searchsorted(b, x, side="right") / len(b)
    return np.abs(fa - fb).max()


def test_ks_distance_matches_numpy_with_ties():
    rng = np.random.default_rng(5)
    for n, m in [(1, 1), (10, 7), (100, 40), (333, 50)]:
        a = rng.integers(0, 6, size=n).astype(float)  # many ties
        b = rng.integers(1, 8, size=m).astype(float)
        assert cpnav.ks_distance(a, b) == pytest.approx(reference_ks(a, b), abs=1e-15)
        c = rng.normal(size=n)
        d = rng.normal(0.5, size=m)
        assert cpnav.ks_distance(c, d) == pytest.approx(reference_ks(c, d), abs=1e-15)


def write_column(path, values):
    np.savetxt(path, values, header="score", comments="", fmt="%.17g")
    return path


@pytest.mark.parametrize("block,seed", [(1, 0), (5, 3), (20, 9)])
def test_gate_matches_cpnav_gate(cli, tmp_path, block, seed):
    rng = np.random.default_rng(block)
    calibration = rng.exponential(size=120)
    new = rng.exponential(size=40) * 1.5
    cal_file = write_column(tmp_path / "cal.csv", calibration)
    new_file = write_column(tmp_path / "new.csv", new)
    want = cli.json(
        "gate", "--calibration", cal_file, "--new", new_file, "--block", block,
        "--permutations", 499, "--seed", seed, "--level", 0.05,
    )
    got = cpnav.gate(calibration, new, block=block, permutations=499, seed=seed, level=0.05)
    assert got == want


def test_gate_errors_have_the_cli_messages(cli, tmp_path):
    f = write_column(tmp_path / "x.csv", [1.0, 2.0])
    common = ["--calibration", f, "--new", f, "--permutations", 9, "--seed", 0]
    code, message = cli.error("gate", *common, "--block", 0, "--level", 0.05)
    with pytest.raises(cpnav.InputError) as e:
        cpnav.gate([1.0, 2.0], [1.0, 2.0], block=0, permutations=9)
    assert str(e.value) == message.replace("--block", "block") and code == 2
    code, message = cli.error("gate", *common, "--block", 1, "--level", 1.5)
    with pytest.raises(cpnav.InputError) as e:
        cpnav.gate([1.0, 2.0], [1.0, 2.0], permutations=9, level=1.5)
    assert str(e.value) == message.replace("--level", "level")
    with pytest.raises(cpnav.InputError, match="empty"):
        cpnav.ks_distance([], [1.0])


def test_warmup_gate_decides_once():
    calibration = np.arange(100) / 100
    gate = cpnav.ExchangeabilityGate(calibration, warmup=3, permutations=199, seed=42)
    assert gate.push(0.5) == {"state": "undecided", "collected": 1, "needed": 3}
    assert gate.uses_calibrated_cp
    gate.push(0.2)
    decision = gate.push(0.7)
    assert decision["state"] == "exchangeable" and decision["n_new"] == 3
    assert gate.push(100.0)["state"] == "exchangeable" and gate.pushed == 4
    assert gate.decision == decision


def test_automatic_block_length_grows_with_dependence():
    smooth = np.sin(np.arange(400) / 40)
    assert cpnav.automatic_block_length(smooth) >= 10
    assert cpnav.automatic_block_length(np.full(100, 0.5)) == 1
