//! Server benchmarks (docs/performance.md): `cargo run --release -p ridelab-server --example loadtest [batch|latency|memory]`.
//!
//! 1. Batch throughput: a 1 000-variant case-1 sweep (mode arc) through `POST /api/batches`
//!    with 1 and with 2 worker threads: runs per second and the scaling.
//! 2. Latency under 50 concurrent clients over loopback: `GET /api/scenarios/{id}` (with
//!    keep-alive connections and with a connection per request) and `POST /api/runs` (case 1,
//!    mode none, no series; the same run, served by the run cache, and distinct runs): p50, p99.
//! 3. Memory (only when asked, `memory`): a 20 000-variant case-1 ARC sweep (the largest a
//!    batch may be) on 2 workers, the process's resident memory before, at its peak and after.

use ridelab_server::app::{app, AppState, Config};
#[path = "../tests/support/client.rs"]
mod client;
use client::{request, Client};
use ridelab_server::db::Db;
use std::net::SocketAddr;
use std::time::Instant;

async fn start(workers: usize) -> SocketAddr {
    start_with(workers, Db::memory().unwrap()).await
}

async fn start_with(workers: usize, db: Db) -> SocketAddr {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let state = AppState::new(db, Config { workers, ..Config::default() });
    tokio::spawn(async move { axum::serve(listener, app(state, None)).await.unwrap() });
    addr
}

/// A field of /proc/self/status in MiB (`VmRSS`, `VmHWM`: the peak).
fn status_mib(field: &str) -> f64 {
    let text = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kib: f64 = text
        .lines()
        .find(|l| l.starts_with(field))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN);
    kib / 1024.0
}

async fn batch(workers: usize) -> f64 {
    sweep(workers, 1000).await
}

/// An `n`-variant case-1 ARC sweep of the filter gain, as POST /api/batches takes it.
fn sweep_body(n: usize) -> String {
    serde_json::json!({
        "preset": "case1",
        "sweep": [{"path": "arc.filter_gain", "range": {"start": 1e-8, "stop": 2e-7, "steps": n, "log": true}}],
        "modes": ["arc"]
    })
    .to_string()
}

