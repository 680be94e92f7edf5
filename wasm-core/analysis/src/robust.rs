//! Monte Carlo robustness: for given gains, sample the uncertain physics (tyre stiffness and
//! damping, oil bulk modulus, valve bandwidth and flow gain, travel speed, bump height, payload,
//! road seed) from stated distributions, seeded; run every mode on every sample; report each
//! metric's distribution and how often ARC beats no control and PRC. docs/model.md §17.
//!
//! Deterministic: sample i draws from ChaCha8 seeded with `seed` on stream i, its parameters in
//! the spec's order, so the samples do not depend on how many threads run them.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ridelab_model::metrics::{METRICS, METRIC_COUNT, METRIC_NAMES};
use ridelab_model::modes::Mode;
use ridelab_model::scenario::Scenario;
use ridelab_model::validate::{FieldError, ScenarioError, VariantBase};
use ridelab_model::RunError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How one parameter varies. Normal draws are truncated at ±3 σ (no tyre of negative stiffness).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform between `min` and `max` (SI).
    Uniform { min: f64, max: f64 },
    /// Normal with `mean` and standard deviation `sd` (SI).
    Normal { mean: f64, sd: f64 },
    /// The scenario's value × (1 + u), u uniform in ±`rel`.
    UniformRelative { rel: f64 },
    /// The scenario's value × (1 + `rel`·z), z standard normal.
    NormalRelative { rel: f64 },
    /// An integer uniform in `min`..=`max` (a random road's seed).
    Integer { min: u64, max: u64 },
}

/// One uncertain parameter: a dotted path into the scenario and its distribution's fields
/// beside it (`{"path": ..., "kind": "uniform", "min": ..., "max": ...}`; unknown fields are
/// refused by the distribution).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Uncertain {
    pub path: String,
    #[serde(flatten)]
    pub dist: Distribution,
}

/// A Monte Carlo study.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustSpec {
    /// Samples (1 to 100 000).
    pub samples: usize,
    /// Seed of the draws.
    #[serde(default)]
    pub seed: u64,
    /// What varies (default: [`default_uncertainty`]).
    #[serde(default)]
    pub uncertain: Option<Vec<Uncertain>>,
    /// Modes to run on every sample (default all three).
    #[serde(default)]
    pub modes: Option<Vec<Mode>>,
}

/// The default uncertainty of the machine and its use, each with its reason (docs/model.md §17).
pub fn default_uncertainty(s: &Scenario) -> Vec<Uncertain> {
    let u = |path: &str, dist| Uncertain { path: path.into(), dist };
    let mut v = vec![
        // Tyre inflation and wear: ±10 % (1 σ) in vertical stiffness.
        u("tires.vertical_stiffness", Distribution::NormalRelative { rel: 0.10 }),
        // Rolling-tyre damping is the least known tyre figure (docs/model.md §14): 3 000-5 000.
        u("tires.vertical_damping", Distribution::Uniform { min: 3000.0, max: 5000.0 }),
        // Entrained air and oil temperature: the effective bulk modulus ±25 %.
        u("cylinder.bulk_modulus", Distribution::UniformRelative { rel: 0.25 }),
        // Valve spool dynamics and flow gain from unit to unit: ±10 % and ±5 % (1 σ).
        u("valve.natural_frequency", Distribution::NormalRelative { rel: 0.10 }),
        u("valve.flow_gain", Distribution::NormalRelative { rel: 0.05 }),
        // The driver's speed: ±1 km/h, as docs/results.md's speed band.
        u("road.speed", Distribution::Uniform { min: s.road.speed - 1.0 / 3.6, max: s.road.speed + 1.0 / 3.6 }),
    ];
    match &s.road.front {
        ridelab_model::scenario::Profile::Bump { .. } => {
            v.push(u("road.front.height", Distribution::UniformRelative { rel: 0.2 }))
        }
        ridelab_model::scenario::Profile::Iso8608 { .. } => {
            v.push(u("road.front.seed", Distribution::Integer { min: 0, max: 1 << 32 }))
        }
        _ => {}
    }
    v
}

/// A metric's distribution over the samples that ran.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    /// Percentiles: linear between the order statistics (the "type 7" definition).
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
    pub max: f64,
}

