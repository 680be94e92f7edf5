//! Calibration jobs: each fit runs on a blocking thread, one per batch worker at a time (the
//! rest wait as `queued`), its progress stored and published on a watch channel (for GET and
//! server-sent events), cancellable while it waits or runs.

use crate::db::calibrations as store;
use crate::db::{Db, Status};
use ridelab_core::calibrate::{calibrate_cancellable, Calibration, CalibrationError, CalibrationRun};
use serde::Serialize;
use std::sync::Arc;

/// Progress of one calibration.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct CalibrationProgress {
    pub id: i64,
    pub status: Status,
    /// Residual evaluations so far (one run of every measured run each) and the budget.
    pub evaluations: usize,
    pub max_evaluations: usize,
    /// Half the sum of squared normalised residuals at the last evaluation (None before the first).
    pub cost: Option<f64>,
}

impl CalibrationProgress {
    /// The stored `progress` object: evaluations, budget, cost.
    pub fn stored(&self) -> serde_json::Value {
        serde_json::json!({"evaluations": self.evaluations, "max_evaluations": self.max_evaluations, "cost": self.cost})
    }
}

impl crate::routes::JobProgress for CalibrationProgress {
    fn finished(&self) -> bool {
        self.status.finished()
    }
}

type Active = crate::jobs::Job<CalibrationProgress, ()>;

pub struct CalibrationManager {
    db: Db,
    /// Calibrations computing at once.
    slots: Arc<tokio::sync::Semaphore>,
    active: crate::jobs::Jobs<CalibrationProgress, ()>,
}

impl CalibrationManager {
    /// `slots`: how many compute at once.
    pub fn new(db: Db, slots: usize) -> CalibrationManager {
        CalibrationManager {
            db,
            slots: Arc::new(tokio::sync::Semaphore::new(slots.max(1))),
            active: Default::default(),
        }
    }

    /// Live progress of a queued or running calibration.
    pub fn progress(&self, id: i64) -> Option<CalibrationProgress> {
        self.active.progress(id)
    }

    pub fn subscribe(&self, id: i64) -> Option<tokio::sync::watch::Receiver<CalibrationProgress>> {
        self.active.subscribe(id)
    }

    /// Ask a queued or running calibration to stop; false if it is not active.
    pub fn cancel(&self, id: i64) -> bool {
        self.active.cancel(id)
    }

    /// Run a stored (queued) calibration in the background (call from the async runtime);
    /// `release` runs when it ends, however it ends.
    pub fn start(
        self: &Arc<Self>,
        id: i64,
        runs: Vec<CalibrationRun>,
        cal: Calibration,
        release: impl FnOnce() + Send + 'static,
    ) {
        let first = CalibrationProgress {
            id,
            status: Status::Queued,
            evaluations: 0,
            max_evaluations: cal.max_evaluations,
            cost: None,
        };
        let active = self.active.insert(id, first, ());
        let me = self.clone();
        tokio::spawn(async move {
            // Wait for a slot, looking at the cancel flag meanwhile: a calibration cancelled
            // while queued ends at once (execute stores it cancelled) without waiting its turn.
            // The permit is held until the computation ends, even if the runtime stops waiting.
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
                me.execute(id, &runs, &cal, &active);
                release();
            })
            .await;
        });
    }

    fn execute(&self, id: i64, runs: &[CalibrationRun], cal: &Calibration, active: &Active) {
        let db = &self.db;
        let outcome = if active.cancelled() {
            Ok(Err(CalibrationError::Cancelled { evaluations: 0 }))
        } else {
            let _ = db.with(move |c| store::set_running(c, id));
            active.tx.send_modify(|p| p.status = Status::Running);
            // A panic in the fit must not leave the row `running`: it is caught and recorded.
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let progress = |p: ridelab_core::calibrate::Progress| {
                    active.tx.send_modify(|q| {
                        q.evaluations = p.evaluations;
                        q.cost = Some(p.cost).filter(|c| c.is_finite());
                    });
                    let text = active.tx.borrow().stored().to_string();
                    db.submit(move |c| {
                        let _ = store::set_progress(c, id, &text);
                    });
                };
                calibrate_cancellable(runs, cal, &progress, Some(&active.cancel))
            }))
        };
        let (status, result, error) = match outcome {
            Ok(Ok(r)) => match serde_json::to_string(&r) {
                Ok(text) => (Status::Done, Some(text), None),
                Err(e) => (Status::Failed, None, Some(format!("the result could not be serialised: {e}"))),
            },
            Ok(Err(e @ CalibrationError::Cancelled { .. })) => (Status::Cancelled, None, Some(e.to_string())),
            Ok(Err(e)) => (Status::Failed, None, Some(e.to_string())),
            Err(_) => (Status::Failed, None, Some("the calibration panicked (an internal error)".to_string())),
        };
        // Stored (behind every progress write) before the watchers hear of the end.
        let _ = db.with(move |c| store::finish(c, id, status, result.as_deref(), error.as_deref()));
        self.active.remove(id);
        active.tx.send_modify(|p| p.status = status);
        tracing::info!(calibration = id, status = status.name(), "calibration finished");
    }
}
