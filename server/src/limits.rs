//! The per-run limits (`--max-run-seconds`, `--max-run-steps`, `--max-output-samples`) that
//! every job kind applies to each scenario it runs: a run, each variant of a batch, each member
//! of a tuning, each measured run of a calibration, the scenario of a robustness study. One
//! place, so that no job kind can run, or keep the series of, a scenario a run would refuse.

use crate::config::Config;
use crate::error::{ApiError, ApiResult};
use ridelab_model::Scenario;

/// What running a scenario in `modes` modes costs: simulated seconds, plant steps, and output
/// samples when its series are kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunCost {
    pub seconds: f64,
    pub steps: f64,
    pub samples: f64,
}

impl RunCost {
    pub fn of(s: &Scenario, modes: usize) -> RunCost {
        let m = modes as f64;
        RunCost {
            seconds: s.sim.duration * m,
            steps: (s.sim.duration / s.sim.dt).round() * m,
            samples: ((s.sim.duration / s.sim.output_dt).round() + 1.0) * m,
        }
    }
}

/// Check `s` run in `modes` modes against the per-run limits (`series`: its series are kept,
/// with what else a client could do about too many samples, appended to the message),
/// naming the field `{prefix}sim.duration`, `sim.dt` or `sim.output_dt`, and `what` the
/// scenario is in the message when it is one of a job's ("" for a run's own).
pub fn check_run(
    config: &Config,
    s: &Scenario,
    modes: usize,
    series: Option<&str>,
    prefix: &str,
    what: &str,
) -> ApiResult<RunCost> {
    let c = RunCost::of(s, modes);
    let of = if what.is_empty() { String::new() } else { format!(" of {what}") };
    if c.seconds > config.max_run_seconds {
        return Err(ApiError::Limit {
            path: format!("{prefix}sim.duration"),
            detail: format!(
                "{} simulated seconds (duration × modes){of} exceeds this server's limit of {} s per run",
                c.seconds, config.max_run_seconds
            ),
        });
    }
    if c.steps > config.max_run_steps as f64 {
        return Err(ApiError::Limit {
            path: format!("{prefix}sim.dt"),
            detail: format!(
                "{:.0} plant steps (duration/dt × modes){of} exceed this server's limit of {} per run",
                c.steps, config.max_run_steps
            ),
        });
    }
    if let Some(hint) = series.filter(|_| c.samples > config.max_output_samples as f64) {
        return Err(ApiError::Limit {
            path: format!("{prefix}sim.output_dt"),
            detail: format!(
                "{:.0} output samples (duration/output_dt + 1, × modes){of} exceed this server's limit of {}; \
                 raise sim.output_dt{hint}",
                c.samples, config.max_output_samples
            ),
        });
    }
    Ok(c)
}

/// The most bytes a run's answer can take while it is made and sent (`series`: its series are
/// kept): each kept sample of each series as an f64 (8 bytes) and as JSON (at most 25: sign,
/// 17 digits, point, exponent and comma), one column more for the spectra (at most half a
/// record's samples in each of its four arrays); the measured run's text four times (read,
/// parsed to numbers, turned into the run's road and echoed in its scenario); the scenario's
/// JSON (`scenario_bytes`) in the answer and in the cache keys, one a mode and the report's;
/// and 64 KiB a mode for the metrics and names.
pub fn answer_bound(cost: RunCost, modes: usize, series: bool, measured_bytes: usize, scenario_bytes: usize) -> u64 {
    const PER_VALUE: f64 = 8.0 + 25.0;
    let columns = (ridelab_model::series::UNITS.len() + 1) as f64;
    let kept = if series { cost.samples * columns * PER_VALUE } else { 0.0 };
    let m = modes as f64;
    (kept + 4.0 * measured_bytes as f64 + (2.0 + m) * scenario_bytes as f64 + 65_536.0 * m).ceil() as u64
}

/// Check a job's total plant steps against the queue's limit (`--max-queued-steps`).
pub fn check_job_steps(config: &Config, steps: f64, path: &str, counted: &str) -> ApiResult<()> {
    if steps > config.max_queued_steps as f64 {
        return Err(ApiError::Limit {
            path: path.into(),
            detail: format!(
                "{steps:.0} plant steps ({counted}) exceed this server's limit of {} per job",
                config.max_queued_steps
            ),
        });
    }
    Ok(())
}
