//! Lift cylinders, their chambers, and the passive ride control's orifice and accumulator.
//!
//! Pressures are gauge (Pa above atmosphere); the accumulator's gas law uses absolute
//! pressure. The n cylinders are lumped: they share p_A, p_B and the piston position.

use crate::numerics::lanes::gather;
use crate::numerics::lanes::Real;
use crate::numerics::math as m;
use crate::scenario::{CylinderParams, PrcParams};

/// Atmospheric pressure, Pa (for the gas law).
pub const P_ATM: f64 = 101_325.0;

/// p_knee, gauge pressure below which entrained air and vapour soften the oil, Pa (1 bar
/// gauge, 2 bar absolute; EST, the usual range of effective-bulk-modulus curves).
pub const CAVITATION_KNEE: f64 = 1.0e5;

/// Derived cylinder constants, and the parameters their laws read ([`CylinderParams`], same
/// names and units). Generic over [`Real`] for ensemble lanes; `Cylinders` is one variant.
#[derive(Clone, Debug)]
pub struct Cylinders<R: Real = f64> {
    /// n.
    pub n: R,
    /// A_A, piston area of one cylinder, m².
    pub area_a: R,
    /// A_B, annulus area of one cylinder, m².
    pub area_b: R,
    /// α = A_B/A_A.
    pub alpha: R,
    /// Stroke, m.
    pub stroke: R,
    /// Pin-to-pin length l_cyl⁰ at x_cyl = 0, m.
    pub retracted_length: R,
    /// V_A⁰, V_B⁰: dead volumes of one cylinder, m³.
    pub dead_volume_piston: R,
    pub dead_volume_rod: R,
    /// B, bulk modulus, Pa.
    pub bulk_modulus: R,
    /// Viscous friction of one cylinder, N·s/m.
    pub viscous_friction: R,
    /// Coulomb friction of one cylinder, N, and the reciprocal of its smoothing velocity
    /// v_c, s/m (the force multiplies by it, model 2.2.0).
    pub coulomb_friction: R,
    pub inv_coulomb_velocity: R,
    /// k_Li, internal leakage of one cylinder, m³/(s·Pa).
    pub leakage: R,
    /// Relief cracking pressure, Pa gauge.
    pub relief_pressure: R,
    /// p_cav, cavitation floor, Pa gauge.
    pub cavitation_pressure: R,
}

impl Cylinders {
    pub fn new(spec: &CylinderParams) -> Cylinders {
        let area_a = std::f64::consts::PI * spec.bore * spec.bore / 4.0;
        let area_b = area_a - std::f64::consts::PI * spec.rod * spec.rod / 4.0;
        Cylinders {
            n: spec.count as f64,
            area_a,
            area_b,
            alpha: area_b / area_a,
            stroke: spec.stroke,
            retracted_length: spec.retracted_length,
            dead_volume_piston: spec.dead_volume_piston,
            dead_volume_rod: spec.dead_volume_rod,
            bulk_modulus: spec.bulk_modulus,
            viscous_friction: spec.viscous_friction,
            coulomb_friction: spec.coulomb_friction,
            inv_coulomb_velocity: 1.0 / spec.coulomb_velocity,
            leakage: spec.leakage,
            relief_pressure: spec.relief_pressure,
            cavitation_pressure: spec.cavitation_pressure,
        }
    }

    /// Oil volume (at 0 bar gauge) that holds pressure p (Pa gauge) in a chamber of volume V.
    pub fn oil_for_pressure(&self, p: f64, volume: f64) -> f64 {
        let b_eps = if p >= CAVITATION_KNEE {
            p
        } else {
            let span = CAVITATION_KNEE - self.cavitation_pressure;
            CAVITATION_KNEE + span * m::ln((p - self.cavitation_pressure).max(1e-9) / span)
        };
        volume * (1.0 + b_eps / self.bulk_modulus)
    }
}

