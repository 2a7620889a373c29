//! In-place Cholesky factorization and solve for small symmetric positive-definite matrices.
//!
//! Written here rather than taken from nalgebra because nalgebra's `Cholesky` needs a
//! `ComplexField` scalar (which dual numbers are not, without the heavy simba bridge) and
//! allocates its result for dynamically sized matrices; these routines reuse a preallocated
//! buffer and run for any [`Real`].

use nalgebra::{DMatrix, DVector};

use crate::{ModelError, Real};

/// Factors `a = L Lᵀ` into the lower triangle of `l` (same size as `a`).
pub fn factor<T: Real>(a: &DMatrix<T>, l: &mut DMatrix<T>) -> Result<(), ModelError> {
    let n = a.nrows();
    debug_assert_eq!(a.shape(), l.shape());
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d.value() > 0.0) {
            return Err(ModelError::NotPositiveDefinite {
                index: j,
                pivot: d.value(),
            });
        }
        let ljj = d.sqrt();
        l[(j, j)] = ljj;
        let inv = ljj.recip();
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s * inv;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place (`x` holds b on entry).
pub fn solve_in_place<T: Real>(l: &DMatrix<T>, x: &mut DVector<T>) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[(i, k)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[(k, i)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
}

/// Solves `L Lᵀ X = B` in place for every column of `x` (`x` holds B on entry; f64 only).
pub fn solve_columns_in_place(l: &DMatrix<f64>, x: &mut DMatrix<f64>) {
    let n = l.nrows();
    for c in 0..x.ncols() {
        let mut col = x.column_mut(c);
        for i in 0..n {
            let mut s = col[i];
            for k in 0..i {
                s -= l[(i, k)] * col[k];
            }
            col[i] = s / l[(i, i)];
        }
        for i in (0..n).rev() {
            let mut s = col[i];
            for k in i + 1..n {
                s -= l[(k, i)] * col[k];
            }
            col[i] = s / l[(i, i)];
        }
    }
}
