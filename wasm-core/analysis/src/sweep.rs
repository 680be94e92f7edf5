//! A batch's variants: explicit lists of dotted-path overrides, or the full factorial of a
//! sweep's axes (values or ranges, linear or logarithmic). The server's `POST /api/batches`
//! and the Python package's batch and Ray specs expand them here, so they give the same
//! variants in the same order (log ranges through libm, [`ridelab_model::numerics::math`]: the same values on
//! every platform).

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// Values of one swept path: a list, or a range of `steps` evenly spaced values.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepAxis {
    /// Dotted path, e.g. `arc.filter_gain`.
    pub path: String,
    #[serde(default)]
    pub values: Option<Vec<Value>>,
    #[serde(default)]
    pub range: Option<SweepRange>,
}

#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepRange {
    pub start: f64,
    pub stop: f64,
    /// Number of values, ≥ 2 (start and stop included).
    pub steps: usize,
    /// Space the values logarithmically (start, stop > 0).
    #[serde(default)]
    pub log: bool,
}

/// Why a batch's variants could not be built (converted to a 422 at the API's edge).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{path}: {rule}")]
    Field { path: String, rule: String },
    #[error("{what} variants exceed this server's limit of {max}")]
    TooMany { path: &'static str, what: String, max: usize },
}

impl SweepError {
    fn field(path: impl Into<String>, rule: impl Into<String>) -> SweepError {
        SweepError::Field { path: path.into(), rule: rule.into() }
    }
}

/// A range's values: `steps` evenly spaced from `start` to `stop` (both included), linearly or
/// on a log axis (through libm, the same values on every platform). Errors name the range's
/// field (`steps`, or "" for the range itself) and the rule.
pub fn range_values(r: &SweepRange) -> Result<Vec<f64>, (&'static str, &'static str)> {
    if r.steps < 2 {
        return Err(("steps", "must be >= 2"));
    }
    if !r.start.is_finite() || !r.stop.is_finite() {
        return Err(("", "start and stop must be finite"));
    }
    if r.start == r.stop {
        return Err(("", "start and stop must differ (the range would repeat one value)"));
    }
    if r.log && (r.start <= 0.0 || r.stop <= 0.0) {
        return Err(("", "a log range needs start and stop > 0"));
    }
    use ridelab_model::numerics::math::{exp, ln};
    Ok((0..r.steps)
        .map(|k| {
            let f = k as f64 / (r.steps - 1) as f64;
            if k == 0 {
                r.start
            } else if k + 1 == r.steps {
                r.stop
            } else if r.log {
                exp(ln(r.start) + f * ln(r.stop / r.start))
            } else {
                r.start + f * (r.stop - r.start)
            }
        })
        .collect())
}

fn axis_values(i: usize, a: &SweepAxis) -> Result<Vec<Value>, SweepError> {
    let at = |f: &str| format!("sweep[{i}].{f}");
    match (&a.values, &a.range) {
        (Some(v), None) if !v.is_empty() => Ok(v.clone()),
        (Some(_), None) => Err(SweepError::field(at("values"), "must not be empty")),
        (None, Some(r)) => match range_values(r) {
            Ok(v) => Ok(v.into_iter().map(|v| json!(v)).collect()),
            Err(("", rule)) => Err(SweepError::field(at("range"), rule)),
            Err((field, rule)) => Err(SweepError::field(at(&format!("range.{field}")), rule)),
        },
        _ => Err(SweepError::field(format!("sweep[{i}]"), "give exactly one of `values` or `range`")),
    }
}

/// One variant's overrides: dotted path → value.
pub type Overrides = BTreeMap<String, Value>;

