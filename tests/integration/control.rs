//! Ride control on the whole machine: PRC plumbing, ARC behaviour, mode comparison.

use crate::{must_run, rel};
use ridelab_analysis::design::boom_natural_frequency;
use ridelab_model::physics::plant::Circuit;
use ridelab_model::{presets, Mode};

#[test]
fn prc_with_orifice_closed_and_rod_blocked_equals_no_control() {
    let mut s = presets::case1();
    s.prc.orifice_open = false;
    s.prc.rod_vented = false;
    let none = must_run(&s, Mode::None);
    let prc = must_run(&s, Mode::Prc);
    for (a, b) in [
        (none.metrics.cabin_acc_rms, prc.metrics.cabin_acc_rms),
        (none.metrics.pressure_load_rms, prc.metrics.pressure_load_rms),
        (none.metrics.boom_angle_max_dev_deg, prc.metrics.boom_angle_max_dev_deg),
        (none.metrics.iso_vdv, prc.metrics.iso_vdv),
    ] {
        assert!(rel(a, b) < 1e-12, "{a} vs {b}");
    }
    for (a, b) in none.series.pressure_load.iter().zip(&prc.series.pressure_load) {
        assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0));
    }
}

#[test]
fn prc_lowers_the_boom_natural_frequency() {
    let s = presets::case1();
    let (sealed, _) = boom_natural_frequency(&s, Circuit::Valve).unwrap().expect("sealed boom oscillates");
    let (soft, _) = boom_natural_frequency(&s, Circuit::Passive).unwrap().expect("PRC boom oscillates");
    assert!(soft < 0.5 * sealed, "PRC {soft:.2} Hz vs sealed {sealed:.2} Hz");
    // A closed orifice restores the sealed cylinder.
    let mut closed = s.clone();
    closed.prc.orifice_open = false;
    closed.prc.rod_vented = false;
    let (back, _) = boom_natural_frequency(&closed, Circuit::Passive).unwrap().unwrap();
    assert!(rel(back, sealed) < 1e-6);
    // And PRC cuts the load-pressure swing on the bump.
    let none = must_run(&s, Mode::None).metrics;
    let prc = must_run(&s, Mode::Prc).metrics;
    assert!(prc.pressure_load_rms < 0.8 * none.pressure_load_rms);
}

#[test]
fn prc_starts_at_the_static_holding_pressure() {
    let mut s = presets::flat();
    s.cylinder.leakage = 0.0;
    let r = must_run(&s, Mode::Prc);
    let acc = r.series.accumulator_pressure.as_ref().unwrap();
    assert!(rel(acc[0], r.series.p_a[0]) < 1e-9, "accumulator {} vs p_A {}", acc[0], r.series.p_a[0]);
    assert!(r.series.p_b.iter().all(|p| *p == 0.0), "rod side vented to tank");
    let drift = r.series.boom_angle.iter().fold(0.0f64, |m, a| m.max((a - r.series.boom_angle[0]).abs()));
    assert!(drift < 1e-9, "boom drifts {drift} deg on a flat road");
}

#[test]
fn arc_series_carry_the_gate_and_the_filter_command() {
    let s = presets::case1();
    let r = must_run(&s, Mode::Arc);
    let pd = r.series.pd_active.as_ref().unwrap();
    let f = r.series.filter_cmd.as_ref().unwrap();
    assert_eq!(pd.len(), r.series.t.len());
    assert_eq!(pd[0], 1.0, "PD active at the start");
    if s.arc.pd_enabled {
        // The bump drives the filter command past X, which must switch the PD off.
        let over = f.iter().position(|c| c.abs() > s.arc.threshold).expect("the bump exceeds X");
        assert_eq!(pd[over], 0.0);
    }
    assert!(r.series.valve_cmd.iter().all(|u| u.abs() <= s.valve.command_limit));
}

#[test]
fn docs_results_md_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results.md");
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    let now = ridelab_analysis::study::results_markdown();
    assert!(
        committed == now,
        "docs/results.md is stale: run `cargo run --release -p ridelab-server -- results > docs/results.md`"
    );
}

#[test]
fn presets_controllers_reduce_load_pressure_and_keep_the_boom() {
    // What the tuned presets achieve (docs/results.md has the full table).
    for s in [presets::case1(), presets::case2(), presets::case1_loaded(), presets::case2_loaded()] {
        let none = must_run(&s, Mode::None).metrics;
        let arc = must_run(&s, Mode::Arc).metrics;
        let prc = must_run(&s, Mode::Prc).metrics;
        assert!(arc.cabin_acc_rms < 0.85 * none.cabin_acc_rms, "ARC must reduce the cab acceleration");
        assert!(arc.pressure_load_rms < 0.8 * none.pressure_load_rms, "ARC must reduce p_L");
        assert!(arc.boom_angle_final_dev_deg.abs() <= 0.2, "PD keeps the boom: {}", arc.boom_angle_final_dev_deg);
        assert!(prc.cabin_acc_rms < 0.85 * none.cabin_acc_rms);
        assert!(prc.pressure_load_rms < 0.5 * none.pressure_load_rms);
    }
}

