//! wasm-core inside WASM (wasm-bindgen-test, run by `cargo xtask test`): the case-1 runs
//! agree with the native reference (tests/golden/case1.json, checked natively by the
//! integration tests) within 1e-9 relative.
#![cfg(target_arch = "wasm32")]

use ridelab_core::{presets, Mode};
use wasm_bindgen_test::*;

fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-12)
}

#[wasm_bindgen_test]
fn case1_in_wasm_matches_the_native_reference() {
    let golden: serde_json::Value = serde_json::from_str(include_str!("golden/case1.json")).unwrap();
    assert_eq!(golden["model_version"], ridelab_core::MODEL_VERSION, "golden file is stale");
    let s = presets::case1();
    for mode in Mode::ALL {
        let r = ridelab_core::run(&s, mode).unwrap();
        let g = &golden["results"][mode.name()];
        let m = serde_json::to_value(&r.metrics).unwrap();
        for (k, v) in g["metrics"].as_object().unwrap() {
            let (want, got) = (v.as_f64().unwrap(), m[k].as_f64().unwrap());
            assert!(close(want, got), "{mode:?} {k}: wasm {got} vs native {want}");
        }
        let pick = |v: &Vec<f64>| v.iter().step_by(100).copied().collect::<Vec<_>>();
        for (name, series) in [
            ("cabin_acc", pick(&r.series.cabin_acc)),
            ("pressure_load", pick(&r.series.pressure_load)),
            ("boom_angle", pick(&r.series.boom_angle)),
            ("valve_cmd", pick(&r.series.valve_cmd)),
        ] {
            let want = g["samples"][name].as_array().unwrap();
            assert_eq!(want.len(), series.len());
            for (w, got) in want.iter().zip(&series) {
                // Samples near zero compare against the series' scale.
                let scale = want.iter().fold(0.0f64, |m, x| m.max(x.as_f64().unwrap().abs()));
                let w = w.as_f64().unwrap();
                assert!((w - got).abs() <= 1e-9 * scale.max(1e-12), "{mode:?} {name}: wasm {got} vs native {w}");
            }
        }
    }
}

#[wasm_bindgen_test]
fn the_binding_runs_a_report_and_names_bad_fields() {
    let json = serde_json::to_string(&presets::case2()).unwrap();
    let out = ridelab_core::wasm::run_report(&json, "none,arc", false, 1).map_err(|_| ()).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["results"]["arc"]["metrics"]["cabin_acc_rms"].is_number());
    assert!(ridelab_core::wasm::run_report(r#"{"sim": {"dt": -1}}"#, "none", false, 1).is_err());
}
