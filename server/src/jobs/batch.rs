//! Batch execution: variants run in parallel on a rayon pool (one thread per core by
//! default) off the async runtime's threads, results written to SQLite as they finish,
//! progress published on a watch channel (for GET and server-sent events).

use crate::db::batches as store;
use crate::db::Db;
pub use crate::db::Status;
use crate::jobs::budget::Booking;
use ridelab_model::{Mode, Scenario};
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicUsize, Ordering};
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

impl crate::jobs::registry::JobProgress for Progress {
    fn finished(&self) -> bool {
        Progress::finished(self)
    }
    fn status(&self) -> Status {
        self.status
    }
    fn done(&self) -> u64 {
        self.done as u64
    }
}

/// One variant to run: its overrides and the resolved scenario.
pub struct Variant {
    pub overrides: BTreeMap<String, serde_json::Value>,
    pub scenario: Scenario,
}

/// What a running batch keeps beside its progress: runs done, its reservation, and whether it
/// has begun or ended (`QUEUED`, `STARTED`, `ENDED`): whoever moves it off `QUEUED` first
/// owns its end, so a queued batch cancelled ends at once and the dispatcher skips it.
struct Counts {
    done: AtomicUsize,
    /// Its budget, given back (dropped) when it ends.
    booking: Mutex<Option<Booking>>,
    /// Its variants and modes until it starts (a batch cancelled while queued drops them at
    /// once, not when the dispatcher reaches it).
    work: Mutex<Option<(Vec<Variant>, Vec<Mode>)>>,
    stage: AtomicU8,
}

const QUEUED: u8 = 0;
const STARTED: u8 = 1;
const ENDED: u8 = 2;

type Active = crate::jobs::registry::Job<Progress, Counts>;

/// A batch waiting for the dispatcher.
type Job = (i64, Arc<Active>);

pub struct BatchManager {
    db: Db,
    pool: rayon::ThreadPool,
    active: crate::jobs::registry::Jobs<Progress, Counts>,
    /// The dispatcher's queue (None: its thread could not be started).
    dispatcher: std::sync::OnceLock<Option<Mutex<std::sync::mpsc::Sender<Job>>>>,
    /// Set when the server stops: batches cut off end `interrupted`, not `cancelled`.
    stopping: AtomicBool,
}

impl BatchManager {
    pub fn new(db: Db, workers: usize) -> BatchManager {
        let n = crate::config::workers_or_cores(workers);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .thread_name(|i| format!("ridelab-batch-{i}"))
            .build()
            .expect("batch thread pool");
        BatchManager {
            db,
            pool,
            active: Default::default(),
            dispatcher: std::sync::OnceLock::new(),
            stopping: AtomicBool::new(false),
        }
    }

