//! The wasm-bindgen boundary, and the only wasm-bindgen code: thin functions and one
//! [`Session`] newtype that forward to the core ([`crate::session`], [`crate::charts`]).
//! Whole runs happen inside WASM; the page sends scenarios and asks for summaries and charts.
//!
//! Values cross as JSON text (reports, tables) or typed arrays (series, packed runs). Errors
//! cross as JavaScript `Error`s with typed properties, never JSON inside a message:
//! `message` (a sentence naming the field), `kind` (`invalid_scenario`, `run_failed`,
//! `bad_input`, `no_canvas`, `draw_failed`) and, for an invalid scenario, `errors`: an array
//! of `{path, rule}`.

use crate::charts::{self, ChartKind, SweepChart};
use plotters::drawing::IntoDrawingArea;
use ridelab_model::modes::Mode;
use ridelab_model::sim::ReportOptions;
use ridelab_model::{parse_scenario, presets, report, FieldError};
use wasm_bindgen::prelude::*;

/// A JavaScript `Error` with `kind` and `errors` properties.
fn error(kind: &str, message: &str, errors: &[FieldError]) -> JsValue {
    let e = js_sys::Error::new(message);
    let set = |k: &str, v: &JsValue| {
        let _ = js_sys::Reflect::set(&e, &JsValue::from_str(k), v);
    };
    set("kind", &JsValue::from_str(kind));
    let list = js_sys::Array::new();
    for f in errors {
        let o = js_sys::Object::new();
        let _ = js_sys::Reflect::set(&o, &"path".into(), &JsValue::from_str(&f.path));
        let _ = js_sys::Reflect::set(&o, &"rule".into(), &JsValue::from_str(&f.rule));
        list.push(&o);
    }
    set("errors", &list);
    e.into()
}

fn invalid(e: ridelab_model::ScenarioError) -> JsValue {
    error("invalid_scenario", &e.to_string(), &e.errors)
}

fn bad_input(message: impl std::fmt::Display) -> JsValue {
    error("bad_input", &message.to_string(), &[])
}

fn modes(list: &str) -> Result<Vec<Mode>, JsValue> {
    Mode::parse_list(list).map_err(bad_input)
}

fn mode(name: &str) -> Result<Mode, JsValue> {
    Mode::parse(name).ok_or_else(|| bad_input(format!("unknown mode `{name}`")))
}

fn names(list: &[Mode]) -> String {
    list.iter().map(|m| m.name()).collect::<Vec<_>>().join(",")
}

fn json(v: &impl serde::Serialize) -> String {
    serde_json::to_string(v).expect("a model value serializes")
}

fn canvas(id: &str) -> Result<plotters_canvas::CanvasBackend, JsValue> {
    plotters_canvas::CanvasBackend::new(id).ok_or_else(|| error("no_canvas", &format!("no canvas `{id}`"), &[]))
}

fn drawn(r: Result<(), String>) -> Result<(), JsValue> {
    r.map_err(|e| error("draw_failed", &e, &[]))
}

/// The cursor, the second cursor and the time window of a time chart, s.
type TimeView = (f64, f64, Option<(f64, f64)>);

/// A time chart's view from the page: [cursor, second cursor, window start, window end], s (a
/// cursor NaN: none; the window NaN: the whole run).
fn time_view(view: &[f64]) -> Result<TimeView, JsValue> {
    let &[cursor, cursor_b, t0, t1] = view else {
        return Err(bad_input("view: [cursor, second cursor, window start, window end] (s, NaN: none)"));
    };
    Ok((cursor, cursor_b, (t0.is_finite() && t1.is_finite()).then_some((t0, t1))))
}

/// A kept set as the page reads it: name, scenario, each mode's metrics.
fn kept_json(k: &crate::session::Kept) -> serde_json::Value {
    let metrics: std::collections::BTreeMap<Mode, &ridelab_model::Metrics> =
        k.runs.iter().map(|(m, r)| (*m, &r.metrics)).collect();
    serde_json::json!({"name": k.name, "scenario": k.scenario, "metrics": metrics})
}

