//! Transcendental functions from the pure-Rust `libm`, so that native and wasm32 builds
//! compute the same bits (the platforms' own libms differ in the last ulp, and a run of
//! ten thousand steps carries such differences into its results). +, −, ×, ÷ and sqrt are
//! IEEE-exact on both already.

#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}
#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// tanh(x), for one variant or for ensemble lanes alike (the Coulomb friction's smooth sign,
/// §4 of docs/model.md): the same operations in every lane, so each lane's bits are the
/// scalar's, natively and in WASM, and the lanes compute it in vectors (libm's `tanh` goes
/// lane by lane through `expm1`'s five cases). Model 2.1.0; libm's `tanh` before.
///
/// - |x| < 0.55: the Maclaurin series x + Σ T_k x^(2k+1) to x⁴¹ (the first omitted term is
///   below 2⁻⁶⁰ of the result there), its coefficients the correctly rounded
///   2^(2n)(2^(2n) − 1) B_(2n)/(2n)!;
/// - 0.55 ≤ |x| ≤ 19: 1 − 2/(e^(2|x|) + 1), with e^y by FreeBSD's (and libm's) `exp`
///   algorithm: y = k ln2 + r, |r| ≤ ln2/2 (k rounded to nearest), its degree-5 Remez
///   rational form, times 2^k;
/// - |x| > 19: ±1 (tanh(19) rounds to 1).
///
/// Within 2 ulp of libm's (a unit test sweeps 10⁶ arguments); odd, NaN in NaN out.
#[inline(always)]
pub fn tanh_lanes<R: crate::lanes::Real>(x: R) -> R {
    let zero = R::splat(0.0);
    let negative = x.lt(zero);
    let a = R::select(negative, -x, x);
    let t = R::select_with(
        a.lt(R::splat(TANH_SERIES_EDGE)),
        || {
            // p(z) = Σ c_k z^k (k = 0 … 19) as four Horner chains in z⁴ (Estrin's split),
            // p = q0 + z q1 + z² q2 + z³ q3 with q_j = Σ c_(4i+j) z^(4i): the same operation
            // count as one chain of 19 steps, a quarter of its latency for the scalar run.
            let z = a * a;
            let z2 = z * z;
            let z4 = z2 * z2;
            let q = |j: usize| {
                let mut q = R::splat(TANH_SERIES[16 + j]);
                for i in (0..4).rev() {
                    q = q * z4 + TANH_SERIES[4 * i + j];
                }
                q
            };
            let p = (q(0) + z * q(1)) + z2 * (q(2) + z * q(3));
            a + a * (z * p)
        },
        || {
            let huge = a.gt(R::splat(19.0));
            // Lanes past 19 compute a dummy (e²) and take 1 below.
            let y = R::select(huge, R::splat(1.0), a) * 2.0;
            let e = exp_positive(y);
            R::select(huge, R::splat(1.0), -(R::splat(2.0) / (e + 1.0)) + 1.0)
        },
    );
    // ±0 returns itself (the series would give +0 for −0).
    R::select(x.eq(zero), x, R::select(negative, -t, t))
}

/// Below this |x|, [`tanh_lanes`] sums its series.
const TANH_SERIES_EDGE: f64 = 0.55;

/// tanh's Maclaurin coefficients of x³, x⁵, …, x⁴¹: 2^(2n)(2^(2n) − 1) B_(2n)/(2n)! for
/// n = 2 … 21, each the double nearest the exact rational (computed with exact fractions).
const TANH_SERIES: [f64; 20] = [
    f64::from_bits(0xbfd5555555555555),
    f64::from_bits(0x3fc1111111111111),
    f64::from_bits(0xbfaba1ba1ba1ba1c),
    f64::from_bits(0x3f9664f4882c10fa),
    f64::from_bits(0xbf8226e355e6c23d),
    f64::from_bits(0x3f6d6d3d0e157de0),
    f64::from_bits(0xbf57da36452b75e3),
    f64::from_bits(0x3f43558248036744),
    f64::from_bits(0xbf2f57d7734d1664),
    f64::from_bits(0x3f1967e18afcafad),
    f64::from_bits(0xbf0497d8eea25259),
    f64::from_bits(0x3ef0b132d39a6050),
    f64::from_bits(0xbedb0f72d3ee24e9),
    f64::from_bits(0x3ec5ef2da474e5b7),
    f64::from_bits(0xbeb1c77df95c1c0d),
    f64::from_bits(0x3e9cd299de4ae6bb),
    f64::from_bits(0xbe875cde6563fed9),
    f64::from_bits(0x3e72efe8db3aff1f),
    f64::from_bits(0xbe5eb3229047434c),
    f64::from_bits(0x3e48e25ff9327e2c),
];

