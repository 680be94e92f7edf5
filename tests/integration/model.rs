//! Physical invariants of the simulation core.

use crate::{must_run, rel};
use nalgebra::{Complex, DMatrix, DVector};
use ridelab_analysis::design::{hydraulic_plant, locked_boom_modes, HydraulicPlant, PlantMass, Poly};
use ridelab_model::physics::hydraulics::Cylinders;
use ridelab_model::physics::plant::ix;
use ridelab_model::presets;
use ridelab_model::scenario::Profile;
use ridelab_model::Mode;

#[test]
fn flat_road_without_leakage_stays_in_static_equilibrium() {
    let mut s = presets::flat();
    s.cylinder.leakage = 0.0;
    s.sim.duration = 10.0;
    let r = must_run(&s, Mode::None);
    let max_acc = r.series.cabin_acc.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    assert!(max_acc < 1e-6, "cabin_acc reached {max_acc:e} m/s^2 on a flat road");
    assert!(r.metrics.cabin_acc_peak_to_peak < 1e-6);
    let a0 = r.series.boom_angle[0];
    let drift = r.series.boom_angle.iter().fold(0.0f64, |m, a| m.max((a - a0).abs()));
    assert!(drift < 1e-9, "boom moved {drift:e} deg");
    let x0 = r.series.cylinder_position[0];
    assert!(r.series.cylinder_position.iter().all(|x| (x - x0).abs() < 1e-10));
    // Static sanity: tires carry the weight, ~49 % on the front axle (parameters.md).
    let w = r.initial.axle_load_front + r.initial.axle_load_rear;
    let m = s.vehicle.chassis_mass + s.vehicle.implement_mass + s.cylinder.count as f64 * s.cylinder.piston_mass;
    assert!(rel(w, m * s.vehicle.gravity) < 1e-9, "axle loads {w} N vs weight");
    let front = r.initial.axle_load_front / w;
    assert!((front - 0.49).abs() < 0.01, "front share {front}");
}

#[test]
fn loaded_bucket_moves_the_axle_load_forward() {
    let mut s = presets::flat();
    s.payload.mass = 4500.0;
    let r = must_run(&s, Mode::None);
    let front = r.initial.axle_load_front / (r.initial.axle_load_front + r.initial.axle_load_rear);
    assert!((front - 0.75).abs() < 0.02, "front share loaded {front}");
    // Heavier load, higher holding pressure.
    let empty = must_run(&presets::flat(), Mode::None);
    assert!(r.initial.p_a > 2.5 * empty.initial.p_a);
}

/// Quasi-static creep with internal leakage (docs/model.md §4.4): with a = nA_A, b = nA_B,
/// C = V/B and Q_L = n k_Li (p_A − p_B), force balance a·p_A − b·p_B = F and continuity give
/// ẋ = −Q_L (a/C_A + b/C_B)/(a²/C_A + b²/C_B), and Δp = p_A − p_B decays with
/// τ = C_A C_B (a²/C_A + b²/C_B)/((1 − α) n k_Li a (a − b)): x(t) = x0 + ẋ0 τ (1 − e^{−t/τ}).
#[test]
fn leakage_creep_matches_the_quasi_static_prediction() {
    let s = presets::flat();
    let r = must_run(&s, Mode::None);
    let cyl = Cylinders::new(&s.cylinder);
    let x0 = r.initial.cylinder_position;
    let (va, vb) = cyl.volumes(x0);
    let beta = s.cylinder.bulk_modulus;
    let (ca, cb) = (va / beta, vb / beta);
    let (a, b) = (cyl.n * cyl.area_a, cyl.n * cyl.area_b);
    let kl = cyl.n * s.cylinder.leakage;
    let dp0 = r.initial.p_a - r.initial.p_b;
    let den = a * a / ca + b * b / cb;
    let v0 = -kl * dp0 * (a / ca + b / cb) / den;
    let tau = ca * cb * den / ((1.0 - cyl.alpha) * kl * a * (a - b));
    let t = s.sim.duration;
    let predicted = v0 * tau * (1.0 - (-t / tau).exp());
    let simulated = r.series.cylinder_position.last().unwrap() - x0;
    assert!(simulated < 0.0, "the boom must creep down");
    assert!(rel(simulated, predicted) < 0.05, "creep {simulated:e} m vs predicted {predicted:e} m (tau {tau:.0} s)");
}

fn peak_time(t: &[f64], v: &[f64]) -> f64 {
    let (i, _) = v.iter().enumerate().fold((0, f64::NEG_INFINITY), |b, (i, x)| if *x > b.1 { (i, *x) } else { b });
    t[i]
}

