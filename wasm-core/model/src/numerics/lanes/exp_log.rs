//! libm's `exp` in ensemble lanes: the accumulator's gas law e^(−κs) and 1/V_gas = e^(−s)/V0
//! (§4.5 of docs/model.md) and the cavitation knee's exponential (§5) in vectors, each lane the
//! bits of libm's scalar call.
//!
//! It is libm 0.2's (FreeBSD msun's e_exp.c, as ported in libm's exp.rs) main path, written over lanes
//! with the same operations in the same order (IEEE addition and multiplication commute, so an operand pair may be written either way round;
//! no sum is reassociated and nothing is fused). Their branches become per-lane selects, and a
//! vector whose lanes do not all take the main path (special, subnormal or huge arguments) is
//! computed by libm's scalar call lane by lane, so every lane is libm's bits by construction.
//! The tests below hold the lanes to libm over millions of arguments, so a libm release with
//! another algorithm would show at once.

use super::{LaneMask, Lanes, Real};
use std::array::from_fn;

/// `pub fn $name<const L: usize>(args) -> ret { body }`, the body (calls inlined into it)
/// compiled for AVX2 where the processor has it (a second copy, `$avx2`: the same operations,
/// so the same bits) and for the baseline otherwise.
///
/// Not inlined: one copy for each lane count; inlined at every use, the optimiser spent
/// minutes on the copies in the run loop's variants, and the call costs little beside the
/// function.
macro_rules! dispatched {
    ($(#[$doc:meta])* fn $name:ident / $avx2:ident ($($arg:ident: $t:ty),+) -> $ret:ty { $body:expr }) => {
        $(#[$doc])*
        #[inline(never)]
        pub fn $name<const L: usize>($($arg: $t),+) -> $ret {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor has AVX2, just checked.
                return unsafe { $avx2($($arg),+) };
            }
            $body
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx2<const L: usize>($($arg: $t),+) -> $ret {
            $body
        }
    };
}

// e_exp.c's constants.
const P1: f64 = f64::from_bits(0x3fc5_5555_5555_553e);
const P2: f64 = f64::from_bits(0xbf66_c16c_16be_bd93);
const P3: f64 = f64::from_bits(0x3f11_566a_af25_de2c);
const P4: f64 = f64::from_bits(0xbebb_bd41_c5d2_6bf1);
const P5: f64 = f64::from_bits(0x3e66_3769_72be_a4d0);
const LN2HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const INVLN2: f64 = f64::from_bits(0x3ff7_1547_652b_82fe);

/// Whether libm's `exp(x)` takes its main path with a normal result or its tiny case:
/// |x| < 700 (libm's special cases begin at 708.39; NaN fails the test).
#[inline(always)]
fn exp_main_path<const L: usize>(x: Lanes<L>) -> LaneMask<L> {
    x.copysign(Lanes::splat(1.0)).lt(Lanes::splat(700.0))
}

/// 1.5·2⁵²: a whole number |k| < 2⁵¹ added to it stands in its low mantissa bits.
const ROUND_MAGIC: f64 = 6755399441055744.0;
/// The least |x| whose high word is above 0x3e300000 (2⁻²⁸).
const EXP_TINY_END: f64 = f64::from_bits(0x3e30_0001_0000_0000);
/// The least |x| whose high word is 0x3ff0a2b2 or more (1.5 ln 2 and a little less): from here
/// libm rounds x/ln 2.
const EXP_ROUNDED: f64 = f64::from_bits(0x3ff0_a2b2_0000_0000);
/// The least |x| whose high word is above 0x3fd62e42 (½ ln 2 and a little more): from here
/// libm reduces by k = ±1.
const EXP_REDUCED: f64 = f64::from_bits(0x3fd6_2e43_0000_0000);

dispatched!(
    /// libm's `exp(x)` lane by lane: in vectors where every lane takes its main path, libm's
    /// scalar call otherwise. Not inlined, with an AVX2 copy ([`dispatched`]).
    fn exp_lanes / exp_lanes_avx2 (x: Lanes<L>) -> Lanes<L> { exp_lanes_in(x) }
);

dispatched!(
    /// libm's `exp` of two vectors in one call ([`exp_lanes`] of each): for two exponentials
    /// of one state, whose chains then overlap and whose call spills the run loop's registers
    /// once.
    fn exp_pair_lanes / exp_pair_lanes_avx2 (a: Lanes<L>, b: Lanes<L>) -> (Lanes<L>, Lanes<L>) {
        (exp_lanes_in(a), exp_lanes_in(b))
    }
);

#[inline(always)]
fn exp_lanes_in<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    if !Lanes::all(exp_main_path(x)) {
        return x.map(crate::numerics::math::exp);
    }
    // libm answers |x| ≤ 2⁻²⁸ (a high word ≤ 0x3e300000) by 1 + x: the gas law's exponent is
    // exactly 0 while the accumulator holds no oil.
    let tiny = x.copysign(Lanes::splat(1.0)).lt(Lanes::splat(EXP_TINY_END));
    Lanes::select(tiny, Lanes::splat(1.0) + x, exp_main(x))
}

/// e_exp.c for 2⁻²⁸ < |x| < 700: x = k ln 2 + r, exp(r) by its rational approximation, times 2ᵏ
/// (finite for any |x| < 700, so a tiny lane's value may be computed and discarded).
#[inline(always)]
fn exp_main<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    // k = x/ln 2 ± ½ truncated (libm's `as i32`) from 1.5 ln 2 on, ±1 from ½ ln 2, else 0;
    // hi − lo = x − k ln 2 exactly as libm reduces it (k = 0 leaves x: hi = x, lo = +0).
    let kf = Lanes(from_fn(|i| {
        let (v, a) = (x.0[i], x.0[i].abs());
        let rounded = (INVLN2 * v + 0.5f64.copysign(v)).trunc();
        if a >= EXP_ROUNDED {
            rounded
        } else if a >= EXP_REDUCED {
            1.0f64.copysign(v)
        } else {
            0.0
        }
    }));
    let hi = x - kf * LN2HI;
    let lo = kf * LN2LO;
    let xr = hi - lo;
    let xx = xr * xr;
    let c = xr - xx * (xx * (xx * (xx * (xx * P5 + P4) + P3) + P2) + P1);
    let y = Lanes::splat(1.0) + (xr * c / (Lanes::splat(2.0) - c) - lo + hi);
    // scalbn(y, k) for |k| ≤ 1010: y·2ᵏ, exact (the result is normal); 2⁰ = 1 leaves y.
    // 2ᵏ from k's bits in k + 1.5·2⁵² (its low bits hold k, two's complement): no conversion.
    let kb = kf + ROUND_MAGIC;
    y * Lanes(from_fn(|i| f64::from_bits(kb.0[i].to_bits().wrapping_add(0x3ff) << 52)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64: deterministic arguments without a dependency.
    struct Draw(u64);
    impl Draw {
        fn unit(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn every_lane_of_exp_is_libms_bits() {
        let mut d = Draw(0x9e37_79b9_7f4a_7c15);
        for _ in 0..400_000 {
            // The cavitation knee's range (x ≤ 0, most within a few units), then ±720 (past
            // the vector path's 700 and libm's own limits) and tiny arguments.
            let spans = [1.0, 10.0, 720.0, 1e-7];
            let x: [f64; 4] = from_fn(|_| (2.0 * d.unit() - 1.0) * spans[(d.0 % 4) as usize]);
            let got = exp_lanes(std::hint::black_box(Lanes(x)));
            for (g, x) in got.0.into_iter().zip(x) {
                assert_eq!(g.to_bits(), libm::exp(x).to_bits(), "exp({x:e})");
            }
        }
        let tiny_end = EXP_TINY_END;
        for x in [
            0.0,
            -0.0,
            1e-300,
            -1e-20,
            tiny_end,
            -tiny_end,
            f64::from_bits(tiny_end.to_bits() - 1),
            f64::NAN,
            f64::INFINITY,
            -f64::INFINITY,
            709.9,
            -745.5,
            0.3465,
            1.0397,
        ] {
            let got = exp_lanes(Lanes([x, 0.5, -3.0, 2.0]));
            assert!(got.0[0].to_bits() == libm::exp(x).to_bits() || (x.is_nan() && got.0[0].is_nan()), "exp({x:e})");
        }
    }

    #[test]
    fn a_pair_of_exponentials_is_each_ones_bits() {
        let mut d = Draw(0xbb67_ae85_84ca_a73b);
        for _ in 0..20_000 {
            // The gas law's two exponents (−κs and −s for s in [ln 10⁻³, 0.01]), a vector
            // off the vector path now and then.
            let a: [f64; 4] = from_fn(|_| -1.35 * (6.92 * d.unit() - 6.91));
            let b: [f64; 4] = from_fn(|_| if d.0 % 50 == 0 { 800.0 } else { 6.92 * d.unit() - 6.91 });
            let (ea, eb) = exp_pair_lanes(Lanes(a), Lanes(b));
            assert_eq!(ea.0.map(f64::to_bits), exp_lanes(Lanes(a)).0.map(f64::to_bits));
            assert_eq!(eb.0.map(f64::to_bits), exp_lanes(Lanes(b)).0.map(f64::to_bits));
        }
    }
}
