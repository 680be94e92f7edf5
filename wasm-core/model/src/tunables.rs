//! The tunable parameters: the one table the browser builds its sliders and sweep selectors
//! from and the API lists (`GET /api/schema/tunables`). Each range lies inside what the
//! validator accepts (tested), so a slider can never produce an invalid scenario.

use serde::Serialize;

/// Which panel a tunable belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    Scenario,
    Arc,
}

/// One tunable parameter. Shown value = stored (SI) value × `scale`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TunableDef {
    /// Dotted path into the scenario (as `set` and `--set` take it).
    pub path: &'static str,
    pub label: &'static str,
    pub group: Group,
    /// Unit of the shown value.
    pub unit: &'static str,
    /// Shown value per stored SI value (3.6 for m/s shown in km/h).
    pub scale: f64,
    /// Range of the shown value.
    pub min: f64,
    pub max: f64,
    /// A logarithmic slider (`step` then in decades).
    pub log: bool,
    /// Slider step, in shown units (decades when `log`).
    pub step: f64,
    /// Digits shown after the point.
    pub digits: u8,
    /// Only for a front road of this kind (`bump`, `iso8608`).
    pub when: Option<&'static str>,
    /// The auto-tuner may free it: ARC's gains, and the valve's bandwidth as a what-if.
    pub tune: bool,
}

const fn t(path: &'static str, label: &'static str, group: Group, unit: &'static str) -> TunableDef {
    TunableDef {
        path,
        label,
        group,
        unit,
        scale: 1.0,
        min: 0.0,
        max: 1.0,
        log: false,
        step: 0.01,
        digits: 2,
        when: None,
        tune: matches!(group, Group::Arc),
    }
}

/// The pressure filter's gains: what the low-margin warning names and the auto-tuner frees
/// by default (the PD loop's are offered beside them).
pub const FILTER_GAINS: [&str; 4] = ["arc.filter_gain", "arc.filter_tau", "arc.lowering_gain", "arc.raising_gain"];

/// Every tunable, in panel order.
pub const TUNABLES: [TunableDef; 14] = [
    TunableDef {
        scale: 3.6,
        min: 2.0,
        max: 20.0,
        step: 0.1,
        digits: 1,
        ..t("road.speed", "Travel speed", Group::Scenario, "km/h")
    },
    TunableDef {
        min: 0.0,
        max: 0.25,
        step: 0.005,
        digits: 3,
        when: Some("bump"),
        ..t("road.front.height", "Bump height", Group::Scenario, "m")
    },
    TunableDef {
        min: 0.3,
        max: 3.0,
        step: 0.05,
        digits: 2,
        when: Some("bump"),
        ..t("road.front.length", "Bump length", Group::Scenario, "m")
    },
    TunableDef {
        min: 1.0,
        max: 50.0,
        step: 1.0,
        digits: 0,
        when: Some("iso8608"),
        ..t("road.front.seed", "Road seed", Group::Scenario, "")
    },
    TunableDef { min: 0.0, max: 4500.0, step: 50.0, digits: 0, ..t("payload.mass", "Payload", Group::Scenario, "kg") },
    TunableDef {
        scale: 1.0 / (2.0 * std::f64::consts::PI),
        min: 2.0,
        max: 40.0,
        step: 0.5,
        digits: 1,
        tune: true,
        ..t("valve.natural_frequency", "Valve ω_n", Group::Scenario, "Hz")
    },
    TunableDef {
        min: 3.162_277_660_168_379_4e-10,
        max: 1e-5,
        log: true,
        step: 0.01,
        digits: 3,
        ..t("arc.filter_gain", "Filter gain K_f", Group::Arc, "V·s/Pa")
    },
    TunableDef {
        min: 1e-3,
        max: 1.0,
        log: true,
        step: 0.01,
        digits: 4,
        ..t("arc.filter_tau", "Filter τ", Group::Arc, "s")
    },
    TunableDef { min: 0.0, max: 2.0, ..t("arc.lowering_gain", "Lowering gain", Group::Arc, "–") },
    TunableDef { min: 0.0, max: 2.0, ..t("arc.raising_gain", "Raising gain", Group::Arc, "–") },
    TunableDef { min: 0.0, max: 500.0, step: 1.0, digits: 0, ..t("arc.kp", "PD Kp", Group::Arc, "V/rad") },
    TunableDef { min: 0.0, max: 50.0, step: 0.1, digits: 1, ..t("arc.kd", "PD Kd", Group::Arc, "V·s/rad") },
    TunableDef { min: 0.0, max: 3.0, ..t("arc.period", "Gate period T", Group::Arc, "s") },
    TunableDef {
        min: 0.0,
        max: 10.0,
        step: 0.005,
        digits: 3,
        ..t("arc.threshold", "Gate threshold X", Group::Arc, "V")
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tunable_range_is_inside_what_the_validator_accepts() {
        for d in TUNABLES {
            let base = match d.when {
                Some("iso8608") => crate::presets::driveway(),
                _ => crate::presets::case1(),
            };
            assert!(d.min < d.max && d.scale > 0.0 && d.step > 0.0, "{}", d.path);
            for shown in [d.min, d.max, 0.5 * (d.min + d.max)] {
                let si = shown / d.scale;
                let value = if d.path.ends_with("seed") { format!("{}", si.round()) } else { format!("{si:e}") };
                let r = crate::apply_overrides(&base, &[(d.path.to_string(), value.clone())]);
                assert!(r.is_ok(), "{} = {value}: {:?}", d.path, r.err());
            }
        }
        let paths: Vec<&str> = TUNABLES.iter().map(|d| d.path).collect();
        let mut unique = paths.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(paths.len(), unique.len());
    }
}
