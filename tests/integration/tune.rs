//! The auto-tuner (`ridelab_tune`, wasm-core/tune): its optimiser on functions with known optima, a
//! reproducible tuning of case 1 whose front improves on the presets' gains, constraint
//! handling, cancellation, and specs refused with the field named.

use ridelab_model::presets;
use ridelab_tune::{dominates, minimise, prepare, prepare_with, tune, Aggregate, Free, Objective, TuneError, TuneSpec};
use std::sync::atomic::{AtomicBool, Ordering};

fn free(path: &str) -> Free {
    Free { path: path.into(), min: None, max: None }
}

fn objective(metric: &str) -> Objective {
    Objective { metric: metric.into(), aggregate: Aggregate::Mean }
}

fn spec(tunables: &[&str], objectives: &[&str], max_evaluations: usize, seed: u64) -> TuneSpec {
    let mut s: TuneSpec = serde_json::from_value(serde_json::json!({"tunables": []})).unwrap();
    s.tunables = tunables.iter().map(|p| free(p)).collect();
    s.objectives = objectives.iter().map(|m| objective(m)).collect();
    s.max_evaluations = max_evaluations;
    s.seed = seed;
    s
}

fn case1(duration: f64) -> Vec<(String, ridelab_model::Scenario)> {
    let mut s = presets::case1();
    s.sim.duration = duration;
    vec![("case1".into(), s)]
}

#[test]
fn the_optimiser_finds_the_minimum_of_rosenbrocks_function() {
    // Rosenbrock's valley on x = 4z − 2 ∈ [−2, 2]²: the minimum 0 at x = (1, 1), z = (0.75, 0.75).
    let f = |z: &[f64]| {
        let (x, y) = (4.0 * z[0] - 2.0, 4.0 * z[1] - 2.0);
        (1.0 - x).powi(2) + 100.0 * (y - x * x).powi(2)
    };
    let (z, value) = minimise(f, &[0.2, 0.2], 8, 4000, 3);
    assert!(value < 1e-8, "f = {value:e} at {z:?}");
    assert!((z[0] - 0.75).abs() < 1e-4 && (z[1] - 0.75).abs() < 1e-4, "{z:?}");
}

#[test]
fn the_optimiser_solves_a_small_linear_least_squares_problem() {
    // min ‖A x − b‖² with x = 10 z − 5: the solution is A⁻¹ b, inside the box.
    let a = nalgebra::Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, -1.0, 0.5, -1.0, 2.0);
    let x_star = nalgebra::Vector3::new(1.5, -2.0, 0.7);
    let b = a * x_star;
    let f = |z: &[f64]| {
        let x = nalgebra::Vector3::new(10.0 * z[0] - 5.0, 10.0 * z[1] - 5.0, 10.0 * z[2] - 5.0);
        (a * x - b).norm_squared()
    };
    let (z, value) = minimise(f, &[0.5, 0.5, 0.5], 10, 3000, 1);
    let x = nalgebra::Vector3::new(10.0 * z[0] - 5.0, 10.0 * z[1] - 5.0, 10.0 * z[2] - 5.0);
    assert!(value < 1e-10, "residual {value:e}");
    approx::assert_abs_diff_eq!(x, x_star, epsilon = 1e-5);
}