    pub fn workers(&self) -> usize {
        self.pool.current_num_threads()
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

    /// Ask an active batch to stop; false if it is not active. One still queued ends now,
    /// `cancelled` with nothing done, and gives its budget back at once (it would otherwise
    /// hold it until every batch ahead of it had run).
    pub fn cancel(&self, id: i64) -> bool {
        let Some(active) = self.active.get(id) else { return false };
        active.cancel.store(true, Ordering::Relaxed);
        if active.extra.stage.compare_exchange(QUEUED, ENDED, Ordering::AcqRel, Ordering::Acquire).is_ok() {
            drop(active.extra.work.lock().unwrap().take());
            let status = self.cut_off();
            let _ = self.db.with(move |c| store::finish(c, id, status, 0));
            drop(active.extra.booking.lock().unwrap().take());
            self.active.remove(id);
            active.tx.send_modify(|p| p.status = status);
        }
        true
    }

    /// The server stops: every batch, queued or running, ends now as `interrupted` (a running
    /// one after the runs in hand; the rows it stored are kept and counted).
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::Release);
        for id in self.active.ids() {
            self.cancel(id);
        }
    }

    /// Whether every job has stored its end (after [`Self::stop`], the server may exit).
    pub fn idle(&self) -> bool {
        self.active.is_empty()
    }

    /// How a batch stopped before its end ends: `interrupted` when the server stops.
    fn cut_off(&self) -> Status {
        if self.stopping.load(Ordering::Acquire) {
            Status::Interrupted
        } else {
            Status::Cancelled
        }
    }

    /// Run a stored (queued) batch in the background: batches queue, first in first out, for
    /// one dispatcher thread that runs each on the worker pool (no thread per batch). If that
    /// thread cannot be started the batch is marked failed, never left queued.
    pub fn start(self: &Arc<Self>, id: i64, variants: Vec<Variant>, modes: Vec<Mode>, booking: Booking) {
        let total = variants.len() * modes.len();
        let first = Progress { id, status: Status::Queued, done: 0, total };
        let counts = Counts {
            done: AtomicUsize::new(0),
            booking: Mutex::new(Some(booking)),
            work: Mutex::new(Some((variants, modes))),
            stage: AtomicU8::new(QUEUED),
        };
        let active = self.active.insert(id, first, counts);
        if self.stopping.load(Ordering::Acquire) {
            // Accepted while the server stops: it ends now, interrupted, like the others.
            self.cancel(id);
            return;
        }
        let queue = self.dispatcher.get_or_init(|| {
            let (jobs, rx) = std::sync::mpsc::channel::<Job>();
            let me = Arc::downgrade(self);
            let spawned = std::thread::Builder::new().name("ridelab-batches".into()).spawn(move || {
                for (id, active) in rx {
                    match me.upgrade() {
                        Some(m) => m.execute(id, active),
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
        let sent = queue.as_ref().is_some_and(|q| q.lock().unwrap().send((id, active.clone())).is_ok());
        if !sent {
            self.fail(id, &active);
        }
    }

    /// Mark a batch that could not be started as failed and release its reservation.
    fn fail(&self, id: i64, active: &Active) {
        if active.extra.stage.compare_exchange(QUEUED, ENDED, Ordering::AcqRel, Ordering::Acquire).is_err() {
            return;
        }
        let _ = self.db.with(move |c| store::finish(c, id, Status::Failed, 0));
        drop(active.extra.work.lock().unwrap().take());
        drop(active.extra.booking.lock().unwrap().take());
        self.active.remove(id);
        active.tx.send_modify(|p| p.status = Status::Failed);
    }

    fn execute(&self, id: i64, active: Arc<Active>) {
        if active.extra.stage.compare_exchange(QUEUED, STARTED, Ordering::AcqRel, Ordering::Acquire).is_err() {
            return; // cancelled while queued: already ended
        }
        let Some((variants, modes)) = active.extra.work.lock().unwrap().take() else { return };
        let total = variants.len() * modes.len();
        let set_status = |status: Status| {
            let done = active.extra.done.load(Ordering::Relaxed);
            active.tx.send_replace(Progress { id, status, done, total });
        };
        let _ = self.db.with(move |c| store::set_running(c, id));
        set_status(Status::Running);
        let failed = Arc::new(AtomicBool::new(false));
        let pending = Pending::new(&self.db, id, &failed, &active);
        let scenarios: Vec<&ridelab_model::Scenario> = variants.iter().map(|v| &v.scenario).collect();
        let overrides: Vec<String> =
            variants.iter().map(|v| serde_json::to_string(&v.overrides).unwrap_or_default()).collect();
        self.pool.install(|| {
            ridelab_model::sim::run_batch(&scenarios, &modes, Some(&active.cancel), |first, mode, outcomes| {
                let n = outcomes.len();
                let rows = outcomes.into_iter().enumerate().map(|(j, o)| {
                    let (metrics, error) = match o {
                        Ok(m) => (Some(serde_json::to_string(&m).unwrap_or_default()), None),
                        Err(e) => (None, Some(e)),
                    };
                    Row {
                        variant: (first + j) as i64,
                        mode: mode.name(),
                        overrides: overrides[first + j].clone(),
                        metrics,
                        error,
                    }
                });
                pending.add(rows, n);
            })
        });
        pending.flush();
        // Wait for the queued inserts: a round trip behind them on the database thread.
        let _ = self.db.with(|_| Ok::<_, crate::db::StoreError>(()));
        let done = active.extra.done.load(Ordering::Relaxed);
        let status = if failed.load(Ordering::Relaxed) {
            Status::Failed
        } else if active.cancelled() && done < total {
            self.cut_off()
        } else {
            Status::Done
        };
        let _ = self.db.with(move |c| store::finish(c, id, status, done));
        drop(active.extra.booking.lock().unwrap().take());
        self.active.remove(id);
        set_status(status);
        tracing::info!(batch = id, status = status.name(), done, total, "batch finished");
    }
}

/// Result rows a batch's workers gather before they go to the database thread together, in
/// one transaction: 64 rows are about 25 ms of two workers' runs. One job and one commit a
/// chunk of four (and a progress wake-up with it) cost the batch about 3 % of its speed.
const FLUSH_ROWS: usize = 64;

/// Progress is published at least this often while rows gather (a batch of a few slow runs
/// still shows it moving; the event stream sends at most one event every 100 ms).
const PUBLISH_EVERY: std::time::Duration = std::time::Duration::from_millis(50);

/// One run's stored result.
struct Row {
    variant: i64,
    mode: &'static str,
    overrides: String,
    metrics: Option<String>,
    error: Option<String>,
}

/// The rows computed and not yet sent to the database thread (and when progress was last
/// published), and where they go.
struct Pending<'a> {
    rows: Mutex<(Vec<Row>, std::time::Instant)>,
    db: &'a Db,
    id: i64,
    failed: &'a Arc<AtomicBool>,
    active: &'a Active,
}

impl<'a> Pending<'a> {
    fn new(db: &'a Db, id: i64, failed: &'a Arc<AtomicBool>, active: &'a Active) -> Self {
        Pending {
            rows: Mutex::new((Vec::with_capacity(FLUSH_ROWS), std::time::Instant::now())),
            db,
            id,
            failed,
            active,
        }
    }

    /// Add a chunk's `n` rows and count them done; past [`FLUSH_ROWS`], send them all.
    fn add(&self, rows: impl Iterator<Item = Row>, n: usize) {
        let (full, publish) = {
            let mut pending = self.rows.lock().unwrap();
            pending.0.extend(rows);
            self.active.extra.done.fetch_add(n, Ordering::Relaxed);
            let full = (pending.0.len() >= FLUSH_ROWS)
                .then(|| std::mem::replace(&mut pending.0, Vec::with_capacity(FLUSH_ROWS)));
            let publish = full.is_some() || pending.1.elapsed() >= PUBLISH_EVERY;
            if publish {
                pending.1 = std::time::Instant::now();
            }
            (full, publish)
        };
        if let Some(rows) = full {
            self.send(rows);
        }
        if publish {
            self.publish();
        }
    }

    /// Send whatever is pending (the batch's end, or its cancellation).
    fn flush(&self) {
        let rows = std::mem::take(&mut self.rows.lock().unwrap().0);
        if !rows.is_empty() {
            self.send(rows);
        }
        self.publish();
    }

    /// The count done on the batch's channel (never back: two workers may publish out of order).
    fn publish(&self) {
        let done = self.active.extra.done.load(Ordering::Relaxed);
        self.active.tx.send_modify(|p| p.done = p.done.max(done));
    }

    /// Queue the rows on the database thread without waiting (it stores them in order, before
    /// the batch's final status). A row that cannot be stored is logged and fails the batch;
    /// the others are stored.
    fn send(&self, rows: Vec<Row>) {
        let (id, failed) = (self.id, self.failed.clone());
        self.db.submit(move |c| {
            let fail = |e: &dyn std::fmt::Display| {
                tracing::error!(batch = id, error = %e, "storing a batch result failed");
                failed.store(true, Ordering::Relaxed);
            };
            let tx = match c.transaction() {
                Ok(tx) => tx,
                Err(e) => return fail(&e),
            };
            for r in &rows {
                let res = store::insert_result(
                    &tx,
                    id,
                    r.variant,
                    r.mode,
                    &r.overrides,
                    r.metrics.as_deref(),
                    r.error.as_deref(),
                );
                if let Err(e) = res {
                    fail(&e);
                }
            }
            if let Err(e) = tx.commit() {
                fail(&e);
            }
        });
    }
}

// ---- Variants: explicit lists and full-factorial sweeps (in the core, shared with Python) ---

pub use ridelab_analysis::sweep::{expand, Overrides, SweepAxis, SweepError, SweepRange};
