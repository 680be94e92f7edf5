//! /api/scenarios: stored, versioned scenarios.

use crate::db::scenarios::{self as store, Updated};
use crate::db::{Revision, RevisionInfo, ScenarioSummary};
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiJson, ApiPath};
use crate::state::AppState;
use axum::extract::{Query, State};
use axum::http::StatusCode;
use axum::Json;
use ridelab_model::scenario_from_value;
use serde::{Deserialize, Serialize};

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateScenario {
    /// 1 to 200 characters, at least one visible, no control characters.
    #[schemars(length(min = 1, max = 200))]
    pub name: String,
    /// At most 10 000 characters.
    #[serde(default)]
    #[schemars(length(max = 10000))]
    pub description: String,
    /// The scenario (any subset; missing fields take the defaults, stored resolved).
    #[schemars(with = "ridelab_model::Scenario")]
    pub scenario: serde_json::Value,
}

#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct UpdateScenario {
    /// The revision the client edited; a stale one gets 409 and nothing is written.
    pub revision: i64,
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub description: Option<String>,
    #[schemars(with = "ridelab_model::Scenario")]
    pub scenario: serde_json::Value,
}

#[derive(Debug, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ScenarioPage {
    pub items: Vec<ScenarioSummary>,
    pub total: i64,
    pub limit: i64,
    pub offset: i64,
}

/// One page of a scenario's revisions, oldest first.
#[derive(Debug, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RevisionList {
    pub id: i64,
    pub items: Vec<RevisionInfo>,
    /// The next page's path, while more revisions follow.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next: Option<String>,
}

/// `?after=N&limit=L`: revisions numbered above N (default 0), at most L (1 to 1000, default 100).
#[derive(Debug, Deserialize)]
pub struct RevisionQuery {
    #[serde(default)]
    after: Option<i64>,
    #[serde(default)]
    limit: Option<i64>,
}

/// Most characters in a description.
pub const DESCRIPTION_MAX_CHARS: usize = 10_000;

fn check_description(d: &str) -> ApiResult<()> {
    if d.chars().count() > DESCRIPTION_MAX_CHARS {
        return Err(ApiError::field("description", format!("must be at most {DESCRIPTION_MAX_CHARS} characters")));
    }
    Ok(())
}

#[derive(Debug, Deserialize)]
pub struct ListQuery {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    limit: Option<i64>,
    #[serde(default)]
    offset: Option<i64>,
}

fn check_name(name: &str) -> ApiResult<()> {
    if name.chars().count() > 200 {
        return Err(ApiError::field("name", "must be 1 to 200 characters"));
    }
    if name.chars().any(char::is_control) {
        return Err(ApiError::field("name", "must not contain control characters (tabs, newlines, ...)"));
    }
    // Whitespace and invisible format characters (zero-width space and joiners, BOM) alone.
    let invisible = |c: char| {
        c.is_whitespace() || matches!(c, '\u{200b}'..='\u{200f}' | '\u{2060}'..='\u{2064}' | '\u{feff}' | '\u{00ad}')
    };
    if name.chars().all(invisible) {
        return Err(ApiError::field("name", "must have a visible character"));
    }
    Ok(())
}

/// Validate with wasm-core and return the resolved scenario's JSON text.
fn resolved(v: serde_json::Value) -> ApiResult<String> {
    if !v.is_object() {
        return Err(ApiError::field("scenario", "must be a JSON object"));
    }
    let s = scenario_from_value(v).map_err(|e| super::prefixed(e, "scenario."))?;
    serde_json::to_string(&s).map_err(ApiError::internal)
}

pub(crate) async fn create(
    State(st): State<AppState>,
    client: crate::client::Client,
    ApiJson(req): ApiJson<CreateScenario>,
) -> ApiResult<(StatusCode, Json<ScenarioSummary>)> {
    check_name(&req.name)?;
    check_description(&req.description)?;
    let body = resolved(req.scenario)?;
    let writer = client.writer(st.config.max_stored_bytes_per_client);
    let summary = st.db.call(move |c| store::insert(c, &writer, &req.name, &req.description, &body)).await?;
    Ok((StatusCode::CREATED, Json(summary)))
}

