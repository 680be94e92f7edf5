//! /api/sessions: stepping sessions, a controller of the harness's own in the loop. A session
//! holds one plant ([`ridelab_model::sim::Stepper`]) made from a scenario source; the harness
//! reads a sample (what a controller measures), posts the valve commands of the next samples
//! and reads what they gave, until the run's end, where the session has the run's metrics.
//! Sessions are bounded in number (`--max-sessions`), in life (closed after
//! `--session-idle-secs` unused) and in steps (the run's own length, itself within the run
//! limits); deleted at will.

use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiJson, ApiPath, ApiSourced};
use crate::jobs::sessions::Session;
pub use crate::jobs::sessions::SessionMode;
use crate::state::AppState;
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use ridelab_model::sim::{Sample, StepError, Stepper};
use ridelab_model::Metrics;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// A session's options beside its scenario source.
#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionOptions {
    /// Who commands the valve (default `external`: the harness).
    #[serde(default)]
    pub mode: SessionMode,
}

/// The commands of the next samples.
#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StepRequest {
    /// Valve commands, V, one per sample period (`sample_time`), each held over its period;
    /// each a finite number within ±`command_limit`. Ignored (but counted) by a built-in mode.
    #[schemars(with = "Vec<f64>", length(min = 1, max = 100000))]
    pub commands: Vec<serde_json::Value>,
}

/// A session as the API shows it.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct SessionState {
    pub id: i64,
    pub mode: SessionMode,
    /// The controller's period, s: each command is held this long.
    pub sample_time: f64,
    /// The samples of the whole run (at t = 0 and after each period up to the duration).
    pub samples: u64,
    /// Samples stepped so far (commands taken).
    pub stepped: u64,
    /// The valve's command limit, V.
    pub command_limit: f64,
    /// The run's duration, s.
    pub duration: f64,
    /// What the controller measures now; null once the run has ended.
    pub sample: Option<Sample>,
    /// Whether the run has ended (its duration reached).
    pub ended: bool,
    /// The run's metrics, once it has ended.
    pub metrics: Option<Metrics>,
}

/// What a step answers: the samples the commands gave, in order, and the session after them.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct StepAnswer {
    /// One per command taken (the sample at the end of its period); fewer when the run ended.
    pub samples: Vec<Sample>,
    pub session: SessionState,
}

fn state(id: i64, s: &Session) -> SessionState {
    SessionState {
        id,
        mode: s.mode,
        sample_time: s.stepper.sample_time(),
        samples: s.stepper.samples(),
        stepped: s.stepped,
        command_limit: s.stepper.command_limit(),
        duration: s.stepper.duration(),
        sample: s.stepper.sample(),
        ended: s.stepper.ended(),
        metrics: s.metrics.clone(),
    }
}

fn run_error(e: ridelab_model::RunError) -> ApiError {
    ApiError::RunFailed(e.to_string())
}

pub(crate) async fn create(
    State(st): State<AppState>,
    ApiSourced(src, opts): ApiSourced<SessionOptions>,
) -> ApiResult<Response> {
    let scenario = src.resolve(&st.db, "").await?;
    // A session's run is a run: within the per-run limits (its series are not kept).
    crate::limits::check_run(&st.config, &scenario, 1, None, "", "the session's run")?;
    let idle = Duration::from_secs_f64(st.config.session_idle_secs);
    st.sessions.sweep(idle);
    if st.sessions.len() >= st.config.max_sessions {
        return Err(ApiError::Busy {
            detail: format!(
                "{} stepping sessions are open, the server's most (--max-sessions): delete one, or wait for one to close ({} s unused)",
                st.config.max_sessions, st.config.session_idle_secs
            ),
            retry_after_s: 5,
        });
    }
    let mode = opts.mode;
    let stepper = tokio::task::spawn_blocking(move || Stepper::new(&scenario, mode.commander(), false))
        .await
        .map_err(ApiError::internal)?;
    let stepper = stepper.map_err(run_error)?;
    let session = Session { mode, stepper, stepped: 0, metrics: None, used: Instant::now() };
    let (id, answer) = st.sessions.insert(session, state);
    let at = format!("/api/sessions/{id}");
    Ok((StatusCode::CREATED, [(header::LOCATION, super::header_value(&at))], Json(answer)).into_response())
}

/// A session by id, the idle ones closed first.
fn open(st: &AppState, id: i64) -> ApiResult<std::sync::Arc<std::sync::Mutex<Session>>> {
    st.sessions.get(id, Duration::from_secs_f64(st.config.session_idle_secs)).ok_or_else(|| {
        ApiError::NotFound(format!("session {id} (closed after {} s unused, or deleted)", st.config.session_idle_secs))
    })
}

pub(crate) async fn get(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<SessionState>> {
    let session = open(&st, id)?;
    let mut s = session.lock().unwrap_or_else(|p| p.into_inner());
    s.used = Instant::now();
    Ok(Json(state(id, &s)))
}

pub(crate) async fn remove(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<StatusCode> {
    open(&st, id)?;
    st.sessions.remove(id);
    Ok(StatusCode::NO_CONTENT)
}

pub(crate) async fn step(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiJson(req): ApiJson<StepRequest>,
) -> ApiResult<Json<StepAnswer>> {
    let session = open(&st, id)?;
    // Every command checked before any is taken: a bad one changes nothing.
    let limit = session.lock().unwrap_or_else(|p| p.into_inner()).stepper.command_limit();
    if req.commands.is_empty() || req.commands.len() > 100_000 {
        return Err(ApiError::field("commands", "must hold 1 to 100 000 commands"));
    }
    let mut commands = Vec::with_capacity(req.commands.len());
    let mut errors = Vec::new();
    for (i, c) in req.commands.iter().enumerate() {
        match c.as_f64().filter(|v| v.is_finite() && v.abs() <= limit) {
            Some(v) => commands.push(v),
            None => errors.push(ridelab_model::FieldError {
                path: format!("commands[{i}]"),
                rule: format!(
                    "must be a finite number of volts within ±{limit} V (the valve's command limit), not {c}"
                ),
            }),
        }
        if errors.len() >= 10 {
            break;
        }
    }
    if !errors.is_empty() {
        return Err(ApiError::Invalid(errors));
    }
    // The steps off the async workers (a long list is a whole run's work).
    let answer = tokio::task::spawn_blocking(move || {
        let mut s = session.lock().unwrap_or_else(|p| p.into_inner());
        s.used = Instant::now();
        if s.stepper.ended() {
            return Err(ApiError::Conflict(format!("session {id}'s run has ended: nothing more to step")));
        }
        let mut samples = Vec::with_capacity(commands.len());
        for u in commands {
            match s.stepper.step(u) {
                Ok(Some(sample)) => {
                    s.stepped += 1;
                    samples.push(sample);
                }
                Ok(None) => {
                    s.stepped += 1;
                    s.metrics = s.stepper.result().and_then(|r| r.as_ref().ok()).map(|r| r.metrics.clone());
                    break;
                }
                Err(StepError::Run(e)) => return Err(run_error(e)),
                Err(e) => return Err(ApiError::Conflict(e.to_string())),
            }
        }
        Ok(StepAnswer { samples, session: state(id, &s) })
    })
    .await
    .map_err(ApiError::internal)??;
    Ok(Json(answer))
}
