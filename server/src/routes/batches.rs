//! /api/batches: variants or full-factorial sweeps, run in parallel, stored, streamed.

use super::prefixed;
use crate::batches::{Progress, Status, Variant};
use crate::db::now;
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiPath, ApiSourced};
use crate::state::AppState;
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use ridelab_core::metrics::METRIC_NAMES;
use ridelab_core::{apply_overrides, Mode};
use rusqlite::{params, OptionalExtension};
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/api/batches", axum::routing::post(create))
        .route("/api/batches/{id}", get(status).delete(cancel))
        .route("/api/batches/{id}/events", get(events))
        .route("/api/batches/{id}/results.csv", get(csv))
}

fn default_modes() -> Vec<Mode> {
    vec![Mode::None, Mode::Arc, Mode::Prc]
}

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchOptions {
    /// Explicit variants, each a map of dotted-path overrides.
    #[serde(default)]
    pub variants: Option<Vec<BTreeMap<String, Value>>>,
    /// Or a full-factorial sweep over these axes.
    #[serde(default)]
    pub sweep: Option<Vec<crate::batches::SweepAxis>>,
    /// Modes (default all three).
    #[serde(default = "default_modes")]
    pub modes: Vec<Mode>,
}

async fn create(
    State(st): State<AppState>,
    ApiSourced(src, req): ApiSourced<BatchOptions>,
) -> ApiResult<(StatusCode, Json<Value>)> {
    let base = src.resolve(&st.db, "").await?;
    let modes = super::unique_modes(req.modes)?;
    let (columns, list) = crate::batches::expand(req.variants, req.sweep, st.config.max_variants)?;
    // Every variant is validated before anything is stored or run.
    let mut variants = Vec::with_capacity(list.len());
    let mut seconds = 0.0;
    let mut steps = 0.0;
    for (i, ov) in list.into_iter().enumerate() {
        let s = if ov.is_empty() {
            base.clone()
        } else {
            apply_overrides(&base, &super::overrides(&ov)).map_err(|e| prefixed(e, &format!("variants[{i}].")))?
        };
        seconds += s.sim.duration * modes.len() as f64;
        steps += (s.sim.duration / s.sim.dt).round() * modes.len() as f64;
        variants.push(Variant { overrides: ov, scenario: s });
    }
    if steps > st.config.max_queued_steps as f64 {
        return Err(ApiError::Limit {
            path: "sweep".into(),
            detail: format!(
                "{steps:.0} plant steps (variants × modes × duration/dt) exceed this server's limit of {} per batch",
                st.config.max_queued_steps
            ),
        });
    }
    super::reserve_work(&st, seconds)?;
    let total = variants.len() * modes.len();
    let request = json!({ "columns": columns, "modes": modes, "base": base });
    let cols = serde_json::to_string(&columns).map_err(ApiError::internal)?;
    let req_text = request.to_string();
    let inserted = st
        .db
        .call(move |c| {
            c.execute(
                "INSERT INTO batches (status, total, request, columns, model_version, created_at) VALUES ('queued', ?1, ?2, ?3, ?4, ?5)",
                params![total as i64, req_text, cols, ridelab_core::MODEL_VERSION, now()],
            )?;
            Ok(c.last_insert_rowid())
        })
        .await;
    let id = match inserted {
        Ok(id) => id,
        Err(e) => {
            st.batches.release(seconds);
            return Err(e);
        }
    };
    st.batches.start(id, variants, modes.clone(), seconds);
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({
            "id": id, "status": "queued", "done": 0, "total": total, "modes": modes, "columns": columns,
            "links": {
                "self": format!("/api/batches/{id}"),
                "events": format!("/api/batches/{id}/events"),
                "csv": format!("/api/batches/{id}/results.csv"),
            }
        })),
    ))
}

struct Stored {
    progress: Progress,
    columns: Vec<String>,
    modes: Vec<Mode>,
    created_at: String,
    finished_at: Option<String>,
    model_version: String,
}

async fn load(st: &AppState, id: i64) -> ApiResult<Stored> {
    let row = st
        .db
        .call(move |c| {
            Ok::<_, crate::db::StoreError>(c.query_row(
                "SELECT status, total, done, request, columns, created_at, finished_at, model_version FROM batches WHERE id = ?1",
                params![id],
                |r| {
                    Ok((
                        r.get::<_, String>(0)?,
                        r.get::<_, i64>(1)?,
                        r.get::<_, i64>(2)?,
                        r.get::<_, String>(3)?,
                        r.get::<_, String>(4)?,
                        r.get::<_, String>(5)?,
                        r.get::<_, Option<String>>(6)?,
                        r.get::<_, String>(7)?,
                    ))
                },
            )
            .optional()?)
        })
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("batch {id}")))?;
    let (status, total, done, request, columns, created_at, finished_at, model_version) = row;
    let request: Value = serde_json::from_str(&request).map_err(ApiError::internal)?;
    let modes: Vec<Mode> = serde_json::from_value(request["modes"].clone()).map_err(ApiError::internal)?;
    let progress = st.batches.progress(id).unwrap_or(Progress {
        id,
        status: Status::parse(&status),
        done: done as usize,
        total: total as usize,
    });
    Ok(Stored {
        progress,
        columns: serde_json::from_str(&columns).map_err(ApiError::internal)?,
        modes,
        created_at,
        finished_at,
        model_version,
    })
}

