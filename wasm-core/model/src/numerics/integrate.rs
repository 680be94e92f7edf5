//! Fixed-step integration of a [`System`] and the errors that say where and why it failed.

use crate::numerics::lanes::Real;
use serde::Serialize;

/// The right-hand side ẋ = f(t, x) of an ODE with N states, for one variant (`R = f64`) or
/// several in ensemble lanes ([`crate::numerics::lanes`]).
pub trait System<const N: usize, R: Real = f64> {
    /// Write f(t, x) into `dx`.
    fn derivatives(&self, t: f64, x: &[R; N], dx: &mut [R; N]);
    /// Name of state i, for error messages.
    fn state_name(&self, i: usize) -> &'static str;
}

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RunError {
    /// A state became NaN or infinite.
    #[error("numerical blow-up at t = {time:.6} s: state `{state}` became {value}")]
    NonFinite { time: f64, state: String, value: String },
    /// A state left its physical range.
    #[error("at t = {time:.6} s: {what}")]
    OutOfRange { time: f64, what: String },
    /// The static equilibrium could not be found.
    #[error("no static equilibrium: {reason}")]
    Equilibrium { reason: String },
    /// The caller asked the run to stop (its client went away or its deadline passed).
    #[error("stopped at t = {time:.6} s: the run was cancelled")]
    Cancelled { time: f64 },
}

/// One step of Kutta's third-order method (RK3) of size h from (t, x), given k1 = f(t, x)
/// already evaluated: k2 = f(t + h/2, x + h/2·k1), k3 = f(t + h, x + h·(2k2 − k1)),
/// x ← x + h/6·(k1 + 4k2 + k3). Three evaluations a step; stable for λh on the negative real
/// axis down to −2.51 and on the imaginary axis to ±1.73 (docs/model.md §10.1 for why third
/// order, not RK4's fourth).
#[inline(always)]
pub(crate) fn rk3_step<S: System<N, R>, R: Real, const N: usize>(sys: &S, t: f64, x: &mut [R; N], h: f64, k1: &[R; N]) {
    let zero = R::splat(0.0);
    let mut k2 = [zero; N];
    let mut k3 = [zero; N];
    let mut tmp = stage2_states(x, k1, h);
    sys.derivatives(t + 0.5 * h, &tmp, &mut k2);
    for i in 0..N {
        tmp[i] = stage3(x[i], k1[i], k2[i], h);
    }
    sys.derivatives(t + h, &tmp, &mut k3);
    for i in 0..N {
        x[i] = advance(x[i], k1[i], k2[i], k3[i], h);
    }
}

/// RK3's stage states and its update, one state at a time, shared by [`rk3_step`] and
/// [`rk3_step_posed`] (whose positions ahead must be these very operations): stage 2's
/// x + h/2·k1, stage 3's x + h·(2k2 − k1), the step's x + h/6·(k1 + 4k2 + k3).
#[inline(always)]
fn stage2_states<R: Real, const N: usize>(x: &[R; N], k1: &[R; N], h: f64) -> [R; N] {
    let mut tmp = [R::splat(0.0); N];
    for i in 0..N {
        tmp[i] = stage2(x[i], k1[i], h);
    }
    tmp
}
#[inline(always)]
fn stage2<R: Real>(x: R, k1: R, h: f64) -> R {
    x + k1 * (0.5 * h)
}
#[inline(always)]
fn stage3<R: Real>(x: R, k1: R, k2: R, h: f64) -> R {
    x + (k2 * 2.0 - k1) * h
}
#[inline(always)]
fn advance<R: Real>(x: R, k1: R, k2: R, k3: R, h: f64) -> R {
    x + (k1 + k2 * 4.0 + k3) * (h / 6.0)
}

