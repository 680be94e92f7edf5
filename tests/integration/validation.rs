//! Bad scenarios are refused with every failing field's path and rule.

use ridelab_model::{apply_overrides, parse_scenario, presets, validate, Scenario};

fn paths(e: &ridelab_model::ScenarioError) -> Vec<String> {
    e.errors.iter().map(|f| f.path.clone()).collect()
}

#[test]
fn all_failing_fields_are_reported_at_once_with_their_paths() {
    let mut s = Scenario::default();
    s.vehicle.chassis_mass = -1.0;
    s.sim.dt = 0.0;
    s.cylinder.bulk_modulus = f64::NAN;
    s.payload.mass = 20_000.0;
    let e = validate(&s).unwrap_err();
    let p = paths(&e);
    for want in ["vehicle.chassis_mass", "sim.dt", "cylinder.bulk_modulus", "payload.mass"] {
        assert!(p.iter().any(|x| x == want), "{want} missing from {p:?}");
    }
    let nan = e.errors.iter().find(|f| f.path == "cylinder.bulk_modulus").unwrap();
    assert!(nan.rule.contains("finite"), "{}", nan.rule);
    let neg = e.errors.iter().find(|f| f.path == "vehicle.chassis_mass").unwrap();
    assert!(neg.rule.contains("> 0"), "{}", neg.rule);
}