type ResultRow = (i64, String, String, Option<String>, Option<String>);

async fn rows(st: &AppState, id: i64) -> ApiResult<Vec<ResultRow>> {
    st.db
        .call(move |c| {
            let mut stmt = c.prepare(
                "SELECT variant, mode, overrides, metrics, error FROM batch_results WHERE batch_id = ?1 ORDER BY variant, mode",
            )?;
            let r = stmt
                .query_map(params![id], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)))?
                .collect::<Result<Vec<_>, _>>()?;
            Ok(r)
        })
        .await
}

async fn status(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<Value>> {
    let b = load(&st, id).await?;
    let mut out = json!({
        "id": id, "status": b.progress.status, "done": b.progress.done, "total": b.progress.total,
        "modes": b.modes, "columns": b.columns, "created_at": b.created_at, "finished_at": b.finished_at,
        "model_version": b.model_version,
    });
    if b.progress.finished() {
        let table: Vec<Value> = rows(&st, id)
            .await?
            .into_iter()
            .map(|(variant, mode, ov, metrics, error)| {
                json!({
                    "variant": variant,
                    "mode": mode,
                    "overrides": serde_json::from_str::<Value>(&ov).unwrap_or(Value::Null),
                    "metrics": metrics.and_then(|m| serde_json::from_str::<Value>(&m).ok()),
                    "error": error,
                })
            })
            .collect();
        out["rows"] = Value::Array(table);
    }
    Ok(Json(out))
}

async fn cancel(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let b = load(&st, id).await?;
    if !b.progress.finished() && st.batches.cancel(id) {
        return Ok((StatusCode::OK, Json(json!({"id": id, "status": "cancelling"}))).into_response());
    }
    st.db
        .call(move |c| Ok::<_, crate::db::StoreError>(c.execute("DELETE FROM batches WHERE id = ?1", params![id])?))
        .await?;
    Ok(StatusCode::NO_CONTENT.into_response())
}

async fn events(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let b = load(&st, id).await?;
    let rx = st.batches.subscribe(id);
    let mut stop = st.shutdown.subscribe();
    // Ends when the server shuts down, so that a watching client never holds the process.
    let stream = futures_util::StreamExt::take_until(async_stream(b.progress, rx), async move {
        let _ = stop.wait_for(|down| *down).await;
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()).into_response())
}

/// `progress` events while the batch runs (at most every 100 ms), then one `end`.
fn async_stream(
    first: Progress,
    rx: Option<tokio::sync::watch::Receiver<Progress>>,
) -> impl futures_util::Stream<Item = Result<Event, std::convert::Infallible>> {
    let ev = |name: &str, p: &Progress| Event::default().event(name).data(serde_json::to_string(p).unwrap_or_default());
    futures_util::stream::unfold((Some(first), rx, false), move |(pending, mut rx, ended)| async move {
        if ended {
            return None;
        }
        if let Some(p) = pending {
            let name = if p.finished() { "end" } else { "progress" };
            let fin = p.finished() || rx.is_none();
            return Some((Ok(ev(name, &p)), (None, rx, fin)));
        }
        let r = rx.as_mut()?;
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        let p = if r.changed().await.is_ok() { r.borrow_and_update().clone() } else { r.borrow().clone() };
        let fin = p.finished();
        Some((Ok(ev(if fin { "end" } else { "progress" }, &p)), (None, rx, fin)))
    })
}

async fn csv(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let b = load(&st, id).await?;
    let mut out = String::from("variant");
    for c in &b.columns {
        out.push(',');
        out.push_str(c);
    }
    out.push_str(",mode");
    for m in METRIC_NAMES {
        out.push(',');
        out.push_str(m);
    }
    out.push_str(",error\n");
    for (variant, mode, ov, metrics, error) in rows(&st, id).await? {
        let ov: BTreeMap<String, Value> = serde_json::from_str(&ov).unwrap_or_default();
        out.push_str(&variant.to_string());
        for c in &b.columns {
            out.push(',');
            if let Some(v) = ov.get(c) {
                out.push_str(&csv_field(&v.to_string()));
            }
        }
        out.push(',');
        out.push_str(&mode);
        let m: Option<Value> = metrics.and_then(|m| serde_json::from_str(&m).ok());
        for name in METRIC_NAMES {
            out.push(',');
            if let Some(v) = m.as_ref().and_then(|m| m[name].as_f64()) {
                out.push_str(&v.to_string());
            }
        }
        out.push(',');
        out.push_str(&csv_field(error.as_deref().unwrap_or("")));
        out.push('\n');
    }
    Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], out).into_response())
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
