//! Axis ticks and their labels, one rule for every chart: ticks at 1, 2 or 5 × 10^k, labelled
//! with the digits their step needs (so that "0.01, 0.015, 0.02" reads "0.010, 0.015, 0.020"
//! and "20.000, 16.466" cannot appear), very large or small values as a mantissa and a power of
//! ten, decades of a log axis as 0.1, 1, 10, 100 or 10⁵; a constant range still gets an axis.

/// A linear axis: its range (the chart's edges) and its ticks inside it.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub lo: f64,
    pub hi: f64,
    /// Tick values, ascending, each a multiple of `step`.
    pub ticks: Vec<f64>,
    /// The ticks' spacing: 1, 2 or 5 × 10^k.
    pub step: f64,
}

impl Axis {
    /// The tick labels, in order.
    pub fn labels(&self) -> Vec<String> {
        self.ticks.iter().map(|v| label(*v, self.step)).collect()
    }
}

/// The 1-2-5 step that puts at most `max` ticks (at least 2 asked) over a span.
pub fn nice_step(span: f64, max: usize) -> f64 {
    let max = max.max(2) as f64;
    let raw = span.abs() / (max - 1.0);
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let decade = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        // (The small tolerance keeps an exact fit, e.g. 0..10 in 11 ticks, at the step 1.)
        if m * decade >= raw * (1.0 - 1e-9) {
            return m * decade;
        }
    }
    10.0 * decade
}

/// A linear axis over [lo, hi] with at most `max` ticks. A range of zero width (a constant
/// series) is widened about its value (by 5 % of it, or by 1e-6 around zero) first.
pub fn linear(lo: f64, hi: f64, max: usize) -> Axis {
    let (mut lo, mut hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let c = 0.5 * (lo + hi);
        let h = if c == 0.0 { 1e-6 } else { 0.05 * c.abs() };
        (lo, hi) = (c - h, c + h);
    }
    let mut step = nice_step(hi - lo, max);
    let span = |step: f64| ((lo / step - 1e-9).ceil() as i64, (hi / step + 1e-9).floor() as i64);
    // At least two ticks: a span that straddles one multiple of its step takes the next
    // smaller 1-2-5 step.
    while span(step).1 - span(step).0 < 1 {
        let m = step / 10f64.powf(step.log10().floor());
        step *= if (m - 2.0).abs() < 1e-6 {
            0.5
        } else if (m - 5.0).abs() < 1e-6 {
            0.4
        } else {
            0.5
        };
    }
    let (first, last) = span(step);
    let ticks = (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            // Multiples of a decimal step hold binary rounding (3 × 0.1 = 0.30000000000000004):
            // the tick is the decimal it stands for.
            if v.abs() < 1e-9 * step {
                0.0
            } else {
                round_to(v, step)
            }
        })
        .collect();
    Axis { lo, hi, ticks, step }
}

/// `v` rounded to the digits of `step`.
fn round_to(v: f64, step: f64) -> f64 {
    let digits = decimals(step) as i32;
    if digits > 15 {
        return v;
    }
    let k = 10f64.powi(digits);
    (v * k).round() / k
}

/// The digits after the point that a step needs: 0 for 1, 2, 5, 10...; 1 for 0.1, 0.2, 0.5;
/// one more for a step that is not a 1-2-5 number (2.5, 0.25, a sweep's own spacing).
fn decimals(step: f64) -> usize {
    let step = step.abs();
    if !(step.is_finite() && step > 0.0) {
        return 0;
    }
    let e = step.log10().floor();
    let m = step / 10f64.powf(e);
    let nice = [1.0, 2.0, 5.0, 10.0].iter().any(|n| (m - n).abs() < 1e-6);
    let d = -e + if nice { 0.0 } else { 1.0 };
    d.max(0.0) as usize
}

/// Where labels switch to a mantissa and a power of ten: steps below 1e-4 or from 1e5.
fn exponent_form(step: f64) -> bool {
    step.abs() < 1e-4 || step.abs() >= 1e5
}

