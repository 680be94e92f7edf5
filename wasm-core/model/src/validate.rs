//! Scenario validation and parsing: every error at once, each with its field path and rule.

use crate::scenario::{Profile, Scenario};
use serde::Serialize;
use std::fmt;

/// One failing field.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldError {
    /// Dotted path into the scenario, e.g. `vehicle.chassis_mass`.
    pub path: String,
    /// The rule that failed, in words, e.g. `must be > 0`.
    pub rule: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.rule)
    }
}

/// Why a scenario was refused: all failing fields.
#[derive(Clone, Debug, PartialEq, Serialize, thiserror::Error)]
#[error("invalid scenario: {}", .errors.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
pub struct ScenarioError {
    pub errors: Vec<FieldError>,
}

impl ScenarioError {
    pub fn single(path: impl Into<String>, rule: impl Into<String>) -> Self {
        ScenarioError { errors: vec![FieldError { path: path.into(), rule: rule.into() }] }
    }

    /// Every path with `prefix` before it (`scenario.` + `sim.dt`); an empty path becomes the
    /// prefix itself, without its dot.
    pub fn prefixed(mut self, prefix: &str) -> ScenarioError {
        for f in &mut self.errors {
            f.path = prefixed_path(prefix, &f.path);
        }
        self
    }
}

fn prefixed_path(prefix: &str, path: &str) -> String {
    if path.is_empty() {
        prefix.trim_end_matches('.').to_string()
    } else {
        format!("{prefix}{path}")
    }
}

struct Checker {
    errors: Vec<FieldError>,
}

impl Checker {
    fn fail(&mut self, path: &str, rule: impl Into<String>) {
        self.errors.push(FieldError { path: path.to_string(), rule: rule.into() });
    }
    fn finite(&mut self, path: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(path, "must be a finite number");
            false
        } else {
            true
        }
    }
    fn rule(&mut self, path: &str, v: f64, rule: Rule) {
        match rule {
            Rule::Positive => self.positive(path, v),
            Rule::NonNegative => self.non_negative(path, v),
            Rule::Range(lo, hi) => self.range(path, v, lo, hi),
        }
    }
    fn positive(&mut self, path: &str, v: f64) {
        if self.finite(path, v) && v <= 0.0 {
            self.fail(path, "must be > 0");
        }
    }
    fn non_negative(&mut self, path: &str, v: f64) {
        if self.finite(path, v) && v < 0.0 {
            self.fail(path, "must be >= 0");
        }
    }
    fn range(&mut self, path: &str, v: f64, lo: f64, hi: f64) {
        if self.finite(path, v) && !(lo..=hi).contains(&v) {
            self.fail(path, format!("must be between {lo} and {hi}"));
        }
    }
    fn point(&mut self, path: &str, p: [f64; 2]) {
        for (i, c) in p.iter().enumerate() {
            self.finite(&format!("{path}[{i}]"), *c);
        }
    }
    fn multiple(&mut self, path: &str, v: f64, base: f64, base_name: &str) {
        if v.is_finite() && base.is_finite() && base > 0.0 && v > 0.0 {
            let r = v / base;
            if (r - r.round()).abs() > 1e-6 || r.round() < 1.0 {
                self.fail(path, format!("must be an integer multiple of {base_name}"));
            }
        }
    }
}

/// A number's rule.
#[derive(Clone, Copy)]
enum Rule {
    Positive,
    NonNegative,
    /// Between the two, inclusive.
    Range(f64, f64),
}

/// Longest simulated duration accepted, s.
pub const MAX_DURATION: f64 = 600.0;
/// Smallest plant step accepted, s.
pub const MIN_DT: f64 = 1e-5;
/// Largest plant step accepted, s: keeps the Wk weighting's 100 Hz section below Nyquist and
/// RK3 inside its stability limit on the fastest modes (PRC orifice ~300 rad/s, open relief
/// valve ~700 rad/s: limits 8 ms and 3.6 ms).
pub const MAX_DT: f64 = 0.002;