/// How often a controller does better than another on the same samples.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Beats {
    pub metric: String,
    /// Share of the samples where ARC's |value| is below no control's (None: not both ran).
    pub arc_vs_none: Option<f64>,
    /// Share of the samples where ARC's |value| is below PRC's.
    pub arc_vs_prc: Option<f64>,
    /// Share where PRC's |value| is below no control's.
    pub prc_vs_none: Option<f64>,
}

/// The result of a study.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobustReport {
    pub model_version: String,
    pub samples: usize,
    pub seed: u64,
    pub uncertain: Vec<Uncertain>,
    pub modes: Vec<Mode>,
    /// Per mode, per metric (the metrics table's names): its distribution.
    pub metrics: BTreeMap<Mode, BTreeMap<String, Spread>>,
    /// Per mode, the samples whose run failed (blow-up, stroke), with the first error.
    pub failed: BTreeMap<Mode, (usize, Option<String>)>,
    /// For the metrics with a reduction (cab acceleration, load pressure, ISO values).
    pub beats: Vec<Beats>,
}

fn invalid(path: String, rule: impl Into<String>) -> ScenarioError {
    ScenarioError { errors: vec![FieldError { path, rule: rule.into() }] }
}

/// Check a spec against the base scenario: sample count, every path a numeric field, every
/// distribution sound. The uncertainty it will use.
pub fn check(s: &Scenario, spec: &RobustSpec) -> Result<(Vec<Uncertain>, Vec<Mode>), ScenarioError> {
    if !(1..=100_000).contains(&spec.samples) {
        return Err(invalid("samples".into(), "must be 1 to 100000"));
    }
    let modes = Mode::unique(spec.modes.clone().unwrap_or_else(|| Mode::ALL.to_vec()));
    if modes.is_empty() {
        return Err(invalid("modes".into(), "must name at least one mode"));
    }
    let list = spec.uncertain.clone().unwrap_or_else(|| default_uncertainty(s));
    let value = serde_json::to_value(s).expect("a scenario serializes");
    let mut errors = Vec::new();
    for (i, u) in list.iter().enumerate() {
        let at = |f: &str| format!("uncertain[{i}].{f}");
        if crate::calibrate::number_at(&value, &u.path).is_none() {
            errors.push(FieldError { path: at("path"), rule: format!("`{}` is not a numeric scenario field", u.path) });
            continue;
        }
        let bad = |f: &str, rule: &str| FieldError { path: at(f), rule: rule.into() };
        match u.dist {
            Distribution::Uniform { min, max } if !(min.is_finite() && max.is_finite() && min <= max) => {
                errors.push(bad("max", "must be finite and >= min"))
            }
            Distribution::Normal { mean, sd } if !(mean.is_finite() && sd.is_finite() && sd >= 0.0) => {
                errors.push(bad("sd", "must be finite and >= 0"))
            }
            Distribution::UniformRelative { rel } | Distribution::NormalRelative { rel }
                if !(rel.is_finite() && (0.0..1.0).contains(&rel)) =>
            {
                errors.push(bad("rel", "must be at least 0 and below 1"))
            }
            Distribution::Integer { min, max } if min > max => errors.push(bad("max", "must be >= min")),
            _ => {}
        }
    }
    if !errors.is_empty() {
        return Err(ScenarioError { errors });
    }
    Ok((list, modes))
}

/// The overrides of sample `i`.
pub fn draw(s: &Scenario, list: &[Uncertain], seed: u64, i: u64) -> Vec<(String, String)> {
    draw_around(&nominals(s, list), list, seed, i)
}

/// The scenario's value at each path of `list` (0 where there is none).
fn nominals(s: &Scenario, list: &[Uncertain]) -> Vec<f64> {
    let value = serde_json::to_value(s).expect("a scenario serializes");
    list.iter().map(|u| crate::calibrate::number_at(&value, &u.path).unwrap_or(0.0)).collect()
}

/// [`draw`] with the nominal values read once for a whole study.
fn draw_around(nominals: &[f64], list: &[Uncertain], seed: u64, i: u64) -> Vec<(String, String)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i);
    let normal = |rng: &mut ChaCha8Rng| -> f64 {
        let z: f64 = rng.sample(rand_distr::StandardNormal);
        z.clamp(-3.0, 3.0)
    };
    list.iter()
        .zip(nominals)
        .map(|(u, &nominal)| {
            let v = match u.dist {
                Distribution::Uniform { min, max } => min + (max - min) * rng.random::<f64>(),
                Distribution::Normal { mean, sd } => mean + sd * normal(&mut rng),
                Distribution::UniformRelative { rel } => nominal * (1.0 + rel * (2.0 * rng.random::<f64>() - 1.0)),
                Distribution::NormalRelative { rel } => nominal * (1.0 + rel * normal(&mut rng)),
                Distribution::Integer { min, max } => return (u.path.clone(), rng.random_range(min..=max).to_string()),
            };
            (u.path.clone(), format!("{v:e}"))
        })
        .collect()
}

