//! Auto-tuning of the ride controller: CMA-ES (the `cmaes` crate, chosen by the comparison of
//! docs/model.md §19.3) over any subset of the tunables, in their natural scales, with
//! objectives from the metrics table aggregated over a scenario set (the mean or the worst
//! case), constraints, and the Pareto front gathered over several Chebyshev scalarisations.
//! docs/model.md §19.
//!
//! Each candidate runs ARC on every scenario of the set; no control runs once per scenario
//! (the controller's gains do not touch it). A generation's candidates are evaluated together:
//! their runs (and their 6 dB margin runs) in ensemble lanes, spread over the caller's thread
//! pool ([`Problem::evaluate_batch`]). The result depends on the seed only, not on the number
//! of threads or on which runs share an ensemble (each lane is its single run, bit for bit):
//! every evaluated point enters the archive in an order fixed by its coordinates.
//!
//! Native only (the browser asks the server: a tuning takes seconds to minutes of CPU). Its
//! own crate beside the core: the optimiser's generic code is compiled once, unoptimised in
//! development builds (a tuning's time is in the core's runs, which are optimised).

use nalgebra::DVector;
use ridelab_analysis::diagnose::{saturated_share, SATURATED_LEVEL, SATURATED_SHARE};
use ridelab_analysis::robust::Uncertain;
pub use ridelab_model::metrics::ObjectiveDef;
use ridelab_model::metrics::{change_pct, objective_defs, MetricDef, Metrics, METRICS, VALVE_EFFORT};
use ridelab_model::modes::Mode;
use ridelab_model::scenario::Scenario;
use ridelab_model::series::Columns;
use ridelab_model::sim::{run_ensemble_with, Run, ENSEMBLE_LANES};
use ridelab_model::tunables::TUNABLES;
use ridelab_model::validate::{validate, FieldError, ScenarioError};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// One free parameter: a tunable's path and its search range (SI; default: the tunables
/// table's range, searched in ln space where the table's slider is logarithmic).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Free {
    pub path: String,
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default)]
    pub max: Option<f64>,
}

/// How an objective's per-scenario values combine over the set.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Aggregate {
    /// The mean over the set.
    #[default]
    Mean,
    /// The largest (worst) value over the set.
    Worst,
}

/// One objective, minimised: a name from [`objective_defs`] and its aggregate.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Objective {
    pub metric: String,
    #[serde(default)]
    pub aggregate: Aggregate,
}

/// An upper limit on an objective's value over the set: a constraint.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limit {
    pub metric: String,
    #[serde(default)]
    pub aggregate: Aggregate,
    /// At most this value, in the objective's unit (% change, deg or V).
    pub max: f64,
}

fn default_drift() -> Option<f64> {
    Some(ridelab_analysis::diagnose::DRIFT_DEG)
}
fn default_stroke() -> Option<f64> {
    Some(0.01)
}
fn yes() -> bool {
    true
}

/// What a candidate must hold on every scenario of the set to enter the front.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constraints {
    /// |boom final deviation| at most, deg (default 1.0, where the app warns of drift;
    /// null: no limit).
    #[serde(default = "default_drift")]
    pub boom_drift_max_deg: Option<f64>,
    /// No sustained limit cycle: the valve command within 95 % of its limit for at most 10 % of
    /// the run's last quarter (default true; docs/model.md §8.1).
    #[serde(default = "yes")]
    pub no_limit_cycle: bool,
    /// The piston stays at least this far from either end of its stroke, m (default 0.01;
    /// null: no limit).
    #[serde(default = "default_stroke")]
    pub stroke_margin_min: Option<f64>,
    /// A 6 dB gain margin: with K_f, K_p and K_d doubled the loop still comes to rest
    /// (`study::settles`; default false: it costs one more run per scenario).
    #[serde(default)]
    pub gain_margin: bool,
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints {
            boom_drift_max_deg: default_drift(),
            no_limit_cycle: true,
            stroke_margin_min: default_stroke(),
            gain_margin: false,
        }
    }
}

/// A parameter varied across the set: every scenario is taken at each value (SI), in a
/// Cartesian product with the other varied parameters.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    pub path: String,
    pub values: Vec<f64>,
}

/// A Monte Carlo set: every scenario is replaced by `samples` draws of its uncertain physics
/// (robust tuning; the draws of `robust::draw`, default distributions of docs/model.md §17).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloSet {
    pub samples: usize,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub uncertain: Option<Vec<Uncertain>>,
}

fn default_objectives() -> Vec<Objective> {
    ridelab_model::metrics::DEFAULT_OBJECTIVES
        .iter()
        .map(|m| Objective { metric: m.to_string(), aggregate: Aggregate::Mean })
        .collect()
}
fn default_evaluations() -> usize {
    400
}

/// A member of the scenario set: a preset (default case1) or a scenario over the defaults,
/// then dotted overrides, as a run request's.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetMember {
    #[serde(default)]
    pub preset: Option<String>,
    /// A scenario over the defaults (its fields replace theirs).
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(with = "Option<ridelab_model::Scenario>"))]
    pub scenario: Option<serde_json::Value>,
    /// Dotted-path overrides (`{"payload.mass": 2000}`).
    #[serde(default)]
    pub set: std::collections::BTreeMap<String, serde_json::Value>,
    /// How results name it (default: the preset's name, or `scenario`, with its overrides).
    #[serde(default)]
    pub label: Option<String>,
}

impl SetMember {
    /// The member's label and validated scenario; errors prefixed `scenarios[i].`.
    pub fn resolve(&self, i: usize) -> Result<(String, Scenario), ScenarioError> {
        let at = format!("scenarios[{i}].");
        let base = match (&self.preset, &self.scenario) {
            (Some(_), Some(_)) => {
                return Err(invalid(format!("scenarios[{i}]"), "give `preset` or `scenario`, not both"))
            }
            (Some(name), None) => ridelab_model::presets::preset(name).ok_or_else(|| {
                let known: Vec<&str> = ridelab_model::presets::PRESETS.iter().map(|p| p.name).collect();
                invalid(format!("{at}preset"), format!("unknown preset `{name}`; known: {}", known.join(", ")))
            })?,
            (None, _) => Scenario::default(),
        };
        let overrides: Vec<(String, String)> = self.set.iter().map(|(k, v)| (k.clone(), v.to_string())).collect();
        let s = ridelab_model::validate::resolve(&base, self.scenario.as_ref(), &overrides)
            .map_err(|e| e.prefixed(&format!("{at}scenario."), &format!("{at}set.")))?;
        let mut label = self.label.clone().unwrap_or_else(|| {
            self.preset
                .clone()
                .unwrap_or_else(|| if self.scenario.is_some() { "scenario".into() } else { "case1".into() })
        });
        if self.label.is_none() {
            for (k, v) in &self.set {
                label.push_str(&format!(" {k}={v}"));
            }
        }
        Ok((label, s))
    }
}

fn default_set() -> Vec<SetMember> {
    vec![SetMember { preset: Some("case1".into()), ..Default::default() }]
}

/// A tuning: the scenario set, the free parameters, the objectives and constraints, the budget.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneSpec {
    /// The scenario set's bases (default: case 1), expanded by `vary` and `monte_carlo`.
    #[serde(default = "default_set")]
    pub scenarios: Vec<SetMember>,
    /// The free parameters (1 to 9): ARC's tunables, and the valve's ω_n as a what-if.
    pub tunables: Vec<Free>,
    /// What to minimise (1 to 3; default: ISO a_w and p_L RMS, both the mean over the set).
    #[serde(default = "default_objectives")]
    pub objectives: Vec<Objective>,
    #[serde(default)]
    pub constraints: Constraints,
    /// Upper limits on objectives, as constraints (the ε-constraint method: minimise a_w with
    /// p_L RMS no worse than a given change).
    #[serde(default)]
    pub limits: Vec<Limit>,
    /// Parameters varied across the set (a payload range, a speed range, road seeds).
    #[serde(default)]
    pub vary: Vec<Vary>,
    /// Replace every scenario by Monte Carlo draws (robust tuning).
    #[serde(default)]
    pub monte_carlo: Option<MonteCarloSet>,
    /// Most candidate evaluations (each runs ARC on the whole set; default 400).
    #[serde(default = "default_evaluations")]
    pub max_evaluations: usize,
    /// CMA-ES population per generation (default 4 + ⌊3 ln n⌋ for n free parameters).
    #[serde(default)]
    pub population: Option<usize>,
    /// Divisions H of the weight simplex: C(H + m − 1, m − 1) scalarisations for m objectives
    /// (default: the most up to 5 for two objectives, 3 for three, whose generations
    /// `max_evaluations` holds after the reference run; one objective has one).
    #[serde(default)]
    pub divisions: Option<usize>,
    /// CMA-ES runs per scalarisation, each from the best feasible point so far (default 3;
    /// a run that finds nothing feasible halves the next one's step).
    #[serde(default)]
    pub restarts: Option<usize>,
    /// CMA-ES's initial step, as a share of each free parameter's range (default 0.05: a
    /// search around the set's own gains; 0.3 for a global one).
    #[serde(default)]
    pub step: Option<f64>,
    /// Seed of the search.
    #[serde(default)]
    pub seed: u64,
}

