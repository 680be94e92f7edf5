//! The interactive session behind the browser app (`ridelab_browser::session`), natively: which
//! runs a change leaves stale, reuse, runs moved between sessions, and the charts composed
//! from them (titles, units, colours, PD spans); the sweep chart's typed spec.

use ridelab_browser::charts::{active_spans, mode_color, ChartKind, SweepChart};
use ridelab_browser::session::{ModeSummary, Run, Session};
use ridelab_model::series::{pack_run, unpack_run};
use ridelab_model::{presets, Mode};

fn short_case1() -> ridelab_model::Scenario {
    let mut s = presets::case1();
    s.sim.duration = 3.0;
    s
}

#[test]
fn a_change_leaves_stale_exactly_the_modes_that_depend_on_it() {
    let mut ses = Session::new();
    let s = short_case1();
    assert_eq!(ses.set_scenario(s.clone()), Mode::ALL.to_vec(), "nothing has run yet");
    let first = ses.run(&Mode::ALL);
    assert_eq!(first.recomputed, Mode::ALL.to_vec());
    assert!(first.results.values().all(|r| matches!(r, ModeSummary::Ran { .. })));
    assert_eq!(first.reductions.keys().copied().collect::<Vec<_>>(), vec![Mode::Arc, Mode::Prc]);
    assert_eq!(ses.set_scenario(s.clone()), vec![], "the same scenario reuses every run");
    // An ARC gain: ARC alone; a PRC orifice: PRC alone; the speed: everything.
    let mut arc = s.clone();
    arc.arc.filter_gain *= 1.5;
    assert_eq!(ses.set_scenario(arc.clone()), vec![Mode::Arc]);
    let again = ses.run(&Mode::ALL);
    assert_eq!(again.recomputed, vec![Mode::Arc]);
    let mut prc = arc.clone();
    prc.prc.orifice_diameter *= 1.2;
    assert_eq!(ses.set_scenario(prc.clone()), vec![Mode::Prc]);
    let mut speed = prc.clone();
    speed.road.speed *= 1.1;
    assert_eq!(ses.set_scenario(speed), Mode::ALL.to_vec());
    // Nothing ran for the new speed: going back to the PRC change finds the kept no-control
    // and ARC runs fresh again (their inputs are the same), and PRC still stale.
    assert_eq!(ses.set_scenario(prc), vec![Mode::Prc]);
    // A reused run is the run: the metrics equal a fresh session's.
    let mut fresh = Session::new();
    fresh.set_scenario(arc.clone());
    let a = fresh.run(&[Mode::Arc]);
    ses.set_scenario(arc);
    let b = ses.run(&[Mode::Arc]);
    match (&a.results[&Mode::Arc], &b.results[&Mode::Arc]) {
        (ModeSummary::Ran { metrics: x }, ModeSummary::Ran { metrics: y }) => assert_eq!(x, y),
        other => panic!("{other:?}"),
    }
}

#[test]
fn runs_move_between_sessions_and_failures_are_kept_as_failures() {
    let s = short_case1();
    let mut worker = Session::new();
    worker.set_scenario(s.clone());
    worker.run(&[Mode::Arc]);
    let packed = worker.packed(Mode::Arc).expect("ARC ran");
    assert!(worker.packed(Mode::None).is_none(), "no control has not run");
    let mut page = Session::new();
    assert_eq!(page.set_scenario(s.clone()), Mode::ALL.to_vec());
    let (metrics, series) = unpack_run(&packed).unwrap();
    page.load_run(Mode::Arc, Run { metrics, series });
    page.fail_run(Mode::Prc, "piston out of stroke");
    assert_eq!(page.set_scenario(s), vec![Mode::None], "loaded and failed runs count as done");
    let sum = page.run(&Mode::ALL);
    assert_eq!(sum.recomputed, vec![Mode::None]);
    assert!(matches!(&sum.results[&Mode::Prc], ModeSummary::Failed { error } if error.contains("stroke")));
    assert!(sum.reductions.contains_key(&Mode::Arc) && !sum.reductions.contains_key(&Mode::Prc));
    let r = page.run_of(Mode::Arc).unwrap();
    assert_eq!(pack_run(&r.metrics, &r.series), packed, "the loaded run is bit for bit the sent one");
    assert_eq!(page.series(Mode::Arc, "valve_cmd").unwrap(), &r.series.valve_cmd[..]);
    assert!(page.series(Mode::Arc, "no_such_series").is_none());
    assert!(page.series(Mode::Prc, "valve_cmd").is_none(), "a failed mode has no series");
    let csv = page.csv();
    assert!(csv.lines().count() > r.series.t.len(), "the CSV holds the kept runs' samples");
}

