//! Lane arithmetic for the batch kernels: one robot per SIMD lane, chosen at run time.
//!
//! Robots of a batch that share their parameters run the same operations on different numbers,
//! so the integrator steps several of them at once, one per lane of a SIMD register
//! ([`DriveStepper::step_group`](crate::models::DriveStepper::step_group)). The binary targets
//! plain x86-64; the wider instruction sets are used when the CPU has them, detected once at
//! run time ([`SimdLevel::detect`]):
//!
//! | level | registers | lanes (f64) |
//! |---|---|---|
//! | [`SimdLevel::Avx512`] | AVX-512F `zmm` | 8 |
//! | [`SimdLevel::Avx`] | AVX `ymm` | 4 |
//! | [`SimdLevel::Sse2`] | SSE2 `xmm` (every x86-64) | 2 |
//! | [`SimdLevel::Scalar`] | none (other architectures) | 1 |
//!
//! **Results do not depend on the level.** Lane operations are IEEE-754 additions,
//! subtractions, multiplications, divisions, comparisons, selections and sign-bit masks, each
//! rounding exactly as the scalar operation does; no fused multiply-add and no reassociation is
//! ever used. A kernel written in the scalar code's operation order therefore gives every robot
//! the scalar result bit for bit, on any machine (tested for every level the CPU offers).
//! The environment variable `WHEELGYM_SIMD` (`scalar`, `sse2`, `avx`, `avx512`) caps the level,
//! e.g. to measure the levels against each other.

/// The widest lane arithmetic in use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SimdLevel {
    /// One lane: plain scalar code.
    Scalar,
    /// Two lanes of SSE2 (every x86-64 CPU).
    Sse2,
    /// Four lanes of AVX.
    Avx,
    /// Eight lanes of AVX-512F.
    Avx512,
}

impl SimdLevel {
    /// Every level, narrowest first.
    pub const ALL: [SimdLevel; 4] = [SimdLevel::Scalar, SimdLevel::Sse2, SimdLevel::Avx, SimdLevel::Avx512];

    /// The widest level this CPU supports, capped by `WHEELGYM_SIMD` when that is set to a
    /// level's [`name`](SimdLevel::name). Detected once per process.
    pub fn detect() -> SimdLevel {
        static LEVEL: std::sync::OnceLock<SimdLevel> = std::sync::OnceLock::new();
        *LEVEL.get_or_init(|| {
            let best = SimdLevel::ALL.into_iter().rev().find(|l| l.is_supported()).unwrap_or(SimdLevel::Scalar);
            match std::env::var("WHEELGYM_SIMD") {
                Ok(cap) => SimdLevel::ALL.into_iter().find(|l| l.name() == cap).map_or(best, |cap| best.min(cap)),
                Err(_) => best,
            }
        })
    }

    /// Whether this CPU can run the level.
    pub fn is_supported(self) -> bool {
        match self {
            SimdLevel::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx => std::arch::is_x86_feature_detected!("avx"),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Lanes of `f64` per register.
    pub fn lanes(self) -> usize {
        match self {
            SimdLevel::Scalar => 1,
            SimdLevel::Sse2 => 2,
            SimdLevel::Avx => 4,
            SimdLevel::Avx512 => 8,
        }
    }

    /// `"scalar"`, `"sse2"`, `"avx"` or `"avx512"`.
    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Scalar => "scalar",
            SimdLevel::Sse2 => "sse2",
            SimdLevel::Avx => "avx",
            SimdLevel::Avx512 => "avx512",
        }
    }
}

