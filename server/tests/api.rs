//! The API: router-level tests with `oneshot`, and over a real port.

#[path = "support/client.rs"]
mod client;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use http_body_util::BodyExt;
use ridelab_server::app::{api, AppState, Config};
use ridelab_server::db::Db;
use serde_json::{json, Value};
use tower::ServiceExt;

fn state() -> AppState {
    AppState::new(Db::memory().unwrap(), Config::default())
}

async fn call(app: &axum::Router, method: &str, uri: &str, body: Option<Value>) -> (StatusCode, String, Value) {
    let mut req = Request::builder().method(method).uri(uri);
    let body = match body {
        Some(v) => {
            req = req.header("content-type", "application/json");
            Body::from(v.to_string())
        }
        None => Body::empty(),
    };
    let resp = app.clone().oneshot(req.body(body).unwrap()).await.unwrap();
    let status = resp.status();
    let ct = resp.headers().get("content-type").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
    let bytes = resp.into_body().collect().await.unwrap().to_bytes();
    let v = serde_json::from_slice(&bytes).unwrap_or(Value::String(String::from_utf8_lossy(&bytes).into()));
    (status, ct, v)
}

/// GET `uri` on the router until the job there has ended (done or failed; up to 30 s).
async fn until_ended(app: &axum::Router, uri: &str) -> Value {
    let mut v = Value::Null;
    for _ in 0..600 {
        let (st, _, got) = call(app, "GET", uri, None).await;
        assert_eq!(st, StatusCode::OK, "{got}");
        v = got;
        if v["status"] == "done" || v["status"] == "failed" {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    v
}

#[tokio::test]
async fn health_names_the_model_version() {
    let app = api(state());
    let (s, _, v) = call(&app, "GET", "/api/health", None).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(v["model_version"], ridelab_model::MODEL_VERSION);
}

#[tokio::test]
async fn create_read_revise_conflict_delete() {
    let app = api(state());
    let (s, _, v) =
        call(&app, "POST", "/api/scenarios", Some(json!({"name": "bumpy", "scenario": {"road": {"speed": 2.5}}})))
            .await;
    assert_eq!(s, StatusCode::CREATED, "{v}");
    let id = v["id"].as_i64().unwrap();
    assert_eq!(v["revision"], 1);
    let (s, _, v) = call(&app, "GET", &format!("/api/scenarios/{id}"), None).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(v["scenario"]["road"]["speed"], 2.5);
    assert_eq!(v["scenario"]["vehicle"]["chassis_mass"], 12000.0, "stored resolved, defaults filled");
    let (s, _, v) = call(
        &app,
        "PUT",
        &format!("/api/scenarios/{id}"),
        Some(json!({"revision": 1, "scenario": {"road": {"speed": 3.0}}})),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{v}");
    assert_eq!(v["revision"], 2);
    // A stale edit: 409, nothing overwritten.
    let (s, ct, v) = call(
        &app,
        "PUT",
        &format!("/api/scenarios/{id}"),
        Some(json!({"revision": 1, "scenario": {"road": {"speed": 9.0}}})),
    )
    .await;
    assert_eq!(s, StatusCode::CONFLICT);
    assert_eq!(ct, "application/problem+json");
    assert_eq!(v["latest_revision"], 2);
    let (_, _, v) = call(&app, "GET", &format!("/api/scenarios/{id}"), None).await;
    assert_eq!(v["scenario"]["road"]["speed"], 3.0);
    let (_, _, v) = call(&app, "GET", &format!("/api/scenarios/{id}/revisions"), None).await;
    assert_eq!(v["items"].as_array().unwrap().len(), 2);
    let (_, _, v) = call(&app, "GET", &format!("/api/scenarios/{id}/revisions/1"), None).await;
    assert_eq!(v["scenario"]["road"]["speed"], 2.5);
    let (_, _, v) = call(&app, "GET", "/api/scenarios?name=bum", None).await;
    assert_eq!(v["total"], 1);
    let (_, _, v) = call(&app, "GET", "/api/scenarios?name=zzz", None).await;
    assert_eq!(v["total"], 0);
    let (s, _, _) = call(&app, "DELETE", &format!("/api/scenarios/{id}"), None).await;
    assert_eq!(s, StatusCode::NO_CONTENT);
    let (s, _, _) = call(&app, "GET", &format!("/api/scenarios/{id}"), None).await;
    assert_eq!(s, StatusCode::NOT_FOUND);
}

/// Start the full app (API + static files) on an ephemeral loopback port.
async fn spawn(state: AppState) -> std::net::SocketAddr {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let web = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../web"));
    tokio::spawn(async move {
        let app = ridelab_server::app::app(state, Some(web));
        ridelab_server::serve::serve_on(listener, app, Default::default(), std::future::pending()).await.unwrap();
    });
    addr
}

async fn http(addr: std::net::SocketAddr, method: &str, path: &str, body: Option<&str>) -> (u16, String) {
    client::request(addr, method, path, body).await.unwrap()
}

#[tokio::test]
async fn real_port_serves_the_api_and_the_web_app() {
    let addr = spawn(state()).await;
    let (s, b) = http(addr, "GET", "/api/health", None).await;
    assert_eq!(s, 200, "{b}");
    let (s, _) = http(addr, "GET", "/", None).await;
    assert_eq!(s, 200);
    let (s, b) = http(addr, "GET", "/api/nothing-here", None).await;
    assert_eq!(s, 404);
    assert!(b.contains("not-found"), "{b}");
}

#[tokio::test]
async fn the_database_survives_a_restart_with_every_revision() {
    let dir = std::env::temp_dir().join(format!("ridelab-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("restart.db");
    let _ = std::fs::remove_file(&path);
    {
        let app = api(AppState::new(Db::open(&path).unwrap(), Config::default()));
        let (_, _, v) = call(&app, "POST", "/api/scenarios", Some(json!({"name": "kept", "scenario": {}}))).await;
        let id = v["id"].as_i64().unwrap();
        for (rev, speed) in [(1, 2.0), (2, 2.5), (3, 3.0)] {
            let (s, _, _) = call(
                &app,
                "PUT",
                &format!("/api/scenarios/{id}"),
                Some(json!({"revision": rev, "scenario": {"road": {"speed": speed}}})),
            )
            .await;
            assert_eq!(s, StatusCode::OK);
        }
        // A batch "running" when the process dies.
        let db = Db::open(&path).unwrap();
        db.with(|c| {
            c.execute(
                "INSERT INTO batches (status, total, request, columns, model_version, created_at)
                 VALUES ('running', 10, '{\"modes\":[\"none\"]}', '[]', 'x', 'now')",
                [],
            )?;
            Ok::<_, ridelab_server::db::StoreError>(())
        })
        .unwrap();
    }
    let app = api(AppState::new(Db::open(&path).unwrap(), Config::default()));
    let (_, _, v) = call(&app, "GET", "/api/scenarios/1/revisions", None).await;
    assert_eq!(v["items"].as_array().unwrap().len(), 4);
    for (n, speed) in [(1, 7.0 / 3.6), (2, 2.0), (3, 2.5), (4, 3.0)] {
        let (_, _, v) = call(&app, "GET", &format!("/api/scenarios/1/revisions/{n}"), None).await;
        assert_eq!(v["scenario"]["road"]["speed"], speed, "revision {n}");
    }
    let (_, _, v) = call(&app, "GET", "/api/batches/1", None).await;
    assert_eq!(v["status"], "interrupted", "{v}");
    let rows = v["rows"].as_array().unwrap().len();
    assert_eq!(v["done"].as_u64(), Some(rows as u64), "done must count the stored rows");
}

#[tokio::test]
async fn a_run_equals_the_cli_report_number_for_number() {
    let app = api(state());
    let (s, _, api_report) = call(
        &app,
        "POST",
        "/api/runs",
        Some(json!({"preset": "case2", "modes": ["none", "arc", "prc"], "series": false})),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{api_report}");
    let mut out = Vec::new();
    let args: Vec<String> = ["ridelab", "run", "--preset", "case2", "--modes", "none,arc,prc", "--no-series"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    ridelab_server::cli::try_main(&args, &mut out).unwrap();
    let cli_report: Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(api_report, cli_report, "same fields, same numbers (f64 round-trip)");
    // And the same request twice gives the same bytes.
    let req = || Request::builder().method("POST").uri("/api/runs").header("content-type", "application/json");
    let body = json!({"preset": "case1", "series": true, "decimate": 10}).to_string();
    let a = app.clone().oneshot(req().body(Body::from(body.clone())).unwrap()).await.unwrap();
    let b = app.clone().oneshot(req().body(Body::from(body)).unwrap()).await.unwrap();
    let a = a.into_body().collect().await.unwrap().to_bytes();
    let b = b.into_body().collect().await.unwrap().to_bytes();
    assert_eq!(a, b);
}

#[tokio::test]
async fn a_stored_scenario_runs_by_id_and_revision() {
    let app = api(state());
    let (_, _, v) =
        call(&app, "POST", "/api/scenarios", Some(json!({"name": "s", "scenario": {"sim": {"duration": 2.0}}}))).await;
    let id = v["id"].as_i64().unwrap();
    call(
        &app,
        "PUT",
        &format!("/api/scenarios/{id}"),
        Some(json!({"revision": 1, "scenario": {"sim": {"duration": 3.0}}})),
    )
    .await;
    let (_, _, r1) =
        call(&app, "POST", "/api/runs", Some(json!({"scenario_id": id, "revision": 1, "series": false}))).await;
    let (_, _, r2) = call(&app, "POST", "/api/runs", Some(json!({"scenario_id": id, "series": false}))).await;
    assert_eq!(r1["scenario"]["sim"]["duration"], 2.0);
    assert_eq!(r2["scenario"]["sim"]["duration"], 3.0);
    let (s, _, v) = call(&app, "POST", "/api/runs", Some(json!({"scenario_id": id, "revision": 9}))).await;
    assert_eq!(s, StatusCode::NOT_FOUND, "{v}");
}

#[tokio::test]
async fn bad_inputs_get_the_documented_status_and_name_the_field_and_change_nothing() {
    let app = api(AppState::new(
        Db::memory().unwrap(),
        Config { body_limit: 64 * 1024, max_run_seconds: 100.0, ..Config::default() },
    ));
    let (_, _, v) = call(&app, "POST", "/api/scenarios", Some(json!({"name": "keep", "scenario": {}}))).await;
    let id = v["id"].as_i64().unwrap();
    let (_, _, before) = call(&app, "GET", &format!("/api/scenarios/{id}"), None).await;
    let raw = |uri: &str, method: &str, body: String| {
        Request::builder()
            .method(method)
            .uri(uri)
            .header("content-type", "application/json")
            .body(Body::from(body))
            .unwrap()
    };
    let big = format!("{{\"name\": \"x\", \"description\": \"{}\", \"scenario\": {{}}}}", "a".repeat(100 * 1024));
    let cases: Vec<(&str, Request<Body>, StatusCode, &str)> = vec![
        ("malformed JSON", raw("/api/scenarios", "POST", "{\"name\": ".into()), StatusCode::BAD_REQUEST, ""),
        (
            "wrong type",
            raw("/api/runs", "POST", json!({"preset": "case1", "modes": "none"}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "modes",
        ),
        (
            "NaN",
            raw("/api/runs", "POST", "{\"scenario\": {\"sim\": {\"dt\": NaN}}}".into()),
            StatusCode::BAD_REQUEST,
            "",
        ),
        (
            "NaN as text",
            raw("/api/runs", "POST", json!({"scenario": {"sim": {"dt": "NaN"}}}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scenario.sim.dt",
        ),
        (
            "negative mass",
            raw("/api/runs", "POST", json!({"scenario": {"vehicle": {"chassis_mass": -1.0}}}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scenario.vehicle.chassis_mass",
        ),
        (
            "unknown field",
            raw("/api/runs", "POST", json!({"scenario": {"vehicle": {"wings": 2}}}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scenario.vehicle",
        ),
        (
            "unknown request field",
            raw("/api/runs", "POST", json!({"preset": "case1", "fast": true}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "fast",
        ),
        (
            "huge duration",
            raw("/api/runs", "POST", json!({"scenario": {"sim": {"duration": 1e6}}}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scenario.sim.duration",
        ),
        (
            "over the run limit",
            raw(
                "/api/runs",
                "POST",
                json!({"preset": "case1", "set": {"sim.duration": 60.0}, "modes": ["none", "arc"]}).to_string(),
            ),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scenario.sim.duration",
        ),
        ("oversized body", raw("/api/scenarios", "POST", big), StatusCode::PAYLOAD_TOO_LARGE, ""),
        (
            "unknown id",
            raw("/api/scenarios/999", "PUT", json!({"revision": 1, "scenario": {}}).to_string()),
            StatusCode::NOT_FOUND,
            "",
        ),
        (
            "unknown preset",
            raw("/api/runs", "POST", json!({"preset": "moon"}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "preset",
        ),
        (
            "unknown set path",
            raw("/api/runs", "POST", json!({"preset": "case1", "set": {"sim.warp": 1}}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "set.sim.warp",
        ),
        (
            "two sources",
            raw("/api/runs", "POST", json!({"preset": "case1", "scenario": {}}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "",
        ),
        (
            "bad revise",
            raw(
                &format!("/api/scenarios/{id}"),
                "PUT",
                json!({"revision": 1, "scenario": {"tires": {"vertical_stiffness": 0}}}).to_string(),
            ),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scenario.tires.vertical_stiffness",
        ),
        (
            "empty name",
            raw("/api/scenarios", "POST", json!({"name": " ", "scenario": {}}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "name",
        ),
        (
            "empty sweep axis",
            raw(
                "/api/batches",
                "POST",
                json!({"preset": "case1", "sweep": [{"path": "road.speed", "values": []}]}).to_string(),
            ),
            StatusCode::UNPROCESSABLE_ENTITY,
            "sweep[0].values",
        ),
        (
            "bad variant",
            raw("/api/batches", "POST", json!({"preset": "case1", "variants": [{}, {"road.speed": -3}]}).to_string()),
            StatusCode::UNPROCESSABLE_ENTITY,
            "variants[1].road.speed",
        ),
        ("unknown batch", raw("/api/batches/77", "GET", String::new()), StatusCode::NOT_FOUND, ""),
    ];
    for (what, req, want, field) in cases {
        let resp = app.clone().oneshot(req).await.unwrap();
        let status = resp.status();
        let ct = resp.headers().get("content-type").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
        let body: Value = serde_json::from_slice(&resp.into_body().collect().await.unwrap().to_bytes()).unwrap();
        assert_eq!(status, want, "{what}: {body}");
        assert_eq!(ct, "application/problem+json", "{what}");
        assert_eq!(body["status"], want.as_u16(), "{what}");
        assert!(body["type"].as_str().unwrap().starts_with("/problems/"), "{what}");
        if !field.is_empty() {
            let paths: Vec<&str> = body["errors"]
                .as_array()
                .map(|a| a.iter().map(|e| e["path"].as_str().unwrap()).collect())
                .unwrap_or_default();
            assert!(paths.iter().any(|p| p.starts_with(field)), "{what}: {field} not in {paths:?}");
        }
    }
    let (_, _, after) = call(&app, "GET", &format!("/api/scenarios/{id}"), None).await;
    assert_eq!(before, after, "stored data unchanged");
    let (_, _, list) = call(&app, "GET", "/api/scenarios", None).await;
    assert_eq!(list["total"], 1);
}

#[tokio::test]
async fn the_openapi_document_lists_every_route_the_router_serves() {
    let app = api(state());
    let (_, _, doc) = call(&app, "GET", "/api/openapi.json", None).await;
    assert_eq!(doc["openapi"], "3.1.0");
    let mut listed: Vec<(String, String)> = Vec::new();
    for (path, ops) in doc["paths"].as_object().unwrap() {
        for method in ops.as_object().unwrap().keys() {
            listed.push((method.clone(), path.clone()));
        }
    }
    listed.sort();
    // The router and the document are built from one table, each route once.
    let mut routes: Vec<(String, String)> =
        ridelab_server::routes::meta::table().iter().map(|r| (r.method.to_string(), r.path.clone())).collect();
    routes.sort();
    let before = routes.len();
    routes.dedup();
    assert_eq!(routes.len(), before, "a route listed twice");
    assert!(routes.len() >= 29, "{}", routes.len());
    assert_eq!(listed, routes);
    // Every listed operation is really routed: it never answers with the API's route-level
    // 404 ("route … not found") nor 405.
    for (method, path) in &routes {
        let uri = path.replace("{id}", "1").replace("{n}", "1");
        let req = Request::builder()
            .method(method.to_uppercase().as_str())
            .uri(&uri)
            .header("content-type", "application/json");
        let resp = app.clone().oneshot(req.body(Body::from("{}")).unwrap()).await.unwrap();
        let status = resp.status();
        let body = String::from_utf8_lossy(&resp.into_body().collect().await.unwrap().to_bytes()).to_string();
        assert_ne!(status, StatusCode::METHOD_NOT_ALLOWED, "{method} {path}");
        assert!(!body.contains("\"route /api"), "{method} {path} is not routed: {body}");
    }
    // Schemas are there and describe the scenario.
    assert!(doc["components"]["schemas"]["Scenario"]["properties"]["vehicle"].is_object());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_of_120_variants_completes_with_progress_and_csv() {
    let st = state();
    let addr = spawn(st.clone()).await;
    let req = json!({
        "preset": "case1",
        "set": {"sim.duration": 2.0},
        "sweep": [
            {"path": "arc.filter_gain", "range": {"start": 1e-8, "stop": 2e-7, "steps": 12, "log": true}},
            {"path": "road.speed", "range": {"start": 1.0, "stop": 3.0, "steps": 10}}
        ],
        "modes": ["none", "arc"]
    });
    let (s, b) = http(addr, "POST", "/api/batches", Some(&req.to_string())).await;
    assert_eq!(s, 202, "{b}");
    let v: Value = serde_json::from_str(&b).unwrap();
    let id = v["id"].as_i64().unwrap();
    assert_eq!(v["total"], 240);
    // Progress over server-sent events until `end`.
    let (s, events) = http(addr, "GET", &format!("/api/batches/{id}/events"), None).await;
    assert_eq!(s, 200);
    let datas: Vec<Value> = events
        .lines()
        .filter_map(|l| l.strip_prefix("data: ").or_else(|| l.strip_prefix("data:")))
        .map(|d| serde_json::from_str(d.trim()).unwrap())
        .collect();
    let last = datas.last().expect("at least one event");
    assert_eq!(last["status"], "done", "{events}");
    assert_eq!(last["done"], 240);
    assert!(datas.windows(2).all(|w| w[0]["done"].as_u64() <= w[1]["done"].as_u64()), "progress never goes back");
    let (_, b) = http(addr, "GET", &format!("/api/batches/{id}"), None).await;
    let v: Value = serde_json::from_str(&b).unwrap();
    assert_eq!(v["done"], v["total"]);
    assert_eq!(v["rows"].as_array().unwrap().len(), 240);
    let (s, csv) = http(addr, "GET", &format!("/api/batches/{id}/results.csv"), None).await;
    assert_eq!(s, 200);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..4], &["variant", "arc.filter_gain", "road.speed", "mode"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 240);
    for r in &rows {
        assert_eq!(r.len(), header.len());
        let acc: f64 = r[4].parse().unwrap();
        assert!(acc.is_finite() && acc > 0.0);
    }
    // The metrics of a variant equal a direct run of it.
    let mut s1 = ridelab_model::presets::case1();
    s1.sim.duration = 2.0;
    s1.road.speed = 1.0;
    s1.arc.filter_gain = 1e-8;
    let direct = ridelab_model::run(&s1, ridelab_model::Mode::Arc).unwrap().metrics;
    let row = rows.iter().find(|r| r[0] == "0" && r[3] == "arc").unwrap();
    assert_eq!(row[4].parse::<f64>().unwrap(), direct.cabin_acc_rms);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fifty_concurrent_runs_all_succeed_with_correct_results() {
    let addr = spawn(state()).await;
    let expect: Vec<f64> = (0..5)
        .map(|k| {
            let mut s = ridelab_model::presets::case1();
            s.road.speed = 1.5 + 0.25 * k as f64;
            ridelab_model::run(&s, ridelab_model::Mode::None).unwrap().metrics.cabin_acc_rms
        })
        .collect();
    let tasks: Vec<_> = (0..50)
        .map(|i| {
            tokio::spawn(async move {
                let k = i % 5;
                let body = json!({"preset": "case1", "set": {"road.speed": 1.5 + 0.25 * k as f64}, "series": false})
                    .to_string();
                let (s, b) = http(addr, "POST", "/api/runs", Some(&body)).await;
                (k, s, b)
            })
        })
        .collect();
    for t in tasks {
        let (k, s, b) = t.await.unwrap();
        assert_eq!(s, 200, "{b}");
        let v: Value = serde_json::from_str(&b).unwrap();
        assert_eq!(v["results"]["none"]["metrics"]["cabin_acc_rms"].as_f64().unwrap(), expect[k]);
    }
}

#[tokio::test]
async fn of_many_variants_the_first_bad_one_is_reported_and_nothing_is_stored() {
    let app = api(state());
    // Variants 7 and 990 are bad: the error names 7 alone, and nothing is stored.
    let variants: Vec<Value> = (0..1000)
        .map(|i| match i {
            7 => json!({"road.speed": -3}),
            990 => json!({"payload.mass": -1}),
            _ => json!({"road.speed": 1.0 + 1e-3 * i as f64}),
        })
        .collect();
    let body = json!({"preset": "case1", "variants": variants, "modes": ["none"]});
    let (s, _, v) = call(&app, "POST", "/api/batches", Some(body)).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    let paths: Vec<&str> = v["errors"].as_array().unwrap().iter().map(|e| e["path"].as_str().unwrap()).collect();
    assert_eq!(paths, ["variants[7].road.speed"], "{v}");
    // The list is validated in parts, a thread each: a bad variant in a later part is named by
    // its index in the whole list.
    let mut variants = variants;
    variants[7] = json!({"road.speed": 1.5});
    let body = json!({"preset": "case1", "variants": variants, "modes": ["none"]});
    let (s, _, v) = call(&app, "POST", "/api/batches", Some(body)).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    let paths: Vec<&str> = v["errors"].as_array().unwrap().iter().map(|e| e["path"].as_str().unwrap()).collect();
    assert_eq!(paths, ["variants[990].payload.mass"], "{v}");
    let (s, _, v) = call(&app, "GET", "/api/batches/1", None).await;
    assert_eq!(s, StatusCode::NOT_FOUND, "{v}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_running_batch_can_be_cancelled_and_the_queue_limit_is_a_429() {
    let st =
        AppState::new(Db::memory().unwrap(), Config { max_queued_seconds: 3000.0, workers: 1, ..Config::default() });
    let app = api(st);
    let big = json!({"preset": "case1", "variants": (0..200).map(|i| json!({"road.speed": 1.0 + 0.01 * i as f64})).collect::<Vec<_>>(), "modes": ["none"]});
    let (s, _, v) = call(&app, "POST", "/api/batches", Some(big.clone())).await;
    assert_eq!(s, StatusCode::ACCEPTED, "{v}");
    let id = v["id"].as_i64().unwrap();
    // 200 × 10 s queued: another 200 would pass 3000 s.
    let (s, _, v) = call(&app, "POST", "/api/batches", Some(big)).await;
    assert_eq!(s, StatusCode::TOO_MANY_REQUESTS, "{v}");
    let (s, _, v) = call(&app, "POST", &format!("/api/batches/{id}/cancel"), None).await;
    assert_eq!((s, &v["status"]), (StatusCode::ACCEPTED, &json!("cancelling")), "{v}");
    for _ in 0..200 {
        let (_, _, v) = call(&app, "GET", &format!("/api/batches/{id}"), None).await;
        if v["status"] != "running" && v["status"] != "queued" {
            assert_eq!(v["status"], "cancelled");
            let done = v["done"].as_u64().unwrap();
            assert!(done < 200);
            assert_eq!(v["rows"].as_array().unwrap().len() as u64, done, "the rows it stored are kept");
            // Ended: a second cancel is a conflict, and the batch is still there.
            let (s, _, v) = call(&app, "POST", &format!("/api/batches/{id}/cancel"), None).await;
            assert_eq!((s, &v["type"]), (StatusCode::CONFLICT, &json!("/problems/conflict")), "{v}");
            let (s, _, _) = call(&app, "GET", &format!("/api/batches/{id}"), None).await;
            assert_eq!(s, StatusCode::OK);
            return;
        }
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    panic!("batch did not stop");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancelled_queued_batch_ends_at_once_and_gives_its_budget_back() {
    // Issue 29, point 5: it stayed `queued`, holding its budget, until the batches ahead of it
    // had run, and other clients got 429 meanwhile.
    let st =
        AppState::new(Db::memory().unwrap(), Config { max_queued_seconds: 100_000.0, workers: 1, ..Config::default() });
    let app = api(st);
    // 400 runs of 60 s each: 24 000 s of budget, seconds of work on one worker.
    let big = json!({"preset": "case1", "set": {"sim.duration": 60.0},
        "variants": (0..400).map(|i| json!({"road.speed": 1.0 + 0.01 * i as f64})).collect::<Vec<_>>(), "modes": ["none"]});
    let post = |app: axum::Router, body: Value| async move { call(&app, "POST", "/api/batches", Some(body)).await };
    let (s, _, a) = post(app.clone(), big.clone()).await;
    assert_eq!(s, StatusCode::ACCEPTED, "{a}");
    let (s, _, b) = post(app.clone(), big.clone()).await;
    assert_eq!(s, StatusCode::ACCEPTED, "{b}");
    let (a, b) = (a["id"].as_i64().unwrap(), b["id"].as_i64().unwrap());
    let (s, _, v) = post(app.clone(), big.clone()).await;
    assert_eq!(s, StatusCode::TOO_MANY_REQUESTS, "a third fits only once one gives its budget back: {v}");
    let (_, _, v) = call(&app, "GET", &format!("/api/batches/{b}"), None).await;
    assert_eq!(v["status"], "queued", "{v}");
    let t0 = std::time::Instant::now();
    let (s, _, v) = call(&app, "POST", &format!("/api/batches/{b}/cancel"), None).await;
    assert_eq!(s, StatusCode::ACCEPTED, "{v}");
    let (_, _, v) = call(&app, "GET", &format!("/api/batches/{b}"), None).await;
    assert_eq!((&v["status"], &v["done"]), (&json!("cancelled"), &json!(0)), "{v}");
    let (s, _, c) = post(app.clone(), big).await;
    assert_eq!(s, StatusCode::ACCEPTED, "the budget was not given back: {c}");
    assert!(t0.elapsed() < std::time::Duration::from_secs(1), "{:?}", t0.elapsed());
    let (_, _, v) = call(&app, "GET", &format!("/api/batches/{a}"), None).await;
    assert_eq!(v["status"], "running", "the batch ahead still runs: {v}");
    for id in [a, c["id"].as_i64().unwrap()] {
        call(&app, "POST", &format!("/api/batches/{id}/cancel"), None).await;
    }
}

/// Split a shell line into words (single and double quotes, no escapes needed here).
fn shell_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut cur = String::new();
    let mut quote: Option<char> = None;
    let mut any = false;
    for c in line.chars() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => cur.push(c),
            None if c == '\'' || c == '"' => {
                quote = Some(c);
                any = true;
            }
            None if c.is_whitespace() => {
                if any || !cur.is_empty() {
                    words.push(std::mem::take(&mut cur));
                    any = false;
                }
            }
            None => cur.push(c),
        }
    }
    if any || !cur.is_empty() {
        words.push(cur);
    }
    words
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_readme_curl_examples_work() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let block = readme.split("<!-- api-examples -->").nth(1).unwrap().split("<!-- /api-examples -->").next().unwrap();
    let addr = spawn(state()).await;
    let mut ran = 0;
    for line in block.lines().filter(|l| l.starts_with("curl ")) {
        let w = shell_words(line);
        let mut method = "GET".to_string();
        let mut data: Option<String> = None;
        let mut url = None;
        let mut i = 1;
        while i < w.len() {
            match w[i].as_str() {
                "-X" => {
                    method = w[i + 1].clone();
                    i += 1;
                }
                "-d" => {
                    data = Some(w[i + 1].clone());
                    i += 1;
                }
                "-H" => i += 1,
                a if a.starts_with("http://") => url = Some(a.to_string()),
                _ => {}
            }
            i += 1;
        }
        let url = url.expect("a URL");
        let path = url.trim_start_matches("http://127.0.0.1:8080");
        if data.is_some() && method == "GET" {
            method = "POST".into();
        }
        // Let a batch finish before its results are read.
        if path.starts_with("/api/batches/1") && !path.ends_with("/events") {
            for _ in 0..500 {
                let (_, b) = http(addr, "GET", "/api/batches/1", None).await;
                if b.contains("\"status\":\"done\"") {
                    break;
                }
                tokio::time::sleep(std::time::Duration::from_millis(20)).await;
            }
        }
        let (s, b) = http(addr, &method, path, data.as_deref()).await;
        assert!((200..300).contains(&s), "{line}\n→ {s}: {b}");
        ran += 1;
    }
    assert!(ran >= 10, "only {ran} examples found");
}

/// POST /api/runs through the router.
async fn post_run(app: &axum::Router, body: Value) -> axum::response::Response {
    let req = Request::builder()
        .method("POST")
        .uri("/api/runs")
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap();
    app.clone().oneshot(req).await.unwrap()
}

/// POST /api/runs through the router: status, the cache header, the body bytes.
async fn run_call(app: &axum::Router, body: Value) -> (StatusCode, String, Vec<u8>) {
    let resp = post_run(app, body).await;
    let status = resp.status();
    let cache = resp.headers().get("x-ridelab-cache").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
    (status, cache, resp.into_body().collect().await.unwrap().to_bytes().to_vec())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn equal_run_requests_share_one_computation_and_the_same_bytes() {
    let app = api(state());
    let a = json!({"preset": "case1", "modes": ["none", "arc"], "series": false});
    let (s, c, first) = run_call(&app, a.clone()).await;
    assert_eq!((s, c.as_str()), (StatusCode::OK, "miss"));
    let (s, c, again) = run_call(&app, a.clone()).await;
    assert_eq!((s, c.as_str()), (StatusCode::OK, "hit"));
    assert_eq!(first, again, "a cached report is byte-identical to the computed one");
    // The same scenario written out in full is the same request; other options are not.
    let full = serde_json::to_value(ridelab_model::presets::case1()).unwrap();
    let (_, c, bytes) = run_call(&app, json!({"scenario": full, "modes": ["none", "arc"], "series": false})).await;
    assert_eq!((c.as_str(), bytes == first), ("hit", true));
    // Another request whose modes all ran before (each mode's inputs equal): assembled from
    // those runs, nothing run, and the bytes a fresh computation gives.
    let (_, c, bytes) = run_call(&app, json!({"preset": "case1", "modes": ["none"], "series": false})).await;
    assert_eq!(c, "reused");
    let direct = ridelab_model::report(
        &ridelab_model::presets::case1(),
        &[ridelab_model::Mode::None],
        ridelab_model::ReportOptions { series: false, decimate: 1, spectra: None },
    )
    .unwrap();
    assert_eq!(bytes, serde_json::to_vec(&direct).unwrap(), "a reused part gives the computed bytes");
    // An ARC gain: ARC alone re-runs; a PRC parameter leaves no control and ARC reused.
    let ran = |body: Value| {
        let app = app.clone();
        async move {
            let resp = post_run(&app, body).await;
            let h = |k: &str| resp.headers().get(k).map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
            (h("x-ridelab-cache"), h("x-ridelab-ran"))
        }
    };
    let three = |set: Value| json!({"preset": "case1", "modes": ["none", "arc", "prc"], "series": false, "set": set});
    assert_eq!(ran(three(json!({}))).await, ("miss".into(), "prc".into()), "none and ARC ran before");
    assert_eq!(ran(three(json!({"arc.kp": 40}))).await, ("miss".into(), "arc".into()));
    assert_eq!(ran(three(json!({"arc.kp": 40, "prc.orifice_diameter": 0.005}))).await, ("miss".into(), "prc".into()));
    assert_eq!(
        ran(json!({"preset": "case1", "modes": ["none", "arc"], "series": false, "set": {"arc.kp": 40, "prc.orifice_diameter": 0.004}}))
            .await,
        ("reused".into(), "".into()),
        "PRC's orifice does not touch no control or ARC"
    );
    let (_, c, _) = run_call(&app, json!({"preset": "case1", "modes": ["none", "arc"], "series": true})).await;
    assert_eq!(c, "miss", "other options are other parts");
    // Concurrent equal requests on a cold cache: one computes, the others wait for it.
    let b = json!({"preset": "case2", "modes": ["prc"], "series": false});
    let calls: Vec<_> = (0..8)
        .map(|_| {
            tokio::spawn({
                let (app, b) = (app.clone(), b.clone());
                async move { run_call(&app, b).await }
            })
        })
        .collect();
    let mut misses = 0;
    let mut bodies = std::collections::BTreeSet::new();
    for c in calls {
        let (s, c, body) = c.await.unwrap();
        assert_eq!(s, StatusCode::OK);
        misses += (c == "miss") as usize;
        bodies.insert(body);
    }
    assert_eq!((misses, bodies.len()), (1, 1));
    // A failed run is not remembered: it fails again, computed again.
    let bad = json!({"preset": "case1", "modes": ["prc"], "set": {"prc.precharge": 6e6}});
    for _ in 0..2 {
        let (s, c, _) = run_call(&app, bad.clone()).await;
        assert!(s.is_client_error(), "{s}");
        assert_eq!(c, "", "no cache header on an error");
    }
    // With the cache off every request computes.
    let off = api(AppState::new(Db::memory().unwrap(), Config { run_cache_bytes: 0, ..Config::default() }));
    for _ in 0..2 {
        assert_eq!(run_call(&off, a.clone()).await.1, "miss");
    }
}

/// A measured CSV from a run with a known tire damping, with deterministic noise of 3 % of the
/// signal's spread.
fn measured_csv(damping: f64) -> String {
    let mut s = ridelab_model::presets::case1();
    s.sim.duration = 5.0;
    s.tires.vertical_damping = damping;
    let r = ridelab_model::run(&s, ridelab_model::Mode::None).unwrap().series;
    let spread = {
        let m = r.cabin_acc.iter().sum::<f64>() / r.t.len() as f64;
        (r.cabin_acc.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / r.t.len() as f64).sqrt()
    };
    let mut csv = String::from("t,cabin_acc\n");
    for i in 0..r.t.len() {
        // A ±1 triangle-ish deterministic sequence standing in for sensor noise.
        let noise = ((i * 7919) % 101) as f64 / 50.0 - 1.0;
        csv += &format!("{},{}\n", r.t[i], r.cabin_acc[i] + 0.03 * spread * noise);
    }
    csv
}

#[tokio::test]
async fn a_calibration_is_a_persisted_job_that_recovers_a_known_parameter() {
    let app = api(state());
    let spec = json!({
        "preset": "case1", "set": {"sim.duration": 5.0},
        "parameters": [{"path": "tires.vertical_damping", "min": 1000.0, "max": 15000.0}],
        "runs": [{"csv": measured_csv(6000.0)}],
        "max_evaluations": 60,
    });
    let (st, _, v) = call(&app, "POST", "/api/calibrations", Some(spec)).await;
    assert_eq!(st, StatusCode::ACCEPTED, "{v}");
    let id = v["id"].as_i64().unwrap();
    let done = until_ended(&app, &format!("/api/calibrations/{id}")).await;
    assert_eq!(done["status"], "done", "{done}");
    assert!(done["progress"]["evaluations"].as_u64().unwrap() > 1, "progress was recorded: {done}");
    let est = &done["result"]["estimates"][0];
    let (value, se) = (est["value"].as_f64().unwrap(), est["std_error"].as_f64().unwrap());
    assert!((value - 6000.0).abs() < 4.0 * se + 1.0, "{value} ± {se}");
    assert!(se < 300.0, "standard error {se}");
    assert_eq!(done["model_version"], ridelab_model::MODEL_VERSION);
    // Unknown id: 404; bad specs: 422 naming the field, nothing stored.
    let (st, ct, _) = call(&app, "GET", "/api/calibrations/999", None).await;
    assert_eq!((st, ct.as_str()), (StatusCode::NOT_FOUND, "application/problem+json"));
    for (body, path) in [
        (
            json!({"preset": "case1", "parameters": [{"path": "tires.nope", "min": 0, "max": 1}], "runs": [{"csv": "t,cabin_acc\n0,0\n0.1,1\n0.2,0\n"}]}),
            "parameters[0].path",
        ),
        (
            json!({"preset": "case1", "parameters": [{"path": "tires.vertical_damping", "min": 1000, "max": 9000}], "runs": [{"csv": "t,cabin_acc\n0,0\n0.1,x\n"}]}),
            "runs[0].csv",
        ),
        (
            json!({"preset": "case1", "parameters": [{"path": "tires.vertical_damping", "min": 1000, "max": 9000}], "runs": [{"csv": "t,cabin_acc\n0,0\n0.1,1\n0.2,0\n", "set": {"road.speed": -1}}]}),
            "runs[0].set.road.speed",
        ),
    ] {
        let (st, ct, v) = call(&app, "POST", "/api/calibrations", Some(body)).await;
        assert_eq!((st, ct.as_str()), (StatusCode::UNPROCESSABLE_ENTITY, "application/problem+json"), "{v}");
        assert!(v["errors"].as_array().unwrap().iter().any(|e| e["path"] == path), "{path}: {v}");
    }
    let (_, _, v) = call(&app, "GET", &format!("/api/calibrations/{}", id + 1), None).await;
    assert_eq!(v["status"], 404, "a refused calibration stores nothing: {v}");
}

#[tokio::test]
async fn a_tuning_is_a_persisted_job_whose_front_survives_a_restart() {
    let dir = std::env::temp_dir().join(format!("ridelab-tune-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tune.db");
    let _ = std::fs::remove_file(&path);
    let spec = json!({
        "scenarios": [{"preset": "case1", "set": {"sim.duration": 4.0}}],
        "tunables": [{"path": "arc.filter_gain"}, {"path": "arc.filter_tau"}],
        "objectives": [{"metric": "iso_aw"}, {"metric": "pressure_load_rms", "aggregate": "worst"}],
        "divisions": 1, "max_evaluations": 25, "seed": 3,
    });
    let id = {
        let app = api(AppState::new(Db::open(&path).unwrap(), Config::default()));
        let (st, _, v) = call(&app, "POST", "/api/tunings", Some(spec.clone())).await;
        assert_eq!(st, StatusCode::ACCEPTED, "{v}");
        let id = v["id"].as_i64().unwrap();
        assert_eq!(v["links"]["events"], format!("/api/tunings/{id}/events"));
        assert_eq!(v["progress"]["directions"], 2, "{v}");
        let done = until_ended(&app, &format!("/api/tunings/{id}")).await;
        assert_eq!(done["status"], "done", "{done}");
        let result = &done["result"];
        assert!(result["evaluations"].as_u64().unwrap() <= 25, "{result}");
        assert_eq!(done["progress"]["evaluations"], result["evaluations"], "the last progress is stored");
        assert!(!result["front"].as_array().unwrap().is_empty(), "{result}");
        assert_eq!(result["tunables"][1]["path"], "arc.filter_tau");
        assert_eq!(done["request"]["seed"], 3);
        // A calibration's routes do not see a tuning.
        let (st, _, _) = call(&app, "GET", &format!("/api/calibrations/{id}"), None).await;
        assert_eq!(st, StatusCode::NOT_FOUND);
        let (st, _, v) = call(&app, "POST", &format!("/api/tunings/{id}/cancel"), None).await;
        assert_eq!(st, StatusCode::CONFLICT, "{v}");
        id
    };
    // After a restart: the same result; then deleted.
    let app = api(AppState::new(Db::open(&path).unwrap(), Config::default()));
    let (_, _, v) = call(&app, "GET", &format!("/api/tunings/{id}"), None).await;
    assert_eq!(v["status"], "done");
    let (_, _, again) = call(&app, "POST", "/api/tunings", Some(spec)).await;
    let again = again["id"].as_i64().unwrap();
    let second = until_ended(&app, &format!("/api/tunings/{again}")).await;
    assert_eq!(second["result"], v["result"], "the same spec and seed give the same tuning");
    let (st, _, _) = call(&app, "DELETE", &format!("/api/tunings/{id}"), None).await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    let (st, _, _) = call(&app, "GET", &format!("/api/tunings/{id}"), None).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    // Bad specs: 422 naming the field.
    for (body, field) in [
        (json!({"tunables": [{"path": "arc.nope"}]}), "tunables[0].path"),
        (json!({"tunables": [{"path": "arc.kp"}], "objectives": [{"metric": "x"}]}), "objectives[0].metric"),
        (json!({"tunables": [{"path": "arc.kp"}], "scenarios": [{"preset": "nope"}]}), "scenarios[0].preset"),
        (json!({"tunables": [{"path": "arc.kp"}], "max_evaluations": 2}), "max_evaluations"),
        (json!({"tunables": [{"path": "arc.kp"}], "speed": 2}), "speed"),
    ] {
        let (st, ct, v) = call(&app, "POST", "/api/tunings", Some(body)).await;
        assert_eq!((st, ct.as_str()), (StatusCode::UNPROCESSABLE_ENTITY, "application/problem+json"), "{v}");
        assert!(v["errors"].as_array().unwrap().iter().any(|e| e["path"] == field), "{field}: {v}");
    }
}

#[tokio::test]
async fn a_requests_cost_is_checked_before_anything_is_allocated() {
    let app = api(state());
    // A sweep of 2^40 or 2^64 - 1 steps: a 422 at once, no allocation (it aborted or panicked).
    for steps in [json!(1099511627776u64), json!(u64::MAX), json!(100_000_000u64)] {
        let t0 = std::time::Instant::now();
        let body = json!({"preset": "case1", "modes": ["none"], "sweep": [{"path": "arc.kp", "range": {"start": 0, "stop": 1, "steps": steps}}]});
        let (st, ct, v) = call(&app, "POST", "/api/batches", Some(body)).await;
        assert_eq!((st, ct.as_str()), (StatusCode::UNPROCESSABLE_ENTITY, "application/problem+json"), "{v}");
        assert!(v["detail"].as_str().unwrap().contains("variants exceed"), "{v}");
        assert!(t0.elapsed() < std::time::Duration::from_secs(1), "refused in {:?}", t0.elapsed());
    }
    // Two axes whose product overflows a usize.
    let body = json!({"preset": "case1", "modes": ["none"], "sweep": [
        {"path": "arc.kp", "range": {"start": 0, "stop": 1, "steps": 4294967296u64}},
        {"path": "arc.kd", "range": {"start": 0, "stop": 1, "steps": 4294967296u64}}]});
    let (st, _, _) = call(&app, "POST", "/api/batches", Some(body)).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    // 600 s at dt = 1e-5: 6e7 plant steps, refused by the step limit (it reserved 6.7 GB).
    let body = json!({"preset": "case1", "modes": ["none"], "series": false, "set": {"sim.duration": 600, "sim.dt": 1e-5, "sim.output_dt": 1e-5}});
    let (st, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert!(v["detail"].as_str().unwrap().contains("plant steps"), "{v}");
    // Series that would be too many samples: refused, and allowed without series.
    let body = json!({"preset": "case1", "modes": ["none"], "set": {"sim.duration": 600, "sim.dt": 0.0005, "sim.output_dt": 0.0005}});
    let (st, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert!(v["detail"].as_str().unwrap().contains("output samples"), "{v}");
    assert!(v["detail"].as_str().unwrap().contains("\"series\": false"), "the way out named: {v}");
    // The spectra keep the series whatever `series` says: no way out through it.
    let body = json!({"preset": "case1", "series": false, "spectra": 8,
        "set": {"sim.duration": 600, "sim.dt": 0.0005, "sim.output_dt": 0.0005}});
    let (st, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert!(!v["detail"].as_str().unwrap().contains("series"), "{v}");
    // An answer larger than the room for answers: refused, naming what to raise.
    let small = api(AppState::new(Db::memory().unwrap(), Config { max_answer_bytes: 16 << 20, ..Config::default() }));
    let body = json!({"preset": "case1", "set": {"sim.duration": 100, "sim.dt": 0.0005, "sim.output_dt": 0.0005}});
    let (st, _, v) = call(&small, "POST", "/api/runs", Some(body)).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["errors"][0]["path"], "scenario.sim.output_dt", "{v}");
    assert!(v["detail"].as_str().unwrap().contains("--max-answer-mib"), "{v}");
    // One variant past a run's step limit (6e7 steps, within the batch's 2e8): refused as a
    // run of its own would be.
    let body =
        json!({"preset": "case1", "modes": ["none"], "set": {"sim.dt": 1e-5, "sim.duration": 600}, "variants": [{}]});
    let (st, _, v) = call(&app, "POST", "/api/batches", Some(body)).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert!(v["detail"].as_str().unwrap().contains("of variant 0"), "{v}");
    // A batch whose plant steps exceed the queue's step limit.
    let body = json!({"preset": "case1", "modes": ["none"], "set": {"sim.dt": 1e-5, "sim.output_dt": 1e-5, "sim.duration": 600},
        "variants": [{}, {}, {}, {}]});
    let (st, _, v) = call(&app, "POST", "/api/batches", Some(body)).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert!(v["detail"].as_str().unwrap().contains("plant steps"), "{v}");
}

async fn raw(
    app: &axum::Router,
    method: &str,
    uri: &str,
    headers: &[(&str, &str)],
    body: &str,
) -> axum::response::Response {
    let mut req = Request::builder().method(method).uri(uri);
    for (k, v) in headers {
        req = req.header(*k, *v);
    }
    app.clone().oneshot(req.body(Body::from(body.to_string())).unwrap()).await.unwrap()
}

#[tokio::test]
async fn writes_from_another_site_are_refused_and_change_nothing() {
    let app = api(state());
    let body = r#"{"name": "x", "scenario": {}}"#;
    let json = ("content-type", "application/json");
    // No Content-Type, or a form's: 415 (a cross-site form or no-cors fetch sends these).
    for ct in [None, Some("text/plain"), Some("application/x-www-form-urlencoded")] {
        let h: Vec<(&str, &str)> = ct.map(|c| vec![("content-type", c)]).unwrap_or_default();
        let r = raw(&app, "POST", "/api/scenarios", &h, body).await;
        assert_eq!(r.status(), StatusCode::UNSUPPORTED_MEDIA_TYPE, "{ct:?}");
        assert_eq!(r.headers()["content-type"], "application/problem+json");
    }
    // JSON with parameters and in any case is accepted.
    let r = raw(&app, "POST", "/api/scenarios", &[("content-type", "Application/JSON; charset=utf-8")], body).await;
    assert_eq!(r.status(), StatusCode::CREATED);
    // Another site's Origin: 403; the same origin: fine.
    let r = raw(
        &app,
        "POST",
        "/api/scenarios",
        &[json, ("host", "127.0.0.1:8080"), ("origin", "https://evil.example")],
        body,
    )
    .await;
    assert_eq!(r.status(), StatusCode::FORBIDDEN);
    let r = raw(&app, "POST", "/api/scenarios", &[json, ("host", "127.0.0.1:8080"), ("origin", "null")], body).await;
    assert_eq!(r.status(), StatusCode::FORBIDDEN, "an opaque origin is another site");
    let r = raw(
        &app,
        "POST",
        "/api/scenarios",
        &[json, ("host", "127.0.0.1:8080"), ("origin", "http://127.0.0.1:8080")],
        body,
    )
    .await;
    assert_eq!(r.status(), StatusCode::CREATED);
    // DNS rebinding: a foreign Host is refused, reads included.
    let r = raw(&app, "GET", "/api/scenarios", &[("host", "evil.example:8080")], "").await;
    assert_eq!(r.status(), StatusCode::FORBIDDEN);
    assert_eq!(r.headers()["content-type"], "application/problem+json");
    // Only the two accepted writes were stored; every response carries the security headers.
    let r = raw(&app, "GET", "/api/scenarios", &[("host", "localhost:8080")], "").await;
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.headers()["x-content-type-options"], "nosniff");
    assert_eq!(r.headers()["referrer-policy"], "no-referrer");
    assert!(r.headers()["content-security-policy"].to_str().unwrap().contains("frame-ancestors 'none'"));
    let bytes = r.into_body().collect().await.unwrap().to_bytes();
    let v: Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(v["total"], 2, "{v}");
    // A host allowed by --allow-origin is served.
    let allowed = api(AppState::new(
        Db::memory().unwrap(),
        Config { allowed_hosts: vec!["ridelab.lan".into()], ..Config::default() },
    ));
    let r = raw(
        &allowed,
        "POST",
        "/api/scenarios",
        &[json, ("host", "ridelab.lan:8080"), ("origin", "http://ridelab.lan:8080")],
        body,
    )
    .await;
    assert_eq!(r.status(), StatusCode::CREATED);
}

#[tokio::test]
async fn the_error_contract_holds_for_bad_ids_methods_shapes_and_names() {
    let app = api(state());
    // An id that is not an integer: 400 problem+json in words, on every route with an id.
    for uri in ["/api/scenarios/abc", "/api/scenarios/1/revisions/x", "/api/batches/abc", "/api/calibrations/1.5"] {
        let (st, ct, v) = call(&app, "GET", uri, None).await;
        assert_eq!((st, ct.as_str()), (StatusCode::BAD_REQUEST, "application/problem+json"), "{uri}: {v}");
        let d = v["detail"].as_str().unwrap();
        assert!(d.contains("integer") && !d.contains("i64"), "{d}");
    }
    // A method a route does not take: 405 problem+json, not an empty body.
    let (st, ct, v) = call(&app, "DELETE", "/api/presets", None).await;
    assert_eq!((st, ct.as_str()), (StatusCode::METHOD_NOT_ALLOWED, "application/problem+json"), "{v}");
    // A JSON array where an object is expected: 422 (it ran as the default, 200).
    let (st, _, v) = call(&app, "POST", "/api/runs", Some(json!([{}]))).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    let (st, _, v) = call(&app, "POST", "/api/scenarios", Some(json!({"name": "arr", "scenario": []}))).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["errors"][0]["path"], "scenario");
    // A wrong type is said in words, not as a Rust type name.
    for (body, path) in [
        (json!({"preset": "case1", "decimate": "x"}), "decimate"),
        (json!({"preset": "case1", "scenario_id": 1.5, "scenario": null}), "scenario_id"),
        (json!({"scenario": {"sim": {"dt": "small"}}}), "scenario.sim.dt"),
    ] {
        let (st, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        assert_eq!(v["errors"][0]["path"], path, "{v}");
        let rule = v["errors"][0]["rule"].as_str().unwrap();
        assert!(["usize", "i64", "f64", "u32"].iter().all(|r| !rule.contains(r)), "{rule}");
    }
    // Names: control characters and invisible-only names are refused.
    for name in ["tab\there", "\u{200b}\u{200b}", "   "] {
        let (st, _, v) = call(&app, "POST", "/api/scenarios", Some(json!({"name": name, "scenario": {}}))).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{name:?}: {v}");
    }
    // The name filter: capped (a 49 999-character filter was a 500) and literal.
    let long = "x".repeat(49_999);
    let (st, ct, _) = call(&app, "GET", &format!("/api/scenarios?name={long}"), None).await;
    assert_eq!((st, ct.as_str()), (StatusCode::UNPROCESSABLE_ENTITY, "application/problem+json"));
    for name in ["50% off", "a_b", "back\\slash"] {
        let (st, _, _) = call(&app, "POST", "/api/scenarios", Some(json!({"name": name, "scenario": {}}))).await;
        assert_eq!(st, StatusCode::CREATED);
    }
    let (_, _, v) = call(&app, "POST", "/api/scenarios", Some(json!({"name": "500 off", "scenario": {}}))).await;
    assert!(v["id"].is_i64());
    let q = |s: &str| s.replace('%', "%25").replace('\\', "%5C");
    for (filter, want) in [("50%", 1), ("a_b", 1), ("back\\slash", 1), ("_", 1)] {
        let (st, _, v) = call(&app, "GET", &format!("/api/scenarios?name={}", q(filter)), None).await;
        assert_eq!(st, StatusCode::OK);
        assert_eq!(v["total"], want, "filter {filter:?}: {v}");
    }
}

fn threads() -> usize {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("Threads:")).and_then(|l| l[8..].trim().parse().ok()))
        .unwrap_or(0)
}

#[tokio::test]
async fn queued_batches_share_one_dispatcher_instead_of_a_thread_each() {
    let app = api(AppState::new(Db::memory().unwrap(), Config { workers: 1, ..Config::default() }));
    // A first batch starts the dispatcher.
    // Each batch takes some tens of milliseconds on the one worker, so they pile up: with a
    // thread per batch, each waiting one would be a thread.
    let tiny =
        json!({"preset": "case1", "modes": ["none"], "set": {"sim.duration": 1.0}, "variants": vec![json!({}); 20]});
    let (st, _, _) = call(&app, "POST", "/api/batches", Some(tiny.clone())).await;
    assert_eq!(st, StatusCode::ACCEPTED);
    let before = threads();
    let mut ids = Vec::new();
    for _ in 0..40 {
        let (st, _, v) = call(&app, "POST", "/api/batches", Some(tiny.clone())).await;
        assert_eq!(st, StatusCode::ACCEPTED, "{v}");
        ids.push(v["id"].as_i64().unwrap());
    }
    // The least of a few looks: other tests in this binary start and stop threads of their
    // own meanwhile (a few at most, and briefly); a thread per queued batch would add about 40
    // that stay while the batches wait.
    let mut during = usize::MAX;
    for _ in 0..5 {
        during = during.min(threads());
        tokio::time::sleep(std::time::Duration::from_millis(5)).await;
    }
    assert!(during <= before + 8, "40 queued batches grew the process from {before} to {during} threads");
    // And every one of them runs to the end, in order.
    for id in ids {
        let mut status = Value::Null;
        for _ in 0..400 {
            let (_, _, v) = call(&app, "GET", &format!("/api/batches/{id}"), None).await;
            if v["status"] != "queued" && v["status"] != "running" {
                status = v["status"].clone();
                break;
            }
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
        }
        assert_eq!(status, "done", "batch {id}");
    }
}

/// A run that computes for seconds (PRC, 6 million plant steps, metrics only).
fn heavy_run() -> Value {
    json!({"preset": "case1", "modes": ["prc"], "series": false, "set": {"sim.duration": 600.0, "sim.dt": 1e-4}})
}

fn heavy_config() -> Config {
    Config {
        run_workers: 1,
        max_queued_runs: 1,
        run_cache_bytes: 0,
        max_run_seconds: 10_000.0,
        max_run_steps: 1_000_000_000,
        ..Config::default()
    }
}

async fn run_queue(app: &axum::Router) -> Value {
    call(app, "GET", "/api/health", None).await.2["runs"].clone()
}

/// Poll the run queue until `ok` holds (up to `secs`); the last state either way.
async fn wait_queue(app: &axum::Router, secs: f64, ok: impl Fn(&Value) -> bool) -> (bool, Value) {
    let t0 = std::time::Instant::now();
    loop {
        let q = run_queue(app).await;
        if ok(&q) {
            return (true, q);
        }
        if t0.elapsed().as_secs_f64() > secs {
            return (false, q);
        }
        tokio::time::sleep(std::time::Duration::from_millis(10)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn runs_queue_behind_a_bound_and_stop_when_their_client_goes_away() {
    let app = api(AppState::new(Db::memory().unwrap(), heavy_config()));
    let t0 = std::time::Instant::now();
    let a = tokio::spawn({
        let app = app.clone();
        async move { run_call(&app, heavy_run()).await }
    });
    let (ok, q) = wait_queue(&app, 5.0, |q| q["running"] == 1).await;
    assert!(ok, "{q}");
    let b = tokio::spawn({
        let app = app.clone();
        async move { run_call(&app, heavy_run()).await }
    });
    let (ok, q) = wait_queue(&app, 5.0, |q| q["waiting"] == 1).await;
    assert!(ok, "{q}");
    // One computing, one waiting: a third is refused at once, with Retry-After.
    let r = raw(&app, "POST", "/api/runs", &[("content-type", "application/json")], &heavy_run().to_string()).await;
    assert_eq!(r.status(), StatusCode::TOO_MANY_REQUESTS);
    assert_eq!(r.headers()["retry-after"], "1");
    assert_eq!(r.headers()["content-type"], "application/problem+json");
    let p: Value = serde_json::from_slice(&r.into_body().collect().await.unwrap().to_bytes()).unwrap();
    assert_eq!(p["type"], "/problems/busy", "{p}");
    assert!(p["detail"].as_str().unwrap().contains("--max-queued-runs"), "{p}");
    // The clients go away (their request futures are dropped): the waiting one leaves the
    // queue, the computing one stops within milliseconds instead of computing for seconds.
    b.abort();
    let (ok, q) = wait_queue(&app, 2.0, |q| q["waiting"] == 0).await;
    assert!(ok, "{q}");
    a.abort();
    let (ok, q) = wait_queue(&app, 1.0, |q| q["running"] == 0).await;
    assert!(ok, "the cancelled run kept computing: {q}");
    let spent = t0.elapsed();
    // How long the run would have taken: the same work, not cancelled.
    let t1 = std::time::Instant::now();
    let (s, _, _) = run_call(&app, heavy_run()).await;
    assert_eq!(s, StatusCode::OK);
    assert!(spent < t1.elapsed(), "cancelled after {spent:?}, a whole run takes {:?}", t1.elapsed());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_past_its_deadline_is_stopped_and_answered_503() {
    let app = api(AppState::new(Db::memory().unwrap(), Config { run_deadline_s: 0.2, ..heavy_config() }));
    let t0 = std::time::Instant::now();
    let (s, _, body) = run_call(&app, heavy_run()).await;
    let p: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(s, StatusCode::SERVICE_UNAVAILABLE, "{p}");
    assert_eq!(p["type"], "/problems/deadline", "{p}");
    assert!(p["detail"].as_str().unwrap().contains("0.2 s"), "{p}");
    assert!(t0.elapsed() < std::time::Duration::from_secs(2), "{:?}", t0.elapsed());
    let r = post_run(&app, heavy_run()).await;
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(
        r.headers()["retry-after"],
        ridelab_server::error::DEADLINE_RETRY_AFTER_S.to_string(),
        "every 503 says when"
    );
    let (ok, q) = wait_queue(&app, 1.0, |q| q["running"] == 0).await;
    assert!(ok, "the run kept computing past its deadline: {q}");
    // A run within the deadline is unaffected.
    let (s, _, _) = run_call(&app, json!({"preset": "case1", "series": false})).await;
    assert_eq!(s, StatusCode::OK);
}

/// Serve the API on a loopback port with these connection limits.
async fn spawn_with(state: AppState, limits: ridelab_server::serve::ConnectionLimits) -> std::net::SocketAddr {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(async move {
        ridelab_server::serve::serve_on(listener, api(state), limits, std::future::pending()).await.unwrap();
    });
    addr
}

/// Read until the server closes the connection (or `secs` pass: None); the bytes read.
async fn read_until_closed(s: &mut tokio::net::TcpStream, secs: f64) -> Option<String> {
    use tokio::io::AsyncReadExt;
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    let deadline = tokio::time::Instant::now() + std::time::Duration::from_secs_f64(secs);
    loop {
        match tokio::time::timeout_at(deadline, s.read(&mut buf)).await {
            Err(_) => return None,
            Ok(Ok(0)) | Ok(Err(_)) => return Some(String::from_utf8_lossy(&got).into()),
            Ok(Ok(n)) => got.extend_from_slice(&buf[..n]),
        }
    }
}

#[tokio::test]
async fn heads_the_http_parser_refuses_get_problem_json_in_order() {
    use tokio::io::AsyncWriteExt;
    // Issue 29, point 11: hyper answered these itself, with bodiless 400, 414 and 431.
    let addr = spawn(state()).await;
    let cases = [
        (format!("GET /{} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", "a".repeat(20_000)), 414, "/problems/uri-too-long"),
        (format!("GET / HTTP/1.1\r\n{}\r\n", "X-A: b\r\n".repeat(101)), 431, "/problems/head-too-large"),
        (format!("GET / HTTP/1.1\r\nX-A: {}\r\n\r\n", "b".repeat(70_000)), 431, "/problems/head-too-large"),
        ("GET / HTTP/2.0\r\n\r\n".into(), 400, "/problems/bad-request"),
        ("GET /api/health HTTP/1.1\r\nBad Name: v\r\n\r\n".into(), 400, "/problems/bad-request"),
        // After a good request on the same connection: its answer first, then the problem.
        (
            "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\nG@T / HTTP/1.1\r\n\r\n".into(),
            400,
            "/problems/bad-request",
        ),
    ];
    for (request, status, kind) in cases {
        let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
        s.write_all(request.as_bytes()).await.unwrap();
        let got = read_until_closed(&mut s, 5.0).await.expect("answered and closed");
        let answers: Vec<&str> = got.split("HTTP/1.1 ").skip(1).collect();
        let last = answers.last().unwrap_or_else(|| panic!("no answer: {got:?}"));
        if request.matches("HTTP/1.1").count() == 2 {
            assert_eq!(answers.len(), 2, "{got}");
            assert!(answers[0].starts_with("200 ") && answers[0].contains("\"model_version\""), "{got}");
        }
        assert!(last.starts_with(&format!("{status} ")), "{got}");
        let (head, body) = last.split_once("\r\n\r\n").unwrap();
        let head = head.to_ascii_lowercase();
        assert!(head.contains("content-type: application/problem+json"), "{head}");
        assert!(head.contains("connection: close"), "{head}");
        let problem: Value = serde_json::from_str(body).unwrap();
        assert_eq!((problem["status"].as_u64(), problem["type"].as_str()), (Some(status), Some(kind)), "{problem}");
        assert!(!problem["detail"].as_str().unwrap().is_empty());
    }
    // The server still answers.
    assert_eq!(http(addr, "GET", "/api/health", None).await.0, 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_and_idle_clients_are_timed_out_and_cannot_starve_the_server() {
    use tokio::io::AsyncWriteExt;
    use tokio::net::TcpStream;
    let limits = ridelab_server::serve::ConnectionLimits {
        header_timeout: std::time::Duration::from_millis(500),
        body_timeout: std::time::Duration::from_millis(500),
        max_connections: 3,
        ..Default::default()
    };
    let addr = spawn_with(state(), limits).await;
    // Partial headers, never finished: closed after the header timeout.
    let mut partial = TcpStream::connect(addr).await.unwrap();
    partial.write_all(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n").await.unwrap();
    // A connection that never sends a byte.
    let mut silent = TcpStream::connect(addr).await.unwrap();
    // An idle keep-alive connection after one answered request.
    let mut idle = TcpStream::connect(addr).await.unwrap();
    idle.write_all(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").await.unwrap();
    // All three slots are held now: a fourth client waits for one of them to be freed by
    // the timeouts instead of forever.
    let t0 = std::time::Instant::now();
    let (s, b) = http(addr, "GET", "/api/health", None).await;
    assert_eq!(s, 200, "{b}");
    assert!(t0.elapsed() < std::time::Duration::from_secs(3), "{:?}", t0.elapsed());
    for (what, conn) in [("partial headers", &mut partial), ("silent", &mut silent), ("idle keep-alive", &mut idle)] {
        let got = read_until_closed(conn, 3.0).await;
        assert!(got.is_some(), "{what}: still open after 3 s");
        if what == "idle keep-alive" {
            assert!(got.unwrap().starts_with("HTTP/1.1 200"), "{what}");
        }
    }
    // A trickled body: the request fails with 408 problem+json once the body stalls.
    let mut slow = TcpStream::connect(addr).await.unwrap();
    slow.write_all(
        b"POST /api/scenarios HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{\"name\":",
    )
    .await
    .unwrap();
    let got = read_until_closed(&mut slow, 3.0).await.expect("a stalled body is answered and closed");
    assert!(got.starts_with("HTTP/1.1 408"), "{got}");
    assert!(got.contains("application/problem+json") && got.contains("/problems/timeout"), "{got}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_with_an_event_stream_attached_stops_within_seconds_and_marks_the_batch_interrupted() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut served = Served::start("sigterm", &["--workers", "1"]).await;
    let (addr, db) = (served.addr, served.dir.join("ridelab.db"));
    // A batch that runs for minutes on one worker.
    let batch = json!({"preset": "case1", "modes": ["none", "arc", "prc"],
        "variants": (0..2000).map(|i| json!({"road.speed": 1.0 + 0.005 * i as f64})).collect::<Vec<_>>()});
    let (s, b) = http(addr, "POST", "/api/batches", Some(&batch.to_string())).await;
    assert_eq!(s, 202, "{b}");
    let id = serde_json::from_str::<Value>(&b).unwrap()["id"].as_i64().unwrap();
    // Attach an event stream and see it flowing.
    let mut sse = tokio::net::TcpStream::connect(addr).await.unwrap();
    sse.write_all(format!("GET /api/batches/{id}/events HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes()).await.unwrap();
    let mut buf = vec![0u8; 4096];
    let n = sse.read(&mut buf).await.unwrap();
    assert!(String::from_utf8_lossy(&buf[..n]).contains("text/event-stream"));
    // Let it store some rows.
    for _ in 0..500 {
        let (_, b) = http(addr, "GET", &format!("/api/batches/{id}"), None).await;
        if serde_json::from_str::<Value>(&b).unwrap()["done"].as_u64() > Some(0) {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    let (status, took) = sigterm(&mut served.child).await;
    assert!(status.success(), "{status}");
    assert!(took < std::time::Duration::from_secs(5), "stopped after {took:?}");
    // The event stream was ended, not cut: it reads to its end.
    assert!(read_until_closed(&mut sse, 2.0).await.is_some());
    // Nothing stored is lost, and the cut-off batch says so.
    let st = AppState::new(Db::open(&db).unwrap(), Config::default());
    let (s, _, v) = call(&api(st), "GET", &format!("/api/batches/{id}"), None).await;
    assert_eq!(s, StatusCode::OK, "{v}");
    assert_eq!(v["status"], "interrupted", "{v}");
    let rows = v["rows"].as_array().unwrap().len();
    assert!(rows > 0, "{v}");
    assert_eq!(v["done"].as_u64(), Some(rows as u64), "done must count the stored rows");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_dripped_body_has_a_deadline_and_a_client_that_does_not_read_is_dropped() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    // Issue 29, point 8: a body dripped a byte every few seconds (inside the gap timeout) was
    // never closed. The whole body now has a deadline.
    let config = Config { body_deadline_s: 1.0, ..Config::default() };
    let limits = ridelab_server::serve::ConnectionLimits {
        body_timeout: std::time::Duration::from_secs(5),
        write_timeout: std::time::Duration::from_millis(800),
        ..Default::default()
    };
    let addr = spawn_with(AppState::new(Db::memory().unwrap(), config), limits).await;
    let mut drip = tokio::net::TcpStream::connect(addr).await.unwrap();
    drip.write_all(b"POST /api/scenarios HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n")
        .await
        .unwrap();
    let t0 = std::time::Instant::now();
    let dripping = tokio::spawn(async move {
        for b in b"{\"name\": \"dripped\"" {
            if drip.write_all(&[*b]).await.is_err() {
                break;
            }
            tokio::time::sleep(std::time::Duration::from_millis(250)).await;
        }
        drip
    });
    let mut drip = dripping.await.unwrap();
    let got = read_until_closed(&mut drip, 3.0).await.expect("the dripped request is answered and closed");
    assert!(got.starts_with("HTTP/1.1 408") && got.contains("/problems/timeout"), "{got}");
    assert!(t0.elapsed() < std::time::Duration::from_secs(5), "{:?}", t0.elapsed());
    // Point 6: a client that posts a run with a large answer and never reads it held the
    // answer (tens of MB) for ever. The write now has a deadline: the connection is dropped.
    let body = json!({"preset": "case1", "modes": ["none"], "set": {"sim.duration": 300.0, "sim.output_dt": 0.002}})
        .to_string();
    let mut lazy = tokio::net::TcpStream::connect(addr).await.unwrap();
    lazy.write_all(
        format!("POST /api/runs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}", body.len())
            .as_bytes(),
    )
    .await
    .unwrap();
    // Not reading while it computes and writes, then long past the write timeout.
    tokio::time::sleep(std::time::Duration::from_secs(5)).await;
    let mut got = Vec::new();
    let mut buf = vec![0u8; 1 << 16];
    let deadline = tokio::time::Instant::now() + std::time::Duration::from_secs(5);
    loop {
        match tokio::time::timeout_at(deadline, lazy.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) => break,
            Ok(Ok(n)) => got.extend_from_slice(&buf[..n]),
            Err(_) => panic!("the connection is still open: {} bytes read", got.len()),
        }
    }
    let text = String::from_utf8_lossy(&got[..got.len().min(400)]).to_string();
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
    let length: usize = text
        .lines()
        .find_map(|l| l.to_ascii_lowercase().strip_prefix("content-length: ").map(|v| v.trim().parse().unwrap()))
        .expect("a content length");
    let header = got.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
    assert!(
        got.len() - header < length,
        "the whole answer was sent ({} of {length} bytes): nothing to drop",
        got.len() - header
    );
    let (s, _) = http(addr, "GET", "/api/health", None).await;
    assert_eq!(s, 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn event_streams_have_a_budget_of_their_own_and_health_answers_beside_them() {
    use tokio::io::AsyncWriteExt;
    // Issue 29, point 7: 512 event streams (they never timed out) filled --max-connections and
    // /api/health got no answer while the job ran. Streams now have their own budget.
    let config = Config { max_event_streams: 4, workers: 1, ..Config::default() };
    let limits = ridelab_server::serve::ConnectionLimits { max_connections: 8, ..Default::default() };
    let addr = spawn_with(AppState::new(Db::memory().unwrap(), config), limits).await;
    let batch = json!({"preset": "case1", "modes": ["none", "arc", "prc"],
        "variants": (0..2000).map(|i| json!({"road.speed": 1.0 + 0.005 * i as f64})).collect::<Vec<_>>()});
    let (s, b) = http(addr, "POST", "/api/batches", Some(&batch.to_string())).await;
    assert_eq!(s, 202, "{b}");
    let id = serde_json::from_str::<Value>(&b).unwrap()["id"].as_i64().unwrap();
    // An event stream opened over its own connection, or None if it was refused.
    let stream = || async move {
        let mut c = tokio::net::TcpStream::connect(addr).await.unwrap();
        c.write_all(format!("GET /api/batches/{id}/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").as_bytes())
            .await
            .unwrap();
        let mut buf = vec![0u8; 4096];
        let n = tokio::io::AsyncReadExt::read(&mut c, &mut buf).await.unwrap();
        String::from_utf8_lossy(&buf[..n]).contains("text/event-stream").then_some(c)
    };
    let mut open = Vec::new();
    for _ in 0..4 {
        open.push(stream().await.expect("a stream within the budget"));
    }
    // A fifth is refused at once, naming the limit, and health answers within a second.
    let (s, b) = http(addr, "GET", &format!("/api/batches/{id}/events"), None).await;
    assert_eq!(s, 429, "{b}");
    assert!(b.contains("event streams"), "{b}");
    let t0 = std::time::Instant::now();
    let (s, _) = http(addr, "GET", "/api/health", None).await;
    assert_eq!(s, 200);
    assert!(t0.elapsed() < std::time::Duration::from_secs(1), "{:?}", t0.elapsed());
    // A stream's client leaving gives its place back.
    drop(open.pop());
    let mut again = 0;
    for _ in 0..100 {
        if let Some(c) = stream().await {
            again += 1;
            open.push(c);
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    assert_eq!(again, 1, "the freed place was not given back");
    http(addr, "POST", &format!("/api/batches/{id}/cancel"), None).await;
}

/// `request` sent over a connection from the loopback address `from` (127.0.0.x: another
/// client); the status and body.
async fn http_from(from: [u8; 4], addr: std::net::SocketAddr, request: String) -> (u16, String, tokio::net::TcpStream) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let sock = tokio::net::TcpSocket::new_v4().unwrap();
    sock.bind(std::net::SocketAddr::from((from, 0))).unwrap();
    let mut c = sock.connect(addr).await.unwrap();
    c.write_all(request.as_bytes()).await.unwrap();
    let mut buf = vec![0u8; 8192];
    let n = c.read(&mut buf).await.unwrap();
    let text = String::from_utf8_lossy(&buf[..n]).to_string();
    let status = text.split(' ').nth(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    (status, text, c)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_client_holds_a_share_of_the_queue_and_of_the_event_streams() {
    // Issue 29, point 9 (in part): one client could queue the whole work budget (and hold
    // every event stream); now it holds half of the budget and a share of the streams, and
    // another client still gets in.
    let config = Config {
        max_queued_seconds: 100_000.0,
        max_event_streams: 8,
        max_event_streams_per_client: 2,
        workers: 1,
        ..Config::default()
    };
    let addr = spawn_with(AppState::new(Db::memory().unwrap(), config), Default::default()).await;
    let post = |body: &str| {
        format!("POST /api/batches HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}", body.len())
    };
    // 400 runs of 60 s: 24 000 s each.
    let big = json!({"preset": "case1", "set": {"sim.duration": 60.0},
        "variants": (0..400).map(|i| json!({"road.speed": 1.0 + 0.01 * i as f64})).collect::<Vec<_>>(), "modes": ["none"]})
    .to_string();
    let (a, b) = ([127, 0, 0, 1], [127, 0, 0, 2]);
    let mut ids = Vec::new();
    for _ in 0..2 {
        let (s, t, _) = http_from(a, addr, post(&big)).await;
        assert_eq!(s, 202, "{t}");
        ids.push(t.split("\"id\":").nth(1).unwrap().split(',').next().unwrap().trim().parse::<i64>().unwrap());
    }
    // A third from the same client passes its half (72 000 of 100 000 in all would fit).
    let (s, t, _) = http_from(a, addr, post(&big)).await;
    assert_eq!(s, 429, "{t}");
    assert!(t.contains("share"), "{t}");
    // Another client's is taken.
    let (s, t, _) = http_from(b, addr, post(&big)).await;
    assert_eq!(s, 202, "{t}");
    // Event streams: two for client a, the third refused; client b still opens one.
    let get = format!("GET /api/batches/{}/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", ids[0]);
    let mut held = Vec::new();
    for _ in 0..2 {
        let (s, t, c) = http_from(a, addr, get.clone()).await;
        assert_eq!(s, 200, "{t}");
        held.push(c);
    }
    let (s, t, _) = http_from(a, addr, get.clone()).await;
    assert_eq!(s, 429, "{t}");
    assert!(t.contains("this client"), "{t}");
    let (s, t, _c) = http_from(b, addr, get.clone()).await;
    assert_eq!(s, 200, "{t}");
    for id in ids {
        http(addr, "POST", &format!("/api/batches/{id}/cancel"), None).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_client_stores_at_most_its_quota_and_another_still_writes() {
    // Issue 29, point 9: one client could write without bound (5.4 MB/s); now what each client
    // stores is counted (revisions, batches with their rows booked, searches) and a write past
    // its quota is refused with 507, nothing stored, while another client still writes.
    let config = Config { max_stored_bytes_per_client: 60_000, ..Config::default() };
    let addr = spawn_with(AppState::new(Db::memory().unwrap(), config), Default::default()).await;
    let create = |name: &str| {
        let body = json!({"name": name, "scenario": {"sim": {"duration": 10.0}}}).to_string();
        format!("POST /api/scenarios HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}", body.len())
    };
    let (a, b) = ([127, 0, 0, 1], [127, 0, 0, 2]);
    let mut stored = 0;
    let refused = loop {
        let (s, text, _) = http_from(a, addr, create(&format!("a{stored}"))).await;
        if s != 201 {
            break text;
        }
        stored += 1;
        assert!(stored < 100, "the quota never bound");
    };
    assert!(stored >= 2, "{stored} stored before the quota bound");
    assert!(refused.starts_with("HTTP/1.1 507"), "{refused}");
    assert!(refused.contains("application/problem+json") && refused.contains("quota"), "{refused}");
    // Nothing of the refused write is stored; the other client is not held by a's quota.
    let (_, page) = http(addr, "GET", "/api/scenarios?limit=500", None).await;
    assert_eq!(serde_json::from_str::<Value>(&page).unwrap()["total"], stored);
    let (s, text, _) = http_from(b, addr, create("b0")).await;
    assert_eq!(s, 201, "{text}");
    // A batch books its rows: one past the quota is refused before it is queued.
    let batch = json!({"preset": "case1", "variants": (0..100).map(|i| json!({"road.speed": 1.0 + 0.01 * i as f64})).collect::<Vec<_>>()}).to_string();
    let post = format!("POST /api/batches HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{batch}", batch.len());
    let (s, text, _) = http_from(b, addr, post).await;
    assert_eq!(s, 507, "{text}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_client_holds_a_share_of_the_run_queue() {
    // Issue 29, point 9: one client could take every place in the run queue; now it holds at
    // most half of them, and another client's run still waits its turn.
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let config = Config { run_workers: 1, max_queued_runs: 2, run_cache_bytes: 0, ..Config::default() };
    let addr = spawn_with(AppState::new(Db::memory().unwrap(), config), Default::default()).await;
    // A run of about a second: 3 million plant steps, metrics only.
    let run = |speed: f64| {
        let body = json!({"preset": "case1", "set": {"sim.duration": 300.0, "sim.dt": 1e-4, "road.speed": speed},
            "modes": ["none"], "series": false})
        .to_string();
        format!("POST /api/runs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}", body.len())
    };
    let send = |from: [u8; 4], request: String| async move {
        let sock = tokio::net::TcpSocket::new_v4().unwrap();
        sock.bind(std::net::SocketAddr::from((from, 0))).unwrap();
        let mut c = sock.connect(addr).await.unwrap();
        c.write_all(request.as_bytes()).await.unwrap();
        c
    };
    let (a, b) = ([127, 0, 0, 1], [127, 0, 0, 2]);
    // Client a: one run computing, one waiting (its share of the two places).
    let computing = send(a, run(1.0)).await;
    wait_until(addr, |h| h["runs"]["running"] == 1).await;
    let waiting = send(a, run(1.1)).await;
    wait_until(addr, |h| h["runs"]["waiting"] == 1).await;
    // A third from a is refused at once, naming its share.
    let (s, text, _) = http_from(a, addr, run(1.2)).await;
    assert_eq!(s, 429, "{text}");
    assert!(text.contains("its share"), "{text}");
    // Another client's run takes the other place and is answered in its turn.
    let mut other = send(b, run(1.3)).await;
    let mut answer = String::new();
    tokio::time::timeout(std::time::Duration::from_secs(60), other.read_to_string(&mut answer)).await.unwrap().unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{}", &answer[..answer.len().min(300)]);
    drop((computing, waiting));
}

async fn wait_until(addr: std::net::SocketAddr, ok: impl Fn(&Value) -> bool) {
    for _ in 0..500 {
        let (_, body) = http(addr, "GET", "/api/health", None).await;
        if ok(&serde_json::from_str::<Value>(&body).unwrap()) {
            return;
        }
        tokio::time::sleep(std::time::Duration::from_millis(10)).await;
    }
    panic!("the run queue never reached the state waited for");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_with_a_calibration_and_a_tuning_running_exits_within_the_grace() {
    // Issue 29, point 10: with a calibration or tuning computing, the server exited 1 s past
    // its 3-s grace (the runtime waited for them); now they are stopped at the signal and
    // stored `interrupted`.
    let mut served = Served::start("sigterm-jobs", &["--workers", "2"]).await;
    let (addr, db) = (served.addr, served.dir.join("ridelab.db"));
    let calibration = json!({
        "preset": "case1", "set": {"sim.duration": 60.0, "sim.dt": 0.0002},
        "parameters": [{"path": "tires.vertical_damping", "min": 1000.0, "max": 15000.0}],
        "runs": [{"csv": measured_csv(6000.0)}], "max_evaluations": 200,
    });
    let tuning = json!({"scenarios": [{"preset": "case1", "set": {"sim.duration": 60.0, "sim.dt": 0.0002}}],
        "tunables": [{"path": "arc.filter_gain"}], "objectives": [{"metric": "iso_aw"}], "max_evaluations": 400});
    let mut ids = Vec::new();
    for (path, body) in [("/api/calibrations", calibration), ("/api/tunings", tuning)] {
        let (s, b) = http(addr, "POST", path, Some(&body.to_string())).await;
        assert_eq!(s, 202, "{path}: {b}");
        let id = serde_json::from_str::<Value>(&b).unwrap()["id"].as_i64().unwrap();
        poll_status(addr, &format!("{path}/{id}"), "running", 500).await;
        ids.push((path, id));
    }
    let (status, took) = sigterm(&mut served.child).await;
    assert!(status.success(), "{status}");
    assert!(took < std::time::Duration::from_secs(3), "stopped after {took:?}, past the 3-s grace");
    // Stored as they stopped, by the stopping server itself (not left `running` for the next
    // start to find).
    {
        let c = rusqlite::Connection::open(&db).unwrap();
        for (path, id) in &ids {
            let (status, error): (String, Option<String>) = c
                .query_row("SELECT status, error FROM searches WHERE id = ?1", [id], |r| Ok((r.get(0)?, r.get(1)?)))
                .unwrap();
            assert_eq!(status, "interrupted", "{path} {id}: {error:?}");
            assert!(error.unwrap_or_default().contains("the server stopped"), "{path} {id}");
        }
    }
    let st = AppState::new(Db::open(&db).unwrap(), Config::default());
    let app = api(st);
    for (path, id) in ids {
        let (s, _, v) = call(&app, "GET", &format!("{path}/{id}"), None).await;
        assert_eq!((s, &v["status"]), (StatusCode::OK, &json!("interrupted")), "{path}: {v}");
    }
}

#[tokio::test]
async fn the_static_route_serves_neither_dot_files_nor_symlinks() {
    let web = std::env::temp_dir().join(format!("ridelab-web-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&web);
    std::fs::create_dir_all(web.join(".git")).unwrap();
    std::fs::write(web.join("index.html"), "<!doctype html>").unwrap();
    std::fs::write(web.join(".git/config"), "[core]").unwrap();
    std::os::unix::fs::symlink("/etc/hostname", web.join("host.txt")).unwrap();
    let app = ridelab_server::app::app(state(), Some(web.clone()));
    for (path, want) in
        [("/", 200), ("/index.html", 200), ("/.git/config", 404), ("/%2egit/config", 404), ("/host.txt", 404)]
    {
        let r = raw(&app, "GET", path, &[], "").await;
        assert_eq!(r.status().as_u16(), want, "{path}");
    }
    // Its errors are problem+json too (issue 29, point 11): a refused or missing file, and a
    // method files do not take.
    for (method, path, want) in
        [("GET", "/.env", 404), ("GET", "/missing.js", 404), ("POST", "/", 405), ("DELETE", "/index.html", 405)]
    {
        let r = raw(&app, method, path, &[], "").await;
        assert_eq!(r.status().as_u16(), want, "{method} {path}");
        assert_eq!(r.headers()["content-type"], "application/problem+json", "{method} {path}");
        if want == 405 {
            assert_eq!(r.headers()["allow"], "GET, HEAD", "{method} {path}");
        }
        let body = axum::body::to_bytes(r.into_body(), 1 << 16).await.unwrap();
        let v: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(v["status"], want, "{v}");
        assert!(v["detail"].as_str().unwrap().contains(path), "{v}");
    }
    let _ = std::fs::remove_dir_all(&web);
}

#[tokio::test]
async fn revisions_come_in_pages_and_descriptions_are_capped() {
    let app = api(state());
    let (s, _, v) = call(&app, "POST", "/api/scenarios", Some(json!({"name": "paged", "scenario": {}}))).await;
    assert_eq!(s, StatusCode::CREATED, "{v}");
    let id = v["id"].as_i64().unwrap();
    for rev in 1..=4 {
        let body = json!({"revision": rev, "scenario": {"road": {"speed": 2.0 + rev as f64}}});
        let (s, _, v) = call(&app, "PUT", &format!("/api/scenarios/{id}"), Some(body)).await;
        assert_eq!(s, StatusCode::OK, "{v}");
    }
    // 5 revisions, 2 a page: 1-2, 3-4, 5, following `next`.
    let mut path = format!("/api/scenarios/{id}/revisions?limit=2");
    let mut pages = Vec::new();
    loop {
        let (s, _, v) = call(&app, "GET", &path, None).await;
        assert_eq!(s, StatusCode::OK, "{v}");
        pages.push(v["items"].as_array().unwrap().iter().map(|r| r["revision"].as_i64().unwrap()).collect::<Vec<_>>());
        match v["next"].as_str() {
            Some(n) => path = n.to_string(),
            None => break,
        }
    }
    assert_eq!(pages, vec![vec![1, 2], vec![3, 4], vec![5]]);
    let (_, _, v) = call(&app, "GET", &format!("/api/scenarios/{id}/revisions"), None).await;
    assert_eq!(v["items"].as_array().unwrap().len(), 5);
    assert!(v.get("next").is_none(), "{v}");
    for (q, field) in [("limit=0", "limit"), ("limit=1001", "limit"), ("after=-1", "after"), ("limit=x", "query")] {
        let (s, ct, v) = call(&app, "GET", &format!("/api/scenarios/{id}/revisions?{q}"), None).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{q}: {v}");
        assert_eq!(ct, "application/problem+json");
        assert_eq!(v["errors"][0]["path"], field, "{q}: {v}");
    }
    // A description past 10 000 characters is refused on create and on update; nothing changes.
    let long = "d".repeat(10_001);
    let (s, _, v) =
        call(&app, "POST", "/api/scenarios", Some(json!({"name": "x", "description": long, "scenario": {}}))).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["errors"][0]["path"], "description");
    let (s, _, v) = call(
        &app,
        "PUT",
        &format!("/api/scenarios/{id}"),
        Some(json!({"revision": 5, "description": long, "scenario": {}})),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    let (_, _, v) = call(&app, "GET", &format!("/api/scenarios/{id}"), None).await;
    assert_eq!(v["revision"], 5);
    let ok = "d".repeat(10_000);
    let (s, _, v) =
        call(&app, "POST", "/api/scenarios", Some(json!({"name": "x", "description": ok, "scenario": {}}))).await;
    assert_eq!(s, StatusCode::CREATED, "{v}");
}

/// Every `$ref` in `v` (JSON pointers into `doc`).
fn refs<'a>(v: &'a Value, out: &mut Vec<&'a str>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                match (k.as_str(), x) {
                    ("$ref", Value::String(s)) => out.push(s),
                    _ => refs(x, out),
                }
            }
        }
        Value::Array(a) => a.iter().for_each(|x| refs(x, out)),
        _ => {}
    }
}

#[tokio::test]
async fn every_reference_in_the_openapi_document_resolves() {
    let doc = ridelab_server::routes::meta::document();
    let mut all = Vec::new();
    refs(&doc, &mut all);
    assert!(all.len() > 40, "{}", all.len());
    for r in all {
        let pointer = r.strip_prefix('#').unwrap_or_else(|| panic!("not a local reference: {r}"));
        assert!(doc.pointer(pointer).is_some(), "unresolved {r}");
    }
    // Every operation documents its problem statuses: 403 (the Host guard) everywhere.
    for (path, ops) in doc["paths"].as_object().unwrap() {
        for (method, op) in ops.as_object().unwrap() {
            assert!(op["responses"]["403"].is_object(), "{method} {path}");
            if op.get("requestBody").is_some() {
                for c in ["400", "413", "415", "422"] {
                    assert!(op["responses"][c].is_object(), "{method} {path} {c}");
                }
            }
        }
    }
}

/// Start `ridelab serve` on a free loopback port with a fresh database; killed on drop.
struct Served {
    child: std::process::Child,
    addr: std::net::SocketAddr,
    dir: std::path::PathBuf,
}

impl Served {
    async fn start(name: &str, args: &[&str]) -> Served {
        Served::start_within(name, None, args).await
    }

    /// Started with at most `address_space_gib` GiB of address space (`ulimit -v`), if given:
    /// an allocation past it fails, and Rust aborts the process.
    async fn start_within(name: &str, address_space_gib: Option<u64>, args: &[&str]) -> Served {
        let dir = std::env::temp_dir().join(format!("ridelab-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let addr: std::net::SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
        let limit = address_space_gib.map_or("unlimited".to_string(), |g| (g << 20).to_string());
        let child = std::process::Command::new("sh")
            .args(["-c", &format!("ulimit -v {limit} && exec \"$0\" \"$@\""), env!("CARGO_BIN_EXE_ridelab")])
            .args(["serve", "--bind", &addr.to_string(), "--db"])
            .arg(dir.join("ridelab.db"))
            .args(args)
            .env("RUST_LOG", "warn")
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let s = Served { child, addr, dir };
        s.wait_until_up().await;
        s
    }

    /// The server's peak resident memory so far, bytes (VmHWM).
    fn peak_rss(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        let kib: u64 = status
            .lines()
            .find_map(|l| l.strip_prefix("VmHWM:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .expect("VmHWM in /proc/PID/status");
        kib << 10
    }

    /// Wait for `/api/health` to answer (10 s at most).
    async fn wait_until_up(&self) {
        for _ in 0..400 {
            if matches!(client::request(self.addr, "GET", "/api/health", None).await, Ok((200, _))) {
                return;
            }
            tokio::time::sleep(std::time::Duration::from_millis(25)).await;
        }
        panic!("ridelab serve did not start");
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The property-based API test: schemathesis generates requests from the served OpenAPI
/// document (valid and invalid) and checks every response against it: no 5xx, documented
/// statuses, content types, headers and schemas, invalid data refused. Left out:
/// `positive_data_acceptance` (the schema cannot express the semantic rules: physical ranges,
/// exactly one scenario source, a visible name), `ignored_auth` (no authentication) and
/// `use_after_free` (DELETE on a running batch cancels it and keeps its rows, as documented;
/// a second DELETE removes it; found by this test when a batch was still running).
/// One worker: with two, CPython 3.11's parser can fail inside hypothesis ("AST constructor
/// recursion depth mismatch", a tool error seen once in CI-like runs, not an API failure).
/// The event streams are checked event by event against their `itemSchema`: schemathesis reads
/// a `schema` beside an `itemSchema` as OpenAPI 3.2 does, the whole stream as an array of
/// events, where this 3.1 document's `schema` is the stream's text for client generators
/// (tests/clients); so the document it is given has the streams' `schema` left out (it failed
/// on that whenever its stateful phase read a finished batch's stream).
/// Needs schemathesis: `cargo xtask test` installs it and sets RIDELAB_SCHEMATHESIS.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs schemathesis (cargo xtask test installs it)"]
async fn schemathesis_finds_no_failure_against_the_openapi_document() {
    let tool =
        std::env::var("RIDELAB_SCHEMATHESIS").expect("RIDELAB_SCHEMATHESIS: path of the schemathesis executable");
    let served = Served::start("fuzz", &[]).await;
    let (status, body) = client::request(served.addr, "GET", "/api/openapi.json", None).await.unwrap();
    assert_eq!(status, 200, "{body}");
    let mut doc: serde_json::Value = serde_json::from_str(&body).unwrap();
    let mut streams = 0;
    for op in doc["paths"].as_object_mut().unwrap().values_mut().flat_map(|p| p.as_object_mut().unwrap().values_mut()) {
        for response in op["responses"].as_object_mut().into_iter().flat_map(|r| r.values_mut()) {
            if let Some(sse) = response.pointer_mut("/content/text~1event-stream").and_then(|m| m.as_object_mut()) {
                assert!(sse.contains_key("itemSchema"), "an event stream without itemSchema: {sse:?}");
                sse.remove("schema");
                streams += 1;
            }
        }
    }
    assert!(streams >= 3, "the batches', calibrations' and tunings' event streams: {streams}");
    let document = served.dir.join("openapi-fuzz.json");
    std::fs::write(&document, doc.to_string()).unwrap();
    let out = std::process::Command::new(tool)
        .arg("run")
        .arg(&document)
        .args(["--url", &format!("http://{}/", served.addr)])
        .args(["--checks", "all", "--exclude-checks", "ignored_auth,positive_data_acceptance,use_after_free"])
        .args(["--max-examples", "50", "--seed", "1", "--workers", "1", "--no-color"])
        .output()
        .expect("schemathesis runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "schemathesis failed:\n{text}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("passed"), "{text}");
}

/// Where the generated clients are written: target/test-output/clients/<name>.
fn clients_dir(name: &str) -> std::path::PathBuf {
    let dir =
        std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../target/test-output/clients")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The document as `ridelab serve` serves it, written to `dir/openapi.json`.
async fn served_document(served: &Served, dir: &std::path::Path) -> std::path::PathBuf {
    let (status, body) = client::request(served.addr, "GET", "/api/openapi.json", None).await.unwrap();
    assert_eq!(status, 200, "{body}");
    let path = dir.join("openapi.json");
    std::fs::write(&path, body).unwrap();
    path
}

fn run_tool(cmd: &mut std::process::Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{cmd:?} failed:\n{text}");
    text
}

/// A harness author's first step: generate a Python client from the served document with
/// openapi-python-client (as it is: no warnings, every schema kept), then drive the server with
/// it through tests/clients/workflow.py (scenario create, update, stale update, run, batch with
/// server-sent progress and CSV, tuning, calibration, cancel). Needs RIDELAB_OPENAPI_PYTHON_CLIENT
/// (the generator's executable, in a virtualenv whose python runs the workflow).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs openapi-python-client (cargo xtask test installs it)"]
async fn a_client_generated_from_the_document_runs_the_whole_workflow() {
    let tool = std::path::PathBuf::from(
        std::env::var("RIDELAB_OPENAPI_PYTHON_CLIENT").expect("RIDELAB_OPENAPI_PYTHON_CLIENT: the generator's path"),
    );
    let python = tool.with_file_name("python");
    let served = Served::start("python-client", &[]).await;
    let dir = clients_dir("python");
    let doc = served_document(&served, &dir).await;
    let config = dir.join("config.yaml");
    std::fs::write(
        &config,
        "project_name_override: ridelab-api-client\npackage_name_override: ridelab_api_client\npost_hooks: []\n",
    )
    .unwrap();
    let out = dir.join("client");
    let said = tokio::task::spawn_blocking({
        let (doc, out) = (doc.clone(), out.clone());
        move || {
            run_tool(
                std::process::Command::new(&tool)
                    .arg("generate")
                    .arg("--path")
                    .arg(&doc)
                    .arg("--output-path")
                    .arg(&out)
                    .arg("--config")
                    .arg(&config),
            )
        }
    })
    .await
    .unwrap();
    // The generator warns about any schema it drops or any response it cannot type.
    assert!(
        !said.contains("Warning") && !said.contains("Unable"),
        "the generator took the document with remarks:\n{said}"
    );
    let workflow = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/clients/workflow.py");
    let addr = served.addr;
    let said = tokio::task::spawn_blocking(move || {
        run_tool(
            std::process::Command::new(&python).arg(workflow).arg(format!("http://{addr}")).env("PYTHONPATH", &out),
        )
    })
    .await
    .unwrap();
    assert!(said.contains("every step passed"), "{said}");
}

/// TypeScript types generated by openapi-typescript from the served document, and a harness's
/// use of them (tests/clients/check.ts: requests with only what they mean, typed responses)
/// checked by `tsc --strict`. Needs RIDELAB_NODE_TOOLS (a node_modules/.bin with both).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs openapi-typescript and typescript (cargo xtask test installs them)"]
async fn typescript_types_generated_from_the_document_check_under_strict() {
    let bin =
        std::path::PathBuf::from(std::env::var("RIDELAB_NODE_TOOLS").expect("RIDELAB_NODE_TOOLS: node_modules/.bin"));
    let served = Served::start("typescript-client", &[]).await;
    let dir = clients_dir("typescript");
    let doc = served_document(&served, &dir).await;
    drop(served);
    std::fs::copy(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/clients/check.ts"), dir.join("check.ts")).unwrap();
    run_tool(std::process::Command::new(bin.join("openapi-typescript")).arg(&doc).arg("-o").arg(dir.join("api.d.ts")));
    run_tool(
        std::process::Command::new(bin.join("tsc"))
            .args(["--strict", "--noEmit", "--target", "es2020", "--module", "es2020", "--moduleResolution", "bundler"])
            .arg(dir.join("check.ts")),
    );
    // And the check can fail: a request missing a required field is refused.
    std::fs::write(dir.join("bad.ts"), "import type { components } from \"./api\";\nexport const c: components[\"schemas\"][\"CreateScenario\"] = { name: \"x\" };\n").unwrap();
    let out = std::process::Command::new(bin.join("tsc"))
        .args(["--strict", "--noEmit", "--moduleResolution", "bundler", "--module", "es2020"])
        .arg(dir.join("bad.ts"))
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stdout).contains("scenario"), "{out:?}");
}

/// What makes a document generator-clean, checked without the generators: every operation has
/// a unique operationId and a tag; every property, item and response schema says what it is (a
/// type, a reference, a union or a constant), but for the few that hold any JSON value; no
/// boolean schemas; no property default that would make a generated type require the field.
#[test]
fn the_openapi_document_types_every_schema_and_names_every_operation() {
    let doc = ridelab_server::routes::meta::document();
    let mut ids = std::collections::BTreeSet::new();
    for (path, ops) in doc["paths"].as_object().unwrap() {
        for (method, op) in ops.as_object().unwrap() {
            let id = op["operationId"].as_str().unwrap_or_else(|| panic!("{method} {path}: no operationId"));
            assert!(ids.insert(id.to_string()), "operationId {id} twice");
            assert!(op["tags"].as_array().is_some_and(|t| t.len() == 1), "{method} {path}: one tag");
        }
    }
    let any_value = [
        "SweepAxis/properties/values/items",
        "BatchRow/properties/overrides/additionalProperties",
        "OpenApiDocument/additionalProperties",
    ];
    fn says_what(v: &Value) -> bool {
        ["type", "$ref", "anyOf", "oneOf", "allOf", "const", "enum"].iter().any(|k| v.get(k).is_some())
    }
    fn walk(v: &Value, at: &str, bad: &mut Vec<String>) {
        let Some(m) = v.as_object() else {
            if v.is_boolean() {
                bad.push(format!("{at}: a boolean schema"));
            }
            return;
        };
        if let Some(Value::Object(props)) = m.get("properties") {
            for (k, p) in props {
                let here = format!("{at}/properties/{k}");
                if !p.is_object() || !says_what(p) {
                    bad.push(format!("{here}: untyped"));
                }
                if p.get("default").is_some() {
                    bad.push(format!("{here}: a default"));
                }
                walk(p, &here, bad);
            }
        }
        for key in ["items", "additionalProperties"] {
            match m.get(key) {
                Some(Value::Bool(false)) if key == "additionalProperties" => {}
                Some(x) if x.is_object() && says_what(x) => walk(x, &format!("{at}/{key}"), bad),
                Some(x) if x.is_object() && x.as_object().unwrap().is_empty() => bad.push(format!("{at}/{key}: any")),
                Some(x) => bad.push(format!("{at}/{key}: {x}")),
                None => {}
            }
        }
        for key in ["anyOf", "oneOf", "allOf"] {
            for (i, x) in m.get(key).and_then(Value::as_array).into_iter().flatten().enumerate() {
                walk(x, &format!("{at}/{key}/{i}"), bad);
            }
        }
    }
    let mut bad = Vec::new();
    for (name, schema) in doc["components"]["schemas"].as_object().unwrap() {
        walk(schema, name, &mut bad);
    }
    // Overrides map dotted paths to values of any JSON type (numbers, names, flags, points).
    bad.retain(|b| {
        !any_value.iter().any(|a| b.starts_with(&format!("{a}: any")))
            && !(b.ends_with("/additionalProperties: true") && (b.contains("/set/") || b.contains("/variants/items/")))
    });
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn under_an_address_space_limit_every_costly_request_is_a_quick_4xx_and_the_server_lives() {
    // The server process gets 2 GiB of address space (`ulimit -v`): any of the requests below
    // used to reserve 3-7 GB or abort on allocation.
    let mut served = Served::start_within("rlimit", Some(2), &[]).await;
    let addr = served.addr;
    let sweep = |steps: Value| json!({"preset": "case1", "modes": ["none"], "sweep": [{"path": "arc.kp", "range": {"start": 0, "stop": 1, "steps": steps}}]});
    let costly: Vec<(&str, Value)> = vec![
        ("/api/batches", sweep(json!(1099511627776u64))),
        ("/api/batches", sweep(json!(u64::MAX))),
        ("/api/batches", sweep(json!(100_000_000u64))),
        (
            "/api/runs",
            json!({"preset": "case1", "series": false, "set": {"sim.duration": 600, "sim.dt": 1e-5, "sim.output_dt": 1e-5}}),
        ),
        (
            "/api/runs",
            json!({"preset": "case1", "set": {"sim.duration": 600, "sim.dt": 0.0005, "sim.output_dt": 0.0005}}),
        ),
        (
            "/api/runs",
            json!({"preset": "driveway", "series": false,
            "set": {"road.front.count": 10000, "road.front.n_max": 1e6, "sim.duration": 600}}),
        ),
        ("/api/runs", json!({"preset": "case1", "set": {"vehicle.cab_point[0]": 1e300}})),
        (
            "/api/batches",
            json!({"preset": "case1", "modes": ["none"],
            "set": {"sim.dt": 1e-5, "sim.output_dt": 1e-5, "sim.duration": 600}, "variants": [{}, {}, {}, {}]}),
        ),
        ("/api/scenarios", json!({"name": "x", "description": "d".repeat(20_000), "scenario": {}})),
        // Jobs keep each evaluation's series: the same per-run limits as a run (issue 29, 1-3).
        (
            "/api/tunings",
            json!({"scenarios": [{"scenario": {"sim": {"duration": 600, "dt": 1e-5, "output_dt": 1e-5}}}],
            "tunables": [{"path": "arc.filter_gain"}], "objectives": [{"metric": "iso_aw"}], "population": 2, "max_evaluations": 3}),
        ),
        (
            "/api/calibrations",
            json!({"preset": "case1", "set": {"sim.dt": 1e-5, "sim.output_dt": 1e-5},
            "parameters": [{"path": "tires.vertical_damping", "min": 1000, "max": 15000}],
            "runs": [{"csv": "t,cabin_acc\n0,0\n1,1\n599,0\n"}], "max_evaluations": 1}),
        ),
        (
            "/api/robustness",
            json!({"preset": "case1", "set": {"sim.duration": 600, "sim.dt": 1e-5}, "samples": 10, "modes": ["none"]}),
        ),
    ];
    let client = client::Client::new(addr);
    for (path, body) in &costly {
        let t0 = std::time::Instant::now();
        let (status, headers, text) = client.request_with_headers("POST", path, Some(&body.to_string())).await.unwrap();
        let spent = t0.elapsed();
        assert!((400..500).contains(&status), "{path} {body}: {status} {text}");
        assert_eq!(headers["content-type"], "application/problem+json", "{path}");
        assert!(spent < std::time::Duration::from_secs(1), "{path} {body}: answered in {spent:?}");
    }
    // Still alive, and still serving.
    let (s, _) = client.request("GET", "/api/health", None).await.unwrap();
    assert_eq!(s, 200);
    assert!(served.child.try_wait().unwrap().is_none(), "the server exited");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clients_that_do_not_read_their_answers_cannot_pile_them_up() {
    use tokio::io::AsyncWriteExt;
    // Issue 29, point 6: 24 clients posting 1 M-sample runs (about 210 MB of JSON each) and
    // never reading held every answer for the write timeout; 16 of them held 4.2 GB and the
    // server aborted under a 4 GiB address limit. Answers now book their room first.
    let mut served = Served::start_within("answers", Some(4), &[]).await;
    let health = |addr| async move {
        let t0 = std::time::Instant::now();
        let got =
            tokio::time::timeout(std::time::Duration::from_secs(1), client::request(addr, "GET", "/api/health", None))
                .await
                .unwrap_or_else(|_| panic!("/api/health took more than 1 s"));
        let (status, body) = got.unwrap();
        assert_eq!(status, 200, "{body}");
        let runs = serde_json::from_str::<Value>(&body).unwrap()["runs"].clone();
        assert!(runs["answer_bytes_held"].as_u64().unwrap() <= runs["answer_bytes_max"].as_u64().unwrap(), "{runs}");
        (runs, t0.elapsed())
    };
    let max = health(served.addr).await.0["answer_bytes_max"].as_u64().unwrap();
    assert_eq!(max, 1 << 30, "the default budget");
    let mut lazy = Vec::new();
    for i in 0..24 {
        // Distinct requests (no shared computation), each just under the sample limit.
        let body = json!({"preset": "case1", "modes": ["none"], "set": {"sim.duration": 9.99 - 0.01 * i as f64, "sim.dt": 1e-5, "sim.output_dt": 1e-5}})
            .to_string();
        let mut s = tokio::net::TcpStream::connect(served.addr).await.unwrap();
        s.write_all(
            format!("POST /api/runs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}", body.len())
                .as_bytes(),
        )
        .await
        .unwrap();
        lazy.push(s);
    }
    // Until the budget holds the rest back: the answers made sit unread (for the 30-s write
    // timeout), the workers are free and the other runs wait for room, not for a worker.
    // (However long the machine takes to get there; health answers throughout.)
    let mut most_held = 0;
    let t0 = std::time::Instant::now();
    // (Held back for a second on end: not the instant between one run and the next.)
    let mut idle = 0;
    loop {
        let runs = health(served.addr).await.0;
        most_held = most_held.max(runs["answer_bytes_held"].as_u64().unwrap());
        assert!(served.child.try_wait().unwrap().is_none(), "the server exited");
        idle = if runs["running"] == 0 && runs["waiting"].as_u64().unwrap() >= 16 { idle + 1 } else { 0 };
        if idle >= 5 && most_held > max / 2 {
            break;
        }
        assert!(t0.elapsed() < std::time::Duration::from_secs(90), "the budget never held the runs back: {runs}");
        tokio::time::sleep(std::time::Duration::from_millis(200)).await;
    }

    let peak = served.peak_rss();
    assert!(peak < max + (512 << 20), "peak resident memory {} MiB", peak >> 20);
    // Hung up: the waiting runs leave the queue, the held answers are freed.
    drop(lazy);
    let t0 = std::time::Instant::now();
    loop {
        let runs = health(served.addr).await.0;
        if runs["answer_bytes_held"] == 0 && runs["waiting"] == 0 && runs["running"] == 0 {
            break;
        }
        assert!(t0.elapsed() < std::time::Duration::from_secs(5), "still held after the clients left: {runs}");
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    assert!(served.child.try_wait().unwrap().is_none(), "the server exited");
}

#[tokio::test]
async fn every_answer_holds_its_booking_until_its_bytes_are_gone() {
    // However it was made (computed, assembled from cached parts, shared from the report
    // cache), an answer not yet read holds room in the answer budget, and gives it back when
    // its last holder lets go.
    let app = api(state());
    let held = |app: axum::Router| async move {
        let (_, _, v) = call(&app, "GET", "/api/health", None).await;
        v["runs"]["answer_bytes_held"].as_u64().unwrap()
    };
    let run = |kp: f64| json!({"preset": "case1", "modes": ["none"], "set": {"sim.duration": 2.0, "arc.kp": kp}});
    let computed = post_run(&app, run(1.0)).await;
    assert_eq!(computed.headers()["x-ridelab-cache"], "miss");
    let one = held(app.clone()).await;
    assert!(one > 0, "a computed answer not yet read holds room");
    // ARC's gain does not touch the no-control run: its part is reused, its answer new.
    let reused = post_run(&app, run(2.0)).await;
    assert_eq!(reused.headers()["x-ridelab-cache"], "reused");
    assert!(held(app.clone()).await > one, "an answer assembled from cached parts holds room too");
    // The report cache holds what it keeps: read both answers, and what is left is held by the
    // cache's copies alone (at most its size), no longer by the answers.
    let a = axum::body::to_bytes(computed.into_body(), usize::MAX).await.unwrap();
    let b = axum::body::to_bytes(reused.into_body(), usize::MAX).await.unwrap();
    let cached = held(app.clone()).await;
    assert!(cached <= state().config.run_cache_bytes, "{cached}");
    drop((a, b));
    // Without a report cache nothing is left once the answers are read.
    let app = api(AppState::new(Db::memory().unwrap(), Config { run_cache_bytes: 0, ..Config::default() }));
    let r = post_run(&app, run(1.0)).await;
    assert!(held(app.clone()).await > 0);
    let _ = axum::body::to_bytes(r.into_body(), usize::MAX).await.unwrap();
    assert_eq!(held(app.clone()).await, 0, "the room is given back once the answer is gone");
}

#[tokio::test]
async fn a_share_link_is_short_keeps_its_saved_revision_and_opens_the_page() {
    let st = state();
    let app = ridelab_server::app::app(st.clone(), None);
    let (_, _, saved) = call(
        &app,
        "POST",
        "/api/scenarios",
        Some(json!({"name": "tuned", "scenario": {"arc": {"filter_gain": 1e-7}}})),
    )
    .await;
    let id = saved["id"].as_i64().unwrap();
    let settings = json!({"preset": "case1", "scenario": {"arc": {"filter_gain": 1.2e-7}}, "view": "design",
        "modes": ["arc", "none", "arc"], "opened": {"id": id, "revision": 1}});
    let req = |body: &Value| {
        Request::builder()
            .method("POST")
            .uri("/api/links")
            .header("content-type", "application/json")
            .body(Body::from(body.to_string()))
            .unwrap()
    };
    let resp = app.clone().oneshot(req(&settings)).await.unwrap();
    assert_eq!(resp.status(), StatusCode::CREATED);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let link: Value =
        serde_json::from_slice(&axum::body::to_bytes(resp.into_body(), usize::MAX).await.unwrap()).unwrap();
    let code = link["code"].as_str().unwrap().to_string();
    assert_eq!(code.len(), 10);
    assert_eq!(
        (location.as_str(), link["path"].as_str().unwrap()),
        (format!("/l/{code}").as_str(), format!("/l/{code}").as_str())
    );
    // Stored resolved (the whole scenario), the modes each once, the revision kept.
    assert_eq!(link["settings"]["scenario"]["arc"]["filter_gain"], 1.2e-7);
    assert!(link["settings"]["scenario"]["vehicle"].is_object());
    assert_eq!(link["settings"]["modes"], json!(["arc", "none"]));
    assert_eq!(link["settings"]["opened"], json!({"id": id, "revision": 1}));
    // The same settings: the same link.
    let again = app.clone().oneshot(req(&settings)).await.unwrap();
    let again: Value =
        serde_json::from_slice(&axum::body::to_bytes(again.into_body(), usize::MAX).await.unwrap()).unwrap();
    assert_eq!(again["code"], code.as_str());
    let (s, _, got) = call(&app, "GET", &format!("/api/links/{code}"), None).await;
    assert_eq!((s, &got["settings"]), (StatusCode::OK, &link["settings"]));
    // /l/{code} opens the page on it.
    let open =
        app.clone().oneshot(Request::builder().uri(format!("/l/{code}")).body(Body::empty()).unwrap()).await.unwrap();
    assert_eq!(open.status(), StatusCode::SEE_OTHER);
    assert_eq!(open.headers()["location"], format!("/?link={code}").as_str());
    // Unknown and malformed codes: 404 problem+json.
    for path in ["/api/links/AAAAAAAAAA", "/api/links/short", "/l/AAAAAAAAAA", "/l/..%2Fx"] {
        let (s, ct, v) = call(&app, "GET", path, None).await;
        assert_eq!((s, ct.as_str()), (StatusCode::NOT_FOUND, "application/problem+json"), "{path}: {v}");
    }
    // Bad settings name their field.
    for (body, field) in [
        (json!({"preset": "nope", "scenario": {}}), "preset"),
        (json!({"preset": "case1", "scenario": {"arc": {"filter_tau": -1}}}), "scenario.arc.filter_tau"),
        (json!({"preset": "case1", "scenario": 3}), "scenario"),
        (json!({"preset": "case1", "scenario": {}, "opened": {"id": id, "revision": 9}}), "opened"),
        (json!({"preset": "case1", "scenario": {}, "view": "nowhere"}), "view"),
        (json!({"preset": "case1", "scenario": {}, "extra": 1}), "extra"),
    ] {
        let (s, _, v) = call(&app, "POST", "/api/links", Some(body.clone())).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{body}: {v}");
        assert!(
            v["errors"].as_array().unwrap().iter().any(|e| e["path"].as_str().unwrap().starts_with(field)),
            "{field}: {v}"
        );
    }
}

#[test]
fn the_readme_documents_every_serve_flag() {
    use clap::Args;
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let cmd = ridelab_server::serve::ServeArgs::augment_args(clap::Command::new("serve"));
    let mut n = 0;
    for arg in cmd.get_arguments() {
        if let Some(long) = arg.get_long() {
            n += 1;
            assert!(readme.contains(&format!("`--{long}`")), "README.md does not document --{long}");
        }
    }
    assert!(n >= 18, "{n}");
    // The limits table's defaults are the flags' (its numbers: "1 MiB", "3 000 000", "600 s").
    let number = |text: &str| -> Option<f64> {
        let t: String = text.chars().filter(|c| !c.is_whitespace()).collect();
        let end = t.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-')).unwrap_or(t.len());
        let v: f64 = t[..end].parse().ok()?;
        Some(if t[end..].starts_with("MiB") { v * 1_048_576.0 } else { v })
    };
    let mut checked = 0;
    for arg in cmd.get_arguments() {
        let (Some(long), Some(default)) = (arg.get_long(), arg.get_default_values().first()) else { continue };
        let Some(row) = readme.lines().find(|l| l.starts_with('|') && l.contains(&format!("| `--{long}` |"))) else {
            continue;
        };
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let flag = cells.iter().position(|c| *c == format!("`--{long}`")).unwrap();
        let want: f64 = default.to_str().unwrap().parse().unwrap();
        assert_eq!(number(cells[flag + 1]), Some(want), "README's default of --{long}: {row}");
        checked += 1;
    }
    assert!(checked >= 15, "{checked} defaults checked");
}

/// Over a real port, post `body` to `path` (a run-queue computation of seconds), hang up once
/// it computes, and see the queue's slot freed within 1 s.
async fn hang_up_stops(path: &str, body: Value) {
    use tokio::io::AsyncWriteExt;
    let st = AppState::new(Db::memory().unwrap(), heavy_config());
    let app = api(st.clone());
    let addr = spawn_with(st, Default::default()).await;
    let body = body.to_string();
    let mut conn = tokio::net::TcpStream::connect(addr).await.unwrap();
    conn.write_all(
        format!(
            "POST {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        )
        .as_bytes(),
    )
    .await
    .unwrap();
    let (ok, q) = wait_queue(&app, 5.0, |q| q["running"] == 1).await;
    assert!(ok, "{path}: {q}");
    tokio::time::sleep(std::time::Duration::from_millis(200)).await;
    drop(conn);
    let (ok, q) = wait_queue(&app, 1.0, |q| q["running"] == 0).await;
    assert!(ok, "{path} kept computing after its client hung up: {q}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_a_real_port_a_run_stops_when_its_client_hangs_up() {
    hang_up_stops("/api/runs", heavy_run()).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_a_real_port_a_robustness_study_stops_when_its_client_hangs_up() {
    // Four samples of a 600-s run at 0.1 ms: one ensemble, seconds of work in each lane.
    hang_up_stops(
        "/api/robustness",
        json!({"preset": "case1", "set": {"sim.duration": 600.0, "sim.dt": 1e-4}, "samples": 4, "modes": ["none"]}),
    )
    .await;
}

/// Send SIGTERM to a served process and wait for it to exit (10 s at most): its status, and
/// how long it took.
async fn sigterm(server: &mut std::process::Child) -> (std::process::ExitStatus, std::time::Duration) {
    let t0 = std::time::Instant::now();
    assert!(std::process::Command::new("kill").args(["-TERM", &server.id().to_string()]).status().unwrap().success());
    loop {
        if let Some(s) = server.try_wait().unwrap() {
            return (s, t0.elapsed());
        }
        if t0.elapsed() > std::time::Duration::from_secs(10) {
            let _ = server.kill();
            panic!("still running 10 s after SIGTERM");
        }
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
}

/// GET `path` every 20 ms, at most `tries` times, until its `status` is `want`; the last body.
async fn poll_status(addr: std::net::SocketAddr, path: &str, want: &str, tries: usize) -> Value {
    let mut v = Value::Null;
    for _ in 0..tries {
        let (_, b) = http(addr, "GET", path, None).await;
        v = serde_json::from_str(&b).unwrap();
        if v["status"] == want {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    v
}

/// The `data:` objects of an event stream's body.
fn event_data(events: &str) -> Vec<Value> {
    events
        .lines()
        .filter_map(|l| l.strip_prefix("data: ").or_else(|| l.strip_prefix("data:")))
        .map(|d| serde_json::from_str(d.trim()).unwrap())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_calibration_is_watched_over_events_cancelled_running_or_queued_and_then_deleted() {
    // One slot: the second calibration waits, queued, behind the first.
    // Long runs (60 s at a 0.2-ms step each, about 30x a default case-1 run), so that the first
    // is still running when it is cancelled however fast the model gets.
    let st = AppState::new(Db::memory().unwrap(), Config { workers: 1, ..Config::default() });
    let addr = spawn(st).await;
    let spec = json!({
        "preset": "case1", "set": {"sim.duration": 60.0, "sim.dt": 0.0002},
        "parameters": [{"path": "tires.vertical_damping", "min": 1000.0, "max": 15000.0},
                       {"path": "vehicle.chassis_inertia", "min": 20000.0, "max": 60000.0}],
        "runs": [{"csv": measured_csv(6000.0)}],
        // 1.8e8 plant steps at most, within the queue's 2e8 per job.
        "max_evaluations": 200,
    })
    .to_string();
    let (s, b) = http(addr, "POST", "/api/calibrations", Some(&spec)).await;
    assert_eq!(s, 202, "{b}");
    let first: Value = serde_json::from_str(&b).unwrap();
    let id = first["id"].as_i64().unwrap();
    assert_eq!(first["links"]["cancel"], format!("/api/calibrations/{id}/cancel"));
    let (s, b) = http(addr, "POST", "/api/calibrations", Some(&spec)).await;
    assert_eq!(s, 202, "{b}");
    let second = serde_json::from_str::<Value>(&b).unwrap()["id"].as_i64().unwrap();
    // Wait until one has evaluated a few times (live progress in GET). Which of the two takes
    // the slot first is the scheduler's choice: the other is the queued one.
    let mut seen = Value::Null;
    let (mut id, mut queued) = (id, second);
    'wait: for _ in 0..600 {
        for (a, b) in [(id, queued), (queued, id)] {
            let (_, body) = http(addr, "GET", &format!("/api/calibrations/{a}"), None).await;
            seen = serde_json::from_str(&body).unwrap();
            if seen["status"] == "running" && seen["progress"]["evaluations"].as_u64() >= Some(2) {
                (id, queued) = (a, b);
                break 'wait;
            }
        }
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    assert_eq!(seen["status"], "running", "{seen}");
    let (_, b) = http(addr, "GET", &format!("/api/calibrations/{queued}"), None).await;
    assert_eq!(serde_json::from_str::<Value>(&b).unwrap()["status"], "queued", "{b}");
    // Cancel both, the queued one first (so that it never starts); the running one stops within
    // an evaluation. POST .../cancel answers 202; DELETE on an active job cancels it too (200),
    // as for batches.
    for (which, method, path, code) in [(queued, "DELETE", "", 200), (id, "POST", "/cancel", 202)] {
        let (s, b) = http(addr, method, &format!("/api/calibrations/{which}{path}"), None).await;
        assert_eq!(s, code, "{method} {b}");
        assert_eq!(serde_json::from_str::<Value>(&b).unwrap()["status"], "cancelling");
        if which == queued {
            // The queued one ends at once, without waiting for the running one's slot.
            let v = poll_status(addr, &format!("/api/calibrations/{queued}"), "cancelled", 100).await;
            assert_eq!(v["status"], "cancelled", "{v}");
            let (_, b) = http(addr, "GET", &format!("/api/calibrations/{id}"), None).await;
            assert_eq!(serde_json::from_str::<Value>(&b).unwrap()["status"], "running", "the first still runs");
        }
    }
    // The event stream ends with the final state.
    let (s, events) = http(addr, "GET", &format!("/api/calibrations/{id}/events"), None).await;
    assert_eq!(s, 200);
    let data = event_data(&events);
    let last = data.last().expect("at least one event");
    assert!(events.contains("event: end"), "{events}");
    assert_eq!(last["status"], "cancelled", "{events}");
    assert!(last["evaluations"].as_u64().unwrap() < 400, "{last}");
    assert!(data.windows(2).all(|w| w[0]["evaluations"].as_u64() <= w[1]["evaluations"].as_u64()));
    for (which, evaluations) in [(id, None), (queued, Some(0))] {
        let v = poll_status(addr, &format!("/api/calibrations/{which}"), "cancelled", 300).await;
        assert_eq!(v["status"], "cancelled", "{v}");
        assert!(v["error"].as_str().unwrap().contains("cancelled after"), "{v}");
        assert!(v["result"].is_null() && v["finished_at"].is_string(), "{v}");
        if let Some(n) = evaluations {
            assert_eq!(v["progress"]["evaluations"], n, "{v}");
        }
        // Ended: cancelling again is a conflict, DELETE removes it.
        let (s, b) = http(addr, "POST", &format!("/api/calibrations/{which}/cancel"), None).await;
        assert_eq!(s, 409, "{b}");
        assert_eq!(serde_json::from_str::<Value>(&b).unwrap()["type"], "/problems/conflict");
        let (s, _) = http(addr, "DELETE", &format!("/api/calibrations/{which}"), None).await;
        assert_eq!(s, 204);
        let (s, _) = http(addr, "GET", &format!("/api/calibrations/{which}"), None).await;
        assert_eq!(s, 404);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn calibrations_share_the_work_queue_budget_and_release_it_when_done() {
    // Each spec is up to 1 run × 60 evaluations × 2 × 5 s = 600 simulated seconds.
    let app = api(AppState::new(Db::memory().unwrap(), Config { max_queued_seconds: 1000.0, ..Config::default() }));
    let spec = json!({
        "preset": "case1", "set": {"sim.duration": 5.0},
        "parameters": [{"path": "tires.vertical_damping", "min": 1000.0, "max": 15000.0}],
        "runs": [{"csv": measured_csv(6000.0)}],
        "max_evaluations": 60,
    });
    let (st, _, v) = call(&app, "POST", "/api/calibrations", Some(spec.clone())).await;
    assert_eq!(st, StatusCode::ACCEPTED, "{v}");
    let id = v["id"].as_i64().unwrap();
    let r = raw(&app, "POST", "/api/calibrations", &[("content-type", "application/json")], &spec.to_string()).await;
    assert_eq!(r.status(), StatusCode::TOO_MANY_REQUESTS);
    assert_eq!(r.headers()["retry-after"], "5");
    for _ in 0..1200 {
        let (_, _, v) = call(&app, "GET", &format!("/api/calibrations/{id}"), None).await;
        if v["status"] == "done" || v["status"] == "failed" {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    // The finished one gave its budget back: a new one is accepted.
    let mut accepted = false;
    for _ in 0..100 {
        let (st, _, _) = call(&app, "POST", "/api/calibrations", Some(spec.clone())).await;
        if st == StatusCode::ACCEPTED {
            accepted = true;
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
    assert!(accepted, "the budget was not released");
}

#[tokio::test]
async fn the_tunables_table_is_served_and_each_range_end_runs() {
    let app = api(state());
    let (s, _, v) = call(&app, "GET", "/api/schema/tunables", None).await;
    assert_eq!(s, StatusCode::OK);
    let list = v.as_array().unwrap();
    assert_eq!(list.len(), ridelab_model::tunables::TUNABLES.len());
    for d in list {
        if d["when"] == "iso8608" {
            continue;
        }
        let (path, scale) = (d["path"].as_str().unwrap(), d["scale"].as_f64().unwrap());
        let top = d["max"].as_f64().unwrap() / scale;
        let body = json!({"preset": "case1", "series": false, "set": {path: top, "sim.duration": 3.0}});
        let (s, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
        assert_eq!(s, StatusCode::OK, "{path} at its top {top}: {v}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_robustness_study_answers_distributions_and_names_bad_specs() {
    let app = api(state());
    let body = json!({"preset": "case1", "set": {"sim.duration": 4.0}, "samples": 6, "seed": 3});
    let (st, _, v) = call(&app, "POST", "/api/robustness", Some(body.clone())).await;
    assert_eq!(st, StatusCode::OK, "{v}");
    assert_eq!(v["samples"], 6);
    assert!(v["metrics"]["arc"]["cabin_acc_rms"]["p50"].is_number(), "{v}");
    assert!(v["beats"].as_array().unwrap().iter().any(|b| b["metric"] == "cabin_acc_rms"));
    // The same request gives the same report (seeded), and the CLI's core agrees.
    let (_, _, again) = call(&app, "POST", "/api/robustness", Some(body)).await;
    assert_eq!(v, again);
    for (body, path) in [
        (
            json!({"preset": "case1", "samples": 4, "uncertain": [{"path": "tires.nope", "kind": "uniform", "min": 0, "max": 1}]}),
            "uncertain[0].path",
        ),
        (json!({"preset": "case1", "samples": 0}), "samples"),
        (json!({"preset": "case1", "samples": 100000}), "samples"),
        (json!({"preset": "case1", "samples": 4, "colour": "red"}), "colour"),
    ] {
        let (st, ct, v) = call(&app, "POST", "/api/robustness", Some(body)).await;
        assert_eq!((st, ct.as_str()), (StatusCode::UNPROCESSABLE_ENTITY, "application/problem+json"), "{v}");
        assert!(
            v["errors"].as_array().unwrap().iter().any(|e| e["path"].as_str().unwrap().contains(path)),
            "{path}: {v}"
        );
    }
}

/// A response's status, headers and JSON body (or its text as a JSON string).
async fn answer(r: axum::response::Response) -> (StatusCode, axum::http::HeaderMap, Value) {
    let (status, headers) = (r.status(), r.headers().clone());
    let bytes = r.into_body().collect().await.unwrap().to_bytes();
    let v = serde_json::from_slice(&bytes).unwrap_or(Value::String(String::from_utf8_lossy(&bytes).into()));
    (status, headers, v)
}

#[tokio::test]
async fn a_scenario_has_an_etag_and_writes_take_if_match_beside_the_body_revision() {
    let app = api(state());
    let json = [("content-type", "application/json")];
    let body = |extra: Value| {
        let mut b = json!({"scenario": {"sim": {"duration": 2.0}}});
        b.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
        b.to_string()
    };
    let (st, h, v) = answer(raw(&app, "POST", "/api/scenarios", &json, &body(json!({"name": "tags"}))).await).await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
    let id = v["id"].as_i64().unwrap();
    assert_eq!(h["location"], format!("/api/scenarios/{id}"));
    assert_eq!(h["etag"], "\"r1\"");
    let at = format!("/api/scenarios/{id}");
    let (st, h, v) = answer(raw(&app, "GET", &at, &[], "").await).await;
    assert_eq!((st, h["etag"].to_str().unwrap()), (StatusCode::OK, "\"r1\""), "{v}");
    // A cached copy is still good: 304 without a body.
    let (st, h, v) = answer(raw(&app, "GET", &at, &[("if-none-match", "\"r1\"")], "").await).await;
    assert_eq!((st, h["etag"].to_str().unwrap(), v), (StatusCode::NOT_MODIFIED, "\"r1\"", json!("")));
    // If-Match alone states the revision edited.
    let put = |tag: &'static str| [("content-type", "application/json"), ("if-match", tag)];
    let (st, h, v) = answer(raw(&app, "PUT", &at, &put("\"r1\""), &body(json!({}))).await).await;
    assert_eq!((st, h["etag"].to_str().unwrap()), (StatusCode::OK, "\"r2\""), "{v}");
    assert_eq!(v["revision"], 2);
    // A stale If-Match: 412 naming the latest, nothing written.
    let (st, _, v) = answer(raw(&app, "PUT", &at, &put("\"r1\""), &body(json!({}))).await).await;
    assert_eq!(st, StatusCode::PRECONDITION_FAILED, "{v}");
    assert_eq!(
        (v["type"].as_str().unwrap(), v["latest_revision"].as_i64().unwrap()),
        ("/problems/precondition-failed", 2)
    );
    // The body's revision still works, stale or not; the two disagreeing is a 422 naming it.
    let (st, _, v) = answer(raw(&app, "PUT", &at, &json, &body(json!({"revision": 2}))).await).await;
    assert_eq!((st, v["revision"].as_i64()), (StatusCode::OK, Some(3)), "{v}");
    let (st, _, v) = answer(raw(&app, "PUT", &at, &json, &body(json!({"revision": 2}))).await).await;
    assert_eq!((st, v["type"].as_str().unwrap()), (StatusCode::CONFLICT, "/problems/stale-revision"), "{v}");
    let (st, _, v) = answer(raw(&app, "PUT", &at, &put("\"r3\""), &body(json!({"revision": 2}))).await).await;
    assert_eq!((st, v["errors"][0]["path"].as_str()), (StatusCode::UNPROCESSABLE_ENTITY, Some("revision")), "{v}");
    let (st, _, v) = answer(raw(&app, "PUT", &at, &json, &body(json!({}))).await).await;
    assert_eq!((st, v["errors"][0]["path"].as_str()), (StatusCode::UNPROCESSABLE_ENTITY, Some("revision")), "{v}");
    let (_, _, v) = answer(raw(&app, "GET", &at, &[], "").await).await;
    assert_eq!(v["revision"], 3, "no refused write was stored");
    // A stale DELETE keeps the scenario; `*` or the latest deletes it.
    let (st, _, v) = answer(raw(&app, "DELETE", &at, &[("if-match", "\"r2\"")], "").await).await;
    assert_eq!(st, StatusCode::PRECONDITION_FAILED, "{v}");
    let (st, _, _) = answer(raw(&app, "GET", &at, &[], "").await).await;
    assert_eq!(st, StatusCode::OK);
    let (st, _, _) = answer(raw(&app, "DELETE", &at, &[("if-match", "\"r3\"")], "").await).await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    // A fixed revision's tag is its own.
    let (st, _, v) = answer(raw(&app, "POST", "/api/scenarios", &json, &body(json!({"name": "again"}))).await).await;
    let id = v["id"].as_i64().unwrap();
    assert_eq!(st, StatusCode::CREATED);
    let (_, h, _) = answer(raw(&app, "GET", &format!("/api/scenarios/{id}/revisions/1"), &[], "").await).await;
    assert_eq!(h["etag"], "\"r1\"");
    // Weak tags compare weakly for If-None-Match (a proxy's gzip makes them weak).
    let (st, _, _) =
        answer(raw(&app, "GET", &format!("/api/scenarios/{id}"), &[("if-none-match", "W/\"r1\"")], "").await).await;
    assert_eq!(st, StatusCode::NOT_MODIFIED);
    // An unreadable tag names no revision: a 412, not a 422.
    let req = Request::builder()
        .method("PUT")
        .uri(format!("/api/scenarios/{id}"))
        .header("content-type", "application/json")
        .header("if-match", axum::http::HeaderValue::from_bytes(b"\"r\xe91\"").unwrap())
        .body(Body::from(body(json!({}))))
        .unwrap();
    assert_eq!(app.clone().oneshot(req).await.unwrap().status(), StatusCode::PRECONDITION_FAILED);
    let (st, _, _) = answer(raw(&app, "DELETE", &format!("/api/scenarios/{id}"), &[("if-match", "*")], "").await).await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    // Gone: 404, whatever the preconditions.
    let (st, _, _) =
        answer(raw(&app, "DELETE", &format!("/api/scenarios/{id}"), &[("if-match", "\"r1\"")], "").await).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn created_jobs_answer_their_location_and_every_kind_lists_in_pages_with_next_links() {
    let app = api(state());
    let json = [("content-type", "application/json")];
    let batch =
        json!({"preset": "case1", "set": {"sim.duration": 1.0}, "variants": [{}], "modes": ["none"]}).to_string();
    let mut ids = Vec::new();
    for _ in 0..3 {
        let (st, h, v) = answer(raw(&app, "POST", "/api/batches", &json, &batch).await).await;
        assert_eq!(st, StatusCode::ACCEPTED, "{v}");
        assert_eq!(h["location"].to_str().unwrap(), v["links"]["self"].as_str().unwrap());
        ids.push(v["id"].as_i64().unwrap());
        until_ended(&app, &format!("/api/batches/{}", ids.last().unwrap())).await;
    }
    let (st, h, first) = answer(raw(&app, "GET", "/api/batches?limit=2", &[], "").await).await;
    assert_eq!(st, StatusCode::OK, "{first}");
    let got: Vec<i64> = first["items"].as_array().unwrap().iter().map(|b| b["id"].as_i64().unwrap()).collect();
    assert_eq!(got, ids[..2]);
    assert_eq!(first["items"][0]["status"], "done");
    let next = first["next"].as_str().unwrap().to_string();
    assert_eq!(h["link"], format!("<{next}>; rel=\"next\""));
    let (_, h, last) = answer(raw(&app, "GET", &next, &[], "").await).await;
    assert_eq!(last["items"].as_array().unwrap().len(), 1);
    assert_eq!((last["items"][0]["id"].as_i64(), &last["next"]), (Some(ids[2]), &Value::Null));
    assert!(h.get("link").is_none());
    let (st, _, v) = answer(raw(&app, "GET", "/api/batches?limit=0", &[], "").await).await;
    assert_eq!((st, v["errors"][0]["path"].as_str()), (StatusCode::UNPROCESSABLE_ENTITY, Some("limit")));
    // Tunings and calibrations list the same way; a cancel answers where the job is.
    let tuning = json!({"scenarios": [{"preset": "case1", "set": {"sim.duration": 2.0}}],
        "tunables": [{"path": "arc.filter_gain"}], "max_evaluations": 2000, "seed": 1})
    .to_string();
    let (st, h, v) = answer(raw(&app, "POST", "/api/tunings", &json, &tuning).await).await;
    assert_eq!(st, StatusCode::ACCEPTED, "{v}");
    let id = v["id"].as_i64().unwrap();
    assert_eq!(h["location"], format!("/api/tunings/{id}"));
    let (_, _, v) = answer(raw(&app, "GET", "/api/tunings", &[], "").await).await;
    assert_eq!((v["items"][0]["id"].as_i64(), &v["next"]), (Some(id), &Value::Null), "{v}");
    assert!(["queued", "running"].contains(&v["items"][0]["status"].as_str().unwrap()), "live status: {v}");
    let (st, h, _) = answer(raw(&app, "POST", &format!("/api/tunings/{id}/cancel"), &[], "").await).await;
    assert_eq!((st, h["location"].to_str().unwrap()), (StatusCode::ACCEPTED, format!("/api/tunings/{id}").as_str()));
    let (_, _, v) = answer(raw(&app, "GET", "/api/calibrations", &[], "").await).await;
    assert_eq!(v, json!({"items": [], "next": null}));
    // Scenarios page by offset with a next link too.
    for n in 0..3 {
        let body = json!({"name": format!("s{n}"), "scenario": {}}).to_string();
        answer(raw(&app, "POST", "/api/scenarios", &json, &body).await).await;
    }
    let (_, _, v) = answer(raw(&app, "GET", "/api/scenarios?limit=2", &[], "").await).await;
    assert_eq!(v["next"], "/api/scenarios?limit=2&offset=2", "{v}");
    let (_, _, v) = answer(raw(&app, "GET", "/api/scenarios?limit=2&offset=2", &[], "").await).await;
    assert!(v.get("next").is_none() && v["items"].as_array().unwrap().len() == 1, "{v}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idempotency_key_gives_a_retried_creation_its_first_answer_not_a_second_job() {
    let app = api(state());
    let batch =
        json!({"preset": "case1", "set": {"sim.duration": 1.0}, "variants": [{}], "modes": ["none"]}).to_string();
    let keyed = |k: &'static str| [("content-type", "application/json"), ("idempotency-key", k)];
    let (st, h1, first) = answer(raw(&app, "POST", "/api/batches", &keyed("k-1"), &batch).await).await;
    assert_eq!(st, StatusCode::ACCEPTED, "{first}");
    assert!(h1.get(ridelab_server::idempotency::REPLAYED).is_none());
    let (st, h2, again) = answer(raw(&app, "POST", "/api/batches", &keyed("k-1"), &batch).await).await;
    assert_eq!((st, &again), (StatusCode::ACCEPTED, &first), "the first answer, again");
    assert_eq!(
        (&h2["location"], &h2[ridelab_server::idempotency::REPLAYED]),
        (&h1["location"], &"true".parse::<axum::http::HeaderValue>().unwrap())
    );
    let (_, _, list) = answer(raw(&app, "GET", "/api/batches", &[], "").await).await;
    assert_eq!(list["items"].as_array().unwrap().len(), 1, "one batch: {list}");
    // The same key with another body: refused, nothing started.
    let other = batch.replace("1.0", "1.5");
    let (st, _, v) = answer(raw(&app, "POST", "/api/batches", &keyed("k-1"), &other).await).await;
    assert_eq!(
        (st, v["type"].as_str().unwrap()),
        (StatusCode::UNPROCESSABLE_ENTITY, "/problems/idempotency-key-reused"),
        "{v}"
    );
    // The key is per path: a tuning may use it; without a key, each POST is a new job.
    let (st, _, v) =
        answer(raw(&app, "POST", "/api/batches", &[("content-type", "application/json")], &batch).await).await;
    assert_eq!(st, StatusCode::ACCEPTED);
    assert_ne!(v["id"], first["id"]);
    let (st, _, v) = answer(raw(&app, "POST", "/api/batches", &keyed("bad key"), &batch).await).await;
    assert_eq!(
        (st, v["errors"][0]["path"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("Idempotency-Key")),
        "{v}"
    );
    // A refusal is not remembered: the fixed request with the same key starts its job.
    let bad = json!({"preset": "nope", "variants": [{}]}).to_string();
    let (st, _, _) = answer(raw(&app, "POST", "/api/batches", &keyed("k-2"), &bad).await).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    let (st, h, _) = answer(raw(&app, "POST", "/api/batches", &keyed("k-2"), &batch).await).await;
    assert_eq!(st, StatusCode::ACCEPTED);
    assert!(h.get(ridelab_server::idempotency::REPLAYED).is_none());
}

#[tokio::test]
async fn request_ids_are_echoed_or_made_and_logged_with_the_request() {
    use std::sync::{Arc, Mutex};
    #[derive(Clone, Default)]
    struct Log(Arc<Mutex<Vec<u8>>>);
    impl std::io::Write for Log {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let log = Log::default();
    let writer = log.clone();
    let subscriber = tracing_subscriber::fmt().with_writer(move || writer.clone()).with_ansi(false).finish();
    let _guard = tracing::subscriber::set_default(subscriber);
    let app = ridelab_server::app::app(state(), None);
    let r = raw(&app, "GET", "/api/health", &[("x-request-id", "harness-run-42")], "").await;
    assert_eq!(r.headers()["x-request-id"], "harness-run-42");
    let r = raw(&app, "GET", "/api/nothing", &[], "").await;
    let made = r.headers()["x-request-id"].to_str().unwrap().to_string();
    assert_eq!((made.len(), made.matches('-').count()), (36, 4), "a UUID: {made}");
    let text = String::from_utf8(log.0.lock().unwrap().clone()).unwrap();
    assert!(text.contains("request_id=harness-run-42"), "{text}");
    assert!(text.contains(&format!("request_id={made}")) && text.contains("status=404"), "{text}");
}

#[tokio::test]
async fn every_problem_type_uri_resolves_to_a_page_describing_it() {
    let app = ridelab_server::app::app(state(), None);
    let (st, _, v) = answer(raw(&app, "GET", "/api/scenarios/99", &[], "").await).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    let uri = v["type"].as_str().unwrap().to_string();
    for path in std::iter::once(uri)
        .chain(ridelab_server::error::PROBLEM_TYPES.iter().map(|(s, _, _)| format!("/problems/{s}")))
    {
        let r = raw(&app, "GET", &path, &[], "").await;
        assert_eq!(r.status(), StatusCode::OK, "{path}");
        assert!(r.headers()["content-type"].to_str().unwrap().starts_with("text/html"), "{path}");
        let (_, _, page) = answer(r).await;
        let slug = path.trim_start_matches("/problems/");
        assert!(page.as_str().unwrap().contains(&format!("<h1>{slug}</h1>")), "{page}");
    }
    let (st, _, _) = answer(raw(&app, "GET", "/problems/no-such-problem", &[], "").await).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    let (st, _, index) = answer(raw(&app, "GET", "/problems", &[], "").await).await;
    assert!(st == StatusCode::OK && index.as_str().unwrap().contains("/problems/precondition-failed"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn event_streams_number_their_events_and_resume_after_the_last_seen() {
    let app = api(state());
    let batch = json!({"preset": "case1", "set": {"sim.duration": 1.0}, "variants": [{}, {}], "modes": ["none"]});
    let (_, _, v) = call(&app, "POST", "/api/batches", Some(batch)).await;
    let id = v["id"].as_i64().unwrap();
    until_ended(&app, &format!("/api/batches/{id}")).await;
    let events = |seen: Option<&'static str>| {
        let app = app.clone();
        async move {
            let headers: Vec<(&str, &str)> = seen.map(|s| vec![("last-event-id", s)]).unwrap_or_default();
            let (_, _, text) = answer(raw(&app, "GET", &format!("/api/batches/{id}/events"), &headers, "").await).await;
            text.as_str().unwrap().to_string()
        }
    };
    let all = events(None).await;
    // An ended batch: its end, numbered by its position (2 runs done, ended).
    assert!(all.contains("event: end") && all.contains(&format!("id: {}", (2 << 2) | 2)), "{all}");
    // Back before the end: the end (its outcome), nothing else; after it: 204, nothing more.
    let again = events(Some("9")).await;
    assert_eq!(again.matches("event:").count(), 1, "{again}");
    let (st, _, _) =
        answer(raw(&app, "GET", &format!("/api/batches/{id}/events"), &[("last-event-id", "10")], "").await).await;
    assert_eq!(st, StatusCode::NO_CONTENT);
}

#[tokio::test]
async fn a_precharge_in_bar_runs_with_a_warning_naming_the_field() {
    let app = api(state());
    let body = json!({"preset": "case1", "series": false, "set": {"sim.duration": 2.0, "prc.precharge": 40}});
    let (st, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
    assert_eq!(st, StatusCode::OK, "{v}");
    let w = &v["warnings"];
    assert_eq!(w.as_array().map(Vec::len), Some(1), "{w}");
    assert_eq!((w[0]["path"].as_str(), w[0]["value"].as_f64()), (Some("prc.precharge"), Some(40.0)));
    assert!(w[0]["rule"].as_str().unwrap().contains("Pa"), "{w}");
    // Every mode ran (the default: all of them), and the plausible run has no warnings.
    assert_eq!(v["results"].as_object().unwrap().len(), 3, "{}", v["results"]);
    let (_, _, v) = call(&app, "POST", "/api/runs", Some(json!({"preset": "case1", "series": false}))).await;
    assert!(v.get("warnings").is_none(), "{v}");
    // The warning is in the document's Report.
    let doc = ridelab_server::routes::meta::document();
    assert!(doc["components"]["schemas"]["Report"]["properties"]["warnings"].is_object());
}

#[tokio::test]
async fn errors_name_the_fields_sent_and_list_every_accepted_field() {
    let app = api(state());
    let paths = |v: &Value| -> Vec<String> {
        v["errors"].as_array().unwrap().iter().map(|e| e["path"].as_str().unwrap().to_string()).collect()
    };
    // An unknown field: its own path, and every field the body takes (the source's too).
    let body = json!({"preset": "case1", "mode": "arc", "parameters": [], "runs": []});
    let (st, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
    assert_eq!((st, paths(&v)), (StatusCode::UNPROCESSABLE_ENTITY, vec!["mode".to_string()]), "{v}");
    let rule = v["errors"][0]["rule"].as_str().unwrap();
    for f in
        ["modes", "series", "decimate", "measured", "spectra", "scenario", "scenario_id", "revision", "preset", "set"]
    {
        assert!(rule.contains(&format!("`{f}`")), "{f} missing from: {rule}");
    }
    // A nested unknown field lists its own object's fields; an unknown mode, the modes.
    let body = json!({"preset": "case1", "sweep": [{"path": "arc.kp", "values": [1], "bogus": 1}]});
    let (_, _, v) = call(&app, "POST", "/api/batches", Some(body)).await;
    assert_eq!(paths(&v), ["sweep[0].bogus"], "{v}");
    assert!(!v["errors"][0]["rule"].as_str().unwrap().contains("`preset`"), "{v}");
    let (_, _, v) = call(&app, "POST", "/api/runs", Some(json!({"preset": "case1", "modes": ["bogus"]}))).await;
    assert!(!v["errors"][0]["rule"].as_str().unwrap().contains("`scenario_id`"), "{v}");
    // A point sent whole is blamed for what its coordinates break.
    let body = json!({"preset": "case1", "set": {"vehicle.rear_axle": [4.0, 0.68]}});
    let (_, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
    assert!(paths(&v).iter().all(|p| p == "set.vehicle.rear_axle"), "{v}");
    // Two sources: each sent one named; none: `preset`.
    let (_, _, v) = call(&app, "POST", "/api/runs", Some(json!({"preset": "case1", "scenario": {}}))).await;
    assert_eq!(paths(&v), ["scenario", "preset"], "{v}");
    let (_, _, v) = call(&app, "POST", "/api/runs", Some(json!({"modes": ["arc"]}))).await;
    assert_eq!(paths(&v), ["preset"], "{v}");
    // A cross-field rule broken by the field sent blames the field sent, not the others.
    let (_, _, v) = call(&app, "POST", "/api/runs", Some(json!({"preset": "case1", "set": {"sim.dt": 0.01}}))).await;
    assert!(paths(&v).iter().all(|p| p == "set.sim.dt"), "{v}");
    assert!(v["errors"][1]["rule"].as_str().unwrap().contains("arc.sample_time"), "the other field is still said: {v}");
    let (_, _, v) = call(&app, "POST", "/api/runs", Some(json!({"scenario": {"sim": {"dt": 0.01}}}))).await;
    assert!(paths(&v).iter().all(|p| p == "scenario.sim.dt"), "{v}");
    // A run that fails: 422 run-failed with an `errors` entry too.
    let body = json!({"preset": "case1", "modes": ["prc"], "series": false, "set": {"prc.precharge": 50e5}});
    let (st, _, v) = call(&app, "POST", "/api/runs", Some(body)).await;
    assert_eq!((st, v["type"].as_str().unwrap()), (StatusCode::UNPROCESSABLE_ENTITY, "/problems/run-failed"), "{v}");
    assert_eq!(paths(&v), ["scenario"], "{v}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stepping_session_runs_a_controller_of_the_harness_and_is_bounded() {
    let app = api(AppState::new(Db::memory().unwrap(), Config { max_sessions: 2, ..Config::default() }));
    // A built-in ARC session stepped to its end has ARC's metrics, as a run.
    let body = json!({"preset": "case1", "set": {"sim.duration": 1.0}, "mode": "arc"});
    let (st, _, v) = call(&app, "POST", "/api/sessions", Some(body)).await;
    assert_eq!(st, StatusCode::CREATED, "{v}");
    let id = v["id"].as_i64().unwrap();
    assert_eq!((v["stepped"].as_u64(), v["sample"]["t"].as_f64()), (Some(0), Some(0.0)), "{v}");
    let samples = v["samples"].as_u64().unwrap() as usize;
    assert_eq!(samples, 501, "1 s at 2 ms and t = 0");
    let commands = vec![0.0; samples];
    let (st, _, v) =
        call(&app, "POST", &format!("/api/sessions/{id}/steps"), Some(json!({"commands": commands}))).await;
    assert_eq!(st, StatusCode::OK, "{v}");
    assert_eq!(v["samples"].as_array().unwrap().len(), samples - 1, "the last command ends the run");
    assert_eq!(v["session"]["ended"], true);
    let run = call(
        &app,
        "POST",
        "/api/runs",
        Some(json!({"preset": "case1", "set": {"sim.duration": 1.0}, "modes": ["arc"], "series": false})),
    )
    .await
    .2;
    assert_eq!(v["session"]["metrics"], run["results"]["arc"]["metrics"], "ARC stepped is ARC's run");
    let (st, _, _) = call(&app, "POST", &format!("/api/sessions/{id}/steps"), Some(json!({"commands": [0.0]}))).await;
    assert_eq!(st, StatusCode::CONFLICT, "nothing past the end");
    // An external session: bad commands are refused, naming each, and nothing is stepped.
    let (_, _, v) =
        call(&app, "POST", "/api/sessions", Some(json!({"preset": "case1", "set": {"sim.duration": 3.0}}))).await;
    let ext = v["id"].as_i64().unwrap();
    let (st, ct, v) =
        call(&app, "POST", &format!("/api/sessions/{ext}/steps"), Some(json!({"commands": [0.5, "NaN", 11.0, null]})))
            .await;
    assert_eq!((st, ct.as_str()), (StatusCode::UNPROCESSABLE_ENTITY, "application/problem+json"), "{v}");
    let paths: Vec<&str> = v["errors"].as_array().unwrap().iter().map(|e| e["path"].as_str().unwrap()).collect();
    assert_eq!(paths, ["commands[1]", "commands[2]", "commands[3]"], "{v}");
    let (_, _, v) = call(&app, "GET", &format!("/api/sessions/{ext}"), None).await;
    assert_eq!(v["stepped"], 0, "a refused list steps nothing");
    // A closed valve from the harness: the samples move with the bump; the rest at t = 0.
    let (_, _, v) =
        call(&app, "POST", &format!("/api/sessions/{ext}/steps"), Some(json!({"commands": vec![0.0; 1600]}))).await;
    assert_eq!(v["samples"].as_array().unwrap().len(), 1500, "stepped to the end, not past it");
    let cab: Vec<f64> = v["samples"].as_array().unwrap().iter().map(|s| s["cabin_acc"].as_f64().unwrap()).collect();
    assert!(cab.iter().any(|a| a.abs() > 0.1), "the bump is felt");
    let none = call(
        &app,
        "POST",
        "/api/runs",
        Some(json!({"preset": "case1", "set": {"sim.duration": 3.0}, "modes": ["none"], "series": false})),
    )
    .await
    .2;
    assert_eq!(v["session"]["metrics"], none["results"]["none"]["metrics"], "a closed valve is no control");
    // Bounded: at most two open; a third is a 429 until one is deleted.
    let (st, _, _) = call(&app, "POST", "/api/sessions", Some(json!({"preset": "case1"}))).await;
    assert_eq!(st, StatusCode::TOO_MANY_REQUESTS);
    let (st, _, _) = call(&app, "DELETE", &format!("/api/sessions/{id}"), None).await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    let (st, _, _) = call(&app, "GET", &format!("/api/sessions/{id}"), None).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    let (st, _, _) = call(&app, "POST", "/api/sessions", Some(json!({"preset": "case1"}))).await;
    assert_eq!(st, StatusCode::CREATED);
    // Idle sessions close themselves.
    let quick = api(AppState::new(Db::memory().unwrap(), Config { session_idle_secs: 0.2, ..Config::default() }));
    let (_, _, v) = call(&quick, "POST", "/api/sessions", Some(json!({"preset": "case1"}))).await;
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    let (st, _, _) = call(&quick, "GET", &format!("/api/sessions/{}", v["id"]), None).await;
    assert_eq!(st, StatusCode::NOT_FOUND, "closed after its idle time");
}
