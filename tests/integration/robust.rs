//! Monte Carlo robustness (`ridelab_analysis::robust`): seeded and reproducible draws that follow
//! their distributions, a degenerate study equal to the nominal run, and on case 1 the share
//! of machines and uses where ride control helps.

use ridelab_analysis::robust::{check, draw, study, Distribution, RobustSpec, Uncertain};
use ridelab_model::{presets, Mode};

fn quick(mut s: ridelab_model::Scenario) -> ridelab_model::Scenario {
    s.sim.duration = 6.0;
    s
}

#[test]
fn draws_are_seeded_reproducible_and_follow_their_distributions() {
    let s = presets::case1();
    let list = vec![
        Uncertain { path: "tires.vertical_damping".into(), dist: Distribution::Uniform { min: 3000.0, max: 5000.0 } },
        Uncertain { path: "tires.vertical_stiffness".into(), dist: Distribution::NormalRelative { rel: 0.1 } },
        Uncertain { path: "road.front.height".into(), dist: Distribution::Integer { min: 1, max: 3 } },
    ];
    assert_eq!(draw(&s, &list, 7, 3), draw(&s, &list, 7, 3), "the same seed and sample draw the same");
    assert_ne!(draw(&s, &list, 7, 3), draw(&s, &list, 8, 3));
    assert_ne!(draw(&s, &list, 7, 3), draw(&s, &list, 7, 4));
    let n = 4000;
    let mut damp = Vec::new();
    let mut stiff = Vec::new();
    for i in 0..n {
        let d = draw(&s, &list, 1, i);
        damp.push(d[0].1.parse::<f64>().unwrap());
        stiff.push(d[1].1.parse::<f64>().unwrap());
        let k: u64 = d[2].1.parse().unwrap();
        assert!((1..=3).contains(&k));
    }
    assert!(damp.iter().all(|x| (3000.0..=5000.0).contains(x)));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!((mean(&damp) - 4000.0).abs() < 30.0, "uniform mean {}", mean(&damp));
    let k0 = s.tires.vertical_stiffness;
    let (m, sd) = {
        let m = mean(&stiff);
        (m, (stiff.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64).sqrt())
    };
    assert!((m / k0 - 1.0).abs() < 0.01, "normal mean {m} against {k0}");
    // Truncated at ±3 σ: the sd is 0.1·k0 less the 0.3 % cut off, within sampling error.
    assert!((sd / (0.1 * k0) - 1.0).abs() < 0.05, "normal sd {sd}");
    assert!(stiff.iter().all(|x| (x / k0 - 1.0).abs() <= 0.3 + 1e-12));
}

#[test]
fn a_study_without_spread_is_the_nominal_run_and_bad_specs_are_named() {
    let s = quick(presets::case1());
    let none = |path: &str| Uncertain { path: path.into(), dist: Distribution::UniformRelative { rel: 0.0 } };
    let spec = RobustSpec { samples: 3, seed: 1, uncertain: Some(vec![none("tires.vertical_damping")]), modes: None };
    let rep = study(&s, &spec, &|_, _| {}).unwrap();
    for m in Mode::ALL {
        let nominal = ridelab_model::run(&s, m).unwrap().metrics;
        let sp = &rep.metrics[&m]["cabin_acc_rms"];
        assert_eq!(
            (sp.min, sp.p50, sp.max, sp.sd),
            (nominal.cabin_acc_rms, nominal.cabin_acc_rms, nominal.cabin_acc_rms, 0.0)
        );
        assert_eq!(rep.failed[&m].0, 0);
    }
    let cab = rep.beats.iter().find(|b| b.metric == "cabin_acc_rms").unwrap();
    assert_eq!((cab.arc_vs_none, cab.prc_vs_none), (Some(1.0), Some(1.0)));
    // Refused before anything runs, naming the field.
    let bad = |u: Uncertain, samples: usize| {
        check(&s, &RobustSpec { samples, seed: 0, uncertain: Some(vec![u]), modes: None }).unwrap_err().errors[0]
            .path
            .clone()
    };
    assert_eq!(bad(none("tires.nope"), 5), "uncertain[0].path");
    assert_eq!(
        bad(Uncertain { path: "valve.flow_gain".into(), dist: Distribution::NormalRelative { rel: 1.5 } }, 5),
        "uncertain[0].rel"
    );
    assert_eq!(
        bad(Uncertain { path: "valve.flow_gain".into(), dist: Distribution::Uniform { min: 2.0, max: 1.0 } }, 5),
        "uncertain[0].max"
    );
    assert_eq!(bad(none("valve.flow_gain"), 0), "samples");
    // A draw outside what the validator accepts names the sample and the field.
    let neg =
        Uncertain { path: "tires.vertical_damping".into(), dist: Distribution::Uniform { min: -20.0, max: -10.0 } };
    let e = study(&s, &RobustSpec { samples: 2, seed: 0, uncertain: Some(vec![neg]), modes: None }, &|_, _| {})
        .unwrap_err();
    assert!(e.errors[0].path.starts_with("sample[0].tires.vertical_damping"), "{:?}", e.errors);
}

