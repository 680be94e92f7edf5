"""A controller of your own in the loop, against no control, ARC and PRC.

    python python/examples/own_controller.py [--plot own_controller.png] [--fmu target/fmu/ridelab.fmu]

The controller here is a damper on the boom's motion relative to the chassis: it commands the
valve against the boom's angular velocity (estimated from two samples), u = -K·dθ/dt with
K = 20 V·s/rad, clamped to the valve's ±10 V. It runs through `ridelab.Plant` (the core's run
loop stopped at each 2-ms sample for the command) on case 1 and case 2, and is compared with
the three built-in modes of `ridelab.run`: the cab's RMS acceleration, the load pressure's RMS
and the boom's largest excursion. With matplotlib installed, `--plot FILE` draws the cab
acceleration of the four, case by case. With FMPy installed, `--fmu FILE` runs the same
controller through the FMU (`cargo xtask fmu`) in FMPy, sample by sample, and prints its cab RMS
beside the `ridelab.Plant` run's: the same plant, so the same figure.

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


def through_fmu(path: str, preset: str, gain: float = GAIN) -> float:
    """The same damper closing the loop of the FMU in FMPy: the cab acceleration's RMS, m/s²."""
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="damper")
    fmu.instantiate()
    fmu.setString([vr["preset"]], [preset])
    stop, ts = md.defaultExperiment.stopTime, md.defaultExperiment.stepSize
    fmu.enterInitializationMode(startTime=0.0, stopTime=float(stop))
    fmu.exitInitializationMode()
    angle, cab = fmu.getFloat64([vr["boom_angle"]])[0], []
    samples = int(round(float(stop) / float(ts)))
    for k in range(samples + 1):
        now, acc = fmu.getFloat64([vr["boom_angle"], vr["cabin_acc"]])
        cab.append(acc)
        if k == samples:
            break
        rate = (now - angle) / float(ts)
        angle = now
        fmu.setFloat64([vr["valve_cmd"]], [max(-10.0, min(10.0, -gain * rate))])
        fmu.doStep(currentCommunicationPoint=k * float(ts), communicationStepSize=float(ts))
    fmu.terminate()
    fmu.freeInstance()
    return (sum(a * a for a in cab) / len(cab)) ** 0.5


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
    ap.add_argument("--fmu", metavar="FILE.fmu", help="also run the controller through this FMU in FMPy")
    a = ap.parse_args()
    results = {preset: compare(preset) for preset in ("case1", "case2")}
    for preset, reports in results.items():
        print(table(preset, reports))
        print()
    if a.fmu:
        for preset, reports in results.items():
            own = reports["own"].metrics["external"]["cabin_acc_rms"]
            print(f"{preset}: boom damper through the FMU in FMPy: cab RMS {through_fmu(a.fmu, preset):.6f} m/s² (ridelab.Plant: {own:.6f})")
    if a.plot:
        plot(results, a.plot)
        print(f"drawn: {a.plot}")


if __name__ == "__main__":
    main()
