//! The scenario: every parameter of a run, with its unit and default.
//!
//! Defaults live here and only here. Each one names its source: `[thesis]` for the design
//! source, `[sheet]` for `shared/reference/parameters.md`, `EST` for an engineering estimate
//! whose reasoning is given beside it. Every field can be overridden per scenario (JSON or a
//! dotted `--set path=value`).
//!
//! Coordinates: x forward (from the rear axle B toward the front axle A), y up from the
//! ground, both in metres, in the reference configuration (machine at rest, tires unloaded,
//! boom in carry position). Angles are anticlockwise-positive (nose up for the chassis,
//! boom up for the implement).

use serde::{Deserialize, Serialize};

/// A 2-D point in the reference configuration, metres `[x, y]`.
pub type Point = [f64; 2];

/// Everything a run needs. A partial JSON object is completed with the defaults (each
/// field's own); unknown fields are rejected.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    pub vehicle: Vehicle,
    pub payload: Payload,
    pub tires: Tires,
    pub cylinder: CylinderParams,
    pub valve: Valve,
    pub prc: PrcParams,
    pub arc: ArcParams,
    pub road: RoadParams,
    pub sim: Sim,
}

impl Scenario {
    /// The part of the scenario a run in `mode` depends on: the other ride controls'
    /// parameters set to their defaults (no control ignores ARC's and PRC's, ARC ignores
    /// PRC's, PRC ignores ARC's). Two scenarios with equal `for_mode(m)` give the same run in
    /// mode m, so a front end can reuse it: moving an ARC slider re-runs ARC alone.
    pub fn for_mode(&self, mode: crate::modes::Mode) -> Scenario {
        use crate::modes::Mode;
        let mut k = self.clone();
        match mode {
            Mode::None => {
                k.arc = Default::default();
                k.prc = Default::default();
            }
            Mode::Arc => k.prc = Default::default(),
            Mode::Prc => k.arc = Default::default(),
        }
        k
    }
}

/// The two rigid bodies and the points of the thesis's figure 3.1.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Vehicle {
    /// m1, chassis mass without implement, kg. Default 12 000 [sheet, EST].
    pub chassis_mass: f64,
    /// J1, chassis pitch inertia about its CoG H, kg·m². Default 40 000 [sheet, EST: inside
    /// the sheet's 25 000-45 000 range, radius of gyration ~1.8 m: the engine and
    /// counterweight sit behind the rear axle; was 30 000, docs/model.md §14].
    pub chassis_inertia: f64,
    /// m2, implement mass (boom + bucket + linkage, empty), kg. Default 3 000 [sheet, EST].
    pub implement_mass: f64,
    /// J2, implement inertia about its CoG G (empty), kg·m². Default 2 500 [sheet, EST].
    pub implement_inertia: f64,
    /// A, front axle centre, m. Default (3.2, 0.68) [sheet].
    pub front_axle: Point,
    /// B, rear axle centre, m. Default (0, 0.68) [sheet].
    pub rear_axle: Point,
    /// H, chassis CoG, m. Default (0.9, 1.2) [sheet, EST: rear engine, ~49 % of the empty
    /// machine's weight on the front axle; was (1.0, 1.2), docs/model.md §14].
    pub chassis_cog: Point,
    /// D, boom pivot on the chassis, m. Default (2.7, 2.0) [sheet].
    pub boom_pivot: Point,
    /// G, implement CoG (empty), m. Default (4.2, 1.1) [sheet].
    pub implement_cog: Point,
    /// C, lift cylinder's barrel pin on the chassis, m. Default (2.05, 1.25) EST: below and
    /// behind D, so that the empty holding pressure is ~42 bar (39 bar with the rod side
    /// vented; the sheet's PRC note says ~37 bar) and the piston sits at 0.20 m of its 0.75 m stroke in carry position.
    pub cylinder_chassis_pin: Point,
    /// E, lift cylinder's rod-eye pin on the boom, m. Default (3.2, 1.75) EST (see C).
    pub cylinder_boom_pin: Point,
    /// Cab point where cabin_acc is measured (operator seat), on the chassis, m.
    /// Default (1.5, 2.5) EST: seat above and ahead of the rear frame's CoG.
    pub cab_point: Point,
    /// g, gravitational acceleration, m/s². Default 9.81.
    pub gravity: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        Vehicle {
            chassis_mass: 12_000.0,
            chassis_inertia: 40_000.0,
            implement_mass: 3_000.0,
            implement_inertia: 2_500.0,
            front_axle: [3.2, 0.68],
            rear_axle: [0.0, 0.68],
            chassis_cog: [0.9, 1.2],
            boom_pivot: [2.7, 2.0],
            implement_cog: [4.2, 1.1],
            cylinder_chassis_pin: [2.05, 1.25],
            cylinder_boom_pin: [3.2, 1.75],
            cab_point: [1.5, 2.5],
            gravity: 9.81,
        }
    }
}

