//! Ensemble lanes: the number type the plant's right-hand side is generic over.
//!
//! `f64` is one variant: the scalar run. [`Lanes<L>`] holds L variants side by side
//! (structure of arrays): every operation acts lane by lane in the scalar code's IEEE order, so
//! each lane's bits equal its own scalar run's (no fused multiply-adds, no reassociation; the
//! compiler vectorises the lane loops). The model's branches (tire lift-off, cavitation, end
//! stops, relief, the poppet) are per-lane selects; [`Real::select_with`] evaluates a side only
//! when some lane takes it, so the scalar run keeps its branches. Transcendental functions run
//! lane by lane through the same `libm` calls as the scalar model ([`crate::numerics::math`]), but for
//! `sincos`, which runs libm's kernels in vectors when every lane is in their range, and `exp`
//! and `log` ([`exp_log`]), which run libm's main paths in vectors: each lane libm's bits.

pub mod exp_log;
pub mod tanh;

/// The lanes' form of a struct from each lane's scalar one (`each[i]` into lane i), field by
/// field: `gather!(each => Cylinders { n, area_a }; pairs: [h0, d0]; with: { open: each[0].open })`
/// (`pairs`: fields of two numbers, `with`: the rest as given).
macro_rules! gather {
    ($each:ident => $T:ident { $($f:ident),* $(,)? } $(; pairs: [$($p:ident),* $(,)?])? $(; with: { $($x:ident: $v:expr),* $(,)? })?) => {
        $T {
            $($f: $crate::numerics::lanes::Real::from_fn(|i| $each[i].$f),)*
            $($($p: [
                $crate::numerics::lanes::Real::from_fn(|i| $each[i].$p[0]),
                $crate::numerics::lanes::Real::from_fn(|i| $each[i].$p[1]),
            ],)*)?
            $($($x: $v,)*)?
        }
    };
}
pub(crate) use gather;

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Index, IndexMut, Mul, Neg, Not, Sub, SubAssign};

