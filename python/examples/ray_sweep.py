"""A 10 000-variant sweep on Ray, plotted with matplotlib: case 1's cab-acceleration change
under ARC against no control, over the payload and the filter gain K_f.

    pip install "$(ls target/wheels/release/ridelab-*.whl)[ray]" matplotlib
    python python/examples/ray_sweep.py [out.png] [--address ADDRESS]

Without --address a local Ray cluster is started on this machine's cores; with it
(`auto`, or `ray://head:10001`) the sweep runs on that cluster (docs/scaling.md).
"""

import argparse
import time

import numpy as np
import ray

import ridelab.ray

PAYLOADS = {"path": "payload.mass", "range": {"start": 0.0, "stop": 4500.0, "steps": 100}}
GAINS = {"path": "arc.filter_gain", "range": {"start": 3e-8, "stop": 6e-7, "steps": 100, "log": True}}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out", nargs="?", default="ray_sweep.png")
    ap.add_argument("--address", default=None)
    args = ap.parse_args()
    ray.init(address=args.address, include_dashboard=False, log_to_driver=False)

    t0 = time.perf_counter()
    # The reference: no control at each payload (100 runs).
    none = ridelab.ray.batch({"preset": "case1", "sweep": [PAYLOADS], "modes": ["none"]})
    # The sweep: ARC at every payload and gain (10 000 runs).
    arc = ridelab.ray.batch({"preset": "case1", "sweep": [PAYLOADS, GAINS], "modes": ["arc"]})
    wall = time.perf_counter() - t0
    print(f"{len(none) + len(arc)} runs in {wall:.1f} s on {int(ray.cluster_resources()['CPU'])} CPUs")
    assert arc["error"].isna().all(), arc[arc["error"].notna()].head()

    base = none.set_index("payload.mass")["cabin_acc_rms"]
    arc["change"] = 100.0 * (arc["cabin_acc_rms"] / arc["payload.mass"].map(base) - 1.0)
    grid = arc.pivot(index="payload.mass", columns="arc.filter_gain", values="change")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    mesh = ax.pcolormesh(grid.columns.values, grid.index.values / 1000.0, grid.values, cmap="viridis", shading="auto")
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("filter gain K_f (V·s/Pa)")
    ax.set_ylabel("payload (t)")
    ax.set_title("Case 1, ARC: cab acceleration RMS change against no control")
    fig.colorbar(mesh, ax=ax, label="change (%)")
    best = np.unravel_index(np.nanargmin(grid.values), grid.shape)
    ax.plot(grid.columns.values[best[1]], grid.index.values[best[0]] / 1000.0, "w+", ms=12)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"best {grid.values[best]:.1f} % at K_f = {grid.columns.values[best[1]]:.3g} V·s/Pa, "
          f"payload {grid.index.values[best[0]]:.0f} kg; plot: {args.out}")


if __name__ == "__main__":
    main()
