//! Ride controllers, sampled at their own rate with a zero-order hold on the valve command.
//!
//! Active ride control (thesis ch. 4-5): a filter on the measured load pressure p_L
//! (high-pass K_f·s/(τs+1) or low-pass K_f/(τs+1), Tustin-discretised) gives the pressure
//! command; separate gains scale it when it lowers (> 0) or raises (< 0) the boom; a PD loop on
//! the boom angle, switched by the counter/threshold state machine of figure 5.3, is added;
//! the sum is saturated at ±command_limit.

use crate::scenario::{Arc as ArcSpec, FilterKind};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// First-order discrete filter y = (b0 x + b1 x⁻ ) + a1 y⁻ from a Tustin (bilinear) map
/// s → (2/T)(z − 1)/(z + 1) of a continuous first-order section.
#[derive(Clone, Debug)]
pub struct FirstOrder {
    b0: f64,
    b1: f64,
    a1: f64,
    x_prev: f64,
    y_prev: f64,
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
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b0 * x + self.b1 * self.x_prev + self.a1 * self.y_prev;
        self.x_prev = x;
        self.y_prev = y;
        y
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
/// switches on.
#[derive(Clone, Debug)]
pub struct PdGate {
    /// X, V.
    pub threshold: f64,
    /// T in samples.
    pub period_samples: u64,
    /// i.
    pub counter: u64,
    pub active: bool,
}

impl PdGate {
    pub fn new(threshold: f64, period: f64, ts: f64) -> PdGate {
        PdGate { threshold, period_samples: (period / ts).round() as u64, counter: 0, active: true }
    }
    /// Feed one sample of the filter command (V); returns whether the PD is active for it.
    #[inline]
    pub fn step(&mut self, command: f64) -> bool {
        if command.abs() > self.threshold {
            self.active = false;
            self.counter = 0;
        } else {
            self.counter += 1;
            if self.counter > self.period_samples {
                self.active = true;
            }
        }
        self.active
    }
}

/// Lowering/raising gains applied by the sign of the filter command.
#[inline]
pub fn shape_command(filter_out: f64, lowering_gain: f64, raising_gain: f64) -> f64 {
    if filter_out > 0.0 {
        lowering_gain * filter_out
    } else {
        raising_gain * filter_out
    }
}

/// Saturate a command at ±limit (V).
#[inline]
pub fn saturate(u: f64, limit: f64) -> f64 {
    u.clamp(-limit, limit)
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

/// The complete chapter-5 controller.
#[derive(Clone, Debug)]
pub struct ActiveRideControl {
    spec: ArcSpec,
    limit: f64,
    filter: FirstOrder,
    derivative: FirstOrder,
    gate: PdGate,
    p_l0: f64,
    setpoint: f64,
    rng: rand_chacha::ChaCha8Rng,
    noise_p: Option<Normal<f64>>,
    noise_a: Option<Normal<f64>>,
}

impl ActiveRideControl {
    /// `first` is the measurement at t = 0 (the static state): the filter starts settled on
    /// it and the set-point defaults to its boom angle.
    pub fn new(spec: &ArcSpec, command_limit: f64, first: Measurement) -> ActiveRideControl {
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
            limit: command_limit,
            filter,
            derivative,
            gate: PdGate::new(spec.threshold, spec.period, ts),
            p_l0: first.pressure_load,
            setpoint: spec.setpoint_deg.map(f64::to_radians).unwrap_or(first.boom_angle),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(spec.noise_seed),
            noise_p: (spec.noise_pressure > 0.0).then(|| Normal::new(0.0, spec.noise_pressure).unwrap()),
            noise_a: (spec.noise_angle > 0.0).then(|| Normal::new(0.0, spec.noise_angle).unwrap()),
            spec: spec.clone(),
        }
    }

    /// One controller sample.
    pub fn step(&mut self, m: Measurement) -> Command {
        let p = m.pressure_load + self.noise_p.map_or(0.0, |d| d.sample(&mut self.rng));
        let a = m.boom_angle + self.noise_a.map_or(0.0, |d| d.sample(&mut self.rng));
        let raw = self.filter.step(p - self.p_l0);
        let filter_cmd = shape_command(raw, self.spec.lowering_gain, self.spec.raising_gain);
        let rate = self.derivative.step(a);
        let (pd_active, pd) = if self.spec.pd_enabled {
            let on = self.gate.step(filter_cmd);
            (on, if on { self.spec.kp * (a - self.setpoint) + self.spec.kd * rate } else { 0.0 })
        } else {
            (false, 0.0)
        };
        Command { valve_cmd: saturate(filter_cmd + pd, self.limit), filter_cmd, pd_active }
    }
}
