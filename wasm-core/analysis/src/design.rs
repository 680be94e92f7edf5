//! Controller design tools: polynomials, transfer functions, the linear hydraulic plant of
//! thesis section 4.3 (G(s), eq. 4.12) and its filter-modified forms (eqs. 4.14-4.17), root
//! loci over K_f for a set of τ, and the locked-boom rigid-body modes.

use nalgebra::{Complex, DMatrix};
use ridelab_model::numerics::integrate::RunError;
use ridelab_model::physics::hydraulics::Cylinders;
use ridelab_model::physics::plant::{ix, Circuit, Plant, N};
use ridelab_model::physics::vehicle::{mass_matrix, Kinematics};
use ridelab_model::scenario::{FilterKind, Scenario};
use serde::Serialize;

/// A real polynomial, coefficients in descending powers: c[0] sⁿ + … + c[n].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Poly(pub Vec<f64>);

impl Poly {
    pub fn degree(&self) -> usize {
        self.0.len().saturating_sub(1)
    }
    /// Drop leading (near-)zero coefficients.
    pub(crate) fn trimmed(&self) -> Poly {
        let scale = self.0.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let first = self.0.iter().position(|c| c.abs() > 1e-14 * scale).unwrap_or(self.0.len().saturating_sub(1));
        Poly(self.0[first..].to_vec())
    }
    pub fn add(&self, o: &Poly) -> Poly {
        let n = self.0.len().max(o.0.len());
        let mut c = vec![0.0; n];
        for (i, v) in self.0.iter().enumerate() {
            c[n - self.0.len() + i] += v;
        }
        for (i, v) in o.0.iter().enumerate() {
            c[n - o.0.len() + i] += v;
        }
        Poly(c)
    }
    pub(crate) fn mul(&self, o: &Poly) -> Poly {
        let mut c = vec![0.0; self.0.len() + o.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            for (j, b) in o.0.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly(c)
    }
    pub fn scale(&self, k: f64) -> Poly {
        Poly(self.0.iter().map(|c| c * k).collect())
    }
    /// p(s) at complex s (Horner).
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        self.0.iter().fold(Complex::new(0.0, 0.0), |acc, c| acc * s + c)
    }
    /// Roots, as the eigenvalues of the companion matrix (nalgebra).
    pub fn roots(&self) -> Vec<Complex<f64>> {
        let p = self.trimmed();
        let n = p.degree();
        if n == 0 {
            return Vec::new();
        }
        let lead = p.0[0];
        let mut m = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            m[(0, j)] = -p.0[j + 1] / lead;
        }
        for i in 1..n {
            m[(i, i - 1)] = 1.0;
        }
        let mut r: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
        r.sort_by(|a, b| a.re.partial_cmp(&b.re).unwrap().then(a.im.partial_cmp(&b.im).unwrap()));
        r
    }
    /// The monic polynomial with these roots (complex roots in conjugate pairs).
    pub fn from_roots(roots: &[Complex<f64>]) -> Poly {
        let mut c = vec![Complex::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
            for (i, v) in c.iter().enumerate() {
                next[i] += v;
                next[i + 1] -= v * r;
            }
            c = next;
        }
        Poly(c.iter().map(|z| z.re).collect())
    }
}

/// A transfer function num(s)/den(s).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TransferFunction {
    pub num: Poly,
    pub den: Poly,
}

impl TransferFunction {
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        self.num.eval(s) / self.den.eval(s)
    }
    pub fn poles(&self) -> Vec<Complex<f64>> {
        self.den.roots()
    }
}

/// Which moving mass the linear hydraulic plant carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantMass {
    /// m_p: the pistons alone (n·m_p), as in the thesis's eq. 4.3.
    Piston,
    /// The implement's inertia about D reflected to the piston, J_D/(dl/dθ)², plus the pistons:
    /// the mass the cylinders actually move on the machine.
    Reflected,
}

