//! Lift cylinders, their chambers, and the passive ride control's orifice and accumulator.
//!
//! Pressures are gauge (Pa above atmosphere); the accumulator's gas law uses absolute
//! pressure. The n cylinders are lumped: they share p_A, p_B and the piston position.

use crate::scenario::{Cylinder as CylSpec, Prc as PrcSpec};

/// Atmospheric pressure, Pa (for the gas law).
pub const P_ATM: f64 = 101_325.0;

/// Derived cylinder constants.
#[derive(Clone, Debug)]
pub struct Cylinders {
    /// n.
    pub n: f64,
    /// A_A, piston area of one cylinder, m².
    pub area_a: f64,
    /// A_B, annulus area of one cylinder, m².
    pub area_b: f64,
    /// α = A_B/A_A.
    pub alpha: f64,
    pub spec: CylSpec,
}

/// What the cylinders do at one state.
#[derive(Clone, Copy, Debug, Default)]
pub struct CylinderState {
    /// Piston position from fully retracted, x_cyl, m.
    pub position: f64,
    /// Piston velocity ẋ_cyl, m/s (positive extends, raising the boom).
    pub velocity: f64,
    /// Force pushing C and E apart (all n cylinders), N.
    pub force: f64,
    /// dp_A/dt, dp_B/dt, Pa/s.
    pub dp_a: f64,
    pub dp_b: f64,
}

impl Cylinders {
    pub fn new(spec: &CylSpec) -> Cylinders {
        let area_a = std::f64::consts::PI * spec.bore * spec.bore / 4.0;
        let area_b = area_a - std::f64::consts::PI * spec.rod * spec.rod / 4.0;
        Cylinders { n: spec.count as f64, area_a, area_b, alpha: area_b / area_a, spec: spec.clone() }
    }

    /// Hydraulic force minus friction, N, for chamber pressures (Pa) and piston velocity (m/s).
    #[inline]
    pub fn force(&self, p_a: f64, p_b: f64, velocity: f64) -> f64 {
        let s = &self.spec;
        self.n
            * (p_a * self.area_a
                - p_b * self.area_b
                - s.viscous_friction * velocity
                - s.coulomb_friction * (velocity / s.coulomb_velocity).tanh())
    }

    /// Chamber volumes (all n cylinders), m³, at piston position x (m).
    #[inline]
    pub fn volumes(&self, x: f64) -> (f64, f64) {
        let s = &self.spec;
        (self.n * (s.dead_volume_piston + self.area_a * x), self.n * (s.dead_volume_rod + self.area_b * (s.stroke - x)))
    }

    /// Pressure rates from flow continuity (eqs. 3.45-3.48, lumped over n cylinders):
    ///   V_A/B · ṗ_A = Q_A,in − n A_A ẋ − n k_Li (p_A − p_B) − Q_acc
    ///   V_B/B · ṗ_B = Q_B,in + n A_B ẋ + n k_Li (p_A − p_B)
    /// then held at the cavitation floor and the relief pressure.
    #[allow(clippy::too_many_arguments)]
    pub fn chamber_rates(
        &self,
        x: f64,
        velocity: f64,
        p_a: f64,
        p_b: f64,
        q_a_in: f64,
        q_b_in: f64,
        q_acc: f64,
        rod_held: bool,
    ) -> (f64, f64) {
        let s = &self.spec;
        let (va, vb) = self.volumes(x);
        let leak = self.n * s.leakage * (p_a - p_b);
        let mut dpa = s.bulk_modulus / va * (q_a_in - self.n * self.area_a * velocity - leak - q_acc);
        let mut dpb =
            if rod_held { 0.0 } else { s.bulk_modulus / vb * (q_b_in + self.n * self.area_b * velocity + leak) };
        dpa = limit_rate(p_a, dpa, s.cavitation_pressure, s.relief_pressure);
        dpb = limit_rate(p_b, dpb, s.cavitation_pressure, s.relief_pressure);
        (dpa, dpb)
    }