/// A tunable the tuner may free ([`TunableDef::tune`](ridelab_model::tunables::TunableDef::tune)).
fn tunable(path: &str) -> Option<&'static ridelab_model::tunables::TunableDef> {
    TUNABLES.iter().find(|d| d.path == path && d.tune)
}

/// A free parameter's field in the scenario.
fn field<'a>(s: &'a mut Scenario, path: &str) -> &'a mut f64 {
    let a = &mut s.arc;
    match path {
        "arc.filter_gain" => &mut a.filter_gain,
        "arc.filter_tau" => &mut a.filter_tau,
        "arc.lowering_gain" => &mut a.lowering_gain,
        "arc.raising_gain" => &mut a.raising_gain,
        "arc.kp" => &mut a.kp,
        "arc.kd" => &mut a.kd,
        "arc.period" => &mut a.period,
        "arc.threshold" => &mut a.threshold,
        "valve.natural_frequency" => &mut s.valve.natural_frequency,
        _ => unreachable!("checked against the tunables table"),
    }
}

/// A free parameter as searched: its SI range and scale.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeInfo {
    pub path: String,
    pub label: String,
    /// SI unit (the tunables table shows it ×`scale` in `unit`).
    pub unit: String,
    pub min: f64,
    pub max: f64,
    /// Searched in ln space.
    pub log: bool,
}

impl FreeInfo {
    /// The SI value at normalised coordinate z ∈ [0, 1].
    pub fn value(&self, z: f64) -> f64 {
        // The bounds exactly at the box's faces (exp∘ln is not the identity in floating point).
        if z <= 0.0 {
            return self.min;
        }
        if z >= 1.0 {
            return self.max;
        }
        let v = if self.log {
            (self.min.ln() + z * (self.max.ln() - self.min.ln())).exp()
        } else {
            self.min + z * (self.max - self.min)
        };
        v.clamp(self.min, self.max)
    }
    /// The normalised coordinate of an SI value (clamped into the range).
    pub fn coordinate(&self, v: f64) -> f64 {
        let z = if self.log {
            (v.max(self.min).ln() - self.min.ln()) / (self.max.ln() - self.min.ln())
        } else {
            (v - self.min) / (self.max - self.min)
        };
        z.clamp(0.0, 1.0)
    }
}

/// An objective as computed: its definition and aggregate.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectiveInfo {
    pub metric: String,
    pub label: String,
    pub unit: String,
    pub aggregate: Aggregate,
}

/// An evaluated candidate.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// The free parameters' SI values, in the tunables' order.
    pub values: Vec<f64>,
    /// The objectives' values, in their order (None: a run failed).
    pub objectives: Vec<Option<f64>>,
    /// Every constraint held on every scenario and every run ran.
    pub feasible: bool,
    /// The constraints that did not hold, in words (the first scenario that broke each).
    pub violations: Vec<String>,
}

impl Point {
    /// The values as `set` overrides (`{"arc.filter_gain": 1.5e-7, ...}`).
    pub fn set(&self, tunables: &[FreeInfo]) -> std::collections::BTreeMap<String, f64> {
        tunables.iter().zip(&self.values).map(|(t, v)| (t.path.clone(), *v)).collect()
    }
}

/// Live progress of a tuning (after every generation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Progress {
    pub evaluations: usize,
    pub max_evaluations: usize,
    /// The evaluations the tuning makes ([`Problem::planned_evaluations`]): what the progress
    /// is a fraction of.
    pub planned: usize,
    /// The scalarisation being searched (1-based) and how many there are.
    pub direction: usize,
    pub directions: usize,
    /// Feasible candidates so far.
    pub feasible: usize,
    /// The current Pareto front.
    pub front: Vec<Point>,
}

/// The result of a tuning.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TuneResult {
    pub optimiser: String,
    pub tunables: Vec<FreeInfo>,
    pub objectives: Vec<ObjectiveInfo>,
    /// The scenario set's members, by label.
    pub scenarios: Vec<String>,
    /// The set's own gains (the first scenario's), evaluated as the start of the search.
    pub reference: Point,
    /// The feasible candidates that no other feasible candidate dominates, by the first
    /// objective ascending.
    pub front: Vec<Point>,
    pub evaluations: usize,
    /// The evaluations asked for, and those planned in whole generations of `population`
    /// candidates ([`Problem::planned_evaluations`]; fewer are made only when a search stops
    /// early, its reason in `termination`).
    pub max_evaluations: usize,
    pub planned: usize,
    pub population: usize,
    pub feasible: usize,
    pub directions: usize,
    pub seed: u64,
    /// Why each scalarisation's search stopped (CMA-ES's termination reasons).
    pub termination: Vec<String>,
}

impl TuneResult {
    /// The front point best in objective `k`.
    pub fn best(&self, k: usize) -> Option<&Point> {
        self.front.iter().min_by(|a, b| {
            let key = |p: &Point| p.objectives[k].unwrap_or(f64::INFINITY);
            key(a).total_cmp(&key(b))
        })
    }
}

/// Why a tuning could not run or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error("{0}")]
    Invalid(#[from] ScenarioError),
    #[error("the tuning was cancelled after {evaluations} evaluations")]
    Cancelled { evaluations: usize },
    #[error("{0}")]
    Run(String),
}

fn invalid(path: impl Into<String>, rule: impl Into<String>) -> ScenarioError {
    ScenarioError::single(path, rule)
}

/// CMA-ES's default initial step (share of each range).
pub const DEFAULT_STEP: f64 = 0.05;

/// Most scenarios in a set (each candidate runs them all).
pub const MAX_SET: usize = 64;

/// One member of the scenario set.
struct Member {
    label: String,
    scenario: Scenario,
}

