"""A Braitenberg vehicle written in Python drives the follower of paper Fig. 5.

The controller is the Rust one (crates/control/src/braitenberg.rs, the swarm
benchmark's) re-implemented line for line: each wheel is a bias plus a weighted
sum of the eight IR sensors' normalised readings, clamped to [-1, 1] and scaled
to 0.10 m/s. Handed to `Simulation.set_controller`, it replaces the follower's
tracking controller: the follower now wanders and avoids walls instead of
following the leader.

    python python/examples/braitenberg.py [--steps N] [--plot FILE]
"""

from __future__ import annotations

import argparse
from typing import Tuple

import wallfollow

# the default BraitenbergParams of crates/control (benchmark.md)
WEIGHTS_LEFT = (-1.2, -0.8, -0.4, 0.1, 0.1, 0.4, 0.6, 0.6)
WEIGHTS_RIGHT = (1.2, 0.8, 0.4, 0.1, 0.1, -0.4, -0.8, -1.0)
BIAS = 0.5
MAX_SPEED_M_S = 0.10  # linear wheel speed for a command of 1, m/s
WHEEL_RADIUS_M = 0.0205  # e-puck wheel radius, m
IR_FLOOR = 67.19  # raw IR value read as p = 0 (7 cm)
IR_FULL_SCALE = 1465.73  # raw IR value read as p = 1 (1 cm)


class Braitenberg:
    """The benchmark's Braitenberg vehicle: readings in, wheel speeds (rad/s) out."""

    def __init__(self) -> None:
        self.calls = 0

    def step(self, readings: wallfollow.Readings) -> Tuple[float, float]:
        self.calls += 1
        left = right = BIAS
        for k, raw in enumerate(readings.ir_raw):
            x = min(max((float(raw) - IR_FLOOR) / (IR_FULL_SCALE - IR_FLOOR), 0.0), 1.0)
            left += WEIGHTS_LEFT[k] * x
            right += WEIGHTS_RIGHT[k] * x
        k = MAX_SPEED_M_S / WHEEL_RADIUS_M
        return min(max(left, -1.0), 1.0) * k, min(max(right, -1.0), 1.0) * k


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenarios/paper-fig5.toml")
    ap.add_argument("--steps", type=int, default=1500, help="control periods (0.032 s each)")
    ap.add_argument("--plot", help="save the paths to this image file (matplotlib, Agg)")
    args = ap.parse_args()

    sim = wallfollow.Simulation(args.scenario)
    controller = Braitenberg()
    sim.set_controller("follower", controller)
    xs, ys = [], []
    for _ in range(args.steps):
        sim.step()
        x, y, _ = sim.pose("follower")
        xs.append(x)
        ys.append(y)
    states = sim.states
    contacts = {str(n): int(c) for n, c in zip(states["robot"], states["contacts"])}
    print(
        f"{sim.steps} steps ({sim.time_s:.1f} s): {controller.calls} calls of the Python controller; "
        f"follower at ({xs[-1]:.3f}, {ys[-1]:.3f}) m, mode {states['mode'][1]}, "
        f"clearance min {min(states['clearance_m']):.3f} m, contacts {contacts}"
    )
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 5))
        for points, closed in sim.scenario.walls:
            px = [p[0] for p in points] + ([points[0][0]] if closed else [])
            py = [p[1] for p in points] + ([points[0][1]] if closed else [])
            ax.plot(px, py, color="black")
        ax.plot(xs, ys, color="green", label="follower (Python Braitenberg)")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend()
        fig.savefig(args.plot)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
