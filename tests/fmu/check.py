"""The FMU checked by a tool no one here wrote: FMPy (PyPI `fmpy`).

    python tests/fmu/check.py target/fmu/ridelab.fmu target/debug/ridelab [--bench]

1. FMPy's validation of the archive and its modelDescription.xml finds nothing.
2. `simulate_fmu` with the built-in ARC inside (mode arc) equals `ridelab run --modes arc`
   within 1e-9 (relative) on case 1 and case 2: every measured output, at the CLI's output
   times.
3. The plant FMU (mode external) closed by tests/fmu/arc.py, a Python re-statement of ARC,
   stepping sample by sample through FMPy's FMI 3.0 API, equals the built-in ARC's run
   within 1e-6.
With --bench: the FMU's cost per DoStep (one 2-ms sample) through FMPy, against the CLI's
whole run.
"""

import json
import subprocess
import sys
import time

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from arc import Arc  # noqa: E402

FMU, CLI = sys.argv[1], sys.argv[2]
OUTPUTS = ["p_a", "p_b", "pressure_load", "boom_angle", "cylinder_position", "cabin_acc", "tire_force_front", "tire_force_rear"]


def fail(what):
    raise SystemExit(f"check: {what}")


def close(a, b, rel):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.maximum(1.0, np.abs(b))
    return float(np.max(np.abs(a - b) / scale))


def cli_run(preset):
    out = subprocess.run([CLI, "run", "--preset", preset, "--modes", "arc"], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


problems = validate_fmu(FMU)
if problems:
    fail(f"FMPy's validation: {problems}")
md = read_model_description(FMU, validate=True)
vr = {v.name: v.valueReference for v in md.modelVariables}
print(f"validation: none of FMPy's checks failed ({len(md.modelVariables)} variables, FMI {md.fmiVersion})")

for preset in ("case1", "case2"):
    rep = cli_run(preset)
    s = rep["results"]["arc"]["series"]
    stop = rep["scenario"]["sim"]["duration"]
    dt_out = rep["scenario"]["sim"]["output_dt"]
    res = simulate_fmu(FMU, fmi_type="CoSimulation", start_values={"mode": "arc", "preset": preset},
                       stop_time=stop, output_interval=dt_out, output=OUTPUTS)
    if len(res) != len(s["t"]) or close(res["time"], s["t"], 1e-12) > 1e-12:
        fail(f"{preset}: the FMU's output times are not the CLI's")
    worst = 0.0
    for name in OUTPUTS:
        got = np.degrees(res[name]) if name == "boom_angle" else res[name]
        worst = max(worst, close(got, s[name], 1e-9))
    if worst > 1e-9:
        fail(f"{preset}: the FMU with ARC inside differs from `ridelab run` by {worst:.3g} (relative)")
    print(f"{preset}: simulate_fmu with ARC inside equals ridelab run (largest relative difference {worst:.3g})")

    # The plant FMU closed from outside by ARC in Python, sample by sample.
    unzipped = extract(FMU)
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="plant")
    fmu.instantiate()
    fmu.setString([vr["preset"]], [preset])
    fmu.enterInitializationMode(startTime=0.0, stopTime=stop)
    fmu.exitInitializationMode()
    ts = rep["scenario"]["arc"]["sample_time"]
    outs = [vr[n] for n in OUTPUTS]
    first = dict(zip(OUTPUTS, fmu.getFloat64(outs)))
    arc = Arc(rep["scenario"]["arc"], rep["scenario"]["valve"]["command_limit"], first["pressure_load"], first["boom_angle"])
    steps = int(round(stop / ts))
    traced = {n: [first[n]] for n in OUTPUTS}
    sample = first
    for k in range(steps):
        u = arc.step(sample["pressure_load"], sample["boom_angle"])
        fmu.setFloat64([vr["valve_cmd"]], [u])
        fmu.doStep(currentCommunicationPoint=k * ts, communicationStepSize=ts)
        sample = dict(zip(OUTPUTS, fmu.getFloat64(outs)))
        for n in OUTPUTS:
            traced[n].append(sample[n])
    fmu.terminate()
    fmu.freeInstance()
    every = int(round(dt_out / ts))
    worst = 0.0
    for name in OUTPUTS:
        got = np.asarray(traced[name][::every])
        got = np.degrees(got) if name == "boom_angle" else got
        worst = max(worst, close(got, s[name], 1e-6))
    if worst > 1e-6:
        fail(f"{preset}: the plant FMU closed by ARC in Python differs from ARC's run by {worst:.3g}")
    print(f"{preset}: the plant FMU closed by ARC in Python equals ARC's run (largest relative difference {worst:.3g})")

if "--bench" in sys.argv:
    md_unzipped = extract(FMU)
    best = []
    for _ in range(3):
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=md_unzipped, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0, stopTime=10.0)
        fmu.exitInitializationMode()
        t0 = time.perf_counter()
        for k in range(5000):
            fmu.setFloat64([vr["valve_cmd"]], [0.0])
            fmu.doStep(currentCommunicationPoint=k * 0.002, communicationStepSize=0.002)
            fmu.getFloat64([vr["cabin_acc"], vr["pressure_load"]])
        best.append(time.perf_counter() - t0)
        fmu.terminate()
        fmu.freeInstance()
    t0 = time.perf_counter()
    for _ in range(3):
        subprocess.run([CLI, "run", "--preset", "case1", "--modes", "none", "--no-series"], capture_output=True, check=True)
    cli = (time.perf_counter() - t0) / 3
    print(f"bench: case 1 (10 s, 5 000 samples) through FMPy: best {min(best):.3f} s, {min(best) / 5000 * 1e6:.1f} µs a DoStep (with a set and a get); `ridelab run` (process included): {cli:.3f} s")
print("check: every FMU check passed")
