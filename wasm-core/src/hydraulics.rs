//! Lift cylinders, their chambers, and the passive ride control's orifice and accumulator.
//!
//! Pressures are gauge (Pa above atmosphere); the accumulator's gas law uses absolute
//! pressure. The n cylinders are lumped: they share p_A, p_B and the piston position.

use crate::math as m;
use crate::scenario::{CylinderParams, PrcParams};

/// Atmospheric pressure, Pa (for the gas law).
pub const P_ATM: f64 = 101_325.0;

/// p_knee, gauge pressure below which entrained air and vapour soften the oil, Pa (1 bar
/// gauge, 2 bar absolute; EST, the usual range of effective-bulk-modulus curves).
pub const CAVITATION_KNEE: f64 = 1.0e5;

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
    pub spec: CylinderParams,
}

impl Cylinders {
    pub fn new(spec: &CylinderParams) -> Cylinders {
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
                - s.coulomb_friction * m::tanh(velocity / s.coulomb_velocity))
    }

    /// Chamber volumes (all n cylinders), m³, at piston position x (m):
    /// V_A = n(V_A⁰ + A_A x), V_B = n(V_B⁰ + A_B (stroke − x)) (eqs. 3.47-3.48).
    #[inline]
    pub fn volumes(&self, x: f64) -> (f64, f64) {
        let s = &self.spec;
        (self.n * (s.dead_volume_piston + self.area_a * x), self.n * (s.dead_volume_rod + self.area_b * (s.stroke - x)))
    }

    /// Pressure (Pa gauge) of oil whose volume at 0 bar gauge is V_oil in a chamber of volume V,
    /// through the volumetric strain ε = V_oil/V − 1:
    ///   p = B·ε                                                for p ≥ p_knee,
    ///   p = p_cav + (p_knee − p_cav)·exp((B·ε − p_knee)/(p_knee − p_cav))   below.
    /// Linear (constant bulk modulus B, eq. 3.49) in the working range; below the knee the
    /// effective bulk modulus dp/dε falls toward zero so the pressure approaches the cavitation
    /// floor without crossing it, while the oil volume (the state) keeps its account: a void
    /// opened by an expanding chamber must be compressed away before pressure builds again.
    #[inline]
    pub fn pressure(&self, oil: f64, volume: f64) -> f64 {
        let s = &self.spec;
        let p = s.bulk_modulus * (oil / volume - 1.0);
        if p >= CAVITATION_KNEE {
            p
        } else {
            let span = CAVITATION_KNEE - s.cavitation_pressure;
            s.cavitation_pressure + span * m::exp((p - CAVITATION_KNEE) / span)
        }
    }

    /// Oil volume (at 0 bar gauge) that holds pressure p (Pa gauge) in a chamber of volume V.
    pub fn oil_for_pressure(&self, p: f64, volume: f64) -> f64 {
        let s = &self.spec;
        let b_eps = if p >= CAVITATION_KNEE {
            p
        } else {
            let span = CAVITATION_KNEE - s.cavitation_pressure;
            CAVITATION_KNEE + span * m::ln((p - s.cavitation_pressure).max(1e-9) / span)
        };
        volume * (1.0 + b_eps / s.bulk_modulus)
    }

    /// Chamber pressures (Pa) at piston position x (m) for oil volumes V_oil,A and V_oil,B (m³).
    #[inline]
    pub fn pressures(&self, x: f64, oil_a: f64, oil_b: f64) -> (f64, f64) {
        let (va, vb) = self.volumes(x);
        (self.pressure(oil_a, va), self.pressure(oil_b, vb))
    }

    /// Oil balance of each side (flow continuity, eqs. 3.45-3.46, lumped over n cylinders):
    ///   dV_oil,A/dt = Q_A,in − n k_Li (p_A − p_B) − Q_acc − Q_relief,A
    ///   dV_oil,B/dt = Q_B,in + n k_Li (p_A − p_B) − Q_relief,B
    /// The piston's motion enters through the chamber volumes in [`Self::pressure`].
    #[inline]
    pub fn oil_rates(&self, p_a: f64, p_b: f64, q_a_in: f64, q_b_in: f64, q_acc: f64) -> (f64, f64) {
        let s = &self.spec;
        let leak = self.n * s.leakage * (p_a - p_b);
        (
            q_a_in - leak - q_acc - relief_flow(p_a, s.relief_pressure),
            q_b_in + leak - relief_flow(p_b, s.relief_pressure),
        )
    }
}

