//! Calibration: fit chosen physics parameters, each within stated bounds, to one or more
//! measured runs by weighted least squares (Levenberg–Marquardt from the
//! `levenberg-marquardt` crate), and report the estimates with their standard errors and
//! correlations from the Jacobian at the solution (docs/model.md §16).
//!
//! Residuals: for each run and each compared signal k, at each measured sample,
//! (simulated − measured)/s_k with s_k the measured signal's spread about its mean, so that
//! signals of different units weigh alike while fitting. The parameters are fitted in
//! normalised coordinates x = (p − min)/(max − min), projected onto [0, 1] (the bounds). The
//! Jacobian is a forward difference of step 1e-3 in x (one run per parameter and run).
//!
//! Uncertainty: at the solution each signal's residual variance σ_k² is estimated from its own
//! residuals (times m/(m − n) for the n fitted parameters), the Jacobian rows are weighted by
//! 1/σ_k, and the covariance is (J_wᵀ J_w)⁻¹, mapped back to physical units. This is the
//! usual linearised (Gauss–Newton) covariance; it holds when the noise is independent between
//! samples and the model fits.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use ridelab_model::measured::{compare, interpolate, series_signal, Measured, SignalFit};
use ridelab_model::modes::Mode;
use ridelab_model::scenario::{Profile, Scenario};
use ridelab_model::sim::run_cancellable;
use ridelab_model::validate::{apply_overrides, FieldError, ScenarioError};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Finite-difference step in normalised coordinates.
const FD_STEP: f64 = 1e-3;
/// Residual per sample standing in for a failed run (the fit backs away from it).
const FAILED_RESIDUAL: f64 = 1e3;

/// A parameter to fit: a numeric scenario field by its dotted path, within [min, max].
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// Dotted path, as `--set` takes it (`tires.vertical_damping`).
    pub path: String,
    /// Bounds, in the field's unit.
    pub min: f64,
    pub max: f64,
    /// Starting value; default: the scenario's own value (clamped into the bounds).
    #[serde(default)]
    pub start: Option<f64>,
}

/// One measured run with the scenario it was recorded in (the parameters are laid over it).
#[derive(Clone, Debug)]
pub struct CalibrationRun {
    pub scenario: Scenario,
    pub measured: Measured,
}

/// What to fit and how.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The ride control the runs were recorded with.
    pub mode: Mode,
    pub parameters: Vec<Parameter>,
    /// Signals to fit on (default: every measured one).
    pub signals: Option<Vec<String>>,
    /// Upper bound on residual evaluations (each is one run per measured run; a Jacobian
    /// costs one per parameter), default 200.
    pub max_evaluations: usize,
}

/// A fitted parameter.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub path: String,
    pub start: f64,
    pub value: f64,
    /// Standard error (linearised), in the field's unit; None if the data do not determine it.
    pub std_error: Option<f64>,
    pub min: f64,
    pub max: f64,
    /// Whether the estimate ended on a bound (then its standard error is not meaningful).
    pub at_bound: bool,
}

/// The fit of one measured run, before (at the start values) and after.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFit {
    pub before: Vec<SignalFit>,
    pub after: Vec<SignalFit>,
}

/// The result of a calibration.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationResult {
    pub estimates: Vec<Estimate>,
    /// Correlation matrix of the estimates, in `estimates` order (None where undetermined).
    pub correlations: Vec<Vec<Option<f64>>>,
    pub runs: Vec<RunFit>,
    /// Half the sum of squared normalised residuals, at the start and at the end.
    pub cost_start: f64,
    pub cost_final: f64,
    /// Residual evaluations (runs of every measured run, Jacobian columns included) the fit took.
    pub evaluations: usize,
    /// Whether the solver met its convergence test (false: it stopped on the evaluation budget
    /// or a numerical failure; the estimates are then the best point reached).
    pub converged: bool,
    /// Why the solver stopped.
    pub termination: String,
}

/// Progress of a calibration: evaluations so far and the current cost.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Progress {
    pub evaluations: usize,
    pub max_evaluations: usize,
    pub cost: f64,
}

