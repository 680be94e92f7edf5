//! Measured runs: a CSV recorded on the machine, and how well a simulated run matches it.
//!
//! The CSV has a header row naming its columns, in any order, SI units as the report's series
//! (docs/model.md §16): `t` (s, increasing) and at least one of `cabin_acc` (m/s², gravity
//! removed), `p_a`, `p_b` (Pa gauge), `boom_angle` (deg, relative to the chassis, as the
//! report's series); optionally `speed` (m/s, its mean sets the run's constant speed) and
//! `road` (m, the road height under the front axle at that time, which becomes a custom
//! profile). Blank lines and lines starting with `#` are skipped.

use crate::series::Series;
use serde::{Deserialize, Serialize};

/// A signal a measured run can be compared on: its column (the report series it matches) and
/// how people read it (the unit shown and the factor from the SI value).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SignalDef {
    pub name: &'static str,
    pub display_unit: &'static str,
    pub display_scale: f64,
}

/// The signals a measured run can be compared on: the one table of them.
pub const SIGNAL_DEFS: [SignalDef; 4] = [
    SignalDef { name: "cabin_acc", display_unit: "m/s²", display_scale: 1.0 },
    SignalDef { name: "p_a", display_unit: "bar", display_scale: 1e-5 },
    SignalDef { name: "p_b", display_unit: "bar", display_scale: 1e-5 },
    SignalDef { name: "boom_angle", display_unit: "°", display_scale: 1.0 },
];

/// The signals' names, in [`SIGNAL_DEFS`] order.
pub const SIGNALS: [&str; 4] = {
    let mut names = [""; 4];
    let mut i = 0;
    while i < 4 {
        names[i] = SIGNAL_DEFS[i].name;
        i += 1;
    }
    names
};

/// The plausible range of each column (inclusive, in its SI unit): a value outside it is a
/// wrong unit, a sensor fault or a corrupt file, refused with its line named, never fitted
/// (values of ±1e200 overflowed the fit's sums to infinity and its figures to null).
pub const RANGES: [(&str, f64, f64, &str); 7] = [
    // The longest run a scenario allows (sim.duration ≤ 600 s); its start is the rule below
    // (0 s or later).
    ("t", f64::MIN, 600.0, "s"),
    // 100 g: far past any accelerometer on a loader's cab.
    ("cabin_acc", -1000.0, 1000.0, "m/s²"),
    // Gauge: a chamber cannot fall under vacuum (−1 bar); 1e9 Pa is 10 000 bar, over ten
    // times any mobile hydraulics' rating.
    ("p_a", -1.0e5, 1.0e9, "Pa"),
    ("p_b", -1.0e5, 1.0e9, "Pa"),
    ("boom_angle", -360.0, 360.0, "deg"),
    // 180 km/h.
    ("speed", -50.0, 50.0, "m/s"),
    ("road", -10.0, 10.0, "m"),
];

/// The least time between two samples, s: 1 MHz, far past any data logger's rate (samples
/// 1e-300 s apart made the fit's interpolation meaningless).
pub const MIN_SPACING: f64 = 1e-6;

/// A measured run.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// Sample times, s, strictly increasing.
    pub t: Vec<f64>,
    /// Each measured signal by name ([`SIGNALS`]), one value per sample.
    pub signals: Vec<(String, Vec<f64>)>,
    /// Travel speed per sample, m/s.
    pub speed: Option<Vec<f64>>,
    /// Road height under the front axle per sample, m.
    pub road: Option<Vec<f64>>,
}

/// Why a measured CSV was refused: the line (1-based) and column, and the rule.
#[derive(Clone, Debug, PartialEq, thiserror::Error, Serialize)]
#[error("measured CSV, {}: {rule}", location(*line, column))]
pub struct MeasuredError {
    /// 1-based line number (0: the file as a whole).
    pub line: usize,
    /// Column name, if the error is about one.
    pub column: Option<String>,
    pub rule: String,
}

fn location(line: usize, column: &Option<String>) -> String {
    match (line, column) {
        (0, None) => "file".into(),
        (0, Some(c)) => format!("column `{c}`"),
        (l, None) => format!("line {l}"),
        (l, Some(c)) => format!("line {l}, column `{c}`"),
    }
}