/// A checked tuning: the set, the free parameters and the objectives, ready to run.
pub struct Problem {
    members: Vec<Member>,
    /// Each member's no-control metrics, run once when the tuning starts.
    baseline: std::sync::OnceLock<Result<Vec<Metrics>, String>>,
    /// The objectives' scales and utopia point, for [`Problem::cost`].
    normalised: std::sync::OnceLock<(Vec<f64>, Vec<f64>)>,
    tunables: Vec<FreeInfo>,
    /// The objectives, then the limited measures (one per limit, in order).
    objectives: Vec<(ObjectiveInfo, Option<&'static MetricDef>)>,
    /// Each limit's largest value.
    limits: Vec<f64>,
    constraints: Constraints,
    max_evaluations: usize,
    population: usize,
    weights: Vec<Vec<f64>>,
    /// Each weight vector's index in the whole lattice (its search's seed; see [`Problem::split`]).
    direction_ids: Vec<usize>,
    /// Scalarisations in the whole lattice.
    lattice: usize,
    seed: u64,
    step: f64,
    restarts: usize,
    /// The start: the first scenario's own values, normalised.
    start: Vec<f64>,
}

/// The weight vectors of the simplex lattice with `h` divisions in `m` objectives (Das and
/// Dennis), in lexicographic order.
pub fn simplex_lattice(m: usize, h: usize) -> Vec<Vec<f64>> {
    fn rec(m: usize, left: usize, h: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<f64>>) {
        if cur.len() == m - 1 {
            cur.push(left);
            out.push(cur.iter().map(|&k| if h == 0 { 1.0 / m as f64 } else { k as f64 / h as f64 }).collect());
            cur.pop();
            return;
        }
        for k in (0..=left).rev() {
            cur.push(k);
            rec(m, left - k, h, cur, out);
            cur.pop();
        }
    }
    let mut out = Vec::new();
    if m > 0 {
        rec(m, h, h, &mut Vec::new(), &mut out);
    }
    out
}

/// Expand the bases by the spec's `vary` and `monte_carlo`, each member validated; the default
/// uncertainty leaves out the `free` parameters (the tuner sets them).
fn expand(
    bases: Vec<(String, Scenario)>,
    spec: &TuneSpec,
    free: &[&str],
) -> Result<Vec<(String, Scenario)>, ScenarioError> {
    let mut set = bases;
    for (i, v) in spec.vary.iter().enumerate() {
        if v.values.is_empty() || v.values.iter().any(|x| !x.is_finite()) {
            return Err(invalid(format!("vary[{i}].values"), "must be one or more finite numbers"));
        }
        let mut next = Vec::new();
        for (label, s) in &set {
            for x in &v.values {
                if next.len() >= MAX_SET {
                    return Err(invalid("vary", format!("the scenario set may hold at most {MAX_SET} scenarios")));
                }
                // Whole numbers as integers (a count or a seed field takes no `2e0`).
                let text = if x.fract() == 0.0 && x.abs() < 1e15 { format!("{}", *x as i64) } else { format!("{x:e}") };
                let s = ridelab_model::validate::apply_overrides(s, &[(v.path.clone(), text)])
                    .map_err(|e| invalid(format!("vary[{i}]"), format!("{label} at {}: {e}", v.path)))?;
                next.push((format!("{label} {}={x}", v.path), s));
            }
        }
        set = next;
    }
    if let Some(mc) = &spec.monte_carlo {
        if mc.samples == 0 || mc.samples.checked_mul(set.len()).is_none_or(|n| n > MAX_SET) {
            return Err(invalid(
                "monte_carlo.samples",
                format!("must be 1 or more, with at most {MAX_SET} scenarios in the whole set"),
            ));
        }
        let mut next = Vec::new();
        for (label, s) in &set {
            let robust = ridelab_analysis::robust::RobustSpec {
                samples: mc.samples,
                seed: mc.seed,
                uncertain: mc.uncertain.clone(),
                modes: None,
            };
            let (mut list, _) = ridelab_analysis::robust::check(s, &robust).map_err(|e| e.prefixed("monte_carlo"))?;
            list.retain(|u| !free.contains(&u.path.as_str()));
            for k in 0..mc.samples as u64 {
                let draw = ridelab_analysis::robust::draw(s, &list, mc.seed, k);
                let s = ridelab_model::validate::apply_overrides(s, &draw).map_err(|e| e.prefixed("monte_carlo"))?;
                next.push((format!("{label} #{k}"), s));
            }
        }
        set = next;
    }
    if set.is_empty() || set.len() > MAX_SET {
        return Err(invalid("scenarios", format!("must hold 1 to {MAX_SET} scenarios (after vary and monte_carlo)")));
    }
    Ok(set)
}

/// Check a spec and resolve its scenario set (cheap: nothing runs); `Problem::work_seconds`
/// then says what it costs.
pub fn prepare(spec: &TuneSpec) -> Result<Problem, TuneError> {
    let bases = spec.scenarios.iter().enumerate().map(|(i, m)| m.resolve(i)).collect::<Result<Vec<_>, _>>()?;
    prepare_with(bases, spec)
}

/// [`prepare`] over base scenarios given as (label, scenario) instead of `spec.scenarios`.
pub fn prepare_with(bases: Vec<(String, Scenario)>, spec: &TuneSpec) -> Result<Problem, TuneError> {
    let mut errors = Vec::new();
    let n = spec.tunables.len();
    if !(1..=9).contains(&n) {
        errors.push(FieldError { path: "tunables".into(), rule: "must name 1 to 9 tunables".into() });
    }
    let mut tunables = Vec::new();
    for (i, f) in spec.tunables.iter().enumerate() {
        let at = |k: &str| format!("tunables[{i}].{k}");
        let Some(d) = tunable(&f.path) else {
            let known: Vec<&str> = TUNABLES.iter().filter_map(|d| tunable(d.path).map(|d| d.path)).collect();
            errors.push(FieldError {
                path: at("path"),
                rule: format!("`{}` is not tunable here; known: {}", f.path, known.join(", ")),
            });
            continue;
        };
        if spec.tunables[..i].iter().any(|g| g.path == f.path) {
            errors.push(FieldError { path: at("path"), rule: format!("`{}` is named twice", f.path) });
        }
        let (lo, hi) = (d.min / d.scale, d.max / d.scale);
        let (min, max) = (f.min.unwrap_or(lo), f.max.unwrap_or(hi));
        let inside = |x: f64| x.is_finite() && x >= lo * (1.0 - 1e-12) && x <= hi * (1.0 + 1e-12);
        if !inside(min) {
            errors.push(FieldError {
                path: at("min"),
                rule: format!("must lie in the tunable's range [{lo:e}, {hi:e}] (SI)"),
            });
        } else if !inside(max) || max <= min {
            errors.push(FieldError { path: at("max"), rule: format!("must be above min and at most {hi:e} (SI)") });
        }
        tunables.push(FreeInfo {
            path: f.path.clone(),
            label: d.label.into(),
            unit: if d.scale == 1.0 { d.unit.into() } else { si_unit(d.path).into() },
            min,
            max,
            log: d.log,
        });
    }
    let defs = objective_defs();
    let m = spec.objectives.len();
    if !(1..=3).contains(&m) {
        errors.push(FieldError { path: "objectives".into(), rule: "must name 1 to 3 objectives".into() });
    }
    // Objectives, then the limits' measures (computed alike; the limits' values at the end).
    let mut objectives = Vec::new();
    let measures = spec.objectives.iter().map(|o| ("objectives", &o.metric, o.aggregate));
    let limited = spec.limits.iter().map(|l| ("limits", &l.metric, l.aggregate));
    for (k, (list, metric, aggregate)) in measures.chain(limited).enumerate() {
        let i = if k < m { k } else { k - m };
        match defs.iter().find(|d| d.name() == metric.as_str()) {
            None => errors.push(FieldError {
                path: format!("{list}[{i}].metric"),
                rule: format!(
                    "unknown objective `{metric}`; known: {}",
                    defs.iter().map(|d| d.name()).collect::<Vec<_>>().join(", ")
                ),
            }),
            Some(d) => {
                if k < m && spec.objectives[..i].iter().any(|p| &p.metric == metric && p.aggregate == aggregate) {
                    errors.push(FieldError { path: format!("objectives[{i}]"), rule: "is named twice".into() });
                }
                let info = ObjectiveInfo {
                    metric: d.name().into(),
                    label: d.metric.label.into(),
                    unit: d.unit.into(),
                    aggregate,
                };
                objectives.push((info, METRICS.iter().find(|x| x.name == d.name())));
            }
        }
    }
    if let Some(i) = spec.limits.iter().position(|l| !l.max.is_finite()) {
        errors.push(FieldError { path: format!("limits[{i}].max"), rule: "must be a finite number".into() });
    }
    let c = &spec.constraints;
    if c.boom_drift_max_deg.is_some_and(|x| !(x.is_finite() && x > 0.0)) {
        errors.push(FieldError { path: "constraints.boom_drift_max_deg".into(), rule: "must be > 0 (or null)".into() });
    }
    if c.stroke_margin_min.is_some_and(|x| !(x.is_finite() && x >= 0.0)) {
        errors
            .push(FieldError { path: "constraints.stroke_margin_min".into(), rule: "must be >= 0 m (or null)".into() });
    }
    if !(1..=100_000).contains(&spec.max_evaluations) {
        errors.push(FieldError { path: "max_evaluations".into(), rule: "must be 1 to 100000".into() });
    }
    let population = spec.population.unwrap_or(4 + (3.0 * (n.max(1) as f64).ln()).floor() as usize);
    if !(2..=200).contains(&population) {
        errors.push(FieldError { path: "population".into(), rule: "must be 2 to 200".into() });
    }
    // Without `divisions`: the most scalarisations up to the default (5 for two objectives, 3
    // for three) whose generations the budget holds after the reference run.
    let most = match m {
        2 => 5,
        3 => 3,
        _ => 0,
    };
    let fits = |h: usize| simplex_lattice(m, h).len() * population < spec.max_evaluations; // and the reference
    let h = spec.divisions.unwrap_or_else(|| (1..=most).rev().find(|&h| fits(h)).unwrap_or(most.min(1)));
    let step = spec.step.unwrap_or(DEFAULT_STEP);
    if !(step > 0.0 && step <= 1.0) {
        errors.push(FieldError { path: "step".into(), rule: "must be above 0 and at most 1".into() });
    }
    if spec.restarts.is_some_and(|r| !(1..=20).contains(&r)) {
        errors.push(FieldError { path: "restarts".into(), rule: "must be 1 to 20".into() });
    }
    if h > 12 {
        errors.push(FieldError { path: "divisions".into(), rule: "must be at most 12".into() });
    }
    if !errors.is_empty() {
        return Err(ScenarioError { errors }.into());
    }
    let weights = if m == 1 { vec![vec![1.0]] } else { simplex_lattice(m, h) };
    let need = 1 + weights.len() * population;
    if spec.max_evaluations < need {
        return Err(invalid(
            "max_evaluations",
            format!(
                "must be at least {need}: the reference, then a generation of {population} for each of the {} scalarisations",
                weights.len()
            ),
        )
        .into());
    }
    // A free parameter takes the candidate's value on every member: varying it too, or drawing
    // it, would be overwritten.
    let free = |path: &str| tunables.iter().position(|t| t.path == path);
    for (i, v) in spec.vary.iter().enumerate() {
        if let Some(j) = free(&v.path) {
            return Err(invalid(
                format!("vary[{i}].path"),
                format!("`{}` is free (tunables[{j}]): it cannot also vary", v.path),
            )
            .into());
        }
    }
    if let Some(list) = spec.monte_carlo.as_ref().and_then(|m| m.uncertain.as_ref()) {
        for (i, u) in list.iter().enumerate() {
            if let Some(j) = free(&u.path) {
                return Err(invalid(
                    format!("monte_carlo.uncertain[{i}].path"),
                    format!("`{}` is free (tunables[{j}]): it cannot also be drawn", u.path),
                )
                .into());
            }
        }
    }
    // The start (the reference) is the first base's own values, before any variation or draw.
    let Some(first) = bases.first().map(|(_, s)| s.clone()) else {
        return Err(invalid("scenarios", format!("must hold 1 to {MAX_SET} scenarios")).into());
    };
    let free_paths: Vec<&str> = tunables.iter().map(|t| t.path.as_str()).collect();
    let set = expand(bases, spec, &free_paths)?;
    if let Some(i) = ["arc.kp", "arc.kd", "arc.period", "arc.threshold"].iter().find_map(|p| {
        let free = tunables.iter().position(|t| t.path == *p)?;
        set.iter().any(|(_, s)| !s.arc.pd_enabled).then_some(free)
    }) {
        return Err(invalid(
            format!("tunables[{i}].path"),
            format!(
                "`{}` acts through the PD boom-angle loop, which is off in the set (arc.pd_enabled)",
                tunables[i].path
            ),
        )
        .into());
    }
    let start = tunables.iter().map(|t| t.coordinate(*field(&mut first.clone(), &t.path))).collect();
    let members = set.into_iter().map(|(label, scenario)| Member { label, scenario }).collect();
    Ok(Problem {
        members,
        baseline: std::sync::OnceLock::new(),
        normalised: std::sync::OnceLock::new(),
        tunables,
        objectives,
        limits: spec.limits.iter().map(|l| l.max).collect(),
        constraints: spec.constraints.clone(),
        max_evaluations: spec.max_evaluations,
        population,
        direction_ids: (0..weights.len()).collect(),
        lattice: weights.len(),
        weights,
        seed: spec.seed,
        step,
        restarts: spec.restarts.unwrap_or(3),
        start,
    })
}

/// The SI unit of a tunable shown in other units.
fn si_unit(path: &str) -> &'static str {
    match path {
        "valve.natural_frequency" => "rad/s",
        "road.speed" => "m/s",
        _ => "",
    }
}

