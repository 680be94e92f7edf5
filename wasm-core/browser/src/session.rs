//! A live session for an interactive front end (the browser app): the current scenario, the
//! last run of each mode, reused while the inputs it depends on ([`Scenario::for_mode`]) do
//! not change, a measured run to compare with, and the charts composed from them. Pure Rust
//! and natively tested; `wasm.rs` wraps it for the page without adding behaviour.

use crate::charts::{self, ChartKind, ChartSpec, LocusSpec};
use ridelab_model::measured::{Measured, SignalFit};
use ridelab_model::modes::Mode;
use ridelab_model::series::Series;
use ridelab_model::sim::{self, ModeResult, Report};
use ridelab_model::{Metrics, RunError, Scenario};
use serde::Serialize;
use std::collections::BTreeMap;

/// A mode's kept run.
#[derive(Clone, Debug)]
pub struct Run {
    pub metrics: Metrics,
    pub series: Series,
}

/// What [`Session::run`] answers: each mode's metrics or error, the reductions against no
/// control, and which modes were computed for it (the rest were reused).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub model_version: &'static str,
    pub results: BTreeMap<Mode, ModeSummary>,
    /// For ARC and PRC when no control ran: each metric's change against it, %.
    pub reductions: BTreeMap<Mode, BTreeMap<String, f64>>,
    /// Each mode's warnings ([`ridelab_analysis::diagnose`]: limit cycle, boom drift); only modes with any.
    pub warnings: BTreeMap<Mode, Vec<ridelab_analysis::diagnose::Warning>>,
    /// The ARC pressure loop's gain margin (design tools) when ARC is summarised and the loop
    /// has a stability limit.
    pub gain_margin: Option<ridelab_analysis::design::GainMargin>,
    pub recomputed: Vec<Mode>,
}

/// One mode's line of a [`Summary`].
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum ModeSummary {
    Ran { metrics: Metrics },
    Failed { error: String },
}

/// What [`Session::set_measured`] tells the front end about an imported run.
#[derive(Clone, Debug, Serialize)]
pub struct MeasuredInfo {
    pub samples: usize,
    /// s.
    pub duration: f64,
    pub signals: Vec<String>,
    /// The current scenario with the measured run's speed and road laid over it.
    pub scenario: Scenario,
}

/// The root locus drawn by [`Session::locus`]: the current K_f and τ, the damping ratio of the
/// least-damped closed-loop pole pair there, and each branch's best.
#[derive(Clone, Debug, Serialize)]
pub struct Locus {
    /// Current K_f, V·s/Pa (high-pass) or V/Pa, and τ, s.
    pub gain: f64,
    pub tau: f64,
    /// ζ of the least-damped oscillatory closed-loop pole at the current K_f (1: none oscillates).
    pub damping: f64,
    pub branches: Vec<LocusSummary>,
}

/// One branch of the root locus drawn by [`Session::locus`].
#[derive(Clone, Debug, Serialize)]
pub struct LocusSummary {
    /// Filter time constant τ of the branch, s.
    pub tau: f64,
    /// The filter gain K_f of best damping on the branch, V·s/Pa, and that damping ratio.
    pub best_gain: f64,
    pub best_damping: f64,
}

/// Runs kept to compare with (the page's kept runs and baseline): a name, the scenario they
/// ran and each mode's run, drawn dashed under the live runs while shown.
#[derive(Clone, Debug)]
pub struct Kept {
    pub name: String,
    pub scenario: Scenario,
    pub runs: BTreeMap<Mode, Run>,
    pub shown: bool,
}

pub struct Session {
    /// Kept runs, in the order kept.
    kept: Vec<Kept>,
    scenario: Scenario,
    /// Per mode, the key of the inputs its run depends on, computed once per scenario.
    keys: BTreeMap<Mode, String>,
    /// Per mode, the last run (or its error) and the key it was made for.
    runs: BTreeMap<Mode, (String, Result<Run, String>)>,
    measured: Option<Measured>,
}

