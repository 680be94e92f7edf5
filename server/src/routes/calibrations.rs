//! /api/calibrations: fit physics parameters to measured runs (least squares), as a persisted
//! job: 202 with its id at once; progress from GET and as server-sent events; cancel while it
//! waits or runs; the result kept across restarts (a calibration cut off by a stop is marked
//! `interrupted`).

use crate::db::searches::{self as store, Kind};
use crate::error::{ApiError, ApiResult};
use crate::extract::ApiSourced;
use crate::jobs::search::{Ended, SearchProgress};
use crate::state::AppState;
use axum::extract::State;
use axum::response::Response;
use axum::routing::post;
use axum::Router;
use ridelab_analysis::calibrate::{
    calibrate_cancellable, CalibrationError, CalibrationSpec, MeasuredRunSpec, Parameter,
};
use ridelab_model::Mode;
use serde::Deserialize;
use serde_json::json;

pub fn router() -> Router<AppState> {
    Router::new().route("/api/calibrations", post(create)).merge(super::searches::router(Kind::Calibration))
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
    client: crate::client::Client,
    ApiSourced(src, req): ApiSourced<CalibrationOptions>,
) -> ApiResult<Response> {
    let base = src.resolve(&st.db, "").await?;
    let spec = CalibrationSpec {
        mode: req.mode,
        parameters: req.parameters,
        signals: req.signals,
        max_evaluations: req.max_evaluations,
        runs: req.runs,
    };
    let (runs, cal) = spec.prepare(&base).map_err(api_error)?;
    // Every evaluation runs each measured run's scenario and keeps its series (the fit reads
    // them): each within the per-run limits, the whole within the queue's steps.
    for (i, r) in runs.iter().enumerate() {
        crate::limits::check_run(&st.config, &r.scenario, 1, true, "scenario.", &format!("measured run {i}"))?;
    }
    crate::limits::check_job_steps(
        &st.config,
        CalibrationSpec::work_steps(&runs, &cal),
        "max_evaluations",
        "runs × evaluations × (parameters + 1) × duration/dt",
    )?;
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
    if let Err(e) = ridelab_analysis::calibrate::check(&runs, &cal) {
        return Err(api_error(e));
    }
    // Calibrations book the work budget's simulated seconds (429 when it is full),
    // and one computes per batch worker at a time; the rest wait as `queued`.
    let booking = st.budget.reserve(seconds, client)?;
    let mut detail = serde_json::Map::new();
    detail.insert("cost".into(), serde_json::Value::Null);
    let progress = SearchProgress::queued(0, spec.max_evaluations, detail).stored();
    let progress_text = progress.to_string();
    let request = serde_json::to_string(&json!({
        "mode": spec.mode, "parameters": spec.parameters, "signals": spec.signals,
        "max_evaluations": spec.max_evaluations, "runs": spec.runs.len(),
    }))
    .expect("request serializes");
    let (id, created_at) =
        match st.db.call(move |c| store::insert(c, Kind::Calibration, &request, &progress_text)).await {
            Ok(row) => row,
            Err(e) => return Err(e.into()),
        };
    let mut detail = serde_json::Map::new();
    detail.insert("cost".into(), serde_json::Value::Null);
    let first = SearchProgress::queued(id, cal.max_evaluations, detail);
    let work: crate::jobs::search::Work = Box::new(move |report, cancel| {
        let progress = |p: ridelab_analysis::calibrate::Progress| {
            let mut detail = serde_json::Map::new();
            detail.insert("cost".into(), json!(Some(p.cost).filter(|c| c.is_finite())));
            report(p.evaluations, detail);
        };
        match calibrate_cancellable(&runs, &cal, &progress, Some(cancel)) {
            Ok(r) => {
                serde_json::to_value(&r).map_err(|e| Ended::Failed(format!("the result could not be serialised: {e}")))
            }
            Err(e @ CalibrationError::Cancelled { .. }) => Err(Ended::Cancelled(e.to_string())),
            Err(e) => Err(Ended::Failed(e.to_string())),
        }
    });
    st.searches.start(Kind::Calibration, first, work, booking);
    Ok(super::searches::accepted(Kind::Calibration, id, progress, created_at))
}
