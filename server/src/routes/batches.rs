//! /api/batches: variants or full-factorial sweeps, run in parallel, stored, streamed.

use super::prefixed;
use crate::db::batches::{self as store, ResultRow};
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiPath, ApiSourced};
use crate::jobs::batch::{Progress, Variant};
use crate::state::AppState;
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use ridelab_model::metrics::METRIC_NAMES;
use ridelab_model::{Mode, VariantBase};
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;

fn default_modes() -> Vec<Mode> {
    Mode::DEFAULT.to_vec()
}

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchOptions {
    /// Explicit variants, each a map of dotted-path overrides.
    #[serde(default)]
    pub variants: Option<Vec<BTreeMap<String, Value>>>,
    /// Or a full-factorial sweep over these axes.
    #[serde(default)]
    pub sweep: Option<Vec<crate::jobs::batch::SweepAxis>>,
    /// Modes (default: every mode).
    #[serde(default = "default_modes")]
    pub modes: Vec<Mode>,
}

pub(crate) async fn create(
    State(st): State<AppState>,
    client: crate::client::Client,
    ApiSourced(src, req): ApiSourced<BatchOptions>,
) -> ApiResult<Response> {
    let base = src.resolve(&st.db, "").await?;
    let modes = super::unique_modes(req.modes)?;
    let (columns, list) = crate::jobs::batch::expand(req.variants, req.sweep, st.config.max_variants)?;
    // Every variant is validated before anything is stored or run, off the async runtime
    // (20 000 variants take about 0.26 s of one core), on plain threads, one per core for a
    // long list: rayon's pools would make it wait for a running batch, search or study. The
    // first bad variant by index is the one reported.
    let prepare_base = base.clone();
    let variants = tokio::task::spawn_blocking(move || {
        let json = VariantBase::new(&prepare_base);
        let prepare = |first: usize, part: Vec<BTreeMap<String, Value>>| -> ApiResult<Vec<Variant>> {
            part.into_iter()
                .enumerate()
                .map(|(j, ov)| {
                    let scenario = if ov.is_empty() {
                        prepare_base.clone()
                    } else {
                        json.apply(&crate::source::overrides(&ov))
                            .map_err(|e| prefixed(e, &format!("variants[{}].", first + j)))?
                    };
                    Ok(Variant { overrides: ov, scenario })
                })
                .collect()
        };
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = cores.min(list.len() / 256).max(1);
        let size = list.len().div_ceil(threads).max(1);
        let mut parts = Vec::with_capacity(threads);
        let mut rest = list;
        while !rest.is_empty() {
            let tail = rest.split_off(size.min(rest.len()));
            parts.push(std::mem::replace(&mut rest, tail));
        }
        let prepare = &prepare;
        let done: Vec<ApiResult<Vec<Variant>>> = std::thread::scope(|scope| {
            let handles: Vec<_> =
                parts.into_iter().enumerate().map(|(k, part)| scope.spawn(move || prepare(k * size, part))).collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|_| Err(ApiError::internal("preparing variants panicked"))))
                .collect()
        });
        let mut variants = Vec::new();
        for part in done {
            variants.extend(part?);
        }
        Ok::<_, ApiError>(variants)
    })
    .await
    .map_err(ApiError::internal)??;
    // Each variant within the per-run limits (no series kept), as a run of its own would be.
    for (i, v) in variants.iter().enumerate() {
        crate::limits::check_run(&st.config, &v.scenario, modes.len(), None, "", &format!("variant {i}"))?;
    }
    let per_variant = modes.len() as f64;
    let seconds: f64 = variants.iter().map(|v| v.scenario.sim.duration * per_variant).sum();
    let steps: f64 = variants.iter().map(|v| (v.scenario.sim.duration / v.scenario.sim.dt).round() * per_variant).sum();
    crate::limits::check_job_steps(&st.config, steps, "sweep", "variants × modes × duration/dt")?;
    let booking = st.budget.reserve(seconds, client)?;
    let total = variants.len() * modes.len();
    let request = json!({ "columns": columns, "modes": modes, "base": base });
    let cols = serde_json::to_string(&columns).map_err(ApiError::internal)?;
    let req_text = request.to_string();
    let writer = client.writer(st.config.max_stored_bytes_per_client);
    let inserted = st.db.call(move |c| store::insert(c, &writer, total, &req_text, &cols)).await;
    // (On an error the booking is dropped, and its budget given back, with the request.)
    let id = inserted?;
    st.batches.start(id, variants, modes.clone(), booking);
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, super::header_value(&format!("/api/batches/{id}")))],
        Json(json!({
            "id": id, "status": "queued", "done": 0, "total": total, "modes": modes, "columns": columns,
            "links": {
                "self": format!("/api/batches/{id}"),
                "events": format!("/api/batches/{id}/events"),
                "cancel": format!("/api/batches/{id}/cancel"),
                "csv": format!("/api/batches/{id}/results.csv"),
            }
        })),
    )
        .into_response())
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
    let row =
        st.db.call(move |c| store::load(c, id)).await?.ok_or_else(|| ApiError::NotFound(format!("batch {id}")))?;
    let request: Value = serde_json::from_str(&row.request).map_err(ApiError::internal)?;
    let modes: Vec<Mode> = serde_json::from_value(request["modes"].clone()).map_err(ApiError::internal)?;
    let progress =
        st.batches.progress(id).unwrap_or(Progress { id, status: row.status, done: row.done, total: row.total });
    Ok(Stored {
        progress,
        columns: serde_json::from_str(&row.columns).map_err(ApiError::internal)?,
        modes,
        created_at: row.created_at,
        finished_at: row.finished_at,
        model_version: row.model_version,
    })
}

