//! Pitch and roll from accelerometer specific force, and (feature `sweep`) calibration
//! sweeps that produce the paper's Table 4 (per-angle errors) and Table 5 (RMSE per
//! method).
//!
//! Published as `accel-attitude` (the name `attitude` is taken on crates.io); the
//! workspace's own code renames it back to `attitude`.
//!
//! # Frame and angles
//! Sensor frame x, y, z; specific force `f` in g with an upward axis reading +1 g (level
//! and still: `f = (0, 0, 1)`). Roll `phi` is about x, pitch `theta` about y, applied
//! roll-then-pitch as in aerospace Z-Y-X Euler angles with yaw irrelevant:
//!
//! ```text
//! f = (-sin(theta), sin(phi) cos(theta), cos(phi) cos(theta))
//! roll  = atan2(f_y, f_z)
//! pitch = atan2(-f_x, sqrt(f_y^2 + f_z^2))
//! ```
//! Angles are **radians** everywhere in the API; only the printed tables use degrees.
//! Pitch is valid on (-90, 90) degrees; roll is undefined at pitch +-90 degrees.
//!
//! # Example
//! ```
//! use accel_attitude::Attitude;
//! let a = Attitude::new(0.3, -0.5);
//! let back = Attitude::from_specific_force(&a.specific_force());
//! assert!((back.roll - 0.3).abs() < 1e-12 && (back.pitch + 0.5).abs() < 1e-12);
//! ```
#![cfg_attr(docsrs, feature(doc_cfg))]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![warn(missing_debug_implementations)]

#[cfg(feature = "sweep")]
pub mod sweep;

// The vector type of this crate's signatures: `accel_attitude::nalgebra::Vector3`.
pub use nalgebra;

use nalgebra::Vector3;

/// Roll and pitch in radians (see the crate docs for the frame).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Attitude {
    /// Rotation about x, radians.
    pub roll: f64,
    /// Rotation about y, radians.
    pub pitch: f64,
}

impl Attitude {
    /// From roll and pitch in radians.
    pub fn new(roll: f64, pitch: f64) -> Self {
        Self { roll, pitch }
    }

    /// Roll and pitch of a specific-force vector (any positive scale: g, m/s^2).
    pub fn from_specific_force(f: &Vector3<f64>) -> Self {
        Self {
            roll: f.y.atan2(f.z),
            pitch: (-f.x).atan2((f.y * f.y + f.z * f.z).sqrt()),
        }
    }

    /// The unit specific force (g) a still sensor at this attitude feels.
    pub fn specific_force(&self) -> Vector3<f64> {
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vector3::new(-sp, sr * cp, cr * cp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn arb_attitude() -> impl Strategy<Value = Attitude> {
        (-3.1..3.1f64, -1.55..1.55f64).prop_map(|(r, p)| Attitude::new(r, p))
    }

    proptest! {
        #[test]
        fn round_trip(a in arb_attitude(), scale in 0.1..20.0f64) {
            let f = a.specific_force() * scale;
            prop_assert!((f.norm() - scale).abs() < 1e-12 * scale);
            let b = Attitude::from_specific_force(&f);
            prop_assert!((b.roll - a.roll).abs() < 1e-10);
            prop_assert!((b.pitch - a.pitch).abs() < 1e-10);
        }
    }

    #[test]
    fn sign_conventions() {
        // Positive pitch by this formula: f_x = -sin(theta).
        let up = Attitude::new(0.0, 30f64.to_radians()).specific_force();
        assert!((up.x + 0.5).abs() < 1e-12);
        // Level: z reads +1 g.
        assert_eq!(
            Attitude::new(0.0, 0.0).specific_force(),
            Vector3::new(-0.0, 0.0, 1.0)
        );
        // Right wing down (positive roll): y reads +sin(phi).
        let r = Attitude::new(30f64.to_radians(), 0.0).specific_force();
        assert!((r.y - 0.5).abs() < 1e-12);
    }
}

/// The crate README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
