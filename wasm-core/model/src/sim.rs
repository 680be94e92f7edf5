//! Whole runs: equilibrium, fixed-step RK3 of the plant, sampled controller with zero-order
//! hold, outputs at the output rate and metrics at the plant rate; and the multi-mode report.

use crate::control::{ActiveRideControl, ArcLanes, Command, Measurement};
use crate::integrate::{check_finite, finite_probe, half_step_positions, rk3_step, rk3_step_posed, RunError};
use crate::metrics::{reductions, Metrics, MetricsAccumulator, METRIC_COUNT};
use crate::plant::{ix, Circuit, Held, Observation, Plant, N};
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which ride control runs.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// No ride control: valve closed.
    None,
    /// Active ride control (thesis ch. 4-5).
    Arc,
    /// Passive ride control: accumulator + orifice.
    Prc,
}

/// One row of [`MODES`], the table every layer reads: the CLI and the API parse names with
/// it, the charts take labels and colours from it, and the browser gets it through WASM
/// (labels, CSS colours).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ModeInfo {
    pub mode: Mode,
    /// The name in the API, the CLI and the report (`none`, `arc`, `prc`).
    pub name: &'static str,
    /// The name shown to people.
    pub label: &'static str,
    /// Chart and UI colour, sRGB.
    pub rgb: (u8, u8, u8),
    /// The same colour for CSS.
    pub css: &'static str,
    /// Line width on the time charts, × the charts' line width: the modes differ in width as
    /// well as in hue and lightness, so that they stay apart on a projector, in grey and for
    /// colour-blind viewers.
    pub line_width: f64,
    pub description: &'static str,
}

/// Every mode, in the order the UI and the reports list them.
pub const MODES: [ModeInfo; 3] = [
    ModeInfo {
        mode: Mode::None,
        name: "none",
        label: "no control",
        // Charcoal: 2.8:1 in luminance against ARC's blue, so that the two stay apart on a
        // projector (a mid grey is as light as the blue); 15:1 on white.
        rgb: (31, 41, 55),
        css: "#1f2937",
        line_width: 2.0,
        description: "no ride control: the lift cylinders' valve stays closed",
    },
    ModeInfo {
        mode: Mode::Arc,
        name: "arc",
        label: "ARC",
        rgb: (37, 99, 235),
        css: "#2563eb",
        line_width: 1.0,
        description: "active ride control: the load pressure's high-pass filter and the boom's PD drive the valve",
    },
    ModeInfo {
        mode: Mode::Prc,
        name: "prc",
        label: "PRC",
        // A dark orange: 5.2:1 on white, readable as text (WCAG asks 4.5:1).
        rgb: (194, 65, 12),
        css: "#c2410c",
        line_width: 1.0,
        description: "passive ride control: an accumulator behind an orifice on the piston side",
    },
];

impl Mode {
    pub const ALL: [Mode; 3] = [Mode::None, Mode::Arc, Mode::Prc];
    pub fn info(self) -> &'static ModeInfo {
        // MODES lists the modes in declaration order (tested).
        &MODES[self as usize]
    }
    pub fn name(self) -> &'static str {
        self.info().name
    }
    pub fn label(self) -> &'static str {
        self.info().label
    }
    pub fn rgb(self) -> (u8, u8, u8) {
        self.info().rgb
    }
    pub fn parse(s: &str) -> Option<Mode> {
        let s = s.trim();
        MODES.iter().find(|m| m.name == s).map(|m| m.mode)
    }
    /// A comma-separated list (`none,arc,prc`): each name known; a repeated mode counts once,
    /// in the order first named; empty parts are skipped (an empty list is the caller's call).
    pub fn parse_list(list: &str) -> Result<Vec<Mode>, String> {
        let mut out = Vec::new();
        for part in list.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let m = Mode::parse(part).ok_or_else(|| {
                format!("unknown mode `{part}`; known: {}", MODES.iter().map(|m| m.name).collect::<Vec<_>>().join(", "))
            })?;
            out.push(m);
        }
        Ok(Mode::unique(out))
    }
    /// Each mode once, in the order first given.
    pub fn unique(modes: Vec<Mode>) -> Vec<Mode> {
        let mut out: Vec<Mode> = Vec::with_capacity(modes.len());
        for m in modes {
            if !out.contains(&m) {
                out.push(m);
            }
        }
        out
    }
}