/// A tick's label, its digits from the axis's step: "0.010", "−2.5", "120", "3.0×10⁻⁷". The
/// minus sign is the typographic one, as the page's figures.
pub fn label(v: f64, step: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v.abs() < 1e-9 * step.abs() {
        return "0".into();
    }
    let text = if exponent_form(step) {
        let e = v.abs().log10().floor();
        // The step's digits at the value's power of ten.
        let d = (e - step.abs().log10().floor()).max(0.0) as usize;
        let m = v / 10f64.powf(e);
        let (m, e) = if format!("{:.d$}", m.abs()).starts_with("10") { (m / 10.0, e + 1.0) } else { (m, e) };
        format!("{m:.d$}×10{}", superscript(e as i64))
    } else {
        format!("{v:.*}", decimals(step))
    };
    text.replacen('-', "−", 1)
}

/// The decades inside [lo, hi] (both > 0) of a log axis: 10^k, ascending.
pub fn decades(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
        return Vec::new();
    }
    let (a, b) = ((lo.log10() - 1e-9).ceil() as i32, (hi.log10() + 1e-9).floor() as i32);
    (a..=b).map(|k| 10f64.powi(k)).collect()
}

/// A decade's label: 0.001 to 10 000 written out, else 10 with its exponent ("10⁻⁶", "10⁵").
pub fn decade_label(v: f64) -> String {
    let k = v.log10().round() as i64;
    match k {
        -3..=-1 => format!("{:.*}", (-k) as usize, v),
        0..=4 => format!("{}", 10i64.pow(k as u32)),
        _ => format!("10{}", superscript(k)),
    }
}

/// A log axis's ticks over [lo, hi]: its decades, with 2 and 5 times each added when fewer
/// than three decades show.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let d = decades(lo, hi);
    if d.len() >= 3 || !(lo > 0.0 && hi > lo) {
        return d;
    }
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let mut t: Vec<f64> = (a..=b)
        .flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k)))
        .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
        .collect();
    t.dedup();
    t
}

/// A log axis's tick label: a decade as [`decade_label`], 2 or 5 times one with its power.
pub fn log_label(v: f64) -> String {
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    if (m - 1.0).abs() < 1e-9 || (m - 10.0).abs() < 1e-6 {
        decade_label(v)
    } else {
        label(v, 10f64.powf(e))
    }
}

fn superscript(k: i64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s: String = k.unsigned_abs().to_string().chars().map(|c| DIGITS[c as usize - '0' as usize]).collect();
    if k < 0 {
        s.insert(0, '⁻');
    }
    s
}

