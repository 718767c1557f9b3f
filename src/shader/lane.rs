//! The lane type the shader math is written over: [`Lane`], with `f32` as
//! the 1-lane instance (the scalar kernel, the specification) and
//! [`Lanes<N>`] as the N-lane instance (the 8 order groups of one pixel in
//! lockstep, the table lookup's slots).
//!
//! Every operation of the trait is one IEEE-754 binary32 operation per lane
//! (add, subtract, multiply, divide, square root, compare, select, bit
//! manipulation, or an exact conversion), with the semantics of the `f32`
//! method of the same name — `max`/`min` as [`f32::max`]/[`f32::min`] (NaN
//! gives the other operand), `select` as `if m { a } else { b }`. Rust never
//! contracts `a * b + c` into a fused multiply-add, so a function written
//! once over `L: Lane` performs, in every lane of `Lanes<N>`, exactly the
//! operations of its `f32` instance: scalar and lanes are bit-identical by
//! construction, whatever the width.
//!
//! `Lanes<N>` is a plain `[f32; N]`. Its portable operations are loops over
//! the lanes (which LLVM vectorises where it can: NEON on aarch64). On
//! x86-64 the operations whose packed SSE2 instruction is exactly the
//! scalar one per lane — add, subtract, multiply, divide, square root,
//! ordered compares, bitwise selects, and the truncations (`cvttps2dq`) —
//! run as those instructions, 4 lanes at a time; `max`/`min`/`abs` stay
//! loops. The cargo
//! feature `portable` selects the loops on x86-64 too (what CI uses to test
//! the code every other target runs); both give the same bits (the
//! truncations on their domain, `|x| < 2³¹`).

// Lane loops index several arrays in step (`for l in 0..N`): the form LLVM
// vectorises, and the clearest one here.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// A per-lane boolean: `bool` for `f32`, [`MaskN<N>`] for [`Lanes<N>`].
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Bit `l` set where lane `l` is true.
    fn bits(self) -> u32;
    /// The mask of the low lanes of `bits` (bit `l` → lane `l`).
    fn from_bits(bits: u32) -> Self;
}

/// One value per lane, f32 arithmetic per lane (module docs).
pub trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f32, Output = Self>
    + Sub<f32, Output = Self>
    + Mul<f32, Output = Self>
    + Div<f32, Output = Self>
{
    /// The per-lane boolean.
    type M: Mask;
    /// Number of lanes.
    const WIDTH: usize;

    /// Every lane `x`.
    fn splat(x: f32) -> Self;
    /// Lane `l` is `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> f32) -> Self;
    /// Lane `l`.
    fn lane(self, l: usize) -> f32;
    /// Per-lane fetches transposed into channels: channel `c` of lane `l`
    /// is `f(l)[c]` (`f` is called once per lane, in lane order).
    fn gather<const C: usize>(f: impl FnMut(usize) -> [f32; C]) -> [Self; C];

    /// [`f32::sqrt`] per lane.
    fn sqrt(self) -> Self;
    /// [`f32::abs`] per lane.
    fn abs(self) -> Self;
    /// [`f32::max`] per lane.
    fn max(self, o: Self) -> Self;
    /// [`f32::min`] per lane.
    fn min(self, o: Self) -> Self;

    /// `self < o` per lane.
    fn lt(self, o: Self) -> Self::M;
    /// `self > o` per lane.
    fn gt(self, o: Self) -> Self::M;
    /// `self >= o` per lane.
    fn ge(self, o: Self) -> Self::M;
    /// `self == o` per lane.
    fn eq(self, o: Self) -> Self::M;
    /// [`f32::is_finite`] per lane.
    fn is_finite(self) -> Self::M;
    /// [`f32::is_nan`] per lane.
    fn is_nan(self) -> Self::M;
    /// `if m { a } else { b }` per lane.
    fn select(m: Self::M, a: Self, b: Self) -> Self;

    /// The unbiased exponent field as an f32 integer:
    /// `float(((bits(x) >> 23) & 0xff) − 127)` (exact).
    fn exponent(self) -> Self;
    /// The mantissa with exponent 0: `bits((bits(x) & 0x7fffff) | 0x3f800000)`,
    /// in `[1, 2)`.
    fn mantissa(self) -> Self;
    /// Truncation toward zero as an f32 integer, `float(int(x))`, for
    /// `|x| < 2³¹` (exact there; other inputs are caller errors).
    fn trunc_small(self) -> Self;

    /// i32 lanes (`[i32; WIDTH]`).
    type Int: Copy + std::ops::Index<usize, Output = i32>;
    /// Truncation toward zero to i32 per lane, `int(x)`, for `|x| < 2³¹`
    /// (texel, level and sample indices held as exact f32 integers).
    fn to_i32(self) -> Self::Int;
}

