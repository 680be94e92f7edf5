//! /api/calibrations: fit physics parameters to measured runs (least squares), as a persisted
//! job: 202 with its id at once, progress and the result from GET, kept across restarts (a
//! calibration cut off by a stop is marked `interrupted`).

use crate::db::now;
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiPath, ApiSourced};
use crate::state::AppState;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::IntoResponse;
use axum::routing::{get, post};
use axum::{Json, Router};
use ridelab_core::calibrate::{calibrate, CalibrationError, CalibrationSpec, MeasuredRunSpec, Parameter};
use ridelab_core::Mode;
use rusqlite::{params, OptionalExtension};
use serde::Deserialize;
use serde_json::{json, Value};

pub fn router() -> Router<AppState> {
    Router::new().route("/api/calibrations", post(create)).route("/api/calibrations/{id}", get(status))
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
    let progress = json!({"evaluations": 0, "max_evaluations": spec.max_evaluations, "cost": null});
    let progress_text = progress.to_string();
    let request = serde_json::to_string(&json!({
        "mode": spec.mode, "parameters": spec.parameters, "signals": spec.signals,
        "max_evaluations": spec.max_evaluations, "runs": spec.runs.len(),
    }))
    .expect("request serializes");
    let created_at = now();
    let created = created_at.clone();
    let id = st
        .db
        .call(move |c| {
            c.execute(
                "INSERT INTO calibrations (status, request, progress, model_version, created_at) VALUES ('queued', ?1, ?2, ?3, ?4)",
                params![request, progress_text, ridelab_core::MODEL_VERSION, created],
            )?;
            Ok(c.last_insert_rowid())
        })
        .await;
    let id = match id {
        Ok(id) => id,
        Err(e) => {
            release();
            return Err(e);
        }
    };
    let db = st.db.clone();
    let slots = st.calibration_slots.clone();
    let job = move || {
        db.submit(move |c| {
            let _ = c.execute("UPDATE calibrations SET status = 'running' WHERE id = ?1", params![id]);
        });
        let progress_db = db.clone();
        // A panic in the fit must not leave the row `running`: it is caught and recorded.
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            calibrate(&runs, &cal, &|p| {
                let text = serde_json::to_string(&p).unwrap_or_default();
                progress_db.submit(move |c| {
                    let _ = c.execute("UPDATE calibrations SET progress = ?1 WHERE id = ?2", params![text, id]);
                });
            })
        }));
        let (status, result, error) = match outcome {
            Ok(Ok(r)) => match serde_json::to_string(&r) {
                Ok(text) => ("done", Some(text), None),
                Err(e) => ("failed", None, Some(format!("the result could not be serialised: {e}"))),
            },
            Ok(Err(e)) => ("failed", None, Some(e.to_string())),
            Err(_) => ("failed", None, Some("the calibration panicked (an internal error)".to_string())),
        };
        db.submit(move |c| {
            let _ = c.execute(
                "UPDATE calibrations SET status = ?1, result = ?2, error = ?3, finished_at = ?4 WHERE id = ?5",
                params![status, result, error, now(), id],
            );
        });
    };
    tokio::spawn(async move {
        // Held until the computation ends, even if the runtime stops waiting for it.
        let permit = slots.acquire_owned().await;
        let _ = tokio::task::spawn_blocking(move || {
            let _permit = permit;
            job();
            release();
        })
        .await;
    });
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({
            "id": id, "status": "queued", "progress": progress, "model_version": ridelab_core::MODEL_VERSION,
            "created_at": created_at, "links": {"self": format!("/api/calibrations/{id}")},
        })),
    ))
}

async fn status(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<Value>> {
    let row = st
        .db
        .call(move |c| {
            Ok::<_, crate::db::StoreError>(c.query_row(
                "SELECT status, request, progress, result, error, model_version, created_at, finished_at FROM calibrations WHERE id = ?1",
                params![id],
                |r| {
                    Ok((
                        r.get::<_, String>(0)?,
                        r.get::<_, String>(1)?,
                        r.get::<_, String>(2)?,
                        r.get::<_, Option<String>>(3)?,
                        r.get::<_, Option<String>>(4)?,
                        r.get::<_, String>(5)?,
                        r.get::<_, String>(6)?,
                        r.get::<_, Option<String>>(7)?,
                    ))
                },
            )
            .optional()?)
        })
        .await?;
    let Some((status, request, progress, result, error, model_version, created_at, finished_at)) = row else {
        return Err(ApiError::NotFound(format!("calibration {id}")));
    };
    let parse = |s: &str| serde_json::from_str::<Value>(s).unwrap_or(Value::Null);
    Ok(Json(json!({
        "id": id,
        "status": status,
        "request": parse(&request),
        "progress": parse(&progress),
        "result": result.as_deref().map(parse),
        "error": error,
        "model_version": model_version,
        "created_at": created_at,
        "finished_at": finished_at,
    })))
}
