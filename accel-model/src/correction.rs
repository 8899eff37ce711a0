//! The correction `f = K^-1 (A - b)` as plain arrays: what firmware keeps in flash.

use core::ops::{Add, Mul, Sub};

/// The correction `f = K^-1 (A - b)` of an [`ErrorModel`](crate::ErrorModel) as plain
/// arrays, in `f32` or `f64`: `bias` in sensor units, `k_inv` in g per sensor unit (row
/// `i` gives axis `i` of `f`), the result the specific force in g in the sensor frame (an
/// upward axis reads +1 g). No allocation and no `std`; `const`-constructible, so a
/// calibration can be compiled into a firmware image.
///
/// # Example
/// ```
/// use accel_model::Correction;
/// // A 16-bit part: 32768 counts at 0 g, 16384 counts per g.
/// const ACCEL: Correction<f32> = Correction::new(
///     [32768.0, 32768.0, 32768.0],
///     [[1.0 / 16384.0, 0.0, 0.0], [0.0, 1.0 / 16384.0, 0.0], [0.0, 0.0, 1.0 / 16384.0]],
/// );
/// assert_eq!(ACCEL.correct([32768.0, 32768.0, 49152.0]), [0.0, 0.0, 1.0]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Correction<T> {
    bias: [T; 3],
    k_inv: [[T; 3]; 3],
}

impl<T> Correction<T> {
    /// A correction from `b` (sensor units) and `K^-1` (g per sensor unit, row-major).
    pub const fn new(bias: [T; 3], k_inv: [[T; 3]; 3]) -> Self {
        Self { bias, k_inv }
    }
}

impl<T: Copy + Add<Output = T> + Sub<Output = T> + Mul<Output = T>> Correction<T> {
    /// Specific force `f = K^-1 (A - b)` in g from a raw reading `a` (sensor units): nine
    /// multiplies and nine adds.
    pub fn correct(&self, a: [T; 3]) -> [T; 3] {
        let d = [
            a[0] - self.bias[0],
            a[1] - self.bias[1],
            a[2] - self.bias[2],
        ];
        let row = |r: &[T; 3]| r[0] * d[0] + r[1] * d[1] + r[2] * d[2];
        [
            row(&self.k_inv[0]),
            row(&self.k_inv[1]),
            row(&self.k_inv[2]),
        ]
    }

    /// Bias `b`, sensor units.
    pub fn bias(&self) -> [T; 3] {
        self.bias
    }

    /// `K^-1`, g per sensor unit, row-major.
    pub fn k_inv(&self) -> [[T; 3]; 3] {
        self.k_inv
    }
}