impl<R: Real> Cylinders<R> {
    /// The cylinders of `R::LANES` variants side by side, lane i from `each[i]`.
    pub fn gather(each: &[&Cylinders]) -> Cylinders<R> {
        gather!(each => Cylinders {
            n, area_a, area_b, alpha, stroke, retracted_length, dead_volume_piston, dead_volume_rod, bulk_modulus,
            viscous_friction, coulomb_friction, inv_coulomb_velocity, leakage, relief_pressure, cavitation_pressure,
        })
    }

    /// Hydraulic force minus friction, N, for chamber pressures (Pa) and piston velocity (m/s).
    #[inline(always)]
    pub fn force(&self, p_a: R, p_b: R, velocity: R) -> R {
        self.n
            * (p_a * self.area_a
                - p_b * self.area_b
                - self.viscous_friction * velocity
                - self.coulomb_friction * (velocity * self.inv_coulomb_velocity).tanh())
    }

    /// Chamber volumes (all n cylinders), m³, at piston position x (m):
    /// V_A = n(V_A⁰ + A_A x), V_B = n(V_B⁰ + A_B (stroke − x)) (eqs. 3.47-3.48).
    #[inline(always)]
    pub fn volumes(&self, x: R) -> (R, R) {
        (
            self.n * (self.dead_volume_piston + self.area_a * x),
            self.n * (self.dead_volume_rod + self.area_b * (self.stroke - x)),
        )
    }

    /// Pressure (Pa gauge) of oil whose volume at 0 bar gauge is V_oil in a chamber of volume V,
    /// through the volumetric strain ε = V_oil/V − 1:
    ///   p = B·ε                                                for p ≥ p_knee,
    ///   p = p_cav + (p_knee − p_cav)·exp((B·ε − p_knee)/(p_knee − p_cav))   below.
    /// Linear (constant bulk modulus B, eq. 3.49) in the working range; below the knee the
    /// effective bulk modulus dp/dε falls toward zero so the pressure approaches the cavitation
    /// floor without crossing it, while the oil volume (the state) keeps its account: a void
    /// opened by an expanding chamber must be compressed away before pressure builds again.
    #[inline(always)]
    pub fn pressure(&self, oil: R, volume: R) -> R {
        let p = self.bulk_modulus * (oil / volume - 1.0);
        R::select_with(
            p.ge(R::splat(CAVITATION_KNEE)),
            || p,
            || {
                let span = R::splat(CAVITATION_KNEE) - self.cavitation_pressure;
                self.cavitation_pressure + span * ((p - CAVITATION_KNEE) / span).exp()
            },
        )
    }

    /// Chamber pressures (Pa) at piston position x (m) for oil volumes V_oil,A and V_oil,B (m³).
    #[inline(always)]
    pub fn pressures(&self, x: R, oil_a: R, oil_b: R) -> (R, R) {
        let (va, vb) = self.volumes(x);
        (self.pressure(oil_a, va), self.pressure(oil_b, vb))
    }

    /// Oil balance of each side (flow continuity, eqs. 3.45-3.46, lumped over n cylinders):
    ///   dV_oil,A/dt = Q_A,in − n k_Li (p_A − p_B) − Q_acc − Q_relief,A
    ///   dV_oil,B/dt = Q_B,in + n k_Li (p_A − p_B) − Q_relief,B
    /// The piston's motion enters through the chamber volumes in [`Self::pressure`].
    #[inline(always)]
    pub fn oil_rates(&self, p_a: R, p_b: R, q_a_in: R, q_b_in: R, q_acc: R) -> (R, R) {
        let leak = self.n * self.leakage * (p_a - p_b);
        (
            q_a_in - leak - q_acc - relief_flow(p_a, self.relief_pressure),
            q_b_in + leak - relief_flow(p_b, self.relief_pressure),
        )
    }
}

/// Relief valve conductance above its cracking pressure, m³/(s·Pa): full pump flow
/// (3.3e-3 m³/s) at 5 bar override. EST (typical direct-acting relief valve).
pub const RELIEF_CONDUCTANCE: f64 = 3.3e-3 / 5e5;