/// The model version (changes whenever results can change).
#[wasm_bindgen(js_name = modelVersion)]
pub fn model_version() -> String {
    ridelab_model::MODEL_VERSION.to_string()
}

/// The exact signature of every preset's runs (`ridelab_model::golden::signature`): a build's
/// self-check, for anyone embedding this module (and the end-to-end test of the shipped one): what
/// `wasm-core/model/tests/golden/bits.txt` holds, computed by this build; with `ensemble`, through
/// the ensemble lanes (no series hash).
#[wasm_bindgen(js_name = goldenBits)]
pub fn golden_bits(ensemble: bool) -> String {
    ridelab_model::golden::signature(ensemble)
}

/// `[{name, description, scenario, thesis: [ThesisFigure]}]` for every preset, as JSON.
#[wasm_bindgen(js_name = presetsJson)]
pub fn presets_json() -> String {
    let list: Vec<_> = presets::PRESETS
        .iter()
        .map(|p| {
            let thesis: Vec<_> = presets::THESIS.iter().filter(|f| f.preset == p.name).collect();
            serde_json::json!({"name": p.name, "description": p.description, "scenario": (p.build)(), "thesis": thesis})
        })
        .collect();
    json(&list)
}

/// The tunables table ([`ridelab_model::tunables::TUNABLES`]) as JSON, for the page's sliders.
#[wasm_bindgen(js_name = tunablesJson)]
pub fn tunables_json() -> String {
    json(&ridelab_model::tunables::TUNABLES)
}

/// The metrics table ([`ridelab_model::metrics::METRICS`]) as JSON, for the page's cards and selectors.
#[wasm_bindgen(js_name = metricsJson)]
pub fn metrics_json() -> String {
    json(&ridelab_model::metrics::METRICS)
}

/// The modes table ([`ridelab_model::modes::MODES`]) as JSON, for the page's labels and colours.
#[wasm_bindgen(js_name = modesJson)]
pub fn modes_json() -> String {
    json(&ridelab_model::modes::MODES)
}

/// ISO 2631-1 Annex C's comfort scale ([`ridelab_model::metrics::COMFORT_BANDS`]) as JSON.
#[wasm_bindgen(js_name = comfortJson)]
pub fn comfort_json() -> String {
    json(&ridelab_model::metrics::COMFORT_BANDS)
}

/// The likely reaction to a_w (m/s²) on Annex C's scale ([`ridelab_model::metrics::comfort`]).
#[wasm_bindgen]
pub fn comfort(a_w: f64) -> String {
    ridelab_model::metrics::comfort(a_w)
}

/// The presentation's figures for a scenario given as JSON ([`ridelab_analysis::study::story`]): its ARC
/// at the edge of stability, and on the faster valve at the presets' margin, as JSON.
#[wasm_bindgen(js_name = storyJson)]
pub fn story_json(scenario_json: &str) -> Result<String, JsValue> {
    let scenario = parse_scenario(scenario_json).map_err(invalid)?;
    Ok(json(&ridelab_analysis::study::story(&scenario)))
}

/// Run `modes` (comma-separated) on a scenario given as JSON; returns the report as JSON
/// (what `ridelab run` prints): the module's whole-report API for pages and tools that embed it.
#[wasm_bindgen(js_name = runReport)]
pub fn run_report(scenario_json: &str, modes_list: &str, series: bool, decimate: usize) -> Result<String, JsValue> {
    let scenario = parse_scenario(scenario_json).map_err(invalid)?;
    let list = modes(modes_list)?;
    let opts = ReportOptions::checked(series, decimate, None).map_err(|e| error("bad_input", &e.to_string(), &[e]))?;
    let rep = report(&scenario, &list, opts).map_err(|e| error("run_failed", &e.to_string(), &[]))?;
    Ok(json(&rep))
}

/// Draw a sweep's result (JSON, [`SweepChart`]: lines over one axis or a heatmap over two);
/// returns JSON [`charts::SweepDrawn`], where the plot sits (for mapping clicks to variants).
#[wasm_bindgen(js_name = drawSweep)]
pub fn draw_sweep(canvas_id: &str, spec_json: &str, scale: f64) -> Result<String, JsValue> {
    let chart = SweepChart::from_json(spec_json).map_err(bad_input)?;
    charts::draw_sweep(&canvas(canvas_id)?.into_drawing_area(), &chart.spec(scale))
        .map(|d| json(&d))
        .map_err(|e| error("draw_failed", &e, &[]))
}

