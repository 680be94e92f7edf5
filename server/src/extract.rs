//! A JSON body extractor whose rejections use the app's problem+json shape: syntax errors
//! are 400, wrong types and unknown fields 422 with the field's path, oversized bodies 413.

use crate::error::ApiError;
use crate::source::ScenarioSource;
use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use serde::de::DeserializeOwned;

pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        // The media type must be JSON (the guard refuses it first on every state-changing
        // route; this covers the rest).
        let bytes = body(req, state).await?;
        parse(&bytes).map(ApiJson)
    }
}

/// A request body that names a scenario source ([`ScenarioSource`]: `scenario`,
/// `scenario_id`, `revision`, `preset`, `set`) beside its own options `T`: the body is split
/// by field name, and each part is read on its own (unknown fields are still refused, and
/// every error names its field).
pub struct ApiSourced<T>(pub ScenarioSource, pub T);

impl<S, T> FromRequest<S> for ApiSourced<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let ApiJson(mut obj) = ApiJson::<serde_json::Map<String, serde_json::Value>>::from_request(req, state).await?;
        let mut source = serde_json::Map::new();
        for key in ScenarioSource::FIELDS {
            if let Some(v) = obj.remove(key) {
                source.insert(key.to_string(), v);
            }
        }
        let source = from_value(serde_json::Value::Object(source))?;
        // The options' unknown-field message lists the options' fields; the body takes the
        // source's too: say every accepted field.
        let options = from_value(serde_json::Value::Object(obj)).map_err(|e| match e {
            ApiError::Invalid(mut errs) => {
                // Only a top-level unknown field: a nested one's list is its own object's, and
                // an unknown variant's (a mode's) the variants.
                for f in errs.iter_mut().filter(|f| f.rule.starts_with("unknown field") && !f.path.contains(['.', '[']))
                {
                    if let Some(listed) = f.rule.find("expected one of ").map(|i| i + "expected one of ".len()) {
                        let extra: Vec<String> = ScenarioSource::FIELDS.iter().map(|n| format!("`{n}`")).collect();
                        f.rule = format!("{}{}, {}", &f.rule[..listed], &f.rule[listed..], extra.join(", "));
                    }
                }
                ApiError::Invalid(errs)
            }
            e => e,
        })?;
        Ok(ApiSourced(source, options))
    }
}

/// The body of a JSON request: 415 unless it says JSON, 413 past the limit, 408 if it stalls.
async fn body<S: Send + Sync>(req: Request, state: &S) -> Result<Bytes, ApiError> {
    let ct = req.headers().get(axum::http::header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).unwrap_or("");
    let essence = ct.split(';').next().unwrap_or("").trim();
    if !essence.eq_ignore_ascii_case("application/json") {
        return Err(ApiError::UnsupportedMediaType(format!(
            "Content-Type must be application/json, not `{}`",
            if ct.is_empty() { "(none)" } else { ct }
        )));
    }
    Bytes::from_request(req, state).await.map_err(|e| {
        if e.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::TooLarge(format!("request body too large: {e}"))
        } else if stalled(&e) {
            ApiError::Timeout("the request body stalled: no data within this server's body timeout".into())
        } else {
            ApiError::MalformedJson(e.to_string())
        }
    })
}

/// Whether a body error comes from the body timeout (tower-http's `TimeoutError`, somewhere
/// down the error's source chain).
pub fn stalled(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut cur = e.source();
    while let Some(err) = cur {
        if err.is::<tower_http::timeout::TimeoutError>() {
            return true;
        }
        cur = err.source();
    }
    false
}

/// Parse JSON bytes into T: syntax errors → 400; shape errors → 422 naming the path. Every
/// request body is a JSON object (serde would read a struct from an array too).
pub fn parse<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    // First: is it JSON at all?
    let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    if !value.is_object() {
        return Err(ApiError::field("", "the request body must be a JSON object"));
    }
    from_value(value)
}

/// A JSON value into T; a shape error is a 422 naming the path.
fn from_value<T: DeserializeOwned>(value: serde_json::Value) -> Result<T, ApiError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let rule = ridelab_model::validate::plain_words(&e.into_inner().to_string());
        // An unknown field's error is the field's own: its path names it, as sent.
        let unknown =
            rule.strip_prefix("unknown field `").and_then(|r| r.split_once('`')).map(|(name, _)| name.to_string());
        let path = match unknown {
            Some(name) if path.is_empty() => name,
            Some(name) if path != name && !path.ends_with(&format!(".{name}")) => format!("{path}.{name}"),
            _ => path,
        };
        ApiError::field(path, rule)
    })
}

/// A path parameter whose rejection is the app's problem+json: an id that is not an integer is
/// a 400 naming the parameter, in words (no Rust type names).
pub struct ApiPath<T>(pub T);

impl<S, T> axum::extract::FromRequestParts<S> for ApiPath<T>
where
    S: Send + Sync,
    T: DeserializeOwned + Send,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut axum::http::request::Parts, state: &S) -> Result<Self, Self::Rejection> {
        match axum::extract::Path::<T>::from_request_parts(parts, state).await {
            Ok(axum::extract::Path(v)) => Ok(ApiPath(v)),
            Err(_) => Err(ApiError::BadPath("the ids in this path must be integers (e.g. /api/scenarios/12)".into())),
        }
    }
}

/// The whole body within `Config::body_deadline_s` (the gap between its pieces
/// is the connection's body timeout; a body dripped a byte at a time within that gap held its
/// connection for ever): read here, at most one byte past the body limit, then handed on whole
/// to the extractors (which refuse one past the limit with 413). 408 problem+json past it.
pub async fn body_deadline(
    axum::extract::State(cfg): axum::extract::State<std::sync::Arc<crate::config::Config>>,
    req: Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    use axum::response::IntoResponse;
    let deadline = std::time::Duration::from_secs_f64(cfg.body_deadline_s);
    let (parts, body) = req.into_parts();
    match tokio::time::timeout(deadline, axum::body::to_bytes(body, cfg.body_limit.saturating_add(1))).await {
        Ok(Ok(bytes)) => next.run(Request::from_parts(parts, axum::body::Body::from(bytes))).await,
        Ok(Err(e)) => {
            let err: &(dyn std::error::Error + 'static) = &e;
            let mut cur = err.source();
            let mut too_large = false;
            while let Some(x) = cur {
                too_large |= x.is::<http_body_util::LengthLimitError>();
                cur = x.source();
            }
            if too_large {
                ApiError::TooLarge(format!("request body too large: more than {} bytes", cfg.body_limit))
            } else if stalled(err) {
                ApiError::Timeout("the request body stalled: no data within this server's body timeout".into())
            } else {
                ApiError::MalformedJson(format!("the request body could not be read: {e}"))
            }
            .into_response()
        }
        Err(_) => ApiError::Timeout(format!("the request body did not arrive within {deadline:?}")).into_response(),
    }
}