// FreeBSD's e_exp.c constants, as libm has them.
const LN2_HI: f64 = f64::from_bits(0x3fe62e42fee00000);
const LN2_LO: f64 = f64::from_bits(0x3dea39ef35793c76);
const INV_LN2: f64 = f64::from_bits(0x3ff71547652b82fe);
const EXP_P1: f64 = f64::from_bits(0x3FC555555555553E);
const EXP_P2: f64 = f64::from_bits(0xBF66C16C16BEBD93);
const EXP_P3: f64 = f64::from_bits(0x3F11566AAF25DE2C);
const EXP_P4: f64 = f64::from_bits(0xBEBBBD41C5D26BF1);
const EXP_P5: f64 = f64::from_bits(0x3E66376972BEA4D0);
/// 1.5·2⁵²: adding and subtracting it rounds |v| < 2⁵¹ to the nearest integer.
const ROUND_MAGIC: f64 = 6755399441055744.0;

/// e^y for 0 ≤ y ≤ 40 by libm's algorithm (its general-k path, k = round(y/ln2) to nearest
/// instead of libm's floor(y/ln2 + 1/2): the same but for exact ties), 2^k set lane by lane.
#[inline(always)]
fn exp_positive<R: crate::lanes::Real>(y: R) -> R {
    let k = (y * INV_LN2 + ROUND_MAGIC) - ROUND_MAGIC;
    let hi = y - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let xx = r * r;
    let c = r - xx * ((((xx * EXP_P5 + EXP_P4) * xx + EXP_P3) * xx + EXP_P2) * xx + EXP_P1);
    let er = (r * c / (-c + 2.0) - lo + hi) + 1.0;
    // k is a whole number in 0 … 58 (NaN in a NaN lane: `as` gives 0).
    let scale = R::from_fn(|l| f64::from_bits(((k.lane(l) as i64 + 1023) as u64) << 52));
    er * scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::{Lanes, Real};

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} against {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn the_lanes_tanh_is_within_two_ulp_of_libm_and_odd() {
        let mut worst = (0u64, 0.0);
        let mut total = 0u64;
        let n = 1_000_000;
        for i in 0..n {
            let f = i as f64 / n as f64;
            // Log-spaced 1e-9 … 30, then dense around the series' edge and over 0 … 2.
            for x in [1e-9 * (30e9f64).powf(f), 0.55 + (f - 0.5) * 2e-3, 2.0 * f] {
                for x in [x, -x] {
                    let (got, want) = (tanh_lanes(x), libm::tanh(x));
                    let u = ulps(got, want);
                    total += u;
                    if u > worst.0 {
                        worst = (u, x);
                    }
                }
            }
        }
        eprintln!(
            "tanh_lanes against libm::tanh: worst {} ulp at {}, mean {:.3}",
            worst.0,
            worst.1,
            total as f64 / (6 * n) as f64
        );
        assert!(worst.0 <= 2, "{} ulp at x = {}", worst.0, worst.1);
        for (x, want) in [(0.0, 0.0), (19.5, 1.0), (1e300, 1.0), (f64::INFINITY, 1.0)] {
            assert_eq!(tanh_lanes(x).to_bits(), f64::to_bits(want), "tanh({x})");
            assert_eq!(tanh_lanes(-x).to_bits(), f64::to_bits(-want), "tanh(-{x})");
        }
        assert!(tanh_lanes(f64::NAN).is_nan());
    }

    #[test]
    fn the_exp_inside_it_is_libms_exp() {
        for i in 0..=100_000 {
            let y = 40.0 * i as f64 / 100_000.0;
            assert_eq!(exp_positive(y).to_bits(), libm::exp(y).to_bits(), "exp({y})");
        }
    }

    #[test]
    fn every_lane_is_the_scalar_tanh_bit_for_bit() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..50_000 {
            let x = Lanes::<4>::from_fn(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                // Mixed magnitudes, so that lanes take different branches.
                let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
                (u - 0.5) * [0.2, 1.5, 8.0, 50.0][(seed % 4) as usize]
            });
            let got = tanh_lanes(x);
            for l in 0..4 {
                assert_eq!(got.lane(l).to_bits(), tanh_lanes(x.lane(l)).to_bits(), "lane {l}: x = {}", x.lane(l));
            }
        }
    }
}
