//! Two f64 lanes under one vector instruction, for the small dense kernels that solve or multiply
//! two columns together.
//!
//! Each lane does exactly the IEEE operation a scalar would (a packed `mulpd` is two `mulsd`), so
//! a kernel written on [`F64x2`] gives its scalar twin's results bit for bit. The compiler's
//! vectorizer leaves these kernels scalar at n = 3 (its cost model counts the lane shuffles
//! against the packing); `wide`'s `f64x2` (already built for nalgebra) is SSE2's `__m128d` on
//! x86-64, NEON's on aarch64 and an array elsewhere. Only the plain operations are offered here:
//! no fused multiply-add, which would round once where the scalar twin rounds twice.

/// Two f64 lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct F64x2(wide::f64x2);

impl F64x2 {
    /// The lanes (lo, hi).
    #[inline(always)]
    pub fn new(lo: f64, hi: f64) -> Self {
        Self(wide::f64x2::new([lo, hi]))
    }
    /// Both lanes x.
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        Self(wide::f64x2::splat(x))
    }
    /// The lanes (lo, hi).
    #[inline(always)]
    pub fn lanes(self) -> [f64; 2] {
        self.0.to_array()
    }
    /// Lane-wise a + b.
    #[inline(always)]
    pub fn add(self, b: Self) -> Self {
        Self(self.0 + b.0)
    }
    /// Lane-wise a − b.
    #[inline(always)]
    pub fn sub(self, b: Self) -> Self {
        Self(self.0 - b.0)
    }
    /// Lane-wise a b.
    #[inline(always)]
    pub fn mul(self, b: Self) -> Self {
        Self(self.0 * b.0)
    }
    /// Lane-wise a / b.
    #[inline(always)]
    pub fn div(self, b: Self) -> Self {
        Self(self.0 / b.0)
    }
}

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
