//! Health, presets, the OpenAPI document and the API's 404.

use crate::error::ApiError;
use crate::state::AppState;
use axum::extract::OriginalUri;
use axum::routing::MethodRouter;
use axum::Json;
use serde_json::{json, Value};

pub async fn health(axum::extract::State(st): axum::extract::State<AppState>) -> Json<Value> {
    Json(json!({
        "status": "ok",
        "version": env!("CARGO_PKG_VERSION"),
        "model_version": ridelab_model::MODEL_VERSION,
        "runs": st.runs.state(),
    }))
}

pub async fn presets() -> Json<Value> {
    let list: Vec<Value> = ridelab_model::presets::PRESETS
        .iter()
        .map(|p| json!({"name": p.name, "description": p.description, "scenario": (p.build)()}))
        .collect();
    Json(Value::Array(list))
}

/// The tunable parameters ([`ridelab_model::tunables::TUNABLES`]): path, label, shown unit and
/// scale, range, log axis, slider step: what the browser's sliders offer, for test harnesses.
pub async fn tunables() -> Json<Value> {
    Json(serde_json::to_value(ridelab_model::tunables::TUNABLES).unwrap_or_default())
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

/// The components' schemas: every type named in the document, in one generator so that
/// nested types are shared definitions and every `$ref` points into `components/schemas`.
fn component_schemas() -> serde_json::Map<String, Value> {
    use crate::routes::{batches::BatchOptions, runs::RunOptions, scenarios::*};
    let mut g = schemars::generate::SchemaSettings::draft2020_12()
        .with(|s| s.definitions_path = "/components/schemas".into())
        .into_generator();
    g.subschema_for::<crate::error::Problem>();
    g.subschema_for::<ridelab_model::Scenario>();
    g.subschema_for::<ridelab_model::Report>();
    g.subschema_for::<crate::db::ScenarioSummary>();
    g.subschema_for::<crate::db::Revision>();
    g.subschema_for::<RevisionList>();
    g.subschema_for::<ScenarioPage>();
    g.subschema_for::<super::links::NewLink>();
    g.subschema_for::<super::links::Link>();
    g.subschema_for::<CreateScenario>();
    g.subschema_for::<UpdateScenario>();
    g.subschema_for::<crate::source::ScenarioSource>();
    g.subschema_for::<RunOptions>();
    g.subschema_for::<BatchOptions>();
    g.subschema_for::<ridelab_analysis::calibrate::CalibrationSpec>();
    g.subschema_for::<ridelab_analysis::robust::RobustSpec>();
    g.subschema_for::<ridelab_analysis::robust::RobustReport>();
    g.subschema_for::<ridelab_tune::TuneSpec>();
    let mut defs = g.take_definitions(true);
    // A run, batch or calibration body is a scenario source's fields beside the request's own
    // options, in one object (crate::extract::ApiSourced splits it): one closed schema.
    for (request, options) in [
        ("RunRequest", "RunOptions"),
        ("BatchRequest", "BatchOptions"),
        ("CalibrationRequest", "CalibrationSpec"),
        ("RobustnessRequest", "RobustSpec"),
    ] {
        let mut merged = defs["ScenarioSource"].clone();
        let opts = defs.remove(options).expect("options schema");
        if let (Some(p), Some(q)) = (merged["properties"].as_object_mut(), opts["properties"].as_object()) {
            p.extend(q.clone());
        }
        if let Some(req) = opts.get("required") {
            merged["required"] = req.clone();
        }
        merged["description"] = opts.get("description").cloned().unwrap_or(Value::Null);
        if merged["description"].is_null() {
            merged.as_object_mut().unwrap().remove("description");
        }
        merged["title"] = json!(request);
        defs.insert(request.into(), merged);
    }
    defs.remove("ScenarioSource");
    let mut tuning = defs.remove("TuneSpec").expect("the tuning spec's schema");
    tuning["title"] = json!("TuningRequest");
    defs.insert("TuningRequest".into(), tuning);
    for (name, schema) in hand_schemas() {
        defs.insert(name, schema);
    }
    defs
}

/// Responses assembled as JSON in their handlers (not Rust types), described here; the API
/// fuzz test checks every response against them.
fn hand_schemas() -> Vec<(String, Value)> {
    let status = json!({"type": "string", "enum": ["queued", "running", "done", "cancelled", "interrupted", "failed"]});
    let modes =
        json!({"type": "array", "items": {"type": "string", "enum": ridelab_model::modes::MODES.map(|m| m.name)}});
    let strings = json!({"type": "array", "items": {"type": "string"}});
    let progress = json!({"type": "object", "required": ["id", "status", "done", "total"], "properties": {
        "id": {"type": "integer"}, "status": status, "done": {"type": "integer", "minimum": 0},
        "total": {"type": "integer", "minimum": 0}}});
    vec![
        (
            "Health",
            json!({"type": "object", "required": ["status", "version", "model_version", "runs"], "properties": {
            "status": {"const": "ok"}, "version": {"type": "string"}, "model_version": {"type": "string"},
            "runs": {"type": "object", "description": "the run queue",
                "required": ["running", "waiting", "workers", "max_waiting", "answer_bytes_held", "answer_bytes_max"],
                "properties": {"running": {"type": "integer"}, "waiting": {"type": "integer"},
                    "workers": {"type": "integer"}, "max_waiting": {"type": "integer"},
                    "answer_bytes_held": {"type": "integer", "description": "bytes of run answers booked: computing, or not yet read by their clients"},
                    "answer_bytes_max": {"type": "integer", "description": "the answer budget, bytes (--max-answer-mib)"}}}}}),
        ),
        (
            "Preset",
            json!({"type": "object", "required": ["name", "description", "scenario"], "properties": {
            "name": {"type": "string"}, "description": {"type": "string"},
            "scenario": {"$ref": "#/components/schemas/Scenario"}}}),
        ),
        (
            "BatchAccepted",
            json!({"type": "object", "required": ["id", "status", "done", "total", "modes", "columns", "links"], "properties": {
            "id": {"type": "integer"}, "status": status, "done": {"type": "integer"}, "total": {"type": "integer"},
            "modes": modes, "columns": strings,
            "links": {"type": "object", "required": ["self", "events", "cancel", "csv"], "properties": {
                "self": {"type": "string"}, "events": {"type": "string"}, "cancel": {"type": "string"},
                "csv": {"type": "string"}}}}}),
        ),
        (
            "Batch",
            json!({"type": "object", "required": ["id", "status", "done", "total", "modes", "columns", "created_at", "model_version"],
            "properties": {
            "id": {"type": "integer"}, "status": status, "done": {"type": "integer"}, "total": {"type": "integer"},
            "modes": modes, "columns": strings, "created_at": {"type": "string"},
            "finished_at": {"type": ["string", "null"]}, "model_version": {"type": "string"},
            "rows": {"type": "array", "description": "when finished: one row per variant and mode", "items": {
                "type": "object", "required": ["variant", "mode", "overrides", "metrics", "error"], "properties": {
                "variant": {"type": "integer"}, "mode": {"type": "string"}, "overrides": {"type": "object"},
                "metrics": {"type": ["object", "null"]}, "error": {"type": ["string", "null"]}}}}}}),
        ),
        ("BatchProgress", progress),
        (
            "TuningProgress",
            json!({"type": "object", "required": ["id", "status", "evaluations", "max_evaluations", "direction", "directions", "feasible", "front"],
            "properties": {
            "id": {"type": "integer"}, "status": status, "evaluations": {"type": "integer", "minimum": 0},
            "max_evaluations": {"type": "integer", "minimum": 0},
            "planned": {"type": "integer", "minimum": 1, "description": "the evaluations the tuning makes (the reference, then whole generations; at most max_evaluations): what the progress is a fraction of (absent from tunings stored before it was counted)"},
            "direction": {"type": "integer", "minimum": 0, "description": "the scalarisation being searched, from 1 (0: not started)"},
            "directions": {"type": "integer", "minimum": 1},
            "feasible": {"type": "integer", "minimum": 0, "description": "candidates that held every constraint so far"},
            "front": {"type": "array", "description": "the current Pareto front", "items": {
                "type": "object", "required": ["values", "objectives", "feasible", "violations"], "properties": {
                "values": {"type": "array", "items": {"type": "number"}},
                "objectives": {"type": "array", "items": {"type": ["number", "null"]}},
                "feasible": {"type": "boolean"}, "violations": {"type": "array", "items": {"type": "string"}}}}}}}),
        ),
        (
            "CalibrationProgress",
            json!({"type": "object", "required": ["id", "status", "evaluations", "max_evaluations", "cost"], "properties": {
            "id": {"type": "integer"}, "status": status, "evaluations": {"type": "integer", "minimum": 0},
            "max_evaluations": {"type": "integer", "minimum": 0},
            "cost": {"type": ["number", "null"], "description": "half the sum of squared normalised residuals at the last evaluation"}}}),
        ),
        (
            "Cancelling",
            json!({"type": "object", "required": ["id", "status"],
            "properties": {"id": {"type": "integer"}, "status": {"const": "cancelling"}}}),
        ),
        (
            "Tunable",
            json!({"type": "object", "required": ["path", "label", "group", "unit", "scale", "min", "max", "log", "step", "digits", "when"],
            "properties": {"path": {"type": "string"}, "label": {"type": "string"},
            "group": {"type": "string", "enum": ["scenario", "arc"]}, "unit": {"type": "string"},
            "scale": {"type": "number"}, "min": {"type": "number"}, "max": {"type": "number"},
            "log": {"type": "boolean"}, "step": {"type": "number"}, "digits": {"type": "integer"},
            "when": {"type": ["string", "null"]}}}),
        ),
    ]
    .into_iter()
    .map(|(name, schema)| (name.to_string(), schema))
    .chain(["Calibration", "Tuning"].into_iter().flat_map(|noun| search_schemas(noun, status.clone())))
    .collect()
}

/// A search's (calibration's, tuning's) accepted answer and its resource.
fn search_schemas(noun: &str, status: Value) -> [(String, Value); 2] {
    let name = |s: &str| format!("{noun}{s}");
    [
        (
            name("Accepted"),
            json!({"type": "object", "required": ["id", "status", "progress", "model_version", "created_at", "links"],
            "properties": {"id": {"type": "integer"}, "status": status, "progress": {"type": "object"},
            "model_version": {"type": "string"}, "created_at": {"type": "string"},
            "links": {"type": "object", "required": ["self", "events", "cancel"], "properties": {
                "self": {"type": "string"}, "events": {"type": "string"}, "cancel": {"type": "string"}}}}}),
        ),
        (
            name(""),
            json!({"type": "object", "required": ["id", "status", "request", "progress", "result", "error", "model_version", "created_at", "finished_at"],
            "properties": {"id": {"type": "integer"}, "status": status, "request": {"type": "object"},
            "progress": {"type": "object", "description": format!("the {}Progress fields but id and status", noun)},
            "result": {"type": ["object", "null"]}, "error": {"type": ["string", "null"]},
            "model_version": {"type": "string"}, "created_at": {"type": "string"},
            "finished_at": {"type": ["string", "null"]}}}),
        ),
    ]
}

/// What each problem status means, for the document.
fn problem_description(code: u16) -> &'static str {
    match code {
        400 => "malformed JSON, or an id in the path that is not an integer",
        403 => "a foreign Host or a cross-origin Origin",
        404 => "no such resource",
        408 => "the request body stalled",
        409 => "the stated revision is not the latest, or the job has already ended (nothing to cancel)",
        413 => "the body is larger than the server's limit",
        415 => "the body is not application/json",
        422 => "a field breaks its rule (each listed in `errors`), or the work exceeds a limit",
        429 => "a queue is full; retry after `Retry-After` seconds",
        503 => "the run passed the server's deadline",
        507 => "this client's storage quota would be passed (--max-stored-mib-per-client)",
        _ => "problem",
    }
}

