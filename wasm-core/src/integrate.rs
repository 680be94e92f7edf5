//! Fixed-step integration of a [`System`] and the errors that say where and why it failed.

use crate::lanes::Real;
use serde::Serialize;

/// The right-hand side ẋ = f(t, x) of an ODE with N states, for one variant (`R = f64`) or
/// several in ensemble lanes ([`crate::lanes`]).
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
    let mut tmp = [zero; N];
    let mut k2 = [zero; N];
    let mut k3 = [zero; N];
    for i in 0..N {
        tmp[i] = x[i] + k1[i] * (0.5 * h);
    }
    sys.derivatives(t + 0.5 * h, &tmp, &mut k2);
    for i in 0..N {
        tmp[i] = x[i] + (k2[i] * 2.0 - k1[i]) * h;
    }
    sys.derivatives(t + h, &tmp, &mut k3);
    for i in 0..N {
        x[i] += (k1[i] + k2[i] * 4.0 + k3[i]) * (h / 6.0);
    }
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
