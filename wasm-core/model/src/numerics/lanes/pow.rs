//! libm's `pow` and `exp` in ensemble lanes: the accumulator's gas law (V0/V_gas)^κ and the
//! cavitation knee's exponential (§5 of docs/model.md) in vectors, each lane the bits of libm's
//! scalar call.
//!
//! Both are libm 0.2's (FreeBSD msun's e_pow.c and e_exp.c, as ported in libm's pow.rs and
//! exp.rs) main paths, written over lanes with the same operations in the same order (IEEE
//! addition and multiplication commute, so an operand pair may be written either way round;
//! no sum is reassociated and nothing is fused). Their branches become per-lane selects, and a
//! lane whose arguments or result fall outside the main path (specials, subnormals, overflow,
//! |y| > 2³¹) is recomputed by libm's scalar call, so every lane is libm's bits by construction.
//! The tests below hold the lanes to libm over millions of arguments, so a libm release with
//! another algorithm would show at once.

use super::{LaneMask, Lanes, Real};
use std::array::from_fn;

#[inline(always)]
fn high<const L: usize>(x: Lanes<L>) -> [i32; L] {
    from_fn(|i| (x.0[i].to_bits() >> 32) as i32)
}

/// x with its low 32 bits cleared (libm's `with_set_low_word(x, 0)`).
#[inline(always)]
fn low_cleared<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    Lanes(from_fn(|i| f64::from_bits(x.0[i].to_bits() & 0xffff_ffff_0000_0000)))
}

/// x with its high 32 bits replaced (libm's `with_set_high_word`).
#[inline(always)]
fn with_high<const L: usize>(x: Lanes<L>, h: [i32; L]) -> Lanes<L> {
    Lanes(from_fn(|i| f64::from_bits((x.0[i].to_bits() & 0xffff_ffff) | (((h[i] as u32) as u64) << 32))))
}

/// `a` in the lanes where `m` holds, else `b`.
#[inline(always)]
fn pick<const L: usize>(m: [bool; L], a: f64, b: f64) -> Lanes<L> {
    Lanes(from_fn(|i| if m[i] { a } else { b }))
}

// e_pow.c's constants, by their bits as libm's comments give them.
const DP_H1: f64 = f64::from_bits(0x3fe2_b803_4000_0000);
const DP_L1: f64 = f64::from_bits(0x3e4c_fdeb_43cf_d006);
const L1: f64 = f64::from_bits(0x3fe3_3333_3333_3303);
const L2: f64 = f64::from_bits(0x3fdb_6db6_db6f_abff);
const L3: f64 = f64::from_bits(0x3fd5_5555_518f_264d);
const L4: f64 = f64::from_bits(0x3fd1_7460_a91d_4101);
const L5: f64 = f64::from_bits(0x3fcd_864a_93c9_db65);
const L6: f64 = f64::from_bits(0x3fca_7e28_4a45_4eef);
const P1: f64 = f64::from_bits(0x3fc5_5555_5555_553e);
const P2: f64 = f64::from_bits(0xbf66_c16c_16be_bd93);
const P3: f64 = f64::from_bits(0x3f11_566a_af25_de2c);
const P4: f64 = f64::from_bits(0xbebb_bd41_c5d2_6bf1);
const P5: f64 = f64::from_bits(0x3e66_3769_72be_a4d0);
const LG2: f64 = f64::from_bits(0x3fe6_2e42_fefa_39ef);
const LG2_H: f64 = f64::from_bits(0x3fe6_2e43_0000_0000);
const LG2_L: f64 = f64::from_bits(0xbe20_5c61_0ca8_6c39);
const CP: f64 = f64::from_bits(0x3fee_c709_dc3a_03fd);
const CP_H: f64 = f64::from_bits(0x3fee_c709_e000_0000);
const CP_L: f64 = f64::from_bits(0xbe3e_2fe0_145b_01f5);

