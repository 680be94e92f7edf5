//! The API's one error type: every failure becomes an RFC 9457 problem+json response.

use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use ridelab_model::FieldError;
use serde::Serialize;

/// Everything a handler can fail with.
#[derive(Clone, Debug, thiserror::Error)]
pub enum ApiError {
    /// The body is not JSON at all (syntax).
    #[error("malformed JSON: {0}")]
    MalformedJson(String),
    /// JSON of the wrong shape or a scenario breaking its rules: every failing field.
    #[error("invalid request")]
    Invalid(Vec<FieldError>),
    #[error("{0} not found")]
    NotFound(String),
    /// Optimistic concurrency: the client edited a revision that is no longer the latest.
    #[error("revision {stated} is stale: the latest is {latest}")]
    StaleRevision { stated: i64, latest: i64 },
    /// `If-Match` named a revision that is no longer the latest (or the scenario is gone).
    #[error("If-Match names revision {stated}, but the latest is {latest}")]
    Precondition { stated: String, latest: i64 },
    /// An `Idempotency-Key` sent again with another body.
    #[error("this Idempotency-Key was used for another request body: use a new key for a new request")]
    IdempotencyKeyReused,
    /// An `Idempotency-Key` whose first request is still being handled.
    #[error("a request with this Idempotency-Key is still being handled; retry once it is answered")]
    IdempotencyKeyInUse,
    /// The resource is in a state that does not allow this (a job that has already ended).
    #[error("{0}")]
    Conflict(String),
    #[error("{0}")]
    TooLarge(String),
    /// The work would exceed a configured limit.
    #[error("{detail}")]
    Limit { path: String, detail: String },
    /// The simulation itself failed (blow-up, piston out of stroke, no equilibrium).
    #[error("simulation failed: {0}")]
    RunFailed(String),
    /// The client's storage quota would be passed.
    #[error("{0}")]
    Quota(String),
    /// Server is busy: a queue (runs or batch work) is full; try again after `retry_after_s`.
    #[error("{detail}")]
    Busy { detail: String, retry_after_s: u64 },
    /// The client was too slow sending its request.
    #[error("{0}")]
    Timeout(String),
    /// A run did not finish within the server's wall-clock deadline.
    #[error("{0}")]
    Deadline(String),
    /// A path parameter that does not parse (an id that is not an integer).
    #[error("{0}")]
    BadPath(String),
    /// The route exists but not with this method.
    #[error("{0}")]
    MethodNotAllowed(String),
    /// Refused for where it came from (a foreign Host or Origin).
    #[error("{0}")]
    Forbidden(String),
    /// The body's media type is not JSON.
    #[error("{0}")]
    UnsupportedMediaType(String),
    /// A request head the HTTP parser would not take (400), its target too long (414) or its
    /// head too large (431): answered by [`crate::heads`], the connection then closed.
    #[error("{detail}")]
    BadHead { status: StatusCode, detail: String },
    /// Something broke inside; logged, never described to the client.
    #[error("internal error")]
    Internal(String),
}

