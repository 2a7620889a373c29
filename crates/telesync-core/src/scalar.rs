//! The scalar every algorithm is generic over.

use num_dual::DualNum;

/// A real scalar: `f64`, or a forward-mode dual number over `f64` whose derivative part has a
/// compile-time number of directions (`num_dual::DualSVec64<N>`), which is `Copy` and never
/// allocates. Parameters of the model stay `f64`; they enter through [`Real::cst`].
pub trait Real: DualNum<Primitive = f64> + Copy + nalgebra::Scalar {
    /// Lifts an `f64` constant (zero derivative part).
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Self::from(x)
    }
    /// The real (value) part.
    #[inline(always)]
    fn value(&self) -> f64 {
        self.re()
    }
}

impl<T> Real for T where T: DualNum<Primitive = f64> + Copy + nalgebra::Scalar {}

/// A forward-mode dual number with `N` derivative directions.
pub type Dual<const N: usize> = num_dual::DualSVec64<N>;

/// Seeds a dual number: value `re`, derivative part `eps` (directions `0..N`).
#[inline]
pub fn seeded<const N: usize>(re: f64, eps: [f64; N]) -> Dual<N> {
    Dual::<N>::new(
        re,
        num_dual::Derivative::some(nalgebra::SVector::<f64, N>::from(eps)),
    )
}

/// Reads derivative direction `k` of a dual number (zero when the number carries none).
#[inline]
pub fn derivative<const N: usize>(x: &Dual<N>, k: usize) -> f64 {
    match &x.eps.0 {
        Some(e) => e[k],
        None => 0.0,
    }
}
