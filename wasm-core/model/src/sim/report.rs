//! The report that `ridelab run`, the API and the browser share: each mode's run on one
//! scenario and road, the reductions against no control, measured fits and spectra; and its CSV.

use crate::measured::Measured;
use crate::metrics::reductions;
use crate::modes::Mode;
use crate::numerics::integrate::RunError;
use crate::scenario::Scenario;
use crate::series::{Series, UNITS};
use crate::sim::run::{run_cancellable, ModeResult};
use crate::validate::FieldError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The report that `ridelab run`, the API and the browser share.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub model_version: String,
    pub scenario: Scenario,
    /// Series units.
    pub units: BTreeMap<String, String>,
    pub results: BTreeMap<Mode, ModeResult>,
    /// For each mode other than `none` (when `none` ran): each metric's change against `none`, %.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub reductions: BTreeMap<Mode, BTreeMap<String, f64>>,
    /// With a measured run: how each mode's simulation matches it, signal by signal.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub measured: BTreeMap<Mode, Vec<crate::measured::SignalFit>>,
    /// When asked for: each mode's cab-acceleration spectra and daily exposure.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub spectra: BTreeMap<Mode, crate::spectrum::Spectra>,
    /// The scenario's values outside their plausible ranges ([`crate::plausible`]): accepted
    /// and run, but most likely a unit slip.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<crate::plausible::Warning>,
}

/// Options of a report.
#[derive(Clone, Copy, Debug)]
pub struct ReportOptions {
    /// Include the series.
    pub series: bool,
    /// Keep every k-th output sample (1: all).
    pub decimate: usize,
    /// With a daily ride time, h: each mode's spectra and daily exposure ([`crate::spectrum`]).
    pub spectra: Option<f64>,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions { series: true, decimate: 1, spectra: None }
    }
}

/// The longest daily ride time the spectra's exposure takes, h.
pub const SPECTRA_HOURS_MAX: f64 = 24.0;

/// A daily ride time for the spectra's exposure, h: above 0, at most [`SPECTRA_HOURS_MAX`]
/// (an error naming `spectra`). The one rule of every front end.
pub fn check_spectra_hours(hours: f64) -> Result<f64, FieldError> {
    if hours > 0.0 && hours <= SPECTRA_HOURS_MAX {
        Ok(hours)
    } else {
        Err(FieldError {
            path: "spectra".into(),
            rule: format!("a daily ride time in hours: above 0, at most {SPECTRA_HOURS_MAX}"),
        })
    }
}

impl ReportOptions {
    /// Options as a front end is given them, checked: `decimate` at least 1, `spectra` a daily
    /// ride time ([`check_spectra_hours`]). Errors name the field.
    pub fn checked(series: bool, decimate: usize, spectra: Option<f64>) -> Result<ReportOptions, FieldError> {
        if decimate == 0 {
            return Err(FieldError { path: "decimate".into(), rule: "must be >= 1".into() });
        }
        let spectra = spectra.map(check_spectra_hours).transpose()?;
        Ok(ReportOptions { series, decimate, spectra })
    }

    /// Whether a report's runs keep their full-rate series: for the series, a measured run's
    /// fit or the spectra (what its memory and its sample limit count).
    pub fn keeps_series(&self, measured: bool) -> bool {
        self.series || measured || self.spectra.is_some()
    }
}

/// What one mode's part of a report ([`mode_parts`]) depends on, as a key: that mode's inputs
/// ([`Scenario::for_mode`]: the other controllers' parameters do not count), the mode, the
/// options (the decimation only with series) and the measured run. Runs are deterministic, so
/// equal keys have equal parts: the one reuse rule of the browser's session and the server's
/// cache.
pub fn part_key(s: &Scenario, mode: Mode, opts: ReportOptions, measured: Option<&Measured>) -> String {
    key(&(&s.for_mode(mode), mode), opts, measured)
}

/// The key of a whole report: the scenario, the modes, the options and the measured run.
pub fn report_key(s: &Scenario, modes: &[Mode], opts: ReportOptions, measured: Option<&Measured>) -> String {
    key(&(s, modes), opts, measured)
}

/// A key of `what` under `opts` and the measured run: the decimation counts only with series
/// (without them the output does not depend on it).
fn key(what: &impl Serialize, opts: ReportOptions, measured: Option<&Measured>) -> String {
    let decimate = if opts.series { opts.decimate } else { 1 };
    serde_json::to_string(&(what, opts.series, decimate, measured, opts.spectra))
        .expect("a scenario and a measured run serialize")
}

fn decimate(s: &Series, k: usize) -> Series {
    if k <= 1 {
        return s.clone();
    }
    s.map(|v| v.iter().step_by(k).copied().collect())
}

/// Run each mode on the same scenario and road; add reductions against `none`.
///
/// Natively the modes run in parallel (rayon); each run is independent, so the report is the
/// same bits as a sequential one, and the first failing mode in `modes` order is the error.
pub fn report(s: &Scenario, modes: &[Mode], opts: ReportOptions) -> Result<Report, RunError> {
    report_against(s, modes, opts, None)
}

