//! Road profiles under each axle: height (m) and its rate (m/s) at a time.
//!
//! The machine travels at constant speed v; the front axle has covered s_A = v·t metres at time
//! t and the rear axle s_B = v·t − wheelbase (it meets the same track wheelbase/v later)
//! unless the rear has a profile of its own, which is then read at s_B too.

use crate::numerics::lanes::Real;
use crate::numerics::math as m;
use crate::scenario::{Profile, RoadParams};
use rand::{Rng, SeedableRng};
use std::sync::Arc;

/// Nodes per shortest wavelength 1/n_max of a tabulated random road. Cubic Hermite
/// interpolation through exact heights and slopes errs by at most (2π/16)⁴/384 = 6e-5 of a
/// component's amplitude in height (the shortest, smallest one; the long ones far less).
pub const ROAD_NODES_PER_WAVELENGTH: f64 = 16.0;
/// Largest table (nodes) a random road is tabulated into; longer or finer roads are summed
/// directly at every evaluation.
pub const ROAD_TABLE_MAX_NODES: usize = 1 << 18;
/// Nodes between exact re-evaluations of the cosines while tabulating by rotation.
const ROAD_RESYNC: usize = 64;

/// A random profile's sum of cosines (the exact definition).
#[derive(Clone, Debug, PartialEq)]
pub struct Cosines {
    pub amp: Vec<f64>,
    /// 2π n_i, rad/m.
    pub wavenumber: Vec<f64>,
    pub phase: Vec<f64>,
    /// L_f, m.
    pub fade_in: f64,
}

impl Cosines {
    /// Height (m) and slope (–) at s (m) > 0, summed term by term.
    pub fn at(&self, s: f64) -> (f64, f64) {
        let mut h = 0.0;
        let mut dh = 0.0;
        for i in 0..self.amp.len() {
            let arg = self.wavenumber[i] * s + self.phase[i];
            let (sn, cs) = m::sin_cos(arg);
            h += self.amp[i] * cs;
            dh -= self.amp[i] * self.wavenumber[i] * sn;
        }
        self.faded(s, h, dh)
    }

    /// Apply the fade-in window w(s) = (1 − cos(π s/L_f))/2 for s < L_f.
    #[inline]
    fn faded(&self, s: f64, h: f64, dh: f64) -> (f64, f64) {
        if self.fade_in > 0.0 && s < self.fade_in {
            let a = std::f64::consts::PI * s / self.fade_in;
            let w = 0.5 * (1.0 - m::cos(a));
            let dw = 0.5 * std::f64::consts::PI / self.fade_in * m::sin(a);
            (w * h, w * dh + dw * h)
        } else {
            (h, dh)
        }
    }

    /// Heights and slopes at s_j = j·ds, j = 0..n: each cosine advanced node to node by a
    /// rotation through k_i·ds, re-evaluated exactly every [`ROAD_RESYNC`] nodes.
    fn tabulate(&self, ds: f64, n: usize) -> Table {
        let mut h = vec![0.0; n];
        let mut dh = vec![0.0; n];
        for i in 0..self.amp.len() {
            let (a, k, phi) = (self.amp[i], self.wavenumber[i], self.phase[i]);
            let (rs, rc) = m::sin_cos(k * ds);
            let (mut sn, mut cs) = (0.0, 0.0);
            for j in 0..n {
                if j % ROAD_RESYNC == 0 {
                    (sn, cs) = m::sin_cos(k * (j as f64 * ds) + phi);
                }
                h[j] += a * cs;
                dh[j] -= a * k * sn;
                (cs, sn) = (cs * rc - sn * rs, sn * rc + cs * rs);
            }
        }
        for j in 0..n {
            (h[j], dh[j]) = self.faded(j as f64 * ds, h[j], dh[j]);
        }
        Table { ds, inv_ds: 1.0 / ds, h, dh }
    }
}

