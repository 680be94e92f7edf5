//! The API's resources, a module each; `meta::table` lists every route once (the router and the
//! OpenAPI document are built from it).

pub mod batches;
pub mod calibrations;
mod events;
pub mod links;
pub mod meta;
pub mod robustness;
pub mod runs;
pub mod scenarios;
pub mod searches;
pub mod sessions;
pub mod tunings;

pub use events::{progress_events, LastEventId};

use crate::error::{ApiError, ApiResult};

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

/// A header value from a path the server made (ASCII by construction).
pub fn header_value(path: &str) -> axum::http::HeaderValue {
    axum::http::HeaderValue::from_str(path).expect("a path the server made is a valid header value")
}