/// What one scenario's ARC run gives: each objective's value, the broken constraints.
struct Outcome {
    objectives: Vec<f64>,
    violations: Vec<String>,
    /// Sum of the constraints' relative excesses (0 when all hold).
    excess: f64,
}

impl Problem {
    pub fn tunables(&self) -> &[FreeInfo] {
        &self.tunables
    }
    pub fn members(&self) -> Vec<String> {
        self.members.iter().map(|m| m.label.clone()).collect()
    }
    /// Each member's label and scenario (what every evaluation runs ARC on).
    pub fn member_scenarios(&self) -> impl Iterator<Item = (&str, &Scenario)> {
        self.members.iter().map(|m| (m.label.as_str(), &m.scenario))
    }
    pub fn max_evaluations(&self) -> usize {
        self.max_evaluations
    }

    /// How the budget is spent: restarts a scalarisation and evaluations a restart (whole
    /// generations of the population, at least ten generations a run so that CMA-ES adapts its
    /// step and covariance).
    fn plan(&self) -> (usize, usize) {
        let lambda = self.population;
        let share = (self.max_evaluations - 1) / self.weights.len().max(1);
        let runs = self.restarts.min(share / (10 * lambda)).max(1);
        (runs, (share / runs / lambda).max(1) * lambda)
    }

    /// The evaluations this tuning makes unless a search stops early: the reference, then each
    /// scalarisation's restarts of whole generations. At most [`Self::max_evaluations`] (the
    /// rest of a budget that is no whole number of generations is left).
    pub fn planned_evaluations(&self) -> usize {
        let (runs, per_run) = self.plan();
        1 + self.weights.len() * runs * per_run
    }
    /// Scalarisations searched.
    pub fn directions(&self) -> usize {
        self.weights.len()
    }

    /// The tuning restricted to the scalarisations `which` (indices into the whole lattice, each
    /// once), with their share of the evaluation budget: one island of a tuning split across
    /// machines (`ridelab.ray.tune`). Each direction's searches keep the seeds they have in the
    /// whole tuning; they start from the best point of their own island, so the union of the
    /// islands' fronts ([`merge`]) is a tuning of the same budget, not the same points.
    pub fn split(mut self, which: &[usize]) -> Result<Problem, TuneError> {
        let mut seen = vec![false; self.lattice];
        if which.is_empty() {
            return Err(invalid("directions", "must name at least one scalarisation").into());
        }
        for &k in which {
            if k >= self.lattice || std::mem::replace(&mut seen[k], true) {
                return Err(invalid(
                    "directions",
                    format!("each must be a different index below {} (the scalarisations)", self.lattice),
                )
                .into());
            }
        }
        let share = (self.max_evaluations - 1) / self.lattice;
        let all = std::mem::take(&mut self.weights);
        self.weights = which.iter().map(|&k| all[k].clone()).collect();
        self.direction_ids = which.to_vec();
        self.max_evaluations = 1 + share * which.len();
        Ok(self)
    }
    /// Simulated seconds the tuning costs at most (each evaluation runs the set, twice with the
    /// gain margin).
    pub fn work_seconds(&self) -> f64 {
        let set: f64 = self.members.iter().map(|m| m.scenario.sim.duration).sum();
        self.runs_per_member() * set * self.max_evaluations as f64
    }

    /// Plant steps the tuning costs at most, as [`Problem::work_seconds`] counts them.
    pub fn work_steps(&self) -> f64 {
        let set: f64 = self.members.iter().map(|m| (m.scenario.sim.duration / m.scenario.sim.dt).round()).sum();
        self.runs_per_member() * set * self.max_evaluations as f64
    }

    fn runs_per_member(&self) -> f64 {
        if self.constraints.gain_margin {
            2.0
        } else {
            1.0
        }
    }

    /// Run no control on every member (once; in parallel): what the objectives compare with.
    fn baseline(&self) -> Result<&[Metrics], TuneError> {
        use rayon::prelude::*;
        let b = self.baseline.get_or_init(|| {
            self.members
                .par_iter()
                .map(|m| {
                    ridelab_model::sim::run_with(&m.scenario, Mode::None, false)
                        .map(|r| r.metrics)
                        .map_err(|e| format!("no control does not run on {}: {e}", m.label))
                })
                .collect()
        });
        b.as_deref().map_err(|e| TuneError::Run(e.clone()))
    }

    /// The scalar CMA-ES minimises at normalised coordinates `z`, with equal weights on the
    /// objectives (one objective: its value, normalised by the reference's), the constraints as
    /// penalties, and the point: for comparing optimisers on the same problem
    /// (examples/optimisers.rs).
    pub fn cost(&self, z: &[f64]) -> Result<(f64, Point), TuneError> {
        self.baseline()?;
        let (scale, utopia) = self.normalised.get_or_init(|| self.normalisation(&self.evaluate(&self.start, None).0));
        let (p, excess) = self.evaluate(z, None);
        let w = vec![1.0 / scale.len() as f64; scale.len()];
        let outside: f64 = z.iter().map(|v| (v - v.clamp(0.0, 1.0)).powi(2)).sum();
        Ok((scalar(&p, excess, &w, scale, utopia) + 10.0 * outside, p))
    }

    /// The start: the first scenario's own values, normalised.
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    fn none(&self, i: usize) -> &Metrics {
        &self.baseline.get().and_then(|b| b.as_ref().ok()).expect("the baseline ran")[i]
    }

    /// The scenario of member `i` at normalised coordinates `z`.
    pub fn scenario(&self, i: usize, z: &[f64]) -> Scenario {
        let mut s = self.members[i].scenario.clone();
        for (t, zi) in self.tunables.iter().zip(z) {
            *field(&mut s, &t.path) = t.value(*zi);
        }
        s
    }

