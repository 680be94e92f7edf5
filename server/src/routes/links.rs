//! /api/links: short share links. The page's settings (its preset, scenario, view, shown modes
//! and the saved scenario revision it came from) stored under a ten-character code; `/l/{code}`
//! opens the page on them.

use crate::error::{ApiError, ApiResult};
use crate::extract::{ApiJson, ApiPath};
use crate::state::AppState;
use axum::extract::State;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use ridelab_model::Mode;
use serde::{Deserialize, Serialize};

/// A page's settings to share: what the long share link (`#s=…`) holds.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NewLink {
    /// The preset the settings started from (`GET /api/presets` lists them).
    pub preset: String,
    /// The scenario, whole or partial (checked by the same rules as a run's; stored resolved).
    #[schemars(with = "ridelab_model::Scenario")]
    pub scenario: serde_json::Value,
    /// The view the page opens on.
    #[serde(default)]
    pub view: Option<View>,
    /// The modes shown.
    #[serde(default)]
    pub modes: Option<Vec<Mode>>,
    /// The mode the side view compares with no control.
    #[serde(default)]
    pub compare: Option<Mode>,
    /// The saved scenario and revision the settings came from: the page opens it (its name,
    /// description, and the next revision saved on it).
    #[serde(default)]
    pub opened: Option<Opened>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, schemars::JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum View {
    Tune,
    Demo,
    Design,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Opened {
    pub id: i64,
    pub revision: i64,
}

/// A stored link: its code, the page's path that opens it, and the settings.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Link {
    pub code: String,
    /// Open the page on the settings: `/l/{code}`.
    pub path: String,
    pub settings: NewLink,
}

pub(crate) async fn create(
    State(st): State<AppState>,
    client: crate::client::Client,
    ApiJson(mut link): ApiJson<NewLink>,
) -> ApiResult<Response> {
    if !ridelab_model::presets::PRESETS.iter().any(|p| p.name == link.preset) {
        let names: Vec<&str> = ridelab_model::presets::PRESETS.iter().map(|p| p.name).collect();
        return Err(ApiError::field("preset", format!("must be one of {}", names.join(", "))));
    }
    if !link.scenario.is_object() {
        return Err(ApiError::field("scenario", "must be a JSON object"));
    }
    let s = ridelab_model::scenario_from_value(link.scenario.clone()).map_err(|e| super::prefixed(e, "scenario."))?;
    link.scenario = serde_json::to_value(&s).map_err(ApiError::internal)?;
    if let Some(modes) = &link.modes {
        link.modes = Some(Mode::unique(modes.clone()));
    }
    if let Some(o) = link.opened {
        let found = st.db.call(move |c| crate::db::scenarios::revision(c, o.id, Some(o.revision))).await?;
        if found.is_none() {
            return Err(ApiError::field(
                "opened",
                format!("scenario {} has no revision {}: a link keeps a stored revision", o.id, o.revision),
            ));
        }
    }
    let body = serde_json::to_string(&link).map_err(ApiError::internal)?;
    let writer = client.writer(st.config.max_stored_bytes_per_client);
    let code = st.db.call(move |c| crate::db::links::insert(c, &writer, &body)).await?;
    let path = format!("/l/{code}");
    let location = HeaderValue::from_str(&path).map_err(ApiError::internal)?;
    Ok((StatusCode::CREATED, [(header::LOCATION, location)], Json(Link { code, path, settings: link })).into_response())
}

async fn stored(st: &AppState, code: String) -> ApiResult<Link> {
    if !crate::db::links::is_code(&code) {
        return Err(ApiError::NotFound(format!("link `{code}` (a link's code is ten letters and digits)")));
    }
    let c = code.clone();
    let body = st.db.call(move |db| crate::db::links::get(db, &c)).await?;
    let body = body.ok_or_else(|| ApiError::NotFound(format!("link `{code}`")))?;
    let settings: NewLink = serde_json::from_str(&body).map_err(ApiError::internal)?;
    Ok(Link { path: format!("/l/{code}"), code, settings })
}

pub(crate) async fn get(State(st): State<AppState>, ApiPath(code): ApiPath<String>) -> ApiResult<Json<Link>> {
    stored(&st, code).await.map(Json)
}

/// `/l/{code}`: the page, opened on the link's settings (303 to `/?link={code}`; an unknown
/// code is a 404).
pub async fn open(
    State(st): State<AppState>,
    axum::extract::Path(code): axum::extract::Path<String>,
) -> ApiResult<Response> {
    let link = stored(&st, code).await?;
    let to = HeaderValue::from_str(&format!("/?link={}", link.code)).map_err(ApiError::internal)?;
    Ok((StatusCode::SEE_OTHER, [(header::LOCATION, to)]).into_response())
}
