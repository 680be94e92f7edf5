//! The wasm-bindgen boundary: thin functions that forward to the core and speak JSON.
//! Whole runs happen here, inside WASM; the page only draws.

use crate::{parse_scenario, presets, report, Mode, ReportOptions};
use wasm_bindgen::prelude::*;

/// The model version (changes whenever results can change).
#[wasm_bindgen(js_name = modelVersion)]
pub fn model_version() -> String {
    crate::MODEL_VERSION.to_string()
}

/// `[{name, description, scenario}]` for every preset, as JSON.
#[wasm_bindgen(js_name = presetsJson)]
pub fn presets_json() -> String {
    let list: Vec<_> = presets::PRESETS
        .iter()
        .map(|p| serde_json::json!({"name": p.name, "description": p.description, "scenario": (p.build)()}))
        .collect();
    serde_json::to_string(&list).expect("presets serialize")
}

/// Run `modes` (comma-separated) on a scenario given as JSON; returns the report as JSON.
/// Errors (invalid scenario with every field path, or a failed run) come back as `Error`s
/// whose message is JSON: `{"kind": "invalid_scenario", "errors": [...]}` or
/// `{"kind": "run_failed", "message": ...}`.
#[wasm_bindgen(js_name = runReport)]
pub fn run_report(scenario_json: &str, modes: &str, series: bool, decimate: usize) -> Result<String, JsError> {
    let scenario = parse_scenario(scenario_json)
        .map_err(|e| JsError::new(&serde_json::json!({"kind": "invalid_scenario", "errors": e.errors}).to_string()))?;
    let mut list = Vec::new();
    for m in modes.split(',').filter(|m| !m.trim().is_empty()) {
        let mode = Mode::parse(m)
            .ok_or_else(|| JsError::new(&serde_json::json!({"kind": "bad_mode", "message": m}).to_string()))?;
        list.push(mode);
    }
    let rep = report(&scenario, &list, ReportOptions { series, decimate: decimate.max(1) })
        .map_err(|e| JsError::new(&serde_json::json!({"kind": "run_failed", "message": e.to_string()}).to_string()))?;
    Ok(serde_json::to_string(&rep).expect("report serializes"))
}