#[test]
fn front_and_rear_bump_peaks_are_wheelbase_over_speed_apart() {
    for s in [presets::case1(), presets::case2()] {
        let r = must_run(&s, Mode::None);
        let wheelbase = s.vehicle.front_axle[0] - s.vehicle.rear_axle[0];
        let expect = wheelbase / s.road.speed;
        let tf = peak_time(&r.series.t, &r.series.road_front);
        let tr = peak_time(&r.series.t, &r.series.road_rear);
        assert!(
            ((tr - tf) - expect).abs() <= s.sim.output_dt + 1e-12,
            "road peaks {tf} and {tr}, expected {expect} apart"
        );
        // The cab feels both axles: a strong response within 0.5 s after each peak.
        let window = |t0: f64| {
            r.series
                .t
                .iter()
                .zip(&r.series.cabin_acc)
                .filter(|(t, _)| **t >= t0 - 0.3 && **t <= t0 + 0.5)
                .fold(0.0f64, |m, (_, a)| m.max(a.abs()))
        };
        let (front, rear) = (window(tf), window(tr));
        assert!(front > 2.0 && rear > 2.0, "cab responses {front} and {rear} m/s^2");
    }
}

#[test]
fn halving_dt_changes_the_metrics_by_less_than_half_a_percent() {
    for (name, s) in [("case1", presets::case1()), ("case2", presets::case2())] {
        for mode in Mode::ALL {
            let a = must_run(&s, mode).metrics;
            let mut fine = s.clone();
            fine.sim.dt = s.sim.dt / 2.0;
            let b = must_run(&fine, mode).metrics;
            for (what, x, y) in [
                ("cabin_acc_rms", a.cabin_acc_rms, b.cabin_acc_rms),
                ("pressure_load_rms", a.pressure_load_rms, b.pressure_load_rms),
            ] {
                assert!(rel(x, y) < 0.005, "{name} {mode:?} {what}: {x} at dt vs {y} at dt/2");
            }
        }
    }
}

/// The accuracy guard of the benchmarks (docs/performance.md): at the default step every
/// metric of every mode on case 1 is within 0.5 % of a run at dt/8 (the final boom drift, a
/// few hundredths of a degree, within 0.005°).
#[test]
fn the_benchmarked_step_keeps_every_metric_within_half_a_percent_of_dt_over_8() {
    let s = presets::case1();
    let mut fine = s.clone();
    fine.sim.dt = s.sim.dt / 8.0;
    for mode in Mode::ALL {
        let a = must_run(&s, mode).metrics;
        let b = must_run(&fine, mode).metrics;
        for (i, (x, y)) in a.values().into_iter().zip(b.values()).enumerate() {
            let name = ridelab_model::metrics::METRIC_NAMES[i];
            if name == "boom_angle_final_dev_deg" {
                assert!((x - y).abs() < 0.005, "{mode:?} {name}: {x} vs {y}");
            } else {
                assert!(rel(x, y) < 0.005, "{mode:?} {name}: {x} at dt vs {y} at dt/8");
            }
        }
    }
}

