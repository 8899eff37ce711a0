//! The main job as one library call: a continuous hand-held log in, a calibration out.
//! Detect the still intervals ([`Detector`]), reduce each to a [`Level`] ([`Prefilter`]),
//! solve ([`Solver`], by default [`Auto`]: faces where the poses lie
//! on them, else [`OrientationFree`](crate::solver::OrientationFree) with the automatic model
//! choice) and
//! check that the result can be right ([`check_plausible`]): what `accel-cal log` does,
//! for a firmware tool, a factory line or a GUI that depends on this crate.
//!
//! Units and conventions as everywhere in the crate: raw readings in sensor units, times
//! in seconds, the model `A = b + K f` with `f` the specific force in g (an upward axis
//! reads +1 g).

use crate::DetectError;
use crate::{
    Calibration, Error, Level, Log,
    detect::{Detector, StillInterval},
    levels_with_progress,
    prefilter::{Mean, Prefilter},
    solver::{Auto, Solver, check_plausible},
};

/// A log's calibration: the result, the still intervals it came from (in log order) and
/// their levels (`levels[k]` from `intervals[k]`). The fit quality (parameter standard
/// deviations, predicted norm error, weak parameters, model choice) is in
/// `calibration.quality`.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct LogCalibrated {
    /// The calibration.
    pub calibration: Calibration,
    /// The detected still intervals.
    pub intervals: Vec<StillInterval>,
    /// Their levels, as the prefilter reduced them.
    pub levels: Vec<Level>,
}

/// Calibrates from a continuous log; the settings of `accel-cal log`, each with the
/// program's default.
///
/// # Example
/// ```
/// use accel_model::sim::{HandSession, SensorSim, handheld_sensor, random_rotations};
/// use nalgebra::Vector3;
/// use rand::{SeedableRng, rngs::StdRng};
/// use twelve_pos::{Log, session::LogCalibration};
///
/// // A hand-held session of 16 poses held 3 s, 2 mg noise, at 100 Hz (sensor in g).
/// let mut rng = StdRng::seed_from_u64(7);
/// let truth = handheld_sensor();
/// let sim = SensorSim::new(truth.clone()).with_noise(Vector3::repeat(2e-3));
/// let plan = HandSession::new(random_rotations(16, &mut rng), 3.0, 3.0);
/// let rec = sim.hand_session(&plan, &mut rng)?;
/// let log = Log { t: rec.t, samples: rec.samples };
///
/// let out = LogCalibration::default().run(&log)?;
/// assert_eq!(out.intervals.len(), 16);
/// assert!((out.calibration.model.bias() - truth.bias()).norm() < 2e-3);
/// let q = out.calibration.quality.as_ref().unwrap();
/// assert!(q.predicted_norm_error.rms_mg < 1.0);
/// // What `calibrate` prints: bias and K with their sds, the quality, the model choice.
/// let text = out.calibration.to_string();
/// assert!(text.contains("bias b (sensor units):") && text.contains("model choice"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct LogCalibration<'a> {
    detector: Detector,
    prefilter: Box<dyn Prefilter + 'a>,
    solver: Box<dyn Solver + 'a>,
    require_plausible: bool,
    progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl std::fmt::Debug for LogCalibration<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogCalibration")
            .field("detector", &self.detector)
            .field("prefilter", &self.prefilter.name())
            .field("solver", &self.solver.name())
            .field("require_plausible", &self.require_plausible)
            .finish()
    }
}

impl Default for LogCalibration<'_> {
    /// [`Detector::default`], the [`Mean`] prefilter, [`Auto::default`] (poses on the faces
    /// of a box as known positions when they include all three axes, else
    /// [`OrientationFree::default`](crate::solver::OrientationFree::default) with its
    /// automatic model choice), plausibility
    /// required.
    fn default() -> Self {
        Self {
            detector: Detector::default(),
            prefilter: Box::new(Mean),
            solver: Box::new(Auto::default()),
            require_plausible: true,
            progress: None,
        }
    }
}

impl<'a> LogCalibration<'a> {
    /// The still detector (window, threshold, minimum duration, a noise model).
    #[must_use]
    pub fn with_detector(mut self, detector: Detector) -> Self {
        self.detector = detector;
        self
    }

    /// The prefilter that reduces each interval to a level (default [`Mean`]).
    #[must_use]
    pub fn with_prefilter(mut self, prefilter: impl Prefilter + 'a) -> Self {
        self.prefilter = Box::new(prefilter);
        self
    }

    /// The solver (default [`Auto::default`]; a log's poses have no known orientation, so
    /// the solvers of known positions refuse them).
    #[must_use]
    pub fn with_solver(mut self, solver: impl Solver + 'a) -> Self {
        self.solver = Box::new(solver);
        self
    }

    /// Whether a result that cannot be right ([`check_plausible`]) is an error (default
    /// `true`); `false` returns it, for a caller who knows better (`--force`).
    #[must_use]
    pub fn with_plausibility_check(mut self, required: bool) -> Self {
        self.require_plausible = required;
        self
    }

    /// Called from the worker threads as intervals are reduced: `(done, total)`.
    #[must_use]
    pub fn with_progress(mut self, progress: &'a (dyn Fn(usize, usize) + Sync)) -> Self {
        self.progress = Some(progress);
        self
    }

    /// Detects, reduces, solves and checks.
    ///
    /// # Errors
    /// The detector's ([`DetectError::BadLog`] and others: a log without still intervals, in
    /// motion, constant); the prefilter's and the solver's (too few poses, a degenerate
    /// set, [`SolveError::DegenerateDesign`](crate::SolveError::DegenerateDesign)); [`SolveError::Implausible`](crate::SolveError::Implausible) when required.
    pub fn run(&self, log: &Log) -> Result<LogCalibrated, Error> {
        crate::detect::check_axes(log)?;
        let intervals = self.detector.detect(log)?;
        crate::detect::check_moved(log, &intervals)?;
        self.solve(log, intervals)
    }

    /// [`run`](Self::run) on a file in `format`.
    ///
    /// # Errors
    /// The reader's ([`FileError::Io`](crate::FileError::Io), [`FileError::Csv`](crate::FileError::Csv) at file, line and column), then as
    /// [`run`](Self::run).
    #[cfg(feature = "io")]
    pub fn run_file(
        &self,
        path: impl AsRef<std::path::Path>,
        format: &crate::io::LogFormat,
    ) -> Result<LogCalibrated, Error> {
        self.run(&crate::io::read_log(path, format)?)
    }

    /// The steps after detection, for a caller who detected (or chose) the intervals
    /// itself: each interval's samples reduced, then solved and checked.
    ///
    /// # Errors
    /// As [`run`](Self::run), without the detector's; [`DetectError::BadLog`] for an interval
    /// outside the log.
    pub fn solve(&self, log: &Log, intervals: Vec<StillInterval>) -> Result<LogCalibrated, Error> {
        let series = intervals
            .iter()
            .map(|iv| {
                log.samples.get(iv.start..iv.end).ok_or_else(|| {
                    Error::Detect(DetectError::BadLog {
                        reason: format!(
                            "interval {}..{} is outside the log's {} samples",
                            iv.start,
                            iv.end,
                            log.samples.len()
                        ),
                    })
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let levels = levels_with_progress(
            self.prefilter.as_ref(),
            &series,
            None,
            self.progress.unwrap_or(&|_, _| {}),
        )?;
        let calibration = self.solver.solve(&levels)?;
        if self.require_plausible {
            check_plausible(&calibration)?;
        }
        Ok(LogCalibrated {
            calibration,
            intervals,
            levels,
        })
    }
}
