//! The scalar type the algorithms are written over.
//!
//! Every algorithm in this crate is generic over [`Real`], which is
//! implemented for `f32` (firmware) and `f64` (simulation plant, references).
//! Both instantiations run the *same* code, so the `f32` firmware and the
//! `f64` plant cannot drift apart.
//!
//! Transcendentals come from [`libm`] (correctly rounded to within 1 ulp on
//! both types). With the `micromath` feature, `f32`'s `sin`, `cos`, `atan2`
//! and `sqrt` use micromath's approximations instead, which are faster on a
//! Cortex-M4F; their accuracy, held by `tests/micromath_accuracy.rs`:
//!
//! | function | max abs error on the tested range |
//! |---|---|
//! | `sin`, `cos` (|x| ≤ 4π) | ≤ 1.2e-3 |
//! | `atan2` | ≤ 5e-3 rad |
//! | `sqrt` (1e-6 … 1e6, relative) | ≤ 1e-3 |
//!
//! `tanh`, `exp` and `acos` always come from libm.

use core::fmt::{Debug, Display};
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number type: `f32` or `f64`.
pub trait Real:
    Copy
    + Default
    + PartialOrd
    + Debug
    + Display
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + 'static
{
    /// 0
    const ZERO: Self;
    /// 1
    const ONE: Self;
    /// 2
    const TWO: Self;
    /// 1/2
    const HALF: Self;
    /// π
    const PI: Self;
    /// Machine epsilon.
    const EPSILON: Self;

    /// Conversion from `f64` (rounds for `f32`).
    fn from_f64(x: f64) -> Self;
    /// Conversion to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Sine and cosine together (one range reduction).
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    /// Four-quadrant arc tangent of `self / x`.
    fn atan2(self, x: Self) -> Self;
    /// Arc cosine.
    fn acos(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// `true` unless NaN or ±∞.
    fn is_finite(self) -> bool;
    /// Larger of two numbers (NaN-propagation unspecified).
    fn max(self, other: Self) -> Self {
        if self > other {
            self
        } else {
            other
        }
    }
    /// Smaller of two numbers.
    fn min(self, other: Self) -> Self {
        if self < other {
            self
        } else {
            other
        }
    }
    /// Sign: 1 for positive, -1 for negative, 0 for zero (and NaN).
    fn signum0(self) -> Self {
        if self > Self::ZERO {
            Self::ONE
        } else if self < Self::ZERO {
            -Self::ONE
        } else {
            Self::ZERO
        }
    }
}

macro_rules! real_consts {
    ($t:ty) => {
        const ZERO: Self = 0.0;
        const ONE: Self = 1.0;
        const TWO: Self = 2.0;
        const HALF: Self = 0.5;
        const PI: Self = core::f64::consts::PI as $t;
        const EPSILON: Self = <$t>::EPSILON;
        #[inline]
        fn abs(self) -> Self {
            <$t>::abs(self)
        }
        #[inline]
        fn is_finite(self) -> bool {
            <$t>::is_finite(self)
        }
    };
}

impl Real for f64 {
    real_consts!(f64);
    #[inline]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn sin(self) -> Self {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cos(self)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        libm::atan2(self, x)
    }
    #[inline]
    fn acos(self) -> Self {
        libm::acos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn tanh(self) -> Self {
        libm::tanh(self)
    }
}

impl Real for f32 {
    real_consts!(f32);
    #[inline]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[cfg(not(feature = "micromath"))]
    #[inline]
    fn sin(self) -> Self {
        libm::sinf(self)
    }
    #[cfg(not(feature = "micromath"))]
    #[inline]
    fn cos(self) -> Self {
        libm::cosf(self)
    }
    #[cfg(not(feature = "micromath"))]
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincosf(self)
    }
    #[cfg(not(feature = "micromath"))]
    #[inline]
    fn atan2(self, x: Self) -> Self {
        libm::atan2f(self, x)
    }
    #[cfg(not(feature = "micromath"))]
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrtf(self)
    }
    #[cfg(feature = "micromath")]
    #[inline]
    fn sin(self) -> Self {
        micromath::F32Ext::sin(self)
    }
    #[cfg(feature = "micromath")]
    #[inline]
    fn cos(self) -> Self {
        micromath::F32Ext::cos(self)
    }
    #[cfg(feature = "micromath")]
    #[inline]
    fn atan2(self, x: Self) -> Self {
        micromath::F32Ext::atan2(self, x)
    }
    #[cfg(feature = "micromath")]
    #[inline]
    fn sqrt(self) -> Self {
        micromath::F32Ext::sqrt(self)
    }
    #[inline]
    fn acos(self) -> Self {
        libm::acosf(self)
    }
    #[inline]
    fn tanh(self) -> Self {
        libm::tanhf(self)
    }
}