impl Mask for bool {
    #[inline(always)]
    fn bits(self) -> u32 {
        self as u32
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        bits & 1 != 0
    }
}

impl Lane for f32 {
    type M = bool;
    const WIDTH: usize = 1;

    #[inline(always)]
    fn splat(x: f32) -> Self {
        x
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f32) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _l: usize) -> f32 {
        self
    }
    #[inline(always)]
    fn gather<const C: usize>(mut f: impl FnMut(usize) -> [f32; C]) -> [Self; C] {
        f(0)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f32::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f32::min(self, o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f32::is_nan(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn exponent(self) -> Self {
        (((self.to_bits() >> 23) & 0xff) as i32 - 127) as f32
    }
    #[inline(always)]
    fn mantissa(self) -> Self {
        f32::from_bits((self.to_bits() & 0x007f_ffff) | 0x3f80_0000)
    }
    #[inline(always)]
    fn trunc_small(self) -> Self {
        (self as i32) as f32
    }
    type Int = [i32; 1];
    #[inline(always)]
    fn to_i32(self) -> [i32; 1] {
        [self as i32]
    }
}

/// `N` f32 lanes (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes<const N: usize>(pub [f32; N]);

/// `N` per-lane booleans (`0` or `!0` per lane, the packed compare result).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MaskN<const N: usize>(pub [u32; N]);

impl<const N: usize> Default for Lanes<N> {
    #[inline(always)]
    fn default() -> Self {
        Lanes([0.0; N])
    }
}

impl<const N: usize> Lanes<N> {
    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> Self {
        let mut o = self.0;
        for l in 0..N {
            o[l] = f(self.0[l]);
        }
        Lanes(o)
    }
    #[inline(always)]
    fn zip(self, b: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        let mut o = self.0;
        for l in 0..N {
            o[l] = f(self.0[l], b.0[l]);
        }
        Lanes(o)
    }
    #[inline(always)]
    fn test(self, b: Self, f: impl Fn(f32, f32) -> bool) -> MaskN<N> {
        let mut o = [0u32; N];
        for l in 0..N {
            o[l] = (f(self.0[l], b.0[l]) as u32).wrapping_neg();
        }
        MaskN(o)
    }
}

impl<const N: usize> Mask for MaskN<N> {
    #[inline(always)]
    fn bits(self) -> u32 {
        let mut b = 0u32;
        for l in 0..N {
            b |= (self.0[l] & 1) << l;
        }
        b
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        let mut o = [0u32; N];
        for l in 0..N {
            o[l] = ((bits >> l) & 1).wrapping_neg();
        }
        MaskN(o)
    }
}

macro_rules! mask_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for MaskN<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, b: Self) -> Self {
                let mut o = self.0;
                for l in 0..N {
                    o[l] = self.0[l] $op b.0[l];
                }
                MaskN(o)
            }
        }
    };
}
mask_op!(BitAnd, bitand, &);
mask_op!(BitOr, bitor, |);

impl<const N: usize> Not for MaskN<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        let mut o = self.0;
        for m in o.iter_mut() {
            *m = !*m;
        }
        MaskN(o)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt, $sse:ident) => {
        impl<const N: usize> $tr for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, b: Self) -> Self {
                #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
                if let Some(o) = sse::zip(&self.0, &b.0, sse::$sse) {
                    return Lanes(o);
                }
                self.zip(b, |x, y| x $op y)
            }
        }
        impl<const N: usize> $tr<f32> for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, b: f32) -> Self {
                self $op Lanes([b; N])
            }
        }
    };
}
lane_op!(Add, add, +, add);
lane_op!(Sub, sub, -, sub);
lane_op!(Mul, mul, *, mul);
lane_op!(Div, div, /, div);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|x| -x)
    }
}

/// The ordered compares of `Lanes<N>` (inside its `Lane` impl): the SSE2
/// compare where there is one, else the per-lane loop.
macro_rules! lane_compares {
    ($($f:ident $op:tt),*) => {$(
        #[inline(always)]
        fn $f(self, o: Self) -> MaskN<N> {
            #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
            if let Some(m) = sse::test(&self.0, &o.0, sse::$f) {
                return MaskN(m);
            }
            self.test(o, |a, b| a $op b)
        }
    )*};
}

impl<const N: usize> Lane for Lanes<N> {
    type M = MaskN<N>;
    const WIDTH: usize = N;

