//! `ridelab._native`: the thin PyO3 boundary over ridelab-model and ridelab-analysis. It forwards to the core and
//! moves data as JSON text and, for the series, raw little-endian f64 bytes (one copy, which
//! NumPy then reads without another); `ridelab/__init__.py` builds the Python API on it.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use ridelab_model::{Mode, ReportOptions, Scenario, ScenarioError};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

create_exception!(
    _native,
    ScenarioError_,
    PyValueError,
    "A scenario or option breaks a rule: args = (message, errors as JSON)."
);
create_exception!(_native, RunError_, PyRuntimeError, "A simulation failed (blow-up, a piston past its stroke).");

/// A scenario error as the Python exception: its message and its [{path, rule}] as JSON.
fn invalid(e: ScenarioError) -> PyErr {
    let errors = serde_json::to_string(&e.errors).unwrap_or_else(|_| "[]".into());
    ScenarioError_::new_err((e.to_string(), errors))
}

fn field(path: &str, rule: impl Into<String>) -> PyErr {
    invalid(ScenarioError::single(path, rule))
}

/// The base scenario: a preset (default case1) or a scenario over the defaults (JSON), then
/// `set` overrides (a JSON object of dotted paths), resolved and validated once.
/// Where a call's scenario comes from, as the API's source without the store: an inline
/// scenario over the defaults, or a preset; then dotted-path overrides.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Source {
    scenario: Option<serde_json::Value>,
    preset: Option<String>,
    #[serde(default)]
    set: BTreeMap<String, serde_json::Value>,
}

/// A source (JSON `{scenario, preset, set}`) resolved and validated.
fn resolve(source: &str) -> PyResult<Scenario> {
    let src: Source =
        serde_json::from_str(source).map_err(|e| field("source", format!("is not a scenario source: {e}")))?;
    if src.scenario.as_ref().is_some_and(|v| !v.is_object()) {
        return Err(field("scenario", "must be a JSON object"));
    }
    let base = match (&src.scenario, &src.preset) {
        (Some(_), Some(_)) => return Err(field("scenario", "give `scenario` or `preset`, not both")),
        (None, Some(name)) => ridelab_model::presets::preset(name).ok_or_else(|| {
            let known: Vec<&str> = ridelab_model::presets::PRESETS.iter().map(|p| p.name).collect();
            field("preset", format!("unknown preset `{name}`; known: {}", known.join(", ")))
        })?,
        (_, None) => Scenario::default(),
    };
    let overrides: Vec<(String, String)> = src.set.iter().map(|(k, v)| (k.clone(), v.to_string())).collect();
    ridelab_model::resolve(&base, src.scenario.as_ref(), &overrides)
        .map_err(|e| invalid(e.prefixed("scenario.", "set.")))
}

/// A JSON object of dotted-path overrides as the core's (path, text) pairs.
fn overrides(set: &str, at: &str) -> PyResult<Vec<(String, String)>> {
    let map: BTreeMap<String, serde_json::Value> =
        serde_json::from_str(set).map_err(|e| field(at, format!("must be an object of dotted paths: {e}")))?;
    Ok(map.into_iter().map(|(k, v)| (k, v.to_string())).collect())
}

fn modes(list: Vec<String>) -> PyResult<Vec<Mode>> {
    let modes = Mode::parse_list(&list.join(",")).map_err(|e| field("modes", e))?;
    if modes.is_empty() {
        return Err(field("modes", "must name at least one mode"));
    }
    Ok(modes)
}

/// Run `work` on a thread of its own while this one, holding the GIL every 50 ms, hears
/// Ctrl-C (a signal raised as KeyboardInterrupt: `cancel` is set, the work stops within its
/// current runs, and the exception is raised) and calls `progress(done, total)` whenever
/// `done` moved. The work must look at `cancel` often (every ensemble of runs does).
fn interruptible<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    cancel: &AtomicBool,
    done: &AtomicUsize,
    total: &AtomicUsize,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    std::thread::scope(|scope| {
        let handle = scope.spawn(work);
        let mut said = None;
        // Stopping: the work is asked to stop and waited for without the GIL (other Python
        // threads run, and a panic on the way is the work's, not this thread's).
        let stop = |e: PyErr, handle: std::thread::ScopedJoinHandle<'_, T>| {
            cancel.store(true, Ordering::Relaxed);
            let _ = py.allow_threads(|| handle.join());
            e
        };
        loop {
            py.allow_threads(|| {
                let t0 = std::time::Instant::now();
                while !handle.is_finished() && t0.elapsed() < std::time::Duration::from_millis(50) {
                    std::thread::sleep(std::time::Duration::from_millis(2));
                }
            });
            let now = (done.load(Ordering::Relaxed), total.load(Ordering::Relaxed));
            if let Some(cb) = progress.filter(|_| said != Some(now)) {
                said = Some(now);
                if let Err(e) = cb.call1(now) {
                    return Err(stop(e, handle));
                }
            }
            if let Err(e) = py.check_signals() {
                return Err(stop(e, handle));
            }
            if handle.is_finished() {
                return handle.join().map_err(|_| PyRuntimeError::new_err("the computation panicked"));
            }
        }
    })
}