/// A profile sampled at uniform spacing, read by cubic Hermite interpolation.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Node spacing, m.
    pub ds: f64,
    inv_ds: f64,
    /// Heights (m) and slopes (–) at the nodes.
    h: Vec<f64>,
    dh: Vec<f64>,
}

impl Table {
    /// Height and slope at s in [0, (n − 1)·ds]; None outside.
    #[inline]
    fn at(&self, s: f64) -> Option<(f64, f64)> {
        let x = s * self.inv_ds;
        let j = x as usize; // s ≥ 0 here
        if j + 1 >= self.h.len() {
            return None;
        }
        let u = x - j as f64;
        let (y0, y1) = (self.h[j], self.h[j + 1]);
        let (m0, m1) = (self.dh[j] * self.ds, self.dh[j + 1] * self.ds);
        let (u2, v) = (u * u, 1.0 - u);
        let h = (1.0 + 2.0 * u) * v * v * y0 + u * v * v * m0 + u2 * (3.0 - 2.0 * u) * y1 - u2 * v * m1;
        let dh = (6.0 * u * (u - 1.0) * (y0 - y1) + (3.0 * u - 1.0) * (u - 1.0) * m0 + u * (3.0 * u - 2.0) * m1)
            * self.inv_ds;
        Some((h, dh))
    }
}

/// A tabulated road with what it was built from: the cosines, the spacing and the node count.
type CachedTable = (Cosines, f64, usize, Arc<Table>);

thread_local! {
    /// The last random road tabulated on this thread: a slider drag or a sweep re-runs the
    /// same road many times.
    static LAST_TABLE: std::cell::RefCell<Option<CachedTable>> = const { std::cell::RefCell::new(None) };
}

/// The table of `c` over [0, s_end] (m), shared with the previous run's if it is the same.
fn table_for(c: &Cosines, n_max: f64, s_end: f64) -> Option<Arc<Table>> {
    let ds = 1.0 / (ROAD_NODES_PER_WAVELENGTH * n_max);
    let nodes = (s_end / ds).ceil() + 3.0; // in f64: a huge n_max must not overflow a usize
    if !(s_end > 0.0 && nodes <= ROAD_TABLE_MAX_NODES as f64) {
        return None;
    }
    let n = nodes as usize;
    LAST_TABLE.with(|last| {
        let mut last = last.borrow_mut();
        if let Some((lc, lds, ln, t)) = last.as_ref() {
            if lc == c && *lds == ds && *ln == n {
                return Some(t.clone());
            }
        }
        let t = Arc::new(c.tabulate(ds, n));
        *last = Some((c.clone(), ds, n, t.clone()));
        Some(t)
    })
}

/// A profile ready to evaluate, as the tire reads it: averaged over the contact patch
/// [s − ℓ/2, s + ℓ/2] when ℓ > 0 (docs/model.md §3.3).
#[derive(Clone, Debug, PartialEq)]
pub enum Track {
    Flat,
    Bump {
        height: f64,
        length: f64,
        position: f64,
        /// ℓ, contact patch length, m (0: point contact).
        patch: f64,
        /// sin(π ℓ/L), for a patch wholly on the bump (0 for point contact).
        half_patch_sin: f64,
    },
    /// Sum of cosines a_i·cos(2π n_i s + φ_i), faded in over `fade_in` metres; tabulated
    /// over the run's distance when that table is small enough. The patch average is folded
    /// into the amplitudes (a_i·sinc(π n_i ℓ)).
    Random {
        cosines: Cosines,
        table: Option<Arc<Table>>,
    },
    Custom {
        s: Vec<f64>,
        h: Vec<f64>,
        /// ∫ h ds from s[0] to each node, m² (for the patch average).
        area: Vec<f64>,
        patch: f64,
    },
}

/// sin(x)/x, 1 at 0.
#[inline]
pub fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        m::sin(x) / x
    }
}