#[test]
fn a_tuning_is_reproducible_and_its_front_improves_on_the_presets_gains() {
    // The filter's four gains on case 1 (6 s: the bump and its decay), against comfort and
    // load pressure. The reference is the preset's own tuned controller.
    let spec = spec(
        &["arc.filter_gain", "arc.filter_tau", "arc.lowering_gain", "arc.raising_gain"],
        &["iso_aw", "pressure_load_rms"],
        97,
        5,
    );
    let mut spec = spec;
    spec.divisions = Some(1);
    let problem = prepare_with(case1(6.0), &spec).unwrap();
    assert_eq!(problem.directions(), 2);
    let heard = std::sync::Mutex::new(Vec::new());
    let r = tune(&problem, &|p| heard.lock().unwrap().push((p.evaluations, p.front.len())), None).unwrap();
    assert!(r.evaluations <= 97, "{} evaluations", r.evaluations);
    let heard = heard.into_inner().unwrap();
    assert!(heard.len() >= 4, "progress after every generation: {heard:?}");
    assert!(heard.windows(2).all(|w| w[0].0 < w[1].0), "evaluations only grow: {heard:?}");
    assert!(r.reference.feasible, "{:?}", r.reference.violations);
    assert!(!r.front.is_empty());
    // The front is feasible and non-dominated, and within the free parameters' box.
    for p in &r.front {
        assert!(p.feasible);
        for (t, v) in r.tunables.iter().zip(&p.values) {
            assert!(*v >= t.min && *v <= t.max, "{} = {v}", t.path);
        }
        let f: Vec<f64> = p.objectives.iter().map(|x| x.unwrap()).collect();
        for q in &r.front {
            let g: Vec<f64> = q.objectives.iter().map(|x| x.unwrap()).collect();
            assert!(!dominates(&g, &f), "{g:?} dominates {f:?}");
        }
    }
    // The reference is on the front or dominated by a point of it.
    let reference: Vec<f64> = r.reference.objectives.iter().map(|x| x.unwrap()).collect();
    assert!(r.front.iter().any(|p| {
        let f: Vec<f64> = p.objectives.iter().map(|x| x.unwrap()).collect();
        f == reference || dominates(&f, &reference)
    }));
    // Comfort alone: the best a_w beats the preset's.
    let best = r.best(0).unwrap().objectives[0].unwrap();
    assert!(best < reference[0], "best a_w change {best:.2} % vs the preset's {:.2} %", reference[0]);
    // The same seed gives the same tuning, on one thread as on many.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let again = pool.install(|| tune(&problem, &|_| {}, None).unwrap());
    assert_eq!(serde_json::to_string(&r).unwrap(), serde_json::to_string(&again).unwrap());
}

#[test]
fn constraints_keep_a_limit_cycling_candidate_off_the_front() {
    // Only the filter gain is free, over a range reaching well past the stability limit
    // (critical K_f ≈ 3.2e-7 on case 1, docs/results.md): comfort alone would pick a gain that
    // saturates the valve, so every front point must be one that does not.
    let mut spec = spec(&["arc.filter_gain"], &["cabin_acc_rms"], 41, 2);
    spec.tunables[0].min = Some(1e-8);
    spec.tunables[0].max = Some(1e-5);
    let problem = prepare_with(case1(6.0), &spec).unwrap();
    let r = tune(&problem, &|_| {}, None).unwrap();
    let best = r.best(0).unwrap();
    assert!(best.values[0] < 1e-6, "K_f = {:e}", best.values[0]);
    let s = problem.scenario(0, &[r.tunables[0].coordinate(best.values[0])]);
    let run = ridelab_model::run(&s, ridelab_model::Mode::Arc).unwrap();
    let w = ridelab_analysis::diagnose::warnings(&s, ridelab_model::Mode::Arc, &run.metrics, &run.series);
    assert!(w.iter().all(|w| w.kind != "limit_cycle"), "{w:?}");
    assert!(r.feasible < r.evaluations, "the search met candidates past the stability limit");
}

#[test]
fn a_cancelled_tuning_stops_within_a_second() {
    let spec = spec(&["arc.filter_gain", "arc.filter_tau"], &["iso_aw", "pressure_load_rms"], 100_000, 1);
    let problem = prepare_with(case1(10.0), &spec).unwrap();
    let cancel = AtomicBool::new(false);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::scope(|scope| {
        let handle = scope.spawn(|| {
            let r = tune(
                &problem,
                &|p| {
                    let _ = tx.send(p.evaluations);
                },
                Some(&cancel),
            );
            (r, std::time::Instant::now())
        });
        // Cancel once the search is under way (after its first generation).
        rx.recv_timeout(std::time::Duration::from_secs(30)).expect("a first generation");
        let asked = std::time::Instant::now();
        cancel.store(true, Ordering::Relaxed);
        let (r, ended) = handle.join().unwrap();
        assert!(matches!(r, Err(TuneError::Cancelled { .. })), "{r:?}");
        let took = ended.duration_since(asked);
        assert!(took < std::time::Duration::from_secs(1), "stopped {took:?} after the cancel");
    });
}

