//! Ensembles: many variants of one mode stepped together in lanes, where they share a time
//! grid and discrete settings; each lane bit for bit its scalar run.

use crate::modes::Mode;
use crate::numerics::integrate::RunError;
use crate::scenario::Scenario;
use crate::series::Columns;
use crate::sim::run::{run_compiled, Run};

/// Variants stepped together in an ensemble ([`run_ensemble`]).
pub const ENSEMBLE_LANES: usize = 4;

/// What variants must share to run in one ensemble: the time grid (dt's and the duration's bits,
/// steps, controller period in steps, and the output step's bits when series are kept) and the
/// model's discrete settings (the circuit follows from the mode).
type EnsembleKey = (u64, u64, u64, u64, u64, bool, bool, bool);

fn ensemble_key(s: &Scenario, mode: Mode, columns: Columns) -> EnsembleKey {
    let dt = s.sim.dt;
    let steps = (s.sim.duration / dt).round() as u64;
    let ctrl_every = if mode == Mode::Arc { ((s.arc.sample_time / dt).round() as u64).max(1) } else { 0 };
    let output = if columns.is_empty() { 0 } else { s.sim.output_dt.to_bits() };
    let prc = mode == Mode::Prc;
    let (vented, open) = (prc && s.prc.rod_vented, prc && s.prc.orifice_open);
    (dt.to_bits(), s.sim.duration.to_bits(), steps, ctrl_every, output, vented, open, s.tires.slope_force)
}

/// Run one mode of many valid scenarios without series, [`ENSEMBLE_LANES`] at a time in
/// ensemble lanes ([`crate::numerics::lanes`]) where they share a time grid and discrete settings
/// (one lane at a time otherwise). Each result is bit for bit the one [`run_with`] gives
/// without series: batches, tunings and Monte Carlo studies call this. Stops with
/// [`RunError::Cancelled`] in every unfinished run soon after `cancel` is set.
pub fn run_ensemble(
    scenarios: &[&Scenario],
    mode: Mode,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    run_ensemble_with(scenarios, mode, Columns::NONE, cancel)
}

/// [`run_ensemble`], keeping each run's output series in `columns` (the tuner reads the valve
/// command and the piston's position): each kept column bit for bit [`run_with`]'s, the others
/// empty.
pub fn run_ensemble_with(
    scenarios: &[&Scenario],
    mode: Mode,
    columns: Columns,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Vec<Result<Run, RunError>> {
    let mut groups: Vec<(EnsembleKey, Vec<usize>)> = Vec::new();
    for (i, s) in scenarios.iter().enumerate() {
        let k = ensemble_key(s, mode, columns);
        match groups.iter_mut().find(|(g, _)| *g == k) {
            Some((_, members)) => members.push(i),
            None => groups.push((k, vec![i])),
        }
    }
    let mut out: Vec<Option<Result<Run, RunError>>> = scenarios.iter().map(|_| None).collect();
    for (_, members) in groups {
        for chunk in members.chunks(ENSEMBLE_LANES) {
            if chunk.len() == 1 {
                out[chunk[0]] = Some(run_compiled::<f64>(&[scenarios[chunk[0]]], mode, columns, cancel).remove(0));
                continue;
            }
            // A chunk of two or three is padded with copies of its last variant, their results
            // dropped. Two lanes alone would cost about a tenth less than four (criterion's
            // case1_x2 against case1_x4), but a loop compiled for two lanes cost the model's
            // optimised builds, native and WASM, a tenth to a fifth of their CPU.
            let lanes: Vec<&Scenario> = (0..ENSEMBLE_LANES).map(|l| scenarios[chunk[l.min(chunk.len() - 1)]]).collect();
            let runs = run_compiled::<crate::numerics::lanes::Lanes<ENSEMBLE_LANES>>(&lanes, mode, columns, cancel);
            for (&i, r) in chunk.iter().zip(runs) {
                out[i] = Some(r);
            }
        }
    }
    out.into_iter().map(|r| r.expect("every scenario ran")).collect()
}