impl Track {
    /// The track of a profile, to be read over distances up to `s_end` (m) by a tire whose
    /// contact patch is `patch` metres long (0: point contact).
    pub fn new(p: &Profile, s_end: f64, patch: f64) -> Track {
        let patch = patch.max(0.0);
        match p {
            Profile::Flat => Track::Flat,
            Profile::Bump { height, length, position } => {
                let half_patch_sin = m::sin(std::f64::consts::PI * patch / length);
                Track::Bump { height: *height, length: *length, position: *position, patch, half_patch_sin }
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
                    let w = 2.0 * std::f64::consts::PI * n;
                    // The patch's moving average passes a cosine scaled by sinc(k ℓ/2).
                    let filt = if patch > 0.0 { sinc(0.5 * w * patch) } else { 1.0 };
                    amp.push((2.0 * gd * (hi - lo)).sqrt() * filt);
                    wavenumber.push(w);
                    phase.push(rng.random::<f64>() * 2.0 * std::f64::consts::PI);
                }
                let cosines = Cosines { amp, wavenumber, phase, fade_in: *fade_in };
                let table = table_for(&cosines, *n_max, s_end);
                Track::Random { cosines, table }
            }
            Profile::Custom { points } => {
                let s: Vec<f64> = points.iter().map(|p| p[0]).collect();
                let h: Vec<f64> = points.iter().map(|p| p[1]).collect();
                let mut area = Vec::with_capacity(s.len());
                let mut acc = 0.0;
                for i in 0..s.len() {
                    if i > 0 {
                        acc += 0.5 * (h[i - 1] + h[i]) * (s[i] - s[i - 1]);
                    }
                    area.push(acc);
                }
                Track::Custom { s, h, area, patch }
            }
        }
    }

    /// The distances (m) outside which the road under a tire is exactly flat: a bump's, widened
    /// by half the patch; None for a flat track; everywhere for random and custom profiles.
    fn span(&self) -> Option<(f64, f64)> {
        match *self {
            Track::Flat => None,
            Track::Bump { length, position, patch, .. } => {
                Some((position - 0.5 * patch, position + length + 0.5 * patch))
            }
            Track::Random { .. } | Track::Custom { .. } => Some((f64::NEG_INFINITY, f64::INFINITY)),
        }
    }

    /// Height h (m) and slope dh/ds (–) under the tire at distance s (m): the profile itself
    /// for point contact, else its average over the patch, H(s) = (F(s + ℓ/2) − F(s − ℓ/2))/ℓ
    /// with F = ∫h, whose slope is (h(s + ℓ/2) − h(s − ℓ/2))/ℓ.
    pub fn at(&self, s: f64) -> (f64, f64) {
        match self {
            Track::Flat => (0.0, 0.0),
            &Track::Bump { height, length, position, patch, half_patch_sin } => {
                if patch > 0.0 {
                    let (a, b) = (s - position - 0.5 * patch, s - position + 0.5 * patch);
                    if b <= 0.0 || a >= length {
                        return (0.0, 0.0);
                    }
                    if a > 0.0 && b < length {
                        // The patch wholly on the bump: with x = s − s0 its centre and
                        // w = 2π/L, sin w·b − sin w·a = 2 cos(w x) sin(w ℓ/2) and
                        // cos w·b − cos w·a = −2 sin(w x) sin(w ℓ/2): one sine and cosine.
                        let w = std::f64::consts::TAU / length;
                        let (sn, cs) = m::sin_cos(w * (s - position));
                        let h = 0.5 * height * (1.0 - 2.0 * half_patch_sin * cs / (w * patch));
                        let dh = height * half_patch_sin * sn / patch;
                        return (h, dh);
                    }
                    let h = (bump_area(height, length, b) - bump_area(height, length, a)) / patch;
                    let dh = (bump_height(height, length, b) - bump_height(height, length, a)) / patch;
                    (h, dh)
                } else {
                    let x = s - position;
                    if x <= 0.0 || x >= length {
                        (0.0, 0.0)
                    } else {
                        let w = std::f64::consts::TAU / length;
                        (0.5 * height * (1.0 - m::cos(w * x)), 0.5 * height * w * m::sin(w * x))
                    }
                }
            }
            Track::Random { cosines, table } => {
                if s <= 0.0 {
                    return (0.0, 0.0);
                }
                table.as_ref().and_then(|t| t.at(s)).unwrap_or_else(|| cosines.at(s))
            }
            Track::Custom { s: xs, h: hs, area, patch } => {
                if *patch > 0.0 {
                    let (a, b) = (s - 0.5 * patch, s + 0.5 * patch);
                    let h = (custom_area(xs, hs, area, b) - custom_area(xs, hs, area, a)) / patch;
                    let dh = (custom_point(xs, hs, b).0 - custom_point(xs, hs, a).0) / patch;
                    (h, dh)
                } else {
                    custom_point(xs, hs, s)
                }
            }
        }
    }
}