/// Draw a tuning's Pareto front (JSON, [`charts::FrontChart`]); returns JSON
/// [`charts::SweepDrawn`], where the plot sits (for mapping a click to a point).
#[wasm_bindgen(js_name = drawFront)]
pub fn draw_front(canvas_id: &str, spec_json: &str, scale: f64) -> Result<String, JsValue> {
    let chart = charts::FrontChart::from_json(spec_json).map_err(bad_input)?;
    charts::draw_front(&canvas(canvas_id)?.into_drawing_area(), &chart, scale)
        .map(|d| json(&d))
        .map_err(|e| error("draw_failed", &e, &[]))
}

/// The auto-tuner's objectives ([`ridelab_model::metrics::objective_defs`]) as JSON, for the page's
/// Auto-tune panel.
#[wasm_bindgen(js_name = objectivesJson)]
pub fn objectives_json() -> String {
    json(&ridelab_model::metrics::objective_defs())
}

/// The auto-tuner's defaults as JSON: `{objectives, free}` (the objectives it minimises and
/// the gains it frees when a request names none).
#[wasm_bindgen(js_name = tuneDefaultsJson)]
pub fn tune_defaults_json() -> String {
    json(&serde_json::json!({
        "objectives": ridelab_model::metrics::DEFAULT_OBJECTIVES,
        "free": ridelab_model::tunables::FILTER_GAINS,
    }))
}

/// The scenario's choices as JSON: `{filter: [{value, label}], road_class: [value]}` (the
/// ARC filter's kinds, the ISO 8608 road classes).
#[wasm_bindgen(js_name = choicesJson)]
pub fn choices_json() -> String {
    use ridelab_model::scenario::{FilterKind, RoadClass};
    json(&serde_json::json!({
        "filter": FilterKind::ALL.map(|(k, label)| serde_json::json!({"value": k, "label": label})),
        "road_class": RoadClass::ALL,
    }))
}

/// The signals a measured run is compared on, and how each is shown, as JSON.
#[wasm_bindgen(js_name = signalsJson)]
pub fn signals_json() -> String {
    json(&ridelab_model::measured::SIGNAL_DEFS)
}

/// The gain margin every preset keeps and the auto-tuner's constraint asks for, dB.
#[wasm_bindgen(js_name = minGainMarginDb)]
pub fn min_gain_margin_db() -> f64 {
    ridelab_analysis::design::MIN_GAIN_MARGIN_DB
}

/// The time charts (name, title, y-axis quantity and unit), in the page's order.
#[wasm_bindgen(js_name = chartsJson)]
pub fn charts_json() -> String {
    let list: Vec<_> = ChartKind::ALL
        .iter()
        .map(|k| {
            let (title, quantity, symbol, unit) = k.axis();
            serde_json::json!({"name": k.name(), "title": title, "quantity": quantity, "symbol": symbol, "unit": unit})
        })
        .collect();
    json(&list)
}

/// A number as the page shows it ([`charts::format_number`]).
#[wasm_bindgen(js_name = formatNumber)]
pub fn format_number(v: f64, digits: usize) -> String {
    charts::format_number(v, digits)
}

/// Check a scenario (JSON) by the API's rules ([`parse_scenario`]: its shape, every field's
/// rule): nothing, or the `invalid_scenario` error naming each field that breaks one. The
/// page checks a typed value with it before it takes it.
#[wasm_bindgen(js_name = checkScenario)]
pub fn check_scenario(scenario_json: &str) -> Result<(), JsValue> {
    parse_scenario(scenario_json).map(|_| ()).map_err(invalid)
}

/// A scenario's values outside their plausible ranges ([`ridelab_model::plausible`], what a
/// report's `warnings` holds): JSON `[{"path", "rule", "value"}]`.
#[wasm_bindgen(js_name = plausibilityJson)]
pub fn plausibility_json(scenario_json: &str) -> Result<String, JsValue> {
    let s = parse_scenario(scenario_json).map_err(invalid)?;
    Ok(json(&ridelab_model::plausible::warnings(&s)))
}

