//! Auto-tuning throughput: `cargo bench -p ridelab-bench --bench tune`. One small tuning of
//! case 1 (10 s, the filter's four gains, a_w and p_L, 49 evaluations, no gain margin: one
//! ARC run per evaluation); evaluations per second = 49 / the time per tuning
//! (docs/performance.md). The 2 000-evaluation figure is `ridelab tune docs/tunings/case1.json`.

use criterion::{criterion_group, criterion_main, Criterion};
use ridelab_tune::{prepare, tune, TuneSpec};
use std::hint::black_box;

fn tuning(c: &mut Criterion) {
    let spec: TuneSpec = serde_json::from_value(serde_json::json!({
        "scenarios": [{"preset": "case1"}],
        "tunables": [{"path": "arc.filter_gain"}, {"path": "arc.filter_tau"}, {"path": "arc.lowering_gain"}, {"path": "arc.raising_gain"}],
        "objectives": [{"metric": "iso_aw"}, {"metric": "pressure_load_rms"}],
        "divisions": 1, "restarts": 1, "max_evaluations": 49, "seed": 1,
    }))
    .expect("a spec");
    let problem = prepare(&spec).expect("valid");
    let mut g = c.benchmark_group("tuning");
    g.sample_size(10);
    g.bench_function("case1_filter_49_evaluations", |b| b.iter(|| tune(black_box(&problem), &|_| {}, None).unwrap()));
    g.finish();
}

criterion_group!(benches, tuning);
criterion_main!(benches);
