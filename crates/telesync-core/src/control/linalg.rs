//! A small dense solve on preallocated buffers.
//!
//! Written here because nalgebra's `LU` consumes and reallocates its matrix and permutation for
//! dynamic sizes; the controller step must not allocate. As in [`crate::cholesky`], sizes up to
//! [`crate::cholesky::FIXED_MAX`] run the same loops with the size known at compile time
//! (unrolled, the same results bit for bit): at n = 3 the loop overhead is most of the cost.

use nalgebra::DMatrix;

use crate::cholesky::with_fixed_size;

/// `N`, or `n` for `N` = 0.
#[inline(always)]
const fn size<const N: usize>(n: usize) -> usize {
    if N == 0 {
        n
    } else {
        N
    }
}

/// Solves `A X = B` in place by Gaussian elimination with partial pivoting: `a` is destroyed,
/// `b` holds X on return. Fails with the column of a zero pivot.
pub(crate) fn solve_in_place(a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = a.nrows();
    assert!(a.ncols() == n && b.nrows() == n, "a square system");
    let cols = b.ncols();
    with_fixed_size!(n, solve_slices(a.as_mut_slice(), b.as_mut_slice(), n, cols))
}

/// [`solve_in_place`] for an N × N `a` and an N × `cols` `b` in column-major storage of the
/// size known at compile time (N ≥ 1): the same operations.
pub(crate) fn solve_fixed<const N: usize>(
    a: &mut [f64],
    b: &mut [f64],
    cols: usize,
) -> Result<(), usize> {
    solve_slices::<N>(a, b, N, cols)
}

/// [`solve_in_place`] on column-major storage (entry (i, j) of a at `i + j n`), N = n or 0.
#[inline(always)]
fn solve_slices<const N: usize>(
    a: &mut [f64],
    b: &mut [f64],
    n: usize,
    cols: usize,
) -> Result<(), usize> {
    let n = size::<N>(n);
    let (a, b) = (&mut a[..n * n], &mut b[..n * cols]);
    for col in 0..n {
        let mut pivot = col;
        let mut best = a[col + col * n].abs();
        for r in col + 1..n {
            let v = a[r + col * n].abs();
            if v > best {
                best = v;
                pivot = r;
            }
        }
        if !(best > 0.0) || !best.is_finite() {
            return Err(col);
        }
        if pivot != col {
            for c in 0..n {
                a.swap(col + c * n, pivot + c * n);
            }
            for c in 0..cols {
                b.swap(col + c * n, pivot + c * n);
            }
        }
        let inv = 1.0 / a[col + col * n];
        for r in col + 1..n {
            let factor = a[r + col * n] * inv;
            if factor == 0.0 {
                continue;
            }
            for c in col..n {
                a[r + c * n] -= factor * a[col + c * n];
            }
            for c in 0..cols {
                b[r + c * n] -= factor * b[col + c * n];
            }
        }
    }
    for c in 0..cols {
        for r in (0..n).rev() {
            let mut s = b[r + c * n];
            for k in r + 1..n {
                s -= a[r + k * n] * b[k + c * n];
            }
            b[r + c * n] = s / a[r + r * n];
        }
    }
    Ok(())
}

/// C ← C + α A B for small dense matrices, without the packing buffers nalgebra's `gemm` (via
/// matrixmultiply) allocates above a size threshold. The shapes are checked once; the entries are
/// then read without per-entry index checks, which at n = 3 cost as much as the products.
pub(crate) fn gemm_acc(
    mut c: nalgebra::DMatrixViewMut<f64>,
    alpha: f64,
    a: nalgebra::DMatrixView<f64>,
    b: nalgebra::DMatrixView<f64>,
) {
    let (rows, inner, cols) = (a.nrows(), a.ncols(), b.ncols());
    assert!(b.nrows() == inner && c.nrows() == rows && c.ncols() == cols);
    with_fixed_size!(rows, gemm_acc_rows(&mut c, alpha, &a, &b))
}