pub(crate) async fn list(
    State(st): State<AppState>,
    q: Result<Query<ListQuery>, axum::extract::rejection::QueryRejection>,
) -> ApiResult<Json<ScenarioPage>> {
    let Query(q) = q.map_err(|e| ApiError::field("query", e.body_text()))?;
    let limit = q.limit.unwrap_or(50);
    let offset = q.offset.unwrap_or(0);
    if !(1..=500).contains(&limit) {
        return Err(ApiError::field("limit", "must be between 1 and 500"));
    }
    if offset < 0 {
        return Err(ApiError::field("offset", "must be >= 0"));
    }
    let name = q.name.unwrap_or_default();
    if name.chars().count() > 200 {
        return Err(ApiError::field("name", "a name filter has at most 200 characters"));
    }
    let (items, total) = st.db.call(move |c| store::list(c, &name, limit, offset)).await?;
    let page = ScenarioPage { items, total, limit, offset };
    Ok(Json(page))
}

pub(crate) async fn latest(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<Revision>> {
    let r = st.db.call(move |c| store::revision(c, id, None)).await?;
    r.map(Json).ok_or_else(|| ApiError::NotFound(format!("scenario {id}")))
}

pub(crate) async fn one_revision(
    State(st): State<AppState>,
    ApiPath((id, n)): ApiPath<(i64, i64)>,
) -> ApiResult<Json<Revision>> {
    let r = st.db.call(move |c| store::revision(c, id, Some(n))).await?;
    r.map(Json).ok_or_else(|| ApiError::NotFound(format!("scenario {id} revision {n}")))
}

pub(crate) async fn revisions(
    State(st): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    q: Result<Query<RevisionQuery>, axum::extract::rejection::QueryRejection>,
) -> ApiResult<Json<RevisionList>> {
    let Query(q) = q.map_err(|e| ApiError::field("query", e.body_text()))?;
    let after = q.after.unwrap_or(0);
    let limit = q.limit.unwrap_or(100);
    if !(1..=1000).contains(&limit) {
        return Err(ApiError::field("limit", "must be between 1 and 1000"));
    }
    if after < 0 {
        return Err(ApiError::field("after", "must be >= 0"));
    }
    let mut items = st
        .db
        .call(move |c| store::revisions(c, id, after, limit + 1))
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("scenario {id}")))?;
    // One row beyond the page says whether another follows.
    let next = if items.len() as i64 > limit {
        items.truncate(limit as usize);
        items.last().map(|r| format!("/api/scenarios/{id}/revisions?after={}&limit={limit}", r.revision))
    } else {
        None
    };
    Ok(Json(RevisionList { id, items, next }))
}

pub(crate) async fn update(
    State(st): State<AppState>,
    client: crate::client::Client,
    ApiPath(id): ApiPath<i64>,
    ApiJson(req): ApiJson<UpdateScenario>,
) -> ApiResult<Json<ScenarioSummary>> {
    if let Some(n) = &req.name {
        check_name(n)?;
    }
    if let Some(d) = &req.description {
        check_description(d)?;
    }
    let body = resolved(req.scenario)?;
    let (revision, name, description) = (req.revision, req.name, req.description);
    let writer = client.writer(st.config.max_stored_bytes_per_client);
    let summary = match st.db.call(move |c| store::update(c, &writer, id, revision, name, description, &body)).await? {
        Updated::Stored(summary) => summary,
        Updated::NotFound => return Err(ApiError::NotFound(format!("scenario {id}"))),
        Updated::Stale { stated, latest } => return Err(ApiError::StaleRevision { stated, latest }),
    };
    Ok(Json(summary))
}

pub(crate) async fn remove(State(st): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<StatusCode> {
    if !st.db.call(move |c| store::delete(c, id)).await? {
        return Err(ApiError::NotFound(format!("scenario {id}")));
    }
    Ok(StatusCode::NO_CONTENT)
}
