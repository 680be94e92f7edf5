//! Multibody mechanics of the chassis (body 1) and the implement (body 2) joined at pivot D.
//!
//! Generalized coordinates q = (x_H, y_H, θ1, θ2): the chassis CoG position (m), the chassis
//! pitch (rad, anticlockwise = nose up) and the implement's absolute rotation (rad) from its
//! reference orientation. The boom angle relative to the chassis is θ2 − θ1. Body-fixed
//! points keep their reference-configuration offsets:
//!   chassis point P:   p = r_H + R(θ1)(P⁰ − H⁰)
//!   implement point P: p = r_D + R(θ2)(P⁰ − D⁰),  r_D = r_H + R(θ1)(D⁰ − H⁰)
//! The equations of motion follow from Lagrange's equations (docs/model.md §2):
//!   M(q) q̈ = Q(q, q̇, t) + m2 J_Gᵀ (θ̇1² r_DH + θ̇2² r_GD)
//! with M = diag(m1, m1, J1, J2) + m2 J_Gᵀ J_G, and each applied force F at a point P adding
//! J_Pᵀ F to Q.

use crate::numerics::lanes::gather;
use crate::numerics::lanes::Real;
use crate::scenario::Scenario;

/// A 2-D vector, m or N.
pub type V2<R = f64> = [R; 2];

