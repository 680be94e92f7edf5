//! Run metrics, including ISO 2631-1 comfort figures with the Wk weighting.

use crate::numerics::lanes::Real;
use serde::{Deserialize, Serialize};

/// One metric's definition: the one table every layer reads (CLI, API, browser, results).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct MetricDef {
    /// Field name in reports, CSV columns and the API.
    pub name: &'static str,
    /// Short label for tables and cards.
    pub label: &'static str,
    /// SI unit of the value.
    pub unit: &'static str,
    /// What it measures.
    pub help: &'static str,
    /// How its sign reads.
    pub sign: &'static str,
    /// Whether a change against no control is reported (`reductions`): computed on
    /// magnitudes, 100·(|x| − |x_none|)/|x_none|, so negative always means smaller.
    pub reduce: bool,
    /// Whether it is compared (tuned, shown on the cards) as its change against no control
    /// (%) rather than its magnitude: the boom's deviations are near zero without control.
    pub relative: bool,
    /// How people read it: the unit shown (`bar`, `m/s²`) and the factor from the SI value.
    pub display_unit: &'static str,
    pub display_scale: f64,
    /// Shown as a card in the browser (and offered in its sweep heatmap).
    pub card: bool,
}

/// An objective the tuner can minimise: a metric's row, and the unit its value is tuned in
/// (`%`, its change against no control on the same scenario, for a relative metric).
#[derive(Clone, Copy, Debug)]
pub struct ObjectiveDef {
    pub metric: &'static MetricDef,
    pub unit: &'static str,
}

impl ObjectiveDef {
    pub fn name(&self) -> &'static str {
        self.metric.name
    }
}

/// As the page and the API list it: name, label, unit, help.
impl Serialize for ObjectiveDef {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut o = s.serialize_struct("ObjectiveDef", 4)?;
        o.serialize_field("name", self.metric.name)?;
        o.serialize_field("label", self.metric.label)?;
        o.serialize_field("unit", self.unit)?;
        o.serialize_field("help", self.metric.help)?;
        o.end()
    }
}

/// The one objective outside the metrics table (a run's report does not carry it): the
/// valve effort, computed from the valve command series.
pub const VALVE_EFFORT: MetricDef = MetricDef {
    name: "valve_cmd_rms",
    label: "Valve command RMS",
    unit: "V",
    help: "RMS of the valve command over the run: the valve's effort and wear.",
    sign: "non-negative",
    reduce: false,
    relative: false,
    display_unit: "V",
    display_scale: 1.0,
    card: false,
};

/// The auto-tuner's objectives when a request names none (and the browser's Auto-tune panel's):
/// the cab's comfort against the valve's effort, the price of control. (Comfort against the
/// load pressure, with only the pressure filter's gains free, do not trade off: lowering one
/// lowers the other, and the front is one point; docs/model.md §19.1.)
pub const DEFAULT_OBJECTIVES: [&str; 2] = ["iso_aw", "valve_cmd_rms"];

/// Every objective the auto-tuner offers (`tune`): each reducible metric of the metrics
/// table, and the valve effort.
pub fn objective_defs() -> Vec<ObjectiveDef> {
    METRICS
        .iter()
        .filter(|m| m.reduce)
        .map(|m| ObjectiveDef { metric: m, unit: if m.relative { "%" } else { m.unit } })
        .chain([ObjectiveDef { metric: &VALVE_EFFORT, unit: VALVE_EFFORT.unit }])
        .collect()
}

