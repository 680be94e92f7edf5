//! Ride controllers, sampled at their own rate with a zero-order hold on the valve command.
//!
//! Active ride control (thesis ch. 4-5): a filter on the measured load pressure p_L
//! (high-pass K_f·s/(τs+1) or low-pass K_f/(τs+1), Tustin-discretised) gives the pressure
//! command; separate gains scale it when it lowers (> 0) or raises (< 0) the boom; a PD loop on
//! the boom angle, switched by the counter/threshold state machine of figure 5.3, is added;
//! the sum is saturated at ±command_limit.

use crate::numerics::lanes::gather;
use crate::numerics::lanes::Real;
use crate::scenario::{ArcParams, FilterKind};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// First-order discrete filter y = (b0 x + b1 x⁻ ) + a1 y⁻ from a Tustin (bilinear) map
/// s → (2/T)(z − 1)/(z + 1) of a continuous first-order section; in ensemble lanes
/// (`FirstOrder<Lanes<L>>`), each lane's coefficients and state.
#[derive(Clone, Debug)]
pub struct FirstOrder<R: Real = f64> {
    b0: R,
    b1: R,
    a1: R,
    x_prev: R,
    y_prev: R,
}

impl<R: Real> FirstOrder<R> {
    /// One sample, lane by lane.
    #[inline(always)]
    pub fn step(&mut self, x: R) -> R {
        let y = self.b0 * x + self.b1 * self.x_prev + self.a1 * self.y_prev;
        self.x_prev = x;
        self.y_prev = y;
        y
    }

    /// The lanes' filters side by side.
    fn gather(each: &[&FirstOrder]) -> Self {
        gather!(each => FirstOrder { b0, b1, a1, x_prev, y_prev })
    }
}

impl FirstOrder {
    /// K·s/(τs + 1) sampled every `ts` seconds.
    pub fn high_pass(k: f64, tau: f64, ts: f64) -> FirstOrder {
        let d = 2.0 * tau + ts;
        FirstOrder { b0: 2.0 * k / d, b1: -2.0 * k / d, a1: (2.0 * tau - ts) / d, x_prev: 0.0, y_prev: 0.0 }
    }
    /// K/(τs + 1) sampled every `ts` seconds.
    pub fn low_pass(k: f64, tau: f64, ts: f64) -> FirstOrder {
        let d = 2.0 * tau + ts;
        FirstOrder { b0: k * ts / d, b1: k * ts / d, a1: (2.0 * tau - ts) / d, x_prev: 0.0, y_prev: 0.0 }
    }
    /// Start at steady state for a constant input x0.
    pub fn settle(&mut self, x0: f64) {
        self.x_prev = x0;
        self.y_prev = (self.b0 + self.b1) * x0 / (1.0 - self.a1);
    }
    /// Discrete frequency response at ω (rad/s) for sample time ts: H(e^{jωT}) as (re, im).
    pub fn response(&self, w: f64, ts: f64) -> (f64, f64) {
        // H(z) = (b0 + b1 z⁻¹)/(1 − a1 z⁻¹), z⁻¹ = e^{−jωT}.
        let (s, c) = (w * ts).sin_cos();
        let (nr, ni) = (self.b0 + self.b1 * c, -self.b1 * s);
        let (dr, di) = (1.0 - self.a1 * c, self.a1 * s);
        let den = dr * dr + di * di;
        ((nr * dr + ni * di) / den, (ni * dr - nr * di) / den)
    }
}

/// The PD gate of figure 5.3: the PD starts active; a sample with |command| > X resets it
/// (off, i = 0); each sample at or below X counts i += 1, and once i exceeds T/T_s the PD
/// switches on. For one variant or for lanes alike (`R`); the counter is held as a float,
/// exact far past any run's sample count (2⁵³), and "on" as 1 or 0.
#[derive(Clone, Debug)]
pub struct PdGate<R: Real = f64> {
    /// X, V.
    pub threshold: R,
    /// T in samples.
    pub period_samples: R,
    /// i.
    pub counter: R,
    /// 1 while the PD is on, else 0.
    pub active: R,
}

