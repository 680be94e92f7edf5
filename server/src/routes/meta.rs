//! Health, presets, the OpenAPI document and the API's 404.

use crate::app::{AppState, ROUTES};
use crate::error::ApiError;
use axum::extract::OriginalUri;
use axum::Json;
use serde_json::{json, Value};

pub async fn health(axum::extract::State(st): axum::extract::State<AppState>) -> Json<Value> {
    Json(json!({
        "status": "ok",
        "version": env!("CARGO_PKG_VERSION"),
        "model_version": ridelab_core::MODEL_VERSION,
        "runs": st.runs.state(),
    }))
}

pub async fn presets() -> Json<Value> {
    let list: Vec<Value> = ridelab_core::presets::PRESETS
        .iter()
        .map(|p| json!({"name": p.name, "description": p.description, "scenario": (p.build)()}))
        .collect();
    Json(Value::Array(list))
}

pub async fn method_not_allowed(method: axum::http::Method, uri: OriginalUri) -> ApiError {
    ApiError::MethodNotAllowed(format!("{method} is not allowed on {}", uri.0.path()))
}

pub async fn not_found(uri: OriginalUri) -> ApiError {
    ApiError::NotFound(format!("route {}", uri.0.path()))
}

pub async fn openapi(_: axum::extract::State<AppState>) -> Json<Value> {
    Json(document())
}

fn schema<T: schemars::JsonSchema>() -> Value {
    let mut v = serde_json::to_value(schemars::schema_for!(T)).expect("schema serializes");
    // Nested definitions move to components; rewrite their references.
    if let Some(obj) = v.as_object_mut() {
        obj.remove("$schema");
    }
    v
}