/// The distribution of a sample: mean, sd (n − 1), extremes and type-7 percentiles.
pub fn spread(mut v: Vec<f64>) -> Option<Spread> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    if v[0] == v[v.len() - 1] {
        // All equal: exactly so (a sum's rounding would make a spread of nothing).
        let x = v[0];
        return Some(Spread { mean: x, sd: 0.0, min: x, p5: x, p50: x, p95: x, max: x });
    }
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    let q = |p: f64| {
        let h = (n - 1.0) * p;
        let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
        v[lo] + (h - lo as f64) * (v[hi] - v[lo])
    };
    Some(Spread { mean, sd, min: v[0], p5: q(0.05), p50: q(0.5), p95: q(0.95), max: v[v.len() - 1] })
}

/// Run the study: every mode on every sample (natively in parallel); `progress(done, total)`
/// hears of each finished sample.
pub fn study(
    s: &Scenario,
    spec: &RobustSpec,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<RobustReport, ScenarioError> {
    Ok(study_cancellable(s, spec, progress, None)?.expect("uncancelled"))
}

/// One sample's results: per mode (in the study's order), its metrics in
/// [`ridelab_model::metrics::METRIC_NAMES`] order, or why the run failed.
pub type Sample = Vec<SampleRun>;

/// One sample's run in one mode: its metrics in [`METRIC_NAMES`] order, or why it has none.
pub type SampleRun = Result<[f64; METRIC_COUNT], String>;

/// The scenarios of samples `range` (each drawn from its own index, so any range of a study
/// gives the same draws as the whole), each validated; errors name `sample[i]`.
pub fn sample_scenarios(
    s: &Scenario,
    spec: &RobustSpec,
    range: std::ops::Range<u64>,
) -> Result<Vec<Scenario>, ScenarioError> {
    let (list, _) = check(s, spec)?;
    draws(s, spec, &list, range)
}

/// [`sample_scenarios`] of a checked spec's uncertain list.
fn draws(
    s: &Scenario,
    spec: &RobustSpec,
    list: &[Uncertain],
    range: std::ops::Range<u64>,
) -> Result<Vec<Scenario>, ScenarioError> {
    let nominal = nominals(s, list);
    let base = VariantBase::new(s);
    range
        .map(|i| {
            base.apply(&draw_around(&nominal, list, spec.seed, i)).map_err(|e| e.prefixed(&format!("sample[{i}].")))
        })
        .collect()
}

/// Run samples in every mode (each once, in order), in ensembles of four lanes (bit for bit
/// their single runs).
pub fn run_samples(scenarios: &[Scenario], modes: &[Mode]) -> Vec<Sample> {
    run_samples_cancellable(scenarios, modes, None)
}

/// [`run_samples`] whose runs stop soon after `cancel` is set (their results are then
/// `RunError::Cancelled`'s message).
pub fn run_samples_cancellable(
    scenarios: &[Scenario],
    modes: &[Mode],
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Sample> {
    run_samples_with(scenarios, modes, cancel, &|| {})
}

/// The samples through the model's one batch runner ([`ridelab_model::sim::run_batch`]: in
/// ensembles over the caller's pool), `sample_done` called as each sample's last mode ends
/// (a progress bar's: the browser's workers each run a share of a study this way).
pub fn run_samples_with(
    scenarios: &[Scenario],
    modes: &[Mode],
    cancel: Option<&std::sync::atomic::AtomicBool>,
    sample_done: &(dyn Fn() + Sync),
) -> Vec<Sample> {
    // Each mode once: a sample's results are one per mode, found by the mode's place.
    let modes = &Mode::unique(modes.to_vec());
    let refs: Vec<&Scenario> = scenarios.iter().collect();
    let cells: Vec<std::sync::Mutex<Option<SampleRun>>> =
        (0..scenarios.len() * modes.len()).map(|_| std::sync::Mutex::new(None)).collect();
    ridelab_model::sim::run_batch(&refs, modes, cancel, |first, mode, outcomes| {
        let k = modes.iter().position(|m| *m == mode).expect("a mode of the study");
        let n = outcomes.len();
        for (j, o) in outcomes.into_iter().enumerate() {
            *cells[(first + j) * modes.len() + k].lock().unwrap() = Some(o.map(|m| m.values()));
        }
        if k + 1 == modes.len() {
            (0..n).for_each(|_| sample_done());
        }
    });
    let stopped = || Err(RunError::Cancelled { time: 0.0 }.to_string());
    let mut cells = cells.into_iter().map(|c| c.into_inner().unwrap().unwrap_or_else(stopped));
    scenarios.iter().map(|_| (0..modes.len()).map(|_| cells.next().expect("a cell a run")).collect()).collect()
}

/// [`study`] that stops soon after `cancel` is set (the runs in progress stop within a few
/// thousand plant steps, the others are skipped): `Ok(None)` then.
pub fn study_cancellable(
    s: &Scenario,
    spec: &RobustSpec,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Result<Option<RobustReport>, ScenarioError> {
    let cancelled = || cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed));
    let (list, modes) = check(s, spec)?;
    // Every sample's scenario is validated before anything runs.
    let scenarios = draws(s, spec, &list, 0..spec.samples as u64)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = run_samples_with(&scenarios, &modes, cancel, &|| {
        progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, spec.samples)
    });
    if cancelled() {
        return Ok(None);
    }
    summarise_checked(spec, list, modes, &results).map(Some)
}

