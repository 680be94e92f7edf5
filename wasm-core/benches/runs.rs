//! Native speed of whole runs: `cargo bench -p ridelab-core --bench runs`.
//! One case-1 run (10 simulated seconds at the default 1 ms step) per mode, and the
//! three-mode comparison. Real-time factor = 10 s / time per run (docs/performance.md).

use criterion::{criterion_group, criterion_main, Criterion};
use ridelab_core::{presets, report, run, Mode, ReportOptions};
use std::hint::black_box;

fn runs(c: &mut Criterion) {
    let s = presets::case1();
    let mut g = c.benchmark_group("case1");
    for mode in Mode::ALL {
        g.bench_function(format!("run_{}", mode.name()), |b| b.iter(|| run(black_box(&s), mode).unwrap()));
    }
    g.bench_function("three_modes_report", |b| {
        b.iter(|| {
            report(black_box(&s), &Mode::ALL, ReportOptions { series: false, decimate: 1, spectra: None }).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, runs);
criterion_main!(benches);