/// Whether libm's `pow(x, y)` takes its main path: x positive, normal, finite and not 1
/// (libm's high-word tests 0x00100000 ≤ hx < 0x7ff00000, x ≠ 1); y finite, not 0, |y| at
/// most [`Y_HUGE`] (its `iy ≤ 0x41e00000`) and none of ±1, 2, ½, which libm answers apart.
/// As comparisons of floats, so that the lanes test them in vectors (NaN fails them all).
#[inline(always)]
fn pow_main_path<const L: usize>(x: Lanes<L>, y: Lanes<L>) -> LaneMask<L> {
    let ay = y.copysign(Lanes::splat(1.0));
    let x_ok = x.ge(Lanes::splat(f64::MIN_POSITIVE)) & x.lt(Lanes::splat(f64::INFINITY)) & !x.eq(Lanes::splat(1.0));
    let y_ok = ay.le(Lanes::splat(Y_HUGE))
        & !y.eq(Lanes::splat(0.0))
        & !ay.eq(Lanes::splat(1.0))
        & !y.eq(Lanes::splat(2.0))
        & !y.eq(Lanes::splat(0.5));
    x_ok & y_ok
}

/// The largest |y| whose high word is at most 0x41e00000 (libm's "|y| is huge" test: 2³¹ and a
/// little more).
const Y_HUGE: f64 = f64::from_bits(0x41e0_0000_ffff_ffff);

/// libm's `pow(x, y)` lane by lane: its main path in vectors where every lane's arguments
/// take it, libm's scalar call for any lane that does not or whose result would over- or
/// underflow.
///
/// Not inlined (nor [`exp_lanes`]): one copy for each lane count, with its AVX2 copy chosen at
/// run time; inlined at every use, the optimiser spent minutes on the copies in the run loop's
/// variants, and the call costs little beside the function.
#[inline(never)]
pub fn pow_lanes<const L: usize>(x: Lanes<L>, y: Lanes<L>) -> Lanes<L> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, just checked.
        return unsafe { pow_lanes_avx2(x, y) };
    }
    pow_lanes_in(x, y)
}

/// [`pow_lanes`] compiled for AVX2 (the same operations, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pow_lanes_avx2<const L: usize>(x: Lanes<L>, y: Lanes<L>) -> Lanes<L> {
    pow_lanes_in(x, y)
}

#[inline(always)]
fn pow_lanes_in<const L: usize>(x: Lanes<L>, y: Lanes<L>) -> Lanes<L> {
    let scalar = |i: usize| crate::numerics::math::powf(x.0[i], y.0[i]);
    if !Lanes::all(pow_main_path(x, y)) {
        return Lanes(from_fn(scalar));
    }
    let (mut z, ok) = pow_main(x, y);
    if !Lanes::all(ok) {
        for i in 0..L {
            if !Lanes::mask_lane(ok, i) {
                z.0[i] = scalar(i);
            }
        }
    }
    z
}

