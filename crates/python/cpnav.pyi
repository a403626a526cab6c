"""Type stubs of ``cpnav``, the Python bindings of cpnav (conformal-prediction motion planning
among moving obstacles). The docstrings of the module itself (``help(cpnav.plan)``) say what
each function computes; these stubs give editors the names and types."""

import os
from typing import Any, ClassVar, Literal, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str

_FloatArray = npt.NDArray[np.float64]
_IntArray = npt.NDArray[np.int64]
_ArrayLike = npt.ArrayLike
_PathLike = Union[str, "os.PathLike[str]"]
_Miscoverage = Union[float, str]
"""A miscoverage in (0, 1): a float (read as its shortest decimal) or a string (``"1/20"``)."""

# --- errors ---------------------------------------------------------------------------------

class CpnavError(Exception):
    """Base class of every error raised by cpnav."""

class InputError(CpnavError, ValueError):
    """Bad input (the command line's exit code 2); the message names what is at fault."""

    exit_code: ClassVar[int]

class InternalError(CpnavError, RuntimeError):
    """Any other failure (the command line's exit code 1)."""

    exit_code: ClassVar[int]

# --- split conformal ------------------------------------------------------------------------

def quantiles(scores: _ArrayLike, miscoverage: _Miscoverage) -> _FloatArray:
    """Per-horizon split-conformal quantiles of ``(n, K)`` scores; ``inf`` when infinite."""

def quantile_table(scores: _ArrayLike, miscoverages: Sequence[_Miscoverage]) -> _FloatArray:
    """``(L, K)`` quantiles, one row per miscoverage."""

def rank(n: int, miscoverage: _Miscoverage) -> int:
    """The exact conformal rank ``ceil((n + 1)(1 - miscoverage))``."""

def confidence(
    scores: _ArrayLike,
    clearance: Union[float, _ArrayLike],
    t: int = 1,
    *,
    paper_confidence: bool = False,
) -> Any:
    """``c(d, t) = #{j : R_j(min(t, K)) <= d} / (n + 1)``: a float, or an array of the
    clearance's shape."""

def union_bound(confidences: _ArrayLike) -> float:
    """``min(1, sum(1 - c_t))``."""

class _Coverage(TypedDict):
    n_calibration: int
    n_test: int
    quantiles: _FloatArray
    coverage: _FloatArray

def coverage(calibration: _ArrayLike, test: _ArrayLike, miscoverage: _Miscoverage) -> _Coverage:
    """_Calibration quantiles and their empirical coverage on test scores."""

# --- online conformal -----------------------------------------------------------------------

_AcpBase = Literal["calibrated", "running", "window", "external"]

class Method:
    """An online conformal method; build one with a static method."""

    @staticmethod
    def split() -> "Method": ...
    @staticmethod
    def aci(step: float = 0.05) -> "Method": ...
    @staticmethod
    def acp(
        step: float = 0.05,
        lambda0: float = 1.0,
        lambda_min: float = 0.01,
        lambda_max: float = 100.0,
        base: _AcpBase = "calibrated",
        window: int = 100,
    ) -> "Method": ...
    @staticmethod
    def pid(lr: float = 0.1, k_i: float = 1.0, c_sat: float = 1.0) -> "Method": ...
    @staticmethod
    def gate(
        horizon: int = 1,
        window: int = 50,
        level: float = 0.05,
        block: Optional[int] = None,
        permutations: int = 999,
        seed: int = 0,
        step: float = 0.05,
        lambda0: float = 1.0,
        lambda_min: float = 0.01,
        lambda_max: float = 100.0,
        base: _AcpBase = "calibrated",
        window_base: int = 100,
    ) -> "Method": ...
    @property
    def name(self) -> Literal["split", "aci", "acp", "pid", "gate"]: ...
    def settings(self) -> dict[str, Any]: ...

class _GateState(TypedDict):
    tests: int
    block: int
    last: Optional[Tuple[float, float]]
    switched_at: Optional[int]

