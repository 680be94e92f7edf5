"""RideLab: a wheel loader's ride control simulated (no control, ARC, PRC), from Python.

The same model as the `ridelab` CLI, the server and the browser (Rust, ridelab-model), with
the same scenarios, overrides, metrics, defaults and errors. SI units throughout (pressures in
Pa, gauge), angles in degrees where a name says so; docs/model.md has every equation and unit.

    >>> import ridelab
    >>> rep = ridelab.run(preset="case1")          # every mode: none, arc, prc
    >>> rep.reductions["arc"]["cabin_acc_rms"]      # % against no control
    >>> rep.series["arc"]["cabin_acc"]              # a NumPy array, m/s²
    >>> rep.to_dataframe("arc")                     # the series, indexed by time (pandas)
    >>> rows = ridelab.batch(sweep=[{"path": "arc.kp", "values": [30, 50, 70]}], as_frame=True)

Long calls (`batch`, `robust`, `tune`) take `progress=True` (a tqdm bar when tqdm is
installed, else a line on stderr) or a callable `progress(done, total)`, and stop within a
second on Ctrl-C (KeyboardInterrupt).
"""

from __future__ import annotations

import html
import json
import sys
import warnings as _warnings
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native

__all__ = [
    "MODEL_VERSION", "MODES", "DEFAULT_MODES", "Report", "ScenarioError", "RunError", "ImplausibleValueWarning",
    "run", "batch", "expand", "robust", "tune", "presets", "tunables", "modes", "metrics", "Plant",
]

#: The model's version: changes whenever results can change.
MODEL_VERSION: str = _native.model_version()

#: Every mode's name, in the model's table order.
MODES = tuple(m["name"] for m in json.loads(_native.modes_json()))

#: The modes run when none are named: the same on every surface (CLI, API, Python, Ray).
DEFAULT_MODES = tuple(json.loads(_native.default_modes_json()))

#: What `progress` takes: None (quiet), True (a tqdm bar, or a line on stderr), or a callable
#: `progress(done, total)`.
Progress = Union[None, bool, Callable[[int, int], Any]]


class ScenarioError(ValueError):
    """A scenario, override or option breaks a rule.

    Attributes
    ----------
    errors : list of dict
        Each broken rule as ``{"path", "rule"}``: the same paths and rules as the API's
        problem+json (e.g. ``set.sim.dt: must be between 0.00001 and 0.002``).
    """

    def __init__(self, message: str, errors: List[Dict[str, str]]):
        super().__init__(message)
        self.errors = errors


class RunError(RuntimeError):
    """A simulation failed (numerical blow-up, a piston far past its stroke): never NaNs."""


class ImplausibleValueWarning(UserWarning):
    """A value outside its plausible range (most likely a unit slip, e.g. a precharge of 40
    meant in bar but read as 40 Pa): the run is made and the report's `warnings` list it."""


def _call(f, *args, **kwargs):
    try:
        return f(*args, **kwargs)
    except _native.ScenarioError as e:
        message, errors = e.args
        raise ScenarioError(message, json.loads(errors)) from None
    except _native.RunError as e:
        raise RunError(*e.args) from None


def _source(scenario: Optional[Mapping[str, Any]], preset: Optional[str], set: Optional[Mapping[str, Any]]):
    """The native calls' first arguments: the scenario's source as one JSON object."""
    return (json.dumps({"scenario": scenario, "preset": preset, "set": dict(set or {})}),)


def _modes(modes: Optional[Iterable[str]]) -> List[str]:
    """The modes as a list of names (None: DEFAULT_MODES); a bare string is refused (it would
    be read letter by letter)."""
    if modes is None:
        return list(DEFAULT_MODES)
    if isinstance(modes, (str, bytes)):
        raise TypeError(
            f"modes must be a list of mode names, e.g. [{modes!r}] or {list(MODES)!r}; got the string {modes!r}"
        )
    return list(modes)


def _progress(progress: Progress, what: str) -> Optional[Callable[[int, int], None]]:
    """The native calls' progress callback: None, the caller's, or a bar (tqdm when installed,
    else a line on stderr) closed at the end."""
    if progress is None or progress is False:
        return None
    if callable(progress):
        return progress
    return _Bar(what)