/// Relief valve conductance above its cracking pressure, m³/(s·Pa): full pump flow
/// (3.3e-3 m³/s) at 5 bar override. EST (typical direct-acting relief valve).
pub const RELIEF_CONDUCTANCE: f64 = 3.3e-3 / 5e5;

/// Flow through the relief valve to tank, m³/s, at chamber pressure p (Pa gauge).
#[inline]
pub fn relief_flow(p: f64, relief: f64) -> f64 {
    if p > relief {
        RELIEF_CONDUCTANCE * (p - relief)
    } else {
        0.0
    }
}

/// Oil volume, as a fraction of the gas volume V0, below which the bladder's poppet starts to
/// close the oil port: 1 %, EST (the poppet's travel against a bladder nearly fully expanded).
pub const POPPET_CLOSING: f64 = 0.01;

/// Passive ride control hardware.
#[derive(Clone, Debug)]
pub struct Accumulator {
    pub spec: PrcParams,
    /// Orifice area, m².
    pub area: f64,
}

impl Accumulator {
    pub fn new(spec: &PrcParams) -> Accumulator {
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
            / (dp * dp + s.laminar_pressure * s.laminar_pressure).sqrt().sqrt()
    }

    /// Opening (0-1) of the bladder's anti-extrusion poppet for oil leaving the accumulator
    /// with V_oil (m³) of oil left: 1 down to [`POPPET_CLOSING`]·V0, then falling linearly to 0
    /// at V_oil = 0, where the expanded bladder has pushed the poppet onto its seat. Inflow
    /// always passes (the poppet opens to oil coming in).
    #[inline]
    pub fn poppet_opening(&self, oil_volume: f64) -> f64 {
        let closing = POPPET_CLOSING * self.spec.gas_volume;
        if oil_volume >= closing {
            1.0
        } else {
            oil_volume.max(0.0) / closing
        }
    }

    /// Oil flow from the piston side at p_A (Pa gauge) into the accumulator holding V_oil (m³):
    /// the orifice law at Δp = p_A − p_acc, the outflow throttled by the poppet.
    #[inline]
    pub fn flow_in(&self, p_a: f64, oil_volume: f64) -> f64 {
        let q = self.orifice_flow(p_a - self.pressure(oil_volume));
        if q < 0.0 {
            q * self.poppet_opening(oil_volume)
        } else {
            q
        }
    }

    /// Gas (and oil) pressure, Pa gauge, with V_oil (m³) of oil in the accumulator:
    /// (p + p_atm)(V0 − V_oil)^κ = (p0 + p_atm) V0^κ.
    #[inline]
    pub fn pressure(&self, oil_volume: f64) -> f64 {
        let s = &self.spec;
        let gas = (s.gas_volume - oil_volume).max(1e-3 * s.gas_volume);
        (s.precharge + P_ATM) * m::powf(s.gas_volume / gas, s.polytropic_exponent) - P_ATM
    }

    /// Oil volume (m³) at which the accumulator holds pressure p (Pa gauge); 0 below precharge.
    pub fn oil_volume_at(&self, p: f64) -> f64 {
        let s = &self.spec;
        if p <= s.precharge {
            return 0.0;
        }
        s.gas_volume * (1.0 - m::powf((s.precharge + P_ATM) / (p + P_ATM), 1.0 / s.polytropic_exponent))
    }
}

/// Valve + supply: flow Q (m³/s, positive lowers the boom) follows the command u (V) as
/// K ω_n²/(s² + 2ζω_n s + ω_n²) (eq. 3.51). State (Q, Q̇).
#[inline]
pub fn valve_rates(k: f64, wn: f64, zeta: f64, u: f64, q: f64, qd: f64) -> (f64, f64) {
    (qd, wn * wn * (k * u - q) - 2.0 * zeta * wn * qd)
}