/// e_pow.c for x > 0 normal (libm's `else` branch for |y| ≤ 2³¹): log2(x) in two pieces t1 + t2,
/// y·log2(x) = n + y' by simulated extra precision, 2ⁿ·exp(y'·ln 2). The flags say which lanes'
/// results are libm's (no overflow, underflow or subnormal result, which libm treats apart).
#[inline(always)]
fn pow_main<const L: usize>(x: Lanes<L>, y: Lanes<L>) -> (Lanes<L>, LaneMask<L>) {
    let hx = high(x);
    // x = 2ⁿ·ax with ax in [√3/2, √3) by libm's intervals (k = 1 around 1.5, where bp = 1.5).
    let j: [i32; L] = from_fn(|i| hx[i] & 0x000f_ffff);
    let wrap: [bool; L] = from_fn(|i| j[i] >= 0xBB67A);
    let k1: [bool; L] = from_fn(|i| j[i] > 0x3988E && !wrap[i]);
    let n: [i32; L] = from_fn(|i| ((hx[i] >> 20) - 0x3ff).wrapping_add(wrap[i] as i32));
    let ix: [i32; L] = from_fn(|i| (j[i] | 0x3ff0_0000).wrapping_sub(if wrap[i] { 0x0010_0000 } else { 0 }));
    let ax = with_high(x, ix);
    let bp = pick(k1, 1.5, 1.0);
    let dp_h = pick(k1, DP_H1, 0.0);
    let dp_l = pick(k1, DP_L1, 0.0);

    // ss = s_h + s_l = (ax − bp)/(ax + bp).
    let u = ax - bp;
    let v = Lanes::splat(1.0) / (ax + bp);
    let ss = u * v;
    let s_h = low_cleared(ss);
    let t_h = Lanes(from_fn(|i| {
        let h = (((ix[i] as u32) >> 1) | 0x2000_0000).wrapping_add(0x0008_0000 + ((k1[i] as u32) << 18));
        f64::from_bits((h as u64) << 32)
    }));
    let t_l = ax - (t_h - bp);
    let s_l = v * ((u - s_h * t_h) - s_h * t_l);

    // log(ax).
    let s2 = ss * ss;
    let mut r = s2 * s2 * (s2 * (s2 * (s2 * (s2 * (s2 * L6 + L5) + L4) + L3) + L2) + L1);
    r += s_l * (s_h + ss);
    let s2 = s_h * s_h;
    let t_h = low_cleared(s2 + 3.0 + r);
    let t_l = r - ((t_h - 3.0) - s2);
    let u = s_h * t_h;
    let v = s_l * t_h + t_l * ss;
    let p_h = low_cleared(u + v);
    let p_l = v - (p_h - u);
    let z_h = p_h * CP_H;
    let z_l = p_h * CP_L + p_l * CP + dp_l;

    // log2(ax) = n + dp_h + z_h + z_l = t1 + t2.
    let t = Lanes(from_fn(|i| n[i] as f64));
    let t1 = low_cleared(((z_h + z_l) + dp_h) + t);
    let t2 = z_l - (((t1 - t) - dp_h) - z_h);

    // (y1 + y2)·(t1 + t2).
    let y1 = low_cleared(y);
    let p_l = (y - y1) * t1 + y * t2;
    let p_h = y1 * t1;
    let z = p_l + p_h;
    let jz = high(z);
    // |z| < 1024: libm's overflow and underflow tests are not reached (those lanes are its).
    let in_range: [bool; L] = from_fn(|i| (jz[i] & 0x7fff_ffff) < 0x4090_0000);

    // 2^(p_h + p_l): n = [z + ½] where |z| > ½.
    let big: [bool; L] = from_fn(|i| (jz[i] & 0x7fff_ffff) > 0x3fe0_0000);
    let mut nz = [0i32; L];
    let mut cut = [0i32; L];
    for i in 0..L {
        // k ≥ −1 where |z| > ½ and ≤ 9 where |z| < 1024: the shifts stay in 0 … 20 in the
        // lanes that use them, and are clamped there in the others.
        let k = ((((jz[i] & 0x7fff_ffff) >> 20) - 0x3ff).clamp(-1, 19) + 1) as u32;
        let m = jz[i].wrapping_add(0x0010_0000i32.wrapping_shr(k));
        let k = ((((m & 0x7fff_ffff) >> 20) - 0x3ff).clamp(0, 20)) as u32;
        cut[i] = m & !0x000f_ffffi32.wrapping_shr(k);
        let e = ((m & 0x000f_ffff) | 0x0010_0000).wrapping_shr(20 - k);
        nz[i] = if !big[i] {
            0
        } else if jz[i] < 0 {
            e.wrapping_neg()
        } else {
            e
        };
    }
    let cut = Lanes(from_fn(|i| if big[i] { f64::from_bits(((cut[i] as u32) as u64) << 32) } else { 0.0 }));
    // p_h − 0 is p_h (also for −0), so the lanes with n = 0 keep theirs.
    let p_h = p_h - cut;
    let t = low_cleared(p_l + p_h);
    let u = t * LG2_H;
    let v = (p_l - (t - p_h)) * LG2 + t * LG2_L;
    let z = u + v;
    let w = v - (z - u);
    let t = z * z;
    let t1 = z - t * (t * (t * (t * (t * P5 + P4) + P3) + P2) + P1);
    let r = (z * t1) / (t1 - 2.0) - (w + z * w);
    let z = Lanes::splat(1.0) - (r - z);
    let hz = high(z);
    let e: [i32; L] = from_fn(|i| hz[i].wrapping_add(nz[i].wrapping_shl(20)));
    // A subnormal result is libm's scalbn's to make.
    let ok = LaneMask(from_fn(|i| if in_range[i] & ((e[i] >> 20) > 0) { u64::MAX } else { 0 }));
    (with_high(z, e), ok)
}

// e_exp.c's constants.
const LN2HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const INVLN2: f64 = f64::from_bits(0x3ff7_1547_652b_82fe);

