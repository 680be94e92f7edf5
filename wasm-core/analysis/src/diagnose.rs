//! Warnings a front end shows beside a run's metrics, so that a result past the model's
//! sensible range is never read as a good one: an ARC loop that limit-cycles at the valve's
//! command limit (the gains are past the pressure loop's stability limit; docs/results.md
//! gives the critical K_f), an ARC loop closer to that limit than the presets' 6 dB gain margin
//! (the design tools' [`crate::design::gain_margin`]: the warning comes before the limit cycle,
//! while the run still looks like a better one), and a boom that drifts. The thresholds are stated here and in
//! docs/model.md §8.

use ridelab_model::modes::Mode;
use ridelab_model::series::Series;
use ridelab_model::{Metrics, Scenario};
use serde::Serialize;

/// |valve command| at or above this fraction of its limit counts as saturated.
pub const SATURATED_LEVEL: f64 = 0.95;
/// Share of the run's last quarter (after the bump has passed, on the thesis's cases) spent
/// saturated above which the command counts as a sustained limit cycle rather than a peak.
pub const SATURATED_SHARE: f64 = 0.10;
/// |boom final deviation|, deg, above which the boom is said to drift (the PD loop's target is
/// ≤ 0.2°, docs/model.md §14; a degree is plainly visible at the bucket).
pub const DRIFT_DEG: f64 = 1.0;

/// One warning about a mode's run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Warning {
    /// `limit_cycle`, `low_gain_margin` or `boom_drift`.
    pub kind: &'static str,
    /// Whether the run's figures must not be read as a result (front ends show them as
    /// invalid, never as an improvement): the loop oscillates, or is within the presets'
    /// margin of doing so. A drifting boom is a result, with its warning.
    pub invalid: bool,
    pub message: String,
    /// The tunables it concerns (the sliders to flag).
    pub paths: Vec<&'static str>,
}

/// The share of the last quarter of `cmd` at or beyond `level` × `limit` in magnitude.
pub fn saturated_share(cmd: &[f64], limit: f64, level: f64) -> f64 {
    let tail = &cmd[cmd.len() - cmd.len() / 4..];
    if tail.is_empty() || limit <= 0.0 {
        return 0.0;
    }
    tail.iter().filter(|u| u.abs() >= level * limit).count() as f64 / tail.len() as f64
}

/// The warnings for `mode`'s run on `s`.
pub fn warnings(s: &Scenario, mode: Mode, metrics: &Metrics, series: &Series) -> Vec<Warning> {
    let margin = if mode == Mode::Arc { crate::design::gain_margin(s).ok().flatten() } else { None };
    warnings_with(s, mode, metrics, series, margin)
}

/// [`warnings`] with the loop's gain margin already computed (`margin`: `s`'s
/// [`crate::design::gain_margin`], None if it has none).
pub fn warnings_with(
    s: &Scenario,
    mode: Mode,
    metrics: &Metrics,
    series: &Series,
    margin: Option<crate::design::GainMargin>,
) -> Vec<Warning> {
    let mut out = Vec::new();
    if mode == Mode::Arc {
        let limit = s.valve.command_limit;
        let share = saturated_share(&series.valve_cmd, limit, SATURATED_LEVEL);
        if share > SATURATED_SHARE {
            out.push(Warning {
                kind: "limit_cycle",
                invalid: true,
                message: format!(
                    "unstable: the valve command sits at its ±{limit:.0} V limit for {:.0} % of the run's last quarter \
                     (a limit cycle; lower the filter gain K_f or the lowering/raising gains)",
                    100.0 * share
                ),
                paths: vec!["arc.filter_gain", "arc.lowering_gain", "arc.raising_gain"],
            });
        } else if let Some(gm) = margin {
            if gm.margin_db < crate::design::MIN_GAIN_MARGIN_DB {
                out.push(Warning {
                    kind: "low_gain_margin",
                    invalid: true,
                    message: format!(
                        "near the stability limit: gain margin {:.1} dB, under the presets' {:.0} dB (limit K_f = {:.2e}, \
                         {:.0} Hz): not a result",
                        gm.margin_db,
                        crate::design::MIN_GAIN_MARGIN_DB,
                        gm.critical_gain,
                        gm.frequency
                    ),
                    paths: ridelab_model::tunables::FILTER_GAINS.to_vec(),
                });
            }
        }
    }
    let drift = metrics.boom_angle_final_dev_deg;
    if drift.abs() > DRIFT_DEG {
        out.push(Warning {
            kind: "boom_drift",
            invalid: false,
            message: format!(
                "the boom drifts {drift:+.1}° over the run{}",
                if mode == Mode::Arc && !s.arc.pd_enabled { " (the PD boom-angle loop is off)" } else { "" }
            ),
            paths: if mode == Mode::Arc { vec!["arc.kp", "arc.kd"] } else { vec![] },
        });
    }
    out
}