#[test]
fn the_charts_carry_their_units_colours_and_the_pd_spans() {
    let mut ses = Session::new();
    let mut s = presets::case1();
    s.arc.pd_enabled = true;
    ses.set_scenario(s);
    ses.run(&Mode::ALL);
    let arc = &ses.run_of(Mode::Arc).unwrap().series;
    // Every kind parses back from its name, and an unknown one is refused.
    for k in ChartKind::ALL {
        assert_eq!(ChartKind::parse(k.name()), Some(k));
    }
    assert_eq!(ChartKind::parse("nope"), None);
    let cab = ses.chart(ChartKind::Cabin, &Mode::ALL, f64::NAN, 1.0);
    assert_eq!(cab.y_label, "acceleration (m/s^2)");
    assert_eq!(cab.lines.len(), 3);
    for (l, m) in cab.lines.iter().zip(Mode::ALL) {
        assert_eq!((l.label.as_ref(), l.color), (m.label(), mode_color(m)));
    }
    // Pressure in bar: p_L / 1e5, sample for sample.
    let p = ses.chart(ChartKind::Pressure, &[Mode::Arc], 1.0, 2.0);
    assert!(p.y_label.contains("bar"));
    assert_eq!(p.lines[0].y.len(), arc.pressure_load.len());
    assert!(p.lines[0].y.iter().zip(&arc.pressure_load).all(|(b, pa)| *b == pa / 1e5));
    assert_eq!((p.cursor, p.scale), (1.0, 2.0));
    // The valve chart shows ARC only, shaded where its PD loop was on.
    let v = ses.chart(ChartKind::Valve, &Mode::ALL, f64::NAN, 1.0);
    assert_eq!(v.lines.len(), 1);
    assert_eq!(v.lines[0].label, Mode::Arc.label());
    let pd = arc.pd_active.as_ref().expect("ARC records the PD state");
    assert_eq!(v.spans, active_spans(&arc.t, pd));
    assert!(!v.spans.is_empty(), "the PD loop switched on during case 1");
    // Spans are [on, off); one still on at the end closes at the last sample.
    let end = *arc.t.last().unwrap();
    let inside = |t: f64| v.spans.iter().any(|(a, b)| t >= *a && (t < *b || (t == end && *b == end)));
    for (t, on) in arc.t.iter().zip(pd) {
        assert_eq!(inside(*t), *on > 0.5, "t = {t}");
    }
    // Road: two lines, the rear dashed; no ARC, no valve lines.
    let road = ses.chart(ChartKind::Road, &[Mode::None], f64::NAN, 1.0);
    assert_eq!(road.lines.iter().map(|l| l.dashed).collect::<Vec<_>>(), vec![false, true]);
    assert!(ses.chart(ChartKind::Valve, &[Mode::None, Mode::Prc], f64::NAN, 1.0).lines.is_empty());
}

#[test]
fn active_spans_are_the_runs_of_ones() {
    let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
    assert_eq!(active_spans(&t, &[0.0, 1.0, 1.0, 0.0, 1.0, 1.0]), vec![(1.0, 3.0), (4.0, 5.0)]);
    assert_eq!(active_spans(&t, &[0.0; 6]), vec![]);
    assert_eq!(active_spans(&t, &[1.0; 6]), vec![(0.0, 5.0)]);
}