class OnlineConformal:
    """Online conformal regions for horizons ``1..K`` with delayed feedback on an internal
    clock: observe this step's scores, take the radii, step."""

    def __init__(
        self,
        method: Method,
        miscoverage: _Miscoverage,
        horizons: int,
        calibration: Optional[_ArrayLike] = None,
    ) -> None: ...
    def calibrate(self, scores: _ArrayLike) -> None: ...
    def radius(self, h: int) -> float: ...
    def radii(self) -> _FloatArray: ...
    def observe(self, score: float, h: int) -> None: ...
    def step(self) -> None: ...
    def set_base(self, h: int, base: float) -> None: ...
    @property
    def t(self) -> int: ...
    @property
    def horizons(self) -> int: ...
    @property
    def miscoverage(self) -> float: ...
    @property
    def method(self) -> Method: ...
    @property
    def adaptive(self) -> bool: ...
    @property
    def realized(self) -> _FloatArray: ...
    @property
    def scored(self) -> list[int]: ...
    @property
    def mean_radius(self) -> _FloatArray: ...
    @property
    def lambdas(self) -> Optional[_FloatArray]: ...
    @property
    def gate(self) -> Optional[_GateState]: ...

def replay(
    times: Sequence[int],
    scores: _ArrayLike,
    method: Method,
    miscoverage: _Miscoverage,
    *,
    warmup: int = 50,
    delay: int = 1,
) -> dict[str, Any]:
    """A whole stream, as ``cpnav online --json``."""

# --- exchangeability ------------------------------------------------------------------------

def ks_distance(a: _ArrayLike, b: _ArrayLike) -> float:
    """The exact two-sample Kolmogorov-Smirnov distance."""

class _GateOutcome(TypedDict):
    ks: float
    p_value: float
    reject: bool
    n_calibration: int
    n_new: int

def gate(
    calibration: _ArrayLike,
    new: _ArrayLike,
    *,
    block: int = 1,
    permutations: int = 999,
    seed: int = 0,
    level: float = 0.05,
) -> _GateOutcome:
    """The block-permutation KS test, as ``cpnav gate --json``."""

def automatic_block_length(x: _ArrayLike) -> int:
    """The automatic block length of a dependent series."""

class ExchangeabilityGate:
    """The warm-up gate: collects ``warmup`` scores, tests once, keeps its decision."""

    def __init__(
        self,
        calibration: _ArrayLike,
        *,
        warmup: int = 50,
        level: float = 0.05,
        block: int = 1,
        permutations: int = 999,
        seed: int = 0,
    ) -> None: ...
    def push(self, score: float) -> dict[str, Any]: ...
    @property
    def decision(self) -> dict[str, Any]: ...
    @property
    def uses_calibrated_cp(self) -> bool: ...
    @property
    def pushed(self) -> int: ...

# --- grid planning --------------------------------------------------------------------------

_PlannerName = Literal["cp-sipp", "st-astar"]

class Scenario:
    """A grid planning problem, from arrays or from a scenario file (:meth:`load`)."""

    def __init__(
        self,
        passable: Union[_ArrayLike, Sequence[str]],
        start: Tuple[int, int],
        goal: Tuple[int, int],
        horizon: int,
        scores: _ArrayLike,
        obstacles: Union[_ArrayLike, Sequence[_ArrayLike]],
        *,
        obstacle_radius: Union[float, Sequence[float]] = 0.5,
        confidence_levels: Sequence[float] = (0.95, 0.9, 0.8),
        min_confidence: Union[float, Literal["auto"]] = "auto",
        connectivity: Literal[4, 8] = 8,
        robot_radius: float = 0.0,
        gamma: float = 0.0,
        goal_mode: Literal["arrive", "stay"] = "arrive",
        paper_confidence: bool = False,
    ) -> None: ...
    @staticmethod
    def load(path: _PathLike, *, paper_confidence: bool = False) -> "Scenario": ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def start(self) -> Tuple[int, int]: ...
    @property
    def goal(self) -> Tuple[int, int]: ...
    @property
    def horizon(self) -> int: ...
    @property
    def passable(self) -> npt.NDArray[np.bool_]: ...
    @property
    def obstacles(self) -> list[_FloatArray]: ...
    @property
    def obstacle_radius(self) -> _FloatArray: ...
    def clearance(self, t: int) -> _FloatArray: ...
    def confidence(self, t: int) -> _FloatArray: ...

class _PlanStep(TypedDict):
    x: int
    y: int
    t: int
    confidence: float
    level: Optional[float]

class _PlanStats(TypedDict):
    expanded: int
    generated: int
    field_ms: float
    search_ms: float
    searches: int
    field_stamped: int
    field_runs: int

class _PlanResult(TypedDict):
    """Exactly the JSON object of ``cpnav plan --json``."""

    status: Literal["found", "no_path"]
    planner: _PlannerName
    objective: Literal["cost", "arrival_time"]
    min_confidence: float
    arrival_time: Optional[int]
    cost: Optional[float]
    path: Optional[list[_PlanStep]]
    lowest_confidence: Optional[float]
    violation_bound: Optional[float]
    stats: _PlanStats