    #[inline(always)]
    fn splat(x: f32) -> Self {
        Lanes([x; N])
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f32) -> Self {
        let mut o = [0.0f32; N];
        for (l, o) in o.iter_mut().enumerate() {
            *o = f(l);
        }
        Lanes(o)
    }
    #[inline(always)]
    fn lane(self, l: usize) -> f32 {
        self.0[l]
    }
    #[inline(always)]
    fn gather<const C: usize>(mut f: impl FnMut(usize) -> [f32; C]) -> [Self; C] {
        let mut o = [Lanes([0.0f32; N]); C];
        for l in 0..N {
            let t = f(l);
            for c in 0..C {
                o[c].0[l] = t[c];
            }
        }
        o
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
        if let Some(o) = sse::zip(&self.0, &self.0, sse::sqrt) {
            return Lanes(o);
        }
        self.map(f32::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f32::abs)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, f32::max)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, f32::min)
    }
    lane_compares!(lt <, gt >, ge >=, eq ==);
    #[inline(always)]
    fn is_finite(self) -> MaskN<N> {
        self.test(self, |a, _| a.is_finite())
    }
    #[inline(always)]
    fn is_nan(self) -> MaskN<N> {
        self.test(self, |a, _| a.is_nan())
    }
    #[inline(always)]
    fn select(m: MaskN<N>, a: Self, b: Self) -> Self {
        #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
        if let Some(o) = sse::select(&m.0, &a.0, &b.0) {
            return Lanes(o);
        }
        let mut o = b.0;
        for l in 0..N {
            let (x, y) = (a.0[l].to_bits(), b.0[l].to_bits());
            o[l] = f32::from_bits((x & m.0[l]) | (y & !m.0[l]));
        }
        Lanes(o)
    }
    #[inline(always)]
    fn exponent(self) -> Self {
        self.map(<f32 as Lane>::exponent)
    }
    #[inline(always)]
    fn mantissa(self) -> Self {
        self.map(<f32 as Lane>::mantissa)
    }
    #[inline(always)]
    fn trunc_small(self) -> Self {
        trunc_lanes(self)
    }
    type Int = [i32; N];
    #[inline(always)]
    fn to_i32(self) -> [i32; N] {
        int_lanes(self)
    }
}

/// The SSE2 forms of the `Lanes<N>` operations whose packed instruction is
/// exactly the scalar one per lane (IEEE add, subtract, multiply, divide,
/// square root; ordered compares; bitwise selects), for `N` a multiple of 4
/// (`None` otherwise: the portable loop runs). `max`/`min` stay loops, which
/// LLVM lowers with `f32::max`'s NaN rule per lane as for the scalar.
#[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
mod sse {
    use std::arch::x86_64::*;

    // SAFETY (every `unsafe` block below): SSE2 is part of the x86-64
    // baseline; loads and stores touch `[f32; N]` / `[u32; N]` arrays at
    // offsets k..k + 4 with k + 4 ≤ N (N a multiple of 4), unaligned.

    /// The packed forms, one per IEEE operation (`sqrt` ignores `b`).
    macro_rules! packed {
        ($($f:ident => $intr:ident),* $(,)?) => {$(
            #[inline(always)]
            pub fn $f(a: __m128, b: __m128) -> __m128 {
                unsafe { $intr(a, b) }
            }
        )*};
    }
    packed!(
        add => _mm_add_ps,
        sub => _mm_sub_ps,
        mul => _mm_mul_ps,
        div => _mm_div_ps,
        lt => _mm_cmplt_ps,
        gt => _mm_cmpgt_ps,
        ge => _mm_cmpge_ps,
        eq => _mm_cmpeq_ps,
    );
    #[inline(always)]
    pub fn sqrt(a: __m128, _b: __m128) -> __m128 {
        unsafe { _mm_sqrt_ps(a) }
    }

    /// `f` on each group of 4 lanes.
    #[inline(always)]
    pub fn zip<const N: usize>(
        a: &[f32; N],
        b: &[f32; N],
        f: fn(__m128, __m128) -> __m128,
    ) -> Option<[f32; N]> {
        if !N.is_multiple_of(4) {
            return None;
        }
        let mut o = [0.0f32; N];
        let mut k = 0;
        while k < N {
            unsafe {
                let r = f(
                    _mm_loadu_ps(a.as_ptr().add(k)),
                    _mm_loadu_ps(b.as_ptr().add(k)),
                );
                _mm_storeu_ps(o.as_mut_ptr().add(k), r);
            }
            k += 4;
        }
        Some(o)
    }

