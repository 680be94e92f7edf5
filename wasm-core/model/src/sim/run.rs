//! One run: equilibrium, fixed-step RK3 of the plant, the sampled controller with zero-order
//! hold, outputs at the output rate and metrics at the plant rate; for one variant or for
//! ensemble lanes of variants that share a time grid.

use crate::control::{ActiveRideControl, ArcLanes, Command, Measurement};
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::modes::Mode;
use crate::numerics::integrate::{check_finite, finite_probe, half_step_positions, rk3_step, rk3_step_posed, RunError};
use crate::physics::plant::{ix, Circuit, Held, Observation, Plant, N};
use crate::scenario::Scenario;
use crate::series::{Columns, Series};
use serde::{Deserialize, Serialize};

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
    run_compiled::<f64>(&[s], mode, if series { Columns::ALL } else { Columns::NONE }, cancel).pop().expect("one lane")
}

/// [`run_lanes`] compiled for AVX2 where the processor has it, baseline x86-64 (SSE2)
/// otherwise: the same IEEE operations (AVX2 does not bring FMA), so the same bits. AVX2 gives
/// four lanes one vector, and every width VEX's three-operand forms, which save the register
/// copies the SSE2 build spends on about every other arithmetic instruction. Without AVX2 an
/// ensemble runs lane by lane (each lane's bits are its own run's): the optimised build then
/// holds one baseline copy of the loop instead of one for each lane count, each of which costs
/// the build about a minute of CPU.
pub(crate) fn run_compiled<R: crate::numerics::lanes::Real>(
    scenarios: &[&Scenario],
    mode: Mode,
    columns: Columns,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { run_lanes_avx2::<R>(scenarios, mode, columns, cancel) };
    }
    #[cfg(target_arch = "x86_64")]
    if R::LANES > 1 {
        return scenarios.iter().flat_map(|s| run_lanes::<f64>(&[s], mode, columns, cancel)).collect();
    }
    run_lanes::<R>(scenarios, mode, columns, cancel)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_lanes_avx2<R: crate::numerics::lanes::Real>(
    scenarios: &[&Scenario],
    mode: Mode,
    columns: Columns,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    run_lanes::<R>(scenarios, mode, columns, cancel)
}

/// The run loop, for one variant (`R = f64`) or `R::LANES` in ensemble lanes sharing a time
/// grid and discrete settings. Lane by lane it does what the scalar loop does, in the same
/// order, and a lane that fails stops there (its error kept) while the others go on. Inlined
/// into its callers so that [`run_lanes_avx2`] compiles the whole loop with AVX2.
#[inline(always)]
fn run_lanes<R: crate::numerics::lanes::Real>(
    scenarios: &[&Scenario],
    mode: Mode,
    columns: Columns,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    let mut run = match RunLoop::<R>::new(scenarios, mode, columns, Control::Builtin) {
        Ok(run) => run,
        Err(failed) => return failed,
    };
    loop {
        if !run.begin(cancel) {
            break;
        }
        if run.at_sample() {
            run.builtin_command();
        }
        if !run.end_step() {
            break;
        }
    }
    run.results()
}

/// Who commands the valve at the controller's samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Control {
    /// The mode's own: the built-in ARC (mode `arc`), none (the valve closed: `none`; `prc`'s
    /// circuit has no valve).
    Builtin,
    /// The caller's ([`super::stepping::Stepper`]): the valve circuit, its command set at each
    /// sample by [`RunLoop::set_command`].
    External,
}

