//! A stepping plant: the machine advanced one controller sample at a time, its valve
//! commanded by the caller (a controller of the user's own: Python, a test harness, an FMU's
//! importer), or by a built-in mode. It is the run loop itself ([`RunLoop`]) stopped at each
//! sample to take the command, so the built-in ARC's commands fed back in give ARC's run bit
//! for bit, and a built-in mode stepped gives that mode's run.

use super::run::{Control, Run, RunLoop, Sample};
use crate::modes::Mode;
use crate::numerics::integrate::RunError;
use crate::scenario::Scenario;
use crate::series::Columns;

/// Who commands the valve of a [`Stepper`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Commander {
    /// The caller, through [`Stepper::step`]'s command (V): the valve circuit, as ARC's.
    External,
    /// A built-in mode (`none`, `arc`, `prc`): the command given to `step` is ignored.
    Builtin(Mode),
}

/// Why a step was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The command is not a finite number within ±the valve's command limit.
    #[error("the valve command must be a finite number within ±{limit} V, not {value}")]
    BadCommand { value: f64, limit: f64 },
    /// The run has ended (its duration reached, or it failed): nothing more to step.
    #[error("the run has ended at t = {time} s")]
    Ended { time: f64 },
    /// The simulation failed (numerical blow-up, the piston far past its stroke).
    #[error(transparent)]
    Run(#[from] RunError),
}

/// The plant stepped sample by sample.
pub struct Stepper {
    run: Option<RunLoop<f64>>,
    ended: Option<Result<Run, RunError>>,
    commander: Commander,
    limit: f64,
    sample_time: f64,
    duration: f64,
    samples: u64,
}

impl Stepper {
    /// The machine at rest on its equilibrium, at its first sample (t = 0): read it with
    /// [`Stepper::sample`], then [`Stepper::step`] with each command. `s` must be valid
    /// ([`crate::validate::validate`]); `series` keeps the output series for the report.
    pub fn new(s: &Scenario, commander: Commander, series: bool) -> Result<Stepper, RunError> {
        let (mode, control) = match commander {
            Commander::External => (Mode::None, Control::External),
            Commander::Builtin(m) => (m, Control::Builtin),
        };
        let mut run = match RunLoop::<f64>::new(&[s], mode, if series { Columns::ALL } else { Columns::NONE }, control)
        {
            Ok(run) => run,
            Err(mut failed) => return Err(failed.pop().expect("one lane").expect_err("no equilibrium")),
        };
        // Step 0 is a sample: its observation is the first thing a controller sees.
        run.begin(None);
        let samples = (s.sim.duration / s.sim.dt).round() as u64 / run.steps_per_sample() + 1;
        Ok(Stepper {
            run: Some(run),
            ended: None,
            commander,
            limit: s.valve.command_limit,
            sample_time: s.arc.sample_time,
            duration: s.sim.duration,
            samples,
        })
    }

    /// What the controller measures now (the latest sample); None once the run has ended.
    pub fn sample(&self) -> Option<Sample> {
        self.run.as_ref().map(|r| r.sample(0))
    }

    /// The controller's period, s (`arc.sample_time`: the plant holds each command that long).
    pub fn sample_time(&self) -> f64 {
        self.sample_time
    }

    /// The samples of the whole run (its duration over the sample time, and the one at t = 0).
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The run's duration, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The valve's command limit, V (a command beyond ± it is refused).
    pub fn command_limit(&self) -> f64 {
        self.limit
    }

    /// Whether the run has ended.
    pub fn ended(&self) -> bool {
        self.run.is_none()
    }

    /// Hold `command` (V; ignored by a built-in mode) over one sample period: the next sample,
    /// or None when the run reached its end (then [`Stepper::result`] has its metrics).
    pub fn step(&mut self, command: f64) -> Result<Option<Sample>, StepError> {
        let Some(run) = self.run.as_mut() else {
            return Err(StepError::Ended { time: self.duration });
        };
        match self.commander {
            Commander::External => {
                if !command.is_finite() || command.abs() > self.limit {
                    return Err(StepError::BadCommand { value: command, limit: self.limit });
                }
                run.set_command(command);
            }
            Commander::Builtin(_) => run.builtin_command(),
        }
        loop {
            let going = run.end_step();
            if !going {
                break;
            }
            run.begin(None);
            if run.at_sample() {
                return Ok(Some(run.sample(0)));
            }
        }
        // The end: its duration reached, or the run failed on the way.
        let run = self.run.take().expect("a running loop");
        let result = run.results().pop().expect("one lane");
        self.ended = Some(result.clone());
        match result {
            Ok(_) => Ok(None),
            Err(e) => Err(StepError::Run(e)),
        }
    }

