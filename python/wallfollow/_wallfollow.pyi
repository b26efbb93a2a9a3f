"""Type stubs of wallfollow's native module (python/src/*.rs). Units: m, s, rad, rad/s."""

import os
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

_Path = Union[str, "os.PathLike[str]"]
_Overrides = Union[Mapping[str, Any], Sequence[str], None]

DEFAULT_MAX_OUTPUT_BYTES: int

class WallfollowError(Exception):
    """Base class of wallfollow's errors."""

class ScenarioError(WallfollowError):
    """Invalid input (scenario, override, sweep spec): the CLI's exit 2, its one-line message."""

class RunError(WallfollowError):
    """A run or sweep that failed: the CLI's exit 1, its one-line message."""

class Scenario:
    """A validated scenario."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> Optional[str]: ...
    @property
    def path(self) -> Path: ...
    @property
    def overrides(self) -> List[str]:
        """The overrides applied, as PATH=VALUE texts, in order."""
    @property
    def duration_s(self) -> float:
        """Simulated time, s."""
    @property
    def dt_s(self) -> float:
        """Control period, s."""
    @property
    def steps(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def robots(self) -> List[str]:
        """Robot names in file order (index = R&B id)."""
    @property
    def controllers(self) -> List[Tuple[str, str]]:
        """(robot, controller kind) pairs."""
    @property
    def colors(self) -> List[Tuple[int, int, int]]: ...
    @property
    def start_poses(self) -> List[Tuple[float, float, float]]:
        """(x m, y m, theta rad) per robot."""
    @property
    def radii_m(self) -> List[float]: ...
    @property
    def walls(self) -> List[Tuple[List[Tuple[float, float]], bool]]:
        """(points (x m, y m), closed) per wall."""

def load(path: _Path, overrides: _Overrides = None, seed: Optional[int] = None) -> Scenario:
    """Reads, overrides (as --set) and validates a scenario file; raises ScenarioError."""

class RunOutput:
    scenario: Scenario
    summary_json: str
    trajectory_csv: Optional[bytes]
    detections_csv: Optional[bytes]
    ir_csv: Optional[bytes]
    out: Optional[Path]
    paths: List[List[Tuple[float, float]]]
    final_poses: List[Tuple[float, float, float]]
    steps: int

def run_scenario(
    scenario: Union[Scenario, _Path],
    out: Optional[_Path] = None,
    overrides: _Overrides = None,
    seed: Optional[int] = None,
    threads: int = 1,
    logs: bool = True,
    plots: bool = True,
    max_output_bytes: int = ...,
) -> RunOutput:
    """`wallfollow run` (the GIL released); see wallfollow.run."""

class SweepOutput:
    runs: int
    ran: int
    skipped: int
    failed: int
    results: Path
    wall_s: float

def run_sweep(
    spec: _Path, out: _Path, jobs: int = 2, keep_runs: bool = False, retry_failed: bool = False
) -> SweepOutput:
    """`wallfollow sweep` (the GIL released); see wallfollow.sweep."""

class RabReading:
    """One range & bearing message as the board reports it."""

    bearing_rad: float
    range_m: float
    sender: int

class Readings:
    """What a controller sees in one control period."""

    dt_s: float
    ir_raw: Tuple[int, int, int, int, int, int, int, int]
    rab: List[RabReading]
    self_id: int

_Controller = Union[Callable[[Readings], Tuple[float, float]], Any]

class Simulation:
    """A scenario's world, stepped from Python."""

    def __init__(
        self,
        scenario: Union[Scenario, _Path],
        overrides: _Overrides = None,
        seed: Optional[int] = None,
        threads: int = 1,
    ) -> None: ...
    def step(self, n: int = 1) -> None:
        """Advances n control periods (dt_s each)."""
    @property
    def steps(self) -> int: ...
    @property
    def time_s(self) -> float:
        """Simulated time, s."""
    @property
    def dt_s(self) -> float: ...
    @property
    def robots(self) -> List[str]: ...
    @property
    def scenario(self) -> Scenario: ...
    def pose(self, robot: str) -> Tuple[float, float, float]:
        """(x m, y m, theta rad), world frame."""
    @property
    def states(self) -> Dict[str, np.ndarray]:
        """robot, x, y, theta, mode, left_rad_s, right_rad_s, clearance_m, contacts, touching, ir_max."""
    def readings(self, robot: str) -> Readings:
        """What the robot's controller was handed in the last step."""
    def ground_truth_detections(self, robot: str) -> List[Dict[str, Any]]:
        """The last step's detections with provenance (detections.csv's fields)."""
    def set_controller(self, robot: str, controller: Optional[_Controller]) -> None:
        """f(readings) -> (left_rad_s, right_rad_s), an object with such a step method, or None."""