/// Constants of the linear hydraulic plant at the static state of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HydraulicPlant {
    /// m, kg.
    pub mass: f64,
    /// f_v (all n cylinders), N·s/m.
    pub friction: f64,
    /// n·A_A, m².
    pub area: f64,
    /// O = B/V_A + α² B/V_B (eq. 4.9 with C_H = V/B), Pa/m³.
    pub o: f64,
    /// G(s) = p_L/Q_A (eq. 4.12), Pa/(m³/s).
    pub g: TransferFunction,
}

/// The static piston position (m) and dl/dθ_rel (m/rad) for a scenario.
fn static_geometry(s: &Scenario) -> Result<(f64, f64, f64), RunError> {
    let plant = Plant::new(s, Circuit::Valve);
    let x = plant.equilibrium(s.cylinder.rod_pressure_static)?;
    let xc = plant.piston_position(&x);
    let h = 1e-6;
    let mut xp = x;
    xp[ix::THETA2] += h;
    let mut xm = x;
    xm[ix::THETA2] -= h;
    let dl = (plant.piston_position(&xp) - plant.piston_position(&xm)) / (2.0 * h);
    let b = &plant.body;
    let j_d = b.j2 + b.m2 * (b.g_d[0] * b.g_d[0] + b.g_d[1] * b.g_d[1]);
    Ok((xc, dl, j_d))
}

/// The linear hydraulic plant of section 4.3, leakage neglected (as the thesis does):
/// s·p_L = O(Q_A − nA_A v), m v̇ = nA_A p_L − f_v v − F_cyl ⇒
/// G(s) = (m s + f_v) O / (m s² + f_v s + (nA_A)² O), at the scenario's static state.
pub fn hydraulic_plant(s: &Scenario, mass: PlantMass) -> Result<HydraulicPlant, RunError> {
    let (x0, dl, j_d) = static_geometry(s)?;
    let cyl = Cylinders::new(&s.cylinder);
    let m = match mass {
        PlantMass::Piston => cyl.n * s.cylinder.piston_mass,
        // The pistons are already lumped into the implement (J_D includes them).
        PlantMass::Reflected => j_d / (dl * dl),
    };
    Ok(HydraulicPlant::at(&cyl, x0, m))
}

impl HydraulicPlant {
    /// G(s) for cylinders at piston position x0 (m) moving a mass m (kg).
    pub fn at(cyl: &Cylinders, x0: f64, m: f64) -> HydraulicPlant {
        let (va, vb) = cyl.volumes(x0);
        let beta = cyl.bulk_modulus;
        let o = beta / va + cyl.alpha * cyl.alpha * beta / vb;
        let f = cyl.n * cyl.viscous_friction;
        let a = cyl.n * cyl.area_a;
        let g = TransferFunction { num: Poly(vec![m * o, f * o]), den: Poly(vec![m, f, a * a * o]) };
        HydraulicPlant { mass: m, friction: f, area: a, o, g }
    }
}

/// G'(s) of the root-locus form 1 + K_f·G'(s) = 0 for a filter of time constant τ
/// (eqs. 4.14-4.17), with the valve's static gain K (m³/(s·V)) so that K_f is in the
/// controller's units (V/Pa, V·s/Pa):
///   low-pass:  G' = K (m s + f) O / ((τs + 1)(m s² + f s + A²O))
///   high-pass: G' = K (m s² + f s) O / ((τs + 1)(m s² + f s + A²O))
/// With `valve_dynamics`, the valve's ω_n²/(s² + 2ζω_n s + ω_n²) multiplies G'.
pub fn loop_transfer(
    p: &HydraulicPlant,
    s: &Scenario,
    filter: FilterKind,
    tau: f64,
    valve_dynamics: bool,
) -> TransferFunction {
    let (m, f, a, o) = (p.mass, p.friction, p.area, p.o);
    let k = s.valve.flow_gain;
    let num = match filter {
        FilterKind::LowPass => Poly(vec![m * o, f * o]),
        FilterKind::HighPass => Poly(vec![m * o, f * o, 0.0]),
    }
    .scale(k);
    let mut den = Poly(vec![tau, 1.0]).mul(&Poly(vec![m, f, a * a * o]));
    let mut num = num;
    if valve_dynamics {
        let wn = s.valve.natural_frequency;
        let z = s.valve.damping_ratio;
        num = num.scale(wn * wn);
        den = den.mul(&Poly(vec![1.0, 2.0 * z * wn, wn * wn]));
    }
    TransferFunction { num, den }
}