/// The OpenAPI 3.1 document, built from the route table and the types' JSON Schemas.
pub fn document() -> Value {
    use crate::routes::{batches::BatchRequest, runs::RunRequest, scenarios::*};
    let problem = json!({"$ref": "#/components/schemas/Problem"});
    let err = |codes: &[u16]| {
        let mut m = serde_json::Map::new();
        for c in codes {
            m.insert(
                c.to_string(),
                json!({"description": "problem", "content": {"application/problem+json": {"schema": problem.clone()}}}),
            );
        }
        m
    };
    let ok = |code: u16, desc: &str, schema: Value| {
        let mut m = serde_json::Map::new();
        m.insert(code.to_string(), json!({"description": desc, "content": {"application/json": {"schema": schema}}}));
        m
    };
    let body = |r: &str| json!({"required": true, "content": {"application/json": {"schema": {"$ref": format!("#/components/schemas/{r}")}}}});
    let id = json!({"name": "id", "in": "path", "required": true, "schema": {"type": "integer"}});
    let n = json!({"name": "n", "in": "path", "required": true, "schema": {"type": "integer"}});
    let r = |s: &str| json!({"$ref": format!("#/components/schemas/{s}")});
    let merge = |mut a: serde_json::Map<String, Value>, b: serde_json::Map<String, Value>| {
        a.extend(b);
        Value::Object(a)
    };
    let mut paths = serde_json::Map::new();
    let mut add = |method: &str, path: &str, op: Value| {
        paths.entry(path.to_string()).or_insert_with(|| json!({})).as_object_mut().unwrap().insert(method.into(), op);
    };
    add(
        "get",
        "/api/health",
        json!({"summary": "Status, version and model version", "responses": ok(200, "ok", json!({"type": "object"}))}),
    );
    add(
        "get",
        "/api/openapi.json",
        json!({"summary": "This document", "responses": ok(200, "OpenAPI 3.1", json!({"type": "object"}))}),
    );
    add(
        "get",
        "/api/presets",
        json!({"summary": "Built-in presets", "responses": ok(200, "presets", json!({"type": "array"}))}),
    );
    add(
        "get",
        "/api/scenarios",
        json!({"summary": "List stored scenarios (paged, filter by name)",
        "parameters": [
            {"name": "name", "in": "query", "schema": {"type": "string"}, "description": "substring of the name"},
            {"name": "limit", "in": "query", "schema": {"type": "integer", "default": 50, "maximum": 500}},
            {"name": "offset", "in": "query", "schema": {"type": "integer", "default": 0}}],
        "responses": merge(ok(200, "page", r("ScenarioPage")), err(&[400]))}),
    );
    add(
        "post",
        "/api/scenarios",
        json!({"summary": "Store a new scenario (revision 1)", "requestBody": body("CreateScenario"),
        "responses": merge(ok(201, "created", r("ScenarioSummary")), err(&[400, 413, 422]))}),
    );
    add(
        "get",
        "/api/scenarios/{id}",
        json!({"summary": "Latest revision", "parameters": [id.clone()],
        "responses": merge(ok(200, "revision", r("Revision")), err(&[404]))}),
    );
    add(
        "put",
        "/api/scenarios/{id}",
        json!({"summary": "Store a new revision (optimistic concurrency)", "parameters": [id.clone()],
        "requestBody": body("UpdateScenario"), "responses": merge(ok(200, "revised", r("ScenarioSummary")), err(&[400, 404, 409, 413, 422]))}),
    );
    add(
        "delete",
        "/api/scenarios/{id}",
        json!({"summary": "Delete a scenario and its revisions", "parameters": [id.clone()],
        "responses": merge({let mut m = serde_json::Map::new(); m.insert("204".into(), json!({"description": "deleted"})); m}, err(&[404]))}),
    );
    add(
        "get",
        "/api/scenarios/{id}/revisions",
        json!({"summary": "All revisions", "parameters": [id.clone()],
        "responses": merge(ok(200, "revisions", r("RevisionList")), err(&[404]))}),
    );
    add(
        "get",
        "/api/scenarios/{id}/revisions/{n}",
        json!({"summary": "One revision", "parameters": [id.clone(), n],
        "responses": merge(ok(200, "revision", r("Revision")), err(&[404]))}),
    );
    add(
        "post",
        "/api/runs",
        json!({"summary": "Run modes on a scenario; the report `ridelab run` prints", "requestBody": body("RunRequest"),
        "responses": merge(
            {
                let mut m = ok(200, "report", r("Report"));
                m["200"]["headers"] = json!({"x-ridelab-cache": {
                    "description": "`miss`: computed for this request; `hit`: the same bytes as an earlier equal request (runs are deterministic)",
                    "schema": {"type": "string", "enum": ["miss", "hit"]}
                }});
                m
            },
            err(&[400, 404, 413, 422]),
        )}),
    );
    add(
        "post",
        "/api/batches",
        json!({"summary": "Start a batch (variants or a full-factorial sweep)", "requestBody": body("BatchRequest"),
        "responses": merge(ok(202, "accepted", json!({"type": "object"})), err(&[400, 404, 413, 422, 429]))}),
    );
    add(
        "get",
        "/api/batches/{id}",
        json!({"summary": "Status, progress and (when finished) the results table", "parameters": [id.clone()],
        "responses": merge(ok(200, "batch", json!({"type": "object"})), err(&[404]))}),
    );
    add(
        "delete",
        "/api/batches/{id}",
        json!({"summary": "Cancel a running batch, or delete a finished one", "parameters": [id.clone()],
        "responses": merge(ok(200, "cancelled", json!({"type": "object"})), err(&[404]))}),
    );
    add(
        "get",
        "/api/batches/{id}/events",
        json!({"summary": "Progress as server-sent events (`progress`, then `end`)", "parameters": [id.clone()],
        "responses": merge({let mut m = serde_json::Map::new(); m.insert("200".into(), json!({"description": "event stream", "content": {"text/event-stream": {"schema": {"type": "string"}}}})); m}, err(&[404]))}),
    );
    add(
        "get",
        "/api/batches/{id}/results.csv",
        json!({"summary": "The results table as CSV", "parameters": [id],
        "responses": merge({let mut m = serde_json::Map::new(); m.insert("200".into(), json!({"description": "CSV", "content": {"text/csv": {"schema": {"type": "string"}}}})); m}, err(&[404]))}),
    );
    add(
        "post",
        "/api/calibrations",
        json!({"summary": "Start a calibration: fit physics parameters to measured runs (least squares)", "requestBody": body("CalibrationRequest"),
        "responses": merge(ok(202, "accepted: the calibration's id", json!({"type": "object"})), err(&[400, 404, 413, 422]))}),
    );
    add(
        "get",
        "/api/calibrations/{id}",
        json!({"summary": "A calibration's status, progress and, when done, its result (estimates, standard errors, correlations, fit)", "parameters": [id.clone()],
        "responses": merge(ok(200, "calibration", json!({"type": "object"})), err(&[404]))}),
    );
    debug_assert_eq!(paths.values().map(|p| p.as_object().unwrap().len()).sum::<usize>(), ROUTES.len());
    let mut schemas = serde_json::Map::new();
    for (name, s) in [
        ("Problem", schema::<crate::error::Problem>()),
        ("Scenario", schema::<ridelab_core::Scenario>()),
        ("Report", schema::<ridelab_core::Report>()),
        ("ScenarioSummary", schema::<crate::db::ScenarioSummary>()),
        ("Revision", schema::<crate::db::Revision>()),
        ("RevisionList", schema::<RevisionList>()),
        ("ScenarioPage", schema::<ScenarioPage>()),
        ("CreateScenario", schema::<CreateScenario>()),
        ("UpdateScenario", schema::<UpdateScenario>()),
        ("RunRequest", schema::<RunRequest>()),
        ("BatchRequest", schema::<BatchRequest>()),
        ("CalibrationRequest", schema::<crate::routes::calibrations::CalibrationRequest>()),
    ] {
        schemas.insert(name.into(), s);
    }
    json!({
        "openapi": "3.1.0",
        "info": {"title": "RideLab API", "version": env!("CARGO_PKG_VERSION"),
                 "description": format!("Wheel loader ride-control simulator. Model version {}.", ridelab_core::MODEL_VERSION)},
        "paths": paths,
        "components": {"schemas": schemas},
    })
}
