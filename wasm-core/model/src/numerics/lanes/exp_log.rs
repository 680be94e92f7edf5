//! libm's `exp` and `log` in ensemble lanes: the accumulator's gas law
//! exp(κ·(ln V0 − ln V_gas)) and the cavitation knee's exponential (§5 of docs/model.md) in
//! vectors, each lane the bits of libm's scalar call.
//!
//! Both are libm 0.2's (FreeBSD msun's e_exp.c and e_log.c, as ported in libm's exp.rs and
//! log.rs) main paths, written over lanes with the same operations in the same order (IEEE
//! addition and multiplication commute, so an operand pair may be written either way round;
//! no sum is reassociated and nothing is fused). Their branches become per-lane selects, and a
//! vector whose lanes do not all take the main path (special, subnormal or huge arguments) is
//! computed by libm's scalar call lane by lane, so every lane is libm's bits by construction.
//! The tests below hold the lanes to libm over millions of arguments, so a libm release with
//! another algorithm would show at once.

use super::{LaneMask, Lanes, Real};
use std::array::from_fn;

/// `pub fn $name(x: Lanes<L>) -> Lanes<L>`, calling `$body` (always inlined into it) compiled
/// for AVX2 where the processor has it (a second copy, `$avx2`: the same operations, so the
/// same bits) and for the baseline otherwise.
///
/// Not inlined: one copy for each lane count; inlined at every use, the optimiser spent
/// minutes on the copies in the run loop's variants, and the call costs little beside the
/// function.
macro_rules! dispatched {
    ($(#[$doc:meta])* $name:ident, $avx2:ident, $body:ident) => {
        $(#[$doc])*
        #[inline(never)]
        pub fn $name<const L: usize>(x: Lanes<L>) -> Lanes<L> {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor has AVX2, just checked.
                return unsafe { $avx2(x) };
            }
            $body(x)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx2<const L: usize>(x: Lanes<L>) -> Lanes<L> {
            $body(x)
        }
    };
}

/// x with its high 32 bits replaced (libm's `with_set_high_word`).
#[inline(always)]
fn with_high<const L: usize>(x: Lanes<L>, h: [i32; L]) -> Lanes<L> {
    Lanes(from_fn(|i| f64::from_bits((x.0[i].to_bits() & 0xffff_ffff) | (((h[i] as u32) as u64) << 32))))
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
    exp_lanes,
    exp_lanes_avx2,
    exp_lanes_in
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

// e_log.c's constants (libm's log.rs; its ln 2 in two pieces is e_exp.c's LN2HI and LN2LO).
const LOG_LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
const LOG_LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
const LOG_LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
const LOG_LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
const LOG_LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
const LOG_LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
const LOG_LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);

dispatched!(
    /// libm's `log(x)` lane by lane: in vectors where every lane's x is positive, normal and
    /// finite (libm's main path), libm's scalar call otherwise. Not inlined, with an AVX2 copy
    /// ([`dispatched`]).
    log_lanes,
    log_lanes_avx2,
    log_lanes_in
);

#[inline(always)]
fn log_lanes_in<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    // libm's main path: high word in [0x00100000, 0x7ff00000) with the sign clear, i.e.
    // x ≥ 2⁻¹⁰²² and finite (NaN fails both tests). Its x = 1 case returns 0, which the main
    // path also gives (f = 0): that lane needs no test.
    if !Lanes::all(x.ge(Lanes::splat(f64::MIN_POSITIVE)) & x.lt(Lanes::splat(f64::INFINITY))) {
        return x.map(crate::numerics::math::ln);
    }
    log_main(x)
}

/// e_log.c for x normal and positive: x = 2ᵏ·(1 + f) with 1 + f in [√2/2, √2),
/// log(1 + f) = f − hfsq + s·(hfsq + R(z)), s = f/(2 + f).
#[inline(always)]
fn log_main<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    let hx: [u32; L] = from_fn(|i| ((x.0[i].to_bits() >> 32) as u32).wrapping_add(0x3ff0_0000 - 0x3fe6_a09e));
    let k = Lanes(from_fn(|i| (((hx[i] >> 20) as i32) - 0x3ff) as f64));
    let reduced = with_high(x, from_fn(|i| ((hx[i] & 0x000f_ffff) + 0x3fe6_a09e) as i32));
    let f = reduced - 1.0;
    let hfsq = f * 0.5 * f;
    let s = f / (f + 2.0);
    let z = s * s;
    let w = z * z;
    let t1 = w * ((w * (w * LOG_LG6 + LOG_LG4)) + LOG_LG2);
    let t2 = z * ((w * ((w * (w * LOG_LG7 + LOG_LG5)) + LOG_LG3)) + LOG_LG1);
    let r = t2 + t1;
    s * (hfsq + r) + k * LN2LO - hfsq + f + k * LN2HI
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
    fn every_lane_of_log_is_libms_bits() {
        let mut d = Draw(0x6a09_e667_f3bc_c908);
        for _ in 0..400_000 {
            // The gas law's volumes (10⁻⁶ … 1 m³), numbers around 1 (the reduction's edges at
            // √2/2 and √2 among them), then 10⁻³⁰⁰ … 10³⁰⁰.
            let x: [f64; 4] = from_fn(|_| match d.0 % 3 {
                0 => 10f64.powf(-6.0 * d.unit()),
                1 => 0.5 + 1.5 * d.unit(),
                _ => 10f64.powf(600.0 * d.unit() - 300.0),
            });
            let got = log_lanes(std::hint::black_box(Lanes(x)));
            for (g, x) in got.0.into_iter().zip(x) {
                assert_eq!(g.to_bits(), libm::log(x).to_bits(), "log({x:e})");
            }
        }
        // libm's special cases, each in one lane among ordinary ones (the vector path is left),
        // and the reduction's edges.
        let edge = std::f64::consts::FRAC_1_SQRT_2;
        for x in [
            0.0,
            -0.0,
            -1.0,
            1.0,
            5e-324,
            2.2e-308,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::INFINITY,
            f64::NAN,
            edge,
            f64::from_bits(edge.to_bits() - 1),
            2.0 * edge,
            f64::from_bits((2.0 * edge).to_bits() + 1),
        ] {
            let got = log_lanes(Lanes([x, 0.5, 3.0, 2.0]));
            assert!(got.0[0].to_bits() == libm::log(x).to_bits() || (x.is_nan() && got.0[0].is_nan()), "log({x:e})");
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
}
