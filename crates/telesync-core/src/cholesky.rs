//! In-place Cholesky factorization and solve for small symmetric positive-definite matrices.
//!
//! A = L Lᵀ with L lower triangular: for each column j, L_jj = √(A_jj − Σ_{k<j} L_jk²) and
//! L_ij = (A_ij − Σ_{k<j} L_ik L_jk) / L_jj for i > j; then L Lᵀ x = b by forward and back
//! substitution, L y = b and Lᵀ x = y. A pivot that is not positive is refused with its index
//! ([`ModelError::NotPositiveDefinite`]).
//!
//! The routines work on the column-major storage (entry (i, j) at `i + j n`) of preallocated
//! buffers, for any [`Real`] (nalgebra's `Cholesky` needs a `ComplexField` scalar, which dual
//! numbers are not, and allocates for dynamic sizes). Each is one body generic over the size
//! (`size.rs`): the `DMatrix` entries dispatch on n once; callers that know n already
//! call the sized bodies. Several right sides are solved two at a time, in the two lanes of one
//! vector instruction, each lane the one-column solve's operations in its order.

use nalgebra::{DMatrix, DVector};

use crate::lanes::F64x2;
use crate::size::{with_size, Dim};
use crate::{ModelError, Real};

pub use crate::size::FIXED_MAX;

/// Factors `a = L Lᵀ` into the lower triangle of `l` (same size as `a`).
pub fn factor<T: Real>(a: &DMatrix<T>, l: &mut DMatrix<T>) -> Result<(), ModelError> {
    assert_eq!(a.shape(), l.shape(), "Cholesky factor of the matrix's size");
    with_size!(a.nrows(), |n| factor_slices(
        n,
        a.as_slice(),
        l.as_mut_slice()
    ))
}

/// Solves `L Lᵀ x = b` in place (`x` holds b on entry).
pub fn solve_in_place<T: Real>(l: &DMatrix<T>, x: &mut DVector<T>) {
    assert_eq!(x.len(), l.nrows(), "right side of the factor's size");
    with_size!(l.nrows(), |n| solve_slice(
        n,
        l.as_slice(),
        x.as_mut_slice()
    ))
}

/// Solves `L Lᵀ X = B` in place for every column of `x` (`x` holds B on entry; f64 only).
pub fn solve_columns_in_place(l: &DMatrix<f64>, x: &mut DMatrix<f64>) {
    assert_eq!(x.nrows(), l.nrows(), "right sides of the factor's size");
    if l.nrows() == 0 {
        return;
    }
    with_size!(l.nrows(), |n| solve_columns(
        n,
        l.as_slice(),
        x.as_mut_slice()
    ))
}