#[test]
fn bad_tuning_specs_are_refused_naming_the_field() {
    let refused = |spec: TuneSpec| -> Vec<String> {
        match prepare_with(case1(2.0), &spec) {
            Err(TuneError::Invalid(e)) => e.errors.into_iter().map(|f| f.path).collect(),
            other => panic!("expected a refusal, got {:?}", other.map(|_| ())),
        }
    };
    assert_eq!(refused(spec(&["arc.nope"], &["iso_aw"], 100, 0)), ["tunables[0].path"]);
    assert_eq!(refused(spec(&["road.speed"], &["iso_aw"], 100, 0)), ["tunables[0].path"], "a scenario tunable");
    assert_eq!(refused(spec(&["arc.filter_gain"], &["nope"], 100, 0)), ["objectives[0].metric"]);
    assert_eq!(refused(spec(&["arc.filter_gain"], &["iso_aw"], 3, 0)), ["max_evaluations"]);
    let mut s = spec(&["arc.filter_gain"], &["iso_aw"], 100, 0);
    s.tunables[0].min = Some(-1.0);
    assert_eq!(refused(s), ["tunables[0].min"]);
    let mut s = spec(&["arc.filter_tau", "arc.kp"], &["iso_aw"], 100, 0);
    s.tunables[0].max = Some(1e-4);
    assert_eq!(refused(s), ["tunables[0].max"]);
    // Kp with the PD loop off: named, with the reason.
    let mut s = presets::case1();
    s.arc.pd_enabled = false;
    let e = prepare_with(vec![("x".into(), s)], &spec(&["arc.filter_gain", "arc.kp"], &["iso_aw"], 100, 0));
    let Err(TuneError::Invalid(e)) = e else { panic!("refused") };
    assert_eq!(e.errors[0].path, "tunables[1].path");
    assert!(e.errors[0].rule.contains("pd_enabled"), "{}", e.errors[0].rule);
    // A varied parameter that is not a field.
    let mut s = spec(&["arc.filter_gain"], &["iso_aw"], 100, 0);
    s.vary = vec![ridelab_tune::Vary { path: "payload.nope".into(), values: vec![1.0] }];
    assert_eq!(refused(s), ["vary[0]"]);
    // A free parameter cannot also vary.
    let mut s = spec(&["arc.filter_gain"], &["iso_aw"], 100, 0);
    s.vary = vec![ridelab_tune::Vary { path: "arc.filter_gain".into(), values: vec![1e-7] }];
    assert_eq!(refused(s), ["vary[0].path"]);
}

#[test]
fn a_set_member_names_its_errors_and_its_label() {
    let mut s: TuneSpec = serde_json::from_value(serde_json::json!({
        "scenarios": [{"preset": "case2", "set": {"payload.mass": 1000}}, {"preset": "nope"}],
        "tunables": [{"path": "arc.filter_gain"}],
    }))
    .unwrap();
    let Err(TuneError::Invalid(e)) = prepare(&s) else { panic!("refused") };
    assert_eq!(e.errors[0].path, "scenarios[1].preset");
    s.scenarios[1] = serde_json::from_value(serde_json::json!({"scenario": {"sim": {"dt": -1}}})).unwrap();
    let Err(TuneError::Invalid(e)) = prepare(&s) else { panic!("refused") };
    assert_eq!(e.errors[0].path, "scenarios[1].scenario.sim.dt");
    s.scenarios.pop();
    s.scenarios[0].set.insert("sim.duration".into(), serde_json::json!(1.0));
    let p = prepare(&s).unwrap();
    assert_eq!(p.members(), ["case2 payload.mass=1000 sim.duration=1.0"]);
}

#[test]
fn a_scenario_set_is_the_product_of_its_bases_and_variations() {
    let mut s = spec(&["arc.filter_gain"], &["iso_aw"], 100, 0);
    s.objectives[0].aggregate = Aggregate::Worst;
    s.vary = vec![ridelab_tune::Vary { path: "payload.mass".into(), values: vec![0.0, 2000.0, 4000.0] }];
    s.monte_carlo = Some(ridelab_tune::MonteCarloSet { samples: 2, seed: 4, uncertain: None });
    let mut bases = case1(2.0);
    let mut b2 = presets::case2();
    b2.sim.duration = 2.0;
    bases.push(("case2".into(), b2));
    let p = prepare_with(bases, &s).unwrap();
    let members = p.members();
    assert_eq!(members.len(), 2 * 3 * 2, "{members:?}");
    assert!(members[0].starts_with("case1 payload.mass=0 #0"), "{members:?}");
    assert!(members[11].starts_with("case2 payload.mass=4000 #1"), "{members:?}");
    assert_eq!(p.work_seconds(), 12.0 * 2.0 * 100.0);
}