/// Rigid machine on its tires (boom locked, no horizontal tire stiffness): bounce and pitch
/// from the 2-DOF model M = diag(m, J_c), K = [[k_f + k_r, k_r b − k_f a], [k_r b − k_f a,
/// k_f a² + k_r b²]] about the combined CoG.
#[test]
fn locked_boom_bounce_and_pitch_match_the_analytic_two_dof_model() {
    for payload in [0.0, 4500.0] {
        let mut s = presets::flat();
        s.payload.mass = payload;
        s.tires.horizontal_stiffness = 1e-3;
        s.tires.horizontal_damping = 0.0;
        let f = locked_boom_modes(&s).unwrap();
        assert!(f[0] < 0.01, "surge mode should be free, got {} Hz", f[0]);
        let (m1, m2) = (s.vehicle.chassis_mass, s.vehicle.implement_mass);
        let mp = s.cylinder.count as f64 * s.cylinder.piston_mass;
        let parts = [
            (m1, s.vehicle.chassis_cog, s.vehicle.chassis_inertia),
            (m2, s.vehicle.implement_cog, s.vehicle.implement_inertia),
            (payload, s.payload.position, payload * s.payload.radius_of_gyration.powi(2)),
            (mp, s.vehicle.cylinder_boom_pin, 0.0),
        ];
        let m: f64 = parts.iter().map(|p| p.0).sum();
        let cx = parts.iter().map(|p| p.0 * p.1[0]).sum::<f64>() / m;
        let cy = parts.iter().map(|p| p.0 * p.1[1]).sum::<f64>() / m;
        let j: f64 = parts.iter().map(|(mi, p, ji)| ji + mi * ((p[0] - cx).powi(2) + (p[1] - cy).powi(2))).sum();
        let k = s.tires.per_axle as f64 * s.tires.vertical_stiffness;
        let a = s.vehicle.front_axle[0] - cx;
        let b = cx - s.vehicle.rear_axle[0];
        let (k11, k12, k22) = (2.0 * k, k * b - k * a, k * (a * a + b * b));
        // det(K − ω² M) = 0: m J ω⁴ − (k11 J + k22 m) ω² + (k11 k22 − k12²) = 0.
        let (qa, qb, qc) = (m * j, -(k11 * j + k22 * m), k11 * k22 - k12 * k12);
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        let w2 = [(-qb - disc) / (2.0 * qa), (-qb + disc) / (2.0 * qa)];
        let analytic: Vec<f64> = w2.iter().map(|w| w.sqrt() / (2.0 * std::f64::consts::PI)).collect();
        for (got, want) in f[1..].iter().zip(&analytic) {
            assert!(rel(*got, *want) < 0.02, "payload {payload}: model {got:.3} Hz vs analytic {want:.3} Hz");
        }
        eprintln!(
            "payload {payload} kg: locked-boom modes {:.3} / {:.3} Hz (analytic {:.3} / {:.3})",
            f[1], f[2], analytic[0], analytic[1]
        );
    }
}

/// The model's own chamber and force code, linearised by finite differences with a piston of
/// mass m (leakage and Coulomb friction off, as in the thesis's section 4.3), reproduces
/// G(s) = p_L/Q_A = (m s + f_v) O / (m s² + f_v s + A² O) (eq. 4.12): poles, zero and
/// frequency response.
#[test]
fn linearised_hydraulics_match_the_thesis_plant_g_of_s() {
    let mut s = presets::case1();
    s.cylinder.leakage = 0.0;
    s.cylinder.coulomb_friction = 0.0;
    let cyl = Cylinders::new(&s.cylinder);
    let analytic = hydraulic_plant(&s, PlantMass::Piston).unwrap();
    let x0 = 0.2;
    let m = cyl.n * s.cylinder.piston_mass;
    let g = HydraulicPlant::at(&cyl, x0, m);
    assert!(rel(g.mass, analytic.mass) < 1e-12);
    let (va, vb) = cyl.volumes(x0);
    let (pa0, pb0) = (42e5, 5e5);
    let z0 = [cyl.oil_for_pressure(pa0, va), cyl.oil_for_pressure(pb0, vb), x0, 0.0];
    let f0 = cyl.force(pa0, pb0, 0.0);
    // z = (oil_A, oil_B, x, v), input Q_A (m³/s) into the piston side, α·Q_A out of the rod side.
    let rhs = |z: &[f64; 4], q: f64| -> [f64; 4] {
        let (pa, pb) = cyl.pressures(z[2], z[0], z[1]);
        let (da, db) = cyl.oil_rates(pa, pb, q, -cyl.alpha * q, 0.0);
        [da, db, z[3], (cyl.force(pa, pb, z[3]) - f0) / m]
    };
    let out = |z: &[f64; 4]| {
        let (pa, pb) = cyl.pressures(z[2], z[0], z[1]);
        pa - cyl.alpha * pb
    };
    let h = [1e-9, 1e-9, 1e-7, 1e-6];
    let mut a = DMatrix::<f64>::zeros(4, 4);
    let mut c = DVector::<f64>::zeros(4);
    for j in 0..4 {
        let mut zp = z0;
        zp[j] += h[j];
        let mut zm = z0;
        zm[j] -= h[j];
        let (fp, fm) = (rhs(&zp, 0.0), rhs(&zm, 0.0));
        for i in 0..4 {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h[j]);
        }
        c[j] = (out(&zp) - out(&zm)) / (2.0 * h[j]);
    }
    let hq = 1e-6;
    let (bp, bm) = (rhs(&z0, hq), rhs(&z0, -hq));
    let b = DVector::from_iterator(4, (0..4).map(|i| (bp[i] - bm[i]) / (2.0 * hq)));
    // Poles: the oscillatory pair of A against the roots of m s² + f s + A²O.
    let want_poles = g.g.poles();
    let got: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().filter(|p| p.norm() > 1.0).collect();
    assert_eq!(got.len(), 2, "expected one oscillatory pair besides the integrators, got {got:?}");
    for w in &want_poles {
        let best = got.iter().map(|p| (p - w).norm() / w.norm()).fold(f64::INFINITY, f64::min);
        assert!(best < 0.01, "pole {w} not matched by {got:?}");
    }
    // Zero: numerator N(s) = det(sI − A + BC) − det(sI − A); drop the integrators' roots at 0.
    let charpoly = |m: &DMatrix<f64>| Poly::from_roots(&m.complex_eigenvalues().iter().copied().collect::<Vec<_>>());
    let bc = &b * c.transpose();
    let num = charpoly(&(&a - &bc)).add(&charpoly(&a).scale(-1.0));
    let zeros: Vec<Complex<f64>> = num.roots().into_iter().filter(|z| z.norm() > 1.0).collect();
    let want_zero = -g.friction / g.mass;
    assert_eq!(zeros.len(), 1, "zeros {zeros:?}");
    assert!(
        rel(zeros[0].re, want_zero) < 0.01 && zeros[0].im.abs() < 1e-6 * want_zero.abs(),
        "zero {:?} vs {want_zero}",
        zeros[0]
    );
    // Frequency response C (jωI − A)⁻¹ B against G(jω), 1 Hz to 1 kHz, away from the
    // resonance (156 Hz) where the 0.4 % stiffness difference of the oil law is amplified.
    for f in [1.0, 10.0, 50.0, 100.0, 300.0, 1000.0] {
        let w = 2.0 * std::f64::consts::PI * f;
        let sj = Complex::new(0.0, w);
        let mut mtx = a.map(|v| Complex::new(-v, 0.0));
        for i in 0..4 {
            mtx[(i, i)] += sj;
        }
        let x = mtx.lu().solve(&b.map(|v| Complex::new(v, 0.0))).unwrap();
        let model: Complex<f64> = (0..4).map(|i| x[i] * c[i]).sum();
        let thesis = g.g.eval(sj);
        assert!((model - thesis).norm() / thesis.norm() < 0.01, "{f} Hz: model {model} vs G {thesis}");
    }
}

