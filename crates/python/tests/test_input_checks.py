"""Inputs that numpy or PyO3 would read without a word, and messages that name the argument
at fault: each is refused (InputError, or TypeError for a wrong type) or warned about."""

import warnings

import numpy as np
import pytest

import cpnav

SCORES = np.arange(1, 10, dtype=float).reshape(9, 1)


@pytest.mark.parametrize(
    "scores, message",
    [
        (np.array([[1 + 2j], [3 + 0j]]), "dtype complex128"),
        (np.array([["1.5"], ["2"]]), "dtype <U3"),
        (np.array([[np.datetime64("2020-01-01")]]), "dtype datetime64"),
        ([[1.0], [None]], "dtype object"),
        ([[1.0], [2.0, 3.0]], "not an array of numbers"),
        (np.ma.masked_array([[1.0], [2.0]], mask=[[True], [False]]), "masked"),
    ],
)
def test_what_is_no_number_is_refused_not_converted(scores, message):
    with pytest.raises(cpnav.InputError, match=f"^scores: .*{message}"):
        cpnav.quantiles(scores, 0.5)


def test_numbers_of_every_kind_and_an_unmasked_masked_array_are_read():
    want = cpnav.quantiles(SCORES, 0.2)
    assert cpnav.quantiles(SCORES.astype(np.int32), 0.2).tolist() == want.tolist()
    assert cpnav.quantiles(SCORES.astype(np.float32), 0.2).tolist() == want.tolist()
    assert cpnav.quantiles(np.ma.masked_array(SCORES), 0.2).tolist() == want.tolist()
    assert cpnav.quantiles(np.ones((3, 1), bool), 0.5).tolist() == [1.0]


def test_a_float32_miscoverage_is_its_own_shortest_decimal():
    # np.float32(0.7) widens to 0.699999988..., whose rank would be 4, not 0.7's 3
    assert cpnav.rank(9, np.float32(0.7)) == cpnav.rank(9, 0.7) == cpnav.rank(9, "0.7") == 3
    assert cpnav.rank(9, np.float16(0.5)) == cpnav.rank(9, 0.5)
    assert cpnav.quantiles(SCORES, np.float32(0.7)).tolist() == cpnav.quantiles(SCORES, 0.7).tolist()


def test_a_miscoverage_of_the_wrong_type_is_a_type_error():
    with pytest.raises(TypeError, match="argument 'miscoverage'.*None"):
        cpnav.quantiles(SCORES, None)
    with pytest.raises(TypeError, match="argument 'miscoverages': .*string"):
        cpnav.quantile_table(SCORES, "0.1")
    with pytest.raises(cpnav.InputError, match="^miscoverages: no levels$"):
        cpnav.quantile_table(SCORES, [])


def test_an_endless_iterator_of_levels_is_refused_not_read_forever():
    import itertools

    with pytest.raises(cpnav.InputError, match="more than 10000 levels"):
        cpnav.quantile_table(SCORES, itertools.repeat(0.5))


def test_a_bool_is_no_count():
    with pytest.raises(TypeError, match="argument 'n': expected an integer, got a bool"):
        cpnav.rank(True, 0.1)
    with pytest.raises(TypeError, match="argument 'seed'"):
        cpnav.gate([1.0, 2.0], [3.0, 4.0], seed=False)


def test_confidence_refuses_nan_and_text_and_returns_a_float_for_a_scalar():
    s = np.array([[0.1], [0.2], [0.3], [0.4]])
    for bad in (None, float("nan"), [0.2, float("nan")], "0.25"):
        with pytest.raises(cpnav.InputError, match="^clearance"):
            cpnav.confidence(s, bad)
    for scalar in (0.25, np.float32(0.25), np.array(0.25)):
        out = cpnav.confidence(s, scalar)
        assert isinstance(out, float) and out == 0.4
    assert cpnav.confidence(s, [0.25, np.inf]).tolist() == [0.4, 0.8]


