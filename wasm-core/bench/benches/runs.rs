//! Native speed of whole runs: `cargo bench -p ridelab-bench --bench runs`.
//! One case-1 run (10 simulated seconds at the default 2 ms step) per mode, the same ARC run at
//! model 2.0.0's 1 ms step as the baseline, and the three-mode comparison. Real-time factor =
//! 10 s / time per run (docs/performance.md).

use criterion::{criterion_group, criterion_main, Criterion};
use ridelab_model::{presets, report, run, Mode, ReportOptions};
use std::hint::black_box;

fn runs(c: &mut Criterion) {
    let s = presets::case1();
    let mut g = c.benchmark_group("case1");
    for mode in Mode::ALL {
        g.bench_function(format!("run_{}", mode.name()), |b| b.iter(|| run(black_box(&s), mode).unwrap()));
    }
    let mut at_1ms = s.clone();
    (at_1ms.sim.dt, at_1ms.sim.output_dt) = (0.001, 0.005);
    g.bench_function("run_arc_dt_1ms", |b| b.iter(|| run(black_box(&at_1ms), Mode::Arc).unwrap()));
    g.bench_function("three_modes_report", |b| {
        b.iter(|| {
            report(black_box(&s), &Mode::ALL, ReportOptions { series: false, decimate: 1, spectra: None }).unwrap()
        })
    });
    g.finish();
}

/// `n` case-1 variants, the payload 150 kg heavier each from case 1's empty bucket (0, 150,
/// 300, 450 kg): lanes that differ in every mode. (Scaling case 1's payload, 0 kg, gave four
/// identical lanes.)
fn payloads(n: usize) -> Vec<ridelab_model::Scenario> {
    (0..n)
        .map(|i| {
            let mut s = presets::case1();
            s.payload.mass = 150.0 * i as f64;
            s
        })
        .collect()
}

/// Four case-1 variants (other payloads), one by one and as one ensemble, metrics only: the
/// per-run cost that batches and Monte Carlo studies pay; and two (a batch's remainder), one
/// by one and as an ensemble padded to four lanes.
fn ensemble(c: &mut Criterion) {
    let pair = payloads(2);
    let pair: Vec<_> = pair.iter().collect();
    let mut g = c.benchmark_group("case1_x2");
    g.bench_function("scalar_arc", |b| {
        b.iter(|| {
            pair.iter()
                .map(|s| ridelab_model::sim::run_with(black_box(s), Mode::Arc, false).unwrap())
                .collect::<Vec<_>>()
        })
    });
    g.bench_function("lanes_arc", |b| b.iter(|| ridelab_model::sim::run_ensemble(black_box(&pair), Mode::Arc, None)));
    g.finish();
    let vs = payloads(ridelab_model::sim::ENSEMBLE_LANES);
    let refs: Vec<_> = vs.iter().collect();
    let mut g = c.benchmark_group("case1_x4");
    for mode in Mode::ALL {
        g.bench_function(format!("scalar_{}", mode.name()), |b| {
            b.iter(|| {
                refs.iter()
                    .map(|s| ridelab_model::sim::run_with(black_box(s), mode, false).unwrap())
                    .collect::<Vec<_>>()
            })
        });
        g.bench_function(format!("lanes_{}", mode.name()), |b| {
            b.iter(|| ridelab_model::sim::run_ensemble(black_box(&refs), mode, None))
        });
    }
    g.finish();
}

criterion_group!(benches, runs, ensemble);
criterion_main!(benches);