/// Material in the bucket, lumped as a body fixed to the implement.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Payload {
    /// Payload mass, kg, 0 to 4 500. Default 0 [sheet].
    pub mass: f64,
    /// Payload CoG, m. Default (4.9, 1.0) [sheet: ~1.7 m ahead of the front axle].
    pub position: Point,
    /// Payload radius of gyration about its own CoG, m. Default 0.4 EST (a heap ~1.4 m wide).
    pub radius_of_gyration: f64,
}

impl Default for Payload {
    fn default() -> Self {
        Payload { mass: 0.0, position: [4.9, 1.0], radius_of_gyration: 0.4 }
    }
}

/// Tires: linear spring-dampers against the road, per tire; they push but cannot pull.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tires {
    /// Tires per axle. Default 2.
    pub per_axle: u32,
    /// k_ty, vertical stiffness per tire, N/m. Default 1.0e6 [sheet, EST].
    pub vertical_stiffness: f64,
    /// c_ty, vertical damping per tire, N·s/m. Default 4.0e3 [sheet, EST: ζ ~0.033; the
    /// damping of large rolling tyres falls well below the stationary figure (Lines 1991);
    /// was 1.0e4, a stationary-tyre figure, docs/model.md §14].
    pub vertical_damping: f64,
    /// k_tx, horizontal stiffness per tire, N/m. Default 6.0e5 [sheet: 0.6·k_ty].
    pub horizontal_stiffness: f64,
    /// c_tx, horizontal damping per tire, N·s/m. Default 3.0e3 [sheet, EST; was 6.0e3].
    pub horizontal_damping: f64,
    /// Free (unloaded) radius, m: the axle height above the road at which the tire starts to
    /// carry load. Default 0.68 (the sheet's axle height; the static sink is solved for).
    pub free_radius: f64,
    /// The contact force is normal to the road, not vertical: a road slope h'(s) adds the
    /// horizontal force −F_y·h'(s) (first order in the slope), the longitudinal impulse of a
    /// bump. Default false, chosen by evidence (docs/model.md §3.3): the thesis's validated
    /// model had vertical road input only, and its figures are reproduced best without it.
    pub slope_force: bool,
    /// ℓ, length of the contact patch, m: the tire reads the profile averaged over
    /// [s − ℓ/2, s + ℓ/2] (enveloping); 0 is point contact. Default 0.3 EST (between the
    /// inflation-pressure and the rigid-chord estimates of a 20.5R25's patch), chosen by
    /// evidence, docs/model.md §3.3.
    pub contact_length: f64,
}

impl Default for Tires {
    fn default() -> Self {
        Tires {
            per_axle: 2,
            vertical_stiffness: 1.0e6,
            vertical_damping: 4.0e3,
            horizontal_stiffness: 6.0e5,
            horizontal_damping: 3.0e3,
            free_radius: 0.68,
            slope_force: false,
            contact_length: 0.3,
        }
    }
}

