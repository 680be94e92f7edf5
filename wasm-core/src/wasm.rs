//! The wasm-bindgen boundary: thin functions and one `Session` type that forward to the core.
//! Whole runs happen here, inside WASM; the page sends scenarios and asks for charts.

use crate::charts::{self, ChartSpec, Line};
use crate::sim::{self, Mode, ModeResult, Report, ReportOptions, Series};
use crate::Metrics;
use crate::{parse_scenario, presets, report, Scenario};
use plotters::prelude::*;
use std::collections::BTreeMap;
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

fn invalid(e: crate::ScenarioError) -> JsError {
    JsError::new(&serde_json::json!({"kind": "invalid_scenario", "errors": e.errors}).to_string())
}

fn parse_modes(modes: &str) -> Result<Vec<Mode>, JsError> {
    Mode::parse_list(modes)
        .map_err(|m| JsError::new(&serde_json::json!({"kind": "bad_mode", "message": m}).to_string()))
}

/// The tunables table ([`crate::tunables::TUNABLES`]) as JSON, for the page's sliders.
#[wasm_bindgen(js_name = tunablesJson)]
pub fn tunables_json() -> String {
    serde_json::to_string(&crate::tunables::TUNABLES).unwrap_or_default()
}

/// The metrics table ([`crate::metrics::METRICS`]) as JSON: `[{name, label, unit, help, sign,
/// reduce, display_unit, display_scale, card}]`, for the page's cards and selectors.
#[wasm_bindgen(js_name = metricsJson)]
pub fn metrics_json() -> String {
    serde_json::to_string(&crate::metrics::METRICS).unwrap_or_default()
}

/// The modes table ([`crate::sim::MODES`]) as JSON: `[{mode, name, label, rgb, css,
/// description}]`, for the page's labels and colours.
#[wasm_bindgen(js_name = modesJson)]
pub fn modes_json() -> String {
    serde_json::to_string(&crate::sim::MODES).unwrap_or_default()
}

/// Run `modes` (comma-separated) on a scenario given as JSON; returns the report as JSON.
/// Errors come back as `Error`s whose message is JSON: `{"kind": "invalid_scenario",
/// "errors": [{path, rule}]}` or `{"kind": "run_failed", "message": ...}`.
#[wasm_bindgen(js_name = runReport)]
pub fn run_report(scenario_json: &str, modes: &str, series: bool, decimate: usize) -> Result<String, JsError> {
    let scenario = parse_scenario(scenario_json).map_err(invalid)?;
    let list = parse_modes(modes)?;
    let rep = report(&scenario, &list, ReportOptions { series, decimate: decimate.max(1) })
        .map_err(|e| JsError::new(&serde_json::json!({"kind": "run_failed", "message": e.to_string()}).to_string()))?;
    Ok(serde_json::to_string(&rep).expect("report serializes"))
}

/// The part of a scenario a mode's run depends on: the other controllers' parameters are
/// blanked so that moving an ARC slider reuses the no-control and PRC runs.
fn relevant_key(s: &Scenario, mode: Mode) -> String {
    let mut k = s.clone();
    match mode {
        Mode::None => {
            k.arc = Default::default();
            k.prc = Default::default();
        }
        Mode::Arc => k.prc = Default::default(),
        Mode::Prc => k.arc = Default::default(),
    }
    serde_json::to_string(&k).unwrap_or_default()
}

/// What a session keeps of a mode's run: its metrics and series.
struct Run {
    metrics: Metrics,
    series: Series,
}

/// A live session: the current scenario, the last run of each mode (reused while the inputs it
/// depends on do not change), and chart drawing from them. The page runs one in a Web Worker
/// to simulate and one on the page to draw, moving runs between them with `packRun` and
/// `loadRun`.
#[wasm_bindgen]
#[derive(Default)]
pub struct Session {
    scenario: Scenario,
    runs: BTreeMap<Mode, (String, Result<Run, String>)>,
    /// A measured run imported by the user, overlaid on the charts.
    measured: Option<crate::measured::Measured>,
}

