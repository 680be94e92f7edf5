"""RideLab on Ray: the API's batch and Monte Carlo specs as Ray tasks over chunks of variants
or samples, and tunings as islands of search directions.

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

from . import ScenarioError, _call, _modes, _native
from . import _source as _base

__all__ = ["batch", "robust", "tune", "chunks_for"]

#: Variants in one ensemble (the core's): chunks are multiples of it.
LANES = _native.ENSEMBLE_LANES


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


@ray.remote(num_cpus=1)
def _run_samples(source: tuple, spec: str, start: int, end: int) -> str:
    return _call(_native.robust_samples, *source, spec, start, end)


@ray.remote
def _tune_island(spec: str, directions: List[int], cpus: int) -> str:
    return _call(_native.tune, spec, directions, cpus)


def _source(spec: Mapping[str, Any], known=frozenset({"scenario", "preset", "set", "variants", "sweep", "modes"})) -> tuple:
    if "scenario_id" in spec or "revision" in spec:
        raise ScenarioError(
            "scenario_id: stored scenarios live in a server; give `scenario` or `preset`",
            [{"path": "scenario_id", "rule": "stored scenarios live in a server; give `scenario` or `preset`"}],
        )
    unknown = sorted(set(spec) - known)
    if unknown:
        rule = "unknown field; known: " + ", ".join(sorted(known))
        raise ScenarioError(f"{unknown[0]}: {rule}", [{"path": k, "rule": rule} for k in unknown])
    scenario, preset = spec.get("scenario"), spec.get("preset")
    if (scenario is None) == (preset is None):
        rule = "give exactly one of `scenario` or `preset`"
        raise ScenarioError(rule, [{"path": "", "rule": rule}])
    return _base(scenario, preset, spec.get("set"))


def _gather(pending: Dict[Any, int], unit: int, total: int, report: Callable[[int, int], None]) -> Dict[Any, str]:
    """Wait for every task, reporting done units (a task's count × `unit`) as each finishes."""
    done, out = 0, {}
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                out[ref] = ray.get(ref)
                done += pending.pop(ref) * unit
            report(done, total)
    except BaseException:
        # A failed task (or an interrupt) stops the rest of the work.
        for ref in pending:
            ray.cancel(ref)
        raise
    return out


def _reporter(unit: str) -> Callable[[int, int], None]:
    def report(done: int, total: int) -> None:
        sys.stderr.write(f"\rridelab.ray: {done}/{total} {unit}")
        if done == total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return report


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
    expanded = json.loads(_call(_native.expand, *[None if spec.get(k) is None else json.dumps(spec[k]) for k in ("variants", "sweep")]))
    columns, variants = expanded["columns"], expanded["variants"]
    # Every variant validated before anything runs (ScenarioError naming variants[i]); the
    # modes as they will run (each once, in order).
    modes = json.loads(_call(_native.batch, *source, json.dumps(variants), _modes(spec.get("modes") or None), 1, 0, True))
    if not ray.is_initialized():
        ray.init()
    cpus = int(ray.cluster_resources().get("CPU", 1))
    size = chunk_size or chunks_for(len(variants), cpus)
    if size < 1:
        raise ScenarioError("chunk_size: must be at least 1", [{"path": "chunk_size", "rule": "must be at least 1"}])
    report = progress or _reporter("runs")
    source_ref = ray.put(source)
    pending = {
        _run_chunk.remote(source_ref, json.dumps(variants[i : i + size]), modes, i): min(size, len(variants) - i)
        for i in range(0, len(variants), size)
    }
    results = _gather(dict(pending), len(modes), len(variants) * len(modes), report)
    rows: List[Dict[str, Any]] = [row for ref in pending for row in json.loads(results[ref])]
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


def robust(
    spec: Mapping[str, Any],
    *,
    chunk_size: Optional[int] = None,
    progress: Optional[Callable[[int, int], None]] = None,
) -> Dict[str, Any]:
    """Run a Monte Carlo spec ({"scenario" | "preset", "set", "samples", "seed", "uncertain",
    "modes"}, the API's `POST /api/robustness` fields) as Ray tasks over chunks of samples
    (each sample drawn from its own index, so the split changes nothing) and summarise them:
    the same report as the API and `ridelab.robust`, bit for bit. `progress(done_samples,
    samples)` after each chunk (default: a line on stderr)."""
    source = _source(spec, frozenset({"scenario", "preset", "set", "samples", "seed", "uncertain", "modes"}))
    study = json.dumps({k: v for k, v in spec.items() if k not in ("scenario", "preset", "set")})
    # The spec, then every sample's draw, validated before any task starts.
    _call(_native.robust_samples, *source, study, 0, 0, True)
    samples = int(spec["samples"])
    _call(_native.robust_samples, *source, study, 0, samples, True)
    if not ray.is_initialized():
        ray.init()
    cpus = int(ray.cluster_resources().get("CPU", 1))
    size = chunk_size or chunks_for(samples, cpus)
    if size < 1:
        raise ScenarioError("chunk_size: must be at least 1", [{"path": "chunk_size", "rule": "must be at least 1"}])
    source_ref = ray.put(source)
    pending = {
        _run_samples.remote(source_ref, study, i, min(i + size, samples)): min(size, samples - i)
        for i in range(0, samples, size)
    }
    results = _gather(dict(pending), 1, samples, progress or _reporter("samples"))
    joined = [sample for ref in pending for sample in json.loads(results[ref])]
    return json.loads(_call(_native.robust_summary, *source, study, json.dumps(joined)))


def tune(
    spec: Mapping[str, Any],
    *,
    directions_per_task: int = 1,
    cpus_per_task: int = 2,
    progress: Optional[Callable[[int, int], None]] = None,
) -> Dict[str, Any]:
    """Run a tuning spec (the API's `POST /api/tunings` body) as islands on Ray: its
    scalarisations (search directions, docs/model.md §19.2) split into tasks of
    `directions_per_task`, each with its share of the evaluation budget and its CMA-ES
    generation evaluated on `cpus_per_task` threads; the islands' fronts merged into one
    (the non-dominated feasible points of all). Each direction keeps the seeds it has in a
    tuning on one machine but starts from its own island's best point, so the front is a
    tuning of the same budget, not the same points as `ridelab.tune` (docs/scaling.md).
    `progress(done_directions, directions)` after each island."""
    text = json.dumps(dict(spec))
    n = _call(_native.tune_directions, text)
    if directions_per_task < 1:
        rule = "must be at least 1"
        raise ScenarioError(f"directions_per_task: {rule}", [{"path": "directions_per_task", "rule": rule}])
    if not ray.is_initialized():
        ray.init()
    cpus = max(1, int(cpus_per_task))
    islands = [list(range(i, min(i + directions_per_task, n))) for i in range(0, n, directions_per_task)]
    pending = {_tune_island.options(num_cpus=cpus).remote(text, d, cpus): len(d) for d in islands}
    results = _gather(dict(pending), 1, n, progress or _reporter("directions"))
    return json.loads(_call(_native.tune_merge, json.dumps([json.loads(results[ref]) for ref in pending])))
