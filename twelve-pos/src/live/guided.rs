//! The guided live session as a state machine: samples in, events out (a pose captured,
//! with what to hold next; the target reached). `calibrate --live` is a thin layer over
//! it that reads lines and prints the events; a GUI, a serial tool or a test drives it
//! the same way without standard input.

use nalgebra::Vector3;

use super::{OnlineDetector, Pose};
use crate::{
    Calibration, Error, Level, PositionTable,
    detect::Detector,
    quality::NormModel,
    solver::{ModelSelection, OrientationFree, Solver},
};

/// Default stop target: predicted rms norm error over the sphere, mg. 1.5 mg is what a
/// consumer part (4 mg noise) reaches with about a dozen well-spread 2 s poses (the
/// README's consumer sessions: 1.6 mg with nine to ten poses); asking for less mostly
/// buys longer holds, not better directions.
pub const DEFAULT_TARGET_MG: f64 = 1.5;

/// Fewest poses before the session may stop at the target: the full model's nine
/// parameters plus three spare.
pub const MIN_POSES: usize = 12;

/// Angle within which a pose counts as a box direction, degrees (half the 45-degree
/// spacing between neighbouring box directions).
pub const COVER_DEG: f64 = 22.5;

/// Samples used to learn the sample interval when no rate is given (their median step).
pub const RATE_SAMPLES: usize = 50;

/// The 26 directions of a box (the `cube-26` table: faces, edges, corners), in the
/// sensor frame with an upward axis reading +1 g, with their names: `+x-z up (edge)`.
pub fn box_directions() -> Vec<(Vector3<f64>, String)> {
    PositionTable::cube_26()
        .forces()
        .iter()
        .map(|d| {
            let mut name = String::new();
            let mut nonzero = 0;
            for (v, axis) in d.iter().zip(["x", "y", "z"]) {
                if v.abs() > 1e-9 {
                    nonzero += 1;
                    name.push_str(if *v > 0.0 { "+" } else { "-" });
                    name.push_str(axis);
                }
            }
            let kind = ["face", "edge", "corner"][nonzero.clamp(1, 3) - 1];
            (*d, format!("{name} up ({kind})"))
        })
        .collect()
}

/// The name of the box direction nearest the unit vector `d` when within [`COVER_DEG`],
/// else the vector: `+z up (face)`, `(+0.12, -0.70, +0.70)`.
pub fn name_direction(d: &Vector3<f64>) -> String {
    let (best, name) = nearest(d);
    if best.dot(d).clamp(-1.0, 1.0).acos().to_degrees() <= COVER_DEG {
        name
    } else {
        format!("({:+.2}, {:+.2}, {:+.2})", d.x, d.y, d.z)
    }
}

fn nearest(d: &Vector3<f64>) -> (Vector3<f64>, String) {
    box_directions()
        .into_iter()
        .max_by(|a, b| a.0.dot(d).total_cmp(&b.0.dot(d)))
        .unwrap_or((Vector3::z(), "+z up (face)".into()))
}

/// A pose the session captured, with the advice that follows it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Captured {
    /// 1-based pose number.
    pub number: usize,
    /// The pose (interval, level).
    pub pose: Pose,
    /// Its gravity direction (unit vector, specific force: the upward axis positive), in
    /// the calibrated frame once a status fit exists, else the raw level's direction.
    pub direction: Vector3<f64>,
    /// That direction's box name ([`name_direction`]).
    pub direction_name: String,
    /// How many of the 26 box directions a pose has covered so far.
    pub covered: usize,
    /// Predicted rms norm error over the sphere after this pose (mg), from the status fit
    /// (scale model from 7 poses, full from 12); `None` before 7 poses.
    pub predicted_mg: Option<f64>,
    /// What to hold next: the box direction farthest from every pose so far.
    pub next: String,
}

/// What a [`LiveSession`] reports.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Event {
    /// A still pose ended and was captured (boxed: the pose carries its level).
    Pose(Box<Captured>),
    /// A still piece ended that continues the last pose (the same orientation within the
    /// pieces' scatter, less than [`MERGE_GAP_S`](crate::detect::MERGE_GAP_S) after it: a
    /// twitch cut the pose): the last pose, its number unchanged, is now the two joined
    /// ([`detect::merge_continued`](crate::detect::merge_continued)).
    Merged(Box<Captured>),
    /// The predicted norm error reached the target with at least the minimum number of
    /// poses: the session can stop and solve.
    TargetReached {
        /// Predicted rms norm error, mg.
        predicted_mg: f64,
        /// Poses captured.
        poses: usize,
    },
}

