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
    fn slug(&self) -> &'static str {
        match self {
            ApiError::MalformedJson(_) => "malformed-json",
            ApiError::Invalid(_) => "validation",
            ApiError::NotFound(_) => "not-found",
            ApiError::StaleRevision { .. } => "stale-revision",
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
        let problem = Problem {
            kind: format!("/problems/{}", self.slug()),
            title: status.canonical_reason().unwrap_or("error").to_string(),
            status: status.as_u16(),
            detail,
            errors,
            latest_revision: match self {
                ApiError::StaleRevision { latest, .. } => Some(latest),
                _ => None,
            },
        };
        let body = serde_json::to_vec(&problem).unwrap_or_default();
        let mut resp = (status, [(header::CONTENT_TYPE, "application/problem+json")], body).into_response();
        if let ApiError::Busy { retry_after_s, .. } = self {
            resp.headers_mut().insert(header::RETRY_AFTER, header::HeaderValue::from(retry_after_s));
        }
        resp
    }
}

pub type ApiResult<T> = Result<T, ApiError>;