impl PdGate {
    pub fn new(threshold: f64, period: f64, ts: f64) -> PdGate {
        PdGate { threshold, period_samples: (period / ts).round() as u64 as f64, counter: 0.0, active: 1.0 }
    }
}

impl<R: Real> PdGate<R> {
    /// Feed one sample of the filter command (V) where the gate is `enabled` (elsewhere it
    /// holds); returns where the PD is active for it.
    #[inline(always)]
    pub fn step(&mut self, command: R, enabled: R::Mask) -> R::Mask {
        let (zero, one) = (R::splat(0.0), R::splat(1.0));
        let calm = !command.copysign(one).gt(self.threshold);
        let counter = R::select(calm, self.counter + 1.0, zero);
        let on = calm & (self.active.eq(one) | counter.gt(self.period_samples));
        self.counter = R::select(enabled, counter, self.counter);
        self.active = R::select(enabled, R::select(on, one, zero), self.active);
        enabled & on
    }
}

/// Lowering/raising gains applied by the sign of the filter command.
#[inline(always)]
pub fn shape_command<R: Real>(filter_out: R, lowering_gain: R, raising_gain: R) -> R {
    R::select(filter_out.gt(R::splat(0.0)), lowering_gain * filter_out, raising_gain * filter_out)
}

/// Saturate a command at ±limit (V): `f64::clamp(−limit, limit)`, below the floor, then above
/// the ceiling.
#[inline(always)]
pub fn saturate<R: Real>(u: R, limit: R) -> R {
    let floor = -limit;
    let u = R::select(u.lt(floor), floor, u);
    R::select(u.gt(limit), limit, u)
}

/// What the controller measures each sample.
#[derive(Clone, Copy, Debug)]
pub struct Measurement {
    /// p_L, Pa.
    pub pressure_load: f64,
    /// Boom angle relative to the chassis, rad.
    pub boom_angle: f64,
}

/// What the controller decided each sample.
#[derive(Clone, Copy, Debug, Default)]
pub struct Command {
    /// Total valve command after saturation, V.
    pub valve_cmd: f64,
    /// Pressure-filter branch after the lowering/raising gains, V.
    pub filter_cmd: f64,
    /// Whether the PD loop was on.
    pub pd_active: bool,
}

/// The complete chapter-5 controller of one variant: the controller law ([`ArcLanes`] with
/// one lane, the very code an ensemble steps) and the sensors' noise.
#[derive(Clone, Debug)]
pub struct ActiveRideControl {
    law: ArcLanes<f64>,
    rng: rand_chacha::ChaCha8Rng,
    noise_p: Option<Normal<f64>>,
    noise_a: Option<Normal<f64>>,
}

impl ActiveRideControl {
    /// `first` is the measurement at t = 0 (the static state): the filter starts settled on
    /// it and the set-point defaults to its boom angle.
    pub fn new(spec: &ArcParams, command_limit: f64, first: Measurement) -> ActiveRideControl {
        let ts = spec.sample_time;
        let mut filter = match spec.filter {
            FilterKind::HighPass => FirstOrder::high_pass(spec.filter_gain, spec.filter_tau, ts),
            FilterKind::LowPass => FirstOrder::low_pass(spec.filter_gain, spec.filter_tau, ts),
        };
        // The filter sees p_L − p_L(0), so the low-pass form does not command the static load.
        filter.settle(0.0);
        let mut derivative = FirstOrder::high_pass(1.0, spec.derivative_tau, ts);
        derivative.settle(first.boom_angle);
        ActiveRideControl {
            law: ArcLanes {
                filter,
                derivative,
                lowering_gain: spec.lowering_gain,
                raising_gain: spec.raising_gain,
                kp: spec.kp,
                kd: spec.kd,
                p_l0: first.pressure_load,
                setpoint: spec.setpoint_deg.map(f64::to_radians).unwrap_or(first.boom_angle),
                limit: command_limit,
                pd_enabled: if spec.pd_enabled { 1.0 } else { 0.0 },
                gate: PdGate::new(spec.threshold, spec.period, ts),
            },
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(spec.noise_seed),
            noise_p: (spec.noise_pressure > 0.0).then(|| Normal::new(0.0, spec.noise_pressure).unwrap()),
            noise_a: (spec.noise_angle > 0.0).then(|| Normal::new(0.0, spec.noise_angle).unwrap()),
        }
    }