/// The one table of metrics: each one's field (its name in reports, CSV columns and the API),
/// label, SI unit, meaning, sign convention, how it is shown and how it is compared. It
/// generates [`Metrics`], [`METRICS`], [`METRIC_COUNT`] and the values in table order; the run
/// loop's [`MetricsAccumulator`] says how each is computed.
macro_rules! metrics_table {
    ($(
        $(#[$attr:meta])*
        $name:ident {
            label: $label:literal,
            unit: $unit:literal,
            display: ($display_unit:literal, $display_scale:expr),
            help: $help:literal,
            sign: $sign:literal,
            card: $card:literal,
            reduce: $reduce:literal,
            relative: $relative:literal,
        }
    )*) => {
        /// Metrics over one run. Names are part of the API contract; [`METRICS`] gives each
        /// one's label, unit, meaning and sign convention.
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
        pub struct Metrics {
            $(
                #[doc = concat!($help, " Unit: ", $unit, ".")]
                $(#[$attr])*
                pub $name: f64,
            )*
        }

        /// Number of metrics.
        pub const METRIC_COUNT: usize = [$(stringify!($name),)*].len();

        /// Every metric, in report and CSV order.
        pub const METRICS: [MetricDef; METRIC_COUNT] = [$(
            MetricDef {
                name: stringify!($name),
                label: $label,
                unit: $unit,
                help: $help,
                sign: $sign,
                reduce: $reduce,
                relative: $relative,
                display_unit: $display_unit,
                display_scale: $display_scale,
                card: $card,
            },
        )*];

        impl Metrics {
            /// The metrics from their values in [`METRICS`] order (the inverse of [`Self::values`]).
            pub fn from_values(v: [f64; METRIC_COUNT]) -> Metrics {
                let mut v = v.into_iter();
                Metrics { $($name: v.next().unwrap_or_default(),)* }
            }

            /// The values in [`METRICS`] order.
            pub fn values(&self) -> [f64; METRIC_COUNT] {
                [$(self.$name,)*]
            }
        }
    };
}

metrics_table! {
    cabin_acc_rms {
        label: "Cab acceleration RMS",
        unit: "m/s^2",
        display: ("m/s²", 1.0),
        help: "Root mean square of the cab point's vertical acceleration over the run, gravity removed.",
        sign: "non-negative",
        card: true,
        reduce: true,
        relative: true,
    }
    cabin_acc_peak_to_peak {
        label: "Cab acceleration peak-to-peak",
        unit: "m/s^2",
        display: ("m/s²", 1.0),
        help: "Largest minus smallest cab vertical acceleration over the run.",
        sign: "non-negative",
        card: true,
        reduce: true,
        relative: true,
    }
    pressure_load_rms {
        label: "Load pressure RMS",
        unit: "Pa",
        display: ("bar", 1e-5),
        help: "RMS of the load pressure p_L = p_A - alpha p_B about its static value at t = 0.",
        sign: "non-negative",
        card: true,
        reduce: true,
        relative: true,
    }
    pressure_load_peak_to_peak {
        label: "Load pressure peak-to-peak",
        unit: "Pa",
        display: ("bar", 1e-5),
        help: "Largest minus smallest load pressure over the run.",
        sign: "non-negative",
        card: false,
        reduce: true,
        relative: true,
    }
    boom_angle_max_dev_deg {
        label: "Boom angle, largest deviation",
        unit: "deg",
        display: ("°", 1.0),
        help: "Largest |boom angle - its static value| relative to the chassis over the run.",
        sign: "non-negative",
        card: true,
        reduce: true,
        relative: false,
    }
    boom_angle_final_dev_deg {
        label: "Boom angle, final deviation",
        unit: "deg",
        display: ("°", 1.0),
        help: "Boom angle at the end minus its static value (the drift the PD loop corrects).",
        sign: "signed: negative means the boom ended lower; its reduction compares magnitudes",
        card: true,
        reduce: true,
        relative: false,
    }
    iso_aw {
        label: "ISO 2631 a_w (Wk)",
        unit: "m/s^2",
        display: ("m/s²", 1.0),
        help: "ISO 2631-1 frequency-weighted (Wk) RMS of the cab's vertical acceleration.",
        sign: "non-negative",
        card: true,
        reduce: true,
        relative: true,
    }
    iso_vdv {
        label: "ISO 2631 VDV",
        unit: "m/s^1.75",
        display: ("m/s^1.75", 1.0),
        help: "ISO 2631-1 vibration dose value, (integral of a_w^4 dt)^(1/4), not divided by the duration.",
        sign: "non-negative",
        card: true,
        reduce: true,
        relative: true,
    }
    iso_mtvv {
        label: "ISO 2631 MTVV",
        unit: "m/s^2",
        display: ("m/s²", 1.0),
        help: "ISO 2631-1 maximum transient vibration value: the largest 1 s running RMS of a_w.",
        sign: "non-negative",
        card: false,
        reduce: true,
        relative: true,
    }
    #[serde(default)]
    airborne_time_front {
        label: "Front axle airborne",
        unit: "s",
        display: ("s", 1.0),
        help: "Time the front tires carried no load: the wheels left the ground (a regime the thesis's bilateral tires could not enter).",
        sign: "non-negative; 0 means the tires stayed on the ground",
        card: false,
        reduce: false,
        relative: true,
    }
    #[serde(default)]
    airborne_time_rear {
        label: "Rear axle airborne",
        unit: "s",
        display: ("s", 1.0),
        help: "Time the rear tires carried no load.",
        sign: "non-negative; 0 means the tires stayed on the ground",
        card: false,
        reduce: false,
        relative: true,
    }
    #[serde(default)]
    tire_force_min_front {
        label: "Front axle, least tire force",
        unit: "N",
        display: ("kN", 1e-3),
        help: "Smallest vertical force of the front axle's tires over the run (static load about 73 kN empty).",
        sign: "non-negative; 0 means lift-off",
        card: false,
        reduce: false,
        relative: true,
    }
    #[serde(default)]
    tire_force_min_rear {
        label: "Rear axle, least tire force",
        unit: "N",
        display: ("kN", 1e-3),
        help: "Smallest vertical force of the rear axle's tires over the run.",
        sign: "non-negative; 0 means lift-off",
        card: false,
        reduce: false,
        relative: true,
    }
}

/// Metric names in [`METRICS`] order (CSV columns, reductions).
pub const METRIC_NAMES: [&str; METRIC_COUNT] = {
    let mut names = [""; METRIC_COUNT];
    let mut i = 0;
    while i < METRIC_COUNT {
        names[i] = METRICS[i].name;
        i += 1;
    }
    names
};

impl Metrics {
    /// Whether any axle left the ground.
    pub fn lifted_off(&self) -> bool {
        self.airborne_time_front > 0.0 || self.airborne_time_rear > 0.0
    }
}

/// One of ISO 2631-1:1997 Annex C's likely reactions to the overall vibration total value a_w
/// (C.2.3, public transport): the range of a_w, m/s², it is given for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ComfortBand {
    pub label: &'static str,
    /// The label in a word or two, for a meter's scale.
    pub short: &'static str,
    /// Lower bound of a_w, m/s² (inclusive).
    pub from: f64,
    /// Upper bound of a_w, m/s² (exclusive); None: no upper bound.
    pub to: Option<f64>,
}

/// Annex C's comfort scale, mildest first. The standard's bands overlap (0.5-0.63, 0.8-1,
/// 1.25-1.6 and 2-2.5 m/s² each belong to two): [`comfort`] names both there.
pub const COMFORT_BANDS: [ComfortBand; 6] = [
    ComfortBand { label: "not uncomfortable", short: "not", from: 0.0, to: Some(0.315) },
    ComfortBand { label: "a little uncomfortable", short: "a little", from: 0.315, to: Some(0.63) },
    ComfortBand { label: "fairly uncomfortable", short: "fairly", from: 0.5, to: Some(1.0) },
    ComfortBand { label: "uncomfortable", short: "uncomf.", from: 0.8, to: Some(1.6) },
    ComfortBand { label: "very uncomfortable", short: "very", from: 1.25, to: Some(2.5) },
    ComfortBand { label: "extremely uncomfortable", short: "extremely", from: 2.0, to: None },
];

/// The likely reaction to a_w (m/s²) on Annex C's scale: one band's label, or "a little to
/// fairly uncomfortable" where two overlap. Empty for a value that is not a finite a_w ≥ 0.
pub fn comfort(a_w: f64) -> String {
    if !(a_w.is_finite() && a_w >= 0.0) {
        return String::new();
    }
    let hit: Vec<&ComfortBand> =
        COMFORT_BANDS.iter().filter(|b| a_w >= b.from && b.to.is_none_or(|to| a_w < to)).collect();
    match hit.as_slice() {
        [one] => one.label.to_string(),
        [a, b, ..] => format!("{} to {}", a.label.trim_end_matches(" uncomfortable"), b.label),
        [] => String::new(),
    }
}

/// The running r.m.s. of the Wk-weighted acceleration over the last `window` seconds (ISO
/// 2631-1's running r.m.s., 1 s for the MTVV) at each sample of `acc` (m/s², sampled every
/// `dt` s), m/s²: the live reading of a vibration meter. Before a whole window has passed,
/// the r.m.s. over the samples so far.
pub fn running_aw(acc: &[f64], dt: f64, window: f64) -> Vec<f64> {
    let mut wk = WkFilter::new(dt);
    let n = ((window / dt).round() as usize).max(1);
    let sq: Vec<f64> = acc.iter().map(|&a| wk.step(a).powi(2)).collect();
    let mut sum = 0.0;
    let mut out = Vec::with_capacity(acc.len());
    for i in 0..sq.len() {
        sum += sq[i];
        if i >= n {
            sum -= sq[i - n];
        }
        out.push((sum.max(0.0) / (i + 1).min(n) as f64).sqrt());
    }
    out
}

/// Percentage change of a metric against a baseline, on magnitudes: 100·(|x| − |base|)/|base|
/// (0 if base is 0), so that a negative change always means a smaller value.
pub fn change_pct(x: f64, base: f64) -> f64 {
    if base == 0.0 {
        0.0
    } else {
        100.0 * (x.abs() - base.abs()) / base.abs()
    }
}

/// A continuous second-order section (b2 s² + b1 s + b0)/(a2 s² + a1 s + a0).
#[derive(Clone, Copy, Debug)]
pub struct Section {
    pub b: [f64; 3],
    pub a: [f64; 3],
    /// Frequency at which the bilinear map is pre-warped, rad/s.
    pub warp: f64,
}

impl Section {
    /// |H(jω)|.
    pub fn magnitude(&self, w: f64) -> f64 {
        let num = (self.b[0] - self.b[2] * w * w, self.b[1] * w);
        let den = (self.a[0] - self.a[2] * w * w, self.a[1] * w);
        ((num.0 * num.0 + num.1 * num.1) / (den.0 * den.0 + den.1 * den.1)).sqrt()
    }
}

/// The four sections of Wk (ISO 2631-1 Annex A): high-pass Hh, low-pass Hl, acceleration-
/// velocity transition Ht, upward step Hs.
pub fn wk_sections() -> [Section; 4] {
    use std::f64::consts::{PI, SQRT_2};
    let w = |f: f64| 2.0 * PI * f;
    let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35));
    let (q4, q5, q6) = (0.63, 0.91, 0.91);
    [
        // Hh = s²/(s² + √2 ω1 s + ω1²)
        Section { b: [0.0, 0.0, 1.0], a: [w1 * w1, SQRT_2 * w1, 1.0], warp: w1 },
        // Hl = ω2²/(s² + √2 ω2 s + ω2²)
        Section { b: [w2 * w2, 0.0, 0.0], a: [w2 * w2, SQRT_2 * w2, 1.0], warp: w2 },
        // Ht = (1 + s/ω3)/(1 + s/(Q4 ω4) + s²/ω4²)
        Section { b: [1.0, 1.0 / w3, 0.0], a: [1.0, 1.0 / (q4 * w4), 1.0 / (w4 * w4)], warp: w4 },
        // Hs = (s² + s ω5/Q5 + ω5²)/(s² + s ω6/Q6 + ω6²)
        Section { b: [w5 * w5, w5 / q5, 1.0], a: [w6 * w6, w6 / q6, 1.0], warp: w6 },
    ]
}

