//! The thesis's comparison (no control vs ARC vs PRC on cases 1 and 2) reproduced, as the
//! Markdown of docs/results.md. `ridelab results > docs/results.md` regenerates it; a test
//! checks that the committed file is current.

use ridelab_model::metrics::{change_pct, Metrics};
use ridelab_model::modes::Mode;
use ridelab_model::presets::{self, filter_only, Variants};
use ridelab_model::scenario::Scenario;
use ridelab_model::sim::run;
use std::fmt::Write;

/// Half-width of the speed band each case is also reported over, km/h, and its step.
pub const BAND_KMH: f64 = 1.0;
pub const BAND_STEP_KMH: f64 = 0.5;

/// One row: a controller variant on a case.
pub struct Row {
    pub case: &'static str,
    pub variant: &'static str,
    pub thesis: &'static str,
    pub none: Metrics,
    pub ctrl: Metrics,
    /// Cab and p_L RMS change (%) at each speed of the band (v − 1 … v + 1 km/h), gains fixed.
    pub band_cab: Vec<f64>,
    pub band_pl: Vec<f64>,
    /// Whether any axle left the ground at some speed of the band (no control or controlled).
    pub band_lift_off: bool,
    /// ARC rows: whether the controller keeps a 6 dB gain margin ([`doubled_gains`] settles).
    pub gain_margin_6db: Option<bool>,
}

impl Row {
    fn pct(&self, f: impl Fn(&Metrics) -> f64) -> f64 {
        change_pct(f(&self.ctrl), f(&self.none))
    }
    pub(crate) fn acc_rms(&self) -> f64 {
        self.pct(|m| m.cabin_acc_rms)
    }
    pub(crate) fn pl_rms(&self) -> f64 {
        self.pct(|m| m.pressure_load_rms)
    }
}

/// The median and the range of a band's values, "−27.5 (−30.1 … −22.0)".
fn band(v: &[f64]) -> String {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let median = if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) };
    format!("{:+.1} ({:+.1} … {:+.1})", median, s[0], s[n - 1])
}

/// The complete controller with a long T (1 s), its gains tuned for it.
pub fn long_t(s: &Scenario, v: &Variants) -> Scenario {
    let mut s = s.clone();
    v.long_t.apply(&mut s.arc);
    s.arc.period = LONG_T;
    s
}

/// The complete controller on the chapter-7 faster valve, its gains tuned for it.
pub fn faster_valve(s: &Scenario, v: &Variants) -> Scenario {
    let mut s = s.clone();
    s.valve.natural_frequency = FAST_VALVE;
    v.faster_valve.apply(&mut s.arc);
    s
}

/// The complete controller with its auto-tuned gains (docs/tunings/), where the case has them.
pub fn auto_tuned(s: &Scenario, v: &Variants) -> Option<Scenario> {
    let mut s = s.clone();
    v.auto_tuned.as_ref()?.apply(&mut s.arc);
    Some(s)
}

/// The auto-tuned row's name.
pub const AUTO_TUNED: &str = "ARC + PD, auto-tuned (CMA-ES, docs/tunings/)";

/// The ideal-valve what-if: ω_n = 2π·100 rad/s and three times the flow gain, the filter
/// alone re-tuned for it (examples/tune.rs with RIDELAB_TUNE_WN=628.3 RIDELAB_TUNE_K=9.9e-4):
/// the ceiling of this ARC structure on each case, under the same 6 dB gain margin.
/// (K_f V·s/Pa, τ s, raising gain) per case.
pub const IDEAL_VALVE: [(&str, f64, f64, f64); 2] =
    [("case1", 8.439e-7, 0.4997, 1.0), ("case2", 5.345e-7, 0.4999, 1.0)];

/// The ideal valve's cab RMS change on a case, %.
pub fn ideal_valve_cab(name: &str) -> f64 {
    let s = presets::preset(name).expect("preset");
    let &(_, kf, tau, raising) = IDEAL_VALVE.iter().find(|c| c.0 == name).expect("ideal-valve gains");
    let mut x = s.clone();
    x.valve.natural_frequency = 2.0 * std::f64::consts::PI * 100.0;
    x.valve.flow_gain *= 3.0;
    x.arc.pd_enabled = false;
    x.arc.lowering_gain = 1.0;
    x.arc.raising_gain = raising;
    x.arc.filter_gain = kf;
    x.arc.filter_tau = tau;
    change_pct(metrics(&x, Mode::Arc).cabin_acc_rms, metrics(&s, Mode::None).cabin_acc_rms)
}

/// The controller with every loop gain doubled (K_f, K_p, K_d): a 6 dB gain margin holds if
/// this one still [`settles`].
pub fn doubled_gains(s: &Scenario) -> Scenario {
    let mut x = s.clone();
    x.arc.filter_gain *= 2.0;
    x.arc.kp *= 2.0;
    x.arc.kd *= 2.0;
    x
}

/// Whether the ARC run of `s` comes to rest: the valve command's RMS over the last 2 s is
/// under 0.05 V, or under half its RMS over the 2 s before (decaying fast), or under 0.25 V
/// and below the 2 s before (small and decaying). An oscillating or growing loop, a run
/// shorter than 4 s and a failed run do not settle.
pub fn settles(s: &Scenario) -> bool {
    run(s, Mode::Arc).is_ok_and(|r| comes_to_rest(&r))
}