fn color(mode: Mode) -> RGBColor {
    let (r, g, b) = mode.rgb();
    RGBColor(r, g, b)
}

fn label(mode: Mode) -> &'static str {
    mode.label()
}

impl Session {
    /// Whether the kept run of `m` (or its error) was made for inputs with this key.
    fn is_fresh(&self, m: Mode, key: &str) -> bool {
        self.runs.get(&m).is_some_and(|(k, _)| k == key)
    }
}

#[wasm_bindgen]
impl Session {
    #[wasm_bindgen(constructor)]
    pub fn new() -> Session {
        Session::default()
    }

    /// Set the scenario (JSON, validated; every failing field in the error).
    #[wasm_bindgen(js_name = setScenario)]
    pub fn set_scenario(&mut self, json: &str) -> Result<(), JsError> {
        self.scenario = parse_scenario(json).map_err(invalid)?;
        Ok(())
    }

    /// Import a measured run (CSV, docs/model.md §16); returns JSON `{samples, duration,
    /// signals, scenario}` where `scenario` is the current one with the CSV's speed and road
    /// laid over it (for the page to adopt). Errors name the line and column.
    #[wasm_bindgen(js_name = setMeasured)]
    pub fn set_measured(&mut self, csv: &str) -> Result<String, JsError> {
        let m = crate::measured::Measured::from_csv(csv).map_err(|e| JsError::new(&e.to_string()))?;
        let adapted = crate::calibrate::scenario_for(&self.scenario, &m);
        let out = serde_json::json!({
            "samples": m.t.len(),
            "duration": m.t[m.t.len() - 1] - m.t[0],
            "signals": m.signals.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
            "scenario": adapted,
        });
        self.measured = Some(m);
        Ok(out.to_string())
    }

    /// Forget the measured run.
    #[wasm_bindgen(js_name = clearMeasured)]
    pub fn clear_measured(&mut self) {
        self.measured = None;
    }

    /// How each of `modes`' kept runs matches the measured run: JSON `{mode: [SignalFit]}`
    /// (empty without a measured run).
    #[wasm_bindgen(js_name = measuredFit)]
    pub fn measured_fit(&self, modes: &str) -> Result<String, JsError> {
        let mut out = serde_json::Map::new();
        if let Some(m) = &self.measured {
            for mode in parse_modes(modes)? {
                if let Some((_, Ok(r))) = self.runs.get(&mode) {
                    out.insert(
                        mode.name().into(),
                        serde_json::to_value(crate::measured::compare(m, &r.series)).unwrap(),
                    );
                }
            }
        }
        Ok(serde_json::Value::Object(out).to_string())
    }

    /// The current scenario, resolved, as JSON.
    pub fn scenario(&self) -> String {
        serde_json::to_string(&self.scenario).expect("scenario serializes")
    }

    /// Bring the runs of `modes` up to date; returns JSON `{model_version, results: {mode:
    /// {metrics} | {error}}, reductions, recomputed: [modes]}`.
    pub fn run(&mut self, modes: &str) -> Result<String, JsError> {
        let list = parse_modes(modes)?;
        let mut recomputed = Vec::new();
        for &m in &list {
            let key = relevant_key(&self.scenario, m);
            if self.is_fresh(m, &key) {
                continue;
            }
            let r = sim::run(&self.scenario, m)
                .map(|r| Run { metrics: r.metrics, series: r.series })
                .map_err(|e| e.to_string());
            self.runs.insert(m, (key, r));
            recomputed.push(m.name());
        }
        let mut results = serde_json::Map::new();
        for &m in &list {
            let v = match &self.runs[&m].1 {
                Ok(r) => serde_json::json!({"metrics": r.metrics}),
                Err(e) => serde_json::json!({"error": e}),
            };
            results.insert(m.name().into(), v);
        }
        let mut reductions = serde_json::Map::new();
        if let Some((_, Ok(base))) = self.runs.get(&Mode::None) {
            for &m in &list {
                if let (Mode::Arc | Mode::Prc, Some((_, Ok(r)))) = (m, self.runs.get(&m)) {
                    reductions.insert(
                        m.name().into(),
                        serde_json::to_value(crate::metrics::reductions(&r.metrics, &base.metrics)).unwrap(),
                    );
                }
            }
        }
        Ok(serde_json::json!({
            "model_version": crate::MODEL_VERSION,
            "results": results,
            "reductions": reductions,
            "recomputed": recomputed,
        })
        .to_string())
    }