/// The study's report from every sample's results (in sample order; from [`run_samples`] over
/// any split of the samples).
pub fn summarise(s: &Scenario, spec: &RobustSpec, results: &[Sample]) -> Result<RobustReport, ScenarioError> {
    let (list, modes) = check(s, spec)?;
    summarise_checked(spec, list, modes, results)
}

/// [`summarise`] of a checked spec's uncertain list and modes.
fn summarise_checked(
    spec: &RobustSpec,
    list: Vec<Uncertain>,
    modes: Vec<Mode>,
    results: &[Sample],
) -> Result<RobustReport, ScenarioError> {
    if results.len() != spec.samples || results.iter().any(|r| r.len() != modes.len()) {
        return Err(invalid(
            "results".into(),
            format!("must hold {} samples of {} modes each", spec.samples, modes.len()),
        ));
    }
    let mut metrics = BTreeMap::new();
    let mut failed = BTreeMap::new();
    for (k, &m) in modes.iter().enumerate() {
        let ok: Vec<&[f64; ridelab_model::metrics::METRIC_COUNT]> =
            results.iter().filter_map(|r| r[k].as_ref().ok()).collect();
        let first_error = results.iter().find_map(|r| r[k].as_ref().err().cloned());
        failed.insert(m, (results.len() - ok.len(), first_error));
        let per: BTreeMap<String, Spread> = METRIC_NAMES
            .iter()
            .enumerate()
            .filter_map(|(j, name)| spread(ok.iter().map(|v| v[j]).collect()).map(|sp| (name.to_string(), sp)))
            .collect();
        metrics.insert(m, per);
    }
    // On the samples where both ran: the share where a's |metric| is below b's.
    let share = |a: Mode, b: Mode, j: usize| -> Option<f64> {
        let (ia, ib) = (modes.iter().position(|&m| m == a)?, modes.iter().position(|&m| m == b)?);
        let pairs: Vec<(f64, f64)> =
            results.iter().filter_map(|r| Some((r[ia].as_ref().ok()?[j], r[ib].as_ref().ok()?[j]))).collect();
        (!pairs.is_empty()).then(|| pairs.iter().filter(|(x, y)| x.abs() < y.abs()).count() as f64 / pairs.len() as f64)
    };
    let beats = METRICS
        .iter()
        .enumerate()
        .filter(|(_, d)| d.reduce)
        .map(|(j, d)| Beats {
            metric: d.name.to_string(),
            arc_vs_none: share(Mode::Arc, Mode::None, j),
            arc_vs_prc: share(Mode::Arc, Mode::Prc, j),
            prc_vs_none: share(Mode::Prc, Mode::None, j),
        })
        .collect();
    Ok(RobustReport {
        model_version: ridelab_model::MODEL_VERSION.to_string(),
        samples: spec.samples,
        seed: spec.seed,
        uncertain: list,
        modes,
        metrics,
        failed,
        beats,
    })
}