#[test]
fn unknown_fields_are_rejected_with_their_path() {
    let e = parse_scenario(r#"{"vehicle": {"chassis_mas": 12000}}"#).unwrap_err();
    assert_eq!(e.errors.len(), 1);
    assert!(e.errors[0].path.starts_with("vehicle"), "{:?}", e.errors);
    assert!(e.errors[0].rule.contains("chassis_mas"), "{:?}", e.errors);
    let e = parse_scenario(r#"{"sim": {"dt": "fast"}}"#).unwrap_err();
    assert_eq!(e.errors[0].path, "sim.dt");
}

#[test]
fn partial_json_takes_defaults_and_round_trips() {
    let s = parse_scenario(r#"{"road": {"speed": 3.0}}"#).unwrap();
    assert_eq!(s.road.speed, 3.0);
    assert_eq!(s.vehicle, Scenario::default().vehicle);
    let json = serde_json::to_string(&s).unwrap();
    assert_eq!(parse_scenario(&json).unwrap(), s);
}

#[test]
fn dotted_overrides_set_fields_and_reject_unknown_paths_and_nan() {
    let s = presets::case1();
    let o = |k: &str, v: &str| vec![(k.to_string(), v.to_string())];
    let t = apply_overrides(&s, &o("sim.dt", "0.0005")).unwrap();
    assert_eq!(t.sim.dt, 0.0005);
    let t = apply_overrides(&s, &o("road.front.height", "0.2")).unwrap();
    assert!(matches!(t.road.front, ridelab_model::scenario::Profile::Bump { height, .. } if height == 0.2));
    let t = apply_overrides(&s, &o("vehicle.cab_point[1]", "2.7")).unwrap();
    assert_eq!(t.vehicle.cab_point, [1.5, 2.7]);
    let e = apply_overrides(&s, &o("sim.dtt", "0.1")).unwrap_err();
    assert_eq!(e.errors[0].path, "sim.dtt");
    assert!(e.errors[0].rule.contains("unknown field"));
    let e = apply_overrides(&s, &o("sim.dt", "NaN")).unwrap_err();
    assert_eq!(e.errors[0].path, "sim.dt");
    let e = apply_overrides(&s, &o("vehicle.implement_mass", "-5")).unwrap_err();
    assert_eq!(e.errors[0].path, "vehicle.implement_mass");
    let e = apply_overrides(&s, &o("sim.output_dt", "0.0013")).unwrap_err();
    assert!(e.errors[0].rule.contains("multiple"), "{:?}", e.errors);
}

#[test]
fn a_variant_base_applies_overrides_as_apply_overrides_does() {
    // Batches and studies apply many variants' overrides to one base through its JSON built
    // once: the same scenarios, and the same errors, as one call each.
    let s = presets::case2();
    let base = ridelab_model::VariantBase::new(&s);
    let o = |k: &str, v: &str| vec![(k.to_string(), v.to_string())];
    for set in [
        o("arc.filter_gain", "3e-8"),
        o("road.front.height", "0.2"),
        vec![],
        o("sim.dtt", "1"),
        o("payload.mass", "-1"),
    ] {
        assert_eq!(base.apply(&set), apply_overrides(&s, &set), "{set:?}");
    }
    // Each variant starts from the base, not from the one before.
    let a = base.apply(&o("payload.mass", "1000")).unwrap();
    let b = base.apply(&o("arc.filter_gain", "3e-8")).unwrap();
    assert_eq!((a.payload.mass, b.payload.mass), (1000.0, s.payload.mass));
}

#[test]
fn every_preset_is_valid() {
    for p in presets::PRESETS.iter() {
        validate(&(p.build)()).unwrap_or_else(|e| panic!("preset {}: {e}", p.name));
    }
}

#[test]
fn costly_or_absurd_inputs_are_refused_before_they_run() {
    // A random road whose cost grows with count and n_max (18-59 min of CPU before the limit).
    let s = presets::driveway();
    let sets = |kv: &[(&str, &str)]| kv.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect::<Vec<_>>();
    let e = apply_overrides(
        &s,
        &sets(&[("road.front.count", "10000"), ("road.front.n_max", "1e6"), ("sim.duration", "600")]),
    )
    .unwrap_err();
    let f = e.errors.iter().find(|f| f.path == "road.front.count").expect("the road's cost is named");
    assert!(f.rule.contains("at most"), "{}", f.rule);
    assert!(apply_overrides(&s, &sets(&[("road.front.count", "2000")])).is_ok(), "an ordinary random road passes");
    // Geometry that overflows the outputs, and gains past anything a ±10 V valve can use.
    let c1 = presets::case1();
    let e =
        apply_overrides(&c1, &sets(&[("vehicle.cab_point[0]", "1e300"), ("arc.lowering_gain", "1e308")])).unwrap_err();
    let p = paths(&e);
    assert!(p.contains(&"vehicle.cab_point[0]".to_string()) && p.contains(&"arc.lowering_gain".to_string()), "{p:?}");
}

#[test]
fn a_non_finite_output_is_a_failed_run_naming_it_never_a_null_metric() {
    // Past validation (run() trusts its input), an absurd cab offset overflows the output only.
    let mut s = presets::case1();
    s.vehicle.cab_point = [1e300, 2.5];
    s.sim.duration = 0.5;
    let e = ridelab_model::run(&s, ridelab_model::Mode::None).unwrap_err();
    assert!(e.to_string().contains("cabin_acc"), "{e}");
}

#[test]
fn an_error_inside_a_road_profile_names_the_field_not_the_profile() {
    let o = |p: &str, v: &str| vec![(p.to_string(), v.to_string())];
    let e = apply_overrides(&presets::case1(), &o("road.front.height", "NaN")).unwrap_err();
    assert_eq!(paths(&e), ["road.front.height"], "{e}");
    let e = apply_overrides(&presets::driveway(), &o("road.front.count", "-3")).unwrap_err();
    assert_eq!(paths(&e), ["road.front.count"], "{e}");
    for (json, path) in [
        (r#"{"road": {"front": {"kind": "bump", "length": "long"}}}"#, "road.front.length"),
        (r#"{"road": {"front": {"kind": "bump", "height": 0.02, "wide": 1}}}"#, "road.front.wide"),
        (r#"{"road": {"front": {"kind": "bmp"}}}"#, "road.front.kind"),
        (r#"{"road": {"front": {"kind": "iso8608", "class": "Z"}}}"#, "road.front.class"),
        (r#"{"road": {"rear": {"kind": "custom", "points": [[0, 0], [1, "a"]]}}}"#, "road.rear.points[1][1]"),
    ] {
        let e = parse_scenario(json).unwrap_err();
        assert_eq!(paths(&e), [path], "{json}: {e}");
        let v: serde_json::Value = serde_json::from_str(json).unwrap();
        let e = ridelab_model::scenario_from_value(v).unwrap_err();
        assert_eq!(paths(&e), [path], "{json}: {e}");
    }
}

#[test]
fn type_errors_are_said_in_words_not_rust_type_names() {
    for (json, words) in [
        (r#"{"road": {"front": {"kind": "iso8608", "count": "many"}}}"#, "expected a whole number >= 0"),
        (r#"{"road": {"front": {"kind": "iso8608", "count": -3}}}"#, "expected a whole number >= 0"),
        (r#"{"sim": {"dt": "small"}}"#, "expected a number"),
    ] {
        let e = parse_scenario(json).unwrap_err();
        let rule = &e.errors[0].rule;
        assert!(rule.contains(words), "{json}: {rule}");
        for rust in ["u32", "u64", "f64", "i64", "usize"] {
            assert!(!rule.contains(rust), "{json}: {rule}");
        }
    }
}
