"""RideLab: a wheel loader's ride control simulated (no control, ARC, PRC), from Python.

The same model as the `ridelab` CLI, the server and the browser (Rust, ridelab-model), with
the same scenarios, overrides, metrics and errors. SI units throughout (pressures in Pa,
gauge), angles in degrees where a name says so; docs/model.md has every equation and unit.

    >>> import ridelab
    >>> rep = ridelab.run(preset="case1", modes=["none", "arc"])
    >>> rep.reductions["arc"]["cabin_acc_rms"]      # % against no control
    >>> rep.series["arc"]["cabin_acc"]              # a NumPy array, m/s²
"""

from __future__ import annotations

import json
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence

import numpy as np

from . import _native

__all__ = [
    "MODEL_VERSION", "Report", "ScenarioError", "RunError", "run", "batch", "expand", "robust", "tune", "presets", "tunables", "modes", "metrics",
]

#: The model's version: changes whenever results can change.
MODEL_VERSION: str = _native.model_version()

#: Every mode's name, in the model's table order.
MODES = tuple(m["name"] for m in json.loads(_native.modes_json()))


class ScenarioError(ValueError):
    """A scenario, override or option breaks a rule. `errors` lists each as {"path", "rule"},
    the same paths and rules as the API's problem+json (e.g. `set.sim.dt: must be > 0`)."""

    def __init__(self, message: str, errors: List[Dict[str, str]]):
        super().__init__(message)
        self.errors = errors


class RunError(RuntimeError):
    """A simulation failed (numerical blow-up, a piston far past its stroke): never NaNs."""


def _call(f, *args):
    try:
        return f(*args)
    except _native.ScenarioError as e:
        message, errors = e.args
        raise ScenarioError(message, json.loads(errors)) from None
    except _native.RunError as e:
        raise RunError(*e.args) from None


def _source(scenario: Optional[Mapping[str, Any]], preset: Optional[str], set: Optional[Mapping[str, Any]]):
    """The native calls' first arguments: the scenario's source as one JSON object."""
    return (json.dumps({"scenario": scenario, "preset": preset, "set": dict(set or {})}),)


class Report:
    """A run's report: `json` is what `ridelab run --no-series` prints (model_version, scenario,
    units, results per mode with metrics, reductions); `series[mode][column]` the output series as
    NumPy float64 arrays (units in `units`)."""

    def __init__(self, text: str, columns: Sequence[tuple]):
        self.json: Dict[str, Any] = json.loads(text)
        self.series: Dict[str, Dict[str, np.ndarray]] = {}
        for mode, name, data in columns:
            # One copy (Rust to bytes); NumPy reads the bytes in place (read-only).
            self.series.setdefault(mode, {})[name] = np.frombuffer(data, dtype="<f8")

    @property
    def model_version(self) -> str:
        return self.json["model_version"]

    @property
    def scenario(self) -> Dict[str, Any]:
        """The resolved scenario (every field), as the report carries it."""
        return self.json["scenario"]

    @property
    def units(self) -> Dict[str, str]:
        return self.json["units"]

    @property
    def metrics(self) -> Dict[str, Dict[str, float]]:
        """Per mode, each metric (docs/model.md §8), SI."""
        return {m: r["metrics"] for m, r in self.json["results"].items()}

    @property
    def reductions(self) -> Dict[str, Dict[str, float]]:
        """Per controlled mode (when no control ran), each metric's change against no control, %."""
        return self.json.get("reductions", {})

    def __repr__(self) -> str:
        return f"Report(modes={list(self.json['results'])}, model_version={self.model_version!r})"


def run(
    scenario: Optional[Mapping[str, Any]] = None,
    *,
    preset: Optional[str] = None,
    modes: Iterable[str] = MODES,
    set: Optional[Mapping[str, Any]] = None,
    series: bool = True,
) -> Report:
    """Run the scenario (a dict over the defaults) or a preset (default case1) with dotted-path
    overrides `set` ({"arc.filter_gain": 2e-7}) in each of `modes` (default every mode, `MODES`)."""
    text, columns = _call(_native.run, *_source(scenario, preset, set), list(modes), series)
    return Report(text, columns)