/// |Wk(j2πf)| of the continuous weighting.
pub fn wk_magnitude(f: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * f;
    wk_sections().iter().map(|s| s.magnitude(w)).product()
}

/// A discrete biquad (transposed direct form II).
#[derive(Clone, Copy, Debug)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    s: [f64; 2],
}

impl Biquad {
    /// Bilinear map of a continuous section, pre-warped at its own frequency:
    /// s = c (1 − z⁻¹)/(1 + z⁻¹), c = ω_w / tan(ω_w T/2).
    pub fn from_section(sec: &Section, ts: f64) -> Biquad {
        let c = sec.warp / crate::numerics::math::tan(sec.warp * ts / 2.0);
        let c2 = c * c;
        let [b0, b1, b2] = sec.b;
        let [a0, a1, a2] = sec.a;
        let nb = [b2 * c2 + b1 * c + b0, 2.0 * (b0 - b2 * c2), b2 * c2 - b1 * c + b0];
        let na = [a2 * c2 + a1 * c + a0, 2.0 * (a0 - a2 * c2), a2 * c2 - a1 * c + a0];
        Biquad { b: [nb[0] / na[0], nb[1] / na[0], nb[2] / na[0]], a: [na[1] / na[0], na[2] / na[0]], s: [0.0; 2] }
    }
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let mut s = self.s;
        let y = self.step_state(&mut s, x);
        self.s = s;
        y
    }
    /// One sample through these coefficients with the state `s` kept elsewhere (transposed
    /// direct form II), for one variant or an ensemble's lanes.
    #[inline(always)]
    pub fn step_state<R: Real>(&self, s: &mut [R; 2], x: R) -> R {
        let y = x * self.b[0] + s[0];
        s[0] = x * self.b[1] - y * self.a[0] + s[1];
        s[1] = x * self.b[2] - y * self.a[1];
        y
    }
    /// |H(e^{jωT})|.
    pub fn magnitude(&self, w: f64, ts: f64) -> f64 {
        let z1 = ((w * ts).cos(), -(w * ts).sin());
        let z2 = ((2.0 * w * ts).cos(), -(2.0 * w * ts).sin());
        let n = (self.b[0] + self.b[1] * z1.0 + self.b[2] * z2.0, self.b[1] * z1.1 + self.b[2] * z2.1);
        let d = (1.0 + self.a[0] * z1.0 + self.a[1] * z2.0, self.a[0] * z1.1 + self.a[1] * z2.1);
        ((n.0 * n.0 + n.1 * n.1) / (d.0 * d.0 + d.1 * d.1)).sqrt()
    }
}