/// The gain margin the design tools give the pressure loop, and a warning's threshold: the
/// presets keep 6 dB (every loop gain doubled, the loop still settles; docs/results.md).
pub const MIN_GAIN_MARGIN_DB: f64 = 6.0;

/// The pressure loop's stability limit in the frequency domain.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GainMargin {
    /// K_f at which the filter loop reaches the limit of stability, in K_f's units (V·s/Pa
    /// for the high-pass, V/Pa for the low-pass), for the scenario's lowering/raising gains.
    pub critical_gain: f64,
    /// 20·log10(critical K_f / K_f), dB: 6 dB means the gain may double before the loop
    /// oscillates; negative, past the limit.
    pub margin_db: f64,
    /// Frequency at which it would oscillate there (the phase crossover), Hz.
    pub frequency: f64,
}

/// The pressure loop's gain margin: the loop K_f·g·G'(jω)·e^(−jωT_s/2) (the filter, the
/// valve's second-order lag, the linear hydraulic plant with the implement's reflected mass,
/// and the sample-and-hold's half-sample delay), g the larger of the lowering and raising
/// gains (the side that limits), reaches −1 at the phase crossover below the controller's
/// Nyquist frequency where its magnitude is largest. None when the loop has no crossover
/// there (no finite gain makes it oscillate).
pub fn gain_margin(s: &Scenario) -> Result<Option<GainMargin>, RunError> {
    let side = s.arc.lowering_gain.max(s.arc.raising_gain);
    // A loop with no gain has no margin to speak of (and no finite one).
    if !(side > 0.0 && s.arc.filter_gain > 0.0) {
        return Ok(None);
    }
    let plant = hydraulic_plant(s, PlantMass::Reflected)?;
    let g = loop_transfer(&plant, s, s.arc.filter, s.arc.filter_tau, true);
    let delay = 0.5 * s.arc.sample_time;
    let at = |w: f64| g.eval(Complex::new(0.0, w)) * Complex::from_polar(1.0, -w * delay);
    // Crossings of the negative real axis on a log grid (0.1 Hz to Nyquist, about 170 points
    // a decade: the loop's phase turns far slower than that), refined by bisection on the
    // imaginary part's sign change.
    let (w0, w1) = (2.0 * std::f64::consts::PI * 0.1, std::f64::consts::PI / s.arc.sample_time);
    let n = 600;
    let w_at = |i: usize| w0 * (w1 / w0).powf(i as f64 / n as f64);
    let mut best: Option<(f64, f64)> = None; // (critical K of the loop, ω)
    let mut prev = at(w_at(0));
    for i in 1..=n {
        let cur = at(w_at(i));
        if (prev.im < 0.0) != (cur.im < 0.0) {
            let (mut a, mut b) = (w_at(i - 1), w_at(i));
            let sign_a = prev.im < 0.0;
            for _ in 0..60 {
                let m = (a * b).sqrt();
                if (at(m).im < 0.0) == sign_a {
                    a = m;
                } else {
                    b = m;
                }
            }
            let w = (a * b).sqrt();
            let l = at(w);
            if l.re < 0.0 {
                let k = -1.0 / l.re;
                if best.is_none_or(|(kb, _)| k < kb) {
                    best = Some((k, w));
                }
            }
        }
        prev = cur;
    }
    Ok(best
        .map(|(k, w)| {
            let critical_gain = k / side;
            GainMargin {
                critical_gain,
                margin_db: 20.0 * (critical_gain / s.arc.filter_gain).log10(),
                frequency: w / (2.0 * std::f64::consts::PI),
            }
        })
        .filter(|g| g.critical_gain.is_finite() && g.margin_db.is_finite()))
}

/// Closed-loop poles of 1 + K_f·G'(s) = 0: roots of den + K_f·num.
pub fn closed_loop_poles(g: &TransferFunction, kf: f64) -> Vec<Complex<f64>> {
    g.den.add(&g.num.scale(kf)).roots()
}