#[test]
fn a_sweep_chart_spec_names_what_is_wrong_with_it() {
    let ok = r#"{"title": "t", "x_label": "K_f (V·s/Pa)", "y_label": "a (m/s²)", "xs": [1, 2, 3], "ys": [],
                 "log_x": true, "data": [{"label": "ARC", "mode": "arc", "values": [1, null, 3]}]}"#;
    let c = SweepChart::from_json(ok).unwrap();
    let spec = c.spec(1.0);
    assert!(spec.data[0].2[1].is_nan(), "a missing value is drawn as a gap");
    assert_eq!(spec.data[0].1, mode_color(Mode::Arc));
    for (bad, names) in [
        (ok.replace(r#""log_x": true, "#, ""), "log_x"),
        (ok.replace(r#""mode": "arc""#, r#""mode": "fast""#), "data[0].mode"),
        (ok.replace(r#""xs": [1, 2, 3]"#, r#""xs": []"#), "xs"),
        (ok.replace(r#"[1, null, 3]"#, "[1, 3]"), "data[0].values"),
        (ok.replace(r#""xs": [1, 2, 3]"#, r#""xs": [0, 2, 3]"#), "log axis"),
        (ok.replace(r#""ys": []"#, r#""ys": [5, 6]"#), "6 cells"),
        (ok.replace(r#""title": "t""#, r#""title": "t", "colour": "red""#), "colour"),
    ] {
        let e = SweepChart::from_json(&bad).unwrap_err();
        assert!(e.contains(names), "{names}: {e}");
    }
}

#[test]
fn a_drawn_chart_has_its_title_units_legend_and_the_readout_at_the_cursor() {
    use plotters::prelude::*;
    let mut ses = Session::new();
    ses.set_scenario(short_case1());
    ses.run(&Mode::ALL);
    let spec = ses.chart(ChartKind::Cabin, &Mode::ALL, 1.25, 1.0);
    let mut svg = String::new();
    let drawn = {
        let area = SVGBackend::with_string(&mut svg, (900, 300)).into_drawing_area();
        ridelab_browser::charts::draw(&area, &spec).unwrap()
    };
    for text in ["Cab vertical acceleration", "acceleration (m/s^2)", "time (s)", "no control", "ARC", "PRC"] {
        assert!(svg.contains(text), "the chart lacks `{text}`");
    }
    // The plot rectangle lies inside the canvas, right of the y labels and above the x labels.
    let [l, t, r, b] = drawn.plot;
    assert!(0 < l && l < r && r <= 900 && 0 < t && t < b && b < 300, "{:?}", drawn.plot);
    assert_eq!(drawn.t_range, [0.0, 3.0]);
    // One readout per mode at the cursor, each the series' value there.
    assert_eq!(drawn.readout.len(), 3);
    for (ro, m) in drawn.readout.iter().zip(Mode::ALL) {
        let s = &ses.run_of(m).unwrap().series;
        let want = ridelab_model::measured::interpolate(&s.t, &s.cabin_acc, 1.25).unwrap();
        assert_eq!((ro.label.as_str(), ro.value), (m.label(), want));
    }
    // No cursor, no readout.
    let spec = ses.chart(ChartKind::Cabin, &Mode::ALL, f64::NAN, 1.0);
    let mut svg = String::new();
    let area = SVGBackend::with_string(&mut svg, (900, 300)).into_drawing_area();
    assert!(ridelab_browser::charts::draw(&area, &spec).unwrap().readout.is_empty());
}

#[test]
fn the_thesis_figures_shown_in_the_app_are_the_results_tables() {
    // The app shows presets::THESIS beside our reductions; docs/results.md's thesis column
    // (study.rs) states the same figures for the filter-only rows. The committed file, which
    // `docs_results_md_is_current` holds equal to a fresh `results_markdown()`.
    let md = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results.md")).unwrap();
    for f in ridelab_model::presets::THESIS {
        assert!(ridelab_model::presets::preset(f.preset).is_some(), "{}", f.preset);
        let want = format!("−{} % / −{} % (sim.)", -f.cabin_acc_rms, -f.pressure_load_rms);
        assert!(md.contains(&want), "results.md lacks {want}");
    }
}

#[test]
fn an_unstable_filter_gain_and_a_drifting_boom_are_flagged() {
    use ridelab_analysis::diagnose::{saturated_share, warnings};
    let mut ses = Session::new();
    let s = presets::case1();
    ses.set_scenario(s.clone());
    let fine = ses.run(&Mode::ALL);
    assert!(fine.warnings.is_empty(), "the preset is stable and holds the boom: {:?}", fine.warnings);
    // Three times the preset's K_f: past the critical gain (about 2.2× the preset's,
    // docs/results.md), the loop limit-cycles at the valve's limit.
    let mut hot = s.clone();
    hot.arc.filter_gain *= 3.0;
    ses.set_scenario(hot);
    let sum = ses.run(&Mode::ALL);
    let w = &sum.warnings[&Mode::Arc];
    assert_eq!(w[0].kind, "limit_cycle", "{w:?}");
    assert!(w[0].paths.contains(&"arc.filter_gain"));
    assert!(!sum.warnings.contains_key(&Mode::None), "no control has no valve");
    // The thresholds: a quarter of a series at the limit, and a drift of over 1°.
    assert_eq!(saturated_share(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0, -9.6], 10.0, 0.95), 1.0);
    assert_eq!(saturated_share(&[10.0, 10.0, 10.0, 10.0, 0.0, 0.0, 0.0, 1.0], 10.0, 0.95), 0.0);
    let r = ses.run_of(Mode::None).unwrap();
    let mut m = r.metrics.clone();
    m.boom_angle_final_dev_deg = -1.5;
    let w = warnings(&s, Mode::None, &m, &r.series);
    assert_eq!((w.len(), w[0].kind), (1, "boom_drift"));
    assert!(w[0].message.contains("-1.5°"), "{}", w[0].message);
}

#[test]
fn the_root_locus_zooms_on_the_dominant_poles_and_gives_the_damping_at_the_current_gain() {
    let mut ses = Session::new();
    ses.set_scenario(presets::case1());
    let (spec, locus) = ses.locus(1.0, false).unwrap();
    let s = presets::case1();
    assert_eq!((locus.gain, locus.tau), (s.arc.filter_gain, s.arc.filter_tau));
    assert!(locus.damping > 0.0 && locus.damping <= 1.0, "ζ = {}", locus.damping);
    assert_eq!(locus.branches.len(), 3);
    let (x0, x1, y1) = ridelab_browser::charts::locus_window(&spec);
    // Every oscillatory pole at the current K_f is in the window, and the imaginary axis too;
    // the filter's fast real pole (1/τ = 1000 rad/s) is not what sets the scale.
    for p in spec.marked.iter().filter(|p| p[1].abs() > 1e-9) {
        assert!(p[0] >= x0 && p[0] <= x1 && p[1].abs() <= y1, "{p:?} outside ({x0}, {x1}, {y1})");
    }
    assert!(x1 > 0.0 && x0 < 0.0);
    assert!(-x0 < 1.0 / s.arc.filter_tau, "the window ({x0}) is zoomed in from the filter pole");
    // The 6 dB point and the sampled loop's limit are marked on the branch, inside the window.
    assert_eq!(spec.gains.len(), 2);
    assert!(spec.gains[0].0.starts_with("6 dB margin") && spec.gains[1].0.starts_with("limit"));
    for (label, poles) in &spec.gains {
        let osc = poles.iter().filter(|p| p[1].abs() > 1e-9).max_by(|a, b| a[0].total_cmp(&b[0])).unwrap();
        assert!(osc[0] >= x0 && osc[0] <= x1 && osc[1].abs() <= y1, "{label}: {osc:?}");
    }
    // Tight on the poles that matter: the window's real span is within a few times the
    // dominant pole's distance (it spanned −300 to +200 rad/s around poles within ±75).
    let dominant = spec.marked.iter().filter(|p| p[1].abs() > 1e-9).map(|p| p[0].hypot(p[1])).fold(0.0f64, f64::max);
    assert!(x1 - x0 < 3.0 * dominant, "({x0}, {x1}) for |p| = {dominant}");
    // Zoomed out: every pole, the filter's far one too.
    let (all, _) = ses.locus(1.0, true).unwrap();
    let (a0, _, _) = ridelab_browser::charts::locus_window(&all);
    assert!(a0 <= -1.0 / s.arc.filter_tau, "zoomed out shows the filter pole: {a0}");
    // No branch takes a mode's colour.
    for (_, c, _) in &spec.branches {
        assert!(ridelab_model::modes::Mode::ALL.iter().all(|m| ridelab_browser::charts::mode_color(*m) != *c));
    }
}

#[test]
fn a_run_being_replaced_is_still_drawn_until_its_replacement_arrives() {
    let mut ses = Session::new();
    let s = short_case1();
    ses.set_scenario(s.clone());
    ses.run(&Mode::ALL);
    let before = ses.run_of(Mode::Arc).unwrap().metrics.clone();
    // The page sets the new scenario and sends ARC to the worker: until it answers, the
    // summary has no fresh ARC run, but the chart still draws the last one.
    let mut next = s.clone();
    next.arc.filter_gain *= 1.5;
    assert_eq!(ses.set_scenario(next), vec![Mode::Arc]);
    assert!(ses.run_of(Mode::Arc).is_none());
    assert_eq!(ses.latest(Mode::Arc).unwrap().metrics, before);
    assert_eq!(ses.chart(ChartKind::Cabin, &Mode::ALL, f64::NAN, 1.0).lines.len(), 3);
    assert!(ses.series(Mode::Arc, "cabin_acc").is_some());
}

/// The numeric labels an SVG chart drew, with where: (x, y, text).
fn svg_numbers(svg: &str) -> Vec<(f64, f64, String)> {
    let mut out = Vec::new();
    for part in svg.split("<text").skip(1) {
        let attr = |name: &str| {
            part.split(&format!(" {name}=\""))
                .nth(1)
                .and_then(|r| r.split('"').next())
                .and_then(|v| v.parse::<f64>().ok())
        };
        let Some(text) = part.split('>').nth(1).and_then(|r| r.split('<').next()) else { continue };
        let text = text.trim().to_string();
        if text.replace('−', "-").parse::<f64>().is_ok() {
            if let (Some(x), Some(y)) = (attr("x"), attr("y")) {
                out.push((x, y, text));
            }
        }
    }
    out
}

/// Whether labels read as one axis of the tick formatter: equally spaced by a 1-2-5 step, each
/// with the same digits after the point (as many as the step needs).
fn reads_as_one_axis(labels: &[String]) -> Result<(), String> {
    let v: Vec<f64> = labels.iter().map(|l| l.replace('−', "-").parse().unwrap()).collect();
    if v.len() < 2 {
        return Err(format!("fewer than two ticks: {labels:?}"));
    }
    let step = (v[1] - v[0]).abs();
    let m = step / 10f64.powf(step.log10().floor());
    if ![1.0, 2.0, 5.0, 10.0].iter().any(|n| (m - n).abs() < 1e-6) {
        return Err(format!("step {step} is not 1, 2 or 5 × 10^k: {labels:?}"));
    }
    if v.windows(2).any(|w| ((w[1] - w[0]).abs() - step).abs() > 1e-9 * step) {
        return Err(format!("unevenly spaced: {labels:?}"));
    }
    let want = (-step.log10().floor()).max(0.0) as usize;
    let digits = |l: &String| l.split('.').nth(1).map_or(0, str::len);
    if let Some(l) = labels.iter().find(|l| l.as_str() != "0" && digits(l) != want) {
        return Err(format!("`{l}` has not the {want} digits of the step {step}: {labels:?}"));
    }
    Ok(())
}

#[test]
fn every_time_chart_labels_its_ticks_from_the_one_formatter() {
    use plotters::prelude::*;
    let mut ses = Session::new();
    ses.set_scenario(short_case1());
    ses.run(&Mode::ALL);
    for kind in ChartKind::ALL {
        let spec = ses.chart(kind, &Mode::ALL, f64::NAN, 1.0);
        let mut svg = String::new();
        let drawn = {
            let area = SVGBackend::with_string(&mut svg, (900, 300)).into_drawing_area();
            ridelab_browser::charts::draw(&area, &spec).unwrap()
        };
        let [left, _, _, bottom] = drawn.plot;
        let numbers = svg_numbers(&svg);
        let y_axis: Vec<String> = numbers.iter().filter(|n| n.0 < left as f64).map(|n| n.2.clone()).collect();
        let x_axis: Vec<String> = numbers.iter().filter(|n| n.1 > bottom as f64).map(|n| n.2.clone()).collect();
        reads_as_one_axis(&y_axis).unwrap_or_else(|e| panic!("{} y axis: {e}", kind.name()));
        reads_as_one_axis(&x_axis).unwrap_or_else(|e| panic!("{} time axis: {e}", kind.name()));
    }
}

#[test]
fn kept_runs_are_drawn_dashed_under_the_live_ones_and_exported() {
    let mut ses = Session::new();
    ses.set_scenario(short_case1());
    ses.run(&Mode::ALL);
    assert!(ses.keep("before", &[Mode::Arc, Mode::Prc]).is_some());
    let mut s = short_case1();
    s.arc.filter_gain *= 1.5;
    ses.set_scenario(s);
    ses.run(&Mode::ALL);
    let spec = ses.chart(ChartKind::Cabin, &Mode::ALL, f64::NAN, 1.0);
    let labels: Vec<(&str, bool)> = spec.lines.iter().map(|l| (l.label.as_ref(), l.dashed)).collect();
    assert_eq!(
        labels,
        [("before: ARC", true), ("before: PRC", true), ("no control", false), ("ARC", false), ("PRC", false)],
        "kept lines first (under), dashed, named by their set"
    );
    // The kept ARC line is the earlier run's, not the current one's.
    assert_ne!(spec.lines[0].y, spec.lines[3].y);
    assert_eq!(spec.lines[1].y, spec.lines[4].y, "PRC does not depend on the ARC gain");
    // The road chart draws no kept lines; a hidden set is not drawn.
    assert_eq!(ses.chart(ChartKind::Road, &Mode::ALL, f64::NAN, 1.0).lines.len(), 2);
    assert!(ses.show_kept(0, false));
    assert_eq!(ses.chart(ChartKind::Cabin, &Mode::ALL, f64::NAN, 1.0).lines.len(), 3);
    // The signal chart follows the same rules.
    assert!(ses.show_kept(0, true));
    let sig = ses.signal_chart("p_a", &[Mode::Arc], f64::NAN, 1.0).unwrap();
    assert_eq!(sig.lines.len(), 2);
    assert_eq!(sig.unit, "bar");
    assert!(ses.signal_chart("t", &[Mode::Arc], f64::NAN, 1.0).is_none());
    assert!(ses.signal_chart("nonsense", &[Mode::Arc], f64::NAN, 1.0).is_none());
    // The export: a row per set and mode, every metric.
    let csv = ses.kept_csv();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 3 + 2, "{csv}");
    assert_eq!(rows[0].split(',').count(), 2 + ridelab_model::metrics::METRICS.len());
    assert!(rows[4].starts_with("\"before\",arc,") && rows[5].starts_with("\"before\",prc,"), "{csv}");
    assert!(ses.drop_kept(0) && !ses.drop_kept(0));
}