/// Why a calibration could not be set up or run.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error("invalid calibration: {}", .0.iter().map(|e| format!("{}: {}", e.path, e.rule)).collect::<Vec<_>>().join("; "))]
    Invalid(Vec<FieldError>),
    /// Stopped by its cancel flag ([`calibrate_cancellable`]) after `evaluations` evaluations.
    #[error("the calibration was cancelled after {evaluations} evaluations")]
    Cancelled { evaluations: usize },
}

impl From<ScenarioError> for CalibrationError {
    fn from(e: ScenarioError) -> Self {
        CalibrationError::Invalid(e.errors)
    }
}

fn invalid(path: impl Into<String>, rule: impl Into<String>) -> CalibrationError {
    CalibrationError::Invalid(vec![FieldError { path: path.into(), rule: rule.into() }])
}

/// The number at a dotted path of a JSON value (`a.b[2]`).
pub(crate) fn number_at(v: &serde_json::Value, path: &str) -> Option<f64> {
    let mut cur = v;
    for part in path.split('.') {
        let (name, index) = match part.find('[') {
            Some(b) if part.ends_with(']') => (&part[..b], part[b + 1..part.len() - 1].parse::<usize>().ok()),
            _ => (part, None),
        };
        cur = cur.get(name)?;
        if let Some(i) = index {
            cur = cur.get(i)?;
        }
    }
    cur.as_f64()
}

/// A measured run's scenario: its speed column (mean) and its road column (a custom profile
/// under the front axle, the rear meeting it a wheelbase later) laid over `base`.
pub fn scenario_for(base: &Scenario, m: &Measured) -> Scenario {
    let mut s = base.clone();
    if let Some(v) = &m.speed {
        s.road.speed = v.iter().sum::<f64>() / v.len() as f64;
    }
    if let Some(h) = &m.road {
        let v = s.road.speed;
        s.road.front = Profile::Custom { points: m.t.iter().zip(h).map(|(t, h)| [v * t, *h]).collect() };
        s.road.rear = None;
    }
    // Long enough that the last output sample reaches the last measured one.
    if let Some(last) = m.t.last() {
        s.sim.duration = s.sim.duration.max(*last + s.sim.output_dt);
    }
    s
}

/// One signal of one run in the residual vector.
struct Block {
    run: usize,
    signal: String,
    /// Measured spread about its mean (the normalisation), signal unit.
    scale: f64,
    len: usize,
}

struct Problem<'a> {
    runs: &'a [CalibrationRun],
    spec: &'a Calibration,
    blocks: Vec<Block>,
    /// The solver's unconstrained coordinates z, and x = (1 + sin z)/2 in [0, 1].
    z: DVector<f64>,
    x: DVector<f64>,
    residuals: DVector<f64>,
    evaluations: &'a AtomicUsize,
    budget_spent: &'a AtomicBool,
    progress: &'a (dyn Fn(Progress) + Sync),
    /// Set by the caller to stop: runs stop at their next check, the solver at its next Jacobian.
    cancel: Option<&'a AtomicBool>,
}

impl Problem<'_> {
    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    fn value(&self, j: usize, x: f64) -> f64 {
        let p = &self.spec.parameters[j];
        p.min + x.clamp(0.0, 1.0) * (p.max - p.min)
    }

    /// The scenario of run `r` at normalised parameters x.
    fn scenario(&self, r: usize, x: &DVector<f64>) -> Result<Scenario, ScenarioError> {
        let sets: Vec<(String, String)> = (0..x.len())
            .map(|j| (self.spec.parameters[j].path.clone(), format!("{:e}", self.value(j, x[j]))))
            .collect();
        apply_overrides(&self.runs[r].scenario, &sets)
    }

    /// The residual blocks of run `r` at x (a failed run gives large residuals).
    fn run_residuals(&self, r: usize, x: &DVector<f64>) -> Vec<f64> {
        let sim = self.scenario(r, x).ok().and_then(|s| run_cancellable(&s, self.spec.mode, true, self.cancel).ok());
        let m = &self.runs[r].measured;
        let mut out = Vec::new();
        for b in self.blocks.iter().filter(|b| b.run == r) {
            let meas = m.signal(&b.signal).expect("block signal measured");
            match sim.as_ref().and_then(|s| series_signal(&s.series, &b.signal).map(|y| (&s.series.t, y))) {
                Some((ts, ys)) => out.extend(
                    m.t.iter()
                        .zip(meas)
                        .map(|(&t, &y)| interpolate(ts, ys, t).map_or(FAILED_RESIDUAL, |s| (s - y) / b.scale)),
                ),
                None => out.extend(std::iter::repeat_n(FAILED_RESIDUAL, b.len)),
            }
        }
        out
    }

    fn all_residuals(&self, x: &DVector<f64>) -> DVector<f64> {
        let per_run: Vec<Vec<f64>> = par_map(self.runs.len(), |r| self.run_residuals(r, x));
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        DVector::from_vec(per_run.concat())
    }
}