/// The targets out of reach with a 6 dB gain margin, each explained with figures in
/// docs/results.md ("Where the thesis's figures are not reached").
const OUT_OF_REACH: [&str; 3] = [
    "Case 1, filter only: pressure_load_rms ≤ −35 %",
    "Case 2, filter only: pressure_load_rms ≤ −35 %",
    "Case 1: faster valve better than 2π·7 and within 5 points of PRC",
];

#[test]
fn every_target_of_docs_results_md_holds_but_the_documented_ones() {
    let empty = ridelab_analysis::study::rows(false);
    let targets = ridelab_analysis::study::targets(&empty);
    assert!(targets.len() >= 14);
    for (what, met) in &targets {
        if !OUT_OF_REACH.contains(&what.as_str()) {
            assert!(met, "target missed: {what}");
        }
    }
    for w in OUT_OF_REACH {
        assert!(targets.iter().any(|(what, _)| what == w), "no target named {w}");
    }
}

#[test]
fn every_preset_is_labelled_with_its_contact_regime() {
    for p in presets::PRESETS {
        let s = (p.build)();
        let m = must_run(&s, Mode::None).metrics;
        let says_off = p.description.contains("leave the ground");
        let says_on = p.description.contains("stay on the ground");
        assert!(!(says_off && says_on), "{}: both regimes named", p.name);
        if says_off {
            assert!(m.lifted_off(), "{} says the wheels leave the ground but they do not", p.name);
        }
        if says_on {
            assert!(!m.lifted_off(), "{} says the tires stay on the ground but a wheel lifts off", p.name);
        }
        if p.name.starts_with("case") || p.name == "severe_bump" {
            assert!(says_off || says_on, "{}: a bump preset names its regime", p.name);
        }
    }
}

#[test]
fn the_faster_valve_is_one_set_away_and_cuts_the_load_pressure_further() {
    // The chapter-7 study's controller (docs/results.md) on the default valve and on the
    // faster one, the latter reached by one dotted override.
    let tuned = ridelab_analysis::study::faster_valve(&presets::case1(), &presets::variants("case1").unwrap());
    let mut slow = tuned.clone();
    slow.valve.natural_frequency = presets::case1().valve.natural_frequency;
    let fast = ridelab_model::apply_overrides(&slow, &[("valve.natural_frequency".into(), "125.66".into())]).unwrap();
    assert_eq!(fast.valve.natural_frequency, 125.66);
    let none = must_run(&slow, Mode::None).metrics;
    let quick = must_run(&fast, Mode::Arc).metrics;
    let sluggish = ridelab_model::run(&slow, Mode::Arc).map(|r| r.metrics.pressure_load_rms).unwrap_or(f64::INFINITY);
    assert!(quick.pressure_load_rms < sluggish, "{} vs {sluggish}", quick.pressure_load_rms);
    assert!(quick.pressure_load_rms < 0.7 * none.pressure_load_rms);
}

#[test]
fn an_aggressive_controller_parks_the_boom_on_its_end_stop_instead_of_failing() {
    let mut s = presets::case1();
    s.arc.pd_enabled = false;
    s.arc.filter_gain = 3e-6;
    s.arc.raising_gain = 0.0; // lowers only: the boom is driven down to the stop
    let r = must_run(&s, Mode::Arc);
    let min = r.series.cylinder_position.iter().fold(f64::INFINITY, |m, x| m.min(*x));
    assert!(min < 0.01, "the boom should reach the bottom stop, lowest piston position {min}");
    assert!(min > -0.01, "the stop holds within a centimetre: {min}");
}

#[test]
fn an_emptying_accumulator_closes_its_poppet_instead_of_expanding_the_gas() {
    // A precharge just under the 39.2 bar holding pressure and a 15 cm bump: on the bump the
    // piston side falls far below the precharge and the accumulator empties.
    let mut s = presets::case1();
    s.prc.precharge = 38e5;
    if let ridelab_model::scenario::Profile::Bump { height, .. } = &mut s.road.front {
        *height = 0.15;
    }
    let r = must_run(&s, Mode::Prc);
    let p = r.series.accumulator_pressure.as_ref().unwrap();
    let min = p.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    assert!(min < s.prc.precharge + 5e3, "the accumulator should have emptied: lowest {min} Pa");
    assert!(min >= s.prc.precharge * (1.0 - 1e-9), "gas expanded past its precharge volume: {min} Pa");
    // Oil left ≥ 0 is a gas state s = ln(V_gas/V0) ≤ 0.
    assert!(r.final_state[ridelab_model::physics::plant::ix::ACC_GAS] <= 0.0);
}

