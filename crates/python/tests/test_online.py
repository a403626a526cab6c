"""Online conformal regions: the clock of `cpnav.OnlineConformal` against independent numpy
re-implementations of split, ACI and ACP under delayed feedback, and `cpnav.replay` against
`cpnav online` on real ETH/UCY streams."""

import math
from fractions import Fraction

import numpy as np
import pytest

import cpnav


def split_quantile(known, a):
    known = np.sort(known)
    r = math.ceil((len(known) + 1) * (1 - Fraction(repr(a))))
    return np.inf if r > len(known) else known[r - 1]


def drive(oc, scores):
    """Runs the documented loop: at step t observe the scores whose truth exists (the
    prediction made at t - h, horizon h), then take the radii of the prediction made now."""
    n, k = scores.shape
    radii = []
    for t in range(n + k):
        for h in range(1, k + 1):
            if 0 <= t - h < n:
                oc.observe(scores[t - h, h - 1], h)
        if t < n:
            radii.append(oc.radii())
        oc.step()
    return np.array(radii)


def reference(scores, calibration, a, update, radius):
    """The same loop in numpy: `radius(state, known, h)` and `update(state, e)`."""
    n, k = scores.shape
    known = [list(calibration[:, h]) for h in range(k)]
    state = [dict() for _ in range(k)]
    issued = np.zeros((n, k))
    errors = np.zeros((n, k))
    for t in range(n + k):
        for h in range(1, k + 1):
            s = t - h
            if 0 <= s < n:
                e = float(scores[s, h - 1] > issued[s, h - 1])
                errors[s, h - 1] = e
                update(state[h - 1], e)
                known[h - 1].append(scores[s, h - 1])
        if t < n:
            issued[t] = [radius(state[h], known[h], h) for h in range(k)]
    return issued, errors.mean(axis=0)


@pytest.fixture
def stream():
    rng = np.random.default_rng(11)
    calibration = rng.exponential(size=(100, 2))
    # the scores grow fourfold after 60 steps: exchangeability breaks
    scale = np.where(np.arange(150) < 60, 1.0, 4.0)[:, None]
    scores = rng.exponential(size=(150, 2)) * scale
    return calibration, scores


def test_split_hands_out_the_calibrated_quantile(stream):
    calibration, scores = stream
    oc = cpnav.OnlineConformal(cpnav.Method.split(), 0.1, 2, calibration=calibration)
    radii = drive(oc, scores)
    q = cpnav.quantiles(calibration, 0.1)
    np.testing.assert_array_equal(radii, np.tile(q, (150, 1)))
    np.testing.assert_allclose(oc.realized, (scores > q).mean(axis=0))
    assert oc.scored == [150, 150]
    assert oc.t == 152 and not oc.adaptive and oc.lambdas is None


def test_aci_matches_a_numpy_reimplementation(stream):
    calibration, scores = stream
    a, g = 0.1, 0.05

    def radius(state, known, h):
        w = state.setdefault("a", a)
        if w >= 1:
            return 0.0
        if w <= 0:
            return np.inf
        r = math.ceil((len(known) + 1) * (1 - w))
        return np.inf if r > len(known) else np.sort(known)[r - 1]

    def update(state, e):
        state["a"] = state.setdefault("a", a) + g * (a - e)

    want, realized = reference(scores, calibration, a, update, radius)
    oc = cpnav.OnlineConformal(cpnav.Method.aci(step=g), a, 2, calibration=calibration)
    np.testing.assert_allclose(drive(oc, scores), want, rtol=0, atol=0)
    np.testing.assert_allclose(oc.realized, realized)


def test_acp_matches_a_numpy_reimplementation(stream):
    calibration, scores = stream
    a, k = 0.1, 0.2
    base = cpnav.quantiles(calibration, a)

    def radius(state, known, h):
        return state.setdefault("lam", 1.0) * base[h]

    def update(state, e):
        lam = state.setdefault("lam", 1.0) * math.exp(k * (e - a))
        state["lam"] = min(max(lam, 0.01), 100.0)

    want, realized = reference(scores, calibration, a, update, radius)
    oc = cpnav.OnlineConformal(cpnav.Method.acp(step=k), a, 2, calibration=calibration)
    np.testing.assert_allclose(drive(oc, scores), want, rtol=1e-12)
    np.testing.assert_allclose(oc.realized, realized)
    assert oc.adaptive and oc.lambdas.shape == (2,)


