//! Sizes known at compile time or read at run time, and the one dispatch between them.
//!
//! The small dense kernels of the step (Cholesky factor and solves, the sensitivity step, the
//! stiff part, the planar kinematics) are each one body generic over [`Size`]: `Const<N>` for
//! a size known when compiled (the loops unrolled, the index checks folded away) or `Dyn` for
//! one read at run time, the same code. Which one runs is chosen once, at the module's entry,
//! by [`with_size!`] (one size) or [`with_sizes!`] (joints n and task axes m): `Const` for
//! n ≤ [`FIXED_MAX`] (and m ≤ [`TASK_MAX`]), `Dyn` otherwise.
//!
//! A body that needs scratch takes it from [`Size::Array`]: `[T; N]` on the stack for
//! `Const<N>`, empty for `Dyn`, whose callers hand in a preallocated buffer instead
//! ([`storage`] picks the one that holds the numbers). So neither size allocates.

pub(crate) use nalgebra::{Const, Dim, Dyn};

/// Largest number of joints run with the size known at compile time.
pub const FIXED_MAX: usize = 7;

/// Largest number of task axes run with the size known at compile time.
pub const TASK_MAX: usize = 3;

/// A size: `Const<N>` (known at compile time) or `Dyn` (read at run time).
pub(crate) trait Size: Dim {
    /// `[T; N]` for `Const<N>`, `[T; 0]` for `Dyn`.
    type Array<T: Copy>: Copy + AsRef<[T]> + AsMut<[T]>;

    /// The array with every entry `x`.
    fn array<T: Copy>(x: T) -> Self::Array<T>;

    /// The entries of `columns` ([R::Array<f64>]) one after the other, column-major.
    fn flatten(columns: &mut [Self::Array<f64>]) -> &mut [f64];
}

impl<const N: usize> Size for Const<N> {
    type Array<T: Copy> = [T; N];

    #[inline(always)]
    fn array<T: Copy>(x: T) -> [T; N] {
        [x; N]
    }

    #[inline(always)]
    fn flatten(columns: &mut [[f64; N]]) -> &mut [f64] {
        columns.as_flattened_mut()
    }
}

impl Size for Dyn {
    type Array<T: Copy> = [T; 0];

    #[inline(always)]
    fn array<T: Copy>(_: T) -> [T; 0] {
        []
    }

    #[inline(always)]
    fn flatten(_: &mut [[f64; 0]]) -> &mut [f64] {
        &mut []
    }
}

/// Stack storage for an R × C column-major block: `[[f64; R]; C]` when both are known at
/// compile time, empty otherwise.
pub(crate) type Block<R, C> = <C as Size>::Array<<R as Size>::Array<f64>>;

/// A zero [`Block`].
#[inline(always)]
pub(crate) fn block<R: Size, C: Size>() -> Block<R, C> {
    C::array(R::array(0.0))
}

/// `len` numbers: the stack block's, when it holds exactly `len` (a size known at compile
/// time), else the first `len` of the preallocated `heap`.
#[inline(always)]
pub(crate) fn storage<'a, R: Size, C: Size>(
    stack: &'a mut Block<R, C>,
    heap: &'a mut [f64],
    len: usize,
) -> &'a mut [f64] {
    let stack = R::flatten(stack.as_mut());
    if stack.len() == len {
        stack
    } else {
        &mut heap[..len]
    }
}

/// `src` (R × C, column-major), read from a copy on the stack when the sizes are known at
/// compile time (so that stores elsewhere do not make it be read again), else in place.
#[inline(always)]
pub(crate) fn staged<'a, R: Size, C: Size>(
    stack: &'a mut Block<R, C>,
    src: &'a [f64],
) -> &'a [f64] {
    let stack = R::flatten(stack.as_mut());
    if stack.len() == src.len() {
        stack.copy_from_slice(src);
        stack
    } else {
        src
    }
}

/// Evaluates `$body` with `$d` bound to `Const::<k>` for `$n` = k, one of the literals listed.
macro_rules! with_const {
    ($n:expr, [$($k:literal)*], |$d:ident| $body:expr) => {
        match $n {
            $($k => {
                let $d = $crate::size::Const::<$k>;
                $body
            })*
            _ => unreachable!("a size outside the listed ones"),
        }
    };
}
pub(crate) use with_const;

/// Evaluates `$body` with `$d` the size `$n` as a `Const<N>` for 1 ≤ `$n` ≤ [`FIXED_MAX`], as
/// `Dyn($n)` otherwise.
macro_rules! with_size {
    ($n:expr, |$d:ident| $body:expr) => {
        match $n {
            n @ 1..=$crate::size::FIXED_MAX => {
                $crate::size::with_const!(n, [1 2 3 4 5 6 7], |$d| $body)
            }
            n => {
                let $d = $crate::size::Dyn(n);
                $body
            }
        }
    };
}
pub(crate) use with_size;

/// Evaluates `$body` with `($dn, $dm)` the joints `$n` and task axes `$m` as `Const`s for
/// 1 ≤ `$n` ≤ [`FIXED_MAX`] and 1 ≤ `$m` ≤ [`TASK_MAX`], as `Dyn`s otherwise.
macro_rules! with_sizes {
    ($n:expr, $m:expr, |$dn:ident, $dm:ident| $body:expr) => {
        match ($n, $m) {
            (n @ 1..=$crate::size::FIXED_MAX, m @ 1..=$crate::size::TASK_MAX) => {
                $crate::size::with_const!(n, [1 2 3 4 5 6 7], |$dn| {
                    $crate::size::with_const!(m, [1 2 3], |$dm| $body)
                })
            }
            (n, m) => {
                let ($dn, $dm) = ($crate::size::Dyn(n), $crate::size::Dyn(m));
                $body
            }
        }
    };
}
pub(crate) use with_sizes;

/// Calls `$f::<N, $G…>` ($args) for N = `$n` when `$n` ≤ [`FIXED_MAX`], `$f::<0, $G…>` (the
/// size read at run time) otherwise: for the const-generic bodies outside this module's users.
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
