//! /api/calibrations: fit physics parameters to measured runs (least squares), as a persisted
//! job: 202 with its id at once; progress from GET and as server-sent events; cancel while it
//! waits or runs; the result kept across restarts (a calibration cut off by a stop is marked
//! `interrupted`).

use crate::db::searches::Kind;
use crate::error::{ApiError, ApiResult};
use crate::extract::ApiSourced;
use crate::routes::searches::{accept, ended, NewSearch};
use crate::state::AppState;
use axum::extract::State;
use axum::response::Response;
use ridelab_analysis::calibrate::{calibrate_cancellable, CalibrationError, CalibrationSpec};
use serde_json::json;

fn api_error(e: CalibrationError) -> ApiError {
    match e {
        CalibrationError::Invalid(errors) => ApiError::Invalid(errors),
        e @ CalibrationError::Cancelled { .. } => ApiError::internal(e),
    }
}

pub(crate) async fn create(
    State(st): State<AppState>,
    client: crate::client::Client,
    ApiSourced(src, spec): ApiSourced<CalibrationSpec>,
) -> ApiResult<Response> {
    let base = src.resolve(&st.db, "").await?;
    let (runs, cal) = spec.prepare(&base).map_err(api_error)?;
    // Every evaluation runs each measured run's scenario and keeps its series (the fit reads
    // them): each within the per-run limits, the whole within the queue's steps.
    for (i, r) in runs.iter().enumerate() {
        crate::limits::check_run(&st.config, &r.scenario, 1, Some(""), "scenario.", &format!("measured run {i}"))?;
    }
    crate::limits::check_job_steps(
        &st.config,
        CalibrationSpec::work_steps(&runs, &cal),
        "max_evaluations",
        "runs × evaluations × (parameters + 1) × duration/dt",
    )?;
    // Refuse a spec whose parameters are wrong now, not in the job (cheap checks only).
    if let Err(e) = ridelab_analysis::calibrate::check(&runs, &cal) {
        return Err(api_error(e));
    }
    let request = serde_json::to_string(&json!({
        "mode": spec.mode, "parameters": spec.parameters, "signals": spec.signals,
        "max_evaluations": spec.max_evaluations, "runs": spec.runs.len(),
    }))
    .expect("request serializes");
    let mut detail = serde_json::Map::new();
    detail.insert("cost".into(), serde_json::Value::Null);
    let new = NewSearch {
        kind: Kind::Calibration,
        seconds: CalibrationSpec::work_seconds(&runs, &cal),
        counted: "runs × evaluations × (parameters + 1)",
        request,
        max_evaluations: cal.max_evaluations,
        detail,
        work: Box::new(move |report, cancel| {
            let progress = |p: ridelab_analysis::calibrate::Progress| {
                let mut detail = serde_json::Map::new();
                detail.insert("cost".into(), json!(Some(p.cost).filter(|c| c.is_finite())));
                report(p.evaluations, detail);
            };
            let outcome = calibrate_cancellable(&runs, &cal, &progress, Some(cancel));
            ended(outcome, |e| matches!(e, CalibrationError::Cancelled { .. }))
        }),
    };
    accept(&st, client, new).await
}