/// Rotate by an angle given as (sin, cos).
#[inline(always)]
pub(crate) fn rot_sc<R: Real>((s, c): (R, R), v: V2<R>) -> V2<R> {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

#[inline(always)]
pub(crate) fn sub<R: Real>(a: V2<R>, b: V2<R>) -> V2<R> {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline(always)]
pub fn add<R: Real>(a: V2<R>, b: V2<R>) -> V2<R> {
    [a[0] + b[0], a[1] + b[1]]
}

#[inline(always)]
pub fn cross<R: Real>(a: V2<R>, b: V2<R>) -> R {
    a[0] * b[1] - a[1] * b[0]
}

/// Mass properties and body-fixed offsets derived from a scenario.
#[derive(Clone, Debug)]
pub struct Body<R: Real = f64> {
    /// m1, kg.
    pub m1: R,
    /// J1 about H, kg·m².
    pub j1: R,
    /// m2 including payload and the lumped pistons, kg.
    pub m2: R,
    /// J2 about the combined G, kg·m².
    pub j2: R,
    /// g, m/s².
    pub g: R,
    /// 1/(m1 + m2), 1/kg: the translational accelerations multiply by it (model 2.2.0).
    pub inv_m_total: R,
    /// m2/(m1 + m2), –.
    pub m2_share: R,
    /// Reduced mass μ = m1 m2/(m1 + m2), kg.
    pub mu: R,
    /// Constant diagonal of the angular Schur complement: J1 + μ|r_DH|², J2 + μ|r_GD|², kg·m².
    pub s00: R,
    pub s11: R,
    /// Reference positions, m.
    pub h0: V2<R>,
    pub d0: V2<R>,
    /// Combined implement CoG in the reference configuration, m.
    pub g0: V2<R>,
    /// Offsets on the chassis from H, m.
    pub a_h: V2<R>,
    pub b_h: V2<R>,
    pub c_h: V2<R>,
    pub d_h: V2<R>,
    pub cab_h: V2<R>,
    /// Offsets on the implement from D, m.
    pub g_d: V2<R>,
    pub e_d: V2<R>,
}

impl Body<f64> {
    pub fn new(s: &Scenario) -> Body {
        let v = &s.vehicle;
        let p = &s.payload;
        let n = s.cylinder.count as f64;
        // Implement + payload + lumped pistons (n·m_p at E): combined mass, CoG, inertia.
        let mp = n * s.cylinder.piston_mass;
        let parts = [
            (v.implement_mass, v.implement_cog, v.implement_inertia),
            (p.mass, p.position, p.mass * p.radius_of_gyration * p.radius_of_gyration),
            (mp, v.cylinder_boom_pin, 0.0),
        ];
        let m2: f64 = parts.iter().map(|x| x.0).sum();
        let gx = parts.iter().map(|x| x.0 * x.1[0]).sum::<f64>() / m2;
        let gy = parts.iter().map(|x| x.0 * x.1[1]).sum::<f64>() / m2;
        let j2: f64 = parts.iter().map(|(m, pos, j)| j + m * ((pos[0] - gx).powi(2) + (pos[1] - gy).powi(2))).sum();
        let h0 = v.chassis_cog;
        let d0 = v.boom_pivot;
        let g0 = [gx, gy];
        let m1 = v.chassis_mass;
        let mu = m1 * m2 / (m1 + m2);
        let norm2 = |a: V2| a[0] * a[0] + a[1] * a[1];
        let (d_h, g_d) = (sub(d0, h0), sub(g0, d0));
        Body {
            inv_m_total: 1.0 / (m1 + m2),
            m2_share: m2 / (m1 + m2),
            mu,
            s00: v.chassis_inertia + mu * norm2(d_h),
            s11: j2 + mu * norm2(g_d),
            m1,
            j1: v.chassis_inertia,
            m2,
            j2,
            g: v.gravity,
            h0,
            d0,
            g0,
            a_h: sub(v.front_axle, h0),
            b_h: sub(v.rear_axle, h0),
            c_h: sub(v.cylinder_chassis_pin, h0),
            d_h,
            cab_h: sub(v.cab_point, h0),
            g_d,
            e_d: sub(v.cylinder_boom_pin, d0),
        }
    }

    /// Wheelbase A.x − B.x, m.
    pub fn wheelbase(&self) -> f64 {
        self.a_h[0] - self.b_h[0]
    }
}

impl<R: Real> Body<R> {
    /// The bodies of `R::LANES` variants side by side, lane i from `each[i]`.
    pub fn gather(each: &[&Body]) -> Body<R> {
        gather!(each => Body { m1, j1, m2, j2, g, inv_m_total, m2_share, mu, s00, s11 };
            pairs: [h0, d0, g0, a_h, b_h, c_h, d_h, cab_h, g_d, e_d])
    }
}

/// The positions of the points that carry forces and the mass matrix's reduced form, for one
/// configuration q = (x_H, y_H, θ1, θ2): everything of the right-hand side that the velocities
/// do not enter. The run loop computes a stage's pose while the stage before it is still being
/// evaluated ([`crate::numerics::integrate::Posed`]): the positions of an RK stage follow from the
/// velocities of the one before, not from its accelerations.
#[derive(Clone, Copy, Debug)]
pub struct Pose<R: Real = f64> {
    /// (sin θ1, cos θ1) of the chassis, shared by all its points.
    pub sc1: (R, R),
    /// Rotated chassis offsets from H.
    pub r_ah: V2<R>,
    pub r_bh: V2<R>,
    pub r_ch: V2<R>,
    pub r_dh: V2<R>,
    /// Rotated implement offsets from D.
    pub r_gd: V2<R>,
    pub r_ed: V2<R>,
    /// Absolute positions.
    pub p_a: V2<R>,
    pub p_b: V2<R>,
    pub p_c: V2<R>,
    pub p_e: V2<R>,
    /// The Schur complement S of [`accelerations`]: its off-diagonal μ r1·r2, kg·m², and
    /// 1/det S, 1/(kg·m²)²; `regular` where det S > 0 (false for a NaN determinant too).
    pub s01: R,
    pub inv_det: R,
    pub regular: R::Mask,
}

impl<R: Real> Pose<R> {
    #[inline(always)]
    pub fn new(b: &Body<R>, q: &[R; 4]) -> Pose<R> {
        let rh = [q[0], q[1]];
        // One sine/cosine per body, shared by all its points.
        let [sc1, sc2] = R::sin_cos_pair(q[2], q[3]);
        let r_ah = rot_sc(sc1, b.a_h);
        let r_bh = rot_sc(sc1, b.b_h);
        let r_ch = rot_sc(sc1, b.c_h);
        let r_dh = rot_sc(sc1, b.d_h);
        let r_gd = rot_sc(sc2, b.g_d);
        let r_ed = rot_sc(sc2, b.e_d);
        let p_d = add(rh, r_dh);
        let (r1, r2) = (r_dh, r_gd);
        let s01 = b.mu * (r1[0] * r2[0] + r1[1] * r2[1]);
        let det = b.s00 * b.s11 - s01 * s01;
        // One division for both angular accelerations (model 2.2.0).
        let inv_det = R::splat(1.0) / det;
        Pose {
            sc1,
            r_ah,
            r_bh,
            r_ch,
            r_dh,
            r_gd,
            r_ed,
            p_a: add(rh, r_ah),
            p_b: add(rh, r_bh),
            p_c: add(rh, r_ch),
            p_e: add(p_d, r_ed),
            s01,
            inv_det,
            regular: det.gt(R::splat(0.0)),
        }
    }
}

/// Positions and velocities of the points that carry forces, for one state.
#[derive(Clone, Copy, Debug)]
pub struct Kinematics<R: Real = f64> {
    /// The positions (and the mass matrix's reduced form).
    pub pose: Pose<R>,
    /// Absolute velocities.
    pub v_a: V2<R>,
    pub v_b: V2<R>,
    pub v_c: V2<R>,
    pub v_e: V2<R>,
}

impl<R: Real> Kinematics<R> {
    /// q = (x_H, y_H, θ1, θ2), qd = q̇.
    #[inline(always)]
    pub fn new(b: &Body<R>, q: &[R; 4], qd: &[R; 4]) -> Kinematics<R> {
        Kinematics::at(Pose::new(b, q), qd)
    }

    /// The velocities qd = q̇ at a pose.
    #[inline(always)]
    pub fn at(pose: Pose<R>, qd: &[R; 4]) -> Kinematics<R> {
        let vh = [qd[0], qd[1]];
        let (w1, w2) = (qd[2], qd[3]);
        let chassis_v = |r: V2<R>| add(vh, [-w1 * r[1], w1 * r[0]]);
        let v_d = chassis_v(pose.r_dh);
        Kinematics {
            v_a: chassis_v(pose.r_ah),
            v_b: chassis_v(pose.r_bh),
            v_c: chassis_v(pose.r_ch),
            v_e: add(v_d, [-w2 * pose.r_ed[1], w2 * pose.r_ed[0]]),
            pose,
        }
    }
}

/// Generalized-force accumulator for the 4 coordinates.
#[derive(Clone, Copy, Debug)]
pub struct GenForce<R: Real = f64>(pub [R; 4]);

impl<R: Real> Default for GenForce<R> {
    fn default() -> Self {
        GenForce([R::splat(0.0); 4])
    }
}

impl<R: Real> GenForce<R> {
    /// Force F (N) at a chassis point with rotated offset r from H.
    #[inline(always)]
    pub fn on_chassis(&mut self, r: V2<R>, f: V2<R>) {
        self.0[0] += f[0];
        self.0[1] += f[1];
        self.0[2] += cross(r, f);
    }
    /// Force F (N) at an implement point with rotated offset r from D (r_dh: D from H).
    #[inline(always)]
    pub fn on_implement(&mut self, r_dh: V2<R>, r: V2<R>, f: V2<R>) {
        self.0[0] += f[0];
        self.0[1] += f[1];
        self.0[2] += cross(r_dh, f);
        self.0[3] += cross(r, f);
    }
}

/// J_G = ∂v_G/∂q̇ = [[1, 0, −r1y, −r2y], [0, 1, r1x, r2x]] with r1 = r_DH, r2 = r_GD.
#[inline]
fn jacobian_g(k: &Kinematics) -> [[f64; 4]; 2] {
    let (r1, r2) = (k.pose.r_dh, k.pose.r_gd);
    [[1.0, 0.0, -r1[1], -r2[1]], [0.0, 1.0, r1[0], r2[0]]]
}

/// Mass matrix M(q) = diag(m1, m1, J1, J2) + m2 J_Gᵀ J_G, kg and kg·m².
pub fn mass_matrix(b: &Body, k: &Kinematics) -> nalgebra::Matrix4<f64> {
    let jg = jacobian_g(k);
    let mut m = nalgebra::Matrix4::<f64>::zeros();
    for i in 0..4 {
        for j in 0..4 {
            m[(i, j)] = b.m2 * (jg[0][i] * jg[0][j] + jg[1][i] * jg[1][j]);
        }
    }
    m[(0, 0)] += b.m1;
    m[(1, 1)] += b.m1;
    m[(2, 2)] += b.j1;
    m[(3, 3)] += b.j2;
    m
}

/// q̈ = M⁻¹(Q + Q_g + m2 J_Gᵀ(θ̇1² r_DH + θ̇2² r_GD)): applied forces Q, gravity Q_g, and the
/// velocity-product term from a_G = J_G q̈ − θ̇1² r_DH − θ̇2² r_GD. NaN (in that lane) if M is singular.
///
/// M has the block form [[m I, B], [Bᵀ, C]] with m = m1 + m2, r1 = r_DH, r2 = r_GD,
/// B = m2·[[−r1y, −r2y], [r1x, r2x]] and C = diag(J1, J2) + BᵀB/m2. The translations are
/// eliminated first; the 2×2 Schur complement is
///   S = C − BᵀB/m = diag(J1, J2) + μ·[[r1·r1, r1·r2], [r1·r2, r2·r2]],  μ = m1 m2/(m1 + m2),
/// symmetric positive definite (J1, J2 > 0, the Gram matrix semi-definite), solved in closed
/// form: θ̈ = S⁻¹(g − Bᵀf/m), then (ẍ_H, ÿ_H) = (f − B θ̈)/m. Same solution as the full 4×4
/// factorisation of [`mass_matrix`] (checked by a test), a fraction of the work.
///
/// Q is `q_force` plus `q_angles` (N·m) on (θ1, θ2), which enters last, after the reduced
/// right-hand side h is formed: the lift cylinders' J F (§2.5), the one term on the chain from
/// a stage's velocities to its accelerations (the friction's tanh of l̇): four dependent
/// operations from here to θ̈, against about a dozen when the cylinder's force was summed
/// into `q_force` as two point forces (model 2.2.0).
#[inline(always)]
pub fn accelerations<R: Real>(
    b: &Body<R>,
    k: &Kinematics<R>,
    qd: &[R; 4],
    mut q_force: GenForce<R>,
    q_angles: [R; 2],
) -> [R; 4] {
    let pose = &k.pose;
    let (r1, r2) = (pose.r_dh, pose.r_gd);
    q_force.0[1] -= b.m1 * b.g;
    q_force.on_implement(r1, r2, [R::splat(0.0), -b.m2 * b.g]);
    // Velocity-product term m2 J_Gᵀ c with c = θ̇1² r1 + θ̇2² r2.
    let (w1, w2) = (qd[2] * qd[2], qd[3] * qd[3]);
    let c = [b.m2 * (w1 * r1[0] + w2 * r2[0]), b.m2 * (w1 * r1[1] + w2 * r2[1])];
    let f = [q_force.0[0] + c[0], q_force.0[1] + c[1]];
    let g = [q_force.0[2] + cross(r1, c), q_force.0[3] + cross(r2, c)];
    // S (from the pose) and the reduced right-hand side g − Bᵀf/m (Bᵀf = m2 (r1 × f, r2 × f)).
    let (s01, inv_det) = (pose.s01, pose.inv_det);
    let k_bf = b.m2_share;
    let h0 = (g[0] - k_bf * cross(r1, f)) + q_angles[0];
    let h1 = (g[1] - k_bf * cross(r2, f)) + q_angles[1];
    let a1 = (b.s11 * h0 - s01 * h1) * inv_det;
    let a2 = (b.s00 * h1 - s01 * h0) * inv_det;
    // B θ̈ = m2 (−r1y a1 − r2y a2, r1x a1 + r2x a2).
    let xdd = (f[0] + b.m2 * (r1[1] * a1 + r2[1] * a2)) * b.inv_m_total;
    let ydd = (f[1] - b.m2 * (r1[0] * a1 + r2[0] * a2)) * b.inv_m_total;
    let nan = R::splat(f64::NAN);
    [xdd, ydd, a1, a2].map(|v| R::select(pose.regular, v, nan))
}

/// Vertical acceleration of a chassis point with rotated offset r from H, m/s² (kinematic,
/// gravity removed): ÿ_H + θ̈1 r_x − θ̇1² r_y.
#[inline(always)]
pub fn chassis_point_vertical_acc<R: Real>(r: V2<R>, qd: &[R; 4], qdd: &[R; 4]) -> R {
    qdd[1] + qdd[2] * r[0] - qd[2] * qd[2] * r[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_accelerations_equal_the_full_mass_matrix_solve() {
        let mut s = crate::presets::case1();
        for payload in [0.0, 4500.0] {
            s.payload.mass = payload;
            let b = Body::new(&s);
            for (q, qd, f) in [
                ([0.0, 1.2, 0.0, 0.0], [0.0; 4], [100.0, -2e3, 5e3, -4e4]),
                ([0.01, 1.19, 0.03, -0.2], [0.1, -0.3, 0.5, -1.2], [-3e3, 1.5e5, -2e4, 7e4]),
                ([-0.02, 1.21, -0.05, 0.4], [-0.2, 0.2, -0.7, 0.9], [1e4, 1e5, 3e4, -2e4]),
            ] {
                let k = Kinematics::new(&b, &q, &qd);
                let got = accelerations(&b, &k, &qd, GenForce(f), [0.0; 2]);
                // Reference: the generalized forces assembled term by term, M solved by LU.
                let mut rhs = GenForce(f);
                rhs.0[1] -= b.m1 * b.g;
                rhs.on_implement(k.pose.r_dh, k.pose.r_gd, [0.0, -b.m2 * b.g]);
                let jg = jacobian_g(&k);
                let cen = [
                    b.m2 * (qd[2] * qd[2] * k.pose.r_dh[0] + qd[3] * qd[3] * k.pose.r_gd[0]),
                    b.m2 * (qd[2] * qd[2] * k.pose.r_dh[1] + qd[3] * qd[3] * k.pose.r_gd[1]),
                ];
                let v = nalgebra::Vector4::from_fn(|i, _| rhs.0[i] + jg[0][i] * cen[0] + jg[1][i] * cen[1]);
                let want = mass_matrix(&b, &k).lu().solve(&v).unwrap();
                for i in 0..4 {
                    approx::assert_relative_eq!(got[i], want[i], max_relative = 1e-10, epsilon = 1e-12);
                }
            }
        }
    }
}
