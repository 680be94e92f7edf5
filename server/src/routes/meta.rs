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

/// The page of a problem type: where a problem's `type` URI leads.
pub async fn problem(axum::extract::Path(slug): axum::extract::Path<String>) -> axum::response::Response {
    use axum::response::IntoResponse;
    match crate::error::problem_page(&slug) {
        Some(html) => axum::response::Html(html).into_response(),
        None => ApiError::NotFound(format!("problem type {slug}")).into_response(),
    }
}

pub async fn problems() -> axum::response::Html<String> {
    axum::response::Html(crate::error::problems_index())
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
    g.subschema_for::<ridelab_tune::TuneResult>();
    g.subschema_for::<ridelab_analysis::calibrate::CalibrationResult>();
    g.subschema_for::<super::sessions::SessionOptions>();
    g.subschema_for::<super::sessions::SessionState>();
    g.subschema_for::<super::sessions::StepRequest>();
    g.subschema_for::<super::sessions::StepAnswer>();
    let mut defs = g.take_definitions(true);
    // A run, batch or calibration body is a scenario source's fields beside the request's own
    // options, in one object (crate::extract::ApiSourced splits it): one closed schema.
    for (request, options) in [
        ("RunRequest", "RunOptions"),
        ("BatchRequest", "BatchOptions"),
        ("CalibrationRequest", "CalibrationSpec"),
        ("RobustnessRequest", "RobustSpec"),
        ("SessionRequest", "SessionOptions"),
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
    defs.values_mut().for_each(tidy);
    defs
}

/// Responses assembled as JSON in their handlers (not Rust types), described here; the API
/// fuzz test checks every response against them. Every object a client generator would make
/// a class of is a named component (generators name inline objects after their parent, and
/// two such names can clash).
fn hand_schemas() -> Vec<(String, Value)> {
    let r = |s: &str| json!({"$ref": format!("#/components/schemas/{s}")});
    let or_null = |s: &str| json!({"anyOf": [r(s), {"type": "null"}]});
    let status = r("JobStatus");
    let modes = json!({"type": "array", "items": r("Mode")});
    let strings = json!({"type": "array", "items": {"type": "string"}});
    let any_object = json!({"type": "object", "additionalProperties": {}});
    let list_of = |item: &str| {
        json!({"type": "object", "description": "one page, oldest first; `next` is the next page's path (also a `Link` header), null on the last",
        "required": ["items", "next"], "properties": {"items": {"type": "array", "items": r(item)}, "next": {"type": ["string", "null"]}}})
    };
    let progress = json!({"type": "object", "required": ["id", "status", "done", "total"], "properties": {
        "id": {"type": "integer"}, "status": status, "done": {"type": "integer", "minimum": 0},
        "total": {"type": "integer", "minimum": 0}}});
    let links = |extra: &[&str]| {
        let mut names = vec!["self", "events", "cancel"];
        names.extend(extra);
        let props: serde_json::Map<String, Value> =
            names.iter().map(|n| (n.to_string(), json!({"type": "string"}))).collect();
        json!({"type": "object", "required": names, "properties": props})
    };
    // The search states: the `progress` object of a stored calibration or tuning; its events
    // carry the same fields with the search's id and status.
    let calibration_state = json!({"type": "object", "required": ["evaluations", "max_evaluations", "cost"], "properties": {
        "evaluations": {"type": "integer", "minimum": 0}, "max_evaluations": {"type": "integer", "minimum": 0},
        "cost": {"type": ["number", "null"], "description": "half the sum of squared normalised residuals at the last evaluation"}}});
    let tuning_state = json!({"type": "object", "required": ["evaluations", "max_evaluations", "direction", "directions", "feasible", "front"],
        "properties": {
        "evaluations": {"type": "integer", "minimum": 0}, "max_evaluations": {"type": "integer", "minimum": 0},
        "planned": {"type": "integer", "minimum": 1, "description": "the evaluations the tuning makes (the reference, then whole generations; at most max_evaluations): what the progress is a fraction of (absent from tunings stored before it was counted)"},
        "direction": {"type": "integer", "minimum": 0, "description": "the scalarisation being searched, from 1 (0: not started)"},
        "directions": {"type": "integer", "minimum": 1},
        "feasible": {"type": "integer", "minimum": 0, "description": "candidates that held every constraint so far"},
        "front": {"type": "array", "description": "the current Pareto front", "items": r("Point")}}});
    let with_id = |state: &Value| {
        let mut v = state.clone();
        v["properties"]["id"] = json!({"type": "integer"});
        v["properties"]["status"] = status.clone();
        let req = v["required"].as_array_mut().unwrap();
        req.insert(0, json!("status"));
        req.insert(0, json!("id"));
        v
    };
    vec![
        ("JobStatus", json!({"type": "string", "enum": ["queued", "running", "done", "cancelled", "interrupted", "failed"]})),
        (
            "RunQueue",
            json!({"type": "object", "description": "the run queue",
                "required": ["running", "waiting", "workers", "max_waiting", "answer_bytes_held", "answer_bytes_max"],
                "properties": {"running": {"type": "integer"}, "waiting": {"type": "integer"},
                    "workers": {"type": "integer"}, "max_waiting": {"type": "integer"},
                    "answer_bytes_held": {"type": "integer", "description": "bytes of run answers booked: computing, or not yet read by their clients"},
                    "answer_bytes_max": {"type": "integer", "description": "the answer budget, bytes (--max-answer-mib)"}}}),
        ),
        (
            "Health",
            json!({"type": "object", "required": ["status", "version", "model_version", "runs"], "properties": {
            "status": {"type": "string", "enum": ["ok"]}, "version": {"type": "string"}, "model_version": {"type": "string"},
            "runs": r("RunQueue")}}),
        ),
        (
            "Preset",
            json!({"type": "object", "required": ["name", "description", "scenario"], "properties": {
            "name": {"type": "string"}, "description": {"type": "string"},
            "scenario": r("Scenario")}}),
        ),
        ("BatchLinks", links(&["csv"])),
        ("JobLinks", links(&[])),
        (
            "BatchAccepted",
            json!({"type": "object", "required": ["id", "status", "done", "total", "modes", "columns", "links"], "properties": {
            "id": {"type": "integer"}, "status": status, "done": {"type": "integer"}, "total": {"type": "integer"},
            "modes": modes, "columns": strings, "links": r("BatchLinks")}}),
        ),
        (
            "BatchRow",
            json!({"type": "object", "description": "one variant run in one mode",
                "required": ["variant", "mode", "overrides", "metrics", "error"], "properties": {
                "variant": {"type": "integer"}, "mode": r("Mode"),
                "overrides": {"type": "object", "description": "the variant's dotted-path overrides", "additionalProperties": {}},
                "metrics": or_null("Metrics"), "error": {"type": ["string", "null"]}}}),
        ),
        (
            "Batch",
            json!({"type": "object", "required": ["id", "status", "done", "total", "modes", "columns", "created_at", "model_version"],
            "properties": {
            "id": {"type": "integer"}, "status": status, "done": {"type": "integer"}, "total": {"type": "integer"},
            "modes": modes, "columns": strings, "created_at": {"type": "string"},
            "finished_at": {"type": ["string", "null"]}, "model_version": {"type": "string"},
            "rows": {"type": "array", "description": "when finished: one row per variant and mode", "items": r("BatchRow")}}}),
        ),
        ("BatchProgress", progress),
        ("TuningState", tuning_state.clone()),
        ("TuningProgress", with_id(&tuning_state)),
        ("CalibrationState", calibration_state.clone()),
        ("CalibrationProgress", with_id(&calibration_state)),
        (
            "CalibrationSummary",
            json!({"type": "object", "description": "what a calibration was asked for (its measured runs counted, not kept)",
                "required": ["mode", "parameters", "signals", "max_evaluations", "runs"], "properties": {
                "mode": r("Mode"), "parameters": {"type": "array", "items": r("Parameter")},
                "signals": {"type": ["array", "null"], "items": {"type": "string"}},
                "max_evaluations": {"type": "integer", "minimum": 1}, "runs": {"type": "integer", "minimum": 1}}}),
        ),
        (
            "Cancelling",
            json!({"type": "object", "required": ["id", "status"],
            "properties": {"id": {"type": "integer"}, "status": {"type": "string", "enum": ["cancelling"]}}}),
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
        ("OpenApiDocument", any_object),
        (
            "ServerSentEvent",
            json!({"type": "object", "description": "one server-sent event: `progress` while the job is active, then one `end`",
                "properties": {"event": {"type": "string", "enum": ["progress", "end"]}, "data": {"type": "string"},
                    "id": {"type": "string", "description": "the job's position: send it back as Last-Event-ID to resume"},
                    "retry": {"type": "integer"}}}),
        ),
        (
            "BatchListItem",
            json!({"type": "object", "required": ["id", "status", "done", "total", "created_at", "finished_at", "model_version", "links"],
            "properties": {"id": {"type": "integer"}, "status": status, "done": {"type": "integer", "minimum": 0},
            "total": {"type": "integer", "minimum": 0}, "created_at": {"type": "string"},
            "finished_at": {"type": ["string", "null"]}, "model_version": {"type": "string"}, "links": r("SelfLink")}}),
        ),
        (
            "JobListItem",
            json!({"type": "object", "description": "a calibration or a tuning in a list",
            "required": ["id", "status", "evaluations", "max_evaluations", "created_at", "finished_at", "model_version", "links"],
            "properties": {"id": {"type": "integer"}, "status": status, "evaluations": {"type": "integer", "minimum": 0},
            "max_evaluations": {"type": "integer", "minimum": 0}, "created_at": {"type": "string"},
            "finished_at": {"type": ["string", "null"]}, "model_version": {"type": "string"}, "links": r("SelfLink")}}),
        ),
        ("SelfLink", json!({"type": "object", "required": ["self"], "properties": {"self": {"type": "string"}}})),
        ("BatchList", list_of("BatchListItem")),
        ("CalibrationList", list_of("JobListItem")),
        ("TuningList", list_of("JobListItem")),
    ]
    .into_iter()
    .map(|(name, schema)| (name.to_string(), schema))
    .chain(search_schemas("Calibration", "CalibrationSummary", "CalibrationResult"))
    .chain(search_schemas("Tuning", "TuningRequest", "TuneResult"))
    .collect()
}

/// A search's (calibration's, tuning's) accepted answer and its resource: `request` what it
/// was asked, `result` its result type once done.
fn search_schemas(noun: &str, request: &str, result: &str) -> [(String, Value); 2] {
    let r = |s: &str| json!({"$ref": format!("#/components/schemas/{s}")});
    let name = |s: &str| format!("{noun}{s}");
    let status = r("JobStatus");
    [
        (
            name("Accepted"),
            json!({"type": "object", "required": ["id", "status", "progress", "model_version", "created_at", "links"],
            "properties": {"id": {"type": "integer"}, "status": status, "progress": r(&name("State")),
            "model_version": {"type": "string"}, "created_at": {"type": "string"}, "links": r("JobLinks")}}),
        ),
        (
            name(""),
            json!({"type": "object", "required": ["id", "status", "request", "progress", "result", "error", "model_version", "created_at", "finished_at"],
            "properties": {"id": {"type": "integer"}, "status": status, "request": r(request),
            "progress": r(&name("State")),
            "result": {"anyOf": [r(result), {"type": "null"}]}, "error": {"type": ["string", "null"]},
            "model_version": {"type": "string"}, "created_at": {"type": "string"},
            "finished_at": {"type": ["string", "null"]}}}),
        ),
    ]
}

/// Make the document's schemas what client generators take as they are: a boolean schema
/// (`true`, schemars's "any value") becomes `{}` where openapi-python-client refuses booleans
/// (`additionalProperties` keeps its `false`), and
/// a property's `default` moves into its description (openapi-typescript makes every property
/// with a default required, which a request then has to spell out in full; the server fills
/// the defaults in, and the description still says what they are).
fn tidy(schema: &mut Value) {
    fn fix(v: &mut Value) {
        match v {
            Value::Bool(true) => *v = json!({}),
            _ => tidy(v),
        }
    }
    let Some(obj) = schema.as_object_mut() else { return };
    // A documented enum (schemars: `oneOf` of string constants, each with its doc comment)
    // becomes a plain string enum, the values' meanings in its description: openapi-python-
    // client parses such a oneOf as the first constant only.
    let consts: Option<Vec<(String, String)>> = obj.get("oneOf").and_then(Value::as_array).and_then(|list| {
        list.iter()
            .map(|m| {
                let value = m
                    .get("const")
                    .or_else(|| m.get("enum").and_then(|e| e.as_array()).filter(|e| e.len() == 1).map(|e| &e[0]));
                let text = m.get("description").and_then(Value::as_str).unwrap_or("");
                value.and_then(Value::as_str).map(|v| (v.to_string(), text.replace('\n', " ")))
            })
            .collect()
    });
    if let Some(consts) = consts {
        obj.remove("oneOf");
        obj.insert("type".into(), json!("string"));
        obj.insert("enum".into(), json!(consts.iter().map(|(v, _)| v).collect::<Vec<_>>()));
        let meanings: Vec<String> =
            consts.iter().filter(|(_, t)| !t.is_empty()).map(|(v, t)| format!("`{v}`: {t}")).collect();
        if !meanings.is_empty() {
            let said = obj.get("description").and_then(Value::as_str).map(|d| format!("{d} ")).unwrap_or_default();
            obj.insert("description".into(), json!(format!("{said}{}", meanings.join("; "))));
        }
    }
    if let Some(Value::Object(props)) = obj.get_mut("properties") {
        for p in props.values_mut() {
            fix(p);
            if let Some(po) = p.as_object_mut() {
                if let Some(d) = po.remove("default").filter(|d| !d.is_object() && !d.is_null()) {
                    let said = po.get("description").and_then(Value::as_str).unwrap_or("").to_string();
                    if !said.to_lowercase().contains("default") {
                        let sep = if said.is_empty() { "" } else { " " };
                        po.insert("description".into(), json!(format!("{said}{sep}Default: `{d}`.")));
                    }
                }
            }
        }
    }
    if let Some(v) = obj.get_mut("additionalProperties").filter(|v| !v.is_boolean()) {
        tidy(v);
    }
    for key in ["items", "not", "contains", "propertyNames", "if", "then", "else"] {
        if let Some(v) = obj.get_mut(key) {
            fix(v);
        }
    }
    for key in ["anyOf", "oneOf", "allOf", "prefixItems"] {
        if let Some(Value::Array(list)) = obj.get_mut(key) {
            list.iter_mut().for_each(fix);
        }
    }
}

/// What each problem status means, for the document.
fn problem_description(code: u16) -> &'static str {
    match code {
        400 => "malformed JSON, or an id in the path that is not an integer",
        403 => "a foreign Host or a cross-origin Origin",
        404 => "no such resource",
        408 => "the request body stalled",
        409 => "the stated revision is not the latest, the job has already ended (nothing to cancel), or an Idempotency-Key's first request is still being handled",
        412 => "If-Match names a revision that is not the latest",
        413 => "the body is larger than the server's limit",
        415 => "the body is not application/json",
        422 => "a field breaks its rule (each listed in `errors`), the work exceeds a limit, or an Idempotency-Key was used for another body",
        429 => "a queue is full; retry after `Retry-After` seconds",
        503 => "the run passed the server's deadline",
        507 => "this client's storage quota would be passed (--max-stored-mib-per-client)",
        _ => "problem",
    }
}

/// The tag grouping an operation in the document (and a generated client's modules): its
/// resource, the first segment after /api (runs and robustness studies together).
fn tag(path: &str) -> &'static str {
    match path.trim_start_matches("/api/").split('/').next() {
        Some("scenarios") => "scenarios",
        Some("runs" | "robustness") => "runs",
        Some("batches") => "batches",
        Some("calibrations") => "calibrations",
        Some("tunings") => "tunings",
        Some("links") => "links",
        Some("sessions") => "sessions",
        _ => "meta",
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
                   operation_id: &str,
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
            if c == 429 || c == 503 {
                resp["headers"] = json!({"Retry-After": {"description": "seconds", "schema": {"type": "integer"}}});
            }
            responses.insert(c.to_string(), resp);
        }
        op["responses"] = Value::Object(responses);
        op["operationId"] = json!(operation_id);
        op["tags"] = json!([tag(path)]);
        routes.push(Route { method, path: path.to_string(), handler, op });
    };
    let ok =
        |code: u16, desc: &str, schema: Value| (code, json!({"description": desc, "content": json_content(schema)}));
    let body = |s: &str| json!({"required": true, "content": json_content(r(s))});
    // An event stream whose events carry a JSON `schema` object as their data: the body is
    // text (what client generators read it as: an array schema has them parse the stream as
    // JSON); `itemSchema` (OpenAPI 3.2's sequential media types) describes each parsed event,
    // `{event, data, id, retry}`, for the tools that read it event by event (schemathesis),
    // and `x-event-data` names the data's schema.
    let sse = |schema: &str| {
        (
            200,
            json!({"description": format!("an event stream; each event's data is a {schema} object"),
            "content": {"text/event-stream": {"schema": {"type": "string",
                    "description": format!("the stream's text: events in order, each event's `data` a {schema} as JSON")},
                "itemSchema": r("ServerSentEvent"),
                "x-event-data": {"$ref": format!("#/components/schemas/{schema}")}}}}),
        )
    };
    add(
        "get",
        "/api/health",
        "getHealth",
        get(health),
        json!({"summary": "Status, version, model version and the run queue"}),
        ok(200, "ok", r("Health")),
        &[],
    );
    add(
        "get",
        "/api/openapi.json",
        "getOpenApiDocument",
        get(openapi),
        json!({"summary": "This document"}),
        ok(200, "OpenAPI 3.1", r("OpenApiDocument")),
        &[],
    );
    add(
        "get",
        "/api/presets",
        "listPresets",
        get(presets),
        json!({"summary": "Built-in presets"}),
        ok(200, "presets", json!({"type": "array", "items": r("Preset")})),
        &[],
    );
    add(
        "get",
        "/api/schema/tunables",
        "listTunables",
        get(tunables),
        json!({"summary": "The tunable parameters the browser's sliders offer: dotted path, label, shown unit and scale (shown = SI × scale), range of the shown value, log axis, step"}),
        ok(200, "tunables", json!({"type": "array", "items": r("Tunable")})),
        &[],
    );
    add(
        "get",
        "/api/scenarios",
        "listScenarios",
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
        "createScenario",
        post(super::scenarios::create),
        json!({"summary": "Store a new scenario (revision 1)", "requestBody": body("CreateScenario")}),
        ok(201, "created", r("ScenarioSummary")),
        &[507],
    );
    add(
        "post",
        "/api/links",
        "createLink",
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
        "getLink",
        get(super::links::get),
        json!({"summary": "A share link's settings", "parameters": [{"name": "code", "in": "path", "required": true,
            "schema": {"type": "string"}, "description": "ten letters and digits"}]}),
        ok(200, "the link", r("Link")),
        &[404],
    );
    add(
        "get",
        "/api/scenarios/{id}",
        "getScenario",
        get(super::scenarios::latest),
        json!({"summary": "Latest revision", "parameters": [id.clone()]}),
        ok(200, "revision", r("Revision")),
        &[404],
    );
    add(
        "put",
        "/api/scenarios/{id}",
        "updateScenario",
        put(super::scenarios::update),
        json!({"summary": "Store a new revision (optimistic concurrency)", "parameters": [id.clone()],
        "requestBody": body("UpdateScenario")}),
        ok(200, "revised", r("ScenarioSummary")),
        &[404, 409, 507],
    );
    add(
        "delete",
        "/api/scenarios/{id}",
        "deleteScenario",
        delete(super::scenarios::remove),
        json!({"summary": "Delete a scenario and its revisions", "parameters": [id.clone()]}),
        (204, json!({"description": "deleted"})),
        &[404],
    );
    add(
        "get",
        "/api/scenarios/{id}/revisions",
        "listScenarioRevisions",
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
        "getScenarioRevision",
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
        "run",
        post(super::runs::run),
        json!({"summary": "Run modes on a scenario; the report `ridelab run` prints", "requestBody": body("RunRequest")}),
        report,
        &[404, 429, 503],
    );
    add(
        "post",
        "/api/robustness",
        "runRobustnessStudy",
        post(super::robustness::create),
        json!({"summary": "A Monte Carlo robustness study of a scenario's gains: each metric's distribution and how often ARC beats no control and PRC", "requestBody": body("RobustnessRequest")}),
        ok(200, "report", r("RobustReport")),
        &[404, 429, 503],
    );
    let page_params = json!([
        {"name": "after", "in": "query", "schema": {"type": "integer", "format": "int64", "default": 0, "minimum": 0, "maximum": i64::MAX}, "description": "ids above this"},
        {"name": "limit", "in": "query", "schema": {"type": "integer", "default": 50, "minimum": 1, "maximum": 500}}]);
    add(
        "get",
        "/api/batches",
        "listBatches",
        get(super::batches::list),
        json!({"summary": "Every batch, oldest first, in pages (follow `next`)", "parameters": page_params.clone()}),
        ok(200, "batches", r("BatchList")),
        &[422],
    );
    add(
        "post",
        "/api/batches",
        "createBatch",
        post(super::batches::create),
        json!({"summary": "Start a batch (variants or a full-factorial sweep)", "requestBody": body("BatchRequest")}),
        ok(202, "accepted", r("BatchAccepted")),
        &[404, 429, 507],
    );
    add(
        "get",
        "/api/batches/{id}",
        "getBatch",
        get(super::batches::status),
        json!({"summary": "Status, progress and (when finished) the results table", "parameters": [id.clone()]}),
        ok(200, "batch", r("Batch")),
        &[404],
    );
    add(
        "delete",
        "/api/batches/{id}",
        "deleteBatch",
        delete(super::batches::remove),
        json!({"summary": "Cancel a running batch (200), or delete a finished one (204)", "parameters": [id.clone()]}),
        ok(200, "cancelling: the batch stops after its running variants", r("Cancelling")),
        &[404],
    );
    add(
        "post",
        "/api/batches/{id}/cancel",
        "cancelBatch",
        post(super::batches::cancel),
        json!({"summary": "Stop a queued or running batch; it keeps the rows it stored and ends `cancelled`", "parameters": [id.clone()]}),
        ok(202, "cancelling: the batch stops after its running variants", r("Cancelling")),
        &[404, 409],
    );
    add(
        "get",
        "/api/batches/{id}/events",
        "streamBatchEvents",
        get(super::batches::events),
        json!({"summary": "Progress as server-sent events: `progress` events (data: BatchProgress) at most every 100 ms, then one `end`",
            "parameters": [id.clone()]}),
        sse("BatchProgress"),
        &[404, 429],
    );
    add(
        "get",
        "/api/batches/{id}/results.csv",
        "getBatchResultsCsv",
        get(super::batches::csv),
        json!({"summary": "The results table as CSV", "parameters": [id.clone()]}),
        (
            200,
            json!({"description": "CSV: variant, the swept columns, mode, every metric, error",
            "content": {"text/csv": {"schema": {"type": "string"}}}}),
        ),
        &[404],
    );
    add(
        "post",
        "/api/sessions",
        "createSession",
        post(super::sessions::create),
        json!({"summary": "Open a stepping session: the plant of a scenario source at rest, at its first sample; `mode` external (the harness commands the valve) or a built-in one", "requestBody": body("SessionRequest")}),
        ok(201, "open, at its first sample", r("SessionState")),
        &[404, 429],
    );
    add(
        "get",
        "/api/sessions/{id}",
        "getSession",
        get(super::sessions::get),
        json!({"summary": "A session: its current sample, how far it has stepped, and its metrics once the run has ended", "parameters": [id.clone()]}),
        ok(200, "session", r("SessionState")),
        &[404],
    );
    add(
        "post",
        "/api/sessions/{id}/steps",
        "stepSession",
        post(super::sessions::step),
        json!({"summary": "Hold each command (V) over one sample period, in order: the samples they gave (a bad command refuses them all, naming it)", "parameters": [id.clone()], "requestBody": body("StepRequest")}),
        ok(200, "stepped", r("StepAnswer")),
        &[404, 409],
    );
    add(
        "delete",
        "/api/sessions/{id}",
        "deleteSession",
        delete(super::sessions::remove),
        json!({"summary": "Close a session (its plant freed)", "parameters": [id.clone()]}),
        (204, json!({"description": "closed"})),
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
            "get",
            &format!("/api/{plural}"),
            &format!("list{}s", title("")),
            get(move |State(st): State<AppState>, q: Result<axum::extract::Query<super::PageQuery>, axum::extract::rejection::QueryRejection>| async move { super::searches::list(&st, kind, q).await }),
            json!({"summary": format!("Every {noun}, oldest first, in pages (follow `next`)"), "parameters": page_params.clone()}),
            ok(200, plural, r(&title("List"))),
            &[422],
        );
        add(
            "post",
            &format!("/api/{plural}"),
            &format!("create{}", title("")),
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
            &format!("get{}", title("")),
            get(move |State(st): State<AppState>, ApiPath(id): ApiPath<i64>| async move { super::searches::status(&st, kind, id).await }),
            json!({"summary": format!("A {noun}'s status, progress and, when done, {result}"), "parameters": [id.clone()]}),
            ok(200, noun, r(&title(""))),
            &[404],
        );
        add(
            "delete",
            &at,
            &format!("delete{}", title("")),
            delete(move |State(st): State<AppState>, ApiPath(id): ApiPath<i64>| async move { super::searches::remove(&st, kind, id).await }),
            json!({"summary": format!("Cancel a queued or running {noun} (200), or delete an ended one (204)"), "parameters": [id.clone()]}),
            ok(200, &format!("cancelling: {stops}"), r("Cancelling")),
            &[404],
        );
        add(
            "post",
            &format!("{at}/cancel"),
            &format!("cancel{}", title("")),
            post(move |State(st): State<AppState>, ApiPath(id): ApiPath<i64>| async move { super::searches::cancel(&st, kind, id).await }),
            json!({"summary": format!("Stop a queued or running {noun}; it ends `cancelled`"), "parameters": [id.clone()]}),
            ok(202, &format!("cancelling: {stops}"), r("Cancelling")),
            &[404, 409],
        );
        add(
            "get",
            &format!("{at}/events"),
            &format!("stream{}Events", title("")),
            get(move |State(st): State<AppState>, client: crate::client::Client, seen: super::LastEventId, ApiPath(id): ApiPath<i64>| async move { super::searches::events(&st, client, seen, kind, id).await }),
            json!({"summary": format!("Progress as server-sent events: `progress` events (data: {}) at most every 100 ms, then one `end`", title("Progress")),
                "parameters": [id.clone()]}),
            sse(&title("Progress")),
            &[404, 429],
        );
    }
    // Conventions, documented where they hold: Location on every 201/202, ETags and
    // preconditions on a scenario, Idempotency-Key on job creation, X-Request-Id everywhere.
    let header = |desc: &str| json!({"description": desc, "schema": {"type": "string"}});
    for r in routes.iter_mut() {
        let responses = r.op["responses"].as_object_mut().expect("responses");
        for code in ["201", "202"] {
            if let Some(resp) = responses.get_mut(code) {
                resp["headers"]["Location"] = header("the created (or cancelled) resource's path");
            }
        }
        for resp in responses.values_mut() {
            resp["headers"]["X-Request-Id"] =
                header("the request's id: the client's own `X-Request-Id`, else a new UUID; the server logs it");
        }
        let scenario = r.path.starts_with("/api/scenarios/{id}");
        if scenario && r.method == "get" && !r.path.ends_with("/revisions") {
            r.op["responses"]["200"]["headers"]["ETag"] = header("the revision's entity tag, `\"rN\"`");
            r.op["responses"]["304"] = json!({"description": "not modified: If-None-Match names this revision",
                "headers": {"ETag": header("the revision's entity tag")}});
            r.op["parameters"]
                .as_array_mut()
                .unwrap()
                .push(json!({"name": "If-None-Match", "in": "header", "required": false,
                "schema": {"type": "string"}, "description": "answer 304 when this is the revision's ETag"}));
        }
        if scenario && (r.method == "put" || r.method == "delete") && r.path == "/api/scenarios/{id}" {
            r.op["parameters"].as_array_mut().unwrap().push(json!({"name": "If-Match", "in": "header", "required": false,
                "schema": {"type": "string"}, "description": "the ETag of the revision edited (`\"rN\"`, from GET), or `*`: a stale one gets 412 and nothing is written"}));
            r.op["responses"]["412"] = json!({"description": "If-Match names a revision that is not the latest (`latest_revision` says which is)",
                "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}});
            if r.method == "put" {
                r.op["responses"]["200"]["headers"]["ETag"] = header("the new revision's entity tag");
            }
        }
        if r.method == "post" && r.path == "/api/scenarios" {
            r.op["responses"]["201"]["headers"]["ETag"] = header("revision 1's entity tag");
        }
        if r.method == "post" && crate::idempotency::JOB_COLLECTIONS.contains(&r.path.as_str()) {
            let params = r.op.as_object_mut().unwrap().entry("parameters").or_insert_with(|| json!([]));
            params.as_array_mut().unwrap().push(json!({"name": "Idempotency-Key", "in": "header", "required": false,
                "schema": {"type": "string", "minLength": 1, "maxLength": 255, "pattern": "^[!-~]+$"},
                "description": "a key of the client's choosing (a UUID): the same key with the same body within a day answers the first 202 again (`Idempotent-Replayed: true`) instead of starting another job; with another body, 422; while the first is being handled, 409"}));
            r.op["responses"]["202"]["headers"]["Idempotent-Replayed"] =
                header("`true` on an answer replayed for an Idempotency-Key");
            for c in ["409", "422"] {
                r.op["responses"][c] = json!({"description": problem_description(c.parse().unwrap()),
                    "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}});
            }
        }
    }
    // Event streams resume: each event's id is the job's position.
    for r in routes.iter_mut().filter(|r| r.path.ends_with("/events")) {
        r.op["parameters"].as_array_mut().expect("an events route has its id").push(json!({
            "name": "Last-Event-ID", "in": "header", "required": false, "schema": {"type": "string"},
            "description": "the id of the last event seen, when reconnecting: only newer progress is sent, and the `end`; once the end was seen, 204 (EventSource then stops reconnecting)"}));
        r.op["responses"]["204"] =
            json!({"description": "the job has ended and Last-Event-ID says its end was seen: nothing more"});
    }
    for r in routes.iter_mut() {
        for resp in r.op["responses"].as_object_mut().expect("responses").values_mut() {
            resp["headers"]["X-Request-Id"] =
                header("the request's id: the client's own `X-Request-Id`, else a new UUID; the server logs it");
        }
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
        "tags": [
            {"name": "meta", "description": "health, this document, presets, the tunables table"},
            {"name": "scenarios", "description": "stored, versioned scenarios"},
            {"name": "runs", "description": "one run of a scenario's modes; a Monte Carlo robustness study"},
            {"name": "batches", "description": "variants and sweeps as jobs"},
            {"name": "calibrations", "description": "fitting physics parameters to measured runs, as jobs"},
            {"name": "tunings", "description": "auto-tuning the controller's gains, as jobs"},
            {"name": "links", "description": "short share links of the page's settings"},
            {"name": "sessions", "description": "stepping sessions: a controller of the harness's own in the loop, sample by sample"}],
        "paths": paths,
        "components": {"schemas": component_schemas()},
    })
}
