//! What calibrations and tunings share as resources: a stored row with its live progress,
//! GET, cancel, DELETE and server-sent events, each for one [`Kind`].

use crate::db::searches::{self as store, Kind};
use crate::error::{ApiError, ApiResult};
use crate::jobs::search::SearchProgress;
use crate::state::AppState;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};

/// What a new search is: its kind, its cost and how it is counted (for the 422 past the whole
/// budget), the request stored with it, its evaluations and first progress fields, its work.
pub struct NewSearch {
    pub kind: Kind,
    /// Simulated seconds it may compute, at most.
    pub seconds: f64,
    /// How `seconds` is counted, for the message past the limit.
    pub counted: &'static str,
    pub request: String,
    pub max_evaluations: usize,
    pub detail: serde_json::Map<String, Value>,
    pub work: crate::jobs::search::Work,
}

/// Accept a search: within the work budget (422 past the whole of it, 429 while it is full,
/// booked for `client`), stored queued, started; 202 with its links.
pub async fn accept(st: &AppState, client: crate::client::Client, new: NewSearch) -> ApiResult<Response> {
    let NewSearch { kind, seconds, counted, request, max_evaluations, detail, work } = new;
    if seconds > st.config.max_queued_seconds {
        return Err(ApiError::Limit {
            path: "max_evaluations".into(),
            detail: format!(
                "up to {seconds:.0} simulated seconds ({counted}) exceeds this server's limit of {} s",
                st.config.max_queued_seconds
            ),
        });
    }
    // One computes per job worker at a time; the rest wait as `queued`.
    let booking = st.budget.reserve(seconds, client)?;
    let progress = SearchProgress::queued(0, max_evaluations, detail.clone()).stored();
    let progress_text = progress.to_string();
    let writer = client.writer(st.config.max_stored_bytes_per_client);
    let (id, created_at) = st.db.call(move |c| store::insert(c, &writer, kind, &request, &progress_text)).await?;
    st.searches.start(kind, SearchProgress::queued(id, max_evaluations, detail), work, booking);
    Ok(accepted(kind, id, progress, created_at))
}

/// A search's outcome as its job ends: the result as JSON, or cancelled, or failed.
pub fn ended<T: serde::Serialize, E: std::fmt::Display>(
    outcome: Result<T, E>,
    cancelled: impl Fn(&E) -> bool,
) -> Result<Value, crate::jobs::search::Ended> {
    use crate::jobs::search::Ended;
    match outcome {
        Ok(r) => {
            serde_json::to_value(&r).map_err(|e| Ended::Failed(format!("the result could not be serialised: {e}")))
        }
        Err(e) if cancelled(&e) => Err(Ended::Cancelled(e.to_string())),
        Err(e) => Err(Ended::Failed(e.to_string())),
    }
}

/// The 202 answer to a new search: its id, first progress and links.
pub fn accepted(kind: Kind, id: i64, progress: Value, created_at: String) -> Response {
    let at = format!("{}/{id}", kind.collection());
    (
        StatusCode::ACCEPTED,
        [(axum::http::header::LOCATION, super::header_value(&at))],
        Json(json!({
            "id": id, "status": "queued", "progress": progress, "model_version": ridelab_model::MODEL_VERSION,
            "created_at": created_at, "links": {
                "self": at, "events": format!("{at}/events"), "cancel": format!("{at}/cancel"),
            },
        })),
    )
        .into_response()
}

/// A search's stored row, with its live progress while it is active.
async fn load(st: &AppState, kind: Kind, id: i64) -> ApiResult<(store::SearchRow, SearchProgress)> {
    let row = st
        .db
        .call(move |c| store::load(c, kind, id))
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("{} {id}", kind.name())))?;
    let progress = st.searches.progress(id).unwrap_or_else(|| SearchProgress::from_row(id, &row));
    Ok((row, progress))
}

pub async fn status(st: &AppState, kind: Kind, id: i64) -> ApiResult<Json<Value>> {
    let (row, progress) = load(st, kind, id).await?;
    let parse = |s: &str| serde_json::from_str::<Value>(s).unwrap_or(Value::Null);
    Ok(Json(json!({
        "id": id,
        "status": progress.status,
        "request": parse(&row.request),
        "progress": progress.stored(),
        "result": row.result.as_deref().map(parse),
        "error": row.error,
        "model_version": row.model_version,
        "created_at": row.created_at,
        "finished_at": row.finished_at,
    })))
}

/// Stop a queued or running search; it ends `cancelled` (409 if it has already ended).
pub async fn cancel(st: &AppState, kind: Kind, id: i64) -> ApiResult<Response> {
    let (_, progress) = load(st, kind, id).await?;
    if progress.status.finished() || !st.searches.cancel(id) {
        return Err(ApiError::Conflict(format!(
            "{} {id} has already ended ({}): there is nothing to cancel",
            kind.name(),
            progress.status.name()
        )));
    }
    let at = super::header_value(&format!("{}/{id}", kind.collection()));
    Ok((StatusCode::ACCEPTED, [(axum::http::header::LOCATION, at)], Json(json!({"id": id, "status": "cancelling"})))
        .into_response())
}

/// Every search of a kind, oldest first, in pages: status and evaluations (live while active).
pub async fn list(
    st: &AppState,
    kind: Kind,
    q: Result<axum::extract::Query<super::PageQuery>, axum::extract::rejection::QueryRejection>,
) -> ApiResult<Response> {
    let (after, limit) = super::PageQuery::checked(q)?;
    let rows = st.db.call(move |c| store::list(c, kind, after, limit + 1)).await?;
    let ids: Vec<i64> = rows.iter().map(|(id, _)| *id).collect();
    let items = rows
        .into_iter()
        .map(|(id, row)| {
            let p = st.searches.progress(id).unwrap_or_else(|| SearchProgress::from_row(id, &row));
            json!({"id": id, "status": p.status, "evaluations": p.evaluations, "max_evaluations": p.max_evaluations,
                "created_at": row.created_at, "finished_at": row.finished_at, "model_version": row.model_version,
                "links": {"self": format!("{}/{id}", kind.collection())}})
        })
        .collect();
    Ok(super::page(kind.collection(), items, &ids, limit))
}

/// As for batches: cancel an active search (200), or delete an ended one (204).
pub async fn remove(st: &AppState, kind: Kind, id: i64) -> ApiResult<Response> {
    let (_, progress) = load(st, kind, id).await?;
    if !progress.status.finished() && st.searches.cancel(id) {
        return Ok((StatusCode::OK, Json(json!({"id": id, "status": "cancelling"}))).into_response());
    }
    st.db.call(move |c| store::delete(c, kind, id)).await?;
    Ok(StatusCode::NO_CONTENT.into_response())
}

pub async fn events(
    st: &AppState,
    client: crate::client::Client,
    seen: super::LastEventId,
    kind: Kind,
    id: i64,
) -> ApiResult<Response> {
    let rx = st.searches.subscribe(id);
    let (_, progress) = load(st, kind, id).await?;
    Ok(super::progress_events(st, client, seen, progress, rx))
}