/// The series the signal chart offers ([`charts::signals`]): JSON `[{"name", "unit", "title"}]`.
#[wasm_bindgen(js_name = seriesJson)]
pub fn series_json() -> String {
    let list: Vec<serde_json::Value> = charts::signals()
        .into_iter()
        .map(|(name, unit, title)| serde_json::json!({"name": name, "unit": unit, "title": title}))
        .collect();
    json(&list)
}

/// A linear axis's ticks over [lo, hi], at most `max` ([`crate::ticks::linear`], the one rule
/// of every chart's labels): JSON `{"lo", "hi", "step", "ticks": [...], "labels": [...]}`.
#[wasm_bindgen(js_name = tickLabels)]
pub fn tick_labels(lo: f64, hi: f64, max: usize) -> String {
    let a = crate::ticks::linear(lo, hi, max);
    json(&serde_json::json!({"lo": a.lo, "hi": a.hi, "step": a.step, "labels": a.labels(), "ticks": a.ticks}))
}

/// Labels for values that are not a 1-2-5 sequence (a sweep's, a heatmap's cells), each with
/// the digits that tell neighbours apart ([`crate::ticks::spaced_labels`]): a JSON array.
#[wasm_bindgen(js_name = spacedLabels)]
pub fn spaced_labels(values: &[f64]) -> String {
    json(&crate::ticks::spaced_labels(values))
}

/// A log axis's ticks over [lo, hi] and their labels ([`crate::ticks::log_ticks`]): JSON
/// `{"ticks": [...], "labels": [...]}`.
#[wasm_bindgen(js_name = logTickLabels)]
pub fn log_tick_labels(lo: f64, hi: f64) -> String {
    let t = crate::ticks::log_ticks(lo, hi);
    let labels: Vec<String> = t.iter().map(|v| crate::ticks::log_label(*v)).collect();
    json(&serde_json::json!({"ticks": t, "labels": labels}))
}

/// A sweep range's values ([`ridelab_analysis::sweep::range_values`], the server's and
/// Python's rule): `start`, `stop` (SI), `steps`, `log`. Throws an error whose `errors` name
/// the field (`range` or `range.steps`) and the rule.
#[wasm_bindgen(js_name = sweepValues)]
pub fn sweep_values(start: f64, stop: f64, steps: usize, log: bool) -> Result<Vec<f64>, JsValue> {
    // The server counts a sweep before it expands it; one axis here is held to its variants' limit.
    if steps > 20_000 {
        let rule = "must be at most 20000 (a batch's variants)";
        return Err(error(
            "invalid_range",
            &format!("range.steps: {rule}"),
            &[FieldError { path: "range.steps".into(), rule: rule.into() }],
        ));
    }
    ridelab_analysis::sweep::range_values(&ridelab_analysis::sweep::SweepRange { start, stop, steps, log }).map_err(
        |(field, rule)| {
            let path = if field.is_empty() { "range".to_string() } else { format!("range.{field}") };
            error("invalid_range", &format!("{path}: {rule}"), &[FieldError { path, rule: rule.into() }])
        },
    )
}

/// ARC's pressure-loop gain margin, dB, of each variant of a sweep over a scenario (JSON):
/// `axes_json` = `[{"path", "values": [SI...]}]`, the first axis varying slowest
/// ([`ridelab_analysis::sweep::gain_margins`]); NaN where there is none.
#[wasm_bindgen(js_name = sweepGainMargins)]
pub fn sweep_gain_margins(scenario_json: &str, axes_json: &str) -> Result<Vec<f64>, JsValue> {
    #[derive(serde::Deserialize)]
    struct Axis {
        path: String,
        values: Vec<f64>,
    }
    let base = parse_scenario(scenario_json).map_err(invalid)?;
    let axes: Vec<Axis> = serde_json::from_str(axes_json).map_err(bad_input)?;
    let axes: Vec<(String, Vec<f64>)> = axes.into_iter().map(|a| (a.path, a.values)).collect();
    Ok(ridelab_analysis::sweep::gain_margins(&base, &axes).into_iter().map(|m| m.unwrap_or(f64::NAN)).collect())
}

