//! The tire–road contact: the patch average of the profile (enveloping) and the horizontal
//! force of a sloped contact normal, each against a hand-derived case (docs/model.md §3.3).

use crate::{must_run, rel};
use ridelab_model::physics::plant::ix;
use ridelab_model::physics::road::{sinc, Track};
use ridelab_model::presets;
use ridelab_model::scenario::{Profile, RoadClass};
use ridelab_model::Mode;
use std::f64::consts::PI;

/// A haversine read through a patch ℓ long: the moving average of h over [s − ℓ/2, s + ℓ/2].
/// Its slope is (h(s + ℓ/2) − h(s − ℓ/2))/ℓ = A·sin(πℓ/L)/ℓ·sin(2π(s − s0)/L), so the peak
/// slope is the point-contact peak A·π/L times sinc(πℓ/L), the support grows from L to L + ℓ,
/// and the area A·L/2 under the bump is kept.
#[test]
fn a_contact_patch_averages_the_bump_as_derived_by_hand() {
    let (a, len, pos, patch) = (0.025, 0.9, 2.0, 0.3);
    let bump = Profile::Bump { height: a, length: len, position: pos };
    let point = Track::new(&bump, 10.0, 0.0);
    let patched = Track::new(&bump, 10.0, patch);
    let n = 200_000;
    let ds = 4.0 / n as f64;
    let (mut peak0, mut peak, mut area0, mut area) = (0.0f64, 0.0f64, 0.0, 0.0);
    let (mut first, mut last) = (f64::NAN, f64::NAN);
    for i in 0..n {
        let s = 0.5 + i as f64 * ds;
        let (h0, d0) = point.at(s);
        let (h, d) = patched.at(s);
        peak0 = peak0.max(d0.abs());
        peak = peak.max(d.abs());
        area0 += h0 * ds;
        area += h * ds;
        if h > 0.0 {
            if first.is_nan() {
                first = s;
            }
            last = s;
        }
        // The slope is the derivative of the height read.
        let (hp, _) = patched.at(s + 1e-6);
        let (hm, _) = patched.at(s - 1e-6);
        assert!((d - (hp - hm) / 2e-6).abs() < 1e-6, "slope at {s}: {d} vs {}", (hp - hm) / 2e-6);
        // And the height is the average of the point-contact profile over the patch.
        if i % 5000 == 0 {
            let m = 2000;
            let avg: f64 =
                (0..m).map(|j| point.at(s - patch / 2.0 + (j as f64 + 0.5) * patch / m as f64).0).sum::<f64>()
                    / m as f64;
            assert!((h - avg).abs() < 1e-8, "height at {s}: {h} vs average {avg}");
        }
    }
    assert!(rel(peak0, a * PI / len) < 1e-6, "point-contact peak slope {peak0}");
    let ratio = sinc(PI * patch / len);
    assert!(rel(peak, a * PI / len * ratio) < 1e-6, "patch peak slope {peak} vs {}", a * PI / len * ratio);
    assert!((0.80..0.85).contains(&ratio), "a 0.3 m patch cuts the peak slope by about a fifth: {ratio}");
    assert!(rel(area, area0) < 1e-6 && rel(area, a * len / 2.0) < 1e-4, "area {area} vs {area0}");
    assert!((first - (pos - patch / 2.0)).abs() < 1e-4, "starts at {first}");
    assert!((last - (pos + len + patch / 2.0)).abs() < 1e-4, "ends at {last}");
}

#[test]
fn a_custom_profile_and_a_random_road_are_averaged_the_same_way() {
    // The haversine as 901 points: its patch average matches the bump's within the
    // piecewise-linear error.
    let (a, len, pos, patch) = (0.025, 0.9, 2.0, 0.3);
    let pts: Vec<[f64; 2]> = (0..=900)
        .map(|i| {
            let x = len * i as f64 / 900.0;
            [pos + x, 0.5 * a * (1.0 - (2.0 * PI * x / len).cos())]
        })
        .collect();
    let bump = Track::new(&Profile::Bump { height: a, length: len, position: pos }, 10.0, patch);
    let custom = Track::new(&Profile::Custom { points: pts }, 10.0, patch);
    for i in 0..400 {
        let s = 1.5 + i as f64 * 0.005;
        let (h0, d0) = bump.at(s);
        let (h1, d1) = custom.at(s);
        assert!((h0 - h1).abs() < 1e-7 && (d0 - d1).abs() < 1e-5, "at {s}: {h0} {d0} vs {h1} {d1}");
    }
    // A random road's cosines are each scaled by sinc(k ℓ/2).
    let road = Profile::Iso8608 { class: RoadClass::C, seed: 3, n_min: 0.05, n_max: 10.0, count: 50, fade_in: 0.0 };
    let (Track::Random { cosines: c0, .. }, Track::Random { cosines: c1, .. }) =
        (Track::new(&road, 50.0, 0.0), Track::new(&road, 50.0, patch))
    else {
        panic!("random tracks")
    };
    for i in 0..c0.amp.len() {
        let want = c0.amp[i] * sinc(0.5 * c0.wavenumber[i] * patch);
        assert!((c1.amp[i] - want).abs() <= 1e-15 * c0.amp[i].abs().max(1e-300), "cosine {i}");
        assert_eq!(c0.phase[i], c1.phase[i]);
    }
}