    /// Hydraulic stiffness of the lumped cylinders at position x, N/m:
    /// k_h = B·(n A_A)²/V_A + B·(n A_B)²/V_B.
    pub fn stiffness(&self, x: f64) -> f64 {
        let (va, vb) = self.volumes(x);
        let b = self.spec.bulk_modulus;
        b * (self.n * self.area_a).powi(2) / va + b * (self.n * self.area_b).powi(2) / vb
    }
}

/// A pressure at a bound cannot move past it: the rate is cut to zero there (cavitation
/// floor below, relief valve above).
#[inline]
fn limit_rate(p: f64, dp: f64, floor: f64, ceiling: f64) -> f64 {
    if (p <= floor && dp < 0.0) || (p >= ceiling && dp > 0.0) {
        0.0
    } else {
        dp
    }
}

/// Passive ride control hardware.
#[derive(Clone, Debug)]
pub struct Accumulator {
    pub spec: PrcSpec,
    /// Orifice area, m².
    pub area: f64,
}

impl Accumulator {
    pub fn new(spec: &PrcSpec) -> Accumulator {
        Accumulator { area: std::f64::consts::PI * spec.orifice_diameter.powi(2) / 4.0, spec: spec.clone() }
    }

    /// Orifice flow from the piston side to the accumulator, m³/s, for a drop Δp (Pa):
    /// Q = Cd·A·sqrt(2/ρ)·Δp/(Δp² + Δp_lam²)^¼, turbulent (∝ sqrt|Δp|) for |Δp| ≫ Δp_lam,
    /// laminar (∝ Δp) near zero so that it stays smooth and integrable.
    #[inline]
    pub fn orifice_flow(&self, dp: f64) -> f64 {
        if !self.spec.orifice_open {
            return 0.0;
        }
        let s = &self.spec;
        s.discharge_coefficient * self.area * (2.0 / s.oil_density).sqrt() * dp
            / (dp * dp + s.laminar_pressure * s.laminar_pressure).powf(0.25)
    }

    /// Gas (and oil) pressure, Pa gauge, with V_oil (m³) of oil in the accumulator:
    /// (p + p_atm)(V0 − V_oil)^κ = (p0 + p_atm) V0^κ.
    #[inline]
    pub fn pressure(&self, oil_volume: f64) -> f64 {
        let s = &self.spec;
        let gas = (s.gas_volume - oil_volume).max(1e-3 * s.gas_volume);
        (s.precharge + P_ATM) * (s.gas_volume / gas).powf(s.polytropic_exponent) - P_ATM
    }

    /// Oil volume (m³) at which the accumulator holds pressure p (Pa gauge); 0 below precharge.
    pub fn oil_volume_at(&self, p: f64) -> f64 {
        let s = &self.spec;
        if p <= s.precharge {
            return 0.0;
        }
        s.gas_volume * (1.0 - ((s.precharge + P_ATM) / (p + P_ATM)).powf(1.0 / s.polytropic_exponent))
    }

    /// Gas stiffness seen by the piston side, dp/dV_oil, Pa/m³.
    pub fn gas_stiffness(&self, oil_volume: f64) -> f64 {
        let s = &self.spec;
        let gas = s.gas_volume - oil_volume;
        s.polytropic_exponent * (self.pressure(oil_volume) + P_ATM) / gas
    }
}

/// Valve + supply: flow Q (m³/s, positive lowers the boom) follows the command u (V) as
/// K ω_n²/(s² + 2ζω_n s + ω_n²) (eq. 3.51). State (Q, Q̇).
#[inline]
pub fn valve_rates(k: f64, wn: f64, zeta: f64, u: f64, q: f64, qd: f64) -> (f64, f64) {
    (qd, wn * wn * (k * u - q) - 2.0 * zeta * wn * qd)
}