async fn rows(st: &AppState, id: i64) -> ApiResult<Vec<ResultRow>> {
    Ok(st.db.call(move |c| store::results(c, id)).await?)
}

pub(crate) async fn status(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<Value>> {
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

/// Stop a queued or running batch, keeping the rows it stored; it ends `cancelled` (409 if it
/// has already ended).
pub(crate) async fn cancel(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let b = load(&st, id).await?;
    if b.progress.finished() || !st.batches.cancel(id) {
        return Err(ApiError::Conflict(format!(
            "batch {id} has already ended ({}): there is nothing to cancel",
            b.progress.status.name()
        )));
    }
    let at = super::header_value(&format!("/api/batches/{id}"));
    Ok((StatusCode::ACCEPTED, [(header::LOCATION, at)], Json(json!({"id": id, "status": "cancelling"})))
        .into_response())
}

/// Every batch, oldest first, in pages: status and progress (live for an active one).
pub(crate) async fn list(
    State(st): State<AppState>,
    q: Result<axum::extract::Query<super::PageQuery>, axum::extract::rejection::QueryRejection>,
) -> ApiResult<Response> {
    let (after, limit) = super::PageQuery::checked(q)?;
    let rows = st.db.call(move |c| store::list(c, after, limit + 1)).await?;
    let ids: Vec<i64> = rows.iter().map(|(id, _)| *id).collect();
    let items = rows
        .into_iter()
        .map(|(id, row)| {
            let p = st.batches.progress(id).unwrap_or(Progress { id, status: row.status, done: row.done, total: row.total });
            json!({"id": id, "status": p.status, "done": p.done, "total": p.total, "created_at": row.created_at,
                "finished_at": row.finished_at, "model_version": row.model_version, "links": {"self": format!("/api/batches/{id}")}})
        })
        .collect();
    Ok(super::page("/api/batches", items, &ids, limit))
}

/// Cancel a running batch (200, as POST .../cancel does), or delete an ended one (204).
pub(crate) async fn remove(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let b = load(&st, id).await?;
    if !b.progress.finished() && st.batches.cancel(id) {
        return Ok((StatusCode::OK, Json(json!({"id": id, "status": "cancelling"}))).into_response());
    }
    st.db.call(move |c| store::delete(c, id)).await?;
    Ok(StatusCode::NO_CONTENT.into_response())
}

pub(crate) async fn events(
    State(st): State<AppState>,
    client: crate::client::Client,
    seen: super::LastEventId,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Response> {
    let rx = st.batches.subscribe(id);
    let b = load(&st, id).await?;
    Ok(super::progress_events(&st, client, seen, b.progress, rx))
}

pub(crate) async fn csv(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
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
