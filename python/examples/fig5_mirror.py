"""The paper's Fig. 5 comparison: the follower's mirror-target filter none /
farther / gated (section 4.4), over a few seeds, as a DataFrame and a plot.

Each variant is paper-fig5 with `robots.follower.track.mirror_filter`
overridden; the metrics are summary.json's. The plot shows each variant's
trajectories (seed 1) side by side and prints the table of means.

    python python/examples/fig5_mirror.py [--seeds 1,2,3] [--duration 120] [--plot FILE]
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

import wallfollow  # noqa: E402

FILTERS = ["none", "farther", "gated"]
METRICS = ["mirror_lock_fraction", "spacing_error_rms_m", "target_lost_fraction", "contacts"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenarios/paper-fig5.toml")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--duration", type=float, default=120.0, help="simulated time per run, s")
    ap.add_argument("--plot", default="fig5-mirror.png", help="image file for the plot")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]

    rows, first = [], {}
    for f in FILTERS:
        for seed in seeds:
            r = wallfollow.run(
                args.scenario,
                overrides={"robots.follower.track.mirror_filter": f, "experiment.duration_s": args.duration},
                seed=seed,
                logs=False,
            )
            follower = r.summary["robots"]["follower"]
            rows.append({"mirror_filter": f, "seed": seed, **{m: follower.get(m) for m in METRICS}})
            first.setdefault(f, r)
    df = pd.DataFrame(rows)
    table = df.groupby("mirror_filter", sort=False)[METRICS].mean()
    print(table.to_string(float_format=lambda v: f"{v:.4f}"))

    fig, axes = plt.subplots(1, len(FILTERS), figsize=(5 * len(FILTERS), 4.5))
    for ax, f in zip(axes, FILTERS):
        first[f].plot(ax=ax)
        lock = table.loc[f, "mirror_lock_fraction"]
        ax.set_title(f"mirror_filter = {f}: mirror lock {lock:.1%}")
    fig.tight_layout()
    fig.savefig(args.plot)
    print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
