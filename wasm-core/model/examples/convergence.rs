//! The step study of docs/model.md §10.1: every preset in every mode at the default step, half
//! of it and an eighth of it; for each, the metric that moves most against the eighth (relative;
//! the final boom drift, a few hundredths of a degree, absolute in degrees).
//! `cargo run --release -p ridelab-model --example convergence [dt_s ...]` (default: 0.002 0.001)
use ridelab_model::{metrics::METRIC_NAMES, presets, Mode};

fn main() {
    let steps: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().expect("dt in seconds")).collect();
    let steps = if steps.is_empty() { vec![0.002, 0.001] } else { steps };
    let reference = steps.iter().cloned().fold(f64::INFINITY, f64::min) / 8.0;
    print!("| preset | mode |");
    for dt in &steps {
        print!(" worst at {} ms against {} ms |", dt * 1e3, reference * 1e3);
    }
    println!("\n|---|---|{}", "---|".repeat(steps.len()));
    for name in ["case1", "case2", "case1_loaded", "case2_loaded", "severe_bump", "driveway"] {
        let base = presets::preset(name).expect("preset");
        for mode in Mode::ALL {
            let at = |dt: f64| {
                let mut s = base.clone();
                s.sim.dt = dt;
                s.sim.output_dt = 0.004;
                ridelab_model::run(&s, mode).expect("run").metrics.values()
            };
            let fine = at(reference);
            print!("| {name} | {} |", mode.name());
            for &dt in &steps {
                let coarse = at(dt);
                let (mut worst, mut which) = (0.0f64, "");
                for (i, (x, y)) in coarse.iter().zip(&fine).enumerate() {
                    let e = if METRIC_NAMES[i] == "boom_angle_final_dev_deg" {
                        (x - y).abs()
                    } else if x == y {
                        0.0
                    } else {
                        (x - y).abs() / y.abs()
                    };
                    if e > worst {
                        (worst, which) = (e, METRIC_NAMES[i]);
                    }
                }
                let shown = if which == "boom_angle_final_dev_deg" {
                    format!("{worst:.4}°")
                } else {
                    format!("{:.3} %", worst * 100.0)
                };
                print!(" {shown} ({which}) |");
            }
            println!();
        }
    }
}
