//! Batch execution: variants run in parallel on a rayon pool (one thread per core by
//! default) off the async runtime's threads, results written to SQLite as they finish,
//! progress published on a watch channel (for GET and server-sent events).

use crate::db::batches as store;
use crate::db::Db;
pub use crate::db::Status;
use rayon::prelude::*;
use ridelab_core::{Mode, Scenario};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Progress of one batch.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Progress {
    pub id: i64,
    pub status: Status,
    /// Variant × mode runs finished.
    pub done: usize,
    pub total: usize,
}

impl Progress {
    pub fn finished(&self) -> bool {
        self.status.finished()
    }
}

impl crate::routes::JobProgress for Progress {
    fn finished(&self) -> bool {
        Progress::finished(self)
    }
}

/// One variant to run: its overrides and the resolved scenario.
pub struct Variant {
    pub overrides: BTreeMap<String, serde_json::Value>,
    pub scenario: Scenario,
}

/// What a running batch keeps beside its progress: runs done, its reservation.
struct Counts {
    done: AtomicUsize,
    seconds: f64,
}

type Active = crate::jobs::Job<Progress, Counts>;

/// A batch waiting for the dispatcher.
type Job = (i64, Vec<Variant>, Vec<Mode>, Arc<Active>);

pub struct BatchManager {
    db: Db,
    pool: rayon::ThreadPool,
    active: crate::jobs::Jobs<Progress, Counts>,
    queued_seconds: Mutex<f64>,
    /// The dispatcher's queue (None: its thread could not be started).
    dispatcher: std::sync::OnceLock<Option<Mutex<std::sync::mpsc::Sender<Job>>>>,
}

impl BatchManager {
    pub fn new(db: Db, workers: usize) -> BatchManager {
        let n = crate::state::workers_or_cores(workers);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .thread_name(|i| format!("ridelab-batch-{i}"))
            .build()
            .expect("batch thread pool");
        BatchManager {
            db,
            pool,
            active: Default::default(),
            queued_seconds: Mutex::new(0.0),
            dispatcher: std::sync::OnceLock::new(),
        }
    }

