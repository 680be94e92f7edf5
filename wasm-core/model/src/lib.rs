//! RideLab's one model of a wheel loader's ride: chassis and implement dynamics, tires, road,
//! lift hydraulics, valve and supply, ride controllers (none, ARC, PRC), the run loop, its
//! report and metrics. Pure Rust; it knows nothing of drawing or of wasm-bindgen
//! (`ridelab-browser` wraps it for the page) nor of the analysis built over it
//! (`ridelab-analysis`).
//!
//! SI units throughout unless a name says otherwise (`_deg`). Equations and symbols:
//! `docs/model.md`.

// The tables every layer reads: one entry per mode, series, metric, tunable.
pub mod metrics;
pub mod modes;
pub mod series;
pub mod tunables;

// What a run is given: the scenario, its presets and their validation.
pub mod plausible;
pub mod presets;
pub mod scenario;
pub mod validate;

// The machine and the controllers.
pub mod control;
pub mod physics;

// Whole runs, and what is computed from their series.
pub mod measured;
pub mod sim;
pub mod spectrum;

pub mod golden;
pub mod numerics;

pub use metrics::Metrics;
pub use modes::Mode;
pub use numerics::integrate::RunError;
pub use scenario::Scenario;
pub use sim::{report, run, Report, ReportOptions};
pub use validate::{
    apply_overrides, parse_scenario, resolve, scenario_from_value, validate, FieldError, ResolveError, ScenarioError,
    VariantBase,
};

/// Changes whenever results can change (physics, numerics, defaults, presets). The golden
/// fingerprint test (`tests/`) fails when results move without a new version.
pub const MODEL_VERSION: &str = "2.5.0";