/// [`gemm_acc`] with the rows of C (its innermost loop) `N`, or read at run time for N = 0;
/// shapes checked by the caller. For N > 0 each column of C is accumulated in registers (the
/// same sums in the same order) and stored once.
#[inline(always)]
fn gemm_acc_rows<const N: usize>(
    c: &mut nalgebra::DMatrixViewMut<f64>,
    alpha: f64,
    a: &nalgebra::DMatrixView<f64>,
    b: &nalgebra::DMatrixView<f64>,
) {
    let (rows, inner, cols) = (size::<N>(a.nrows()), a.ncols(), b.ncols());
    for j in 0..cols {
        let mut column = [0.0; N];
        for (i, x) in column.iter_mut().enumerate() {
            // SAFETY: i < N = rows = c.nrows(), j < cols = c.ncols().
            *x = unsafe { *c.get_unchecked((i, j)) };
        }
        for k in 0..inner {
            // SAFETY: k < inner = b.nrows(), j < cols = b.ncols() (asserted above).
            let bkj = alpha * unsafe { *b.get_unchecked((k, j)) };
            if bkj == 0.0 {
                continue;
            }
            if N > 0 {
                for (i, x) in column.iter_mut().enumerate() {
                    // SAFETY: i < N = rows = a.nrows(), k < a.ncols().
                    *x += unsafe { *a.get_unchecked((i, k)) } * bkj;
                }
                continue;
            }
            for i in 0..rows {
                // SAFETY: i < rows = a.nrows() = c.nrows(), k < a.ncols(), j < c.ncols().
                unsafe {
                    *c.get_unchecked_mut((i, j)) += *a.get_unchecked((i, k)) * bkj;
                }
            }
        }
        for (i, x) in column.iter().enumerate() {
            // SAFETY: as above.
            unsafe { *c.get_unchecked_mut((i, j)) = *x };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cholesky::FIXED_MAX;

    /// A well-conditioned n × n matrix whose first pivot is zero (so the solve must swap rows).
    fn matrix(n: usize) -> DMatrix<f64> {
        let mut a = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 3 + n) % 7) as f64 / 7.0);
        a += DMatrix::identity(n, n) * n as f64;
        a[(0, 0)] = 0.0;
        a[(1, 0)] = 1.0;
        a
    }

    #[test]
    fn the_solve_solves_with_row_swaps_at_every_size() {
        for n in 2..=FIXED_MAX + 2 {
            let a = matrix(n);
            let x_true = DMatrix::from_fn(n, 2, |i, j| i as f64 - 0.5 * j as f64);
            let mut b = &a * &x_true;
            solve_in_place(&mut a.clone(), &mut b).unwrap();
            assert!((&b - &x_true).amax() < 1e-12, "n = {n}: {b}");
        }
    }

    #[test]
    fn fixed_sizes_give_the_run_time_size_results_exactly() {
        for n in 2..=FIXED_MAX {
            let a = matrix(n);
            let b = DMatrix::from_fn(n, 3, |i, j| 1.0 / (1.0 + i as f64 + j as f64));
            let (mut a1, mut b1) = (a.clone(), b.clone());
            let (mut a2, mut b2) = (a.clone(), b.clone());
            solve_in_place(&mut a1, &mut b1).unwrap();
            solve_slices::<0>(a2.as_mut_slice(), b2.as_mut_slice(), n, 3).unwrap();
            assert_eq!(b1, b2, "solve, n = {n}");
            let (mut c1, mut c2) = (b.clone(), b.clone());
            gemm_acc(c1.as_view_mut(), -0.7, a.as_view(), b.as_view());
            gemm_acc_rows::<0>(&mut c2.as_view_mut(), -0.7, &a.as_view(), &b.as_view());
            assert_eq!(c1, c2, "gemm, n = {n}");
            let expected = &b - 0.7 * &a * &b;
            assert!((&c1 - expected).amax() < 1e-12, "gemm, n = {n}");
        }
    }

    #[test]
    fn a_singular_system_names_its_column() {
        let mut a = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0]);
        let mut b = DMatrix::zeros(3, 1);
        assert_eq!(solve_in_place(&mut a, &mut b), Err(2));
    }
}
