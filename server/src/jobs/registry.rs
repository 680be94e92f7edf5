//! The active jobs of one kind (batches, calibrations): each with a cancel flag, a watch
//! channel carrying its progress (for GET and server-sent events) and what else its runner
//! keeps. A job is registered before its id is answered and removed once its end is stored.

use serde::Serialize;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::watch;

/// A job's progress as its events carry it.
pub trait JobProgress: Clone + Serialize + Send + Sync + 'static {
    /// Whether the job has ended (its last event is `end`).
    fn finished(&self) -> bool;
    /// The status.
    fn status(&self) -> crate::db::Status;
    /// The work done so far (runs, evaluations): it only grows.
    fn done(&self) -> u64;
    /// Where the job is, as its events' ids number it: grows with every change a watcher
    /// sees (the work done, then the status's step: queued, running, ended), so a client that
    /// reconnects with `Last-Event-ID` is sent only what is new to it.
    fn position(&self) -> u64 {
        let step = match self.status() {
            crate::db::Status::Queued => 0,
            crate::db::Status::Running => 1,
            _ => 2,
        };
        (self.done() << 2) | step
    }
}

/// One active job.
pub struct Job<P, X> {
    /// Set to ask the job to stop; its runner looks at it between units of work.
    pub cancel: AtomicBool,
    pub tx: watch::Sender<P>,
    pub extra: X,
}

impl<P, X> Job<P, X> {
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

pub struct Jobs<P, X> {
    active: Mutex<HashMap<i64, Arc<Job<P, X>>>>,
}

impl<P: Clone, X> Default for Jobs<P, X> {
    fn default() -> Self {
        Jobs { active: Mutex::new(HashMap::new()) }
    }
}

impl<P: Clone, X> Jobs<P, X> {
    /// Register job `id` with its first progress.
    pub fn insert(&self, id: i64, first: P, extra: X) -> Arc<Job<P, X>> {
        let job = Arc::new(Job { cancel: AtomicBool::new(false), tx: watch::channel(first).0, extra });
        self.active.lock().unwrap().insert(id, job.clone());
        job
    }

    pub fn get(&self, id: i64) -> Option<Arc<Job<P, X>>> {
        self.active.lock().unwrap().get(&id).cloned()
    }

    /// The job's progress now (None: not active).
    pub fn progress(&self, id: i64) -> Option<P> {
        self.get(id).map(|j| j.tx.borrow().clone())
    }

    pub fn subscribe(&self, id: i64) -> Option<watch::Receiver<P>> {
        self.get(id).map(|j| j.tx.subscribe())
    }

    /// Ask an active job to stop; false if it is not active.
    pub fn cancel(&self, id: i64) -> bool {
        self.get(id).map(|j| j.cancel.store(true, Ordering::Relaxed)).is_some()
    }

    /// Whether no job is active (every one has stored its end).
    pub fn is_empty(&self) -> bool {
        self.active.lock().unwrap().is_empty()
    }

    /// The ids of every active job.
    pub fn ids(&self) -> Vec<i64> {
        self.active.lock().unwrap().keys().copied().collect()
    }

    /// Forget an ended job (after its end is stored, before watchers hear of it).
    pub fn remove(&self, id: i64) {
        self.active.lock().unwrap().remove(&id);
    }
}
