//! Batch execution: variants run in parallel on a rayon pool (one thread per core by
//! default) off the async runtime's threads, results written to SQLite as they finish,
//! progress published on a watch channel (for GET and server-sent events).

use crate::db::{now, Db};
use rayon::prelude::*;
use ridelab_core::{Mode, Scenario};
use rusqlite::params;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Where a batch (or a calibration) is in its life; stored as its snake_case name.
#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Queued,
    Running,
    Done,
    Cancelled,
    /// Cut off by a stop of the server.
    Interrupted,
    Failed,
}

impl Status {
    pub const fn name(self) -> &'static str {
        match self {
            Status::Queued => "queued",
            Status::Running => "running",
            Status::Done => "done",
            Status::Cancelled => "cancelled",
            Status::Interrupted => "interrupted",
            Status::Failed => "failed",
        }
    }

    /// The stored name back (an unknown one reads as failed).
    pub fn parse(s: &str) -> Status {
        [Status::Queued, Status::Running, Status::Done, Status::Cancelled, Status::Interrupted, Status::Failed]
            .into_iter()
            .find(|st| st.name() == s)
            .unwrap_or(Status::Failed)
    }

    pub const fn finished(self) -> bool {
        !matches!(self, Status::Queued | Status::Running)
    }
}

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

/// One variant to run: its overrides and the resolved scenario.
pub struct Variant {
    pub overrides: BTreeMap<String, serde_json::Value>,
    pub scenario: Scenario,
}

/// A batch waiting for the dispatcher.
type Job = (i64, Vec<Variant>, Vec<Mode>, Arc<Active>);

struct Active {
    done: AtomicUsize,
    cancel: AtomicBool,
    tx: tokio::sync::watch::Sender<Progress>,
    seconds: f64,
}

pub struct BatchManager {
    db: Db,
    pool: rayon::ThreadPool,
    active: Mutex<HashMap<i64, Arc<Active>>>,
    queued_seconds: Mutex<f64>,
    /// The dispatcher's queue (None: its thread could not be started).
    dispatcher: std::sync::OnceLock<Option<Mutex<std::sync::mpsc::Sender<Job>>>>,
}

impl BatchManager {
    pub fn new(db: Db, workers: usize) -> BatchManager {
        let n = if workers == 0 { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2) } else { workers };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .thread_name(|i| format!("ridelab-batch-{i}"))
            .build()
            .expect("batch thread pool");
        BatchManager {
            db,
            pool,
            active: Mutex::new(HashMap::new()),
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
        let a = self.active.lock().unwrap().get(&id).cloned()?;
        let p = a.tx.borrow().clone();
        Some(Progress { done: a.done.load(Ordering::Relaxed), ..p })
    }

    pub fn subscribe(&self, id: i64) -> Option<tokio::sync::watch::Receiver<Progress>> {
        self.active.lock().unwrap().get(&id).map(|a| a.tx.subscribe())
    }

    /// Ask an active batch to stop; false if it is not active.
    pub fn cancel(&self, id: i64) -> bool {
        match self.active.lock().unwrap().get(&id) {
            Some(a) => {
                a.cancel.store(true, Ordering::Relaxed);
                true
            }
            None => false,
        }
    }

    /// Run a stored (queued) batch in the background: batches queue, first in first out, for
    /// one dispatcher thread that runs each on the worker pool (no thread per batch). If that
    /// thread cannot be started the batch is marked failed, never left queued.
    pub fn start(self: &Arc<Self>, id: i64, variants: Vec<Variant>, modes: Vec<Mode>, seconds: f64) {
        let total = variants.len() * modes.len();
        let (tx, _) = tokio::sync::watch::channel(Progress { id, status: Status::Queued, done: 0, total });
        let active = Arc::new(Active { done: AtomicUsize::new(0), cancel: AtomicBool::new(false), tx, seconds });
        self.active.lock().unwrap().insert(id, active.clone());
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
        let _ = self.db.with(move |c| {
            Ok(c.execute("UPDATE batches SET status = 'failed', finished_at = ?2 WHERE id = ?1", params![id, now()])?)
        });
        self.release(active.seconds);
        self.active.lock().unwrap().remove(&id);
        active.tx.send_modify(|p| p.status = Status::Failed);
    }

    fn execute(&self, id: i64, variants: Vec<Variant>, modes: Vec<Mode>, active: Arc<Active>) {
        let total = variants.len() * modes.len();
        let set_status = |status: Status| {
            let done = active.done.load(Ordering::Relaxed);
            active.tx.send_replace(Progress { id, status, done, total });
        };
        let _ =
            self.db.with(move |c| Ok(c.execute("UPDATE batches SET status = 'running' WHERE id = ?1", params![id])?));
        set_status(Status::Running);
        let failed = Arc::new(AtomicBool::new(false));
        self.pool.install(|| {
            variants.par_iter().enumerate().for_each(|(i, v)| {
                let ov = serde_json::to_string(&v.overrides).unwrap_or_default();
                for mode in &modes {
                    if active.cancel.load(Ordering::Relaxed) {
                        return;
                    }
                    let (metrics, error) = match ridelab_core::sim::run_with(&v.scenario, *mode, false) {
                        Ok(r) => (Some(serde_json::to_string(&r.metrics).unwrap_or_default()), None),
                        Err(e) => (None, Some(e.to_string())),
                    };
                    let ov = ov.clone();
                    // Queued without waiting: the database thread stores results in order,
                    // before the final status update sent below.
                    let failed = failed.clone();
                    let (i, mode_name) = (i as i64, mode.name());
                    self.db.submit(move |c| {
                        let res = c
                            .prepare_cached(
                                "INSERT INTO batch_results (batch_id, variant, mode, overrides, metrics, error)
                                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                            )
                            .and_then(|mut st| st.execute(params![id, i, mode_name, ov, metrics, error]));
                        if let Err(e) = res {
                            tracing::error!(batch = id, error = %e, "storing a batch result failed");
                            failed.store(true, Ordering::Relaxed);
                        }
                    });
                    let done = active.done.fetch_add(1, Ordering::Relaxed) + 1;
                    active.tx.send_modify(|p| {
                        p.done = done;
                    });
                }
            })
        });
        // Wait for the queued inserts: a round trip behind them on the database thread.
        let _ = self.db.with(|_| Ok(()));
        let done = active.done.load(Ordering::Relaxed);
        let status = if failed.load(Ordering::Relaxed) {
            Status::Failed
        } else if active.cancel.load(Ordering::Relaxed) && done < total {
            Status::Cancelled
        } else {
            Status::Done
        };
        let _ = self.db.with(move |c| {
            Ok(c.execute(
                "UPDATE batches SET status = ?2, done = ?3, finished_at = ?4 WHERE id = ?1",
                params![id, status.name(), done as i64, now()],
            )?)
        });
        self.release(active.seconds);
        self.active.lock().unwrap().remove(&id);
        set_status(status);
        tracing::info!(batch = id, status = status.name(), done, total, "batch finished");
    }
}