/// [`report`], and with a measured run each mode's fit to it (on the full-rate series, before
/// decimation). The scenario should be the measured run's ([`ridelab_analysis::calibrate::scenario_for`]).
pub fn report_against(
    s: &Scenario,
    modes: &[Mode],
    opts: ReportOptions,
    measured: Option<&crate::measured::Measured>,
) -> Result<Report, RunError> {
    report_cancellable(s, modes, opts, measured, None)
}

/// [`report_against`] whose runs stop soon after `cancel` is set ([`run_cancellable`]).
pub fn report_cancellable(
    s: &Scenario,
    modes: &[Mode],
    opts: ReportOptions,
    measured: Option<&crate::measured::Measured>,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Result<Report, RunError> {
    let parts = mode_parts(s, modes, opts, measured, cancel)?;
    Ok(assemble(s, modes.iter().copied().zip(parts).collect()))
}

/// One mode's part of a report: its result (series decimated as asked) and, with a measured
/// run, its fit to it (on the full-rate series). A function of [`Scenario::for_mode`], the
/// mode, the options and the measured run only, so a front end may reuse it across reports.
#[derive(Clone, Debug, PartialEq)]
pub struct ModePart {
    pub result: ModeResult,
    pub fit: Option<Vec<crate::measured::SignalFit>>,
    pub spectra: Option<crate::spectrum::Spectra>,
}

/// The parts of `modes` (in their order), natively in parallel: one task per mode, the
/// costliest first (PRC's gas law, then ARC's controller), so that on two cores PRC runs alone
/// while the other two share the second core. Each run is independent, so the parts are the
/// same bits as sequential ones; the first failing mode in `modes` order is the error.
pub fn mode_parts(
    s: &Scenario,
    modes: &[Mode],
    opts: ReportOptions,
    measured: Option<&crate::measured::Measured>,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Result<Vec<ModePart>, RunError> {
    let keep = opts.keeps_series(measured.is_some());
    let part = |m: Mode| -> Result<ModePart, RunError> {
        let r = run_cancellable(s, m, keep, cancel)?;
        let fit = measured.map(|meas| crate::measured::compare(meas, &r.series));
        let spectra = opts
            .spectra
            .map(|hours| crate::spectrum::spectra(&r.series.cabin_acc, &r.series.road_front, s.sim.output_dt, hours));
        let result = ModeResult { metrics: r.metrics, series: opts.series.then(|| decimate(&r.series, opts.decimate)) };
        Ok(ModePart { result, fit, spectra })
    };
    #[cfg(not(target_arch = "wasm32"))]
    let parts: Vec<Result<ModePart, RunError>> = {
        use rayon::prelude::*;
        let mut order: Vec<usize> = (0..modes.len()).collect();
        order.sort_by(|&a, &b| modes[b].info().cost.total_cmp(&modes[a].info().cost));
        let mut done: Vec<(usize, Result<ModePart, RunError>)> =
            order.par_iter().with_max_len(1).map(|&i| (i, part(modes[i]))).collect();
        done.sort_by_key(|(i, _)| *i);
        done.into_iter().map(|(_, r)| r).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let parts: Vec<Result<ModePart, RunError>> = modes.iter().map(|&m| part(m)).collect();
    parts.into_iter().collect()
}

/// The report of `s` from its modes' parts: units, the results, the reductions against `none`
/// (when it is among them) and the measured fits.
pub fn assemble(s: &Scenario, parts: Vec<(Mode, ModePart)>) -> Report {
    let mut results = BTreeMap::new();
    let mut fits = BTreeMap::new();
    let mut spectra = BTreeMap::new();
    for (m, p) in parts {
        if let Some(f) = p.fit {
            fits.insert(m, f);
        }
        if let Some(sp) = p.spectra {
            spectra.insert(m, sp);
        }
        results.insert(m, p.result);
    }
    let mut red = BTreeMap::new();
    if let Some(base) = results.get(&Mode::None) {
        for (m, r) in &results {
            if *m != Mode::None {
                red.insert(*m, reductions(&r.metrics, &base.metrics));
            }
        }
    }
    Report {
        model_version: crate::MODEL_VERSION.to_string(),
        scenario: s.clone(),
        units: UNITS.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(),
        results,
        reductions: red,
        measured: fits,
        spectra,
        warnings: crate::plausible::warnings(s),
    }
}

/// The report's series as one CSV table: `t`, then `<mode>.<series>` columns (modes that ran
/// with series; all share the time base).
pub fn report_csv(rep: &Report) -> String {
    use std::fmt::Write;
    let mut header = vec!["t".to_string()];
    let mut cols: Vec<&Vec<f64>> = Vec::new();
    let mut t: Option<&Vec<f64>> = None;
    for (mode, r) in &rep.results {
        if let Some(s) = &r.series {
            t.get_or_insert(&s.t);
            for (name, col) in s.columns().into_iter().skip(1) {
                header.push(format!("{}.{}", mode.name(), name));
                cols.push(col);
            }
        }
    }
    let mut out = header.join(",");
    out.push('\n');
    if let Some(t) = t {
        for i in 0..t.len() {
            let _ = write!(out, "{}", t[i]);
            for c in &cols {
                let _ = write!(out, ",{}", c[i]);
            }
            out.push('\n');
        }
    }
    out
}