    /// One controller sample: the measurement with its sensors' noise (0 without any), through
    /// the controller law.
    pub fn step(&mut self, m: Measurement) -> Command {
        let p = m.pressure_load + self.noise_p.map_or(0.0, |d| d.sample(&mut self.rng));
        let a = m.boom_angle + self.noise_a.map_or(0.0, |d| d.sample(&mut self.rng));
        let c = self.law.step(p, a);
        Command { valve_cmd: c.valve_cmd, filter_cmd: c.filter_cmd, pd_active: c.pd_active == 1.0 }
    }
}

/// What the controllers of an ensemble's lanes decided in one sample ([`Command`] in lanes).
#[derive(Clone, Copy, Debug)]
pub struct LaneCommand<R: Real> {
    /// Valve command after saturation, V.
    pub valve_cmd: R,
    /// Pressure-filter branch after the lowering/raising gains, V.
    pub filter_cmd: R,
    /// 1 where the PD loop was on, else 0.
    pub pd_active: R,
}

/// The [`ActiveRideControl`]s of an ensemble's lanes stepped in vectors: the same operations
/// lane by lane as each lane's own controller, so the same bits (the ensemble tests compare
/// every lane with its scalar run). The PD gate's counter is held as a float, exact far past
/// any run's sample count (2⁵³). Sensor noise is drawn lane by lane from each lane's own
/// generator, so an ensemble with noise in any lane steps the lanes' own controllers instead.
#[derive(Clone, Debug)]
pub struct ArcLanes<R: Real> {
    filter: FirstOrder<R>,
    derivative: FirstOrder<R>,
    lowering_gain: R,
    raising_gain: R,
    kp: R,
    kd: R,
    p_l0: R,
    setpoint: R,
    limit: R,
    /// 1 in a lane whose PD loop is enabled, else 0.
    pd_enabled: R,
    gate: PdGate<R>,
}

impl<R: Real> ArcLanes<R> {
    /// The lanes' controllers as they stand (just built: settled on the static state); None
    /// if any has sensor noise.
    pub fn gather(each: &[&ActiveRideControl]) -> Option<Self> {
        if each.len() != R::LANES || each.iter().any(|c| c.noise_p.is_some() || c.noise_a.is_some()) {
            return None;
        }
        let laws: Vec<&ArcLanes<f64>> = each.iter().map(|c| &c.law).collect();
        let gates: Vec<&PdGate> = laws.iter().map(|l| &l.gate).collect();
        Some(gather!(laws => ArcLanes { lowering_gain, raising_gain, kp, kd, p_l0, setpoint, limit, pd_enabled };
        with: {
            filter: FirstOrder::gather(&laws.iter().map(|l| &l.filter).collect::<Vec<_>>()),
            derivative: FirstOrder::gather(&laws.iter().map(|l| &l.derivative).collect::<Vec<_>>()),
            gate: gather!(gates => PdGate { threshold, period_samples, counter, active }),
        }))
    }