/// The Wk weighting as a cascade of biquads at sample time ts (s).
#[derive(Clone, Debug)]
pub struct WkFilter {
    pub stages: [Biquad; 4],
}

impl WkFilter {
    pub fn new(ts: f64) -> WkFilter {
        let s = wk_sections();
        WkFilter { stages: [0, 1, 2, 3].map(|i| Biquad::from_section(&s[i], ts)) }
    }
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        self.stages.iter_mut().fold(x, |v, st| st.step(v))
    }
    pub fn magnitude(&self, f: f64, ts: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * f;
        self.stages.iter().map(|s| s.magnitude(w, ts)).product()
    }
}

/// Accumulates the metrics sample by sample at the plant rate, for one variant (`f64`) or an
/// ensemble's lanes ([`crate::numerics::lanes::Lanes`]) at once: the same operations in every lane, so
/// each lane's metrics are the bits its own run would give.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator<R: Real = f64> {
    ts: f64,
    n: u64,
    acc_sq: R,
    acc_min: R,
    acc_max: R,
    pl0: R,
    pl_sq: R,
    pl_min: R,
    pl_max: R,
    angle0: R,
    angle_dev_max: R,
    angle_last: R,
    /// The Wk weighting's coefficients, and each biquad's state.
    wk: WkFilter,
    wk_state: [[R; 2]; 4],
    aw_sq: R,
    aw_4: R,
    window: Vec<R>,
    window_pos: usize,
    window_sum: R,
    window_filled: usize,
    mtvv: R,
}