    /// Which of `modes` (comma-separated) `run` would compute afresh for the current scenario
    /// (comma-separated): the page uses it to decide where to run.
    pub fn stale(&self, modes: &str) -> Result<String, JsError> {
        let list = parse_modes(modes)?;
        let stale: Vec<&str> =
            list.iter().filter(|&&m| !self.is_fresh(m, &relevant_key(&self.scenario, m))).map(|m| m.name()).collect();
        Ok(stale.join(","))
    }

    /// A mode's last run packed into one array (empty if it has not run or failed), for
    /// `loadRun` in another session.
    #[wasm_bindgen(js_name = packRun)]
    pub fn pack_run(&self, mode: &str) -> Vec<f64> {
        match Mode::parse(mode).and_then(|m| self.runs.get(&m)) {
            Some((_, Ok(r))) => sim::pack_run(&r.metrics, &r.series),
            _ => Vec::new(),
        }
    }

    /// Take a run computed by another session (`packRun`'s array) as this mode's last run.
    #[wasm_bindgen(js_name = loadRun)]
    pub fn load_run(&mut self, mode: &str, data: &[f64]) -> Result<(), JsError> {
        let m = parse_modes(mode)?.into_iter().next().ok_or_else(|| JsError::new("no mode"))?;
        let (metrics, series) = sim::unpack_run(data).ok_or_else(|| JsError::new("not a packed run"))?;
        self.runs.insert(m, (relevant_key(&self.scenario, m), Ok(Run { metrics, series })));
        Ok(())
    }

    /// Record that a mode's run failed elsewhere (its error, keyed to the current scenario):
    /// nothing stale is drawn for it, and it is not counted as needing a run.
    #[wasm_bindgen(js_name = failRun)]
    pub fn fail_run(&mut self, mode: &str, message: &str) {
        if let Some(m) = Mode::parse(mode) {
            self.runs.insert(m, (relevant_key(&self.scenario, m), Err(message.to_string())));
        }
    }

    /// One output series of a mode's last run (empty if it has not run or failed).
    pub fn series(&self, mode: &str, name: &str) -> Vec<f64> {
        let Some(m) = Mode::parse(mode) else { return Vec::new() };
        let Some((_, Ok(r))) = self.runs.get(&m) else { return Vec::new() };
        r.series.columns().into_iter().find(|(n, _)| *n == name).map(|(_, v)| v.clone()).unwrap_or_default()
    }

    /// The last runs as the CLI's CSV table.
    pub fn csv(&self) -> String {
        let mut results = BTreeMap::new();
        for (m, (_, r)) in &self.runs {
            if let Ok(r) = r {
                results.insert(*m, ModeResult { metrics: r.metrics.clone(), series: Some(r.series.clone()) });
            }
        }
        let rep = Report {
            model_version: crate::MODEL_VERSION.into(),
            scenario: self.scenario.clone(),
            units: BTreeMap::new(),
            results,
            reductions: BTreeMap::new(),
            measured: BTreeMap::new(),
        };
        sim::report_csv(&rep)
    }

