//! Road profiles under each axle: height (m) and its rate (m/s) at a time.
//!
//! The machine travels at constant speed v; the front axle has covered s_A = v·t metres at time
//! t and the rear axle s_B = v·t − wheelbase (it meets the same track wheelbase/v later)
//! unless the rear has a profile of its own, which is then read at s_B too.

use crate::math as m;
use crate::scenario::{Profile, Road as RoadSpec};
use rand::{Rng, SeedableRng};

/// A profile ready to evaluate.
#[derive(Clone, Debug)]
pub enum Track {
    Flat,
    Bump {
        height: f64,
        length: f64,
        position: f64,
    },
    /// Sum of cosines a_i·cos(2π n_i s + φ_i), faded in over `fade_in` metres.
    Random {
        amp: Vec<f64>,
        wavenumber: Vec<f64>,
        phase: Vec<f64>,
        fade_in: f64,
    },
    Custom {
        s: Vec<f64>,
        h: Vec<f64>,
    },
}

impl Track {
    pub fn new(p: &Profile) -> Track {
        match p {
            Profile::Flat => Track::Flat,
            Profile::Bump { height, length, position } => {
                Track::Bump { height: *height, length: *length, position: *position }
            }
            Profile::Iso8608 { class, seed, n_min, n_max, count, fade_in } => {
                // Log-spaced bands between n_min and n_max; each band's cosine carries the
                // band's variance Gd(n_i)·Δn_i, so a_i = sqrt(2·Gd(n_i)·Δn_i) [ISO 8608 Annex].
                let k = *count as usize;
                let gd0 = class.gd_n0();
                let n0 = 0.1;
                let ratio = m::powf(n_max / n_min, 1.0 / k as f64);
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(*seed);
                let mut amp = Vec::with_capacity(k);
                let mut wavenumber = Vec::with_capacity(k);
                let mut phase = Vec::with_capacity(k);
                for i in 0..k {
                    let lo = n_min * m::powf(ratio, i as f64);
                    let hi = lo * ratio;
                    let n = (lo * hi).sqrt();
                    let gd = gd0 * (n0 / n) * (n0 / n);
                    amp.push((2.0 * gd * (hi - lo)).sqrt());
                    wavenumber.push(2.0 * std::f64::consts::PI * n);
                    phase.push(rng.random::<f64>() * 2.0 * std::f64::consts::PI);
                }
                Track::Random { amp, wavenumber, phase, fade_in: *fade_in }
            }
            Profile::Custom { points } => {
                Track::Custom { s: points.iter().map(|p| p[0]).collect(), h: points.iter().map(|p| p[1]).collect() }
            }
        }
    }

    /// Height h (m) and slope dh/ds (–) at distance s (m).
    pub fn at(&self, s: f64) -> (f64, f64) {
        match self {
            Track::Flat => (0.0, 0.0),
            Track::Bump { height, length, position } => {
                let x = s - position;
                if x <= 0.0 || x >= *length {
                    (0.0, 0.0)
                } else {
                    let w = 2.0 * std::f64::consts::PI / length;
                    (0.5 * height * (1.0 - m::cos(w * x)), 0.5 * height * w * m::sin(w * x))
                }
            }
            Track::Random { amp, wavenumber, phase, fade_in } => {
                if s <= 0.0 {
                    return (0.0, 0.0);
                }
                let mut h = 0.0;
                let mut dh = 0.0;
                for i in 0..amp.len() {
                    let arg = wavenumber[i] * s + phase[i];
                    let (sn, cs) = m::sin_cos(arg);
                    h += amp[i] * cs;
                    dh -= amp[i] * wavenumber[i] * sn;
                }
                // Smooth fade-in w(s) = (1 − cos(π s / L))/2 from the flat start, so that the
                // machine leaves its equilibrium without a step.
                if *fade_in > 0.0 && s < *fade_in {
                    let a = std::f64::consts::PI * s / fade_in;
                    let w = 0.5 * (1.0 - m::cos(a));
                    let dw = 0.5 * std::f64::consts::PI / fade_in * m::sin(a);
                    (w * h, w * dh + dw * h)
                } else {
                    (h, dh)
                }
            }
            Track::Custom { s: xs, h: hs } => {
                if s <= xs[0] {
                    return (hs[0], 0.0);
                }
                let last = xs.len() - 1;
                if s >= xs[last] {
                    return (hs[last], 0.0);
                }
                // Binary search for the segment.
                let i = match xs.binary_search_by(|x| x.partial_cmp(&s).unwrap()) {
                    Ok(i) => i.min(last - 1),
                    Err(i) => i - 1,
                };
                let slope = (hs[i + 1] - hs[i]) / (xs[i + 1] - xs[i]);
                (hs[i] + slope * (s - xs[i]), slope)
            }
        }
    }
}

/// The road under both axles.
#[derive(Clone, Debug)]
pub struct RoadModel {
    pub speed: f64,
    pub wheelbase: f64,
    front: Track,
    rear: Option<Track>,
}

/// Road input at one instant: heights (m) and vertical velocities (m/s) under A and B, and
/// the horizontal road displacement and velocity (zero for every profile here; the terms
/// stay in the tire model).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RoadInput {
    pub y_front: f64,
    pub vy_front: f64,
    pub y_rear: f64,
    pub vy_rear: f64,
    pub x_front: f64,
    pub vx_front: f64,
    pub x_rear: f64,
    pub vx_rear: f64,
}

impl RoadModel {
    pub fn new(spec: &RoadSpec, wheelbase: f64) -> RoadModel {
        RoadModel {
            speed: spec.speed,
            wheelbase,
            front: Track::new(&spec.front),
            rear: spec.rear.as_ref().map(Track::new),
        }
    }

    pub fn at(&self, t: f64) -> RoadInput {
        let sa = self.speed * t;
        let sb = sa - self.wheelbase;
        let (ya, da) = self.front.at(sa);
        let (yb, db) = self.rear.as_ref().unwrap_or(&self.front).at(sb);
        RoadInput { y_front: ya, vy_front: da * self.speed, y_rear: yb, vy_rear: db * self.speed, ..Default::default() }
    }
}
