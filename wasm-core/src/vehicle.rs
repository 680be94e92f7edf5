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

use crate::scenario::{Point, Scenario};

/// A 2-D vector, m or N.
pub type V2 = [f64; 2];

#[inline]
pub fn rot(theta: f64, v: V2) -> V2 {
    rot_sc(crate::math::sin_cos(theta), v)
}

/// Rotate by an angle given as (sin, cos).
#[inline]
pub fn rot_sc((s, c): (f64, f64), v: V2) -> V2 {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

#[inline]
pub fn sub(a: V2, b: V2) -> V2 {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
pub fn add(a: V2, b: V2) -> V2 {
    [a[0] + b[0], a[1] + b[1]]
}

#[inline]
pub fn cross(a: V2, b: V2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// k × v (rotate by +90°).
#[inline]
pub fn perp(v: V2) -> V2 {
    [-v[1], v[0]]
}

/// Mass properties and body-fixed offsets derived from a scenario.
#[derive(Clone, Debug)]
pub struct Body {
    /// m1, kg.
    pub m1: f64,
    /// J1 about H, kg·m².
    pub j1: f64,
    /// m2 including payload and the lumped pistons, kg.
    pub m2: f64,
    /// J2 about the combined G, kg·m².
    pub j2: f64,
    /// g, m/s².
    pub g: f64,
    /// Reference positions, m.
    pub h0: Point,
    pub d0: Point,
    /// Combined implement CoG in the reference configuration, m.
    pub g0: Point,
    /// Offsets on the chassis from H, m.
    pub a_h: V2,
    pub b_h: V2,
    pub c_h: V2,
    pub d_h: V2,
    pub cab_h: V2,
    /// Offsets on the implement from D, m.
    pub g_d: V2,
    pub e_d: V2,
}

impl Body {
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
        Body {
            m1: v.chassis_mass,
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
            d_h: sub(d0, h0),
            cab_h: sub(v.cab_point, h0),
            g_d: sub(g0, d0),
            e_d: sub(v.cylinder_boom_pin, d0),
        }
    }

    /// Wheelbase A.x − B.x, m.
    pub fn wheelbase(&self) -> f64 {
        self.a_h[0] - self.b_h[0]
    }
}

/// Positions and velocities of the points that carry forces, for one state.
#[derive(Clone, Copy, Debug)]
pub struct Kinematics {
    /// Rotated chassis offsets from H.
    pub r_ah: V2,
    pub r_bh: V2,
    pub r_ch: V2,
    pub r_dh: V2,
    /// Rotated implement offsets from D.
    pub r_gd: V2,
    pub r_ed: V2,
    /// Absolute positions.
    pub p_a: V2,
    pub p_b: V2,
    pub p_c: V2,
    pub p_e: V2,
    /// Absolute velocities.
    pub v_a: V2,
    pub v_b: V2,
    pub v_c: V2,
    pub v_e: V2,
}

impl Kinematics {
    /// q = (x_H, y_H, θ1, θ2), qd = q̇.
    pub fn new(b: &Body, q: &[f64; 4], qd: &[f64; 4]) -> Kinematics {
        let rh = [q[0], q[1]];
        let vh = [qd[0], qd[1]];
        let (w1, w2) = (qd[2], qd[3]);
        // One sine/cosine per body, shared by all its points.
        let sc1 = crate::math::sin_cos(q[2]);
        let sc2 = crate::math::sin_cos(q[3]);
        let r_ah = rot_sc(sc1, b.a_h);
        let r_bh = rot_sc(sc1, b.b_h);
        let r_ch = rot_sc(sc1, b.c_h);
        let r_dh = rot_sc(sc1, b.d_h);
        let r_gd = rot_sc(sc2, b.g_d);
        let r_ed = rot_sc(sc2, b.e_d);
        let chassis_v = |r: V2| add(vh, [-w1 * r[1], w1 * r[0]]);
        let p_d = add(rh, r_dh);
        let v_d = chassis_v(r_dh);
        Kinematics {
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
            v_a: chassis_v(r_ah),
            v_b: chassis_v(r_bh),
            v_c: chassis_v(r_ch),
            v_e: add(v_d, [-w2 * r_ed[1], w2 * r_ed[0]]),
        }
    }
}

/// Generalized-force accumulator for the 4 coordinates.
#[derive(Clone, Copy, Debug, Default)]
pub struct GenForce(pub [f64; 4]);

impl GenForce {
    /// Force F (N) at a chassis point with rotated offset r from H.
    #[inline]
    pub fn on_chassis(&mut self, r: V2, f: V2) {
        self.0[0] += f[0];
        self.0[1] += f[1];
        self.0[2] += cross(r, f);
    }
    /// Force F (N) at an implement point with rotated offset r from D (r_dh: D from H).
    #[inline]
    pub fn on_implement(&mut self, r_dh: V2, r: V2, f: V2) {
        self.0[0] += f[0];
        self.0[1] += f[1];
        self.0[2] += cross(r_dh, f);
        self.0[3] += cross(r, f);
    }
}

/// J_G = ∂v_G/∂q̇ = [[1, 0, −r1y, −r2y], [0, 1, r1x, r2x]] with r1 = r_DH, r2 = r_GD.
#[inline]
fn jacobian_g(k: &Kinematics) -> [[f64; 4]; 2] {
    let (r1, r2) = (k.r_dh, k.r_gd);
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
/// velocity-product term from a_G = J_G q̈ − θ̇1² r_DH − θ̇2² r_GD. None if M is singular.
///
/// M has the block form [[m I, B], [Bᵀ, C]] with m = m1 + m2, B = m2·[[−r1y, −r2y], [r1x, r2x]]
/// and C = diag(J1, J2) + BᵀB/m2: the translations are eliminated first and the 2×2 Schur
/// complement S = C − BᵀB/m (symmetric positive definite) is solved by nalgebra's Cholesky.
/// Same solution as the full 4×4 factorisation, a third of the work.
pub fn accelerations(b: &Body, k: &Kinematics, qd: &[f64; 4], mut q_force: GenForce) -> Option<[f64; 4]> {
    use nalgebra::{Matrix2, Vector2};
    let (r1, r2) = (k.r_dh, k.r_gd);
    let jg = jacobian_g(k);
    q_force.0[1] -= b.m1 * b.g;
    q_force.on_implement(r1, r2, [0.0, -b.m2 * b.g]);
    let w1 = qd[2] * qd[2];
    let w2 = qd[3] * qd[3];
    let cen = [b.m2 * (w1 * r1[0] + w2 * r2[0]), b.m2 * (w1 * r1[1] + w2 * r2[1])];
    let mut rhs = q_force.0;
    for (i, r) in rhs.iter_mut().enumerate() {
        *r += jg[0][i] * cen[0] + jg[1][i] * cen[1];
    }
    let mt = b.m1 + b.m2;
    // B's columns: the angular coordinates' coupling to x and y.
    let bm = Matrix2::new(b.m2 * jg[0][2], b.m2 * jg[0][3], b.m2 * jg[1][2], b.m2 * jg[1][3]);
    let c = Matrix2::new(b.j1, 0.0, 0.0, b.j2) + bm.transpose() * bm / b.m2;
    let s = c - bm.transpose() * bm / mt;
    let f = Vector2::new(rhs[0], rhs[1]);
    let g = Vector2::new(rhs[2], rhs[3]);
    let ang = s.cholesky()?.solve(&(g - bm.transpose() * f / mt));
    let lin = (f - bm * ang) / mt;
    Some([lin[0], lin[1], ang[0], ang[1]])
}

/// Vertical acceleration of a chassis point with rotated offset r from H, m/s² (kinematic,
/// gravity removed): ÿ_H + θ̈1 r_x − θ̇1² r_y.
#[inline]
pub fn chassis_point_vertical_acc(r: V2, qd: &[f64; 4], qdd: &[f64; 4]) -> f64 {
    qdd[1] + qdd[2] * r[0] - qd[2] * qd[2] * r[1]
}