/// Check every rule; return all failures.
pub fn validate(s: &Scenario) -> Result<(), ScenarioError> {
    let mut c = Checker { errors: Vec::new() };
    let v = &s.vehicle;
    c.positive("vehicle.chassis_mass", v.chassis_mass);
    c.positive("vehicle.chassis_inertia", v.chassis_inertia);
    c.positive("vehicle.implement_mass", v.implement_mass);
    c.positive("vehicle.implement_inertia", v.implement_inertia);
    c.positive("vehicle.gravity", v.gravity);
    for (name, p) in [
        ("front_axle", v.front_axle),
        ("rear_axle", v.rear_axle),
        ("chassis_cog", v.chassis_cog),
        ("boom_pivot", v.boom_pivot),
        ("implement_cog", v.implement_cog),
        ("cylinder_chassis_pin", v.cylinder_chassis_pin),
        ("cylinder_boom_pin", v.cylinder_boom_pin),
        ("cab_point", v.cab_point),
    ] {
        // A wheel loader fits in a 20 m box around its rear axle.
        for (i, x) in p.iter().enumerate() {
            c.range(&format!("vehicle.{name}[{i}]"), *x, -20.0, 20.0);
        }
    }
    if v.front_axle[0].is_finite() && v.rear_axle[0].is_finite() && v.front_axle[0] <= v.rear_axle[0] {
        c.fail("vehicle.front_axle[0]", "must be ahead of (greater than) vehicle.rear_axle[0]");
    }
    let p = &s.payload;
    c.range("payload.mass", p.mass, 0.0, 10_000.0);
    for (i, x) in p.position.iter().enumerate() {
        c.range(&format!("payload.position[{i}]"), *x, -20.0, 20.0);
    }
    c.non_negative("payload.radius_of_gyration", p.radius_of_gyration);

    let t = &s.tires;
    if t.per_axle == 0 {
        c.fail("tires.per_axle", "must be >= 1");
    }

    let y = &s.cylinder;
    if y.count == 0 {
        c.fail("cylinder.count", "must be >= 1");
    }
    if y.rod.is_finite() && y.bore.is_finite() && y.rod >= y.bore {
        c.fail("cylinder.rod", "must be smaller than cylinder.bore");
    }

    // The machine's tires and hydraulics, field by field: path, value, rule.
    let (va, r) = (&s.valve, &s.prc);
    for (path, v, rule) in [
        ("tires.vertical_stiffness", t.vertical_stiffness, Rule::Positive),
        ("tires.vertical_damping", t.vertical_damping, Rule::NonNegative),
        ("tires.horizontal_stiffness", t.horizontal_stiffness, Rule::Positive),
        ("tires.horizontal_damping", t.horizontal_damping, Rule::NonNegative),
        ("tires.free_radius", t.free_radius, Rule::Positive),
        ("tires.contact_length", t.contact_length, Rule::Range(0.0, 2.0)),
        ("cylinder.bore", y.bore, Rule::Positive),
        ("cylinder.rod", y.rod, Rule::Positive),
        ("cylinder.stroke", y.stroke, Rule::Positive),
        ("cylinder.retracted_length", y.retracted_length, Rule::Positive),
        ("cylinder.dead_volume_piston", y.dead_volume_piston, Rule::Positive),
        ("cylinder.dead_volume_rod", y.dead_volume_rod, Rule::Positive),
        ("cylinder.bulk_modulus", y.bulk_modulus, Rule::Positive),
        ("cylinder.piston_mass", y.piston_mass, Rule::NonNegative),
        ("cylinder.viscous_friction", y.viscous_friction, Rule::NonNegative),
        ("cylinder.coulomb_friction", y.coulomb_friction, Rule::NonNegative),
        ("cylinder.coulomb_velocity", y.coulomb_velocity, Rule::Positive),
        ("cylinder.leakage", y.leakage, Rule::NonNegative),
        ("cylinder.relief_pressure", y.relief_pressure, Rule::Positive),
        ("cylinder.cavitation_pressure", y.cavitation_pressure, Rule::Range(-1.0e5, 0.0)),
        ("cylinder.rod_pressure_static", y.rod_pressure_static, Rule::NonNegative),
        ("valve.flow_gain", va.flow_gain, Rule::NonNegative),
        ("valve.natural_frequency", va.natural_frequency, Rule::Range(1.0, 2000.0)),
        ("valve.damping_ratio", va.damping_ratio, Rule::Range(0.05, 5.0)),
        ("valve.command_limit", va.command_limit, Rule::Positive),
        ("prc.gas_volume", r.gas_volume, Rule::Positive),
        ("prc.precharge", r.precharge, Rule::Positive),
        ("prc.polytropic_exponent", r.polytropic_exponent, Rule::Range(1.0, 1.67)),
        ("prc.orifice_diameter", r.orifice_diameter, Rule::Positive),
        ("prc.discharge_coefficient", r.discharge_coefficient, Rule::Range(0.05, 1.0)),
        ("prc.laminar_pressure", r.laminar_pressure, Rule::Positive),
        ("prc.oil_density", r.oil_density, Rule::Positive),
    ] {
        c.rule(path, v, rule);
    }

    let a = &s.arc;
    c.positive("arc.sample_time", a.sample_time);
    c.multiple("arc.sample_time", a.sample_time, s.sim.dt, "sim.dt");
    c.finite("arc.filter_gain", a.filter_gain);
    c.positive("arc.filter_tau", a.filter_tau);
    // Gains far past anything tunable (the command saturates at ±10 V) only overflow.
    c.range("arc.lowering_gain", a.lowering_gain, 0.0, 1e3);
    c.range("arc.raising_gain", a.raising_gain, 0.0, 1e3);
    c.finite("arc.kp", a.kp);
    c.finite("arc.kd", a.kd);
    c.positive("arc.derivative_tau", a.derivative_tau);
    c.non_negative("arc.period", a.period);
    c.non_negative("arc.threshold", a.threshold);
    if let Some(sp) = a.setpoint_deg {
        c.range("arc.setpoint_deg", sp, -90.0, 90.0);
    }
    c.non_negative("arc.noise_pressure", a.noise_pressure);
    c.non_negative("arc.noise_angle", a.noise_angle);

    let rd = &s.road;
    c.range("road.speed", rd.speed, 0.01, 15.0);
    check_profile(&mut c, "road.front", &rd.front);
    if let Some(rear) = &rd.rear {
        check_profile(&mut c, "road.rear", rear);
    }

    // A random road's cost: tabulating count cosines over the run's distance, or, past the
    // table's size, summing them at every stage of every step.
    for (path, p) in [("road.front", Some(&rd.front)), ("road.rear", rd.rear.as_ref())] {
        if let Some(Profile::Iso8608 { n_max, count, .. }) = p {
            let s_end = rd.speed * s.sim.duration;
            let nodes = s_end * crate::physics::road::ROAD_NODES_PER_WAVELENGTH * n_max + 3.0;
            let per_cosine = if nodes <= crate::physics::road::ROAD_TABLE_MAX_NODES as f64 {
                nodes
            } else {
                // 3 RK3 stages a step, a sine and cosine each: about ten rotations' work.
                30.0 * s.sim.duration / s.sim.dt
            };
            let cost = *count as f64 * per_cosine;
            if cost > MAX_ROAD_WORK {
                c.fail(
                    &format!("{path}.count"),
                    format!(
                        "a random road of {count} cosines up to n_max = {n_max} cycles/m over {s_end:.0} m costs about {cost:.1e} \
                         operations (at most {MAX_ROAD_WORK:.0e}): lower count, n_max or sim.duration"
                    ),
                );
            }
        }
    }

    let sim = &s.sim;
    c.range("sim.duration", sim.duration, 0.01, MAX_DURATION);
    c.range("sim.dt", sim.dt, MIN_DT, MAX_DT);
    c.positive("sim.output_dt", sim.output_dt);
    c.multiple("sim.output_dt", sim.output_dt, sim.dt, "sim.dt");

    if c.errors.is_empty() {
        Ok(())
    } else {
        Err(ScenarioError { errors: c.errors })
    }
}