    /// What member `i`'s ARC run `r` of scenario `s` gives: its objectives and the
    /// constraints it breaks, all but the gain margin, whose run [`Problem::evaluate_batch`]
    /// makes only where nothing else is broken.
    fn outcome(&self, i: usize, s: &Scenario, r: &Run) -> Outcome {
        let member = &self.members[i];
        let m = &r.metrics;
        let (values, base) = (m.values(), self.none(i).values());
        let objectives = self
            .objectives
            .iter()
            .map(|(info, def)| match def {
                Some(d) => {
                    let k = METRICS.iter().position(|x| x.name == d.name).expect("a metric of the table");
                    if d.relative {
                        change_pct(values[k].abs(), base[k].abs())
                    } else {
                        values[k].abs()
                    }
                }
                None => {
                    debug_assert_eq!(info.metric, VALVE_EFFORT.name);
                    let u = &r.series.valve_cmd;
                    (u.iter().map(|x| x * x).sum::<f64>() / u.len().max(1) as f64).sqrt()
                }
            })
            .collect();
        let mut violations = Vec::new();
        let mut excess = 0.0;
        let c = &self.constraints;
        if let Some(limit) = c.boom_drift_max_deg {
            let d = m.boom_angle_final_dev_deg.abs();
            if d > limit {
                violations.push(format!("boom drift {d:.2}° > {limit}° on {}", member.label));
                excess += d / limit - 1.0;
            }
        }
        if c.no_limit_cycle {
            let share = saturated_share(&r.series.valve_cmd, s.valve.command_limit, SATURATED_LEVEL);
            if share > SATURATED_SHARE {
                violations.push(format!("limit cycle ({:.0} % saturated) on {}", 100.0 * share, member.label));
                excess += share / SATURATED_SHARE - 1.0;
            }
        }
        if let Some(limit) = c.stroke_margin_min {
            let x = &r.series.cylinder_position;
            let stroke = s.cylinder.stroke;
            let margin = x.iter().map(|p| p.min(stroke - p)).fold(f64::INFINITY, f64::min);
            if margin < limit {
                violations.push(format!(
                    "stroke margin {:.1} mm < {:.1} mm on {}",
                    1e3 * margin,
                    1e3 * limit,
                    member.label
                ));
                excess += (limit - margin) / limit.max(1e-3);
            }
        }
        Outcome { objectives, violations, excess }
    }

    /// Evaluate normalised coordinates `z` (clamped into [0, 1]) on the whole set (after
    /// [`Problem::baseline`]).
    fn evaluate(&self, z: &[f64], cancel: Option<&AtomicBool>) -> (Point, f64) {
        self.evaluate_batch(&[z.to_vec()], cancel).pop().expect("one point")
    }

    /// Evaluate many points at once, each as [`Problem::evaluate`] alone would (bit for bit):
    /// every member's ARC run of every point in ensemble lanes over the current thread pool,
    /// then the 6 dB margin runs (gains doubled) of those that broke nothing else, in lanes too.
    fn evaluate_batch(&self, zs: &[Vec<f64>], cancel: Option<&AtomicBool>) -> Vec<(Point, f64)> {
        use ridelab_analysis::study::{comes_to_rest, doubled_gains};
        let m = self.members.len();
        let zs: Vec<Vec<f64>> = zs.iter().map(|z| z.iter().map(|x| x.clamp(0.0, 1.0)).collect()).collect();
        // Point k's member i at k·m + i.
        let scenarios: Vec<Scenario> = zs.iter().flat_map(|z| (0..m).map(|i| self.scenario(i, z))).collect();
        let checked: Vec<Result<(), String>> =
            scenarios.iter().map(|s| validate(s).map_err(|e| e.to_string())).collect();
        let valid: Vec<usize> = (0..scenarios.len()).filter(|&j| checked[j].is_ok()).collect();
        let mut runs: Vec<Option<Result<Run, String>>> = checked.iter().map(|c| c.clone().err().map(Err)).collect();
        let margin = self.constraints.gain_margin;
        // Two rounds of ensembles. The first: as many ARC runs as fill whole ensembles. The
        // second: the rest, each beside its margin run (made before knowing it is wanted, so
        // that no third round waits on them), and the margin runs the first round asked for.
        // Without the margin, one round.
        let whole = if margin { valid.len() / ENSEMBLE_LANES * ENSEMBLE_LANES } else { valid.len() };
        let (first, rest) = valid.split_at(whole);
        for (&j, r) in first.iter().zip(arc_runs(&first.iter().map(|&j| &scenarios[j]).collect::<Vec<_>>(), cancel)) {
            runs[j] = Some(r.map_err(|e| e.to_string()));
        }
        let outcome = |j: usize, r: &Option<Result<Run, String>>| match r {
            Some(Ok(r)) => Some(self.outcome(j % m, &scenarios[j], r)),
            _ => None,
        };
        let mut outcomes: Vec<Option<Outcome>> = runs.iter().enumerate().map(|(j, r)| outcome(j, r)).collect();
        if !margin {
            return self.assemble_all(&zs, &mut runs, &mut outcomes);
        }
        let wants = |o: &Option<Outcome>| o.as_ref().is_some_and(|o| o.violations.is_empty());
        let asked: Vec<usize> = first.iter().copied().filter(|&j| wants(&outcomes[j])).collect();
        let doubled: Vec<Scenario> = rest.iter().chain(&asked).map(|&j| doubled_gains(&scenarios[j])).collect();
        let second: Vec<&Scenario> = rest.iter().map(|&j| &scenarios[j]).chain(&doubled).collect();
        let mut second_runs = arc_runs(&second, cancel).into_iter();
        for &j in rest {
            runs[j] = Some(second_runs.next().expect("a run of the round").map_err(|e| e.to_string()));
            outcomes[j] = outcome(j, &runs[j]);
        }
        let settled: Vec<bool> = second_runs.map(|r| r.is_ok_and(|r| comes_to_rest(&r))).collect();
        for (&j, settled) in rest.iter().chain(&asked).zip(settled) {
            if wants(&outcomes[j]) && !settled && !cancel.is_some_and(|f| f.load(Ordering::Relaxed)) {
                let o = outcomes[j].as_mut().expect("wanted for a run");
                o.violations.push(format!("no 6 dB gain margin on {}", self.members[j % m].label));
                o.excess += 1.0;
            }
        }
        self.assemble_all(&zs, &mut runs, &mut outcomes)
    }

    /// Every point's value ([`Problem::assemble`]), point k from members k·m to (k + 1)·m.
    fn assemble_all(
        &self,
        zs: &[Vec<f64>],
        runs: &mut [Option<Result<Run, String>>],
        outcomes: &mut [Option<Outcome>],
    ) -> Vec<(Point, f64)> {
        let m = self.members.len();
        zs.iter()
            .enumerate()
            .map(|(k, z)| {
                let at = k * m..(k + 1) * m;
                self.assemble(z, &mut runs[at.clone()], &mut outcomes[at])
            })
            .collect()
    }

    /// One point's value from its members' runs and outcomes, in the members' order: the
    /// first failed run ends it (as infeasible, with what the members before it broke).
    fn assemble(
        &self,
        z: &[f64],
        runs: &mut [Option<Result<Run, String>>],
        outcomes: &mut [Option<Outcome>],
    ) -> (Point, f64) {
        let values = self.tunables.iter().zip(z).map(|(t, zi)| t.value(*zi)).collect();
        let mut per: Vec<Vec<f64>> = vec![Vec::new(); self.objectives.len()];
        let mut violations = Vec::new();
        let mut excess = 0.0;
        for i in 0..self.members.len() {
            match (runs[i].take(), outcomes[i].take()) {
                (Some(Ok(_)), Some(o)) => {
                    for (k, v) in o.objectives.into_iter().enumerate() {
                        per[k].push(v);
                    }
                    violations.extend(o.violations);
                    excess += o.excess;
                }
                (r, _) => {
                    let e = match r {
                        Some(Err(e)) => e,
                        _ => "not run".to_string(),
                    };
                    violations.push(format!("the run failed on {}: {e}", self.members[i].label));
                    let n = self.objectives.len() - self.limits.len();
                    let point = Point { values, objectives: vec![None; n], feasible: false, violations };
                    return (point, f64::INFINITY);
                }
            }
        }
        let mut objectives: Vec<Option<f64>> = self
            .objectives
            .iter()
            .zip(&per)
            .map(|((info, _), v)| {
                Some(match info.aggregate {
                    Aggregate::Mean => v.iter().sum::<f64>() / v.len() as f64,
                    Aggregate::Worst => v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                })
                .filter(|x| x.is_finite())
            })
            .collect();
        let measured = objectives.split_off(self.objectives.len() - self.limits.len());
        for ((value, max), (info, _)) in measured.iter().zip(&self.limits).zip(&self.objectives[objectives.len()..]) {
            match value {
                Some(v) if v <= max => {}
                Some(v) => {
                    violations.push(format!(
                        "{} ({:?}) {v:.2} {} > {max} {}",
                        info.label, info.aggregate, info.unit, info.unit
                    ));
                    excess += (v - max) / max.abs().max(1.0);
                }
                None => violations.push(format!("{} could not be measured", info.label)),
            }
        }
        let feasible = violations.is_empty() && objectives.iter().all(Option::is_some);
        (Point { values, objectives, feasible, violations }, excess)
    }

