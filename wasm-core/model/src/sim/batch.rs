//! Batches: many variants in every mode, in ensembles of [`ENSEMBLE_LANES`] spread over the
//! caller's worker pool (rayon's current pool natively; one by one in the browser). The one
//! batch runner of every front end: the server's batch jobs, Python's `ridelab.batch` and Ray's
//! chunks call it.

use crate::metrics::Metrics;
use crate::modes::Mode;
use crate::scenario::Scenario;
use crate::sim::ensemble::{run_ensemble, ENSEMBLE_LANES};
use crate::sim::run::run_with;
use std::sync::atomic::{AtomicBool, Ordering};

/// One variant's run in one mode: its metrics, or why it has none.
pub type Outcome = Result<Metrics, String>;

/// What a run that panicked reports (an internal error: the others still run).
pub const PANICKED: &str = "the run panicked (an internal error)";

/// Run every scenario (valid, as [`crate::validate::validate`] leaves them) in every mode.
/// For each chunk of [`ENSEMBLE_LANES`] variants and each mode in order, `emit(first, mode,
/// outcomes)` gets the outcomes of variants `first..first + outcomes.len()`, as soon as they
/// end (chunks end in any order). Each outcome is bit for bit the variant's single run. A
/// panic in an ensemble runs its variants again one by one, so that only the one that panics
/// is that run's error. Once `cancel` is set nothing more is emitted (runs stopped mid-way are
/// not results).
pub fn run_batch(
    scenarios: &[&Scenario],
    modes: &[Mode],
    cancel: Option<&AtomicBool>,
    emit: impl Fn(usize, Mode, Vec<Outcome>) + Sync,
) {
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let chunk = |k: usize, chunk: &[&Scenario]| {
        for &mode in modes {
            if cancelled() {
                return;
            }
            let runs = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_ensemble(chunk, mode, cancel)));
            if cancelled() {
                return;
            }
            let outcomes = match runs {
                Ok(runs) => runs.into_iter().map(|r| r.map(|r| r.metrics).map_err(|e| e.to_string())).collect(),
                Err(_) => chunk
                    .iter()
                    .map(|s| match std::panic::catch_unwind(|| run_with(s, mode, false)) {
                        Ok(r) => r.map(|r| r.metrics).map_err(|e| e.to_string()),
                        Err(_) => Err(PANICKED.to_string()),
                    })
                    .collect(),
            };
            emit(k * ENSEMBLE_LANES, mode, outcomes);
        }
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        scenarios.par_chunks(ENSEMBLE_LANES).enumerate().for_each(|(k, c)| chunk(k, c));
    }
    #[cfg(target_arch = "wasm32")]
    scenarios.chunks(ENSEMBLE_LANES).enumerate().for_each(|(k, c)| chunk(k, c));
}
