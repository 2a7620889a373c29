//! In-place Cholesky factorization and solve for small symmetric positive-definite matrices.
//!
//! Written here rather than taken from nalgebra because nalgebra's `Cholesky` needs a
//! `ComplexField` scalar (which dual numbers are not, without the heavy simba bridge) and
//! allocates its result for dynamically sized matrices; these routines reuse a preallocated
//! buffer and run for any [`Real`]. They work on the column-major storage directly (entry (i, j)
//! at `i + j n`): the per-entry index checks of `DMatrix` cost as much as the arithmetic at the
//! sizes of a robot arm. Chains of up to [`FIXED_MAX`] joints run the same loops with the size a
//! compile-time constant (unrolled, no slice checks: for the paper's 3-DOF slave the factor and
//! solve take about half the time), in the same order of operations, so with the same results.

use nalgebra::{DMatrix, DVector};

use crate::lanes::F64x2;
use crate::{ModelError, Real};

/// Largest size whose factor and solves run with the size fixed at compile time.
pub const FIXED_MAX: usize = 7;

/// Calls `$f::<N, $G…>` ($args) for N = `$n` when `$n` ≤ [`FIXED_MAX`], `$f::<0, $G…>` (the
/// size read at run time) otherwise.
macro_rules! with_fixed_size {
    ($n:expr, $f:ident $(::<$($g:ty),*>)? ($($arg:expr),*)) => {
        match $n {
            1 => $f::<1 $($(, $g)*)?>($($arg),*),
            2 => $f::<2 $($(, $g)*)?>($($arg),*),
            3 => $f::<3 $($(, $g)*)?>($($arg),*),
            4 => $f::<4 $($(, $g)*)?>($($arg),*),
            5 => $f::<5 $($(, $g)*)?>($($arg),*),
            6 => $f::<6 $($(, $g)*)?>($($arg),*),
            7 => $f::<7 $($(, $g)*)?>($($arg),*),
            _ => $f::<0 $($(, $g)*)?>($($arg),*),
        }
    };
}
pub(crate) use with_fixed_size;

/// The size to loop over: `N`, or `n` for `N` = 0.
#[inline(always)]
const fn size<const N: usize>(n: usize) -> usize {
    if N == 0 {
        n
    } else {
        N
    }
}

/// Factors `a = L Lᵀ` into the lower triangle of `l` (same size as `a`).
pub fn factor<T: Real>(a: &DMatrix<T>, l: &mut DMatrix<T>) -> Result<(), ModelError> {
    let n = a.nrows();
    assert_eq!(a.shape(), l.shape(), "Cholesky factor of the matrix's size");
    with_fixed_size!(n, factor_slice::<T>(a.as_slice(), l.as_mut_slice(), n))
}