/// map over 0..n, in parallel natively.
fn par_map<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().map(f).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        (0..n).map(f).collect()
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, z: &DVector<f64>) {
        self.z = z.clone();
        if self.cancelled() {
            // No evaluation: `residuals` answers None, which ends the solver.
            return;
        }
        self.x = z.map(x_of_z);
        self.residuals = self.all_residuals(&self.x.clone());
        (self.progress)(Progress {
            evaluations: self.evaluations.load(Ordering::Relaxed),
            max_evaluations: self.spec.max_evaluations,
            cost: 0.5 * self.residuals.norm_squared(),
        });
    }
    fn params(&self) -> DVector<f64> {
        self.z.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        if self.cancelled() {
            return None;
        }
        Some(self.residuals.clone())
    }
    /// The Jacobian in z (chain rule through x = (1 + sin z)/2); None once the next one would
    /// exceed the evaluation budget, which stops the solver at its last accepted point.
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        if self.cancelled() {
            return None;
        }
        let n = self.x.len();
        if self.evaluations.load(Ordering::Relaxed) + n > self.spec.max_evaluations {
            self.budget_spent.store(true, Ordering::Relaxed);
            return None;
        }
        let mut j = self.jacobian_at(&self.x, &self.residuals);
        for (c, z) in self.z.iter().enumerate() {
            let dxdz = 0.5 * z.cos();
            j.column_mut(c).scale_mut(dxdz);
        }
        Some(j)
    }
}

/// Normalised parameter of a solver coordinate: x = (1 + sin z)/2, smooth and bounded.
fn x_of_z(z: f64) -> f64 {
    0.5 * (1.0 + z.sin())
}

/// The solver coordinate of a normalised parameter, kept off the bounds (where dx/dz = 0).
fn z_of_x(x: f64) -> f64 {
    (2.0 * x.clamp(1e-3, 1.0 - 1e-3) - 1.0).asin()
}

impl Problem<'_> {
    /// Forward differences, stepping back from the upper bound.
    fn jacobian_at(&self, x: &DVector<f64>, r0: &DVector<f64>) -> DMatrix<f64> {
        let n = x.len();
        let cols: Vec<(f64, DVector<f64>)> = par_map(n, |j| {
            let mut xp = x.clone();
            let h = if x[j] + FD_STEP <= 1.0 { FD_STEP } else { -FD_STEP };
            xp[j] += h;
            (h, self.all_residuals(&xp))
        });
        let mut jac = DMatrix::zeros(r0.len(), n);
        for (j, (h, r)) in cols.into_iter().enumerate() {
            jac.set_column(j, &((r - r0) / h));
        }
        jac
    }
}

/// Check a calibration without running it: the parameters name numeric fields with sound
/// bounds, the chosen signals are measured and vary, every run is valid at the start values.
pub fn check(runs: &[CalibrationRun], spec: &Calibration) -> Result<(), CalibrationError> {
    setup(runs, spec).map(|_| ())
}