/// One API operation: its method, path and handler, and its OpenAPI operation. The router
/// (`app::api`) and the OpenAPI document ([`document`]) are both built from [`table`].
pub struct Route {
    pub method: &'static str,
    pub path: String,
    pub handler: MethodRouter<AppState>,
    pub op: Value,
}

/// Every API route, each once: the one table the router and the document read.
pub fn table() -> Vec<Route> {
    use crate::db::searches::Kind;
    use crate::extract::ApiPath;
    use axum::extract::State;
    use axum::routing::{delete, get, post, put};
    let problem = json!({"$ref": "#/components/schemas/Problem"});
    let r = |s: &str| json!({"$ref": format!("#/components/schemas/{s}")});
    let json_content = |schema: Value| json!({"application/json": {"schema": schema}});
    // Ids are 64-bit signed integers (a larger number is a 400, not a lookup).
    let int64 = json!({"type": "integer", "format": "int64", "minimum": i64::MIN, "maximum": i64::MAX});
    let id = json!({"name": "id", "in": "path", "required": true, "schema": int64});
    let n = json!({"name": "n", "in": "path", "required": true, "schema": int64});
    // One operation: its success response and the problems it can answer with (403 always:
    // the Host guard; 400 with a path id; 400/408/413/415/422 with a body).
    let mut routes: Vec<Route> = Vec::new();
    let mut add = |method: &'static str,
                   path: &str,
                   handler: MethodRouter<AppState>,
                   mut op: Value,
                   ok: (u16, Value),
                   problems: &[u16]| {
        let mut codes: Vec<u16> = vec![403];
        if path.contains('{') {
            codes.push(400);
        }
        if op.get("requestBody").is_some() {
            codes.extend([400, 408, 413, 415, 422]);
        }
        codes.extend(problems);
        codes.sort_unstable();
        codes.dedup();
        let mut responses = serde_json::Map::new();
        responses.insert(ok.0.to_string(), ok.1);
        for c in codes {
            let mut resp = json!({"description": problem_description(c),
                "content": {"application/problem+json": {"schema": problem.clone()}}});
            if c == 429 {
                resp["headers"] = json!({"Retry-After": {"description": "seconds", "schema": {"type": "integer"}}});
            }
            responses.insert(c.to_string(), resp);
        }
        op["responses"] = Value::Object(responses);
        routes.push(Route { method, path: path.to_string(), handler, op });
    };
    let ok =
        |code: u16, desc: &str, schema: Value| (code, json!({"description": desc, "content": json_content(schema)}));
    let body = |s: &str| json!({"required": true, "content": json_content(r(s))});
    // An event stream whose events carry a JSON `schema` object as their data. The schema
    // admits the body as one string (OpenAPI 3.1's reading) and each parsed event, the
    // `{event, data, id, retry}` object that tools following OpenAPI 3.2's sequential media
    // types validate event by event (schemathesis's stateful phase does).
    let sse = |schema: &str| {
        (
            200,
            json!({"description": format!("an event stream; each event's data is a {schema} object"),
            "content": {"text/event-stream": {"schema": {"type": ["string", "object"],
                    "properties": {"event": {"type": "string"}, "data": {"type": "string"},
                        "id": {"type": "string"}, "retry": {"type": "integer"}}},
                "x-event-data": {"$ref": format!("#/components/schemas/{schema}")}}}}),
        )
    };
    add(
        "get",
        "/api/health",
        get(health),
        json!({"summary": "Status, version, model version and the run queue"}),
        ok(200, "ok", r("Health")),
        &[],
    );
    add(
        "get",
        "/api/openapi.json",
        get(openapi),
        json!({"summary": "This document"}),
        ok(200, "OpenAPI 3.1", json!({"type": "object"})),
        &[],
    );
    add(
        "get",
        "/api/presets",
        get(presets),
        json!({"summary": "Built-in presets"}),
        ok(200, "presets", json!({"type": "array", "items": r("Preset")})),
        &[],
    );
    add(
        "get",
        "/api/schema/tunables",
        get(tunables),
        json!({"summary": "The tunable parameters the browser's sliders offer: dotted path, label, shown unit and scale (shown = SI × scale), range of the shown value, log axis, step"}),
        ok(200, "tunables", json!({"type": "array", "items": r("Tunable")})),
        &[],
    );
    add(
        "get",
        "/api/scenarios",
        get(super::scenarios::list),
        json!({"summary": "List stored scenarios (paged, filter by name)",
        "parameters": [
            {"name": "name", "in": "query", "schema": {"type": "string", "maxLength": 200}, "description": "substring of the name"},
            {"name": "limit", "in": "query", "schema": {"type": "integer", "default": 50, "minimum": 1, "maximum": 500}},
            {"name": "offset", "in": "query", "schema": {"type": "integer", "format": "int64", "default": 0, "minimum": 0, "maximum": i64::MAX}}]}),
        ok(200, "page", r("ScenarioPage")),
        &[422],
    );
    add(
        "post",
        "/api/scenarios",
        post(super::scenarios::create),
        json!({"summary": "Store a new scenario (revision 1)", "requestBody": body("CreateScenario")}),
        ok(201, "created", r("ScenarioSummary")),
        &[507],
    );
    add(
        "post",
        "/api/links",
        post(super::links::create),
        json!({"summary": "Store the page's settings as a short share link (`/l/{code}` opens them; the same settings give the same code)",
            "requestBody": body("NewLink")}),
        (
            201,
            json!({"description": "stored (or found)", "content": json_content(r("Link")),
            "headers": {"Location": {"description": "the link's path, /l/{code}", "schema": {"type": "string"}}}}),
        ),
        &[507],
    );
    add(
        "get",
        "/api/links/{code}",
        get(super::links::get),
        json!({"summary": "A share link's settings", "parameters": [{"name": "code", "in": "path", "required": true,
            "schema": {"type": "string"}, "description": "ten letters and digits"}]}),
        ok(200, "the link", r("Link")),
        &[404],
    );
    add(
        "get",
        "/api/scenarios/{id}",
        get(super::scenarios::latest),
        json!({"summary": "Latest revision", "parameters": [id.clone()]}),
        ok(200, "revision", r("Revision")),
        &[404],
    );
    add(
        "put",
        "/api/scenarios/{id}",
        put(super::scenarios::update),
        json!({"summary": "Store a new revision (optimistic concurrency)", "parameters": [id.clone()],
        "requestBody": body("UpdateScenario")}),
        ok(200, "revised", r("ScenarioSummary")),
        &[404, 409, 507],
    );
    add(
        "delete",
        "/api/scenarios/{id}",
        delete(super::scenarios::remove),
        json!({"summary": "Delete a scenario and its revisions", "parameters": [id.clone()]}),
        (204, json!({"description": "deleted"})),
        &[404],
    );
    add(
        "get",
        "/api/scenarios/{id}/revisions",
        get(super::scenarios::revisions),
        json!({"summary": "A scenario's revisions, oldest first, in pages (follow `next`)", "parameters": [id.clone(),
            {"name": "after", "in": "query", "schema": {"type": "integer", "format": "int64", "default": 0, "minimum": 0, "maximum": i64::MAX}, "description": "revisions numbered above this"},
            {"name": "limit", "in": "query", "schema": {"type": "integer", "default": 100, "minimum": 1, "maximum": 1000}}]}),
        ok(200, "revisions", r("RevisionList")),
        &[404, 422],
    );
    add(
        "get",
        "/api/scenarios/{id}/revisions/{n}",
        get(super::scenarios::one_revision),
        json!({"summary": "One revision", "parameters": [id.clone(), n]}),
        ok(200, "revision", r("Revision")),
        &[404],
    );
    let mut report = ok(200, "report", r("Report"));
    report.1["headers"] = json!({"x-ridelab-cache": {
        "description": "`miss`: a mode was run for this request; `reused`: assembled from runs made for earlier requests (each mode's inputs equal: the other controllers' parameters do not count); `hit`: the same bytes as an earlier equal request (runs are deterministic)",
        "schema": {"type": "string", "enum": ["miss", "reused", "hit"]}
    }, "x-ridelab-ran": {
        "description": "the modes run for this request, comma-separated (empty when none was)",
        "schema": {"type": "string"}
    }});
    add(
        "post",
        "/api/runs",
        post(super::runs::run),
        json!({"summary": "Run modes on a scenario; the report `ridelab run` prints", "requestBody": body("RunRequest")}),
        report,
        &[404, 429, 503],
    );
    add(
        "post",
        "/api/robustness",
        post(super::robustness::create),
        json!({"summary": "A Monte Carlo robustness study of a scenario's gains: each metric's distribution and how often ARC beats no control and PRC", "requestBody": body("RobustnessRequest")}),
        ok(200, "report", r("RobustReport")),
        &[404, 429, 503],
    );
    add(
        "post",
        "/api/batches",
        post(super::batches::create),
        json!({"summary": "Start a batch (variants or a full-factorial sweep)", "requestBody": body("BatchRequest")}),
        ok(202, "accepted", r("BatchAccepted")),
        &[404, 429, 507],
    );
    add(
        "get",
        "/api/batches/{id}",
        get(super::batches::status),
        json!({"summary": "Status, progress and (when finished) the results table", "parameters": [id.clone()]}),
        ok(200, "batch", r("Batch")),
        &[404],
    );
    add(
        "delete",
        "/api/batches/{id}",
        delete(super::batches::remove),
        json!({"summary": "Cancel a running batch (200), or delete a finished one (204)", "parameters": [id.clone()]}),
        ok(200, "cancelling: the batch stops after its running variants", r("Cancelling")),
        &[404],
    );
    add(
        "post",
        "/api/batches/{id}/cancel",
        post(super::batches::cancel),
        json!({"summary": "Stop a queued or running batch; it keeps the rows it stored and ends `cancelled`", "parameters": [id.clone()]}),
        ok(202, "cancelling: the batch stops after its running variants", r("Cancelling")),
        &[404, 409],
    );
    add(
        "get",
        "/api/batches/{id}/events",
        get(super::batches::events),
        json!({"summary": "Progress as server-sent events: `progress` events (data: BatchProgress) at most every 100 ms, then one `end`",
            "parameters": [id.clone()]}),
        sse("BatchProgress"),
        &[404, 429],
    );
    add(
        "get",
        "/api/batches/{id}/results.csv",
        get(super::batches::csv),
        json!({"summary": "The results table as CSV", "parameters": [id.clone()]}),
        (
            200,
            json!({"description": "CSV: variant, the swept columns, mode, every metric, error",
            "content": {"text/csv": {"schema": {"type": "string"}}}}),
        ),
        &[404],
    );
    // Calibrations and tunings: the same persisted-search resource (routes::searches).
    for (kind, noun, plural, start, result, stops) in [
        (
            Kind::Calibration,
            "calibration",
            "calibrations",
            "Start a calibration: fit physics parameters to measured runs (least squares)",
            "its result (estimates, standard errors, correlations, fit)",
            "the fit stops at its next evaluation",
        ),
        (
            Kind::Tuning,
            "tuning",
            "tunings",
            "Start a tuning: CMA-ES over controller gains on a scenario set, giving the Pareto front (docs/model.md §19)",
            "its result (the reference, the front, the evaluations)",
            "the search stops within its current runs",
        ),
    ] {
        let title = |s: &str| format!("{}{}{s}", noun[..1].to_uppercase(), &noun[1..]);
        let at = format!("/api/{plural}/{{id}}");
        add(
            "post",
            &format!("/api/{plural}"),
            match kind {
                Kind::Calibration => post(super::calibrations::create),
                Kind::Tuning => post(super::tunings::create),
            },
            json!({"summary": start, "requestBody": body(&title("Request"))}),
            ok(202, "accepted", r(&title("Accepted"))),
            &[404, 422, 429, 507],
        );
        add(
            "get",
            &at,
            get(move |State(st): State<AppState>, ApiPath(id): ApiPath<i64>| async move { super::searches::status(&st, kind, id).await }),
            json!({"summary": format!("A {noun}'s status, progress and, when done, {result}"), "parameters": [id.clone()]}),
            ok(200, noun, r(&title(""))),
            &[404],
        );
        add(
            "delete",
            &at,
            delete(move |State(st): State<AppState>, ApiPath(id): ApiPath<i64>| async move { super::searches::remove(&st, kind, id).await }),
            json!({"summary": format!("Cancel a queued or running {noun} (200), or delete an ended one (204)"), "parameters": [id.clone()]}),
            ok(200, &format!("cancelling: {stops}"), r("Cancelling")),
            &[404],
        );
        add(
            "post",
            &format!("{at}/cancel"),
            post(move |State(st): State<AppState>, ApiPath(id): ApiPath<i64>| async move { super::searches::cancel(&st, kind, id).await }),
            json!({"summary": format!("Stop a queued or running {noun}; it ends `cancelled`"), "parameters": [id.clone()]}),
            ok(202, &format!("cancelling: {stops}"), r("Cancelling")),
            &[404, 409],
        );
        add(
            "get",
            &format!("{at}/events"),
            get(move |State(st): State<AppState>, client: crate::client::Client, ApiPath(id): ApiPath<i64>| async move { super::searches::events(&st, client, kind, id).await }),
            json!({"summary": format!("Progress as server-sent events: `progress` events (data: {}) at most every 100 ms, then one `end`", title("Progress")),
                "parameters": [id.clone()]}),
            sse(&title("Progress")),
            &[404, 429],
        );
    }
    // DELETE on a batch, a calibration or a tuning answers 204 for an ended one.
    for r in routes.iter_mut().filter(|r| r.method == "delete") {
        let what = match r.path.trim_start_matches("/api/").split('/').next() {
            Some("batches") => "batch",
            Some("calibrations") => "calibration",
            Some("tunings") => "tuning",
            _ => continue,
        };
        r.op["responses"]["204"] = json!({"description": format!("an ended {what} deleted")});
    }
    routes
}

/// The OpenAPI 3.1 document: the paths of [`table`], the types' JSON Schemas.
pub fn document() -> Value {
    let mut paths = serde_json::Map::new();
    for r in table() {
        paths.entry(r.path).or_insert_with(|| json!({})).as_object_mut().unwrap().insert(r.method.into(), r.op);
    }
    json!({
        "openapi": "3.1.0",
        "info": {"title": "RideLab API", "version": env!("CARGO_PKG_VERSION"),
                 "description": format!("Wheel loader ride-control simulator. Model version {}.", ridelab_model::MODEL_VERSION)},
        "paths": paths,
        "components": {"schemas": component_schemas()},
    })
}
