//! Accelerometer calibration from static positions: the twelve-position method of
//! Zhu et al. (2017) and the solvers a user needs when its assumptions break.
//!
//! The data flow is one-directional:
//! ```text
//! raw samples per position --Prefilter--> Level per position --Solver--> Calibration
//! ```
//! - [`position`]: position tables (the paper's Table 2 verbatim, the classic six, the 26
//!   faces, edges and corners of a cube, user-defined), each entry the **ideal specific
//!   force in g** (an upward axis reads +1 g; norms 1 g within 5 %).
//! - [`detect`]: still intervals of a continuous (hand-held) log, for the
//!   orientation-free solver.
//! - [`prefilter`]: [`Mean`](prefilter::Mean), [`Median`](prefilter::Median) and (from the
//!   `regularized-pf` crate, re-exported as [`rpf`]) [`RpfPrefilter`](prefilter::RpfPrefilter)
//!   turn samples into a [`Level`]; [`levels`] runs one over every position in parallel.
//! - [`solver`]: [`Paper`](solver::Paper) (Eqs. 5-10), [`LeastSquares`](solver::LeastSquares),
//!   [`Ferraris`](solver::Ferraris) for known positions, and
//!   [`OrientationFree`](solver::OrientationFree) (gravity-norm fit) for hand-placed poses,
//!   [`Faces`](solver::Faces) and [`Auto`](solver::Auto) for six-face sessions
//!   ([`faces`]), behind one [`Solver`](solver::Solver) trait.
//! - [`gyro`]: the gyroscope from the same log (moves between poses, full turns, raw
//!   counts) or from a turntable ([`gyro::turntable`]).
//! - [`thermal`]: each axis's offset change against temperature from a still sweep.
//! - [`quality`]: fit quality of orientation-free fits (parameter standard deviations,
//!   predicted norm error over the sphere, weak parameters, model choice).
//! - `io` (default feature `io`): CSV readers (errors name file, line and column),
//!   continuous logs in other tools' layouts, and JSON calibration files (to a path or
//!   any `io::Write`).
//! - `interop` (feature `io`): export and import in imu_tk, imucal, ArduPilot and PX4
//!   formats, and a C header and Rust `const` for firmware.
//! - [`live`]: the still detector sample by sample, for a live session (same result as
//!   [`detect`] on the whole log, constant memory).
//! - [`noise`]: overlapping Allan deviation and the fitted noise terms of a still
//!   recording ([`NoiseModel`](noise::NoiseModel)), for the detector and the RPF prefilter.
//! - [`acceptance`]: production limits ([`Limits`](acceptance::Limits)) and the
//!   violations of a unit's calibration.
//! - [`session`]: the main job in one call, a continuous log in and a checked calibration
//!   out ([`LogCalibration`](session::LogCalibration): detect, reduce, solve, check).
//! - `report` (feature `report`, which implies `io`): the calibration report as SVG.
//!
//! **Features.** `io` (default) holds every file: the readers, the calibration JSON
//! ([`CalibrationFile`] and its provenance), noise-model files,
//! atomic writes and `interop`; it brings csv, serde_json and tempfile. Without it
//! (`default-features = false`) the crate is the calibration itself: a [`Log`] or levels
//! in, a [`Calibration`] out, with detection, prefilters, solvers, fit quality, the live
//! session, the gyroscope fit and acceptance limits (CI builds, lints and unit-tests it,
//! and checks that none of those crates is in its tree). `parallel` (default) spreads
//! independent work over rayon's threads (the levels, the prefilter's axes, the
//! gyroscope's ridge scores and refits, a batch's units) and turns on rpf's `parallel`;
//! without it the same work runs in turn, with the same results.
//!
//! Raw outputs are in sensor units (V, LSB, m/s^2 ...); nothing needs converting first.
//!
//! **Randomness.** Only the RPF prefilter draws random numbers. It takes a caller's seed
//! ([`RpfPrefilter::with_seed`](prefilter::RpfPrefilter::with_seed)) and derives one
//! generator per position and axis from it, so results do not depend on thread count.
//! The simulator and the `rpf` filter itself take the caller's generator.
//!
//! # Example
//! ```
//! use accel_model::{ErrorModel, sim::SensorSim};
//! use nalgebra::{Matrix3, Vector3};
//! use rand::{SeedableRng, rngs::StdRng};
//! use twelve_pos::{PositionTable, levels, prefilter::Mean, solver::{LeastSquares, Solver}};
//!
//! let truth = ErrorModel::new(Vector3::new(0.02, -0.08, 0.01), Matrix3::identity() * 0.98)?;
//! let table = PositionTable::paper_twelve();
//! let sim = SensorSim::new(truth.clone()).with_noise(Vector3::repeat(0.002));
//! let rec = sim.static_session(table.forces(), 2000, &mut StdRng::seed_from_u64(1))?;
//! let levels = levels(&Mean, &rec.samples, Some(&table))?;
//! let cal = LeastSquares::default().solve(&levels)?;
//! assert!((cal.model.bias() - truth.bias()).norm() < 1e-4);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![cfg_attr(docsrs, feature(doc_cfg))]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![warn(missing_debug_implementations)]

/// `writeln!` into a report `String` (which cannot fail); for the `Display` and text
/// methods of every module below.
macro_rules! w {
    ($o:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($o, $($arg)*);
    }};
}

pub mod acceptance;
mod calibration;
pub mod clipping;
pub mod detect;
mod error;
pub mod escape;
pub mod faces;
pub mod gyro;
pub mod hint;
#[cfg(feature = "io")]
pub mod interop;
#[cfg(feature = "io")]
pub mod io;
mod level;
pub mod live;
mod log;
pub mod noise;
pub mod numbers;
mod par;
pub mod plausible;
pub mod position;
pub mod prefilter;
pub mod quality;
#[cfg(feature = "report")]
pub mod report;
pub mod session;
mod setting;
pub mod solver;
pub mod thermal;
pub mod validate;

pub use calibration::{Calibration, GroupEstimate};
pub use error::{DetectError, Error, ExportError, FileError, NoiseError, SolveError};
#[cfg(feature = "io")]
pub use io::{CalibrationFile, CrossValidated, IntervalRecord, Provenance};
pub use level::{Level, levels, levels_with_progress};
pub use log::{Log, MAX_ABS_READING};
pub use position::PositionTable;

// The crates whose types appear in this crate's signatures, so that a user depends on
// `twelve-pos` alone: `twelve_pos::nalgebra::Vector3`, `twelve_pos::accel_model::ErrorModel`,
// `twelve_pos::rpf::Rpf` (the `regularized-pf` package).
pub use accel_model;
pub use nalgebra;
pub use rpf;

/// The crate README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
