"""Measures the cost of Python controllers and of `wallfollow.run` against the
CLI (issue #14's targets; not run in CI). Prints one line per figure, medians of
--runs runs.

    python python/bench/controller_overhead.py [--steps 20000] [--runs 5] [--cli target/release/wallfollow]

- calls/s: a follower driven by a trivial Python controller, `sim.step(steps)`
  on paper-fig5 (both robots simulated): controller calls per second of wall
  time, simulation included; and the per-call overhead: (that time - the same
  steps with the Rust controller) / steps.
- run: `wallfollow.run(paper-fig5, out=DIR)` from Python against `wallfollow run
  paper-fig5 --out DIR` as a process, whole, both writing the same files.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import wallfollow

REPO = Path(__file__).resolve().parents[2]
FIG5 = str(REPO / "scenarios" / "paper-fig5.toml")


def timed(f) -> float:
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--cli", default=str(REPO / "target" / "release" / "wallfollow"))
    args = ap.parse_args()
    n = args.steps
    long = {"experiment.duration_s": n * 0.032 + 1}

    def steps(controller) -> float:
        sim = wallfollow.Simulation(FIG5, overrides=long)
        if controller is not None:
            sim.set_controller("follower", controller)
        return timed(lambda: sim.step(n))

    sys.path.insert(0, str(REPO / "python" / "examples"))
    from braitenberg import Braitenberg

    rust = [steps(None) for _ in range(args.runs)]
    trivial = [steps(lambda r: (2.0, 2.0)) for _ in range(args.runs)]
    brait = [steps(Braitenberg()) for _ in range(args.runs)]
    t_rust, t_py, t_br = (statistics.median(x) for x in (rust, trivial, brait))
    print(f"rust controllers: {n} steps in {t_rust:.3f} s ({n / t_rust:,.0f} steps/s)")
    print(
        f"python controller (trivial): {n / t_py:,.0f} calls/s, simulation included; "
        f"overhead {(t_py - t_rust) / n * 1e6:.2f} us per call"
    )
    print(f"python controller (Braitenberg, examples/braitenberg.py): {n / t_br:,.0f} calls/s")

    # the crossing alone: a cheap world (two Braitenberg robots in a box, IR
    # only, R&B off), both robots driven from Python, 2 calls per step
    box = str(REPO / "python" / "tests" / "data" / "braitenberg.toml")
    quiet = {"media.rab.enabled": False, "experiment.duration_s": n * 0.032 + 1}

    def box_steps(controller) -> float:
        sim = wallfollow.Simulation(box, overrides=quiet)
        if controller is not None:
            for robot in sim.robots:
                sim.set_controller(robot, controller)
        return timed(lambda: sim.step(n))

    rust = [box_steps(None) for _ in range(args.runs)]
    trivial = [box_steps(lambda r: (2.0, 2.0)) for _ in range(args.runs)]
    t_rust, t_py = statistics.median(rust), statistics.median(trivial)
    print(
        f"box, R&B off, 2 robots from Python: {2 * n / t_py:,.0f} calls/s, simulation included "
        f"(Rust controllers: {2 * n / t_rust:,.0f} robot-steps/s); "
        f"overhead {(t_py - t_rust) / (2 * n) * 1e6:.2f} us per call"
    )

    with tempfile.TemporaryDirectory() as tmp:
        py = [timed(lambda: wallfollow.run(FIG5, out=Path(tmp) / "py")) for _ in range(args.runs)]
        cli = [
            timed(lambda: subprocess.run([args.cli, "run", FIG5, "--out", str(Path(tmp) / "cli")], check=True,
                                         capture_output=True))
            for _ in range(args.runs)
        ]
    t_py, t_cli = statistics.median(py), statistics.median(cli)
    print(f"wallfollow.run(paper-fig5, out=DIR): {t_py:.3f} s; CLI process: {t_cli:.3f} s; ratio {t_py / t_cli:.3f}")


if __name__ == "__main__":
    main()