/// On a long ramp of slope σ the contact normals tilt back by σ: the road pushes the machine
/// back with σ·ΣF_y = σ·m·g, and in steady state the horizontal tire springs (2 axles ×
/// n tires × k_tx) hold it, so the axles trail by σ·m·g/(2·n·k_tx) more than without the
/// slope force.
#[test]
fn on_a_ramp_the_sloped_contact_normal_pushes_the_machine_back_by_sigma_m_g() {
    let sigma = 0.004;
    let mut s = presets::case1();
    s.road.front = Profile::Custom { points: vec![[1.0, 0.0], [101.0, 100.0 * sigma]] };
    s.tires.contact_length = 0.0;
    s.sim.duration = 25.0;
    let mut off = s.clone();
    off.tires.slope_force = false;
    s.tires.slope_force = true;
    let (on, off) = (must_run(&s, Mode::None), must_run(&off, Mode::None));
    let m = s.vehicle.chassis_mass + s.vehicle.implement_mass + s.cylinder.count as f64 * s.cylinder.piston_mass;
    let k = 2.0 * s.tires.per_axle as f64 * s.tires.horizontal_stiffness;
    let want = -sigma * m * s.vehicle.gravity / k;
    // The axles sit below H: their surge is x_H − r_y·θ1 (r_y = axle height − H height).
    let r_y = s.vehicle.front_axle[1] - s.vehicle.chassis_cog[1];
    let axle_x = |r: &ridelab_model::sim::Run| r.final_state[ix::X_H] - r_y * r.final_state[ix::THETA1];
    let got = axle_x(&on) - axle_x(&off);
    assert!(rel(got, want) < 0.02, "axle surge {got:e} m, hand-derived {want:e} m");
    // The surge settled: the last second of the cab's acceleration is quiet.
    let n = on.series.cabin_acc.len();
    let tail = on.series.cabin_acc[n - 200..].iter().fold(0.0f64, |m, a| m.max(a.abs()));
    assert!(tail < 0.01, "still moving: {tail} m/s^2");
}

#[test]
fn the_tire_force_series_carry_the_machines_weight_and_read_zero_while_airborne() {
    // At rest before the bump the two axles' tire forces carry the whole machine: Σ F = m g
    // (the payload's mass with the implement's).
    let s = presets::case1();
    let r = must_run(&s, Mode::None);
    let m = s.vehicle.chassis_mass
        + s.vehicle.implement_mass
        + s.payload.mass
        + s.cylinder.count as f64 * s.cylinder.piston_mass;
    let weight = m * s.vehicle.gravity;
    let (f, b) = (&r.series.tire_force_front, &r.series.tire_force_rear);
    assert!(rel(f[0] + b[0], weight) < 1e-6, "{} + {} N against m g = {weight} N", f[0], b[0]);
    // The series' least values are the metrics' (the same forces, every sample kept here).
    let least = |v: &[f64]| v.iter().fold(f64::INFINITY, |a, b| a.min(*b));
    assert!(least(f) >= r.metrics.tire_force_min_front && least(b) >= r.metrics.tire_force_min_rear);
    // Launched by the severe bump: the front tires leave the ground, and read 0 meanwhile.
    let s = presets::severe_bump();
    let r = must_run(&s, Mode::None);
    assert!(r.metrics.airborne_time_front > 0.0);
    let airborne = r.series.tire_force_front.iter().filter(|v| **v == 0.0).count() as f64 * s.sim.output_dt;
    assert!(
        airborne > 0.0
            && (airborne - r.metrics.airborne_time_front).abs() < 0.05 + 0.05 * r.metrics.airborne_time_front,
        "{airborne} s of zero against {} s airborne",
        r.metrics.airborne_time_front
    );
    assert!(r.series.tire_force_front.iter().chain(&r.series.tire_force_rear).all(|v| *v >= 0.0), "tires only push");
}