impl Measured {
    /// Parse a measured run from CSV text.
    pub fn from_csv(text: &str) -> Result<Measured, MeasuredError> {
        let err = |line: usize, column: Option<&str>, rule: String| MeasuredError {
            line,
            column: column.map(str::to_string),
            rule,
        };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines =
            text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (hline, header) = lines.next().ok_or_else(|| err(0, None, "is empty: needs a header row".into()))?;
        let names: Vec<String> = header.split(',').map(|h| h.trim().to_string()).collect();
        let known = |n: &str| n == "t" || n == "speed" || n == "road" || SIGNALS.contains(&n);
        for n in &names {
            if !known(n) {
                return Err(err(
                    hline + 1,
                    Some(n),
                    "unknown column (known: t, cabin_acc, p_a, p_b, boom_angle, speed, road)".into(),
                ));
            }
            if names.iter().filter(|m| *m == n).count() > 1 {
                return Err(err(hline + 1, Some(n), "appears twice".into()));
            }
        }
        if !names.iter().any(|n| n == "t") {
            return Err(err(hline + 1, Some("t"), "is required (time, s)".into()));
        }
        if !names.iter().any(|n| SIGNALS.contains(&n.as_str())) {
            return Err(err(hline + 1, None, "needs at least one of cabin_acc, p_a, p_b, boom_angle".into()));
        }
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        for (i, line) in lines {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != names.len() {
                return Err(err(i + 1, None, format!("has {} fields, the header {}", cells.len(), names.len())));
            }
            for (k, c) in cells.iter().enumerate() {
                let v: f64 = c
                    .trim()
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| err(i + 1, Some(&names[k]), format!("`{}` is not a finite number", c.trim())))?;
                if v != 0.0 && v.abs() < f64::MIN_POSITIVE {
                    return Err(err(
                        i + 1,
                        Some(&names[k]),
                        format!("{v:e} is subnormal, below any sensor's resolution: write 0"),
                    ));
                }
                if let Some(&(_, lo, hi, unit)) = RANGES.iter().find(|r| r.0 == names[k]) {
                    if !(lo..=hi).contains(&v) {
                        return Err(err(
                            i + 1,
                            Some(&names[k]),
                            format!(
                                "{v} {unit} is outside the plausible {lo} to {hi} {unit} (a unit or a sensor fault?)"
                            ),
                        ));
                    }
                }
                cols[k].push(v);
            }
        }
        let col = |n: &str| names.iter().position(|m| m == n).map(|k| cols[k].clone());
        let t = col("t").unwrap();
        if t.len() < 2 {
            return Err(err(0, None, "needs at least 2 samples".into()));
        }
        if t[0] < 0.0 {
            return Err(err(0, Some("t"), "must start at 0 s or later (the run starts at t = 0)".into()));
        }
        if let Some(k) = t.windows(2).position(|w| w[1] <= w[0]) {
            return Err(err(0, Some("t"), format!("must increase strictly (sample {} after {})", k + 2, k + 1)));
        }
        if let Some(k) = t.windows(2).position(|w| w[1] - w[0] < MIN_SPACING) {
            return Err(err(
                0,
                Some("t"),
                format!(
                    "samples {} and {} are {:e} s apart, under the {MIN_SPACING:e} s a logger can sample at",
                    k + 1,
                    k + 2,
                    t[k + 1] - t[k]
                ),
            ));
        }
        let signals = SIGNALS.iter().filter_map(|s| col(s).map(|v| (s.to_string(), v))).collect();
        Ok(Measured { t, signals, speed: col("speed"), road: col("road") })
    }

    /// A measured signal by name.
    pub fn signal(&self, name: &str) -> Option<&[f64]> {
        self.signals.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
    }

    /// The measurement to overlay on a chart (`cabin`, `pressure`, `boom`), in the chart's
    /// unit, with its label: the cab acceleration (m/s²), the load pressure p_A − α·p_B in bar
    /// (p_A alone if p_B was not measured) with α the rod-to-piston area ratio, the boom
    /// angle (deg).
    pub fn chart_line(&self, chart: &str, alpha: f64) -> Option<(&'static str, Vec<f64>)> {
        match chart {
            "cabin" => self.signal("cabin_acc").map(|v| ("measured", v.to_vec())),
            "pressure" => {
                let pa = self.signal("p_a")?;
                Some(match self.signal("p_b") {
                    Some(pb) => ("measured", pa.iter().zip(pb).map(|(a, b)| (a - alpha * b) / 1e5).collect()),
                    None => ("measured p_A", pa.iter().map(|a| a / 1e5).collect()),
                })
            }
            "boom" => self.signal("boom_angle").map(|v| ("measured", v.to_vec())),
            _ => None,
        }
    }
}