/// A Monte Carlo study of a scenario (JSON) with a spec (JSON, [`ridelab_analysis::robust::RobustSpec`]);
/// `progress(done, total)` is called every few samples. Returns the report as JSON.
#[wasm_bindgen(js_name = robustStudy)]
pub fn robust_study(scenario_json: &str, spec_json: &str, progress: &js_sys::Function) -> Result<String, JsValue> {
    let (scenario, spec) = robust_inputs(scenario_json, spec_json)?;
    let report = ridelab_analysis::robust::study(&scenario, &spec, &|done, total| {
        if done % 5 == 0 || done == total {
            let _ = progress.call2(&JsValue::NULL, &JsValue::from(done as f64), &JsValue::from(total as f64));
        }
    })
    .map_err(invalid)?;
    Ok(json(&report))
}

/// A share of a Monte Carlo study: samples `from..to` (each drawn from its own index, so the
/// shares of several workers are the whole study's samples) run in every mode of the spec,
/// as JSON (a list of [`ridelab_analysis::robust::Sample`]); `progress(done)` every few
/// samples. [`robust_summary`] makes the report of all shares.
#[wasm_bindgen(js_name = robustSamples)]
pub fn robust_samples(
    scenario_json: &str,
    spec_json: &str,
    from: u32,
    to: u32,
    progress: &js_sys::Function,
) -> Result<String, JsValue> {
    let (scenario, spec) = robust_inputs(scenario_json, spec_json)?;
    let (_, modes) = ridelab_analysis::robust::check(&scenario, &spec).map_err(invalid)?;
    let scenarios =
        ridelab_analysis::robust::sample_scenarios(&scenario, &spec, from as u64..to as u64).map_err(invalid)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = ridelab_analysis::robust::run_samples_with(&scenarios, &modes, None, &|| {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if n % 5 == 0 || n == scenarios.len() {
            let _ = progress.call1(&JsValue::NULL, &JsValue::from(n as f64));
        }
    });
    Ok(json(&results))
}

/// The report of a Monte Carlo study from its shares' samples ([`robust_samples`], JSON lists
/// in sample order), as JSON: the same report `robustStudy` gives for the whole.
#[wasm_bindgen(js_name = robustSummary)]
pub fn robust_summary(scenario_json: &str, spec_json: &str, shares_json: &str) -> Result<String, JsValue> {
    let (scenario, spec) = robust_inputs(scenario_json, spec_json)?;
    let shares: Vec<Vec<ridelab_analysis::robust::Sample>> = serde_json::from_str(shares_json).map_err(bad_input)?;
    let results: Vec<_> = shares.into_iter().flatten().collect();
    if results.len() != spec.samples {
        return Err(bad_input(format!("{} samples in the shares, {} in the spec", results.len(), spec.samples)));
    }
    Ok(json(&ridelab_analysis::robust::summarise(&scenario, &spec, &results).map_err(invalid)?))
}

fn robust_inputs(
    scenario_json: &str,
    spec_json: &str,
) -> Result<(ridelab_model::Scenario, ridelab_analysis::robust::RobustSpec), JsValue> {
    let scenario = parse_scenario(scenario_json).map_err(invalid)?;
    let de = &mut serde_json::Deserializer::from_str(spec_json);
    let spec = serde_path_to_error::deserialize(de).map_err(|e| bad_input(format!("{}: {}", e.path(), e.inner())))?;
    Ok((scenario, spec))
}

/// Whether this build runs its ensemble lanes in 128-bit SIMD (`simd128`): the browser tests
/// check that the shipped module does.
#[wasm_bindgen(js_name = simdLanes)]
pub fn simd_lanes() -> bool {
    cfg!(target_feature = "simd128")
}