fn check_profile(c: &mut Checker, path: &str, p: &Profile) {
    match p {
        Profile::Flat => {}
        Profile::Bump { height, length, position } => {
            c.range(&format!("{path}.height"), *height, -0.5, 0.5);
            c.positive(&format!("{path}.length"), *length);
            c.non_negative(&format!("{path}.position"), *position);
        }
        Profile::Iso8608 { n_min, n_max, count, fade_in, .. } => {
            c.positive(&format!("{path}.n_min"), *n_min);
            c.positive(&format!("{path}.n_max"), *n_max);
            if n_min.is_finite() && n_max.is_finite() && n_max <= n_min {
                c.fail(&format!("{path}.n_max"), format!("must be greater than {path}.n_min"));
            }
            if *count == 0 || *count > 10_000 {
                c.fail(&format!("{path}.count"), "must be between 1 and 10000");
            }
            c.non_negative(&format!("{path}.fade_in"), *fade_in);
        }
        Profile::Custom { points } => {
            if points.len() < 2 {
                c.fail(&format!("{path}.points"), "needs at least 2 points");
            }
            for (i, pt) in points.iter().enumerate() {
                c.point(&format!("{path}.points[{i}]"), *pt);
                if i > 0 && pt[0].is_finite() && points[i - 1][0].is_finite() && pt[0] <= points[i - 1][0] {
                    c.fail(&format!("{path}.points[{i}][0]"), "distances must increase strictly");
                }
                if pt[1].is_finite() && pt[1].abs() > 0.5 {
                    c.fail(&format!("{path}.points[{i}][1]"), "height must be between -0.5 and 0.5");
                }
            }
        }
    }
}

