"""wallfollow from Python: multi-robot wall following on simulated e-puck robots.

The simulator, scenario checks, metrics, logs and sweeps are the Rust crates'
(this package calls them through its native module, ``wallfollow._wallfollow``);
this file only turns their results into pandas DataFrames (numpy arrays if
pandas is missing) and matplotlib figures.

Units everywhere: metres, seconds, radians, wheel angular speeds in rad/s.

>>> import wallfollow
>>> r = wallfollow.run("scenarios/paper-fig5.toml")
>>> r.summary["robots"]["follower"]["contacts"]
0
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from ._wallfollow import (
    DEFAULT_MAX_OUTPUT_BYTES,
    RabReading,
    Readings,
    RunError,
    RunOutput,
    Scenario,
    ScenarioError,
    Simulation,
    SweepOutput,
    WallfollowError,
    load,
    run_scenario,
    run_sweep,
)

__all__ = [
    "DEFAULT_MAX_OUTPUT_BYTES",
    "RabReading",
    "Readings",
    "Result",
    "RunError",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "SweepResult",
    "WallfollowError",
    "load",
    "read_csv",
    "read_results",
    "run",
    "sweep",
]

PathLike = Union[str, "os.PathLike[str]"]
Overrides = Union[Mapping[str, Any], Sequence[str], None]

# columns of the logs that hold text (every other column is a number)
_TEXT_COLUMNS = {
    "robot",
    "mode",
    "steered_sender",
    "steered_provenance",
    "sender",
    "provenance",
    "surface",
}


def read_csv(source: Union[PathLike, bytes], text_columns: Optional[set] = None) -> Any:
    """A CSV written by wallfollow (trajectory.csv, detections.csv, results.csv)
    as a pandas DataFrame, or, without pandas, a dict of numpy arrays by column.

    ``source`` is a path or the file's bytes. Columns named in ``text_columns``
    (default: the logs' text columns: robot, mode, sender, provenance, ...) stay
    strings, empty fields as ""; the others are numbers.
    """
    text = _TEXT_COLUMNS if text_columns is None else set(text_columns)
    data = source if isinstance(source, bytes) else Path(source).read_bytes()
    try:
        import pandas as pd
    except ImportError:
        pd = None
    if pd is not None:
        header = next(csv.reader(io.StringIO(data.decode("utf-8").split("\n", 1)[0])), [])
        dtype = {c: str for c in header if c in text}
        na = {c: [""] for c in header if c not in text}
        return pd.read_csv(io.BytesIO(data), dtype=dtype, keep_default_na=False, na_values=na)
    import numpy as np

    rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    table: Dict[str, Any] = {}
    for k, name in enumerate(header):
        column = [r[k] for r in body]
        if name in text:
            table[name] = np.array(column, dtype=object)
        else:
            table[name] = np.array([float(v) if v != "" else np.nan for v in column])
    return table


class Result:
    """One run: ``summary`` (summary.json as a dict), ``trajectory`` and
    ``detections`` (the logs, see ``read_csv``), ``paths`` (per robot, points
    1 mm apart, m), ``plot()``, and ``out`` (the directory written, or None)."""

    def __init__(self, scenario: Scenario, output: RunOutput) -> None:
        self.scenario = scenario
        self._output = output
        self._trajectory: Any = None
        self._detections: Any = None
        self._ir: Any = None

    @property
    def summary_json(self) -> str:
        """summary.json's text, byte for byte."""
        return self._output.summary_json

    @property
    def summary(self) -> Dict[str, Any]:
        """summary.json as a dict (robots' metrics by name, ``steps``, ``seed``, ...)."""
        return json.loads(self._output.summary_json)

    @property
    def out(self) -> Optional[Path]:
        """The output directory written (``out=``), or None."""
        return None if self._output.out is None else Path(self._output.out)

    @property
    def steps(self) -> int:
        """Steps simulated."""
        return self._output.steps

    @property
    def paths(self) -> List[List[Tuple[float, float]]]:
        """Per robot (scenario order), its path as (x m, y m) points >= 1 mm apart."""
        return self._output.paths

    def _log(self, name: str, data: Optional[bytes]) -> Any:
        if data is not None:
            return read_csv(data)
        if self.out is not None and (self.out / name).exists():
            return read_csv(self.out / name)
        raise ValueError(f"this run kept no {name} (logs=False)")

    @property
    def trajectory(self) -> Any:
        """trajectory.csv: one row per robot per step: t (s), robot, x, y (m),
        theta (rad), mode, left_rad_s, right_rad_s (rad/s), clearance_m (m),
        contacts, ir_max, steered_sender, steered_provenance."""
        if self._trajectory is None:
            self._trajectory = self._log("trajectory.csv", self._output.trajectory_csv)
        return self._trajectory

    @property
    def detections(self) -> Any:
        """detections.csv: one row per range & bearing detection: t (s), robot,
        index, sender, bearing_rad, range_m (measured), provenance, surface,
        true_bearing_rad (rad), path_m (m), steered (0/1)."""
        if self._detections is None:
            self._detections = self._log("detections.csv", self._output.detections_csv)
        return self._detections

    @property
    def ir(self) -> Any:
        """ir.csv: one row per robot per step: t (s), robot, ir0..ir7 (the eight
        raw IR values, 0..4095)."""
        if self._ir is None:
            self._ir = self._log("ir.csv", self._output.ir_csv)
        return self._ir

    def plot(self, ax: Any = None) -> Any:
        """The trajectory plot (walls, paths, start and end poses; paper Fig. 4/5)
        as a matplotlib Figure, drawn into ``ax`` if given. Needs matplotlib."""
        return plot_paths(self.scenario, self.paths, self._output.final_poses, ax=ax)

    def __repr__(self) -> str:
        return f"Result({self.scenario.name!r}, {self.steps} steps, out={self._output.out!r})"


def plot_paths(
    scenario: Scenario,
    paths: Sequence[Sequence[Tuple[float, float]]],
    final_poses: Optional[Sequence[Tuple[float, float, float]]] = None,
    ax: Any = None,
) -> Any:
    """Walls of ``scenario`` and one path per robot (x m, y m), coloured as the
    CLI's plot, with start (ring) and end (disc) poses; returns the Figure."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 5))
    else:
        fig = ax.figure
    for points, closed in scenario.walls:
        xs = [p[0] for p in points] + ([points[0][0]] if closed else [])
        ys = [p[1] for p in points] + ([points[0][1]] if closed else [])
        ax.plot(xs, ys, color="black", linewidth=2)
    ends = final_poses or [None] * len(paths)
    for name, color, start, radius, path, end in zip(
        scenario.robots, scenario.colors, scenario.start_poses, scenario.radii_m, paths, ends
    ):
        c = tuple(v / 255 for v in color)
        ax.plot([p[0] for p in path], [p[1] for p in path], color=c, label=name, linewidth=1)
        ax.add_patch(Circle(start[:2], radius, fill=False, edgecolor=c))
        if end is not None:
            ax.add_patch(Circle(end[:2], radius, color=c, alpha=0.6))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scenario.name} (seed {scenario.seed})")
    ax.legend(loc="best")
    return fig


def run(
    scenario: Union[Scenario, PathLike],
    out: Optional[PathLike] = None,
    *,
    overrides: Overrides = None,
    seed: Optional[int] = None,
    threads: int = 1,
    logs: bool = True,
    plots: bool = True,
    max_output_bytes: int = DEFAULT_MAX_OUTPUT_BYTES,
) -> Result:
    """Runs a scenario (a ``Scenario`` or a scenario file's path) as
    ``wallfollow run`` does, with the GIL released while it runs. Ctrl-C
    (``KeyboardInterrupt``) stops it within a step, writing nothing.

    With ``out=DIR`` it writes exactly the CLI's files there, byte for byte
    (summary.json, world.json; trajectory.csv, detections.csv and ir.csv unless ``logs=False``;
    trajectory.svg and .png unless ``plots=False``). Without ``out`` nothing is
    written: the logs stay in memory (``logs=False`` skips them).
    ``overrides`` and ``seed`` as for ``load`` (``--set``, ``--seed``);
    ``threads`` for sensing and control (results do not depend on it);
    ``max_output_bytes`` as ``--max-output-bytes`` (0: no limit).

    Raises ``ScenarioError`` (invalid input, the CLI's exit 2) or ``RunError``
    (the CLI's exit 1), with the CLI's one-line message.
    """
    output = run_scenario(
        scenario if isinstance(scenario, Scenario) else os.fspath(scenario),
        None if out is None else os.fspath(out),
        overrides=overrides,
        seed=seed,
        threads=threads,
        logs=logs,
        plots=plots,
        max_output_bytes=max_output_bytes,
    )
    return Result(output.scenario, output)


class SweepResult:
    """A sweep: counts (``runs``, ``ran``, ``skipped``, ``failed``), ``wall_s``,
    ``results_path`` (results.csv) and ``results`` (it as a DataFrame)."""

    def __init__(self, output: SweepOutput) -> None:
        self.runs: int = output.runs
        self.ran: int = output.ran
        self.skipped: int = output.skipped
        self.failed: int = output.failed
        self.wall_s: float = output.wall_s
        self.results_path = Path(output.results)

    @property
    def results(self) -> Any:
        """results.csv: one row per run (its id, grid point, seed, status and
        every metric) as a DataFrame (a dict of numpy arrays without pandas)."""
        return read_results(self.results_path)

    def __repr__(self) -> str:
        return f"SweepResult({self.runs} runs: {self.ran} run now, {self.skipped} skipped, {self.failed} failed)"


def sweep(
    spec: PathLike,
    out: PathLike,
    jobs: int = 2,
    *,
    keep_runs: bool = False,
    retry_failed: bool = False,
) -> SweepResult:
    """Runs a sweep spec into ``out`` as ``wallfollow sweep SPEC --out OUT
    --jobs JOBS`` does (resumable: runs already in the journal are skipped),
    with the GIL released. Failed runs are counted in ``failed`` (the CLI then
    exits 1); invalid specs raise ``ScenarioError``."""
    return SweepResult(run_sweep(os.fspath(spec), os.fspath(out), jobs, keep_runs, retry_failed))


def read_results(path: PathLike) -> Any:
    """A sweep's results.csv (the file, or the sweep's output directory) as a
    pandas DataFrame (a dict of numpy arrays without pandas)."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.csv"
    data = p.read_bytes()
    header = next(csv.reader(io.StringIO(data.decode("utf-8").split("\n", 1)[0])), [])
    numeric = set()
    rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))[1:]
    for k, name in enumerate(header):
        try:
            for r in rows:
                if r[k] != "":
                    float(r[k])
            numeric.add(name)
        except ValueError:
            pass
    return read_csv(data, text_columns=set(header) - numeric)