/// A guided live session: push samples (time in s, specific force in sensor units) as
/// they arrive; each call returns what happened. The still detection is
/// [`OnlineDetector`]'s (the batch rule with the initial-still start, in constant memory),
/// with a piece that continues the last pose joined to it
/// ([`merge_continued`](crate::detect::merge_continued): a twitch does not cut a pose in
/// two), so the poses are those of that rule's intervals, merged.
///
/// # Example
/// ```
/// use accel_model::{ErrorModel, sim::{SensorSim, random_rotations}};
/// use nalgebra::Vector3;
/// use rand::{SeedableRng, rngs::StdRng};
/// use twelve_pos::{Log, detect::{Detector, merge_continued}, live::{Event, LiveSession}};
/// let mut rng = StdRng::seed_from_u64(2);
/// let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(0.002)).with_rate(100.0);
/// let rec = sim.continuous_log(&random_rotations(14, &mut rng), 3.0, 2.0, 1.5, 0.3, &mut rng)?;
/// let mut session = LiveSession::new(Detector::default(), Some(100.0))?;
/// let mut captured = 0;
/// for (t, a) in rec.t.iter().zip(&rec.samples) {
///     for event in session.push(*t, *a)? {
///         if let Event::Pose(p) = event {
///             captured += 1;
///             println!("pose {}: {} | next: hold {}", p.number, p.direction_name, p.next);
///         }
///     }
/// }
/// for event in session.finish()? {
///     captured += matches!(event, Event::Pose(_)) as usize;
/// }
/// // The poses of the whole log under the same rule (pieces of one pose joined), every
/// // one reported once.
/// let log = Log { t: rec.t, samples: rec.samples };
/// let batch = Detector::default().with_initial_still(2.0)?.detect(&log)?;
/// assert_eq!(session.poses(), merge_continued(&batch));
/// assert_eq!(captured, session.poses().len());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct LiveSession {
    detector: Detector,
    rate_hz: Option<f64>,
    target_mg: f64,
    min_poses: usize,
    online: Option<OnlineDetector>,
    /// Samples held back until the sample interval is known (no rate given).
    early: Vec<(f64, Vector3<f64>)>,
    poses: Vec<Pose>,
    directions: Vec<Vector3<f64>>,
    samples: usize,
    filled: usize,
    gaps: usize,
    finished: bool,
}

impl LiveSession {
    /// A session with `detector`'s rule; `rate_hz` the sample rate, or `None` to learn
    /// the interval from the first [`RATE_SAMPLES`] samples. Target
    /// [`DEFAULT_TARGET_MG`] with at least [`MIN_POSES`] poses.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a rate that is not finite and > 0.
    pub fn new(detector: Detector, rate_hz: Option<f64>) -> Result<Self, Error> {
        if let Some(hz) = rate_hz {
            crate::setting::positive("rate_hz", hz)?;
        }
        Ok(Self {
            detector,
            rate_hz,
            target_mg: DEFAULT_TARGET_MG,
            min_poses: MIN_POSES,
            online: None,
            early: Vec::new(),
            poses: Vec::new(),
            directions: Vec::new(),
            samples: 0,
            filled: 0,
            gaps: 0,
            finished: false,
        })
    }

    /// Stop target: predicted rms norm error over the sphere (mg), reached with at least
    /// `min_poses` poses; 0 never stops the session at a target.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless `target_mg` is finite and >= 0.
    pub fn with_target(mut self, target_mg: f64, min_poses: usize) -> Result<Self, Error> {
        self.target_mg = crate::setting::non_negative(
            "target_mg",
            target_mg,
            "0 (never stop at a target) or a target in mg",
        )?;
        self.min_poses = min_poses.max(1);
        Ok(self)
    }

    /// Feeds one sample: time `t` (s, increasing) and the raw specific force `a` (sensor
    /// units). Returns the events it caused, in order.
    ///
    /// # Errors
    /// The detector's errors that end a session (a gap, a start that is not still, time
    /// going backwards); the session keeps its poses and can still be
    /// [finished](Self::finish). [`Error::InvalidSetting`] after `finish`.
    pub fn push(&mut self, t: f64, a: Vector3<f64>) -> Result<Vec<Event>, Error> {
        if self.finished {
            return Err(Error::InvalidSetting {
                name: "live_session",
                value: t,
                reason: "the session was finished; start a new one".into(),
            });
        }
        self.samples += 1;
        let found = match self.online.as_mut() {
            Some(d) => d.push(t, a),
            None => {
                self.early.push((t, a));
                if self.early.len() < RATE_SAMPLES {
                    return Ok(Vec::new());
                }
                self.start()
            }
        };
        self.filled = self.online.as_ref().map_or(0, OnlineDetector::filled);
        self.gaps = self.online.as_ref().map_or(0, OnlineDetector::gaps);
        Ok(self.capture(found?))
    }