/// Most work a random road may cost a run (cosine evaluations or table rotations): about a
/// second of CPU.
pub const MAX_ROAD_WORK: f64 = 1e9;

/// Parse a scenario from JSON (missing fields take defaults), naming the field on failure.
pub fn parse_scenario(json: &str) -> Result<Scenario, ScenarioError> {
    let v: serde_json::Value = serde_json::from_str(json).map_err(|e| ScenarioError::single("", e.to_string()))?;
    scenario_from_value(v)
}

/// Turn a JSON value into a scenario (missing fields take defaults), naming the field on failure.
pub fn scenario_from_value(v: serde_json::Value) -> Result<Scenario, ScenarioError> {
    let s: Scenario = serde_path_to_error::deserialize(&v).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let (path, rule) = refine_profile_error(&v, path, plain_words(&e.into_inner().to_string()));
        ScenarioError::single(path, rule)
    })?;
    validate(&s)?;
    Ok(s)
}

/// A serde message in the user's words: Rust's type names (`expected u32`, `expected f64`)
/// become "a whole number >= 0", "an integer", "a number".
pub fn plain_words(msg: &str) -> String {
    let mut out = msg.to_string();
    for (rust, words) in [
        ("usize", "a whole number >= 0"),
        ("u64", "a whole number >= 0"),
        ("u32", "a whole number >= 0"),
        ("u16", "a whole number >= 0"),
        ("u8", "a whole number >= 0"),
        ("isize", "an integer"),
        ("i64", "an integer"),
        ("i32", "an integer"),
        ("i16", "an integer"),
        ("i8", "an integer"),
        ("f64", "a number"),
        ("f32", "a number"),
    ] {
        out = out.replace(&format!("expected {rust}"), &format!("expected {words}"));
    }
    out
}

/// The value at a serde_path_to_error path (`road.front`, `a.b[2]`).
fn at_path<'a>(root: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    let mut cur = root;
    for part in path.split('.').filter(|p| !p.is_empty()) {
        let (name, rest) = part.split_once('[').map_or((part, ""), |(n, r)| (n, r));
        if !name.is_empty() {
            cur = cur.get(name)?;
        }
        for idx in rest.split('[').filter(|s| !s.is_empty()) {
            cur = cur.get(idx.trim_end_matches(']').parse::<usize>().ok()?)?;
        }
    }
    Some(cur)
}

/// A road profile is an internally tagged enum (`kind`), and serde reports an error inside
/// one at the profile itself (`road.front`). Name the field: try each field alone with the
/// profile's `kind`; the first that fails is the culprit (for `points`, down to the index).
fn refine_profile_error(root: &serde_json::Value, path: String, rule: String) -> (String, String) {
    let Some(obj) = at_path(root, &path).and_then(|v| v.as_object()) else { return (path, rule) };
    let Some(kind) = obj.get("kind") else { return (path, rule) };
    if serde_json::from_value::<Profile>(serde_json::json!({ "kind": kind })).is_err()
        && !matches!(kind.as_str(), Some("custom"))
    {
        return (format!("{path}.kind"), rule);
    }
    for (k, v) in obj.iter().filter(|(k, _)| k.as_str() != "kind") {
        let one = serde_json::json!({ "kind": kind, k.as_str(): v });
        if let Err(e) = serde_json::from_value::<Profile>(one) {
            if e.to_string().starts_with("missing field") {
                continue;
            }
            if k == "points" {
                if let Err(pe) = serde_path_to_error::deserialize::<_, Vec<[f64; 2]>>(v) {
                    let inner = pe.path().to_string();
                    let inner = if inner == "." { String::new() } else { inner };
                    return (format!("{path}.points{inner}"), plain_words(&pe.into_inner().to_string()));
                }
            }
            return (format!("{path}.{k}"), plain_words(&e.to_string()));
        }
    }
    (path, rule)
}

