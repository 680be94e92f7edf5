//! The API: router-level tests with `oneshot`, and over a real port.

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

#[tokio::test]
async fn health_names_the_model_version() {
    let app = api(state());
    let (s, _, v) = call(&app, "GET", "/api/health", None).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(v["model_version"], ridelab_core::MODEL_VERSION);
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
        axum::serve(listener, ridelab_server::app::app(state, Some(web))).await.unwrap();
    });
    addr
}

/// A minimal HTTP/1.1 client over a real socket (no client crate needed).
async fn http(addr: std::net::SocketAddr, method: &str, path: &str, body: Option<&str>) -> (u16, String) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    let body = body.unwrap_or("");
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).await.unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out).await.unwrap();
    let text = String::from_utf8_lossy(&out).to_string();
    let status: u16 = text.split_whitespace().nth(1).unwrap().parse().unwrap();
    let body = text.split_once("\r\n\r\n").map(|x| x.1.to_string()).unwrap_or_default();
    (status, body)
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
