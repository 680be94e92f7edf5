//! Ensemble lanes (wasm-core/model/src/numerics/lanes.rs): every lane of an ensemble run is its scalar run,
//! bit for bit, and a lane that fails fails as its scalar run does without stopping the others.

use ridelab_model::presets;
use ridelab_model::series::Columns;
use ridelab_model::sim::{run_ensemble, run_ensemble_with, run_with, Run, ENSEMBLE_LANES};
use ridelab_model::{Mode, Scenario};

/// Four different variants of a base: the base, a heavier payload, a slower pass, other gains
/// (the road's seed too where it is random), so that every lane's numbers differ.
fn variants(base: &Scenario) -> Vec<Scenario> {
    let mut out = vec![base.clone(); ENSEMBLE_LANES];
    out[1].payload.mass *= 1.2;
    out[2].road.speed *= 0.8;
    out[3].arc.lowering_gain *= 1.5;
    out[3].arc.kp *= 0.7;
    out[3].payload.mass *= 0.9;
    if let ridelab_model::scenario::Profile::Iso8608 { seed, .. } = &mut out[3].road.front {
        *seed += 1;
    }
    out
}

fn assert_same(got: &Run, want: &Run, what: &str) {
    let (g, w) = (got.metrics.values(), want.metrics.values());
    for (i, (a, b)) in g.iter().zip(w.iter()).enumerate() {
        assert_eq!(
            a.to_bits(),
            b.to_bits(),
            "{what}: metric {} {a} against {b}",
            ridelab_model::metrics::METRIC_NAMES[i]
        );
    }
    for (j, (a, b)) in got.final_state.iter().zip(want.final_state.iter()).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "{what}: final state {j}");
    }
    assert_eq!(got.initial, want.initial, "{what}: static state");
    assert_eq!(got.lift_off_time.to_bits(), want.lift_off_time.to_bits(), "{what}: lift-off time");
    assert!(got.series.t.is_empty(), "{what}: an ensemble keeps no series");
}

#[test]
fn every_lane_of_an_ensemble_equals_its_scalar_run_bit_for_bit() {
    let bases = [
        ("case1", presets::case1()),
        ("case2", presets::case2()),
        ("driveway", presets::driveway()),
        ("case1_loaded", presets::case1_loaded()),
        ("severe_bump", presets::severe_bump()),
    ];
    let mut lifted = false;
    for (name, base) in bases {
        let vs = variants(&base);
        let refs: Vec<&Scenario> = vs.iter().collect();
        for mode in Mode::ALL {
            let got = run_ensemble(&refs, mode, None);
            assert_eq!(got.len(), vs.len());
            for (l, (g, s)) in got.iter().zip(&vs).enumerate() {
                let want = run_with(s, mode, false).unwrap_or_else(|e| panic!("{name} {mode:?} lane {l}: {e}"));
                let g = g.as_ref().unwrap_or_else(|e| panic!("{name} {mode:?} lane {l} failed in the ensemble: {e}"));
                assert_same(g, &want, &format!("{name} {mode:?} lane {l}"));
                lifted |= g.lift_off_time > 0.0;
            }
        }
    }
    assert!(lifted, "some lane lifts a wheel off (the tire law's per-lane selects)");
}

#[test]
fn an_ensemble_that_keeps_series_gives_each_lane_its_scalar_runs_series_bit_for_bit() {
    // The tuner reads the valve command and the stroke from its runs' series: in lanes, in
    // ensembles of four, two (SSE2's width) and one.
    // Every column, or a few (the others then empty, an optional one absent).
    let vs = variants(&presets::case1());
    let few = Columns::named(&["valve_cmd", "cylinder_position", "accumulator_pressure", "filter_cmd"]).unwrap();
    // Lanes at other output rates (one ensemble only where the rates agree).
    let mut vs = vs;
    vs[1].sim.output_dt = 0.01;
    vs[2].sim.output_dt = 0.01;
    assert!(Columns::named(&["t", "valve"]).unwrap_err().contains("\"valve\""));
    for (columns, n) in
        [(Columns::ALL, ENSEMBLE_LANES), (Columns::ALL, 3), (Columns::ALL, 2), (few, ENSEMBLE_LANES), (few, 1)]
    {
        let refs: Vec<&Scenario> = vs[..n].iter().collect();
        for mode in Mode::ALL {
            for (l, (g, s)) in run_ensemble_with(&refs, mode, columns, None).iter().zip(&vs).enumerate() {
                let want = run_with(s, mode, true).unwrap();
                let g = g.as_ref().unwrap();
                let got = g.series.columns();
                let mut kept = 0;
                for (name, y) in want.series.columns() {
                    let x = got.iter().find(|(n, _)| *n == name).map(|(_, x)| *x);
                    let i = ridelab_model::series::SERIES.iter().position(|(n, _, _)| *n == name).unwrap();
                    if !columns.has(i) {
                        assert!(x.is_none_or(|x| x.is_empty()), "{name} is not kept");
                        continue;
                    }
                    kept += 1;
                    let bits = |v: &Vec<f64>| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                    assert!(!y.is_empty());
                    assert_eq!(bits(x.unwrap()), bits(y), "{n} lanes, {mode:?} lane {l}: series {name}");
                }
                // Time always among them; ARC's filter command or PRC's accumulator besides.
                let least = if mode == Mode::None { 3 } else { 4 };
                assert!(kept >= least, "{mode:?}: {kept} columns compared");
                assert_eq!(g.metrics, want.metrics, "{n} lanes, {mode:?} lane {l}");
            }
        }
    }
}