/// [`settles`]' test on an ARC run already made (with its series): the tuner runs its margin
/// runs in ensemble lanes and asks this of each.
pub fn comes_to_rest(r: &ridelab_model::sim::Run) -> bool {
    let (t, u) = (&r.series.t, &r.series.valve_cmd);
    let end = *t.last().unwrap_or(&0.0);
    let rms = |a: f64, b: f64| {
        let v: Vec<f64> = t.iter().zip(u).filter(|(x, _)| **x >= a && **x < b).map(|(_, y)| *y).collect();
        (v.iter().map(|y| y * y).sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    if end < 4.0 {
        return false;
    }
    let (tail, before) = (rms(end - 2.0, end + 1.0), rms(end - 4.0, end - 2.0));
    tail < 0.05 || tail < 0.5 * before || (tail < 0.25 && tail < before)
}

/// The filter gain K_f (V·s/Pa) at which the filter-only loop of `s` stops settling: the
/// pressure loop's stability limit, by bisection between `lo` (settles) and `hi` (does not)
/// to 1 %. None if `lo` does not settle or `hi` does.
pub fn critical_filter_gain(s: &Scenario, lo: f64, hi: f64) -> Option<f64> {
    if !(lo > 0.0 && hi > lo) {
        return None;
    }
    let at = |k: f64| {
        let mut x = s.clone();
        x.arc.filter_gain = k;
        settles(&x)
    };
    if !at(lo) || at(hi) {
        return None;
    }
    let (mut lo, mut hi) = (lo, hi);
    while hi / lo > 1.01 {
        let mid = (lo * hi).sqrt();
        if at(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// A controller at the edge of its loop's stability, against no control on the same road.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Edge {
    /// The K_f at which the ARC run stops settling ([`critical_filter_gain`]), V·s/Pa or V/Pa.
    pub critical_gain: f64,
    /// The K_f run: [`EDGE_SHARE`] of the critical gain.
    pub gain: f64,
    /// Its changes against no control, %: cab acceleration RMS and load pressure RMS.
    pub cabin_acc_rms: f64,
    pub pressure_load_rms: f64,
}

/// The share of the critical gain the edge is run at: no margin left (0.95).
pub const EDGE_SHARE: f64 = 0.95;

/// The ARC of `s` with K_f at [`EDGE_SHARE`] × its stability limit: what the thesis's −50 %
/// load pressure needs (docs/results.md). None when the run at `s`'s own K_f does not settle
/// (already past the limit), no limit lies below 4 × K_f, or a run fails.
pub fn edge_of_stability(s: &Scenario) -> Option<Edge> {
    let k = s.arc.filter_gain;
    let critical_gain = critical_filter_gain(s, k, 4.0 * k)?;
    let mut edge = s.clone();
    edge.arc.filter_gain = EDGE_SHARE * critical_gain;
    let none = run(s, Mode::None).ok()?.metrics;
    let m = run(&edge, Mode::Arc).ok()?.metrics;
    Some(Edge {
        critical_gain,
        gain: edge.arc.filter_gain,
        cabin_acc_rms: change_pct(m.cabin_acc_rms, none.cabin_acc_rms),
        pressure_load_rms: change_pct(m.pressure_load_rms, none.pressure_load_rms),
    })
}

/// ARC of `s` on a valve of natural frequency `natural_frequency` (rad/s), its filter re-tuned
/// for that valve, against no control: what the faster valve buys. τ from a log grid, each
/// screened at K_f half the design tools' critical gain and ranked as the presets are (cab RMS
/// change + 0.2 × load-pressure RMS change); for the best τ, K_f is set from the runs' own
/// limit ([`critical_filter_gain`]) at [`VALVE_OPTION_SHARE`] of it, the presets' 6 dB margin
/// with an allowance (the design tools' limit reads 3-9 % above the runs'). A faster valve
/// moves the loop's phase crossover up to where the sample-and-hold's delay dominates, so at
/// the slow valve's τ its gain limit falls: only a re-tuned filter shows the gain.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ValveOption {
    /// The valve's natural frequency, Hz.
    pub frequency: f64,
    /// The filter chosen: τ, s, the loop's limit there in the runs, and the K_f run.
    pub tau: f64,
    pub critical_gain: f64,
    pub gain: f64,
    /// Changes against no control, %.
    pub cabin_acc_rms: f64,
    pub pressure_load_rms: f64,
}

/// The share of the runs' stability limit the faster valve's K_f is set at: under half (a
/// 6 dB margin), by 5 % (the limit's 1 % bisection, and the PD gains doubled with it).
pub const VALVE_OPTION_SHARE: f64 = 0.475;

/// The τ grid [`valve_option`] searches: T_s/2 (the discrete filter's least, docs/model.md) up
/// to 1 s, ten values evenly spaced in log τ.
pub const VALVE_OPTION_TAUS: usize = 10;

/// [`ValveOption`] for `s` on a valve of natural frequency `natural_frequency`, rad/s; None if
/// no τ of the grid gives the loop a stability limit or a run fails.
pub fn valve_option(s: &Scenario, natural_frequency: f64) -> Option<ValveOption> {
    let none = run(s, Mode::None).ok()?.metrics;
    let change = |m: &Metrics| {
        (change_pct(m.cabin_acc_rms, none.cabin_acc_rms), change_pct(m.pressure_load_rms, none.pressure_load_rms))
    };
    let (lo, hi) = (0.5 * s.arc.sample_time, 1.0f64);
    let mut best: Option<(f64, Scenario, f64)> = None; // (rank, scenario, design tools' limit)
    for i in 0..VALVE_OPTION_TAUS {
        let mut x = s.clone();
        x.valve.natural_frequency = natural_frequency;
        x.arc.filter_tau = lo * (hi / lo).powf(i as f64 / (VALVE_OPTION_TAUS - 1) as f64);
        let Ok(Some(gm)) = crate::design::gain_margin(&x) else { continue };
        x.arc.filter_gain = 0.5 * gm.critical_gain;
        let Ok(r) = run(&x, Mode::Arc) else { continue };
        let (cab, pl) = change(&r.metrics);
        if best.as_ref().is_none_or(|(b, _, _)| cab + 0.2 * pl < *b) {
            best = Some((cab + 0.2 * pl, x, gm.critical_gain));
        }
    }
    let (_, mut x, design) = best?;
    let critical_gain = critical_filter_gain(&x, 0.25 * design, 1.5 * design)?;
    x.arc.filter_gain = VALVE_OPTION_SHARE * critical_gain;
    let (cabin_acc_rms, pressure_load_rms) = change(&run(&x, Mode::Arc).ok()?.metrics);
    Some(ValveOption {
        frequency: natural_frequency / (2.0 * std::f64::consts::PI),
        tau: x.arc.filter_tau,
        critical_gain,
        gain: x.arc.filter_gain,
        cabin_acc_rms,
        pressure_load_rms,
    })
}

/// The figures a presentation of `s` tells beside its runs: its ARC at the edge of stability,
/// and on the faster valve of chapter 7 at the presets' margin.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Story {
    /// The scenario's own valve, Hz.
    pub valve_frequency: f64,
    pub edge: Option<Edge>,
    pub faster_valve: Option<ValveOption>,
}

pub fn story(s: &Scenario) -> Story {
    Story {
        valve_frequency: s.valve.natural_frequency / (2.0 * std::f64::consts::PI),
        edge: edge_of_stability(s),
        faster_valve: valve_option(s, FAST_VALVE),
    }
}

/// Long and short T of the PD gate (thesis §5.3), s.
pub const LONG_T: f64 = 1.0;
pub const SHORT_T: f64 = 0.1;
/// The faster valve of chapter 7, rad/s.
pub const FAST_VALVE: f64 = 2.0 * std::f64::consts::PI * 20.0;

fn metrics(s: &Scenario, mode: Mode) -> Metrics {
    run(s, mode).map(|r| r.metrics).unwrap_or_else(|e| panic!("study run failed: {e}"))
}

/// The speeds of the band around a scenario's speed, m/s.
fn band_speeds(s: &Scenario) -> Vec<f64> {
    let steps = (BAND_KMH / BAND_STEP_KMH).round() as i32;
    (-steps..=steps).map(|k| s.road.speed + k as f64 * BAND_STEP_KMH / 3.6).collect()
}

/// A case's rows: no control against each controller variant, at the case's speed and over
/// its speed band (natively in parallel; the rows are the same either way).
fn case_rows(case: &'static str, name: &str, thesis: [&'static str; 6]) -> Vec<Row> {
    let s = presets::preset(name).expect("preset");
    let v = presets::variants(name).expect("tuned variants");
    let mut short = s.clone();
    short.arc.period = SHORT_T;
    let mut variants: Vec<(&'static str, Scenario, Mode)> = vec![
        ("ARC, HP filter only", filter_only(&s, &v), Mode::Arc),
        ("ARC + PD, long T (1.0 s)", long_t(&s, &v), Mode::Arc),
        ("ARC + PD, short T (0.1 s)", short, Mode::Arc),
        ("ARC + PD, faster valve (ω_n = 2π·20 rad/s)", faster_valve(&s, &v), Mode::Arc),
        ("PRC (accumulator + orifice)", s.clone(), Mode::Prc),
    ];
    if let Some(tuned) = auto_tuned(&s, &v) {
        variants.push((AUTO_TUNED, tuned, Mode::Arc));
    }
    let speeds = band_speeds(&s);
    let at = |sc: &Scenario, v: f64| {
        let mut x = sc.clone();
        x.road.speed = v;
        x
    };
    // Every (scenario, mode) to run: index 0 of each speed is no control.
    let mut jobs: Vec<(Scenario, Mode)> = Vec::new();
    for &sp in &speeds {
        jobs.push((at(&s, sp), Mode::None));
        for (_, sc, m) in &variants {
            jobs.push((at(sc, sp), *m));
        }
    }
    #[cfg(not(target_arch = "wasm32"))]
    let (done, margins): (Vec<Metrics>, Vec<bool>) = {
        use rayon::prelude::*;
        rayon::join(
            || jobs.par_iter().map(|(sc, m)| metrics(sc, *m)).collect(),
            || variants.par_iter().map(|(_, sc, m)| *m == Mode::Arc && settles(&doubled_gains(sc))).collect(),
        )
    };
    #[cfg(target_arch = "wasm32")]
    let (done, margins): (Vec<Metrics>, Vec<bool>) = (
        jobs.iter().map(|(sc, m)| metrics(sc, *m)).collect(),
        variants.iter().map(|(_, sc, m)| *m == Mode::Arc && settles(&doubled_gains(sc))).collect(),
    );
    let per = variants.len() + 1;
    let centre = speeds.len() / 2;
    variants
        .iter()
        .enumerate()
        .zip(thesis)
        .map(|((i, (variant, _, mode)), th)| {
            let pairs: Vec<(&Metrics, &Metrics)> =
                (0..speeds.len()).map(|k| (&done[k * per], &done[k * per + 1 + i])).collect();
            Row {
                case,
                variant,
                thesis: th,
                none: pairs[centre].0.clone(),
                ctrl: pairs[centre].1.clone(),
                band_cab: pairs.iter().map(|(n, c)| change_pct(c.cabin_acc_rms, n.cabin_acc_rms)).collect(),
                band_pl: pairs.iter().map(|(n, c)| change_pct(c.pressure_load_rms, n.pressure_load_rms)).collect(),
                band_lift_off: pairs.iter().any(|(n, c)| n.lifted_off() || c.lifted_off()),
                gain_margin_6db: (*mode == Mode::Arc).then_some(margins[i]),
            }
        })
        .collect()
}

/// Every row of the comparison, for the empty (`loaded = false`) or loaded bucket.
pub fn rows(loaded: bool) -> Vec<Row> {
    if loaded {
        [case_rows("Case 1 loaded", "case1_loaded", [""; 6]), case_rows("Case 2 loaded", "case2_loaded", [""; 6])]
            .into_iter()
            .flatten()
            .collect()
    } else {
        [
            case_rows(
                "Case 1",
                "case1",
                [
                    "−27 % / −50 % (sim.); −30 % (exp.)",
                    "−40 % (exp.)",
                    "−40 % (exp.)",
                    "−50 % (sim.), close to PRC",
                    "better than ARC",
                    "",
                ],
            ),
            case_rows(
                "Case 2",
                "case2",
                ["−25 % / −45 % (sim.)", "", "", "better than 2π·7 valve", "better than ARC", ""],
            ),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

fn table(out: &mut String, rows: &[Row]) {
    writeln!(
        out,
        "| case | controller | cabin acc RMS | cabin acc p-p | p_L RMS | p_L p-p | a_w (Wk) | VDV | boom final dev | cabin acc RMS, ±1 km/h: median (range) | p_L RMS, ±1 km/h | thesis (cabin / p_L) |"
    )
    .unwrap();
    writeln!(out, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|").unwrap();
    let mut last = "";
    for r in rows {
        if r.case != last {
            let n = &r.none;
            writeln!(
                out,
                "| **{}** | no control (absolute) | {:.3} m/s² | {:.2} m/s² | {:.2} bar | {:.1} bar | {:.3} m/s² | {:.3} m/s^1.75 | {:+.2}° | | | |",
                r.case,
                n.cabin_acc_rms,
                n.cabin_acc_peak_to_peak,
                n.pressure_load_rms / 1e5,
                n.pressure_load_peak_to_peak / 1e5,
                n.iso_aw,
                n.iso_vdv,
                n.boom_angle_final_dev_deg
            )
            .unwrap();
            last = r.case;
        }
        writeln!(
            out,
            "| {} | {} | {:+.1} % | {:+.1} % | {:+.1} % | {:+.1} % | {:+.1} % | {:+.1} % | {:+.2}° | {} %{} | {} % | {} |",
            r.case,
            r.variant,
            r.acc_rms(),
            r.pct(|m| m.cabin_acc_peak_to_peak),
            r.pl_rms(),
            r.pct(|m| m.pressure_load_peak_to_peak),
            r.pct(|m| m.iso_aw),
            r.pct(|m| m.iso_vdv),
            r.ctrl.boom_angle_final_dev_deg,
            band(&r.band_cab),
            if r.band_lift_off { " ᴸ" } else { "" },
            band(&r.band_pl),
            r.thesis
        )
        .unwrap();
    }
}

/// The contact regime of each case and controller at the case's speed: airborne time per
/// axle and the least tire force.
fn contact_table(out: &mut String, rows: &[Row]) {
    writeln!(out, "| case | controller | front axle airborne | rear axle airborne | least tire force, front / rear |")
        .unwrap();
    writeln!(out, "|---|---|---:|---:|---:|").unwrap();
    let mut last = "";
    let line = |out: &mut String, case: &str, what: &str, m: &Metrics| {
        writeln!(
            out,
            "| {} | {} | {:.3} s | {:.3} s | {:.1} / {:.1} kN |",
            case,
            what,
            m.airborne_time_front,
            m.airborne_time_rear,
            m.tire_force_min_front / 1e3,
            m.tire_force_min_rear / 1e3
        )
        .unwrap();
    };
    for r in rows {
        if r.case != last {
            line(out, r.case, "no control", &r.none);
            last = r.case;
        }
        line(out, r.case, r.variant, &r.ctrl);
    }
}

/// One target of the fidelity issue and what we get.
struct Target {
    what: String,
    got: String,
    met: bool,
}

fn find<'a>(rows: &'a [Row], case: &str, variant: &str) -> &'a Row {
    rows.iter().find(|r| r.case == case && r.variant.starts_with(variant)).expect("row")
}

/// The targets of the thesis's shape (docs/model.md §14) on the empty-bucket rows: what
/// each asks, and whether it is met.
pub fn targets(empty: &[Row]) -> Vec<(String, bool)> {
    target_rows(empty).into_iter().map(|t| (t.what, t.met)).collect()
}

fn target_rows(empty: &[Row]) -> Vec<Target> {
    let mut t = Vec::new();
    for (case, cab_max) in [("Case 1", -25.0), ("Case 2", -20.0)] {
        let f = find(empty, case, "ARC, HP filter only");
        t.push(Target {
            what: format!("{case}, filter only: cabin_acc_rms ≤ {cab_max:+.0} %"),
            got: format!("{:+.1} %", f.acc_rms()),
            met: f.acc_rms() <= cab_max,
        });
        t.push(Target {
            what: format!("{case}, filter only: pressure_load_rms ≤ −35 %"),
            got: format!("{:+.1} %", f.pl_rms()),
            met: f.pl_rms() <= -35.0,
        });
    }
    for case in ["Case 1", "Case 2"] {
        let f = find(empty, case, "ARC, HP filter only");
        for v in ["ARC + PD, long T", "ARC + PD, short T"] {
            let r = find(empty, case, v);
            let drift = r.ctrl.boom_angle_final_dev_deg;
            t.push(Target {
                what: format!("{case}, {}: |boom final dev| ≤ 0.2° and cab no worse than filter only", &v[6..]),
                got: format!("{drift:+.3}°, {:+.2} % vs {:+.2} %", r.acc_rms(), f.acc_rms()),
                met: drift.abs() <= 0.2 && r.acc_rms() <= f.acc_rms(),
            });
        }
    }
    for case in ["Case 1", "Case 2"] {
        let slow: Vec<&Row> = ["ARC, HP filter only", "ARC + PD, long T", "ARC + PD, short T"]
            .iter()
            .map(|v| find(empty, case, v))
            .collect();
        let best_slow = slow.iter().map(|r| r.acc_rms()).fold(f64::INFINITY, f64::min);
        let prc = find(empty, case, "PRC");
        let fast = find(empty, case, "ARC + PD, faster valve");
        t.push(Target {
            what: format!("{case}: PRC at least as good as ARC (cab RMS, 2π·7 valve)"),
            got: format!("PRC {:+.1} % vs best ARC {:+.1} %", prc.acc_rms(), best_slow),
            met: prc.acc_rms() <= best_slow,
        });
        t.push(Target {
            what: format!("{case}: faster valve better than 2π·7 and within 5 points of PRC"),
            got: format!("{:+.1} % vs {:+.1} % (2π·7), PRC {:+.1} %", fast.acc_rms(), best_slow, prc.acc_rms()),
            met: fast.acc_rms() < best_slow && (fast.acc_rms() - prc.acc_rms()).abs() <= 5.0,
        });
    }
    for case in ["Case 1", "Case 2"] {
        let without: Vec<&str> =
            empty.iter().filter(|r| r.case == case && r.gain_margin_6db == Some(false)).map(|r| r.variant).collect();
        t.push(Target {
            what: format!("{case}: every ARC controller keeps a 6 dB gain margin (settles with its gains doubled)"),
            got: if without.is_empty() {
                format!("all {}", empty.iter().filter(|r| r.case == case && r.gain_margin_6db.is_some()).count())
            } else {
                format!("not: {}", without.join("; "))
            },
            met: without.is_empty(),
        });
    }
    for case in ["Case 1", "Case 2"] {
        let hand = find(empty, case, "ARC + PD, short T");
        let tuned = find(empty, case, AUTO_TUNED);
        let aw = |r: &Row| r.pct(|m| m.iso_aw);
        let drift = |r: &Row| r.ctrl.boom_angle_final_dev_deg.abs();
        t.push(Target {
            what: format!(
                "{case}: auto-tuned beats the hand-tuned (short T) on a_w at equal or lower p_L RMS and boom drift"
            ),
            got: format!(
                "a_w {:+.2} % vs {:+.2} %, p_L {:+.2} % vs {:+.2} %, drift {:.3}° vs {:.3}° (magnitudes)",
                aw(tuned),
                aw(hand),
                tuned.pl_rms(),
                hand.pl_rms(),
                drift(tuned),
                drift(hand)
            ),
            met: aw(tuned) < aw(hand) && tuned.pl_rms() <= hand.pl_rms() && drift(tuned) <= drift(hand),
        });
    }
    for case in ["Case 1", "Case 2"] {
        let rows: Vec<&Row> = empty.iter().filter(|r| r.case == case).collect();
        let off = rows.iter().any(|r| r.none.lifted_off() || r.ctrl.lifted_off());
        let least = rows
            .iter()
            .flat_map(|r| [&r.none, &r.ctrl])
            .map(|m| m.tire_force_min_front.min(m.tire_force_min_rear))
            .fold(f64::INFINITY, f64::min);
        t.push(Target {
            what: format!("{case}: every tire stays on the ground (the thesis's regime)"),
            got: format!("least tire force {:.1} kN", least / 1e3),
            met: !off,
        });
    }
    t
}

/// Monte Carlo draws per gain set in the robustness comparison of the auto-tuned gains.
pub const ROBUST_SAMPLES: usize = 48;

/// The hand-tuned and the auto-tuned gains over the machine's default uncertainty
/// (docs/model.md §17): the same draws for both (the same seed), ARC and no control on each.
fn robustness_table(out: &mut String) {
    writeln!(
        out,
        "\nRobustness (docs/model.md §17): both gain sets on the same {ROBUST_SAMPLES} draws of the machine's \
         default uncertainty (tyres, oil, valve, speed, bump height; seed 1), ARC's absolute figures:\n\n\
         | case | gains | a_w median | a_w p95 | p_L RMS median | p_L RMS p95 | ARC beats no control (a_w) | failed |\n\
         |---|---|---:|---:|---:|---:|---:|---:|"
    )
    .unwrap();
    for (case, name) in [("Case 1", "case1"), ("Case 2", "case2")] {
        let s = presets::preset(name).expect("preset");
        let v = presets::variants(name).expect("variants");
        for (what, sc) in [("hand-tuned (short T)", Some(s.clone())), ("auto-tuned", auto_tuned(&s, &v))] {
            let Some(sc) = sc else { continue };
            let spec = crate::robust::RobustSpec {
                samples: ROBUST_SAMPLES,
                seed: 1,
                uncertain: None,
                modes: Some(vec![Mode::None, Mode::Arc]),
            };
            let r = crate::robust::study(&sc, &spec, &|_, _| {}).expect("a valid study");
            let (aw, pl) = (&r.metrics[&Mode::Arc]["iso_aw"], &r.metrics[&Mode::Arc]["pressure_load_rms"]);
            let beats = r.beats.iter().find(|b| b.metric == "iso_aw").and_then(|b| b.arc_vs_none).unwrap_or(f64::NAN);
            writeln!(
                out,
                "| {case} | {what} | {:.3} m/s² | {:.3} m/s² | {:.2} bar | {:.2} bar | {:.0} % | {} |",
                aw.p50,
                aw.p95,
                pl.p50 / 1e5,
                pl.p95 / 1e5,
                100.0 * beats,
                r.failed[&Mode::Arc].0
            )
            .unwrap();
        }
    }
}

/// docs/results.md.
pub fn results_markdown() -> String {
    let empty = rows(false);
    let loaded = rows(true);
    let mut out = String::new();
    writeln!(out, "# Results: no control vs ARC vs PRC\n").unwrap();
    writeln!(
        out,
        "Regenerate with `cargo run --release -p ridelab-server -- results > docs/results.md` \
         (a test fails when this file is not current). Model version `{}`.\n",
        ridelab_model::MODEL_VERSION
    )
    .unwrap();
    let s1 = presets::case1();
    let bump = match &s1.road.front {
        ridelab_model::scenario::Profile::Bump { height, length, .. } => {
            format!("{height} m × {length} m haversine bump")
        }
        _ => "bump".into(),
    };
    let (duration, rate) = (s1.sim.duration, (1.0 / s1.sim.dt).round());
    writeln!(
        out,
        "Each figure is the change of the metric against no control on the same scenario and road, over the \
         whole run ({duration} s, metrics at the {rate} Hz plant rate; p_L RMS about its static value; changes of \
         magnitudes, so negative is smaller). Physics at its defaults (docs/model.md, model 2.0.0: re-sourced \
         tire damping, chassis pitch inertia and CoG, a 0.3 m contact patch, §14); the thesis's cases are a {bump} that keeps every tire on the ground. Only controller gains \
         were tuned, per case and variant (`examples/tune.rs`: a grid, then Nelder–Mead, ranking \
         cabin_acc_rms + 0.2·pressure_load_rms change, with a 6 dB gain margin (the run with every controller \
         gain doubled must come to rest), |boom final deviation| ≤ 0.2° and the cab no worse than the filter \
         alone when the PD is on). One speed is one point of the front/rear-axle \
         interference pattern, so each row also gives the median and range over the case's speed ±{BAND_KMH} km/h \
         (steps of {BAND_STEP_KMH} km/h, gains fixed; ᴸ: some speed of the band lifts a wheel off). The thesis \
         column quotes its reported cabin-acceleration and load-pressure reductions (sim.: its model, exp.: its \
         machine).\n"
    )
    .unwrap();
    writeln!(out, "## Empty bucket (the thesis's cases 1 and 2; payload default 0 kg)\n").unwrap();
    table(&mut out, &empty);
    writeln!(out, "\n## Targets (empty bucket, default physics)\n").unwrap();
    writeln!(out, "| target | ours | met |\n|---|---|---|").unwrap();
    for t in target_rows(&empty) {
        writeln!(out, "| {} | {} | {} |", t.what, t.got, if t.met { "yes" } else { "**no**" }).unwrap();
    }
    let c1f = find(&empty, "Case 1", "ARC, HP filter only");
    let c2f = find(&empty, "Case 2", "ARC, HP filter only");
    let c1fast = find(&empty, "Case 1", "ARC + PD, faster valve");
    let c1pd = find(&empty, "Case 1", "ARC + PD, long T");
    // The pressure loop's stability limit on case 1, filter only, and what it gives there.
    let c1 = filter_only(&presets::case1(), &presets::variants("case1").expect("variants"));
    let tuned = c1.arc.filter_gain;
    let edge = edge_of_stability(&c1).expect("a stability limit between K_f and 4 K_f");
    let crit = edge.critical_gain;
    let c2fast = find(&empty, "Case 2", "ARC + PD, faster valve");
    writeln!(
        out,
        "\n### Where the thesis's figures are not reached\n\n\
         - **p_L: {:+.1} % (case 1) and {:+.1} % (case 2) with the filter, against the thesis's −50 / −45 % \
         and the −35 % target.** Every ARC controller here keeps a 6 dB gain margin: it still comes to rest \
         with all its gains doubled. That caps the filter gain. Case 1's filter-only loop stops settling at \
         K_f = {:.3e} V·s/Pa (τ = {} ms): the 7 Hz valve's second-order lag and the 2 ms sample-and-hold \
         turn the pressure-rate feedback past −180° near 28 Hz, and it oscillates there, growing. The tuned \
         K_f is {:.3e}, {:.2} of that. At 0.95 × the critical gain, with no margin left, the same controller \
         gives {:+.1} % cab and {:+.1} % p_L: the thesis's p_L figures need a loop on the edge of \
         oscillation, or a faster valve (p_L {:+.1} % on case 1 and {:+.1} % on case 2 with 2π·20).\n\
         - **The faster valve's −50 % (case 1: {:+.1} %).** A faster valve lets ARC act as a near-ideal \
         damper on the boom, and even that cannot cut the cab by half: the cab sits near the node of the \
         pitch mode the boom couples to, so it feels the boom mainly through the bounce, which the tires \
         also damp (docs/model.md §7.4, §14: the linear bound). An ideal valve (ω_n = 2π·100 rad/s, three \
         times the flow, the filter re-tuned for it, the same margin) reaches only {:+.1} % (case 1) and \
         {:+.1} % (case 2): the ceiling of this ARC structure on this machine. On case 1 the 20 Hz valve \
         also stays {:.1} points behind PRC ({:+.1} %), a little more than the 5 points the targets call \
         close: its loop gain is capped by the same 6 dB margin.\n\
         - **The experiment's −40 % with the PD (case 1: {:+.1} % long T).** In the model the PD loop only \
         holds the boom when the gate is calm; it cannot add damping during the bump, so the best PD is \
         the filter's result plus drift control. The thesis's experimental gain has no counterpart in its \
         own simulation either.\n\
         - The cab figures are the thesis's: {:+.1} % (case 1, against −27 %) and {:+.1} % (case 2, against \
         −25 %) with the filter alone; the ±1 km/h bands ({} % and {} %) show how much one speed decides.\n",
        c1f.pl_rms(),
        c2f.pl_rms(),
        crit,
        c1.arc.filter_tau * 1e3,
        tuned,
        tuned / crit,
        edge.cabin_acc_rms,
        edge.pressure_load_rms,
        c1fast.pl_rms(),
        c2fast.pl_rms(),
        c1fast.acc_rms(),
        ideal_valve_cab("case1"),
        ideal_valve_cab("case2"),
        c1fast.acc_rms() - find(&empty, "Case 1", "PRC").acc_rms(),
        find(&empty, "Case 1", "PRC").acc_rms(),
        c1pd.acc_rms(),
        c1f.acc_rms(),
        c2f.acc_rms(),
        band(&c1f.band_cab),
        band(&c2f.band_cab),
    )
    .unwrap();
    let (t1, t2) = (find(&empty, "Case 1", AUTO_TUNED), find(&empty, "Case 2", AUTO_TUNED));
    let (h1, h2) = (find(&empty, "Case 1", "ARC + PD, short T"), find(&empty, "Case 2", "ARC + PD, short T"));
    let kf = |case: &str| presets::variants(case).and_then(|v| v.auto_tuned).map_or(f64::NAN, |g| g.filter_gain);
    writeln!(
        out,
        "\n### Auto-tuned against hand-tuned\n\n\
         The auto-tuned rows are `ridelab tune docs/tunings/case1.json` and `case2.json` (CMA-ES over the \
         same seven gains the hand tuning searched, 2 000 evaluations, seed 1; docs/model.md §19): the least \
         ISO a_w with p_L RMS no worse than the preset's and the boom's final drift within the preset's, \
         keeping the 6 dB gain margin. They beat the hand-tuned presets on a_w by {:.1} (case 1) and {:.1} \
         (case 2) points, with p_L RMS lower by {:.1} and {:.1} points. The gain is small because the margin \
         binds: the tuned K_f is {:.3e} (case 1), {:.2} of the filter-only loop's critical gain above \
         (doubled, it would reach that limit, which the margin forbids), and τ sits at its lower bound, T_s/2. Without the margin \
         the front reaches much further in p_L (docs/model.md §19.4).\n",
        h1.pct(|m| m.iso_aw) - t1.pct(|m| m.iso_aw),
        h2.pct(|m| m.iso_aw) - t2.pct(|m| m.iso_aw),
        h1.pl_rms() - t1.pl_rms(),
        h2.pl_rms() - t2.pl_rms(),
        kf("case1"),
        kf("case1") / crit,
    )
    .unwrap();
    robustness_table(&mut out);
    writeln!(out, "\n### Contact regime\n").unwrap();
    contact_table(&mut out, &empty);

    writeln!(out, "\n## Loaded bucket (4.5 t; presets case1_loaded, case2_loaded): duty cases\n").unwrap();
    writeln!(
        out,
        "Not in the thesis's table: the same bumps carrying the sheet's maximum payload, the duty ride \
         control is engaged for. The implement then weighs 7.6 t of the machine's 19.6 t and the rear axle \
         carries about a quarter of it: at 7 km/h its tires keep only a few kN, and at 13 km/h the rear wheels \
         leave the ground briefly (contact table below), the lift-off regime the thesis's model could not enter.\n"
    )
    .unwrap();
    table(&mut out, &loaded);
    writeln!(out).unwrap();
    contact_table(&mut out, &loaded);

    // The severe bump: the hop regime.
    let sev = presets::severe_bump();
    let (n, a, p) = (metrics(&sev, Mode::None), metrics(&sev, Mode::Arc), metrics(&sev, Mode::Prc));
    writeln!(
        out,
        "\n## Severe bump: wheels leave the ground (preset severe_bump)\n\n\
         The first parameter sheet's 0.10 m × 0.9 m bump at 7 km/h launches the machine: a regime the \
         thesis's bilateral tires could not enter, where the reductions swing with bump height and speed. \
         Shown for what it is, not as a ride-control figure.\n\n\
         | controller | cabin acc RMS | p_L RMS | front axle airborne | rear axle airborne | least tire force, front / rear |\n\
         |---|---:|---:|---:|---:|---:|"
    )
    .unwrap();
    for (what, m) in [("no control", &n), ("ARC + PD, short T (preset)", &a), ("PRC", &p)] {
        let (cab, pl) = if what == "no control" {
            (format!("{:.3} m/s²", m.cabin_acc_rms), format!("{:.2} bar", m.pressure_load_rms / 1e5))
        } else {
            (
                format!("{:+.1} %", change_pct(m.cabin_acc_rms, n.cabin_acc_rms)),
                format!("{:+.1} %", change_pct(m.pressure_load_rms, n.pressure_load_rms)),
            )
        };
        writeln!(
            out,
            "| {what} | {cab} | {pl} | {:.3} s | {:.3} s | {:.1} / {:.1} kN |",
            m.airborne_time_front,
            m.airborne_time_rear,
            m.tire_force_min_front / 1e3,
            m.tire_force_min_rear / 1e3
        )
        .unwrap();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gain_margin_finds_the_simulated_stability_limit() {
        // The frequency-domain limit against the runs' own: K_f bisected until the ARC run
        // stops settling (study::critical_filter_gain), on the thesis's two cases, filter only;
        // the figures docs/model.md §7.3.1 prints.
        let mut printed = Vec::new();
        for (name, s) in [("case1", ridelab_model::presets::case1()), ("case2", ridelab_model::presets::case2())] {
            let s = ridelab_model::presets::filter_only(&s, &ridelab_model::presets::variants(name).unwrap());
            let gm = crate::design::gain_margin(&s).unwrap().expect("a phase crossover");
            let sim = critical_filter_gain(&s, s.arc.filter_gain, 4.0 * s.arc.filter_gain).unwrap();
            printed.push(format!(
                "{name}: {:.3e} at {:.1} Hz, {:.2} dB; runs {:.3e}, {:.1} % above",
                gm.critical_gain,
                gm.frequency,
                gm.margin_db,
                sim,
                100.0 * (gm.critical_gain / sim - 1.0)
            ));
        }
        assert_eq!(
            printed,
            [
                "case1: 3.415e-7 at 28.3 Hz, 7.27 dB; runs 3.261e-7, 4.7 % above",
                "case2: 3.415e-7 at 28.3 Hz, 7.29 dB; runs 3.252e-7, 5.0 % above"
            ]
        );
        // No gain, no margin (never an infinite one).
        let mut z = ridelab_model::presets::case1();
        z.arc.lowering_gain = 0.0;
        z.arc.raising_gain = 0.0;
        assert_eq!(crate::design::gain_margin(&z).unwrap(), None);
        // On the 20 Hz valve, over τ from T_s/2 to 1 s, the design tools stay 2-10 % above
        // the runs' limit (docs/model.md: "3-9 %").
        let mut s = ridelab_model::presets::filter_only(
            &ridelab_model::presets::case1(),
            &ridelab_model::presets::variants("case1").unwrap(),
        );
        s.valve.natural_frequency = FAST_VALVE;
        for i in 0..10 {
            s.arc.filter_tau = 0.001 * 1000f64.powf(i as f64 / 9.0);
            let k = crate::design::gain_margin(&s).unwrap().unwrap().critical_gain;
            let sim = critical_filter_gain(&s, 0.25 * k, 1.5 * k).unwrap();
            let above = k / sim - 1.0;
            assert!((0.025..0.095).contains(&above), "τ = {}: {k} against {sim}", s.arc.filter_tau);
        }
    }
}
