//! Two f64 lanes under one vector instruction, for the small dense kernels that solve or multiply
//! two columns together.
//!
//! Each lane does exactly the IEEE operation a scalar would (a packed `mulpd` is two `mulsd`), so
//! a kernel written on [`F64x2`] gives its scalar twin's results bit for bit. Written by hand
//! because the compiler's vectorizer leaves these kernels scalar at n = 3 (its cost model counts
//! the lane shuffles against the packing), and `std::simd` is not stable; on x86-64 the type is
//! SSE2's `__m128d` (part of the x86-64 baseline, so no run-time detection), elsewhere an array.

#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
mod imp {
    use std::arch::x86_64::{
        __m128d, _mm_add_pd, _mm_cvtsd_f64, _mm_div_pd, _mm_mul_pd, _mm_set1_pd, _mm_set_pd,
        _mm_sub_pd, _mm_unpackhi_pd,
    };

    /// Two f64 lanes.
    #[derive(Clone, Copy, Debug)]
    pub struct F64x2(__m128d);

    impl F64x2 {
        /// The lanes (lo, hi).
        #[inline(always)]
        pub fn new(lo: f64, hi: f64) -> Self {
            // SAFETY: SSE2 is enabled (this module is compiled only then).
            Self(unsafe { _mm_set_pd(hi, lo) })
        }
        /// Both lanes x.
        #[inline(always)]
        pub fn splat(x: f64) -> Self {
            // SAFETY: as in `new`.
            Self(unsafe { _mm_set1_pd(x) })
        }
        /// The lanes (lo, hi).
        #[inline(always)]
        pub fn lanes(self) -> [f64; 2] {
            // SAFETY: as in `new`.
            unsafe {
                [
                    _mm_cvtsd_f64(self.0),
                    _mm_cvtsd_f64(_mm_unpackhi_pd(self.0, self.0)),
                ]
            }
        }
        /// Lane-wise a + b.
        #[inline(always)]
        pub fn add(self, b: Self) -> Self {
            // SAFETY: as in `new`.
            Self(unsafe { _mm_add_pd(self.0, b.0) })
        }
        /// Lane-wise a − b.
        #[inline(always)]
        pub fn sub(self, b: Self) -> Self {
            // SAFETY: as in `new`.
            Self(unsafe { _mm_sub_pd(self.0, b.0) })
        }
        /// Lane-wise a b.
        #[inline(always)]
        pub fn mul(self, b: Self) -> Self {
            // SAFETY: as in `new`.
            Self(unsafe { _mm_mul_pd(self.0, b.0) })
        }
        /// Lane-wise a / b.
        #[inline(always)]
        pub fn div(self, b: Self) -> Self {
            // SAFETY: as in `new`.
            Self(unsafe { _mm_div_pd(self.0, b.0) })
        }
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
mod imp {
    /// Two f64 lanes.
    #[derive(Clone, Copy, Debug)]
    pub struct F64x2([f64; 2]);

    impl F64x2 {
        /// The lanes (lo, hi).
        #[inline(always)]
        pub fn new(lo: f64, hi: f64) -> Self {
            Self([lo, hi])
        }
        /// Both lanes x.
        #[inline(always)]
        pub fn splat(x: f64) -> Self {
            Self([x, x])
        }
        /// The lanes (lo, hi).
        #[inline(always)]
        pub fn lanes(self) -> [f64; 2] {
            self.0
        }
        /// Lane-wise a + b.
        #[inline(always)]
        pub fn add(self, b: Self) -> Self {
            Self([self.0[0] + b.0[0], self.0[1] + b.0[1]])
        }
        /// Lane-wise a − b.
        #[inline(always)]
        pub fn sub(self, b: Self) -> Self {
            Self([self.0[0] - b.0[0], self.0[1] - b.0[1]])
        }
        /// Lane-wise a b.
        #[inline(always)]
        pub fn mul(self, b: Self) -> Self {
            Self([self.0[0] * b.0[0], self.0[1] * b.0[1]])
        }
        /// Lane-wise a / b.
        #[inline(always)]
        pub fn div(self, b: Self) -> Self {
            Self([self.0[0] / b.0[0], self.0[1] / b.0[1]])
        }
    }
}

pub(crate) use imp::F64x2;

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane is the scalar operation, bit for bit, also for the values where rounding,
    /// signed zeros, infinities and NaN could tell a difference.
    #[test]
    fn each_lane_is_the_scalar_operation() {
        let values = [
            0.1,
            -0.0,
            0.0,
            3.0e300,
            -7.25,
            f64::INFINITY,
            f64::NAN,
            1.0 / 3.0,
        ];
        for &a in &values {
            for &b in &values {
                let (x, y) = (F64x2::new(a, b), F64x2::new(b, a));
                // Bit for bit, NaN payloads aside.
                let same = |got: [f64; 2], want: [f64; 2]| {
                    got.iter()
                        .zip(&want)
                        .all(|(g, w)| g.to_bits() == w.to_bits() || (g.is_nan() && w.is_nan()))
                };
                assert!(same(x.add(y).lanes(), [a + b, b + a]), "{a} + {b}");
                assert!(same(x.sub(y).lanes(), [a - b, b - a]), "{a} − {b}");
                assert!(same(x.mul(y).lanes(), [a * b, b * a]), "{a} · {b}");
                assert!(same(x.div(y).lanes(), [a / b, b / a]), "{a} / {b}");
                assert!(same(F64x2::splat(a).lanes(), [a, a]), "splat {a}");
            }
        }
    }
}
