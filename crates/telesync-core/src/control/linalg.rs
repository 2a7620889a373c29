//! Small dense linear algebra on preallocated buffers: a solve and a product.
//!
//! [`solve_slices`] solves A X = B by Gaussian elimination with partial pivoting (the row of
//! the largest |entry| in each column brought up, the rows below eliminated, then back
//! substitution), A n × n and B n × k column-major; a zero or non-finite pivot fails with its
//! column. [`gemm_acc`] forms C ← C + α A B by columns of C, then by k. Both exist because
//! nalgebra's `LU` and `gemm` allocate for dynamic sizes and the controller step must not. The
//! solve is one body generic over the size ([`crate::size`]).

use crate::size::Dim;

/// Solves `A X = B` in place by Gaussian elimination with partial pivoting, on column-major
/// storage: `a` n × n (entry (i, j) at `i + j n`) is destroyed, `b` (n × `cols`) holds X on
/// return. Fails with the column of a zero pivot.
#[inline(always)]
pub(crate) fn solve_slices<N: Dim>(
    n: N,
    a: &mut [f64],
    b: &mut [f64],
    cols: usize,
) -> Result<(), usize> {
    let n = n.value();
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
/// matrixmultiply) allocates above a size threshold; the terms whose entry of α B is zero are
/// skipped. The shapes are checked once; the entries are then read without per-entry index
/// checks, which at n = 3 cost as much as the products.
pub(crate) fn gemm_acc(
    mut c: nalgebra::DMatrixViewMut<f64>,
    alpha: f64,
    a: nalgebra::DMatrixView<f64>,
    b: nalgebra::DMatrixView<f64>,
) {
    let (rows, inner, cols) = (a.nrows(), a.ncols(), b.ncols());
    assert!(b.nrows() == inner && c.nrows() == rows && c.ncols() == cols);
    for j in 0..cols {
        for k in 0..inner {
            // SAFETY: k < inner = b.nrows(), j < cols = b.ncols() (asserted above).
            let bkj = alpha * unsafe { *b.get_unchecked((k, j)) };
            if bkj == 0.0 {
                continue;
            }
            for i in 0..rows {
                // SAFETY: i < rows = a.nrows() = c.nrows(), k < a.ncols(), j < c.ncols().
                unsafe {
                    *c.get_unchecked_mut((i, j)) += *a.get_unchecked((i, k)) * bkj;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::size::{with_size, Dyn, FIXED_MAX};
    use nalgebra::DMatrix;

    /// The solve of the n × n `a` and the n-row `b`, at n known at compile time for n ≤ 7.
    fn solve_in_place(a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) -> Result<(), usize> {
        let cols = b.ncols();
        with_size!(a.nrows(), |n| solve_slices(
            n,
            a.as_mut_slice(),
            b.as_mut_slice(),
            cols
        ))
    }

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

    /// The body at a size known at compile time gives the solution of the body at the size
    /// read at run time, bit for bit.
    #[test]
    fn a_size_known_at_compile_time_gives_the_run_time_sizes_solution() {
        for n in 2..=FIXED_MAX {
            let a = matrix(n);
            let b = DMatrix::from_fn(n, 3, |i, j| 1.0 / (1.0 + i as f64 + j as f64));
            let (mut a1, mut b1) = (a.clone(), b.clone());
            let (mut a2, mut b2) = (a.clone(), b.clone());
            solve_in_place(&mut a1, &mut b1).unwrap();
            solve_slices(Dyn(n), a2.as_mut_slice(), b2.as_mut_slice(), 3).unwrap();
            assert_eq!(b1, b2, "solve, n = {n}");
        }
    }

    #[test]
    fn the_product_adds_alpha_a_b() {
        for n in 2..=FIXED_MAX + 2 {
            let a = matrix(n);
            let mut b = DMatrix::from_fn(n, 3, |i, j| 1.0 / (1.0 + i as f64 + j as f64));
            b[(1, 2)] = 0.0;
            let mut c = b.clone();
            gemm_acc(c.as_view_mut(), -0.7, a.as_view(), b.as_view());
            let expected = &b - 0.7 * &a * &b;
            assert!((&c - expected).amax() < 1e-12, "gemm, n = {n}");
        }
    }

    #[test]
    fn a_singular_system_names_its_column() {
        let mut a = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0]);
        let mut b = DMatrix::zeros(3, 1);
        assert_eq!(solve_in_place(&mut a, &mut b), Err(2));
    }
}