def test_gate_switches_to_acp_when_the_scores_shift(stream):
    calibration, scores = stream
    oc = cpnav.OnlineConformal(
        cpnav.Method.gate(window=20, block=1), 0.1, 2, calibration=calibration
    )
    drive(oc, scores)
    gate = oc.gate
    assert oc.adaptive and gate["switched_at"] is not None and gate["switched_at"] > 60
    # and the split part never adapts
    split = cpnav.OnlineConformal(cpnav.Method.split(), 0.1, 2, calibration=calibration)
    drive(split, scores)
    assert (oc.realized < split.realized).all()


def test_radii_are_fixed_once_handed_out():
    oc = cpnav.OnlineConformal(cpnav.Method.aci(), 0.2, 1, calibration=np.ones((9, 1)))
    r = oc.radius(1)
    oc.observe(5.0, 1)  # the prediction of t = -1 was never handed out: it only calibrates
    assert oc.radius(1) == r and oc.scored == [0]
    oc.step()
    oc.observe(5.0, 1)  # the prediction of t = 0 missed
    assert oc.realized.tolist() == [1.0] and oc.scored == [1]
    with pytest.raises(cpnav.InputError, match="already observed"):
        oc.observe(1.0, 1)
    with pytest.raises(cpnav.InputError, match="h 2"):
        oc.radius(2)
    oc.step()
    with pytest.raises(cpnav.InputError, match="^score -1: must be finite and >= 0$"):
        oc.observe(-1.0, 1)


def test_bad_parameters_raise_at_construction():
    with pytest.raises(cpnav.InputError, match="step = 0"):
        cpnav.Method.aci(step=0)
    with pytest.raises(cpnav.InputError, match="lambda0"):
        cpnav.Method.acp(lambda0=1000)
    with pytest.raises(cpnav.InputError, match="base"):
        cpnav.Method.acp(base="median")
    with pytest.raises(cpnav.InputError, match=r"gate\.window"):
        cpnav.Method.gate(window=1)
    with pytest.raises(cpnav.InputError, match="horizons"):
        cpnav.OnlineConformal(cpnav.Method.split(), 0.1, 0)
    # a window of 5 scores has a finite quantile at 0.5, never at 0.1 (it needs 9)
    small = cpnav.Method.acp(base="window", window=5)
    cpnav.OnlineConformal(small, 0.5, 1)
    with pytest.raises(cpnav.InputError, match=r"^window 5: .* at miscoverage 0.1 \(at least 9\)$"):
        cpnav.OnlineConformal(small, 0.1, 1)


def test_external_base_is_the_callers():
    oc = cpnav.OnlineConformal(cpnav.Method.acp(base="external"), 0.1, 1)
    with pytest.raises(cpnav.InputError, match="external ACP base"):
        oc.radius(1)
    oc.set_base(1, 2.5)
    assert oc.radius(1) == 2.5


METHODS = {
    "split": cpnav.Method.split(),
    "aci": cpnav.Method.aci(),
    "acp": cpnav.Method.acp(),
    "pid": cpnav.Method.pid(),
    "gate": cpnav.Method.gate(),
}


@pytest.mark.parametrize("name", sorted(METHODS))
def test_replay_matches_cpnav_online(cli, datasets, name):
    tracks = datasets / "eth-ucy" / "biwi_hotel.txt"
    cal = cpnav.calibrate(tracks, "cv")
    got = cpnav.replay(cal["frames"], cal["scores"], METHODS[name], 0.1, warmup=50, delay=10)
    want = cli.json(
        "online", "--tracks", tracks, "--predictor", "cv", "--miscoverage", "0.1",
        "--method", name,
    )
    assert got == want
    assert METHODS[name].name == name


def test_a_gate_past_the_tests_that_can_reject_warns_as_the_command_line_does(datasets):
    cal = cpnav.calibrate(datasets / "eth-ucy" / "biwi_hotel.txt", "cv")
    # 22 batches of 10; with 999 permutations only the first 5 can reject at 0.05 / 2^k
    with pytest.warns(UserWarning, match="the gate ran 22 tests .* after the first 5"):
        out = cpnav.replay(
            cal["frames"], cal["scores"], cpnav.Method.gate(window=10), 0.1,
            warmup=222, delay=10,
        )
    assert out["switched_at"] is None
    assert out["gate"]["tests"] == 22


def test_a_refused_calibration_adds_nothing():
    oc = cpnav.OnlineConformal(cpnav.Method.split(), 0.5, 2)
    # the bad score of horizon 2 is refused before horizon 1's score is added
    with pytest.raises(cpnav.InputError, match="scores"):
        oc.calibrate([[1.0, -1.0]])
    oc.calibrate([[1.0, 1.0], [3.0, 3.0]])
    # 2 scores at a = 0.5: rank ceil(3 x 0.5) = 2, the larger; with the refused 1.0 counted
    # as well it would be the second of 1, 1, 3
    assert oc.radius(1) == 3.0
