//! A fixed workload for profilers: `valgrind --tool=callgrind target/release/examples/profile
//! [mode] [lanes]`: three case-1 runs of the mode, or with `lanes` three ensembles of four
//! case-1 variants (other payloads), metrics only.
fn main() {
    let mode =
        std::env::args().nth(1).and_then(|m| ridelab_model::Mode::parse(&m)).unwrap_or(ridelab_model::Mode::None);
    let lanes = std::env::args().nth(2).is_some_and(|a| a == "lanes");
    let s = ridelab_model::presets::case1();
    let variants: Vec<_> = (0..ridelab_model::sim::ENSEMBLE_LANES)
        .map(|i| {
            let mut v = s.clone();
            v.payload.mass *= 1.0 + 0.05 * i as f64;
            v
        })
        .collect();
    let refs: Vec<_> = variants.iter().collect();
    let mut acc = 0.0;
    for _ in 0..3 {
        if lanes {
            for r in ridelab_model::sim::run_ensemble(&refs, mode, None) {
                acc += r.unwrap().metrics.cabin_acc_rms;
            }
        } else {
            acc += ridelab_model::run(&s, mode).unwrap().metrics.cabin_acc_rms;
        }
    }
    println!("{acc}");
}
