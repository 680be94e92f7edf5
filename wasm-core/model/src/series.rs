//! The output series: the one table of a run's columns (name, unit, meaning), and a run's
//! metrics and series packed as one array of f64.

use crate::metrics::{Metrics, METRIC_COUNT};
use serde::{Deserialize, Serialize};

/// The one table of output series: each column's name (the field, the API's and the CSV's
/// name), unit and meaning. It generates [`Series`], [`UNITS`], the column list, the packed
/// form's optional-column bits, pre-allocation and decimation; the run loop says how each is
/// computed.
macro_rules! series_table {
    (
        always { $($r:ident [$ru:literal] $rdoc:literal,)* }
        optional { $($o:ident [$ou:literal] $odoc:literal,)* }
    ) => {
        /// Output series at the output rate. Names are part of the API contract; units in [`UNITS`].
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
        pub struct Series {
            $(#[doc = $rdoc] pub $r: Vec<f64>,)*
            $(
                #[doc = $odoc]
                #[serde(default, skip_serializing_if = "Option::is_none")]
                pub $o: Option<Vec<f64>>,
            )*
        }

        /// Each series' name, unit and meaning, in column order (the optional ones last).
        pub const SERIES: [(&str, &str, &str); [$(stringify!($r),)* $(stringify!($o),)*].len()] =
            [$((stringify!($r), $ru, $rdoc),)* $((stringify!($o), $ou, $odoc),)*];

        /// Unit of each series, in column order (the optional ones last).
        pub const UNITS: [(&str, &str); [$(stringify!($r),)* $(stringify!($o),)*].len()] =
            [$((stringify!($r), $ru),)* $((stringify!($o), $ou),)*];

        /// The optional columns of [`Series`], in [`UNITS`] order, by their bit in a packed run.
        pub(crate) const OPTIONAL_COLUMNS: usize = [$(stringify!($o),)*].len();

        /// The columns every run has (the first of [`UNITS`]).
        pub(crate) const ALWAYS_COLUMNS: usize = [$(stringify!($r),)*].len();

        impl Series {
            /// Columns by name, in [`UNITS`] order (present ones only).
            pub fn columns(&self) -> Vec<(&'static str, &Vec<f64>)> {
                let mut c = vec![$((stringify!($r), &self.$r),)*];
                $(if let Some(v) = &self.$o {
                    c.push((stringify!($o), v));
                })*
                c
            }

            /// Empty series with room for `n` samples in each of `columns`; optional column i
            /// is there if `optional[i]` (in [`UNITS`] order) and it is one of `columns`.
            pub(crate) fn with_capacity(n: usize, columns: Columns, optional: [bool; OPTIONAL_COLUMNS]) -> Series {
                let mut on = optional.into_iter();
                let mut i = 0..;
                let room = |kept: bool| if kept { Vec::with_capacity(n) } else { Vec::new() };
                Series {
                    $($r: room(columns.has(i.next().expect("a column"))),)*
                    $($o: (columns.has(i.next().expect("a column")) & on.next().unwrap_or(false)).then(|| Vec::with_capacity(n)),)*
                }
            }

            /// One sample of the always-present columns (in [`UNITS`] order), each appended
            /// if it is one of `columns`.
            #[inline(always)]
            pub(crate) fn push_sample(&mut self, columns: Columns, sample: [f64; ALWAYS_COLUMNS]) {
                let mut i = 0;
                $(
                    if columns.has(i) {
                        self.$r.push(sample[i]);
                    }
                    i += 1;
                )*
                let _ = i;
            }

            /// Always-present column `i` (in [`UNITS`] order) set to `v`.
            pub(crate) fn set_always(&mut self, i: usize, v: Vec<f64>) {
                let mut k = 0..;
                $(if k.next() == Some(i) {
                    self.$r = v;
                    return;
                })*
                panic!("no always-present column {i}");
            }

            /// Bit i set: optional column i is present.
            fn optional_bits(&self) -> u32 {
                [$(self.$o.is_some(),)*].iter().enumerate().filter(|(_, on)| **on).map(|(i, _)| 1u32 << i).sum()
            }

            /// Series from columns in [`UNITS`] order: the always-present ones, then the
            /// optional ones whose bit is set.
            fn from_columns(bits: u32, mut next: impl FnMut() -> Vec<f64>) -> Series {
                let flags: [bool; OPTIONAL_COLUMNS] = std::array::from_fn(|i| bits & (1 << i) != 0);
                let mut on = flags.into_iter();
                Series {
                    $($r: next(),)*
                    $($o: on.next().unwrap_or(false).then(&mut next),)*
                }
            }

            /// Every column through `f` (decimation).
            pub(crate) fn map(&self, f: impl Fn(&Vec<f64>) -> Vec<f64>) -> Series {
                Series { $($r: f(&self.$r),)* $($o: self.$o.as_ref().map(&f),)* }
            }
        }
    };
}

series_table! {
    always {
        t ["s"] "Time, s.",
        road_front ["m"] "Road height under the front axle (contact-patch average), m.",
        road_rear ["m"] "Road height under the rear axle, m.",
        cabin_acc ["m/s^2"] "Vertical acceleration at the cab point, m/s².",
        pitch_rate ["rad/s"] "Chassis pitch rate ω1, rad/s.",
        pressure_load ["Pa"] "Load pressure p_L = p_A − α·p_B, Pa.",
        p_a ["Pa"] "Piston-side pressure p_A, Pa (gauge).",
        p_b ["Pa"] "Rod-side pressure p_B, Pa (gauge).",
        boom_angle ["deg"] "Boom angle relative to the chassis, deg.",
        cylinder_position ["m"] "Piston position x_cyl, m.",
        valve_cmd ["V"] "Valve command u, V.",
        flow ["m^3/s"] "Valve flow Q, m³/s.",
        pitch ["deg"] "Chassis pitch θ1, deg (for the animated side view).",
        heave ["m"] "CoG heave y_H − y_H(0), m (for the animated side view).",
        tire_force_front ["N"] "Front axle's tire force, vertical (its tires together, pushing only), N; 0 while the axle is airborne.",
        tire_force_rear ["N"] "Rear axle's tire force, vertical (its tires together, pushing only), N; 0 while the axle is airborne.",
    }
    optional {
        filter_cmd ["V"] "ARC: the pressure filter's command, V.",
        pd_active ["0/1"] "ARC: 1 while the PD boom-angle loop is switched on.",
        accumulator_pressure ["Pa"] "PRC: accumulator gas pressure, Pa.",
    }
}

/// A set of output series kept by a run, by their place in [`SERIES`]: every column for the
/// reports, none for batches, a few for a caller that reads only those (the tuner: time, valve
/// command, piston position). Columns not kept are left empty (an optional one absent).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Columns(u32);

impl Columns {
    /// No series (metrics only).
    pub const NONE: Columns = Columns(0);
    /// Every series.
    pub const ALL: Columns = Columns((1 << SERIES.len()) - 1);

    /// The columns named (names of [`SERIES`]), and time (`t`) with them: the samples' count
    /// and times; an unknown name is refused.
    pub fn named(names: &[&str]) -> Result<Columns, String> {
        names.iter().chain(&["t"]).try_fold(Columns::NONE, |c, n| {
            match SERIES.iter().position(|(name, _, _)| name == n) {
                Some(i) => Ok(Columns(c.0 | 1 << i)),
                None => Err(format!("no series named {n:?}")),
            }
        })
    }

    /// Whether column `i` of [`SERIES`] is kept.
    #[inline(always)]
    pub const fn has(self, i: usize) -> bool {
        self.0 & (1 << i) != 0
    }

    /// These columns without the always-present ones.
    pub(crate) const fn optional_only(self) -> Columns {
        Columns(self.0 & !((1 << ALWAYS_COLUMNS) - 1))
    }

    /// Whether any optional column is kept (a mode may still lack it).
    pub(crate) const fn any_optional(self) -> bool {
        self.0 >> ALWAYS_COLUMNS != 0
    }

    /// Whether no column is kept.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// A mode's metrics and series as one flat array of f64, to move a run between WASM
/// instances (the browser's Web Worker and its page) without JSON:
/// `[n_samples, optional-column bits, METRIC_COUNT metrics, then each present column in UNITS order]`.
pub fn pack_run(metrics: &Metrics, series: &Series) -> Vec<f64> {
    let cols = series.columns();
    let n = series.t.len();
    let bits = series.optional_bits();
    let mut out = Vec::with_capacity(2 + METRIC_COUNT + cols.len() * n);
    out.push(n as f64);
    out.push(bits as f64);
    out.extend(metrics.values());
    for (_, c) in cols {
        out.extend_from_slice(c);
    }
    out
}

/// The inverse of [`pack_run`]; None if `data` is not a packed run.
pub fn unpack_run(data: &[f64]) -> Option<(Metrics, Series)> {
    let (&n, rest) = data.split_first()?;
    let (&bits, rest) = rest.split_first()?;
    if n < 0.0 || n.fract() != 0.0 || !(0.0..(1 << OPTIONAL_COLUMNS) as f64).contains(&bits) || bits.fract() != 0.0 {
        return None;
    }
    let (n, bits) = (n as usize, bits as u32);
    let metrics = Metrics::from_values(rest.get(..METRIC_COUNT)?.try_into().ok()?);
    let mut cols = rest[METRIC_COUNT..].chunks_exact(n.max(1));
    let count = UNITS.len() - OPTIONAL_COLUMNS + bits.count_ones() as usize;
    if Some(rest.len() - METRIC_COUNT) != count.checked_mul(n) {
        return None;
    }
    let next = || if n == 0 { Vec::new() } else { cols.next().map(|c| c.to_vec()).unwrap_or_default() };
    let s = Series::from_columns(bits, next);
    Some((metrics, s))
}