impl ApiError {
    pub fn field(path: impl Into<String>, rule: impl Into<String>) -> ApiError {
        ApiError::Invalid(vec![FieldError { path: path.into(), rule: rule.into() }])
    }
    pub fn internal(e: impl std::fmt::Display) -> ApiError {
        ApiError::Internal(e.to_string())
    }
    fn status(&self) -> StatusCode {
        match self {
            ApiError::MalformedJson(_) => StatusCode::BAD_REQUEST,
            ApiError::Invalid(_) | ApiError::RunFailed(_) | ApiError::Limit { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::StaleRevision { .. } | ApiError::Conflict(_) => StatusCode::CONFLICT,
            ApiError::Precondition { .. } => StatusCode::PRECONDITION_FAILED,
            ApiError::IdempotencyKeyReused => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::IdempotencyKeyInUse => StatusCode::CONFLICT,
            ApiError::TooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::Busy { .. } => StatusCode::TOO_MANY_REQUESTS,
            ApiError::Quota(_) => StatusCode::INSUFFICIENT_STORAGE,
            ApiError::Deadline(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Timeout(_) => StatusCode::REQUEST_TIMEOUT,
            ApiError::Forbidden(_) => StatusCode::FORBIDDEN,
            ApiError::BadPath(_) => StatusCode::BAD_REQUEST,
            ApiError::MethodNotAllowed(_) => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::BadHead { status, .. } => *status,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }
    pub fn slug(&self) -> &'static str {
        match self {
            ApiError::MalformedJson(_) => "malformed-json",
            ApiError::Invalid(_) => "validation",
            ApiError::NotFound(_) => "not-found",
            ApiError::StaleRevision { .. } => "stale-revision",
            ApiError::Precondition { .. } => "precondition-failed",
            ApiError::IdempotencyKeyReused => "idempotency-key-reused",
            ApiError::IdempotencyKeyInUse => "idempotency-key-in-use",
            ApiError::Conflict(_) => "conflict",
            ApiError::TooLarge(_) => "too-large",
            ApiError::Limit { .. } => "limit",
            ApiError::RunFailed(_) => "run-failed",
            ApiError::Busy { .. } => "busy",
            ApiError::Quota(_) => "quota",
            ApiError::Deadline(_) => "deadline",
            ApiError::Timeout(_) => "timeout",
            ApiError::Forbidden(_) => "forbidden",
            ApiError::BadPath(_) => "bad-path",
            ApiError::MethodNotAllowed(_) => "method-not-allowed",
            ApiError::UnsupportedMediaType(_) => "unsupported-media-type",
            ApiError::BadHead { status, .. } => match *status {
                StatusCode::URI_TOO_LONG => "uri-too-long",
                StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE => "head-too-large",
                _ => "bad-request",
            },
            ApiError::Internal(_) => "internal",
        }
    }
}

impl From<ridelab_model::ScenarioError> for ApiError {
    fn from(e: ridelab_model::ScenarioError) -> Self {
        ApiError::Invalid(e.errors)
    }
}

impl From<ridelab_analysis::sweep::SweepError> for ApiError {
    fn from(e: ridelab_analysis::sweep::SweepError) -> Self {
        match e {
            ridelab_analysis::sweep::SweepError::Field { path, rule } => ApiError::field(path, rule),
            e @ ridelab_analysis::sweep::SweepError::TooMany { path, .. } => {
                ApiError::Limit { path: path.into(), detail: e.to_string() }
            }
        }
    }
}

impl From<crate::db::StoreError> for ApiError {
    fn from(e: crate::db::StoreError) -> Self {
        match e {
            e @ crate::db::StoreError::Quota { .. } => ApiError::Quota(e.to_string()),
            e => ApiError::Internal(e.to_string()),
        }
    }
}

/// RFC 9457 problem details, plus `errors` for validation failures.
#[derive(Debug, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Problem {
    /// A URI reference naming the problem type (`/problems/<slug>`).
    #[serde(rename = "type")]
    pub kind: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    /// Every failing field with its dotted path and the rule it broke.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<ProblemField>,
    /// For 409: the latest revision.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latest_revision: Option<i64>,
}

#[derive(Debug, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct ProblemField {
    pub path: String,
    pub rule: String,
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        let detail = match &self {
            ApiError::Internal(msg) => {
                tracing::error!(error = %msg, "internal error");
                "the server failed to handle this request; it has been logged".to_string()
            }
            ApiError::Invalid(errs) => {
                errs.iter().map(|e| format!("{}: {}", e.path, e.rule)).collect::<Vec<_>>().join("; ")
            }
            e => e.to_string(),
        };
        let mut errors = match &self {
            ApiError::Invalid(errs) => {
                errs.iter().map(|e| ProblemField { path: e.path.clone(), rule: e.rule.clone() }).collect()
            }
            _ => Vec::new(),
        };
        if let ApiError::Limit { path, detail } = &self {
            errors.push(ProblemField { path: path.clone(), rule: detail.clone() });
        }
        // A failed run is the scenario's: what failed, where a harness reads every error.
        if let ApiError::RunFailed(why) = &self {
            errors.push(ProblemField { path: "scenario".into(), rule: format!("the simulation failed: {why}") });
        }
        let problem = Problem {
            kind: format!("/problems/{}", self.slug()),
            title: status.canonical_reason().unwrap_or("error").to_string(),
            status: status.as_u16(),
            detail,
            errors,
            latest_revision: match self {
                ApiError::StaleRevision { latest, .. } | ApiError::Precondition { latest, .. } => Some(latest),
                _ => None,
            },
        };
        let body = serde_json::to_vec(&problem).unwrap_or_default();
        let mut resp = (status, [(header::CONTENT_TYPE, "application/problem+json")], body).into_response();
        // Every 429 and 503 says when to try again: a full queue its own estimate, a run past
        // the deadline (the machine was busy, or the run is too long for it) a pause.
        let retry = match self {
            ApiError::Busy { retry_after_s, .. } => Some(retry_after_s),
            ApiError::Deadline(_) => Some(DEADLINE_RETRY_AFTER_S),
            _ => None,
        };
        if let Some(s) = retry {
            resp.headers_mut().insert(header::RETRY_AFTER, header::HeaderValue::from(s));
        }
        resp
    }
}