class _PlanArrays(TypedDict):
    status: Literal["found", "no_path"]
    planner: _PlannerName
    objective: Literal["cost", "arrival_time"]
    min_confidence: float
    arrival_time: Optional[int]
    cost: Optional[float]
    path: Optional[_IntArray]
    confidence: Optional[_FloatArray]
    level: Optional[_FloatArray]
    clearance: Optional[_FloatArray]
    lowest_confidence: Optional[float]
    violation_bound: Optional[float]
    stats: _PlanStats

def plan(
    scenario: Union[_PathLike, Scenario],
    planner: _PlannerName = "cp-sipp",
    *,
    paper_confidence: bool = False,
) -> _PlanResult:
    """Space-time A* or CP-SIPP; the dict of ``cpnav plan --json``."""

def plan_arrays(
    scenario: Union[_PathLike, Scenario],
    planner: _PlannerName = "cp-sipp",
    *,
    paper_confidence: bool = False,
) -> _PlanArrays:
    """:func:`plan` with the path, confidence, level and clearance as numpy arrays."""

# --- ACP-RRT --------------------------------------------------------------------------------

def rrt(
    scenario: _PathLike,
    planner: Literal["acp-rrt", "rrt"] = "acp-rrt",
    *,
    seed: int = 0,
    timings: bool = True,
    log: bool = True,
) -> dict[str, Any]:
    """The receding-horizon closed loop, as ``cpnav rrt --json``."""

class _Replan(TypedDict):
    robot: _FloatArray
    nodes: _FloatArray
    node_t: _FloatArray
    node_confidence: _FloatArray
    parent: _IntArray
    path: _IntArray
    predicted: _FloatArray
    obstacle_radius: _FloatArray
    radii: _FloatArray
    step: dict[str, Any]

def rrt_replan(
    scenario: _PathLike,
    planner: Literal["acp-rrt", "rrt"] = "acp-rrt",
    *,
    seed: int = 0,
    t: int = 0,
) -> _Replan:
    """The tree, path and inflated predictions of step ``t`` of :func:`rrt`."""

# --- predictors -----------------------------------------------------------------------------

_SceneName = Literal["eth", "hotel", "univ", "zara1", "zara2"]

# --- crowd navigation -----------------------------------------------------------------------

def crowd(
    scene: _SceneName,
    planner: Literal["acp-rrt", "rrt", "cp-sipp", "acp-mpc", "ecp-mpc"] = "acp-rrt",
    *,
    predictor: Optional[str] = None,
    predictions: Optional[_PathLike] = None,
    start_index: int = 100,
    miscoverage: _Miscoverage = 0.1,
    seed: int = 0,
    holonomic: bool = False,
    max_steps: Optional[int] = None,
    log: bool = True,
    score: Optional[Literal["max", "egocentric", "normalized"]] = None,
    score_window: Optional[int] = None,
    clear_depth: Optional[int] = None,
) -> dict[str, Any]:
    """One run of the crowd-navigation protocol on ETH/UCY, as ``cpnav crowd --json``."""

class Predictor:
    """``"cv"``, ``"linear"``, ``"lstm"`` (with ``scene``) or ``"lstm:PATH"``."""

    def __init__(self, name: str, *, scene: Optional[_SceneName] = None) -> None: ...
    def predict(self, observed: _ArrayLike, horizon: int = 12) -> _FloatArray: ...
    @property
    def name(self) -> str: ...

def predict(
    observed: _ArrayLike,
    predictor: str = "cv",
    horizon: int = 12,
    *,
    scene: Optional[_SceneName] = None,
) -> _FloatArray:
    """``(n, L, 2)`` observed positions to ``(n, horizon, 2)`` predictions."""

class _Calibration(TypedDict):
    frames: _IntArray
    scores: _FloatArray
    pedestrians: _IntArray

def calibrate(
    tracks: _PathLike,
    predictor: Union[str, Predictor, None] = None,
    *,
    predictions: Optional[_PathLike] = None,
    observe: int = 8,
    horizon: int = 12,
    frame_start: Optional[int] = None,
    frame_end: Optional[int] = None,
    frame_stride: int = 1,
    frame_step: int = 10,
) -> _Calibration:
    """ETH/UCY tracks and a predictor to calibration scores, as ``cpnav calibrate``."""