    /// The scale of each objective (the reference's magnitude, at least 1 % / 0.1° / 0.1 V)
    /// and the ideal point the Chebyshev scalarisation measures from.
    fn normalisation(&self, reference: &Point) -> (Vec<f64>, Vec<f64>) {
        let scale: Vec<f64> = self.objectives[..self.objectives.len() - self.limits.len()]
            .iter()
            .zip(&reference.objectives)
            .map(|((info, _), r)| {
                let floor = if info.unit == "%" { 1.0 } else { 0.1 };
                r.map_or(floor, |r| r.abs().max(floor))
            })
            .collect();
        // The ideal point: no objective can pass it (a change cannot fall below −100 %, a
        // magnitude below 0), so every term of the scalarisation stays positive.
        let utopia = self.objectives[..scale.len()]
            .iter()
            .map(|(info, _)| if info.unit == "%" { -100.0 } else { 0.0 })
            .collect();
        (scale, utopia)
    }
}

/// The series a tuning reads: time, the valve command (valve effort, limit cycle, the margin
/// run's settling) and the piston's position (stroke margin).
const READ_SERIES: [&str; 3] = ["t", "valve_cmd", "cylinder_position"];

/// ARC runs of valid scenarios with the series a tuning reads, [`ENSEMBLE_LANES`] at a time in
/// ensemble lanes spread over the current thread pool (each bit for bit its single run), in
/// order.
fn arc_runs(scenarios: &[&Scenario], cancel: Option<&AtomicBool>) -> Vec<Result<Run, ridelab_model::RunError>> {
    use rayon::prelude::*;
    let columns = Columns::named(&READ_SERIES).expect("series of the table");
    scenarios.par_chunks(ENSEMBLE_LANES).flat_map_iter(|c| run_ensemble_with(c, Mode::Arc, columns, cancel)).collect()
}

/// The augmented Chebyshev value of `p` for weights `w`, max_i w_i d_i + ρ Σ_i d_i with
/// d_i = (f_i − u_i)/s_i and ρ = 0.05 (the sum unweighted, so that a weight of 0 does not
/// leave a weakly optimal point); infeasible points rank behind every feasible one, by their
/// constraints' excess; a failed run behind them all.
fn scalar(p: &Point, excess: f64, w: &[f64], scale: &[f64], utopia: &[f64]) -> f64 {
    if p.objectives.iter().any(Option::is_none) {
        return 1e9;
    }
    let d: Vec<f64> =
        p.objectives.iter().zip(scale.iter().zip(utopia)).map(|(f, (s, u))| (f.unwrap_or(0.0) - u) / s).collect();
    let g = d.iter().zip(w).map(|(d, w)| w * d).fold(f64::NEG_INFINITY, f64::max) + 0.05 * d.iter().sum::<f64>();
    if p.feasible {
        g
    } else {
        1e6 + excess.max(1e-3) * 1e3
    }
}

/// Whether `a` dominates `b` (no worse in every objective, better in one).
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

/// The objectives of a point, a failed one's as +∞.
fn objective_values(p: &Point) -> Vec<f64> {
    p.objectives.iter().map(|x| x.unwrap_or(f64::INFINITY)).collect()
}

/// A Pareto front kept as points arrive: a feasible point joins it unless a member dominates or
/// equals it, and pushes out the members it dominates. Fed an archive in order, it holds
/// [`pareto_front`] of it (dominance is transitive), at the cost of the front's size per point.
#[derive(Default)]
struct Front {
    points: Vec<(Vec<f64>, Point)>,
}

impl Front {
    fn offer(&mut self, p: &Point) {
        if !p.feasible {
            return;
        }
        let f = objective_values(p);
        if self.points.iter().any(|(g, _)| *g == f || dominates(g, &f)) {
            return;
        }
        self.points.retain(|(g, _)| !dominates(&f, g));
        self.points.push((f, p.clone()));
    }
    /// The front by the first objective ascending.
    fn sorted(&self) -> Vec<Point> {
        let mut v: Vec<&(Vec<f64>, Point)> = self.points.iter().collect();
        v.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
        v.into_iter().map(|(_, p)| p.clone()).collect()
    }
}

/// One result from the islands of a split tuning ([`Problem::split`]): the non-dominated
/// feasible points of their fronts together, their evaluations, feasible counts, scalarisations
/// and termination reasons added up (each island evaluates the reference once).
pub fn merge(mut parts: Vec<TuneResult>) -> Result<TuneResult, TuneError> {
    let Some(first) = parts.first() else {
        return Err(invalid("results", "must hold at least one island's result").into());
    };
    let same = |r: &TuneResult| {
        r.tunables == first.tunables
            && r.objectives == first.objectives
            && r.scenarios == first.scenarios
            && r.seed == first.seed
            && r.reference == first.reference
    };
    if !parts.iter().all(same) {
        return Err(invalid("results", "must be islands of one tuning (the same spec)").into());
    }
    let points: Vec<Point> = parts.iter().flat_map(|r| r.front.iter().cloned()).collect();
    let mut out = parts.remove(0);
    for r in parts {
        out.evaluations += r.evaluations;
        // Each island counts the reference once more.
        out.max_evaluations += r.max_evaluations - 1;
        out.planned += r.planned - 1;
        out.feasible += r.feasible;
        out.directions += r.directions;
        out.termination.extend(r.termination);
    }
    out.front = pareto_front(&points);
    Ok(out)
}

/// The non-dominated feasible points of `archive` (the first of equal ones), by the first
/// objective ascending.
pub fn pareto_front(archive: &[Point]) -> Vec<Point> {
    let obj = |p: &Point| -> Vec<f64> { p.objectives.iter().map(|x| x.unwrap_or(f64::INFINITY)).collect() };
    let feasible: Vec<(&Point, Vec<f64>)> = archive.iter().filter(|p| p.feasible).map(|p| (p, obj(p))).collect();
    let mut front: Vec<Point> = Vec::new();
    for (i, (p, f)) in feasible.iter().enumerate() {
        let beaten = feasible.iter().any(|(_, g)| dominates(g, f));
        let repeated = feasible[..i].iter().any(|(_, g)| g == f);
        if !beaten && !repeated {
            front.push((*p).clone());
        }
    }
    front.sort_by(|a, b| obj(a).partial_cmp(&obj(b)).unwrap_or(std::cmp::Ordering::Equal));
    front
}

/// A generation's candidates gathered into one batch: CMA-ES (the `cmaes` crate, which has no
/// ask-and-tell) asks for them one call each, from a pool with a thread per candidate
/// ([`tune`]); each call leaves its point here and waits, and the call that completes the
/// population evaluates them all at once in ensemble lanes over the runs' pool
/// ([`Problem::evaluate_batch`]). A point's value does not depend on which points share its
/// batch (each lane is its single run, bit for bit), so a batch that does not fill (a call held
/// up) is evaluated as it stands after [`Batcher::PATIENCE`] without a new point: never a
/// deadlock, and the same result.
struct Batcher<'a> {
    problem: &'a Problem,
    cancel: Option<&'a AtomicBool>,
    /// The points of a full batch: the population.
    full: usize,
    /// The pool the runs use (the caller's size; the candidates' pool only waits).
    runs: &'a rayon::ThreadPool,
    state: Mutex<Gathering>,
    changed: std::sync::Condvar,
}

#[derive(Default)]
struct Gathering {
    /// Points waiting for a batch, by ticket.
    waiting: Vec<(u64, Vec<f64>)>,
    /// Values of evaluated points not yet collected, by ticket.
    done: std::collections::HashMap<u64, (Point, f64)>,
    next_ticket: u64,
    /// Whether a batch is being evaluated.
    busy: bool,
    last_arrival: Option<std::time::Instant>,
    /// Whether a batch's evaluation panicked.
    panicked: bool,
}

