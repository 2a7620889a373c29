//! The scalar every algorithm is generic over, and the dual numbers that run through them.
//!
//! [`Real`] is implemented for `f64` and for [`Dual<N>`], the forward-mode dual number of every
//! derivative pass. `Dual` is written here rather than taken from num-dual because num-dual's
//! `DualVec` keeps its derivative as an `Option<SVector>` and routes every operation through
//! nalgebra's generic arithmetic and that option: measured on the paper's slave, its kinematics
//! with 8 directions took ~2 µs, about five times a plain `[f64; N]` whose loops the compiler
//! vectorizes. A unit test runs the forward dynamics through both and compares the derivatives.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use num_traits::{One, Zero};

/// A real scalar: `f64` or a forward-mode dual number over `f64`.
///
/// Model parameters stay `f64` and enter through [`Real::cst`] or the mixed operators.
pub trait Real:
    Copy
    + Debug
    + PartialEq
    + 'static
    + Zero
    + One
    + Neg<Output = Self>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (zero derivative part).
    fn cst(x: f64) -> Self;
    /// The real (value) part.
    fn value(&self) -> f64;
    /// (sin x, cos x).
    fn sin_cos(self) -> (Self, Self);
    /// √x.
    fn sqrt(self) -> Self;
    /// 1/x.
    fn recip(self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        *self
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        f64::recip(self)
    }
}

/// A forward-mode dual number with `N` derivative directions: x = re + Σ_k eps_k ε_k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// Value.
    pub re: f64,
    /// Derivative along each direction.
    pub eps: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// A constant.
    #[inline(always)]
    pub const fn constant(re: f64) -> Self {
        Self { re, eps: [0.0; N] }
    }

    /// Applies a scalar function with value `f` and derivative `df` at `self.re`.
    #[inline(always)]
    fn chain(self, f: f64, df: f64) -> Self {
        let mut eps = self.eps;
        for e in &mut eps {
            *e *= df;
        }
        Self { re: f, eps }
    }
}

/// A dual number with value `re` and derivative part `eps`.
#[inline(always)]
pub fn seeded<const N: usize>(re: f64, eps: [f64; N]) -> Dual<N> {
    Dual { re, eps }
}

/// Derivative direction `k` of a dual number.
#[inline(always)]
pub fn derivative<const N: usize>(x: &Dual<N>, k: usize) -> f64 {
    x.eps[k]
}

impl<const N: usize> From<f64> for Dual<N> {
    #[inline(always)]
    fn from(re: f64) -> Self {
        Self::constant(re)
    }
}

impl<const N: usize> Zero for Dual<N> {
    #[inline(always)]
    fn zero() -> Self {
        Self::constant(0.0)
    }
    fn is_zero(&self) -> bool {
        self.re == 0.0 && self.eps.iter().all(|e| *e == 0.0)
    }
}

impl<const N: usize> One for Dual<N> {
    #[inline(always)]
    fn one() -> Self {
        Self::constant(1.0)
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.chain(-self.re, -1.0)
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self.re += o.re;
        for k in 0..N {
            self.eps[k] += o.eps[k];
        }
        self
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        self.re -= o.re;
        for k in 0..N {
            self.eps[k] -= o.eps[k];
        }
        self
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut eps = [0.0; N];
        for k in 0..N {
            eps[k] = self.eps[k] * o.re + self.re * o.eps[k];
        }
        Self {
            re: self.re * o.re,
            eps,
        }
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let re = self.re * inv;
        let mut eps = [0.0; N];
        for k in 0..N {
            eps[k] = (self.eps[k] - re * o.eps[k]) * inv;
        }
        Self { re, eps }
    }
}

impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: f64) -> Self {
        self.re += o;
        self
    }
}

impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: f64) -> Self {
        self.re -= o;
        self
    }
}

impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        self.chain(self.re * o, o)
    }
}

impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: f64) -> Self {
        let inv = 1.0 / o;
        self.chain(self.re * inv, inv)
    }
}