impl<R: Real> MetricsAccumulator<R> {
    /// ts: sample time (s); pressure_load0 (Pa) and boom_angle0 (deg): the static values.
    pub fn new(ts: f64, pressure_load0: R, boom_angle0_deg: R) -> Self {
        let len = ((1.0 / ts).round() as usize).max(1);
        let zero = R::splat(0.0);
        MetricsAccumulator {
            ts,
            n: 0,
            acc_sq: zero,
            acc_min: R::splat(f64::INFINITY),
            acc_max: R::splat(f64::NEG_INFINITY),
            pl0: pressure_load0,
            pl_sq: zero,
            pl_min: R::splat(f64::INFINITY),
            pl_max: R::splat(f64::NEG_INFINITY),
            angle0: boom_angle0_deg,
            angle_dev_max: zero,
            angle_last: boom_angle0_deg,
            wk: WkFilter::new(ts),
            wk_state: [[zero; 2]; 4],
            aw_sq: zero,
            aw_4: zero,
            window: vec![zero; len],
            window_pos: 0,
            window_sum: zero,
            window_filled: 0,
            mtvv: zero,
        }
    }

    /// One sample: cab acceleration (m/s²), p_L (Pa), boom angle (deg).
    #[inline(always)]
    pub fn push(&mut self, cabin_acc: R, pressure_load: R, boom_angle_deg: R) {
        self.n += 1;
        self.acc_sq += cabin_acc * cabin_acc;
        self.acc_min = self.acc_min.min(cabin_acc);
        self.acc_max = self.acc_max.max(cabin_acc);
        let dp = pressure_load - self.pl0;
        self.pl_sq += dp * dp;
        self.pl_min = self.pl_min.min(pressure_load);
        self.pl_max = self.pl_max.max(pressure_load);
        let da = boom_angle_deg - self.angle0;
        self.angle_dev_max = self.angle_dev_max.max(da.map(f64::abs));
        self.angle_last = boom_angle_deg;
        // The Wk cascade, each lane's biquad states here.
        let aw = self.wk.stages.iter().zip(self.wk_state.iter_mut()).fold(cabin_acc, |v, (st, s)| st.step_state(s, v));
        let aw2 = aw * aw;
        self.aw_sq += aw2;
        self.aw_4 += aw2 * aw2 * self.ts;
        // 1 s running mean square (ring buffer).
        self.window_sum += aw2 - self.window[self.window_pos];
        self.window[self.window_pos] = aw2;
        self.window_pos = (self.window_pos + 1) % self.window.len();
        self.window_filled = (self.window_filled + 1).min(self.window.len());
        if self.window_filled == self.window.len() {
            self.mtvv = self.mtvv.max((self.window_sum.max(R::splat(0.0)) / self.window.len() as f64).sqrt());
        }
    }

