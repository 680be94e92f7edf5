//! Frequency-domain analysis (`ridelab_model::spectrum`) against analytic results: a sine's
//! and white noise's PSD, Parseval, a known filter's gain, the exposure arithmetic.

use ridelab_model::spectrum::{exposure, rms, transmissibility, welch, wk_weighted, HGCZ_8H};

/// Deterministic white noise, uniform in ±√3 (unit variance), from a 64-bit LCG.
fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64 * 2.0 - 1.0) * 3f64.sqrt()
        })
        .collect()
}

fn variance(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64
}

#[test]
fn a_sine_puts_its_power_at_its_frequency_and_parseval_holds() {
    let (fs, f0, a) = (1000.0, 12.5, 2.0);
    let x: Vec<f64> = (0..20_000).map(|i| a * (2.0 * std::f64::consts::PI * f0 * i as f64 / fs).sin()).collect();
    let p = welch(&x, fs, 2048);
    assert_eq!(p.f.len(), 1025);
    let peak = p.v.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
    assert!((p.f[peak] - f0).abs() <= fs / 2048.0, "peak at {} Hz", p.f[peak]);
    // The integral is the variance a²/2.
    let total = rms(&p).powi(2);
    assert!((total / (a * a / 2.0) - 1.0).abs() < 0.01, "∫PSD = {total}");
}

#[test]
fn white_noise_is_flat_at_two_sigma_squared_over_fs() {
    let fs = 500.0;
    let x = noise(200_000, 3);
    let p = welch(&x, fs, 1024);
    let want = 2.0 / fs; // one-sided density of unit-variance white noise
    let inner = &p.v[5..p.v.len() - 5];
    let mean = inner.iter().sum::<f64>() / inner.len() as f64;
    assert!((mean / want - 1.0).abs() < 0.01, "level {mean} against {want}");
    assert!(inner.iter().all(|v| (v / want - 1.0).abs() < 0.3), "flat within the estimate's spread");
    assert!((rms(&p).powi(2) / variance(&x) - 1.0).abs() < 0.01, "Parseval");
}

#[test]
fn the_transmissibility_of_a_first_order_filter_is_its_gain() {
    // y' = (x − y)/τ (forward Euler at a rate far above the corner): |H| = 1/√(1 + (2πfτ)²).
    let (fs, tau) = (2000.0, 0.02);
    let x = noise(400_000, 9);
    let mut y = vec![0.0; x.len()];
    for i in 1..x.len() {
        y[i] = y[i - 1] + (x[i - 1] - y[i - 1]) / (tau * fs);
    }
    let h = transmissibility(&x, &y, fs, 4096);
    for (f, g) in h.f.iter().zip(&h.v).filter(|(f, _)| **f > 1.0 && **f < 40.0) {
        let want = 1.0 / (1.0 + (2.0 * std::f64::consts::PI * f * tau).powi(2)).sqrt();
        assert!((g / want - 1.0).abs() < 0.05, "{f} Hz: {g} against {want}");
    }
}

#[test]
fn wk_weighting_and_the_daily_exposure_follow_iso_2631() {
    // Wk passes 4-8 Hz at about unity and cuts 0.3 Hz and 80 Hz.
    let p = ridelab_model::spectrum::Spectrum { f: vec![0.3, 5.0, 80.0], v: vec![1.0, 1.0, 1.0] };
    let w = wk_weighted(&p);
    assert!(w.v[1] > 0.9 && w.v[1] < 1.15, "{:?}", w.v);
    assert!(w.v[0] < 0.5 && w.v[2] < 0.1, "{:?}", w.v);
    // A(8) = a_w √(T/8 h); the caution zone scales as 1/√T (ISO 2631-1 eq. B.1).
    let e = exposure(0.6, 2.0);
    assert!((e.a8 - 0.3).abs() < 1e-12);
    assert!((e.zone_lower - HGCZ_8H[0] * 2.0).abs() < 1e-12 && (e.zone_upper - HGCZ_8H[1] * 2.0).abs() < 1e-12);
    assert_eq!((e.zone.as_str(), e.eu.as_str()), ("below", "below the action value"));
    let e = exposure(0.6, 8.0);
    assert_eq!((e.zone.as_str(), e.eu.as_str()), ("caution", "above the action value"));
    assert_eq!(exposure(1.3, 8.0).eu, "above the limit value");
    assert_eq!(exposure(1.0, 8.0).zone, "above");
}
