//! The complete plant: multibody mechanics + tires + road + cylinders + valve (+ PRC), as one
//! ODE with 13 states, and its static equilibrium.

use crate::hydraulics::{valve_rates, Accumulator, Cylinders};
use crate::integrate::{RunError, System};
use crate::road::{RoadInput, RoadModel};
use crate::scenario::{Scenario, Tires};
use crate::vehicle::{accelerations, chassis_point_vertical_acc, cross, sub, Body, GenForce, Kinematics};

/// Number of plant states.
pub const N: usize = 13;

/// End-stop stiffness of the lumped cylinders, N/m: about the oil column's own stiffness
/// (~1e8 N/m), so bottoming out is as hard as the hydraulics. EST.
pub const END_STOP_STIFFNESS: f64 = 1.0e8;
/// End-stop damping, N·s/m: ζ ≈ 0.5 against the boom's ~6e4 kg reflected mass. EST.
pub const END_STOP_DAMPING: f64 = 2.5e6;
/// Penetration past an end stop that means the run has lost touch with reality, m.
pub const END_STOP_LIMIT: f64 = 0.05;

/// State indices.
pub mod ix {
    pub const X_H: usize = 0;
    pub const Y_H: usize = 1;
    pub const THETA1: usize = 2;
    pub const THETA2: usize = 3;
    pub const VX_H: usize = 4;
    pub const VY_H: usize = 5;
    pub const OMEGA1: usize = 6;
    pub const OMEGA2: usize = 7;
    /// Oil volumes (at 0 bar gauge) in the piston-side and rod-side chambers, m³.
    pub const OIL_A: usize = 8;
    pub const OIL_B: usize = 9;
    pub const FLOW: usize = 10;
    pub const FLOW_RATE: usize = 11;
    pub const ACC_OIL: usize = 12;
}

const STATE_NAMES: [&str; N] = [
    "x_H (m)",
    "y_H (m)",
    "theta1 (rad)",
    "theta2 (rad)",
    "dx_H/dt (m/s)",
    "dy_H/dt (m/s)",
    "dtheta1/dt (rad/s)",
    "dtheta2/dt (rad/s)",
    "piston-side oil volume (m^3)",
    "rod-side oil volume (m^3)",
    "valve flow Q (m^3/s)",
    "dQ/dt (m^3/s^2)",
    "accumulator oil volume (m^3)",
];

/// Which hydraulic circuit is connected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Circuit {
    /// Valve closed or driven by ARC; chambers sealed but for the valve's flows.
    Valve,
    /// Passive ride control: accumulator through the orifice on the piston side.
    Passive,
}

/// Everything the right-hand side needs, derived once from a scenario.
#[derive(Clone, Debug)]
pub struct Plant {
    pub body: Body,
    pub cyl: Cylinders,
    pub acc: Accumulator,
    pub road: RoadModel,
    pub tires: Tires,
    /// Valve constants K (m³/(s·V)), ω_n (rad/s), ζ.
    pub valve_k: f64,
    pub valve_wn: f64,
    pub valve_zeta: f64,
    pub circuit: Circuit,
    /// Rod side held at tank pressure (PRC with the rod vented).
    pub rod_vented: bool,
    /// Angle of D–G in the reference configuration, rad.
    pub boom_angle_ref: f64,
}

/// Quantities observed at one state (besides the states themselves).
#[derive(Clone, Copy, Debug, Default)]
pub struct Observation {
    pub road: RoadInput,
    /// Vertical acceleration of the cab point, gravity removed, m/s².
    pub cabin_acc: f64,
    /// Piston position x_cyl, m, and velocity, m/s.
    pub cyl_position: f64,
    pub cyl_velocity: f64,
    /// Force of the cylinders along C–E, N.
    pub cyl_force: f64,
    /// Chamber pressures, Pa gauge.
    pub p_a: f64,
    pub p_b: f64,
    /// Vertical tire forces on the front and rear axles, N (≥ 0).
    pub tire_front: f64,
    pub tire_rear: f64,
}

impl Plant {
    pub fn new(s: &Scenario, circuit: Circuit) -> Plant {
        let body = Body::new(s);
        let road = RoadModel::new(&s.road, body.wheelbase(), s.sim.duration, s.tires.contact_length);
        Plant {
            cyl: Cylinders::new(&s.cylinder),
            acc: Accumulator::new(&s.prc),
            road,
            tires: s.tires.clone(),
            valve_k: s.valve.flow_gain,
            valve_wn: s.valve.natural_frequency,
            valve_zeta: s.valve.damping_ratio,
            rod_vented: circuit == Circuit::Passive && s.prc.rod_vented,
            boom_angle_ref: crate::math::atan2(body.g_d[1], body.g_d[0]),
            circuit,
            body,
        }
    }

