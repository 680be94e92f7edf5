//! The complete plant: multibody mechanics + tires + road + cylinders + valve (+ PRC), as one
//! ODE with 13 states, and its static equilibrium.

use crate::numerics::integrate::{RunError, System};
use crate::numerics::lanes::Real;
use crate::physics::hydraulics::{valve_rates, Accumulator, Cylinders};
use crate::physics::road::{RoadInput, RoadModel};
use crate::physics::vehicle::{
    accelerations, add, chassis_point_vertical_acc, cross, rot_sc, sub, Body, GenForce, Kinematics, V2,
};
use crate::scenario::{Scenario, Tires};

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
    /// The accumulator's gas state s = ln(V_gas/V0), –: 0 empty, negative with oil in it
    /// ([`crate::physics::hydraulics::Accumulator`]).
    pub const ACC_GAS: usize = 12;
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
    "accumulator gas state ln(V_gas/V0) (-)",
];

/// Which hydraulic circuit is connected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Circuit {
    /// Valve closed or driven by ARC; chambers sealed but for the valve's flows.
    Valve,
    /// Passive ride control: accumulator through the orifice on the piston side.
    Passive,
}

/// The tire law's parameters ([`Tires`], same names and units; the count as a number).
#[derive(Clone, Debug)]
pub struct TireLaw<R: Real = f64> {
    /// Tires per axle, –.
    pub per_axle: R,
    /// Free radius, m.
    pub free_radius: R,
    /// Vertical stiffness (N/m) and damping (N·s/m) of one tire.
    pub vertical_stiffness: R,
    pub vertical_damping: R,
    /// Horizontal (longitudinal) stiffness (N/m) and damping (N·s/m) of one tire.
    pub horizontal_stiffness: R,
    pub horizontal_damping: R,
    /// The contact normal tilts with the road's slope (the same in every lane).
    pub slope_force: bool,
}

impl TireLaw {
    pub fn new(t: &Tires) -> TireLaw {
        TireLaw {
            per_axle: t.per_axle as f64,
            free_radius: t.free_radius,
            vertical_stiffness: t.vertical_stiffness,
            vertical_damping: t.vertical_damping,
            horizontal_stiffness: t.horizontal_stiffness,
            horizontal_damping: t.horizontal_damping,
            slope_force: t.slope_force,
        }
    }
}

/// Everything the right-hand side needs, derived once from a scenario: one variant (`Plant`),
/// or `R::LANES` of them side by side for an ensemble run ([`crate::numerics::lanes`]).
#[derive(Clone, Debug)]
pub struct Plant<R: Real = f64> {
    pub body: Body<R>,
    pub cyl: Cylinders<R>,
    pub acc: Accumulator<R>,
    /// Each lane's road.
    pub road: R::Each<RoadModel>,
    /// Every lane has the same road (a batch over other parameters): it is evaluated once.
    /// Equal by value: roads that differ only in the sign of a zero count as the same, and
    /// their lanes read lane 0's (physically the same input).
    pub road_shared: bool,
    pub tires: TireLaw<R>,
    /// Valve constants K (m³/(s·V)), ω_n (rad/s), ζ.
    pub valve_k: R,
    pub valve_wn: R,
    pub valve_zeta: R,
    /// The hydraulic circuit (the same in every lane).
    pub circuit: Circuit,
    /// Rod side held at tank pressure (PRC with the rod vented; the same in every lane).
    pub rod_vented: bool,
    /// Angle of D–G in the reference configuration, rad.
    pub boom_angle_ref: R,
}

/// Quantities observed at one state (besides the states themselves).
#[derive(Clone, Copy, Debug)]
pub struct Observation<R: Real = f64> {
    /// Road height under the front and rear axles (contact-patch averages), m.
    pub road_front: R,
    pub road_rear: R,
    /// Vertical acceleration of the cab point, gravity removed, m/s².
    pub cabin_acc: R,
    /// Piston position x_cyl, m.
    pub cyl_position: R,
    /// Chamber pressures, Pa gauge.
    pub p_a: R,
    pub p_b: R,
    /// Vertical tire forces on the front and rear axles, N (≥ 0).
    pub tire_front: R,
    pub tire_rear: R,
}