/// The model's version.
#[pyfunction]
fn model_version() -> &'static str {
    ridelab_model::MODEL_VERSION
}

/// The presets as JSON: [{name, description}].
#[pyfunction]
fn presets_json() -> String {
    let list: Vec<_> = ridelab_model::presets::PRESETS
        .iter()
        .map(|p| serde_json::json!({"name": p.name, "description": p.description}))
        .collect();
    serde_json::to_string(&list).expect("serializes")
}

/// The tunables table as JSON (the browser's sliders, the API's /api/schema/tunables).
#[pyfunction]
fn tunables_json() -> String {
    serde_json::to_string(&ridelab_model::tunables::TUNABLES).expect("serializes")
}

/// The modes run when none are named (`Mode::DEFAULT`, every surface's), as JSON names.
#[pyfunction]
fn default_modes_json() -> String {
    serde_json::to_string(&Mode::DEFAULT.map(|m| m.name())).expect("serializes")
}

/// The modes table as JSON (name, label, colour, description, cost).
#[pyfunction]
fn modes_json() -> String {
    serde_json::to_string(&ridelab_model::modes::MODES).expect("serializes")
}

/// The metrics table as JSON (name, label, unit, meaning, sign, how it is shown and compared).
#[pyfunction]
fn metrics_json() -> String {
    serde_json::to_string(&ridelab_model::metrics::METRICS).expect("serializes")
}

/// One series column: its mode, its name and its values as little-endian f64 bytes.
type Column<'py> = (String, String, Bound<'py, PyBytes>);

/// Run a report: its JSON without the series (what `ridelab run --no-series` prints), and,
/// when `series`, each mode's columns as (mode, column, f64 bytes). The GIL is released while
/// the modes run (in parallel, as natively everywhere).
#[pyfunction]
#[pyo3(signature = (source, modes_list, series))]
fn run<'py>(
    py: Python<'py>,
    source: &str,
    modes_list: Vec<String>,
    series: bool,
) -> PyResult<(String, Vec<Column<'py>>)> {
    let s = resolve(source)?;
    let list = modes(modes_list)?;
    let mut rep = py
        .allow_threads(|| {
            ridelab_model::report(&s, &list, ReportOptions::checked(series, 1, None).expect("fixed options"))
        })
        .map_err(|e| RunError_::new_err(e.to_string()))?;
    let mut columns = Vec::new();
    for (mode, result) in rep.results.iter_mut() {
        if let Some(ser) = result.series.take() {
            for (name, values) in ser.columns() {
                let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
                columns.push((mode.name().to_string(), name.to_string(), PyBytes::new(py, &bytes)));
            }
        }
    }
    Ok((serde_json::to_string(&rep).expect("a report serializes"), columns))
}