#[test]
fn a_tuning_split_into_islands_keeps_each_directions_seeds_and_merges_their_fronts() {
    let mut sp = spec(&["arc.filter_gain", "arc.lowering_gain"], &["iso_aw", "pressure_load_rms"], 37, 3);
    sp.divisions = Some(2);
    sp.restarts = Some(1);
    let problem = || prepare_with(case1(2.0), &sp).unwrap();
    let whole = tune(&problem(), &|_| {}, None).unwrap();
    assert_eq!(whole.directions, 3);
    // All directions in one island: the tuning itself.
    let all = problem().split(&[0, 1, 2]).unwrap();
    assert_eq!(ridelab_tune::merge(vec![tune(&all, &|_| {}, None).unwrap()]).unwrap(), whole);
    // One island per direction: each with a third of the budget, merged into one front.
    let parts: Vec<_> = (0..3).map(|k| tune(&problem().split(&[k]).unwrap(), &|_| {}, None).unwrap()).collect();
    assert!(parts.iter().all(|p| p.evaluations <= 1 + 12 && p.directions == 1));
    assert!(parts[1].termination[0].starts_with("scalarisation 2 "), "{:?}", parts[1].termination);
    let merged = ridelab_tune::merge(parts.clone()).unwrap();
    assert_eq!(merged.evaluations, parts.iter().map(|p| p.evaluations).sum::<usize>());
    assert!(!merged.front.is_empty() && merged.front.iter().all(|p| p.feasible));
    let obj = |p: &ridelab_tune::Point| p.objectives.iter().map(|x| x.unwrap()).collect::<Vec<_>>();
    for a in &merged.front {
        assert!(!merged.front.iter().any(|b| dominates(&obj(b), &obj(a))), "the merged front is non-dominated");
        assert!(parts.iter().any(|p| p.front.contains(a)), "every point comes from an island's front");
    }
    // Bad splits name the field.
    for bad in [&[][..], &[3], &[1, 1]] {
        match problem().split(bad) {
            Err(TuneError::Invalid(e)) => assert_eq!(e.errors[0].path, "directions"),
            _ => panic!("{bad:?} accepted"),
        }
    }
    let mut other = sp.clone();
    other.seed = 4;
    let foreign = tune(&prepare_with(case1(2.0), &other).unwrap().split(&[0]).unwrap(), &|_| {}, None).unwrap();
    assert!(ridelab_tune::merge(vec![merged, foreign]).is_err(), "islands of different tunings do not merge");
}

#[test]
fn the_default_objectives_trade_off_where_comfort_and_load_pressure_agree() {
    // docs/model.md §19.1: with the pressure filter's gains free (the browser's default) under
    // the 6 dB margin, a_w and p_L fall together (one best point); a_w against the valve's
    // effort, the default objectives, make a front.
    let front = |objectives: &[&str]| {
        let mut s =
            spec(&["arc.filter_gain", "arc.filter_tau", "arc.lowering_gain", "arc.raising_gain"], objectives, 120, 1);
        s.constraints = serde_json::from_value(serde_json::json!({"gain_margin": true})).unwrap();
        let problem = prepare_with(case1(6.0), &s).unwrap();
        let r = tune(&problem, &|_| {}, None).unwrap();
        // The count made is the plan's (whole generations), within the count asked.
        assert_eq!(
            (r.evaluations, r.planned, r.max_evaluations),
            (problem.planned_evaluations(), problem.planned_evaluations(), 120)
        );
        assert!(r.planned <= 120 && r.planned > 120 - r.population * r.directions, "{} planned", r.planned);
        r.front.len()
    };
    assert_eq!(front(&["iso_aw", "pressure_load_rms"]), 1, "comfort and load pressure agree");
    assert_eq!(ridelab_model::metrics::DEFAULT_OBJECTIVES, ["iso_aw", "valve_cmd_rms"]);
    let n = front(&ridelab_model::metrics::DEFAULT_OBJECTIVES);
    assert!(n > 1, "the defaults trade off: {n} front points");
}