/// A [`System`] whose right-hand side splits into a part that only the time and some states
/// enter (the *pose*: for a mechanism, its positions) and the rest, with each of those states'
/// rate another state: ẋ_p = x_v exactly for every (p, v) in [`Posed::KINEMATIC`].
///
/// Then an RK stage's positions follow from the stage before it without its rates
/// (x_p + c·h·k_p with k_p = x_v of that stage), and [`rk3_step_posed`] computes each stage's
/// pose ahead of the stage before it. The processor overlaps the two: the pose's work (sines,
/// square roots, divisions) leaves the chain from one stage's velocities to the next's. Same
/// operations on the same values as [`rk3_step`] with [`System::derivatives`], so the same bits.
pub trait Posed<const N: usize, R: Real = f64>: System<N, R> {
    /// What [`Posed::pose`] computes.
    type Pose: Copy;
    /// (position state, velocity state) pairs with ẋ_p = x_v; the pose reads only the states
    /// p listed here.
    const KINEMATIC: &'static [(usize, usize)];
    /// The pose at time t of the states `x` (only the positions are read).
    fn pose(&self, t: f64, x: &[R; N]) -> Self::Pose;
    /// f(t, x), given `pose` = `self.pose(t, x)`.
    fn derivatives_at(&self, pose: &Self::Pose, x: &[R; N], dx: &mut [R; N]);
}

/// [`rk3_step`] for a [`Posed`] system, each stage's pose computed before the stage ahead of it
/// is evaluated: `pose2` (at t + h/2, from `x + h/2·k1`'s positions, i.e. x_p + h/2·x_v) is the
/// caller's, computed before k1; stage 3's pose is computed before k2, and the next step's first
/// pose (at `t_next`, the next step's time as its caller computes it) before k3 and returned.
#[inline(always)]
pub(crate) fn rk3_step_posed<S: Posed<N, R>, R: Real, const N: usize>(
    sys: &S,
    t: f64,
    t_next: f64,
    x: &mut [R; N],
    h: f64,
    k1: &[R; N],
    pose2: &S::Pose,
) -> S::Pose {
    let zero = R::splat(0.0);
    let mut k2 = [zero; N];
    let mut k3 = [zero; N];
    let mut tmp = stage2_states(x, k1, h);
    // Stage 3's positions, with k2_p = x_v of stage 2 (tmp).
    let mut ahead = [zero; N];
    for &(p, v) in S::KINEMATIC {
        ahead[p] = stage3(x[p], k1[p], tmp[v], h);
    }
    let pose3 = sys.pose(t + h, &ahead);
    sys.derivatives_at(pose2, &tmp, &mut k2);
    for i in 0..N {
        tmp[i] = stage3(x[i], k1[i], k2[i], h);
    }
    // The next step's positions, with k3_p = x_v of stage 3.
    for &(p, v) in S::KINEMATIC {
        ahead[p] = advance(x[p], k1[p], k2[p], tmp[v], h);
    }
    let pose_next = sys.pose(t_next, &ahead);
    sys.derivatives_at(&pose3, &tmp, &mut k3);
    for i in 0..N {
        x[i] = advance(x[i], k1[i], k2[i], k3[i], h);
    }
    pose_next
}

/// Stage 2's positions of an RK3 step from x (x_p + h/2·x_v, as [`rk3_step_posed`] forms
/// them), for [`Posed::pose`] before k1 is evaluated.
#[inline(always)]
pub(crate) fn half_step_positions<S: Posed<N, R>, R: Real, const N: usize>(x: &[R; N], h: f64) -> [R; N] {
    let mut ahead = [R::splat(0.0); N];
    for &(p, v) in S::KINEMATIC {
        ahead[p] = stage2(x[p], x[v], h);
    }
    ahead
}

/// Σ v·0 over a state, lane by lane: ±0 where every value is finite, NaN where one is not
/// (v·0 is NaN for ±∞ or NaN): one branch for a whole state, in every lane at once.
#[inline(always)]
pub(crate) fn finite_probe<R: Real, const N: usize>(x: &[R; N]) -> R {
    x.iter().fold(R::splat(0.0), |acc, v| acc + *v * 0.0)
}

/// Check that every state is finite; name the first that is not.
#[inline]
pub(crate) fn check_finite<S: System<N>, const N: usize>(sys: &S, t: f64, x: &[f64; N]) -> Result<(), RunError> {
    if finite_probe(x) == 0.0 {
        return Ok(());
    }
    for (i, v) in x.iter().enumerate() {
        if !v.is_finite() {
            return Err(RunError::NonFinite { time: t, state: sys.state_name(i).to_string(), value: format!("{v}") });
        }
    }
    Ok(())
}