/// Run every variant (a JSON list of override objects) in every mode, in parallel in Rust
/// with the GIL released (`workers` threads; None: one per core). Rows as JSON: [{variant,
/// mode, overrides, metrics | null, error | null}], variant by variant, modes in order.
/// `first` numbers the variants from there (a chunk of a larger batch: rows and errors carry
/// the batch's indices); `dry_run` validates every variant and runs nothing: it returns the
/// modes as they will run (names, each once, in order) as JSON.
/// `progress(done, total)` hears of the runs done (variants × modes); Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (source, variants, modes_list, workers, first = 0, dry_run = false, progress = None))]
#[allow(clippy::too_many_arguments)]
fn batch(
    py: Python<'_>,
    source: &str,
    variants: &str,
    modes_list: Vec<String>,
    workers: Option<usize>,
    first: usize,
    dry_run: bool,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let base = resolve(source)?;
    let list = modes(modes_list)?;
    let raw: Vec<serde_json::Value> =
        serde_json::from_str(variants).map_err(|e| field("variants", format!("must be a list of objects: {e}")))?;
    // Every variant resolved and validated before anything runs; errors name it.
    let mut jobs = Vec::with_capacity(raw.len());
    let json = ridelab_model::VariantBase::new(&base);
    for (i, v) in raw.iter().enumerate() {
        // A long list takes seconds to validate: Ctrl-C is heard here too.
        if i % 1024 == 1023 {
            py.check_signals()?;
        }
        let i = first + i;
        let over = overrides(&v.to_string(), &format!("variants[{i}]"))?;
        let s = json.apply(&over).map_err(|e| invalid(e.prefixed(&format!("variants[{i}]."))))?;
        jobs.push((v.clone(), s));
    }
    if dry_run {
        let names: Vec<&str> = list.iter().map(|m| m.name()).collect();
        return Ok(serde_json::to_string(&names).expect("names serialize"));
    }
    let pool = pool(workers)?;
    let scenarios: Vec<&ridelab_model::Scenario> = jobs.iter().map(|(_, s)| s).collect();
    let cells: Vec<std::sync::Mutex<Option<serde_json::Value>>> =
        (0..jobs.len() * list.len()).map(|_| std::sync::Mutex::new(None)).collect();
    let (cancel, done, total) = (AtomicBool::new(false), AtomicUsize::new(0), AtomicUsize::new(cells.len()));
    interruptible(py, progress.as_ref(), &cancel, &done, &total, || {
        pool.install(|| {
            ridelab_model::sim::run_batch(&scenarios, &list, Some(&cancel), |at, mode, outcomes| {
                let k = list.iter().position(|m| *m == mode).expect("a mode of the batch");
                done.fetch_add(outcomes.len(), Ordering::Relaxed);
                for (j, o) in outcomes.into_iter().enumerate() {
                    let (metrics, error) = match o {
                        Ok(m) => (serde_json::to_value(&m).ok(), None),
                        Err(e) => (None, Some(e)),
                    };
                    let row = serde_json::json!({"variant": first + at + j, "mode": mode.name(), "overrides": jobs[at + j].0, "metrics": metrics, "error": error});
                    *cells[(at + j) * list.len() + k].lock().unwrap() = Some(row);
                }
            })
        })
    })?;
    let rows: Vec<serde_json::Value> =
        cells.into_iter().map(|c| c.into_inner().unwrap().expect("every run has a row")).collect();
    Ok(serde_json::to_string(&rows).expect("rows serialize"))
}

/// Most variants one expansion gives (a sweep's full factorial is counted, with checked
/// arithmetic, before it is built).
const MAX_VARIANTS: usize = 1_000_000;

/// A batch spec's variants, as the server expands them (ridelab_analysis::sweep): explicit
/// `variants` (a JSON list of override objects) or the full factorial of `sweep` (a JSON list
/// of axes). JSON: {"columns": [paths], "variants": [override objects]}.
#[pyfunction]
#[pyo3(signature = (variants, sweep))]
fn expand(variants: Option<&str>, sweep: Option<&str>) -> PyResult<String> {
    use ridelab_analysis::sweep::{Overrides, SweepAxis, SweepError};
    let variants: Option<Vec<Overrides>> = variants
        .map(|v| serde_json::from_str(v).map_err(|e| field("variants", format!("must be a list of objects: {e}"))))
        .transpose()?;
    let sweep: Option<Vec<SweepAxis>> = sweep
        .map(|v| serde_json::from_str(v).map_err(|e| field("sweep", format!("must be a list of axes: {e}"))))
        .transpose()?;
    let (columns, list) = ridelab_analysis::sweep::expand(variants, sweep, MAX_VARIANTS).map_err(|e| match e {
        SweepError::Field { path, rule } => field(&path, rule),
        e @ SweepError::TooMany { path, .. } => field(path, e.to_string()),
    })?;
    Ok(serde_json::json!({"columns": columns, "variants": list}).to_string())
}

