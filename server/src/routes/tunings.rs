//! /api/tunings: auto-tune the ride controller (CMA-ES over a scenario set, the Pareto front;
//! docs/model.md §19) as a persisted job: 202 with its id at once; progress and the current
//! front from GET and as server-sent events; cancel while it waits or runs; the result kept
//! across restarts (a tuning cut off by a stop is marked `interrupted`).

use crate::db::searches::Kind;
use crate::error::{ApiError, ApiResult};
use crate::extract::ApiJson;
use crate::routes::searches::{accept, ended, NewSearch};
use crate::state::AppState;
use axum::extract::State;
use axum::response::Response;
use ridelab_tune::{prepare, tune, TuneError, TuneSpec};
use serde_json::{json, Map, Value};

/// A tuning's progress fields beside its evaluations: the scalarisation, the feasible count
/// and the current front.
fn detail(p: Option<&ridelab_tune::Progress>, directions: usize, planned: usize) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("direction".into(), json!(p.map_or(0, |p| p.direction)));
    m.insert("directions".into(), json!(directions));
    // What the progress is a fraction of: the evaluations made in whole generations.
    m.insert("planned".into(), json!(planned));
    m.insert("feasible".into(), json!(p.map_or(0, |p| p.feasible)));
    m.insert("front".into(), json!(p.map_or(&vec![], |p| &p.front)));
    m
}

pub(crate) async fn create(
    State(st): State<AppState>,
    client: crate::client::Client,
    ApiJson(spec): ApiJson<TuneSpec>,
) -> ApiResult<Response> {
    // Checking resolves and validates the set (up to 64 scenarios; nothing runs yet: a member
    // whose no-control run fails ends the job `failed`): off the async runtime.
    let checked = spec.clone();
    let problem = tokio::task::spawn_blocking(move || prepare(&checked)).await.map_err(ApiError::internal)?;
    let problem = match problem {
        Ok(p) => p,
        Err(TuneError::Invalid(e)) => return Err(e.into()),
        Err(e) => return Err(ApiError::internal(e)),
    };
    // Every evaluation runs ARC on each member and keeps its series (the constraints read
    // them): each member within the per-run limits, the whole within the queue's steps.
    for (label, s) in problem.member_scenarios() {
        crate::limits::check_run(&st.config, s, 1, Some(""), "scenarios.scenario.", &format!("member `{label}`"))?;
    }
    crate::limits::check_job_steps(
        &st.config,
        problem.work_steps(),
        "max_evaluations",
        "evaluations × the set's plant steps",
    )?;
    let (directions, planned) = (problem.directions(), problem.planned_evaluations());
    let new = NewSearch {
        kind: Kind::Tuning,
        seconds: problem.work_seconds(),
        counted: "evaluations × the set's duration",
        request: serde_json::to_string(&spec).expect("a spec serializes"),
        max_evaluations: problem.max_evaluations(),
        detail: detail(None, directions, planned),
        work: Box::new(move |report, cancel| {
            let progress = |p: &ridelab_tune::Progress| report(p.evaluations, detail(Some(p), directions, planned));
            ended(tune(&problem, &progress, Some(cancel)), |e| matches!(e, TuneError::Cancelled { .. }))
        }),
    };
    accept(&st, client, new).await
}