/// [`factor`] on column-major storage of n × n (N = n, or 0 for n read at run time).
#[inline(always)]
fn factor_slice<const N: usize, T: Real>(a: &[T], l: &mut [T], n: usize) -> Result<(), ModelError> {
    let n = size::<N>(n);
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

/// Solves `L Lᵀ x = b` for one right side `x` (n, holds b on entry), `l` the n × n storage
/// (N = n, or 0 for n read at run time).
#[inline(always)]
fn solve_slice<const N: usize, T: Real>(l: &[T], n: usize, x: &mut [T]) {
    let n = size::<N>(n);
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

/// Solves `L Lᵀ x = b` in place (`x` holds b on entry).
pub fn solve_in_place<T: Real>(l: &DMatrix<T>, x: &mut DVector<T>) {
    let n = l.nrows();
    assert_eq!(x.len(), n, "right side of the factor's size");
    with_fixed_size!(n, solve_slice::<T>(l.as_slice(), n, x.as_mut_slice()))
}

/// Solves `L Lᵀ X = B` in place for every column of `x` (`x` holds B on entry; f64 only).
pub fn solve_columns_in_place(l: &DMatrix<f64>, x: &mut DMatrix<f64>) {
    let n = l.nrows();
    assert_eq!(x.nrows(), n, "right sides of the factor's size");
    if n == 0 {
        return;
    }
    with_fixed_size!(n, solve_columns(l.as_slice(), n, x.as_mut_slice()))
}

/// [`solve_in_place`] with the size N ≥ 1 known at compile time, on the column-major storage of
/// the factor `l` (N × N) and of `x` (N, holds b on entry): the same operations, without the
/// dispatch on N.
#[inline(always)]
pub(crate) fn solve_fixed<const N: usize>(l: &[f64], x: &mut [f64]) {
    solve_slice::<N, f64>(l, N, x)
}

/// [`solve_columns_in_place`] with the size N ≥ 1 known at compile time, on the column-major
/// storage of the factor `l` (N × N) and of the right sides `x` (N rows): for callers that know
/// N already, without the dispatch on it.
#[inline(always)]
pub(crate) fn solve_columns_fixed<const N: usize>(l: &[f64], x: &mut [f64]) {
    solve_columns::<N>(l, N, x)
}

/// [`factor`] with the size N ≥ 1 known at compile time, on the column-major storage of `a`
/// and `l` (N × N): for callers that know N already, without the dispatch on it.
#[inline(always)]
pub(crate) fn factor_fixed<const N: usize>(a: &[f64], l: &mut [f64]) -> Result<(), ModelError> {
    factor_slice::<N, f64>(a, l, N)
}

/// [`solve_slice`] for each column of the column-major `x` (n rows); for N > 0, two columns at
/// a time by [`solve_pair`].
#[inline(always)]
fn solve_columns<const N: usize>(l: &[f64], n: usize, x: &mut [f64]) {
    if N == 0 {
        for column in x.chunks_exact_mut(n) {
            solve_slice::<N, f64>(l, n, column);
        }
        return;
    }
    let pairs = x.chunks_exact_mut(2 * N);
    // An odd number of columns leaves one.
    for pair in pairs {
        solve_pair::<N>(l, pair);
    }
    let last = x.len() / (2 * N) * 2 * N;
    if last < x.len() {
        solve_slice::<N, f64>(l, N, &mut x[last..]);
    }
}

/// [`solve_slice`] for the two columns of the column-major N × 2 `x` (N ≥ 1) together, each with
/// the operations of `solve_slice` in its order (so with its results, bit for bit): the two
/// columns are the two lanes of the same vector instructions, and L is read once for both.
#[inline(always)]
fn solve_pair<const N: usize>(l: &[f64], x: &mut [f64]) {
    let (first, second) = x[..2 * N].split_at_mut(N);
    solve_two_columns_fixed::<N>(l, first, second);
}

/// [`solve_pair`] for two columns `first` and `second` (N each) held apart, e.g. in two
/// matrices.
#[inline(always)]
pub(crate) fn solve_two_columns_fixed<const N: usize>(
    l: &[f64],
    first: &mut [f64],
    second: &mut [f64],
) {
    let (l, first, second) = (&l[..N * N], &mut first[..N], &mut second[..N]);
    let mut y = [F64x2::splat(0.0); N];
    for (i, yi) in y.iter_mut().enumerate() {
        *yi = F64x2::new(first[i], second[i]);
    }
    for i in 0..N {
        let mut s = y[i];
        for k in 0..i {
            s = s.sub(F64x2::splat(l[i + k * N]).mul(y[k]));
        }
        y[i] = s.div(F64x2::splat(l[i + i * N]));
    }
    for i in (0..N).rev() {
        let mut s = y[i];
        let column = &l[i * N..(i + 1) * N];
        for k in i + 1..N {
            s = s.sub(F64x2::splat(column[k]).mul(y[k]));
        }
        y[i] = s.div(F64x2::splat(column[i]));
    }
    for (i, yi) in y.iter().enumerate() {
        [first[i], second[i]] = yi.lanes();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// The fixed-size loops are the run-time-size loops with n known: the same results, bit for
    /// bit.
    #[test]
    fn fixed_sizes_give_the_run_time_size_results_exactly() {
        for n in 1..=FIXED_MAX {
            let a = spd(n);
            let (mut fixed, mut general) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            factor(&a, &mut fixed).unwrap();
            factor_slice::<0, f64>(a.as_slice(), general.as_mut_slice(), n).unwrap();
            assert_eq!(fixed, general, "factor, n = {n}");
            let b = DVector::from_fn(n, |i, _| 0.3 - i as f64);
            let (mut x_fixed, mut x_general) = (b.clone(), b.clone());
            solve_in_place(&fixed, &mut x_fixed);
            solve_slice::<0, f64>(general.as_slice(), n, x_general.as_mut_slice());
            assert_eq!(x_fixed, x_general, "solve, n = {n}");
        }
    }

    /// The columns solved two at a time are the columns solved one by one, bit for bit, for
    /// every fixed size and an even and odd number of columns.
    #[test]
    fn columns_in_pairs_give_the_one_column_solves_exactly() {
        for n in 1..=FIXED_MAX {
            let mut l = DMatrix::zeros(n, n);
            factor(&spd(n), &mut l).unwrap();
            for cols in 1..=5 {
                let b = DMatrix::from_fn(n, cols, |i, j| (0.3 - i as f64) / (1.7 + j as f64));
                let mut pairs = b.clone();
                solve_columns_in_place(&l, &mut pairs);
                for j in 0..cols {
                    let mut one = b.column(j).clone_owned();
                    solve_slice::<0, f64>(l.as_slice(), n, one.as_mut_slice());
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