/// Haversine height A/2·(1 − cos(2πx/L)) at x (m) from the bump's start, 0 outside [0, L].
#[inline]
fn bump_height(height: f64, length: f64, x: f64) -> f64 {
    if x <= 0.0 || x >= length {
        0.0
    } else {
        0.5 * height * (1.0 - m::cos(std::f64::consts::TAU / length * x))
    }
}

/// ∫₀ˣ of the haversine, m²: A/2·(x − sin(2πx/L)·L/2π), A·L/2 past the bump.
#[inline]
fn bump_area(height: f64, length: f64, x: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x >= length {
        0.5 * height * length
    } else {
        let w = std::f64::consts::TAU / length;
        0.5 * height * (x - m::sin(w * x) / w)
    }
}

/// The segment of a piecewise-linear profile holding s: its index i with xs[i] ≤ s < xs[i+1].
#[inline]
fn custom_segment(xs: &[f64], s: f64) -> usize {
    let last = xs.len() - 1;
    match xs.binary_search_by(|x| x.partial_cmp(&s).unwrap()) {
        Ok(i) => i.min(last - 1),
        Err(i) => i - 1,
    }
}

/// Height and slope of a piecewise-linear profile, flat (its end heights) outside.
fn custom_point(xs: &[f64], hs: &[f64], s: f64) -> (f64, f64) {
    let last = xs.len() - 1;
    if s <= xs[0] {
        return (hs[0], 0.0);
    }
    if s >= xs[last] {
        return (hs[last], 0.0);
    }
    let i = custom_segment(xs, s);
    let slope = (hs[i + 1] - hs[i]) / (xs[i + 1] - xs[i]);
    (hs[i] + slope * (s - xs[i]), slope)
}

/// ∫ h ds from xs[0] to s of a piecewise-linear profile (negative before xs[0]), m².
fn custom_area(xs: &[f64], hs: &[f64], area: &[f64], s: f64) -> f64 {
    let last = xs.len() - 1;
    if s <= xs[0] {
        return hs[0] * (s - xs[0]);
    }
    if s >= xs[last] {
        return area[last] + hs[last] * (s - xs[last]);
    }
    let i = custom_segment(xs, s);
    let d = s - xs[i];
    let slope = (hs[i + 1] - hs[i]) / (xs[i + 1] - xs[i]);
    area[i] + hs[i] * d + 0.5 * slope * d * d
}

/// The road under both axles.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadModel {
    pub speed: f64,
    pub wheelbase: f64,
    front: Track,
    rear: Option<Track>,
    /// Times (s) outside which both axles' road input is exactly zero (flat before and after
    /// the bumps), widened by a microsecond: [`RoadModel::quiet`].
    active: (f64, f64),
}

/// Road input at one instant: heights (m), vertical velocities (m/s) and slopes (–) under A
/// and B as the tires read them, and the horizontal road displacement and velocity (zero for
/// every profile here; the terms stay in the tire model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadInput<R: Real = f64> {
    pub y_front: R,
    pub vy_front: R,
    pub y_rear: R,
    pub vy_rear: R,
    pub slope_front: R,
    pub slope_rear: R,
    pub x_front: R,
    pub vx_front: R,
    pub x_rear: R,
    pub vx_rear: R,
}

