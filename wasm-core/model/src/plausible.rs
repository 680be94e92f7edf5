//! Plausibility, beside validity: each physical field's plausible range with its source. A
//! value outside it is accepted (the hard rules are [`crate::validate`]'s) but reported as a
//! warning with the report: most often a unit slip (40 for a precharge meant in bar, read as
//! 40 Pa; 130 for a bore in mm, read as 130 m). The ranges are generous, a factor of 3 to 10 around a
//! 15 t loader's values, and hold every default, preset and slider range (tested below).
//!
//! Sources: "sheet Lnn" is line nn of `reference/parameters.md` (the parameter sheet), "review"
//! `reference/physics-review.md`, "EST" an estimate recorded there; otherwise the physical
//! reason is given.

use crate::Scenario;
use serde::{Deserialize, Serialize};

/// One field's plausible range (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Plausible {
    /// Dotted path, as `set` takes it (`prc.precharge`; `vehicle.front_axle[0]` for a point's
    /// coordinate).
    pub path: &'static str,
    pub unit: &'static str,
    pub min: f64,
    pub max: f64,
    /// Exactly 0 is plausible too: the term switched off.
    pub zero_ok: bool,
    /// Where the range comes from.
    pub source: &'static str,
}

const fn p(
    path: &'static str,
    unit: &'static str,
    min: f64,
    max: f64,
    zero_ok: bool,
    source: &'static str,
) -> Plausible {
    Plausible { path, unit, min, max, zero_ok, source }
}