def test_a_map_is_booleans_or_zeros_and_ones():
    ok = cpnav.Scenario(np.array([[1, 0], [1, 1]]), (0, 0), (1, 1), 5, [[0.1]], [])
    assert ok.passable.tolist() == [[True, False], [True, True]]
    for bad, cell in ((np.full((3, 3), np.nan), "0, 0"), (np.array([[1.0, 0.5]]), "0, 1")):
        with pytest.raises(cpnav.InputError, match=rf"^passable\[{cell}\] = "):
            cpnav.Scenario(bad, (0, 0), (0, 0), 5, [[0.1]], [])
    # (0, 4) was reported as shape (0, 0)
    for empty in (np.ones((0, 0), bool), np.ones((0, 4), bool)):
        with pytest.raises(cpnav.InputError, match=r"^passable: the map is empty \(no rows or no"):
            cpnav.Scenario(empty, (0, 0), (0, 0), 5, [[0.1]], [])
    with pytest.raises(cpnav.InputError, match=r"got shape \(5,\)$"):
        cpnav.Scenario(np.ones(5, bool), (0, 0), (0, 0), 5, [[0.1]], [])


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: cpnav.OnlineConformal(
                cpnav.Method.gate(window=50, base="window", window_base=3), 0.1, 1
            ),
            r"^window_base 3: holds too few scores .* miscoverage 0.1 \(at least 9\)$",
        ),
        (
            lambda: cpnav.OnlineConformal(cpnav.Method.acp(base="window", window=18), 0.05, 1),
            r"^window 18: .* miscoverage 0.05 \(at least 19\)$",
        ),
        (lambda: cpnav.Method.gate(base="window", window_base=0), "^window_base 0: must be >= 1$"),
        (
            lambda: cpnav.calibrate("datasets/eth-ucy/biwi_hotel.txt", "cv", frame_stride=0),
            "^frame_stride 0: must be >= 1$",
        ),
        (
            lambda: cpnav.calibrate(
                "datasets/eth-ucy/biwi_hotel.txt", "cv", frame_start=5000, frame_end=100
            ),
            "^frame_start 5000: is after frame_end 100$",
        ),
        (lambda: cpnav.ks_distance([], [1.0]), "^a: the sample is empty$"),
        (lambda: cpnav.ks_distance([1.0], [2.0, float("nan")]), r"^b\[1\] = NaN: must be finite$"),
        (
            lambda: cpnav.replay(list(range(50)), np.ones((100, 2)), cpnav.Method.aci(), 0.1),
            "^times: 50 values for 100 score rows",
        ),
        (
            lambda: cpnav.replay([0, 1, 1], np.ones((3, 2)), cpnav.Method.aci(), 0.1, warmup=1),
            r"^times: not strictly increasing at index 2 \(1 after 1\)$",
        ),
        (
            lambda: cpnav.OnlineConformal(
                cpnav.Method.split(), 0.1, 1, calibration=[[float("nan")]]
            ),
            "^calibration: score at sample 0",
        ),
        # a table of no rows has its width too
        (
            lambda: cpnav.OnlineConformal(
                cpnav.Method.split(), 0.1, 1, calibration=np.zeros((0, 5))
            ),
            "^calibration: 5 columns, the regions have 1 horizons$",
        ),
        # the argument is named ("score at sample 0, horizon 1 is NaN" named none)
        (
            lambda: cpnav.OnlineConformal(cpnav.Method.aci(), 0.1, 1).observe(float("nan"), 1),
            "^score NaN: must be finite and >= 0$",
        ),
        (
            lambda: cpnav.replay([0, 1, 2], [[0.1], [float("nan")], [0.2]], cpnav.Method.aci(), 0.1,
                                 warmup=1),
            "^scores: ",
        ),
        (lambda: cpnav.Predictor("cv", scene="mars"), '^scene "mars"'),
        (
            lambda: cpnav.ExchangeabilityGate([0.5, -0.25], warmup=2),
            r"^calibration\[1\] -0.25: a score must be >= 0$",
        ),
        (
            lambda: cpnav.ExchangeabilityGate([0.5] * 20, warmup=2).push(-1.0),
            r"^new\[0\] -1: a score must be >= 0$",
        ),
    ],
)
def test_messages_name_the_argument_at_fault(call, message):
    with pytest.raises(cpnav.InputError, match=message):
        call()