impl<R: Real> Default for RoadInput<R> {
    fn default() -> Self {
        let z = R::splat(0.0);
        RoadInput {
            y_front: z,
            vy_front: z,
            y_rear: z,
            vy_rear: z,
            slope_front: z,
            slope_rear: z,
            x_front: z,
            vx_front: z,
            x_rear: z,
            vx_rear: z,
        }
    }
}

impl<R: Real> RoadInput<R> {
    /// One variant's road input in every lane.
    #[inline]
    pub fn splat(r: &RoadInput) -> RoadInput<R> {
        RoadInput {
            y_front: R::splat(r.y_front),
            vy_front: R::splat(r.vy_front),
            y_rear: R::splat(r.y_rear),
            vy_rear: R::splat(r.vy_rear),
            slope_front: R::splat(r.slope_front),
            slope_rear: R::splat(r.slope_rear),
            x_front: R::splat(r.x_front),
            vx_front: R::splat(r.vx_front),
            x_rear: R::splat(r.x_rear),
            vx_rear: R::splat(r.vx_rear),
        }
    }
    /// Set lane i to a variant's road input.
    #[inline]
    pub fn set_lane(&mut self, i: usize, r: &RoadInput) {
        self.y_front.set_lane(i, r.y_front);
        self.vy_front.set_lane(i, r.vy_front);
        self.y_rear.set_lane(i, r.y_rear);
        self.vy_rear.set_lane(i, r.vy_rear);
        self.slope_front.set_lane(i, r.slope_front);
        self.slope_rear.set_lane(i, r.slope_rear);
        self.x_front.set_lane(i, r.x_front);
        self.vx_front.set_lane(i, r.vx_front);
        self.x_rear.set_lane(i, r.x_rear);
        self.vx_rear.set_lane(i, r.vx_rear);
    }
}

impl RoadModel {
    /// The road of a run lasting `duration` (s), read through contact patches `patch` (m) long.
    pub fn new(spec: &RoadParams, wheelbase: f64, duration: f64, patch: f64) -> RoadModel {
        let s_end = spec.speed * duration;
        let front = Track::new(&spec.front, s_end, patch);
        let rear = spec.rear.as_ref().map(|p| Track::new(p, s_end, patch));
        // Each axle's span in distance where its road can be nonzero, as times; the union,
        // a microsecond wider (far beyond the rounding of speed·t).
        let speed = spec.speed;
        let span = |t: &Track, shift: f64| t.span().map(|(lo, hi)| ((lo + shift) / speed, (hi + shift) / speed));
        let spans = [span(&front, 0.0), span(rear.as_ref().unwrap_or(&front), wheelbase)];
        let active = if speed > 0.0 {
            spans.into_iter().flatten().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (lo, hi)| {
                (a.min(lo - 1e-6 - 1e-9 * lo.abs()), b.max(hi + 1e-6 + 1e-9 * hi.abs()))
            })
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
        RoadModel { speed, wheelbase, front, rear, active }
    }

    /// Whether the road input at time t (s) is exactly zero, known without evaluating it: before
    /// the first bump reaches a tire's patch or after the last has left it (any random or
    /// custom profile: never). Lets a run skip the road most of the time.
    #[inline]
    pub fn quiet(&self, t: f64) -> bool {
        t < self.active.0 || t > self.active.1
    }