/// The one table of output series: each column's name (the field, the API's and the CSV's
/// name), unit and meaning. It generates [`Series`], [`UNITS`], the column list, the packed
/// form's optional-column bits, pre-allocation and decimation; the run loop says how each is
/// computed.
macro_rules! series_table {
    (
        always { $($r:ident [$ru:literal] $rdoc:literal,)* }
        optional { $($o:ident [$ou:literal] $odoc:literal,)* }
    ) => {
        /// Output series at the output rate. Names are part of the API contract; units in [`UNITS`].
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
        pub struct Series {
            $(#[doc = $rdoc] pub $r: Vec<f64>,)*
            $(
                #[doc = $odoc]
                #[serde(default, skip_serializing_if = "Option::is_none")]
                pub $o: Option<Vec<f64>>,
            )*
        }

        /// Unit of each series, in column order (the optional ones last).
        pub const UNITS: [(&str, &str); [$(stringify!($r),)* $(stringify!($o),)*].len()] =
            [$((stringify!($r), $ru),)* $((stringify!($o), $ou),)*];

        /// The optional columns of [`Series`], in [`UNITS`] order, by their bit in a packed run.
        const OPTIONAL_COLUMNS: usize = [$(stringify!($o),)*].len();

        impl Series {
            /// Columns by name, in [`UNITS`] order (present ones only).
            pub fn columns(&self) -> Vec<(&'static str, &Vec<f64>)> {
                let mut c = vec![$((stringify!($r), &self.$r),)*];
                $(if let Some(v) = &self.$o {
                    c.push((stringify!($o), v));
                })*
                c
            }

            /// Empty series with room for `n` samples; optional column i is there if
            /// `optional[i]` (in [`UNITS`] order).
            fn with_capacity(n: usize, optional: [bool; OPTIONAL_COLUMNS]) -> Series {
                let mut on = optional.into_iter();
                Series {
                    $($r: Vec::with_capacity(n),)*
                    $($o: on.next().unwrap_or(false).then(|| Vec::with_capacity(n)),)*
                }
            }

            /// Bit i set: optional column i is present.
            fn optional_bits(&self) -> u32 {
                [$(self.$o.is_some(),)*].iter().enumerate().filter(|(_, on)| **on).map(|(i, _)| 1u32 << i).sum()
            }

            /// Series from columns in [`UNITS`] order: the always-present ones, then the
            /// optional ones whose bit is set.
            fn from_columns(bits: u32, mut next: impl FnMut() -> Vec<f64>) -> Series {
                let flags: [bool; OPTIONAL_COLUMNS] = std::array::from_fn(|i| bits & (1 << i) != 0);
                let mut on = flags.into_iter();
                Series {
                    $($r: next(),)*
                    $($o: on.next().unwrap_or(false).then(&mut next),)*
                }
            }

            /// Every column through `f` (decimation).
            fn map(&self, f: impl Fn(&Vec<f64>) -> Vec<f64>) -> Series {
                Series { $($r: f(&self.$r),)* $($o: self.$o.as_ref().map(&f),)* }
            }
        }
    };
}

series_table! {
    always {
        t ["s"] "Time, s.",
        road_front ["m"] "Road height under the front axle (contact-patch average), m.",
        road_rear ["m"] "Road height under the rear axle, m.",
        cabin_acc ["m/s^2"] "Vertical acceleration at the cab point, m/s².",
        pitch_rate ["rad/s"] "Chassis pitch rate ω1, rad/s.",
        pressure_load ["Pa"] "Load pressure p_L = p_A − α·p_B, Pa.",
        p_a ["Pa"] "Piston-side pressure p_A, Pa (gauge).",
        p_b ["Pa"] "Rod-side pressure p_B, Pa (gauge).",
        boom_angle ["deg"] "Boom angle relative to the chassis, deg.",
        cylinder_position ["m"] "Piston position x_cyl, m.",
        valve_cmd ["V"] "Valve command u, V.",
        flow ["m^3/s"] "Valve flow Q, m³/s.",
        pitch ["deg"] "Chassis pitch θ1, deg (for the animated side view).",
        heave ["m"] "CoG heave y_H − y_H(0), m (for the animated side view).",
    }
    optional {
        filter_cmd ["V"] "ARC: the pressure filter's command, V.",
        pd_active ["0/1"] "ARC: 1 while the PD boom-angle loop is switched on.",
        accumulator_pressure ["Pa"] "PRC: accumulator gas pressure, Pa.",
    }
}

/// A mode's metrics and series as one flat array of f64, to move a run between WASM
/// instances (the browser's Web Worker and its page) without JSON:
/// `[n_samples, optional-column bits, METRIC_COUNT metrics, then each present column in UNITS order]`.
pub fn pack_run(metrics: &Metrics, series: &Series) -> Vec<f64> {
    let cols = series.columns();
    let n = series.t.len();
    let bits = series.optional_bits();
    let mut out = Vec::with_capacity(2 + METRIC_COUNT + cols.len() * n);
    out.push(n as f64);
    out.push(bits as f64);
    out.extend(metrics.values());
    for (_, c) in cols {
        out.extend_from_slice(c);
    }
    out
}

/// The inverse of [`pack_run`]; None if `data` is not a packed run.
pub fn unpack_run(data: &[f64]) -> Option<(Metrics, Series)> {
    let (&n, rest) = data.split_first()?;
    let (&bits, rest) = rest.split_first()?;
    if n < 0.0 || n.fract() != 0.0 || !(0.0..(1 << OPTIONAL_COLUMNS) as f64).contains(&bits) || bits.fract() != 0.0 {
        return None;
    }
    let (n, bits) = (n as usize, bits as u32);
    let metrics = Metrics::from_values(rest.get(..METRIC_COUNT)?.try_into().ok()?);
    let mut cols = rest[METRIC_COUNT..].chunks_exact(n.max(1));
    let count = UNITS.len() - OPTIONAL_COLUMNS + bits.count_ones() as usize;
    if Some(rest.len() - METRIC_COUNT) != count.checked_mul(n) {
        return None;
    }
    let next = || if n == 0 { Vec::new() } else { cols.next().map(|c| c.to_vec()).unwrap_or_default() };
    let s = Series::from_columns(bits, next);
    Some((metrics, s))
}

/// One mode's result.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeResult {
    pub metrics: Metrics,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<Series>,
}

