//! The native reference that the wasm32 build is checked against, and the guard that makes
//! MODEL_VERSION change whenever results change. Regenerate with
//! `RIDELAB_BLESS=1 cargo test -p ridelab-tests --test integration golden` after bumping
//! MODEL_VERSION.

use ridelab_model::{presets, Mode};

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../wasm-core/model/tests/golden/case1.json");

fn current() -> serde_json::Value {
    let s = presets::case1();
    let mut results = serde_json::Map::new();
    for mode in Mode::ALL {
        let r = ridelab_model::run(&s, mode).unwrap();
        // Every 100th output sample of a few series.
        let pick = |v: &Vec<f64>| v.iter().step_by(100).copied().collect::<Vec<_>>();
        results.insert(
            mode.name().into(),
            serde_json::json!({
                "metrics": r.metrics,
                "samples": {
                    "cabin_acc": pick(&r.series.cabin_acc),
                    "pressure_load": pick(&r.series.pressure_load),
                    "boom_angle": pick(&r.series.boom_angle),
                    "valve_cmd": pick(&r.series.valve_cmd),
                }
            }),
        );
    }
    serde_json::json!({ "model_version": ridelab_model::MODEL_VERSION, "preset": "case1", "results": results })
}

#[test]
fn golden_reference_is_current_for_this_model_version() {
    let now = current();
    if std::env::var("RIDELAB_BLESS").is_ok() {
        std::fs::write(GOLDEN, serde_json::to_string_pretty(&now).unwrap() + "\n").unwrap();
        return;
    }
    let text = std::fs::read_to_string(GOLDEN).expect("golden file missing: run with RIDELAB_BLESS=1");
    let golden: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        golden["model_version"], now["model_version"],
        "MODEL_VERSION changed: regenerate the golden file (RIDELAB_BLESS=1)"
    );
    let same = crate::golden::close(&golden["results"], &now["results"], 1e-12);
    assert!(
        same,
        "results changed but MODEL_VERSION did not: bump it in wasm-core/model/src/lib.rs, then RIDELAB_BLESS=1"
    );
}

/// Numbers equal within a relative tolerance, structure identical.
pub fn close(a: &serde_json::Value, b: &serde_json::Value, tol: f64) -> bool {
    use serde_json::Value::*;
    match (a, b) {
        (Number(x), Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            x == y || (x - y).abs() <= tol * x.abs().max(y.abs()).max(1e-300)
        }
        (Array(x), Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(p, q)| close(p, q, tol)),
        (Object(x), Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| close(v, w, tol)))
        }
        _ => a == b,
    }
}

/// Every preset (at most 12 s) in every mode, bit for bit (`ridelab_model::golden`). Exact,
/// unlike the tolerance above: a refactoring of the model's code (the ensemble lanes' generic
/// plant, say) must not move a single bit. First generated at commit f99570d, before the plant
/// became generic; regenerated under each new MODEL_VERSION.
const BITS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../wasm-core/model/tests/golden/bits.txt");

fn bits() -> String {
    ridelab_model::golden::signature(false)
}

#[test]
fn every_preset_gives_the_committed_bits_for_this_model_version() {
    let now = bits();
    if std::env::var("RIDELAB_BLESS").is_ok() {
        std::fs::write(BITS, &now).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(BITS).expect("golden bits missing: run with RIDELAB_BLESS=1");
    let golden_version = serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(GOLDEN).unwrap()).unwrap()
        ["model_version"]
        .clone();
    assert_eq!(golden_version, ridelab_model::MODEL_VERSION, "MODEL_VERSION changed: RIDELAB_BLESS=1 regenerates both");
    for (g, n) in golden.lines().zip(now.lines()) {
        assert_eq!(g, n, "results changed bit for bit but MODEL_VERSION did not");
    }
    assert_eq!(golden.lines().count(), now.lines().count(), "the presets changed");
}

/// The ensemble lanes give the committed bits too: every preset of a mode through
/// `run_ensemble` at once (grouped into lanes by time grid), the series hash aside (an
/// ensemble keeps no series).
#[test]
fn every_preset_gives_the_committed_bits_in_ensemble_lanes() {
    let golden = std::fs::read_to_string(BITS).expect("golden bits missing: run with RIDELAB_BLESS=1");
    let want = ridelab_model::golden::without_series(&golden);
    let got = ridelab_model::golden::signature(true);
    for (w, g) in want.lines().zip(got.lines()) {
        assert_eq!(w, g);
    }
    assert_eq!(want.lines().count(), got.lines().count());
}