    pub fn workers(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Reserve `seconds` of simulated work against `limit`; false if it does not fit.
    pub fn reserve(&self, seconds: f64, limit: f64) -> bool {
        let mut q = self.queued_seconds.lock().unwrap();
        if *q + seconds > limit {
            return false;
        }
        *q += seconds;
        true
    }

    /// Give back `seconds` reserved with [`BatchManager::reserve`].
    pub fn release(&self, seconds: f64) {
        let mut q = self.queued_seconds.lock().unwrap();
        *q = (*q - seconds).max(0.0);
    }

    /// Live progress of an active batch.
    pub fn progress(&self, id: i64) -> Option<Progress> {
        let a = self.active.get(id)?;
        let p = a.tx.borrow().clone();
        Some(Progress { done: a.extra.done.load(Ordering::Relaxed), ..p })
    }

    pub fn subscribe(&self, id: i64) -> Option<tokio::sync::watch::Receiver<Progress>> {
        self.active.subscribe(id)
    }

    /// Ask an active batch to stop; false if it is not active.
    pub fn cancel(&self, id: i64) -> bool {
        self.active.cancel(id)
    }

    /// Run a stored (queued) batch in the background: batches queue, first in first out, for
    /// one dispatcher thread that runs each on the worker pool (no thread per batch). If that
    /// thread cannot be started the batch is marked failed, never left queued.
    pub fn start(self: &Arc<Self>, id: i64, variants: Vec<Variant>, modes: Vec<Mode>, seconds: f64) {
        let total = variants.len() * modes.len();
        let first = Progress { id, status: Status::Queued, done: 0, total };
        let active = self.active.insert(id, first, Counts { done: AtomicUsize::new(0), seconds });
        let queue = self.dispatcher.get_or_init(|| {
            let (jobs, rx) = std::sync::mpsc::channel::<Job>();
            let me = Arc::downgrade(self);
            let spawned = std::thread::Builder::new().name("ridelab-batches".into()).spawn(move || {
                for (id, variants, modes, active) in rx {
                    match me.upgrade() {
                        Some(m) => m.execute(id, variants, modes, active),
                        None => return,
                    }
                }
            });
            match spawned {
                Ok(_) => Some(Mutex::new(jobs)),
                Err(e) => {
                    tracing::error!(error = %e, "the batch dispatcher thread could not be started");
                    None
                }
            }
        });
        let sent =
            queue.as_ref().is_some_and(|q| q.lock().unwrap().send((id, variants, modes, active.clone())).is_ok());
        if !sent {
            self.fail(id, &active);
        }
    }

    /// Mark a batch that could not be started as failed and release its reservation.
    fn fail(&self, id: i64, active: &Active) {
        let _ = self.db.with(move |c| store::finish(c, id, Status::Failed, 0));
        self.release(active.extra.seconds);
        self.active.remove(id);
        active.tx.send_modify(|p| p.status = Status::Failed);
    }

    fn execute(&self, id: i64, variants: Vec<Variant>, modes: Vec<Mode>, active: Arc<Active>) {
        let total = variants.len() * modes.len();
        let set_status = |status: Status| {
            let done = active.extra.done.load(Ordering::Relaxed);
            active.tx.send_replace(Progress { id, status, done, total });
        };
        let _ = self.db.with(move |c| store::set_running(c, id));
        set_status(Status::Running);
        let failed = Arc::new(AtomicBool::new(false));
        self.pool.install(|| {
            // Variants run in ensembles of four lanes (bit for bit their single runs; see
            // ridelab_core::sim::run_ensemble), the chunks spread over the pool.
            let lanes = ridelab_core::sim::ENSEMBLE_LANES;
            variants.par_chunks(lanes).enumerate().for_each(|(k, chunk)| {
                let scenarios: Vec<&ridelab_core::Scenario> = chunk.iter().map(|v| &v.scenario).collect();
                let overrides: Vec<String> =
                    chunk.iter().map(|v| serde_json::to_string(&v.overrides).unwrap_or_default()).collect();
                for mode in &modes {
                    if active.cancelled() {
                        return;
                    }
                    // A panic in one run is its chunk's error, not the batch's end.
                    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        ridelab_core::sim::run_ensemble(&scenarios, *mode, None)
                    }));
                    let results: Vec<(Option<String>, Option<String>)> = match outcome {
                        Ok(runs) => runs
                            .into_iter()
                            .map(|r| match r {
                                Ok(r) => (Some(serde_json::to_string(&r.metrics).unwrap_or_default()), None),
                                Err(e) => (None, Some(e.to_string())),
                            })
                            .collect(),
                        Err(_) => {
                            vec![(None, Some("the run panicked (an internal error)".to_string())); chunk.len()]
                        }
                    };
                    let n = results.len();
                    // Queued without waiting: the database thread stores results in order,
                    // before the final status update sent below.
                    let failed = failed.clone();
                    let overrides = overrides.clone();
                    let mode_name = mode.name();
                    self.db.submit(move |c| {
                        for (j, ((metrics, error), ov)) in results.iter().zip(&overrides).enumerate() {
                            let i = (k * lanes + j) as i64;
                            let res =
                                store::insert_result(c, id, i, mode_name, ov, metrics.as_deref(), error.as_deref());
                            if let Err(e) = res {
                                tracing::error!(batch = id, error = %e, "storing a batch result failed");
                                failed.store(true, Ordering::Relaxed);
                            }
                        }
                    });
                    let done = active.extra.done.fetch_add(n, Ordering::Relaxed) + n;
                    active.tx.send_modify(|p| {
                        p.done = done;
                    });
                }
            })
        });
        // Wait for the queued inserts: a round trip behind them on the database thread.
        let _ = self.db.with(|_| Ok::<_, crate::db::StoreError>(()));
        let done = active.extra.done.load(Ordering::Relaxed);
        let status = if failed.load(Ordering::Relaxed) {
            Status::Failed
        } else if active.cancelled() && done < total {
            Status::Cancelled
        } else {
            Status::Done
        };
        let _ = self.db.with(move |c| store::finish(c, id, status, done));
        self.release(active.extra.seconds);
        self.active.remove(id);
        set_status(status);
        tracing::info!(batch = id, status = status.name(), done, total, "batch finished");
    }
}