/// Every physical field's plausible range, in the scenario's field order. Fields without one:
/// flags, enums, seeds and counts, the sensor noise amplitudes (0 by default; any level is a
/// test the user means), a custom profile's points (heights are bounded by validity).
pub const PLAUSIBLE: &[Plausible] = &[
    p(
        "vehicle.chassis_mass",
        "kg",
        4000.0,
        30000.0,
        false,
        "sheet L12-13: 15 t machine, m1 12 t EST; a t or g slip lands outside",
    ),
    p(
        "vehicle.chassis_inertia",
        "kg·m²",
        8000.0,
        150000.0,
        false,
        "sheet L16: 25k-45k EST; radius of gyration 0.8-3.5 m at 12 t",
    ),
    p("vehicle.implement_mass", "kg", 800.0, 9000.0, false, "sheet L14: 3 t EST; review tested 2.5-4.5 t"),
    p(
        "vehicle.implement_inertia",
        "kg·m²",
        300.0,
        25000.0,
        false,
        "sheet L17: 2 500 about G (~16 000 about D); review tested 1.5k-4k",
    ),
    p(
        "vehicle.front_axle[0]",
        "m",
        1.5,
        6.0,
        false,
        "sheet L18-19: wheelbase 3.2 m (class 3.0-3.3), x from rear axle B",
    ),
    p("vehicle.front_axle[1]", "m", 0.3, 2.0, false, "sheet L19-20: axle height = 20.5R25 loaded radius ~0.68 m"),
    p("vehicle.rear_axle[0]", "m", -2.0, 2.0, false, "origin of x by convention (scenario.rs header)"),
    p("vehicle.rear_axle[1]", "m", 0.3, 2.0, false, "sheet L19-20: axle height ~0.68 m"),
    p("vehicle.chassis_cog[0]", "m", -1.0, 3.0, false, "sheet L19: H x 0.9 m (rear engine); review tested 0.6-1.2 m"),
    p("vehicle.chassis_cog[1]", "m", 0.4, 2.5, false, "sheet L19: H y 1.2 m"),
    p("vehicle.boom_pivot[0]", "m", 1.0, 5.0, false, "sheet L19: D x 2.7 m, just behind the front axle"),
    p("vehicle.boom_pivot[1]", "m", 0.8, 3.5, false, "sheet L19: D y 2.0 m"),
    p("vehicle.implement_cog[0]", "m", 2.5, 7.0, false, "sheet L19: G x 4.2 m; review tested 3.9-4.6 m"),
    p("vehicle.implement_cog[1]", "m", 0.0, 4.5, false, "sheet L19: G y 1.1 m in carry; higher with the boom raised"),
    p("vehicle.cylinder_chassis_pin[0]", "m", 0.5, 4.5, false, "EST 2.05 m (scenario.rs): below and behind D"),
    p("vehicle.cylinder_chassis_pin[1]", "m", 0.2, 3.0, false, "EST 1.25 m (scenario.rs)"),
    p("vehicle.cylinder_boom_pin[0]", "m", 1.5, 6.0, false, "EST 3.2 m (scenario.rs)"),
    p("vehicle.cylinder_boom_pin[1]", "m", 0.5, 3.5, false, "EST 1.75 m (scenario.rs)"),
    p("vehicle.cab_point[0]", "m", -1.0, 3.5, false, "EST 1.5 m seat; review varied cab x 0.8-2.1 m"),
    p("vehicle.cab_point[1]", "m", 1.0, 4.0, false, "EST 2.5 m seat height (docs use 2.7); machine ~3.4 m tall"),
    p("vehicle.gravity", "m/s²", 9.5, 10.0, false, "Earth 9.78-9.83 m/s²; 32.2 (ft/s²) or 1 (in g) is a slip"),
    p("payload.mass", "kg", 50.0, 8000.0, true, "sheet L15 and slider: 0-4 500 kg; presets 4 500; ~1.8x a full bucket"),
    p("payload.position[0]", "m", 3.0, 8.0, false, "sheet L15: ~1.7 m ahead of the front axle (4.9 m)"),
    p(
        "payload.position[1]",
        "m",
        -0.5,
        5.0,
        false,
        "1.0 m in carry; the bucket ranges from digging below grade to full lift",
    ),
    p("payload.radius_of_gyration", "m", 0.0, 2.0, false, "EST 0.4 m (a heap ~1.4 m wide); 0 = point mass"),
    p(
        "tires.vertical_stiffness",
        "N/m",
        2.0e5,
        5.0e6,
        false,
        "sheet L21: 1 MN/m; review §3: 1.0-1.3 MN/m for a 20.5R25",
    ),
    p(
        "tires.vertical_damping",
        "N·s/m",
        500.0,
        5.0e4,
        true,
        "sheet L22 4 kN·s/m; rolling ~1-3k, stationary ~10k (review)",
    ),
    p("tires.horizontal_stiffness", "N/m", 5.0e4, 5.0e6, false, "sheet L23: 0.6·k_ty; review varied 0.2-1.0·k_ty"),
    p("tires.horizontal_damping", "N·s/m", 200.0, 5.0e4, true, "sheet L23 3 kN·s/m; review tested 2.4-6 kN·s/m"),
    p(
        "tires.free_radius",
        "m",
        0.3,
        1.5,
        false,
        "sheet L20: loaded r ~0.68; 20.5R25 OD 1.547 m gives free r 0.77 (review)",
    ),
    p("tires.contact_length", "m", 0.0, 1.0, false, "EST 0.3 m patch of a 20.5R25; 0 = point contact"),
    p("cylinder.bore", "m", 0.05, 0.4, false, "sheet L36: 130 mm EST; review tested 115-145 mm"),
    p("cylinder.rod", "m", 0.03, 0.3, false, "sheet L36: 80 mm EST; must also stay < bore (validate.rs)"),
    p("cylinder.stroke", "m", 0.2, 2.0, false, "sheet L36: 750 mm EST"),
    p("cylinder.retracted_length", "m", 0.4, 3.0, false, "EST 1.05 m pin to pin (~stroke + 0.3 m)"),
    p(
        "cylinder.dead_volume_piston",
        "m³",
        1.0e-4,
        2.0e-2,
        false,
        "sheet L38: 2 L per cylinder; 0.1-20 L; a L or cm³ slip lands outside",
    ),
    p("cylinder.dead_volume_rod", "m³", 1.0e-4, 2.0e-2, false, "sheet L38: 1.2 L per cylinder"),
    p(
        "cylinder.bulk_modulus",
        "Pa",
        1.0e8,
        2.5e9,
        false,
        "sheet L39: 1 GPa (oil 1.4 GPa); review 0.7-1.4; MPa/bar/GPa slip out",
    ),
    p("cylinder.piston_mass", "kg", 5.0, 300.0, true, "sheet L40 50 kg (an Ø80 rod ~1 m of steel ≈ 40 kg)"),
    p(
        "cylinder.viscous_friction",
        "N·s/m",
        500.0,
        2.0e5,
        true,
        "sheet L41 1.5e4 EST; a kN·s/m slip (15) lands outside",
    ),
    p(
        "cylinder.coulomb_friction",
        "N",
        10.0,
        2.0e4,
        true,
        "EST 500 N, ~0.15 % of the 330 kN full force; seals 0.1-3 %",
    ),
    p("cylinder.coulomb_velocity", "m/s", 1.0e-4, 0.05, false, "EST 5 mm/s tanh scale; an mm/s slip (5) lands outside"),
    p(
        "cylinder.leakage",
        "m³/(s·Pa)",
        1.0e-15,
        1.0e-11,
        true,
        "sheet L42 2e-13 (0.05 L/min at 40 bar); per-bar 2e-8 is out",
    ),
    p(
        "cylinder.relief_pressure",
        "Pa",
        5.0e6,
        5.0e7,
        false,
        "sheet L43: 250 bar; mobile hydraulics 160-350 bar; bar/MPa/psi slip out",
    ),
    p(
        "cylinder.cavitation_pressure",
        "Pa",
        -1.0e5,
        -2.0e4,
        false,
        "gauge; 0-0.8 bar abs (default 0.1 bar abs); -0.9 (bar) is out",
    ),
    p(
        "cylinder.rod_pressure_static",
        "Pa",
        1.0e4,
        5.0e6,
        true,
        "EST 5 bar trapped/tank back-pressure; a bar slip (5) is out",
    ),
    p(
        "valve.flow_gain",
        "m³/(s·V)",
        3.0e-5,
        3.0e-3,
        false,
        "sheet L44,L50: Q_max/10 V = 200 L/min; 18-1800 L/min; L/min slip out",
    ),
    p(
        "valve.natural_frequency",
        "rad/s",
        12.0,
        630.0,
        false,
        "sheet L51: 2π·7; slider 2-40 Hz; valves alone 35-80 Hz; 7 (Hz) is out",
    ),
    p("valve.damping_ratio", "-", 0.1, 2.0, false, "sheet L52: 0.7 EST; dimensionless (a % slip is already invalid)"),
    p("valve.command_limit", "V", 1.0, 30.0, false, "thesis ±10 V (sheet L49); an mV slip lands outside"),
    p(
        "prc.gas_volume",
        "m³",
        3.0e-4,
        4.0e-2,
        false,
        "sheet L58: 4 L EST; review tested 2-8 L; a L or cm³ slip lands outside",
    ),
    p("prc.precharge", "Pa", 5.0e5, 2.5e7, false, "sheet L59: 28 bar; accumulators 5-250 bar in mobile hydraulics"),
    p(
        "prc.polytropic_exponent",
        "-",
        1.0,
        1.67,
        false,
        "sheet L60: 1.35; isothermal 1.0 to adiabatic N2 1.4 (+real gas)",
    ),
    p(
        "prc.orifice_diameter",
        "m",
        5.0e-4,
        3.0e-2,
        false,
        "sheet L61: Ø6 mm EST; review tested 4-9 mm; an mm slip (6) is out",
    ),
    p("prc.discharge_coefficient", "-", 0.3, 1.0, false, "sheet L61: 0.65; sharp-edged orifices 0.6-0.8"),
    p(
        "prc.laminar_pressure",
        "Pa",
        1.0e3,
        2.0e6,
        false,
        "EST 1 bar laminar/turbulent blend; a bar slip (1) lands outside",
    ),
    p(
        "prc.oil_density",
        "kg/m³",
        700.0,
        1300.0,
        false,
        "mineral oil 850-900, water-glycol ~1050 kg/m³; a kg/L slip is out",
    ),
    p(
        "arc.sample_time",
        "s",
        1.0e-4,
        0.02,
        false,
        "EST 2 ms (500 Hz); controllers 50 Hz-10 kHz; an ms slip (2) is out",
    ),
    p(
        "arc.filter_gain",
        "V·s/Pa",
        3.0e-10,
        1.0e-4,
        false,
        "tuned 1.48e-7; slider 3.2e-10-1e-5; V·s/bar (1.5e-2) is out",
    ),
    p("arc.filter_tau", "s", 1.0e-4, 3.0, false, "1 ms = T_s/2; slider 1 ms-1 s; variants up to 0.49 s"),
    p("arc.lowering_gain", "-", 0.0, 5.0, false, "default 1; slider 0-2"),
    p("arc.raising_gain", "-", 0.0, 5.0, false, "default 1; slider 0-2; presets 0.95-1.07, review 0.25"),
    p("arc.kp", "V/rad", 0.0, 1000.0, false, "tuned 53.6; slider 0-500; variants up to 356"),
    p("arc.kd", "V·s/rad", 0.0, 200.0, false, "tuned 7.386; slider 0-50; auto-tuned 28.1"),
    p("arc.derivative_tau", "s", 5.0e-4, 1.0, false, "20 ms; an ms slip (20) lands outside"),
    p("arc.period", "s", 0.0, 10.0, false, "short T 0.1 s (thesis §5.3); slider 0-3 s; variants up to 2.33 s"),
    p("arc.threshold", "V", 0.0, 20.0, false, "tuned 0.371 V; slider 0-10 V; command saturates at ±10 V"),
    p("arc.setpoint_deg", "deg", -70.0, 70.0, false, "None = start angle (~-31° in carry); degrees; validity ±90"),
    p("road.speed", "m/s", 0.1, 12.0, false, "sheet L24-25: 7/13 km/h; slider 2-20 km/h; class top speed ~40 km/h EST"),
    p("road.front.height", "m", -0.3, 0.3, false, "0.025 m bump (sheet L67); slider 0-0.25; severe preset 0.10"),
    p("road.front.length", "m", 0.1, 20.0, false, "sheet L67: 0.9 m; slider 0.3-3 m; an mm/cm slip lands outside"),
    p("road.front.position", "m", 0.0, 500.0, false, "2 m run-up; also keep < speed·duration; an mm slip is out"),
    p("road.front.n_min", "cycles/m", 0.005, 2.0, false, "sheet L70: 0.05; the ISO 8608 band starts at 0.011 cycles/m"),
    p(
        "road.front.n_max",
        "cycles/m",
        0.5,
        50.0,
        false,
        "sheet L70: 10 (ISO 8608 band goes to 2.83); must exceed n_min",
    ),
    p("road.front.fade_in", "m", 0.0, 100.0, false, "2 m fade from flat"),
    p("road.rear.height", "m", -0.3, 0.3, false, "as road.front.height"),
    p("road.rear.length", "m", 0.1, 20.0, false, "as road.front.length"),
    p("road.rear.position", "m", 0.0, 500.0, false, "as road.front.position"),
    p("road.rear.n_min", "cycles/m", 0.005, 2.0, false, "as road.front.n_min"),
    p("road.rear.n_max", "cycles/m", 0.5, 50.0, false, "as road.front.n_max"),
    p("road.rear.fade_in", "m", 0.0, 100.0, false, "as road.front.fade_in"),
    p("sim.duration", "s", 0.1, 600.0, false, "10 s; driveway 20 s; 600 s validity cap; tests go down to 0.1 s"),
    p("sim.dt", "s", 1.0e-5, 2.0e-3, false, "2 ms = validity max (RK3 stability); tests use 0.125-0.5 ms"),
    p("sim.output_dt", "s", 1.0e-4, 0.1, false, "4 ms (250 Hz), a multiple of dt; an ms slip (4) lands outside"),
];