/// Draw a Monte Carlo report (JSON, as `robustStudy` returns it): box plots of `metrics`
/// (comma-separated metric names) per mode.
#[wasm_bindgen(js_name = drawRobust)]
pub fn draw_robust(canvas_id: &str, report_json: &str, metrics: &str, scale: f64) -> Result<(), JsValue> {
    let report: ridelab_analysis::robust::RobustReport = serde_json::from_str(report_json).map_err(bad_input)?;
    let names: Vec<&str> = metrics.split(',').map(str::trim).filter(|m| !m.is_empty()).collect();
    drawn(charts::draw_robust(&canvas(canvas_id)?.into_drawing_area(), &report, &names, scale))
}

/// A live session ([`crate::session::Session`]). The page runs one in a Web Worker to
/// simulate and one on the page to draw, moving runs between them with `packRun` and
/// `loadRun`.
#[wasm_bindgen]
#[derive(Default)]
pub struct Session(crate::session::Session);

#[wasm_bindgen]
impl Session {
    #[wasm_bindgen(constructor)]
    pub fn new() -> Session {
        Session::default()
    }

    /// Set the scenario (JSON, validated; every failing field in the error); returns the
    /// modes (comma-separated) whose kept run it leaves stale.
    #[wasm_bindgen(js_name = setScenario)]
    pub fn set_scenario(&mut self, scenario_json: &str) -> Result<String, JsValue> {
        Ok(names(&self.0.set_scenario(parse_scenario(scenario_json).map_err(invalid)?)))
    }

    /// The current scenario, resolved, as JSON.
    pub fn scenario(&self) -> String {
        json(self.0.scenario())
    }

    /// Bring the runs of `modes` up to date; returns the summary as JSON (`{model_version,
    /// results: {mode: {metrics} | {error}}, reductions, recomputed}`).
    pub fn run(&mut self, modes_list: &str) -> Result<String, JsValue> {
        Ok(json(&self.0.run(&modes(modes_list)?)))
    }

    /// A mode's kept run packed into one array (empty if there is none), for `loadRun`.
    #[wasm_bindgen(js_name = packRun)]
    pub fn pack_run(&self, mode_name: &str) -> Result<Vec<f64>, JsValue> {
        Ok(self.0.packed(mode(mode_name)?).unwrap_or_default())
    }

    /// Take a run computed by another session (`packRun`'s array) as this mode's run.
    #[wasm_bindgen(js_name = loadRun)]
    pub fn load_run(&mut self, mode_name: &str, data: &[f64]) -> Result<(), JsValue> {
        let m = mode(mode_name)?;
        let (metrics, series) = ridelab_model::series::unpack_run(data).ok_or_else(|| bad_input("not a packed run"))?;
        self.0.load_run(m, crate::session::Run { metrics, series });
        Ok(())
    }

    /// Record that a mode's run for the current scenario failed elsewhere.
    #[wasm_bindgen(js_name = failRun)]
    pub fn fail_run(&mut self, mode_name: &str, message: &str) -> Result<(), JsValue> {
        self.0.fail_run(mode(mode_name)?, message);
        Ok(())
    }

    /// One output series of a mode's kept run (empty if there is none).
    pub fn series(&self, mode_name: &str, name: &str) -> Result<Vec<f64>, JsValue> {
        Ok(self.0.series(mode(mode_name)?, name).map(<[f64]>::to_vec).unwrap_or_default())
    }

    /// The 1-s running r.m.s. of a mode's Wk-weighted cab acceleration, m/s² (empty if it has no
    /// kept run): the presentation's vibration meters.
    #[wasm_bindgen(js_name = runningAw)]
    pub fn running_aw(&self, mode_name: &str) -> Result<Vec<f64>, JsValue> {
        Ok(self.0.running_aw(mode(mode_name)?).unwrap_or_default())
    }

    /// The kept runs as the CLI's CSV table.
    pub fn csv(&self) -> String {
        self.0.csv()
    }

