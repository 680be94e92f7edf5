//! Measured runs and calibration: "measured" runs generated from known parameters plus noise,
//! then fitted from other start values; the fit must recover the parameters within the
//! uncertainty it reports.

use ridelab_analysis::calibrate::{
    calibrate, calibrate_cancellable, scenario_for, Calibration, CalibrationError, CalibrationRun, Parameter,
};
use ridelab_model::measured::Measured;
use ridelab_model::{apply_overrides, presets, run, Mode};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Deterministic standard normal draws (Box–Muller over a 64-bit LCG): the test's own noise.
fn normals(seed: u64, n: usize) -> Vec<f64> {
    let mut state = seed;
    let mut uniform = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n).map(|_| (-2.0 * uniform().ln()).sqrt() * (2.0 * std::f64::consts::PI * uniform()).cos()).collect()
}

/// A measured CSV of a run with known overrides: cab acceleration and p_A with white noise of
/// `noise` times each signal's spread.
fn measured_csv(sets: &[(&str, f64)], speed: f64, noise: f64, seed: u64) -> String {
    let mut s = presets::case1();
    s.road.speed = speed;
    s.sim.duration = 6.0;
    let sets: Vec<(String, String)> = sets.iter().map(|(p, v)| (p.to_string(), v.to_string())).collect();
    let s = apply_overrides(&s, &sets).unwrap();
    let r = run(&s, Mode::None).unwrap().series;
    let spread = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (sa, sp) = (spread(&r.cabin_acc), spread(&r.p_a));
    let (na, np) = (normals(seed, r.t.len()), normals(seed + 1, r.t.len()));
    let mut csv = String::from("t,cabin_acc,p_a,speed\n");
    for i in 0..r.t.len() {
        csv += &format!(
            "{},{},{},{}\n",
            r.t[i],
            r.cabin_acc[i] + noise * sa * na[i],
            r.p_a[i] + noise * sp * np[i],
            speed
        );
    }
    csv
}

#[test]
fn calibration_recovers_known_parameters_within_their_reported_uncertainty() {
    let truth = [("tires.vertical_damping", 5200.0), ("vehicle.chassis_inertia", 36_000.0)];
    // Two measured runs at two speeds, as a test campaign would record them.
    let runs: Vec<CalibrationRun> = [(7.0 / 3.6, 11), (9.0 / 3.6, 23)]
        .iter()
        .map(|&(v, seed)| {
            let measured = Measured::from_csv(&measured_csv(&truth, v, 0.05, seed)).unwrap();
            let mut base = presets::case1();
            base.sim.duration = 6.0;
            CalibrationRun { scenario: scenario_for(&base, &measured), measured }
        })
        .collect();
    assert_eq!(runs[1].scenario.road.speed, 9.0 / 3.6, "the speed column sets the run's speed");
    let spec = Calibration {
        mode: Mode::None,
        parameters: vec![
            Parameter { path: "tires.vertical_damping".into(), min: 1000.0, max: 15_000.0, start: None },
            Parameter { path: "vehicle.chassis_inertia".into(), min: 25_000.0, max: 45_000.0, start: None },
        ],
        signals: None,
        max_evaluations: 100,
    };
    let seen = AtomicUsize::new(0);
    let result = calibrate(&runs, &spec, &|p| {
        seen.fetch_add(1, Ordering::Relaxed);
        assert!(p.cost.is_finite());
    })
    .unwrap();
    eprintln!("{}", serde_json::to_string(&result.estimates).unwrap());
    assert!(seen.load(Ordering::Relaxed) > 2, "progress is reported");
    assert!(result.converged, "{}", result.termination);
    assert!(result.evaluations <= spec.max_evaluations + 2 * (spec.parameters.len() + 1));
    assert!(result.cost_final < 0.2 * result.cost_start, "{} -> {}", result.cost_start, result.cost_final);
    for (est, (path, want)) in result.estimates.iter().zip(truth) {
        assert_eq!(est.path, path);
        let se = est.std_error.expect("determined");
        assert!(!est.at_bound);
        assert!(se > 0.0 && se < 0.05 * want, "{path}: standard error {se}");
        assert!((est.value - want).abs() <= 3.0 * se, "{path}: {} ± {se}, truth {want}", est.value);
    }
    // The starts were the defaults, away from the truth.
    assert_eq!(result.estimates[0].start, 4000.0);
    assert_eq!(result.estimates[1].start, 40_000.0);
    // The correlation matrix is symmetric with a unit diagonal.
    let c = &result.correlations;
    assert!((c[0][0].unwrap() - 1.0).abs() < 1e-9 && (c[0][1].unwrap() - c[1][0].unwrap()).abs() < 1e-9);
    // After the fit, the residual is the noise: about 5 % of each signal's spread.
    for fit in &result.runs {
        for (b, a) in fit.before.iter().zip(&fit.after) {
            let (nb, na) = (b.normalized_rms_error.unwrap(), a.normalized_rms_error.unwrap());
            assert!(na < nb, "{}: {nb} -> {na}", a.signal);
            assert!((0.04..0.07).contains(&na), "{}: {na}", a.signal);
            assert!(a.correlation.unwrap() > 0.99);
        }
    }
}

