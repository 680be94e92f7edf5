//! Frequency-domain analysis of a run (docs/model.md §18): the cab acceleration's power
//! spectral density by Welch's method, its Wk-weighted spectrum (ISO 2631-1), the road-to-cab
//! transmissibility, and the ISO 2631-1 daily exposure A(8) against the health guidance
//! caution zone for a stated daily ride time.

use crate::metrics::wk_magnitude;
use realfft::num_complex::Complex;
use realfft::RealFftPlanner;
use serde::{Deserialize, Serialize};

/// A one-sided spectrum: frequencies, Hz, and values (a density, unit²/Hz, or a gain).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    pub f: Vec<f64>,
    pub v: Vec<f64>,
}

/// The segment length Welch's method uses for `len` samples: the largest power of two with at
/// least eight half-overlapping segments (fewer only for short records), at least 64 samples.
pub fn segment_length(len: usize) -> usize {
    let mut n = 64usize;
    while n * 2 * 9 / 2 <= len {
        n *= 2;
    }
    n.min(len.max(2))
}

fn hann(n: usize) -> Vec<f64> {
    (0..n).map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos()).collect()
}

/// The Hann-windowed, mean-removed FFT of each half-overlapping segment of `x`.
fn segments(x: &[f64], n: usize) -> (Vec<Vec<Complex<f64>>>, f64) {
    let w = hann(n);
    let norm: f64 = w.iter().map(|v| v * v).sum();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let step = (n / 2).max(1);
    let mut out = Vec::new();
    let mut start = 0;
    while start + n <= x.len() {
        let seg = &x[start..start + n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        let mut buf: Vec<f64> = seg.iter().zip(&w).map(|(v, w)| (v - mean) * w).collect();
        let mut spec = fft.make_output_vec();
        fft.process(&mut buf, &mut spec).expect("buffer lengths match the plan");
        out.push(spec);
        start += step;
    }
    (out, norm)
}

/// One-sided density scaling of bin k of an n-point FFT: 2/(fs Σw²), the DC and Nyquist bins once.
fn scale(k: usize, n: usize, fs: f64, norm: f64) -> f64 {
    let once = k == 0 || (n % 2 == 0 && k == n / 2);
    (if once { 1.0 } else { 2.0 }) / (fs * norm)
}

/// Welch's estimate of the one-sided power spectral density of `x` sampled at `fs` Hz, with
/// segments of `n` samples: P(f_k) = c_k · mean over segments of |X_k|², c_k from [`scale`], so
/// that its integral over frequency is the variance of `x` (Parseval).
pub fn welch(x: &[f64], fs: f64, n: usize) -> Spectrum {
    let (segs, norm) = segments(x, n);
    let bins = n / 2 + 1;
    let f = (0..bins).map(|k| k as f64 * fs / n as f64).collect();
    let count = segs.len().max(1) as f64;
    let v =
        (0..bins).map(|k| scale(k, n, fs, norm) * segs.iter().map(|s| s[k].norm_sqr()).sum::<f64>() / count).collect();
    Spectrum { f, v }
}

/// The H1 estimate of the gain from `input` to `output`: |P_io| / P_ii per frequency (Welch,
/// the same segments), 0 where the input has no power.
pub fn transmissibility(input: &[f64], output: &[f64], fs: f64, n: usize) -> Spectrum {
    let len = input.len().min(output.len());
    let (si, _) = segments(&input[..len], n);
    let (so, _) = segments(&output[..len], n);
    let bins = n / 2 + 1;
    let f = (0..bins).map(|k| k as f64 * fs / n as f64).collect();
    let v = (0..bins)
        .map(|k| {
            let pii: f64 = si.iter().map(|s| s[k].norm_sqr()).sum();
            let pio: Complex<f64> = si.iter().zip(&so).map(|(a, b)| a[k].conj() * b[k]).sum();
            if pii > 0.0 {
                pio.norm() / pii
            } else {
                0.0
            }
        })
        .collect();
    Spectrum { f, v }
}

/// A density weighted by ISO 2631-1's Wk: |Wk(j2πf)|² · P(f).
pub fn wk_weighted(psd: &Spectrum) -> Spectrum {
    Spectrum { f: psd.f.clone(), v: psd.f.iter().zip(&psd.v).map(|(f, p)| wk_magnitude(*f).powi(2) * p).collect() }
}

/// √(∫ P df) of a density (trapezoids): the RMS it describes.
pub fn rms(psd: &Spectrum) -> f64 {
    let mut s = 0.0;
    for i in 1..psd.f.len() {
        s += 0.5 * (psd.v[i] + psd.v[i - 1]) * (psd.f[i] - psd.f[i - 1]);
    }
    s.max(0.0).sqrt()
}

/// ISO 2631-1 health guidance caution zone at 8 h (Annex B, figure B.1 with equation B.1,
/// a_w·T^½ constant): 0.43 to 0.86 m/s²; below it health effects have not been documented,
/// above it they are likely.
pub const HGCZ_8H: [f64; 2] = [0.43, 0.86];
/// EU directive 2002/44/EC, whole-body vibration: daily exposure action value and limit value
/// A(8), m/s².
pub const EU_ACTION_A8: f64 = 0.5;
pub const EU_LIMIT_A8: f64 = 1.15;

/// The daily exposure of a ride whose frequency-weighted RMS is `a_w` for `hours` a day.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exposure {
    /// Daily ride time, h.
    pub daily_hours: f64,
    /// A(8) = a_w · √(T / 8 h), m/s².
    pub a8: f64,
    /// The caution zone for this daily time (a_w bounds, m/s²): HGCZ_8H · √(8 h / T).
    pub zone_lower: f64,
    pub zone_upper: f64,
    /// `below`, `caution` or `above` the caution zone.
    pub zone: String,
    /// A(8) against the EU action and limit values.
    pub eu: String,
}