def test_a_gate_that_cannot_reject_says_so():
    far = np.arange(100.0) + 1000
    with pytest.warns(UserWarning, match="permutations 9: .* cannot reject .* at least 20"):
        out = cpnav.gate(np.arange(100.0), far, permutations=9, level=0.05)
    assert out["ks"] == 1.0 and not out["reject"]
    with pytest.warns(UserWarning, match="block 100 >= the 8 pooled scores"):
        cpnav.gate([1.0, 2.0, 3.0, 4.0], [10.0, 11.0, 12.0, 13.0], block=100)
    with pytest.warns(UserWarning, match="cannot reject"):
        cpnav.ExchangeabilityGate(np.arange(100.0), warmup=3, permutations=9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cpnav.gate(np.arange(100.0), far, permutations=20, level=0.05)


def test_methods_compare_by_their_settings_and_predictors_show_their_scene():
    assert cpnav.Method.aci() == cpnav.Method.aci(step=0.05)
    assert cpnav.Method.aci() != cpnav.Method.aci(step=0.1)
    assert cpnav.Method.gate() != cpnav.Method.acp()
    assert repr(cpnav.Predictor("lstm", scene="eth")) == 'cpnav.Predictor("lstm", scene="eth")'
    assert repr(cpnav.Predictor("cv")) == 'cpnav.Predictor("cv")'


def assert_other_threads_run_during(call):
    """Runs `call` while another thread ticks every 5 ms: holding the GIL, the call would stop
    the ticks."""
    import threading
    import time

    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.005)

    t = threading.Thread(target=tick)
    t.start()
    time.sleep(0.02)
    start = time.perf_counter()
    call()
    end = time.perf_counter()
    stop.set()
    t.join()
    assert end - start > 0.05, "the call is too quick to tell"
    inside = [x for x in ticks if start + 0.01 < x < end - 0.01]
    assert len(inside) >= 3, (len(inside), end - start)


def test_long_calls_let_other_threads_run():
    x = np.cumsum(np.random.default_rng(0).normal(size=300_000))
    assert_other_threads_run_during(lambda: cpnav.automatic_block_length(x))
    assert_other_threads_run_during(
        lambda: cpnav.crowd("univ", "acp-mpc", start_index=100, max_steps=120, log=False)
    )


def test_plan_of_something_that_is_no_scenario_is_a_type_error():
    with pytest.raises(TypeError, match="argument 'scenario': 123: expected a path"):
        cpnav.plan(123)