macro_rules! assign_ops {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl<const N: usize> $trait for Dual<N> {
            #[inline(always)]
            fn $method(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl<const N: usize> Real for Dual<N> {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Self::constant(x)
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        self.chain(r, 0.5 / r)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        let r = 1.0 / self.re;
        self.chain(r, -r * r)
    }
}

/// The derivative part that seeds row `row` of a pass along columns `start..start + width` of
/// `s`: entry `s[(row, start + d)]` in direction d < width, zero in the others.
#[inline(always)]
pub fn column_seed<const N: usize>(
    s: &nalgebra::DMatrix<f64>,
    row: usize,
    start: usize,
    width: usize,
) -> [f64; N] {
    let mut eps = [0.0; N];
    for (d, e) in eps.iter_mut().enumerate().take(width) {
        *e = s[(row, start + d)];
    }
    eps
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

    use super::*;
    use crate::dynamics::forward_dynamics;
    use crate::{Inertial, Joint, JointKind, RobotData, RobotModel};

    impl<const N: usize> Real for num_dual::DualSVec64<N> {
        #[inline(always)]
        fn cst(x: f64) -> Self {
            Self::from(x)
        }
        #[inline(always)]
        fn value(&self) -> f64 {
            self.re
        }
        #[inline(always)]
        fn sin_cos(self) -> (Self, Self) {
            num_dual::DualNum::sin_cos(&self)
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            num_dual::DualNum::sqrt(&self)
        }
        #[inline(always)]
        fn recip(self) -> Self {
            num_dual::DualNum::recip(&self)
        }
    }

    /// A revolute joint about a skew axis, then a prismatic one: no coordinate-axis shortcut.
    fn skew_chain() -> RobotModel {
        let body = |m: f64, c: [f64; 3]| Inertial {
            mass: m,
            com: Vector3::from(c),
            inertia: Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.025, 0.002, 0.0, 0.002, 0.015),
        };
        let pose = |xyz: [f64; 3], rpy: [f64; 3]| {
            Isometry3::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
            )
        };
        let joints = vec![
            Joint::revolute(
                "skew",
                pose([0.0, 0.1, 0.2], [0.3, -0.2, 0.1]),
                Vector3::new(0.3, -0.5, 1.0),
                body(1.5, [0.02, 0.0, 0.1]),
            )
            .unwrap()
            .with_damping(0.1)
            .unwrap(),
            Joint::new(
                "slide",
                JointKind::Prismatic,
                pose([0.0, 0.0, 0.3], [0.0, 0.4, 0.0]),
                Vector3::new(0.2, 0.1, 1.0),
                body(0.8, [0.0, 0.01, 0.05]),
            )
            .unwrap(),
        ];
        RobotModel::new(
            "skew",
            "base",
            "tool",
            joints,
            Isometry3::translation(0.0, 0.0, 0.1),
            Vector3::new(0.0, 0.0, -9.81),
        )
        .unwrap()
    }

    #[test]
    fn num_dual_and_telesyncs_dual_give_the_same_forward_dynamics_derivatives() {
        let model = skew_chain();
        let (q, v, tau) = ([0.4, 0.1], [-0.3, 0.5], [0.2, -1.0]);
        let seeds = [[1.0, 0.3], [-0.7, 1.0]];
        let ours: Vec<Dual<2>> = (0..2).map(|i| seeded(q[i], seeds[i])).collect();
        let theirs: Vec<num_dual::DualSVec64<2>> = (0..2)
            .map(|i| {
                num_dual::DualSVec64::<2>::new(
                    q[i],
                    num_dual::Derivative::some(nalgebra::SVector::<f64, 2>::from(seeds[i])),
                )
            })
            .collect();
        let lift_ours = |x: &[f64]| {
            x.iter()
                .map(|&x| Dual::<2>::constant(x))
                .collect::<Vec<_>>()
        };
        let lift_theirs = |x: &[f64]| {
            x.iter()
                .map(|&x| num_dual::DualSVec64::<2>::from(x))
                .collect::<Vec<_>>()
        };
        let mut a = RobotData::<Dual<2>>::new(&model);
        let mut b = RobotData::<num_dual::DualSVec64<2>>::new(&model);
        forward_dynamics(&model, &mut a, &ours, &lift_ours(&v), &lift_ours(&tau)).unwrap();
        forward_dynamics(
            &model,
            &mut b,
            &theirs,
            &lift_theirs(&v),
            &lift_theirs(&tau),
        )
        .unwrap();
        for i in 0..2 {
            let eps = b.qdd[i].eps.0.unwrap();
            assert!((a.qdd[i].re - b.qdd[i].re).abs() < 1e-12);
            for k in 0..2 {
                assert!(eps[k].abs() > 1e-3, "q̈{i} moves along direction {k}");
                assert!(
                    (a.qdd[i].eps[k] - eps[k]).abs() < 1e-10,
                    "q̈{i} direction {k}: {} vs {}",
                    a.qdd[i].eps[k],
                    eps[k]
                );
            }
        }
    }
}
