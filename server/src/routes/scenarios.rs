//! /api/scenarios: stored, versioned scenarios.

use crate::db::scenarios::{self as store, Updated};
use crate::db::{Revision, RevisionInfo, ScenarioSummary};
use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiJson, ApiPath};
use crate::state::AppState;
use axum::extract::{Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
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
    /// The revision the client edited; a stale one gets 409 and nothing is written. It may
    /// instead come as an `If-Match` header (the ETag of the revision read; a stale one gets
    /// 412); one of the two is needed.
    #[serde(default)]
    pub revision: Option<i64>,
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
    /// The next page's path, while more scenarios follow.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next: Option<String>,
}

/// A revision's entity tag: `"r3"` (revisions never change, so it is a strong one).
pub fn etag(revision: i64) -> axum::http::HeaderValue {
    axum::http::HeaderValue::from_str(&format!("\"r{revision}\"")).expect("an ETag is ASCII")
}

/// The revisions an `If-Match` or `If-None-Match` header names: Any for `*`, else the
/// revisions of its strong `"rN"` tags (a weak or foreign tag matches none: RFC 9110's strong
/// comparison for If-Match). None when the header is absent.
#[derive(Debug, Clone, PartialEq)]
pub enum Tags {
    Any,
    Revisions(Vec<i64>),
}

impl Tags {
    /// A header's tags; `weak` takes `W/"rN"` too (If-None-Match's weak comparison). A value
    /// that is not ASCII names no revision (it matches none).
    fn from_header(headers: &axum::http::HeaderMap, name: axum::http::HeaderName, weak: bool) -> Option<Tags> {
        let v = headers.get(&name)?;
        let text = v.to_str().unwrap_or("").trim();
        if text == "*" {
            return Some(Tags::Any);
        }
        let revisions = text
            .split(',')
            .map(str::trim)
            .filter_map(|t| if weak { t.strip_prefix("W/").or(Some(t)) } else { Some(t) })
            .filter_map(|t| t.strip_prefix("\"r")?.strip_suffix('"')?.parse::<i64>().ok())
            .collect();
        Some(Tags::Revisions(revisions))
    }
    fn matches(&self, revision: i64) -> bool {
        match self {
            Tags::Any => true,
            Tags::Revisions(r) => r.contains(&revision),
        }
    }
}

/// A request's preconditions on a scenario: `If-Match` (writes) and `If-None-Match` (reads).
pub struct Preconditions {
    if_match: Option<Tags>,
    if_none_match: Option<Tags>,
}

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Preconditions {
    type Rejection = std::convert::Infallible;
    async fn from_request_parts(parts: &mut axum::http::request::Parts, _: &S) -> Result<Self, Self::Rejection> {
        Ok(Preconditions {
            if_match: Tags::from_header(&parts.headers, axum::http::header::IF_MATCH, false),
            if_none_match: Tags::from_header(&parts.headers, axum::http::header::IF_NONE_MATCH, true),
        })
    }
}

impl Preconditions {
    /// The revision an `If-Match` names for a write, checked against the latest (412 when it
    /// is not); Ok(None) without the header or with `*` on an existing scenario.
    fn stated(&self, latest: Option<i64>) -> ApiResult<Option<i64>> {
        match (&self.if_match, latest) {
            (None, _) | (Some(Tags::Any), Some(_)) => Ok(None),
            (Some(tags), Some(latest)) if tags.matches(latest) => Ok(Some(latest)),
            (Some(tags), latest) => Err(ApiError::Precondition {
                stated: match tags {
                    Tags::Any => "*".into(),
                    Tags::Revisions(r) => r.iter().map(|n| format!("r{n}")).collect::<Vec<_>>().join(", "),
                },
                latest: latest.unwrap_or(0),
            }),
        }
    }
}

/// A revision answered with its ETag, or 304 Not Modified when `If-None-Match` names it.
fn revision_response(pre: &Preconditions, r: Revision) -> Response {
    let tag = etag(r.revision);
    if pre.if_none_match.as_ref().is_some_and(|t| t.matches(r.revision)) {
        return (StatusCode::NOT_MODIFIED, [(axum::http::header::ETAG, tag)]).into_response();
    }
    ([(axum::http::header::ETAG, tag)], Json(r)).into_response()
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
) -> ApiResult<Response> {
    check_name(&req.name)?;
    check_description(&req.description)?;
    let body = resolved(req.scenario)?;
    let writer = client.writer(st.config.max_stored_bytes_per_client);
    let summary = st.db.call(move |c| store::insert(c, &writer, &req.name, &req.description, &body)).await?;
    let at = format!("/api/scenarios/{}", summary.id);
    Ok((
        StatusCode::CREATED,
        [
            (axum::http::header::LOCATION, crate::routes::header_value(&at)),
            (axum::http::header::ETAG, etag(summary.revision)),
        ],
        Json(summary),
    )
        .into_response())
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
    let filter = name.clone();
    let (items, total) = st.db.call(move |c| store::list(c, &filter, limit, offset)).await?;
    let next = (offset.saturating_add(limit) < total).then(|| {
        let name = percent_encoding::utf8_percent_encode(&name, percent_encoding::NON_ALPHANUMERIC);
        let named = if name.to_string().is_empty() { String::new() } else { format!("&name={name}") };
        format!("/api/scenarios?limit={limit}&offset={}{named}", offset + limit)
    });
    let page = ScenarioPage { items, total, limit, offset, next };
    Ok(Json(page))
}

