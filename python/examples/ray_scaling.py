"""Ray scaling on this machine (docs/scaling.md): the same 2 000-variant case-1 ARC sweep on a
local Ray cluster of 1 and of 2 CPUs, and ridelab.batch (no Ray) on 1 and 2 threads.

    python python/examples/ray_scaling.py
"""

import time

import ray

import ridelab
import ridelab.ray

SPEC = {
    "preset": "case1",
    "sweep": [
        {"path": "payload.mass", "range": {"start": 0.0, "stop": 4500.0, "steps": 40}},
        {"path": "arc.filter_gain", "range": {"start": 5e-8, "stop": 5e-7, "steps": 50, "log": True}},
    ],
    "modes": ["arc"],
}


def timed(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def main():
    n = 40 * 50
    for cpus in (1, 2):
        ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
        ridelab.ray.batch(dict(SPEC, sweep=[SPEC["sweep"][0]]), progress=lambda d, t: None)  # warm the workers
        wall = timed(lambda: ridelab.ray.batch(SPEC, progress=lambda d, t: None))
        ray.shutdown()
        print(f"ray, {cpus} CPU(s): {n / wall:.0f} runs/s ({wall:.2f} s)")
    variants = ridelab.expand(sweep=SPEC["sweep"])
    for workers in (1, 2):
        wall = timed(lambda: ridelab.batch(variants, modes=["arc"], workers=workers, preset="case1"))
        print(f"ridelab.batch, {workers} thread(s): {n / wall:.0f} runs/s ({wall:.2f} s)")


if __name__ == "__main__":
    main()
