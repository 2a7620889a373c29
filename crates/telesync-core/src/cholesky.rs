//! In-place Cholesky factorization and solve for small symmetric positive-definite matrices.
//!
//! Written here rather than taken from nalgebra because nalgebra's `Cholesky` needs a
//! `ComplexField` scalar (which dual numbers are not, without the heavy simba bridge) and
//! allocates its result for dynamically sized matrices; these routines reuse a preallocated
//! buffer and run for any [`Real`]. They work on the column-major storage directly (entry (i, j)
//! at `i + j n`): the per-entry index checks of `DMatrix` cost as much as the arithmetic at the
//! sizes of a robot arm.

use nalgebra::{DMatrix, DVector};

use crate::{ModelError, Real};

/// Factors `a = L Lᵀ` into the lower triangle of `l` (same size as `a`).
pub fn factor<T: Real>(a: &DMatrix<T>, l: &mut DMatrix<T>) -> Result<(), ModelError> {
    let n = a.nrows();
    assert_eq!(a.shape(), l.shape(), "Cholesky factor of the matrix's size");
    let a = a.as_slice();
    let l = l.as_mut_slice();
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
fn solve_slice<T: Real>(l: &[T], n: usize, x: &mut [T]) {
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
    solve_slice(l.as_slice(), n, x.as_mut_slice());
}

/// Solves `L Lᵀ X = B` in place for every column of `x` (`x` holds B on entry; f64 only).
pub fn solve_columns_in_place(l: &DMatrix<f64>, x: &mut DMatrix<f64>) {
    let n = l.nrows();
    assert_eq!(x.nrows(), n, "right sides of the factor's size");
    if n == 0 {
        return;
    }
    let l = l.as_slice();
    for column in x.as_mut_slice().chunks_exact_mut(n) {
        solve_slice(l, n, column);
    }
}
