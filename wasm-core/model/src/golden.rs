//! The exact signature of every preset's runs: each preset (at most 12 s of it) in every
//! mode, its metrics, final state, a hash of its main series and its lift-off time as IEEE
//! bits. `wasm-core/model/tests/golden/bits.txt` holds it for this `MODEL_VERSION`; the native build
//! (tests/integration/golden.rs), the ensemble lanes and the shipped WASM module
//! (tests/e2e: `goldenBits` in the page) must reproduce it bit for bit.

use crate::modes::Mode;
use crate::sim::{run_ensemble, run_with, Run};

/// One line per preset and mode: `name Mode [metric bits] [final state bits] series-hash
/// lift-off-bits`, or `name Mode error ...`. With `ensemble`, the runs go through
/// [`run_ensemble`] (all presets of a mode at once, grouped into lanes), which keeps no series:
/// the hash column is then `-`.
pub fn signature(ensemble: bool) -> String {
    let scenarios: Vec<_> = crate::presets::PRESETS
        .iter()
        .map(|p| {
            let mut s = (p.build)();
            s.sim.duration = s.sim.duration.min(12.0);
            (p.name, s)
        })
        .collect();
    let mut out = Vec::new();
    let line = |name: &str, mode: Mode, r: Result<Run, crate::RunError>, series: bool| match r {
        Ok(r) => {
            let m: Vec<u64> = r.metrics.values().iter().map(|v| v.to_bits()).collect();
            let x: Vec<u64> = r.final_state.iter().map(|v| v.to_bits()).collect();
            let hash = if series {
                let all = r.series.cabin_acc.iter().chain(&r.series.pressure_load);
                all.fold(0u64, |h, v| h.rotate_left(5) ^ v.to_bits()).to_string()
            } else {
                "-".to_string()
            };
            format!("{name} {mode:?} {m:?} {x:?} {hash} {}", r.lift_off_time.to_bits())
        }
        Err(e) => format!("{name} {mode:?} error {e}"),
    };
    for mode in Mode::ALL {
        if ensemble {
            let refs: Vec<_> = scenarios.iter().map(|(_, s)| s).collect();
            for ((name, _), r) in scenarios.iter().zip(run_ensemble(&refs, mode, None)) {
                out.push((name, mode, line(name, mode, r, false)));
            }
        } else {
            for (name, s) in &scenarios {
                out.push((name, mode, line(name, mode, run_with(s, mode, true), true)));
            }
        }
    }
    // Preset by preset, each in every mode.
    let order = |n: &str| scenarios.iter().position(|(m, _)| *m == n).unwrap_or(usize::MAX);
    out.sort_by_key(|(name, mode, _)| (order(name), Mode::ALL.iter().position(|m| m == mode)));
    out.into_iter().map(|(_, _, l)| l).collect::<Vec<_>>().join("\n") + "\n"
}

/// The signature with the series-hash column blanked (`-`), to compare an ensemble's
/// signature with a single run's.
pub fn without_series(signature: &str) -> String {
    signature
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(' ').collect();
            if f.get(2) == Some(&"error") || f.len() < 2 {
                return l.to_string();
            }
            // name, mode, metrics [..], state [..], hash, lift-off: the hash is the second last.
            let mut f = f;
            let n = f.len();
            f[n - 2] = "-";
            f.join(" ")
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}