pub(crate) async fn latest(
    State(st): State<AppState>,
    pre: Preconditions,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Response> {
    let r = st.db.call(move |c| store::revision(c, id, None)).await?;
    let r = r.ok_or_else(|| ApiError::NotFound(format!("scenario {id}")))?;
    Ok(revision_response(&pre, r))
}

pub(crate) async fn one_revision(
    State(st): State<AppState>,
    pre: Preconditions,
    ApiPath((id, n)): ApiPath<(i64, i64)>,
) -> ApiResult<Response> {
    let r = st.db.call(move |c| store::revision(c, id, Some(n))).await?;
    let r = r.ok_or_else(|| ApiError::NotFound(format!("scenario {id} revision {n}")))?;
    Ok(revision_response(&pre, r))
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

/// The latest revision of a scenario (None: no such scenario).
async fn latest_revision(st: &AppState, id: i64) -> ApiResult<Option<i64>> {
    Ok(st.db.call(move |c| store::summary(c, id)).await?.map(|s| s.revision))
}

pub(crate) async fn update(
    State(st): State<AppState>,
    client: crate::client::Client,
    pre: Preconditions,
    ApiPath(id): ApiPath<i64>,
    ApiJson(req): ApiJson<UpdateScenario>,
) -> ApiResult<Response> {
    if let Some(n) = &req.name {
        check_name(n)?;
    }
    if let Some(d) = &req.description {
        check_description(d)?;
    }
    let body = resolved(req.scenario)?;
    // The revision edited: the body's, or the one If-Match names (checked now, and again in
    // the write's transaction, so a save in between is still refused).
    let by_header = if pre.if_match.is_some() {
        let latest = latest_revision(&st, id).await?.ok_or_else(|| ApiError::NotFound(format!("scenario {id}")))?;
        Some(pre.stated(Some(latest))?.unwrap_or(latest))
    } else {
        None
    };
    let revision = match (req.revision, by_header) {
        (Some(b), Some(h)) if b != h => {
            return Err(ApiError::field("revision", format!("is {b}, but the If-Match header names revision {h}")))
        }
        (Some(r), _) | (None, Some(r)) => r,
        (None, None) => {
            return Err(ApiError::field(
                "revision",
                "give the revision you edited: `revision` in the body, or an If-Match header with its ETag",
            ))
        }
    };
    let (name, description) = (req.name, req.description);
    let writer = client.writer(st.config.max_stored_bytes_per_client);
    let summary = match st.db.call(move |c| store::update(c, &writer, id, revision, name, description, &body)).await? {
        Updated::Stored(summary) => summary,
        Updated::NotFound => return Err(ApiError::NotFound(format!("scenario {id}"))),
        Updated::Stale { stated, latest } if by_header.is_some() => {
            return Err(ApiError::Precondition { stated: format!("r{stated}"), latest })
        }
        Updated::Stale { stated, latest } => return Err(ApiError::StaleRevision { stated, latest }),
    };
    Ok(([(axum::http::header::ETAG, etag(summary.revision))], Json(summary)).into_response())
}

pub(crate) async fn remove(
    State(st): State<AppState>,
    pre: Preconditions,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<StatusCode> {
    // A missing scenario is a 404 whatever the preconditions (RFC 9110 §13.2.1).
    let stated = if pre.if_match.is_some() {
        let latest = latest_revision(&st, id).await?.ok_or_else(|| ApiError::NotFound(format!("scenario {id}")))?;
        pre.stated(Some(latest))?
    } else {
        None
    };
    match st.db.call(move |c| store::delete_if(c, id, stated)).await? {
        Updated::Stored(_) => Ok(StatusCode::NO_CONTENT),
        Updated::NotFound => Err(ApiError::NotFound(format!("scenario {id}"))),
        Updated::Stale { stated, latest } => Err(ApiError::Precondition { stated: format!("r{stated}"), latest }),
    }
}
