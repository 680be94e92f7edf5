//! Server benchmarks (docs/performance.md): `cargo run --release -p ridelab-server --example loadtest`.
//!
//! 1. Batch throughput: a 1 000-variant case-1 sweep (mode arc) through `POST /api/batches`
//!    with 1 and with 2 worker threads: runs per second and the scaling.
//! 2. Latency under 50 concurrent clients over loopback: `GET /api/scenarios/{id}` and
//!    `POST /api/runs` (case 1, mode none, no series): p50 and p99.

use ridelab_server::app::{app, AppState, Config};
use ridelab_server::client::request;
use ridelab_server::db::Db;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

async fn start(workers: usize) -> SocketAddr {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let state = AppState::new(Db::memory().unwrap(), Config { workers, ..Config::default() });
    tokio::spawn(async move { axum::serve(listener, app(state, None)).await.unwrap() });
    addr
}

async fn batch(workers: usize) -> f64 {
    let addr = start(workers).await;
    let body = serde_json::json!({
        "preset": "case1",
        "sweep": [{"path": "arc.filter_gain", "range": {"start": 1e-8, "stop": 2e-7, "steps": 1000, "log": true}}],
        "modes": ["arc"]
    })
    .to_string();
    let t0 = Instant::now();
    let (s, b) = request(addr, "POST", "/api/batches", Some(&body)).await.unwrap();
    assert_eq!(s, 202, "{b}");
    let id = serde_json::from_str::<serde_json::Value>(&b).unwrap()["id"].as_i64().unwrap();
    loop {
        let (_, b) = request(addr, "GET", &format!("/api/batches/{id}"), None).await.unwrap();
        let v: serde_json::Value = serde_json::from_str(&b).unwrap();
        if v["status"] == "done" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    1000.0 / t0.elapsed().as_secs_f64()
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

async fn latency(
    addr: SocketAddr,
    method: &'static str,
    path: String,
    body: Option<String>,
    clients: usize,
    each: usize,
) -> (f64, f64) {
    let tasks: Vec<_> = (0..clients)
        .map(|_| {
            let (path, body) = (path.clone(), body.clone());
            tokio::spawn(async move {
                let mut lat = Vec::with_capacity(each);
                for _ in 0..each {
                    let t = Instant::now();
                    let (s, b) = request(addr, method, &path, body.as_deref()).await.unwrap();
                    assert!(s == 200, "{s}: {b}");
                    lat.push(t.elapsed().as_secs_f64() * 1e3);
                }
                lat
            })
        })
        .collect();
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.unwrap());
    }
    (pct(&mut all, 0.5), pct(&mut all, 0.99))
}

#[tokio::main(flavor = "multi_thread")]
async fn main() {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    println!("machine: {cores} cores");
    let one = batch(1).await;
    let two = batch(2).await;
    println!(
        "batch, 1000-variant case1 arc sweep: 1 worker {one:.0} runs/s, 2 workers {two:.0} runs/s, scaling {:.2}x",
        two / one
    );
    let addr = start(0).await;
    let (_, b) = request(addr, "POST", "/api/scenarios", Some(r#"{"name": "bench", "scenario": {}}"#)).await.unwrap();
    let id = serde_json::from_str::<serde_json::Value>(&b).unwrap()["id"].as_i64().unwrap();
    let (p50, p99) = latency(addr, "GET", format!("/api/scenarios/{id}"), None, 50, 40).await;
    println!("GET /api/scenarios/{{id}}, 50 concurrent clients x 40: p50 {p50:.2} ms, p99 {p99:.2} ms");
    let run = r#"{"preset": "case1", "modes": ["none"], "series": false}"#.to_string();
    let (p50, p99) = latency(addr, "POST", "/api/runs".into(), Some(run), 50, 4).await;
    println!("POST /api/runs (case1, none, no series), 50 concurrent clients x 4: p50 {p50:.1} ms, p99 {p99:.1} ms");
}