impl<R: Real> Default for Observation<R> {
    fn default() -> Self {
        let z = R::splat(0.0);
        Observation {
            road_front: z,
            road_rear: z,
            cabin_acc: z,
            cyl_position: z,
            p_a: z,
            p_b: z,
            tire_front: z,
            tire_rear: z,
        }
    }
}

impl Plant {
    pub fn new(s: &Scenario, circuit: Circuit) -> Plant {
        let body = Body::new(s);
        let road = RoadModel::new(&s.road, body.wheelbase(), s.sim.duration, s.tires.contact_length);
        Plant {
            cyl: Cylinders::new(&s.cylinder),
            acc: Accumulator::new(&s.prc),
            road: [road],
            road_shared: true,
            tires: TireLaw::new(&s.tires),
            valve_k: s.valve.flow_gain,
            valve_wn: s.valve.natural_frequency,
            valve_zeta: s.valve.damping_ratio,
            rod_vented: circuit == Circuit::Passive && s.prc.rod_vented,
            boom_angle_ref: crate::numerics::math::atan2(body.g_d[1], body.g_d[0]),
            circuit,
            body,
        }
    }
}

impl<R: Real> Plant<R> {
    /// The plants of `R::LANES` variants side by side, lane i from `each[i]`. They must share
    /// the discrete settings: the circuit, the vented rod, the orifice, the slope force.
    pub fn gather(each: &[&Plant]) -> Plant<R> {
        let f = |g: fn(&Plant) -> f64| R::from_fn(|i| g(each[i]));
        let t = |g: fn(&TireLaw) -> f64| R::from_fn(|i| g(&each[i].tires));
        Plant {
            body: Body::gather(&each.iter().map(|p| &p.body).collect::<Vec<_>>()),
            cyl: Cylinders::gather(&each.iter().map(|p| &p.cyl).collect::<Vec<_>>()),
            acc: Accumulator::gather(&each.iter().map(|p| &p.acc).collect::<Vec<_>>()),
            road: R::each(|i| each[i].road[0].clone()),
            road_shared: each.iter().all(|p| p.road[0] == each[0].road[0]),
            tires: TireLaw {
                per_axle: t(|t| t.per_axle),
                free_radius: t(|t| t.free_radius),
                vertical_stiffness: t(|t| t.vertical_stiffness),
                vertical_damping: t(|t| t.vertical_damping),
                horizontal_stiffness: t(|t| t.horizontal_stiffness),
                horizontal_damping: t(|t| t.horizontal_damping),
                slope_force: each[0].tires.slope_force,
            },
            valve_k: f(|p| p.valve_k),
            valve_wn: f(|p| p.valve_wn),
            valve_zeta: f(|p| p.valve_zeta),
            circuit: each[0].circuit,
            rod_vented: each[0].rod_vented,
            boom_angle_ref: f(|p| p.boom_angle_ref),
        }
    }