    /// Starts the online detector on the samples held back: the sample interval from
    /// the rate, or else the median of their steps, and the gap limit from their
    /// jitter ([`crate::detect::gap_limit`]). Returns the poses they complete.
    fn start(&mut self) -> Result<Vec<Pose>, Error> {
        let steps: Vec<f64> = self.early.windows(2).map(|w| w[1].0 - w[0].0).collect();
        let dt = match self.rate_hz {
            Some(hz) => 1.0 / hz,
            None => {
                let mut d = steps.clone();
                d.sort_by(f64::total_cmp);
                d[d.len() / 2]
            }
        };
        let mut d = OnlineDetector::new(self.detector, dt)?;
        if !steps.is_empty() {
            d = d.with_gap_limit(crate::detect::gap_limit(&steps, dt))?;
        }
        let mut found = Vec::new();
        let mut result = Ok(());
        for (t, a) in self.early.drain(..) {
            if result.is_ok() {
                match d.push(t, a) {
                    Ok(f) => found.extend(f),
                    Err(e) => result = Err(e),
                }
            }
        }
        self.online = Some(d);
        result.map(|()| found)
    }

    /// Ends the session: a pose still being held counts (as in a whole log). Returns its
    /// events; afterwards [`poses`](Self::poses) holds every pose.
    ///
    /// # Errors
    /// The detector's, when the stream ended before the detector could start (too few
    /// samples for its still start).
    pub fn finish(&mut self) -> Result<Vec<Event>, Error> {
        self.finished = true;
        // A stream shorter than the first steps: its detector starts now, so that it
        // says why the stream is too short.
        let early = if self.online.is_none() && (self.rate_hz.is_some() || self.early.len() > 2) {
            self.start()?
        } else {
            Vec::new()
        };
        let Some(d) = self.online.take() else {
            return Ok(Vec::new());
        };
        self.filled = d.filled();
        self.gaps = d.gaps();
        let mut rest = early;
        rest.extend(d.finish()?);
        Ok(self.capture(rest))
    }

    fn capture(&mut self, found: Vec<Pose>) -> Vec<Event> {
        let mut events = Vec::new();
        for pose in found {
            // A piece that continues the last pose (a twitch cut it) joins it.
            let merged = crate::detect::push_or_join(&mut self.poses, pose);
            let levels = self.levels();
            let fit = status_fit(&levels);
            self.directions = levels
                .iter()
                .map(|l| {
                    fit.as_ref()
                        .map_or(l.mean, |c| c.model.correct(&l.mean))
                        .normalize()
                })
                .collect();
            let predicted_mg = fit
                .as_ref()
                .and_then(|c| c.quality.as_ref())
                .map(|q| q.predicted_norm_error.rms_mg);
            let direction = self.directions[self.directions.len() - 1];
            let captured = Box::new(Captured {
                number: self.poses.len(),
                pose: self.poses[self.poses.len() - 1].clone(),
                direction,
                direction_name: name_direction(&direction),
                covered: self.covered(),
                predicted_mg,
                next: self.next(),
            });
            events.push(if merged {
                Event::Merged(captured)
            } else {
                Event::Pose(captured)
            });
            if let Some(mg) = predicted_mg
                && self.poses.len() >= self.min_poses
                && mg <= self.target_mg
            {
                events.push(Event::TargetReached {
                    predicted_mg: mg,
                    poses: self.poses.len(),
                });
            }
        }
        events
    }

    /// The poses captured so far, in order.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// Their levels, for a solver.
    pub fn levels(&self) -> Vec<Level> {
        self.poses.iter().map(|p| p.level.clone()).collect()
    }

    /// Seconds the current still has been held, `None` while moving or before the
    /// detector started.
    pub fn holding(&self) -> Option<f64> {
        self.online.as_ref().and_then(OnlineDetector::holding)
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Lost samples the detector filled in (see [`super::MAX_FILLED`]).
    pub fn filled(&self) -> usize {
        self.filled
    }

    /// Gaps in the stream too long to fill, bridged (see [`OnlineDetector::push`]).
    pub fn gaps(&self) -> usize {
        self.gaps
    }

    /// How many box directions are covered by a pose.
    fn covered(&self) -> usize {
        box_directions()
            .iter()
            .filter(|(b, _)| {
                self.directions
                    .iter()
                    .any(|d| b.dot(d).clamp(-1.0, 1.0).acos().to_degrees() <= COVER_DEG)
            })
            .count()
    }

    /// The box direction farthest from every captured pose (the largest gap in the
    /// geometry).
    fn next(&self) -> String {
        box_directions()
            .into_iter()
            .max_by(|a, b| {
                let gap = |c: &Vector3<f64>| {
                    self.directions
                        .iter()
                        .map(|d| c.dot(d).clamp(-1.0, 1.0).acos())
                        .fold(f64::INFINITY, f64::min)
                };
                gap(&a.0).total_cmp(&gap(&b.0))
            })
            .map_or_else(String::new, |(_, n)| n)
    }
}

/// A status fit after each pose: the full model from 12 poses, the scale model from 7,
/// without the leave-one-out figures (the final solve is the caller's).
fn status_fit(levels: &[Level]) -> Option<Calibration> {
    let model = match levels.len() {
        n if n >= 12 => NormModel::Full,
        n if n >= 7 => NormModel::Scale,
        _ => return None,
    };
    OrientationFree::default()
        .with_model(ModelSelection::Fixed(model))
        .solve(levels)
        .ok()
}