    pub fn at(&self, t: f64) -> RoadInput {
        let sa = self.speed * t;
        let sb = sa - self.wheelbase;
        let (ya, da) = self.front.at(sa);
        let (yb, db) = self.rear.as_ref().unwrap_or(&self.front).at(sb);
        RoadInput {
            y_front: ya,
            vy_front: da * self.speed,
            y_rear: yb,
            vy_rear: db * self.speed,
            slope_front: da,
            slope_rear: db,
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The patch wholly on the bump takes the sum-to-product form; it must agree with the
    /// antiderivative's difference (§3.3) that the partly-on patch uses, and join it
    /// continuously at the switch.
    #[test]
    fn the_patch_average_on_the_bump_equals_the_antiderivatives_difference() {
        let (height, length, position, patch) = (0.025, 0.9, 2.0, 0.3);
        let track = Track::new(&Profile::Bump { height, length, position }, 10.0, patch);
        let direct = |s: f64| {
            let (a, b) = (s - position - 0.5 * patch, s - position + 0.5 * patch);
            (
                (bump_area(height, length, b) - bump_area(height, length, a)) / patch,
                (bump_height(height, length, b) - bump_height(height, length, a)) / patch,
            )
        };
        let (mut inside, mut worst) = (0, 0.0f64);
        for i in 0..=10_000 {
            let s = position - patch + (length + 2.0 * patch) * i as f64 / 10_000.0;
            let ((h, dh), (h0, dh0)) = (track.at(s), direct(s));
            if s - position > 0.5 * patch && s - position < length - 0.5 * patch {
                inside += 1;
            }
            worst = worst.max((h - h0).abs() / height).max((dh - dh0).abs() * length / height);
        }
        assert!(inside > 3000, "{inside} samples wholly on the bump");
        assert!(worst < 1e-13, "largest difference {worst:e} of the bump's height");
    }

    #[test]
    fn a_quiet_road_is_exactly_zero_and_the_bump_is_never_quiet() {
        for s in [crate::presets::case1(), crate::presets::case2(), crate::presets::severe_bump()] {
            let road = RoadModel::new(&s.road, 3.0, s.sim.duration, s.tires.contact_length);
            let (mut quiet, mut loud) = (0, 0);
            for i in 0..=200_000 {
                let t = s.sim.duration * i as f64 / 200_000.0;
                let r = road.at(t);
                if road.quiet(t) {
                    quiet += 1;
                    assert_eq!(r, RoadInput::default(), "quiet at t = {t} but the road is not zero");
                } else if r != RoadInput::default() {
                    loud += 1;
                }
            }
            assert!(quiet > 100_000 && loud > 1000, "{quiet} quiet, {loud} on the bump");
        }
        let d = crate::presets::driveway();
        let random = RoadModel::new(&d.road, 3.0, d.sim.duration, d.tires.contact_length);
        assert!(!random.quiet(0.0) && !random.quiet(5.0), "a random road is never quiet");
    }

    #[test]
    fn tabulated_random_road_matches_the_sum_of_cosines() {
        let s = crate::presets::driveway();
        let track = Track::new(&s.road.front, s.road.speed * s.sim.duration, 0.0);
        let Track::Random { cosines, table: Some(table) } = &track else { panic!("driveway should be tabulated") };
        // Class C RMS height 7.1 mm; the slope's RMS is dominated by the short waves.
        let (mut err_h, mut err_dh, mut rms_dh) = (0.0f64, 0.0f64, 0.0);
        let n = 20_000;
        for i in 1..n {
            let x = 55.0 * i as f64 / n as f64 + 1e-4 * (i % 7) as f64;
            let (h, dh) = track.at(x);
            let (h0, dh0) = cosines.at(x);
            err_h = err_h.max((h - h0).abs());
            err_dh = err_dh.max((dh - dh0).abs());
            rms_dh += dh0 * dh0 / n as f64;
        }
        let rms_dh = rms_dh.sqrt();
        assert!(err_h < 1e-7, "height error {err_h:e} m against a 7.1 mm RMS road");
        assert!(err_dh < 1e-3 * rms_dh, "slope error {err_dh:e} against RMS {rms_dh:e}");
        // The rotation recurrence keeps the nodes on the exact sum.
        for j in [0, 1, 63, 64, 65, 5000, table.h.len() - 1] {
            let (h0, dh0) = if j == 0 { (0.0, 0.0) } else { cosines.at(j as f64 * table.ds) };
            assert!((table.h[j] - h0).abs() < 1e-14 && (table.dh[j] - dh0).abs() < 1e-12, "node {j}");
        }
        // Past the table's end the exact sum takes over.
        assert_eq!(track.at(1e3), cosines.at(1e3));
    }
}
