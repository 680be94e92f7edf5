//! /api/calibrations: fit physics parameters to measured runs (least squares), as a persisted
//! job: 202 with its id at once; progress from GET and as server-sent events; cancel while it
//! waits or runs; the result kept across restarts (a calibration cut off by a stop is marked
//! `interrupted`).

use crate::calibrations::CalibrationProgress;
use crate::db::calibrations as store;
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiPath, ApiSourced};
use crate::state::AppState;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use ridelab_core::calibrate::{CalibrationError, CalibrationSpec, MeasuredRunSpec, Parameter};
use ridelab_core::Mode;
use serde::Deserialize;
use serde_json::{json, Value};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/api/calibrations", post(create))
        .route("/api/calibrations/{id}", get(status).delete(remove))
        .route("/api/calibrations/{id}/cancel", post(cancel))
        .route("/api/calibrations/{id}/events", get(events))
}

fn default_mode() -> Mode {
    Mode::None
}
fn default_evaluations() -> usize {
    200
}

/// A calibration: the base scenario (exactly one of `scenario`, `scenario_id`, `preset`, then
/// `set`), the parameters to fit with their bounds, and one or more measured runs as CSV.
#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationOptions {
    /// Ride control the runs were recorded with (default none).
    #[serde(default = "default_mode")]
    pub mode: Mode,
    /// Parameters to fit: [{path, min, max, start?}].
    pub parameters: Vec<Parameter>,
    /// Signals to fit on (default: every measured one): cabin_acc, p_a, p_b, boom_angle.
    #[serde(default)]
    pub signals: Option<Vec<String>>,
    /// Most residual evaluations (default 200).
    #[serde(default = "default_evaluations")]
    pub max_evaluations: usize,
    /// Measured runs: [{csv, set}].
    pub runs: Vec<MeasuredRunSpec>,
}

fn api_error(e: CalibrationError) -> ApiError {
    match e {
        CalibrationError::Invalid(errors) => ApiError::Invalid(errors),
        e @ CalibrationError::Cancelled { .. } => ApiError::internal(e),
    }
}

async fn create(
    State(st): State<AppState>,
    ApiSourced(src, req): ApiSourced<CalibrationOptions>,
) -> ApiResult<impl IntoResponse> {
    let base = src.resolve(&st.db, "").await?;
    let spec = CalibrationSpec {
        mode: req.mode,
        parameters: req.parameters,
        signals: req.signals,
        max_evaluations: req.max_evaluations,
        runs: req.runs,
    };
    let (runs, cal) = spec.prepare(&base).map_err(api_error)?;
    let seconds = CalibrationSpec::work_seconds(&runs, &cal);
    if seconds > st.config.max_queued_seconds {
        return Err(ApiError::Limit {
            path: "max_evaluations".into(),
            detail: format!(
                "up to {seconds:.0} simulated seconds (runs × evaluations × (parameters + 1)) exceeds this server's limit of {} s",
                st.config.max_queued_seconds
            ),
        });
    }
    // Refuse a spec whose parameters are wrong now, not in the job (cheap checks only).
    if let Err(e) = ridelab_core::calibrate::check(&runs, &cal) {
        return Err(api_error(e));
    }
    // Calibrations share the batch queue's budget of simulated seconds (429 when it is full),
    // and one computes per batch worker at a time; the rest wait as `queued`.
    super::reserve_work(&st, seconds)?;
    let release = {
        let batches = st.batches.clone();
        move || {
            batches.release(seconds);
        }
    };
    let progress = CalibrationProgress {
        id: 0,
        status: crate::db::Status::Queued,
        evaluations: 0,
        max_evaluations: spec.max_evaluations,
        cost: None,
    }
    .stored();
    let progress_text = progress.to_string();
    let request = serde_json::to_string(&json!({
        "mode": spec.mode, "parameters": spec.parameters, "signals": spec.signals,
        "max_evaluations": spec.max_evaluations, "runs": spec.runs.len(),
    }))
    .expect("request serializes");
    let (id, created_at) = match st.db.call(move |c| store::insert(c, &request, &progress_text)).await {
        Ok(row) => row,
        Err(e) => {
            release();
            return Err(e.into());
        }
    };
    st.calibrations.start(id, runs, cal, release);
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({
            "id": id, "status": "queued", "progress": progress, "model_version": ridelab_core::MODEL_VERSION,
            "created_at": created_at, "links": {
                "self": format!("/api/calibrations/{id}"),
                "events": format!("/api/calibrations/{id}/events"),
                "cancel": format!("/api/calibrations/{id}/cancel"),
            },
        })),
    ))
}

/// A calibration's stored row, with its live progress while it is active.
async fn load(st: &AppState, id: i64) -> ApiResult<(store::CalibrationRow, CalibrationProgress)> {
    let row = st
        .db
        .call(move |c| store::load(c, id))
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("calibration {id}")))?;
    let progress = st.calibrations.progress(id).unwrap_or_else(|| {
        let stored: Value = serde_json::from_str(&row.progress).unwrap_or(Value::Null);
        let count = |k: &str| stored[k].as_u64().unwrap_or(0) as usize;
        CalibrationProgress {
            id,
            status: row.status,
            evaluations: count("evaluations"),
            max_evaluations: count("max_evaluations"),
            cost: stored["cost"].as_f64(),
        }
    });
    Ok((row, progress))
}

async fn status(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<Value>> {
    let (row, progress) = load(&st, id).await?;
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

/// Stop a queued or running calibration; it ends `cancelled` (409 if it has already ended).
async fn cancel(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let (_, progress) = load(&st, id).await?;
    if progress.status.finished() || !st.calibrations.cancel(id) {
        return Err(ApiError::Conflict(format!(
            "calibration {id} has already ended ({}): there is nothing to cancel",
            progress.status.name()
        )));
    }
    Ok((StatusCode::ACCEPTED, Json(json!({"id": id, "status": "cancelling"}))).into_response())
}

/// As for batches: cancel an active calibration (200), or delete an ended one (204).
async fn remove(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let (_, progress) = load(&st, id).await?;
    if !progress.status.finished() && st.calibrations.cancel(id) {
        return Ok((StatusCode::OK, Json(json!({"id": id, "status": "cancelling"}))).into_response());
    }
    st.db.call(move |c| store::delete(c, id)).await?;
    Ok(StatusCode::NO_CONTENT.into_response())
}

async fn events(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let rx = st.calibrations.subscribe(id);
    let (_, progress) = load(&st, id).await?;
    Ok(super::progress_events(&st, progress, rx))
}
