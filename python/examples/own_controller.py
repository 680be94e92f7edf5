"""A controller of your own in the loop, against no control, ARC and PRC.

    python python/examples/own_controller.py [--plot own_controller.png]

The controller here is a damper on the boom's motion relative to the chassis: it commands the
valve against the boom's angular velocity (estimated from two samples), u = -K·dθ/dt with
K = 20 V·s/rad, clamped to the valve's ±10 V. It runs through `ridelab.Plant` (the core's run
loop stopped at each 2-ms sample for the command) on case 1 and case 2, and is compared with
the three built-in modes of `ridelab.run`: the cab's RMS acceleration, the load pressure's RMS
and the boom's largest excursion. With matplotlib installed, `--plot FILE` draws the cab
acceleration of the four, case by case.

A larger gain does not help: at K = 50 V·s/rad the loop through the integrating valve
goes unstable (the boom drifts to its stop), which is the lesson the thesis's ARC design
answers with its pressure filter and a gated PD loop.
"""

from __future__ import annotations

import argparse
from typing import Dict

import ridelab

GAIN = 20.0  # V·s/rad


def boom_damper(plant: ridelab.Plant, gain: float = GAIN):
    """The controller: u = -gain·dθ/dt, the boom's angular velocity from two samples."""
    state = {"angle": plant.sample["boom_angle_rad"]}
    dt, limit = plant.sample_time, plant.command_limit

    def control(sample: Dict[str, float]) -> float:
        rate = (sample["boom_angle_rad"] - state["angle"]) / dt
        state["angle"] = sample["boom_angle_rad"]
        return max(-limit, min(limit, -gain * rate))

    return control


def compare(preset: str) -> Dict[str, ridelab.Report]:
    """The built-in modes' report and the own controller's, by name."""
    built_in = ridelab.run(preset=preset)
    plant = ridelab.Plant(preset=preset)
    own = plant.run(boom_damper(plant))
    return {"built-in": built_in, "own": own}


def table(preset: str, reports: Dict[str, ridelab.Report]) -> str:
    rows = [f"{preset}: mode | cab RMS (m/s²) | p_L RMS (bar) | boom max dev (°)", "--- | ---: | ---: | ---:"]
    for rep in reports.values():
        for mode, m in rep.metrics.items():
            name = "boom damper (yours)" if mode == "external" else mode
            rows.append(
                f"{name} | {m['cabin_acc_rms']:.3f} | {m['pressure_load_rms'] / 1e5:.2f} | {m['boom_angle_max_dev_deg']:.2f}"
            )
    return "\n".join(rows)


def plot(results: Dict[str, Dict[str, ridelab.Report]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {m["name"]: m["color"] for m in ridelab.modes()}
    fig, axes = plt.subplots(len(results), 1, figsize=(10, 3.2 * len(results)), sharex=True)
    for ax, (preset, reports) in zip(axes, results.items()):
        for rep in reports.values():
            for mode, cols in rep.series.items():
                label = "boom damper (yours)" if mode == "external" else mode
                ax.plot(cols["t"], cols["cabin_acc"], label=label, color=colours.get(mode, "black"), lw=1.2)
        ax.set_title(preset)
        ax.set_ylabel("cab acceleration (m/s²)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plot", metavar="FILE.png", help="draw the cab acceleration (needs matplotlib)")
    a = ap.parse_args()
    results = {preset: compare(preset) for preset in ("case1", "case2")}
    for preset, reports in results.items():
        print(table(preset, reports))
        print()
    if a.plot:
        plot(results, a.plot)
        print(f"drawn: {a.plot}")


if __name__ == "__main__":
    main()