    /// Horizontal and vertical force of one axle's tires on the axle, N: the vertical
    /// spring-damper on the deflection (pushing only), the horizontal spring-damper on the
    /// surge, and with `slope_force` the tilt of the contact normal, −F_y·h'(s).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn tire_force(
        &self,
        p: V2<R>,
        v: V2<R>,
        x_ref: R,
        y_road: R,
        vy_road: R,
        slope: R,
        x_road: R,
        vx_road: R,
    ) -> [R; 2] {
        let t = &self.tires;
        let n = t.per_axle;
        let zero = R::splat(0.0);
        let deflection = t.free_radius - (p[1] - y_road);
        let touching = deflection.gt(zero);
        if !R::any(touching) {
            return [zero, zero];
        }
        let fy = (n * (t.vertical_stiffness * deflection - t.vertical_damping * (v[1] - vy_road))).max(zero);
        // Rebounding faster than the tire recovers: no contact force, vertical or horizontal.
        let contact = touching & fy.gt(zero);
        if !R::any(contact) {
            return [zero, zero];
        }
        let mut fx = -n * (t.horizontal_stiffness * (p[0] - x_ref - x_road) + t.horizontal_damping * (v[0] - vx_road));
        if t.slope_force {
            fx -= fy * slope;
        }
        [R::select(contact, fx, zero), R::select(contact, fy, zero)]
    }

    /// ẋ = f(t, x) for a held valve command u (V); optionally the observed quantities.
    /// Always inlined: into the run loop, compiled there for the lanes' vector width.
    #[inline(always)]
    pub fn rates(&self, t: f64, x: &[R; N], u: R, dx: &mut [R; N], obs: Option<&mut Observation<R>>) {
        let pose = self.pose(t, x);
        self.rates_at(&pose, x, u, dx, obs);
    }

    /// The part of f(t, x) that only the time and the positions (x_H, y_H, θ1, θ2) enter: the
    /// bodies' pose, the road input, the cylinders' geometry. The other states of `x` are not
    /// read (a test checks it), so the run loop can compute a stage's pose from its positions
    /// alone, ahead of the stage before ([`crate::numerics::integrate::Posed`]).
    #[inline(always)]
    pub fn pose(&self, t: f64, x: &[R; N]) -> PlantPose<R> {
        let q = [x[ix::X_H], x[ix::Y_H], x[ix::THETA1], x[ix::THETA2]];
        let body = crate::physics::vehicle::Pose::new(&self.body, &q);
        let mut road = RoadInput::<R>::default();
        if self.road_shared {
            // Off the bumps the input is exactly zero, as `at` would give it.
            if !self.road[0].quiet(t) {
                road = RoadInput::splat(&self.road[0].at(t));
            }
        } else {
            for i in 0..R::LANES {
                if !self.road[i].quiet(t) {
                    road.set_lane(i, &self.road[i].at(t));
                }
            }
        }
        // Lift cylinders between C (chassis) and E (implement).
        let (len, jac) = cylinder_jacobian(&body);
        let x_cyl = len - self.cyl.retracted_length;
        PlantPose { body, road, jac, x_cyl, volumes: self.cyl.volumes(x_cyl) }
    }

    /// ẋ = f(t, x) at the pose of (t, x) ([`Self::pose`]); the same operations as
    /// [`Self::rates`], so the same bits.
    #[inline(always)]
    pub fn rates_at(&self, pose: &PlantPose<R>, x: &[R; N], u: R, dx: &mut [R; N], obs: Option<&mut Observation<R>>) {
        // The gas law first: its exponential is a long chain of dependent operations on a state
        // of its own, which the processor can work through beside the bodies' dynamics only if
        // it is issued before them (the orifice flow at the end needs it).
        let gas = match self.circuit {
            Circuit::Passive => self.acc.gas(x[ix::ACC_GAS]),
            Circuit::Valve => (R::splat(0.0), R::splat(0.0)),
        };
        let qd = [x[ix::VX_H], x[ix::VY_H], x[ix::OMEGA1], x[ix::OMEGA2]];
        let b = &self.body;
        let k = Kinematics::at(pose.body, &qd);
        let road = pose.road;

        let mut gf = GenForce::default();
        // Tires under A and B, horizontal references at the reference axle positions.
        let x_ref_a = b.h0[0] + b.a_h[0];
        let x_ref_b = b.h0[0] + b.b_h[0];
        let fa = self.tire_force(
            k.pose.p_a,
            k.v_a,
            x_ref_a,
            road.y_front,
            road.vy_front,
            road.slope_front,
            road.x_front,
            road.vx_front,
        );
        let fb = self.tire_force(
            k.pose.p_b,
            k.v_b,
            x_ref_b,
            road.y_rear,
            road.vy_rear,
            road.slope_rear,
            road.x_rear,
            road.vx_rear,
        );
        gf.on_chassis(k.pose.r_ah, fa);
        gf.on_chassis(k.pose.r_bh, fb);

        // Lift cylinders between C (chassis) and E (implement), through their length's
        // Jacobian (model 2.3.0, docs/model.md §2.5), from the pose.
        let (jac, x_cyl) = (pose.jac, pose.x_cyl);
        let l_dot = qd[2] * jac[0] + qd[3] * jac[1];
        let (p_a, p_b) = self.pressures_at(pose.volumes, x);
        let f_cyl = self.cyl.force(p_a, p_b, l_dot) + self.end_stop_force(x_cyl, l_dot);

        // The cylinder's generalized force enters last: it is on the chain from this stage's
        // velocities to its accelerations, the rest is not.
        let qdd = accelerations(b, &k, &qd, gf, [f_cyl * jac[0], f_cyl * jac[1]]);
        dx[ix::X_H] = qd[0];
        dx[ix::Y_H] = qd[1];
        dx[ix::THETA1] = qd[2];
        dx[ix::THETA2] = qd[3];
        dx[ix::VX_H] = qdd[0];
        dx[ix::VY_H] = qdd[1];
        dx[ix::OMEGA1] = qdd[2];
        dx[ix::OMEGA2] = qdd[3];

        // Valve flow Q > 0 lowers: out of the piston side, α·Q into the rod side.
        let flow = x[ix::FLOW];
        self.command_rates(x, u, dx);
        let q_acc = match self.circuit {
            Circuit::Passive => self.acc.flow_in(p_a, gas, x[ix::ACC_GAS]),
            Circuit::Valve => R::splat(0.0),
        };
        dx[ix::ACC_GAS] = match self.circuit {
            Circuit::Passive => self.acc.state_rate(q_acc, gas.1),
            Circuit::Valve => R::splat(0.0),
        };
        let (dva, dvb) = self.cyl.oil_rates(p_a, p_b, -flow, self.cyl.alpha * flow, q_acc);
        dx[ix::OIL_A] = dva;
        dx[ix::OIL_B] = if self.rod_vented { R::splat(0.0) } else { dvb };

        if let Some(o) = obs {
            let r_cab = rot_sc(k.pose.sc1, b.cab_h);
            *o = Observation {
                road_front: road.y_front,
                road_rear: road.y_rear,
                cabin_acc: chassis_point_vertical_acc(r_cab, &qd, &qdd),
                cyl_position: x_cyl,
                p_a,
                p_b,
                tire_front: fa[1],
                tire_rear: fb[1],
            };
        }
    }

    /// The only rates the valve command u (V) enters: the valve's second-order flow law,
    /// (dQ/dt, dQ̇/dt). The run loop evaluates [`Plant::rates`] with the held command, samples
    /// the controller on that evaluation's observation, and rewrites these two for the new
    /// command (a test checks that this equals `rates` with the new command, bit for bit).
    #[inline(always)]
    pub fn command_rates(&self, x: &[R; N], u: R, dx: &mut [R; N]) {
        let (dq, dqd) = valve_rates(self.valve_k, self.valve_wn, self.valve_zeta, u, x[ix::FLOW], x[ix::FLOW_RATE]);
        dx[ix::FLOW] = dq;
        dx[ix::FLOW_RATE] = dqd;
    }

    /// Force of the cylinders' end stops, N (positive extends): a stiff spring-damper against
    /// the piston once it passes either end of its stroke, pushing only (cushioned contact).
    #[inline(always)]
    pub fn end_stop_force(&self, x: R, v: R) -> R {
        let stroke = self.cyl.stroke;
        let zero = R::splat(0.0);
        if R::LANES > 1 {
            // Ensembles: both sides in every lane and selects, the same values lane by lane (a
            // few operations; the branches' calls cost more).
            let below = (x * -END_STOP_STIFFNESS - v * END_STOP_DAMPING).max(zero);
            let above = ((x - stroke) * -END_STOP_STIFFNESS - v * END_STOP_DAMPING).min(zero);
            return R::select(x.lt(zero), below, R::select(x.gt(stroke), above, zero));
        }
        R::select_with(
            x.lt(zero),
            || (x * -END_STOP_STIFFNESS - v * END_STOP_DAMPING).max(zero),
            || {
                R::select_with(
                    x.gt(stroke),
                    || ((x - stroke) * -END_STOP_STIFFNESS - v * END_STOP_DAMPING).min(zero),
                    || zero,
                )
            },
        )
    }

    /// Boom angle relative to the chassis: the angle of the line D–G in the chassis frame, rad.
    #[inline(always)]
    pub fn boom_angle(&self, x: &[R; N]) -> R {
        self.boom_angle_ref + x[ix::THETA2] - x[ix::THETA1]
    }

    /// Piston position x_cyl = |E − C| − l_cyl⁰, m. The cylinder length depends on the boom
    /// angle relative to the chassis only: E − C = R(θ1)(D⁰ − C⁰) + R(θ2)(E⁰ − D⁰).
    #[inline(always)]
    pub fn piston_position(&self, x: &[R; N]) -> R {
        let b = &self.body;
        let ce = add(rot_sc(x[ix::THETA1].sin_cos(), sub(b.d_h, b.c_h)), rot_sc(x[ix::THETA2].sin_cos(), b.e_d));
        (ce[0] * ce[0] + ce[1] * ce[1]).sqrt() - self.cyl.retracted_length
    }

    /// Chamber pressures p_A, p_B (Pa) at piston position x_cyl (m); p_B is tank (0) when
    /// the rod side is vented.
    #[inline(always)]
    pub fn chamber_pressures(&self, x_cyl: R, x: &[R; N]) -> (R, R) {
        self.pressures_at(self.cyl.volumes(x_cyl), x)
    }

    /// Chamber pressures p_A, p_B (Pa) in chambers of volumes (V_A, V_B) (m³); p_B is tank (0)
    /// when the rod side is vented.
    #[inline(always)]
    pub fn pressures_at(&self, (va, vb): (R, R), x: &[R; N]) -> (R, R) {
        // A vented rod side's oil state is not read: its pressure (often below the cavitation
        // knee, an exponential) is not computed.
        let p_b = if self.rod_vented { R::splat(0.0) } else { self.cyl.pressure(x[ix::OIL_B], vb) };
        (self.cyl.pressure(x[ix::OIL_A], va), p_b)
    }

    /// Chamber pressures p_A, p_B (Pa) of a state.
    #[inline(always)]
    pub fn pressures(&self, x: &[R; N]) -> (R, R) {
        self.chamber_pressures(self.piston_position(x), x)
    }

    /// Load pressure p_L = p_A − α·p_B (eq. 4.4), Pa.
    #[inline(always)]
    pub fn pressure_load(&self, x: &[R; N]) -> R {
        let (p_a, p_b) = self.pressures(x);
        p_a - self.cyl.alpha * p_b
    }
}

