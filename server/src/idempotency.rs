//! `Idempotency-Key` on job creation (POST /api/batches, /api/calibrations, /api/tunings): a
//! client that retries a creation (its connection dropped before the answer) with the same key
//! and body gets the first answer again, the same job, instead of a second job. The same key
//! with another body is a 422; a retry while the first is still being handled, a 409. Keys are
//! per client and path, kept a day (db::idempotency).

use crate::client::Client;
use crate::db::idempotency::{self as store, Stored};
use crate::error::ApiError;
use crate::state::AppState;
use axum::body::{Body, Bytes};
use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// The paths whose POST creates a job.
pub const JOB_COLLECTIONS: [&str; 3] = ["/api/batches", "/api/calibrations", "/api/tunings"];

/// The header a replayed answer carries.
pub const REPLAYED: &str = "idempotent-replayed";

/// Forgets a key's place among those being handled when the request ends (answered or not).
struct InFlight {
    set: std::sync::Arc<std::sync::Mutex<std::collections::HashSet<(String, String, String)>>>,
    id: (String, String, String),
}

impl Drop for InFlight {
    fn drop(&mut self) {
        self.set.lock().unwrap_or_else(|p| p.into_inner()).remove(&self.id);
    }
}

pub async fn layer(State(st): State<AppState>, req: Request, next: Next) -> Response {
    let applies = req.method() == axum::http::Method::POST && JOB_COLLECTIONS.contains(&req.uri().path());
    let Some(key) = req.headers().get("idempotency-key").filter(|_| applies).cloned() else {
        return next.run(req).await;
    };
    match idempotent(st, key, req, next).await {
        Ok(r) | Err(r) => r,
    }
}

async fn idempotent(st: AppState, key: HeaderValue, req: Request, next: Next) -> Result<Response, Response> {
    let key = key
        .to_str()
        .ok()
        .filter(|k| (1..=255).contains(&k.len()) && k.bytes().all(|b| b.is_ascii_graphic()))
        .ok_or_else(|| {
            ApiError::field("Idempotency-Key", "must be 1 to 255 visible ASCII characters (a UUID, say)")
                .into_response()
        })?
        .to_string();
    let (mut parts, body) = req.into_parts();
    let client = {
        use axum::extract::FromRequestParts;
        let Ok(c) = Client::from_request_parts(&mut parts, &()).await;
        c.writer(0).id
    };
    let path = parts.uri.path().to_string();
    let bytes: Bytes = axum::body::to_bytes(body, st.config.body_limit).await.map_err(|e| {
        ApiError::TooLarge(format!("the body could not be read within the server's limit: {e}")).into_response()
    })?;
    let body_hash = format!("{:016x}", crate::db::fnv1a(bytes.iter().copied()));
    // One request per key at a time.
    let id = (client.clone(), key.clone(), path.clone());
    if !st.idempotent.lock().unwrap_or_else(|p| p.into_inner()).insert(id.clone()) {
        return Err(ApiError::IdempotencyKeyInUse.into_response());
    }
    let _held = InFlight { set: st.idempotent.clone(), id };
    let (c, k, p) = (client.clone(), key.clone(), path.clone());
    let earlier =
        st.db.call(move |db| store::find(db, &c, &k, &p)).await.map_err(|e| ApiError::from(e).into_response())?;
    if let Some(first) = earlier {
        if first.body_hash != body_hash {
            return Err(ApiError::IdempotencyKeyReused.into_response());
        }
        return Ok(replay(&first));
    }
    let resp = next.run(Request::from_parts(parts, Body::from(bytes))).await;
    if resp.status() != StatusCode::ACCEPTED {
        // Refusals are not remembered: the client may fix the request and send it again.
        return Ok(resp);
    }
    let (head, body) = resp.into_parts();
    let answer = axum::body::to_bytes(body, usize::MAX).await.map_err(|e| ApiError::internal(e).into_response())?;
    let stored = Stored {
        body_hash,
        status: head.status.as_u16(),
        location: head.headers.get(header::LOCATION).and_then(|v| v.to_str().ok()).map(String::from),
        response: String::from_utf8_lossy(&answer).into_owned(),
    };
    let remembered = stored.clone();
    // The job is started: a key that could not be remembered is logged, not answered as a
    // failure (which a client would retry, starting a second job).
    if let Err(e) = st.db.call(move |db| store::store(db, &client, &key, &path, &remembered)).await {
        tracing::error!(error = %e, "an idempotency key could not be stored; its job runs");
    }
    Ok(Response::from_parts(head, Body::from(answer)))
}

/// The first answer again, marked as replayed.
fn replay(first: &Stored) -> Response {
    let mut r = Response::new(Body::from(first.response.clone()));
    *r.status_mut() = StatusCode::from_u16(first.status).unwrap_or(StatusCode::ACCEPTED);
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    if let Some(at) = first.location.as_deref().and_then(|l| HeaderValue::from_str(l).ok()) {
        h.insert(header::LOCATION, at);
    }
    h.insert(REPLAYED, HeaderValue::from_static("true"));
    r
}