/// A register of `W` f64 lanes and the exactly rounded operations the kernels use.
///
/// # Safety
/// An implementation may be used only on a CPU that has its instruction set: the kernels are
/// instantiated for the x86 types only inside functions compiled for that instruction set and
/// called after [`SimdLevel::is_supported`] said yes.
pub(crate) unsafe trait Lane: Copy {
    /// Lanes per register.
    const W: usize;
    /// A per-lane truth value.
    type Mask: Copy;
    /// Lanes `a[..W]`, read one by one (the kernels load arrays just filled by scalar stores,
    /// which a single wide load would have to wait for: a store-forwarding stall).
    fn load(a: &[f64]) -> Self;
    /// Lanes `a[..W]` in one wide load, for arrays written by [`store`](Lane::store) (a wide
    /// store forwards to a wide load of the same place).
    fn load_packed(a: &[f64]) -> Self;
    /// Writes the lanes to `a[..W]`.
    fn store(self, a: &mut [f64]);
    fn splat(x: f64) -> Self;
    fn add(self, b: Self) -> Self;
    fn sub(self, b: Self) -> Self;
    fn mul(self, b: Self) -> Self;
    fn div(self, b: Self) -> Self;
    /// `|x|` (the sign bit cleared, as `f64::abs`).
    fn abs(self) -> Self;
    /// Per lane `self <= b` (false for NaN, as the scalar comparison).
    fn le(self, b: Self) -> Self::Mask;
    /// Per lane `self >= b` (false for NaN).
    fn ge(self, b: Self) -> Self::Mask;
    /// Whether `self > b` in some lane (false for NaN).
    fn any_gt(self, b: Self) -> bool;
    /// Per lane `if m { a } else { b }`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// The correctly rounded square root (as `f64::sqrt`).
    fn sqrt(self) -> Self;
    /// `-x` (the sign bit flipped, as the scalar negation).
    fn neg(self) -> Self;
    /// The magnitude of `self` with the sign bit of `sign` (as `f64::copysign`).
    fn copysign(self, sign: Self) -> Self;
    /// Per lane `self < b` (false for NaN).
    fn lt(self, b: Self) -> Self::Mask;
    /// Per lane `self > b` (false for NaN).
    fn gt(self, b: Self) -> Self::Mask;
    /// Per lane `a && b`.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Per lane `a || b`.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Per lane `!a && b`.
    fn andnot(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// The mask as bits, lane `i` in bit `i`.
    fn bits(m: Self::Mask) -> u32;

    /// Eight registers from eight rows of eight reals: register `j` holds `rows[i][j]` in lane
    /// `i` (only the first `W` rows are read). The values are moved, never rounded.
    #[inline(always)]
    fn transpose(rows: &[&[f64; 8]; 8]) -> [Self; 8] {
        let mut out = [Self::splat(0.0); 8];
        for (j, o) in out.iter_mut().enumerate() {
            let mut a = [0.0; 8];
            for i in 0..Self::W {
                a[i] = rows[i][j];
            }
            *o = Self::load(&a);
        }
        out
    }

    /// The inverse of [`transpose`](Lane::transpose): `rows[i][j]` becomes lane `i` of
    /// `cols[j]`, for the first `W` rows.
    #[inline(always)]
    fn untranspose(cols: &[Self; 8], rows: &mut [&mut [f64; 8]]) {
        let mut a = [[0.0; 8]; 8];
        for (j, c) in cols.iter().enumerate() {
            c.store(&mut a[j]);
        }
        for (i, row) in rows.iter_mut().enumerate().take(Self::W) {
            for j in 0..8 {
                row[j] = a[j][i];
            }
        }
    }

    /// `k · self` for a constant shared by every lane.
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        Self::splat(k).mul(self)
    }
    /// Per lane `if self <= k { a } else { b }`.
    #[inline(always)]
    fn select_le(self, k: f64, a: Self, b: Self) -> Self {
        Self::select(self.le(Self::splat(k)), a, b)
    }
    /// [`crate::math::clip`] per lane: `if x >= lo { x } else { lo }`, then
    /// `if x <= hi { x } else { hi }`.
    #[inline(always)]
    fn clip(self, lo: f64, hi: f64) -> Self {
        let (lo, hi) = (Self::splat(lo), Self::splat(hi));
        let x = Self::select(self.ge(lo), self, lo);
        Self::select(x.le(hi), x, hi)
    }
}

/// The mask logic of a lane type whose masks are plain bits, lane `i` in bit `i` (`bool` for
/// one lane, `__mmask8` for AVX-512).
macro_rules! bit_masks {
    ($m:ty) => {
        #[inline(always)]
        fn and(a: $m, b: $m) -> $m {
            a & b
        }
        #[inline(always)]
        fn or(a: $m, b: $m) -> $m {
            a | b
        }
        #[inline(always)]
        fn andnot(a: $m, b: $m) -> $m {
            !a & b
        }
        #[inline(always)]
        fn bits(m: $m) -> u32 {
            m as u32
        }
    };
}

