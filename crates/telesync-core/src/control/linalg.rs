//! A small dense solve on preallocated buffers.
//!
//! Written here because nalgebra's `LU` consumes and reallocates its matrix and permutation for
//! dynamic sizes; the controller step must not allocate.

use nalgebra::DMatrix;

/// Solves `A X = B` in place by Gaussian elimination with partial pivoting: `a` is destroyed,
/// `b` holds X on return. Fails with the column of a zero pivot.
pub(crate) fn solve_in_place(a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = a.nrows();
    for col in 0..n {
        let mut pivot = col;
        let mut best = a[(col, col)].abs();
        for r in col + 1..n {
            let v = a[(r, col)].abs();
            if v > best {
                best = v;
                pivot = r;
            }
        }
        if !(best > 0.0) || !best.is_finite() {
            return Err(col);
        }
        if pivot != col {
            a.swap_rows(col, pivot);
            b.swap_rows(col, pivot);
        }
        let inv = 1.0 / a[(col, col)];
        for r in col + 1..n {
            let factor = a[(r, col)] * inv;
            if factor == 0.0 {
                continue;
            }
            for c in col..n {
                a[(r, c)] -= factor * a[(col, c)];
            }
            for c in 0..b.ncols() {
                b[(r, c)] -= factor * b[(col, c)];
            }
        }
    }
    for c in 0..b.ncols() {
        for r in (0..n).rev() {
            let mut s = b[(r, c)];
            for k in r + 1..n {
                s -= a[(r, k)] * b[(k, c)];
            }
            b[(r, c)] = s / a[(r, r)];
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