    /// Import a measured run (CSV, docs/model.md §16); returns JSON `{samples, duration,
    /// signals, scenario}`. Errors name the line and column.
    /// Draw output series `name` ([`charts::signals`]) of `modes` as a time chart, with `view`
    /// and `scale` as [`Session::draw`]. Returns JSON [`charts::Drawn`].
    #[wasm_bindgen(js_name = drawSignal)]
    pub fn draw_signal(
        &self,
        canvas_id: &str,
        name: &str,
        modes_list: &str,
        view: &[f64],
        scale: f64,
    ) -> Result<String, JsValue> {
        let (cursor, cursor_b, window) = time_view(view)?;
        let mut spec = self
            .0
            .signal_chart(name, &modes(modes_list)?, cursor, scale)
            .ok_or_else(|| bad_input(format!("unknown series `{name}`")))?;
        (spec.cursor_b, spec.window) = (cursor_b, window);
        charts::draw(&canvas(canvas_id)?.into_drawing_area(), &spec)
            .map(|d| json(&d))
            .map_err(|e| error("draw_failed", &e, &[]))
    }

    /// Keep the current runs of `modes_list` under `name` to compare with (drawn dashed under
    /// the live runs while shown): JSON `{"name", "scenario", "metrics": {mode: metrics}}`, or
    /// null when none of them has a current run.
    pub fn keep(&mut self, name: &str, modes_list: &str) -> Result<String, JsValue> {
        let modes = modes(modes_list)?;
        Ok(self.0.keep(name, &modes).map_or("null".to_string(), |k| json(&kept_json(k))))
    }

    /// Show or hide kept set `index`.
    #[wasm_bindgen(js_name = showKept)]
    pub fn show_kept(&mut self, index: usize, shown: bool) -> Result<(), JsValue> {
        self.0.show_kept(index, shown).then_some(()).ok_or_else(|| bad_input(format!("no kept run {index}")))
    }

    /// Rename kept set `index`.
    #[wasm_bindgen(js_name = renameKept)]
    pub fn rename_kept(&mut self, index: usize, name: &str) -> Result<(), JsValue> {
        self.0.rename_kept(index, name).then_some(()).ok_or_else(|| bad_input(format!("no kept run {index}")))
    }

    /// Let kept set `index` go.
    #[wasm_bindgen(js_name = dropKept)]
    pub fn drop_kept(&mut self, index: usize) -> Result<(), JsValue> {
        self.0.drop_kept(index).then_some(()).ok_or_else(|| bad_input(format!("no kept run {index}")))
    }

    /// The current and kept runs' metrics as CSV ([`crate::session::Session::kept_csv`]).
    #[wasm_bindgen(js_name = keptCsv)]
    pub fn kept_csv(&self) -> String {
        self.0.kept_csv()
    }

    /// The kept sets' settings: JSON `[{"name", "scenario", "metrics": {mode: metrics}}]`.
    #[wasm_bindgen(js_name = keptJson)]
    pub fn kept_list_json(&self) -> String {
        json(&self.0.kept().iter().map(kept_json).collect::<Vec<_>>())
    }

    #[wasm_bindgen(js_name = setMeasured)]
    pub fn set_measured(&mut self, csv: &str) -> Result<String, JsValue> {
        let m = ridelab_model::measured::Measured::from_csv(csv).map_err(bad_input)?;
        Ok(json(&self.0.set_measured(m)))
    }

    #[wasm_bindgen(js_name = clearMeasured)]
    pub fn clear_measured(&mut self) {
        self.0.clear_measured();
    }

    /// How each of `modes`' kept runs matches the measured run: JSON `{mode: [SignalFit]}`.
    #[wasm_bindgen(js_name = measuredFit)]
    pub fn measured_fit(&self, modes_list: &str) -> Result<String, JsValue> {
        Ok(json(&self.0.measured_fit(&modes(modes_list)?)))
    }