/// The residual blocks and the normalised start point, after the checks of [`check`].
fn setup(runs: &[CalibrationRun], spec: &Calibration) -> Result<(Vec<Block>, DVector<f64>), CalibrationError> {
    if runs.is_empty() {
        return Err(invalid("runs", "needs at least one measured run"));
    }
    if spec.parameters.is_empty() {
        return Err(invalid("parameters", "needs at least one parameter"));
    }
    let mut errors = Vec::new();
    let base = serde_json::to_value(&runs[0].scenario).expect("scenario serializes");
    for (i, p) in spec.parameters.iter().enumerate() {
        let at = format!("parameters[{i}]");
        if number_at(&base, &p.path).is_none() {
            errors.push(FieldError {
                path: format!("{at}.path"),
                rule: format!("`{}` is not a numeric scenario field", p.path),
            });
        }
        if !(p.min.is_finite() && p.max.is_finite() && p.min < p.max) {
            errors.push(FieldError { path: format!("{at}.max"), rule: "bounds must be finite with min < max".into() });
        }
        if let Some(s) = p.start {
            if !(p.min..=p.max).contains(&s) {
                errors.push(FieldError { path: format!("{at}.start"), rule: "must lie within [min, max]".into() });
            }
        }
        if spec.parameters[..i].iter().any(|q| q.path == p.path) {
            errors.push(FieldError { path: format!("{at}.path"), rule: "appears twice".into() });
        }
    }
    if !errors.is_empty() {
        return Err(CalibrationError::Invalid(errors));
    }
    let mut blocks = Vec::new();
    for (r, cr) in runs.iter().enumerate() {
        for (name, v) in &cr.measured.signals {
            if spec.signals.as_ref().is_some_and(|s| !s.contains(name)) {
                continue;
            }
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let spread = (v.iter().map(|y| (y - mean) * (y - mean)).sum::<f64>() / v.len() as f64).sqrt();
            if spread <= 0.0 {
                return Err(invalid(format!("runs[{r}].{name}"), "is constant: nothing to fit"));
            }
            blocks.push(Block { run: r, signal: name.clone(), scale: spread, len: v.len() });
        }
    }
    if blocks.is_empty() {
        return Err(invalid("signals", "none of the chosen signals is measured"));
    }
    let m: usize = blocks.iter().map(|b| b.len).sum();
    let n = spec.parameters.len();
    if m <= n {
        return Err(invalid("runs", format!("{m} samples cannot determine {n} parameters")));
    }
    let x0 = DVector::from_iterator(
        n,
        spec.parameters.iter().map(|p| {
            let s = p.start.unwrap_or_else(|| number_at(&base, &p.path).unwrap_or(p.min));
            ((s - p.min) / (p.max - p.min)).clamp(0.0, 1.0)
        }),
    );
    // Each run must be valid at the start values.
    let sets: Vec<(String, String)> = spec
        .parameters
        .iter()
        .zip(x0.iter())
        .map(|(p, x)| (p.path.clone(), format!("{:e}", p.min + x * (p.max - p.min))))
        .collect();
    for r in runs {
        apply_overrides(&r.scenario, &sets)?;
    }
    Ok((blocks, x0))
}