/// A number of the model: one variant (`f64`) or several in lanes ([`Lanes`]).
pub trait Real:
    Copy
    + Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
{
    /// The result of a comparison, lane by lane.
    type Mask: Copy + Debug + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask> + Not<Output = Self::Mask>;
    /// One value of `T` per lane.
    type Each<T: Clone + Debug>: Clone
        + Debug
        + Index<usize, Output = T>
        + IndexMut<usize>
        + AsRef<[T]>
        + AsMut<[T]>
        + IntoIterator<Item = T>;
    /// Number of variants.
    const LANES: usize;
    fn splat(v: f64) -> Self;
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    fn each<T: Clone + Debug>(f: impl FnMut(usize) -> T) -> Self::Each<T>;
    /// Lane `l` of a column of samples, as its own column (a single run's is moved out).
    fn lane_column(column: &mut Vec<Self>, l: usize) -> Vec<f64>;
    fn lane(self, i: usize) -> f64;
    fn set_lane(&mut self, i: usize, v: f64);
    fn sqrt(self) -> Self;
    /// ⌊x⌋ lane by lane (`f64::floor`: one instruction with SSE4.1, AVX2 and WASM).
    fn floor(self) -> Self;
    /// |self| with the sign of `sign` (`f64::copysign`), lane by lane.
    fn copysign(self, sign: Self) -> Self;
    /// `f64::max` lane by lane (the non-NaN operand if one is NaN).
    fn max(self, o: Self) -> Self;
    fn min(self, o: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    fn eq(self, o: Self) -> Self::Mask;
    /// A mask with every lane set to `b`.
    fn mask(b: bool) -> Self::Mask;
    fn any(m: Self::Mask) -> bool;
    fn all(m: Self::Mask) -> bool;
    fn mask_lane(m: Self::Mask, i: usize) -> bool;
    /// `a` where the mask is set, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// [`Real::select`], evaluating `a` only if some lane is set and `b` only if some is not.
    #[inline(always)]
    fn select_with(m: Self::Mask, a: impl FnOnce() -> Self, b: impl FnOnce() -> Self) -> Self {
        if Self::all(m) {
            a()
        } else if !Self::any(m) {
            b()
        } else {
            Self::select(m, a(), b())
        }
    }
    /// A scalar function lane by lane.
    fn map(self, f: impl Fn(f64) -> f64) -> Self;
    /// Sine and cosine (libm's `sincos`), lane by lane.
    fn sin_cos(self) -> (Self, Self);
    /// [`Real::sin_cos`] of two angles (the two bodies' rotations): for one variant the pair
    /// goes through one two-lane vector evaluation, the same bits as two calls.
    #[inline(always)]
    fn sin_cos_pair(a: Self, b: Self) -> [(Self, Self); 2] {
        [a.sin_cos(), b.sin_cos()]
    }
    /// tanh by [`tanh::tanh_lanes`]: in vectors, each lane the scalar's bits.
    #[inline(always)]
    fn tanh(self) -> Self {
        tanh::tanh_lanes(self)
    }
    /// (a.exp(), b.exp()) in one go (the same bits).
    #[inline]
    fn exp_pair(a: Self, b: Self) -> (Self, Self) {
        (a.exp(), b.exp())
    }
    #[inline]
    fn exp(self) -> Self {
        self.map(crate::numerics::math::exp)
    }
    #[inline]
    fn to_degrees(self) -> Self {
        self.map(f64::to_degrees)
    }
}

/// `f64::max`: IEEE 754-2008 maxNum, the other operand if one is NaN. On wasm32, where the
/// instruction `f64.max` propagates NaN, LLVM makes `f64::max` a call to compiler-builtins'
/// `fmax`, lane by lane: some 190 calls in the ensemble loop, which left the browser's lanes no
/// faster a run than its single runs. Written out as that `fmax` is (libm's generic fmax: y if
/// x is NaN or x < y, else x), it is two compares and a select, vectorised: the same result
/// for every pair of numbers (a NaN operand's payload aside, and a NaN fails the run). Native
/// builds keep `f64::max` (maxsd/vmaxpd and a NaN fix-up).
#[inline(always)]
fn max_num(x: f64, y: f64) -> f64 {
    #[cfg(target_arch = "wasm32")]
    return if x.is_nan() || x < y { y } else { x };
    #[cfg(not(target_arch = "wasm32"))]
    f64::max(x, y)
}

/// `f64::min` as [`max_num`] is `f64::max` (libm's generic fmin on wasm32: x if y is NaN or
/// x < y, else y).
#[inline(always)]
fn min_num(x: f64, y: f64) -> f64 {
    #[cfg(target_arch = "wasm32")]
    return if y.is_nan() || x < y { x } else { y };
    #[cfg(not(target_arch = "wasm32"))]
    f64::min(x, y)
}

impl Real for f64 {
    type Mask = bool;
    type Each<T: Clone + Debug> = [T; 1];
    const LANES: usize = 1;
    #[inline]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> f64 {
        f(0)
    }
    #[inline]
    fn each<T: Clone + Debug>(mut f: impl FnMut(usize) -> T) -> [T; 1] {
        [f(0)]
    }
    fn lane_column(column: &mut Vec<f64>, _l: usize) -> Vec<f64> {
        std::mem::take(column)
    }
    #[inline]
    fn lane(self, _i: usize) -> f64 {
        self
    }
    #[inline]
    fn set_lane(&mut self, _i: usize, v: f64) {
        *self = v;
    }
    #[inline]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline]
    fn floor(self) -> f64 {
        f64::floor(self)
    }
    #[inline]
    fn copysign(self, sign: f64) -> f64 {
        f64::copysign(self, sign)
    }
    #[inline]
    fn max(self, o: f64) -> f64 {
        max_num(self, o)
    }
    #[inline]
    fn min(self, o: f64) -> f64 {
        min_num(self, o)
    }
    #[inline]
    fn lt(self, o: f64) -> bool {
        self < o
    }
    #[inline]
    fn le(self, o: f64) -> bool {
        self <= o
    }
    #[inline]
    fn gt(self, o: f64) -> bool {
        self > o
    }
    #[inline]
    fn ge(self, o: f64) -> bool {
        self >= o
    }
    #[inline]
    fn eq(self, o: f64) -> bool {
        self == o
    }
    #[inline]
    fn mask(b: bool) -> bool {
        b
    }
    #[inline]
    fn any(m: bool) -> bool {
        m
    }
    #[inline]
    fn all(m: bool) -> bool {
        m
    }
    #[inline]
    fn mask_lane(m: bool, _i: usize) -> bool {
        m
    }
    #[inline]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline]
    fn select_with(m: bool, a: impl FnOnce() -> f64, b: impl FnOnce() -> f64) -> f64 {
        if m {
            a()
        } else {
            b()
        }
    }
    #[inline]
    fn map(self, f: impl Fn(f64) -> f64) -> f64 {
        f(self)
    }
    #[inline]
    fn sin_cos(self) -> (f64, f64) {
        crate::numerics::math::sin_cos(self)
    }
    #[inline(always)]
    fn sin_cos_pair(a: f64, b: f64) -> [(f64, f64); 2] {
        let (s, c) = Lanes([a, b]).sin_cos();
        [(s.0[0], c.0[0]), (s.0[1], c.0[1])]
    }
}