#[test]
fn on_case_1_ride_control_helps_across_the_default_uncertainty() {
    // 32 machines and uses drawn from the default uncertainty (tyres, oil, valve, speed, bump).
    let s = quick(presets::case1());
    let heard = std::sync::atomic::AtomicUsize::new(0);
    let spec = RobustSpec { samples: 32, seed: 11, uncertain: None, modes: None };
    let rep = study(&s, &spec, &|done, total| {
        assert!(done <= total);
        heard.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(heard.into_inner(), 32);
    assert_eq!(rep.uncertain.len(), 7, "the default list for a bump road");
    for m in Mode::ALL {
        let sp = &rep.metrics[&m]["cabin_acc_rms"];
        assert!(sp.min <= sp.p5 && sp.p5 <= sp.p50 && sp.p50 <= sp.p95 && sp.p95 <= sp.max, "{m:?} {sp:?}");
        assert!(sp.sd > 0.0, "the uncertainty spreads the result");
        assert_eq!(rep.failed[&m].0, 0, "{:?}", rep.failed[&m].1);
    }
    let cab = rep.beats.iter().find(|b| b.metric == "cabin_acc_rms").unwrap();
    assert!(cab.arc_vs_none.unwrap() >= 0.9, "ARC beats no control on {:?} of the samples", cab.arc_vs_none);
    assert!(cab.prc_vs_none.unwrap() >= 0.9, "PRC beats no control on {:?} of the samples", cab.prc_vs_none);
    // The report is reproducible.
    assert_eq!(rep, study(&s, &spec, &|_, _| {}).unwrap());
}

#[test]
fn percentiles_of_a_known_distribution_are_right_within_sampling_error() {
    use ridelab_analysis::robust::spread;
    // 20 000 uniform draws on [2, 6] (the crate's own draw path, a uniform parameter): the
    // p-th percentile is 2 + 4p, with a standard error of 4·√(p(1 − p)/n) ≈ 0.006 at p = 0.5.
    let s = presets::case1();
    let list =
        vec![Uncertain { path: "tires.vertical_damping".into(), dist: Distribution::Uniform { min: 2.0, max: 6.0 } }];
    let x: Vec<f64> = (0..20_000).map(|i| draw(&s, &list, 5, i)[0].1.parse().unwrap()).collect();
    let sp = spread(x).unwrap();
    for (got, p) in [(sp.p5, 0.05), (sp.p50, 0.5), (sp.p95, 0.95)] {
        let se = 4.0 * (p * (1.0 - p) / 20_000.0f64).sqrt();
        assert!((got - (2.0 + 4.0 * p)).abs() < 4.0 * se, "p{p}: {got}");
    }
    assert!((sp.mean - 4.0).abs() < 4.0 * 4.0 / (12.0f64 * 20_000.0).sqrt());
    assert!((sp.sd - 4.0 / 12f64.sqrt()).abs() < 0.02);
    // Exact on a small sample: the type-7 definition.
    let sp = spread(vec![4.0, 1.0, 3.0, 2.0, 5.0]).unwrap();
    assert_eq!((sp.min, sp.p50, sp.max), (1.0, 3.0, 5.0));
    assert!((sp.p5 - 1.2).abs() < 1e-12 && (sp.p95 - 4.8).abs() < 1e-12);
}