/// [`factor`] on the column-major storage of `a` and `l` (n × n each).
#[inline(always)]
pub(crate) fn factor_slices<N: Dim, T: Real>(n: N, a: &[T], l: &mut [T]) -> Result<(), ModelError> {
    let n = n.value();
    let (a, l) = (&a[..n * n], &mut l[..n * n]);
    for j in 0..n {
        let mut d = a[j + j * n];
        for k in 0..j {
            d -= l[j + k * n] * l[j + k * n];
        }
        if !(d.value() > 0.0) {
            return Err(ModelError::NotPositiveDefinite {
                index: j,
                pivot: d.value(),
            });
        }
        let ljj = d.sqrt();
        l[j + j * n] = ljj;
        let inv = ljj.recip();
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for k in 0..j {
                s -= l[i + k * n] * l[j + k * n];
            }
            l[i + j * n] = s * inv;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` for one right side `x` (n, holds b on entry), `l` the n × n storage.
#[inline(always)]
pub(crate) fn solve_slice<N: Dim, T: Real>(n: N, l: &[T], x: &mut [T]) {
    let n = n.value();
    let (l, x) = (&l[..n * n], &mut x[..n]);
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i + k * n] * x[k];
        }
        x[i] = s / l[i + i * n];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        let column = &l[i * n..(i + 1) * n];
        for k in i + 1..n {
            s -= column[k] * x[k];
        }
        x[i] = s / column[i];
    }
}

/// [`solve_slice`] for each column of the column-major `x` (n rows), two columns at a
/// time by [`solve_two_columns`], the last of an odd number alone.
#[inline(always)]
pub(crate) fn solve_columns<N: Dim>(n: N, l: &[f64], x: &mut [f64]) {
    let rows = n.value();
    if rows == 0 {
        return;
    }
    let mut pairs = x.chunks_exact_mut(2 * rows);
    for pair in &mut pairs {
        let (first, second) = pair.split_at_mut(rows);
        solve_two_columns(n, l, first, second);
    }
    let last = pairs.into_remainder();
    if !last.is_empty() {
        solve_slice(n, l, last);
    }
}

/// [`solve_slice`] for two columns `first` and `second` (n each) together: the two columns are
/// the two lanes of the same vector instructions, and L is read once for both.
#[inline(always)]
pub(crate) fn solve_two_columns<N: Dim>(n: N, l: &[f64], first: &mut [f64], second: &mut [f64]) {
    let n = n.value();
    let (l, first, second) = (&l[..n * n], &mut first[..n], &mut second[..n]);
    let pair = |first: &[f64], second: &[f64], k: usize| F64x2::new(first[k], second[k]);
    for i in 0..n {
        let mut s = pair(first, second, i);
        for k in 0..i {
            s = s.sub(F64x2::splat(l[i + k * n]).mul(pair(first, second, k)));
        }
        [first[i], second[i]] = s.div(F64x2::splat(l[i + i * n])).lanes();
    }
    for i in (0..n).rev() {
        let mut s = pair(first, second, i);
        let column = &l[i * n..(i + 1) * n];
        for k in i + 1..n {
            s = s.sub(F64x2::splat(column[k]).mul(pair(first, second, k)));
        }
        [first[i], second[i]] = s.div(F64x2::splat(column[i])).lanes();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::size::Dyn;

    /// A symmetric positive-definite n × n matrix: Bᵀ B + I for a fixed pseudo-random B.
    fn spd(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 13 + n) % 11) as f64 / 5.0 - 1.0);
        b.transpose() * &b + DMatrix::identity(n, n)
    }

    #[test]
    fn factor_and_solve_give_l_lt_equal_to_a_and_the_solution() {
        for n in 1..=FIXED_MAX + 2 {
            let a = spd(n);
            let mut l = DMatrix::zeros(n, n);
            factor(&a, &mut l).unwrap();
            let lower = l.lower_triangle();
            let err = (&lower * lower.transpose() - &a).amax();
            assert!(err < 1e-12 * a.amax(), "n = {n}: |L Lᵀ − A| = {err:e}");
            let x_true = DVector::from_fn(n, |i, _| 1.0 + i as f64);
            let mut x = &a * &x_true;
            solve_in_place(&l, &mut x);
            assert!((&x - &x_true).amax() < 1e-10, "n = {n}: x = {x}");
            let mut columns = DMatrix::from_fn(n, 2, |i, j| (&a * &x_true)[i] * (j + 1) as f64);
            solve_columns_in_place(&l, &mut columns);
            assert!(
                (columns.column(1) - 2.0 * &x_true).amax() < 1e-10,
                "n = {n}"
            );
        }
    }

    /// The body at a size known at compile time gives the numbers of the body at the size read
    /// at run time, bit for bit: the dispatch on n does not change a result.
    #[test]
    fn a_size_known_at_compile_time_gives_the_run_time_sizes_numbers() {
        for n in 1..=FIXED_MAX {
            let a = spd(n);
            let (mut fixed, mut general) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            factor(&a, &mut fixed).unwrap();
            factor_slices(Dyn(n), a.as_slice(), general.as_mut_slice()).unwrap();
            assert_eq!(fixed, general, "factor, n = {n}");
            let b = DVector::from_fn(n, |i, _| 0.3 - i as f64);
            let (mut x_fixed, mut x_general) = (b.clone(), b.clone());
            solve_in_place(&fixed, &mut x_fixed);
            solve_slice(Dyn(n), general.as_slice(), x_general.as_mut_slice());
            assert_eq!(x_fixed, x_general, "solve, n = {n}");
        }
    }

    /// The columns solved two at a time are the columns solved one by one, bit for bit, for
    /// size, known at compile time or not, and an even and odd number of columns.
    #[test]
    fn columns_in_pairs_give_the_one_column_solves_exactly() {
        for n in 1..=FIXED_MAX + 2 {
            let mut l = DMatrix::zeros(n, n);
            factor(&spd(n), &mut l).unwrap();
            for cols in 1..=5 {
                let b = DMatrix::from_fn(n, cols, |i, j| (0.3 - i as f64) / (1.7 + j as f64));
                let mut pairs = b.clone();
                solve_columns_in_place(&l, &mut pairs);
                for j in 0..cols {
                    let mut one = b.column(j).clone_owned();
                    solve_slice(Dyn(n), l.as_slice(), one.as_mut_slice());
                    assert_eq!(pairs.column(j), one, "n = {n}, column {j} of {cols}");
                }
            }
        }
    }

    #[test]
    fn an_indefinite_matrix_is_refused_with_its_pivot() {
        for n in [2, 3, FIXED_MAX + 1] {
            let mut a = spd(n);
            a[(n - 1, n - 1)] = -50.0;
            let mut l = DMatrix::zeros(n, n);
            match factor(&a, &mut l) {
                Err(ModelError::NotPositiveDefinite { index, pivot }) => {
                    assert_eq!(index, n - 1);
                    assert!(pivot < 0.0);
                }
                other => panic!("n = {n}: {other:?}"),
            }
        }
    }
}