pub fn exposure(a_w: f64, hours: f64) -> Exposure {
    let a8 = a_w * (hours / 8.0).sqrt();
    let k = (8.0 / hours).sqrt();
    let (lo, hi) = (HGCZ_8H[0] * k, HGCZ_8H[1] * k);
    let zone = if a_w < lo {
        "below"
    } else if a_w <= hi {
        "caution"
    } else {
        "above"
    };
    let eu = if a8 < EU_ACTION_A8 {
        "below the action value"
    } else if a8 < EU_LIMIT_A8 {
        "above the action value"
    } else {
        "above the limit value"
    };
    Exposure { daily_hours: hours, a8, zone_lower: lo, zone_upper: hi, zone: zone.into(), eu: eu.into() }
}

/// The frequency-domain view of one run.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spectra {
    /// Cab vertical acceleration PSD, (m/s²)²/Hz.
    pub cab_psd: Spectrum,
    /// The same weighted by Wk, (m/s²)²/Hz.
    pub cab_psd_wk: Spectrum,
    /// Front road height → cab acceleration gain, (m/s²)/m.
    pub transmissibility: Spectrum,
    /// Welch's segment length, samples, and the frequency resolution, Hz.
    pub segment: usize,
    pub resolution: f64,
    /// √∫ of the weighted PSD, m/s² (a_w from the spectrum; the time-domain a_w is a metric).
    pub a_w_from_psd: f64,
    pub exposure: Exposure,
}

/// The spectra of a run's series sampled every `dt` s, the exposure for `hours` a day.
pub fn spectra(cab_acc: &[f64], road_front: &[f64], dt: f64, hours: f64) -> Spectra {
    let fs = 1.0 / dt;
    let n = segment_length(cab_acc.len());
    let cab_psd = welch(cab_acc, fs, n);
    let cab_psd_wk = wk_weighted(&cab_psd);
    let a_w = rms(&cab_psd_wk);
    Spectra {
        transmissibility: transmissibility(road_front, cab_acc, fs, n),
        segment: n,
        resolution: fs / n as f64,
        a_w_from_psd: a_w,
        exposure: exposure(a_w, hours),
        cab_psd,
        cab_psd_wk,
    }
}

/// Every mode's spectra as one CSV table: `f_hz`, then `<mode>.cab_psd`, `<mode>.cab_psd_wk`,
/// `<mode>.transmissibility` (the modes share the frequencies when their runs share the time
/// base, as a report's do).
pub fn csv(spectra: &std::collections::BTreeMap<crate::modes::Mode, Spectra>) -> String {
    use std::fmt::Write;
    let Some(first) = spectra.values().next() else { return String::from("f_hz\n") };
    let mut out = String::from("f_hz");
    for m in spectra.keys() {
        for col in ["cab_psd", "cab_psd_wk", "transmissibility"] {
            write!(out, ",{}.{col}", m.name()).unwrap();
        }
    }
    out.push('\n');
    for (i, f) in first.cab_psd.f.iter().enumerate() {
        write!(out, "{f}").unwrap();
        for sp in spectra.values() {
            for v in [&sp.cab_psd.v, &sp.cab_psd_wk.v, &sp.transmissibility.v] {
                match v.get(i) {
                    Some(x) => write!(out, ",{x}").unwrap(),
                    None => out.push(','),
                }
            }
        }
        out.push('\n');
    }
    out
}