#[test]
fn same_scenario_gives_bit_identical_output_twice() {
    for s in [presets::case1(), presets::driveway()] {
        for mode in Mode::ALL {
            let a = ridelab_model::run(&s, mode);
            let b = ridelab_model::run(&s, mode);
            match (a, b) {
                (Ok(a), Ok(b)) => {
                    let ja = serde_json::to_string(&(a.metrics, a.series)).unwrap();
                    let jb = serde_json::to_string(&(b.metrics, b.series)).unwrap();
                    assert_eq!(ja, jb, "{mode:?} differs between two runs");
                }
                (Err(a), Err(b)) => assert_eq!(a, b),
                (a, b) => panic!("{mode:?}: one run failed, the other not: {a:?} / {b:?}"),
            }
        }
    }
}

#[test]
fn custom_profile_equals_the_same_bump_drawn_as_points() {
    let bump = presets::case1();
    let Profile::Bump { height: h, length: l, position: x0 } = bump.road.front else { panic!("case1 is a bump") };
    let pts: Vec<[f64; 2]> = (0..=400)
        .map(|i| {
            let x = x0 + l * i as f64 / 400.0;
            [x, 0.5 * h * (1.0 - (2.0 * std::f64::consts::PI * (x - x0) / l).cos())]
        })
        .collect();
    let mut custom = bump.clone();
    custom.road.front = Profile::Custom { points: pts };
    let a = must_run(&bump, Mode::None).metrics;
    let b = must_run(&custom, Mode::None).metrics;
    assert!(rel(a.cabin_acc_rms, b.cabin_acc_rms) < 0.01, "{} vs {}", a.cabin_acc_rms, b.cabin_acc_rms);
}