/// Whether libm's `exp(x)` takes its main path with a normal result: 2⁻²⁸ < |x| < 700 (libm's
/// tiny case is a high word ≤ 0x3e300000, its special cases begin at 708.39).
#[inline(always)]
fn exp_main_path<const L: usize>(x: Lanes<L>) -> LaneMask<L> {
    let a = x.copysign(Lanes::splat(1.0));
    a.ge(Lanes::splat(EXP_TINY_END)) & a.lt(Lanes::splat(700.0))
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

/// libm's `exp(x)` lane by lane: in vectors where every lane takes its main path, libm's
/// scalar call otherwise. Not inlined: see [`pow_lanes`].
#[inline(never)]
pub fn exp_lanes<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, just checked.
        return unsafe { exp_lanes_avx2(x) };
    }
    exp_lanes_in(x)
}

/// [`exp_lanes`] compiled for AVX2 (the same operations, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn exp_lanes_avx2<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    exp_lanes_in(x)
}

#[inline(always)]
fn exp_lanes_in<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    if !Lanes::all(exp_main_path(x)) {
        return x.map(crate::numerics::math::exp);
    }
    exp_main(x)
}

/// e_exp.c for 2⁻²⁸ < |x| < 700: x = k ln 2 + r, exp(r) by its rational approximation, times 2ᵏ.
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

    fn assert_pow_lanes(x: [f64; 4], y: [f64; 4]) {
        let got = pow_lanes(std::hint::black_box(Lanes(x)), std::hint::black_box(Lanes(y)));
        for i in 0..4 {
            let want = libm::pow(x[i], y[i]);
            assert!(
                got.0[i].to_bits() == want.to_bits() || (got.0[i].is_nan() && want.is_nan()),
                "pow({:e}, {:e}): lanes {:e}, libm {want:e}",
                x[i],
                y[i],
                got.0[i]
            );
        }
    }

    #[test]
    fn every_lane_of_pow_is_libms_bits() {
        let mut d = Draw(0x2545_f491_4f6c_dd1d);
        // The gas law's range (V0/V_gas 1 … 1000, κ 1 … 1.67), then x over 10⁻³⁰⁰ … 10³⁰⁰ and y
        // over ±40 (results overflowing, underflowing and subnormal among them), lanes mixed.
        for _ in 0..400_000 {
            let gas = from_fn(|_| 1.0 + d.unit() * [0.5, 3.0, 1000.0, 1e-6][(d.0 % 4) as usize]);
            let kappa = from_fn(|_| 1.0 + 0.67 * d.unit());
            assert_pow_lanes(gas, kappa);
            let x = from_fn(|_| 10f64.powf(600.0 * d.unit() - 300.0));
            let y = from_fn(|_| 80.0 * d.unit() - 40.0);
            assert_pow_lanes(x, y);
            let near_one = from_fn(|_| 1.0 + (d.unit() - 0.5) * 1e-9);
            let y = from_fn(|_| (d.unit() - 0.5) * 4e9);
            assert_pow_lanes(near_one, y);
        }
        // libm's special cases, each in one lane among ordinary ones (the vector path is left).
        let specials = [
            (0.0, 1.4),
            (-2.0, 3.0),
            (-2.0, 0.5),
            (1.0, 7.3),
            (2.0, 0.0),
            (2.0, 1.0),
            (2.0, -1.0),
            (3.0, 2.0),
            (3.0, 0.5),
            (f64::INFINITY, 1.4),
            (f64::NAN, 1.4),
            (2.0, f64::NAN),
            (2.0, f64::INFINITY),
            (1.1, 3e9),
            (5e-324, 1.4),
            (1e300, 1.4),
            (1e-300, 1.4),
            (2.0, 1024.0),
            (2.0, -1074.5),
            (2.0, -1030.0),
        ];
        for (x, y) in specials {
            assert_pow_lanes([1.3, x, 0.7, 2.0], [1.4, y, 1.4, 1.1]);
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
        for x in [0.0, -0.0, 1e-300, f64::NAN, f64::INFINITY, -f64::INFINITY, 709.9, -745.5, 0.3465, 1.0397] {
            let got = exp_lanes(Lanes([x, 0.5, -3.0, 2.0]));
            assert!(got.0[0].to_bits() == libm::exp(x).to_bits() || (x.is_nan() && got.0[0].is_nan()), "exp({x:e})");
        }
    }
}