/// Damping ratio of the least-damped oscillatory pole (1 if none oscillates).
pub fn dominant_damping(poles: &[Complex<f64>]) -> f64 {
    poles.iter().filter(|p| p.im.abs() > 1e-9 * p.norm().max(1e-300)).map(|p| -p.re / p.norm()).fold(1.0, f64::min)
}

/// One τ's root locus.
#[derive(Clone, Debug, Serialize)]
pub struct LocusBranch {
    /// τ, s.
    pub tau: f64,
    /// K_f values swept (V/Pa or V·s/Pa).
    pub gains: Vec<f64>,
    /// Closed-loop poles for each gain, [re, im] rad/s.
    pub poles: Vec<Vec<[f64; 2]>>,
    /// K_f that maximises the dominant damping ratio, and that ratio.
    pub best_gain: f64,
    pub best_damping: f64,
}

/// Root loci over K_f (log-spaced between `k_min` and `k_max`, `count` values) for each τ,
/// and for each τ the K_f that maximises the damping ratio of the dominant pair (refined by
/// golden-section search around the best sampled gain).
pub fn root_locus(
    g_of_tau: impl Fn(f64) -> TransferFunction,
    taus: &[f64],
    k_min: f64,
    k_max: f64,
    count: usize,
) -> Vec<LocusBranch> {
    taus.iter()
        .map(|&tau| {
            let g = g_of_tau(tau);
            let count = count.max(2);
            let ratio = (k_max / k_min).powf(1.0 / (count - 1) as f64);
            let gains: Vec<f64> = (0..count).map(|i| k_min * ratio.powi(i as i32)).collect();
            let mut poles = Vec::with_capacity(count);
            let mut best = (0usize, f64::NEG_INFINITY);
            for (i, &k) in gains.iter().enumerate() {
                let p = closed_loop_poles(&g, k);
                let stable = p.iter().all(|z| z.re < 0.0);
                let z = if stable { dominant_damping(&p) } else { f64::NEG_INFINITY };
                if z > best.1 {
                    best = (i, z);
                }
                poles.push(p.iter().map(|z| [z.re, z.im]).collect());
            }
            // Golden-section refinement on log K between the neighbours of the best sample.
            let lo = gains[best.0.saturating_sub(1)].ln();
            let hi = gains[(best.0 + 1).min(count - 1)].ln();
            let damping = |lk: f64| {
                let p = closed_loop_poles(&g, lk.exp());
                if p.iter().all(|z| z.re < 0.0) {
                    dominant_damping(&p)
                } else {
                    f64::NEG_INFINITY
                }
            };
            let (mut a, mut b) = (lo, hi);
            let phi = 0.5 * (5f64.sqrt() - 1.0);
            for _ in 0..60 {
                let c = b - phi * (b - a);
                let d = a + phi * (b - a);
                if damping(c) >= damping(d) {
                    b = d;
                } else {
                    a = c;
                }
            }
            let lk = 0.5 * (a + b);
            let (best_gain, best_damping) =
                if damping(lk) >= best.1 { (lk.exp(), damping(lk)) } else { (gains[best.0], best.1) };
            LocusBranch { tau, gains, poles, best_gain, best_damping }
        })
        .collect()
}

