//! Random search over the complete ARC's gains on a preset, to choose the presets' controller
//! defaults (controller gains only; the physics stays at its defaults):
//! `cargo run --release -p ridelab-core --example tune -- case1 [samples] [wn]`.
//! Objective: cabin_acc_rms change + w·pressure_load_rms change vs. no control, with |boom_angle_final_dev_deg| ≤ 0.4 and
//! a stable run; prints the best candidates.
use rand::{Rng, SeedableRng};
use ridelab_core::{presets, run, Mode};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("case1");
    let samples: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let mut base = presets::preset(name).expect("preset");
    if let Some(wn) = args.get(2).and_then(|s| s.parse::<f64>().ok()) {
        base.valve.natural_frequency = wn;
    }
    let pd = !args.iter().any(|a| a == "--no-pd");
    if let Some(m) = std::env::var("RIDELAB_TUNE_PAYLOAD").ok().and_then(|v| v.parse::<f64>().ok()) {
        base.payload.mass = m;
    }
    let none = run(&base, Mode::None).unwrap().metrics;
    // RIDELAB_TUNE_T fixes the PD gate's period T (the long-T variant of docs/results.md).
    let fixed_t: Option<f64> = std::env::var("RIDELAB_TUNE_T").ok().and_then(|v| v.parse().ok());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let logu =
        |rng: &mut rand_chacha::ChaCha8Rng, lo: f64, hi: f64| (lo.ln() + rng.random::<f64>() * (hi / lo).ln()).exp();
    // RIDELAB_TUNE_WIDE=1 widens the box past the edges the default search ends on (τ down to
    // 0.5 ms, raising gain down to 0.01, the lowering gain free in 0.3-3).
    let wide = std::env::var("RIDELAB_TUNE_WIDE").is_ok_and(|v| v == "1");
    let cands: Vec<_> = (0..samples)
        .map(|_| {
            let mut s = base.clone();
            s.arc.pd_enabled = pd;
            s.arc.filter_tau = logu(&mut rng, if wide { 0.0005 } else { 0.002 }, 0.2);
            s.arc.filter_gain = logu(&mut rng, 1e-8, 1e-6);
            s.arc.lowering_gain = if wide { logu(&mut rng, 0.3, 3.0) } else { 1.0 };
            s.arc.raising_gain = logu(&mut rng, if wide { 0.01 } else { 0.1 }, 1.0);
            s.arc.kp = logu(&mut rng, 5.0, 500.0);
            s.arc.kd = logu(&mut rng, 0.1, 50.0);
            s.arc.period = fixed_t.unwrap_or_else(|| logu(&mut rng, 0.05, 2.0));
            s.arc.threshold = logu(&mut rng, 0.05, 5.0);
            s
        })
        .collect();
    let chunks: Vec<Vec<_>> = cands.chunks(cands.len().div_ceil(2)).map(|c| c.to_vec()).collect();
    let handles: Vec<_> = chunks
        .into_iter()
        .map(|chunk| {
            let none = none.clone();
            std::thread::spawn(move || {
                chunk
                    .into_iter()
                    .filter_map(|s| {
                        let m = run(&s, Mode::Arc).ok()?.metrics;
                        let acc = 100.0 * (m.cabin_acc_rms / none.cabin_acc_rms - 1.0);
                        let pl = 100.0 * (m.pressure_load_rms / none.pressure_load_rms - 1.0);
                        Some((acc, pl, m.boom_angle_final_dev_deg, m.boom_angle_max_dev_deg, s.arc))
                    })
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    let mut rows: Vec<_> = handles.into_iter().flat_map(|h| h.join().unwrap()).collect();
    rows.retain(|r| r.2.abs() <= 0.4 || !pd);
    // Rank by cabin_acc change + w·pressure_load change (w from RIDELAB_TUNE_W, default 0.5).
    let w: f64 = std::env::var("RIDELAB_TUNE_W").ok().and_then(|v| v.parse().ok()).unwrap_or(0.5);
    rows.sort_by(|a, b| (a.0 + w * a.1).partial_cmp(&(b.0 + w * b.1)).unwrap());
    for (acc, pl, fin, maxd, a) in rows.iter().take(12) {
        println!(
            "acc {acc:6.1}% pl {pl:6.1}% final {fin:5.2} max {maxd:5.2} | tau {:.4} kf {:.3e} lg {:.3} rg {:.3} kp {:.1} kd {:.2} T {:.3} X {:.3}",
            a.filter_tau, a.filter_gain, a.lowering_gain, a.raising_gain, a.kp, a.kd, a.period, a.threshold
        );
    }
}