/// Flow through the relief valve to tank, m³/s, at chamber pressure p (Pa gauge).
#[inline(always)]
pub fn relief_flow<R: Real>(p: R, relief: R) -> R {
    R::select_with(p.gt(relief), || (p - relief) * RELIEF_CONDUCTANCE, || R::splat(0.0))
}

/// Oil volume, as a fraction of the gas volume V0, below which the bladder's poppet starts to
/// close the oil port: 1 %, EST (the poppet's travel against a bladder nearly fully expanded).
pub const POPPET_CLOSING: f64 = 0.01;

/// ln(1 − [`POPPET_CLOSING`]): the gas state s = ln(V_gas/V0) above which the poppet closes.
/// A literal because `ln` is not `const`; a test holds it to libm's bits.
pub const LN_POPPET_OPEN: f64 = -0.01005033585350145;

/// Floor of the gas volume in the gas law, as a fraction of V0 (a numerical guard, never
/// reached: the gas would be at about 16 000 times its precharge).
pub const GAS_VOLUME_FLOOR: f64 = 1e-3;

/// ln [`GAS_VOLUME_FLOOR`], the floor of the gas state s in the gas law (libm's bits, tested).
pub const LN_GAS_VOLUME_FLOOR: f64 = -6.907755278982137;

/// Passive ride control hardware: the orifice and the accumulator, with the parameters their
/// laws read ([`PrcParams`], same names and units). Generic over [`Real`] for ensemble lanes.
///
/// The accumulator's state is its gas volume in logarithms, s = ln(V_gas/V0) (–; 0 empty,
/// negative as oil comes in; V_oil = V0·(1 − e^s)): the gas law is then one exponential of
/// the state, p + p_atm = (p0 + p_atm)·e^(−κs), and ds/dt = −Q_acc/V_gas (docs/model.md §4.5).
#[derive(Clone, Debug)]
pub struct Accumulator<R: Real = f64> {
    /// Orifice area, m².
    pub area: R,
    /// Whether the orifice is open (the same in every lane).
    pub orifice_open: bool,
    /// C_d, –.
    pub discharge_coefficient: R,
    /// ρ, kg/m³.
    pub oil_density: R,
    /// Δp_lam, the laminar-turbulent transition, Pa.
    pub laminar_pressure: R,
    /// V0, gas volume at precharge, m³.
    pub gas_volume: R,
    /// p0, precharge, Pa gauge.
    pub precharge: R,
    /// κ, polytropic exponent, –.
    pub polytropic_exponent: R,
}

impl Accumulator {
    pub fn new(spec: &PrcParams) -> Accumulator {
        Accumulator {
            area: std::f64::consts::PI * spec.orifice_diameter.powi(2) / 4.0,
            orifice_open: spec.orifice_open,
            discharge_coefficient: spec.discharge_coefficient,
            oil_density: spec.oil_density,
            laminar_pressure: spec.laminar_pressure,
            gas_volume: spec.gas_volume,
            precharge: spec.precharge,
            polytropic_exponent: spec.polytropic_exponent,
        }
    }

    /// The gas state s = ln(V_gas/V0) (–) at which the accumulator holds pressure p (Pa
    /// gauge): ln((p0 + p_atm)/(p + p_atm))/κ; 0 (empty) at or below precharge.
    pub fn state_at(&self, p: f64) -> f64 {
        if p <= self.precharge {
            return 0.0;
        }
        m::ln((self.precharge + P_ATM) / (p + P_ATM)) / self.polytropic_exponent
    }

    /// Oil volume (m³) in the accumulator at gas state s: V0·(1 − e^s).
    pub fn oil_volume(&self, s: f64) -> f64 {
        self.gas_volume * (1.0 - m::exp(s))
    }
}

impl<R: Real> Accumulator<R> {
    /// The accumulators of `R::LANES` variants side by side, lane i from `each[i]` (all with
    /// the orifice open or all closed).
    pub fn gather(each: &[&Accumulator]) -> Accumulator<R> {
        gather!(each => Accumulator {
            area, discharge_coefficient, oil_density, laminar_pressure, gas_volume, precharge,
            polytropic_exponent,
        }; with: { orifice_open: each[0].orifice_open })
    }

