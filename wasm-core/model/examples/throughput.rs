//! The core's batch ceiling, no server in the way (docs/performance.md):
//! `cargo run --release -p ridelab-model --example throughput [variants]`.
//!
//! The load tool's workload (`server/examples/loadtest.rs batch`): a case-1 ARC sweep of
//! `arc.filter_gain` over a log range, validated as the server validates it, run in ensembles
//! of four lanes spread over a rayon pool of 1 and of 2 threads, metrics only. Runs per second
//! here against the load tool's figure is what the server's own work costs.
use rayon::prelude::*;
use ridelab_model::sim::{run_ensemble, ENSEMBLE_LANES};
use std::time::Instant;

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let base = ridelab_model::presets::case1();
    let variants: Vec<_> = (0..n)
        .map(|i| {
            let k = 1e-8 * (20.0f64).powf(i as f64 / (n.max(2) - 1) as f64);
            ridelab_model::apply_overrides(&base, &[("arc.filter_gain".into(), k.to_string())]).unwrap()
        })
        .collect();
    let mut rates = Vec::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let t0 = Instant::now();
        let ok: usize = pool.install(|| {
            variants
                .par_chunks(ENSEMBLE_LANES)
                .map(|chunk| {
                    let refs: Vec<_> = chunk.iter().collect();
                    run_ensemble(&refs, ridelab_model::Mode::Arc, None).iter().filter(|r| r.is_ok()).count()
                })
                .sum()
        });
        assert_eq!(ok, n, "every run succeeds");
        let rate = n as f64 / t0.elapsed().as_secs_f64();
        rates.push(rate);
        println!("{n}-variant case1 arc sweep in lanes of {ENSEMBLE_LANES}, {threads} thread(s): {rate:.0} runs/s");
    }
    println!("scaling {:.2}x", rates[1] / rates[0]);
}