/// The lift cylinders' length l = |CE| (m) and the angular part of its Jacobian
/// J = ∂l/∂q = (0, 0, J_θ1, J_θ2), m/rad, at a pose:
///   J_θ1 = ((D − C) × (E − C))/l,  J_θ2 = ((E − D) × (E − C))/l
/// (rotated offsets r_DH − r_CH and r_ED; the chassis translation moves C and E alike, so its
/// entries are zero). Then l̇ = J·q̇, and by virtual work the cylinder force F along CE (on E,
/// reversed on C) enters the equations of motion as the generalized force J F alone: the
/// same as summing its point contributions (§2.3), without the terms that cancel.
#[inline(always)]
pub fn cylinder_jacobian<R: Real>(k: &crate::physics::vehicle::Pose<R>) -> (R, [R; 2]) {
    let ce = sub(k.p_e, k.p_c);
    let len = (ce[0] * ce[0] + ce[1] * ce[1]).sqrt();
    // One division for both entries.
    let inv_len = R::splat(1.0) / len;
    (len, [cross(sub(k.r_dh, k.r_ch), ce) * inv_len, cross(k.r_ed, ce) * inv_len])
}

/// Where the piston (at x_cyl, m) has sunk more than [`END_STOP_LIMIT`] past either end of its
/// stroke (m), lane by lane; a NaN position is not (the finiteness checks catch it).
#[inline(always)]
pub fn piston_out_of_range<R: Real>(x_cyl: R, stroke: R) -> R::Mask {
    x_cyl.lt(R::splat(-END_STOP_LIMIT)) | x_cyl.gt(stroke + END_STOP_LIMIT)
}