/// L variants of one quantity, lane i the i-th variant's.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const L: usize>(pub [f64; L]);

/// A comparison's result per lane: all bits set where true.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(transparent)]
pub struct LaneMask<const L: usize>(pub [u64; L]);

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> $tr for Lanes<L> {
            type Output = Lanes<L>;
            #[inline(always)]
            fn $f(self, o: Lanes<L>) -> Lanes<L> {
                let mut r = self;
                for i in 0..L {
                    r.0[i] = self.0[i] $op o.0[i];
                }
                r
            }
        }
        impl<const L: usize> $tr<f64> for Lanes<L> {
            type Output = Lanes<L>;
            #[inline(always)]
            fn $f(self, o: f64) -> Lanes<L> {
                let mut r = self;
                for i in 0..L {
                    r.0[i] = self.0[i] $op o;
                }
                r
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Lanes<L>;
    #[inline(always)]
    fn neg(self) -> Lanes<L> {
        let mut r = self;
        for v in r.0.iter_mut() {
            *v = -*v;
        }
        r
    }
}
impl<const L: usize> AddAssign for Lanes<L> {
    #[inline(always)]
    fn add_assign(&mut self, o: Lanes<L>) {
        *self = *self + o;
    }
}
impl<const L: usize> SubAssign for Lanes<L> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Lanes<L>) {
        *self = *self - o;
    }
}
impl<const L: usize> BitAnd for LaneMask<L> {
    type Output = LaneMask<L>;
    #[inline(always)]
    fn bitand(self, o: LaneMask<L>) -> LaneMask<L> {
        let mut r = self;
        for i in 0..L {
            r.0[i] = self.0[i] & o.0[i];
        }
        r
    }
}
impl<const L: usize> BitOr for LaneMask<L> {
    type Output = LaneMask<L>;
    #[inline(always)]
    fn bitor(self, o: LaneMask<L>) -> LaneMask<L> {
        let mut r = self;
        for i in 0..L {
            r.0[i] = self.0[i] | o.0[i];
        }
        r
    }
}
impl<const L: usize> Not for LaneMask<L> {
    type Output = LaneMask<L>;
    #[inline(always)]
    fn not(self) -> LaneMask<L> {
        let mut r = self;
        for v in r.0.iter_mut() {
            *v = !*v;
        }
        r
    }
}

macro_rules! lane_cmp {
    ($f:ident, $op:tt) => {
        #[inline(always)]
        fn $f(self, o: Lanes<L>) -> LaneMask<L> {
            let mut m = LaneMask([0; L]);
            for i in 0..L {
                m.0[i] = if self.0[i] $op o.0[i] { u64::MAX } else { 0 };
            }
            m
        }
    };
}