/// Undamped natural frequencies (Hz, ascending) of the machine on its tires with the boom
/// locked to the chassis (θ2 − θ1 fixed): the linearisation of the model's own forces about
/// its static equilibrium in (x_H, y_H, θ), K = −∂Q_r/∂z, M_r = Tᵀ M T, solving
/// det(K − ω² M_r) = 0.
pub fn locked_boom_modes(s: &Scenario) -> Result<Vec<f64>, RunError> {
    let plant = Plant::new(s, Circuit::Valve);
    let x0 = plant.equilibrium(s.cylinder.rod_pressure_static)?;
    // Reduced generalized force: Q_r = Tᵀ M q̈ with T = [e_x, e_y, e_θ1 + e_θ2].
    let forces = |z: [f64; 3]| -> [f64; 3] {
        let mut x = x0;
        x[ix::X_H] += z[0];
        x[ix::Y_H] += z[1];
        x[ix::THETA1] += z[2];
        x[ix::THETA2] += z[2];
        let mut dx = [0.0; N];
        plant.rates(0.0, &x, 0.0, &mut dx, None);
        let q = [x[0], x[1], x[2], x[3]];
        let k = Kinematics::new(&plant.body, &q, &[0.0; 4]);
        let m = mass_matrix(&plant.body, &k);
        let qdd = nalgebra::Vector4::new(dx[ix::VX_H], dx[ix::VY_H], dx[ix::OMEGA1], dx[ix::OMEGA2]);
        let qf = m * qdd;
        [qf[0], qf[1], qf[2] + qf[3]]
    };
    let h = [1e-6, 1e-6, 1e-6];
    let mut kmat = nalgebra::Matrix3::<f64>::zeros();
    for j in 0..3 {
        let mut zp = [0.0; 3];
        zp[j] = h[j];
        let mut zm = [0.0; 3];
        zm[j] = -h[j];
        let (fp, fm) = (forces(zp), forces(zm));
        for i in 0..3 {
            kmat[(i, j)] = -(fp[i] - fm[i]) / (2.0 * h[j]);
        }
    }
    let kmat = 0.5 * (kmat + kmat.transpose());
    let q = [x0[0], x0[1], x0[2], x0[3]];
    let k = Kinematics::new(&plant.body, &q, &[0.0; 4]);
    let m4 = mass_matrix(&plant.body, &k);
    let t = nalgebra::Matrix4x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0);
    let mr = t.transpose() * m4 * t;
    let l = mr.cholesky().ok_or_else(|| RunError::Equilibrium { reason: "singular mass matrix".into() })?;
    let linv = l.l().try_inverse().unwrap();
    let a = linv * kmat * linv.transpose();
    let eig = nalgebra::SymmetricEigen::new(a);
    let mut f: Vec<f64> = eig.eigenvalues.iter().map(|w2| w2.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
    f.sort_by(|a, b| a.partial_cmp(b).unwrap());
    Ok(f)
}

/// Eigenvalues (rad/s) of the boom on a chassis held still: the plant linearised about its
/// static equilibrium in the implement's and the hydraulics' states (θ2, θ̇2, oil volumes,
/// the accumulator's gas state), chassis states frozen. Integrator-like eigenvalues (|λ| < 1e-6 rad/s)
/// of states the circuit does not use are dropped.
pub fn boom_eigenvalues(s: &Scenario, circuit: Circuit) -> Result<Vec<Complex<f64>>, RunError> {
    let plant = Plant::new(s, circuit);
    let x0 = plant.equilibrium(s.cylinder.rod_pressure_static)?;
    let idx = [ix::THETA2, ix::OMEGA2, ix::OIL_A, ix::OIL_B, ix::ACC_GAS];
    let n = idx.len();
    let mut a = DMatrix::<f64>::zeros(n, n);
    // With the chassis held, the implement's own equation gives θ̈2 = Q_θ2 / M₄₄ (M₄₄ = J2 +
    // m2|r_GD|² = J_D): the generalized force is recovered from the model as M·q̈.
    let rates_held = |x: &[f64; N], out: &mut [f64; N]| {
        plant.rates(0.0, x, 0.0, out, None);
        let q = [x[0], x[1], x[2], x[3]];
        let k = Kinematics::new(&plant.body, &q, &[x[4], x[5], x[6], x[7]]);
        let m = mass_matrix(&plant.body, &k);
        let qdd = nalgebra::Vector4::new(out[ix::VX_H], out[ix::VY_H], out[ix::OMEGA1], out[ix::OMEGA2]);
        let qf = m * qdd;
        out[ix::OMEGA2] = qf[3] / m[(3, 3)];
    };
    for (j, &sj) in idx.iter().enumerate() {
        let h = match sj {
            ix::THETA2 | ix::ACC_GAS => 1e-7,
            ix::OMEGA2 => 1e-6,
            _ => 1e-10,
        };
        let mut xp = x0;
        xp[sj] += h;
        let mut xm = x0;
        xm[sj] -= h;
        let (mut fp, mut fm) = ([0.0; N], [0.0; N]);
        rates_held(&xp, &mut fp);
        rates_held(&xm, &mut fm);
        for (i, &si) in idx.iter().enumerate() {
            // With the chassis held, θ̇2's rate is the implement's angular acceleration.
            a[(i, j)] = (fp[si] - fm[si]) / (2.0 * h);
        }
    }
    Ok(a.complex_eigenvalues().iter().copied().filter(|l| l.norm() > 1e-6).collect())
}

