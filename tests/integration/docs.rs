//! The figures docs/model.md prints that the model computes, computed here and looked for in
//! the text as it prints them (docs/results.md is generated whole: `control.rs`). A figure that
//! moves with the model fails here with its section, so the reference cannot go stale.

use ridelab_model::physics::hydraulics::Cylinders;
use ridelab_model::physics::vehicle::Body;
use ridelab_model::{presets, run, Mode, Scenario};

fn model_md() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/model.md")).expect("docs/model.md")
}

/// A number with a thin space between thousands, as the reference prints them ("15 100").
fn grouped(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    let (int, frac) = s.split_once('.').map_or((s.as_str(), None), |(i, f)| (i, Some(f)));
    let (sign, int) = int.strip_prefix('-').map_or(("", int), |i| ("-", i));
    let mut out = String::new();
    for (i, c) in int.chars().enumerate() {
        if i > 0 && (int.len() - i) % 3 == 0 {
            out.push(' ');
        }
        out.push(c);
    }
    match frac {
        Some(f) => format!("{sign}{out}.{f}"),
        None => format!("{sign}{out}"),
    }
}

/// Every figure in `figures` is in docs/model.md as printed; the message lists the missing ones
/// with the section they belong to.
fn printed(section: &str, figures: &[String]) {
    let md = model_md();
    let missing: Vec<&String> = figures.iter().filter(|f| !md.contains(f.as_str())).collect();
    assert!(missing.is_empty(), "docs/model.md {section} does not print what the model computes: {missing:?}");
}

#[test]
fn the_derived_quantities_of_section_1_5_and_the_volumes_of_4_1() {
    let s = Scenario::default();
    let c = Cylinders::new(&s.cylinder);
    let b = Body::new(&s);
    let n = s.cylinder.count as f64;
    let mut loaded = s.clone();
    loaded.payload.mass = 4500.0;
    let bl = Body::new(&loaded);
    let norm = |v: [f64; 2]| (v[0] * v[0] + v[1] * v[1]).sqrt();
    let (e, cpin) = (s.vehicle.cylinder_boom_pin, s.vehicle.cylinder_chassis_pin);
    let length = norm([e[0] - cpin[0], e[1] - cpin[1]]);
    let x_cyl = length - s.cylinder.retracted_length;
    let unit = [(e[0] - cpin[0]) / length, (e[1] - cpin[1]) / length];
    let lever = b.e_d[0] * unit[1] - b.e_d[1] * unit[0];
    let (v_a, v_b) = c.volumes(x_cyl);
    printed(
        "§1.5",
        &[
            format!("{:.4e} m²", c.area_a),
            format!("{:.4e} m²", c.area_b),
            format!("{:.5}", c.alpha),
            format!("{:.4e}, {:.4e} m²", n * c.area_a, n * c.area_b),
            format!("{} kg (empty), {} kg", grouped(b.m2, 0), grouped(bl.m2, 0)),
            format!("({:.4}, {:.4}) m empty", b.g0[0], b.g0[1]),
            format!("{} kg·m² empty, {} loaded", grouped(b.j2, 1), grouped(bl.j2, 1)),
            format!("{} kg·m² empty", grouped(b.j2 + b.m2 * norm(b.g_d).powi(2), 0)),
            format!("{length:.5} m → x_cyl = {x_cyl:.5} m"),
            format!("{:.5} m", lever.abs()),
            format!("{} kg empty", grouped(b.m1 + b.m2, 0)),
        ],
    );
    printed("§4.1", &[format!("V_A = {:.3} L,\nV_B = {:.3} L", v_a * 1e3, v_b * 1e3)]);
}

#[test]
fn the_static_equilibrium_of_section_5() {
    let s = Scenario::default();
    let none = run(&s, Mode::None).unwrap().initial;
    let prc = run(&s, Mode::Prc).unwrap().initial;
    let mut loaded = s.clone();
    loaded.payload.mass = 4500.0;
    let full = run(&loaded, Mode::None).unwrap().initial;
    let front =
        |st: &ridelab_model::sim::StaticState| 100.0 * st.axle_load_front / (st.axle_load_front + st.axle_load_rear);
    printed(
        "§5",
        &[
            format!("y_H = {:.5} m", none.y_h),
            format!("θ1 = {:+.3}°", none.pitch),
            format!("p_A = {:.2} bar (modes none", none.p_a / 1e5),
            format!("or {:.2} bar (prc, rod vented)", prc.p_a / 1e5),
            format!(
                "{:.1} kN front and {:.1} kN rear ({:.1} % front",
                none.axle_load_front / 1e3,
                none.axle_load_rear / 1e3,
                front(&none)
            ),
            format!("p_A = {:.1} bar, {:.1} % front, θ1 = {:.2}°", full.p_a / 1e5, front(&full), full.pitch)
                .replace('-', "−"),
        ],
    );
}

#[test]
fn the_gain_margin_figures_of_section_8_1() {
    let s = presets::case1();
    let gm = ridelab_analysis::design::gain_margin(&s).unwrap().unwrap();
    printed(
        "§8.1",
        &[format!("from K_f = {:.2e}, half the design tools' {:.3e}", gm.critical_gain / 2.0, gm.critical_gain)],
    );
}

/// A signed figure as the reference prints it: "−31.8" (a true minus sign).
fn signed(v: f64, digits: usize) -> String {
    format!("{v:.digits$}").replace('-', "−")
}