/// Lift cylinders (n in parallel, lumped: they share pressures and motion).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CylinderParams {
    /// n, number of lift cylinders in parallel. Default 2 [thesis].
    pub count: u32,
    /// Bore, m. Default 0.130 [sheet, EST].
    pub bore: f64,
    /// Rod diameter, m. Default 0.080 [sheet, EST].
    pub rod: f64,
    /// Stroke, m. Default 0.750 [sheet, EST].
    pub stroke: f64,
    /// l_cyl⁰, pin-to-pin length C–E with the piston fully retracted, m. Default 1.05 EST:
    /// puts the carry position at x_cyl = 0.20 m with the default pins.
    pub retracted_length: f64,
    /// V_A⁰, piston-side dead volume per cylinder (hoses included), m³. Default 2.0e-3 [sheet].
    pub dead_volume_piston: f64,
    /// V_B⁰, rod-side dead volume per cylinder (hoses included), m³. Default 1.2e-3 [sheet].
    pub dead_volume_rod: f64,
    /// B, effective bulk modulus, Pa. Default 1.0e9 [sheet: oil 1.4e9, less with hoses, air].
    pub bulk_modulus: f64,
    /// m_p, piston + rod mass per cylinder, kg, lumped at the rod eye E. Default 50 [sheet].
    pub piston_mass: f64,
    /// f_V, viscous friction per cylinder, N·s/m. Default 1.5e4 [sheet, EST].
    pub viscous_friction: f64,
    /// f_C, Coulomb (seal) friction force per cylinder, N. Default 500 EST (~0.15 % of the
    /// 330 kN full-pressure force).
    pub coulomb_friction: f64,
    /// Velocity scale of the smoothed Coulomb friction F_C·tanh(v/v_s), m/s. Default 0.005 EST.
    pub coulomb_velocity: f64,
    /// k_Li, internal leakage coefficient across each piston, m³/(s·Pa). Default 2e-13 [sheet].
    pub leakage: f64,
    /// Relief pressure (both chambers), Pa gauge. Default 250e5 [sheet].
    pub relief_pressure: f64,
    /// Cavitation floor, Pa gauge. Default -0.9e5 (0.1 bar absolute).
    pub cavitation_pressure: f64,
    /// Rod-side pressure trapped at rest by the closed valve, Pa gauge. Default 5e5 EST.
    pub rod_pressure_static: f64,
}

impl Default for CylinderParams {
    fn default() -> Self {
        CylinderParams {
            count: 2,
            bore: 0.130,
            rod: 0.080,
            stroke: 0.750,
            retracted_length: 1.05,
            dead_volume_piston: 2.0e-3,
            dead_volume_rod: 1.2e-3,
            bulk_modulus: 1.0e9,
            piston_mass: 50.0,
            viscous_friction: 1.5e4,
            coulomb_friction: 500.0,
            coulomb_velocity: 0.005,
            leakage: 2e-13,
            relief_pressure: 250e5,
            cavitation_pressure: -0.9e5,
            rod_pressure_static: 5e5,
        }
    }
}

/// Proportional valve and load-sensing supply, as one second-order flow response (eq. 3.51).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Valve {
    /// K, flow gain, m³/(s·V) (total to the n cylinders). Default 3.3e-4 [sheet: Q_max/10 V].
    pub flow_gain: f64,
    /// ω_n, natural frequency, rad/s. Default 2π·7 [sheet, EST]; the thesis's "faster valve"
    /// study (ch. 7) uses up to 2π·20.
    pub natural_frequency: f64,
    /// ζ, damping ratio. Default 0.7 [sheet, EST].
    pub damping_ratio: f64,
    /// Command saturation, V. Default 10 [thesis]: +10 lowers the boom fastest, −10 raises.
    pub command_limit: f64,
}

impl Default for Valve {
    fn default() -> Self {
        Valve {
            flow_gain: 3.3e-4,
            natural_frequency: 2.0 * std::f64::consts::PI * 7.0,
            damping_ratio: 0.7,
            command_limit: 10.0,
        }
    }
}

/// Passive ride control: gas accumulator on the piston side through an orifice.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PrcParams {
    /// Accumulator gas volume at precharge, m³. Default 4e-3 [sheet, EST].
    pub gas_volume: f64,
    /// Precharge pressure, Pa gauge. Default 28e5 [sheet: below the ~37 bar empty hold].
    pub precharge: f64,
    /// Polytropic exponent of the gas. Default 1.35 [sheet].
    pub polytropic_exponent: f64,
    /// Orifice diameter, m. Default 6e-3 [sheet, EST].
    pub orifice_diameter: f64,
    /// Orifice discharge coefficient Cd. Default 0.65 [sheet].
    pub discharge_coefficient: f64,
    /// Pressure drop below which the orifice law turns laminar (linear), Pa. Default 1e5 EST.
    pub laminar_pressure: f64,
    /// Oil density, kg/m³. Default 850.
    pub oil_density: f64,
    /// Orifice open (true) or closed (false: a test of the PRC plumbing). Default true.
    pub orifice_open: bool,
    /// Rod side vented to tank (true, usual practice) or blocked as in mode `none`. Default true.
    pub rod_vented: bool,
}