#[test]
fn the_lanes_controllers_in_vectors_give_each_lane_its_scalar_run() {
    // ARC's controllers step in vectors in an ensemble: lanes that differ in every part of the
    // controller (no PD loop; another gate X and T; the low-pass form with a set-point; other
    // gains), and an ensemble with sensor noise in one lane (then each lane's own controller).
    use ridelab_model::scenario::FilterKind;
    for base in [presets::case1(), presets::case2()] {
        let mut vs = vec![base.clone(); ENSEMBLE_LANES];
        vs[0].arc.pd_enabled = false;
        vs[1].arc.threshold *= 0.5;
        vs[1].arc.period *= 3.0;
        vs[2].arc.filter = FilterKind::LowPass;
        vs[2].arc.filter_gain *= 2e-3;
        vs[2].arc.setpoint_deg = Some(-10.0);
        vs[3].arc.raising_gain *= 0.4;
        vs[3].arc.kd *= 2.0;
        let mut noisy = vs.clone();
        noisy[1].arc.noise_pressure = 2e4;
        noisy[1].arc.noise_angle = 1e-4;
        let mut toggled = false;
        for set in [&vs, &noisy] {
            let refs: Vec<&Scenario> = set.iter().collect();
            for (l, (g, s)) in run_ensemble(&refs, Mode::Arc, None).iter().zip(set.iter()).enumerate() {
                let want = run_with(s, Mode::Arc, true).unwrap();
                assert_same(g.as_ref().unwrap(), &run_with(s, Mode::Arc, false).unwrap(), &format!("lane {l}"));
                // The gate switches in these runs (off at a bump, on again after T).
                let pd = want.series.pd_active.as_ref().unwrap();
                toggled |= pd.contains(&0.0) && pd.contains(&1.0) && s.arc.pd_enabled;
            }
        }
        assert!(toggled, "some lane's PD gate switches off and on");
    }
}

#[test]
fn lanes_on_the_end_stops_give_their_scalar_runs() {
    // An ensemble's end stops are selects over both sides in every lane: lanes driven onto the
    // bottom stop (lowering only) and onto the top (raising only), beside ordinary ones.
    let base = presets::case1();
    let mut vs = vec![base.clone(); ENSEMBLE_LANES];
    for (l, v) in vs.iter_mut().enumerate().take(2) {
        v.arc.pd_enabled = false;
        v.arc.filter_gain = 3e-6;
        if l == 0 {
            v.arc.raising_gain = 0.0;
        } else {
            // A shorter stroke, which the raised boom runs past.
            v.arc.lowering_gain = 0.0;
            v.cylinder.stroke = 0.47;
        }
    }
    vs[3].payload.mass *= 1.3;
    let refs: Vec<&Scenario> = vs.iter().collect();
    let got = run_ensemble(&refs, Mode::Arc, None);
    let (mut low, mut past_top) = (f64::INFINITY, f64::NEG_INFINITY);
    for (l, (g, s)) in got.iter().zip(&vs).enumerate() {
        assert_same(g.as_ref().unwrap(), &run_with(s, Mode::Arc, false).unwrap(), &format!("lane {l}"));
        let x = &run_with(s, Mode::Arc, true).unwrap().series.cylinder_position;
        low = x.iter().fold(low, |m, v| m.min(*v));
        past_top = x.iter().fold(past_top, |m, v| m.max(*v - s.cylinder.stroke));
    }
    assert!(low < 0.0, "a lane presses on the bottom stop: lowest piston position {low} m");
    assert!(past_top > 0.0, "a lane presses on the top stop: {past_top} m past it at most");
}

#[test]
fn mixed_grids_short_chunks_and_failing_lanes_give_each_scenario_its_scalar_result() {
    let base = presets::case1();
    let mut vs = variants(&base);
    // Groups by time grid chunked into 4 + 3 (padded), 2 and 1 lanes, and lanes that fail.
    let mut short = base.clone();
    short.sim.duration = 3.0;
    vs.push(short.clone());
    let mut other = base.clone();
    other.payload.mass *= 1.1;
    vs.push(other);
    // Past validation: an absurd cab offset overflows an output; a relief valve set below the
    // holding pressure leaves no equilibrium.
    let mut wild = base.clone();
    wild.vehicle.cab_point = [1e300, 2.5];
    vs.insert(2, wild);
    let mut weak = base.clone();
    weak.cylinder.relief_pressure = 1e5;
    vs.insert(4, weak);
    short.payload.mass *= 0.5;
    vs.push(short);
    // A group of one (its own step).
    let mut fine = base.clone();
    fine.sim.dt = 0.0005;
    fine.sim.duration = 2.0;
    vs.push(fine);
    let refs: Vec<&Scenario> = vs.iter().collect();
    for mode in Mode::ALL {
        let got = run_ensemble(&refs, mode, None);
        assert!(got[2].is_err() && got[4].is_err(), "the wild lanes fail");
        for (l, (g, s)) in got.iter().zip(&vs).enumerate() {
            match (g, run_with(s, mode, false)) {
                (Ok(g), Ok(want)) => assert_same(g, &want, &format!("{mode:?} scenario {l}")),
                (Err(g), Err(want)) => assert_eq!(g, &want, "{mode:?} scenario {l}: the same error"),
                (g, want) => panic!("{mode:?} scenario {l}: ensemble {:?}, scalar {:?}", g.as_ref().err(), want.err()),
            }
        }
    }
}

#[test]
fn a_cancelled_ensemble_stops_every_unfinished_lane() {
    let vs = variants(&presets::case1());
    let refs: Vec<&Scenario> = vs.iter().collect();
    let flag = std::sync::atomic::AtomicBool::new(true);
    for r in run_ensemble(&refs, Mode::Arc, Some(&flag)) {
        assert_eq!(r.unwrap_err(), ridelab_model::RunError::Cancelled { time: 0.0 });
    }
}