/// A batch's variants as override maps, and the swept (or overridden) paths as columns:
/// explicit `variants`, or the full factorial of `sweep`'s axes (its size checked, with
/// checked arithmetic, before anything is expanded), or one variant with no overrides.
/// At most `max` variants.
pub fn expand(
    variants: Option<Vec<Overrides>>,
    sweep: Option<Vec<SweepAxis>>,
    max: usize,
) -> Result<(Vec<String>, Vec<Overrides>), SweepError> {
    Ok(match (variants, sweep) {
        (Some(_), Some(_)) => return Err(SweepError::field("", "give `variants` or `sweep`, not both")),
        (Some(v), None) => {
            if v.len() > max {
                return Err(SweepError::TooMany { path: "variants", what: v.len().to_string(), max });
            }
            let mut cols: Vec<String> = v.iter().flat_map(|m| m.keys().cloned()).collect();
            cols.sort();
            cols.dedup();
            (cols, v)
        }
        (None, Some(axes)) => {
            if axes.is_empty() {
                return Err(SweepError::field("sweep", "needs at least one axis"));
            }
            // The full factorial's size is checked, with checked arithmetic, before any axis
            // is expanded: a huge `steps` must cost nothing but its 422.
            let count = axes
                .iter()
                .map(|a| match (&a.values, &a.range) {
                    (Some(v), None) => v.len(),
                    (None, Some(r)) => r.steps,
                    _ => 1,
                })
                .try_fold(1usize, |acc, n| acc.checked_mul(n));
            if count.is_none_or(|c| c > max) {
                let what = count.map_or_else(|| "more than 2^64".to_string(), |c| c.to_string());
                return Err(SweepError::TooMany { path: "sweep", what, max });
            }
            let mut values = Vec::new();
            for (i, a) in axes.iter().enumerate() {
                values.push(axis_values(i, a)?);
            }
            let mut list = vec![BTreeMap::new()];
            for (a, vals) in axes.iter().zip(&values) {
                let mut next = Vec::with_capacity(list.len() * vals.len());
                for prev in &list {
                    for v in vals {
                        let mut m: BTreeMap<String, Value> = prev.clone();
                        m.insert(a.path.clone(), v.clone());
                        next.push(m);
                    }
                }
                list = next;
            }
            (axes.iter().map(|a| a.path.clone()).collect(), list)
        }
        (None, None) => (Vec::new(), vec![BTreeMap::new()]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(path: &str, values: Option<Vec<Value>>, range: Option<SweepRange>) -> SweepAxis {
        SweepAxis { path: path.into(), values, range }
    }

    #[test]
    fn a_sweep_expands_to_its_full_factorial_in_axis_order() {
        let log = SweepRange { start: 1e-8, stop: 1e-6, steps: 3, log: true };
        let axes = vec![
            axis("arc.filter_gain", None, Some(log)),
            axis("arc.period", Some(vec![json!(0.1), json!(1.0)]), None),
        ];
        let (cols, list) = expand(None, Some(axes), 100).unwrap();
        assert_eq!(cols, ["arc.filter_gain", "arc.period"]);
        assert_eq!(list.len(), 6);
        // The last axis varies fastest; the log range keeps its ends exact, its middle geometric.
        assert_eq!(list[0]["arc.filter_gain"], json!(1e-8));
        assert_eq!(list[1]["arc.period"], json!(1.0));
        let mid = list[2]["arc.filter_gain"].as_f64().unwrap();
        approx::assert_relative_eq!(mid, 1e-7, max_relative = 1e-12);
        assert_eq!(list[5]["arc.filter_gain"], json!(1e-6));
        // Explicit variants: their paths are the columns; none at all is one plain variant.
        let v = vec![BTreeMap::from([("road.speed".to_string(), json!(2.0))]), BTreeMap::new()];
        assert_eq!(expand(Some(v), None, 100).unwrap().0, ["road.speed"]);
        assert_eq!(expand(None, None, 100).unwrap().1, vec![BTreeMap::new()]);
    }

    #[test]
    fn a_sweep_too_large_is_refused_before_it_is_expanded() {
        let huge = |steps| axis("arc.kp", None, Some(SweepRange { start: 0.0, stop: 1.0, steps, log: false }));
        let e = expand(None, Some(vec![huge(usize::MAX), huge(usize::MAX)]), 20_000).unwrap_err();
        assert!(matches!(&e, SweepError::TooMany { what, .. } if what == "more than 2^64"), "{e}");
        assert!(matches!(expand(None, Some(vec![huge(1)]), 10).unwrap_err(), SweepError::Field { .. }));
        assert!(matches!(expand(Some(vec![]), Some(vec![]), 10).unwrap_err(), SweepError::Field { .. }));
    }

    #[test]
    fn a_range_is_refused_by_the_field_and_rule_that_it_breaks() {
        let r = |start, stop, steps, log| range_values(&SweepRange { start, stop, steps, log });
        assert_eq!(r(2.0, 8.0, 4, false).unwrap(), [2.0, 4.0, 6.0, 8.0]);
        assert_eq!(r(0.0, 1.0, 1, false).unwrap_err().0, "steps");
        assert!(r(3.0, 3.0, 8, false).unwrap_err().1.contains("differ"));
        assert!(r(0.0, 1.0, 8, true).unwrap_err().1.contains("log range"));
        assert!(r(f64::NAN, 1.0, 8, false).unwrap_err().1.contains("finite"));
        let e = expand(
            None,
            Some(vec![axis("arc.kp", None, Some(SweepRange { start: 1.0, stop: 1.0, steps: 3, log: false }))]),
            10,
        );
        assert!(matches!(e.unwrap_err(), SweepError::Field { path, .. } if path == "sweep[0].range"));
    }
}

/// The pressure loop's gain margin ([`crate::design::gain_margin`], dB) of each variant of a
/// full factorial over `axes` (dotted path, SI values; the first axis varies slowest, as
/// [`expand`] orders them) laid over `base`: None where the loop has no stability limit or the
/// variant is no valid scenario. What marks a sweep's variants that are past the stability
/// limit (below 0 dB) or near it (below the presets' 6 dB).
pub fn gain_margins(base: &ridelab_model::Scenario, axes: &[(String, Vec<f64>)]) -> Vec<Option<f64>> {
    let variants = ridelab_model::validate::VariantBase::new(base);
    let mut list: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for (path, values) in axes {
        list = list
            .iter()
            .flat_map(|prev| {
                values.iter().map(move |v| {
                    let mut o = prev.clone();
                    o.push((path.clone(), serde_json::to_string(v).unwrap_or_default()));
                    o
                })
            })
            .collect();
    }
    list.iter()
        .map(|o| {
            let s = variants.apply(o).ok()?;
            crate::design::gain_margin(&s).ok().flatten().map(|g| g.margin_db)
        })
        .collect()
}

#[cfg(test)]
mod margin_tests {
    use super::*;

    #[test]
    fn a_filter_gain_sweep_crosses_the_stability_limit_where_the_margin_says() {
        let base = ridelab_model::presets::case1();
        let limit = crate::design::gain_margin(&base).unwrap().unwrap().critical_gain;
        let gains = vec![0.25 * limit, 0.75 * limit, 1.5 * limit];
        let m = gain_margins(&base, &[("arc.filter_gain".into(), gains)]);
        let db: Vec<f64> = m.iter().map(|v| v.unwrap()).collect();
        // 20·log10(limit / K_f): +12.0, +2.5, −3.5 dB.
        for (got, want) in db.iter().zip([12.041, 2.499, -3.522]) {
            assert!((got - want).abs() < 0.01, "{db:?}");
        }
        // Two axes: the first varies slowest; an invalid variant has none.
        let m = gain_margins(
            &base,
            &[("arc.filter_gain".into(), vec![0.5 * limit, 2.0 * limit]), ("arc.filter_tau".into(), vec![1e-3, -1.0])],
        );
        assert_eq!(m.len(), 4);
        assert!(m[0].unwrap() > 5.9 && m[1].is_none() && m[2].unwrap() < -5.9 && m[3].is_none(), "{m:?}");
    }
}