    /// The metrics of lane `l`'s samples; the contact metrics (airborne times, least tire
    /// forces) are left at 0 for the run loop to fill in.
    pub fn finish(&self, l: usize) -> Metrics {
        let n = self.n.max(1) as f64;
        let mtvv = if self.window_filled < self.window.len() {
            // Run shorter than 1 s: the RMS over what there is.
            (self.window_sum.lane(l).max(0.0) / self.window_filled.max(1) as f64).sqrt()
        } else {
            self.mtvv.lane(l)
        };
        Metrics {
            cabin_acc_rms: (self.acc_sq.lane(l) / n).sqrt(),
            cabin_acc_peak_to_peak: self.acc_max.lane(l) - self.acc_min.lane(l),
            pressure_load_rms: (self.pl_sq.lane(l) / n).sqrt(),
            pressure_load_peak_to_peak: self.pl_max.lane(l) - self.pl_min.lane(l),
            boom_angle_max_dev_deg: self.angle_dev_max.lane(l),
            boom_angle_final_dev_deg: self.angle_last.lane(l) - self.angle0.lane(l),
            iso_aw: (self.aw_sq.lane(l) / n).sqrt(),
            iso_vdv: crate::numerics::math::powf(self.aw_4.lane(l), 0.25),
            iso_mtvv: mtvv,
            ..Metrics::default()
        }
    }
}