/// Labels for values that are not a 1-2-5 sequence (a sweep's cells, a heatmap's axes): each
/// with the digits that tell neighbours apart. Evenly spaced values take theirs from the
/// smallest gap; values over more than a decade (a log sweep) keep the significant figures
/// their smallest ratio needs (at least two).
pub fn spaced_labels(values: &[f64]) -> Vec<String> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = finite.iter().fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v.abs()), b.max(v.abs())));
    if finite.iter().all(|v| *v > 0.0) && lo > 0.0 && hi / lo > 10.0 {
        let ratio = values
            .windows(2)
            .map(|w| ((w[1] - w[0]) / w[0]).abs())
            .filter(|r| *r > 0.0 && r.is_finite())
            .fold(f64::INFINITY, f64::min);
        let figures = if ratio.is_finite() { (1.0 + (-ratio.log10()).ceil()).clamp(2.0, 6.0) } else { 2.0 };
        return values
            .iter()
            .map(|v| {
                let e = v.abs().log10().floor();
                label(*v, 10f64.powf(e - figures + 1.0))
            })
            .collect();
    }
    let gap = values.windows(2).map(|w| (w[1] - w[0]).abs()).filter(|g| *g > 0.0).fold(f64::INFINITY, f64::min);
    let step = if gap.is_finite() { gap } else { finite.first().map_or(1.0, |v| v.abs().max(1e-300)) };
    values.iter().map(|v| label(*v, step)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(lo: f64, hi: f64, max: usize) -> Vec<String> {
        linear(lo, hi, max).labels()
    }

    #[test]
    fn steps_are_one_two_or_five_and_fit_the_count() {
        for (span, max, want) in [(10.0, 11, 1.0), (10.0, 6, 2.0), (10.0, 3, 5.0), (0.03, 6, 0.01), (600.0, 10, 100.0)]
        {
            assert_eq!(nice_step(span, max), want, "{span} in {max}");
        }
        for k in 0..2000 {
            let span = 10f64.powf(-8.0 + k as f64 * 0.008);
            for max in [3, 5, 6, 10] {
                let a = linear(1.234 * span, 2.234 * span, max);
                // At most `max`, unless the step for `max` leaves a single tick: then the next
                // smaller step, for two or more.
                let fits = a.step == nice_step(a.hi - a.lo, max);
                assert!(a.ticks.len() >= 2 && (a.ticks.len() <= max || !fits), "{span}: {:?}", a.ticks);
                assert!(a.ticks.len() <= 2 * max, "{span}: {:?}", a.ticks);
                assert!(a.ticks.iter().all(|t| *t >= a.lo - 1e-12 * span && *t <= a.hi + 1e-12 * span));
            }
        }
    }

    #[test]
    fn labels_take_their_digits_from_the_step() {
        // The road chart's mixed "0.02, 0.015, 0.01", the heatmap's "20.000, 16.466".
        assert_eq!(labels(0.008, 0.021, 4), ["0.010", "0.015", "0.020"]);
        assert_eq!(labels(-28.0, 0.0, 8), ["−25", "−20", "−15", "−10", "−5", "0"]);
        assert_eq!(labels(0.0, 10.0, 6), ["0", "2", "4", "6", "8", "10"]);
        assert_eq!(labels(-0.3, 0.3, 7), ["−0.3", "−0.2", "−0.1", "0", "0.1", "0.2", "0.3"]);
        assert_eq!(labels(2.33, 20.0, 10), ["4", "6", "8", "10", "12", "14", "16", "18", "20"]);
        // Very small and very large: a mantissa and a power of ten, its digits from the step.
        assert_eq!(labels(1e-7, 4e-7, 4), ["1×10⁻⁷", "2×10⁻⁷", "3×10⁻⁷", "4×10⁻⁷"]);
        assert_eq!(labels(1.0e-7, 1.2e-7, 3), ["1.0×10⁻⁷", "1.1×10⁻⁷", "1.2×10⁻⁷"]);
        assert_eq!(labels(0.0, 3e5, 4), ["0", "1×10⁵", "2×10⁵", "3×10⁵"]);
        // No binary rounding shows.
        assert!(labels(0.0, 1.0, 11).iter().all(|l| l.len() <= 3), "{:?}", labels(0.0, 1.0, 11));
    }

    #[test]
    fn a_constant_range_still_gets_an_axis() {
        for c in [0.0, -25.19, 1e-7, 3.0e5] {
            let a = linear(c, c, 8);
            assert!(a.hi > a.lo && a.ticks.len() >= 2, "{c}: {a:?}");
            let l = a.labels();
            let mut unique = l.clone();
            unique.dedup();
            assert_eq!(unique.len(), l.len(), "every tick reads differently: {l:?}");
        }
    }

    #[test]
    fn decades_read_as_numbers_then_powers_of_ten() {
        assert_eq!(decades(0.2, 150.0).into_iter().map(decade_label).collect::<Vec<_>>(), ["1", "10", "100"]);
        assert_eq!(
            decades(1e-7, 2e-3).into_iter().map(decade_label).collect::<Vec<_>>(),
            ["10⁻⁷", "10⁻⁶", "10⁻⁵", "10⁻⁴", "0.001"]
        );
        assert_eq!(decade_label(1e5), "10⁵");
        let few: Vec<String> = log_ticks(0.2, 30.0).into_iter().map(log_label).collect();
        assert_eq!(few, ["0.2", "0.5", "1", "2", "5", "10", "20"]);
        assert_eq!(log_ticks(0.2, 500.0).len(), 3);
        assert!(decades(0.0, 1.0).is_empty());
    }

    #[test]
    fn spaced_values_are_told_apart() {
        let speeds = [2.33, 6.75, 11.17, 15.58, 20.0];
        assert_eq!(spaced_labels(&speeds), ["2.3", "6.8", "11.2", "15.6", "20.0"]);
        assert_eq!(spaced_labels(&[1e-8, 1e-7, 1e-6]), ["1.0×10⁻⁸", "1.0×10⁻⁷", "1.0×10⁻⁶"]);
        let log: Vec<f64> = (0..5).map(|k| 1e-8 * 10f64.powf(k as f64 / 2.0)).collect();
        assert_eq!(spaced_labels(&log), ["1.0×10⁻⁸", "3.2×10⁻⁸", "1.0×10⁻⁷", "3.2×10⁻⁷", "1.0×10⁻⁶"]);
        assert_eq!(spaced_labels(&[5.0]), ["5"]);
    }
}
