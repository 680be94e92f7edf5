"""RideLab batches on Ray: the API's batch spec run as Ray tasks over chunks of variants.

Install the extra (`pip install "ridelab[ray]"`: Ray and pandas), start or join a cluster,
and pass the same spec `POST /api/batches` takes:

    >>> import ray, ridelab.ray
    >>> ray.init()                      # this machine; ray.init(address="auto") joins a cluster
    >>> table = ridelab.ray.batch({
    ...     "preset": "case1",
    ...     "sweep": [{"path": "payload.mass", "values": [0, 2250, 4500]},
    ...               {"path": "arc.filter_gain", "range": {"start": 1e-7, "stop": 3e-7, "steps": 5}}],
    ...     "modes": ["none", "arc"],
    ... })
    >>> table.pivot(index="variant", columns="mode", values="cabin_acc_rms")

The variants are expanded and every one is validated here, before any task starts (errors
name `variants[i]` as the API does). Each task runs a chunk of consecutive variants in Rust
(`ridelab.batch` on one thread, four variants at a time in ensemble lanes), so results equal
the server's batch and `ridelab.batch` bit for bit. docs/scaling.md has the chunking and the
measured scaling.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any, Callable, Dict, List, Mapping, Optional

import ray

from . import MODES, ScenarioError, _call, _native, expand

__all__ = ["batch", "chunks_for"]

#: Variants in one ensemble: chunks are multiples of it.
LANES = 4


def chunks_for(n_variants: int, cpus: int, per_cpu: int = 4) -> int:
    """The chunk size used when none is given: about `per_cpu` tasks per CPU of the cluster
    (so a slow chunk does not hold the end back and progress moves), a multiple of the
    ensemble's four lanes, at most 1024 variants (a task's rows stay small)."""
    target = math.ceil(n_variants / max(1, cpus * per_cpu))
    return int(min(1024, max(LANES, math.ceil(target / LANES) * LANES)))


@ray.remote(num_cpus=1)
def _run_chunk(source: tuple, variants: str, modes: List[str], first: int) -> str:
    # One thread: Ray gives the task one CPU; other tasks use the others.
    return _call(_native.batch, *source, variants, modes, 1, first)


def _source(spec: Mapping[str, Any]) -> tuple:
    if "scenario_id" in spec or "revision" in spec:
        raise ScenarioError(
            "scenario_id: stored scenarios live in a server; give `scenario` or `preset`",
            [{"path": "scenario_id", "rule": "stored scenarios live in a server; give `scenario` or `preset`"}],
        )
    known = {"scenario", "preset", "set", "variants", "sweep", "modes"}
    unknown = sorted(set(spec) - known)
    if unknown:
        rule = "unknown field; known: " + ", ".join(sorted(known))
        raise ScenarioError(f"{unknown[0]}: {rule}", [{"path": k, "rule": rule} for k in unknown])
    scenario, preset = spec.get("scenario"), spec.get("preset")
    if (scenario is None) == (preset is None):
        rule = "give exactly one of `scenario` or `preset`"
        raise ScenarioError(rule, [{"path": "", "rule": rule}])
    return (None if scenario is None else json.dumps(scenario), preset, json.dumps(dict(spec.get("set") or {})))


def _report(done: int, total: int) -> None:
    sys.stderr.write(f"\rridelab.ray: {done}/{total} runs")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def batch(
    spec: Mapping[str, Any],
    *,
    chunk_size: Optional[int] = None,
    progress: Optional[Callable[[int, int], None]] = None,
):
    """Run a batch spec ({"scenario" | "preset", "set", "variants" | "sweep", "modes"}, the
    API's fields) on the Ray cluster this process is connected to (`ray.init` first; a local
    one is started if none is). `chunk_size` variants per task (default: `chunks_for`);
    `progress(done_runs, total_runs)` after each finished chunk (default: a line on stderr;
    pass `lambda d, t: None` for silence).

    Returns a pandas DataFrame, one row per variant and mode (by variant, then the modes in the
    order asked for): `variant`, `mode`, one column per overridden path (the sweep's
    axes), one per metric (docs/model.md §8, SI units), and `error` (None, or why that run
    failed)."""
    import pandas as pd

    source = _source(spec)
    modes = list(spec.get("modes") or MODES)
    expanded = json.loads(_call(_native.expand, *[None if spec.get(k) is None else json.dumps(spec[k]) for k in ("variants", "sweep")]))
    columns, variants = expanded["columns"], expanded["variants"]
    # Every variant validated before anything runs (ScenarioError naming variants[i]).
    _call(_native.batch, *source, json.dumps(variants), modes, 1, 0, True)
    if not ray.is_initialized():
        ray.init()
    cpus = int(ray.cluster_resources().get("CPU", 1))
    size = chunk_size or chunks_for(len(variants), cpus)
    if size < 1:
        raise ScenarioError("chunk_size: must be at least 1", [{"path": "chunk_size", "rule": "must be at least 1"}])
    report = progress or _report
    source_ref = ray.put(source)
    pending = {
        _run_chunk.remote(source_ref, json.dumps(variants[i : i + size]), modes, i): min(size, len(variants) - i)
        for i in range(0, len(variants), size)
    }
    total, done = len(variants) * len(modes), 0
    rows: List[Dict[str, Any]] = []
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            rows.extend(json.loads(ray.get(ref)))
            done += pending.pop(ref) * len(modes)
        report(done, total)
    order = {m: k for k, m in enumerate(modes)}
    rows.sort(key=lambda r: (r["variant"], order[r["mode"]]))
    records = []
    for r in rows:
        rec: Dict[str, Any] = {"variant": r["variant"], "mode": r["mode"]}
        for c in columns:
            rec[c] = r["overrides"].get(c)
        rec.update(r["metrics"] or {})
        rec["error"] = r["error"]
        records.append(rec)
    return pd.DataFrame.from_records(records)