// ---- Variants: explicit lists and full-factorial sweeps -----------------------------------

/// Values of one swept path: a list, or a range of `steps` evenly spaced values.
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepAxis {
    /// Dotted path, e.g. `arc.filter_gain`.
    pub path: String,
    #[serde(default)]
    pub values: Option<Vec<Value>>,
    #[serde(default)]
    pub range: Option<SweepRange>,
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepRange {
    pub start: f64,
    pub stop: f64,
    /// Number of values, ≥ 2 (start and stop included).
    pub steps: usize,
    /// Space the values logarithmically (start, stop > 0).
    #[serde(default)]
    pub log: bool,
}

/// Why a batch's variants could not be built (converted to a 422 at the API's edge).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{path}: {rule}")]
    Field { path: String, rule: String },
    #[error("{what} variants exceed this server's limit of {max}")]
    TooMany { path: &'static str, what: String, max: usize },
}

impl SweepError {
    fn field(path: impl Into<String>, rule: impl Into<String>) -> SweepError {
        SweepError::Field { path: path.into(), rule: rule.into() }
    }
}

fn axis_values(i: usize, a: &SweepAxis) -> Result<Vec<Value>, SweepError> {
    let at = |f: &str| format!("sweep[{i}].{f}");
    match (&a.values, &a.range) {
        (Some(v), None) if !v.is_empty() => Ok(v.clone()),
        (Some(_), None) => Err(SweepError::field(at("values"), "must not be empty")),
        (None, Some(r)) => {
            if r.steps < 2 {
                return Err(SweepError::field(at("range.steps"), "must be >= 2"));
            }
            if !r.start.is_finite() || !r.stop.is_finite() {
                return Err(SweepError::field(at("range"), "start and stop must be finite"));
            }
            if r.log && (r.start <= 0.0 || r.stop <= 0.0) {
                return Err(SweepError::field(at("range"), "a log range needs start and stop > 0"));
            }
            Ok((0..r.steps)
                .map(|k| {
                    let f = k as f64 / (r.steps - 1) as f64;
                    let v = if k == 0 {
                        r.start
                    } else if k + 1 == r.steps {
                        r.stop
                    } else if r.log {
                        (r.start.ln() + f * (r.stop / r.start).ln()).exp()
                    } else {
                        r.start + f * (r.stop - r.start)
                    };
                    json!(v)
                })
                .collect())
        }
        _ => Err(SweepError::field(format!("sweep[{i}]"), "give exactly one of `values` or `range`")),
    }
}

/// One variant's overrides: dotted path → value.
pub type Overrides = BTreeMap<String, Value>;

/// A batch's variants as override maps, and the swept (or overridden) paths as columns:
/// explicit `variants`, or the full factorial of `sweep`'s axes (its size checked, with
/// checked arithmetic, before anything is expanded), or one variant with no overrides.
/// At most `max` variants.
pub fn expand(
    variants: Option<Vec<Overrides>>,
    sweep: Option<Vec<SweepAxis>>,
    max: usize,
) -> Result<(Vec<String>, Vec<Overrides>), SweepError> {
    Ok(match (variants, sweep) {
        (Some(_), Some(_)) => return Err(SweepError::field("", "give `variants` or `sweep`, not both")),
        (Some(v), None) => {
            if v.len() > max {
                return Err(SweepError::TooMany { path: "variants", what: v.len().to_string(), max });
            }
            let mut cols: Vec<String> = v.iter().flat_map(|m| m.keys().cloned()).collect();
            cols.sort();
            cols.dedup();
            (cols, v)
        }
        (None, Some(axes)) => {
            if axes.is_empty() {
                return Err(SweepError::field("sweep", "needs at least one axis"));
            }
            // The full factorial's size is checked, with checked arithmetic, before any axis
            // is expanded: a huge `steps` must cost nothing but its 422.
            let count = axes
                .iter()
                .map(|a| match (&a.values, &a.range) {
                    (Some(v), None) => v.len(),
                    (None, Some(r)) => r.steps,
                    _ => 1,
                })
                .try_fold(1usize, |acc, n| acc.checked_mul(n));
            if count.is_none_or(|c| c > max) {
                let what = count.map_or_else(|| "more than 2^64".to_string(), |c| c.to_string());
                return Err(SweepError::TooMany { path: "sweep", what, max });
            }
            let mut values = Vec::new();
            for (i, a) in axes.iter().enumerate() {
                values.push(axis_values(i, a)?);
            }
            let mut list = vec![BTreeMap::new()];
            for (a, vals) in axes.iter().zip(&values) {
                let mut next = Vec::with_capacity(list.len() * vals.len());
                for prev in &list {
                    for v in vals {
                        let mut m: BTreeMap<String, Value> = prev.clone();
                        m.insert(a.path.clone(), v.clone());
                        next.push(m);
                    }
                }
                list = next;
            }
            (axes.iter().map(|a| a.path.clone()).collect(), list)
        }
        (None, None) => (Vec::new(), vec![BTreeMap::new()]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(path: &str, values: Option<Vec<Value>>, range: Option<SweepRange>) -> SweepAxis {
        SweepAxis { path: path.into(), values, range }
    }

    #[test]
    fn a_sweep_expands_to_its_full_factorial_in_axis_order() {
        let log = SweepRange { start: 1e-8, stop: 1e-6, steps: 3, log: true };
        let axes = vec![
            axis("arc.filter_gain", None, Some(log)),
            axis("arc.period", Some(vec![json!(0.1), json!(1.0)]), None),
        ];
        let (cols, list) = expand(None, Some(axes), 100).unwrap();
        assert_eq!(cols, ["arc.filter_gain", "arc.period"]);
        assert_eq!(list.len(), 6);
        // The last axis varies fastest; the log range keeps its ends exact, its middle geometric.
        assert_eq!(list[0]["arc.filter_gain"], json!(1e-8));
        assert_eq!(list[1]["arc.period"], json!(1.0));
        let mid = list[2]["arc.filter_gain"].as_f64().unwrap();
        approx::assert_relative_eq!(mid, 1e-7, max_relative = 1e-12);
        assert_eq!(list[5]["arc.filter_gain"], json!(1e-6));
        // Explicit variants: their paths are the columns; none at all is one plain variant.
        let v = vec![BTreeMap::from([("road.speed".to_string(), json!(2.0))]), BTreeMap::new()];
        assert_eq!(expand(Some(v), None, 100).unwrap().0, ["road.speed"]);
        assert_eq!(expand(None, None, 100).unwrap().1, vec![BTreeMap::new()]);
    }

    #[test]
    fn a_sweep_too_large_is_refused_before_it_is_expanded() {
        let huge = |steps| axis("arc.kp", None, Some(SweepRange { start: 0.0, stop: 1.0, steps, log: false }));
        let e = expand(None, Some(vec![huge(usize::MAX), huge(usize::MAX)]), 20_000).unwrap_err();
        assert!(matches!(&e, SweepError::TooMany { what, .. } if what == "more than 2^64"), "{e}");
        assert!(matches!(expand(None, Some(vec![huge(1)]), 10).unwrap_err(), SweepError::Field { .. }));
        assert!(matches!(expand(Some(vec![]), Some(vec![]), 10).unwrap_err(), SweepError::Field { .. }));
    }
}