impl<const L: usize> Real for Lanes<L> {
    type Mask = LaneMask<L>;
    type Each<T: Clone + Debug> = [T; L];
    const LANES: usize = L;
    #[inline(always)]
    fn splat(v: f64) -> Lanes<L> {
        Lanes([v; L])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Lanes<L> {
        Lanes(std::array::from_fn(f))
    }
    #[inline(always)]
    fn each<T: Clone + Debug>(f: impl FnMut(usize) -> T) -> [T; L] {
        std::array::from_fn(f)
    }
    fn lane_column(column: &mut Vec<Lanes<L>>, l: usize) -> Vec<f64> {
        column.iter().map(|v| v.0[l]).collect()
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        self.0[i] = v;
    }
    #[inline(always)]
    fn sqrt(self) -> Lanes<L> {
        let mut r = self;
        for v in r.0.iter_mut() {
            *v = v.sqrt();
        }
        r
    }
    #[inline(always)]
    fn floor(self) -> Lanes<L> {
        let mut r = self;
        for v in r.0.iter_mut() {
            *v = v.floor();
        }
        r
    }
    #[inline(always)]
    fn copysign(self, sign: Lanes<L>) -> Lanes<L> {
        let mut r = self;
        for (v, s) in r.0.iter_mut().zip(sign.0) {
            *v = v.copysign(s);
        }
        r
    }
    #[inline(always)]
    fn max(self, o: Lanes<L>) -> Lanes<L> {
        let mut r = self;
        for i in 0..L {
            r.0[i] = max_num(self.0[i], o.0[i]);
        }
        r
    }
    #[inline(always)]
    fn min(self, o: Lanes<L>) -> Lanes<L> {
        let mut r = self;
        for i in 0..L {
            r.0[i] = min_num(self.0[i], o.0[i]);
        }
        r
    }
    lane_cmp!(lt, <);
    lane_cmp!(le, <=);
    lane_cmp!(gt, >);
    lane_cmp!(ge, >=);
    lane_cmp!(eq, ==);
    #[inline(always)]
    fn mask(b: bool) -> LaneMask<L> {
        LaneMask([if b { u64::MAX } else { 0 }; L])
    }
    #[inline(always)]
    fn any(m: LaneMask<L>) -> bool {
        m.0.iter().fold(0, |a, v| a | v) != 0
    }
    #[inline(always)]
    fn all(m: LaneMask<L>) -> bool {
        m.0.iter().fold(u64::MAX, |a, v| a & v) != 0
    }
    #[inline(always)]
    fn mask_lane(m: LaneMask<L>, i: usize) -> bool {
        m.0[i] != 0
    }
    #[inline(always)]
    fn select(m: LaneMask<L>, a: Lanes<L>, b: Lanes<L>) -> Lanes<L> {
        let mut r = a;
        for i in 0..L {
            r.0[i] = f64::from_bits((a.0[i].to_bits() & m.0[i]) | (b.0[i].to_bits() & !m.0[i]));
        }
        r
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Lanes<L> {
        let mut r = self;
        for v in r.0.iter_mut() {
            *v = f(*v);
        }
        r
    }
    /// Both of libm's `exp`s in one call ([`exp_log::exp_pair_lanes`]).
    #[inline(always)]
    fn exp_pair(a: Lanes<L>, b: Lanes<L>) -> (Lanes<L>, Lanes<L>) {
        exp_log::exp_pair_lanes(a, b)
    }
    /// libm's `exp` in vectors where every lane takes its main path ([`exp_log::exp_lanes`]).
    #[inline(always)]
    fn exp(self) -> Lanes<L> {
        exp_log::exp_lanes(self)
    }
    /// libm's `sincos` in vectors where every lane is in its reduction-free range
    /// (2⁻²⁷·√2 ≲ |x| ≲ π/4, as the bodies' small rotations are), lane by lane otherwise.
    #[inline(always)]
    fn sin_cos(self) -> (Lanes<L>, Lanes<L>) {
        let in_range = self.0.iter().fold(true, |ok, &v| ok & kernel_range(v));
        if in_range {
            return (k_sin(self), k_cos(self));
        }
        let (mut s, mut c) = (self, self);
        for i in 0..L {
            (s.0[i], c.0[i]) = crate::numerics::math::sin_cos(self.0[i]);
        }
        (s, c)
    }
}

// libm 0.2's kernels (k_sin.rs, k_cos.rs, from FreeBSD's msun) for a reduced argument with no
// tail (y = 0): the same operations in the same order, each sum written with its operands
// swapped where that reads better (IEEE addition and multiplication are commutative). The
// coefficients by their bits, as libm's comments give them.
const S1: f64 = f64::from_bits(0xBFC5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3F81_1111_1110_F8A6);
const S3: f64 = f64::from_bits(0xBF2A_01A0_19C1_61D5);
const S4: f64 = f64::from_bits(0x3EC7_1DE3_57B1_FE7D);
const S5: f64 = f64::from_bits(0xBE5A_E5E6_8A2B_9CEB);
const S6: f64 = f64::from_bits(0x3DE5_D93A_5ACF_D57C);
const C1: f64 = f64::from_bits(0x3FA5_5555_5555_554C);
const C2: f64 = f64::from_bits(0xBF56_C16C_16C1_5177);
const C3: f64 = f64::from_bits(0x3EFA_01A0_19CB_1590);
const C4: f64 = f64::from_bits(0xBE92_7E4F_809C_52AD);
const C5: f64 = f64::from_bits(0x3E21_EE9E_BDB4_B1C4);
const C6: f64 = f64::from_bits(0xBDA8_FAE9_BE88_38D4);

/// Whether libm's `sincos` takes x straight to its kernels (no reduction, not tiny):
/// 2⁻²⁷·√2 ≲ |x| ≲ π/4 by the high word, as libm tests it.
#[inline(always)]
fn kernel_range(x: f64) -> bool {
    let ix = (x.to_bits() >> 32) as u32 & 0x7fff_ffff;
    (0x3e46_a09e..=0x3fe9_21fb).contains(&ix)
}

/// `k_sin(x, 0, 0)`: x + v(S1 + z r), z = x², v = z x.
#[inline(always)]
fn k_sin<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    let z = x * x;
    let w = z * z;
    let r = (z * (z * S4 + S3) + S2) + z * w * (z * S6 + S5);
    let v = z * x;
    x + v * (z * r + S1)
}

/// `k_cos(x, 0)`: w + (((1 − w) − z/2) + (z r − x·0)), w = 1 − z/2.
#[inline(always)]
fn k_cos<const L: usize>(x: Lanes<L>) -> Lanes<L> {
    let y = Lanes::splat(0.0);
    let z = x * x;
    let w = z * z;
    let r = z * (z * (z * C3 + C2) + C1) + w * w * (z * (z * C6 + C5) + C4);
    let hz = z * 0.5;
    let w = Lanes::splat(1.0) - hz;
    w + (((Lanes::splat(1.0) - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_compute_each_lane_as_f64_does() {
        // Opaque inputs: computed at run time in both forms, not folded by the compiler.
        let a = std::hint::black_box(Lanes([1.5, -2.0, 0.0, f64::NAN]));
        let b = std::hint::black_box(Lanes([0.25, 3.0, -0.0, 1.0]));
        let lanes = [(a + b) * b / 3.0 - a, a.max(b), a.min(b), (a * a).sqrt(), a.tanh(), a.sin_cos().1];
        for i in 0..4 {
            let (x, y) = (a.0[i], b.0[i]);
            let scalar = [
                (x + y) * y / 3.0 - x,
                x.max(y),
                x.min(y),
                (x * x).sqrt(),
                <f64 as Real>::tanh(x),
                crate::numerics::math::sin_cos(x).1,
            ];
            for (l, s) in lanes.iter().zip(scalar) {
                assert_eq!(l.0[i].to_bits(), s.to_bits(), "lane {i}");
            }
        }
    }

    #[test]
    fn vector_sincos_gives_libms_bits_in_and_out_of_its_fast_range() {
        // Small angles (the kernel), one lane needing reduction (every lane falls back), tiny
        // and huge arguments, 10 000 angles across the kernel's range.
        let mut cases = vec![[0.01, -0.3, 0.7, -0.78], [0.01, 0.2, 2.5, -0.1], [1e-9, 0.0, -1e-300, 1e5]];
        for i in 0..2500 {
            let a = 0.9999 * std::f64::consts::FRAC_PI_4 * (2.0 * i as f64 / 2500.0 - 1.0);
            cases.push([a, -a * 0.5, a * 0.999, 1e-8 + a.abs() * 0.3]);
        }
        for c in cases {
            let x = std::hint::black_box(Lanes(c));
            let (s, co) = x.sin_cos();
            for (i, v) in c.into_iter().enumerate() {
                let (ws, wc) = crate::numerics::math::sin_cos(v);
                assert_eq!((s.0[i].to_bits(), co.0[i].to_bits()), (ws.to_bits(), wc.to_bits()), "sincos({v})");
            }
        }
    }

    #[test]
    fn selects_take_each_lane_from_its_side_and_evaluate_a_side_only_when_needed() {
        let a = Lanes([1.0, 2.0, 3.0, 4.0]);
        let m = a.gt(Lanes::splat(2.5));
        assert_eq!(Lanes::select(m, a, -a), Lanes([-1.0, -2.0, 3.0, 4.0]));
        assert!(Lanes::any(m) && !Lanes::all(m));
        let mut called = false;
        let all = a.gt(Lanes::splat(0.0));
        let r = Lanes::select_with(
            all,
            || a,
            || {
                called = true;
                a
            },
        );
        assert_eq!(r, a);
        assert!(!called, "no lane takes the else side");
        assert_eq!(<f64 as Real>::select_with(false, || 1.0, || 2.0), 2.0);
    }
}