pub type ApiResult<T> = Result<T, ApiError>;

/// `Retry-After` on a run stopped at the deadline, s.
pub const DEADLINE_RETRY_AFTER_S: u64 = 10;

/// Every problem type the API answers with: its slug (the `type` is `/problems/<slug>`), status,
/// and what it means and what to do, served as a page at its `type` URI.
pub const PROBLEM_TYPES: &[(&str, u16, &str)] = &[
    ("malformed-json", 400, "The body is not JSON (a syntax error at the position given). Send one JSON object."),
    ("bad-path", 400, "An id in the path is not a 64-bit integer."),
    ("bad-request", 400, "The request head broke HTTP's rules (a malformed request line or header); the connection is closed."),
    ("forbidden", 403, "The request came with a foreign Host, or a cross-origin Origin on a write: the server answers only its own pages and local tools (see --allow-host)."),
    ("not-found", 404, "No such route, scenario, revision, preset, job or link."),
    ("method-not-allowed", 405, "The route exists, but not with this method."),
    ("timeout", 408, "The request body stalled past the server's deadline for reading it."),
    ("stale-revision", 409, "The body's `revision` is not the scenario's latest: someone saved after you read it. Nothing was written; `latest_revision` says which is; read it, merge, and send again."),
    ("conflict", 409, "The job has already ended: there is nothing to cancel."),
    ("precondition-failed", 412, "`If-Match` named a revision (ETag) that is not the scenario's latest. Nothing was written or deleted; `latest_revision` says which is."),
    ("too-large", 413, "The body is larger than the server's limit (--body-limit)."),
    ("uri-too-long", 414, "The request target is longer than the server reads (16 KiB)."),
    ("unsupported-media-type", 415, "The body is not `application/json`."),
    ("validation", 422, "A field breaks its rule: each is listed in `errors` with its dotted path and the rule, the field named as it was sent. Nothing was stored or run."),
    ("limit", 422, "The work asked for exceeds one of the server's limits (samples, steps, variants, queued seconds): `errors` names the field to change and the limit."),
    ("run-failed", 422, "The simulation itself failed (a numerical blow-up, the piston out of its stroke, no equilibrium): `errors` names what to look at. No figures are returned for a failed run."),
    ("idempotency-key-reused", 422, "This Idempotency-Key was used for a different request body. Use a new key for a new request."),
    ("idempotency-key-in-use", 409, "A request with this Idempotency-Key is still being handled; retry after it has been answered."),
    ("busy", 429, "A queue is full (runs, jobs or event streams, the server's or this client's share): retry after `Retry-After` seconds."),
    ("head-too-large", 431, "The request head (its headers) is larger than the server reads (64 KiB, 100 fields)."),
    ("internal", 500, "The server failed to handle the request; it has been logged with the request's X-Request-Id."),
    ("deadline", 503, "The run did not finish within the server's deadline (--run-deadline-secs): retry after `Retry-After` seconds, or ask for less (a shorter duration, fewer modes)."),
    ("quota", 507, "This client's stored data would pass its quota (--max-stored-mib-per-client): delete scenarios or jobs, or store less."),
];