impl Default for PrcParams {
    fn default() -> Self {
        PrcParams {
            gas_volume: 4e-3,
            precharge: 28e5,
            polytropic_exponent: 1.35,
            orifice_diameter: 6e-3,
            discharge_coefficient: 0.65,
            laminar_pressure: 1e5,
            oil_density: 850.0,
            orifice_open: true,
            rod_vented: true,
        }
    }
}

/// The load-pressure filter's form.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    /// K_f·s/(τs+1), the thesis's choice (eq. 4.16).
    HighPass,
    /// K_f/(τs+1) (eq. 4.13).
    LowPass,
}

impl FilterKind {
    /// Every kind, with its transfer function as people read it.
    pub const ALL: [(FilterKind, &'static str); 2] =
        [(FilterKind::HighPass, "high-pass K_f·s/(τs+1)"), (FilterKind::LowPass, "low-pass K_f/(τs+1)")];
}

/// Active ride control (thesis ch. 4 and 5).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArcParams {
    /// Controller sample time, s (zero-order hold on the command). Default 0.002 (500 Hz):
    /// 25 samples per period of the fastest valve studied (20 Hz) and ~70 per period of the
    /// boom's ~7 Hz hydraulic mode; the thesis does not give its LabVIEW rate.
    pub sample_time: f64,
    /// Filter form. Default high_pass [thesis].
    pub filter: FilterKind,
    /// K_f, filter gain, V·s/Pa for the high-pass, V/Pa for the low-pass. Default 1.48e-7
    /// (half the loop's stability limit on case 1: a 6 dB gain margin).
    pub filter_gain: f64,
    /// τ, filter time constant, s. Default 0.001 (T_s/2: below it the Tustin pole turns
    /// negative and the discrete filter rings at the Nyquist frequency).
    pub filter_tau: f64,
    /// Gain on the filter command when it is positive (lowering), –. Default 1.
    pub lowering_gain: f64,
    /// Gain on the filter command when it is negative (raising), –. Default 1 (tuned; the
    /// thesis's §5.2 weighs lowering more, and the tuner's box keeps raising ≤ lowering).
    pub raising_gain: f64,
    /// PD boom-angle loop present (false: the chapter-4 controller, filter only).
    pub pd_enabled: bool,
    /// Kp, V per rad of boom angle above the set-point (u_pd = Kp·(θ − θ_sp) + Kd·θ̇: a boom
    /// above its set-point is lowered). Default 53.6.
    pub kp: f64,
    /// Kd, V·s/rad, on the measured boom angle rate (filtered). Default 7.386.
    pub kd: f64,
    /// τ_d, time constant of the derivative's first-order filter, s. Default 0.02.
    pub derivative_tau: f64,
    /// T, period the command must stay at or below X before the PD switches on, s.
    /// Default 0.1 (a "short T", §5.3).
    pub period: f64,
    /// X, threshold on |filter command| (after the lowering/raising gains), V. Default 0.371.
    pub threshold: f64,
    /// Boom-angle set-point relative to the chassis, degrees; None: the angle at the start.
    pub setpoint_deg: Option<f64>,
    /// Standard deviation of the measurement noise on p_L, Pa. Default 0.
    pub noise_pressure: f64,
    /// Standard deviation of the measurement noise on the boom angle, rad. Default 0.
    pub noise_angle: f64,
    /// Seed of the measurement noise.
    pub noise_seed: u64,
}

impl Default for ArcParams {
    /// The complete chapter-5 controller tuned for case 1 (empty bucket, 7 km/h bump, short
    /// T): a grid plus Nelder–Mead search over the controller gains only (`examples/tune.rs`,
    /// docs/model.md §10.2), ranking cabin_acc_rms + 0.2·pressure_load_rms change against no
    /// control with a 6 dB gain margin, |boom_angle_final_dev_deg| ≤ 0.2° and the cab no worse
    /// than the filter alone, then rounded to four significant figures.
    fn default() -> Self {
        ArcParams {
            sample_time: 0.002,
            filter: FilterKind::HighPass,
            filter_gain: 1.480e-7,
            filter_tau: 0.001,
            lowering_gain: 1.0,
            raising_gain: 1.0,
            pd_enabled: true,
            kp: 53.6,
            kd: 7.386,
            derivative_tau: 0.02,
            period: 0.1,
            threshold: 0.371,
            setpoint_deg: None,
            noise_pressure: 0.0,
            noise_angle: 0.0,
            noise_seed: 1,
        }
    }
}

/// ISO 8608 road class (A best to H worst).
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RoadClass {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
}

impl RoadClass {
    /// Every class, best to worst.
    pub const ALL: [RoadClass; 8] = [
        RoadClass::A,
        RoadClass::B,
        RoadClass::C,
        RoadClass::D,
        RoadClass::E,
        RoadClass::F,
        RoadClass::G,
        RoadClass::H,
    ];
    /// Gd(n0) at n0 = 0.1 cycles/m, m³: the class's geometric mean, 16e-6·4^k [ISO 8608].
    pub fn gd_n0(self) -> f64 {
        let k = self as i32;
        16e-6 * 4f64.powi(k)
    }
}

/// One axle's road profile: height above the datum as a function of distance travelled.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Profile {
    /// No road input.
    Flat,
    /// Haversine bump h = A/2·(1 − cos(2π(s − s0)/L)) for s0 ≤ s ≤ s0 + L.
    Bump {
        /// A, height, m. Default 0.025 [sheet, EST: the thesis's cases keep every tire on the
        /// ground; docs/model.md §1.6].
        #[serde(default = "default_bump_height")]
        height: f64,
        /// L, length along the road, m. Default 0.9 [sheet].
        #[serde(default = "default_bump_length")]
        length: f64,
        /// s0, distance from the front axle's start to the bump's start, m. Default 2.0.
        #[serde(default = "default_bump_position")]
        position: f64,
    },
    /// ISO 8608 random road: Gd(n) = Gd(n0)(n/n0)^−2, sum of cosines with random phases.
    Iso8608 {
        /// Class A–H. Default C.
        #[serde(default = "default_road_class")]
        class: RoadClass,
        /// Seed of the phases.
        #[serde(default = "default_seed")]
        seed: u64,
        /// Lowest spatial frequency, cycles/m. Default 0.05 [sheet].
        #[serde(default = "default_n_min")]
        n_min: f64,
        /// Highest spatial frequency, cycles/m. Default 10 [sheet].
        #[serde(default = "default_n_max")]
        n_max: f64,
        /// Number of cosines (log-spaced bands). Default 200.
        #[serde(default = "default_n_count")]
        count: u32,
        /// Distance over which the profile fades in from flat, m. Default 2.0.
        #[serde(default = "default_fade_in")]
        fade_in: f64,
    },
    /// Piecewise-linear profile through (distance m, height m) points, flat outside.
    Custom {
        /// Points in increasing distance.
        points: Vec<[f64; 2]>,
    },
}