/// Fit `spec.parameters` to the measured runs; `progress` hears of every evaluation.
pub fn calibrate(
    runs: &[CalibrationRun],
    spec: &Calibration,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<CalibrationResult, CalibrationError> {
    calibrate_cancellable(runs, spec, progress, None)
}

/// [`calibrate`] that stops with [`CalibrationError::Cancelled`] soon after `cancel` is set:
/// the run in progress stops at its next cancel check ([`run_cancellable`]) and the solver at
/// its next Jacobian. Without the flag set, the result is the same as [`calibrate`]'s.
pub fn calibrate_cancellable(
    runs: &[CalibrationRun],
    spec: &Calibration,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: Option<&AtomicBool>,
) -> Result<CalibrationResult, CalibrationError> {
    let (blocks, x0) = setup(runs, spec)?;
    let m: usize = blocks.iter().map(|b| b.len).sum();
    let n = spec.parameters.len();
    let evaluations = AtomicUsize::new(0);
    let budget_spent = AtomicBool::new(false);
    let z0 = x0.map(z_of_x);
    let mut problem = Problem {
        runs,
        spec,
        blocks,
        z: z0.clone(),
        x: z0.map(x_of_z),
        residuals: DVector::zeros(0),
        evaluations: &evaluations,
        budget_spent: &budget_spent,
        progress,
        cancel,
    };
    let stopped = |p: &Problem| -> Result<(), CalibrationError> {
        match p.cancelled() {
            true => Err(CalibrationError::Cancelled { evaluations: evaluations.load(Ordering::Relaxed) }),
            false => Ok(()),
        }
    };
    problem.set_params(&z0);
    let x_start = problem.x.clone();
    let cost_start = 0.5 * problem.residuals.norm_squared();
    let fits = |p: &Problem, x: &DVector<f64>| -> Vec<Vec<SignalFit>> {
        (0..runs.len())
            .map(|r| {
                let series = p
                    .scenario(r, x)
                    .ok()
                    .and_then(|s| run_cancellable(&s, spec.mode, true, cancel).ok())
                    .map(|r| r.series);
                series.map(|s| compare(&runs[r].measured, &s)).unwrap_or_default()
            })
            .collect()
    };
    stopped(&problem)?;
    let before = fits(&problem, &x_start);
    let (problem, report) = LevenbergMarquardt::new().with_patience(spec.max_evaluations.max(1)).minimize(problem);
    stopped(&problem)?;
    let x = problem.x.clone();
    let r = problem.residuals.clone();
    let cost_final = 0.5 * r.norm_squared();
    // Linearised covariance of the weighted fit as run (weights 1/s_k), by the sandwich
    // A⁻¹ Jᵀ Σ J A⁻¹ with A = JᵀJ and Σ the per-block residual variance; parameters on a
    // bound are left out (no standard error).
    let free: Vec<usize> = (0..n).filter(|&j| x[j] > 1e-6 && x[j] < 1.0 - 1e-6).collect();
    let jac = problem.jacobian_at(&x, &r);
    let dof = m as f64 / (m - n) as f64;
    let mut sigma2 = DVector::zeros(m);
    let mut row = 0;
    for b in &problem.blocks {
        let var = r.rows(row, b.len).norm_squared() / b.len as f64 * dof;
        sigma2.rows_mut(row, b.len).fill(var);
        row += b.len;
    }
    let jf = DMatrix::from_fn(m, free.len(), |i, c| jac[(i, free[c])]);
    let cov_free = jf.tr_mul(&jf).cholesky().map(|ch| {
        let a_inv = ch.inverse();
        let mut js = jf.clone();
        for i in 0..m {
            js.row_mut(i).scale_mut(sigma2[i]);
        }
        let meat = jf.tr_mul(&js);
        &a_inv * meat * &a_inv
    });
    let cov_free = cov_free.filter(|c| c.iter().all(|v| v.is_finite()));
    let cov = |i: usize, j: usize| -> Option<f64> {
        let (a, b) = (free.iter().position(|&f| f == i)?, free.iter().position(|&f| f == j)?);
        cov_free.as_ref().map(|c| c[(a, b)])
    };
    let range: Vec<f64> = spec.parameters.iter().map(|p| p.max - p.min).collect();
    let estimates = spec
        .parameters
        .iter()
        .enumerate()
        .map(|(j, p)| Estimate {
            path: p.path.clone(),
            start: p.min + x0[j] * range[j],
            value: p.min + x[j] * range[j],
            std_error: cov(j, j).filter(|v| *v > 0.0).map(|v| v.sqrt() * range[j]),
            min: p.min,
            max: p.max,
            at_bound: !free.contains(&j),
        })
        .collect();
    let correlations = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let d = cov(i, i)? * cov(j, j)?;
                    (d > 0.0).then(|| cov(i, j).map(|c| c / d.sqrt())).flatten()
                })
                .collect()
        })
        .collect();
    let after = fits(&problem, &x);
    stopped(&problem)?;
    let runs_fit = before.into_iter().zip(after).map(|(before, after)| RunFit { before, after }).collect();
    let spent = budget_spent.load(Ordering::Relaxed);
    let converged = !spent && report.termination.was_successful();
    let termination = if spent {
        "evaluation budget reached (max_evaluations)".to_string()
    } else {
        format!("{:?}", report.termination)
    };
    Ok(CalibrationResult {
        estimates,
        correlations,
        runs: runs_fit,
        cost_start,
        cost_final,
        evaluations: evaluations.load(Ordering::Relaxed),
        converged,
        termination,
    })
}

fn default_mode() -> Mode {
    Mode::None
}
fn default_evaluations() -> usize {
    200
}