    /// Draw chart `kind` (cabin, pressure, boom, valve, road) for `modes` on the canvas with
    /// id `canvas_id`, with a cursor at `cursor` s (NaN: none); `scale` is the device pixel
    /// ratio the canvas was sized with.
    pub fn draw(&self, canvas_id: &str, kind: &str, modes: &str, cursor: f64, scale: f64) -> Result<(), JsError> {
        let list = parse_modes(modes)?;
        let ok: Vec<(Mode, &Run)> = list
            .iter()
            .filter_map(|m| match self.runs.get(m) {
                Some((_, Ok(r))) => Some((*m, r)),
                _ => None,
            })
            .collect();
        let bar: BTreeMap<Mode, Vec<f64>> =
            ok.iter().map(|(m, r)| (*m, r.series.pressure_load.iter().map(|p| p / 1e5).collect())).collect();
        let mut spans = Vec::new();
        let (title, y_label, lines): (&str, &str, Vec<Line>) = match kind {
            "cabin" => (
                "Cab vertical acceleration",
                "acceleration (m/s^2)",
                ok.iter()
                    .map(|(m, r)| Line {
                        t: &r.series.t,
                        y: &r.series.cabin_acc,
                        color: color(*m),
                        dashed: false,
                        label: label(*m),
                    })
                    .collect(),
            ),
            "pressure" => (
                "Load pressure p_L = p_A − α·p_B",
                "p_L (bar)",
                ok.iter()
                    .map(|(m, r)| Line {
                        t: &r.series.t,
                        y: &bar[m],
                        color: color(*m),
                        dashed: false,
                        label: label(*m),
                    })
                    .collect(),
            ),
            "boom" => (
                "Boom angle (relative to the chassis)",
                "angle (°)",
                ok.iter()
                    .map(|(m, r)| Line {
                        t: &r.series.t,
                        y: &r.series.boom_angle,
                        color: color(*m),
                        dashed: false,
                        label: label(*m),
                    })
                    .collect(),
            ),
            "valve" => {
                if let Some((_, r)) = ok.iter().find(|(m, _)| *m == Mode::Arc) {
                    if let Some(pd) = &r.series.pd_active {
                        let mut start = None;
                        for (i, v) in pd.iter().enumerate() {
                            match (start, *v > 0.5) {
                                (None, true) => start = Some(r.series.t[i]),
                                (Some(s0), false) => {
                                    spans.push((s0, r.series.t[i]));
                                    start = None;
                                }
                                _ => {}
                            }
                        }
                        if let Some(s0) = start {
                            spans.push((s0, *r.series.t.last().unwrap_or(&s0)));
                        }
                    }
                }
                (
                    "Valve command (shaded: PD loop active)",
                    "command (V)",
                    ok.iter()
                        .filter(|(m, _)| *m == Mode::Arc)
                        .map(|(m, r)| Line {
                            t: &r.series.t,
                            y: &r.series.valve_cmd,
                            color: color(*m),
                            dashed: false,
                            label: label(*m),
                        })
                        .collect(),
                )
            }
            "road" => {
                let any = ok.first();
                (
                    "Road under each axle (front solid, rear dashed)",
                    "height (m)",
                    any.map(|(_, r)| {
                        vec![
                            Line {
                                t: &r.series.t,
                                y: &r.series.road_front,
                                color: RGBColor(22, 101, 52),
                                dashed: false,
                                label: "front",
                            },
                            Line {
                                t: &r.series.t,
                                y: &r.series.road_rear,
                                color: RGBColor(120, 53, 15),
                                dashed: true,
                                label: "rear",
                            },
                        ]
                    })
                    .unwrap_or_default(),
                )
            }
            k => return Err(JsError::new(&format!("unknown chart `{k}`"))),
        };
        let mut lines = lines;
        let alpha = crate::hydraulics::Cylinders::new(&self.scenario.cylinder).alpha;
        let overlay = self.measured.as_ref().and_then(|m| m.chart_line(kind, alpha).map(|(l, y)| (&m.t, l, y)));
        if let Some((t, l, y)) = &overlay {
            lines.push(Line { t, y, color: RGBColor(17, 24, 39), dashed: true, label: l });
        }
        let backend = plotters_canvas::CanvasBackend::new(canvas_id)
            .ok_or_else(|| JsError::new(&format!("no canvas `{canvas_id}`")))?;
        let area = backend.into_drawing_area();
        let spec = ChartSpec { title, y_label, lines, spans, span_color: RGBColor(37, 99, 235), cursor, scale };
        charts::draw(&area, &spec).map_err(|e| JsError::new(&e))
    }
}