fn default_bump_height() -> f64 {
    0.025
}
fn default_bump_length() -> f64 {
    0.9
}
fn default_bump_position() -> f64 {
    2.0
}
fn default_road_class() -> RoadClass {
    RoadClass::C
}
fn default_seed() -> u64 {
    1
}
fn default_n_min() -> f64 {
    0.05
}
fn default_n_max() -> f64 {
    10.0
}
fn default_n_count() -> u32 {
    200
}
fn default_fade_in() -> f64 {
    2.0
}

impl Profile {
    /// The default speed bump.
    pub fn bump() -> Profile {
        Profile::Bump {
            height: default_bump_height(),
            length: default_bump_length(),
            position: default_bump_position(),
        }
    }
}

/// The road and the travel over it.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoadParams {
    /// Travel speed, m/s (constant). Default 1.94 [sheet: 7 km/h, 1st gear max].
    pub speed: f64,
    /// Profile under the front axle.
    pub front: Profile,
    /// Profile under the rear axle; None: the front axle's track, met wheelbase/speed later.
    pub rear: Option<Profile>,
}

impl Default for RoadParams {
    fn default() -> Self {
        RoadParams { speed: 7.0 / 3.6, front: Profile::bump(), rear: None }
    }
}

/// Integration and output settings.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sim {
    /// Simulated duration, s. Default 10.
    pub duration: f64,
    /// Plant step of the fixed-step RK3 (Kutta's third-order method), s. Default 0.002, the controller's sample time
    /// (convergence study in docs/model.md §10.1).
    pub dt: f64,
    /// Output sample interval, s, an integer multiple of dt. Default 0.004 (250 Hz).
    pub output_dt: f64,
}

impl Default for Sim {
    fn default() -> Self {
        Sim { duration: 10.0, dt: 0.002, output_dt: 0.004 }
    }
}