/// Static state the run started from (for the report and the tests).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StaticState {
    /// Piston-side and rod-side pressures, Pa.
    pub p_a: f64,
    pub p_b: f64,
    /// Boom angle relative to the chassis, deg.
    pub boom_angle: f64,
    /// Chassis pitch, deg; CoG height, m.
    pub pitch: f64,
    pub y_h: f64,
    /// Piston position, m.
    pub cylinder_position: f64,
    /// Vertical load on the front and rear axles, N.
    pub axle_load_front: f64,
    pub axle_load_rear: f64,
}

/// A run's full detail (native callers: tests, benches, design tools).
#[derive(Clone, Debug)]
pub struct Run {
    pub metrics: Metrics,
    pub series: Series,
    pub initial: StaticState,
    /// The plant state at the end.
    pub final_state: [f64; N],
    /// Time during which at least one axle carried no load, s (per axle: the metrics).
    pub lift_off_time: f64,
}

/// Run one mode of a scenario. The scenario must be valid ([`crate::validate::validate`]).
pub fn run(s: &Scenario, mode: Mode) -> Result<Run, RunError> {
    run_with(s, mode, true)
}

/// [`run`], keeping the output series only when `series` is set: without them a run allocates
/// nothing proportional to its length (batches, tunings, metrics-only reports).
pub fn run_with(s: &Scenario, mode: Mode, series: bool) -> Result<Run, RunError> {
    run_cancellable(s, mode, series, None)
}

/// Plant steps between two looks at a cancel flag (about 2 ms of work on a desktop core).
const CANCEL_EVERY: u64 = 1024;