/// Apply dotted-path overrides (`sim.dt=0.0005`, `road.front.height=0.2`) to a scenario.
/// Each path must exist in the scenario as it stands (unknown paths are rejected); the value
/// is read as JSON, and as a string if it is not JSON. Fields that are `null` (optional and
/// unset, e.g. `road.rear`, `arc.setpoint_deg`) can be set too.
pub fn apply_overrides(s: &Scenario, overrides: &[(String, String)]) -> Result<Scenario, ScenarioError> {
    VariantBase::new(s).apply(overrides)
}

/// [`apply_overrides`] for many variants of one base scenario (a batch's, a Monte Carlo
/// study's): the base's JSON is built once, not for every variant (about half of one call's
/// 17 µs for case 1), and each variant is read from its own copy of it.
pub struct VariantBase {
    json: serde_json::Value,
}

impl VariantBase {
    pub fn new(base: &Scenario) -> VariantBase {
        VariantBase { json: serde_json::to_value(base).expect("a scenario always serializes") }
    }

    /// The base with `overrides` applied, validated: as [`apply_overrides`] gives it.
    pub fn apply(&self, overrides: &[(String, String)]) -> Result<Scenario, ScenarioError> {
        resolve_json(self.json.clone(), None, overrides).map_err(|e| e.prefixed("", ""))
    }
}

/// Set each dotted-path override in a scenario's JSON; the paths that could not be set.
fn set_overrides(v: &mut serde_json::Value, overrides: &[(String, String)]) -> Vec<FieldError> {
    let mut errors = Vec::new();
    for (path, raw) in overrides {
        let value: serde_json::Value = match raw.trim() {
            "NaN" | "nan" => serde_json::Value::String("NaN".into()),
            t => serde_json::from_str(t).unwrap_or_else(|_| serde_json::Value::String(t.to_string())),
        };
        if let Err(rule) = set_path(v, path, value) {
            errors.push(FieldError { path: path.clone(), rule });
        }
    }
    errors
}

/// Which part of a [`resolve`] call a field error belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// The partial scenario laid over the base.
    Patch,
    /// A dotted-path override.
    Override,
}

/// Why [`resolve`] failed: every failing field, each with the part of the request it is in.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolveError {
    pub errors: Vec<(Origin, FieldError)>,
}

impl ResolveError {
    /// The errors with their paths prefixed by where they came from (the API says
    /// `scenario.` and `set.`, the command line nothing: the path is the scenario's own).
    pub fn prefixed(self, patch: &str, set: &str) -> ScenarioError {
        let errors = self
            .errors
            .into_iter()
            .map(|(origin, mut f)| {
                f.path = prefixed_path(if origin == Origin::Patch { patch } else { set }, &f.path);
                f
            })
            .collect();
        ScenarioError { errors }
    }
}

/// Lay a partial scenario over `base` ([`merge_over`]), then the dotted-path overrides, and
/// validate the result once. This is the one meaning of a partial scenario, in the command
/// line (`--scenario FILE` over `--preset`, case1 = the defaults by default) and the API (an
/// inline `scenario` over the defaults): the fields it gives replace the base's, key by key
/// in objects; a road profile of another `kind` replaces the base's profile whole; the rest
/// keeps the base's values. An error whose field an override set is the override's.
pub fn resolve(
    base: &Scenario,
    patch: Option<&serde_json::Value>,
    overrides: &[(String, String)],
) -> Result<Scenario, ResolveError> {
    resolve_json(serde_json::to_value(base).expect("a scenario always serializes"), patch, overrides)
}