def test_gate_refuses_what_cpnav_gate_refuses_before_it_warns():
    with pytest.raises(cpnav.InputError, match=r"calibration\[0\] -1: a score must be >= 0"):
        cpnav.gate([-1.0, 2.0], [3.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning about the power of a test on nothing
        with pytest.raises(cpnav.InputError, match="calibration: no scores"):
            cpnav.gate([], [1.0], permutations=9)


def test_a_start_or_goal_is_any_pair_of_indices():
    grid = np.ones((3, 3), bool)
    want = cpnav.Scenario(grid, (0, 0), (2, 2), 5, [[0.1]], [])
    for start, goal in [([0, 0], [2, 2]), (np.array([0, 0]), np.array([2, 2]))]:
        got = cpnav.Scenario(grid, start, goal, 5, [[0.1]], [])
        assert repr(got) == repr(want)
    import itertools

    for bad in [(0,), (0, 1, 2), "ab", b"\x01\x02", {0: 0, 1: 1}, 3, itertools.count()]:
        with pytest.raises(TypeError, match="start: expected a pair"):
            cpnav.Scenario(grid, bad, (2, 2), 5, [[0.1]], [])


def test_a_horizon_is_checked_for_no_pedestrians_too():
    for h in [0, 2**62]:
        with pytest.raises(cpnav.InputError, match=f"^horizon {h}: must be in 1..=10000$"):
            cpnav.predict(np.zeros((0, 8, 2)), horizon=h)


def test_the_gate_refuses_a_non_finite_score_before_it_warns_and_names_its_caps():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(cpnav.InputError, match=r"^calibration\[0\] = NaN: must be finite$"):
            cpnav.gate([float("nan"), 1.0], [2.0], permutations=9)
    with pytest.raises(cpnav.InputError, match="^permutations 2000000: "):
        cpnav.gate([1.0, 2.0], [3.0], permutations=2_000_000)
    with pytest.raises(cpnav.InputError, match="^warmup 0: "):
        cpnav.ExchangeabilityGate([1.0, 2.0], warmup=0)
    with pytest.raises(cpnav.InputError, match="^horizon 10001: "):
        cpnav.Method.gate(horizon=10001)
    with pytest.raises(cpnav.InternalError):
        # not a folder: the command line's exit 1
        cpnav.plan("datasets/scenarios/room-32-32-4.toml/x")


def test_a_gate_pushed_from_one_thread_and_read_from_another_does_not_deadlock():
    import threading

    gate = cpnav.ExchangeabilityGate(np.arange(100) / 100, warmup=1000)
    stop = threading.Event()

    def pushes():
        # a NaN is refused by the gate itself (the path that deadlocked: its exception was
        # built with the lock held), a negative score by the binding
        while not stop.is_set():
            for bad in (float("nan"), -1.0):
                try:
                    gate.push(bad)
                except cpnav.InputError:
                    pass
            gate.push(0.5)

    worker = threading.Thread(target=pushes, daemon=True)
    worker.start()
    for _ in range(20_000):
        gate.pushed, gate.uses_calibrated_cp
    stop.set()
    worker.join(timeout=10)
    assert not worker.is_alive()


def test_online_regions_let_other_threads_run_while_the_gate_tests():
    rng = np.random.default_rng(0)
    calibration = rng.random((50_000, 1))
    oc = cpnav.OnlineConformal(
        cpnav.Method.gate(window=50, permutations=1999, block=1), 0.1, 1, calibration=calibration
    )
    for _ in range(49):
        oc.radii()
        oc.step()
        oc.observe(float(rng.random()) + 0.5, 1)
    oc.radii()
    oc.step()
    # the 50th known score: the gate's first test runs now
    assert_other_threads_run_during(lambda: oc.observe(1.5, 1))
    assert oc.gate["tests"] == 1 and oc.adaptive


def test_online_regions_stepped_from_one_thread_and_read_from_another_do_not_deadlock():
    import threading

    oc = cpnav.OnlineConformal(
        cpnav.Method.gate(window=5, permutations=99), 0.1, 2, calibration=np.ones((20, 2))
    )
    stop = threading.Event()

    def steps():
        while not stop.is_set():
            oc.radii()
            oc.step()
            # refusals build their exception after the lock is given back
            for bad in (float("nan"), -1.0):
                try:
                    oc.observe(bad, 1)
                except cpnav.InputError:
                    pass
            oc.observe(2.0, 1)
            oc.observe(2.0, 2)

    worker = threading.Thread(target=steps, daemon=True)
    worker.start()
    for _ in range(5_000):
        oc.t, oc.realized, oc.gate, repr(oc)
        try:
            oc.radius(3)
        except cpnav.InputError:
            pass
    stop.set()
    worker.join(timeout=10)
    assert not worker.is_alive()
    assert oc.gate["tests"] >= 1


def test_a_score_the_gate_cannot_take_yet_leaves_the_regions_as_they_were():
    # three reference scores are too few for the automatic block length: the score that
    # completes the first batch was counted before it was refused, and a retry was "a repeat"
    oc = cpnav.OnlineConformal(
        cpnav.Method.gate(window=5), 0.1, 1, calibration=[[0.1], [0.2], [0.3]]
    )
    for _ in range(4):
        oc.radius(1)
        oc.step()
        oc.observe(0.5, 1)
    oc.radius(1)
    oc.step()
    before = (list(oc.scored), oc.gate)
    for _ in range(2):
        with pytest.raises(cpnav.InputError, match="calibrate with more scores"):
            oc.observe(0.5, 1)
        assert (list(oc.scored), oc.gate) == before
    oc.calibrate([[0.15], [0.25], [0.35], [0.12], [0.22]])
    oc.observe(0.5, 1)
    assert oc.scored == [5] and oc.gate["tests"] == 1
    # a test of one batch alone past the work cap is refused when the method is made: with
    # the automatic block length, one batch and the 8 reference scores its choice needs
    with pytest.raises(cpnav.InputError, match=r"^permutations 1000000, window 995: .*\+ 8\)"):
        cpnav.Method.gate(permutations=10**6, window=995)
    cpnav.Method.gate(permutations=10**6, window=995, block=1)
    # a permutation count outside its own range is not blamed on the work
    with pytest.raises(cpnav.InputError, match="must be in 1..=1000000"):
        cpnav.Method.gate(permutations=0)


def test_arrays_of_more_dimensions_than_the_reader_takes_are_input_errors():
    # 33 dimensions panicked inside the array reader (a PanicException, no Exception at all)
    deep = np.zeros((1,) * 33)
    for call in (
        lambda: cpnav.quantiles(deep, 0.5),
        lambda: cpnav.confidence([[0.1]], deep),
        lambda: cpnav.predict(deep, "cv", horizon=2),
    ):
        with pytest.raises(cpnav.InputError, match="an array of 33 dimensions"):
            call()


def test_endless_iterables_are_refused_past_what_the_call_can_use():
    import itertools

    # an endless iterator of times or obstacles grew without bound (16 GB) and ignored Ctrl-C
    with pytest.raises(cpnav.InputError, match=r"^times: more than 100 values for 100 score rows"):
        cpnav.replay(itertools.count(), np.random.default_rng(0).random((100, 2)),
                     cpnav.Method.aci(), 0.1)
    with pytest.raises(cpnav.InputError, match=r"^obstacles: more than 5000000 obstacles"):
        cpnav.Scenario(["...."], (0, 0), (3, 0), 10, [[0.1]], itertools.repeat([[0.0, 0.0]]))


def test_outputs_past_the_cap_are_refused_before_they_are_allocated():
    # 2.5 MB of input asked for 3.2 GB of predictions; 400 KB for two 4 GB quantile tables
    observed = np.cumsum(np.full((20_000, 8, 2), 0.1), axis=1)
    with pytest.raises(cpnav.InputError, match=r"^horizon 10000: 20000 pedestrians x 10000"):
        cpnav.predict(observed, "cv", horizon=10_000)
    with pytest.raises(cpnav.InputError, match=r"^miscoverages: 10000 levels x 50000 horizons"):
        cpnav.quantile_table(np.zeros((1, 50_000)), np.full(10_000, 0.5))


def test_unordered_or_byte_arguments_are_no_cells_or_levels():
    grid = np.ones((3, 3), bool)
    with pytest.raises(TypeError, match="start: expected a pair"):
        cpnav.Scenario(grid, {2, 1}, (2, 2), 5, [[0.1]], [])
    with pytest.raises(TypeError, match="got a string or bytes"):
        cpnav.quantile_table([[0.1]], b"0.1")
    s = cpnav.Scenario(grid, (0, 0), (2, 2), 5, [[0.1]], [])
    with pytest.raises(cpnav.InputError, match="^t 0: "):
        s.confidence(0)
    assert s.confidence(1).shape == (3, 3)