/// Each reducible metric's change against a baseline, % ([`change_pct`], on magnitudes).
pub fn reductions(m: &Metrics, base: &Metrics) -> std::collections::BTreeMap<String, f64> {
    METRICS
        .iter()
        .zip(m.values().iter().zip(base.values().iter()))
        .filter(|(d, _)| d.reduce)
        .map(|(d, (x, b))| (d.name.to_string(), change_pct(*x, *b)))
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_comfort_scale_names_annex_cs_bands_and_their_overlaps() {
        assert_eq!(comfort(0.2), "not uncomfortable");
        assert_eq!(comfort(0.4), "a little uncomfortable");
        assert_eq!(comfort(0.55), "a little to fairly uncomfortable");
        assert_eq!(comfort(0.7), "fairly uncomfortable");
        assert_eq!(comfort(0.9), "fairly to uncomfortable");
        assert_eq!(comfort(1.0), "uncomfortable");
        assert_eq!(comfort(3.0), "extremely uncomfortable");
        assert_eq!(comfort(f64::NAN), "");
        // Every a_w ≥ 0 falls in one band or two, and the bands climb.
        for i in 0..400 {
            let a = i as f64 * 0.01;
            assert!(!comfort(a).is_empty(), "{a}");
        }
        assert!(COMFORT_BANDS.windows(2).all(|w| w[1].from > w[0].from && w[1].from <= w[0].to.unwrap()));
    }

    #[test]
    fn the_running_aw_of_a_steady_sine_reads_its_weighted_rms() {
        // 4 Hz, where Wk is near 1 (check table: 1.04), amplitude 1: the meter settles at the
        // weighted r.m.s., and its square's mean over the run is the a_w of the whole run.
        let dt = 0.004;
        let acc: Vec<f64> = (0..2500).map(|i| (2.0 * std::f64::consts::PI * 4.0 * i as f64 * dt).sin()).collect();
        let r = running_aw(&acc, dt, 1.0);
        assert_eq!(r.len(), acc.len());
        let want = WkFilter::new(dt).magnitude(4.0, dt) / 2f64.sqrt();
        for &v in &r[1000..] {
            assert!((v / want - 1.0).abs() < 0.03, "{v} vs {want}");
        }
        assert!(r.iter().all(|v| v.is_finite() && *v >= 0.0));
    }

    use super::*;

    const CHECK: [(f64, f64); 9] = [
        (0.5, 0.418),
        (1.0, 0.482),
        (2.0, 0.531),
        (4.0, 0.967),
        (6.3, 1.054),
        (8.0, 1.036),
        (12.5, 0.902),
        (16.0, 0.769),
        (31.5, 0.405),
    ];

    #[test]
    fn wk_continuous_magnitude_matches_check_table_within_1_percent() {
        for (f, expect) in CHECK {
            let m = wk_magnitude(f);
            assert!((m / expect - 1.0).abs() < 0.01, "|Wk({f} Hz)| = {m:.4}, table {expect}");
        }
    }

    #[test]
    fn wk_discrete_filter_at_plant_rate_matches_check_table_within_1_percent() {
        for ts in [0.001, 0.0005, 0.002] {
            let wk = WkFilter::new(ts);
            for (f, expect) in CHECK {
                let m = wk.magnitude(f, ts);
                assert!((m / expect - 1.0).abs() < 0.01, "ts {ts}: |Wk({f} Hz)| = {m:.4}, table {expect}");
            }
        }
    }

    #[test]
    fn wk_filter_time_response_to_a_sine_has_the_weighted_amplitude() {
        let ts = 0.001;
        let mut wk = WkFilter::new(ts);
        let f = 4.0;
        let mut peak: f64 = 0.0;
        for i in 0..20_000 {
            let t = i as f64 * ts;
            let y = wk.step((2.0 * std::f64::consts::PI * f * t).sin());
            if t > 10.0 {
                peak = peak.max(y.abs());
            }
        }
        assert!((peak / 0.967 - 1.0).abs() < 0.01, "peak {peak}");
    }

    #[test]
    fn metrics_of_a_sine_are_its_rms_and_peak_to_peak() {
        let ts = 0.001;
        let mut m = MetricsAccumulator::<f64>::new(ts, 0.0, 0.0);
        for i in 0..10_000 {
            let t = i as f64 * ts;
            let a = 2.0 * (2.0 * std::f64::consts::PI * 2.0 * t).sin();
            m.push(a, 1e5 + a, 0.0);
        }
        let r = m.finish(0);
        assert!((r.cabin_acc_rms - 2.0 / 2f64.sqrt()).abs() < 1e-3);
        assert!((r.cabin_acc_peak_to_peak - 4.0).abs() < 1e-3);
        assert!((r.pressure_load_rms - 1e5).abs() / 1e5 < 1e-3);
        // VDV of a steady sine: (∫ (A_w sin)^4)^(1/4) = A_w (3T/8)^(1/4).
        let aw = 2.0 * wk_magnitude(2.0);
        let vdv = aw * (3.0 * 10.0 / 8.0f64).powf(0.25);
        assert!((r.iso_vdv / vdv - 1.0).abs() < 0.02, "vdv {} vs {vdv}", r.iso_vdv);
        // MTVV: the worst 1 s, here the start (Wk's 0.4 Hz high-pass rings up) or the steady RMS.
        let steady = aw / 2f64.sqrt();
        assert!(r.iso_mtvv >= 0.99 * steady && r.iso_mtvv < 1.1 * steady, "mtvv {} vs {steady}", r.iso_mtvv);
    }

    #[test]
    fn each_lane_of_an_ensemble_accumulator_gives_its_own_runs_bits() {
        use crate::numerics::lanes::Lanes;
        let ts = 0.002;
        let signal = |l: usize, i: usize| {
            let t = i as f64 * ts;
            let f = 1.0 + l as f64;
            ((2.0 * std::f64::consts::PI * f * t).sin() * (1.0 + 0.3 * l as f64), 1e5 + 300.0 * t * f, -0.01 * t * f)
        };
        let mut lanes = MetricsAccumulator::<Lanes<4>>::new(ts, Lanes::splat(1e5), Lanes::splat(0.5));
        let mut alone: Vec<_> = (0..4).map(|_| MetricsAccumulator::<f64>::new(ts, 1e5, 0.5)).collect();
        // 0.6 s (the 1-s window not yet full) and then 3 s.
        for (i, end) in [(0, 300), (300, 1500)] {
            for k in i..end {
                let v: [(f64, f64, f64); 4] = std::array::from_fn(|l| signal(l, k));
                lanes.push(Lanes::from_fn(|l| v[l].0), Lanes::from_fn(|l| v[l].1), Lanes::from_fn(|l| v[l].2));
                for (l, a) in alone.iter_mut().enumerate() {
                    a.push(v[l].0, v[l].1, v[l].2);
                }
            }
            for (l, a) in alone.iter().enumerate() {
                let (x, y) = (lanes.finish(l), a.finish(0));
                let bits = |m: &Metrics| m.values().map(f64::to_bits);
                assert_eq!(bits(&x), bits(&y), "lane {l} after {end} samples");
            }
        }
    }
}