/// The page describing a problem type (`GET /problems/{slug}`), or None for an unknown slug.
pub fn problem_page(slug: &str) -> Option<String> {
    let (slug, status, text) = PROBLEM_TYPES.iter().find(|(s, _, _)| *s == slug)?;
    let reason = StatusCode::from_u16(*status).ok().and_then(|s| s.canonical_reason()).unwrap_or("");
    let escape = |t: &str| t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    let text = escape(text);
    // `code` spans for the backquoted names, as the API's own docs write them.
    let mut html = String::new();
    for (i, part) in text.split('`').enumerate() {
        if i % 2 == 1 {
            html += &format!("<code>{part}</code>");
        } else {
            html += part;
        }
    }
    Some(format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{slug}: RideLab API problem</title>\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"></head>\
         <body style=\"font-family: system-ui, sans-serif; max-width: 44rem; margin: 2rem auto; line-height: 1.5\">\
         <p><a href=\"/problems\">RideLab API problems</a></p><h1>{slug}</h1><p><strong>HTTP {status} {reason}</strong></p>\
         <p>{html}</p><p>Answers are <code>application/problem+json</code> (RFC 9457): <code>type</code> (this page), \
         <code>title</code>, <code>status</code>, <code>detail</code>, and <code>errors</code> (each field's path and rule) where \
         fields are to blame. The API is described at <a href=\"/api/openapi.json\">/api/openapi.json</a>.</p></body></html>\n"
    ))
}

/// The index of problem types (`GET /problems`).
pub fn problems_index() -> String {
    let items: String = PROBLEM_TYPES
        .iter()
        .map(|(slug, status, _)| format!("<li><a href=\"/problems/{slug}\">{slug}</a> ({status})</li>"))
        .collect();
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>RideLab API problems</title></head>\
         <body style=\"font-family: system-ui, sans-serif; max-width: 44rem; margin: 2rem auto\"><h1>RideLab API problems</h1><ul>{items}</ul></body></html>\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_problem_has_a_page_with_its_status() {
        let status = StatusCode::URI_TOO_LONG;
        let all = [
            ApiError::MalformedJson(String::new()),
            ApiError::Invalid(Vec::new()),
            ApiError::NotFound(String::new()),
            ApiError::StaleRevision { stated: 1, latest: 2 },
            ApiError::Precondition { stated: String::new(), latest: 2 },
            ApiError::IdempotencyKeyReused,
            ApiError::IdempotencyKeyInUse,
            ApiError::Conflict(String::new()),
            ApiError::TooLarge(String::new()),
            ApiError::Limit { path: String::new(), detail: String::new() },
            ApiError::RunFailed(String::new()),
            ApiError::Quota(String::new()),
            ApiError::Busy { detail: String::new(), retry_after_s: 1 },
            ApiError::Timeout(String::new()),
            ApiError::Deadline(String::new()),
            ApiError::BadPath(String::new()),
            ApiError::MethodNotAllowed(String::new()),
            ApiError::Forbidden(String::new()),
            ApiError::UnsupportedMediaType(String::new()),
            ApiError::BadHead { status, detail: String::new() },
            ApiError::BadHead { status: StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE, detail: String::new() },
            ApiError::BadHead { status: StatusCode::BAD_REQUEST, detail: String::new() },
            ApiError::Internal(String::new()),
        ];
        for e in &all {
            let (_, code, _) =
                PROBLEM_TYPES.iter().find(|(s, _, _)| *s == e.slug()).unwrap_or_else(|| panic!("{}", e.slug()));
            assert_eq!(*code, e.status().as_u16(), "{}", e.slug());
            let page = problem_page(e.slug()).unwrap();
            assert!(
                page.contains(&format!("<h1>{}</h1>", e.slug())) && page.contains(&format!("HTTP {code}")),
                "{page}"
            );
        }
        // Each listed type is one an error gives.
        for (slug, _, _) in PROBLEM_TYPES {
            assert!(all.iter().any(|e| e.slug() == *slug), "{slug} is listed but never answered");
        }
        assert!(problem_page("nope").is_none());
        // Every 429 and 503 says when to retry.
        for e in [ApiError::Busy { detail: String::new(), retry_after_s: 3 }, ApiError::Deadline(String::new())] {
            let r = e.into_response();
            assert!(r.headers().get(header::RETRY_AFTER).is_some(), "{}", r.status());
        }
    }
}