/// Check the states that have a physical range: the piston (at x_cyl, m) may rest on an end
/// stop of a stroke (m), but not sink 5 cm past it.
pub fn check_piston_range(t: f64, x_cyl: f64, stroke: f64) -> Result<(), RunError> {
    if piston_out_of_range(x_cyl, stroke) {
        return Err(RunError::OutOfRange {
            time: t,
            what: format!(
                "lift cylinder piston at {x_cyl:.4} m, far outside its stroke [0, {stroke}] m: the end stop could not hold it"
            ),
        });
    }
    Ok(())
}

impl Plant {
    /// Static equilibrium at t = 0: solve (x_H, y_H, θ1, p_A) so that every generalized
    /// acceleration is zero, with the boom at its reference angle relative to the chassis
    /// (θ2 = θ1), p_B at its static value (tank if vented), the valve at rest. Newton's method
    /// with a finite-difference Jacobian; the accumulator starts at the holding pressure.
    pub fn equilibrium(&self, p_b_static: f64) -> Result<[f64; N], RunError> {
        let p_b = if self.rod_vented { 0.0 } else { p_b_static };
        let b = &self.body;
        // Initial guess: reference pose, holding pressure from the moment balance about D.
        // Sink by the mean static tire deflection so that both axles start in contact.
        let k_all = 2.0 * self.tires.per_axle * self.tires.vertical_stiffness;
        let mut z = [b.h0[0], b.h0[1] - (b.m1 + b.m2) * b.g / k_all, 0.0, 0.0];
        {
            let m_d = b.m2 * b.g * b.g_d[0];
            let ce = sub(add(b.d_h, b.e_d), b.c_h);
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
                x[ix::ACC_GAS] = self.acc.state_at(z[3]);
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
                if self.circuit == Circuit::Passive && self.acc.orifice_open && z[3] <= self.acc.precharge {
                    return Err(RunError::Equilibrium {
                        reason: format!(
                            "the accumulator's precharge ({:.1} bar) is at or above the holding pressure ({:.1} bar): \
                             it would hold no oil and the boom would sink onto it",
                            self.acc.precharge / 1e5,
                            z[3] / 1e5
                        ),
                    });
                }
                if z[3] > self.cyl.relief_pressure {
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

/// What [`Plant::pose`] computes from a stage's time and positions.
#[derive(Clone, Copy, Debug)]
pub struct PlantPose<R: Real = f64> {
    /// The bodies' points and the mass matrix's reduced form.
    pub body: crate::physics::vehicle::Pose<R>,
    /// The road under the tires at the stage's time.
    pub road: RoadInput<R>,
    /// The cylinders' length Jacobian (J_θ1, J_θ2), m/rad ([`cylinder_jacobian`]).
    pub jac: [R; 2],
    /// Piston position x_cyl = |CE| − l_cyl⁰, m.
    pub x_cyl: R,
    /// Chamber volumes (V_A, V_B) of all n cylinders at x_cyl, m³.
    pub volumes: (R, R),
}

/// The plant with its valve command held (zero-order hold between controller samples).
pub struct Held<'a, R: Real = f64> {
    pub plant: &'a Plant<R>,
    pub u: R,
}

impl<R: Real> crate::numerics::integrate::Posed<N, R> for Held<'_, R> {
    type Pose = PlantPose<R>;
    const KINEMATIC: &'static [(usize, usize)] =
        &[(ix::X_H, ix::VX_H), (ix::Y_H, ix::VY_H), (ix::THETA1, ix::OMEGA1), (ix::THETA2, ix::OMEGA2)];
    #[inline(always)]
    fn pose(&self, t: f64, x: &[R; N]) -> PlantPose<R> {
        self.plant.pose(t, x)
    }
    #[inline(always)]
    fn derivatives_at(&self, pose: &PlantPose<R>, x: &[R; N], dx: &mut [R; N]) {
        self.plant.rates_at(pose, x, self.u, dx, None);
    }
}

impl<R: Real> System<N, R> for Held<'_, R> {
    #[inline(always)]
    fn derivatives(&self, t: f64, x: &[R; N], dx: &mut [R; N]) {
        self.plant.rates(t, x, self.u, dx, None);
    }
    fn state_name(&self, i: usize) -> &'static str {
        STATE_NAMES[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The run loop computes a stage's pose from its positions alone (`rk3_step_posed`), so
    /// the pose must not read any other state: every other state changed, the same bits.
    #[test]
    fn the_pose_reads_only_the_time_and_the_positions() {
        let s = crate::presets::case1();
        for circuit in [Circuit::Valve, Circuit::Passive] {
            let plant = Plant::new(&s, circuit);
            let x = plant.equilibrium(s.cylinder.rod_pressure_static).unwrap();
            let mut other = x;
            for (i, v) in other.iter_mut().enumerate().skip(ix::VX_H) {
                *v = *v * 1.5 + 0.01 * i as f64;
            }
            // On the bump, so the road input is not zero.
            let t = 1.3;
            assert_eq!(format!("{:?}", plant.pose(t, &x)), format!("{:?}", plant.pose(t, &other)));
            let mut moved = x;
            moved[ix::THETA2] += 1e-3;
            assert_ne!(format!("{:?}", plant.pose(t, &x)), format!("{:?}", plant.pose(t, &moved)));
        }
    }

    /// The Jacobian form of l̇ and of the cylinder's generalized force against the points'
    /// velocities and forces (§2.3, §2.5) and against a finite difference of the length.
    #[test]
    fn the_cylinder_jacobian_gives_the_points_velocity_and_force() {
        let mut s = crate::presets::case1();
        for payload in [0.0, 4500.0] {
            s.payload.mass = payload;
            let plant = Plant::new(&s, Circuit::Valve);
            let b = &plant.body;
            for (q, qd) in [
                ([0.0, 1.2, 0.0, 0.0], [0.3, -0.2, 0.5, -0.7]),
                ([0.01, 1.19, 0.03, -0.2], [0.1, -0.3, 0.5, -1.2]),
                ([-0.02, 1.21, -0.05, 0.4], [-0.2, 0.2, -0.7, 0.9]),
            ] {
                let k = Kinematics::new(b, &q, &qd);
                let (len, jac) = cylinder_jacobian(&k.pose);
                let ce = sub(k.pose.p_e, k.pose.p_c);
                let e = [ce[0] / len, ce[1] / len];
                // l̇ = e·(v_E − v_C).
                let rel_v = sub(k.v_e, k.v_c);
                let l_dot_points = e[0] * rel_v[0] + e[1] * rel_v[1];
                let l_dot = qd[2] * jac[0] + qd[3] * jac[1];
                approx::assert_relative_eq!(l_dot, l_dot_points, max_relative = 1e-12, epsilon = 1e-15);
                // l̇ = dl/dt along q̇, by a central difference of the length.
                let h = 1e-6;
                let length = |sign: f64| {
                    let qh: [f64; 4] = std::array::from_fn(|i| q[i] + sign * h * qd[i]);
                    cylinder_jacobian(&crate::physics::vehicle::Pose::new(b, &qh)).0
                };
                approx::assert_relative_eq!(l_dot, (length(1.0) - length(-1.0)) / (2.0 * h), max_relative = 1e-7);
                // F along e on E (an implement point) and −F on C (a chassis point).
                let f = 3.7e5;
                let mut points = GenForce::default();
                points.on_implement(k.pose.r_dh, k.pose.r_ed, [f * e[0], f * e[1]]);
                points.on_chassis(k.pose.r_ch, [-f * e[0], -f * e[1]]);
                let want = [0.0, 0.0, f * jac[0], f * jac[1]];
                for (got, want) in points.0.iter().zip(want) {
                    approx::assert_abs_diff_eq!(*got, want, epsilon = 1e-9 * f);
                }
            }
        }
    }
}