/// A value outside its plausible range: accepted, and said.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    /// The field's dotted path.
    pub path: String,
    /// The plausible range and its source, in words.
    pub rule: String,
    /// The value given, SI.
    pub value: f64,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} = {}: {}", self.path, number(self.value), self.rule)
    }
}

/// A number as a person reads it: plain from 0.001 to 99 999, else `2.8e6`.
fn number(v: f64) -> String {
    if v == 0.0 || (1e-3..1e5).contains(&v.abs()) {
        format!("{}", (v * 1e9).round() / 1e9)
    } else {
        format!("{v:e}")
    }
}

/// The JSON pointer of a dotted path with indices (`vehicle.front_axle[0]` → `/vehicle/front_axle/0`).
fn pointer(path: &str) -> String {
    path.split('.').fold(String::new(), |mut out, part| {
        match part.split_once('[') {
            Some((name, index)) => {
                out += &format!("/{name}/{}", index.trim_end_matches(']'));
            }
            None => out += &format!("/{part}"),
        }
        out
    })
}

/// The scenario's implausible values, in the table's order (none for every preset).
pub fn warnings(s: &Scenario) -> Vec<Warning> {
    let Ok(json) = serde_json::to_value(s) else { return Vec::new() };
    PLAUSIBLE
        .iter()
        .filter_map(|r| {
            let v = json.pointer(&pointer(r.path))?.as_f64()?;
            let fine = (r.min..=r.max).contains(&v) || (r.zero_ok && v == 0.0);
            (!fine).then(|| Warning {
                path: r.path.to_string(),
                rule: format!(
                    "outside the plausible range {} to {} {}{} ({}); is the unit {}?",
                    number(r.min),
                    number(r.max),
                    r.unit,
                    if r.zero_ok { ", or 0" } else { "" },
                    r.source,
                    r.unit
                ),
                value: v,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_and_default_is_plausible_and_every_path_is_a_field() {
        let mut paths_seen = std::collections::BTreeSet::new();
        // The presets, and one with the optional boom set-point given.
        let mut with_setpoint = crate::presets::case1();
        with_setpoint.arc.setpoint_deg = Some(-31.0);
        // And each preset with its own rear profile (the front's, given explicitly).
        let with_rear = crate::presets::PRESETS.iter().map(|p| {
            let mut s = (p.build)();
            s.road.rear = Some(s.road.front.clone());
            ("with its rear profile", s)
        });
        let all = crate::presets::PRESETS
            .iter()
            .map(|p| (p.name, (p.build)()))
            .chain([("setpoint", with_setpoint)])
            .chain(with_rear);
        for (name, s) in all {
            assert_eq!(warnings(&s), Vec::new(), "{name}");
            let json = serde_json::to_value(&s).unwrap();
            for r in PLAUSIBLE {
                if json.pointer(&pointer(r.path)).is_some_and(|v| v.is_number()) {
                    paths_seen.insert(r.path);
                }
            }
        }
        assert!(warnings(&Scenario::default()).is_empty());
        for r in PLAUSIBLE {
            assert!(r.min < r.max, "{}", r.path);
            assert!(paths_seen.contains(r.path), "{} is no numeric field of any preset", r.path);
            assert!(!r.source.is_empty() && r.source.len() < 120, "{}", r.path);
        }
    }

    #[test]
    fn every_slider_range_is_plausible() {
        for t in crate::tunables::TUNABLES {
            let Some(r) = PLAUSIBLE.iter().find(|r| r.path == t.path) else { continue };
            for shown in [t.min, t.max] {
                let si = shown / t.scale;
                let ok = (r.min * (1.0 - 1e-9)..=r.max * (1.0 + 1e-9)).contains(&si) || (r.zero_ok && si == 0.0);
                assert!(ok, "{}: the slider's {shown} {} ({si} SI) is outside {}..{}", t.path, t.unit, r.min, r.max);
            }
        }
    }

    #[test]
    fn a_precharge_given_in_bar_is_warned_about_and_a_plausible_one_is_not() {
        let mut s = crate::presets::case1();
        s.prc.precharge = 40.0;
        let w = warnings(&s);
        assert_eq!(w.len(), 1, "{w:?}");
        assert_eq!((w[0].path.as_str(), w[0].value), ("prc.precharge", 40.0));
        assert!(w[0].rule.contains("Pa") && w[0].rule.contains("sheet L59"), "{}", w[0].rule);
        s.prc.precharge = 35e5;
        assert!(warnings(&s).is_empty());
        // A point's coordinate, an exact 0 where the term may be off, a payload in tonnes.
        let mut s = crate::presets::case1();
        s.vehicle.front_axle[0] = 3200.0;
        s.tires.vertical_damping = 0.0;
        s.payload.mass = 4.5;
        let paths: Vec<String> = warnings(&s).into_iter().map(|w| w.path).collect();
        assert_eq!(paths, ["vehicle.front_axle[0]", "payload.mass"]);
    }
}