/// A report series by signal name.
pub fn series_signal<'a>(s: &'a Series, name: &str) -> Option<&'a [f64]> {
    match name {
        "cabin_acc" => Some(&s.cabin_acc),
        "p_a" => Some(&s.p_a),
        "p_b" => Some(&s.p_b),
        "boom_angle" => Some(&s.boom_angle),
        _ => None,
    }
}

/// Linear interpolation of (ts, ys) at t; None outside [ts[0], ts[last]].
pub fn interpolate(ts: &[f64], ys: &[f64], t: f64) -> Option<f64> {
    let n = ts.len();
    if n == 0 || t < ts[0] || t > ts[n - 1] {
        return None;
    }
    let i = ts.partition_point(|x| *x <= t).saturating_sub(1).min(n.saturating_sub(2));
    if n == 1 {
        return Some(ys[0]);
    }
    let u = (t - ts[i]) / (ts[i + 1] - ts[i]);
    Some(ys[i] + u * (ys[i + 1] - ys[i]))
}

/// How one simulated signal matches its measurement, over the samples both cover.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SignalFit {
    pub signal: String,
    /// Samples compared.
    pub samples: usize,
    /// RMS of simulated − measured, in the signal's unit.
    pub rms_error: f64,
    /// rms_error over the RMS of the measurement about its mean, –; None for a constant
    /// measurement.
    pub normalized_rms_error: Option<f64>,
    /// Pearson correlation of simulated and measured, –; None if either is constant.
    pub correlation: Option<f64>,
    /// Time of the largest |deviation from its mean|, simulated minus measured, s; None if
    /// either signal is constant.
    pub peak_time_error: Option<f64>,
}