/// Integrate from t0 to t1 with n fixed steps of [`rk3_step`] (for tests).
pub fn integrate<S: System<N>, const N: usize>(
    sys: &S,
    t0: f64,
    x0: [f64; N],
    t1: f64,
    steps: usize,
) -> Result<[f64; N], RunError> {
    let h = (t1 - t0) / steps as f64;
    let mut x = x0;
    let mut k1 = [0.0; N];
    for i in 0..steps {
        let t = t0 + i as f64 * h;
        sys.derivatives(t, &x, &mut k1);
        rk3_step(sys, t, &mut x, h, &k1);
        check_finite(sys, t + h, &x)?;
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Damped oscillator ẍ + 2ζω ẋ + ω² x = 0.
    struct Osc {
        w: f64,
        z: f64,
    }
    impl System<2> for Osc {
        fn derivatives(&self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
            dx[0] = x[1];
            dx[1] = -self.w * self.w * x[0] - 2.0 * self.z * self.w * x[1];
        }
        fn state_name(&self, i: usize) -> &'static str {
            ["x", "v"][i]
        }
    }

    #[test]
    fn rk3_matches_analytic_damped_oscillator_with_third_order_convergence() {
        let (w, z) = (10.0, 0.1);
        let sys = Osc { w, z };
        let wd = w * (1.0 - z * z).sqrt();
        let exact = |t: f64| (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
        let e1 = (integrate(&sys, 0.0, [1.0, 0.0], 2.0, 400).unwrap()[0] - exact(2.0)).abs();
        let e2 = (integrate(&sys, 0.0, [1.0, 0.0], 2.0, 800).unwrap()[0] - exact(2.0)).abs();
        assert_relative_eq!(integrate(&sys, 0.0, [1.0, 0.0], 2.0, 800).unwrap()[0], exact(2.0), epsilon = 1e-6);
        let order = (e1 / e2).log2();
        assert!(order > 2.8 && order < 3.2, "observed order {order} ({e1:e}, {e2:e})");
    }

    /// The oscillator with its spring force as the pose (it reads only the position).
    impl Posed<2> for Osc {
        type Pose = f64;
        const KINEMATIC: &'static [(usize, usize)] = &[(0, 1)];
        fn pose(&self, t: f64, x: &[f64; 2]) -> f64 {
            // A time dependence too, so that a stage's pose at the wrong time would show.
            -self.w * self.w * x[0] * (1.0 + 0.1 * t)
        }
        fn derivatives_at(&self, spring: &f64, x: &[f64; 2], dx: &mut [f64; 2]) {
            dx[0] = x[1];
            dx[1] = *spring - 2.0 * self.z * self.w * x[1];
        }
    }

    #[test]
    fn the_posed_step_gives_the_plain_steps_bits() {
        struct Timed(Osc);
        impl System<2> for Timed {
            fn derivatives(&self, t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
                self.0.derivatives_at(&self.0.pose(t, x), x, dx);
            }
            fn state_name(&self, i: usize) -> &'static str {
                self.0.state_name(i)
            }
        }
        let sys = Timed(Osc { w: 10.0, z: 0.1 });
        let h = 0.01;
        let (mut plain, mut posed) = ([1.0, 0.0], [1.0, 0.0]);
        let mut pose = sys.0.pose(0.0, &posed);
        for i in 0..500 {
            let t = i as f64 * h;
            let mut k1 = [0.0; 2];
            sys.derivatives(t, &plain, &mut k1);
            rk3_step(&sys, t, &mut plain, h, &k1);
            let pose2 = sys.0.pose(t + 0.5 * h, &half_step_positions::<Osc, f64, 2>(&posed, h));
            let mut k1 = [0.0; 2];
            sys.0.derivatives_at(&pose, &posed, &mut k1);
            pose = rk3_step_posed(&sys.0, t, (i + 1) as f64 * h, &mut posed, h, &k1, &pose2);
            assert_eq!(plain.map(f64::to_bits), posed.map(f64::to_bits), "step {i}");
        }
    }

    #[test]
    fn blow_up_names_state_and_time() {
        struct Boom;
        impl System<1> for Boom {
            fn derivatives(&self, _t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
                dx[0] = x[0] * x[0] * 1e6;
            }
            fn state_name(&self, _i: usize) -> &'static str {
                "runaway"
            }
        }
        let err = integrate(&Boom, 0.0, [1.0], 1.0, 1000).unwrap_err();
        match err {
            RunError::NonFinite { time, state, .. } => {
                assert_eq!(state, "runaway");
                assert!(time > 0.0 && time < 1.0);
            }
            e => panic!("unexpected {e:?}"),
        }
    }
}
