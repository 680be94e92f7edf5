//! One router module per resource.

pub mod batches;
pub mod calibrations;
mod events;
pub mod meta;
pub mod robustness;
pub mod runs;
pub mod scenarios;
pub mod searches;
pub mod tunings;

pub use events::progress_events;

use crate::error::{ApiError, ApiResult};

/// Every API route (method, OpenAPI path). The router (`app::api`) serves exactly these; a test
/// checks the OpenAPI document lists the same and that each answers on the router.
pub const ROUTES: &[(&str, &str)] = &[
    ("get", "/api/health"),
    ("get", "/api/openapi.json"),
    ("get", "/api/presets"),
    ("get", "/api/schema/tunables"),
    ("get", "/api/scenarios"),
    ("post", "/api/scenarios"),
    ("get", "/api/scenarios/{id}"),
    ("put", "/api/scenarios/{id}"),
    ("delete", "/api/scenarios/{id}"),
    ("get", "/api/scenarios/{id}/revisions"),
    ("get", "/api/scenarios/{id}/revisions/{n}"),
    ("post", "/api/runs"),
    ("post", "/api/robustness"),
    ("post", "/api/batches"),
    ("get", "/api/batches/{id}"),
    ("delete", "/api/batches/{id}"),
    ("post", "/api/batches/{id}/cancel"),
    ("get", "/api/batches/{id}/events"),
    ("get", "/api/batches/{id}/results.csv"),
    ("post", "/api/calibrations"),
    ("get", "/api/calibrations/{id}"),
    ("delete", "/api/calibrations/{id}"),
    ("post", "/api/calibrations/{id}/cancel"),
    ("get", "/api/calibrations/{id}/events"),
    ("post", "/api/tunings"),
    ("get", "/api/tunings/{id}"),
    ("delete", "/api/tunings/{id}"),
    ("post", "/api/tunings/{id}/cancel"),
    ("get", "/api/tunings/{id}/events"),
];

/// The requested modes, each once, in order; at least one.
pub fn unique_modes(requested: Vec<ridelab_model::Mode>) -> ApiResult<Vec<ridelab_model::Mode>> {
    let modes = ridelab_model::Mode::unique(requested);
    if modes.is_empty() {
        let names: Vec<&str> = ridelab_model::modes::MODES.iter().map(|m| m.name).collect();
        return Err(ApiError::field("modes", format!("must name at least one of {}", names.join(", "))));
    }
    Ok(modes)
}

/// Prefix every error path (e.g. `scenario.` or `variants[3].`).
pub fn prefixed(e: ridelab_model::ScenarioError, prefix: &str) -> ApiError {
    ApiError::Invalid(e.prefixed(prefix).errors)
}