// SAFETY: plain scalar code runs anywhere.
unsafe impl Lane for f64 {
    const W: usize = 1;
    type Mask = bool;
    #[inline(always)]
    fn load(a: &[f64]) -> Self {
        a[0]
    }
    #[inline(always)]
    fn load_packed(a: &[f64]) -> Self {
        a[0]
    }
    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        a[0] = self;
    }
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        self + b
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        self - b
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        self * b
    }
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        self / b
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn le(self, b: Self) -> bool {
        self <= b
    }
    #[inline(always)]
    fn ge(self, b: Self) -> bool {
        self >= b
    }
    #[inline(always)]
    fn any_gt(self, b: Self) -> bool {
        self > b
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn neg(self) -> Self {
        -self
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn lt(self, b: Self) -> bool {
        self < b
    }
    #[inline(always)]
    fn gt(self, b: Self) -> bool {
        self > b
    }
    bit_masks!(bool);
}

/// The AVX and AVX-512 instantiations of a generic lane kernel `$kernel::<L>`, each compiled
/// with its instruction set (so that the lane operations inline): `$avx` and `$avx512`, with
/// the kernel's parameters. Calling them is `unsafe`: only after
/// [`SimdLevel::is_supported`] said yes.
macro_rules! lane_kernels {
    ($kernel:ident => $avx:ident, $avx512:ident ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?) => {
        /// The kernel compiled for AVX.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        fn $avx($($arg: $ty),*) $(-> $ret)? {
            $kernel::<crate::simd::Avx4>($($arg),*)
        }

        /// The kernel compiled for AVX-512F.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        fn $avx512($($arg: $ty),*) $(-> $ret)? {
            $kernel::<crate::simd::Avx512x8>($($arg),*)
        }
    };
}
pub(crate) use lane_kernels;

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx4, Avx512x8, Sse2x2};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Lane;
    use std::arch::x86_64::*;

    /// Two lanes of SSE2.
    #[derive(Clone, Copy)]
    pub(crate) struct Sse2x2(__m128d);
    /// Four lanes of AVX.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx4(__m256d);
    /// Eight lanes of AVX-512F.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512x8(__m512d);

    impl Avx4 {
        /// The lanes of a register, for a kernel that also moves them with AVX's shuffles.
        #[inline(always)]
        pub(crate) fn from_raw(m: __m256d) -> Self {
            Avx4(m)
        }

        /// The register.
        #[inline(always)]
        pub(crate) fn raw(self) -> __m256d {
            self.0
        }
    }

    /// The arithmetic of a lane type, the same for every instruction set but for the
    /// intrinsics' names: `set` takes the lanes highest first, as the intrinsics do.
    macro_rules! arithmetic {
        ($ty:ident, $w:literal, $set:ident($($i:literal),*), $loadu:ident, $storeu:ident, $set1:ident,
         $add:ident, $sub:ident, $mul:ident, $div:ident, $sqrt:ident) => {
            const W: usize = $w;
            #[inline(always)]
            fn load(a: &[f64]) -> Self {
                let a = &a[..$w];
                $ty(unsafe { $set($(a[$i]),*) })
            }
            #[inline(always)]
            fn load_packed(a: &[f64]) -> Self {
                let a = &a[..$w];
                $ty(unsafe { $loadu(a.as_ptr()) })
            }
            #[inline(always)]
            fn store(self, a: &mut [f64]) {
                let a = &mut a[..$w];
                unsafe { $storeu(a.as_mut_ptr(), self.0) }
            }
            #[inline(always)]
            fn splat(x: f64) -> Self {
                $ty(unsafe { $set1(x) })
            }
            #[inline(always)]
            fn add(self, b: Self) -> Self {
                $ty(unsafe { $add(self.0, b.0) })
            }
            #[inline(always)]
            fn sub(self, b: Self) -> Self {
                $ty(unsafe { $sub(self.0, b.0) })
            }
            #[inline(always)]
            fn mul(self, b: Self) -> Self {
                $ty(unsafe { $mul(self.0, b.0) })
            }
            #[inline(always)]
            fn div(self, b: Self) -> Self {
                $ty(unsafe { $div(self.0, b.0) })
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $ty(unsafe { $sqrt(self.0) })
            }
        };
    }

    /// The comparisons, sign-bit operations and mask logic of a lane type whose masks are
    /// registers of all-ones or all-zeros lanes (SSE2, AVX), the same for both but for the
    /// intrinsics' names.
    macro_rules! vector_masks {
        ($ty:ident, $m:ty, $set1:ident, $and:ident, $or:ident, $andnot:ident, $xor:ident, $movemask:ident,
         le: $le:expr, ge: $ge:expr, lt: $lt:expr, gt: $gt:expr) => {
            #[inline(always)]
            fn abs(self) -> Self {
                $ty(unsafe { $andnot($set1(-0.0), self.0) })
            }
            #[inline(always)]
            fn neg(self) -> Self {
                $ty(unsafe { $xor($set1(-0.0), self.0) })
            }
            #[inline(always)]
            fn copysign(self, sign: Self) -> Self {
                unsafe {
                    let m = $set1(-0.0);
                    $ty($or($andnot(m, self.0), $and(m, sign.0)))
                }
            }
            #[inline(always)]
            fn le(self, b: Self) -> $m {
                unsafe { $le(self.0, b.0) }
            }
            #[inline(always)]
            fn ge(self, b: Self) -> $m {
                unsafe { $ge(self.0, b.0) }
            }
            #[inline(always)]
            fn lt(self, b: Self) -> $m {
                unsafe { $lt(self.0, b.0) }
            }
            #[inline(always)]
            fn gt(self, b: Self) -> $m {
                unsafe { $gt(self.0, b.0) }
            }
            #[inline(always)]
            fn any_gt(self, b: Self) -> bool {
                unsafe { $movemask($gt(self.0, b.0)) != 0 }
            }
            #[inline(always)]
            fn and(a: $m, b: $m) -> $m {
                unsafe { $and(a, b) }
            }
            #[inline(always)]
            fn or(a: $m, b: $m) -> $m {
                unsafe { $or(a, b) }
            }
            #[inline(always)]
            fn andnot(a: $m, b: $m) -> $m {
                unsafe { $andnot(a, b) }
            }
            #[inline(always)]
            fn bits(m: $m) -> u32 {
                unsafe { $movemask(m) as u32 }
            }
        };
    }

    // SAFETY (all three impls): the intrinsics need the type's instruction set, which the
    // trait's contract guarantees; loads and stores are bounds-checked against `W` first.
    // SSE2 is part of x86-64 itself. The comparisons are the ordered, quiet ones (false for
    // NaN), as Rust's `<=`, `>=` and `>` on f64.
    unsafe impl Lane for Sse2x2 {
        type Mask = __m128d;
        arithmetic!(
            Sse2x2,
            2,
            _mm_set_pd(1, 0),
            _mm_loadu_pd,
            _mm_storeu_pd,
            _mm_set1_pd,
            _mm_add_pd,
            _mm_sub_pd,
            _mm_mul_pd,
            _mm_div_pd,
            _mm_sqrt_pd
        );
        vector_masks!(
            Sse2x2,
            __m128d,
            _mm_set1_pd,
            _mm_and_pd,
            _mm_or_pd,
            _mm_andnot_pd,
            _mm_xor_pd,
            _mm_movemask_pd,
            le: _mm_cmple_pd,
            ge: _mm_cmpge_pd,
            lt: _mm_cmplt_pd,
            gt: _mm_cmpgt_pd
        );
        #[inline(always)]
        fn select(m: __m128d, a: Self, b: Self) -> Self {
            Sse2x2(unsafe { _mm_or_pd(_mm_and_pd(m, a.0), _mm_andnot_pd(m, b.0)) })
        }
    }

    unsafe impl Lane for Avx4 {
        type Mask = __m256d;
        arithmetic!(
            Avx4,
            4,
            _mm256_set_pd(3, 2, 1, 0),
            _mm256_loadu_pd,
            _mm256_storeu_pd,
            _mm256_set1_pd,
            _mm256_add_pd,
            _mm256_sub_pd,
            _mm256_mul_pd,
            _mm256_div_pd,
            _mm256_sqrt_pd
        );
        vector_masks!(
            Avx4,
            __m256d,
            _mm256_set1_pd,
            _mm256_and_pd,
            _mm256_or_pd,
            _mm256_andnot_pd,
            _mm256_xor_pd,
            _mm256_movemask_pd,
            le: _mm256_cmp_pd::<_CMP_LE_OQ>,
            ge: _mm256_cmp_pd::<_CMP_GE_OQ>,
            lt: _mm256_cmp_pd::<_CMP_LT_OQ>,
            gt: _mm256_cmp_pd::<_CMP_GT_OQ>
        );
        #[inline(always)]
        fn select(m: __m256d, a: Self, b: Self) -> Self {
            Avx4(unsafe { _mm256_blendv_pd(b.0, a.0, m) })
        }
    }

    unsafe impl Lane for Avx512x8 {
        type Mask = __mmask8;
        arithmetic!(
            Avx512x8,
            8,
            _mm512_set_pd(7, 6, 5, 4, 3, 2, 1, 0),
            _mm512_loadu_pd,
            _mm512_storeu_pd,
            _mm512_set1_pd,
            _mm512_add_pd,
            _mm512_sub_pd,
            _mm512_mul_pd,
            _mm512_div_pd,
            _mm512_sqrt_pd
        );
        #[inline(always)]
        fn abs(self) -> Self {
            Avx512x8(unsafe { _mm512_abs_pd(self.0) })
        }
        #[inline(always)]
        fn le(self, b: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, b.0) }
        }
        #[inline(always)]
        fn ge(self, b: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, b.0) }
        }
        #[inline(always)]
        fn any_gt(self, b: Self) -> bool {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, b.0) != 0 }
        }
        #[inline(always)]
        fn select(m: __mmask8, a: Self, b: Self) -> Self {
            Avx512x8(unsafe { _mm512_mask_blend_pd(m, b.0, a.0) })
        }
        // AVX-512F has its bitwise operations on integer lanes only (the `pd` ones are DQ).
        #[inline(always)]
        fn neg(self) -> Self {
            unsafe {
                let m = _mm512_set1_epi64(i64::MIN);
                Avx512x8(_mm512_castsi512_pd(_mm512_xor_epi64(m, _mm512_castpd_si512(self.0))))
            }
        }
        #[inline(always)]
        fn copysign(self, sign: Self) -> Self {
            unsafe {
                let m = _mm512_set1_epi64(i64::MIN);
                let magnitude = _mm512_andnot_epi64(m, _mm512_castpd_si512(self.0));
                let sign = _mm512_and_epi64(m, _mm512_castpd_si512(sign.0));
                Avx512x8(_mm512_castsi512_pd(_mm512_or_epi64(magnitude, sign)))
            }
        }
        #[inline(always)]
        fn lt(self, b: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, b.0) }
        }
        #[inline(always)]
        fn gt(self, b: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, b.0) }
        }
        bit_masks!(__mmask8);
        /// One wide load per row and an 8 × 8 transpose in three rounds of shuffles (pairs,
        /// then 128-bit and 256-bit blocks): 24 shuffles where element-wise inserts take 56.
        #[inline(always)]
        fn transpose(rows: &[&[f64; 8]; 8]) -> [Self; 8] {
            macro_rules! row {
                ($i:literal) => {
                    unsafe { _mm512_loadu_pd(rows[$i].as_ptr()) }
                };
            }
            let c = transpose8([row!(0), row!(1), row!(2), row!(3), row!(4), row!(5), row!(6), row!(7)]);
            let w = Avx512x8;
            [w(c[0]), w(c[1]), w(c[2]), w(c[3]), w(c[4]), w(c[5]), w(c[6]), w(c[7])]
        }
        /// The same transpose, then one wide store per row.
        #[inline(always)]
        fn untranspose(cols: &[Self; 8], rows: &mut [&mut [f64; 8]]) {
            let r =
                transpose8([cols[0].0, cols[1].0, cols[2].0, cols[3].0, cols[4].0, cols[5].0, cols[6].0, cols[7].0]);
            for (row, v) in rows.iter_mut().zip(r) {
                unsafe { _mm512_storeu_pd(row.as_mut_ptr(), v) }
            }
        }
    }

    /// The 8 × 8 transpose of [`Avx512x8::transpose`] on registers (its own inverse).
    #[inline(always)]
    fn transpose8(r: [__m512d; 8]) -> [__m512d; 8] {
        unsafe {
            // Columns (2m, 2m + 1) of rows 2p and 2p + 1, interleaved.
            let t = [
                _mm512_unpacklo_pd(r[0], r[1]),
                _mm512_unpackhi_pd(r[0], r[1]),
                _mm512_unpacklo_pd(r[2], r[3]),
                _mm512_unpackhi_pd(r[2], r[3]),
                _mm512_unpacklo_pd(r[4], r[5]),
                _mm512_unpackhi_pd(r[4], r[5]),
                _mm512_unpacklo_pd(r[6], r[7]),
                _mm512_unpackhi_pd(r[6], r[7]),
            ];
            const EVEN: i32 = 0b10_00_10_00;
            const ODD: i32 = 0b11_01_11_01;
            // Rows 0–3 (u[0..4]) and 4–7 (u[4..8]) of columns (0, 4), (2, 6), (1, 5), (3, 7).
            let u = [
                _mm512_shuffle_f64x2::<EVEN>(t[0], t[2]),
                _mm512_shuffle_f64x2::<ODD>(t[0], t[2]),
                _mm512_shuffle_f64x2::<EVEN>(t[1], t[3]),
                _mm512_shuffle_f64x2::<ODD>(t[1], t[3]),
                _mm512_shuffle_f64x2::<EVEN>(t[4], t[6]),
                _mm512_shuffle_f64x2::<ODD>(t[4], t[6]),
                _mm512_shuffle_f64x2::<EVEN>(t[5], t[7]),
                _mm512_shuffle_f64x2::<ODD>(t[5], t[7]),
            ];
            [
                _mm512_shuffle_f64x2::<EVEN>(u[0], u[4]),
                _mm512_shuffle_f64x2::<EVEN>(u[2], u[6]),
                _mm512_shuffle_f64x2::<EVEN>(u[1], u[5]),
                _mm512_shuffle_f64x2::<EVEN>(u[3], u[7]),
                _mm512_shuffle_f64x2::<ODD>(u[0], u[4]),
                _mm512_shuffle_f64x2::<ODD>(u[2], u[6]),
                _mm512_shuffle_f64x2::<ODD>(u[1], u[5]),
                _mm512_shuffle_f64x2::<ODD>(u[3], u[7]),
            ]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every lane operation of every supported level equals the scalar operation bit for bit,
    /// on values that include signed zeros, subnormals, infinities, NaN and the bounds.
    fn check<L: Lane>() {
        let vals = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.01,
            -0.01,
            0.1,
            -0.1,
            0.0100000001,
            1e-310,
            -1e-310,
            3.5,
            -24.0,
            24.0,
            25.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1.0 / 3.0,
            -7.25,
        ];
        let bits = |x: f64| x.to_bits();
        for a0 in 0..vals.len() {
            let a: Vec<f64> = (0..L::W).map(|i| vals[(a0 + i) % vals.len()]).collect();
            let b: Vec<f64> = (0..L::W).map(|i| vals[(a0 * 7 + 3 * i + 1) % vals.len()]).collect();
            let (va, vb) = (L::load(&a), L::load_packed(&b));
            let out = |v: L| {
                let mut o = vec![0.0; L::W];
                v.store(&mut o);
                o
            };
            for i in 0..L::W {
                let (x, y) = (a[i], b[i]);
                let nan_or = |r: f64, e: f64| (r.is_nan() && e.is_nan()) || bits(r) == bits(e);
                assert!(nan_or(out(va.add(vb))[i], x + y), "add {x} {y}");
                assert!(nan_or(out(va.sub(vb))[i], x - y), "sub {x} {y}");
                assert!(nan_or(out(va.mul(vb))[i], x * y), "mul {x} {y}");
                assert!(nan_or(out(va.div(vb))[i], x / y), "div {x} {y}");
                assert!(nan_or(out(va.abs())[i], x.abs()), "abs {x}");
                assert!(nan_or(out(va.sqrt())[i], x.sqrt()), "sqrt {x}");
                assert!(nan_or(out(va.neg())[i], -x), "neg {x}");
                // Sign bits are compared even for NaN magnitudes.
                assert_eq!(bits(out(va.copysign(vb))[i]), bits(x.copysign(y)), "copysign {x} {y}");
                let bit = |m: L::Mask| L::bits(m) >> i & 1 == 1;
                assert_eq!(bit(va.lt(vb)), x < y, "lt {x} {y}");
                assert_eq!(bit(va.gt(vb)), x > y, "gt {x} {y}");
                let (p, q) = (x <= y, x >= 0.0);
                let (mp, mq) = (va.le(vb), va.ge(L::splat(0.0)));
                assert_eq!(bit(L::and(mp, mq)), p && q, "and {x} {y}");
                assert_eq!(bit(L::or(mp, mq)), p || q, "or {x} {y}");
                assert_eq!(bit(L::andnot(mp, mq)), !p && q, "andnot {x} {y}");
                assert!(nan_or(out(va.scale(y))[i], y * x), "scale {x} {y}");
                for k in [0.01, 0.1, -24.0, 24.0] {
                    assert!(nan_or(out(va.select_le(k, va, vb))[i], if x <= k { x } else { y }), "select {x} {k}");
                    let kk = L::splat(k);
                    assert!(nan_or(out(L::select(va.ge(kk), va, kk))[i], if x >= k { x } else { k }), "ge {x} {k}");
                    assert!(nan_or(out(L::select(va.le(kk), va, kk))[i], if x <= k { x } else { k }), "le {x} {k}");
                    assert!(nan_or(out(va.clip(-k.abs(), k.abs()))[i], crate::math::clip(x, -k.abs(), k.abs())));
                }
            }
            for k in [0.01, 0.1, 24.0] {
                assert_eq!(va.any_gt(L::splat(k)), a.iter().any(|&x| x > k), "any_gt {a:?} {k}");
            }
        }
    }

    fn check_transpose<L: Lane>() {
        let data: Vec<[f64; 8]> = (0..8).map(|i| std::array::from_fn(|j| (10 * i + j) as f64 + 0.5)).collect();
        let rows: [&[f64; 8]; 8] = std::array::from_fn(|i| &data[i]);
        let cols = L::transpose(&rows);
        for (j, c) in cols.iter().enumerate() {
            let mut o = vec![0.0; L::W];
            c.store(&mut o);
            for (i, v) in o.iter().enumerate() {
                assert_eq!(*v, data[i][j], "row {i} column {j}");
            }
        }
        // And back: the first W rows get their values again, the others are untouched.
        let mut back = vec![[f64::NAN; 8]; 8];
        let mut rows_mut: Vec<&mut [f64; 8]> = back.iter_mut().collect();
        L::untranspose(&cols, &mut rows_mut[..L::W]);
        for (i, row) in back.iter().enumerate() {
            let want = if i < L::W { data[i] } else { [f64::NAN; 8] };
            assert_eq!(row.map(f64::to_bits), want.map(f64::to_bits), "row {i}");
        }
    }

    #[test]
    fn lanes_round_as_scalars() {
        check::<f64>();
        check_transpose::<f64>();
        #[cfg(target_arch = "x86_64")]
        {
            check::<Sse2x2>();
            check_transpose::<Sse2x2>();
            if SimdLevel::Avx.is_supported() {
                #[target_feature(enable = "avx")]
                fn avx() {
                    check::<Avx4>();
                    check_transpose::<Avx4>();
                }
                // SAFETY: AVX is supported (checked above).
                unsafe { avx() }
            }
            if SimdLevel::Avx512.is_supported() {
                #[target_feature(enable = "avx512f")]
                fn avx512() {
                    check::<Avx512x8>();
                    check_transpose::<Avx512x8>();
                }
                // SAFETY: AVX-512F is supported (checked above).
                unsafe { avx512() }
            }
        }
    }

    #[test]
    fn detect_gives_a_supported_level() {
        let l = SimdLevel::detect();
        assert!(l.is_supported());
        assert!(SimdLevel::ALL.iter().all(|l| l.lanes().is_power_of_two()));
    }
}
