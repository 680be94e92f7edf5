"""Batch throughput: the Python package against the server, on the same variants.

    cargo xtask wheel && pip install target/wheels/release/ridelab-*.whl
    cargo run --release -p ridelab-server --bin ridelab -- serve --bind 127.0.0.1:8099 --db /tmp/bench.db &
    python python/examples/batch_throughput.py --server http://127.0.0.1:8099

Runs the same batch (by default 2 000 variants of case1's ARC proportional gain, ARC only)
with `ridelab.batch` in this process (every core, GIL released) and as `POST /api/batches` on
the server (polled until done), each `--repeats` times, and prints the best wall time of
each, runs per second, and the package's time as a multiple of the server's. Both run the
core's one batch runner (`sim::run_batch`, four variants per ensemble), so with the release
wheel the two should be within a few per cent; docs/performance.md keeps the figures.
"""

from __future__ import annotations

import argparse
import json
import time
import urllib.request

import ridelab


def server_batch(url: str, body: dict) -> float:
    """Seconds from POST /api/batches until the batch is done."""
    req = urllib.request.Request(
        f"{url}/api/batches", data=json.dumps(body).encode(), headers={"content-type": "application/json"}
    )
    t0 = time.perf_counter()
    with urllib.request.urlopen(req, timeout=60) as r:
        at = json.load(r)["links"]["self"]
    while True:
        with urllib.request.urlopen(f"{url}{at}", timeout=60) as r:
            b = json.load(r)
        if b["status"] not in ("queued", "running"):
            took = time.perf_counter() - t0
            if b["status"] != "done":
                raise SystemExit(f"the server's batch ended {b['status']}")
            return took
        time.sleep(0.01)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--server", required=True, help="a running `ridelab serve` (release build)")
    ap.add_argument("--variants", type=int, default=2000)
    ap.add_argument("--modes", default="arc", help="comma-separated")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    modes = a.modes.split(",")
    variants = [{"arc.kp": 30.0 + 40.0 * i / max(1, a.variants - 1)} for i in range(a.variants)]
    runs = a.variants * len(modes)
    py = min(_timed(lambda: ridelab.batch(variants, modes, preset="case1")) for _ in range(a.repeats))
    body = {"preset": "case1", "variants": variants, "modes": modes}
    srv = min(server_batch(a.server, body) for _ in range(a.repeats))
    print(f"{a.variants} variants x {len(modes)} mode(s) = {runs} runs of case1, best of {a.repeats}:")
    print(f"  ridelab.batch (this Python package):  {py:6.3f} s  {runs / py:8.0f} runs/s")
    print(f"  POST /api/batches (server):            {srv:6.3f} s  {runs / srv:8.0f} runs/s")
    print(f"  Python / server: {py / srv:.2f}")


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