/// A measured run as a calibration request gives it: the CSV text and overrides of its own.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasuredRunSpec {
    /// The measured run as CSV ([`Measured::from_csv`]).
    pub csv: String,
    /// Dotted-path overrides for this run (its speed, payload, ...), laid over the base.
    #[serde(default)]
    pub set: std::collections::BTreeMap<String, serde_json::Value>,
}

/// The calibration part of a request (`ridelab calibrate` and `POST /api/calibrations`); the
/// base scenario comes from the front end's own source fields.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSpec {
    /// Ride control the runs were recorded with (default none).
    #[serde(default = "default_mode")]
    pub mode: Mode,
    /// The parameters to fit.
    pub parameters: Vec<Parameter>,
    /// Signals to fit on (default: every measured one).
    #[serde(default)]
    pub signals: Option<Vec<String>>,
    /// Most residual evaluations (default 200).
    #[serde(default = "default_evaluations")]
    pub max_evaluations: usize,
    /// One or more measured runs (`ridelab calibrate --measured` adds to them).
    #[serde(default)]
    pub runs: Vec<MeasuredRunSpec>,
}

impl CalibrationSpec {
    /// Parse the CSVs and lay each run's overrides and measured speed/road over `base`;
    /// errors name the field (`runs[1].csv`, `runs[0].set.road.speed`, ...).
    pub fn prepare(&self, base: &Scenario) -> Result<(Vec<CalibrationRun>, Calibration), CalibrationError> {
        let mut errors = Vec::new();
        let mut runs = Vec::new();
        if self.runs.is_empty() {
            errors.push(FieldError { path: "runs".into(), rule: "needs at least one measured run".into() });
        }
        if self.max_evaluations == 0 || self.max_evaluations > 10_000 {
            errors.push(FieldError { path: "max_evaluations".into(), rule: "must be between 1 and 10000".into() });
        }
        if let Some(sig) = &self.signals {
            for (i, s) in sig.iter().enumerate() {
                if !ridelab_model::measured::SIGNALS.contains(&s.as_str()) {
                    errors.push(FieldError {
                        path: format!("signals[{i}]"),
                        rule: "must be one of cabin_acc, p_a, p_b, boom_angle".into(),
                    });
                }
            }
        }
        for (i, r) in self.runs.iter().enumerate() {
            let measured = match Measured::from_csv(&r.csv) {
                Ok(m) => m,
                Err(e) => {
                    errors.push(FieldError { path: format!("runs[{i}].csv"), rule: e.to_string() });
                    continue;
                }
            };
            let sets: Vec<(String, String)> = r.set.iter().map(|(k, v)| (k.clone(), v.to_string())).collect();
            match apply_overrides(base, &sets).and_then(|s| {
                let s = scenario_for(&s, &measured);
                ridelab_model::validate::validate(&s).map(|_| s)
            }) {
                Ok(s) => runs.push(CalibrationRun { scenario: s, measured }),
                Err(e) => errors.extend(e.errors.into_iter().map(|mut f| {
                    f.path = format!("runs[{i}].set.{}", f.path);
                    f
                })),
            }
        }
        if !errors.is_empty() {
            return Err(CalibrationError::Invalid(errors));
        }
        let cal = Calibration {
            mode: self.mode,
            parameters: self.parameters.clone(),
            signals: self.signals.clone(),
            max_evaluations: self.max_evaluations,
        };
        Ok((runs, cal))
    }

    /// Simulated seconds the calibration may cost at most: every run at every evaluation,
    /// one evaluation per parameter per Jacobian.
    pub fn work_seconds(runs: &[CalibrationRun], cal: &Calibration) -> f64 {
        let per_eval: f64 = runs.iter().map(|r| r.scenario.sim.duration).sum();
        per_eval * (cal.max_evaluations as f64) * (cal.parameters.len() as f64 + 1.0)
    }

    /// Plant steps the calibration may cost at most, counted as [`CalibrationSpec::work_seconds`].
    pub fn work_steps(runs: &[CalibrationRun], cal: &Calibration) -> f64 {
        let per_eval: f64 = runs.iter().map(|r| (r.scenario.sim.duration / r.scenario.sim.dt).round()).sum();
        per_eval * (cal.max_evaluations as f64) * (cal.parameters.len() as f64 + 1.0)
    }
}
