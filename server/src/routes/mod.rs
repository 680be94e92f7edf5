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

/// `?after=ID&limit=L`: the jobs with ids above `after` (default 0), at most L (1 to 500,
/// default 50), oldest first.
#[derive(Debug, serde::Deserialize)]
pub struct PageQuery {
    #[serde(default)]
    pub after: Option<i64>,
    #[serde(default)]
    pub limit: Option<i64>,
}

impl PageQuery {
    /// (after, limit), checked.
    pub fn checked(
        q: Result<axum::extract::Query<PageQuery>, axum::extract::rejection::QueryRejection>,
    ) -> ApiResult<(i64, i64)> {
        let axum::extract::Query(q) = q.map_err(|e| ApiError::field("query", e.body_text()))?;
        let (after, limit) = (q.after.unwrap_or(0), q.limit.unwrap_or(50));
        if !(1..=500).contains(&limit) {
            return Err(ApiError::field("limit", "must be between 1 and 500"));
        }
        if after < 0 {
            return Err(ApiError::field("after", "must be >= 0"));
        }
        Ok((after, limit))
    }
}

/// One page of a job list: its items, and the next page's path (also as a `Link` header)
/// while more follow. `items` holds one more than `limit` when another page follows.
pub fn page(collection: &str, mut items: Vec<serde_json::Value>, ids: &[i64], limit: i64) -> axum::response::Response {
    use axum::response::IntoResponse;
    let next = (items.len() as i64 > limit).then(|| {
        items.truncate(limit as usize);
        format!("{collection}?after={}&limit={limit}", ids[limit as usize - 1])
    });
    let body = axum::Json(serde_json::json!({"items": items, "next": next}));
    match &next {
        Some(n) => ([(axum::http::header::LINK, header_value(&format!("<{n}>; rel=\"next\"")))], body).into_response(),
        None => body.into_response(),
    }
}