/// A kept run's key: the core's reuse rule ([`sim::part_key`]) for a run with its full series.
fn key(s: &Scenario, mode: Mode) -> String {
    sim::part_key(s, mode, sim::ReportOptions::default(), None)
}

impl Default for Session {
    fn default() -> Self {
        Session::new()
    }
}

impl Session {
    /// A session on the default scenario, nothing run yet.
    pub fn new() -> Session {
        let scenario = Scenario::default();
        let keys = Mode::ALL.iter().map(|&m| (m, key(&scenario, m))).collect();
        Session { scenario, keys, runs: BTreeMap::new(), measured: None, kept: Vec::new() }
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Make `s` (validated by the caller) the current scenario; returns the modes whose kept
    /// run it leaves stale, in [`Mode::ALL`] order.
    pub fn set_scenario(&mut self, s: Scenario) -> Vec<Mode> {
        self.keys = Mode::ALL.iter().map(|&m| (m, key(&s, m))).collect();
        self.scenario = s;
        self.stale(&Mode::ALL)
    }

    fn key_of(&self, m: Mode) -> &str {
        &self.keys[&m]
    }

    fn is_fresh(&self, m: Mode) -> bool {
        self.runs.get(&m).is_some_and(|(k, _)| k == self.key_of(m))
    }

    /// Which of `modes` [`Session::run`] would compute afresh.
    pub fn stale(&self, modes: &[Mode]) -> Vec<Mode> {
        modes.iter().copied().filter(|&m| !self.is_fresh(m)).collect()
    }

    /// Bring `modes`' runs up to date and summarise them.
    pub fn run(&mut self, modes: &[Mode]) -> Summary {
        let mut recomputed = Vec::new();
        for m in self.stale(modes) {
            let r = sim::run(&self.scenario, m)
                .map(|r| Run { metrics: r.metrics, series: r.series })
                .map_err(|e| e.to_string());
            self.runs.insert(m, (self.key_of(m).to_string(), r));
            recomputed.push(m);
        }
        self.summary(modes, recomputed)
    }

    fn summary(&self, modes: &[Mode], recomputed: Vec<Mode>) -> Summary {
        let fresh = |m: Mode| self.runs.get(&m).filter(|(k, _)| k == self.key_of(m)).map(|(_, r)| r);
        let results = modes
            .iter()
            .map(|&m| {
                let line = match fresh(m) {
                    Some(Ok(r)) => ModeSummary::Ran { metrics: r.metrics.clone() },
                    Some(Err(e)) => ModeSummary::Failed { error: e.clone() },
                    None => ModeSummary::Failed { error: "not run".into() },
                };
                (m, line)
            })
            .collect();
        let mut reductions = BTreeMap::new();
        if let Some(Ok(base)) = fresh(Mode::None) {
            for &m in modes.iter().filter(|m| **m != Mode::None) {
                if let Some(Ok(r)) = fresh(m) {
                    reductions.insert(m, ridelab_model::metrics::reductions(&r.metrics, &base.metrics));
                }
            }
        }
        let gain_margin = if modes.contains(&Mode::Arc) {
            ridelab_analysis::design::gain_margin(&self.scenario).ok().flatten()
        } else {
            None
        };
        let warnings = modes
            .iter()
            .filter_map(|&m| match fresh(m) {
                Some(Ok(r)) => Some((
                    m,
                    ridelab_analysis::diagnose::warnings_with(&self.scenario, m, &r.metrics, &r.series, gain_margin),
                )),
                _ => None,
            })
            .filter(|(_, w)| !w.is_empty())
            .collect();
        Summary { model_version: ridelab_model::MODEL_VERSION, results, reductions, warnings, gain_margin, recomputed }
    }

    /// Take a run computed elsewhere (another session, a Web Worker) as `mode`'s run for the
    /// current scenario.
    pub fn load_run(&mut self, mode: Mode, run: Run) {
        self.runs.insert(mode, (self.key_of(mode).to_string(), Ok(run)));
    }

    /// Record that `mode`'s run for the current scenario failed elsewhere: nothing stale is
    /// drawn for it, and it does not count as needing a run.
    pub fn fail_run(&mut self, mode: Mode, message: &str) {
        self.runs.insert(mode, (self.key_of(mode).to_string(), Err(message.to_string())));
    }

    /// `mode`'s kept run for the current scenario, if it ran and succeeded.
    pub fn run_of(&self, mode: Mode) -> Option<&Run> {
        match self.runs.get(&mode) {
            Some((k, Ok(r))) if k == self.key_of(mode) => Some(r),
            _ => None,
        }
    }

    /// `mode`'s latest successful run, for the current scenario or, while its replacement is
    /// computing elsewhere (a Web Worker), for an earlier one: what the charts draw, so that a
    /// redraw in between does not drop the line.
    pub fn latest(&self, mode: Mode) -> Option<&Run> {
        match self.runs.get(&mode) {
            Some((_, Ok(r))) => Some(r),
            _ => None,
        }
    }

    /// `mode`'s kept run, packed for [`ridelab_model::series::unpack_run`] (None if there is none).
    pub fn packed(&self, mode: Mode) -> Option<Vec<f64>> {
        self.run_of(mode).map(|r| ridelab_model::series::pack_run(&r.metrics, &r.series))
    }

    /// One output series of `mode`'s latest run ([`Session::latest`]), by column name.
    pub fn series(&self, mode: Mode, name: &str) -> Option<&[f64]> {
        let r = self.latest(mode)?;
        r.series.columns().into_iter().find(|(n, _)| *n == name).map(|(_, v)| v.as_slice())
    }

    /// A vibration meter's reading through `mode`'s latest run: the 1-s running r.m.s. of the
    /// Wk-weighted cab acceleration at each output sample, m/s² ([`ridelab_model::metrics::running_aw`]).
    pub fn running_aw(&self, mode: Mode) -> Option<Vec<f64>> {
        let r = self.latest(mode)?;
        let dt = r.series.t.get(1).zip(r.series.t.first()).map_or(self.scenario.sim.output_dt, |(b, a)| b - a);
        Some(ridelab_model::metrics::running_aw(&r.series.cabin_acc, dt, 1.0))
    }

    /// The kept runs as the CLI's CSV table.
    pub fn csv(&self) -> String {
        let results = Mode::ALL
            .iter()
            .filter_map(|&m| self.run_of(m).map(|r| (m, r)))
            .map(|(m, r)| (m, ModeResult { metrics: r.metrics.clone(), series: Some(r.series.clone()) }))
            .collect();
        let rep = Report {
            model_version: ridelab_model::MODEL_VERSION.into(),
            scenario: self.scenario.clone(),
            units: BTreeMap::new(),
            results,
            reductions: BTreeMap::new(),
            measured: BTreeMap::new(),
            spectra: BTreeMap::new(),
            warnings: Vec::new(),
        };
        sim::report_csv(&rep)
    }

    /// Import a measured run to compare with (docs/model.md §16).
    pub fn set_measured(&mut self, m: Measured) -> MeasuredInfo {
        let info = MeasuredInfo {
            samples: m.t.len(),
            duration: m.t.last().copied().unwrap_or(0.0) - m.t.first().copied().unwrap_or(0.0),
            signals: m.signals.iter().map(|(n, _)| n.clone()).collect(),
            scenario: ridelab_analysis::calibrate::scenario_for(&self.scenario, &m),
        };
        self.measured = Some(m);
        info
    }

    pub fn clear_measured(&mut self) {
        self.measured = None;
    }

    /// How each of `modes`' kept runs matches the measured run (empty without one).
    pub fn measured_fit(&self, modes: &[Mode]) -> BTreeMap<Mode, Vec<SignalFit>> {
        let Some(m) = &self.measured else { return BTreeMap::new() };
        modes
            .iter()
            .filter_map(|&mode| self.latest(mode).map(|r| (mode, ridelab_model::measured::compare(m, &r.series))))
            .collect()
    }

    /// Time chart `kind` of `modes`' latest runs ([`Session::latest`]), with the measured run
    /// overlaid where it has the signal, and the shown kept runs of those modes under them.
    pub fn chart(&self, kind: ChartKind, modes: &[Mode], cursor: f64, scale: f64) -> ChartSpec<'_> {
        let runs: Vec<(Mode, &Series)> = modes.iter().filter_map(|&m| self.latest(m).map(|r| (m, &r.series))).collect();
        let alpha = ridelab_model::physics::hydraulics::Cylinders::new(&self.scenario.cylinder).alpha;
        let spec = charts::time_chart(kind, &runs, self.measured.as_ref().map(|m| (m, alpha)), cursor, scale);
        charts::with_kept(spec, kind, &self.kept_lines(modes))
    }