/// Compare a simulated run's series with a measured run on each measured signal.
pub fn compare(m: &Measured, sim: &Series) -> Vec<SignalFit> {
    m.signals
        .iter()
        .filter_map(|(name, meas)| {
            let ys = series_signal(sim, name)?;
            let pairs: Vec<(f64, f64, f64)> =
                m.t.iter().zip(meas).filter_map(|(&t, &y)| interpolate(&sim.t, ys, t).map(|s| (t, s, y))).collect();
            let n = pairs.len();
            if n < 2 {
                return None;
            }
            let nf = n as f64;
            let mean_s = pairs.iter().map(|p| p.1).sum::<f64>() / nf;
            let mean_m = pairs.iter().map(|p| p.2).sum::<f64>() / nf;
            let (mut sse, mut cov, mut vs, mut vm) = (0.0, 0.0, 0.0, 0.0);
            for &(_, s, y) in &pairs {
                sse += (s - y) * (s - y);
                cov += (s - mean_s) * (y - mean_m);
                vs += (s - mean_s) * (s - mean_s);
                vm += (y - mean_m) * (y - mean_m);
            }
            // Time of the largest deviation from the mean (the first of equal ones).
            let peak = |k: usize, mean: f64| {
                let dev = |p: &(f64, f64, f64)| (if k == 1 { p.1 } else { p.2 } - mean).abs();
                let mut best = (0.0, pairs[0].0);
                for p in &pairs {
                    if dev(p) > best.0 {
                        best = (dev(p), p.0);
                    }
                }
                (best.0 > 0.0).then_some(best.1)
            };
            let rms_error = (sse / nf).sqrt();
            let spread = (vm / nf).sqrt();
            // A ratio over a spread too small to divide by (a constant, or a subnormal
            // signal) is none, never an infinity.
            let finite = |x: f64| x.is_finite().then_some(x);
            Some(SignalFit {
                signal: name.clone(),
                samples: n,
                rms_error,
                normalized_rms_error: (spread > 0.0).then(|| rms_error / spread).and_then(finite),
                correlation: (vs > 0.0 && vm > 0.0).then(|| cov / (vs * vm).sqrt()).and_then(finite),
                peak_time_error: peak(1, mean_s).zip(peak(2, mean_m)).map(|(a, b)| a - b),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measured_csv_is_read_and_its_faults_are_named() {
        let m =
            Measured::from_csv("# bump test\nt,cabin_acc,p_a\n0,0.1,4e6\n0.005,0.2,4.1e6\n\n0.01,0.0,4.0e6\n").unwrap();
        assert_eq!(m.t, vec![0.0, 0.005, 0.01]);
        assert_eq!(m.signal("p_a").unwrap(), &[4e6, 4.1e6, 4.0e6]);
        assert!(m.signal("p_b").is_none());
        let e = Measured::from_csv("t,cabin_acc\n0,1\n0.1,x\n").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (3, Some("cabin_acc")));
        assert!(e.to_string().contains("line 3, column `cabin_acc`"), "{e}");
        assert_eq!(Measured::from_csv("t,speed\n0,1\n1,1\n").unwrap_err().line, 1);
        assert!(Measured::from_csv("t,cab\n0,1\n").unwrap_err().rule.contains("unknown column"));
        assert!(Measured::from_csv("t,p_a\n0,1\n0,2\n").unwrap_err().rule.contains("increase"));
        assert!(Measured::from_csv("t,p_a\n0,1,3\n").unwrap_err().rule.contains("fields"));
        assert!(Measured::from_csv("t,p_a\n-1,1\n0,2\n").unwrap_err().rule.contains("0 s or later"));
        // Implausible magnitudes and spacings: the line and the column named.
        let e = Measured::from_csv("t,cabin_acc\n0,0\n1,1e200\n2,0\n").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (3, Some("cabin_acc")), "{e}");
        assert!(e.rule.contains("plausible"), "{e}");
        let e = Measured::from_csv("t,p_a\n0,1\n1,-2e5\n").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (3, Some("p_a")), "{e}");
        let e = Measured::from_csv("t,p_a\n0,1\n1e-300,2\n1,3\n").unwrap_err();
        assert!(e.column.as_deref() == Some("t") && e.rule.contains("apart"), "{e}");
        assert!(Measured::from_csv("t,p_a\n0,1\n700,2\n").unwrap_err().rule.contains("plausible"));
        assert!(Measured::from_csv("t,cabin_acc\n0,1e-310\n1,0\n").unwrap_err().rule.contains("subnormal"));
        // Every value at the ends of its range is taken.
        for (name, lo, hi, _) in RANGES.iter().filter(|r| r.0 != "t") {
            // (speed and road need a signal beside them.)
            let extra = if SIGNALS.contains(name) { "" } else { ",0" };
            let head = if extra.is_empty() { String::new() } else { ",p_a".into() };
            let csv = format!("t,{name}{head}\n0,{lo}{extra}\n1,{hi}{extra}\n");
            assert!(Measured::from_csv(&csv).is_ok(), "{csv}");
        }
        assert_eq!(Measured::from_csv("\u{feff}t,p_a\n0,1\n1,2\n").unwrap().t, vec![0.0, 1.0], "a BOM is skipped");
    }

    #[test]
    fn a_signal_compared_with_itself_shifted_and_scaled() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.005).collect();
        let f = |x: f64| (-(x - 2.0) * (x - 2.0) * 8.0).exp();
        let sim = Series { t: t.clone(), cabin_acc: t.iter().map(|&x| f(x)).collect(), ..Series::default() };
        // Measured: half the amplitude, 0.1 s later, on its own time base.
        let tm: Vec<f64> = (0..400).map(|i| 0.3 + i as f64 * 0.01).collect();
        let m = Measured {
            t: tm.clone(),
            signals: vec![("cabin_acc".into(), tm.iter().map(|&x| 0.5 * f(x - 0.1)).collect())],
            ..Measured::default()
        };
        let fit = &compare(&m, &sim)[0];
        assert_eq!(fit.samples, 400);
        let dt = fit.peak_time_error.unwrap();
        assert!((dt + 0.1).abs() < 0.011, "{dt}");
        assert!(fit.correlation.unwrap() > 0.9 && fit.correlation.unwrap() < 1.0);
        let same = Measured {
            t: t.clone(),
            signals: vec![("cabin_acc".into(), sim.cabin_acc.clone())],
            ..Measured::default()
        };
        let exact = &compare(&same, &sim)[0];
        assert_eq!(exact.rms_error, 0.0);
        assert!((exact.correlation.unwrap() - 1.0).abs() < 1e-12 && exact.peak_time_error == Some(0.0));
        // A constant measurement has no spread, correlation or peak: None, never NaN or ∞.
        let flat =
            Measured { t: t.clone(), signals: vec![("cabin_acc".into(), vec![0.5; t.len()])], ..Measured::default() };
        let f = &compare(&flat, &sim)[0];
        assert!(f.normalized_rms_error.is_none() && f.correlation.is_none() && f.peak_time_error.is_none());
    }
}