    /// Orifice flow from the piston side to the accumulator, m³/s, for a drop Δp (Pa):
    /// Q = Cd·A·sqrt(2/ρ)·Δp/(Δp² + Δp_lam²)^¼, turbulent (∝ sqrt|Δp|) for |Δp| ≫ Δp_lam,
    /// laminar (∝ Δp) near zero so that it stays smooth and integrable.
    #[inline(always)]
    pub fn orifice_flow(&self, dp: R) -> R {
        if !self.orifice_open {
            return R::splat(0.0);
        }
        self.discharge_coefficient * self.area * (R::splat(2.0) / self.oil_density).sqrt() * dp
            / (dp * dp + self.laminar_pressure * self.laminar_pressure).sqrt().sqrt()
    }

    /// Opening (0-1) of the bladder's anti-extrusion poppet for oil leaving the accumulator
    /// at gas state s holding 1/V_gas (1/m³, [`Self::gas`]), i.e. V_oil = V0 − V_gas of oil
    /// left: 1 down to V_oil = [`POPPET_CLOSING`]·V0, then falling linearly to 0 at V_oil = 0,
    /// where the expanded bladder has pushed the poppet onto its seat. Inflow always passes
    /// (the poppet opens to oil coming in).
    #[inline(always)]
    pub fn poppet_opening(&self, s: R, per_gas_volume: R) -> R {
        R::select_with(
            s.le(R::splat(LN_POPPET_OPEN)),
            || R::splat(1.0),
            || (R::splat(1.0) - R::splat(1.0) / (per_gas_volume * self.gas_volume)).max(R::splat(0.0)) / POPPET_CLOSING,
        )
    }

    /// Oil flow from the piston side at p_A (Pa gauge) into the accumulator at gas state s
    /// with p_acc and 1/V_gas from [`Self::gas`]: the orifice law at Δp = p_A − p_acc, the
    /// outflow throttled by the poppet.
    #[inline(always)]
    pub fn flow_in(&self, p_a: R, (p_acc, per_gas_volume): (R, R), s: R) -> R {
        let q = self.orifice_flow(p_a - p_acc);
        R::select_with(q.lt(R::splat(0.0)), || q * self.poppet_opening(s, per_gas_volume), || q)
    }

    /// Gas (and oil) pressure, Pa gauge, at gas state s = ln(V_gas/V0):
    /// (p + p_atm)·V_gas^κ = (p0 + p_atm)·V0^κ, so p + p_atm = (p0 + p_atm)·e^(−κs), with
    /// V_gas ≥ [`GAS_VOLUME_FLOOR`]·V0.
    #[inline(always)]
    pub fn pressure(&self, s: R) -> R {
        let s = s.max(R::splat(LN_GAS_VOLUME_FLOOR));
        self.pressure_of(((-s) * self.polytropic_exponent).exp())
    }

    /// p (Pa gauge) from the compression e^(−κs): (p0 + p_atm)·e^(−κs) − p_atm.
    #[inline(always)]
    fn pressure_of(&self, compression: R) -> R {
        (self.precharge + P_ATM) * compression - P_ATM
    }

    /// The gas at state s: its pressure ([`Self::pressure`], Pa gauge) and 1/V_gas =
    /// e^(−s)/V0 (1/m³, for [`Self::state_rate`]). Two exponentials of the state alone, in
    /// one call: the accumulator's loop (gas state → pressure → orifice flow → gas state)
    /// waits on the pressure's at every integrator stage, and a logarithm ahead of it (an
    /// oil-volume state) made that chain half as long again (docs/model.md §4.5, §12.4 at 2.5.0).
    #[inline(always)]
    pub fn gas(&self, s: R) -> (R, R) {
        let s = s.max(R::splat(LN_GAS_VOLUME_FLOOR));
        let (compression, per_v0) = R::exp_pair((-s) * self.polytropic_exponent, -s);
        (self.pressure_of(compression), per_v0 / self.gas_volume)
    }

