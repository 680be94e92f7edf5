//! Cross-crate integration tests, gathered in one binary.

mod alloc;
mod calibration;
mod cli;
mod contact;
mod control;
mod docs;
mod ensemble;
mod golden;
mod model;
mod robust;
mod session;
mod spectrum;
mod structure;
mod tune;
mod validation;

use ridelab_model::{run, Mode, Scenario};

#[global_allocator]
static ALLOCATOR: alloc::Counting = alloc::Counting;

/// Run a mode, panicking with the error if it fails.
pub fn must_run(s: &Scenario, mode: Mode) -> ridelab_model::sim::Run {
    run(s, mode).unwrap_or_else(|e| panic!("{mode:?} run failed: {e}"))
}

/// Relative difference |a − b| / max(|a|, |b|).
pub fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}