/// The thread pool of a call: `workers` threads (None: one per core; 0 is refused).
fn pool(workers: Option<usize>) -> PyResult<rayon::ThreadPool> {
    if workers == Some(0) {
        return Err(field("workers", "must be at least 1 (or None: one per core)"));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(workers.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// A Monte Carlo spec (the API's RobustSpec: samples, seed, uncertain, modes) from JSON.
fn robust_spec(spec: &str) -> PyResult<ridelab_analysis::robust::RobustSpec> {
    serde_json::from_str(spec).map_err(|e| field("spec", format!("is not a Monte Carlo spec: {e}")))
}

/// Samples `start..end` of a Monte Carlo study over the base, run on this thread in ensemble
/// lanes with the GIL released (a chunk of a study; each sample is drawn from its own index).
/// JSON: per sample, per mode, {"Ok": metrics in METRIC_NAMES order} or {"Err": why}.
/// `dry_run` validates the spec and the samples' draws and runs nothing ("[]").
#[pyfunction]
#[pyo3(signature = (source, spec, start, end, dry_run = false))]
#[allow(clippy::too_many_arguments)]
fn robust_samples(py: Python<'_>, source: &str, spec: &str, start: u64, end: u64, dry_run: bool) -> PyResult<String> {
    let base = resolve(source)?;
    let spec = robust_spec(spec)?;
    let (_, modes) = ridelab_analysis::robust::check(&base, &spec).map_err(invalid)?;
    if start > end || end > spec.samples as u64 {
        return Err(field("end", format!("must satisfy start <= end <= samples ({})", spec.samples)));
    }
    let scenarios = ridelab_analysis::robust::sample_scenarios(&base, &spec, start..end).map_err(invalid)?;
    if dry_run {
        return Ok("[]".into());
    }
    // A chunk runs on this thread (Ray gives each task its CPU).
    let one = pool(Some(1))?;
    let results = py.allow_threads(|| one.install(|| ridelab_analysis::robust::run_samples(&scenarios, &modes)));
    Ok(serde_json::to_string(&results).expect("results serialize"))
}

/// A Monte Carlo study's report from all its samples' results (robust_samples' lists joined
/// in sample order), as the API's `POST /api/robustness` gives it (JSON).
#[pyfunction]
#[pyo3(signature = (source, spec, results))]
fn robust_summary(source: &str, spec: &str, results: &str) -> PyResult<String> {
    let base = resolve(source)?;
    let spec = robust_spec(spec)?;
    let results: Vec<ridelab_analysis::robust::Sample> =
        serde_json::from_str(results).map_err(|e| field("results", format!("are not sample results: {e}")))?;
    let report = ridelab_analysis::robust::summarise(&base, &spec, &results).map_err(invalid)?;
    Ok(serde_json::to_string(&report).expect("report serializes"))
}

/// A whole Monte Carlo study here, in parallel in Rust with the GIL released (`workers`
/// threads; None: one per core). The report as JSON.
/// `progress(done, total)` hears of the samples done; Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (source, spec, workers, progress = None))]
fn robust(
    py: Python<'_>,
    source: &str,
    spec: &str,
    workers: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let base = resolve(source)?;
    let spec = robust_spec(spec)?;
    let pool = pool(workers)?;
    let (cancel, done, total) = (AtomicBool::new(false), AtomicUsize::new(0), AtomicUsize::new(spec.samples));
    let report = interruptible(py, progress.as_ref(), &cancel, &done, &total, || {
        pool.install(|| {
            ridelab_analysis::robust::study_cancellable(
                &base,
                &spec,
                &|d, t| {
                    // Workers report out of order: progress only grows.
                    done.fetch_max(d, Ordering::Relaxed);
                    total.store(t, Ordering::Relaxed);
                },
                Some(&cancel),
            )
        })
    })?
    .map_err(invalid)?
    .ok_or_else(|| PyRuntimeError::new_err("the study was cancelled"))?;
    Ok(serde_json::to_string(&report).expect("report serializes"))
}

/// A tuning error as the Python exception: the spec's fields as ScenarioError, a failed
/// reference run as RunError.
fn tune_error(e: ridelab_tune::TuneError) -> PyErr {
    match e {
        ridelab_tune::TuneError::Invalid(e) => invalid(e),
        e => RunError_::new_err(e.to_string()),
    }
}

/// A tuning spec (the API's `POST /api/tunings` body, TuneSpec) from JSON, checked.
fn tuning(spec: &str) -> PyResult<ridelab_tune::Problem> {
    let spec: ridelab_tune::TuneSpec =
        serde_json::from_str(spec).map_err(|e| field("spec", format!("is not a tuning spec: {e}")))?;
    ridelab_tune::prepare(&spec).map_err(tune_error)
}

/// The number of scalarisations (search directions) a tuning spec has.
#[pyfunction]
fn tune_directions(spec: &str) -> PyResult<usize> {
    Ok(tuning(spec)?.directions())
}

/// Run a tuning here, in parallel in Rust with the GIL released (`workers` threads; None: one
/// per core), over all its scalarisations or only `directions` (an island of a split tuning,
/// with their share of the budget; see ridelab_tune::Problem::split). The result as JSON.
/// `progress(done, total)` hears of the evaluations made of those planned; Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (spec, directions, workers, progress = None))]
fn tune(
    py: Python<'_>,
    spec: &str,
    directions: Option<Vec<usize>>,
    workers: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let mut problem = tuning(spec)?;
    if let Some(which) = directions {
        problem = problem.split(&which).map_err(tune_error)?;
    }
    let pool = pool(workers)?;
    let (cancel, done, total) =
        (AtomicBool::new(false), AtomicUsize::new(0), AtomicUsize::new(problem.planned_evaluations()));
    let result = interruptible(py, progress.as_ref(), &cancel, &done, &total, || {
        pool.install(|| {
            ridelab_tune::tune(
                &problem,
                &|p| {
                    done.fetch_max(p.evaluations, Ordering::Relaxed);
                    total.store(p.planned, Ordering::Relaxed);
                },
                Some(&cancel),
            )
        })
    })?
    .map_err(tune_error)?;
    Ok(serde_json::to_string(&result).expect("result serializes"))
}

/// The islands' results of a split tuning as one (ridelab_tune::merge), JSON in and out.
#[pyfunction]
fn tune_merge(results: &str) -> PyResult<String> {
    let parts: Vec<ridelab_tune::TuneResult> =
        serde_json::from_str(results).map_err(|e| field("results", format!("are not tuning results: {e}")))?;
    let merged = ridelab_tune::merge(parts).map_err(tune_error)?;
    Ok(serde_json::to_string(&merged).expect("result serializes"))
}

/// A sample as a Python dict (the core's [`Sample`] fields, SI).
fn sample_dict<'py>(py: Python<'py>, s: &ridelab_model::sim::Sample) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    let serde_json::Value::Object(m) = serde_json::to_value(s).expect("a sample serializes") else {
        unreachable!("a sample is an object")
    };
    for (k, v) in m {
        d.set_item(k, v.as_f64().unwrap_or(f64::NAN))?;
    }
    Ok(d)
}

/// The stepping plant ([`ridelab_model::sim::Stepper`]): a scenario's machine advanced one
/// controller sample at a time, its valve commanded by Python (`mode` "external") or by a
/// built-in mode. `ridelab.Plant` wraps it.
#[pyclass(unsendable)]
struct Plant {
    stepper: Option<ridelab_model::sim::Stepper>,
    scenario: Scenario,
    mode: Option<Mode>,
    stepped: u64,
}

fn step_error(e: ridelab_model::sim::StepError) -> PyErr {
    use ridelab_model::sim::StepError;
    match e {
        StepError::BadCommand { .. } => field("command", e.to_string()),
        StepError::Ended { .. } => PyRuntimeError::new_err(e.to_string()),
        StepError::Run(e) => RunError_::new_err(e.to_string()),
    }
}

#[pymethods]
impl Plant {
    /// `source` as `run`'s; `mode`: "external" (None) or a built-in mode's name; `series`:
    /// keep the output series for the report.
    #[new]
    #[pyo3(signature = (source, mode, series))]
    fn new(py: Python<'_>, source: &str, mode: Option<String>, series: bool) -> PyResult<Plant> {
        use ridelab_model::sim::{Commander, Stepper};
        let scenario = resolve(source)?;
        let mode = match mode.as_deref() {
            None | Some("external") => None,
            Some(name) => Some(
                Mode::parse_list(name)
                    .map_err(|e| field("mode", e))?
                    .pop()
                    .ok_or_else(|| field("mode", "must be `external` or a mode's name"))?,
            ),
        };
        let commander = mode.map_or(Commander::External, Commander::Builtin);
        let s = scenario.clone();
        let stepper =
            py.allow_threads(|| Stepper::new(&s, commander, series)).map_err(|e| RunError_::new_err(e.to_string()))?;
        Ok(Plant { stepper: Some(stepper), scenario, mode, stepped: 0 })
    }

    /// What the controller measures now (a dict, SI), or None once the run has ended.
    fn sample<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, pyo3::types::PyDict>>> {
        match self.stepper.as_ref().and_then(|s| s.sample()) {
            Some(s) => Ok(Some(sample_dict(py, &s)?)),
            None => Ok(None),
        }
    }

    /// Hold `command` (V) over one sample period: the next sample, or None at the run's end.
    fn step<'py>(&mut self, py: Python<'py>, command: f64) -> PyResult<Option<Bound<'py, pyo3::types::PyDict>>> {
        let st = self.stepper.as_mut().expect("a plant has its stepper");
        let next = st.step(command).map_err(step_error)?;
        self.stepped += 1;
        match next {
            Some(s) => Ok(Some(sample_dict(py, &s)?)),
            None => Ok(None),
        }
    }

    /// Step to the end with `controller(sample) -> command` deciding each command; Ctrl-C
    /// (a KeyboardInterrupt) is heard between samples.
    fn run(&mut self, py: Python<'_>, controller: Bound<'_, PyAny>) -> PyResult<()> {
        let st = self.stepper.as_mut().expect("a plant has its stepper");
        let mut sample = st.sample();
        let mut n = 0u64;
        while let Some(s) = sample {
            let command: f64 = controller.call1((sample_dict(py, &s)?,))?.extract()?;
            sample = st.step(command).map_err(step_error)?;
            self.stepped += 1;
            n += 1;
            if n % 256 == 0 {
                py.check_signals()?;
            }
        }
        Ok(())
    }

    /// Samples stepped, the samples of the whole run, the sample time (s), the command limit
    /// (V), whether the run has ended.
    #[getter]
    fn stepped(&self) -> u64 {
        self.stepped
    }
    #[getter]
    fn samples(&self) -> u64 {
        self.stepper.as_ref().map_or(0, |s| s.samples())
    }
    #[getter]
    fn sample_time(&self) -> f64 {
        self.stepper.as_ref().map_or(0.0, |s| s.sample_time())
    }
    #[getter]
    fn command_limit(&self) -> f64 {
        self.stepper.as_ref().map_or(0.0, |s| s.command_limit())
    }
    #[getter]
    fn ended(&self) -> bool {
        self.stepper.as_ref().is_none_or(|s| s.ended())
    }

    /// The run's report once it has ended: as `run`'s (JSON without the series, and the
    /// series' columns), its one result under the mode's name, or "external".
    fn report<'py>(&self, py: Python<'py>) -> PyResult<(String, Vec<Column<'py>>)> {
        let st = self.stepper.as_ref().expect("a plant has its stepper");
        let run = match st.result() {
            Some(Ok(run)) => run,
            Some(Err(e)) => return Err(RunError_::new_err(e.to_string())),
            None => return Err(PyRuntimeError::new_err("the run has not ended: step it to its end first")),
        };
        let name = self.mode.map_or("external", |m| m.name());
        let mut columns = Vec::new();
        for (col, values) in run.series.columns() {
            if values.is_empty() {
                continue;
            }
            let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            columns.push((name.to_string(), col.to_string(), PyBytes::new(py, &bytes)));
        }
        let report = serde_json::json!({
            "model_version": ridelab_model::MODEL_VERSION,
            "scenario": self.scenario,
            "units": ridelab_model::series::UNITS.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect::<BTreeMap<_, _>>(),
            "results": {name: {"metrics": run.metrics}},
            "warnings": ridelab_model::plausible::warnings(&self.scenario),
        });
        Ok((report.to_string(), columns))
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError_>())?;
    m.add("RunError", m.py().get_type::<RunError_>())?;
    m.add_function(wrap_pyfunction!(model_version, m)?)?;
    m.add_function(wrap_pyfunction!(presets_json, m)?)?;
    m.add_function(wrap_pyfunction!(tunables_json, m)?)?;
    m.add_function(wrap_pyfunction!(modes_json, m)?)?;
    m.add_function(wrap_pyfunction!(default_modes_json, m)?)?;
    m.add_function(wrap_pyfunction!(metrics_json, m)?)?;
    m.add("ENSEMBLE_LANES", ridelab_model::sim::ENSEMBLE_LANES)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    m.add_function(wrap_pyfunction!(expand, m)?)?;
    m.add_function(wrap_pyfunction!(robust_samples, m)?)?;
    m.add_function(wrap_pyfunction!(robust_summary, m)?)?;
    m.add_function(wrap_pyfunction!(robust, m)?)?;
    m.add_function(wrap_pyfunction!(tune_directions, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    m.add_function(wrap_pyfunction!(tune_merge, m)?)?;
    m.add_class::<Plant>()?;
    Ok(())
}
