"""Unsigned integer arguments: a negative or too large value is an InputError naming the
argument (PyO3 alone raises OverflowError, which is no CpnavError and names nothing); a
value that is no integer stays a TypeError naming the argument."""

import numpy as np
import pytest

import cpnav

U64 = 2**64 - 1

SCORES = [1.0, 2.0, 3.0, 4.0]
NEW = [10.0, 11.0, 12.0, 13.0]


@pytest.mark.parametrize(
    "call, name, value",
    [
        (lambda v: cpnav.gate(SCORES, NEW, permutations=99, seed=v), "seed", -1),
        (lambda v: cpnav.gate(SCORES, NEW, permutations=99, seed=v), "seed", 2**64),
        (lambda v: cpnav.gate(SCORES, NEW, permutations=v), "permutations", -5),
        (lambda v: cpnav.gate(SCORES, NEW, block=v), "block", -2),
        (lambda v: cpnav.ExchangeabilityGate(SCORES, warmup=v), "warmup", -1),
        (lambda v: cpnav.Method.gate(block=v), "block", -3),
        (lambda v: cpnav.Method.gate(seed=v), "seed", -1),
        (lambda v: cpnav.Method.acp(window=v), "window", -1),
        (lambda v: cpnav.rank(v, 0.1), "n", -1),
        (lambda v: cpnav.predict([[0.0, 0.0], [1.0, 1.0]], horizon=v), "horizon", -1),
        (lambda v: cpnav.crowd("eth", "acp-mpc", start_index=300, max_steps=v), "max_steps", -3),
        (lambda v: cpnav.crowd("eth", "acp-mpc", start_index=300, seed=v), "seed", -7),
    ],
)
def test_a_negative_or_too_large_integer_is_an_input_error_naming_the_argument(call, name, value):
    with pytest.raises(cpnav.InputError, match=f"^{name} {value}: must be an integer in \\[0, "):
        call(value)


def test_a_cell_with_a_negative_coordinate_is_an_input_error():
    with pytest.raises(cpnav.InputError, match="^start -1: must be an integer in"):
        cpnav.Scenario(np.ones((3, 3), bool), (-1, 0), (2, 2), 5, [[0.1]], [])
    with pytest.raises(cpnav.InputError, match="^goal -2: must be an integer in"):
        cpnav.Scenario(np.ones((3, 3), bool), (0, 0), (2, -2), 5, [[0.1]], [])


def test_no_integer_is_a_type_error_naming_the_argument():
    with pytest.raises(TypeError, match="argument 'seed'"):
        cpnav.gate(SCORES, NEW, permutations=99, seed=1.5)
    with pytest.raises(TypeError, match="argument 'max_steps'"):
        cpnav.crowd("eth", "acp-mpc", max_steps="ten")


def test_the_range_ends_and_numpy_integers_are_accepted():
    at_zero = cpnav.gate(SCORES, NEW, permutations=99, seed=0)
    at_max = cpnav.gate(SCORES, NEW, permutations=99, seed=U64)
    numpy = cpnav.gate(SCORES, NEW, permutations=99, seed=np.uint64(U64))
    assert numpy == at_max
    assert at_zero["p_value"] > 0
    assert cpnav.rank(np.int64(10), 0.1) == cpnav.rank(10, 0.1) == 10
    assert repr(cpnav.Method.gate(block=None)) == repr(cpnav.Method.gate())
    run = cpnav.crowd("eth", "acp-mpc", start_index=300, max_steps=np.int32(20), log=False)
    assert run["max_steps"] == 20


@pytest.mark.parametrize(
    "call",
    [
        lambda v: cpnav.OnlineConformal(cpnav.Method.split(), 0.1, v),
        lambda v: cpnav.Method.gate(horizon=v),
        lambda v: cpnav.predict([[[0.0, 0.0], [1.0, 1.0]]], "cv", horizon=v),
    ],
)
@pytest.mark.parametrize("value", [10_001, 2**40, U64])
def test_a_huge_count_is_an_input_error_not_an_abort(call, value):
    # a count beyond the libraries' caps (10,000 horizons) is refused before anything is
    # allocated for it
    with pytest.raises(cpnav.InputError, match="horizon"):
        call(value)


def test_a_huge_warmup_reserves_nothing():
    # 2**29 scores would be 4 GiB; one permutation keeps the test's work within its cap
    warmup = 2**29
    with pytest.warns(UserWarning, match="cannot reject"):
        gate = cpnav.ExchangeabilityGate(SCORES, warmup=warmup, permutations=1)
    for score in [1.0, 2.0, 3.0]:
        gate.push(score)
    assert gate.pushed == 3
    assert gate.decision["state"] == "undecided"
    assert gate.decision["needed"] == warmup


@pytest.mark.parametrize("warmup", [2**40, U64])
def test_a_warmup_the_test_could_never_run_on_is_refused(warmup):
    # U64 overflowed calibration + warmup (a PanicException in a debug build); now both are
    # refused when the gate is built, not at the warmup-th push
    # and the message names the argument
    with pytest.raises(
        cpnav.InputError, match=rf"^warmup {warmup}: .*pooled scores exceed the supported maximum"
    ):
        cpnav.ExchangeabilityGate(SCORES, warmup=warmup)


def _online():
    calibration = np.arange(1, 10.0).reshape(9, 1)
    return cpnav.OnlineConformal(cpnav.Method.split(), 0.1, 1, calibration=calibration)


def _scenario(**kw):
    return cpnav.Scenario(np.ones((3, 3), bool), (0, 0), (2, 2), 5, [[0.1]], [[[2.0, 2.0]]], **kw)


TRACKS = "datasets/eth-ucy/biwi_hotel.txt"


@pytest.mark.parametrize(
    "call, name, value",
    [
        (lambda v: _online().radius(v), "h", -1),
        (lambda v: _online().radius(v), "h", 2**64),
        (lambda v: _online().observe(1.0, v), "h", -1),
        (lambda v: _scenario().confidence(v), "t", -1),
        (lambda v: _scenario().clearance(v), "t", -1),
        (lambda v: _scenario(connectivity=v), "connectivity", 2**64),
        (lambda v: cpnav.replay(list(range(20)), np.ones((20, 1)), cpnav.Method.aci(), 0.1, warmup=5, delay=v), "delay", 2**63),
        (lambda v: cpnav.calibrate(TRACKS, "cv", frame_step=v), "frame_step", 2**63),
        (lambda v: cpnav.calibrate(TRACKS, "cv", frame_start=v), "frame_start", 2**63),
        (lambda v: cpnav.calibrate(TRACKS, "cv", frame_end=v), "frame_end", -(2**63) - 1),
    ],
)
def test_other_integer_arguments_out_of_range_are_input_errors_naming_them(call, name, value):
    with pytest.raises(cpnav.InputError, match=f"^{name} {value}: must be an integer in"):
        call(value)


def test_replay_times_out_of_range_name_their_index():
    # PyO3's own conversion raised OverflowError, naming nothing
    with pytest.raises(cpnav.InputError, match=r"times\[1\] 9223372036854775808"):
        cpnav.replay([0, 2**63], np.ones((2, 1)), cpnav.Method.aci(), 0.1, warmup=1)
    with pytest.raises(TypeError, match=r"times\[0\]"):
        cpnav.replay(["a", 1], np.ones((2, 1)), cpnav.Method.aci(), 0.1, warmup=1)
    # numpy integers are integers
    out = cpnav.replay(np.arange(3), np.ones((3, 1)), cpnav.Method.aci(), 0.1, warmup=1)
    assert out["scored"] == 2