    /// ds/dt (1/s) for an oil flow Q_acc (m³/s) into the accumulator holding 1/V_gas
    /// (1/m³, from [`Self::gas`]): −Q_acc/V_gas.
    #[inline(always)]
    pub fn state_rate(&self, q_acc: R, per_gas_volume: R) -> R {
        -(q_acc * per_gas_volume)
    }
}

/// Valve + supply: flow Q (m³/s, positive lowers the boom) follows the command u (V) as
/// K ω_n²/(s² + 2ζω_n s + ω_n²) (eq. 3.51). State (Q, Q̇).
#[inline(always)]
pub fn valve_rates<R: Real>(k: R, wn: R, zeta: R, u: R, q: R, qd: R) -> (R, R) {
    (qd, wn * wn * (k * u - q) - zeta * 2.0 * wn * qd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_logarithm_literals_are_libms_bits() {
        assert_eq!(LN_POPPET_OPEN.to_bits(), m::ln(1.0 - POPPET_CLOSING).to_bits());
        assert_eq!(LN_GAS_VOLUME_FLOOR.to_bits(), m::ln(GAS_VOLUME_FLOOR).to_bits());
    }

    fn accumulator() -> Accumulator {
        Accumulator::new(&crate::presets::case1().prc)
    }

    #[test]
    fn the_gas_state_holds_the_polytropic_law() {
        let a = accumulator();
        for p in [a.precharge * 1.01, 39.24e5, 80e5, 250e5] {
            let s = a.state_at(p);
            assert!(s < 0.0);
            // (p + p_atm)·V_gas^κ is the precharge's (p0 + p_atm)·V0^κ.
            let v_gas = a.gas_volume - a.oil_volume(s);
            let invariant = (a.pressure(s) + P_ATM) * v_gas.powf(a.polytropic_exponent);
            let want = (a.precharge + P_ATM) * a.gas_volume.powf(a.polytropic_exponent);
            assert!((invariant / want - 1.0).abs() < 1e-13, "at {p} Pa: {invariant} vs {want}");
            assert!((a.pressure(s) / p - 1.0).abs() < 1e-13);
        }
        assert_eq!(a.state_at(a.precharge), 0.0);
        assert_eq!(a.pressure(0.0), a.precharge);
        assert_eq!(a.oil_volume(0.0), 0.0);
    }

    #[test]
    fn the_gas_state_moves_with_the_oil_flow() {
        // d V_oil/dt = (dV_oil/ds)·ds/dt must be the flow in, Q_acc.
        let a = accumulator();
        let q = 2.5e-3;
        for p in [a.precharge * 1.2, 39.24e5, 150e5] {
            let s = a.state_at(p);
            let h = 1e-7;
            let dv_ds = (a.oil_volume(s + h) - a.oil_volume(s - h)) / (2.0 * h);
            let dv_dt = dv_ds * a.state_rate(q, a.gas(s).1);
            assert!((dv_dt / q - 1.0).abs() < 1e-8, "at {p} Pa: {dv_dt} vs {q}");
        }
    }

    #[test]
    fn the_poppet_closes_over_the_last_percent_of_oil() {
        let a = accumulator();
        let opening = |oil_fraction: f64| {
            let s = m::ln(1.0 - oil_fraction);
            a.poppet_opening(s, a.gas(s).1)
        };
        assert_eq!(opening(0.5), 1.0);
        assert_eq!(opening(POPPET_CLOSING), 1.0);
        assert!((opening(0.005) - 0.5).abs() < 1e-12);
        assert_eq!(opening(0.0), 0.0);
        assert_eq!(opening(-1e-6), 0.0, "gas past V0: closed");
        // Inflow passes whatever the opening; outflow of an empty accumulator does not.
        assert!(a.flow_in(50e5, a.gas(0.0), 0.0) > 0.0);
        assert_eq!(a.flow_in(10e5, a.gas(0.0), 0.0), 0.0);
    }
}