/// The boom's natural frequency on a held chassis, Hz, and its damping ratio: the
/// oscillatory eigenvalue pair of [`boom_eigenvalues`] with the lowest |λ|.
pub fn boom_natural_frequency(s: &Scenario, circuit: Circuit) -> Result<Option<(f64, f64)>, RunError> {
    let ev = boom_eigenvalues(s, circuit)?;
    Ok(ev
        .iter()
        .filter(|l| l.im > 1e-9)
        .min_by(|a, b| a.norm().partial_cmp(&b.norm()).unwrap())
        .map(|l| (l.norm() / (2.0 * std::f64::consts::PI), -l.re / l.norm())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn roots_of_known_polynomials() {
        // (s + 1)(s + 2)(s + 3) = s³ + 6s² + 11s + 6
        let r = Poly(vec![1.0, 6.0, 11.0, 6.0]).roots();
        for (got, want) in r.iter().zip([-3.0, -2.0, -1.0]) {
            assert_relative_eq!(got.re, want, epsilon = 1e-10);
            assert!(got.im.abs() < 1e-10);
        }
        // s² + 2s + 5: −1 ± 2j
        let r = Poly(vec![1.0, 2.0, 5.0]).roots();
        assert_relative_eq!(r[0].re, -1.0, epsilon = 1e-12);
        assert_relative_eq!(r[0].im.abs(), 2.0, epsilon = 1e-12);
        // Leading zeros are dropped; from_roots inverts roots.
        let p = Poly(vec![0.0, 2.0, -4.0, 2.0]);
        let r = p.roots();
        assert_eq!(r.len(), 2);
        let back = Poly::from_roots(&r).scale(2.0);
        for (a, b) in back.0.iter().zip([2.0, -4.0, 2.0]) {
            assert_relative_eq!(*a, b, epsilon = 1e-6);
        }
        // Quintic with widely spread roots.
        let want = [-1000.0, -10.0, -1.0, -0.1, -0.01];
        let roots: Vec<Complex<f64>> = want.iter().map(|r| Complex::new(*r, 0.0)).collect();
        let got = Poly::from_roots(&roots).roots();
        for (g, w) in got.iter().zip(want) {
            assert_relative_eq!(g.re, w, max_relative = 1e-6);
        }
    }

    #[test]
    fn optimal_gain_is_a_true_maximum_of_damping() {
        let s = ridelab_model::presets::case1();
        let p = hydraulic_plant(&s, PlantMass::Reflected).unwrap();
        let branches = root_locus(
            |tau| loop_transfer(&p, &s, FilterKind::HighPass, tau, true),
            &[0.005, 0.02, 0.1],
            1e-11,
            1e-5,
            120,
        );
        for b in branches {
            assert!(b.best_gain > 1.1e-11 && b.best_gain < 0.9e-5, "optimum at the edge of the sweep: {}", b.best_gain);
            let g = loop_transfer(&p, &s, FilterKind::HighPass, b.tau, true);
            let z = |k: f64| dominant_damping(&closed_loop_poles(&g, k));
            assert!(b.best_damping > z(b.best_gain * 1.05) - 1e-9 && b.best_damping > z(b.best_gain / 1.05) - 1e-9);
            assert!(b.best_damping >= z(b.best_gain * 1.001) - 1e-9 && b.best_damping >= z(b.best_gain / 1.001) - 1e-9);
            // The open loop (K_f → 0) is less damped than the optimum.
            assert!(b.best_damping > 2.0 * z(1e-12), "tau {}: {} vs open {}", b.tau, b.best_damping, z(1e-12));
        }
    }
}
