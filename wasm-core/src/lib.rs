//! RideLab's one model of a wheel loader's ride: chassis and implement dynamics, tires, road,
//! lift hydraulics, valve and supply, ride controllers (none, ARC, PRC), metrics and design
//! tools. Pure Rust; the wasm-bindgen boundary lives in [`wasm`] only (wasm32 builds).
//!
//! SI units throughout unless a name says otherwise (`_deg`). Equations and symbols:
//! `docs/model.md`.

pub mod calibrate;
pub mod charts;
pub mod control;
pub mod design;
pub mod diagnose;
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
pub mod robust;
pub mod scenario;
pub mod session;
pub mod sim;
pub mod spectrum;
pub mod study;
pub mod sweep;
pub mod tunables;
pub mod validate;
pub mod vehicle;

#[cfg(target_arch = "wasm32")]
pub mod wasm;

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
