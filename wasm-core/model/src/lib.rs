//! RideLab's one model of a wheel loader's ride: chassis and implement dynamics, tires, road,
//! lift hydraulics, valve and supply, ride controllers (none, ARC, PRC), the run loop, its
//! report and metrics. Pure Rust; it knows nothing of drawing or of wasm-bindgen
//! (`ridelab-browser` wraps it for the page) nor of the analysis built over it
//! (`ridelab-analysis`).
//!
//! SI units throughout unless a name says otherwise (`_deg`). Equations and symbols:
//! `docs/model.md`.

pub mod control;
pub mod golden;
pub mod hydraulics;
pub mod integrate;
pub mod lanes;
pub mod math;
pub mod measured;
pub mod metrics;
pub mod plant;
pub mod presets;
pub mod road;
pub mod scenario;
pub mod sim;
pub mod spectrum;
pub mod tunables;
pub mod validate;
pub mod vehicle;

pub use integrate::RunError;
pub use metrics::Metrics;
pub use scenario::Scenario;
pub use sim::{report, run, Mode, Report, ReportOptions};
pub use validate::{
    apply_overrides, parse_scenario, resolve, scenario_from_value, validate, FieldError, ResolveError, ScenarioError,
    VariantBase,
};

/// Changes whenever results can change (physics, numerics, defaults, presets). The golden
/// fingerprint test (`tests/`) fails when results move without a new version.
pub const MODEL_VERSION: &str = "2.3.0";