/// The run loop's state between its steps: the plant, its state and the bookkeeping of every
/// lane. A step is [`RunLoop::begin`] (the rates and observation at the step's time), at a
/// controller sample the command ([`RunLoop::builtin_command`] or [`RunLoop::set_command`]),
/// then [`RunLoop::end_step`] (checks, outputs, metrics, the RK3 step to the next time). The
/// whole run is these in a loop ([`run_lanes`]); a stepping plant stops between them at each
/// sample to ask its caller for the command.
pub(crate) struct RunLoop<R: crate::numerics::lanes::Real> {
    plants: Vec<Plant>,
    plant: Plant<R>,
    /// Whether any series is kept, and which.
    keep: bool,
    /// Whether an optional series (the controller's or the accumulator's, lane by lane) is.
    keep_optional: bool,
    /// The kept series; in lanes, the always-present columns kept (`lanes_columns`, none for
    /// a single run) and their samples (in `series::SERIES` order, empty where not kept),
    /// every lane at once: a vector a sample, split into each lane's series at the end.
    columns: Columns,
    lanes_columns: Columns,
    always: [Vec<R>; crate::series::ALWAYS_COLUMNS],
    /// y_H at the start, m (the heave series' reference).
    y_h0: R,
    failed: R::Each<Option<RunError>>,
    x: [R; N],
    k1: [R; N],
    obs: Observation<R>,
    /// The pose of the step's first stage, and (single runs) of its second, computed ahead.
    pose: crate::physics::plant::PlantPose<R>,
    pose2: crate::physics::plant::PlantPose<R>,
    /// The valve command held since the last sample, V.
    u: R,
    /// The step's p_L (Pa) and boom angle (rad), from its observation.
    p_l: R,
    angle: R,
    /// The step's index, the steps of the run, the plant step (s), and the output and
    /// controller periods in steps.
    i: u64,
    steps: u64,
    dt: f64,
    duration: f64,
    out_every: u64,
    ctrl_every: u64,
    arc: R::Each<Option<ActiveRideControl>>,
    arc_lanes: Option<ArcLanes<R>>,
    cmd: R::Each<Command>,
    has_arc: bool,
    initial: R::Each<StaticState>,
    metrics: MetricsAccumulator<R>,
    series: R::Each<Series>,
    tire_force_min: [R; 2],
    airborne: [R; 2],
    lift_off_time: R,
    stroke: R::Each<f64>,
}

impl<R: crate::numerics::lanes::Real> RunLoop<R> {
    /// Whether the loop computes each RK stage's pose ahead, while the stage before it is
    /// evaluated (`rk3_step_posed`: the same operations, so the same bits): a single run is
    /// bound by the latency of the chain from a stage's velocities to the next's, which the
    /// pose's sines, square root and divisions then leave. Ensemble lanes are bound by their
    /// instruction count instead, which keeping the poses between stages raises, so they step
    /// without it.
    const POSED: bool = R::LANES == 1;

    /// The run at its start (step 0, its rates not yet taken), or every lane's error when no
    /// lane has an equilibrium.
    #[inline(always)]
    pub(crate) fn new(
        scenarios: &[&Scenario],
        mode: Mode,
        columns: Columns,
        control: Control,
    ) -> Result<RunLoop<R>, Vec<Result<Run, RunError>>> {
        let lanes = R::LANES;
        debug_assert_eq!(scenarios.len(), lanes);
        let s0 = scenarios[0];
        let circuit = if mode == Mode::Prc && control == Control::Builtin { Circuit::Passive } else { Circuit::Valve };
        let plants: Vec<Plant> = scenarios.iter().map(|s| Plant::new(s, circuit)).collect();
        // Per-lane bookkeeping in fixed-size arrays (`R::Each`): one element for a single run,
        // its loops and indices resolved at compile time.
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
            return Err(failed.into_iter().map(|e| Err(e.expect("every lane failed"))).collect());
        };
        let x0: Vec<[f64; N]> = x0.into_iter().map(|x| x.unwrap_or(fill)).collect();
        let plant = Plant::<R>::gather(&plants.iter().collect::<Vec<_>>());
        let x: [R; N] = std::array::from_fn(|j| R::from_fn(|l| x0[l][j]));
        let dt = s0.sim.dt;
        let steps = (s0.sim.duration / dt).round() as u64;
        let out_every = ((s0.sim.output_dt / dt).round() as u64).max(1);
        let ctrl_every = ((s0.arc.sample_time / dt).round() as u64).max(1);

