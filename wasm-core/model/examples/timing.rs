//! Wall time of case-1 runs, for comparing two builds side by side on a shared machine
//! (docs/performance.md): `target/release/examples/timing [mode] [runs] [lanes]` prints the
//! best, the 10th percentile and the median of `runs` (default 150) timed runs of one mode
//! (default arc), or with `lanes` of ensembles of four case-1 variants (other filter gains;
//! `lanes-series`: keeping every series; `lanes-tuner`: the tuner's three; `lanes-payload`:
//! payloads of 0, 150, 300 and 450 kg as criterion's `case1_x4`, lanes that differ in every
//! mode, where other filter gains leave a PRC or no-control ensemble four identical lanes).
//!
//! Two builds compared in one sitting, each pinned to its own core and swapping cores every
//! round, so that the machine's load falls on both alike:
//!
//!     for i in 1 2 3 4 5 6; do c=$((i % 2));
//!       taskset -c $c  base/timing arc 150 & taskset -c $((1 - c)) new/timing arc 150 & wait; done
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mode = args.first().and_then(|m| ridelab_model::Mode::parse(m)).unwrap_or(ridelab_model::Mode::Arc);
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(150).max(1);
    // `lanes`: ensembles without series (batches); `lanes-series`: with every series;
    // `lanes-tuner`: with the tuner's (time, valve command, piston position).
    use ridelab_model::series::Columns;
    let lanes = args.get(2).is_some_and(|a| a.starts_with("lanes"));
    let series = match args.get(2).map(String::as_str) {
        Some("lanes-series") => Columns::ALL,
        Some("lanes-tuner") => Columns::named(&["t", "valve_cmd", "cylinder_position"]).expect("series of the table"),
        _ => Columns::NONE,
    };
    let s = ridelab_model::presets::case1();
    let payloads = args.get(2).is_some_and(|a| a == "lanes-payload");
    let variants: Vec<_> = (0..ridelab_model::sim::ENSEMBLE_LANES)
        .map(|i| {
            let mut v = s.clone();
            if payloads {
                v.payload.mass = 150.0 * i as f64;
            } else {
                v.arc.filter_gain *= 1.0 + 0.1 * i as f64;
            }
            v
        })
        .collect();
    let refs: Vec<_> = variants.iter().collect();
    let mut times_ms = Vec::with_capacity(n);
    let mut acc = 0.0;
    for _ in 0..n {
        let t0 = Instant::now();
        if lanes {
            for r in ridelab_model::sim::run_ensemble_with(&refs, mode, series, None) {
                acc += r.expect("the ensemble runs").metrics.cabin_acc_rms;
            }
        } else {
            acc += ridelab_model::run(&s, mode).expect("case 1 runs").metrics.cabin_acc_rms;
        }
        times_ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    times_ms.sort_by(f64::total_cmp);
    let what = if lanes { "ensemble of four" } else { "run" };
    println!(
        "{} {what}: best {:.3} ms, p10 {:.3} ms, median {:.3} ms (checksum {acc:.6})",
        mode.name(),
        times_ms[0],
        times_ms[n / 10],
        times_ms[n / 2]
    );
}