def expand(
    variants: Optional[Sequence[Mapping[str, Any]]] = None, sweep: Optional[Sequence[Mapping[str, Any]]] = None
) -> List[Dict[str, Any]]:
    """A batch's variants as the server's `POST /api/batches` builds them: the explicit
    `variants` (dicts of dotted-path overrides), or the full factorial of `sweep`'s axes, each
    {"path", "values": [...]} or {"path", "range": {"start", "stop", "steps", "log"}}, the
    first axis slowest; neither: one variant with no overrides."""
    text = _call(
        _native.expand,
        None if variants is None else json.dumps([dict(v) for v in variants]),
        None if sweep is None else json.dumps([dict(a) for a in sweep]),
    )
    return json.loads(text)["variants"]


def batch(
    variants: Optional[Sequence[Mapping[str, Any]]] = None,
    modes: Iterable[str] = MODES,
    workers: Optional[int] = None,
    *,
    sweep: Optional[Sequence[Mapping[str, Any]]] = None,
    scenario: Optional[Mapping[str, Any]] = None,
    preset: Optional[str] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> List[Dict[str, Any]]:
    """Run every variant (a dict of dotted-path overrides over the base), or the full factorial
    of `sweep` (see `expand`), in every mode, in parallel in Rust with the GIL released
    (`workers` threads; None: one per core), four variants at a time in ensemble lanes. Rows
    {variant, mode, overrides, metrics, error}, as the server's batch stores them."""
    if sweep is not None or variants is None:
        variants = expand(variants, sweep)
    text = _call(
        _native.batch, *_source(scenario, preset, set), json.dumps([dict(v) for v in variants]), list(modes), workers
    )
    return json.loads(text)


def robust(
    spec: Mapping[str, Any],
    *,
    scenario: Optional[Mapping[str, Any]] = None,
    preset: Optional[str] = None,
    set: Optional[Mapping[str, Any]] = None,
    workers: Optional[int] = None,
) -> Dict[str, Any]:
    """A Monte Carlo robustness study (docs/model.md §17) of the base: `spec` is the API's
    {"samples", "seed", "uncertain", "modes"}; run here in parallel in Rust (`workers`
    threads; None: one per core). The report as `POST /api/robustness` gives it: per mode and
    metric the spread (mean, sd, min, p5, p50, p95, max), failures, and how often ARC beats no
    control and PRC."""
    return json.loads(_call(_native.robust, *_source(scenario, preset, set), json.dumps(dict(spec)), workers))


def tune(spec: Mapping[str, Any], *, workers: Optional[int] = None) -> Dict[str, Any]:
    """An auto-tuning (docs/model.md §19): `spec` is the API's `POST /api/tunings` body (the
    scenario set, the free tunables, objectives, constraints, limits, budget, seed), searched
    here by CMA-ES over its Chebyshev scalarisations, in parallel in Rust (`workers` threads;
    None: one per core). The result as `ridelab tune` prints it: the Pareto front (each point's
    values, objectives and feasibility), the reference, evaluations and termination reasons."""
    return json.loads(_call(_native.tune, json.dumps(dict(spec)), None, workers))


def presets() -> List[Dict[str, str]]:
    """The built-in scenarios: [{name, description}]."""
    return json.loads(_native.presets_json())


def tunables() -> List[Dict[str, Any]]:
    """The tunable parameters (the browser's sliders): path, label, unit, shown range and scale."""
    return json.loads(_native.tunables_json())


def modes() -> List[Dict[str, Any]]:
    """The modes (no control, ARC, PRC): name, label, colour, description."""
    return json.loads(_native.modes_json())


def metrics() -> List[Dict[str, Any]]:
    """The metrics of a run: name, label, SI unit, meaning, sign, shown unit and scale, and
    whether it is compared as a change against no control (`relative`)."""
    return json.loads(_native.metrics_json())