        let zero = R::splat(0.0);
        let mut k1 = [zero; N];
        let mut obs = Observation::<R>::default();
        plant.rates(0.0, &x, zero, &mut k1, Some(&mut obs));
        // p_L as the run loop observes it (eq. 4.4 on the observed chamber pressures).
        let p_l0 = obs.p_a - plant.cyl.alpha * obs.p_b;
        let arc: R::Each<Option<ActiveRideControl>> = match (mode, control) {
            (Mode::Arc, Control::Builtin) => {
                let angle = plant.boom_angle(&x);
                R::each(|l| {
                    let s = scenarios[l];
                    let m = Measurement { pressure_load: p_l0.lane(l), boom_angle: angle.lane(l) };
                    Some(ActiveRideControl::new(&s.arc, s.valve.command_limit, m))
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
        let metrics = MetricsAccumulator::<R>::new(dt, p_l0, R::from_fn(|l| initial[l].boom_angle));
        let keep = !columns.is_empty();
        let n_out = if keep { (steps / out_every + 1) as usize } else { 0 };
        let has_arc = arc[0].is_some();
        let optional = [has_arc, has_arc, circuit == Circuit::Passive];
        let keep_optional = columns.any_optional() && optional.iter().any(|&o| o);
        // A single run's series take its samples as they come. In lanes, each lane's own
        // series hold the optional columns; the always-present ones are recorded a vector a
        // sample and moved in at the end.
        let lanes_columns = if R::LANES == 1 { Columns::NONE } else { columns };
        let series: R::Each<Series> = R::each(|_| {
            Series::with_capacity(n_out, if R::LANES == 1 { columns } else { columns.optional_only() }, optional)
        });
        let always = std::array::from_fn(|c| if lanes_columns.has(c) { Vec::with_capacity(n_out) } else { Vec::new() });
        let y_h0 = R::from_fn(|l| initial[l].y_h);
        // An ensemble steps its lanes' controllers in vectors (`ArcLanes`: the same operations
        // lane by lane, so the same bits), unless a lane's sensors are noisy; a single run
        // keeps its own.
        let arc_lanes: Option<ArcLanes<R>> = if R::LANES > 1 && has_arc {
            ArcLanes::gather(&arc.as_ref().iter().filter_map(Option::as_ref).collect::<Vec<_>>())
        } else {
            None
        };
        let stroke: R::Each<f64> = R::each(|l| plants[l].cyl.stroke);
        // The pose of each step's first stage, computed by the step before.
        let pose = plant.pose(0.0, &x);
        Ok(RunLoop {
            plants,
            plant,
            keep,
            keep_optional,
            columns,
            lanes_columns,
            always,
            y_h0,
            failed,
            x,
            k1,
            obs,
            pose,
            pose2: pose,
            u: zero,
            p_l: zero,
            angle: zero,
            i: 0,
            steps,
            dt,
            duration: s0.sim.duration,
            out_every,
            ctrl_every,
            arc,
            arc_lanes,
            cmd: R::each(|_| Command::default()),
            has_arc,
            initial,
            metrics,
            series,
            tire_force_min: [R::splat(f64::INFINITY); 2],
            airborne: [zero; 2],
            lift_off_time: zero,
            stroke,
        })
    }

    /// The step's time, s.
    #[inline(always)]
    pub(crate) fn t(&self) -> f64 {
        self.i as f64 * self.dt
    }

    /// Whether this step is a controller sample (the command may change at its start).
    #[inline(always)]
    pub(crate) fn at_sample(&self) -> bool {
        self.i % self.ctrl_every == 0
    }

    /// Plant steps between controller samples.
    pub(crate) fn steps_per_sample(&self) -> u64 {
        self.ctrl_every
    }

    /// The step's rates and observation, the command held from the last sample; false when
    /// `cancel` was found set (every live lane then fails as cancelled: the run is over).
    #[inline(always)]
    pub(crate) fn begin(&mut self, cancel: Option<&std::sync::atomic::AtomicBool>) -> bool {
        let (t, dt) = (self.t(), self.dt);
        if let Some(flag) = cancel {
            if self.i % CANCEL_EVERY == 0 && flag.load(std::sync::atomic::Ordering::Relaxed) {
                for f in self.failed.as_mut().iter_mut().filter(|f| f.is_none()) {
                    *f = Some(RunError::Cancelled { time: t });
                }
                return false;
            }
        }
        let plant = &self.plant;
        // Stage 2's pose first: it needs only x, and the processor computes it while the
        // rates below wait on their own chain. (Ensembles neither compute nor store it: a
        // stand-in copied into the loop's state cost them 4 % of their instructions.)
        if Self::POSED {
            self.pose2 = plant.pose(t + 0.5 * dt, &half_step_positions::<Held<R>, R, N>(&self.x, dt));
        }
        // The rates with the command held from the last sample; the observation (which the
        // command does not enter) is the controller's measurement.
        if Self::POSED {
            plant.rates_at(&self.pose, &self.x, self.u, &mut self.k1, Some(&mut self.obs));
        } else {
            plant.rates(t, &self.x, self.u, &mut self.k1, Some(&mut self.obs));
        }
        self.p_l = self.obs.p_a - plant.cyl.alpha * self.obs.p_b;
        self.angle = plant.boom_angle(&self.x);
        true
    }

    /// At a sample: the mode's own controller (ARC's law on the step's p_L and angle).
    #[inline(always)]
    pub(crate) fn builtin_command(&mut self) {
        if !self.has_arc {
            return;
        }
        let (p_l, angle) = (self.p_l, self.angle);
        if let Some(lanes) = self.arc_lanes.as_mut() {
            let c = lanes.step(p_l, angle);
            self.u = c.valve_cmd;
            if self.keep_optional {
                for (l, cmd) in self.cmd.as_mut().iter_mut().enumerate() {
                    let (valve_cmd, filter_cmd) = (self.u.lane(l), c.filter_cmd.lane(l));
                    *cmd = Command { valve_cmd, filter_cmd, pd_active: c.pd_active.lane(l) == 1.0 };
                }
            }
        } else {
            for (l, c) in self.arc.as_mut().iter_mut().enumerate() {
                if let (Some(c), None) = (c.as_mut(), &self.failed[l]) {
                    let m = Measurement { pressure_load: p_l.lane(l), boom_angle: angle.lane(l) };
                    self.cmd[l] = c.step(m);
                }
            }
            self.u = R::from_fn(|l| self.cmd[l].valve_cmd);
        }
        self.plant.command_rates(&self.x, self.u, &mut self.k1);
    }

    /// At a sample: the caller's valve command, V (held until the next sample).
    pub(crate) fn set_command(&mut self, u: R) {
        self.u = u;
        self.plant.command_rates(&self.x, self.u, &mut self.k1);
    }

    /// What the step shows a controller, lane `l` ([`Sample`]).
    pub(crate) fn sample(&self, l: usize) -> Sample {
        Sample {
            t: self.t(),
            p_a: self.obs.p_a.lane(l),
            p_b: self.obs.p_b.lane(l),
            pressure_load: self.p_l.lane(l),
            boom_angle_rad: self.angle.lane(l),
            cylinder_position: self.obs.cyl_position.lane(l),
            cabin_acc: self.obs.cabin_acc.lane(l),
            tire_force_front: self.obs.tire_front.lane(l),
            tire_force_rear: self.obs.tire_rear.lane(l),
            valve_cmd: self.u.lane(l),
        }
    }

    /// The step's checks, outputs and metrics, then the RK3 step to the next time; false when
    /// the run is over (its last step done, or every lane failed).
    #[inline(always)]
    pub(crate) fn end_step(&mut self) -> bool {
        let lanes = R::LANES;
        let (i, t, dt, steps) = (self.i, self.t(), self.dt, self.steps);
        let zero = R::splat(0.0);
        let (u, p_l) = (self.u, self.p_l);
        let angle = self.angle.to_degrees();
        let obs = &self.obs;
        // The finiteness test of `check_finite` (Σ v·0 is 0 for finite v) in every lane at
        // once; a lane that fails it is scanned for the state to name.
        let finite = finite_probe(&self.k1);
        // The outputs must be finite too (a state can stay finite while an output, e.g. the
        // cab point's acceleration with an absurd offset, overflows).
        let outputs = [obs.cabin_acc, p_l, u, obs.road_front, obs.road_rear];
        let outputs_finite = finite_probe(&outputs);
        // `check_piston_range`'s rule in every lane at once.
        let off_range = crate::physics::plant::piston_out_of_range(obs.cyl_position, self.plant.cyl.stroke);
        // The common step: every lane alive and every check passed, the bookkeeping in vectors
        // (the same operations lane by lane as below: adding +0 leaves a time unchanged).
        let healthy = self.failed.as_ref().iter().all(|f| f.is_none())
            && R::all(finite.eq(zero) & outputs_finite.eq(zero))
            && !R::any(off_range);
        if healthy {
            self.tire_force_min =
                [self.tire_force_min[0].min(obs.tire_front), self.tire_force_min[1].min(obs.tire_rear)];
            if i < steps {
                // Time is counted per step, from the state at its start.
                let off = [obs.tire_front.le(zero), obs.tire_rear.le(zero)];
                let step = R::splat(dt);
                self.airborne[0] += R::select(off[0], step, zero);
                self.airborne[1] += R::select(off[1], step, zero);
                self.lift_off_time += R::select(off[0] | off[1], step, zero);
            }
        }
        let out_step = self.keep && i % self.out_every == 0;
        if out_step {
            // Every lane's sample at once, in the series table's order (crate::series): t,
            // road_front, road_rear, cabin_acc, pitch_rate, pressure_load, p_a, p_b,
            // boom_angle, cylinder_position, valve_cmd, flow, pitch, heave, tire_force_front/
            // _rear. A lane that fails keeps recording (its series are dropped with its run).
            let x = &self.x;
            let sample = [
                R::splat(t),
                obs.road_front,
                obs.road_rear,
                obs.cabin_acc,
                x[ix::OMEGA1],
                p_l,
                obs.p_a,
                obs.p_b,
                angle,
                obs.cyl_position,
                u,
                x[ix::FLOW],
                x[ix::THETA1].to_degrees(),
                x[ix::Y_H] - self.y_h0,
                obs.tire_front,
                obs.tire_rear,
            ];
            if R::LANES == 1 {
                self.series[0].push_sample(self.columns, sample.map(|v| v.lane(0)));
            } else {
                for (c, (column, v)) in self.always.iter_mut().zip(sample).enumerate() {
                    if self.lanes_columns.has(c) {
                        column.push(v);
                    }
                }
            }
        }
        let lane_series = out_step && self.keep_optional;
        for l in 0..lanes {
            if healthy && !lane_series {
                break;
            }
            if self.failed[l].is_some() {
                continue;
            }
            if !healthy {
                let checked = if finite.lane(l) == 0.0 {
                    Ok(())
                } else {
                    let k1_l: [f64; N] = std::array::from_fn(|j| self.k1[j].lane(l));
                    check_finite(&Held { plant: &self.plants[l], u: u.lane(l) }, t, &k1_l)
                }
                .and_then(|_| crate::physics::plant::check_piston_range(t, obs.cyl_position.lane(l), self.stroke[l]));
                if let Err(e) = checked {
                    self.failed[l] = Some(e);
                    continue;
                }
                let (front, rear) = (obs.tire_front.lane(l), obs.tire_rear.lane(l));
                self.tire_force_min[0].set_lane(l, self.tire_force_min[0].lane(l).min(front));
                self.tire_force_min[1].set_lane(l, self.tire_force_min[1].lane(l).min(rear));
                if i < steps {
                    let off = [front <= 0.0, rear <= 0.0];
                    for (a, o) in self.airborne.iter_mut().zip(off) {
                        if o {
                            a.set_lane(l, a.lane(l) + dt);
                        }
                    }
                    if off[0] || off[1] {
                        self.lift_off_time.set_lane(l, self.lift_off_time.lane(l) + dt);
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
                    self.failed[l] =
                        Some(RunError::NonFinite { time: t, state: format!("output {what}"), value: format!("{v}") });
                    continue;
                }
            }
            if lane_series {
                let series = &mut self.series[l];
                if let Some(f) = series.filter_cmd.as_mut() {
                    f.push(self.cmd[l].filter_cmd);
                }
                if let Some(p) = series.pd_active.as_mut() {
                    p.push(if self.cmd[l].pd_active { 1.0 } else { 0.0 });
                }
                if let Some(a) = series.accumulator_pressure.as_mut() {
                    a.push(self.plants[l].acc.pressure(self.x[ix::ACC_GAS].lane(l)));
                }
            }
        }
        // Every lane's sample at once (a lane failed by now has its results dropped).
        self.metrics.push(obs.cabin_acc, p_l, angle);
        if i == steps || !self.failed.as_ref().iter().any(|f| f.is_none()) {
            return false;
        }
        let held = Held { plant: &self.plant, u };
        let t_next = (i + 1) as f64 * dt;
        if Self::POSED {
            self.pose = rk3_step_posed(&held, t, t_next, &mut self.x, dt, &self.k1, &self.pose2);
        } else {
            rk3_step(&held, t, &mut self.x, dt, &self.k1);
        }
        let finite = finite_probe(&self.x);
        for l in 0..lanes {
            if self.failed[l].is_none() && finite.lane(l) != 0.0 {
                let x_l: [f64; N] = std::array::from_fn(|j| self.x[j].lane(l));
                if let Err(e) = check_finite(&Held { plant: &self.plants[l], u: u.lane(l) }, t + dt, &x_l) {
                    self.failed[l] = Some(e);
                }
            }
        }
        if lanes > 1 {
            // A failed lane rides on from a live lane's state (its results are dropped), so
            // that its NaNs or wild angles do not send the plant's per-lane selects down both
            // sides (the run loop's own bookkeeping stays on its per-lane path from then on).
            if let Some(live) = self.failed.as_ref().iter().position(|f| f.is_none()) {
                for l in (0..lanes).filter(|&l| self.failed[l].is_some()) {
                    for v in self.x.iter_mut() {
                        let from = v.lane(live);
                        v.set_lane(l, from);
                    }
                }
            }
        }
        self.i += 1;
        true
    }

    /// Each lane's run (metrics, series, start and end), or why it failed.
    pub(crate) fn results(self) -> Vec<Result<Run, RunError>> {
        let RunLoop {
            mut failed,
            series,
            lanes_columns,
            mut always,
            initial,
            metrics,
            airborne,
            tire_force_min,
            lift_off_time,
            x,
            duration,
            ..
        } = self;
        let mut series = series.into_iter();
        let mut initial = initial.into_iter();
        (0..R::LANES)
            .map(|l| {
                let (mut series, initial) = (series.next().expect("a lane"), initial.next().expect("a lane"));
                if let Some(e) = failed[l].take() {
                    return Err(e);
                }
                for (c, column) in always.iter_mut().enumerate().filter(|(c, _)| lanes_columns.has(*c)) {
                    series.set_always(c, R::lane_column(column, l));
                }
                let mut m = metrics.finish(l);
                if let Some((name, v)) =
                    crate::metrics::METRIC_NAMES.iter().zip(m.values()).find(|(_, v)| !v.is_finite())
                {
                    return Err(RunError::NonFinite {
                        time: duration,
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
}

/// What a controller can measure at one of its samples (and what it is judged by), SI: the
/// observation of the plant at the sample's time, before the command at that time acts.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// The sample's time, s.
    pub t: f64,
    /// Piston-side and rod-side chamber pressures p_A, p_B, Pa (gauge).
    pub p_a: f64,
    pub p_b: f64,
    /// Load pressure p_L = p_A − α·p_B (eq. 4.4), Pa: what the thesis's ARC filters.
    pub pressure_load: f64,
    /// Boom angle relative to the chassis, rad (the PD loop's input).
    pub boom_angle_rad: f64,
    /// Piston position x_cyl, m (0 retracted).
    pub cylinder_position: f64,
    /// Vertical acceleration at the cab point, m/s² (for evaluation: the metrics' input).
    pub cabin_acc: f64,
    /// Front and rear tire forces, N (0 while airborne).
    pub tire_force_front: f64,
    pub tire_force_rear: f64,
    /// The valve command held until this sample, V.
    pub valve_cmd: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn a_packed_run_unpacks_to_the_same_metrics_and_series() {
        let s = crate::presets::case1();
        for mode in Mode::ALL {
            let r = run(&s, mode).unwrap();
            let packed = crate::series::pack_run(&r.metrics, &r.series);
            let (m, series) = crate::series::unpack_run(&packed).expect("unpacks");
            assert_eq!(m, r.metrics, "{mode:?}");
            assert_eq!(series, r.series, "{mode:?}");
            // Truncated or corrupted data is refused, not misread.
            assert!(crate::series::unpack_run(&packed[..packed.len() - 1]).is_none());
            let mut bad = packed.clone();
            bad[1] = 9.0;
            assert!(crate::series::unpack_run(&bad).is_none());
        }
        assert!(crate::series::unpack_run(&[]).is_none());
    }
}