/// [`resolve`] on the base scenario's JSON.
fn resolve_json(
    mut v: serde_json::Value,
    patch: Option<&serde_json::Value>,
    overrides: &[(String, String)],
) -> Result<Scenario, ResolveError> {
    if let Some(p) = patch {
        if !p.is_object() {
            return Err(ResolveError {
                errors: vec![(Origin::Patch, FieldError { path: String::new(), rule: "must be a JSON object".into() })],
            });
        }
        merge_over(&mut v, p.clone());
    }
    let unset = set_overrides(&mut v, overrides);
    if !unset.is_empty() {
        return Err(ResolveError { errors: unset.into_iter().map(|f| (Origin::Override, f)).collect() });
    }
    scenario_from_value(v).map_err(|e| {
        let under = |path: &str, given: &str| {
            path == given
                || path.strip_prefix(given).is_some_and(|r| r.starts_with(['.', '[']))
                || given.strip_prefix(path).is_some_and(|r| r.starts_with(['.', '[']))
        };
        let by_override = |path: &str| overrides.iter().any(|(o, _)| under(path, o));
        // What the request gave: the overrides' paths and the patch's leaves.
        let mut sent: Vec<String> = overrides.iter().map(|(o, _)| o.clone()).collect();
        if let Some(p) = patch {
            leaves(p, "", &mut sent);
        }
        let was_sent = |path: &str| sent.iter().any(|g| under(path, g));
        let mut errors: Vec<(Origin, FieldError)> = Vec::new();
        for f in e.errors {
            // A rule between two fields (a multiple of sim.dt) broken by the one sent is the
            // sent one's error: the request did not name the other.
            let f = match sent.iter().find(|g| !was_sent(&f.path) && names(&f.rule, g)) {
                Some(g) => FieldError {
                    path: g.clone(),
                    rule: format!("makes {} (not sent) break its rule: {}", f.path, f.rule),
                },
                None => f,
            };
            let origin = if by_override(&f.path) { Origin::Override } else { Origin::Patch };
            if !errors.iter().any(|(_, e)| *e == f) {
                errors.push((origin, f));
            }
        }
        // A field's own rule before what it makes others break.
        errors.sort_by_key(|(_, f)| f.rule.starts_with("makes "));
        ResolveError { errors }
    })
}

/// The dotted paths of a JSON object's leaves (arrays are leaves: a point is one field).
fn leaves(v: &serde_json::Value, at: &str, out: &mut Vec<String>) {
    match v.as_object() {
        Some(m) if !m.is_empty() => {
            for (k, x) in m {
                leaves(x, &if at.is_empty() { k.clone() } else { format!("{at}.{k}") }, out);
            }
        }
        _ if !at.is_empty() => out.push(at.to_string()),
        _ => {}
    }
}

/// Whether a rule's words name the field `path` (as a whole word: `sim.dt`, not `sim.dtx`).
fn names(rule: &str, path: &str) -> bool {
    rule.match_indices(path).any(|(i, _)| {
        let after = rule[i + path.len()..].chars().next();
        let before = rule[..i].chars().next_back();
        // `vehicle.rear_axle` sent whole names `vehicle.rear_axle[0]` too: `[` may follow.
        let part = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '.');
        !part(after) && !part(before)
    })
}

/// Recursive JSON merge of `patch` over `base`: objects merge key by key, anything else
/// replaces; an object tagged with another `kind` (a road profile) replaces the base's whole,
/// since its fields are another variant's.
pub fn merge_over(base: &mut serde_json::Value, patch: serde_json::Value) {
    match (base, patch) {
        (serde_json::Value::Object(b), serde_json::Value::Object(p)) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) if slot.is_object() && v.is_object() && same_kind(slot, &v) => merge_over(slot, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, p) => *b = p,
    }
}

fn same_kind(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.get("kind"), b.get("kind")) {
        (Some(x), Some(y)) => x == y,
        _ => true,
    }
}

fn set_path(root: &mut serde_json::Value, path: &str, value: serde_json::Value) -> Result<(), String> {
    if path.is_empty() {
        return Err("path is empty".into());
    }
    let mut cur = root;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        // Array index: name[3]
        let (name, index) = match part.find('[') {
            Some(b) if part.ends_with(']') => {
                let idx: usize = part[b + 1..part.len() - 1].parse().map_err(|_| format!("bad index in `{part}`"))?;
                (&part[..b], Some(idx))
            }
            _ => (*part, None),
        };
        let obj = cur.as_object_mut().ok_or_else(|| format!("`{}` is not an object", parts[..i].join(".")))?;
        if !obj.contains_key(name) {
            return Err(format!(
                "unknown field `{name}`; known: {}",
                obj.keys().cloned().collect::<Vec<_>>().join(", ")
            ));
        }
        let entry = obj.get_mut(name).unwrap();
        let target = match index {
            Some(idx) => {
                let arr = entry.as_array_mut().ok_or_else(|| format!("`{name}` is not a list"))?;
                let len = arr.len();
                arr.get_mut(idx).ok_or_else(|| format!("index {idx} out of range (length {len})"))?
            }
            None => entry,
        };
        if last {
            *target = value;
            return Ok(());
        }
        cur = target;
    }
    Ok(())
}