/// Runs per second of an `n`-variant case-1 ARC sweep on `workers` threads.
async fn sweep(workers: usize, n: usize) -> f64 {
    let addr = start(workers).await;
    let body = sweep_body(n);
    let t0 = Instant::now();
    let (s, b) = request(addr, "POST", "/api/batches", Some(&body)).await.unwrap();
    assert_eq!(s, 202, "{b}");
    let accepted = t0.elapsed().as_secs_f64();
    let id = serde_json::from_str::<serde_json::Value>(&b).unwrap()["id"].as_i64().unwrap();
    // Waiting on the event stream (it ends with the batch), not polling its status.
    let (_, events) = request(addr, "GET", &format!("/api/batches/{id}/events"), None).await.unwrap();
    assert!(events.contains("event: end"), "{events}");
    let total = t0.elapsed().as_secs_f64();
    eprintln!(
        "  {workers} worker(s): accepted (variants expanded, validated, stored) in {:.1} ms of {:.1} ms",
        accepted * 1e3,
        total * 1e3
    );
    n as f64 / total
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

/// p50 and p99 latency (ms) of `clients` concurrent clients sending `each` requests one after
/// the other; `req(client, i)` gives the path and body. With `keep_alive` each client holds
/// one connection open (as a browser or a harness does), otherwise it connects per request.
async fn latency(
    addr: SocketAddr,
    method: &'static str,
    req: impl Fn(usize, usize) -> (String, Option<String>) + Clone + Send + 'static,
    clients: usize,
    each: usize,
    keep_alive: bool,
) -> (f64, f64) {
    let tasks: Vec<_> = (0..clients)
        .map(|c| {
            let req = req.clone();
            tokio::spawn(async move {
                let client = Client::new(addr);
                let mut lat = Vec::with_capacity(each);
                for i in 0..each {
                    let (path, body) = req(c, i);
                    let t = Instant::now();
                    let (s, b) = if keep_alive {
                        client.request(method, &path, body.as_deref()).await.unwrap()
                    } else {
                        request(addr, method, &path, body.as_deref()).await.unwrap()
                    };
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
    // `loadtest batch` or `loadtest latency` runs one half; no argument, both.
    let only = std::env::args().nth(1);
    if only.as_deref() == Some("memory") {
        // The server as it is run: a database file. The batch is watched over its event
        // stream (which ends with the batch), so the peak is the server's, not a client's copy
        // of the 20 000 rows.
        let path = std::env::temp_dir().join(format!("ridelab-memory-{}.db", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let addr = start_with(2, Db::open(&path).unwrap()).await;
        let before = status_mib("VmRSS:");
        let body = sweep_body(20_000);
        let t0 = Instant::now();
        let (s, b) = request(addr, "POST", "/api/batches", Some(&body)).await.unwrap();
        assert_eq!(s, 202, "{b}");
        let id = serde_json::from_str::<serde_json::Value>(&b).unwrap()["id"].as_i64().unwrap();
        let (_, events) = request(addr, "GET", &format!("/api/batches/{id}/events"), None).await.unwrap();
        assert!(events.contains("event: end"), "{events}");
        let rate = 20_000.0 / t0.elapsed().as_secs_f64();
        println!(
            "memory, 20000-variant case1 arc sweep on 2 workers, database file ({rate:.0} runs/s): resident {before:.1} MiB \
             before, peak {:.1} MiB, {:.1} MiB at the end",
            status_mib("VmHWM:"),
            status_mib("VmRSS:")
        );
        let _ = std::fs::remove_file(&path);
        return;
    }
    if only.as_deref() != Some("latency") {
        let one = batch(1).await;
        let two = batch(2).await;
        println!(
            "batch, 1000-variant case1 arc sweep: 1 worker {one:.0} runs/s, 2 workers {two:.0} runs/s, scaling {:.2}x",
            two / one
        );
    }
    if only.as_deref() == Some("batch") {
        return;
    }
    let addr = start(0).await;
    let (_, b) = request(addr, "POST", "/api/scenarios", Some(r#"{"name": "bench", "scenario": {}}"#)).await.unwrap();
    let id = serde_json::from_str::<serde_json::Value>(&b).unwrap()["id"].as_i64().unwrap();
    let get = move |_, _| (format!("/api/scenarios/{id}"), None);
    let (p50, p99) = latency(addr, "GET", get, 1, 2000, true).await;
    println!("GET /api/scenarios/{{id}}, one client x 2000 (service time): p50 {p50:.3} ms, p99 {p99:.3} ms");
    for keep_alive in [true, false] {
        let (p50, p99) = latency(addr, "GET", get, 50, 40, keep_alive).await;
        let how = if keep_alive { "one connection per client" } else { "a new connection per request" };
        println!("GET /api/scenarios/{{id}}, 50 concurrent clients x 40, {how}: p50 {p50:.2} ms, p99 {p99:.2} ms");
    }
    // The same case-1 run from every client: computed once, then answered from the run cache.
    let same = |_, _| {
        ("/api/runs".to_string(), Some(r#"{"preset": "case1", "modes": ["none"], "series": false}"#.to_string()))
    };
    let (p50, p99) = latency(addr, "POST", same, 50, 4, true).await;
    println!("POST /api/runs, the same case1 run (none, no series), 50 concurrent clients x 4: p50 {p50:.1} ms, p99 {p99:.1} ms");
    // Every request a different run (travel speed varied): each one computed.
    let distinct = |c: usize, i: usize| {
        let speed = 1.0 + 1e-4 * (c * 4 + i) as f64;
        let body =
            format!(r#"{{"preset": "case1", "modes": ["none"], "series": false, "set": {{"road.speed": {speed}}}}}"#);
        ("/api/runs".to_string(), Some(body))
    };
    let (p50, p99) = latency(addr, "POST", distinct, 50, 4, true).await;
    println!("POST /api/runs, 200 distinct case1 runs (none, no series), 50 concurrent clients x 4: p50 {p50:.1} ms, p99 {p99:.1} ms");
}