#[test]
fn a_wheel_lifts_off_rather_than_pulling_the_road() {
    // A tall, short bump at speed throws the front axle off the road for a moment.
    let mut s = presets::case2();
    s.road.front = Profile::Bump { height: 0.2, length: 0.6, position: 2.0 };
    s.sim.duration = 4.0;
    let r = must_run(&s, Mode::None);
    assert!(r.lift_off_time > 0.0, "expected a lift-off");
    assert!(r.metrics.airborne_time_front > 0.0 && r.metrics.airborne_time_front <= r.lift_off_time);
    assert_eq!(r.metrics.tire_force_min_front, 0.0, "a lifted tire carries exactly nothing, never a pull");
    // In free flight the chassis falls: the cab sees a large downward acceleration.
    let min_acc = r.series.cabin_acc.iter().fold(f64::INFINITY, |m, a| m.min(*a));
    assert!(min_acc < -5.0, "min cab acceleration {min_acc}");
    // The machine lands and settles back onto its tires.
    assert!(r.final_state[ix::Y_H].is_finite());
    // A gentle bump keeps both axles on the ground.
    let mut gentle = presets::case1();
    gentle.road.front = Profile::Bump { height: 0.02, length: 0.9, position: 2.0 };
    let g = must_run(&gentle, Mode::None);
    assert_eq!(g.lift_off_time, 0.0);
    assert!(!g.metrics.lifted_off());
    assert!(g.metrics.tire_force_min_front > 0.0 && g.metrics.tire_force_min_rear > 0.0);
}

/// The run loop samples the controller on the rates it evaluated with the held command, then
/// rewrites the command's part (`Plant::command_rates`): that must be the rates with the new
/// command, bit for bit, in every state component, so the command may enter nowhere else.
#[test]
fn the_valve_command_enters_the_rates_only_through_command_rates() {
    use ridelab_model::physics::plant::{Circuit, Plant, N};
    let s = presets::case2_loaded();
    let plant = Plant::new(&s, Circuit::Valve);
    let x0 = plant.equilibrium(s.cylinder.rod_pressure_static).unwrap();
    for (j, (t, u_held, u_new)) in [(0.0, 0.0, 3.5), (1.3, -2.0, 9.0), (2.1, 10.0, -10.0)].into_iter().enumerate() {
        // A state off equilibrium: moving, with flow through the valve.
        let mut x = x0;
        for (i, v) in x.iter_mut().enumerate() {
            *v += 1e-3 * ((i + j) as f64 - 4.0) * v.abs().max(1e-2);
        }
        let (mut want, mut got) = ([0.0; N], [0.0; N]);
        plant.rates(t, &x, u_new, &mut want, None);
        plant.rates(t, &x, u_held, &mut got, None);
        assert_ne!(got, want, "the command must change the rates");
        plant.command_rates(&x, u_new, &mut got);
        for i in 0..N {
            assert_eq!(got[i].to_bits(), want[i].to_bits(), "state {i}: {} against {}", got[i], want[i]);
        }
    }
}

/// docs/model.md §4.5's figures at the defaults (mode `prc`, rod vented): the holding
/// pressure, the oil and gas volumes the accumulator starts with, and its gas stiffness against
/// the piston side's oil.
#[test]
fn the_accumulator_starts_with_the_documented_oil_gas_and_stiffness() {
    use ridelab_model::physics::hydraulics::P_ATM;
    use ridelab_model::physics::plant::{Circuit, Plant};
    let s = presets::case1();
    let plant = Plant::new(&s, Circuit::Passive);
    let x = plant.equilibrium(s.cylinder.rod_pressure_static).unwrap();
    let acc = &plant.acc;
    let gas_state = x[ix::ACC_GAS];
    let p_a0 = acc.pressure(gas_state);
    let (v_a, _) = plant.cyl.volumes(plant.piston_position(&x));
    // The accumulator holds p_A (its state from p_A by a logarithm, back by an exponential).
    assert!(rel(plant.cyl.pressure(x[ix::OIL_A], v_a), p_a0) < 1e-12);
    let oil = acc.oil_volume(gas_state);
    let gas = acc.gas_volume - oil;
    let stiffness = acc.polytropic_exponent * (p_a0 + P_ATM) / gas;
    let oil_stiffness = plant.cyl.bulk_modulus / v_a;
    let round = |v: f64, digits: i32| (v * 10f64.powi(digits)).round() / 10f64.powi(digits);
    assert_eq!(round(p_a0 / 1e5, 2), 39.24, "p_A0 {p_a0} Pa");
    assert_eq!(round(oil * 1e3, 3), 0.861, "V_acc(0) {oil} m³");
    assert_eq!(round(gas * 1e3, 3), 3.139, "V_gas {gas} m³");
    assert_eq!(round(stiffness / 1e9, 2), 1.73, "gas stiffness {stiffness} Pa/m³");
    assert_eq!(round(oil_stiffness / 1e11, 2), 1.06, "B/V_A {oil_stiffness} Pa/m³");
    assert_eq!((oil_stiffness / stiffness).round(), 61.0);
}