#[test]
fn a_calibration_names_what_is_wrong_with_its_spec() {
    let measured = Measured::from_csv("t,cabin_acc\n0,0\n0.1,1\n0.2,0\n").unwrap();
    let runs = vec![CalibrationRun { scenario: presets::case1(), measured }];
    let spec = |path: &str, min: f64, max: f64| Calibration {
        mode: Mode::None,
        parameters: vec![Parameter { path: path.into(), min, max, start: None }],
        signals: None,
        max_evaluations: 10,
    };
    let msg = |s: Calibration| calibrate(&runs, &s, &|_| {}).unwrap_err().to_string();
    assert!(msg(spec("tires.nope", 0.0, 1.0)).contains("parameters[0].path"));
    assert!(msg(spec("road.front", 0.0, 1.0)).contains("not a numeric scenario field"));
    assert!(msg(spec("tires.vertical_damping", 5.0, 1.0)).contains("parameters[0].max"));
}

/// One measured run (6 s, c_ty = 7 000 N·s/m, 2 % noise) and a fit of c_ty on the cab
/// acceleration with `max_evaluations`.
fn one_run_damping_fit(max_evaluations: usize) -> (Vec<CalibrationRun>, Calibration) {
    let truth = [("tires.vertical_damping", 7000.0)];
    let measured = Measured::from_csv(&measured_csv(&truth, 7.0 / 3.6, 0.02, 5)).unwrap();
    let mut base = presets::case1();
    base.sim.duration = 6.0;
    let runs = vec![CalibrationRun { scenario: scenario_for(&base, &measured), measured }];
    let spec = Calibration {
        mode: Mode::None,
        parameters: vec![Parameter { path: "tires.vertical_damping".into(), min: 1000.0, max: 15_000.0, start: None }],
        signals: Some(vec!["cabin_acc".into()]),
        max_evaluations,
    };
    (runs, spec)
}

#[test]
fn a_calibration_stops_at_its_evaluation_budget_and_says_so() {
    let (runs, spec) = one_run_damping_fit(3);
    let r = calibrate(&runs, &spec, &|_| {}).unwrap();
    assert!(!r.converged && r.termination.contains("budget"), "{}", r.termination);
    assert!(r.evaluations <= 3 + 2, "{} evaluations", r.evaluations);
    assert!(r.cost_final.is_finite());
}

#[test]
fn a_cancelled_calibration_stops_soon_and_an_uncancelled_one_is_unchanged() {
    let (runs, spec) = one_run_damping_fit(40);
    // The flag is set from the progress callback at the third evaluation: the fit must stop
    // with Cancelled within the next few evaluations (the step and one Jacobian column in
    // flight), not run on to its budget.
    let flag = AtomicBool::new(false);
    let heard = AtomicUsize::new(0);
    let err = calibrate_cancellable(
        &runs,
        &spec,
        &|p| {
            heard.store(p.evaluations, Ordering::Relaxed);
            if p.evaluations >= 3 {
                flag.store(true, Ordering::Relaxed);
            }
        },
        Some(&flag),
    )
    .unwrap_err();
    match err {
        CalibrationError::Cancelled { evaluations } => assert!((3..=5).contains(&evaluations), "{evaluations}"),
        other => panic!("expected Cancelled, got {other}"),
    }
    assert!(heard.load(Ordering::Relaxed) <= 5);
    // An unset flag changes nothing.
    let spec = Calibration { max_evaluations: 6, ..spec };
    let free = calibrate_cancellable(&runs, &spec, &|_| {}, Some(&AtomicBool::new(false))).unwrap();
    assert_eq!(free, calibrate(&runs, &spec, &|_| {}).unwrap());
}