    /// Draw time chart `kind` (cabin, pressure, boom, valve, road) of `modes` on the canvas
    /// `canvas_id`; `view` = [cursor, second cursor, window start, window end], s (a cursor
    /// NaN: none; the window NaN: the whole run; the y axis fits what is shown); `scale` is the canvas's
    /// device pixel ratio; `compact`: no title, the y axis named by its symbol and unit (the
    /// most room for the lines: the presentation's strip chart). Returns JSON
    /// [`charts::Drawn`]: the plot rectangle (device px), the time shown and the whole run's,
    /// each line's value at the cursors and its extent over the time shown.
    pub fn draw(
        &self,
        canvas_id: &str,
        kind: &str,
        modes_list: &str,
        view: &[f64],
        scale: f64,
        compact: bool,
    ) -> Result<String, JsValue> {
        let kind = ChartKind::parse(kind).ok_or_else(|| bad_input(format!("unknown chart `{kind}`")))?;
        let (cursor, cursor_b, window) = time_view(view)?;
        let mut spec = self.0.chart(kind, &modes(modes_list)?, cursor, scale);
        (spec.cursor_b, spec.window) = (cursor_b, window);
        if compact {
            // (The presentation's strip chart: the story's runs, no kept ones.)
            spec.title = "";
            spec.y_label = kind.short_label().into();
            spec.lines.retain(|l| !l.kept);
        }
        charts::draw(&canvas(canvas_id)?.into_drawing_area(), &spec)
            .map(|d| json(&d))
            .map_err(|e| error("draw_failed", &e, &[]))
    }

    /// Draw `what` (`psd`, `psd_wk` or `transmissibility`) of `modes`' spectra for `hours` of
    /// daily ride on log axes; returns JSON `{mode: {exposure, a_w_from_psd, resolution}}`.
    #[wasm_bindgen(js_name = drawSpectrum)]
    pub fn draw_spectrum(
        &self,
        canvas_id: &str,
        what: &str,
        modes_list: &str,
        hours: f64,
        scale: f64,
    ) -> Result<String, JsValue> {
        let sp = self.0.spectra(&modes(modes_list)?, hours).map_err(|e| error("bad_input", &e.to_string(), &[e]))?;
        let (title, y_label) = match what {
            "psd" => ("Cab vertical acceleration PSD", "PSD ((m/s^2)^2/Hz)"),
            "psd_wk" => ("Cab vertical acceleration PSD, Wk-weighted (ISO 2631-1)", "PSD ((m/s^2)^2/Hz)"),
            "transmissibility" => {
                ("Road-to-cab transmissibility (front road height to cab acceleration)", "gain ((m/s^2)/m)")
            }
            w => return Err(bad_input(format!("unknown spectrum `{w}`: psd, psd_wk or transmissibility"))),
        };
        let lines = sp
            .iter()
            .map(|(m, s)| {
                let x = match what {
                    "psd" => &s.cab_psd,
                    "psd_wk" => &s.cab_psd_wk,
                    _ => &s.transmissibility,
                };
                (*m, &x.f[..], &x.v[..])
            })
            .collect();
        let spec = charts::SpectrumSpec { title, y_label, lines, scale };
        drawn(charts::draw_spectrum(&canvas(canvas_id)?.into_drawing_area(), &spec))?;
        let summary: std::collections::BTreeMap<&str, serde_json::Value> = sp
            .iter()
            .map(|(m, s)| {
                (m.name(), serde_json::json!({"exposure": s.exposure, "a_w_from_psd": s.a_w_from_psd, "resolution": s.resolution}))
            })
            .collect();
        Ok(json(&summary))
    }

    /// The spectra of `modes` as CSV (frequency, then each mode's PSD, weighted PSD and gain).
    #[wasm_bindgen(js_name = spectraCsv)]
    pub fn spectra_csv(&self, modes_list: &str, hours: f64) -> Result<String, JsValue> {
        let sp = self.0.spectra(&modes(modes_list)?, hours).map_err(|e| error("bad_input", &e.to_string(), &[e]))?;
        Ok(ridelab_model::spectrum::csv(&sp))
    }

    /// Draw the pressure loop's root locus (`all`: every pole, else zoomed on those that
    /// matter); returns JSON `{gain, tau, damping, branches: [{tau, best_gain, best_damping}]}`.
    #[wasm_bindgen(js_name = drawLocus)]
    pub fn draw_locus(&self, canvas_id: &str, scale: f64, all: bool) -> Result<String, JsValue> {
        let (spec, summary) = self.0.locus(scale, all).map_err(|e| error("run_failed", &e.to_string(), &[]))?;
        drawn(charts::draw_locus(&canvas(canvas_id)?.into_drawing_area(), &spec))?;
        Ok(json(&summary))
    }
}