/// [`run_with`] that stops with [`RunError::Cancelled`] soon after `cancel` is set (it is
/// read every [`CANCEL_EVERY`] plant steps): servers set it when a client goes away or a
/// deadline passes.
pub fn run_cancellable(
    s: &Scenario,
    mode: Mode,
    series: bool,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Result<Run, RunError> {
    run_compiled::<f64>(&[s], mode, series, cancel).pop().expect("one lane")
}

/// Variants stepped together in an ensemble ([`run_ensemble`]).
pub const ENSEMBLE_LANES: usize = 4;

/// What variants must share to run in one ensemble: the time grid (dt's bits, steps, controller
/// period in steps) and the model's discrete settings (the circuit follows from the mode).
type EnsembleKey = (u64, u64, u64, bool, bool, bool);

fn ensemble_key(s: &Scenario, mode: Mode) -> EnsembleKey {
    let dt = s.sim.dt;
    let steps = (s.sim.duration / dt).round() as u64;
    let ctrl_every = if mode == Mode::Arc { ((s.arc.sample_time / dt).round() as u64).max(1) } else { 0 };
    let prc = mode == Mode::Prc;
    (dt.to_bits(), steps, ctrl_every, prc && s.prc.rod_vented, prc && s.prc.orifice_open, s.tires.slope_force)
}

/// Run one mode of many valid scenarios without series, [`ENSEMBLE_LANES`] at a time in
/// ensemble lanes ([`crate::lanes`]) where they share a time grid and discrete settings
/// (one lane at a time otherwise). Each result is bit for bit the one [`run_with`] gives
/// without series: batches, tunings and Monte Carlo studies call this. Stops with
/// [`RunError::Cancelled`] in every unfinished run soon after `cancel` is set.
pub fn run_ensemble(
    scenarios: &[&Scenario],
    mode: Mode,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    let mut groups: Vec<(EnsembleKey, Vec<usize>)> = Vec::new();
    for (i, s) in scenarios.iter().enumerate() {
        let k = ensemble_key(s, mode);
        match groups.iter_mut().find(|(g, _)| *g == k) {
            Some((_, members)) => members.push(i),
            None => groups.push((k, vec![i])),
        }
    }
    let mut out: Vec<Option<Result<Run, RunError>>> = scenarios.iter().map(|_| None).collect();
    for (_, members) in groups {
        for chunk in members.chunks(ENSEMBLE_LANES) {
            if chunk.len() == 1 {
                out[chunk[0]] = Some(run_compiled::<f64>(&[scenarios[chunk[0]]], mode, false, cancel).remove(0));
                continue;
            }
            if chunk.len() == 2 {
                // Two lanes (SSE2's width) cost less than four with two padded.
                let pair = [scenarios[chunk[0]], scenarios[chunk[1]]];
                for (&i, r) in chunk.iter().zip(run_compiled::<crate::lanes::Lanes<2>>(&pair, mode, false, cancel)) {
                    out[i] = Some(r);
                }
                continue;
            }
            // A chunk of three is padded with a copy of its last variant, its results dropped.
            let lanes: Vec<&Scenario> = (0..ENSEMBLE_LANES).map(|l| scenarios[chunk[l.min(chunk.len() - 1)]]).collect();
            let runs = run_compiled::<crate::lanes::Lanes<ENSEMBLE_LANES>>(&lanes, mode, false, cancel);
            for (&i, r) in chunk.iter().zip(runs) {
                out[i] = Some(r);
            }
        }
    }
    out.into_iter().map(|r| r.expect("every scenario ran")).collect()
}

/// [`run_lanes`] compiled for AVX2 where the processor has it, baseline x86-64 (SSE2)
/// otherwise: the same IEEE operations (AVX2 does not bring FMA), so the same bits. AVX2 gives
/// four lanes one vector, and every width VEX's three-operand forms, which save the register
/// copies the SSE2 build spends on about every other arithmetic instruction.
fn run_compiled<R: crate::lanes::Real>(
    scenarios: &[&Scenario],
    mode: Mode,
    keep: bool,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { run_lanes_avx2::<R>(scenarios, mode, keep, cancel) };
    }
    run_lanes::<R>(scenarios, mode, keep, cancel)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_lanes_avx2<R: crate::lanes::Real>(
    scenarios: &[&Scenario],
    mode: Mode,
    keep: bool,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    run_lanes::<R>(scenarios, mode, keep, cancel)
}

/// The run loop, for one variant (`R = f64`) or `R::LANES` in ensemble lanes sharing a time
/// grid and discrete settings. Lane by lane it does what the scalar loop does, in the same
/// order, and a lane that fails stops there (its error kept) while the others go on. Inlined
/// into its callers so that [`run_lanes_avx2`] compiles the whole loop with AVX2.
#[inline(always)]
fn run_lanes<R: crate::lanes::Real>(
    scenarios: &[&Scenario],
    mode: Mode,
    keep: bool,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    let lanes = R::LANES;
    debug_assert_eq!(scenarios.len(), lanes);
    let s0 = scenarios[0];
    let circuit = if mode == Mode::Prc { Circuit::Passive } else { Circuit::Valve };
    let plants: Vec<Plant> = scenarios.iter().map(|s| Plant::new(s, circuit)).collect();
    // Per-lane bookkeeping in fixed-size arrays (`R::Each`): one element for a single run, its
    // loops and indices resolved at compile time.
    let mut failed: R::Each<Option<RunError>> = R::each(|_| None);
    let mut x0 = Vec::with_capacity(lanes);
    for (l, (p, s)) in plants.iter().zip(scenarios).enumerate() {
        match p.equilibrium(s.cylinder.rod_pressure_static) {
            Ok(x) => x0.push(Some(x)),
            Err(e) => {
                failed[l] = Some(e);
                x0.push(None);
            }
        }
    }
    // A lane without an equilibrium rides along from another lane's (its results dropped).
    let Some(&Some(fill)) = x0.iter().find(|x| x.is_some()) else {
        return failed.into_iter().map(|e| Err(e.expect("every lane failed"))).collect();
    };
    let x0: Vec<[f64; N]> = x0.into_iter().map(|x| x.unwrap_or(fill)).collect();
    let plant = Plant::<R>::gather(&plants.iter().collect::<Vec<_>>());
    let mut x: [R; N] = std::array::from_fn(|j| R::from_fn(|l| x0[l][j]));
    let dt = s0.sim.dt;
    let steps = (s0.sim.duration / dt).round() as u64;
    let out_every = ((s0.sim.output_dt / dt).round() as u64).max(1);
    let ctrl_every = ((s0.arc.sample_time / dt).round() as u64).max(1);

    // The controller's inputs in lane l, from p_L (Pa) and the boom angle (rad) of all lanes.
    let measure = |l: usize, p_l: R, angle: R| Measurement { pressure_load: p_l.lane(l), boom_angle: angle.lane(l) };
    let zero = R::splat(0.0);
    let mut k1 = [zero; N];
    let mut obs = Observation::<R>::default();
    plant.rates(0.0, &x, zero, &mut k1, Some(&mut obs));
    // p_L as the run loop observes it (eq. 4.4 on the observed chamber pressures).
    let p_l0 = obs.p_a - plant.cyl.alpha * obs.p_b;
    let mut arc: R::Each<Option<ActiveRideControl>> = match mode {
        Mode::Arc => {
            let angle = plant.boom_angle(&x);
            R::each(|l| {
                let s = scenarios[l];
                Some(ActiveRideControl::new(&s.arc, s.valve.command_limit, measure(l, p_l0, angle)))
            })
        }
        _ => R::each(|_| None),
    };
    let initial: R::Each<StaticState> = R::each(|l| StaticState {
        p_a: obs.p_a.lane(l),
        p_b: obs.p_b.lane(l),
        boom_angle: plant.boom_angle(&x).lane(l).to_degrees(),
        pitch: x[ix::THETA1].lane(l).to_degrees(),
        y_h: x[ix::Y_H].lane(l),
        cylinder_position: obs.cyl_position.lane(l),
        axle_load_front: obs.tire_front.lane(l),
        axle_load_rear: obs.tire_rear.lane(l),
    });
    let mut metrics = MetricsAccumulator::<R>::new(dt, p_l0, R::from_fn(|l| initial[l].boom_angle));
    let n_out = if keep { (steps / out_every + 1) as usize } else { 0 };
    let has_arc = arc[0].is_some();
    let mut series: R::Each<Series> =
        R::each(|_| Series::with_capacity(n_out, [has_arc && keep, has_arc && keep, mode == Mode::Prc && keep]));
    let mut cmd: R::Each<Command> = R::each(|_| Command::default());
    // An ensemble steps its lanes' controllers in vectors (`ArcLanes`: the same operations lane
    // by lane, so the same bits), unless a lane's sensors are noisy; a single run keeps its own.
    let mut arc_lanes: Option<ArcLanes<R>> = if R::LANES > 1 && has_arc {
        ArcLanes::gather(&arc.as_ref().iter().filter_map(Option::as_ref).collect::<Vec<_>>())
    } else {
        None
    };
    let mut u = zero;
    // The least tire forces (N), the airborne time of each axle and the time with either
    // wheel off the ground (s), lane by lane in vectors.
    let mut tire_force_min = [R::splat(f64::INFINITY); 2];
    let mut airborne = [zero; 2];
    let mut lift_off_time = zero;
    let stroke: R::Each<f64> = R::each(|l| plants[l].cyl.stroke);
    let alive = |failed: &R::Each<Option<RunError>>| failed.as_ref().iter().any(|f| f.is_none());
    // A single run computes each RK stage's pose ahead, while the stage before it is evaluated
    // (`rk3_step_posed`: the same operations, so the same bits): it is bound by the latency of
    // the chain from a stage's velocities to the next's, which the pose's sines, square root
    // and divisions then leave. Ensemble lanes are bound by their instruction count instead,
    // which keeping the poses between stages raises (measured: a single run about 10 % faster,
    // an ensemble of four about 4 % slower), so they step as before.
    let posed = R::LANES == 1;
    // The pose of each step's first stage, computed by the step before.
    let mut pose = plant.pose(0.0, &x);
    for i in 0..=steps {
        let t = i as f64 * dt;
        if let Some(flag) = cancel {
            if i % CANCEL_EVERY == 0 && flag.load(std::sync::atomic::Ordering::Relaxed) {
                for f in failed.as_mut().iter_mut().filter(|f| f.is_none()) {
                    *f = Some(RunError::Cancelled { time: t });
                }
                break;
            }
        }
        // Stage 2's pose first: it needs only x, and the processor computes it while the
        // rates below wait on their own chain.
        // (Ensembles: a stand-in the loop never reads, which the compiler drops.)
        let pose2 = if posed { plant.pose(t + 0.5 * dt, &half_step_positions::<Held<R>, R, N>(&x, dt)) } else { pose };
        // The rates with the command held from the last sample; the observation (which the
        // command does not enter) is the controller's measurement.
        if posed {
            plant.rates_at(&pose, &x, u, &mut k1, Some(&mut obs));
        } else {
            plant.rates(t, &x, u, &mut k1, Some(&mut obs));
        }
        let p_l = obs.p_a - plant.cyl.alpha * obs.p_b;
        let angle = plant.boom_angle(&x);
        if has_arc && i % ctrl_every == 0 {
            if let Some(lanes) = arc_lanes.as_mut() {
                let c = lanes.step(p_l, angle);
                u = c.valve_cmd;
                if keep {
                    for (l, cmd) in cmd.as_mut().iter_mut().enumerate() {
                        let (valve_cmd, filter_cmd) = (u.lane(l), c.filter_cmd.lane(l));
                        *cmd = Command { valve_cmd, filter_cmd, pd_active: c.pd_active.lane(l) == 1.0 };
                    }
                }
            } else {
                for (l, c) in arc.as_mut().iter_mut().enumerate() {
                    if let (Some(c), None) = (c.as_mut(), &failed[l]) {
                        cmd[l] = c.step(measure(l, p_l, angle));
                    }
                }
                u = R::from_fn(|l| cmd[l].valve_cmd);
            }
            plant.command_rates(&x, u, &mut k1);
        }
        let angle = angle.to_degrees();
        // The finiteness test of `check_finite` (Σ v·0 is 0 for finite v) in every lane at once;
        // a lane that fails it is scanned for the state to name.
        let finite = finite_probe(&k1);
        // The outputs must be finite too (a state can stay finite while an output, e.g. the
        // cab point's acceleration with an absurd offset, overflows).
        let outputs = [obs.cabin_acc, p_l, u, obs.road.y_front, obs.road.y_rear];
        let outputs_finite = finite_probe(&outputs);
        // `check_piston_range`'s rule in every lane at once.
        let off_range = crate::plant::piston_out_of_range(obs.cyl_position, plant.cyl.stroke);
        // The common step: every lane alive and every check passed, the bookkeeping in vectors
        // (the same operations lane by lane as below: adding +0 leaves a time unchanged).
        let healthy = failed.as_ref().iter().all(|f| f.is_none())
            && R::all(finite.eq(zero) & outputs_finite.eq(zero))
            && !R::any(off_range);
        if healthy {
            tire_force_min = [tire_force_min[0].min(obs.tire_front), tire_force_min[1].min(obs.tire_rear)];
            if i < steps {
                // Time is counted per step, from the state at its start.
                let off = [obs.tire_front.le(zero), obs.tire_rear.le(zero)];
                let step = R::splat(dt);
                airborne[0] += R::select(off[0], step, zero);
                airborne[1] += R::select(off[1], step, zero);
                lift_off_time += R::select(off[0] | off[1], step, zero);
            }
        }
        for l in 0..lanes {
            if healthy && !(keep && i % out_every == 0) {
                break;
            }
            if failed[l].is_some() {
                continue;
            }
            let (p_l, angle, cabin_acc) = (p_l.lane(l), angle.lane(l), obs.cabin_acc.lane(l));
            if !healthy {
                let checked = if finite.lane(l) == 0.0 {
                    Ok(())
                } else {
                    let k1_l: [f64; N] = std::array::from_fn(|j| k1[j].lane(l));
                    check_finite(&Held { plant: &plants[l], u: u.lane(l) }, t, &k1_l)
                }
                .and_then(|_| crate::plant::check_piston_range(t, obs.cyl_position.lane(l), stroke[l]));
                if let Err(e) = checked {
                    failed[l] = Some(e);
                    continue;
                }
                let (front, rear) = (obs.tire_front.lane(l), obs.tire_rear.lane(l));
                tire_force_min[0].set_lane(l, tire_force_min[0].lane(l).min(front));
                tire_force_min[1].set_lane(l, tire_force_min[1].lane(l).min(rear));
                if i < steps {
                    let off = [front <= 0.0, rear <= 0.0];
                    for (a, o) in airborne.iter_mut().zip(off) {
                        if o {
                            a.set_lane(l, a.lane(l) + dt);
                        }
                    }
                    if off[0] || off[1] {
                        lift_off_time.set_lane(l, lift_off_time.lane(l) + dt);
                    }
                }
                // One test for all outputs (as `finite_probe`), the names only when one fails.
                if outputs_finite.lane(l) != 0.0 {
                    let names = ["cabin_acc", "pressure_load", "valve_cmd", "road_front", "road_rear"];
                    let (what, v) = names
                        .into_iter()
                        .zip(outputs.map(|o| o.lane(l)))
                        .find(|(_, v)| !v.is_finite())
                        .expect("a non-finite output");
                    failed[l] =
                        Some(RunError::NonFinite { time: t, state: format!("output {what}"), value: format!("{v}") });
                    continue;
                }
            }
            if keep && i % out_every == 0 {
                let series = &mut series[l];
                let x_l = |j: usize| x[j].lane(l);
                series.t.push(t);
                series.road_front.push(obs.road.y_front.lane(l));
                series.road_rear.push(obs.road.y_rear.lane(l));
                series.cabin_acc.push(cabin_acc);
                series.pitch_rate.push(x_l(ix::OMEGA1));
                series.pressure_load.push(p_l);
                series.p_a.push(obs.p_a.lane(l));
                series.p_b.push(obs.p_b.lane(l));
                series.boom_angle.push(angle);
                series.cylinder_position.push(obs.cyl_position.lane(l));
                series.valve_cmd.push(u.lane(l));
                series.flow.push(x_l(ix::FLOW));
                series.pitch.push(x_l(ix::THETA1).to_degrees());
                series.heave.push(x_l(ix::Y_H) - initial[l].y_h);
                if let (Some(f), Some(p)) = (series.filter_cmd.as_mut(), series.pd_active.as_mut()) {
                    f.push(cmd[l].filter_cmd);
                    p.push(if cmd[l].pd_active { 1.0 } else { 0.0 });
                }
                if let Some(a) = series.accumulator_pressure.as_mut() {
                    a.push(plants[l].acc.pressure(x_l(ix::ACC_OIL)));
                }
            }
        }
        // Every lane's sample at once (a lane failed by now has its results dropped).
        metrics.push(obs.cabin_acc, p_l, angle);
        if i == steps || !alive(&failed) {
            break;
        }
        let held = Held { plant: &plant, u };
        let t_next = (i + 1) as f64 * dt;
        if posed {
            pose = rk3_step_posed(&held, t, t_next, &mut x, dt, &k1, &pose2);
        } else {
            rk3_step(&held, t, &mut x, dt, &k1);
        }
        let finite = finite_probe(&x);
        for l in 0..lanes {
            if failed[l].is_none() && finite.lane(l) != 0.0 {
                let x_l: [f64; N] = std::array::from_fn(|j| x[j].lane(l));
                if let Err(e) = check_finite(&Held { plant: &plants[l], u: u.lane(l) }, t + dt, &x_l) {
                    failed[l] = Some(e);
                }
            }
        }
        if lanes > 1 {
            // A failed lane rides on from a live lane's state (its results are dropped), so
            // that its NaNs or wild angles do not send the plant's per-lane selects down both
            // sides (the run loop's own bookkeeping stays on its per-lane path from then on).
            if let Some(live) = failed.as_ref().iter().position(|f| f.is_none()) {
                for l in (0..lanes).filter(|&l| failed[l].is_some()) {
                    for v in x.iter_mut() {
                        let from = v.lane(live);
                        v.set_lane(l, from);
                    }
                }
            }
        }
    }
    let mut series = series.into_iter();
    let mut initial = initial.into_iter();
    (0..lanes)
        .map(|l| {
            let (series, initial) = (series.next().expect("a lane"), initial.next().expect("a lane"));
            if let Some(e) = failed[l].take() {
                return Err(e);
            }
            let mut m = metrics.finish(l);
            if let Some((name, v)) = crate::metrics::METRIC_NAMES.iter().zip(m.values()).find(|(_, v)| !v.is_finite()) {
                return Err(RunError::NonFinite {
                    time: scenarios[l].sim.duration,
                    state: format!("metric {name}"),
                    value: format!("{v}"),
                });
            }
            m.airborne_time_front = airborne[0].lane(l);
            m.airborne_time_rear = airborne[1].lane(l);
            m.tire_force_min_front = tire_force_min[0].lane(l);
            m.tire_force_min_rear = tire_force_min[1].lane(l);
            let final_state = std::array::from_fn(|j| x[j].lane(l));
            Ok(Run { metrics: m, series, initial, final_state, lift_off_time: lift_off_time.lane(l) })
        })
        .collect()
}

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
    let keep = opts.series || measured.is_some() || opts.spectra.is_some();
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
        let cost = |m: Mode| match m {
            Mode::Prc => 0,
            Mode::Arc => 1,
            Mode::None => 2,
        };
        let mut order: Vec<usize> = (0..modes.len()).collect();
        order.sort_by_key(|&i| cost(modes[i]));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_packed_run_unpacks_to_the_same_metrics_and_series() {
        let s = crate::presets::case1();
        for mode in Mode::ALL {
            let r = run(&s, mode).unwrap();
            let packed = pack_run(&r.metrics, &r.series);
            let (m, series) = unpack_run(&packed).expect("unpacks");
            assert_eq!(m, r.metrics, "{mode:?}");
            assert_eq!(series, r.series, "{mode:?}");
            // Truncated or corrupted data is refused, not misread.
            assert!(unpack_run(&packed[..packed.len() - 1]).is_none());
            let mut bad = packed.clone();
            bad[1] = 9.0;
            assert!(unpack_run(&bad).is_none());
        }
        assert!(unpack_run(&[]).is_none());
    }

    #[test]
    fn a_cancelled_run_stops_where_it_is_and_an_uncancelled_one_is_unchanged() {
        use std::sync::atomic::{AtomicBool, Ordering};
        let s = crate::presets::case1();
        let flag = AtomicBool::new(false);
        let free = run_cancellable(&s, Mode::Arc, false, Some(&flag)).unwrap();
        assert_eq!(free.metrics, run_with(&s, Mode::Arc, false).unwrap().metrics);
        flag.store(true, Ordering::Relaxed);
        assert_eq!(run_cancellable(&s, Mode::Arc, false, Some(&flag)).unwrap_err(), RunError::Cancelled { time: 0.0 });
        // Set from another thread mid-run: the run ends early, at a cancel check.
        let flag = AtomicBool::new(false);
        let long = Scenario { sim: crate::scenario::Sim { duration: 600.0, ..s.sim.clone() }, ..s.clone() };
        let err = std::thread::scope(|sc| {
            let h = sc.spawn(|| run_cancellable(&long, Mode::Prc, false, Some(&flag)));
            std::thread::sleep(std::time::Duration::from_millis(50));
            flag.store(true, Ordering::Relaxed);
            h.join().unwrap().unwrap_err()
        });
        match err {
            RunError::Cancelled { time } => {
                assert!(time > 0.0 && time < long.sim.duration, "{time}");
                let step = (time / s.sim.dt).round() as u64;
                assert_eq!(step % CANCEL_EVERY, 0, "stops at a check");
            }
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn the_modes_table_is_complete_and_consistent() {
        assert_eq!(MODES.map(|m| m.mode), Mode::ALL);
        for m in MODES {
            assert_eq!(Mode::parse(m.name), Some(m.mode));
            assert_eq!(serde_json::to_value(m.mode).unwrap(), m.name, "the serde name is the table's");
            let (r, g, b) = m.rgb;
            assert_eq!(m.css, format!("#{r:02x}{g:02x}{b:02x}"), "{}", m.name);
        }
        // Colours that stay apart: WCAG relative luminance and contrast ratios.
        let lum = |(r, g, b): (u8, u8, u8)| {
            let c = |v: u8| {
                let v = v as f64 / 255.0;
                if v <= 0.04045 {
                    v / 12.92
                } else {
                    ((v + 0.055) / 1.055).powf(2.4)
                }
            };
            0.2126 * c(r) + 0.7152 * c(g) + 0.0722 * c(b)
        };
        let contrast = |a: f64, b: f64| (a.max(b) + 0.05) / (a.min(b) + 0.05);
        for m in MODES {
            assert!(contrast(lum(m.rgb), 1.0) >= 4.5, "{} text on white: {:.2}", m.name, contrast(lum(m.rgb), 1.0));
        }
        let [none, arc, prc] = MODES.map(|m| lum(m.rgb));
        assert!(contrast(none, arc) >= 2.5, "no control against ARC: {:.2}", contrast(none, arc));
        assert!(contrast(none, prc) >= 2.5, "no control against PRC: {:.2}", contrast(none, prc));
        // ARC and PRC are as light as each other: hue (blue against orange, apart for the
        // common colour blindnesses) and the no-control line's width tell them from the rest.
        assert!(MODES[0].line_width > MODES[1].line_width && MODES[0].line_width > MODES[2].line_width);
        assert_eq!(Mode::parse_list(" arc, none,arc ,,prc").unwrap(), vec![Mode::Arc, Mode::None, Mode::Prc]);
        assert!(Mode::parse_list("arc,bogus").unwrap_err().contains("known: none, arc, prc"));
        assert!(Mode::parse_list("").unwrap().is_empty());
    }
}