    /// The whole run, once it has ended: metrics, series (if kept), start and end; None before.
    pub fn result(&self) -> Option<&Result<Run, RunError>> {
        self.ended.as_ref()
    }

    /// Step to the end with `controller` deciding each command from each sample: the run.
    pub fn run_with(mut self, mut controller: impl FnMut(&Sample) -> f64) -> Result<Run, StepError> {
        let mut sample = self.sample().expect("a new stepper is at its first sample");
        loop {
            match self.step(controller(&sample))? {
                Some(next) => sample = next,
                None => return Ok(self.ended.take().expect("ended").expect("a run that ended well")),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{ActiveRideControl, Measurement};

    /// ARC's own controller, outside the plant, fed what the stepper measures.
    fn arc_outside(s: &Scenario, first: &Sample) -> impl FnMut(&Sample) -> f64 {
        let m = |x: &Sample| Measurement { pressure_load: x.pressure_load, boom_angle: x.boom_angle_rad };
        let mut arc = ActiveRideControl::new(&s.arc, s.valve.command_limit, m(first));
        move |x: &Sample| arc.step(m(x)).valve_cmd
    }

    #[test]
    fn arc_fed_back_from_outside_is_arcs_run_bit_for_bit() {
        for s in [crate::presets::case1(), crate::presets::case2()] {
            let want = crate::sim::run(&s, Mode::Arc).unwrap();
            let stepper = Stepper::new(&s, Commander::External, true).unwrap();
            let first = stepper.sample().unwrap();
            let got = stepper.run_with(arc_outside(&s, &first)).unwrap();
            assert_eq!(got.metrics, want.metrics);
            assert_eq!(got.final_state, want.final_state);
            for (name, col) in want.series.columns() {
                let mine = got.series.columns().into_iter().find(|(n, _)| *n == name);
                if let Some((_, v)) = mine {
                    assert_eq!(v, col, "{name}");
                }
            }
            assert_eq!(got.series.valve_cmd, want.series.valve_cmd);
        }
    }

    #[test]
    fn a_built_in_mode_stepped_is_its_run() {
        let s = crate::presets::case1();
        for mode in Mode::ALL {
            let want = crate::sim::run(&s, mode).unwrap();
            let mut st = Stepper::new(&s, Commander::Builtin(mode), true).unwrap();
            let mut n = 1;
            while st.step(123.0).unwrap().is_some() {
                n += 1;
            }
            assert_eq!(n, st.samples(), "{mode:?}: one sample per period and the one at 0");
            let got = st.result().unwrap().as_ref().unwrap();
            assert_eq!(got.metrics, want.metrics, "{mode:?}");
            assert_eq!(got.series, want.series, "{mode:?}");
            assert_eq!(st.step(0.0), Err(StepError::Ended { time: s.sim.duration }));
        }
    }

    #[test]
    fn the_first_sample_is_the_rest_state_and_bad_commands_are_refused() {
        let s = crate::presets::case1();
        let mut st = Stepper::new(&s, Commander::External, false).unwrap();
        let first = st.sample().unwrap();
        let rest = crate::sim::run(&s, Mode::None).unwrap().initial;
        assert_eq!((first.t, first.p_a, first.p_b), (0.0, rest.p_a, rest.p_b));
        assert_eq!(first.boom_angle_rad.to_degrees(), rest.boom_angle);
        assert!(
            (first.tire_force_front + first.tire_force_rear - rest.axle_load_front - rest.axle_load_rear).abs() < 1e-6
        );
        for bad in [f64::NAN, f64::INFINITY, 10.5, -11.0] {
            assert!(matches!(st.step(bad), Err(StepError::BadCommand { .. })), "{bad}");
        }
        // Refused commands change nothing: the next good one steps from t = 0.
        let next = st.step(0.0).unwrap().unwrap();
        assert!((next.t - s.arc.sample_time).abs() < 1e-12, "{}", next.t);
        // A closed valve from outside is the no-control run.
        let closed = Stepper::new(&s, Commander::External, false).unwrap().run_with(|_| 0.0).unwrap();
        assert_eq!(closed.metrics, crate::sim::run_with(&s, Mode::None, false).unwrap().metrics);
    }
}