class _Bar:
    """A progress bar for `progress=True`: tqdm's when installed, else a line on stderr;
    closed at the end of the call (also when it is interrupted)."""

    def __init__(self, what: str):
        self.what = what
        self.bar = None
        try:
            from tqdm.auto import tqdm
        except ImportError:
            tqdm = None
        self.tqdm = tqdm

    def __call__(self, done: int, total: int) -> None:
        if self.tqdm is not None:
            if self.bar is None:
                self.bar = self.tqdm(total=total, desc=self.what)
            self.bar.total = total
            self.bar.update(done - self.bar.n)
            if done >= total:
                self.close()
        else:
            print(f"\r{self.what}: {done} of {total}", end="\n" if done >= total else "", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _with_progress(f, progress: Progress, what: str, *args):
    """Call the native `f` with its progress callback; a bar is closed however the call ends."""
    report = _progress(progress, what)
    try:
        return _call(f, *args, progress=report)
    finally:
        if isinstance(report, _Bar):
            report.close()


def _frame(rows: List[Dict[str, Any]]):
    """Batch rows as a pandas DataFrame: variant, mode, each override, each metric, error."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("as_frame=True needs pandas: pip install pandas (or the ridelab[ray] extra)") from None
    flat = [
        {"variant": r["variant"], "mode": r["mode"], **r["overrides"], **(r["metrics"] or {}), "error": r["error"]}
        for r in rows
    ]
    return pd.DataFrame(flat)


class Report:
    """A run's report.

    Attributes
    ----------
    json : dict
        What ``ridelab run --no-series`` prints: model_version, scenario, units, results per
        mode with metrics, reductions, warnings.
    series : dict of dict of numpy.ndarray
        ``series[mode][column]``: the output series as float64 arrays (units in `units`; the
        time base is ``series[mode]["t"]``, s).
    """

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
        """Each series' unit."""
        return self.json["units"]

    @property
    def modes(self) -> List[str]:
        """The modes run, in the report's order."""
        return list(self.json["results"])

    @property
    def metrics(self) -> Dict[str, Dict[str, float]]:
        """Per mode, each metric (docs/model.md §8), SI."""
        return {m: r["metrics"] for m, r in self.json["results"].items()}

    @property
    def reductions(self) -> Dict[str, Dict[str, float]]:
        """Per controlled mode (when no control ran), each metric's change against no control, %."""
        return self.json.get("reductions", {})

    @property
    def warnings(self) -> List[Dict[str, Any]]:
        """The scenario's values outside their plausible ranges, each ``{"path", "rule", "value"}``."""
        return self.json.get("warnings", [])

    def to_dataframe(self, mode: Optional[str] = None):
        """The series as a pandas DataFrame indexed by time.

        Parameters
        ----------
        mode : str, optional
            One mode's series (columns: the series' names). None: every mode's, the columns a
            MultiIndex (mode, series).

        Returns
        -------
        pandas.DataFrame
            Indexed by ``t`` (s); units in `units`.

        Raises
        ------
        ValueError
            The report has no series (run with ``series=False``), or not of `mode`.
        ImportError
            pandas is not installed.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_dataframe needs pandas: pip install pandas (or the ridelab[ray] extra)") from None
        if not self.series:
            raise ValueError("this report has no series: run with series=True")
        if mode is not None and mode not in self.series:
            raise ValueError(f"no series of mode {mode!r}; the report has {sorted(self.series)}")

        def one(m: str):
            cols = self.series[m]
            index = pd.Index(cols["t"], name="t")
            return pd.DataFrame({k: v for k, v in cols.items() if k != "t"}, index=index)

        if mode is not None:
            return one(mode)
        return pd.concat({m: one(m) for m in self.series}, axis=1, names=["mode", "series"])

    def _cab(self) -> str:
        parts = []
        for m, metrics in self.metrics.items():
            red = self.reductions.get(m, {}).get("cabin_acc_rms")
            parts.append(f"{m} {metrics['cabin_acc_rms']:.3f} m/s²" + (f" ({red:+.1f} %)" if red is not None else ""))
        return ", ".join(parts)

    def __repr__(self) -> str:
        warn = f", warnings={len(self.warnings)}" if self.warnings else ""
        return f"Report(cab RMS: {self._cab()}{warn}, model_version={self.model_version!r})"

    def _repr_html_(self) -> str:
        """A notebook's view: each metric per mode, with the change against no control."""
        table = {m["name"]: m for m in json.loads(_native.metrics_json())}
        modes = self.modes
        head = "".join(f"<th>{html.escape(m)}</th>" for m in modes)
        rows = []
        for name in next(iter(self.metrics.values()), {}):
            d = table.get(name, {"label": name, "unit": ""})
            cells = []
            for m in modes:
                v = self.metrics[m].get(name)
                red = self.reductions.get(m, {}).get(name)
                text = "—" if v is None else f"{v:.4g}"
                if red is not None:
                    text += f" <small>({red:+.1f} %)</small>"
                cells.append(f"<td>{text}</td>")
            label = html.escape(f"{d['label']} ({d['unit']})" if d.get("unit") else d["label"])
            rows.append(f"<tr><th style='text-align:left'>{label}</th>{''.join(cells)}</tr>")
        warn = "".join(
            f"<p style='color:#92400e'>⚠ {html.escape(w['path'])} = {w['value']}: {html.escape(w['rule'])}</p>"
            for w in self.warnings
        )
        return (
            f"<div><b>RideLab report</b> (model {html.escape(self.model_version)}){warn}"
            f"<table><tr><th></th>{head}</tr>{''.join(rows)}</table></div>"
        )


def run(
    scenario: Optional[Mapping[str, Any]] = None,
    *,
    preset: Optional[str] = None,
    modes: Optional[Iterable[str]] = None,
    set: Optional[Mapping[str, Any]] = None,
    series: bool = True,
) -> Report:
    """Run a scenario in each mode.

    Parameters
    ----------
    scenario : dict, optional
        A scenario (any subset; missing fields take the defaults). Give this or `preset`.
    preset : str, optional
        A built-in preset's name (`presets()`); neither: the defaults (case1).
    modes : list of str, optional
        The modes to run (`MODES`); default `DEFAULT_MODES`, every mode.
    set : dict, optional
        Dotted-path overrides applied last, e.g. ``{"arc.filter_gain": 2e-7}`` (SI).
    series : bool, default True
        Keep the output series (`Report.series`, `Report.to_dataframe`).

    Returns
    -------
    Report
        The report `ridelab run` and `POST /api/runs` give, bit for bit.

    Raises
    ------
    ScenarioError
        A field breaks its rule (`errors` names each).
    RunError
        The simulation failed.
    TypeError
        `modes` is a string, not a list of names.

    Warns
    -----
    ImplausibleValueWarning
        For each value outside its plausible range (the run is still made).
    """
    text, columns = _call(_native.run, *_source(scenario, preset, set), _modes(modes), series)
    rep = Report(text, columns)
    for w in rep.warnings:
        _warnings.warn(f"{w['path']} = {w['value']}: {w['rule']}", ImplausibleValueWarning, stacklevel=2)
    return rep


def expand(
    variants: Optional[Sequence[Mapping[str, Any]]] = None, sweep: Optional[Sequence[Mapping[str, Any]]] = None
) -> List[Dict[str, Any]]:
    """A batch's variants as the server's `POST /api/batches` builds them.

    Parameters
    ----------
    variants : list of dict, optional
        Explicit variants, each a dict of dotted-path overrides.
    sweep : list of dict, optional
        Or the full factorial of these axes, each ``{"path", "values": [...]}`` or
        ``{"path", "range": {"start", "stop", "steps", "log"}}``, the first axis slowest.

    Returns
    -------
    list of dict
        The variants' overrides; neither given: one variant with none.

    Raises
    ------
    ScenarioError
        An axis breaks its rule, or too many variants.
    """
    text = _call(
        _native.expand,
        None if variants is None else json.dumps([dict(v) for v in variants]),
        None if sweep is None else json.dumps([dict(a) for a in sweep]),
    )
    return json.loads(text)["variants"]


def batch(
    variants: Optional[Sequence[Mapping[str, Any]]] = None,
    modes: Optional[Iterable[str]] = None,
    workers: Optional[int] = None,
    *,
    sweep: Optional[Sequence[Mapping[str, Any]]] = None,
    scenario: Optional[Mapping[str, Any]] = None,
    preset: Optional[str] = None,
    set: Optional[Mapping[str, Any]] = None,
    as_frame: bool = False,
    progress: Progress = None,
):
    """Run every variant of a base scenario in every mode, in parallel in Rust.

    Parameters
    ----------
    variants : list of dict, optional
        Each a dict of dotted-path overrides over the base.
    modes : list of str, optional
        Default `DEFAULT_MODES`, every mode.
    workers : int, optional
        Threads (None: one per core). The GIL is released while the runs compute, four
        variants at a time in ensemble lanes.
    sweep : list of dict, optional
        Or the full factorial of these axes (see `expand`).
    scenario, preset, set
        The base, as for `run`.
    as_frame : bool, default False
        Return a pandas DataFrame (columns: variant, mode, each override, each metric, error).
    progress : None, True or callable, optional
        True: a bar (tqdm when installed); a callable is called ``progress(done, total)`` with
        the runs done (variants × modes) as they finish.

    Returns
    -------
    list of dict or pandas.DataFrame
        Rows ``{variant, mode, overrides, metrics, error}``, as the server's batch stores them.

    Raises
    ------
    ScenarioError
        The base or a variant breaks a rule (`errors` names `variants[i]`), before anything runs.
    KeyboardInterrupt
        Ctrl-C: the runs stop within a second.
    """
    if sweep is not None or variants is None:
        variants = expand(variants, sweep)
    text = _with_progress(
        _native.batch,
        progress,
        "batch",
        *_source(scenario, preset, set),
        json.dumps([dict(v) for v in variants]),
        _modes(modes),
        workers,
    )
    rows = json.loads(text)
    return _frame(rows) if as_frame else rows


def robust(
    spec: Mapping[str, Any],
    *,
    scenario: Optional[Mapping[str, Any]] = None,
    preset: Optional[str] = None,
    set: Optional[Mapping[str, Any]] = None,
    workers: Optional[int] = None,
    progress: Progress = None,
) -> Dict[str, Any]:
    """A Monte Carlo robustness study of the base (docs/model.md §17).

    Parameters
    ----------
    spec : dict
        The API's ``{"samples", "seed", "uncertain", "modes"}``.
    scenario, preset, set
        The base, as for `run`.
    workers : int, optional
        Threads (None: one per core).
    progress : None, True or callable, optional
        As for `batch`, with the samples done.

    Returns
    -------
    dict
        The report `POST /api/robustness` gives: per mode and metric the spread (mean, sd,
        min, p5, p50, p95, max), failures, and how often ARC beats no control and PRC.

    Raises
    ------
    ScenarioError
        The spec or a sample's scenario breaks a rule.
    KeyboardInterrupt
        Ctrl-C: the study stops within a second.
    """
    return json.loads(
        _with_progress(_native.robust, progress, "robust", *_source(scenario, preset, set), json.dumps(dict(spec)), workers)
    )


def tune(spec: Mapping[str, Any], *, workers: Optional[int] = None, progress: Progress = None) -> Dict[str, Any]:
    """Auto-tune the controller (docs/model.md §19): CMA-ES over Chebyshev scalarisations.

    Parameters
    ----------
    spec : dict
        The API's `POST /api/tunings` body: the scenario set, the free tunables, objectives,
        constraints, limits, budget, seed.
    workers : int, optional
        Threads (None: one per core).
    progress : None, True or callable, optional
        As for `batch`, with the evaluations made of those planned.

    Returns
    -------
    dict
        The result `ridelab tune` prints: the Pareto front (each point's values, objectives and
        feasibility), the reference, evaluations and termination reasons.

    Raises
    ------
    ScenarioError
        The spec breaks a rule.
    RunError
        The reference run failed.
    KeyboardInterrupt
        Ctrl-C: the search stops within a second.
    """
    return json.loads(_with_progress(_native.tune, progress, "tune", json.dumps(dict(spec)), None, workers))


class Plant:
    """The machine stepped one controller sample at a time: your controller in the loop.

    The plant of a scenario (or preset) starts at rest on its equilibrium, at its first sample
    (t = 0). Each `step(command)` holds a valve command (V) over one sample period
    (`sample_time`, the scenario's `arc.sample_time`) and gives the next sample: what a
    controller measures (``p_a``, ``p_b``, ``pressure_load`` in Pa; ``boom_angle_rad``;
    ``cylinder_position`` in m) and what it is judged by (``cabin_acc`` in m/s²,
    ``tire_force_front``/``tire_force_rear`` in N), with ``t`` (s) and the ``valve_cmd`` held.
    At the run's end, `report()` is the run's report, as `run` gives it. It is the core's run
    loop itself, stopped at each sample: fed the built-in ARC's commands, it gives ARC's run
    bit for bit.

    Parameters
    ----------
    scenario, preset, set
        The scenario, as for `run`.
    mode : str, default "external"
        "external": your commands drive the valve. A built-in mode's name ("none", "arc",
        "prc") runs that mode inside (the commands are then ignored).
    series : bool, default True
        Keep the output series for `report()`.

    Raises
    ------
    ScenarioError
        The scenario, or `mode`, breaks a rule.
    RunError
        The machine has no equilibrium.

    Examples
    --------
    >>> plant = ridelab.Plant(preset="case1")
    >>> plant.run(lambda s: -2e-3 * s["cabin_acc"])   # a controller of your own
    >>> plant.report().metrics["external"]["cabin_acc_rms"]
    """

    def __init__(
        self,
        scenario: Optional[Mapping[str, Any]] = None,
        *,
        preset: Optional[str] = None,
        set: Optional[Mapping[str, Any]] = None,
        mode: str = "external",
        series: bool = True,
    ):
        if not isinstance(mode, str):
            raise TypeError(f"mode must be a string ('external' or one of {list(MODES)}), not {mode!r}")
        self.mode = mode
        self._plant = _call(_native.Plant, *_source(scenario, preset, set), None if mode == "external" else mode, series)

    @property
    def sample(self) -> Optional[Dict[str, float]]:
        """What the controller measures now (SI), or None once the run has ended."""
        return self._plant.sample()

    def step(self, command: float) -> Optional[Dict[str, float]]:
        """Hold `command` (V) over one sample period.

        Parameters
        ----------
        command : float
            The valve command, V: finite, within ±`command_limit`.

        Returns
        -------
        dict or None
            The next sample, or None when the run reached its end (then `report()`).

        Raises
        ------
        ScenarioError
            The command is not a finite number within the limit (nothing is stepped).
        RunError
            The simulation failed.
        RuntimeError
            The run has already ended.
        """
        return _call(self._plant.step, float(command))

    def run(self, controller: Callable[[Dict[str, float]], float]) -> "Report":
        """Step to the end with ``controller(sample) -> command`` deciding each command.

        Parameters
        ----------
        controller : callable
            Called with each sample (a dict, SI); returns the valve command, V.

        Returns
        -------
        Report
            The run's report (`report()`).

        Raises
        ------
        ScenarioError
            A command is not a finite number within the limit.
        RunError
            The simulation failed.
        KeyboardInterrupt
            Ctrl-C, heard between samples.
        """
        _call(self._plant.run, controller)
        return self.report()

    @property
    def stepped(self) -> int:
        """Commands taken so far (one at each sample, the last's included)."""
        return self._plant.stepped

    @property
    def samples(self) -> int:
        """The samples of the whole run (t = 0, then one per period to the duration): each
        takes a command, the last one's held for its output sample only."""
        return self._plant.samples

    @property
    def sample_time(self) -> float:
        """The controller's period, s (each command is held this long)."""
        return self._plant.sample_time

    @property
    def command_limit(self) -> float:
        """The valve's command limit, V."""
        return self._plant.command_limit

    @property
    def ended(self) -> bool:
        """Whether the run has ended."""
        return self._plant.ended

    def report(self) -> "Report":
        """The run's report once it has ended: its one result under the mode's name
        ("external" for your controller), metrics and (if kept) series.

        Returns
        -------
        Report

        Raises
        ------
        RuntimeError
            The run has not ended yet.
        """
        text, columns = _call(self._plant.report)
        return Report(text, columns)

    def __repr__(self) -> str:
        t = (self.sample or {}).get("t")
        where = "ended" if self.ended else f"t = {t:.3f} s"
        return f"Plant(mode={self.mode!r}, {where}, {self.stepped} of {self.samples} samples commanded)"


def presets() -> List[Dict[str, str]]:
    """The built-in scenarios: ``[{name, description}]``."""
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