impl Batcher<'_> {
    /// How long a batch that has not filled waits for another point.
    const PATIENCE: std::time::Duration = std::time::Duration::from_millis(5);

    fn evaluate(&self, z: Vec<f64>) -> (Point, f64) {
        let mut st = self.state.lock().expect("not poisoned");
        let ticket = st.next_ticket;
        st.next_ticket += 1;
        st.waiting.push((ticket, z));
        st.last_arrival = Some(std::time::Instant::now());
        self.changed.notify_all();
        loop {
            if let Some(r) = st.done.remove(&ticket) {
                return r;
            }
            assert!(!st.panicked, "a run of the tuning panicked");
            let stale = st.last_arrival.is_some_and(|t| t.elapsed() >= Self::PATIENCE);
            if !st.busy && !st.waiting.is_empty() && (st.waiting.len() >= self.full || stale) {
                let batch = std::mem::take(&mut st.waiting);
                st.busy = true;
                drop(st);
                let zs: Vec<Vec<f64>> = batch.iter().map(|(_, z)| z.clone()).collect();
                // From a thread of its own, not this worker of the candidates' pool: a worker
                // waiting for another pool runs its own pool's jobs meanwhile, and the next
                // candidate's call would then wait for this batch on this very thread.
                let values = std::thread::scope(|scope| {
                    scope.spawn(|| self.runs.install(|| self.problem.evaluate_batch(&zs, self.cancel))).join()
                });
                st = self.state.lock().expect("not poisoned");
                let values = match values {
                    Ok(values) => values,
                    Err(panic) => {
                        // Every waiting call gives up too (rayon hands the panic to the tuner's
                        // caller); none waits for a batch that will not come.
                        st.panicked = true;
                        st.busy = false;
                        self.changed.notify_all();
                        drop(st);
                        std::panic::resume_unwind(panic);
                    }
                };
                st.done.extend(batch.into_iter().map(|(t, _)| t).zip(values));
                st.busy = false;
                self.changed.notify_all();
                continue;
            }
            st = self.changed.wait_timeout(st, Self::PATIENCE).expect("not poisoned").0;
        }
    }
}

/// The CMA-ES objective: a generation's candidates are evaluated together ([`Batcher`]), each
/// recorded with its coordinates; the cancel flag turns the value into NaN, which stops CMA-ES.
struct Search<'a> {
    batch: &'a Batcher<'a>,
    w: &'a [f64],
    scale: &'a [f64],
    utopia: &'a [f64],
    cancel: Option<&'a AtomicBool>,
    seen: Mutex<Vec<(Vec<f64>, Point)>>,
    evaluations: &'a AtomicUsize,
}

impl cmaes::ParallelObjectiveFunction for &Search<'_> {
    fn evaluate_parallel(&self, x: &DVector<f64>) -> f64 {
        if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return f64::NAN;
        }
        let z: Vec<f64> = x.iter().copied().collect();
        let (point, excess) = self.batch.evaluate(z.clone());
        // Outside the box: the clamped point's value plus the squared distance to the box.
        let outside: f64 = z.iter().map(|v| (v - v.clamp(0.0, 1.0)).powi(2)).sum();
        let g = scalar(&point, excess, self.w, self.scale, self.utopia) + 10.0 * outside;
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        self.seen.lock().expect("not poisoned").push((z, point));
        g
    }
}

/// Run a tuning; `progress` hears after every generation; stops within a generation's runs
/// (each run looks at `cancel` every ~2 ms) once `cancel` is set.
pub fn tune(
    problem: &Problem,
    progress: &(dyn Fn(&Progress) + Sync),
    cancel: Option<&AtomicBool>,
) -> Result<TuneResult, TuneError> {
    let evaluations = AtomicUsize::new(0);
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    // The runs keep the caller's pool's size; CMA-ES's calls get a thread per candidate, each
    // only waiting for its batch ([`Batcher`]).
    let pool = |n: usize, name: &'static str| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .thread_name(move |i| format!("{name}-{i}"))
            .build()
            .map_err(|e| TuneError::Run(format!("the tuner's threads: {e}")))
    };
    let run_pool = pool(rayon::current_num_threads(), "tune-runs")?;
    let candidates = pool(problem.population, "tune-candidates")?;
    let stopped = |n: &AtomicUsize| TuneError::Cancelled { evaluations: n.load(Ordering::Relaxed) };
    problem.baseline()?;
    let (reference, _) = problem.evaluate(&problem.start, cancel);
    evaluations.fetch_add(1, Ordering::Relaxed);
    if cancelled() {
        return Err(stopped(&evaluations));
    }
    let (scale, utopia) = problem.normalisation(&reference);
    let mut archive: Vec<Point> = vec![reference.clone()];
    let mut front = Front::default();
    front.offer(&reference);
    // Each point's normalised coordinates, beside it (the restarts start from them).
    let mut coords: Vec<Vec<f64>> = vec![problem.start.clone()];
    let directions = problem.weights.len();
    // Each scalarisation's share of the budget, split among its restarts, whole generations only.
    let lambda = problem.population;
    let (runs, per_run) = problem.plan();
    let planned = problem.planned_evaluations();
    let mut termination = Vec::new();
    for (k, w) in problem.weights.iter().enumerate() {
        let mut step = problem.step;
        for run in 0..runs {
            // From the best feasible point so far for these weights (at first the reference,
            // or what earlier scalarisations found); after a run that found nothing feasible,
            // with half the step.
            let g = |p: &Point| if p.feasible { scalar(p, 0.0, w, &scale, &utopia) } else { f64::INFINITY };
            let best = (0..archive.len()).min_by(|a, b| g(&archive[*a]).total_cmp(&g(&archive[*b]))).unwrap_or(0);
            let from = if archive[best].feasible { coords[best].clone() } else { problem.start.clone() };
            let batch = Batcher {
                problem,
                cancel,
                full: lambda,
                runs: &run_pool,
                state: Mutex::default(),
                changed: std::sync::Condvar::new(),
            };
            let search = Search {
                batch: &batch,
                w,
                scale: &scale,
                utopia: &utopia,
                cancel,
                seen: Mutex::new(Vec::new()),
                evaluations: &evaluations,
            };
            let id = problem.direction_ids[k];
            let seed = problem.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add((id * runs + run) as u64);
            let mut cma = cmaes::CMAESOptions::new(from, step)
                .population_size(lambda)
                .max_function_evals(per_run)
                .seed(seed)
                .build(&search)
                .map_err(|e| invalid("population", format!("CMA-ES refused its options: {e:?}")))?;
            let feasible_before = archive.iter().filter(|p| p.feasible).count();
            let reasons = loop {
                let end = candidates.install(|| cma.next_parallel());
                // The generation's points, in an order fixed by their coordinates.
                let mut new = std::mem::take(&mut *search.seen.lock().expect("not poisoned"));
                new.sort_by(|a, b| {
                    a.0.iter()
                        .zip(&b.0)
                        .map(|(x, y)| x.total_cmp(y))
                        .find(|o| o.is_ne())
                        .unwrap_or(std::cmp::Ordering::Equal)
                });
                for (z, p) in new {
                    coords.push(z.iter().map(|v| v.clamp(0.0, 1.0)).collect());
                    front.offer(&p);
                    archive.push(p);
                }
                if cancelled() {
                    return Err(stopped(&evaluations));
                }
                progress(&Progress {
                    evaluations: evaluations.load(Ordering::Relaxed),
                    max_evaluations: problem.max_evaluations,
                    planned,
                    direction: k + 1,
                    directions,
                    feasible: archive.iter().filter(|p| p.feasible).count(),
                    front: front.sorted(),
                });
                if let Some(end) = end {
                    break end.reasons;
                }
            };
            if archive.iter().filter(|p| p.feasible).count() == feasible_before {
                step *= 0.5;
            }
            termination.push(format!("scalarisation {} run {}: {:?}", problem.direction_ids[k] + 1, run + 1, reasons));
        }
    }
    Ok(TuneResult {
        optimiser: "cma-es".into(),
        tunables: problem.tunables.clone(),
        objectives: problem.objectives[..problem.objectives.len() - problem.limits.len()]
            .iter()
            .map(|(o, _)| o.clone())
            .collect(),
        scenarios: problem.members(),
        front: front.sorted(),
        feasible: archive.iter().filter(|p| p.feasible).count(),
        reference,
        evaluations: evaluations.load(Ordering::Relaxed),
        max_evaluations: problem.max_evaluations,
        planned,
        population: lambda,
        directions,
        seed: problem.seed,
        termination,
    })
}