    /// The compare `f` on each group of 4 lanes, as `0`/`!0` per lane.
    #[inline(always)]
    pub fn test<const N: usize>(
        a: &[f32; N],
        b: &[f32; N],
        f: fn(__m128, __m128) -> __m128,
    ) -> Option<[u32; N]> {
        if !N.is_multiple_of(4) {
            return None;
        }
        let mut o = [0u32; N];
        let mut k = 0;
        while k < N {
            unsafe {
                let r = f(
                    _mm_loadu_ps(a.as_ptr().add(k)),
                    _mm_loadu_ps(b.as_ptr().add(k)),
                );
                _mm_storeu_si128(o.as_mut_ptr().add(k).cast::<__m128i>(), _mm_castps_si128(r));
            }
            k += 4;
        }
        Some(o)
    }

    /// `m ? a : b` per lane (`(m & a) | (!m & b)`).
    #[inline(always)]
    pub fn select<const N: usize>(m: &[u32; N], a: &[f32; N], b: &[f32; N]) -> Option<[f32; N]> {
        if !N.is_multiple_of(4) {
            return None;
        }
        let mut o = [0.0f32; N];
        let mut k = 0;
        while k < N {
            unsafe {
                let mk = _mm_castsi128_ps(_mm_loadu_si128(m.as_ptr().add(k).cast::<__m128i>()));
                let (x, y) = (
                    _mm_loadu_ps(a.as_ptr().add(k)),
                    _mm_loadu_ps(b.as_ptr().add(k)),
                );
                let r = _mm_or_ps(_mm_and_ps(mk, x), _mm_andnot_ps(mk, y));
                _mm_storeu_ps(o.as_mut_ptr().add(k), r);
            }
            k += 4;
        }
        Some(o)
    }
}

/// [`Lane::to_i32`] of `Lanes<N>`, SSE2: `cvttps2dq` per group of 4 lanes
/// (the remainder lanes as the portable loop).
#[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
#[inline(always)]
fn int_lanes<const N: usize>(x: Lanes<N>) -> [i32; N] {
    use std::arch::x86_64::{__m128i, _mm_cvttps_epi32, _mm_loadu_ps, _mm_storeu_si128};
    let mut o = [0i32; N];
    let full = N / 4 * 4;
    let mut k = 0;
    while k < full {
        // SAFETY: SSE2 is part of the x86-64 baseline; the load reads
        // x.0[k..k + 4] and the store writes o[k..k + 4], both in bounds
        // (k + 4 ≤ full ≤ N), unaligned accesses.
        unsafe {
            let v = _mm_cvttps_epi32(_mm_loadu_ps(x.0.as_ptr().add(k)));
            _mm_storeu_si128(o.as_mut_ptr().add(k).cast::<__m128i>(), v);
        }
        k += 4;
    }
    for l in full..N {
        o[l] = x.0[l] as i32;
    }
    o
}

/// [`Lane::to_i32`] of `Lanes<N>`, portable: the saturating `as i32` per
/// lane (equal to `cvttps2dq` for `|x| < 2³¹`).
#[cfg(any(not(target_arch = "x86_64"), feature = "portable"))]
#[inline(always)]
fn int_lanes<const N: usize>(x: Lanes<N>) -> [i32; N] {
    let mut o = [0i32; N];
    for l in 0..N {
        o[l] = x.0[l] as i32;
    }
    o
}

/// [`Lane::trunc_small`] of `Lanes<N>`, SSE2: `cvttps2dq` then `cvtdq2ps`
/// per group of 4 lanes (the remainder lanes as the portable loop).
#[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
#[inline(always)]
fn trunc_lanes<const N: usize>(x: Lanes<N>) -> Lanes<N> {
    use std::arch::x86_64::{_mm_cvtepi32_ps, _mm_cvttps_epi32, _mm_loadu_ps, _mm_storeu_ps};
    let mut o = x.0;
    let full = N / 4 * 4;
    let mut k = 0;
    while k < full {
        // SAFETY: SSE2 is part of the x86-64 baseline; the load and store
        // touch o[k..k + 4], in bounds (k + 4 ≤ full ≤ N).
        unsafe {
            let v = _mm_loadu_ps(o.as_ptr().add(k));
            _mm_storeu_ps(o.as_mut_ptr().add(k), _mm_cvtepi32_ps(_mm_cvttps_epi32(v)));
        }
        k += 4;
    }
    for l in full..N {
        o[l] = (o[l] as i32) as f32;
    }
    Lanes(o)
}

/// [`Lane::trunc_small`] of `Lanes<N>`, portable: the saturating `as i32`
/// per lane (equal to `cvttps2dq` for `|x| < 2³¹`).
#[cfg(any(not(target_arch = "x86_64"), feature = "portable"))]
#[inline(always)]
fn trunc_lanes<const N: usize>(x: Lanes<N>) -> Lanes<N> {
    x.map(|v| (v as i32) as f32)
}
