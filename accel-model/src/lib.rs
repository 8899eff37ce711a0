//! The accelerometer error model `A = b + K f` (Zhu et al. 2017, Eq. 4), WGS-84 normal
//! gravity, and a seeded simulator of a sensor on a turntable.
//!
//! # Conventions
//! - `f` is the **specific force in g** in the sensor frame. An ideal sensor at rest reads
//!   **+1 g on the axis that points up** (the opposite of the gravity vector).
//! - `A` is the raw output in sensor units (V, LSB, m/s^2 ...), `b` the bias in sensor
//!   units, `K` the full 3x3 matrix in sensor units per g: its diagonal holds the scale
//!   factors, its off-diagonal terms the misalignment / cross-axis sensitivity.
//! - Correction is `f = K^-1 (A - b)`; multiply by [`local_gravity`] for m/s^2.
//!
//! # Firmware (`no_std`)
//! With `default-features = false` the crate builds without the standard library and
//! without allocation: [`ErrorModel`] (construction, `measure`, `correct`) and
//! [`Correction`], the correction as plain `f32` or `f64` arrays that a firmware image
//! holds as a `const` (the `accel-cal log --export rust=...` snippet writes one). The
//! simulator and [`local_gravity`] need the default feature `std`.
//!
//! # Example
//! ```
//! use accel_model::ErrorModel;
//! use nalgebra::{Matrix3, Vector3};
//! let model = ErrorModel::new(Vector3::new(0.01, -0.02, 0.03), Matrix3::identity() * 1.02)?;
//! let f = Vector3::new(0.0, 0.0, 1.0); // z axis up
//! let a = model.measure(&f);
//! assert!((model.correct(&a) - f).norm() < 1e-12);
//! # Ok::<(), accel_model::Error>(())
//! ```
#![cfg_attr(docsrs, feature(doc_cfg))]
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![warn(missing_debug_implementations)]

mod correction;
mod error;
#[cfg(feature = "std")]
mod gravity;
mod model;
#[cfg(feature = "std")]
pub mod sim;

pub use correction::Correction;
pub use error::Error;
#[cfg(feature = "std")]
pub use gravity::local_gravity;
pub use model::{Decomposition, ErrorModel, MAX_CONDITION};

/// Standard gravity g_n = 9.80665 m/s^2 (CGPM 1901), the default conversion from g to m/s^2.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

// The crates whose types appear in this crate's signatures (vectors, the simulator's RNG).
pub use nalgebra;
#[cfg(feature = "std")]
pub use rand;

/// The crate README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