    /// A chart of output series `name` ([`charts::signals`]) of `modes`' latest runs, the
    /// shown kept runs of those modes under them; None for a name that is no series.
    pub fn signal_chart(&self, name: &str, modes: &[Mode], cursor: f64, scale: f64) -> Option<ChartSpec<'_>> {
        let runs: Vec<(Mode, &Series)> = modes.iter().filter_map(|&m| self.latest(m).map(|r| (m, &r.series))).collect();
        charts::signal_chart(name, &runs, &self.kept_lines(modes), cursor, scale)
    }

    /// The shown kept runs of `modes`: each set's name, the mode and its series.
    fn kept_lines(&self, modes: &[Mode]) -> Vec<(&str, Mode, &Series)> {
        self.kept
            .iter()
            .filter(|k| k.shown)
            .flat_map(|k| modes.iter().filter_map(|m| k.runs.get(m).map(|r| (k.name.as_str(), *m, &r.series))))
            .collect()
    }

    /// Keep the current runs of `modes` (those that ran) under `name`, shown; returns what was
    /// kept. Nothing is kept when none of them has a current run.
    pub fn keep(&mut self, name: &str, modes: &[Mode]) -> Option<&Kept> {
        let runs: BTreeMap<Mode, Run> = modes.iter().filter_map(|&m| self.run_of(m).map(|r| (m, r.clone()))).collect();
        if runs.is_empty() {
            return None;
        }
        self.kept.push(Kept { name: name.to_string(), scenario: self.scenario.clone(), runs, shown: true });
        self.kept.last()
    }

    /// The kept runs, in the order kept.
    pub fn kept(&self) -> &[Kept] {
        &self.kept
    }

    /// Show or hide kept set `i`; false if there is none.
    pub fn show_kept(&mut self, i: usize, shown: bool) -> bool {
        self.kept.get_mut(i).map(|k| k.shown = shown).is_some()
    }

    /// Rename kept set `i` (its lines' legend); false if there is none.
    pub fn rename_kept(&mut self, i: usize, name: &str) -> bool {
        self.kept.get_mut(i).map(|k| k.name = name.to_string()).is_some()
    }

    /// Let kept set `i` go; false if there is none.
    pub fn drop_kept(&mut self, i: usize) -> bool {
        (i < self.kept.len()).then(|| self.kept.remove(i)).is_some()
    }

    /// The kept runs' metrics as CSV: a row per kept set and mode (the current runs first, as
    /// "current"), a column per metric in the metrics table's order, SI units in the header.
    pub fn kept_csv(&self) -> String {
        use ridelab_model::metrics::METRICS;
        let mut out = String::from("run,mode");
        for d in METRICS.iter() {
            out.push_str(&format!(",{} ({})", d.name, d.unit));
        }
        out.push('\n');
        let current: BTreeMap<Mode, Run> =
            Mode::ALL.iter().filter_map(|&m| self.run_of(m).map(|r| (m, r.clone()))).collect();
        let sets = std::iter::once(("current", &current)).chain(self.kept.iter().map(|k| (k.name.as_str(), &k.runs)));
        for (name, runs) in sets {
            for (m, r) in runs {
                let cell = name.replace('"', "\"\"");
                out.push_str(&format!("\"{cell}\",{}", m.name()));
                for v in r.metrics.values() {
                    out.push_str(&format!(",{v}"));
                }
                out.push('\n');
            }
        }
        out
    }

    /// The spectra of `modes`' latest runs ([`ridelab_model::spectrum`]) for `hours` of daily ride.
    pub fn spectra(
        &self,
        modes: &[Mode],
        hours: f64,
    ) -> Result<BTreeMap<Mode, ridelab_model::spectrum::Spectra>, ridelab_model::FieldError> {
        let hours = sim::check_spectra_hours(hours)?;
        let dt = self.scenario.sim.output_dt;
        Ok(modes
            .iter()
            .filter_map(|&m| {
                self.latest(m).map(|r| {
                    (m, ridelab_model::spectrum::spectra(&r.series.cabin_acc, &r.series.road_front, dt, hours))
                })
            })
            .collect())
    }

    /// Root locus of the pressure loop (design tools, with the valve's dynamics) for the
    /// current filter at τ/3, τ and 3τ, the current K_f's poles marked.
    pub fn locus(&self, scale: f64, all: bool) -> Result<(LocusSpec<'static>, Locus), RunError> {
        use ridelab_analysis::design::{
            closed_loop_poles, dominant_damping, gain_margin, hydraulic_plant, loop_transfer, root_locus, PlantMass,
        };
        let s = &self.scenario;
        let plant = hydraulic_plant(s, PlantMass::Reflected)?;
        let tau = s.arc.filter_tau;
        let g = |t: f64| loop_transfer(&plant, s, s.arc.filter, t, true);
        let branches = root_locus(g, &[tau / 3.0, tau, tau * 3.0], 1e-10, 1e-5, 90);
        let colors = charts::LOCUS_COLORS;
        // The loop's gain is K_f times the larger of the lowering and raising gains (the side
        // that limits, as the gain margin takes it).
        let side = s.arc.lowering_gain.max(s.arc.raising_gain);
        let current = closed_loop_poles(&g(tau), s.arc.filter_gain * side);
        // The sampled loop's limit (its half-sample delay counted, as the gain margin) and the
        // gain 6 dB under it, at their poles on this branch (the locus itself is the
        // continuous loop's, so the limit's poles lie left of the imaginary axis).
        let margin = gain_margin(s)?;
        let at = |k: f64| closed_loop_poles(&g(tau), k).iter().map(|z| [z.re, z.im]).collect::<Vec<_>>();
        let gains = margin
            .map(|m| {
                let k = m.critical_gain;
                vec![
                    (format!("6 dB margin: K_f = {}", charts::format_number(k / 2.0, 3)), at(k / 2.0 * side)),
                    (format!("limit (sampled loop): K_f = {}", charts::format_number(k, 3)), at(k * side)),
                ]
            })
            .unwrap_or_default();
        let spec = LocusSpec {
            title: "Root locus of the pressure loop as K_f grows (× : current K_f)",
            branches: branches
                .iter()
                .zip(colors)
                .map(|(b, c)| (format!("τ = {:.4} s", b.tau), c, b.poles.iter().flatten().copied().collect()))
                .collect(),
            marked: current.iter().map(|z| [z.re, z.im]).collect(),
            gains,
            all,
            scale,
        };
        let branches = branches
            .iter()
            .map(|b| LocusSummary { tau: b.tau, best_gain: b.best_gain, best_damping: b.best_damping })
            .collect();
        Ok((spec, Locus { gain: s.arc.filter_gain, tau, damping: dominant_damping(&current), branches }))
    }
}