/// The front as a Markdown table: the reference, then each front point's objectives and values.
pub fn front_markdown(r: &TuneResult) -> String {
    let mut out = format!(
        "{} evaluations ({} feasible), {} scalarisations, seed {}, over: {}\n\n|  |",
        r.evaluations,
        r.feasible,
        r.directions,
        r.seed,
        r.scenarios.join("; ")
    );
    for o in &r.objectives {
        out.push_str(&format!(" {} ({:?}, {}) |", o.label, o.aggregate, o.unit));
    }
    for t in &r.tunables {
        out.push_str(&format!(" {} ({}) |", t.path, t.unit));
    }
    out.push_str("\n|---|");
    out.push_str(&"---:|".repeat(r.objectives.len() + r.tunables.len()));
    out.push('\n');
    let row = |name: &str, p: &Point| {
        let mut line = format!("| {name} |");
        for o in &p.objectives {
            line.push_str(&o.map_or(" – |".to_string(), |v| format!(" {v:.2} |")));
        }
        for (t, v) in r.tunables.iter().zip(&p.values) {
            line.push_str(&if t.log { format!(" {v:.4e} |") } else { format!(" {v:.4} |") });
        }
        if !p.feasible {
            line.push_str(&format!(" {} |", p.violations.join("; ")));
        }
        line + "\n"
    };
    out.push_str(&row("reference", &r.reference));
    for (i, p) in r.front.iter().enumerate() {
        out.push_str(&row(&format!("front {}", i + 1), p));
    }
    out
}

/// Minimise `f` over the box [0, 1]^n from `start` with the tuner's CMA-ES settings: the
/// optimiser alone, for its tests against functions with known optima. The best point and
/// its value.
pub fn minimise(
    f: impl Fn(&[f64]) -> f64 + Sync,
    start: &[f64],
    population: usize,
    max_evaluations: usize,
    seed: u64,
) -> (Vec<f64>, f64) {
    let objective = |x: &DVector<f64>| {
        let z: Vec<f64> = x.iter().copied().collect();
        let outside: f64 = z.iter().map(|v| (v - v.clamp(0.0, 1.0)).powi(2)).sum();
        let clamped: Vec<f64> = z.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        f(&clamped) + 10.0 * outside
    };
    let mut cma = cmaes::CMAESOptions::new(start.to_vec(), 0.3)
        .population_size(population)
        .max_function_evals(max_evaluations)
        .seed(seed)
        .build(objective)
        .expect("valid options");
    let end = cma.run();
    let best = end.overall_best.expect("at least one generation");
    (best.point.iter().map(|v| v.clamp(0.0, 1.0)).collect(), best.value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_batch_that_does_not_fill_is_evaluated_and_no_call_waits_for_ever() {
        // Two calls, a batch of three wanted: after the patience each call's batch is evaluated
        // as it stands. On one worker the second call is a job queued behind the first, which a
        // worker waiting for another pool would pick up and run inside the first's evaluation:
        // the batch must be evaluated off the worker (it once deadlocked here).
        let spec: TuneSpec =
            serde_json::from_str(r#"{"tunables": [{"path": "arc.filter_gain"}], "max_evaluations": 30}"#).unwrap();
        let mut s = ridelab_model::presets::case1();
        s.sim.duration = 3.0;
        let problem = prepare_with(vec![("case1".to_string(), s)], &spec).unwrap();
        problem.baseline().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let problem = std::sync::Arc::new(problem);
        let p = problem.clone();
        std::thread::spawn(move || {
            let runs = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
            let batch = Batcher {
                problem: &p,
                cancel: None,
                full: 3,
                runs: &runs,
                state: Mutex::default(),
                changed: std::sync::Condvar::new(),
            };
            let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
            let (a, b) = one.install(|| rayon::join(|| batch.evaluate(vec![0.3]), || batch.evaluate(vec![0.6])));
            tx.send((a, b)).unwrap();
        });
        let (a, b) = rx.recv_timeout(std::time::Duration::from_secs(60)).expect("both calls answered");
        for (z, (p, _)) in [(0.3, a), (0.6, b)] {
            let alone = problem.evaluate(&[z], None).0;
            assert_eq!(serde_json::to_string(&p).unwrap(), serde_json::to_string(&alone).unwrap());
        }
    }

    #[test]
    fn a_batch_evaluates_each_point_as_it_alone_would_bit_for_bit() {
        // Two members (point k's at 2k, 2k + 1), the margin on (its runs in both rounds:
        // ensembles that fill, the rest beside their margin runs), points feasible and not
        // (the filter gain's range runs past the stability limit).
        let spec: TuneSpec = serde_json::from_str(
            r#"{"tunables": [{"path": "arc.filter_gain"}, {"path": "arc.kp"}, {"path": "arc.threshold"}],
                "objectives": [{"metric": "iso_aw"}, {"metric": "valve_cmd_rms"}],
                "limits": [{"metric": "pressure_load_rms", "max": 5}],
                "constraints": {"gain_margin": true}, "max_evaluations": 50}"#,
        )
        .unwrap();
        let heavier = |mut s: Scenario| {
            s.payload.mass *= 1.1;
            s
        };
        let bases = vec![
            ("case1".to_string(), ridelab_model::presets::case1()),
            ("case1, payload +10 %".to_string(), heavier(ridelab_model::presets::case1())),
        ];
        let problem = prepare_with(bases, &spec).unwrap();
        problem.baseline().unwrap();
        let mut zs: Vec<Vec<f64>> =
            (0..6).map(|k| (0..3).map(|i| ((k * 3 + i) as f64 * 0.618_034).fract() * 1.2 - 0.1).collect()).collect();
        zs.insert(2, problem.start().to_vec());
        let batch = problem.evaluate_batch(&zs, None);
        let mut kinds = std::collections::BTreeSet::new();
        for (z, (p, excess)) in zs.iter().zip(&batch) {
            let (alone, e) = problem.evaluate(z, None);
            assert_eq!(serde_json::to_string(p).unwrap(), serde_json::to_string(&alone).unwrap(), "at {z:?}");
            assert_eq!(excess.to_bits(), e.to_bits(), "at {z:?}");
            kinds.insert((p.feasible, p.violations.iter().any(|v| v.contains("6 dB"))));
            // The margin as the study itself judges it, where nothing else was broken.
            let clamped: Vec<f64> = z.iter().map(|x| x.clamp(0.0, 1.0)).collect();
            for (i, label) in problem.members().iter().enumerate() {
                let s = problem.scenario(i, &clamped);
                let run = ridelab_model::run(&s, Mode::Arc).unwrap();
                let broken = !problem.outcome(i, &s, &run).violations.is_empty();
                let margin = ridelab_analysis::study::settles(&ridelab_analysis::study::doubled_gains(&s));
                let said = p.violations.contains(&format!("no 6 dB gain margin on {label}"));
                assert_eq!(said, !broken && !margin, "{label} at {z:?}: {:?}", p.violations);
            }
        }
        assert!(
            kinds.contains(&(true, false)) && kinds.iter().any(|k| !k.0),
            "feasible and infeasible points: {kinds:?}"
        );
    }

    #[test]
    fn the_lattice_covers_the_simplex() {
        let w = simplex_lattice(2, 5);
        assert_eq!(w.len(), 6);
        assert_eq!(w[0], vec![1.0, 0.0]);
        assert_eq!(w[5], vec![0.0, 1.0]);
        let w3 = simplex_lattice(3, 3);
        assert_eq!(w3.len(), 10);
        for v in w3 {
            assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn the_front_keeps_the_non_dominated_feasible_points() {
        let p = |a: f64, b: f64, feasible: bool| Point {
            values: vec![a],
            objectives: vec![Some(a), Some(b)],
            feasible,
            violations: vec![],
        };
        let archive =
            vec![p(1.0, 5.0, true), p(2.0, 2.0, true), p(3.0, 3.0, true), p(0.5, 0.5, false), p(2.0, 2.0, true)];
        let front = pareto_front(&archive);
        let got: Vec<_> = front.iter().map(|p| p.objectives.clone()).collect();
        assert_eq!(got, vec![vec![Some(1.0), Some(5.0)], vec![Some(2.0), Some(2.0)]]);
    }

    #[test]
    fn the_front_kept_as_points_arrive_is_the_archives_front() {
        // 400 points on a small grid (ties, dominated and infeasible ones), in a fixed order.
        let mut archive = Vec::new();
        let mut x: u64 = 12345;
        for _ in 0..400 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let (a, b) = (((x >> 33) % 20) as f64, ((x >> 45) % 20) as f64);
            archive.push(Point {
                values: vec![a, b],
                objectives: vec![Some(a), Some(b + (a - 10.0).abs())],
                feasible: (x >> 20) % 7 != 0,
                violations: vec![],
            });
        }
        let mut front = Front::default();
        for p in &archive {
            front.offer(p);
        }
        assert_eq!(front.sorted(), pareto_front(&archive));
        assert!(front.sorted().len() > 3);
    }

    #[test]
    fn a_log_tunable_maps_its_range_geometrically() {
        let t = FreeInfo { path: "x".into(), label: "x".into(), unit: "".into(), min: 1e-9, max: 1e-5, log: true };
        assert!((t.value(0.5) - 1e-7).abs() < 1e-19);
        assert!((t.coordinate(1e-7) - 0.5).abs() < 1e-12);
        assert_eq!(t.value(2.0), 1e-5);
    }
}