#[wasm_bindgen]
impl Session {
    /// Root locus of the pressure loop (design tools, with the valve's dynamics) for the
    /// current scenario's filter, at τ = current, ÷3 and ×3, with the current K_f's poles
    /// marked; returns JSON `[{tau, best_gain, best_damping}]`.
    #[wasm_bindgen(js_name = drawLocus)]
    pub fn draw_locus(&self, canvas_id: &str, scale: f64) -> Result<String, JsError> {
        use crate::design::{closed_loop_poles, hydraulic_plant, loop_transfer, root_locus, PlantMass};
        let s = &self.scenario;
        let plant = hydraulic_plant(s, PlantMass::Reflected).map_err(|e| JsError::new(&e.to_string()))?;
        let tau = s.arc.filter_tau;
        let taus = [tau / 3.0, tau, tau * 3.0];
        let g = |t: f64| loop_transfer(&plant, s, s.arc.filter, t, true);
        let branches = root_locus(g, &taus, 1e-10, 1e-5, 90);
        let colors = [RGBColor(16, 185, 129), RGBColor(37, 99, 235), RGBColor(217, 119, 6)];
        let marked: Vec<[f64; 2]> =
            closed_loop_poles(&g(tau), s.arc.filter_gain).iter().map(|z| [z.re, z.im]).collect();
        let spec = charts::LocusSpec {
            title: "Root locus of the pressure loop as K_f grows (× : current K_f)",
            branches: branches
                .iter()
                .zip(colors)
                .map(|(b, c)| (format!("τ = {:.4} s", b.tau), c, b.poles.iter().flatten().copied().collect()))
                .collect(),
            marked,
            scale,
        };
        let backend = plotters_canvas::CanvasBackend::new(canvas_id)
            .ok_or_else(|| JsError::new(&format!("no canvas `{canvas_id}`")))?;
        charts::draw_locus(&backend.into_drawing_area(), &spec).map_err(|e| JsError::new(&e))?;
        let summary: Vec<_> = branches
            .iter()
            .map(|b| serde_json::json!({"tau": b.tau, "best_gain": b.best_gain, "best_damping": b.best_damping}))
            .collect();
        Ok(serde_json::Value::Array(summary).to_string())
    }
}

/// Draw a batch's result: JSON `{title, x_label, y_label, xs, ys, log_x, data: [{label, mode,
/// values}]}` (ys empty: lines; else a heatmap of data[0], row-major [iy][ix]).
#[wasm_bindgen(js_name = drawSweep)]
pub fn draw_sweep(canvas_id: &str, json: &str, scale: f64) -> Result<(), JsError> {
    let v: serde_json::Value = serde_json::from_str(json).map_err(|e| JsError::new(&e.to_string()))?;
    let nums = |k: &serde_json::Value| -> Vec<f64> {
        k.as_array().map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()).unwrap_or_default()
    };
    let xs = nums(&v["xs"]);
    let ys = nums(&v["ys"]);
    if xs.is_empty() {
        return Err(JsError::new("a sweep needs values"));
    }
    let data = v["data"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|d| {
                    let mode = Mode::parse(d["mode"].as_str().unwrap_or("arc")).unwrap_or(Mode::Arc);
                    (d["label"].as_str().unwrap_or("").to_string(), color(mode), nums(&d["values"]))
                })
                .collect()
        })
        .unwrap_or_default();
    let spec = charts::SweepSpec {
        title: v["title"].as_str().unwrap_or(""),
        x_label: v["x_label"].as_str().unwrap_or(""),
        y_label: v["y_label"].as_str().unwrap_or(""),
        xs: &xs,
        ys: &ys,
        data,
        log_x: v["log_x"].as_bool().unwrap_or(false),
        scale,
    };
    let backend = plotters_canvas::CanvasBackend::new(canvas_id)
        .ok_or_else(|| JsError::new(&format!("no canvas `{canvas_id}`")))?;
    charts::draw_sweep(&backend.into_drawing_area(), &spec).map_err(|e| JsError::new(&e))
}