#[test]
fn the_presets_controllers_keep_a_6_db_gain_margin() {
    use ridelab_analysis::study::{doubled_gains, settles};
    for name in ["case1", "case2", "case1_loaded", "case2_loaded", "severe_bump"] {
        let s = presets::preset(name).unwrap();
        assert!(settles(&s), "{name}: the ARC run does not come to rest");
        assert!(settles(&doubled_gains(&s)), "{name}: with its gains doubled the loop no longer settles");
    }
    // The criterion bites: past the critical gain (about 3.1e-7 V·s/Pa at τ = 1 ms) the valve's
    // lag and the 2 ms sampling make the pressure loop oscillate near 28 Hz, growing.
    let mut s = presets::case1();
    s.arc.pd_enabled = false;
    s.arc.filter_tau = 0.001;
    s.arc.filter_gain = 3.3e-7;
    assert!(!settles(&s), "an unstable loop must not count as settling");
    s.arc.filter_gain = 1.5e-7;
    assert!(settles(&s) && settles(&doubled_gains(&s)));
}

#[test]
fn the_design_tools_gain_margin_warns_before_the_limit_cycle() {
    use ridelab_analysis::design::{gain_margin, MIN_GAIN_MARGIN_DB};
    use ridelab_analysis::diagnose::warnings;
    use ridelab_analysis::study::settles;
    // Every preset keeps the margin by the design tools too: no warning on its ARC run.
    for name in ["case1", "case2", "case1_loaded", "case2_loaded", "severe_bump", "driveway"] {
        let s = presets::preset(name).unwrap();
        let gm = gain_margin(&s).unwrap().expect("a stability limit");
        assert!(gm.margin_db >= MIN_GAIN_MARGIN_DB, "{name}: {gm:?}");
        let r = must_run(&s, Mode::Arc);
        let w = warnings(&s, Mode::Arc, &r.metrics, &r.series);
        assert!(w.iter().all(|w| !w.invalid), "{name}: {w:?}");
    }
    // At 0.8 of the limit the loop still comes to rest and looks like a better result, but
    // its margin is under 2 dB: flagged as no result, naming the margin.
    let mut s = presets::case1();
    let crit = gain_margin(&s).unwrap().unwrap().critical_gain;
    s.arc.filter_gain = 0.8 * crit;
    assert!(settles(&s), "0.8 of the limit should still settle");
    let r = must_run(&s, Mode::Arc);
    let w = warnings(&s, Mode::Arc, &r.metrics, &r.series);
    let low = w.iter().find(|w| w.kind == "low_gain_margin").unwrap_or_else(|| panic!("not flagged: {w:?}"));
    assert!(low.invalid && low.message.contains("1.9 dB") && low.paths.contains(&"arc.filter_gain"), "{low:?}");
    // Just under the margin flags; just over does not.
    for (f, flagged) in [(0.49, false), (0.51, true)] {
        s.arc.filter_gain = f * crit;
        let r = must_run(&s, Mode::Arc);
        let w = warnings(&s, Mode::Arc, &r.metrics, &r.series);
        assert_eq!(w.iter().any(|w| w.kind == "low_gain_margin"), flagged, "{f} of the limit: {w:?}");
    }
}

#[test]
fn the_presentations_figures_hold_in_the_runs() {
    use ridelab_analysis::study::{doubled_gains, edge_of_stability, settles, valve_option, FAST_VALVE};
    let s = presets::case1();
    // The edge of stability: what the thesis's −50 % load pressure needs.
    let e = edge_of_stability(&s).expect("a limit between K_f and 4 K_f");
    assert!(e.pressure_load_rms < -45.0 && e.pressure_load_rms > -55.0, "{e:?}");
    let mut at = s.clone();
    at.arc.filter_gain = e.critical_gain;
    assert!(
        settles(&at)
            && !settles(&{
                at.arc.filter_gain *= 1.02;
                at
            }),
        "{e:?}: not the limit"
    );
    // The faster valve, re-tuned at the 6 dB margin by the design tools: the runs keep that
    // margin (doubled gains settle), and it buys a further cut in load pressure.
    let o = valve_option(&s, FAST_VALVE).expect("an option");
    let mut x = s.clone();
    x.valve.natural_frequency = FAST_VALVE;
    x.arc.filter_tau = o.tau;
    x.arc.filter_gain = o.gain;
    assert!(settles(&x) && settles(&doubled_gains(&x)), "{o:?}: the margin does not hold in the runs");
    let none = must_run(&s, Mode::None).metrics;
    let arc = must_run(&x, Mode::Arc).metrics;
    assert!(
        rel(ridelab_model::metrics::change_pct(arc.pressure_load_rms, none.pressure_load_rms), o.pressure_load_rms)
            < 1e-12
    );
    let preset =
        ridelab_model::metrics::change_pct(must_run(&s, Mode::Arc).metrics.pressure_load_rms, none.pressure_load_rms);
    assert!(o.pressure_load_rms < preset - 10.0, "{o:?} against the preset's {preset}");
}