    /// Horizontal and vertical force of one axle's tires on the axle, N: the vertical
    /// spring-damper on the deflection (pushing only), the horizontal spring-damper on the
    /// surge, and with `slope_force` the tilt of the contact normal, −F_y·h'(s).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn tire_force(
        &self,
        p: [f64; 2],
        v: [f64; 2],
        x_ref: f64,
        y_road: f64,
        vy_road: f64,
        slope: f64,
        x_road: f64,
        vx_road: f64,
    ) -> [f64; 2] {
        let t = &self.tires;
        let n = t.per_axle as f64;
        let deflection = t.free_radius - (p[1] - y_road);
        if deflection <= 0.0 {
            return [0.0, 0.0];
        }
        let fy = (n * (t.vertical_stiffness * deflection - t.vertical_damping * (v[1] - vy_road))).max(0.0);
        if fy == 0.0 {
            // Rebounding faster than the tire recovers: no contact force, vertical or horizontal.
            return [0.0, 0.0];
        }
        let mut fx = -n * (t.horizontal_stiffness * (p[0] - x_ref - x_road) + t.horizontal_damping * (v[0] - vx_road));
        if t.slope_force {
            fx -= fy * slope;
        }
        [fx, fy]
    }

    /// ẋ = f(t, x) for a held valve command u (V); optionally the observed quantities.
    pub fn rates(&self, t: f64, x: &[f64; N], u: f64, dx: &mut [f64; N], obs: Option<&mut Observation>) {
        let q = [x[ix::X_H], x[ix::Y_H], x[ix::THETA1], x[ix::THETA2]];
        let qd = [x[ix::VX_H], x[ix::VY_H], x[ix::OMEGA1], x[ix::OMEGA2]];
        let b = &self.body;
        let k = Kinematics::new(b, &q, &qd);
        let road = self.road.at(t);

        let mut gf = GenForce::default();
        // Tires under A and B, horizontal references at the reference axle positions.
        let x_ref_a = b.h0[0] + b.a_h[0];
        let x_ref_b = b.h0[0] + b.b_h[0];
        let fa = self.tire_force(
            k.p_a,
            k.v_a,
            x_ref_a,
            road.y_front,
            road.vy_front,
            road.slope_front,
            road.x_front,
            road.vx_front,
        );
        let fb = self.tire_force(
            k.p_b,
            k.v_b,
            x_ref_b,
            road.y_rear,
            road.vy_rear,
            road.slope_rear,
            road.x_rear,
            road.vx_rear,
        );
        gf.on_chassis(k.r_ah, fa);
        gf.on_chassis(k.r_bh, fb);

        // Lift cylinders between C (chassis) and E (implement).
        let ce = sub(k.p_e, k.p_c);
        let len = (ce[0] * ce[0] + ce[1] * ce[1]).sqrt();
        let dir = [ce[0] / len, ce[1] / len];
        let rel_v = sub(k.v_e, k.v_c);
        let l_dot = dir[0] * rel_v[0] + dir[1] * rel_v[1];
        let x_cyl = len - self.cyl.spec.retracted_length;
        let (p_a, p_b) = self.chamber_pressures(x_cyl, x);
        let f_cyl = self.cyl.force(p_a, p_b, l_dot) + self.end_stop_force(x_cyl, l_dot);
        let f_e = [f_cyl * dir[0], f_cyl * dir[1]];
        gf.on_implement(k.r_dh, k.r_ed, f_e);
        gf.on_chassis(k.r_ch, [-f_e[0], -f_e[1]]);

        let qdd = accelerations(b, &k, &qd, gf).unwrap_or([f64::NAN; 4]);
        dx[ix::X_H] = qd[0];
        dx[ix::Y_H] = qd[1];
        dx[ix::THETA1] = qd[2];
        dx[ix::THETA2] = qd[3];
        dx[ix::VX_H] = qdd[0];
        dx[ix::VY_H] = qdd[1];
        dx[ix::OMEGA1] = qdd[2];
        dx[ix::OMEGA2] = qdd[3];

        // Valve flow Q > 0 lowers: out of the piston side, α·Q into the rod side.
        let (flow, flow_rate) = (x[ix::FLOW], x[ix::FLOW_RATE]);
        let (dq, dqd) = valve_rates(self.valve_k, self.valve_wn, self.valve_zeta, u, flow, flow_rate);
        dx[ix::FLOW] = dq;
        dx[ix::FLOW_RATE] = dqd;
        let q_acc = match self.circuit {
            Circuit::Passive => self.acc.flow_in(p_a, x[ix::ACC_OIL]),
            Circuit::Valve => 0.0,
        };
        let (dva, dvb) = self.cyl.oil_rates(p_a, p_b, -flow, self.cyl.alpha * flow, q_acc);
        dx[ix::OIL_A] = dva;
        dx[ix::OIL_B] = if self.rod_vented { 0.0 } else { dvb };
        dx[ix::ACC_OIL] = q_acc;

        if let Some(o) = obs {
            let r_cab = crate::vehicle::rot(q[2], b.cab_h);
            *o = Observation {
                road,
                cabin_acc: chassis_point_vertical_acc(r_cab, &qd, &qdd),
                cyl_position: x_cyl,
                cyl_velocity: l_dot,
                cyl_force: f_cyl,
                p_a,
                p_b,
                tire_front: fa[1],
                tire_rear: fb[1],
            };
        }
    }

    /// Force of the cylinders' end stops, N (positive extends): a stiff spring-damper against
    /// the piston once it passes either end of its stroke, pushing only (cushioned contact).
    #[inline]
    pub fn end_stop_force(&self, x: f64, v: f64) -> f64 {
        let stroke = self.cyl.spec.stroke;
        if x < 0.0 {
            (-END_STOP_STIFFNESS * x - END_STOP_DAMPING * v).max(0.0)
        } else if x > stroke {
            (-END_STOP_STIFFNESS * (x - stroke) - END_STOP_DAMPING * v).min(0.0)
        } else {
            0.0
        }
    }

    /// Boom angle relative to the chassis: the angle of the line D–G in the chassis frame, rad.
    pub fn boom_angle(&self, x: &[f64; N]) -> f64 {
        self.boom_angle_ref + x[ix::THETA2] - x[ix::THETA1]
    }

    /// Piston position x_cyl = |E − C| − l_cyl⁰, m. The cylinder length depends on the boom
    /// angle relative to the chassis only: E − C = R(θ1)(D⁰ − C⁰) + R(θ2)(E⁰ − D⁰).
    pub fn piston_position(&self, x: &[f64; N]) -> f64 {
        let b = &self.body;
        let ce = add2(crate::vehicle::rot(x[ix::THETA1], sub(b.d_h, b.c_h)), crate::vehicle::rot(x[ix::THETA2], b.e_d));
        (ce[0] * ce[0] + ce[1] * ce[1]).sqrt() - self.cyl.spec.retracted_length
    }

    /// Chamber pressures p_A, p_B (Pa) at piston position x_cyl (m); p_B is tank (0) when
    /// the rod side is vented.
    #[inline]
    pub fn chamber_pressures(&self, x_cyl: f64, x: &[f64; N]) -> (f64, f64) {
        let (p_a, p_b) = self.cyl.pressures(x_cyl, x[ix::OIL_A], x[ix::OIL_B]);
        (p_a, if self.rod_vented { 0.0 } else { p_b })
    }

    /// Chamber pressures p_A, p_B (Pa) of a state.
    pub fn pressures(&self, x: &[f64; N]) -> (f64, f64) {
        self.chamber_pressures(self.piston_position(x), x)
    }

    /// Load pressure p_L = p_A − α·p_B (eq. 4.4), Pa.
    pub fn pressure_load(&self, x: &[f64; N]) -> f64 {
        let (p_a, p_b) = self.pressures(x);
        p_a - self.cyl.alpha * p_b
    }

    /// Check the states that have a physical range: the piston may rest on an end stop, but
    /// not sink 5 cm past it.
    pub fn check_range(&self, t: f64, obs: &Observation) -> Result<(), RunError> {
        let stroke = self.cyl.spec.stroke;
        if obs.cyl_position < -END_STOP_LIMIT || obs.cyl_position > stroke + END_STOP_LIMIT {
            return Err(RunError::OutOfRange {
                time: t,
                what: format!(
                    "lift cylinder piston at {:.4} m, far outside its stroke [0, {stroke}] m: the end stop could not hold it",
                    obs.cyl_position
                ),
            });
        }
        Ok(())
    }

    /// Static equilibrium at t = 0: solve (x_H, y_H, θ1, p_A) so that every generalized
    /// acceleration is zero, with the boom at its reference angle relative to the chassis
    /// (θ2 = θ1), p_B at its static value (tank if vented), the valve at rest. Newton's method
    /// with a finite-difference Jacobian; the accumulator starts at the holding pressure.
    pub fn equilibrium(&self, p_b_static: f64) -> Result<[f64; N], RunError> {
        let p_b = if self.rod_vented { 0.0 } else { p_b_static };
        let b = &self.body;
        // Initial guess: reference pose, holding pressure from the moment balance about D.
        // Sink by the mean static tire deflection so that both axles start in contact.
        let k_all = 2.0 * self.tires.per_axle as f64 * self.tires.vertical_stiffness;
        let mut z = [b.h0[0], b.h0[1] - (b.m1 + b.m2) * b.g / k_all, 0.0, 0.0];
        {
            let m_d = b.m2 * b.g * b.g_d[0];
            let ce = sub(add2(b.d_h, b.e_d), b.c_h);
            let len = (ce[0] * ce[0] + ce[1] * ce[1]).sqrt();
            let arm = cross(b.e_d, [ce[0] / len, ce[1] / len]);
            z[3] = (m_d / arm / self.cyl.n + p_b * self.cyl.area_b) / self.cyl.area_a;
        }
        let state = |z: &[f64; 4]| -> [f64; N] {
            let mut x = [0.0; N];
            x[ix::X_H] = z[0];
            x[ix::Y_H] = z[1];
            x[ix::THETA1] = z[2];
            x[ix::THETA2] = z[2];
            let (va, vb) = self.cyl.volumes(self.piston_position(&x));
            x[ix::OIL_A] = self.cyl.oil_for_pressure(z[3], va);
            x[ix::OIL_B] = self.cyl.oil_for_pressure(p_b, vb);
            if self.circuit == Circuit::Passive {
                x[ix::ACC_OIL] = self.acc.oil_volume_at(z[3]);
            }
            x
        };
        let residual = |z: &[f64; 4]| -> [f64; 4] {
            let x = state(z);
            let mut dx = [0.0; N];
            self.rates(0.0, &x, 0.0, &mut dx, None);
            [dx[ix::VX_H], dx[ix::VY_H], dx[ix::OMEGA1], dx[ix::OMEGA2]]
        };
        let scale = [1e-4, 1e-4, 1e-5, 1e2];
        for _iter in 0..50 {
            let r = residual(&z);
            let norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !norm.is_finite() {
                break;
            }
            if norm < 1e-9 {
                let x = state(&z);
                if self.circuit == Circuit::Passive && self.acc.spec.orifice_open && z[3] <= self.acc.spec.precharge {
                    return Err(RunError::Equilibrium {
                        reason: format!(
                            "the accumulator's precharge ({:.1} bar) is at or above the holding pressure ({:.1} bar): \
                             it would hold no oil and the boom would sink onto it",
                            self.acc.spec.precharge / 1e5,
                            z[3] / 1e5
                        ),
                    });
                }
                if z[3] > self.cyl.spec.relief_pressure {
                    return Err(RunError::Equilibrium {
                        reason: format!(
                            "holding the boom needs p_A = {:.1} bar, above the relief pressure",
                            z[3] / 1e5
                        ),
                    });
                }
                return Ok(x);
            }
            let mut jac = nalgebra::Matrix4::<f64>::zeros();
            for j in 0..4 {
                let mut zp = z;
                zp[j] += scale[j];
                let rp = residual(&zp);
                let mut zm = z;
                zm[j] -= scale[j];
                let rm = residual(&zm);
                for i in 0..4 {
                    jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * scale[j]);
                }
            }
            let Some(step) = jac.lu().solve(&nalgebra::Vector4::from(r)) else {
                break;
            };
            for j in 0..4 {
                z[j] -= step[j];
            }
        }
        Err(RunError::Equilibrium {
            reason: "Newton iteration did not converge (the machine cannot stand on its tires with these parameters)"
                .into(),
        })
    }
}

#[inline]
fn add2(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

/// The plant with its valve command held (zero-order hold between controller samples).
pub struct Held<'a> {
    pub plant: &'a Plant,
    pub u: f64,
}

impl System<N> for Held<'_> {
    #[inline]
    fn derivatives(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        self.plant.rates(t, x, self.u, dx, None);
    }
    fn state_name(&self, i: usize) -> &'static str {
        STATE_NAMES[i]
    }
}