#[test]
fn the_copies_of_results_figures_in_sections_1_6_8_and_14_6() {
    // The filter alone (chapter 4), as results.md's row: its limit and its edge.
    let filter = presets::filter_only(&presets::case1(), &presets::variants("case1").unwrap());
    let edge = ridelab_analysis::study::edge_of_stability(&filter).expect("case 1 has a stability limit");
    let loaded = run(&presets::preset("case1_loaded").unwrap(), Mode::None).unwrap().metrics;
    printed(
        "§14.6",
        &[
            format!(
                "no margin), cab / p_L | {} / {} %",
                signed(edge.cabin_acc_rms, 1),
                signed(edge.pressure_load_rms, 1)
            ),
            format!("the filter would reach {} % p_L", signed(edge.pressure_load_rms, 1)),
            format!("critical K_f ≈ {:.3e} V·s/Pa on case 1", edge.critical_gain),
            format!("critical K_f found by simulation is {:.3e}", edge.critical_gain),
        ],
    );
    printed("§1.6", &[format!("the rear axle down to {:.1} kN", loaded.tire_force_min_rear / 1e3)]);
    printed("§8", &[format!("reads\n{} % (smaller)", signed(ridelab_model::metrics::change_pct(-0.024, -0.082), 1))]);
}

#[test]
fn the_hydraulic_plants_of_section_7_2() {
    use ridelab_analysis::design::{hydraulic_plant, PlantMass};
    let tau = std::f64::consts::TAU;
    let s = Scenario::default();
    let mut loaded = s.clone();
    loaded.payload.mass = 4500.0;
    let row = |s: &Scenario, m: PlantMass| {
        let p = hydraulic_plant(s, m).unwrap();
        let w = (p.area * p.area * p.o / p.mass).sqrt();
        (p.mass, w / tau, p.friction / (2.0 * p.mass * w), -p.friction / p.mass)
    };
    let (m_p, f_p, z_p, zero_p) = row(&s, PlantMass::Piston);
    let (m_r, f_r, z_r, zero_r) = row(&s, PlantMass::Reflected);
    let (m_l, f_l, _, _) = row(&loaded, PlantMass::Reflected);
    printed(
        "§7.2",
        &[
            format!("| {} kg | {:.0} Hz", grouped(m_p, 0), f_p),
            format!("| {z_p:.2} | {} rad/s |", signed(zero_p, 0)),
            format!("| {} kg (J_D", grouped(m_r, 0)),
            format!("| {f_r:.2} Hz | {z_r:.3} | {} rad/s |", signed(zero_r, 2)),
            format!("the reflected mass is {} kg", grouped((m_l / 100.0).round() * 100.0, 0)),
            format!("the mode falls to\n{f_l:.2} Hz"),
        ],
    );
}

#[test]
fn the_severe_bump_and_the_default_gains_of_sections_1_4_and_14_4() {
    let hop = run(&presets::severe_bump(), Mode::None).unwrap().metrics;
    let k = ridelab_model::scenario::ArcParams::default().filter_gain;
    printed(
        "§14.4",
        &[format!(
            "its front axle is airborne for {:.3} s and the rear for\n{:.3} s",
            hop.airborne_time_front, hop.airborne_time_rear
        )],
    );
    printed("§1.4", &[format!("(`ArcParams::default`): K_f = {k:.2e} V·s/Pa")]);
}

/// The linear design model's view of the default controller (§6.6): the least-damped pair's ζ
/// at the default K_f, the open-loop boom pair's, the continuous loop's stability limit and the
/// damping-optimal gain at the default τ.
fn linear_view() -> (f64, f64, f64, f64, f64) {
    use ridelab_analysis::design::{
        closed_loop_poles, dominant_damping, hydraulic_plant, loop_transfer, root_locus, PlantMass,
    };
    use ridelab_model::scenario::FilterKind;
    let s = Scenario::default();
    let p = hydraulic_plant(&s, PlantMass::Reflected).unwrap();
    let g = |tau: f64| loop_transfer(&p, &s, FilterKind::HighPass, tau, true);
    let at = g(s.arc.filter_tau);
    let zeta = |k: f64| dominant_damping(&closed_loop_poles(&at, k));
    let stable = |k: f64| closed_loop_poles(&at, k).iter().all(|z| z.re < 0.0);
    let (mut lo, mut hi) = (s.arc.filter_gain, 100.0 * s.arc.filter_gain);
    assert!(stable(lo) && !stable(hi));
    for _ in 0..60 {
        let mid = (lo * hi).sqrt();
        if stable(mid) {
            lo = mid
        } else {
            hi = mid
        }
    }
    let best = &root_locus(g, &[s.arc.filter_tau], 1e-11, 1e-5, 120)[0];
    (zeta(s.arc.filter_gain), zeta(0.0), lo, best.best_gain, best.best_damping)
}

#[test]
fn the_linear_view_of_the_default_controller_in_section_6_6_and_the_gate_of_6_4() {
    let (z, z_open, limit, best, z_best) = linear_view();
    let s = Scenario::default();
    printed(
        "§6.6",
        &[
            format!("the default K_f = {:.2e} V·s/Pa gives a stable loop", s.arc.filter_gain),
            format!("least-damped pair has ζ ≈ {z:.2}"),
            format!("the open-loop boom pair: ζ ≈ {z_open:.3}"),
            format!("stability limit\nK_f ≈ {limit:.1e}"),
            format!("damping-optimal gain at this τ is {best:.1e} V·s/Pa (ζ ≈ {z_best:.2})"),
        ],
    );
    let gate = ridelab_model::control::PdGate::new(s.arc.threshold, s.arc.period, s.arc.sample_time);
    let n = gate.period_samples as u32 + 1;
    printed("§6.4", &[format!("the {n}st sample, {:.3} s after the last exceedance", n as f64 * s.arc.sample_time)]);
}
