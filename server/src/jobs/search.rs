//! Search jobs, calibrations and tunings alike: each runs on a blocking thread, one per batch
//! worker at a time (the rest wait as `queued`), its progress stored and published on a watch
//! channel (for GET and server-sent events), cancellable while it waits or runs.

use crate::db::searches::{self as store, Kind};
use crate::db::{Db, Status};
use serde::Serialize;
use serde_json::{Map, Value};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Progress of one search: evaluations against the budget, and what the kind adds (a
/// calibration's `cost`; a tuning's scalarisation, feasible count and current `front`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SearchProgress {
    pub id: i64,
    pub status: Status,
    pub evaluations: usize,
    pub max_evaluations: usize,
    #[serde(flatten)]
    pub detail: Map<String, Value>,
}

impl SearchProgress {
    /// A queued search's first progress.
    pub fn queued(id: i64, max_evaluations: usize, detail: Map<String, Value>) -> SearchProgress {
        SearchProgress { id, status: Status::Queued, evaluations: 0, max_evaluations, detail }
    }

    /// The stored `progress` object: evaluations, budget, the kind's fields.
    pub fn stored(&self) -> Value {
        let mut m = self.detail.clone();
        m.insert("evaluations".into(), self.evaluations.into());
        m.insert("max_evaluations".into(), self.max_evaluations.into());
        Value::Object(m)
    }

    /// The progress of an ended search, from its row.
    pub fn from_row(id: i64, row: &store::SearchRow) -> SearchProgress {
        let mut detail = match serde_json::from_str(&row.progress) {
            Ok(Value::Object(m)) => m,
            _ => Map::new(),
        };
        let mut count = |k: &str| detail.remove(k).and_then(|v| v.as_u64()).unwrap_or(0) as usize;
        let (evaluations, max_evaluations) = (count("evaluations"), count("max_evaluations"));
        SearchProgress { id, status: row.status, evaluations, max_evaluations, detail }
    }
}

impl crate::jobs::registry::JobProgress for SearchProgress {
    fn finished(&self) -> bool {
        self.status.finished()
    }
    fn status(&self) -> crate::db::Status {
        self.status
    }
    fn done(&self) -> u64 {
        self.evaluations as u64
    }
}

/// How a search's computation ended, when it did not give a result.
pub enum Ended {
    Cancelled(String),
    Failed(String),
}

/// Called by a computation as it goes: evaluations so far and the kind's progress fields.
pub type Report<'a> = &'a (dyn Fn(usize, Map<String, Value>) + Sync);

/// A search's computation: reports progress, looks at the cancel flag, gives its result.
pub type Work = Box<dyn FnOnce(Report, &AtomicBool) -> Result<Value, Ended> + Send>;

type Active = crate::jobs::registry::Job<SearchProgress, ()>;

pub struct SearchManager {
    db: Db,
    /// Searches computing at once.
    slots: Arc<tokio::sync::Semaphore>,
    active: crate::jobs::registry::Jobs<SearchProgress, ()>,
    /// Set when the server stops: searches cut off end `interrupted`, not `cancelled`.
    stopping: std::sync::atomic::AtomicBool,
}

impl SearchManager {
    /// `slots`: how many compute at once.
    pub fn new(db: Db, slots: usize) -> SearchManager {
        SearchManager {
            db,
            slots: Arc::new(tokio::sync::Semaphore::new(slots.max(1))),
            active: Default::default(),
            stopping: Default::default(),
        }
    }

    /// Whether every job has stored its end (after [`Self::stop`], the server may exit).
    pub fn idle(&self) -> bool {
        self.active.is_empty()
    }

    /// Live progress of a queued or running search.
    pub fn progress(&self, id: i64) -> Option<SearchProgress> {
        self.active.progress(id)
    }

    pub fn subscribe(&self, id: i64) -> Option<tokio::sync::watch::Receiver<SearchProgress>> {
        self.active.subscribe(id)
    }

    /// Ask a queued or running search to stop; false if it is not active.
    pub fn cancel(&self, id: i64) -> bool {
        self.active.cancel(id)
    }

    /// The server stops: every search, queued or running, is asked to stop now (within one
    /// run's cancel check) and ends `interrupted`.
    pub fn stop(&self) {
        self.stopping.store(true, std::sync::atomic::Ordering::Release);
        for id in self.active.ids() {
            self.active.cancel(id);
        }
    }

    /// Run a stored (queued) search in the background (call from the async runtime); its
    /// `booking` is given back when it ends, however it ends.
    pub fn start(
        self: &Arc<Self>,
        kind: Kind,
        first: SearchProgress,
        work: Work,
        booking: crate::jobs::budget::Booking,
    ) {
        let id = first.id;
        let active = self.active.insert(id, first, ());
        if self.stopping.load(std::sync::atomic::Ordering::Acquire) {
            // Accepted while the server stops: it ends at once, interrupted, like the others.
            active.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        let me = self.clone();
        tokio::spawn(async move {
            // Wait for a slot, looking at the cancel flag meanwhile: a search cancelled while
            // queued ends at once (execute stores it cancelled) without waiting its turn. The
            // permit is held until the computation ends, even if the runtime stops waiting.
            let permit = loop {
                let wait = me.slots.clone().acquire_owned();
                match tokio::time::timeout(std::time::Duration::from_millis(50), wait).await {
                    Ok(p) => break p.ok(),
                    Err(_) if active.cancelled() => break None,
                    Err(_) => continue,
                }
            };
            let _ = tokio::task::spawn_blocking(move || {
                let _permit = permit;
                me.execute(kind, id, work, &active);
                drop(booking);
            })
            .await;
        });
    }

    fn execute(&self, kind: Kind, id: i64, work: Work, active: &Active) {
        let db = &self.db;
        let outcome = if active.cancelled() {
            Ok(Err(Ended::Cancelled(format!("the {} was cancelled after 0 evaluations, while queued", kind.name()))))
        } else {
            let _ = db.with(move |c| store::set_running(c, id));
            active.tx.send_modify(|p| p.status = Status::Running);
            // A panic in the search must not leave the row `running`: it is caught and recorded.
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let report = |evaluations: usize, detail: Map<String, Value>| {
                    active.tx.send_modify(|q| {
                        q.evaluations = evaluations;
                        q.detail = detail;
                    });
                    let text = active.tx.borrow().stored().to_string();
                    db.submit(move |c| {
                        let _ = store::set_progress(c, id, &text);
                    });
                };
                work(&report, &active.cancel)
            }))
        };
        let (status, result, error) = match outcome {
            Ok(Ok(r)) => (Status::Done, Some(r.to_string()), None),
            Ok(Err(Ended::Cancelled(_))) if self.stopping.load(std::sync::atomic::Ordering::Acquire) => {
                (Status::Interrupted, None, Some(format!("the server stopped during the {}", kind.name())))
            }
            Ok(Err(Ended::Cancelled(e))) => (Status::Cancelled, None, Some(e)),
            Ok(Err(Ended::Failed(e))) => (Status::Failed, None, Some(e)),
            Err(_) => (Status::Failed, None, Some(format!("the {} panicked (an internal error)", kind.name()))),
        };
        // Stored (behind every progress write) before the watchers hear of the end.
        let _ = db.with(move |c| store::finish(c, id, status, result.as_deref(), error.as_deref()));
        self.active.remove(id);
        active.tx.send_modify(|p| p.status = status);
        tracing::info!(search = id, kind = kind.name(), status = status.name(), "search finished");
    }
}
