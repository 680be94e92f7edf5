//! Grid search over ARC gains on a preset: `cargo run --release -p ridelab-core --example tune -- case1`.
use ridelab_core::{presets, run, scenario::FilterKind, Mode};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("case1");
    let base = presets::preset(name).expect("preset");
    let none = run(&base, Mode::None).unwrap().metrics;
    let mut rows = Vec::new();
    for filter in [FilterKind::HighPass, FilterKind::LowPass] {
        for tau in [0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5] {
            for e in 0..25 {
                let kf = 1e-10 * 10f64.powf(e as f64 / 4.0);
                for rg in [1.0, 0.5, 0.25] {
                    let mut s = base.clone();
                    s.arc.pd_enabled = false;
                    s.arc.filter = filter;
                    s.arc.filter_tau = tau;
                    s.arc.filter_gain = kf;
                    s.arc.raising_gain = rg;
                    if let Ok(r) = run(&s, Mode::Arc) {
                        let m = r.metrics;
                        let acc = 100.0 * (m.cabin_acc_rms / none.cabin_acc_rms - 1.0);
                        let pl = 100.0 * (m.pressure_load_rms / none.pressure_load_rms - 1.0);
                        rows.push((acc, pl, filter, tau, kf, rg, m.boom_angle_final_dev_deg));
                    }
                }
            }
        }
    }
    rows.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    for r in rows.iter().take(25) {
        println!("acc {:6.1}% pl {:6.1}% {:?} tau {} kf {:.2e} rg {} final {:.2}", r.0, r.1, r.2, r.3, r.4, r.5, r.6);
    }
}