    /// One controller sample in every lane: the controller law (the filter, the lowering and
    /// raising gains, the gated PD, the saturation).
    #[inline(always)]
    pub fn step(&mut self, pressure_load: R, boom_angle: R) -> LaneCommand<R> {
        let (zero, one) = (R::splat(0.0), R::splat(1.0));
        // As a variant's controller adds its noise, 0 without any (which turns −0 into +0).
        let (p, a) = (pressure_load + 0.0, boom_angle + 0.0);
        let raw = self.filter.step(p - self.p_l0);
        let filter_cmd = shape_command(raw, self.lowering_gain, self.raising_gain);
        let rate = self.derivative.step(a);
        let on = self.gate.step(filter_cmd, self.pd_enabled.eq(one));
        let pd = R::select(on, self.kp * (a - self.setpoint) + self.kd * rate, zero);
        LaneCommand {
            valve_cmd: saturate(filter_cmd + pd, self.limit),
            filter_cmd,
            pd_active: R::select(on, one, zero),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feed a scripted command sequence; return the PD state after each sample.
    fn gate_trace(threshold: f64, period: f64, ts: f64, cmds: &[f64]) -> Vec<bool> {
        let mut g = PdGate::new(threshold, period, ts);
        cmds.iter().map(|c| g.step(*c, true)).collect()
    }

    #[test]
    fn gate_starts_active_resets_on_every_exceedance_and_reactivates_after_t() {
        // T = 0.01 s at T_s = 0.002 s: 5 samples; X = 1 V.
        let cmds = [0.0, 0.5, 2.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, -3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let on = gate_trace(1.0, 0.01, 0.002, &cmds);
        // Active at start, while calm.
        assert!(on[0] && on[1]);
        // Off at the exceedance (sample 2), counter restarts: calm samples 3..7 count i = 1..5,
        // sample 8 makes i = 6 > 5: on.
        assert!(!on[2]);
        assert_eq!(&on[3..8], &[false; 5]);
        assert!(on[8] && on[9]);
        // A negative exceedance resets too (|cmd| > X), then the same count again.
        assert!(!on[10]);
        assert_eq!(&on[11..16], &[false; 5]);
        assert!(on[16]);
    }

    #[test]
    fn gate_at_exactly_x_counts_as_calm_and_a_reset_interrupts_the_count() {
        let mut cmds = vec![1.5];
        cmds.extend([1.0; 3]); // at X: calm
        cmds.push(1.0001); // just above: reset
        cmds.extend([0.0; 4]);
        let on = gate_trace(1.0, 0.006, 0.002, &cmds); // 3 samples
        assert!(!on[0]);
        assert_eq!(&on[1..4], &[false, false, false]);
        assert!(!on[4], "exceedance must reset");
        assert_eq!(&on[5..8], &[false, false, false]);
        assert!(on[8], "4th calm sample after the reset: i = 4 > 3");
    }

    #[test]
    fn high_pass_step_response_matches_the_analytic_one() {
        // K s/(τs+1) to a unit step: (K/τ) e^{−t/τ}.
        let (k, tau, ts) = (2.0, 0.05, 0.001);
        let mut f = FirstOrder::high_pass(k, tau, ts);
        f.settle(0.0);
        for i in 0..300 {
            let y = f.step(1.0);
            let t = i as f64 * ts;
            let exact = k / tau * (-t / tau).exp();
            // Tustin: the first sample sees the jump at t = 0; later samples track to O(T²).
            if i > 0 {
                assert!((y - exact).abs() < 0.01 * k / tau, "t {t}: {y} vs {exact}");
            }
        }
    }

    #[test]
    fn low_pass_step_response_matches_the_analytic_one() {
        let (k, tau, ts) = (3.0, 0.02, 0.001);
        let mut f = FirstOrder::low_pass(k, tau, ts);
        f.settle(0.0);
        for i in 0..200 {
            let y = f.step(1.0);
            let t = (i as f64 + 0.5) * ts; // Tustin's half-sample alignment
            let exact = k * (1.0 - (-t / tau).exp());
            assert!((y - exact).abs() < 0.005 * k, "t {t}: {y} vs {exact}");
        }
    }

    #[test]
    fn discrete_filters_match_the_analytic_frequency_response() {
        let (k, tau, ts) = (1.5, 0.01, 0.001);
        let hp = FirstOrder::high_pass(k, tau, ts);
        let lp = FirstOrder::low_pass(k, tau, ts);
        for f in [0.5, 2.0, 10.0, 50.0] {
            let w = 2.0 * std::f64::consts::PI * f;
            // Tustin maps ω_a = (2/T) tan(ωT/2); below 50 Hz at 1 kHz the warp is < 1 %.
            let wa = 2.0 / ts * (w * ts / 2.0).tan();
            let den = (1.0 + (wa * tau).powi(2)).sqrt();
            let (hr, hi) = hp.response(w, ts);
            let (lr, li) = lp.response(w, ts);
            assert!(((hr * hr + hi * hi).sqrt() - k * wa / den).abs() < 1e-9 * k * wa);
            assert!(((lr * lr + li * li).sqrt() - k / den).abs() < 1e-9 * k);
            // And against the continuous response at ω itself, within the warp.
            let dc = (1.0 + (w * tau).powi(2)).sqrt();
            assert!(((lr * lr + li * li).sqrt() / (k / dc) - 1.0).abs() < 0.03, "{f} Hz");
            // Phase: high-pass leads by 90° − atan(ωτ), low-pass lags by atan(ωτ).
            assert!((hi.atan2(hr) - (std::f64::consts::FRAC_PI_2 - (wa * tau).atan())).abs() < 1e-9);
            assert!((li.atan2(lr) + (wa * tau).atan()).abs() < 1e-9);
        }
    }

    #[test]
    fn lowering_and_raising_gains_apply_by_sign_and_the_command_saturates() {
        assert_eq!(shape_command(2.0, 1.5, 0.25), 3.0);
        assert_eq!(shape_command(-2.0, 1.5, 0.25), -0.5);
        assert_eq!(shape_command(0.0, 1.5, 0.25), 0.0);
        assert_eq!(saturate(12.0, 10.0), 10.0);
        assert_eq!(saturate(-30.0, 10.0), -10.0);
        assert_eq!(saturate(3.0, 10.0), 3.0);
        assert!(saturate(f64::NAN, 10.0).is_nan(), "as f64::clamp");
    }

    fn spec() -> ArcParams {
        ArcParams {
            sample_time: 0.002,
            filter_gain: 1e-6,
            filter_tau: 0.01,
            kp: 100.0,
            kd: 0.0,
            ..ArcParams::default()
        }
    }

    #[test]
    fn controller_combines_filter_and_pd_and_saturates_the_total() {
        let first = Measurement { pressure_load: 40e5, boom_angle: 0.1 };
        let mut c = ActiveRideControl::new(&spec(), 10.0, first);
        // At rest the HP filter gives nothing and the PD nothing: zero command.
        let u = c.step(first);
        assert_eq!(u.valve_cmd, 0.0);
        assert!(u.pd_active);
        // Boom 0.01 rad above its set-point, pressure steady: the PD lowers (+) by Kp·0.01.
        let u = c.step(Measurement { pressure_load: 40e5, boom_angle: 0.11 });
        assert!((u.valve_cmd - 1.0).abs() < 1e-9, "{u:?}");
        // A pressure jump gives a big lowering filter command: the PD is switched off and the
        // total saturates at +10 V.
        let u = c.step(Measurement { pressure_load: 80e5, boom_angle: 0.11 });
        assert!(u.filter_cmd > 10.0 && !u.pd_active && u.valve_cmd == 10.0, "{u:?}");
        // Without the PD the set-point error does nothing.
        let mut no_pd = ActiveRideControl::new(&ArcParams { pd_enabled: false, ..spec() }, 10.0, first);
        let u = no_pd.step(Measurement { pressure_load: 40e5, boom_angle: 0.2 });
        assert_eq!(u.valve_cmd, 0.0);
        assert!(!u.pd_active);
    }

    #[test]
    fn seeded_noise_is_reproducible_and_changes_the_command() {
        let s = ArcParams { noise_pressure: 1e4, noise_seed: 42, ..spec() };
        let first = Measurement { pressure_load: 40e5, boom_angle: 0.0 };
        let run = || {
            let mut c = ActiveRideControl::new(&s, 10.0, first);
            (0..50).map(|_| c.step(first).valve_cmd).collect::<Vec<_>>()
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b);
        assert!(a.iter().any(|u| *u != 0.0));
    }
}
