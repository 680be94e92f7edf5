//! /api/robustness: a Monte Carlo study of a scenario's gains (docs/model.md §17), computed
//! through the run queue like a run (the deadline, cancel on disconnect, 429 when full), sized
//! by the per-request limit of simulated seconds.

use crate::error::{ApiError, ApiResult};
use crate::extract::ApiSourced;
use crate::state::AppState;
use axum::extract::State;
use axum::Json;
use ridelab_analysis::robust::{check, study_cancellable, RobustReport, RobustSpec};

/// Simulated seconds and plant steps a study may take, as a multiple of the per-run limits
/// (`--max-run-seconds`, `--max-run-steps`): with the defaults, 6 000 s (200 samples × 3 modes
/// × 10 s, about three seconds of CPU) and 3e7 steps. Larger studies belong to `ridelab robust`.
pub const STUDY_RUN_LIMITS: f64 = 10.0;

pub(crate) async fn create(
    State(st): State<AppState>,
    client: crate::client::Client,
    ApiSourced(src, spec): ApiSourced<RobustSpec>,
) -> ApiResult<Json<RobustReport>> {
    let s = src.resolve(&st.db, "").await?;
    let (_, modes) = check(&s, &spec)?;
    // Each sample is one run of every mode (no series kept): within the per-run limits, and
    // the study within STUDY_RUN_LIMITS runs' worth of simulated seconds and plant steps.
    let run = crate::limits::check_run(&st.config, &s, modes.len(), None, "scenario.", "each sample")?;
    let n = spec.samples as f64;
    let (seconds, steps) = (n * run.seconds, n * run.steps);
    let (limit, step_limit) =
        (STUDY_RUN_LIMITS * st.config.max_run_seconds, STUDY_RUN_LIMITS * st.config.max_run_steps as f64);
    if seconds > limit || steps > step_limit {
        return Err(ApiError::Limit {
            path: "samples".into(),
            detail: format!(
                "{seconds:.0} simulated seconds and {steps:.0} plant steps (samples × modes × the run's) exceed this \
                 server's limit of {limit:.0} s and {step_limit:.0} steps per study; run larger studies with `ridelab robust`"
            ),
        });
    }
    // Its answer: each draw's metrics, about a kilobyte a mode, beside a run's answer.
    let scenario_bytes = serde_json::to_vec(&s).map_err(ApiError::internal)?.len();
    let answer = crate::limits::answer_bound(run, modes.len(), false, 0, scenario_bytes)
        + 1024 * spec.samples as u64 * modes.len() as u64;
    if !st.runs.answer_fits(answer) {
        return Err(ApiError::Limit {
            path: "samples".into(),
            detail: format!(
                "the study's answer may take {} MiB, more than this server's room for answers of {} MiB (--max-answer-mib)",
                answer.div_ceil(1 << 20),
                st.config.max_answer_bytes >> 20
            ),
        });
    }
    let _answer = st.runs.book(client, answer).await?;
    let report = st
        .runs
        .run(client, move |cancel| study_cancellable(&s, &spec, &|_, _| {}, Some(cancel)))
        .await??
        .ok_or_else(|| ApiError::Deadline("the study was stopped".into()))?;
    Ok(Json(report))
}
